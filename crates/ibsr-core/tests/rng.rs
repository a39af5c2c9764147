//! The generator against reference implementations of SplitMix64 (its seeding) and
//! xoshiro256++ written here, and its state round trips.

use ibsr_core::{Error, Rng};

/// SplitMix64 (Steele, Lea, Flood 2014), the seeding generator of xoshiro.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// xoshiro256++ (Blackman, Vigna 2019), one output.
fn xoshiro256pp(s: &mut [u64; 4]) -> u64 {
    let out = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
    let t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = s[3].rotate_left(45);
    out
}

#[test]
fn state_and_outputs_follow_the_reference_algorithms() {
    for seed in [0u64, 1, 42, u64::MAX] {
        let mut sm = seed;
        let mut words = [0u64; 4];
        for w in &mut words {
            *w = splitmix64(&mut sm);
        }
        let mut rng = Rng::new(seed);
        assert_eq!(rng.state(), words, "seed {seed}");
        for _ in 0..100 {
            assert_eq!(rng.next_u64(), xoshiro256pp(&mut words));
        }
        assert_eq!(rng.state(), words);
    }
}

#[test]
fn the_state_round_trips_through_words_and_json() {
    let mut rng = Rng::new(7);
    for _ in 0..13 {
        rng.next_u64();
    }
    let mut from_words = Rng::from_state(rng.state()).unwrap();
    let json = serde_json::to_value(&rng).unwrap();
    assert_eq!(json, serde_json::json!({ "s": rng.state() }));
    let mut from_json: Rng = serde_json::from_value(json).unwrap();
    for _ in 0..50 {
        let x = rng.next_u64();
        assert_eq!(from_words.next_u64(), x);
        assert_eq!(from_json.next_u64(), x);
    }
    assert!(matches!(
        Rng::from_state([0; 4]),
        Err(Error::InvalidParameter {
            name: "rng_state",
            ..
        })
    ));
}

/// Φ(x), the standard normal distribution function, from Abramowitz & Stegun 7.1.26 for erf
/// (absolute error below 1.5e-7).
fn normal_cdf(x: f64) -> f64 {
    let z = x.abs() / std::f64::consts::SQRT_2;
    let t = 1.0 / (1.0 + 0.327_591_1 * z);
    let poly = t
        * (0.254_829_592
            + t * (-0.284_496_736
                + t * (1.421_413_741 + t * (-1.453_152_027 + t * 1.061_405_429))));
    let erf = 1.0 - poly * (-z * z).exp();
    if x >= 0.0 {
        0.5 * (1.0 + erf)
    } else {
        0.5 * (1.0 - erf)
    }
}

#[test]
fn standard_normal_draws_follow_the_normal_distribution_into_the_tails() {
    let n = 1_000_000;
    let mut rng = Rng::new(2024);
    let mut draws: Vec<f64> = (0..n).map(|_| rng.standard_normal()).collect();
    assert!(draws.iter().all(|x| x.is_finite()));
    // Kolmogorov–Smirnov: the largest gap between the empirical and the normal distribution
    // function, against the 1 % critical value 1.63/√n.
    draws.sort_by(f64::total_cmp);
    let ks = draws
        .iter()
        .enumerate()
        .map(|(i, &x)| {
            let f = normal_cdf(x);
            (f - i as f64 / n as f64).max((i + 1) as f64 / n as f64 - f)
        })
        .fold(0.0, f64::max);
    assert!(ks < 1.63 / (n as f64).sqrt(), "KS statistic {ks}");
    // The tails, beyond the ziggurat's base strip (|x| > 3.654, drawn by its own tail
    // method) and further: counts within five standard deviations of their expectations.
    for bound in [2.0, 3.0, 3.654, 4.0, 4.5] {
        let p = 2.0 * (1.0 - normal_cdf(bound));
        let expected = p * n as f64;
        let sd = (expected * (1.0 - p)).sqrt();
        let count = draws.iter().filter(|x| x.abs() > bound).count() as f64;
        assert!(
            (count - expected).abs() <= 5.0 * sd,
            "|x| > {bound}: {count} draws, expected {expected:.1} ± {sd:.1}"
        );
    }
    // Symmetric: as many below −1 as above 1.
    let (below, above) = (
        draws.iter().filter(|&&x| x < -1.0).count() as f64,
        draws.iter().filter(|&&x| x > 1.0).count() as f64,
    );
    assert!((below - above).abs() <= 5.0 * (below + above).sqrt());
}

#[test]
fn standard_normal_is_a_function_of_the_state() {
    let (mut a, mut b) = (Rng::new(5), Rng::new(5));
    for _ in 0..10_000 {
        assert_eq!(a.standard_normal().to_bits(), b.standard_normal().to_bits());
    }
    assert_eq!(a.state(), b.state());
}
