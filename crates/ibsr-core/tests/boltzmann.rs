//! Boltzmann selection stays finite and normalised at every temperature and scale, rejects
//! bad temperatures, and samples with the right frequencies. LRLE and annealing follow their
//! formulas on hand-computed sequences.

use ibsr_core::select::{Annealing, Lrle, argmax_random_ties, boltzmann, sample, sample_boltzmann};
use ibsr_core::{Error, Rng};
use proptest::prelude::*;

fn assert_distribution(p: &[f64]) {
    assert!(p.iter().all(|v| v.is_finite() && *v >= 0.0), "{p:?}");
    assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{p:?}");
}

#[test]
fn extreme_scores_and_temperatures() {
    let cases: &[&[f64]] = &[
        &[1e308, -1e308, 0.0],
        &[f64::MAX, f64::MAX, f64::MAX],
        &[-f64::MAX, f64::MAX],
        &[1e-300, 2e-300, 0.0],
        &[5.0; 9],
        &[0.0],
        &[-1e200, -1e200 + 1e190],
    ];
    let temps = [0.0, 1e-300, 5e-324, 1e-10, 1.0, 1e10, 1e300, f64::MAX];
    for z in cases {
        for &t in &temps {
            let mut p = vec![0.0; z.len()];
            boltzmann(z, t, &mut p).unwrap();
            assert_distribution(&p);
        }
    }
    // Equal scores: uniform at every temperature, including 0.
    let mut p = [0.0; 4];
    for t in [0.0, 1e-300, 1.0, 1e300] {
        boltzmann(&[3.0; 4], t, &mut p).unwrap();
        assert_eq!(p, [0.25; 4]);
    }
    // T = 0: greedy over the ties.
    boltzmann(&[1.0, 3.0, 3.0, -2.0], 0.0, &mut p).unwrap();
    assert_eq!(p, [0.0, 0.5, 0.5, 0.0]);
    // Known value: p ∝ (1, e^-1).
    let mut p2 = [0.0; 2];
    boltzmann(&[1.0, 0.0], 1.0, &mut p2).unwrap();
    let e = (-1.0f64).exp();
    assert!((p2[0] - 1.0 / (1.0 + e)).abs() < 1e-15);
}

#[test]
fn bad_temperatures_and_scores_are_rejected() {
    let mut p = [0.0; 2];
    for t in [-1.0, -1e-300, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(matches!(
            boltzmann(&[0.0, 1.0], t, &mut p),
            Err(Error::InvalidParameter {
                name: "temperature",
                ..
            })
        ));
        assert!(sample_boltzmann(&[0.0, 1.0], t, &mut Rng::new(0), &mut p).is_err());
    }
    assert!(boltzmann(&[0.0, f64::NAN], 1.0, &mut p).is_err());
    assert!(boltzmann(&[0.0, f64::INFINITY], 1.0, &mut p).is_err());
    assert!(boltzmann(&[], 1.0, &mut []).is_err());
    assert!(matches!(
        boltzmann(&[0.0, 1.0, 2.0], 1.0, &mut p),
        Err(Error::ShapeMismatch { .. })
    ));
}

proptest! {
    #[test]
    fn always_a_distribution(
        z in prop::collection::vec(-1e308f64..1e308, 1..12),
        t in prop_oneof![Just(0.0), 0.0f64..1e-300, 0.0f64..1e3, 0.0f64..f64::MAX],
    ) {
        let mut p = vec![0.0; z.len()];
        boltzmann(&z, t, &mut p).unwrap();
        prop_assert!(p.iter().all(|v| v.is_finite() && *v >= 0.0));
        prop_assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        // The maximal score always has the largest probability.
        let imax = z.iter().enumerate().fold(0, |m, (i, v)| if *v > z[m] { i } else { m });
        prop_assert!(p.iter().all(|&v| v <= p[imax]));
    }
}

/// Pearson's chi-square of sampled counts against the probabilities; with 4 degrees of
/// freedom the 0.999 quantile is 18.47.
#[test]
fn sample_frequencies_match_probabilities() {
    let z = [0.5, -1.0, 2.0, 0.0, 1.0];
    let t = 0.8;
    let mut p = [0.0; 5];
    boltzmann(&z, t, &mut p).unwrap();
    let mut rng = Rng::new(12345);
    let mut scratch = [0.0; 5];
    let n = 200_000;
    let mut counts = [0usize; 5];
    for _ in 0..n {
        counts[sample_boltzmann(&z, t, &mut rng, &mut scratch).unwrap()] += 1;
    }
    let chi2: f64 = counts
        .iter()
        .zip(&p)
        .map(|(&c, &pi)| {
            let e = pi * n as f64;
            (c as f64 - e).powi(2) / e
        })
        .sum();
    assert!(chi2 < 18.47, "chi2 = {chi2}, counts {counts:?}, p {p:?}");
}

