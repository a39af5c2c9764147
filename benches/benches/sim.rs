//! criterion group `sim`: the cost of the simulator (docs/design.md §8, issue 4).
//!
//! - `physics_step`: one rapier sub-step of the maze4x4 world, the robot driving an arc;
//! - `physics_step_1_solver_iteration`: `physics_step` with `solver_iterations = 1` (not the
//!   default: it changes trajectories), what the solver's sub-steps cost;
//! - `physics_step_open`: the same sub-step with no wall in reach (the robot spinning on the
//!   spot in the middle of a free cell): the pipeline's fixed cost, without contacts;
//! - `sonar_ring`: all 16 exact sonar cones, robot at the maze's start;
//! - `agent_step_grid` / `agent_step_wheels`: one task step in maze4x4 (the controller's
//!   physics sub-steps, contacts, sonar and reward), actions from a fixed pseudo-random
//!   stream, the task reset every 3600 steps like an episode of the paper;
//! - `agent_step_wheels_50ms`: one `WheelsTask` step of 0.05 s (one physics sub-step, sonar,
//!   state, reward), the unit the vector env batches (docs/design.md §8, issue 12);
//! - `vec_step_wheels_50ms/N`: one `VecTask` batch step of N such tasks on rayon's pool
//!   (all cores), with the time limit of 3600 steps and autoreset;
//! - `agent_step_grid_dense`: the same grid step in a generated 20 × 20 m scatter scene of
//!   400 sticks and 10 movers (issue 9 §2), to compare with `agent_step_grid` (target:
//!   within 2×);
//! - `render_maze4x4`: one `rgb_array` frame (scene, robot, cones, trajectory).

use std::hint::black_box;

use criterion::measurement::WallTime;
use criterion::{BenchmarkGroup, Criterion, criterion_group, criterion_main};
use ibsr_core::{Env, Rng};
use ibsr_sim::generate::{GenerateOptions, SceneKind, generate};
use ibsr_sim::{
    GridTask, GridTaskConfig, PhysicsConfig, RenderOptions, Scene, StepBuffers, VecTask,
    WheelSpeeds, WheelsTask, WheelsTaskConfig, World,
};

fn actions(n: usize) -> Vec<usize> {
    let mut rng = Rng::new(7);
    (0..4096).map(|_| rng.below(n)).collect()
}

fn task_step(g: &mut BenchmarkGroup<'_, WallTime>, name: &str, env: &mut dyn Env) {
    let stream = actions(env.n_actions());
    env.reset(0).unwrap();
    let mut k = 0usize;
    g.bench_function(name, |b| {
        b.iter(|| {
            k += 1;
            if k.is_multiple_of(3600) {
                env.reset(k as u64).unwrap();
            }
            black_box(env.step(stream[k % stream.len()]).unwrap())
        })
    });
}

fn vec_step(g: &mut BenchmarkGroup<'_, WallTime>, n: usize, make: impl Fn() -> WheelsTask) {
    let mut batch = VecTask::build(n, Some(3600), |_| Ok::<_, ibsr_sim::SimError>(make())).unwrap();
    let k = batch.n_actions();
    let stream = actions(k);
    let (mut obs, mut heuristic) = (vec![0i64; n], vec![0.0; n * k]);
    let (mut rewards, mut term, mut trunc) = (vec![0.0; n], vec![false; n], vec![false; n]);
    batch.reset(0, &mut obs, &mut heuristic).unwrap();
    let mut row = vec![0usize; n];
    let mut t = 0usize;
    g.bench_function(format!("vec_step_wheels_50ms/{n}"), |b| {
        b.iter(|| {
            for (i, a) in row.iter_mut().enumerate() {
                *a = stream[(t * n + i) % stream.len()];
            }
            t += 1;
            let out = StepBuffers {
                observations: &mut obs,
                rewards: &mut rewards,
                terminated: &mut term,
                truncated: &mut trunc,
                heuristic: &mut heuristic,
            };
            batch.step(&row, out).unwrap();
            black_box(obs[0])
        })
    });
}

