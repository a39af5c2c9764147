//! Updates that would make a Q value non-finite or larger than `MAX_ABS_Q` are rejected with
//! an error naming the reward, and the learner is left exactly as it was.

use ibsr_core::learner::MAX_ABS_Q;
use ibsr_core::{Error, QLearning, Step, TraceMode, TrueOnlineSarsa};

fn step(state: usize, action: usize, reward: f64, next_state: usize, terminal: bool) -> Step {
    Step {
        state,
        action,
        reward,
        next_state,
        next_action: 0,
        terminal,
    }
}

fn assert_rejected_reward(result: Result<(), Error>, reward: f64) {
    match result {
        Err(Error::InvalidParameter {
            name,
            value,
            expected,
        }) => {
            assert_eq!(name, "reward");
            assert_eq!(value, reward.to_string());
            assert!(expected.contains("MAX_ABS_Q"), "{expected}");
        }
        other => panic!("expected the reward to be rejected, got {other:?}"),
    }
}

#[test]
fn the_limit_is_two_to_the_992() {
    assert_eq!(MAX_ABS_Q, 2f64.powi(992));
    // Room for sums of 2^28 entries and for differences of two values.
    assert!((MAX_ABS_Q * 2f64.powi(28) * 2.0).is_finite());
}

#[test]
fn q_learning_rejects_a_reward_of_1e308() {
    let mut learner = QLearning::new(2, 2, 1.0, 0.9).unwrap();
    learner.update(&step(0, 1, 5.0, 1, false)).unwrap();
    let before = learner.clone();
    assert_rejected_reward(learner.update(&step(0, 1, 1e308, 1, true)), 1e308);
    assert_eq!(learner, before);
    assert_eq!(learner.q(), &[0.0, 5.0, 0.0, 0.0]);
    // With α = 1 the new value is the target: the limit itself is accepted, one ulp above
    // it is not.
    learner.update(&step(1, 0, MAX_ABS_Q, 0, true)).unwrap();
    assert_eq!(learner.q()[2], MAX_ABS_Q);
    let above = f64::from_bits(MAX_ABS_Q.to_bits() + 1);
    assert_rejected_reward(learner.update(&step(1, 1, above, 0, true)), above);
    assert_eq!(learner.q()[3], 0.0);
}

#[test]
fn true_online_sarsa_rejects_a_reward_of_1e308_and_keeps_its_traces() {
    for mode in [TraceMode::Exact, TraceMode::REFERENCE] {
        let mut learner = TrueOnlineSarsa::new(3, 2, 0.5, 0.9, 0.9)
            .unwrap()
            .with_trace_mode(mode)
            .unwrap();
        learner.update(&step(0, 0, 1.0, 1, false)).unwrap();
        learner.update(&step(1, 1, 2.0, 2, false)).unwrap();
        let before = learner.clone();
        assert_rejected_reward(learner.update(&step(2, 0, 1e308, 0, false)), 1e308);
        assert_eq!(learner, before);
        assert_eq!(learner.q_old(), before.q_old());
        assert_eq!(learner.trace(0, 0), before.trace(0, 0));
        assert_eq!(learner.trace(2, 0), 0.0);
        assert_eq!(learner.n_active_traces(), 2);
        // Infinite intermediate results are rejected the same way (r − Q overflows).
        assert_rejected_reward(learner.update(&step(2, 0, f64::MAX, 0, true)), f64::MAX);
        assert_eq!(learner, before);
        // The learner goes on learning afterwards, exactly as if nothing had happened.
        let mut twin = before.clone();
        learner.update(&step(2, 0, 3.0, 0, true)).unwrap();
        twin.update(&step(2, 0, 3.0, 0, true)).unwrap();
        assert_eq!(learner.q(), twin.q());
    }
}

/// Rewards that grow geometrically: each update is accepted until the first that would
/// cross the limit; every value stays finite and within it.
#[test]
fn growing_rewards_stop_at_the_limit_with_every_value_finite() {
    let mut learner = TrueOnlineSarsa::new(4, 1, 0.5, 1.0, 1.0).unwrap();
    let mut reward = 1.0;
    let mut rejected = None;
    for t in 0..2000 {
        let s = t % 4;
        let result = learner.update(&step(s, 0, reward, (s + 1) % 4, false));
        if result.is_err() {
            assert_rejected_reward(result, reward);
            rejected = Some(t);
            break;
        }
        assert!(learner.q().iter().all(|v| v.abs() <= MAX_ABS_Q));
        reward *= 2.0;
    }
    let t = rejected.expect("a reward of 2^2000 was accepted");
    // The rewards reach the limit's order of magnitude (2^992) before the rejection.
    assert!((985..=993).contains(&t), "rejected at step {t}");
}

