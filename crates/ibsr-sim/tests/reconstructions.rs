//! The readings of the paper's gaps as task options (docs/design.md §12.1): the collision
//! count of Eq. 6 on a scripted bump sequence, the one-cell goal region, and the optimal
//! route on the task's own cell graph against hand-computed routes and a brute-force search.

mod common;

use common::{COMPASS, distance_to_rect};
use ibsr_core::Env;
use ibsr_sim::{
    GoalRegion, GridTask, GridTaskConfig, Obstacle, PenaltyCount, RewardConfig, Scene, SceneParts,
    SimError,
};

fn grid(scene: &str, edit: impl FnOnce(&mut GridTaskConfig)) -> GridTask {
    let mut config = GridTaskConfig::default();
    edit(&mut config);
    GridTask::new(Scene::builtin(scene).unwrap(), config).unwrap()
}

/// Action index of a compass name (E, NE, N, …), from the task's own names.
fn action(name: &str) -> usize {
    ibsr_sim::GRID_ACTION_NAMES
        .iter()
        .position(|&n| n == name)
        .unwrap()
}

/// Drives the maze's south-west corner: down into the boundary, along it, back up; twice,
/// with a reset between (the count starts again).
#[test]
fn collision_count_pays_the_first_contact_0_2r_and_later_ones_r() {
    let mut task = grid("maze4x4", |c| {
        c.reward.penalty_count = PenaltyCount::Collisions;
    });
    let script = ["S", "S", "W", "W", "SW", "N", "E", "S", "S"];
    let mut contacts_seen = 0;
    let mut clear_steps = 0;
    for round in 0..2 {
        task.reset(round).unwrap();
        let mut contacts = 0usize;
        for name in script {
            let t = task.step(action(name)).unwrap();
            assert!(!t.terminated);
            contacts += usize::from(t.collision);
            // Eq. 6 with n_c = the contacts so far, on contact steps only.
            let expected = match (t.collision, contacts) {
                (false, _) => 0.0,
                (true, 1) => -2.0,
                (true, _) => -10.0,
            };
            assert_eq!(
                t.reward, expected,
                "round {round}, {name}, contact {contacts}"
            );
            clear_steps += usize::from(!t.collision);
        }
        contacts_seen = contacts;
    }
    assert!(contacts_seen >= 2, "the script must bump at least twice");
    assert!(clear_steps >= 1);
}

/// The default reading, on the same script: n_c is the number of sonars under 0.2 m.
#[test]
fn sonar_count_is_the_default_reading() {
    assert_eq!(RewardConfig::default().penalty_count, PenaltyCount::Sonars);
    let mut task = grid("maze4x4", |_| {});
    task.reset(0).unwrap();
    for name in ["S", "S", "W", "W", "SW", "N", "E"] {
        let t = task.step(action(name)).unwrap();
        let close = task.sonar().iter().filter(|&&r| r < 0.2).count();
        let expected = match close {
            0 => 0.0,
            1 => -2.0,
            _ => -10.0,
        };
        assert_eq!(t.reward, expected, "{name}: {close} sonars close");
    }
}

/// Goal (3.25, 3.25), cells of 0.5 m: the goal cell is [3.0, 3.5]²; the radius region the
/// disk of 0.5 m about the goal point.
#[test]
fn one_cell_goal_region_is_exactly_the_goal_cell() {
    let cell = grid("maze4x4", |c| c.goal_region = GoalRegion::Cell);
    let radius = grid("maze4x4", |_| {});
    assert_eq!(cell.goal_cell(), (6, 6));
    let mut in_cell = 0;
    for a in 0..=400 {
        for b in 0..=400 {
            let p = [a as f64 * 0.01, b as f64 * 0.01];
            let inside = (3.0..3.5).contains(&p[0]) && (3.0..3.5).contains(&p[1]);
            assert_eq!(cell.is_goal_position(p), inside, "{p:?}");
            in_cell += usize::from(inside);
            let near = (p[0] - 3.25).hypot(p[1] - 3.25) <= 0.5;
            assert_eq!(radius.is_goal_position(p), near, "{p:?}");
        }
    }
    assert_eq!(in_cell, 50 * 50);
}

/// The hand-computed route to the goal cell: E, NE, E, N, N, NE, N (into (5, 6), inside the
/// 0.5 m radius but not the goal cell), E. Only the last step ends at the goal.
#[test]
fn driving_into_the_goal_cell_terminates_there_only() {
    let mut task = grid("maze4x4", |c| c.goal_region = GoalRegion::Cell);
    task.reset(0).unwrap();
    let route = [
        ("E", (2, 1)),
        ("NE", (3, 2)),
        ("E", (4, 2)),
        ("N", (4, 3)),
        ("N", (4, 4)),
        ("NE", (5, 5)),
        ("N", (5, 6)),
        ("E", (6, 6)),
    ];
    for (name, cell) in route {
        let t = task.step(action(name)).unwrap();
        assert_eq!(task.cell(), cell, "{name}");
        assert_eq!(t.terminated, cell == (6, 6), "{name} to {cell:?}");
        assert_eq!(t.reward == 10.0, cell == (6, 6));
    }
    assert_eq!(task.optimal_moves(), Some(route.len()));
}

#[test]
fn a_goal_radius_with_the_cell_region_is_an_error_naming_it() {
    let config = GridTaskConfig {
        goal_radius: Some(0.3),
        goal_region: GoalRegion::Cell,
        ..GridTaskConfig::default()
    };
    let err = GridTask::new(Scene::builtin("maze4x4").unwrap(), config).unwrap_err();
    assert!(
        matches!(&err, SimError::InvalidParameter { name, .. } if name == "goal_radius"),
        "{err}"
    );
}