fn sim(c: &mut Criterion) {
    let maze = Scene::builtin("maze4x4").unwrap();
    let mut g = c.benchmark_group("sim");

    let mut world = World::new(&maze, &PhysicsConfig::default()).unwrap();
    // A 0.5 m-radius circle from the start: free driving with occasional wall contacts.
    g.bench_function("physics_step", |b| {
        b.iter(|| black_box(world.step(black_box(WheelSpeeds::new(2.0, 4.0)))))
    });

    // The same arc with one solver iteration instead of rapier's four: the cost of the
    // existing `solver_iterations` knob (it changes trajectories, so it is not the default).
    let one = PhysicsConfig {
        solver_iterations: 1,
        ..PhysicsConfig::default()
    };
    let mut world = World::new(&maze, &one).unwrap();
    g.bench_function("physics_step_1_solver_iteration", |b| {
        b.iter(|| black_box(world.step(black_box(WheelSpeeds::new(2.0, 4.0)))))
    });

    // The same sub-step with no wall within reach: the robot spins on the spot at (2.2, 2.4),
    // the most open point of maze4x4 (0.63 m from the nearest wall corner, beyond the body's
    // reach plus the prediction distance), so the solver has no contact to resolve and what
    // is left is the pipeline's fixed cost.
    let centre = ibsr_sim::Pose::new(2.2, 2.4, 0.0);
    let mut open = World::with_robot_at(&maze, &PhysicsConfig::default(), centre).unwrap();
    g.bench_function("physics_step_open", |b| {
        b.iter(|| black_box(open.step(black_box(WheelSpeeds::new(-2.0, 2.0)))))
    });

    let world = World::new(&maze, &PhysicsConfig::default()).unwrap();
    let mut readings = [0.0; 16];
    g.bench_function("sonar_ring", |b| {
        b.iter(|| {
            world.sonar(&mut readings);
            black_box(readings[0])
        })
    });

    let mut grid = GridTask::new(maze.clone(), GridTaskConfig::default()).unwrap();
    task_step(&mut g, "agent_step_grid", &mut grid);
    let dense = generate(&GenerateOptions {
        kind: SceneKind::Scatter,
        width: 20.0,
        height: 20.0,
        density: 0.5, // one stick per m²: 400
        seed: 42,
        movers: 10,
        ..GenerateOptions::default()
    })
    .unwrap();
    assert_eq!((dense.obstacles().len(), dense.movers().len()), (400, 10));
    let mut grid = GridTask::new(dense, GridTaskConfig::default()).unwrap();
    task_step(&mut g, "agent_step_grid_dense", &mut grid);
    let mut wheels = WheelsTask::new(maze.clone(), WheelsTaskConfig::default()).unwrap();
    task_step(&mut g, "agent_step_wheels", &mut wheels);

    let short = WheelsTaskConfig {
        step_duration: 0.05,
        ..WheelsTaskConfig::default()
    };
    let mut wheels = WheelsTask::new(maze.clone(), short.clone()).unwrap();
    task_step(&mut g, "agent_step_wheels_50ms", &mut wheels);
    for n in [16, 256] {
        vec_step(&mut g, n, || {
            WheelsTask::new(maze.clone(), short.clone()).unwrap()
        });
    }

    let mut grid = GridTask::new(maze, GridTaskConfig::default()).unwrap();
    grid.reset(0).unwrap();
    for a in actions(9).into_iter().take(40) {
        grid.step(a).unwrap();
    }
    let options = RenderOptions::default();
    g.bench_function("render_maze4x4", |b| {
        b.iter(|| {
            black_box(
                grid.render(&options)
                    .expect("the default options draw maze4x4"),
            )
        })
    });
    g.finish();
}

criterion_group!(sim_group, sim);
criterion_main!(sim_group);
