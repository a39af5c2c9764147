//! Noisy wheel odometry: the odometry motion model of Thrun, Burgard & Fox, *Probabilistic
//! Robotics* (MIT Press, 2005), ch. 5.4 (`sample_motion_model_odometry`, table 5.6), and a
//! dead-reckoning integrator that drifts as a real robot's odometry does (docs/design.md §11).
//!
//! The motion between two odometry poses `(x, y, θ)` → `(x', y', θ')` is decomposed into a
//! rotation, a straight translation and a second rotation:
//!
//! ```text
//! δrot1  = atan2(y' − y, x' − x) − θ
//! δtrans = √((x' − x)² + (y' − y)²)
//! δrot2  = θ' − θ − δrot1
//! ```
//!
//! Each part is perturbed by zero-mean Gaussian noise with the variances
//!
//! ```text
//! Var(ε_rot1)  = α1·δrot1² + α2·δtrans²
//! Var(ε_trans) = α3·δtrans² + α4·(δrot1² + δrot2²)
//! Var(ε_rot2)  = α1·δrot2² + α2·δtrans²
//! ```
//!
//! (α1: rotation noise from rotation, α2: rotation noise from translation, α3: translation
//! noise from translation, α4: translation noise from rotation), and the noisy increment is
//! applied to a pose: `x'' = x + δ̂trans·cos(θ + δ̂rot1)`, `y'' = y + δ̂trans·sin(θ + δ̂rot1)`,
//! `θ'' = θ + δ̂rot1 + δ̂rot2`.
//!
//! Two refinements keep the model sane for a differential drive, which can reverse and turn
//! on the spot:
//! - a backward motion (|δrot1| > π/2) is decomposed as a negative translation with
//!   rotations by the supplementary angles (the same motion; otherwise reversing would count
//!   as two half turns and draw huge rotation noise);
//! - for translations shorter than [`MIN_TRANSLATION`] the direction of travel is
//!   meaningless (a millimetre of slip during a turn on the spot would make δrot1 anything),
//!   so the noise variances are those of a turn on the spot by the whole heading change
//!   (δrot1 taken as 0, δrot2 as θ' − θ); the mean motion stays the exact decomposition.

use ibsr_core::Rng;

use crate::error::Result;
use std::f64::consts::PI;

use crate::pose::{Pose, wrap_angle};

/// Below this translation (m) an increment's noise is that of a turn on the spot.
pub const MIN_TRANSLATION: f64 = 0.01;

/// One motion increment in the odometry model's parameters: rotate by `rot1`, drive `trans`
/// straight ahead (negative = backwards), rotate by `rot2`.
///
/// ```
/// use ibsr_sim::{odometry::OdometryIncrement, Pose};
/// let inc = OdometryIncrement::between(Pose::new(0.0, 0.0, 0.0), Pose::new(0.0, 1.0, 0.0));
/// assert!((inc.rot1 - std::f64::consts::FRAC_PI_2).abs() < 1e-12 && (inc.trans - 1.0).abs() < 1e-12);
/// let end = inc.apply(Pose::new(0.0, 0.0, 0.0));
/// assert!(end.x.abs() < 1e-12 && (end.y - 1.0).abs() < 1e-12 && end.theta.abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OdometryIncrement {
    /// First rotation δrot1 (rad), in `[-π/2, π/2]`.
    pub rot1: f64,
    /// Translation δtrans (m); negative for a backward motion.
    pub trans: f64,
    /// Second rotation δrot2 (rad), in `(-π, π]`.
    pub rot2: f64,
}

impl OdometryIncrement {
    /// The increment that takes `prev` to `next` (both in the same frame).
    pub fn between(prev: Pose, next: Pose) -> Self {
        let (dx, dy) = (next.x - prev.x, next.y - prev.y);
        let trans = dx.hypot(dy);
        let turn = wrap_angle(next.theta - prev.theta);
        if trans == 0.0 {
            return OdometryIncrement {
                rot1: 0.0,
                trans: 0.0,
                rot2: turn,
            };
        }
        let rot1 = wrap_angle(dy.atan2(dx) - prev.theta);
        let (rot1, trans) = if rot1.abs() > std::f64::consts::FRAC_PI_2 {
            (wrap_angle(rot1 - std::f64::consts::PI), -trans) // driving backwards
        } else {
            (rot1, trans)
        };
        OdometryIncrement {
            rot1,
            trans,
            rot2: wrap_angle(turn - rot1),
        }
    }

