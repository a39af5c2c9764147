//! criterion group `sim`, the cost of building a task (docs/design.md §8, issue 11 §8):
//!
//! - `build_task_office`: the first grid task of a fresh [`TaskSpec`] on a generated
//!   4000 × 4000 ROS office map (200 × 200 m, 400 × 400 cells, rooms, doors and 0.1 %
//!   speckle; `ibsr_benches::office_map`): its cells, static world and the task itself —
//!   what an experiment pays once (target ≤ 0.3 s);
//! - `build_task_1000_obstacles`: the same on a 1000 × 1000 m scene with 1000 sticks
//!   (2000 × 2000 cells; `ibsr_benches::thousand_obstacles`; target ≤ 0.1 s);
//! - `build_task_office_again` / `build_task_1000_obstacles_again`: every further task of
//!   the same spec (one per run), which shares the first one's static parts;
//! - `build_task_mcl_scatter` / `build_task_mcl_scatter_again`: the same for a grid task
//!   whose pose source is MCL (500 particles) in a generated 6 × 6 m scatter scene: the first
//!   task of a spec also builds the filter's map (its likelihood field at 2.5 cm and free
//!   cells), every further one shares it (before the map was shared, every task paid what
//!   the first one pays).

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use ibsr_sim::{Scene, TaskKind, TaskSpec};

fn build_task(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("ibsr_bench_office_{}", std::process::id()));
    let office = ibsr_benches::office_map(&dir).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let thousand = ibsr_benches::thousand_obstacles().unwrap();
    let mut g = c.benchmark_group("sim");
    g.sample_size(10).warm_up_time(Duration::from_millis(500));
    for (name, scene) in [("office", &office), ("1000_obstacles", &thousand)] {
        let fresh = |scene: &Scene| TaskSpec::new(TaskKind::Grid, scene.clone(), None);
        g.bench_function(format!("build_task_{name}"), |b| {
            b.iter_batched(
                || fresh(scene),
                |spec| black_box(spec.build().unwrap()),
                criterion::BatchSize::PerIteration,
            )
        });
        let spec = fresh(scene);
        spec.build().unwrap();
        g.bench_function(format!("build_task_{name}_again"), |b| {
            b.iter(|| black_box(spec.build().unwrap()))
        });
    }
    let options = ibsr_sim::GenerateOptions {
        seed: 7,
        ..Default::default()
    };
    let scatter = ibsr_sim::generate(&options).unwrap();
    let mcl = || {
        let params = serde_json::json!({"pose_source": "mcl"});
        TaskSpec::new(TaskKind::Grid, scatter.clone(), Some(params))
    };
    g.bench_function("build_task_mcl_scatter", |b| {
        b.iter_batched(
            mcl,
            |spec| black_box(spec.build().unwrap()),
            criterion::BatchSize::PerIteration,
        )
    });
    let spec = mcl();
    spec.build().unwrap();
    g.bench_function("build_task_mcl_scatter_again", |b| {
        b.iter(|| black_box(spec.build().unwrap()))
    });
    g.finish();
}

criterion_group!(build_task_group, build_task);
criterion_main!(build_task_group);
