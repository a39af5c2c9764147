//! Boltzmann (softmax) selection, stable at every temperature.

use crate::error::{Error, Result};
use crate::rng::Rng;

/// Checks a temperature: finite and `≥ 0` (0 means greedy).
#[inline]
pub fn check_temperature(temperature: f64) -> Result<f64> {
    if temperature.is_finite() && temperature >= 0.0 {
        Ok(temperature)
    } else {
        Err(Error::invalid(
            "temperature",
            temperature,
            "must be a finite number >= 0",
        ))
    }
}

/// Checks the temperature, the scores and the length of the buffer `name` of the weights
/// (one per score), in that order; returns the temperature and the largest score.
#[inline]
fn check_inputs(
    z: &[f64],
    temperature: f64,
    name: &'static str,
    buffer_len: usize,
) -> Result<(f64, f64)> {
    let t = check_temperature(temperature)?;
    let max = check_scores(z)?;
    if buffer_len != z.len() {
        return Err(Error::ShapeMismatch {
            name,
            expected: format!("{} values", z.len()),
            actual: format!("{buffer_len} values"),
        });
    }
    Ok((t, max))
}

#[inline]
fn check_scores(z: &[f64]) -> Result<f64> {
    if z.is_empty() {
        return Err(Error::ShapeMismatch {
            name: "scores",
            expected: "at least one value".into(),
            actual: "0 values".into(),
        });
    }
    // Four independent running maxima: a single chain of dependent `max` operations would
    // cost more than the rest of a 9-action selection. Finiteness is checked alongside
    // (a NaN never wins `v > m`, so it must be caught here); the error path finds the culprit.
    let mut m = [f64::NEG_INFINITY; 4];
    let mut all_finite = true;
    for chunk in z.chunks(4) {
        for (mj, &v) in m.iter_mut().zip(chunk) {
            *mj = if v > *mj { v } else { *mj };
            all_finite &= v.is_finite();
        }
    }
    if !all_finite {
        let bad = z
            .iter()
            .find(|v| !v.is_finite())
            .copied()
            .unwrap_or(f64::NAN);
        return Err(Error::invalid("scores", bad, "every score must be finite"));
    }
    let max01 = if m[1] > m[0] { m[1] } else { m[0] };
    let max23 = if m[3] > m[2] { m[3] } else { m[2] };
    let max = if max23 > max01 { max23 } else { max01 };
    Ok(max)
}

/// Writes the Boltzmann distribution `p_a ∝ exp((z_a − max z) / T)` into `out`.
///
/// `T = 0` is the greedy limit: probability spread evenly over the maximal scores. Shifting by
/// `max z` keeps every exponent `≤ 0`, so nothing overflows whatever the scores; a difference
/// that overflows (scores of opposite sign near ±f64::MAX) is divided by `T` term by term,
/// and an exponent that underflows (`T = 1e-300`) gives probability 0, never NaN; the maximal
/// score always has weight 1, so the normaliser is `≥ 1`. Errors: `T < 0`, NaN or infinite; a non-finite score; `out` of
/// another length than `z`.
///
/// ```
/// let mut p = [0.0; 3];
/// ibsr_core::select::boltzmann(&[1.0, 1.0, 0.0], 0.0, &mut p)?;
/// assert_eq!(p, [0.5, 0.5, 0.0]);
/// ibsr_core::select::boltzmann(&[1e308, -1e308, 0.0], 1e-300, &mut p)?;
/// assert_eq!(p, [1.0, 0.0, 0.0]);
/// # Ok::<(), ibsr_core::Error>(())
/// ```
pub fn boltzmann(z: &[f64], temperature: f64, out: &mut [f64]) -> Result<()> {
    let (t, max) = check_inputs(z, temperature, "out", out.len())?;
    let sum = weights(z, max, t, out);
    for p in out.iter_mut() {
        *p /= sum;
    }
    Ok(())
}

/// Unnormalised weights into `out`; returns their sum (≥ 1).
#[inline]
fn weights(z: &[f64], max: f64, t: f64, out: &mut [f64]) -> f64 {
    let mut sum = 0.0;
    if t == 0.0 {
        for (o, &v) in out.iter_mut().zip(z) {
            *o = if v == max { 1.0 } else { 0.0 };
            sum += *o;
        }
    } else {
        // (v − max) ≤ 0, so exp ≤ 1: no overflow. A difference that overflows to −∞ (scores
        // of opposite sign near ±f64::MAX) is scaled term by term instead, v/T − max/T, which
        // is finite when T is as large as the scores and −∞ (weight 0) otherwise; the terms
        // have opposite signs, so this is never ∞ − ∞.
        let inv_t = 1.0 / t;
        if inv_t.is_finite() {
            for (o, &v) in out.iter_mut().zip(z) {
                let d = v - max;
                let x = if d == f64::NEG_INFINITY {
                    v * inv_t - max * inv_t
                } else {
                    d * inv_t
                };
                *o = x.exp();
                sum += *o;
            }
        } else {
            // Subnormal T: 1/T = ∞ and 0 · ∞ would be NaN, while 0 / T = 0. A difference
            // that overflows needs |v| > 2^970, and v/T − max/T is then −∞ like (v − max)/T
            // itself: no term-by-term form is needed here.
            for (o, &v) in out.iter_mut().zip(z) {
                *o = ((v - max) / t).exp();
                sum += *o;
            }
        }
    }
    sum
}

/// Draws an index with probability proportional to `weights` (non-negative, finite, sum > 0)
/// using exactly one uniform draw.
#[inline]
pub fn sample(weights: &[f64], rng: &mut Rng) -> usize {
    let total: f64 = weights.iter().sum();
    let mut u = rng.uniform() * total;
    debug_assert!(total > 0.0);
    let mut last_positive = 0;
    for (i, &w) in weights.iter().enumerate() {
        if w > 0.0 {
            if u < w {
                return i;
            }
            u -= w;
            last_positive = i;
        }
    }
    // Rounding left u ≥ 0 after the last weight: the last positive weight is the answer.
    last_positive
}

/// Draws an action from `Boltzmann(z, T)` with one draw from `rng`; `scratch` (same length as
/// `z`) receives the unnormalised weights. `T = 0` picks uniformly among the maximal scores.
pub fn sample_boltzmann(
    z: &[f64],
    temperature: f64,
    rng: &mut Rng,
    scratch: &mut [f64],
) -> Result<usize> {
    let (t, max) = check_inputs(z, temperature, "scratch", scratch.len())?;
    weights(z, max, t, scratch);
    Ok(sample(scratch, rng))
}

/// The index of the largest score, ties broken uniformly at random with one draw from `rng`.
/// Errors on an empty or non-finite `z`.
pub fn argmax_random_ties(z: &[f64], rng: &mut Rng) -> Result<usize> {
    let max = check_scores(z)?;
    let ties = z.iter().filter(|&&v| v == max).count();
    let k = rng.below(ties);
    Ok(z.iter()
        .enumerate()
        .filter(|&(_, &v)| v == max)
        .nth(k)
        .map(|(i, _)| i)
        .expect("k < number of ties"))
}
