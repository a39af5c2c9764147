//! `update_with` and `update_with_sink` — the path `Agent::learn` takes whenever the Q-bias
//! tracks changes (an input of more than 32 values) — against the plain `update` and against a
//! mirror table that applies only what they report.

use ibsr_core::learner::{QChangeSink, TraceMode};
use ibsr_core::select::QBias;
use ibsr_core::{Agent, AgentConfig, QLearning, Rng, StateSpace, Step, TrueOnlineSarsa};

/// A table rebuilt from reported changes only.
struct Mirror {
    n_actions: usize,
    q: Vec<f64>,
    reports: usize,
}

impl QChangeSink for Mirror {
    fn add_scaled(&mut self, states: &[u32], actions: &[u32], values: &[f64], scale: f64) {
        assert_eq!(states.len(), actions.len());
        assert_eq!(states.len(), values.len());
        for ((&s, &a), &v) in states.iter().zip(actions).zip(values) {
            self.q[s as usize * self.n_actions + a as usize] += scale * v;
            self.reports += 1;
        }
    }
    fn add(&mut self, state: usize, action: usize, delta: f64) {
        self.q[state * self.n_actions + action] += delta;
        self.reports += 1;
    }
}

/// A chained random stream (s' of one step is s of the next), episodes ending at random.
fn stream(rng: &mut Rng, n_states: usize, n_actions: usize, len: usize) -> Vec<(Step, bool)> {
    let (mut s, mut a) = (rng.below(n_states), rng.below(n_actions));
    (0..len)
        .map(|_| {
            let (s2, a2) = (rng.below(n_states), rng.below(n_actions));
            let end = rng.uniform() < 0.03;
            let step = Step {
                state: s,
                action: a,
                reward: rng.uniform() * 20.0 - 10.0,
                next_state: s2,
                next_action: a2,
                terminal: end && rng.uniform() < 0.5,
            };
            (s, a) = if end {
                (rng.below(n_states), rng.below(n_actions))
            } else {
                (s2, a2)
            };
            (step, end)
        })
        .collect()
}

