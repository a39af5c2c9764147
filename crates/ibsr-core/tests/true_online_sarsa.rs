//! True online Sarsa(λ) against independent implementations written here: the linear
//! algorithm of van Seijen et al. (2016, Algorithm "true online Sarsa(λ)") over one-hot
//! features with dense θ and e, one-step Sarsa, and a dense version of the truncation.

mod common;

use common::step;
use ibsr_core::learner::{TraceMode, TrueOnlineSarsa};
use ibsr_core::{Error, Rng, Step};
use proptest::prelude::*;

/// One transition of a stream; `end` closes the episode after it.
#[derive(Debug, Clone, Copy)]
struct StreamStep {
    s: usize,
    a: usize,
    r: f64,
    s_next: usize,
    a_next: usize,
    terminal: bool,
    end: bool,
}

/// A random stream of episodes that chain (s' of one step is s of the next).
fn stream(rng: &mut Rng, n_states: usize, n_actions: usize, len: usize) -> Vec<StreamStep> {
    let mut out = Vec::with_capacity(len);
    let (mut s, mut a) = (rng.below(n_states), rng.below(n_actions));
    for i in 0..len {
        let s_next = rng.below(n_states);
        let a_next = rng.below(n_actions);
        let end = rng.uniform() < 0.05 || i + 1 == len;
        let terminal = end && rng.uniform() < 0.7;
        out.push(StreamStep {
            s,
            a,
            r: rng.uniform() * 20.0 - 10.0,
            s_next,
            a_next,
            terminal,
            end,
        });
        if end {
            s = rng.below(n_states);
            a = rng.below(n_actions);
        } else {
            s = s_next;
            a = a_next;
        }
    }
    out
}

fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

/// The linear true online Sarsa(λ) with feature vectors φ(s, a) = one-hot, dense θ and e.
/// `truncate` applies the reference framework's truncation after each step (dense).
fn linear_reference(
    n_states: usize,
    n_actions: usize,
    (alpha, gamma, lambda): (f64, f64, f64),
    theta0: &[f64],
    steps: &[StreamStep],
    truncate: Option<(usize, f64)>,
) -> Vec<f64> {
    let n = n_states * n_actions;
    let mut theta = theta0.to_vec();
    let mut e = vec![0.0; n];
    let mut q_old = 0.0;
    let mut recent: Vec<usize> = Vec::new();
    let phi = |s: usize, a: usize| {
        let mut v = vec![0.0; n];
        v[s * n_actions + a] = 1.0;
        v
    };
    for st in steps {
        let f = phi(st.s, st.a);
        let f_next = if st.terminal {
            vec![0.0; n]
        } else {
            phi(st.s_next, st.a_next)
        };
        let q = dot(&theta, &f);
        let q_next = dot(&theta, &f_next);
        let delta = st.r + gamma * q_next - q;
        let e_phi = dot(&e, &f);
        for i in 0..n {
            e[i] = gamma * lambda * e[i] + f[i] - alpha * gamma * lambda * e_phi * f[i];
        }
        for i in 0..n {
            theta[i] += alpha * (delta + q - q_old) * e[i] - alpha * (q - q_old) * f[i];
        }
        q_old = q_next;
        if let Some((max_states, min_trace)) = truncate {
            for v in e.iter_mut() {
                if *v <= min_trace {
                    *v = 0.0;
                }
            }
            recent.retain(|&x| x != st.s);
            recent.insert(0, st.s);
            recent.truncate(max_states);
            for (i, v) in e.iter_mut().enumerate() {
                if !recent.contains(&(i / n_actions)) {
                    *v = 0.0;
                }
            }
        }
        if st.end {
            e.fill(0.0);
            q_old = 0.0;
            recent.clear();
        }
    }
    theta
}

fn run_learner(mut learner: TrueOnlineSarsa, steps: &[StreamStep]) -> Vec<f64> {
    for st in steps {
        learner
            .update(&Step {
                state: st.s,
                action: st.a,
                reward: st.r,
                next_state: st.s_next,
                next_action: st.a_next,
                terminal: st.terminal,
            })
            .unwrap();
        if st.end {
            learner.end_episode();
        }
    }
    learner.q().to_vec()
}