#[test]
fn greedy_ties_are_uniform_and_seeded() {
    let z = [1.0, 5.0, 5.0, 5.0];
    let mut counts = [0usize; 4];
    let mut rng = Rng::new(9);
    let mut scratch = [0.0; 4];
    for _ in 0..30_000 {
        counts[sample_boltzmann(&z, 0.0, &mut rng, &mut scratch).unwrap()] += 1;
        counts[argmax_random_ties(&z, &mut rng).unwrap()] += 1;
    }
    assert_eq!(counts[0], 0);
    // Each of 3 ties expects 20 000 of 60 000; chi-square with 2 dof, 0.999 quantile 13.8.
    let chi2: f64 = counts[1..]
        .iter()
        .map(|&c| (c as f64 - 20_000.0).powi(2) / 20_000.0)
        .sum();
    assert!(chi2 < 13.8, "{counts:?}");
    // Same seed, same choices.
    let draw = |seed| {
        let mut rng = Rng::new(seed);
        (0..50)
            .map(|_| argmax_random_ties(&z, &mut rng).unwrap())
            .collect::<Vec<_>>()
    };
    assert_eq!(draw(4), draw(4));
}

#[test]
fn lrle_window_formula() {
    // ⌊ln 0.01 / ln 0.81⌋ = ⌊21.85⌋ = 21
    assert_eq!(Lrle::window_for(0.9, 0.9, 1024), 21);
    assert_eq!(Lrle::window_for(0.9, 0.9, 40), 10); // clipped to n_states / 4
    assert_eq!(Lrle::window_for(0.5, 0.5, 1024), 4); // ⌊3.32⌋ → at least 4
    assert_eq!(Lrle::window_for(0.0, 0.9, 1024), 4);
    assert_eq!(Lrle::window_for(1.0, 1.0, 1024), 256);
    assert_eq!(Lrle::window_for(1.0, 1.0, 8), 4);
    // γλ that is NaN or negative has no trace lifetime: the smallest window.
    assert_eq!(Lrle::window_for(f64::NAN, 0.9, 1024), 4);
    assert_eq!(Lrle::window_for(-0.5, 0.5, 1024), 4);
}

/// A hand-computed sequence with L = 4, T0 = 1.
#[test]
fn lrle_raises_and_resets_exactly() {
    let mut l = Lrle::new(4, 1.0).unwrap();
    // Fewer than L steps recorded: T0 whatever the states.
    for _ in 0..3 {
        l.record(1, 0.0).unwrap();
        assert_eq!(l.temperature_for(1), 1.0);
    }
    l.record(2, 0.0).unwrap(); // window [1, 1, 1, 2]: 2 distinct, ratio 2 — not > 2
    assert_eq!(l.temperature_for(1), 1.0);
    l.record(1, 0.0).unwrap(); // window [1, 1, 2, 1]: ratio 2 again
    assert_eq!(l.temperature_for(1), 1.0);
    l.record(1, -1.0).unwrap(); // [1, 2, 1, 1]
    l.record(1, 0.0).unwrap(); // [2, 1, 1, 1]
    l.record(1, 0.0).unwrap(); // [1, 1, 1, 1]: ratio 4, mean −0.25 ≤ 0 → T = 1 + 1
    assert_eq!(l.temperature_for(1), 2.0);
    assert_eq!(l.temperature_for(1), 3.0); // still looping: raised again
    assert_eq!(l.temperature_for(5), 1.0); // 5 not in the window: back to T0
    assert_eq!(l.temperature_for(1), 2.0);
    l.record(1, 4.0).unwrap(); // [1, 1, 1, 1], rewards −1, 0, 0, 4: mean 0.75 > 0
    assert_eq!(l.temperature_for(1), 1.0);
    // Rewards summing to a multiple of L (4 · 1): mean 1 > 0, no raise.
    for _ in 0..4 {
        l.record(1, 1.0).unwrap();
    }
    assert_eq!(l.temperature_for(1), 1.0);
    assert_eq!((l.window(), l.t0()), (4, 1.0));
    // The cap at 50.
    let mut l = Lrle::new(8, 49.0).unwrap();
    assert_eq!((l.window(), l.t0(), l.temperature()), (8, 49.0, 49.0));
    for _ in 0..8 {
        l.record(3, 0.0).unwrap();
    }
    assert_eq!(l.temperature_for(3), 50.0); // 49 + 0.25 · 8 = 51 → 50
    assert_eq!(l.temperature_for(3), 50.0);
    l.reset();
    assert_eq!(l.temperature(), 49.0);
    assert_eq!(l.temperature_for(3), 49.0);
    assert!(Lrle::new(0, 1.0).is_err());
    assert!(Lrle::new(4, -1.0).is_err());
}