fn max_abs_diff(x: &[f64], y: &[f64]) -> f64 {
    x.iter()
        .zip(y)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

/// The three ways of updating give bit-identical tables, and the changes reported by the
/// two reporting ways rebuild the table (to rounding) from the initial one.
macro_rules! check_three_ways {
    ($plain:expr, $n_actions:expr, $steps:expr, $end:expr) => {{
        let mut plain = $plain;
        let mut with = plain.clone();
        let mut sunk = plain.clone();
        let q0 = plain.q().to_vec();
        let mut by_callback = Mirror {
            n_actions: $n_actions,
            q: q0.clone(),
            reports: 0,
        };
        let mut by_sink = Mirror {
            n_actions: $n_actions,
            q: q0,
            reports: 0,
        };
        for (step, end) in $steps {
            plain.update(step).unwrap();
            with.update_with(step, |s, a, d| {
                by_callback.q[s * $n_actions + a] += d;
                by_callback.reports += 1;
            })
            .unwrap();
            sunk.update_with_sink(step, &mut by_sink).unwrap();
            if *end {
                $end(&mut plain);
                $end(&mut with);
                $end(&mut sunk);
            }
            assert_eq!(with.q(), plain.q());
            assert_eq!(sunk.q(), plain.q());
        }
        let scale = plain.q().iter().fold(1.0f64, |m, v| m.max(v.abs()));
        assert!(max_abs_diff(&by_callback.q, plain.q()) <= 1e-9 * scale);
        assert!(max_abs_diff(&by_sink.q, plain.q()) <= 1e-9 * scale);
        assert!(by_callback.reports > 0 && by_sink.reports > 0);
        (plain, by_callback.reports, by_sink.reports)
    }};
}

#[test]
fn true_online_sarsa_reports_every_change() {
    let mut rng = Rng::new(99);
    for round in 0..40 {
        let (n_states, n_actions) = (1 + rng.below(12), 1 + rng.below(4));
        let (alpha, gamma, lambda) = (rng.uniform(), rng.uniform(), rng.uniform());
        let mode = if round % 2 == 0 {
            TraceMode::Exact
        } else {
            TraceMode::REFERENCE
        };
        let q0: Vec<f64> = (0..n_states * n_actions)
            .map(|_| rng.uniform() * 4.0 - 2.0)
            .collect();
        let learner = TrueOnlineSarsa::new(n_states, n_actions, alpha, gamma, lambda)
            .unwrap()
            .with_q0(q0)
            .unwrap()
            .with_trace_mode(mode)
            .unwrap();
        let steps = stream(&mut rng, n_states, n_actions, 400);
        let (learned, _, _) =
            check_three_ways!(learner, n_actions, &steps, |l: &mut TrueOnlineSarsa| l
                .end_episode());
        // The learner learned something (a replaced update would leave Q0).
        assert!(learned.q().iter().any(|v| v.abs() > 2.0) || alpha == 0.0);
    }
}

#[test]
fn q_learning_reports_one_change_per_update() {
    let mut rng = Rng::new(5);
    for _ in 0..20 {
        let (n_states, n_actions) = (1 + rng.below(10), 1 + rng.below(5));
        let learner = QLearning::new(
            n_states,
            n_actions,
            0.1 + 0.9 * rng.uniform(),
            rng.uniform(),
        )
        .unwrap();
        let steps = stream(&mut rng, n_states, n_actions, 300);
        let (_, callback, sink) =
            check_three_ways!(learner, n_actions, &steps, |l: &mut QLearning| l
                .end_episode());
        assert_eq!((callback, sink), (300, 300));
    }
}

/// Independently of the learner's code: the first update of an episode with one-hot
/// features, worked by hand. From Q = 0 the visited entry's dutch trace is 1, so
/// Q(s, a) = α r, reported as exactly that; the next update adds α δ' · γλ to it.
#[test]
fn reported_changes_match_a_hand_computed_update() {
    let (alpha, gamma, lambda) = (0.5, 0.8, 0.5);
    let mut learner = TrueOnlineSarsa::new(3, 1, alpha, gamma, lambda).unwrap();
    let mut seen = Vec::new();
    let first = Step {
        state: 0,
        action: 0,
        reward: 2.0,
        next_state: 1,
        next_action: 0,
        terminal: false,
    };
    learner
        .update_with(&first, |s, a, d| seen.push((s, a, d)))
        .unwrap();
    let total: f64 = seen.iter().filter(|c| c.0 == 0).map(|c| c.2).sum();
    assert_eq!(total, alpha * 2.0);
    assert!(seen.iter().all(|&(s, a, _)| (s, a) == (0, 0)));
    // Second step from state 1: δ = r − 0, rate = α (δ + Q(1) − Q_old) = α r (all zero);
    // entry 0 (trace γλ) gains α r γλ, entry 1 gains α r.
    seen.clear();
    let second = Step {
        state: 1,
        reward: 4.0,
        next_state: 2,
        ..first
    };
    let mut sink = Mirror {
        n_actions: 1,
        q: learner.q().to_vec(),
        reports: 0,
    };
    learner.update_with_sink(&second, &mut sink).unwrap();
    let expected = [1.0 + alpha * 4.0 * gamma * lambda, alpha * 4.0, 0.0];
    assert!(
        max_abs_diff(learner.q(), &expected) <= 1e-15,
        "{:?}",
        learner.q()
    );
    assert!(max_abs_diff(&sink.q, &expected) <= 1e-15, "{:?}", sink.q);
}

/// An agent whose Q-bias tracks changes (inputs of more than 32 values) learns exactly what
/// a plain learner learns from the same steps.
#[test]
fn agents_with_large_inputs_learn_as_the_plain_learner() {
    let space = StateSpace::new(vec![40, 3]).unwrap();
    let n_actions = 9;
    let mut rng = Rng::new(17);
    for config in [AgentConfig::tosl_qbiassr(), AgentConfig::tosl_ibsr()] {
        let mut agent = Agent::new(&config, &space, n_actions, 3).unwrap();
        let c = &config;
        let mut plain =
            TrueOnlineSarsa::new(space.n_states(), n_actions, c.alpha, c.gamma, c.lambda)
                .unwrap()
                .with_trace_mode(c.trace_mode)
                .unwrap();
        // The Q-bias of this space tracks changes: the agent learns through the sink.
        assert!(
            QBias::new(&space, n_actions, plain.q())
                .unwrap()
                .tracks_changes()
        );
        for (step, end) in stream(&mut rng, space.n_states(), n_actions, 2000) {
            agent.learn(&step).unwrap();
            plain.update(&step).unwrap();
            if end {
                agent.begin_episode();
                plain.end_episode();
            }
            assert_eq!(agent.q(), plain.q(), "{}", config.name);
        }
    }
}

/// The `Learner` enum forwards every call to the learner it holds.
#[test]
fn the_learner_enum_forwards_to_its_learner() {
    use ibsr_core::learner::Learner;
    let mut rng = Rng::new(8);
    let steps = stream(&mut rng, 6, 3, 300);
    let sarsa = TrueOnlineSarsa::new(6, 3, 0.3, 0.9, 0.8).unwrap();
    let q = QLearning::new(6, 3, 0.3, 0.9).unwrap();
    for (mut direct, on_policy) in [
        (Learner::TrueOnlineSarsa(sarsa), true),
        (Learner::QLearning(q), false),
    ] {
        assert_eq!(direct.is_on_policy(), on_policy);
        let (mut with, mut sunk, mut plain) = (direct.clone(), direct.clone(), direct.clone());
        let mut mirror = Mirror {
            n_actions: 3,
            q: vec![0.0; 18],
            reports: 0,
        };
        let mut callback = vec![0.0; 18];
        for (step, end) in &steps {
            match &mut direct {
                Learner::TrueOnlineSarsa(l) => l.update(step).unwrap(),
                Learner::QLearning(l) => l.update(step).unwrap(),
            }
            plain.update(step).unwrap();
            with.update_with(step, |s, a, d| callback[s * 3 + a] += d)
                .unwrap();
            sunk.update_with_sink(step, &mut mirror).unwrap();
            if *end {
                for l in [&mut direct, &mut with, &mut sunk, &mut plain] {
                    l.end_episode();
                }
            }
        }
        for l in [&with, &sunk, &plain] {
            assert_eq!(l.q(), direct.q());
        }
        assert!(direct.q().iter().any(|&v| v != 0.0));
        assert!(max_abs_diff(&callback, direct.q()) <= 1e-9);
        assert!(max_abs_diff(&mirror.q, direct.q()) <= 1e-9);
        plain.set_q(vec![1.5; 18]).unwrap();
        assert_eq!(plain.q(), &[1.5; 18]);
    }
}
