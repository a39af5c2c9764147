//! The Q-bias against its definition, by brute force over all states; the incremental
//! structure against the naive one after long sequences of learner updates.

use ibsr_core::learner::TrueOnlineSarsa;
use ibsr_core::select::{QBias, q_bias};
use ibsr_core::{Rng, StateSpace, Step};
use proptest::prelude::*;

/// bias(s) = (1/n) Σ_i mean over SQ(s, x_i) of Q(ss, ·), where SQ(s, x_i) is found by
/// enumerating every state and keeping those that agree with s on all inputs but x_i.
fn brute_force(space: &StateSpace, q: &[f64], n_actions: usize, s: usize) -> Vec<f64> {
    let fs = space.features(s).unwrap();
    let n = space.n_inputs();
    let mut out = vec![0.0; n_actions];
    for i in 0..n {
        let members: Vec<usize> = (0..space.n_states())
            .filter(|&ss| {
                let f = space.features(ss).unwrap();
                (0..n).all(|j| j == i || f[j] == fs[j])
            })
            .collect();
        assert_eq!(members.len(), space.sizes()[i]);
        for a in 0..n_actions {
            let mean =
                members.iter().map(|&ss| q[ss * n_actions + a]).sum::<f64>() / members.len() as f64;
            out[a] += mean / n as f64;
        }
    }
    out
}

fn close(x: &[f64], y: &[f64], tol: f64) -> bool {
    x.iter()
        .zip(y)
        .all(|(a, b)| (a - b).abs() <= tol * (1.0 + b.abs()))
}

/// A Q table of `n_states × n_actions` normal draws scaled by `scale`.
fn normal_table(space: &StateSpace, n_actions: usize, rng: &mut Rng, scale: f64) -> Vec<f64> {
    (0..space.n_states() * n_actions)
        .map(|_| rng.normal() * scale)
        .collect()
}

/// A state space of 1 to 3 inputs of 1 to `max_size - 1` values each, and a seeded generator.
fn space_and_rng(max_size: usize) -> impl Strategy<Value = (StateSpace, Rng)> {
    (prop::collection::vec(1..max_size, 1..4), any::<u64>())
        .prop_map(|(sizes, seed)| (StateSpace::new(sizes).unwrap(), Rng::new(seed)))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(100))]

    #[test]
    fn naive_bias_is_the_definition(
        (space, mut rng) in space_and_rng(5),
        n_actions in 1usize..20,
    ) {
        let q = normal_table(&space, n_actions, &mut rng, 3.0);
        let mut out = vec![0.0; n_actions];
        for s in 0..space.n_states() {
            q_bias(&space, &q, n_actions, s, &mut out).unwrap();
            prop_assert!(close(&out, &brute_force(&space, &q, n_actions, s), 1e-12));
        }
    }

    /// Every threshold (all inputs incremental, some, none) agrees with the naive bias after
    /// a long stream of true online Sarsa updates reported through the change callback and
    /// the bulk sink.
    #[test]
    fn incremental_equals_naive_after_updates(
        (space, mut rng) in space_and_rng(7),
        threshold in 0usize..7,
    ) {
        let n_actions = 3;
        let q0 = normal_table(&space, n_actions, &mut rng, 1.0);
        let mut learner = TrueOnlineSarsa::new(space.n_states(), n_actions, 0.3, 0.9, 0.9)
            .unwrap()
            .with_q0(q0)
            .unwrap();
        let mut bias = QBias::with_naive_max_size(&space, n_actions, learner.q(), threshold).unwrap();
        let (mut s, mut a) = (0, 0);
        let (mut fast, mut slow) = (vec![0.0; n_actions], vec![0.0; n_actions]);
        for step in 0..3000 {
            let (s2, a2) = (rng.below(space.n_states()), rng.below(n_actions));
            let r = rng.uniform() * 20.0 - 10.0;
            // Both ways of reporting changes: per entry, and in bulk.
            let transition =
                Step { state: s, action: a, reward: r, next_state: s2, next_action: a2, terminal: false };
            if step % 2 == 0 {
                learner
                    .update_with(&transition, |st, ac, d| bias.on_change(st, ac, d))
                    .unwrap();
            } else {
                learner.update_with_sink(&transition, &mut bias).unwrap();
            }
            if step % 97 == 0 {
                learner.end_episode();
            }
            bias.bias(learner.q(), s2, &mut fast).unwrap();
            q_bias(&space, learner.q(), n_actions, s2, &mut slow).unwrap();
            prop_assert!(close(&fast, &slow, 1e-9), "{fast:?} vs {slow:?}");
            (s, a) = (s2, a2);
        }
        for st in 0..space.n_states() {
            bias.bias(learner.q(), st, &mut fast).unwrap();
            prop_assert!(close(&fast, &brute_force(&space, learner.q(), n_actions, st), 1e-9));
        }
    }
}

