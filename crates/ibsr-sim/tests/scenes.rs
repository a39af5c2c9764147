//! Scene files: validation errors, the shipped scenes' documented coordinates, and their
//! navigability (a 0.3 m disk route in metres; a lane-free cell path at the cell level).

use std::collections::VecDeque;

mod common;

use ibsr_sim::{CellGrid, Obstacle, Scene, SimError};

const MAZE_TOML: &str = include_str!("../scenes/maze4x4.toml");

fn field_error(text: &str) -> (String, String) {
    match Scene::from_toml_str(text, "my_scene.toml") {
        Err(SimError::InvalidField {
            origin,
            field,
            message,
        }) => {
            assert_eq!(origin, "my_scene.toml");
            (field, message)
        }
        other => panic!("expected a field error, got {other:?}"),
    }
}

fn syntax_error(text: &str) -> String {
    match Scene::from_toml_str(text, "my_scene.toml") {
        Err(e @ SimError::Syntax { .. }) => {
            let msg = e.to_string();
            assert!(msg.starts_with("my_scene.toml: "), "{msg}");
            msg
        }
        other => panic!("expected a syntax error, got {other:?}"),
    }
}

/// Each obstacle's centre, size and angle (degrees), in file order.
fn obstacle_layout(scene: &Scene) -> Vec<([f64; 2], [f64; 2], f64)> {
    scene
        .obstacles()
        .iter()
        .map(|o| (o.center, o.size, o.angle_deg))
        .collect()
}

#[test]
fn every_validation_error_names_the_file_and_field() {
    let cases: &[(&str, &str, &str)] = &[
        ("width = 4.0", "width = -4.0", "width"),
        ("height = 4.0", "height = 0.0", "height"),
        ("cell_size = 0.5", "cell_size = 0.0", "cell_size"),
        ("cell_size = 0.5", "cell_size = 5.0", "cell_size"),
        ("radius = 0.5", "radius = 0.0", "goal.radius"),
        (
            "size = [2.0, 0.1]",
            "size = [2.0, -0.1]",
            "obstacles[0].size",
        ),
        (
            "size = [0.1, 1.0]\nangle_deg = 0.0\n\n# From the east",
            "size = [0.0, 1.0]\nangle_deg = 0.0\n\n# From the east",
            "obstacles[1].size",
        ),
        (
            "boundary_thickness = 0.1",
            "boundary_thickness = 0.0",
            "boundary_thickness",
        ),
        ("x = 3.25\ny = 3.25", "x = 4.5\ny = 3.25", "goal"),
        ("x = 3.25\ny = 3.25", "x = 1.0\ny = 1.75", "goal"),
        ("x = 0.75\ny = 0.75", "x = -1.0\ny = 0.75", "start"),
        // The robot's body (0.3 m behind the axle) would stick out of the area.
        ("x = 0.75\ny = 0.75", "x = 0.2\ny = 0.75", "start"),
        // The start pose overlaps the long wall.
        ("x = 0.75\ny = 0.75", "x = 0.75\ny = 1.6", "start"),
        ("x = 0.75\ny = 0.75", "x = 0.75\ny = nan", "start.y"),
    ];
    for (from, to, field) in cases {
        assert!(
            MAZE_TOML.contains(from),
            "test case {from:?} does not apply"
        );
        let text = MAZE_TOML.replacen(from, to, 1);
        let (f, message) = field_error(&text);
        assert_eq!(&f, field, "{to}: {message}");
        let full = Scene::from_toml_str(&text, "my_scene.toml")
            .unwrap_err()
            .to_string();
        assert!(
            full.contains("my_scene.toml") && full.contains(field),
            "{full}"
        );
    }
}