#[test]
fn annealing_sequence() {
    let mut a = Annealing::new(2.0, 0.5, 0.25).unwrap();
    let seq: Vec<f64> = (0..5).map(|_| a.step()).collect();
    assert_eq!(seq, vec![1.5, 1.125, 0.84375, 0.6328125, 0.5]);
    a.reset();
    assert_eq!(a.temperature(), 2.0);
    assert!(Annealing::new(1.0, 2.0, 0.1).is_err());
    assert!(Annealing::new(1.0, 0.1, 1.5).is_err());
    assert!(Annealing::new(f64::NAN, 0.1, 0.1).is_err());
}

/// Regression: `Lrle::new` preallocated its whole window, so a large (user-given, e.g. from a
/// JSON override or a saved agent) `lrle_window` panicked with "capacity overflow" or aborted
/// on allocation instead of working. A window longer than any run simply never fills.
#[test]
fn issue_lrle_huge_window_panicked() {
    let mut l = Lrle::new(usize::MAX, 1.0).unwrap();
    for _ in 0..100 {
        l.record(3, -1.0).unwrap();
        assert_eq!(l.temperature_for(3), 1.0); // the window never fills: T stays T0
    }
    let mut l = Lrle::new(1 << 40, 2.0).unwrap();
    l.record(0, 0.0).unwrap();
    assert_eq!(l.temperature_for(0), 2.0);
}

/// Regression: a score difference that overflows `f64` (scores of opposite sign near
/// ±f64::MAX) was given probability 0 at every temperature, although at a temperature of the
/// same magnitude the exponent is moderate: Boltzmann([MAX, −MAX], T = MAX) is softmax([1, −1]).
#[test]
fn issue_overflowing_score_differences_lost_their_probability() {
    let low = (-2.0f64).exp() / (1.0 + (-2.0f64).exp()); // softmax([1, -1])[1]
    let mut p = [0.0; 2];
    for (z, t, expected) in [
        ([f64::MAX, -f64::MAX], f64::MAX, [1.0 - low, low]),
        ([-1e308, 1e308], 1e308, [low, 1.0 - low]),
        ([f64::MAX, -f64::MAX], 1.0, [1.0, 0.0]), // a truly huge exponent still gives 0
        ([f64::MAX, -f64::MAX], 5e-324, [1.0, 0.0]),
    ] {
        boltzmann(&z, t, &mut p).unwrap();
        assert_distribution(&p);
        for (got, want) in p.iter().zip(expected) {
            assert!(
                (got - want).abs() < 1e-12,
                "{z:?} at T = {t}: {p:?} vs {expected:?}"
            );
        }
    }
}

/// Subnormal and tiny temperatures give the exact softmax of the scaled differences: with
/// scores `0, −T, −2T, −3T` (exactly representable), `(z − max) / T` is `0, −1, −2, −3`, so
/// the probabilities are `e^−k / Σ e^−j`, computed here the same way, to the bit.
#[test]
fn subnormal_temperatures_give_the_exact_probabilities() {
    let weights: Vec<f64> = (0..4).map(|k| (-(k as f64)).exp()).collect();
    let sum: f64 = weights.iter().sum();
    let expected: Vec<f64> = weights.iter().map(|w| w / sum).collect();
    // 2^-1073 and 5e-324 are subnormal (1/T overflows); 2^-1022 is the smallest normal.
    // Powers of two, so that k·T and (z − max)/T are exact.
    for t in [
        2f64.powi(-1073),
        5e-324,
        f64::MIN_POSITIVE,
        2f64.powi(-1000),
    ] {
        let z: Vec<f64> = (0..4).map(|k| -(k as f64) * t).collect();
        // A permutation too: the maximum is not always first.
        let z_perm = [z[2], z[0], z[3], z[1]];
        let mut p = [0.0; 4];
        boltzmann(&z, t, &mut p).unwrap();
        assert_eq!(p.to_vec(), expected, "T = {t:e}");
        boltzmann(&z_perm, t, &mut p).unwrap();
        assert_eq!(
            p,
            [expected[2], expected[0], expected[3], expected[1]],
            "T = {t:e}"
        );
        // sample_boltzmann leaves the unnormalised weights in its scratch buffer.
        let mut scratch = [0.0; 4];
        sample_boltzmann(&z, t, &mut Rng::new(1), &mut scratch).unwrap();
        assert_eq!(scratch.to_vec(), weights, "T = {t:e}");
        // Shifted so that the maximum is not 0: (2 − k)·T, weights still e^−k.
        let shifted: Vec<f64> = (0..4).map(|k| (2 - k) as f64 * t).collect();
        sample_boltzmann(&shifted, t, &mut Rng::new(1), &mut scratch).unwrap();
        assert_eq!(scratch.to_vec(), weights, "T = {t:e}");
    }
    // Scores of opposite sign near ±f64::MAX at a subnormal temperature: the difference
    // overflows, the term-by-term form gives weight 0 to the smaller, never NaN.
    let mut p = [0.0; 3];
    boltzmann(&[-f64::MAX, f64::MAX, -f64::MAX], 5e-324, &mut p).unwrap();
    assert_eq!(p, [0.0, 1.0, 0.0]);
    // At T = f64::MAX the same scores differ by 2 in scaled units: p ∝ (e^-2, 1) (1/T is
    // subnormal, so the scaled scores carry its rounding: 1e-15).
    let mut p2 = [0.0; 2];
    boltzmann(&[-f64::MAX, f64::MAX], f64::MAX, &mut p2).unwrap();
    let w = (-2.0f64).exp();
    assert!((p2[0] - w / (w + 1.0)).abs() < 1e-15, "{p2:?}");
    assert!((p2[1] - 1.0 / (w + 1.0)).abs() < 1e-15, "{p2:?}");
}

