//! criterion group `sim`, bench `mcl_update`: one step of Monte Carlo localisation in the
//! maze (docs/design.md §11, issue 9): 500 particles, the motion update from a 5 cm odometry
//! increment, the likelihood-field weighting of 16 real sonar readings, and a low-variance
//! resampling (forced every step here: `resample_threshold = 1`). The robot drives a loop
//! of precomputed steps (readings from the exact sonar cones at the true poses).
//! `mcl_update_free_space`: the same with the readings at the range weighed too
//! (`free_space = 0.5`; about half the maze corridor's 16 cones are silent).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use ibsr_core::Rng;
use ibsr_sim::sonar::{SonarTarget, ring_readings};
use ibsr_sim::{Mcl, MclConfig, Pose, Scene};

fn mcl_update(c: &mut Criterion) {
    let mut g = c.benchmark_group("sim");
    let config = MclConfig {
        resample_threshold: 1.0,
        ..MclConfig::default()
    };
    bench_filter(&mut g, "mcl_update", config);
    let free_space = MclConfig {
        free_space: 0.5,
        ..config
    };
    bench_filter(&mut g, "mcl_update_free_space", free_space);
    g.finish();
}

fn bench_filter(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    config: MclConfig,
) {
    let maze = Scene::builtin("maze4x4").unwrap();
    let map = maze.colliders();
    let targets: Vec<SonarTarget> = map.iter().map(SonarTarget::new).collect();
    // Along the start corridor and back: 5 cm steps east, then west.
    let mut steps: Vec<(Pose, [f64; 16])> = Vec::new();
    for k in (0..30).chain((0..30).rev()) {
        let pose = Pose::new(0.6 + 0.05 * k as f64, 0.6, 0.0);
        let mut readings = [0.0; 16];
        ring_readings(pose, &targets, &mut readings);
        steps.push((pose, readings));
    }
    let mut rng = Rng::new(1);
    let mut mcl = Mcl::new(
        &map,
        maze.width(),
        maze.height(),
        config,
        Some(steps[0].0),
        &mut rng,
    )
    .unwrap();
    let mut k = 0usize;
    g.bench_function(name, |b| {
        b.iter(|| {
            let prev = steps[k % steps.len()].0;
            k += 1;
            let (next, readings) = &steps[k % steps.len()];
            mcl.predict(prev, *next, &mut rng);
            mcl.update(black_box(readings), &mut rng);
            black_box(mcl.particles()[0])
        })
    });
}

criterion_group!(benches, mcl_update);
criterion_main!(benches);
