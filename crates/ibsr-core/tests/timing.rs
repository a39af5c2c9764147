//! A run's two clocks: CPU time counts the thread's work only, wall time everything.

use std::time::Duration;

use ibsr_core::clock::thread_cpu_time;
use ibsr_core::gridworld::GridWorld;
use ibsr_core::train::{GoalMode, TrainConfig, train};
use ibsr_core::{Agent, AgentConfig, Env, StateSpace, Transition};

/// A grid world whose every step also sleeps `nap`: wall time the thread does not spend on
/// the CPU.
struct Sleepy {
    inner: GridWorld,
    nap: Duration,
}

impl Env for Sleepy {
    fn state_space(&self) -> &StateSpace {
        self.inner.state_space()
    }
    fn n_actions(&self) -> usize {
        self.inner.n_actions()
    }
    fn reset(&mut self, seed: u64) -> ibsr_core::Result<usize> {
        self.inner.reset(seed)
    }
    fn step(&mut self, action: usize) -> ibsr_core::Result<Transition> {
        std::thread::sleep(self.nap);
        self.inner.step(action)
    }
    fn heuristic(&self, out: &mut [f64]) {
        self.inner.heuristic(out)
    }
    fn position(&self) -> [f64; 2] {
        self.inner.position()
    }
}

#[test]
fn sleeping_counts_as_wall_time_not_cpu_time() {
    let nap = Duration::from_millis(2);
    let mut env = Sleepy {
        inner: GridWorld::parse("S.........\n.........G").unwrap(),
        nap,
    };
    let mut agent = Agent::new(&AgentConfig::q_sr(), env.state_space(), 9, 1).unwrap();
    let config = TrainConfig::new(1, 50, GoalMode::Continue).unwrap();
    let timing = train(&mut env, &mut agent, &config, 2).unwrap().timing;
    assert_eq!(timing.steps, 50);
    let slept = (nap * 50).as_secs_f64();
    assert!(timing.wall_env_seconds >= slept, "{timing:?}");
    assert!(
        timing.wall_total_seconds >= timing.wall_env_seconds,
        "{timing:?}"
    );
    // Sleeping uses (almost) no CPU: far below the time slept.
    assert!(timing.env_seconds < 0.25 * slept, "{timing:?}");
    assert!(
        timing.total_seconds < timing.wall_total_seconds,
        "{timing:?}"
    );
}

/// Spins for `span` of wall time, so that the calling thread is on the CPU throughout.
fn spin_for(span: Duration) {
    let start = std::time::Instant::now();
    let mut x = 1u64;
    while start.elapsed() < span {
        x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
    }
}

#[test]
fn the_thread_clock_advances_with_work_only() {
    // Asleep while another thread of the process works: a process-wide CPU clock would
    // advance by about the other thread's 30 ms, the thread's own by (almost) nothing.
    let t0 = thread_cpu_time();
    let worker = std::thread::spawn(|| spin_for(Duration::from_millis(30)));
    std::thread::sleep(Duration::from_millis(30));
    worker.join().unwrap();
    let asleep = thread_cpu_time() - t0;
    assert!(asleep < Duration::from_millis(10), "{asleep:?}");

    // Busy for 30 ms of wall time: at least some of it on the CPU, and not more than the wall
    // time around it. The wall clock brackets both CPU readings, but the two clocks come from
    // different sources (the scheduler's clock and CLOCK_MONOTONIC, which NTP may slew by up
    // to 500 ppm), and a CI run once read 30.001086 ms of CPU time against a later, smaller
    // wall reading: the bound allows 1 % and 1 ms, far below a second thread's 30 ms.
    let wall = std::time::Instant::now();
    let t1 = thread_cpu_time();
    spin_for(Duration::from_millis(30));
    let busy = thread_cpu_time() - t1;
    let around = wall.elapsed();
    assert!(busy > Duration::from_millis(1), "{busy:?}");
    assert!(
        busy <= around + around / 100 + Duration::from_millis(1),
        "{busy:?} of CPU time in {around:?}"
    );
}
