//! How much of an experiment on the 4000 × 4000 ROS office map (`ibsr_benches::office_map`)
//! is setup: a run pool of grid-task runs of TOSL-iBSR, exactly as `run_experiment` runs
//! them (one task per run from one shared `TaskSpec`), with the time spent building tasks
//! and resetting them (the world rebuilt at every episode) summed over all runs.
//!
//! ```text
//! cargo run --release -p ibsr-benches --example experiment_setup -- RUNS EPISODES STEPS THREADS
//! ```
//! (defaults: 128 runs of 2 episodes × 200 steps on 1 thread). With one thread the setup
//! share is exact: setup time / wall time.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use ibsr_core::{AgentConfig, Env, GoalMode, StateSpace, TrainConfig, Transition};
use ibsr_sim::{AnyTask, TaskKind, TaskSpec};

/// Nanoseconds spent building tasks and resetting them, over every run.
static BUILD_NS: AtomicU64 = AtomicU64::new(0);
static RESET_NS: AtomicU64 = AtomicU64::new(0);

fn add_since(counter: &AtomicU64, t: Instant) {
    counter.fetch_add(t.elapsed().as_nanos() as u64, Ordering::Relaxed);
}

/// A task whose resets are timed.
struct TimedResets(AnyTask);

impl Env for TimedResets {
    fn state_space(&self) -> &StateSpace {
        self.0.state_space()
    }
    fn n_actions(&self) -> usize {
        self.0.n_actions()
    }
    fn reset(&mut self, seed: u64) -> ibsr_core::Result<usize> {
        let t = Instant::now();
        let s = self.0.reset(seed);
        add_since(&RESET_NS, t);
        s
    }
    fn step(&mut self, action: usize) -> ibsr_core::Result<Transition> {
        self.0.step(action)
    }
    fn heuristic(&self, out: &mut [f64]) {
        self.0.heuristic(out)
    }
    fn position(&self) -> [f64; 2] {
        self.0.position()
    }
}

fn main() {
    let arg = |k: usize, default: usize| {
        std::env::args()
            .nth(k)
            .map_or(default, |a| a.parse().expect("a whole number"))
    };
    let (runs, episodes, steps, threads) = (arg(1, 128), arg(2, 2), arg(3, 200), arg(4, 1));
    let dir = std::env::temp_dir().join(format!("ibsr_experiment_setup_{}", std::process::id()));
    let scene = ibsr_benches::office_map(&dir).expect("the office map");
    std::fs::remove_dir_all(&dir).expect("the map's temporary folder");
    println!(
        "office map: {} obstacles, {:?} cells; {runs} runs of {episodes} x {steps} steps, \
         {threads} thread(s)",
        scene.obstacles().len(),
        scene.grid_shape()
    );
    let spec = TaskSpec::new(TaskKind::Grid, scene, None);
    let config = TrainConfig::new(episodes, steps, GoalMode::Latch { steps: 5 }).unwrap();
    let start = Instant::now();
    let records = ibsr_core::run_many(
        runs,
        1,
        threads,
        |_run| {
            let t = Instant::now();
            let task = spec
                .build()
                .map_err(|e| ibsr_core::Error::env(e.to_string()));
            add_since(&BUILD_NS, t);
            task.map(TimedResets)
        },
        &AgentConfig::default(),
        &config,
    )
    .expect("the runs");
    let wall = start.elapsed().as_secs_f64();
    let build = BUILD_NS.load(Ordering::Relaxed) as f64 * 1e-9;
    let reset = RESET_NS.load(Ordering::Relaxed) as f64 * 1e-9;
    let busy = wall * threads as f64;
    println!(
        "{} runs in {wall:.2} s wall; building tasks {build:.3} s ({:.2} %), resets {reset:.3} s \
         ({:.2} %), setup {:.2} % of {busy:.2} thread-seconds",
        records.len(),
        100.0 * build / busy,
        100.0 * reset / busy,
        100.0 * (build + reset) / busy
    );
}
