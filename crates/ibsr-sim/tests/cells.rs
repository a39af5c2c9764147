//! `CellGrid::new` tests each obstacle only against the cells near its bounding box; these
//! tests check that it blocks exactly the cells a brute-force test of every (cell, obstacle)
//! pair blocks, on every built-in scene, generated scenes of every kind, a ROS map with
//! speckle noise, and random clutter (rotated, tiny, cell-aligned and out-of-area obstacles).

mod common;

use ibsr_core::Rng;
use ibsr_sim::generate::{GenerateOptions, SceneKind, generate};
use ibsr_sim::rapier2d::math::{Pose as RPose, Vector};
use ibsr_sim::rapier2d::parry::query::intersection_test;
use ibsr_sim::rapier2d::parry::shape::Cuboid;
use ibsr_sim::{CellGrid, Goal, Obstacle, Pose, RosMapOptions, Scene, SceneParts, Start};

/// Every cell against every obstacle with parry's exact single-precision test, the cell a
/// square shrunk by 0.1 mm (touching a cell's boundary is not overlapping): the definition
/// of a blocked cell, written out here without any pruning.
fn brute_force_blocked(scene: &Scene) -> Vec<bool> {
    let (nx, ny) = scene.grid_shape();
    let c = scene.cell_size();
    let square = Cuboid::new(Vector::splat((c / 2.0 - 1e-4) as f32));
    let obstacles: Vec<(RPose, Cuboid)> = scene
        .obstacles()
        .iter()
        .map(|o| {
            let pose = RPose::new(
                Vector::new(o.center[0] as f32, o.center[1] as f32),
                o.angle_deg.to_radians() as f32,
            );
            let half = Vector::new(o.size[0] as f32 / 2.0, o.size[1] as f32 / 2.0);
            (pose, Cuboid::new(half))
        })
        .collect();
    let mut blocked = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let centre = Vector::new(((i as f64 + 0.5) * c) as f32, ((j as f64 + 0.5) * c) as f32);
            let cell = RPose::from_translation(centre);
            blocked.push(obstacles.iter().any(|(pose, shape)| {
                intersection_test(&cell, &square, pose, shape)
                    .expect("parry tests cuboid pairs")
                    .intersecting
            }));
        }
    }
    blocked
}

/// Asserts that the library's grid blocks exactly the brute-force cells; returns how many
/// are blocked (so callers can check the case is not trivial).
fn assert_same_cells(scene: &Scene, what: &str) -> usize {
    let grid = CellGrid::new(scene);
    let (nx, ny) = scene.grid_shape();
    assert_eq!(grid.shape(), (nx, ny), "{what}");
    let expected = brute_force_blocked(scene);
    for j in 0..ny {
        for i in 0..nx {
            assert_eq!(
                grid.is_blocked(i as i64, j as i64),
                expected[j * nx + i],
                "{what}: cell ({i}, {j})"
            );
        }
    }
    expected.iter().filter(|&&b| b).count()
}

#[test]
fn every_builtin_scene_blocks_the_brute_force_cells() {
    for name in Scene::builtin_names() {
        let scene = Scene::builtin(name).unwrap();
        assert!(assert_same_cells(&scene, name) > 0, "{name}");
    }
}

#[test]
fn generated_scenes_of_every_kind_block_the_brute_force_cells() {
    for kind in SceneKind::ALL {
        for (seed, density, cell_size) in [(1, 0.2, 0.5), (2, 0.7, 0.3), (3, 1.0, 0.25)] {
            let options = GenerateOptions {
                kind,
                width: 17.0,
                height: 13.0,
                density,
                seed,
                cell_size,
                ..GenerateOptions::default()
            };
            let scene = generate(&options).unwrap();
            let what = format!("{kind} seed {seed}");
            assert!(assert_same_cells(&scene, &what) > 0, "{what}");
        }
    }
}