#[test]
fn large_inputs_use_marginal_sums() {
    let space = StateSpace::new(vec![100, 3, 50]).unwrap();
    let q = vec![0.0; space.n_states() * 2];
    let bias = QBias::new(&space, 2, &q).unwrap();
    assert_eq!(bias.incremental_inputs(), vec![0, 2]);
    // "At most naive_max_size values" is summed directly: 32 is, 33 is not.
    let space = StateSpace::new(vec![32, 33, 31]).unwrap();
    let q = vec![0.0; space.n_states()];
    let bias = QBias::new(&space, 1, &q).unwrap();
    assert_eq!(bias.naive_max_size(), 32);
    assert_eq!(bias.incremental_inputs(), vec![1]);
    assert!(bias.tracks_changes());
    let bias = QBias::with_naive_max_size(&space, 1, &q, 33).unwrap();
    assert_eq!(bias.incremental_inputs(), Vec::<usize>::new());
    assert!(!bias.tracks_changes());
}

#[test]
fn shape_errors() {
    let space = StateSpace::new(vec![2, 2]).unwrap();
    let mut out = [0.0; 2];
    assert!(q_bias(&space, &[0.0; 7], 2, 0, &mut out).is_err());
    assert!(q_bias(&space, &[0.0; 8], 2, 4, &mut out).is_err());
    assert!(q_bias(&space, &[0.0; 8], 2, 0, &mut [0.0; 3]).is_err());
    assert!(QBias::new(&space, 2, &[0.0; 6]).is_err());
    // QBias::bias: a wrong output length or a wrong table length, each alone; a bad state.
    let bias = QBias::new(&space, 2, &[0.0; 8]).unwrap();
    for (q, out_len) in [(&[0.0; 8][..], 3), (&[0.0; 7][..], 2), (&[0.0; 9][..], 2)] {
        let mut out = vec![0.0; out_len];
        match bias.bias(q, 0, &mut out) {
            Err(ibsr_core::Error::ShapeMismatch { name, .. }) => assert_eq!(name, "out/q"),
            other => panic!("{other:?}"),
        }
    }
    assert!(matches!(
        bias.bias(&[0.0; 8], 4, &mut out),
        Err(ibsr_core::Error::StateOutOfRange { state: 4, .. })
    ));
}

/// Many inputs summed by marginals (size-1 inputs under `naive_max_size = 0`) would each need
/// a table-sized structure: refused before any is allocated, naming the limit.
#[test]
fn marginal_structures_are_bounded() {
    use ibsr_core::Error;
    use ibsr_core::select::q_bias::MAX_MARGINAL_ENTRIES;
    // Per input 2^26 projection entries + 2^26 / k sums (one action): 2^26 + 2^26 for each
    // size-1 input, 2^26 + 1 for the big one; eight size-1 inputs: 17 · 2^26 + 1 > 4 · 2^28.
    let space = StateSpace::new([vec![1 << 26], vec![1; 8]].concat()).unwrap();
    let q: [f64; 0] = [];
    match QBias::with_naive_max_size(&space, 1, &q, 0) {
        Err(Error::InvalidSize(what)) => {
            assert!(what.contains(&MAX_MARGINAL_ENTRIES.to_string()), "{what}")
        }
        other => panic!("{other:?}"),
    }
    // Seven: 15 · 2^26 + 1 ≤ 2^30, within the limit (then the table is checked).
    let space = StateSpace::new([vec![1 << 26], vec![1; 7]].concat()).unwrap();
    assert!(matches!(
        QBias::with_naive_max_size(&space, 1, &q, 0),
        Err(Error::ShapeMismatch { .. })
    ));
    // The limit itself: one input of 2^28 values and n actions holds 2^28 projection
    // entries and n sums; n = 3 · 2^28 makes exactly 2^30 = MAX_MARGINAL_ENTRIES (allowed),
    // one more action exceeds it, and so does a count beyond usize (no overflow).
    assert_eq!(MAX_MARGINAL_ENTRIES, 1 << 30);
    let one = StateSpace::new(vec![1 << 28]).unwrap();
    let at_limit = 3 << 28;
    assert!(matches!(
        QBias::with_naive_max_size(&one, at_limit, &q, 0),
        Err(Error::ShapeMismatch { .. })
    ));
    for n_actions in [at_limit + 1, 1 << 40, usize::MAX] {
        assert!(
            matches!(
                QBias::with_naive_max_size(&one, n_actions, &q, 0),
                Err(Error::InvalidSize(_))
            ),
            "{n_actions} actions"
        );
    }
    // An input of exactly naive_max_size values is summed directly and needs no marginal
    // structure, so it does not count towards the limit.
    assert!(matches!(
        QBias::with_naive_max_size(&one, at_limit + 1, &q, 1 << 28),
        Err(Error::ShapeMismatch { .. })
    ));
    // With the default threshold no size-1 input uses marginals.
    let small = StateSpace::new(vec![40, 1, 1, 1, 1, 1]).unwrap();
    assert!(QBias::new(&small, 2, &[0.0; 80]).is_ok());
}
