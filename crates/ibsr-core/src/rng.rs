//! The seeded random number generator every stochastic part of ibsr draws from.
//!
//! One algorithm (xoshiro256++, seeded through SplitMix64 by `seed_from_u64`) and one way to
//! turn its output into floats, so that the same seed gives bit-identical results in any
//! process and on any platform.

use rand_core::{Rng as _, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};

/// ibsr's random number generator: xoshiro256++. Serialises as rand_xoshiro does, to the
/// object `{"s": [w0, w1, w2, w3]}` of its four state words.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Rng(Xoshiro256PlusPlus);

/// The serialised form of a xoshiro256++ generator (rand_xoshiro's `serde` feature).
#[derive(Serialize, Deserialize)]
struct StateWords {
    s: [u64; 4],
}

impl Rng {
    /// A generator determined entirely by `seed`.
    pub fn new(seed: u64) -> Self {
        Rng(Xoshiro256PlusPlus::seed_from_u64(seed))
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }

    /// A uniform `f64` in `[0, 1)`, with 53 random bits.
    #[inline]
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// A uniform integer in `0..n` (`n > 0`), by Lemire's multiply-shift (bias below 2^-64 · n).
    #[inline]
    pub fn below(&mut self, n: usize) -> usize {
        debug_assert!(n > 0);
        ((self.next_u64() as u128 * n as u128) >> 64) as usize
    }

    /// A standard normal draw (Box–Muller; one of the pair is discarded for simplicity).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform(); // in (0, 1]
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }

    /// A standard normal draw by the ziggurat method (rand_distr's `StandardNormal`,
    /// Doornik's ZIGNOR variant): one 64-bit word for 98.5 % of the draws, a few more (and, in
    /// the tail, the standard library's `exp` or `ln`) for the rest, so several times cheaper
    /// than [`Rng::normal`]. A different stream from [`Rng::normal`]'s for the same seed: the
    /// odometry motion model, which a particle filter samples three times per particle and
    /// step, uses this one.
    ///
    /// ```
    /// use ibsr_core::Rng;
    /// let mut rng = Rng::new(7);
    /// let n = 100_000;
    /// let draws: Vec<f64> = (0..n).map(|_| rng.standard_normal()).collect();
    /// let mean = draws.iter().sum::<f64>() / n as f64;
    /// let var = draws.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    /// assert!(mean.abs() < 0.02 && (var - 1.0).abs() < 0.02);
    /// assert_eq!(Rng::new(7).standard_normal(), draws[0]); // same seed, same draw
    /// ```
    #[inline]
    pub fn standard_normal(&mut self) -> f64 {
        rand_distr::Distribution::<f64>::sample(&rand_distr::StandardNormal, &mut self.0)
    }

    /// The generator's full internal state (the four xoshiro256++ words), for saving.
    ///
    /// ```
    /// use ibsr_core::Rng;
    /// let mut rng = Rng::new(3);
    /// let mut copy = Rng::from_state(rng.state())?;
    /// assert_eq!(copy.next_u64(), rng.next_u64());
    /// # Ok::<(), ibsr_core::Error>(())
    /// ```
    pub fn state(&self) -> [u64; 4] {
        // rand_xoshiro exposes its state only through its serde form.
        let value = serde_json::to_value(&self.0).expect("a xoshiro state serialises");
        serde_json::from_value::<StateWords>(value)
            .expect("a xoshiro state is four words")
            .s
    }

    /// A generator continuing exactly from a state returned by [`Rng::state`].
    /// The all-zero state (which xoshiro cannot leave) is rejected.
    pub fn from_state(state: [u64; 4]) -> crate::Result<Self> {
        if state == [0; 4] {
            return Err(crate::Error::invalid(
                "rng_state",
                "[0, 0, 0, 0]",
                "xoshiro256++ state must not be all zero",
            ));
        }
        let value = serde_json::to_value(StateWords { s: state }).expect("four words serialise");
        Ok(Rng(
            serde_json::from_value(value).expect("four words are a xoshiro state")
        ))
    }

    /// An independent stream for sub-task `index` (a run, an episode), derived from `seed`.
    pub fn derive(seed: u64, index: u64) -> Self {
        // SplitMix64 finaliser of (seed, index): distinct indices give unrelated streams.
        let mut z = seed ^ index.wrapping_add(1).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        Rng::new(z ^ (z >> 31))
    }
}