#[test]
fn syntax_errors_and_unknown_keys_give_the_line() {
    let msg = syntax_error(&MAZE_TOML.replacen("width = 4.0", "width = 4.0\ncolour = \"red\"", 1));
    assert!(msg.contains("colour") && msg.contains("line"), "{msg}");
    let msg = syntax_error(&MAZE_TOML.replacen("radius = 0.5", "radius = 0.5\nradus = 1.0", 1));
    assert!(msg.contains("radus"), "{msg}");
    let msg = syntax_error(&MAZE_TOML.replacen("angle_deg = 0.0", "angle = 0.0", 1));
    assert!(msg.contains("angle"), "{msg}");
    let msg = syntax_error(&MAZE_TOML.replacen("width = 4.0", "width = = 4.0", 1));
    let line = MAZE_TOML.lines().position(|l| l == "width = 4.0").unwrap() + 1;
    assert!(msg.contains(&format!("line {line}")), "{msg}");
    let msg = syntax_error(&MAZE_TOML.replacen("width = 4.0", "", 1));
    assert!(msg.contains("width"), "{msg}");
    let msg = syntax_error(&MAZE_TOML.replacen("width = 4.0", "width = \"four\"", 1));
    assert!(msg.contains("width") || msg.contains("line"), "{msg}");
}

