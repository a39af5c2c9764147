//! Sizes that would exhaust memory are refused, before anything is allocated, with an
//! `InvalidParameter` naming the parameter, the value and the limit.

use ibsr_core::evaluate::{Policy, evaluate};
use ibsr_core::gridworld::GridWorld;
use ibsr_core::train::{
    GoalMode, MAX_BATCH_RECORDED_STEPS, MAX_RECORDED_STEPS, MAX_RUNS, MAX_THREADS, TrainConfig,
    run_many, run_range_with_progress, train,
};
use ibsr_core::{Agent, AgentConfig, Env, Error};

fn grid() -> GridWorld {
    GridWorld::parse("S..\n..G").unwrap()
}

fn agent() -> Agent {
    let env = grid();
    Agent::new(&AgentConfig::tosl_ibsr(), env.state_space(), 9, 3).unwrap()
}

/// The parameter name, value and expectation of an `InvalidParameter`.
fn invalid(err: Error) -> (&'static str, String, &'static str) {
    match err {
        Error::InvalidParameter {
            name,
            value,
            expected,
        } => (name, value, expected),
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}

fn eval(episodes: usize, steps: usize) -> Result<Vec<ibsr_core::Episode>, Error> {
    evaluate(&mut grid(), &agent(), episodes, steps, 1, Policy::Agent)
}

#[test]
fn evaluate_needs_at_least_one_episode_and_one_step() {
    assert_eq!(invalid(eval(0, 10).unwrap_err()).0, "episodes");
    assert_eq!(invalid(eval(3, 0).unwrap_err()).0, "steps");
    // The smallest valid request works: one episode of one step from the start.
    let one = eval(1, 1).unwrap();
    assert_eq!(one.len(), 1);
    assert_eq!(one[0].steps, 1);
    assert_eq!(one[0].positions.len(), 2);
}

#[test]
fn evaluate_refuses_more_recorded_steps_than_the_limit() {
    // 2^40 episodes of one step would be 2^40 episode records: refused at once.
    let (name, value, expected) = invalid(eval(1 << 40, 1).unwrap_err());
    assert_eq!(name, "episodes × steps");
    assert_eq!(value, format!("{} × 1", 1u64 << 40));
    assert!(
        expected.contains(&MAX_RECORDED_STEPS.to_string()),
        "{expected}"
    );
    // An overflowing product too.
    assert_eq!(
        invalid(eval(usize::MAX, 2).unwrap_err()).0,
        "episodes × steps"
    );
}

#[test]
fn train_configurations_are_bounded_at_the_limit_exactly() {
    let latch = GoalMode::Latch { steps: 5 };
    // At the limit: accepted (validation only; nothing is allocated by it).
    TrainConfig::new(MAX_RECORDED_STEPS / 8, 8, latch).unwrap();
    TrainConfig::new(1, MAX_RECORDED_STEPS, latch).unwrap();
    // One step more: refused, naming the product and the limit.
    let (name, value, expected) =
        invalid(TrainConfig::new(MAX_RECORDED_STEPS / 8 + 1, 8, latch).unwrap_err());
    assert_eq!(name, "episodes × steps_per_episode");
    assert_eq!(value, format!("{} × 8", MAX_RECORDED_STEPS / 8 + 1));
    assert!(expected.contains("268435456"), "{expected}");
    assert_eq!(
        invalid(TrainConfig::new(2, usize::MAX / 2 + 1, latch).unwrap_err()).0,
        "episodes × steps_per_episode"
    );
    assert_eq!(
        invalid(TrainConfig::new(0, 8, latch).unwrap_err()).0,
        "episodes"
    );
    assert_eq!(
        invalid(TrainConfig::new(8, 0, latch).unwrap_err()).0,
        "steps_per_episode"
    );
}

fn small_config() -> TrainConfig {
    TrainConfig {
        episodes: 2,
        steps_per_episode: 5,
        measure_time: false,
        ..TrainConfig::paper()
    }
}

#[test]
fn the_number_of_threads_is_bounded() {
    let env = |_| Ok(grid());
    let agent = AgentConfig::tosl_ibsr();
    // A million threads would exhaust the thread limit as the pool starts (it is capped at
    // the number of runs, which may be a million too): refused before the pool exists.
    let (name, value, expected) =
        invalid(run_many(4, 1, 1 << 20, env, &agent, &small_config()).unwrap_err());
    assert_eq!((name, value.as_str()), ("threads", "1048576"));
    assert!(expected.contains(&MAX_THREADS.to_string()), "{expected}");
    let (name, value, _) =
        invalid(run_many(2, 1, MAX_THREADS + 1, env, &agent, &small_config()).unwrap_err());
    assert_eq!((name, value), ("threads", (MAX_THREADS + 1).to_string()));
    // At the limit the batch runs (on as many threads as it has runs).
    let records = run_many(2, 1, MAX_THREADS, env, &agent, &small_config()).unwrap();
    assert_eq!(records.len(), 2);
}

#[test]
fn the_number_of_runs_is_bounded() {
    let env = |_| Ok(grid());
    let agent = AgentConfig::tosl_ibsr();
    // A billion runs: refused at once, before any run or record.
    let (name, value, expected) =
        invalid(run_many(1_000_000_000, 1, 1, env, &agent, &small_config()).unwrap_err());
    assert_eq!((name, value.as_str()), ("n_runs", "1000000000"));
    assert!(expected.contains(&MAX_RUNS.to_string()), "{expected}");
    let over = MAX_RUNS + 1;
    let (name, _, _) = invalid(
        run_range_with_progress(7..7 + over, 1, 1, env, &agent, &small_config(), &|_| {})
            .unwrap_err(),
    );
    assert_eq!(name, "n_runs");
    // Runs that together record too much: 1000 runs are fine by count, but not when each
    // records more than a thousandth of MAX_BATCH_RECORDED_STEPS.
    let per_run = MAX_BATCH_RECORDED_STEPS / 1000 + 1;
    let big = TrainConfig {
        episodes: 1,
        steps_per_episode: per_run,
        ..small_config()
    };
    let (name, value, expected) = invalid(run_many(1000, 1, 1, env, &agent, &big).unwrap_err());
    assert_eq!(name, "n_runs");
    assert_eq!(value, format!("1000 (× {per_run} steps per run)"));
    assert!(
        expected.contains(&MAX_BATCH_RECORDED_STEPS.to_string()),
        "{expected}"
    );
    // Small batches still run.
    assert_eq!(
        run_many(1, 1, 1, env, &agent, &small_config())
            .unwrap()
            .len(),
        1
    );
    assert!(
        run_many(0, 1, 1, env, &agent, &small_config())
            .unwrap()
            .is_empty()
    );
}

/// The records grow with the episodes actually run: a run's record holds exactly its steps.
#[test]
fn records_hold_exactly_the_steps_of_the_run() {
    let mut env = grid();
    let mut agent = agent();
    let config = TrainConfig {
        episodes: 3,
        steps_per_episode: 7,
        goal_mode: GoalMode::Restart,
        ..small_config()
    };
    let record = train(&mut env, &mut agent, &config, 5).unwrap();
    assert_eq!(record.rewards.len(), 21);
    assert_eq!(record.average_reward.len(), 21);
    assert_eq!(record.episode_stats.len(), 3);
}