fn max_abs_diff(x: &[f64], y: &[f64]) -> f64 {
    x.iter()
        .zip(y)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

/// A seed, up to `max_states - 1` states, 1 to 3 actions and a stream of 1 to 299 steps.
fn problem(max_states: usize) -> impl Strategy<Value = (u64, usize, usize, usize)> {
    (any::<u64>(), 1..max_states, 1usize..4, 1usize..300)
}

/// α in [0, 1]; γ and λ in [`min_decay`, 1].
fn rates(min_decay: f64) -> impl Strategy<Value = (f64, f64, f64)> {
    (0.0f64..=1.0, min_decay..=1.0, min_decay..=1.0)
}

/// Q0 uniform in [-5, 5) and a random stream of `len` steps, both drawn from `seed`.
fn random_problem(
    seed: u64,
    n_states: usize,
    n_actions: usize,
    len: usize,
) -> (Vec<f64>, Vec<StreamStep>) {
    let mut rng = Rng::new(seed);
    let q0: Vec<f64> = (0..n_states * n_actions)
        .map(|_| rng.uniform() * 10.0 - 5.0)
        .collect();
    let steps = stream(&mut rng, n_states, n_actions, len);
    (q0, steps)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Exact mode equals the linear algorithm to 1e-12 for random α, γ, λ, Q0 and streams.
    #[test]
    fn exact_equals_linear_form(
        (seed, n_states, n_actions, len) in problem(6),
        (alpha, gamma, lambda) in rates(0.0),
    ) {
        let (q0, steps) = random_problem(seed, n_states, n_actions, len);
        let expected = linear_reference(n_states, n_actions, (alpha, gamma, lambda), &q0, &steps, None);
        let learner = TrueOnlineSarsa::new(n_states, n_actions, alpha, gamma, lambda)
            .unwrap()
            .with_q0(q0.clone())
            .unwrap();
        let got = run_learner(learner, &steps);
        // Q can grow large (α = γ = λ = 1 is not a contraction): compare relative to its size.
        let scale = expected.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        prop_assert!(max_abs_diff(&got, &expected) <= 1e-12 * scale,
            "diff {} scale {}", max_abs_diff(&got, &expected), scale);
    }

    /// Truncated mode equals the dense truncation written above.
    #[test]
    fn truncated_equals_dense_truncation(
        (seed, n_states, n_actions, len) in problem(8),
        (alpha, gamma, lambda) in rates(0.5),
        max_states in 1usize..6,
        min_trace in 0.0f64..0.5,
    ) {
        let (q0, steps) = random_problem(seed, n_states, n_actions, len);
        let expected = linear_reference(
            n_states, n_actions, (alpha, gamma, lambda), &q0, &steps, Some((max_states, min_trace)));
        let learner = TrueOnlineSarsa::new(n_states, n_actions, alpha, gamma, lambda)
            .unwrap()
            .with_q0(q0)
            .unwrap()
            .with_trace_mode(TraceMode::Truncated { max_states, min_trace })
            .unwrap();
        let got = run_learner(learner, &steps);
        let scale = expected.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        prop_assert!(max_abs_diff(&got, &expected) <= 1e-12 * scale);
    }
}

/// With λ = 0, true online Sarsa is one-step Sarsa.
#[test]
fn lambda_zero_is_one_step_sarsa() {
    let mut rng = Rng::new(7);
    for _ in 0..50 {
        let (n_states, n_actions) = (1 + rng.below(6), 1 + rng.below(4));
        let (alpha, gamma) = (rng.uniform(), rng.uniform());
        let q0: Vec<f64> = (0..n_states * n_actions)
            .map(|_| rng.uniform() * 4.0 - 2.0)
            .collect();
        let steps = stream(&mut rng, n_states, n_actions, 400);
        let mut q = q0.clone();
        for st in &steps {
            let x = st.s * n_actions + st.a;
            let target = if st.terminal {
                st.r
            } else {
                st.r + gamma * q[st.s_next * n_actions + st.a_next]
            };
            q[x] += alpha * (target - q[x]);
        }
        let learner = TrueOnlineSarsa::new(n_states, n_actions, alpha, gamma, 0.0)
            .unwrap()
            .with_q0(q0)
            .unwrap();
        let got = run_learner(learner, &steps);
        assert!(max_abs_diff(&got, &q) <= 1e-12, "{got:?} vs {q:?}");
    }
}

/// The truncation is a real difference: with λ = γ = 1 (no decay), a reward far down a long
/// episode reaches the first pair exactly, but not when only the last 2 states keep traces.
#[test]
fn truncation_cuts_credit_to_old_states() {
    let steps: Vec<StreamStep> = (0..10)
        .map(|i| StreamStep {
            s: i,
            a: 0,
            r: if i == 9 { 1.0 } else { 0.0 },
            s_next: i + 1,
            a_next: 0,
            terminal: i == 9,
            end: i == 9,
        })
        .collect();
    let exact = run_learner(TrueOnlineSarsa::new(11, 1, 0.5, 1.0, 1.0).unwrap(), &steps);
    let truncated = run_learner(
        TrueOnlineSarsa::new(11, 1, 0.5, 1.0, 1.0)
            .unwrap()
            .with_trace_mode(TraceMode::Truncated {
                max_states: 2,
                min_trace: 0.0,
            })
            .unwrap(),
        &steps,
    );
    // Exact: e(0) = (1 − α)·… decays only by the dutch term, never to 0: state 0 gets credit.
    assert!(exact[0] > 0.0);
    assert_eq!(truncated[0], 0.0);
    // The last two states are treated identically.
    assert!((exact[9] - truncated[9]).abs() < 1e-15);
}

/// The trace set stays bounded by the trace lifetime, not by the number of entries visited.
#[test]
fn active_traces_bounded_by_lifetime() {
    let n_states = 100_000;
    let mut learner = TrueOnlineSarsa::new(n_states, 9, 0.1, 0.9, 0.9).unwrap();
    let mut rng = Rng::new(1);
    let mut max_live = 0;
    let (mut s, mut a) = (0, 0);
    for _ in 0..20_000 {
        let (s2, a2) = (rng.below(n_states), rng.below(9));
        learner.update(&step(s, a, 0.0, s2, a2)).unwrap();
        max_live = max_live.max(learner.n_active_traces());
        (s, a) = (s2, a2);
    }
    // 0.81^t < 1e-16 for t ≥ 175; the visited trace starts at 1.
    assert!(max_live <= 176 + 8, "{max_live}"); // + up to 8 steps before a drop
    assert!(max_live >= 170, "{max_live}");
    learner.end_episode();
    assert_eq!(learner.n_active_traces(), 0);
    assert_eq!(learner.q_old(), 0.0);
}

#[test]
fn invalid_parameters_are_rejected() {
    let bad = |r: Result<TrueOnlineSarsa, Error>, name: &str| match r {
        Err(Error::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
        other => panic!("expected InvalidParameter({name}), got {other:?}"),
    };
    bad(TrueOnlineSarsa::new(2, 2, 1.5, 0.9, 0.9), "alpha");
    bad(TrueOnlineSarsa::new(2, 2, f64::NAN, 0.9, 0.9), "alpha");
    bad(TrueOnlineSarsa::new(2, 2, 0.1, -0.1, 0.9), "gamma");
    bad(
        TrueOnlineSarsa::new(2, 2, 0.1, 0.9, f64::INFINITY),
        "lambda",
    );
    let truncated = |max_states, min_trace| {
        TrueOnlineSarsa::new(2, 2, 0.1, 0.9, 0.9)
            .unwrap()
            .with_trace_mode(TraceMode::Truncated {
                max_states,
                min_trace,
            })
    };
    bad(truncated(0, 0.01), "max_states");
    bad(truncated(3, -1.0), "min_trace");
    assert!(matches!(
        TrueOnlineSarsa::new(0, 2, 0.1, 0.9, 0.9),
        Err(Error::InvalidSize(_))
    ));
    assert!(matches!(
        TrueOnlineSarsa::new(1 << 30, 1 << 10, 0.1, 0.9, 0.9),
        Err(Error::InvalidSize(_))
    ));
    assert!(matches!(
        TrueOnlineSarsa::new(2, 2, 0.1, 0.9, 0.9)
            .unwrap()
            .with_q0(vec![0.0; 3]),
        Err(Error::ShapeMismatch { name: "q0", .. })
    ));
    assert!(matches!(
        TrueOnlineSarsa::new(2, 2, 0.1, 0.9, 0.9)
            .unwrap()
            .with_q0(vec![0.0, 1.0, f64::NAN, 0.0]),
        Err(Error::InvalidParameter { name: "q0", .. })
    ));
    let mut l = TrueOnlineSarsa::new(2, 2, 0.1, 0.9, 0.9).unwrap();
    // Each bad transition, with the test of the error it must get.
    type IsExpected = fn(&Error) -> bool;
    let rejected: [(Step, IsExpected); 5] = [
        (step(2, 0, 0.0, 0, 0), |e| {
            matches!(e, Error::StateOutOfRange { state: 2, .. })
        }),
        (step(0, 0, 0.0, 5, 0), |e| {
            matches!(e, Error::StateOutOfRange { state: 5, .. })
        }),
        (step(0, 2, 0.0, 0, 0), |e| {
            matches!(e, Error::ActionOutOfRange { action: 2, .. })
        }),
        (step(0, 0, 0.0, 0, 9), |e| {
            matches!(e, Error::ActionOutOfRange { action: 9, .. })
        }),
        (step(0, 0, f64::NAN, 0, 0), |e| {
            matches!(e, Error::InvalidParameter { name: "reward", .. })
        }),
    ];
    for (bad, is_expected) in rejected {
        let err = l.update(&bad).unwrap_err();
        assert!(is_expected(&err), "{bad:?}: {err:?}");
    }
    // A rejected update changed nothing.
    assert_eq!(l.q(), &[0.0; 4]);
}

/// With nothing to truncate (every state kept, only zero traces zeroed) the truncated mode is
/// the exact algorithm.
#[test]
fn truncation_that_keeps_everything_is_exact() {
    let mut rng = Rng::new(21);
    for _ in 0..20 {
        let (n_states, n_actions) = (1 + rng.below(8), 1 + rng.below(4));
        let (alpha, gamma, lambda) = (rng.uniform(), rng.uniform(), rng.uniform());
        let steps = stream(&mut rng, n_states, n_actions, 500);
        let exact = run_learner(
            TrueOnlineSarsa::new(n_states, n_actions, alpha, gamma, lambda).unwrap(),
            &steps,
        );
        let truncated = run_learner(
            TrueOnlineSarsa::new(n_states, n_actions, alpha, gamma, lambda)
                .unwrap()
                .with_trace_mode(TraceMode::Truncated {
                    max_states: n_states,
                    min_trace: 0.0,
                })
                .unwrap(),
            &steps,
        );
        let scale = exact.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        assert!(max_abs_diff(&exact, &truncated) <= 1e-12 * scale);
    }
}

/// The truncation boundary: a trace *at* `min_trace` is zeroed, one just above it is kept.
/// With α = 1/2 and γλ = 1/2 the trace of the first pair is exactly 1/2 after one more step.
#[test]
fn truncation_zeroes_traces_at_or_below_min_trace() {
    let half_and_next = |min_trace: f64| {
        let mut l = TrueOnlineSarsa::new(3, 1, 0.5, 1.0, 0.5)
            .unwrap()
            .with_trace_mode(TraceMode::Truncated {
                max_states: 3,
                min_trace,
            })
            .unwrap();
        l.update(&step(0, 0, 0.0, 1, 0)).unwrap();
        assert_eq!(l.trace(0, 0), 1.0);
        l.update(&step(1, 0, 0.0, 2, 0)).unwrap();
        (l.trace(0, 0), l.trace(1, 0), l.n_active_traces())
    };
    let below_half = f64::from_bits(0.5f64.to_bits() - 1);
    let above_half = f64::from_bits(0.5f64.to_bits() + 1);
    assert_eq!(half_and_next(0.5), (0.0, 1.0, 1));
    assert_eq!(half_and_next(below_half), (0.5, 1.0, 2));
    assert_eq!(half_and_next(above_half), (0.0, 1.0, 1));
    // min_trace = 0 keeps every positive trace.
    assert_eq!(half_and_next(0.0), (0.5, 1.0, 2));
    // A min_trace of 1 zeroes the visited trace too (it is exactly 1).
    let mut l = TrueOnlineSarsa::new(3, 1, 0.5, 1.0, 0.5)
        .unwrap()
        .with_trace_mode(TraceMode::Truncated {
            max_states: 3,
            min_trace: 1.0,
        })
        .unwrap();
    l.update(&step(0, 0, 0.0, 1, 0)).unwrap();
    assert_eq!((l.trace(0, 0), l.n_active_traces()), (0.0, 0));
}

/// Exact mode drops traces below `NEGLIGIBLE_TRACE` every 8 updates, and not before: with
/// γλ = 1e-9 the older traces are negligible after two steps but are only removed at the
/// eighth update.
#[test]
fn exact_mode_drops_negligible_traces_every_eight_updates() {
    let mut l = TrueOnlineSarsa::new(10, 1, 0.5, 1e-3, 1e-6).unwrap();
    for k in 0..7 {
        l.update(&step(k, 0, 0.0, k + 1, 0)).unwrap();
        assert_eq!(l.compaction_phase(), (k + 1) as u32);
        assert_eq!(l.n_active_traces(), k + 1, "after {} updates", k + 1);
    }
    l.update(&step(7, 0, 0.0, 8, 0)).unwrap();
    assert_eq!(l.compaction_phase(), 0);
    // Traces 1e-9, 1e-18, ...: only the visited one (1) and the previous (1e-9) survive.
    assert_eq!(l.n_active_traces(), 2);
    assert_eq!(l.trace(7, 0), 1.0);
    assert!(l.trace(6, 0) > ibsr_core::learner::NEGLIGIBLE_TRACE);
    assert_eq!(l.trace(5, 0), 0.0);
}

/// Every getter returns what the learner was built with or what it holds.
#[test]
fn getters_report_parameters_and_episode_state() {
    let mode = TraceMode::Truncated {
        max_states: 2,
        min_trace: 0.0,
    };
    let mut l = TrueOnlineSarsa::new(5, 3, 0.25, 0.75, 0.5)
        .unwrap()
        .with_trace_mode(mode)
        .unwrap();
    assert_eq!((l.n_states(), l.n_actions()), (5, 3));
    assert_eq!((l.alpha(), l.gamma(), l.lambda()), (0.25, 0.75, 0.5));
    assert_eq!(l.trace_mode(), mode);
    assert_eq!(l.q_old(), 0.0);
    let mut q0 = vec![0.0; 15];
    q0[3 * 3 + 2] = 8.0;
    l.set_q(q0).unwrap();
    // (1, 1) then (3, 2), bootstrapping from Q(3, 2) = 8: Q_old becomes 8, then Q(4, 0) = 0.
    l.update(&step(1, 1, 0.0, 3, 2)).unwrap();
    assert_eq!(l.q_old(), 8.0);
    assert_eq!(l.recent_states().collect::<Vec<_>>(), [1]);
    l.update(&step(3, 2, 0.0, 4, 0)).unwrap();
    assert_eq!(l.q_old(), 0.0);
    assert_eq!(l.recent_states().collect::<Vec<_>>(), [3, 1]);
    // Traces: (1, 1) decayed once by γλ = 0.375, (3, 2) fresh at 1.
    let mut traces: Vec<(usize, f64)> = l.active_traces().collect();
    traces.sort_by_key(|t| t.0);
    assert_eq!(traces, [(4, 0.375), (11, 1.0)]);
    assert_eq!(l.trace(1, 1), 0.375);
    assert_eq!(l.trace(3, 2), 1.0);
    assert_eq!(l.trace(0, 0), 0.0);
    assert_eq!(l.trace(99, 0), 0.0);
    l.update(&step(4, 0, 0.0, 0, 0)).unwrap();
    // max_states = 2: state 1 drops out of the recent states and loses its trace.
    assert_eq!(l.recent_states().collect::<Vec<_>>(), [4, 3]);
    assert_eq!(l.trace(1, 1), 0.0);
    l.end_episode();
    assert_eq!((l.n_active_traces(), l.q_old()), (0, 0.0));
    assert_eq!(l.recent_states().count(), 0);
}