    /// `pose` moved by this increment (heading wrapped into `(-π, π]`).
    #[inline]
    pub fn apply(&self, pose: Pose) -> Pose {
        // libm's, not the C library's: faster, and the same bits on every platform.
        let (s, c) = libm::sincos(pose.theta + self.rot1);
        let theta = pose.theta + self.rot1 + self.rot2;
        // Headings and rotations are wrapped, so one turn either way wraps this sum (the
        // general `wrap_angle`, a floating-point remainder, costs more in a filter's loop).
        let theta = if (-PI..=PI).contains(&theta) && theta != -PI {
            theta
        } else {
            wrap_angle(theta)
        };
        Pose::new(pose.x + self.trans * c, pose.y + self.trans * s, theta)
    }
}

/// The four α parameters of the odometry motion model (see the [module docs](self)); all
/// zero (the default) turns the noise off.
///
/// ```
/// use ibsr_core::Rng;
/// use ibsr_sim::{odometry::OdometryNoise, Pose};
/// let noise = OdometryNoise::new([0.05, 0.01, 0.05, 0.01])?;
/// let (prev, next) = (Pose::new(0.0, 0.0, 0.0), Pose::new(0.1, 0.0, 0.0));
/// let moved = noise.sample(Pose::new(1.0, 1.0, 0.0), prev, next, &mut Rng::new(3));
/// assert!((moved.x - 1.1).abs() < 0.05 && (moved.y - 1.0).abs() < 0.05);
/// assert!(OdometryNoise::new([0.0, -1.0, 0.0, 0.0]).is_err());
/// # Ok::<(), ibsr_sim::SimError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OdometryNoise {
    /// `[α1, α2, α3, α4]`: rotation from rotation, rotation from translation (rad²/m²),
    /// translation from translation, translation from rotation (m²/rad²). Finite and >= 0.
    pub alpha: [f64; 4],
}

impl OdometryNoise {
    /// Validated noise parameters.
    pub fn new(alpha: [f64; 4]) -> Result<Self> {
        let noise = OdometryNoise { alpha };
        noise.validate()?;
        Ok(noise)
    }

    /// Checks that every α is finite, >= 0 and at most [`crate::error::MAX_PARAMETER`] (the
    /// error names `alpha[i]`).
    pub fn validate(&self) -> Result<()> {
        self.check("alpha")
    }

    /// [`OdometryNoise::validate`], naming the parameters `{field}[i]` (for configurations
    /// that nest the noise under another name).
    pub(crate) fn check(&self, field: &str) -> Result<()> {
        for (i, &a) in self.alpha.iter().enumerate() {
            crate::error::check_non_negative(&format!("{field}[{i}]"), a)?;
        }
        Ok(())
    }

    /// Whether the noise does anything (some α > 0).
    pub fn is_active(&self) -> bool {
        self.alpha.iter().any(|&a| a > 0.0)
    }

    /// The standard deviations of the noise of `(rot1, trans, rot2)` for an increment.
    pub fn std_devs(&self, inc: &OdometryIncrement) -> [f64; 3] {
        let [a1, a2, a3, a4] = self.alpha;
        let (r1, r2) = if inc.trans.abs() < MIN_TRANSLATION {
            (0.0, inc.rot1 + inc.rot2) // a turn on the spot: see the module docs
        } else {
            (inc.rot1, inc.rot2)
        };
        let t2 = inc.trans * inc.trans;
        [
            (a1 * r1 * r1 + a2 * t2).sqrt(),
            (a3 * t2 + a4 * (r1 * r1 + r2 * r2)).sqrt(),
            (a1 * r2 * r2 + a2 * t2).sqrt(),
        ]
    }

    /// A noisy version of `inc`: each part plus a zero-mean Gaussian of the model's variance.
    /// Draws three standard normal deviates from `rng` ([`Rng::standard_normal`], for rot1,
    /// trans and rot2 in that order), or nothing when the noise is off.
    #[inline]
    pub fn perturb(&self, inc: &OdometryIncrement, rng: &mut Rng) -> OdometryIncrement {
        if !self.is_active() {
            return *inc;
        }
        perturb_by(inc, self.std_devs(inc), rng)
    }

