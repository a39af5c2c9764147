//! Q-learning converges to Q* computed by value iteration (written here) on a small
//! deterministic MDP.

mod common;

use common::step;
use ibsr_core::learner::QLearning;
use ibsr_core::{Error, Rng, Step};

/// A 6-state corridor with a wall bump: actions 0 = left, 1 = right, 2 = stay.
/// Reaching state 5 pays +10 and is terminal; bumping the left end costs −1; every other
/// step costs −0.1.
fn model(s: usize, a: usize) -> (usize, f64, bool) {
    let (s2, r) = match a {
        0 if s == 0 => (0, -1.0),
        0 => (s - 1, -0.1),
        1 => (s + 1, -0.1),
        _ => (s, -0.1),
    };
    if s2 == 5 {
        (5, 10.0, true)
    } else {
        (s2, r, false)
    }
}

fn value_iteration(gamma: f64) -> Vec<f64> {
    let mut q = vec![0.0; 6 * 3];
    for _ in 0..10_000 {
        let mut next = q.clone();
        for s in 0..5 {
            for a in 0..3 {
                let (s2, r, terminal) = model(s, a);
                let v = if terminal {
                    0.0
                } else {
                    (0..3)
                        .map(|b| q[s2 * 3 + b])
                        .fold(f64::NEG_INFINITY, f64::max)
                };
                next[s * 3 + a] = r + gamma * v;
            }
        }
        q = next;
    }
    q
}

#[test]
fn converges_to_value_iteration() {
    let gamma = 0.9;
    let q_star = value_iteration(gamma);
    let mut learner = QLearning::new(6, 3, 0.5, gamma).unwrap();
    let mut rng = Rng::new(3);
    for _ in 0..200_000 {
        let (s, a) = (rng.below(5), rng.below(3));
        let (s2, r, terminal) = model(s, a);
        learner
            .update(&Step {
                state: s,
                action: a,
                reward: r,
                next_state: s2,
                next_action: 0,
                terminal,
            })
            .unwrap();
    }
    for (i, (got, want)) in learner.q().iter().zip(&q_star).enumerate() {
        assert!((got - want).abs() < 1e-9, "entry {i}: {got} vs {want}");
    }
    // And the greedy policy is "right" everywhere.
    for s in 0..5 {
        let row = &learner.q()[s * 3..s * 3 + 3];
        assert!(row[1] > row[0] && row[1] > row[2]);
    }
}

#[test]
fn single_update_matches_formula() {
    let mut learner = QLearning::new(2, 2, 0.25, 0.5)
        .unwrap()
        .with_q0(vec![1.0, 2.0, 3.0, 5.0])
        .unwrap();
    learner.update(&step(0, 1, 1.0, 1, 0)).unwrap();
    // Q(0,1) = 2 + 0.25 (1 + 0.5 · max(3, 5) − 2) = 2.375
    assert_eq!(learner.q()[1], 2.375);
    learner
        .update(&Step {
            state: 1,
            action: 0,
            reward: 4.0,
            next_state: 0,
            next_action: 0,
            terminal: true,
        })
        .unwrap();
    // terminal: 3 + 0.25 (4 − 3)
    assert_eq!(learner.q()[2], 3.25);
}

#[test]
fn invalid_input_is_rejected() {
    assert!(matches!(
        QLearning::new(2, 2, -0.1, 0.9),
        Err(Error::InvalidParameter { name: "alpha", .. })
    ));
    assert!(matches!(
        QLearning::new(2, 2, 0.1, 1.01),
        Err(Error::InvalidParameter { name: "gamma", .. })
    ));
    assert!(matches!(
        QLearning::new(2, 0, 0.1, 0.9),
        Err(Error::InvalidSize(_))
    ));
    let mut l = QLearning::new(2, 2, 0.1, 0.9).unwrap();
    assert!(matches!(
        l.update(&step(0, 3, 0.0, 0, 0)),
        Err(Error::ActionOutOfRange { .. })
    ));
    assert!(matches!(
        l.update(&step(0, 0, f64::INFINITY, 0, 0)),
        Err(Error::InvalidParameter { .. })
    ));
}

#[test]
fn issue_tables_past_two_gib_are_an_error_not_an_oom_kill() {
    // 2^31 entries used to be accepted and zero-filled (16 GiB): the OOM killer, not an error.
    for (n_states, n_actions) in [(1usize << 31, 1), ((1 << 28) + 1, 1), (1 << 27, 3)] {
        assert!(matches!(
            QLearning::new(n_states, n_actions, 0.1, 0.9),
            Err(Error::InvalidSize(_))
        ));
    }
    assert!(ibsr_core::StateSpace::new(vec![1 << 14, 1 << 14, 2]).is_err());
    assert!(ibsr_core::StateSpace::new(vec![1 << 14, 1 << 14]).is_ok());
}

/// The bootstrap takes the maximum of the next state's row only: another row's larger value
/// (here Q(0, 0) = 9) must not leak in.
#[test]
fn the_bootstrap_reads_only_the_next_states_row() {
    let mut learner = QLearning::new(3, 2, 1.0, 0.5)
        .unwrap()
        .with_q0(vec![9.0, 0.0, 1.0, 2.0, 7.0, -1.0])
        .unwrap();
    // Q(0, 1) = 0 + 0.5 · max(Q(1, ·)) = 0.5 · 2.
    learner.update(&step(0, 1, 0.0, 1, 0)).unwrap();
    assert_eq!(learner.q()[1], 1.0);
    // Q(1, 0) = 1 + 0.5 · max(Q(2, ·)) = 1 + 3.5.
    learner.update(&step(1, 0, 1.0, 2, 0)).unwrap();
    assert_eq!(learner.q()[2], 4.5);
}
