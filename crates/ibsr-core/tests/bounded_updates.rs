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

/// True online Sarsa(λ) over one-hot features with dense θ and e (van Seijen et al. 2016),
/// one step at a time, written here independently of the learner.
struct DenseSarsa {
    n_actions: usize,
    /// The largest magnitude the last update wrote: the visited entry takes the values
    /// `Q + rate · γλ e(x)` and `Q + rate · e'(x)` before its correction (the order in which
    /// the learner documents its writes), every other entry only its new value.
    largest_written: f64,
    alpha: f64,
    gamma: f64,
    lambda: f64,
    theta: Vec<f64>,
    e: Vec<f64>,
    q_old: f64,
}

impl DenseSarsa {
    /// The table after `st`, without changing `self`.
    fn next(&self, st: &Step) -> DenseSarsa {
        let (n, x) = (self.theta.len(), st.state * self.n_actions + st.action);
        let q = self.theta[x];
        let q_next = if st.terminal {
            0.0
        } else {
            self.theta[st.next_state * self.n_actions + st.next_action]
        };
        let delta = st.reward + self.gamma * q_next - q;
        let decay = self.gamma * self.lambda;
        let e_x = self.e[x];
        let mut e: Vec<f64> = self.e.iter().map(|v| decay * v).collect();
        e[x] += 1.0 - self.alpha * decay * e_x;
        let mut theta = self.theta.clone();
        for i in 0..n {
            theta[i] += self.alpha * (delta + q - self.q_old) * e[i];
        }
        let rate = self.alpha * (delta + q - self.q_old);
        let passed = [q + rate * (decay * e_x), q + rate * e[x]];
        theta[x] -= self.alpha * (q - self.q_old);
        let largest_written = theta
            .iter()
            .chain(&passed)
            .fold(0.0f64, |m, v| m.max(v.abs()));
        DenseSarsa {
            largest_written,
            theta,
            e,
            q_old: q_next,
            ..*self
        }
    }
}

/// Random streams mixing small rewards (which build long traces at little cost) with rewards
/// across the limit's order of magnitude (2^980 to 2^995, either sign), from tables with a
/// few entries near the limit: each update is accepted exactly when the dense reference's
/// writes stay within `MAX_ABS_Q`, and then agrees with it; a rejected update leaves the
/// learner unchanged. The O(1) bounds the learner keeps decide most of these updates, so an
/// underestimated bound shows as an accepted update that takes a value beyond the limit.
#[test]
fn updates_near_the_limit_are_accepted_exactly_when_the_reference_stays_within_it() {
    let mut rng = ibsr_core::Rng::new(992);
    let (mut accepted, mut rejected) = (0, 0);
    let unit = |rng: &mut ibsr_core::Rng| {
        if rng.uniform() < 0.3 {
            1.0
        } else {
            rng.uniform()
        }
    };
    for _ in 0..600 {
        let (n_states, n_actions) = (1 + rng.below(5), 1 + rng.below(3));
        let n = n_states * n_actions;
        let alpha = if rng.uniform() < 0.3 {
            0.1
        } else {
            rng.uniform()
        };
        let (gamma, lambda) = (0.5 + unit(&mut rng) / 2.0, unit(&mut rng));
        let q0: Vec<f64> = (0..n)
            .map(|_| {
                if rng.uniform() < 0.3 {
                    (rng.uniform() - 0.5) * 2.0 * MAX_ABS_Q
                } else {
                    0.0
                }
            })
            .collect();
        let mut learner = TrueOnlineSarsa::new(n_states, n_actions, alpha, gamma, lambda)
            .unwrap()
            .with_q0(q0.clone())
            .unwrap();
        let mut reference = DenseSarsa {
            n_actions,
            largest_written: 0.0,
            alpha,
            gamma,
            lambda,
            theta: q0,
            e: vec![0.0; n],
            q_old: 0.0,
        };
        let huge_share = rng.uniform();
        let (mut s, mut a) = (rng.below(n_states), rng.below(n_actions));
        for _ in 0..80 {
            let magnitude = if rng.uniform() < huge_share {
                2f64.powf(980.0 + 15.0 * rng.uniform())
            } else {
                rng.uniform()
            };
            let sign = if rng.uniform() < 0.5 { -1.0 } else { 1.0 };
            let st = Step {
                state: s,
                action: a,
                reward: sign * magnitude,
                next_state: rng.below(n_states),
                next_action: rng.below(n_actions),
                terminal: rng.uniform() < 0.1,
            };
            let candidate = reference.next(&st);
            let largest = candidate.largest_written;
            // Within rounding of the limit either answer is right: end this stream.
            if (largest / MAX_ABS_Q - 1.0).abs() < 1e-9 {
                break;
            }
            let before = learner.clone();
            match learner.update(&st) {
                Ok(()) => {
                    assert!(largest < MAX_ABS_Q, "accepted an update to {largest:e}");
                    let scale = MAX_ABS_Q;
                    for (got, want) in learner.q().iter().zip(&candidate.theta) {
                        assert!((got - want).abs() <= 1e-12 * scale, "{got:e} vs {want:e}");
                    }
                    reference = candidate;
                    (s, a) = (st.next_state, st.next_action);
                    accepted += 1;
                }
                Err(e) => {
                    assert!(largest > MAX_ABS_Q, "refused an update to {largest:e}: {e}");
                    assert_eq!(learner, before);
                    rejected += 1;
                }
            }
            // Terminal steps end the episode only sometimes: traces then outlive them.
            if st.terminal && rng.uniform() < 0.5 {
                learner.end_episode();
                reference.e.fill(0.0);
                reference.q_old = 0.0;
                (s, a) = (rng.below(n_states), rng.below(n_actions));
            }
        }
    }
    // Both outcomes are common, so both directions of the check are exercised.
    assert!(
        accepted > 5000 && rejected > 2000,
        "{accepted} accepted, {rejected} rejected"
    );
}