    /// Moves every pose of `poses` by its own noisy sample of `inc`, drawing from `rng` as
    /// [`OdometryNoise::perturb`] does pose by pose (the same poses as
    /// `*p = self.perturb(inc, rng).apply(*p)` for each in turn): a particle filter's motion
    /// update, with the noise's standard deviations computed once for all the poses.
    pub fn move_all(&self, inc: &OdometryIncrement, poses: &mut [Pose], rng: &mut Rng) {
        if !self.is_active() {
            for p in poses {
                *p = inc.apply(*p);
            }
            return;
        }
        let std_devs = self.std_devs(inc);
        for p in poses {
            *p = perturb_by(inc, std_devs, rng).apply(*p);
        }
    }

    /// `pose` moved by a noisy sample of the motion that odometry measured from `prev` to
    /// `next` (Thrun et al., table 5.6): what a particle filter's motion update draws per
    /// particle.
    pub fn sample(&self, pose: Pose, prev: Pose, next: Pose, rng: &mut Rng) -> Pose {
        self.perturb(&OdometryIncrement::between(prev, next), rng)
            .apply(pose)
    }
}

/// `inc` plus zero-mean Gaussians of standard deviations `[rot1, trans, rot2]`.
#[inline]
fn perturb_by(inc: &OdometryIncrement, std_devs: [f64; 3], rng: &mut Rng) -> OdometryIncrement {
    let [s1, st, s2] = std_devs;
    let n1 = rng.standard_normal();
    let n2 = rng.standard_normal();
    let n3 = rng.standard_normal();
    OdometryIncrement {
        rot1: inc.rot1 + s1 * n1,
        trans: inc.trans + st * n2,
        rot2: inc.rot2 + s2 * n3,
    }
}

/// Dead reckoning from noisy wheel odometry: fed the robot's true pose after every step, it
/// keeps an estimate that integrates each true increment with the motion model's noise, so
/// that the estimate drifts away from the truth as the robot travels.
///
/// ```
/// use ibsr_core::Rng;
/// use ibsr_sim::{odometry::{DeadReckoning, OdometryNoise}, Pose};
/// let mut odo = DeadReckoning::new(Pose::new(0.0, 0.0, 0.0), OdometryNoise::new([0.0, 0.0, 0.1, 0.0])?);
/// let mut rng = Rng::new(1);
/// for k in 1..=10 {
///     odo.advance(Pose::new(0.1 * k as f64, 0.0, 0.0), &mut rng);
/// }
/// assert!((odo.distance() - 1.0).abs() < 1e-12);
/// assert!(odo.estimate().y.abs() < 1e-12 && (odo.estimate().x - 1.0).abs() < 0.5);
/// # Ok::<(), ibsr_sim::SimError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct DeadReckoning {
    noise: OdometryNoise,
    truth: Pose,
    estimate: Pose,
    distance: f64,
}

impl DeadReckoning {
    /// Starts at the known pose `start` (the estimate equals the truth there).
    pub fn new(start: Pose, noise: OdometryNoise) -> Self {
        DeadReckoning {
            noise,
            truth: start,
            estimate: start,
            distance: 0.0,
        }
    }

    /// Integrates the true motion from the last true pose to `truth` with noise; returns the
    /// new estimate.
    pub fn advance(&mut self, truth: Pose, rng: &mut Rng) -> Pose {
        let inc = OdometryIncrement::between(self.truth, truth);
        self.distance += inc.trans.abs();
        self.estimate = self.noise.perturb(&inc, rng).apply(self.estimate);
        self.truth = truth;
        self.estimate
    }

    /// The odometry estimate of the pose.
    pub fn estimate(&self) -> Pose {
        self.estimate
    }

    /// The true pose last given to [`DeadReckoning::advance`] (or the start).
    pub fn truth(&self) -> Pose {
        self.truth
    }

    /// The distance travelled so far (m, the sum of the true increments' |δtrans|).
    pub fn distance(&self) -> f64 {
        self.distance
    }
}