/// The error for a non-finite score names that score, wherever it stands among finite ones
/// (the running maxima see four positions at a time: every position of two chunks is tried).
#[test]
fn a_non_finite_score_is_named_in_the_error() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for at in 0..8 {
            let mut z = [1.0, -2.0, 3.0, 0.5, -1.0, 2.0, 0.0, 4.0];
            z[at] = bad;
            let mut p = [0.0; 8];
            for err in [
                boltzmann(&z, 1.0, &mut p).unwrap_err(),
                sample_boltzmann(&z, 1.0, &mut Rng::new(0), &mut p).unwrap_err(),
                argmax_random_ties(&z, &mut Rng::new(0)).unwrap_err(),
            ] {
                match err {
                    Error::InvalidParameter { name, value, .. } => {
                        assert_eq!((name, value), ("scores", bad.to_string()), "at {at}");
                    }
                    other => panic!("{other:?}"),
                }
            }
        }
    }
}

/// A generator whose next `uniform()` is `bits · 2^-53`: xoshiro256++ outputs
/// `rotl(s0 + s3, 23) + s0`, so with `s0 = 0` the output is `rotl(s3, 23)`, and `uniform`
/// keeps its top 53 bits.
fn rng_drawing(bits: u64) -> Rng {
    let output = bits << 11;
    let rng = Rng::from_state([0, 1, 0, output.rotate_right(23)]).unwrap();
    assert_eq!(rng.clone().uniform(), bits as f64 / (1u64 << 53) as f64);
    rng
}

/// `sample` maps `u · total` to the index whose interval `[w_0 + … + w_(i−1), … + w_i)`
/// holds it: a draw exactly on a boundary belongs to the next weight, and zero weights own
/// no interval. When rounding leaves the largest draw beyond the last interval
/// (weights 0.1, 0.2, 0.7 sum to 1 but subtract to a little less), the answer is the last
/// *positive* weight, never a zero one after it.
#[test]
fn sample_intervals_boundaries_and_the_rounding_fallback() {
    let half = 1u64 << 52;
    let largest = (1u64 << 53) - 1;
    assert_eq!(sample(&[0.5, 0.5], &mut rng_drawing(half)), 1);
    assert_eq!(sample(&[0.5, 0.5], &mut rng_drawing(half - 1)), 0);
    assert_eq!(sample(&[0.5, 0.0, 0.5], &mut rng_drawing(half)), 2);
    assert_eq!(sample(&[0.0, 1.0, 0.0], &mut rng_drawing(0)), 1);
    assert_eq!(sample(&[0.0, 1.0, 0.0], &mut rng_drawing(largest)), 1);
    // The rounding case, checked here by replaying the subtraction.
    let w = [0.1, 0.2, 0.7, 0.0];
    let u = (largest as f64 / (1u64 << 53) as f64) * w.iter().sum::<f64>();
    assert!(u - 0.1 - 0.2 >= 0.7, "no rounding left over");
    assert_eq!(sample(&w, &mut rng_drawing(largest)), 2);
    assert_eq!(
        sample(&[0.0, 0.1, 0.2, 0.7, 0.0, 0.0], &mut rng_drawing(largest)),
        3
    );
}