#[test]
fn files_load_save_and_report_their_path() {
    let dir = std::env::temp_dir().join(format!("ibsr_sim_scene_test_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("maze.toml");
    let maze = Scene::builtin("maze4x4").unwrap();
    maze.save(&path).unwrap();
    assert_eq!(Scene::load(&path).unwrap(), maze);
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, MAZE_TOML.replacen("x = 3.25", "x = 9.0", 1)).unwrap();
    let e = Scene::load(&bad).unwrap_err().to_string();
    assert!(e.contains("bad.toml") && e.contains("goal"), "{e}");
    let e = Scene::load(dir.join("missing.toml")).unwrap_err();
    assert!(matches!(e, SimError::Io { .. }) && e.to_string().contains("missing.toml"));
    std::fs::remove_dir_all(&dir).unwrap();
    let e = Scene::builtin("maze5x5").unwrap_err().to_string();
    assert!(
        e.contains("maze5x5") && e.contains("maze4x4") && e.contains("scatter6x6"),
        "{e}"
    );
    assert_eq!(
        Scene::builtin_names(),
        vec!["maze4x4", "scatter6x6", "maze4x4-fine", "scatter6x6-fine"]
    );
}

/// The coordinates documented in `scenes/README.md`, written out independently here.
#[test]
fn shipped_scenes_match_their_documented_coordinates() {
    let maze = Scene::builtin("maze4x4").unwrap();
    assert_eq!(
        (
            maze.width(),
            maze.height(),
            maze.cell_size(),
            maze.enclosed()
        ),
        (4.0, 4.0, 0.5, true)
    );
    assert_eq!(
        (maze.start().x, maze.start().y, maze.start().heading_deg),
        (0.75, 0.75, 0.0)
    );
    assert_eq!(
        (maze.goal().x, maze.goal().y, maze.goal().radius),
        (3.25, 3.25, 0.5)
    );
    assert_eq!(
        obstacle_layout(&maze),
        vec![
            ([1.0, 1.75], [2.0, 0.1], 0.0),
            ([2.75, 0.5], [0.1, 1.0], 0.0),
            ([3.5, 2.75], [1.0, 0.1], 0.0),
            ([1.75, 3.5], [0.1, 1.0], 0.0),
        ]
    );
    // The paper's sizes: three 0.1 x 1.0 walls and one 0.1 x 2.0.
    let mut sizes: Vec<_> = maze
        .obstacles()
        .iter()
        .map(|o| (o.size[0].min(o.size[1]), o.size[0].max(o.size[1])))
        .collect();
    sizes.sort_by(|a, b| a.partial_cmp(b).unwrap());
    assert_eq!(sizes, vec![(0.1, 1.0), (0.1, 1.0), (0.1, 1.0), (0.1, 2.0)]);

    let scatter = Scene::builtin("scatter6x6").unwrap();
    assert_eq!(
        (scatter.width(), scatter.height(), scatter.cell_size()),
        (6.0, 6.0, 0.5)
    );
    assert_eq!((scatter.start().x, scatter.start().y), (0.75, 0.75));
    assert_eq!(
        (scatter.goal().x, scatter.goal().y, scatter.goal().radius),
        (5.25, 5.25, 0.5)
    );
    assert_eq!(
        obstacle_layout(&scatter),
        vec![
            ([2.75, 2.6], [1.0, 0.1], -45.0),
            ([4.25, 4.5], [0.1, 1.0], 0.0),
            ([1.25, 3.75], [0.5, 0.1], 30.0),
            ([4.75, 2.25], [0.1, 1.0], 20.0),
            ([2.25, 4.75], [0.5, 0.1], -30.0),
        ]
    );
    assert!(
        scatter
            .obstacles()
            .iter()
            .all(|o| o.size[0].min(o.size[1]) == 0.1
                && [0.5, 1.0].contains(&o.size[0].max(o.size[1])))
    );
    // Enclosed: four boundary walls outside the area.
    assert_eq!(scatter.colliders().len(), 5 + 4);
}

/// The 0.25 m cell variants, as `scenes/README.md` documents them: the maze's walls moved
/// 0.125 m across their length, the scatter layout translated by (0.125, 0.125) and three of
/// its tilted obstacles 0.05 m further, start and goal 0.125 m north-east; sizes, angles,
/// areas and goal radii unchanged.
#[test]
fn fine_variants_match_their_documented_coordinates() {
    let fine = |name: &str| {
        let s = Scene::builtin(name).unwrap();
        assert_eq!(s.cell_size(), 0.25, "{name}");
        assert_eq!((s.start().x, s.start().y), (0.875, 0.875), "{name}");
        s
    };
    let maze = fine("maze4x4-fine");
    assert_eq!((maze.width(), maze.height()), (4.0, 4.0));
    assert_eq!(
        (maze.goal().x, maze.goal().y, maze.goal().radius),
        (3.375, 3.375, 0.5)
    );
    assert_eq!(
        obstacle_layout(&maze),
        vec![
            ([1.0, 1.875], [2.0, 0.1], 0.0),
            ([2.875, 0.5], [0.1, 1.0], 0.0),
            ([3.5, 2.875], [1.0, 0.1], 0.0),
            ([1.875, 3.5], [0.1, 1.0], 0.0),
        ]
    );
    let scatter = fine("scatter6x6-fine");
    assert_eq!(
        (scatter.goal().x, scatter.goal().y, scatter.goal().radius),
        (5.375, 5.375, 0.5)
    );
    let original = Scene::builtin("scatter6x6").unwrap();
    let nudge = [
        [0.05, 0.0],
        [0.0, 0.0],
        [0.0, 0.05],
        [0.0, 0.0],
        [0.0, 0.05],
    ];
    let pairs = obstacle_layout(&scatter)
        .into_iter()
        .zip(obstacle_layout(&original));
    assert_eq!(pairs.len(), nudge.len());
    for (((c, size, angle), (c0, size0, angle0)), d) in pairs.zip(nudge) {
        assert_eq!((size, angle), (size0, angle0));
        let expected = [c0[0] + 0.125 + d[0], c0[1] + 0.125 + d[1]];
        assert!((c[0] - expected[0]).abs() < 1e-12 && (c[1] - expected[1]).abs() < 1e-12);
    }
}

/// In every shipped scene, the centre-line of each axis-aligned wall, the start and the goal
/// lie half a cell off the cell boundaries (a wall on a boundary blocks two rows of cells,
/// docs/design.md §6.1); start and goal are cell centres.
#[test]
fn no_wall_centre_line_lies_on_a_cell_boundary() {
    for name in Scene::builtin_names() {
        let scene = Scene::builtin(name).unwrap();
        let c = scene.cell_size();
        let on_centre_line = |v: f64| ((v / c).fract() - 0.5).abs() < 1e-9;
        for (k, o) in scene.obstacles().iter().enumerate() {
            let centre_line = match (o.angle_deg, o.size[0] < o.size[1]) {
                (0.0, true) => o.center[0],  // upright: its centre-line is x = centre
                (0.0, false) => o.center[1], // lying: y = centre
                _ => continue,               // tilted walls cross cells anyway
            };
            assert!(on_centre_line(centre_line), "{name}: obstacle {k}");
        }
        for (what, p) in [
            ("start", [scene.start().x, scene.start().y]),
            ("goal", [scene.goal().x, scene.goal().y]),
        ] {
            assert!(
                on_centre_line(p[0]) && on_centre_line(p[1]),
                "{name}: {what}"
            );
        }
    }
}

/// The library's passability check (a lattice search with the disk's clearance).
fn disk_route_exists(scene: &Scene, radius: f64) -> bool {
    ibsr_sim::passability::disk_route_exists(scene, radius).unwrap()
}

#[test]
fn a_disk_of_radius_0_3_has_a_route_and_the_straight_line_is_blocked() {
    for name in Scene::builtin_names() {
        let scene = Scene::builtin(name).unwrap();
        assert!(
            disk_route_exists(&scene, 0.3),
            "{name}: no route for a 0.3 m disk"
        );
        // The robot's real swept radius when turning on the spot is ≈ 0.368 m; the routes
        // leave room for that too.
        assert!(
            disk_route_exists(&scene, 0.37),
            "{name}: no route for a turning robot"
        );
        let (s, g) = (
            [scene.start().x, scene.start().y],
            [scene.goal().x, scene.goal().y],
        );
        let blocked = (0..=10_000).any(|k| {
            let t = k as f64 / 10_000.0;
            let p = [s[0] + t * (g[0] - s[0]), s[1] + t * (g[1] - s[1])];
            scene
                .obstacles()
                .iter()
                .any(|o| common::distance_to_rect(p, o) == 0.0)
        });
        assert!(blocked, "{name}: the straight start-goal line is free");
    }
    // The search can fail: sealing the maze's only passage north leaves no route.
    let sealed = with_obstacle(Obstacle::axis_aligned([3.0, 1.75], [2.0, 0.1]));
    assert!(!disk_route_exists(&sealed, 0.3));
    // Narrowing it to 0.65 m lets a 0.3 m disk through but not the turning robot.
    let narrow = with_obstacle(Obstacle::axis_aligned([3.325, 1.75], [1.35, 0.1]));
    assert!(disk_route_exists(&narrow, 0.3) && !disk_route_exists(&narrow, 0.37));
}

/// The maze with one more obstacle.
fn with_obstacle(extra: Obstacle) -> Scene {
    let mut parts = Scene::builtin("maze4x4").unwrap().into_parts();
    parts.obstacles.push(extra);
    Scene::new(parts, "maze4x4 + 1").unwrap()
}

#[test]
fn cell_paths_join_start_and_goal_without_one_cell_lanes() {
    for name in Scene::builtin_names() {
        let scene = Scene::builtin(name).unwrap();
        let c = scene.cell_size();
        let (nx, ny) = (
            (scene.width() / c).round() as i64,
            (scene.height() / c).round() as i64,
        );
        // A cell is blocked when a lattice of points strictly inside it touches an obstacle.
        let blocked = |i: i64, j: i64| {
            if i < 0 || j < 0 || i >= nx || j >= ny {
                return true;
            }
            (1..40).any(|a| {
                (1..40).any(|b| {
                    let p = [
                        (i as f64 + a as f64 / 40.0) * c,
                        (j as f64 + b as f64 / 40.0) * c,
                    ];
                    scene
                        .obstacles()
                        .iter()
                        .any(|o| common::distance_to_rect(p, o) == 0.0)
                })
            })
        };
        let grid = CellGrid::new(&scene);
        for j in 0..ny {
            for i in 0..nx {
                assert_eq!(
                    grid.is_blocked(i, j),
                    blocked(i, j),
                    "{name}: cell ({i}, {j})"
                );
            }
        }
        let lane = |i: i64, j: i64| {
            (blocked(i - 1, j) && blocked(i + 1, j)) || (blocked(i, j - 1) && blocked(i, j + 1))
        };
        let usable = |i: i64, j: i64| !blocked(i, j) && !lane(i, j);
        let start = ((scene.start().x / c) as i64, (scene.start().y / c) as i64);
        let goal = ((scene.goal().x / c) as i64, (scene.goal().y / c) as i64);
        let mut dist = vec![usize::MAX; (nx * ny) as usize];
        dist[(start.1 * nx + start.0) as usize] = 0;
        let mut queue = VecDeque::from([start]);
        while let Some((i, j)) = queue.pop_front() {
            let d = dist[(j * nx + i) as usize];
            for (dx, dy) in common::COMPASS {
                let (ni, nj) = (i + dx, j + dy);
                // No corner cutting: a diagonal move needs both side cells free.
                if !usable(ni, nj) || blocked(i + dx, j) || blocked(i, j + dy) {
                    continue;
                }
                let k = (nj * nx + ni) as usize;
                if dist[k] == usize::MAX {
                    dist[k] = d + 1;
                    queue.push_back((ni, nj));
                }
            }
        }
        let d = dist[(goal.1 * nx + goal.0) as usize];
        assert!(d != usize::MAX, "{name}: no lane-free cell path");
        // The crate's own search agrees on the length.
        let path = grid
            .shortest_path(
                (start.0 as usize, start.1 as usize),
                (goal.0 as usize, goal.1 as usize),
                true,
            )
            .unwrap();
        assert_eq!(path.len() - 1, d, "{name}");
        // And the straight diagonal of cells is not that path: the walls force a detour.
        let chebyshev = (goal.0 - start.0).abs().max((goal.1 - start.1).abs()) as usize;
        assert!(
            d > chebyshev,
            "{name}: the cell path is not longer than the straight one"
        );
    }
}

#[test]
fn oversized_scenes_are_rejected_before_anything_is_allocated() {
    let (field, _) = field_error(&MAZE_TOML.replacen("width = 4.0", "width = 1e9", 1));
    assert_eq!(field, "width");
    let (field, msg) = field_error(&MAZE_TOML.replacen("cell_size = 0.5", "cell_size = 0.0001", 1));
    assert_eq!(field, "cell_size", "{msg}");
    // A scene built in code is checked too: no Scene holds an impossible area, so neither
    // the simulator nor a task can be given one.
    let mut parts = Scene::builtin("maze4x4").unwrap().into_parts();
    parts.width = f64::NAN;
    let e = Scene::new(parts, "in code").unwrap_err();
    assert!(
        matches!(&e, SimError::InvalidField { field, .. } if field == "width"),
        "{e}"
    );
}

/// Regression: obstacle coordinates and sizes were only checked to be finite, but the
/// geometry is single precision: a centre or size beyond f32's range became infinite and the
/// scene was rejected with a wrong message ("the robot's body ... overlaps obstacles[4]" for a
/// box 1e300 m away), or accepted with an infinite collider. They are now bounded and named.
#[test]
fn issue_obstacles_beyond_single_precision_gave_a_wrong_error() {
    for (center, size, field) in [
        ([1e300, 1e300], [1.0, 1.0], "obstacles[4].center"),
        ([-1e40, 2.0], [1.0, 1.0], "obstacles[4].center"),
        ([2.0, 50.0], [1e300, 1.0], "obstacles[4].size"),
    ] {
        let mut parts = Scene::builtin("maze4x4").unwrap().into_parts();
        parts.obstacles.push(Obstacle {
            center,
            size,
            angle_deg: 0.0,
        });
        match Scene::new(parts, "my_scene.toml") {
            Err(SimError::InvalidField { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{center:?} {size:?}: {other:?}"),
        }
    }
    // Obstacles far outside the area but within range stay allowed (they are harmless).
    let mut parts = Scene::builtin("maze4x4").unwrap().into_parts();
    parts
        .obstacles
        .push(Obstacle::axis_aligned([5000.0, -3000.0], [100.0, 1.0]));
    assert!(Scene::new(parts, "ok").is_ok());
}

/// `Scene::resolve` takes a built-in name or a TOML file, whatever its extension.
#[test]
fn resolve_takes_a_builtin_name_or_a_scene_file() {
    let dir = std::env::temp_dir().join(format!("ibsr_sim_resolve_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let maze = Scene::builtin("maze4x4").unwrap();
    let mut parts = maze.to_parts();
    parts.name = "my maze".into();
    let mine = Scene::new(parts, "test").unwrap();
    let file = dir.join("my_maze.scene"); // an existing file, not named .toml
    mine.save(&file).unwrap();
    assert_eq!(Scene::resolve(file.to_str().unwrap()).unwrap(), mine);
    assert_eq!(Scene::resolve("maze4x4").unwrap(), maze);
    // A missing .toml path is a file error naming it; anything else an unknown built-in.
    let missing = dir.join("gone.toml");
    let e = Scene::resolve(missing.to_str().unwrap()).unwrap_err();
    assert!(
        matches!(&e, SimError::Io { origin, .. } if origin.ends_with("gone.toml")),
        "{e}"
    );
    let e = Scene::resolve("maze5x5").unwrap_err();
    assert!(e.to_string().contains("maze4x4, scatter6x6"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
