//! Cancellation of training runs (docs/design.md §9): a set cancel flag stops a run at its
//! next step and a batch before its next run; a flag that is never set changes nothing.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use ibsr_core::gridworld::GridWorld;
use ibsr_core::train::{
    GoalMode, TrainConfig, run_range_cancellable, run_range_with_progress, train, train_cancellable,
};
use ibsr_core::{Agent, AgentConfig, Env, Error, Result, StateSpace, Transition};

const MAP: &str = "S.....\n......\n.....G";

/// A grid world that counts its steps and sets `cancel` when it has taken `cancel_at`.
struct Tripwire<'a> {
    world: GridWorld,
    steps: usize,
    cancel_at: usize,
    cancel: &'a AtomicBool,
}

impl Env for Tripwire<'_> {
    fn state_space(&self) -> &StateSpace {
        self.world.state_space()
    }
    fn n_actions(&self) -> usize {
        self.world.n_actions()
    }
    fn reset(&mut self, seed: u64) -> Result<usize> {
        self.world.reset(seed)
    }
    fn step(&mut self, action: usize) -> Result<Transition> {
        self.steps += 1;
        if self.steps == self.cancel_at {
            self.cancel.store(true, Ordering::Relaxed);
        }
        self.world.step(action)
    }
    fn heuristic(&self, out: &mut [f64]) {
        self.world.heuristic(out)
    }
    fn position(&self) -> [f64; 2] {
        self.world.position()
    }
}

fn config() -> TrainConfig {
    TrainConfig {
        episodes: 3,
        steps_per_episode: 100,
        goal_mode: GoalMode::Continue,
        record_trajectory: false,
        measure_time: false,
        trap_steps: 20,
    }
}

#[test]
fn a_flag_set_mid_run_stops_the_run_at_the_next_step() {
    let cancel = AtomicBool::new(false);
    let mut env = Tripwire {
        world: GridWorld::parse(MAP).unwrap(),
        steps: 0,
        cancel_at: 150, // in the second episode
        cancel: &cancel,
    };
    let mut agent = Agent::new(&AgentConfig::tosl_ibsr(), env.state_space(), 9, 1).unwrap();
    let result = train_cancellable(&mut env, &mut agent, &config(), 5, &cancel);
    assert!(matches!(result, Err(Error::Cancelled)), "{result:?}");
    // The step that set the flag is the last one taken (goal mode `continue` never latches).
    assert_eq!(env.steps, 150);
}

#[test]
fn a_flag_never_set_gives_the_record_of_train() {
    let cancel = AtomicBool::new(false);
    let agent_config = AgentConfig::tosl_ibsr();
    let run = |cancellable: bool| {
        let mut env = GridWorld::parse(MAP).unwrap();
        let mut agent = Agent::new(&agent_config, env.state_space(), 9, 3).unwrap();
        if cancellable {
            train_cancellable(&mut env, &mut agent, &config(), 11, &cancel).unwrap()
        } else {
            train(&mut env, &mut agent, &config(), 11).unwrap()
        }
    };
    assert_eq!(run(true), run(false));
    assert_eq!(run(true).rewards.len(), 300);
}

#[test]
fn a_set_flag_skips_every_run_of_a_batch() {
    let built = AtomicUsize::new(0);
    let make_env = |_run: usize| {
        built.fetch_add(1, Ordering::Relaxed);
        GridWorld::parse(MAP)
    };
    let cancel = AtomicBool::new(true);
    let result = run_range_cancellable(
        0..6,
        7,
        2,
        make_env,
        &AgentConfig::q_sr(),
        &config(),
        &|_| {},
        &cancel,
    );
    assert!(matches!(result, Err(Error::Cancelled)), "{result:?}");
    assert_eq!(
        built.into_inner(),
        0,
        "no environment is built once cancelled"
    );
}

#[test]
fn an_unset_flag_gives_the_records_of_run_range_with_progress() {
    let make_env = |_run: usize| GridWorld::parse(MAP);
    let agent = AgentConfig::tosl_qbiassr();
    let cancel = AtomicBool::new(false);
    let plain = run_range_with_progress(2..5, 9, 2, make_env, &agent, &config(), &|_| {}).unwrap();
    let cancellable =
        run_range_cancellable(2..5, 9, 2, make_env, &agent, &config(), &|_| {}, &cancel).unwrap();
    assert_eq!(plain, cancellable);
}

/// Regression: a cancelled batch threw away the runs it had finished (a study interrupted by
/// Ctrl-C lost every finished run of the chunk it was running). `run_range_interruptible`
/// returns them, each equal to its record in an uncancelled batch, and reports exactly them.
#[test]
fn issue_a_cancelled_batch_returned_none_of_its_finished_runs() {
    let cancel = AtomicBool::new(false);
    // Run 6 (the fifth of 2..9) sets the flag at its 40th step: on one thread, runs 2..6
    // have finished, run 6 stops there and runs 7 and 8 are skipped.
    let make_env = |run: usize| {
        Ok(Tripwire {
            world: GridWorld::parse(MAP)?,
            steps: 0,
            cancel_at: if run == 6 { 40 } else { usize::MAX },
            cancel: &cancel,
        })
    };
    let agent = AgentConfig::tosl_ibsr();
    let reported = AtomicUsize::new(0);
    let outcome = ibsr_core::train::run_range_interruptible(
        2..9,
        13,
        1,
        make_env,
        &agent,
        &config(),
        &|n| reported.store(n, Ordering::Relaxed),
        &cancel,
    )
    .unwrap();
    assert!(outcome.cancelled);
    let indices: Vec<usize> = outcome.finished.iter().map(|(i, _)| *i).collect();
    assert_eq!(indices, [2, 3, 4, 5]);
    assert_eq!(reported.into_inner(), 4, "only finished runs are reported");
    // Each kept record is the one an uncancelled batch gives (plain grid worlds: the
    // tripwire only counts steps).
    let plain = |run: usize| {
        let _ = run;
        GridWorld::parse(MAP)
    };
    let all = run_range_with_progress(2..9, 13, 2, plain, &agent, &config(), &|_| {}).unwrap();
    for (i, record) in &outcome.finished {
        assert_eq!(record, &all[i - 2], "run {i}");
    }
    // The wrapper keeps its contract: a cancelled batch is an error.
    cancel.store(true, Ordering::Relaxed);
    let wrapped = run_range_cancellable(2..9, 13, 1, make_env, &agent, &config(), &|_| {}, &cancel);
    assert!(matches!(wrapped, Err(Error::Cancelled)));
}

#[test]
fn an_uncancelled_interruptible_batch_returns_every_run_in_order() {
    let make_env = |_run: usize| GridWorld::parse(MAP);
    let agent = AgentConfig::q_sr();
    let cancel = AtomicBool::new(false);
    let outcome = ibsr_core::train::run_range_interruptible(
        4..8,
        3,
        3,
        make_env,
        &agent,
        &config(),
        &|_| {},
        &cancel,
    )
    .unwrap();
    let plain = run_range_with_progress(4..8, 3, 1, make_env, &agent, &config(), &|_| {}).unwrap();
    assert!(!outcome.cancelled);
    assert_eq!(outcome.finished, (4..8).zip(plain).collect::<Vec<_>>());
}