/// A long trace grows its entry ten times faster than the rate: the learner's O(1) bound on
/// |Q| must follow that growth, not the rate's. With α = 0.1 and γ = λ = 1, 40 visits to
/// (0, 0) give it the trace 10 (1 − 0.9^40) ≈ 9.85; a step in state 1 with reward 0.6 · limit
/// (rate 0.06 · limit) then lifts Q(0, 0) to ≈ 0.59 · limit, and a second with reward
/// 0.43 · limit (rate 0.043 · limit) would lift it to ≈ 1.01 · limit: the dense reference
/// says so, and the learner must refuse it. From the 40 visits alone (Q still 0), one step
/// in state 1 with reward 2 · limit would take Q(1, 0) only to 0.2 · limit but Q(0, 0) to
/// ≈ 1.97 · limit: refused too.
#[test]
fn the_bound_on_q_follows_entries_with_long_traces() {
    let (alpha, gamma, lambda) = (0.1, 1.0, 1.0);
    let mut learner = TrueOnlineSarsa::new(2, 1, alpha, gamma, lambda).unwrap();
    let mut reference = DenseSarsa {
        n_actions: 1,
        largest_written: 0.0,
        alpha,
        gamma,
        lambda,
        theta: vec![0.0; 2],
        e: vec![0.0; 2],
        q_old: 0.0,
    };
    for st in &[step(0, 0, 0.0, 0, false); 40] {
        learner.update(st).unwrap();
        reference = reference.next(st);
    }
    let at_once = step(1, 0, 2.0 * MAX_ABS_Q, 1, true);
    let jump = reference.next(&at_once);
    assert!(jump.theta[1] < 0.21 * MAX_ABS_Q && jump.theta[0] > 1.9 * MAX_ABS_Q);
    let mut fresh = learner.clone();
    assert_rejected_reward(fresh.update(&at_once), 2.0 * MAX_ABS_Q);
    assert_eq!(fresh, learner);
    let first = step(1, 0, 0.6 * MAX_ABS_Q, 1, true);
    learner.update(&first).unwrap();
    reference = reference.next(&first);
    assert!((reference.e[0] - 10.0 * (1.0 - 0.9f64.powi(40))).abs() < 1e-12);
    assert!((learner.trace(0, 0) - reference.e[0]).abs() < 1e-12);
    assert!((learner.q()[0] / MAX_ABS_Q - 0.59).abs() < 0.01);
    for (got, want) in learner.q().iter().zip(&reference.theta) {
        assert!((got - want).abs() <= 1e-12 * MAX_ABS_Q);
    }
    let last = step(1, 0, 0.43 * MAX_ABS_Q, 1, true);
    assert!(reference.next(&last).theta[0] > 1.005 * MAX_ABS_Q);
    let before = learner.clone();
    assert_rejected_reward(learner.update(&last), 0.43 * MAX_ABS_Q);
    assert_eq!(learner, before);
}
