//! Scene sizes are bounded before anything is built for them: the obstacle limit and the
//! crowding limit (pairs of obstacles whose bounding boxes overlap, which rapier's broad
//! phase keeps in memory), checked against closed-form pair counts.

use ibsr_sim::scene::{MAX_CROWDED_PAIRS, MAX_OBSTACLES};
use ibsr_sim::{Obstacle, PhysicsConfig, Scene, SceneParts, SimError, World};

/// The maze with its obstacles replaced by `obstacles`.
fn maze_with(obstacles: Vec<Obstacle>) -> SceneParts {
    let mut parts = Scene::builtin("maze4x4").unwrap().into_parts();
    parts.obstacles = obstacles;
    parts
}

fn assert_obstacles_error(result: Result<impl std::fmt::Debug, SimError>, limit: usize) {
    match result {
        Err(SimError::InvalidField { field, message, .. }) => {
            assert_eq!(field, "obstacles");
            assert!(message.contains(&limit.to_string()), "{message}");
        }
        other => panic!("expected an `obstacles` error, got {other:?}"),
    }
}

/// `n` copies of one 0.2 m square at (2.5, 2.5): every two of them overlap.
fn stacked(n: usize) -> Vec<Obstacle> {
    vec![Obstacle::axis_aligned([2.5, 2.5], [0.2, 0.2]); n]
}

/// The largest `n` with `n (n - 1) / 2 <= limit`.
fn most_stacked_within(limit: usize) -> usize {
    let mut n = 1;
    while (n + 1) * n / 2 <= limit {
        n += 1;
    }
    n
}

#[test]
fn stacked_obstacles_are_rejected_exactly_past_the_pair_limit() {
    let n = most_stacked_within(MAX_CROWDED_PAIRS);
    assert!(n * (n - 1) / 2 <= MAX_CROWDED_PAIRS && (n + 1) * n / 2 > MAX_CROWDED_PAIRS);
    assert!(Scene::new(maze_with(stacked(n)), "at the limit").is_ok());
    let started = std::time::Instant::now();
    assert_obstacles_error(
        Scene::new(maze_with(stacked(n + 1)), "past the limit"),
        MAX_CROWDED_PAIRS,
    );
    // Tens of thousands stacked: refused as fast (the count stops at the limit).
    assert_obstacles_error(
        Scene::new(maze_with(stacked(50_000)), "tens of thousands"),
        MAX_CROWDED_PAIRS,
    );
    assert!(started.elapsed().as_secs_f64() < 10.0);
}

#[test]
fn the_world_counts_pairs_within_rapiers_contact_margins() {
    // 54 x 54 squares of 0.1 mm, 0.1 mm apart: disjoint (the scene is valid), but all within
    // a few centimetres of each other, inside the margins rapier pairs colliders by, so the
    // world would hold 2916 * 2915 / 2 > MAX_CROWDED_PAIRS pairs.
    let side = 54;
    assert!(side * side * (side * side - 1) / 2 > MAX_CROWDED_PAIRS);
    let obstacles = (0..side * side)
        .map(|k| {
            let (i, j) = ((k % side) as f64, (k / side) as f64);
            Obstacle::axis_aligned([2.5 + 2e-4 * i, 2.5 + 2e-4 * j], [1e-4, 1e-4])
        })
        .collect();
    let scene = Scene::new(maze_with(obstacles), "dust").unwrap();
    assert_obstacles_error(
        World::new(&scene, &PhysicsConfig::default()),
        MAX_CROWDED_PAIRS,
    );
}

#[test]
fn spread_out_obstacles_are_not_crowded_however_many() {
    // A 300 x 300 lattice of 5 cm squares 0.5 m apart in a 150 m area: 90 000 obstacles, no
    // two within reach of each other.
    let mut parts = maze_with(Vec::new());
    (parts.width, parts.height) = (150.0, 150.0);
    parts.goal.x = 149.0;
    parts.goal.y = 149.0;
    parts.obstacles = (0..300 * 300)
        .map(|k| {
            let (i, j) = ((k % 300) as f64, (k / 300) as f64);
            Obstacle::axis_aligned([2.25 + 0.49 * i, 2.25 + 0.49 * j], [0.05, 0.05])
        })
        .collect();
    assert!(Scene::new(parts, "lattice").is_ok());
}

#[test]
fn more_obstacles_than_the_limit_are_rejected() {
    let tiny = |k: usize| {
        let (i, j) = ((k % 2000) as f64, (k / 2000) as f64);
        Obstacle::axis_aligned([2.0 + 1e-3 * i, 2.0 + 1e-3 * j], [1e-5, 1e-5])
    };
    let e = Scene::new(
        maze_with((0..=MAX_OBSTACLES).map(tiny).collect()),
        "too many",
    );
    assert_obstacles_error(e, MAX_OBSTACLES);
}