/// Near the limit the O(1) bound no longer proves an update safe, and every traced entry is
/// checked: a valid update passes, one that would push an *other* traced entry (not the
/// visited one) beyond the limit is refused.
#[test]
fn near_the_limit_every_traced_entry_is_checked() {
    // Entry (1, 0) starts at 0.75 of the limit, visited first with reward 0: with α = 0.5
    // it becomes 0.375 · MAX_ABS_Q and keeps trace 1 (γ = λ = 1).
    let start = || {
        let mut q0 = vec![0.0; 3];
        q0[1] = 0.75 * MAX_ABS_Q;
        let mut learner = TrueOnlineSarsa::new(3, 1, 0.5, 1.0, 1.0)
            .unwrap()
            .with_q0(q0)
            .unwrap();
        learner.update(&step(1, 0, 0.0, 2, false)).unwrap();
        assert_eq!(learner.q()[1], 0.375 * MAX_ABS_Q);
        assert_eq!(learner.trace(1, 0), 1.0);
        learner
    };
    // Then state 2 with reward R: rate = α R, so entry 1 gains R / 2 and entry 2 becomes
    // R / 2 (its own dutch trace is 1, its correction α (0 − Q_old) is 0).
    let mut ok = start();
    ok.update(&step(2, 0, MAX_ABS_Q, 0, true)).unwrap();
    assert_eq!(ok.q()[1], 0.875 * MAX_ABS_Q);
    assert_eq!(ok.q()[2], 0.5 * MAX_ABS_Q);
    // R = 1.5 · limit: entry 2 would be 0.75 · limit (fine), entry 1 1.125 · limit (not).
    let mut refused = start();
    let before = refused.clone();
    assert_rejected_reward(
        refused.update(&step(2, 0, 1.5 * MAX_ABS_Q, 0, true)),
        1.5 * MAX_ABS_Q,
    );
    assert_eq!(refused, before);
}

#[test]
fn initial_tables_beyond_the_limit_are_refused() {
    let learner = TrueOnlineSarsa::new(1, 2, 0.5, 0.9, 0.9).unwrap();
    for bad in [f64::MAX, -2.0 * MAX_ABS_Q, f64::INFINITY, f64::NAN] {
        match learner.clone().with_q0(vec![0.0, bad]) {
            Err(Error::InvalidParameter { name, .. }) => assert_eq!(name, "q0"),
            other => panic!("{bad}: {other:?}"),
        }
    }
    assert!(learner.with_q0(vec![-MAX_ABS_Q, MAX_ABS_Q]).is_ok());
}

/// Through an agent (Q-bias marginal sums, LRLE window): the same rejection, nothing changed.
#[test]
fn agents_reject_the_update_and_stay_unchanged() {
    use ibsr_core::{Agent, AgentConfig, StateSpace};
    let space = StateSpace::new(vec![40, 2]).unwrap();
    let config = AgentConfig::tosl_qbiassr()
        .with_overrides_json(r#"{"bias_naive_max_size": 0}"#)
        .unwrap();
    for config in [config, AgentConfig::tosl_ibsr(), AgentConfig::q_sr()] {
        let mut agent = Agent::new(&config, &space, 9, 4).unwrap();
        let h = [0.0; 9];
        let a = agent.act(0, &h).unwrap();
        let a2 = agent.act(1, &h).unwrap();
        let ok = Step {
            next_action: a2,
            ..step(0, a, 1.0, 1, false)
        };
        agent.learn(&ok).unwrap();
        let before = agent.clone();
        let huge = Step {
            reward: 1e308,
            ..ok
        };
        assert_rejected_reward(agent.learn(&huge), 1e308);
        assert_eq!(agent, before, "{}", config.name);
        assert!(agent.q().iter().all(|v| v.is_finite()));
    }
}