/// Hand-computed: the maze's route passes wall 1's east end by its straight side (the NE past
/// its corner leaves less than the body's half-width): 7 moves into the 0.5 m radius (cell
/// (5, 6)), 8 into the goal cell (the NE from (5, 5) cuts wall 3's west end). The empty square
/// from (1, 1) to (4, 4): three diagonal moves.
#[test]
fn optimal_moves_match_hand_computed_routes() {
    assert_eq!(grid("maze4x4", |_| {}).optimal_moves(), Some(7));
    assert_eq!(
        grid("maze4x4", |c| c.goal_region = GoalRegion::Cell).optimal_moves(),
        Some(8)
    );
    let open = small_scene(3.0, vec![], [2.25, 2.25]);
    let task = GridTask::new(open, GridTaskConfig::default()).unwrap();
    assert_eq!(task.optimal_moves(), Some(3));
}

/// An enclosed square of `size` m with 0.5 m cells, start (0.75, 0.75), the goal at `goal`
/// with a radius of 0.2 m (only its own cell's centre inside).
fn small_scene(size: f64, obstacles: Vec<Obstacle>, goal: [f64; 2]) -> Scene {
    let mut parts: SceneParts = Scene::builtin("maze4x4").unwrap().into_parts();
    parts.width = size;
    parts.height = size;
    parts.goal.x = goal[0];
    parts.goal.y = goal[1];
    parts.goal.radius = 0.2;
    parts.obstacles = obstacles;
    Scene::new(parts, "small").unwrap()
}

/// The allowed moves of the brute force, as (from cell, to cell).
type Moves = std::collections::HashSet<((i64, i64), (i64, i64))>;

/// Brute force: every sequence of up to `max` compass moves from the start cell, each move
/// allowed when the straight segment between the cell centres keeps 0.2125 m (half the body
/// width) from every collider, sampled every millimetre; the least length that ends on the
/// goal cell.
fn brute_force(scene: &Scene, max: usize) -> Option<usize> {
    let c = scene.cell_size();
    let n = (scene.width() / c).round() as i64;
    let colliders = scene.colliders();
    let centre = |(i, j): (i64, i64)| [(i as f64 + 0.5) * c, (j as f64 + 0.5) * c];
    let clear = |a: (i64, i64), b: (i64, i64)| {
        let (p, q) = (centre(a), centre(b));
        (0..=1000).all(|k| {
            let t = k as f64 / 1000.0;
            let x = [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])];
            colliders.iter().all(|o| distance_to_rect(x, o) >= 0.2125)
        })
    };
    let start = ((scene.start().x / c) as i64, (scene.start().y / c) as i64);
    let goal = ((scene.goal().x / c) as i64, (scene.goal().y / c) as i64);
    // Every allowed move, checked once.
    let mut allowed = Moves::new();
    for i in 0..n {
        for j in 0..n {
            for &(dx, dy) in &COMPASS {
                let to = (i + dx, j + dy);
                if (0..n).contains(&to.0) && (0..n).contains(&to.1) && clear((i, j), to) {
                    allowed.insert(((i, j), to));
                }
            }
        }
    }
    // Sequences of length `depth`: depth-first over all of them, no visited set.
    fn walk(at: (i64, i64), depth: usize, goal: (i64, i64), allowed: &Moves) -> bool {
        if depth == 0 {
            return at == goal;
        }
        COMPASS.iter().any(|&(dx, dy)| {
            let to = (at.0 + dx, at.1 + dy);
            allowed.contains(&(at, to)) && walk(to, depth - 1, goal, allowed)
        })
    }
    (0..=max).find(|&d| walk(start, d, goal, &allowed))
}

#[test]
fn optimal_moves_match_a_brute_force_search_on_small_scenes() {
    let scenes = [
        small_scene(
            2.5,
            vec![Obstacle::axis_aligned([1.0, 1.25], [2.0, 0.1])],
            [1.25, 2.25],
        ),
        small_scene(
            2.5,
            vec![Obstacle::axis_aligned([1.25, 1.0], [0.1, 2.0])],
            [2.25, 0.75],
        ),
        small_scene(
            3.0,
            vec![
                Obstacle::axis_aligned([1.25, 1.75], [2.5, 0.1]),
                Obstacle::axis_aligned([2.25, 0.5], [0.1, 1.0]),
            ],
            [0.75, 2.25],
        ),
        small_scene(
            2.0,
            vec![Obstacle::axis_aligned([1.25, 1.0], [0.1, 2.0])],
            [1.75, 0.75],
        ),
    ];
    let mut reachable = 0;
    for (k, scene) in scenes.iter().enumerate() {
        let task = GridTask::new(scene.clone(), GridTaskConfig::default()).unwrap();
        let expected = brute_force(scene, 10);
        assert_eq!(task.optimal_moves(), expected, "scene {k}");
        reachable += usize::from(expected.is_some());
    }
    // The last scene's wall seals the goal's column off: no route.
    assert_eq!(reachable, scenes.len() - 1, "reachable scenes");
}

#[test]
fn the_fine_scenes_have_routes_in_both_goal_regions() {
    for (fine, coarse) in [
        ("maze4x4-fine", "maze4x4"),
        ("scatter6x6-fine", "scatter6x6"),
    ] {
        for region in [GoalRegion::Radius, GoalRegion::Cell] {
            let n = grid(fine, |c| c.goal_region = region).optimal_moves();
            let m = grid(coarse, |c| c.goal_region = region).optimal_moves();
            // Half the cell size: about twice the moves.
            let (n, m) = (n.unwrap(), m.unwrap());
            assert!(n > m && n <= 3 * m, "{fine} {region:?}: {n} against {m}");
        }
    }
}