/// Random clutter in a 12 × 9 m open area with 0.4 m cells: rotated sticks, specks smaller
/// than a cell, rectangles whose edges lie exactly on cell boundaries (touching, not
/// overlapping), and obstacles partly or wholly outside the grid.
#[test]
fn random_clutter_blocks_the_brute_force_cells() {
    let c = 0.4;
    for seed in 0..6 {
        let mut rng = Rng::new(seed);
        let mut obstacles = Vec::new();
        for _ in 0..60 {
            let center = [rng.uniform() * 14.0 - 1.0, rng.uniform() * 11.0 - 1.0];
            let size = [0.02 + rng.uniform() * 2.0, 0.02 + rng.uniform() * 0.3];
            let angle_deg = rng.uniform() * 360.0;
            obstacles.push(Obstacle {
                center,
                size,
                angle_deg,
            });
        }
        for _ in 0..20 {
            let speck = [0.01 + 0.1 * rng.uniform(); 2];
            let center = [rng.uniform() * 12.0, rng.uniform() * 9.0];
            obstacles.push(Obstacle::axis_aligned(center, speck));
        }
        for _ in 0..20 {
            // Corners on cell boundaries: from cell (i, j) over (w, h) whole cells.
            let (i, j) = (rng.below(30) as f64, rng.below(22) as f64);
            let (w, h) = (1.0 + rng.below(3) as f64, 1.0 + rng.below(3) as f64);
            obstacles.push(Obstacle::axis_aligned(
                [(i + w / 2.0) * c, (j + h / 2.0) * c],
                [w * c, h * c],
            ));
        }
        obstacles.push(Obstacle::axis_aligned([-30.0, 4.0], [2.0, 2.0])); // far outside
        obstacles.push(Obstacle::axis_aligned([6.0, 9.2], [20.0, 0.4])); // sticks out
        obstacles.retain(|o| {
            // Keep the start and goal corners clear.
            [[0.6, 0.6], [11.4, 8.4]]
                .iter()
                .all(|p| common::distance_to_rect(*p, o) > 0.7)
        });
        let parts = SceneParts {
            name: "clutter".into(),
            description: String::new(),
            width: 12.0,
            height: 9.0,
            cell_size: c,
            enclosed: false,
            boundary_thickness: 0.1,
            start: Start {
                x: 0.6,
                y: 0.6,
                heading_deg: 0.0,
            },
            goal: Goal {
                x: 11.4,
                y: 8.4,
                radius: 0.2,
            },
            obstacles,
            movers: Vec::new(),
        };
        let scene = Scene::new(parts, "clutter").unwrap();
        let what = format!("clutter seed {seed}");
        assert!(assert_same_cells(&scene, &what) > 0, "{what}");
    }
}

/// Cells along an exact cell boundary are not blocked by a wall that touches them: the edge
/// case the shrunk square exists for, worked out by hand.
#[test]
fn a_wall_touching_a_cell_boundary_blocks_only_the_cells_it_covers() {
    // A wall over x ∈ [1.0, 1.5], y ∈ [0, 2]: exactly column 2 of 0.5 m cells.
    let wall = Obstacle::axis_aligned([1.25, 1.0], [0.5, 2.0]);
    let scene = common::open_scene(4.0, vec![wall], (0.6, 3.4, 0.0));
    let grid = CellGrid::new(&scene);
    for j in 0..8 {
        for i in 0..8 {
            let expected = i == 2 && j < 4;
            assert_eq!(grid.is_blocked(i, j), expected, "cell ({i}, {j})");
        }
    }
}

/// A ROS map: a 30 × 20 m office (rooms along a corridor, one door each) at 0.05 m per
/// pixel, with salt-and-pepper speckle, unknown patches, written as a PGM and loaded through
/// `Scene::from_ros_map`.
#[test]
fn a_ros_map_with_speckle_blocks_the_brute_force_cells() {
    let (w, h, res) = (600usize, 400usize, 0.05);
    let mut px = vec![254u8; w * h];
    let fill = |px: &mut Vec<u8>, c0: usize, c1: usize, r0: usize, r1: usize, v: u8| {
        for r in r0..r1 {
            for c in c0..c1 {
                px[r * w + c] = v;
            }
        }
    };
    // Outer walls, a corridor wall along row 160 with a door in each 100-pixel room.
    fill(&mut px, 0, w, 0, 3, 0);
    fill(&mut px, 0, w, h - 3, h, 0);
    fill(&mut px, 0, 3, 0, h, 0);
    fill(&mut px, w - 3, w, 0, h, 0);
    for room in 0..6 {
        let c0 = room * 100;
        fill(&mut px, c0, c0 + 3, 0, 160, 0);
        fill(&mut px, c0, c0 + 40, 158, 161, 0);
        fill(&mut px, c0 + 60, c0 + 100, 158, 161, 0);
    }
    fill(&mut px, 450, 470, 60, 75, 205); // unknown
    let mut rng = Rng::new(11);
    for _ in 0..900 {
        let (r, c) = (rng.below(h), rng.below(w));
        // Leave the start (bottom left) and goal (bottom right) areas clear.
        if r > 330 && !(40..=560).contains(&c) {
            continue;
        }
        px[r * w + c] = 0;
    }
    let dir = std::env::temp_dir().join(format!("ibsr_sim_cells_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut pgm = format!("P5\n{w} {h}\n255\n").into_bytes();
    pgm.extend_from_slice(&px);
    std::fs::write(dir.join("office.pgm"), pgm).unwrap();
    let yaml = "image: office.pgm\nresolution: 0.05\norigin: [-5.0, 2.0, 0.0]\n";
    std::fs::write(dir.join("office.yaml"), yaml).unwrap();
    let options = RosMapOptions::new(Pose::new(-5.0 + 0.6, 2.0 + 0.6, 0.0), [-5.0 + 29.4, 2.6]);
    let scene = Scene::from_ros_map(dir.join("office.yaml"), &options);
    std::fs::remove_dir_all(&dir).unwrap();
    let scene = scene.unwrap();
    assert!(scene.obstacles().len() > 800, "{}", scene.obstacles().len());
    assert_eq!(scene.width(), w as f64 * res);
    assert!(assert_same_cells(&scene, "ros office") > 0);
}
