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
