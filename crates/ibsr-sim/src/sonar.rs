//! The sonar ring: exact nearest-obstacle distance inside each 30° cone (docs/design.md §4).
//!
//! A fan of rays misses thin obstacles that fall between its rays. For a convex obstacle C
//! and a cone K (apex p, half-angle < 90°), the nearest point of C ∩ K to p is either the
//! nearest point of C to p, when that point lies in K, or otherwise lies on one of K's two
//! edge rays (the distance is convex and its minimiser over C ∩ K sits on K's boundary), where
//! the first hit of the ray is the answer. So each cone costs, per nearby obstacle, one point
//! projection and at most two ray casts — all parry queries — and is exact.

use rapier2d::math::Vector;
use rapier2d::parry::bounding_volume::Aabb;
use rapier2d::parry::query::{PointQuery, Ray, RayCast};
use rapier2d::parry::shape::Cuboid;

use crate::error::{Result, SimError};
use crate::pose::Pose;
use crate::robot::{N_SONARS, SONAR_APERTURE, SONAR_MOUNTS, SONAR_RANGE};
use crate::scene::Obstacle;
use ibsr_core::Rng;

/// A static obstacle prepared for sonar queries.
#[derive(Debug, Clone)]
pub struct SonarTarget {
    pose: rapier2d::math::Pose,
    shape: Cuboid,
    aabb: Aabb,
}

impl SonarTarget {
    /// Prepares a scene rectangle.
    pub fn new(o: &Obstacle) -> Self {
        let (pose, shape) = crate::shapes::obstacle_shape(o);
        let aabb = shape.aabb(&pose);
        SonarTarget { pose, shape, aabb }
    }

    /// The obstacle's pose.
    pub(crate) fn pose(&self) -> &rapier2d::math::Pose {
        &self.pose
    }

    /// The obstacle's shape.
    pub(crate) fn shape(&self) -> &Cuboid {
        &self.shape
    }

    /// The obstacle's bounding box.
    pub(crate) fn aabb(&self) -> &Aabb {
        &self.aabb
    }
}

/// Distance from a point to an AABB (0 inside).
#[inline]
pub(crate) fn aabb_distance(aabb: &Aabb, p: Vector) -> f32 {
    let d = (aabb.mins - p).max(p - aabb.maxs).max(Vector::ZERO);
    d.length()
}

/// The reading of one cone: the distance from `apex` to the nearest point of any target
/// inside the cone of axis angle `axis` (rad) and half-angle `half_aperture`, capped at
/// `range`.
pub fn cone_reading(
    apex: [f64; 2],
    axis: f64,
    half_aperture: f64,
    range: f64,
    targets: &[SonarTarget],
) -> f64 {
    cone_reading_among(apex, axis, half_aperture, range, targets.iter(), false).0
}

/// The reading of a cone as [`cone_reading`], and the echo's angle of incidence (rad, in
/// `[0, π/2]`): 0 when the nearest point inside the cone is the obstacle's nearest point to
/// the apex (the echo returns along the surface normal, or from a corner), otherwise the
/// angle between the cone's edge ray and the normal of the face it hits; 0 without an echo.
pub fn cone_reading_with_incidence(
    apex: [f64; 2],
    axis: f64,
    half_aperture: f64,
    range: f64,
    targets: &[SonarTarget],
) -> (f64, f64) {
    cone_reading_among(apex, axis, half_aperture, range, targets.iter(), true)
}

fn cone_reading_among<'a>(
    apex: [f64; 2],
    axis: f64,
    half_aperture: f64,
    range: f64,
    targets: impl Iterator<Item = &'a SonarTarget>,
    with_incidence: bool,
) -> (f64, f64) {
    let p = Vector::new(apex[0] as f32, apex[1] as f32);
    let (s, c) = axis.sin_cos();
    let dir = Vector::new(c as f32, s as f32);
    let cos_half = half_aperture.cos() as f32;
    let (se, ce) = (axis + half_aperture).sin_cos();
    let (sw, cw) = (axis - half_aperture).sin_cos();
    let edges = [
        Ray::new(p, Vector::new(ce as f32, se as f32)),
        Ray::new(p, Vector::new(cw as f32, sw as f32)),
    ];
    let mut best = range as f32;
    let mut incidence = 0.0f32;
    for t in targets {
        if aabb_distance(&t.aabb, p) >= best {
            continue; // nothing of this obstacle can beat the current reading
        }
        let proj = t.shape.project_point(&t.pose, p, true);
        if proj.is_inside {
            return (0.0, 0.0);
        }
        let u = proj.point - p;
        let d = u.length();
        if d >= best {
            continue; // the edge-ray hits are at least as far as the closest point
        }
        if u.dot(dir) >= cos_half * d {
            best = d;
            incidence = 0.0;
            continue; // the closest point lies in the cone: nothing in the cone is nearer
        }
        for ray in &edges {
            if with_incidence {
                // The normal only when asked for: the plain cast is what the readings have
                // always used, so readings stay bit-identical.
                if let Some(hit) = t.shape.cast_ray_and_get_normal(&t.pose, ray, best, true)
                    && hit.time_of_impact < best
                {
                    best = hit.time_of_impact;
                    incidence = (-hit.normal.dot(ray.dir)).clamp(-1.0, 1.0).abs().acos();
                }
            } else if let Some(toi) = t.shape.cast_ray(&t.pose, ray, best, true) {
                best = best.min(toi);
            }
        }
    }
    (f64::from(best).min(range), f64::from(incidence))
}

/// Scenes with more colliders than this get a per-ring pre-selection of the nearby ones.
const PRESELECT_ABOVE: usize = 32;

/// All 16 readings of a robot at `pose` (its own body is never a target).
///
/// In scenes with many colliders (ROS maps), the colliders within reach of any cone (range
/// plus the largest sonar offset from the rotation centre) are selected once per ring, so
/// each cone only examines those.
pub fn ring_readings(pose: Pose, targets: &[SonarTarget], out: &mut [f64; N_SONARS]) {
    ring(pose, targets, out, None);
}

/// [`ring_readings`], and each echo's angle of incidence (rad, as
/// [`cone_reading_with_incidence`]) into `incidences`.
pub fn ring_readings_with_incidence(
    pose: Pose,
    targets: &[SonarTarget],
    out: &mut [f64; N_SONARS],
    incidences: &mut [f64; N_SONARS],
) {
    ring(pose, targets, out, Some(incidences));
}

fn ring(
    pose: Pose,
    targets: &[SonarTarget],
    out: &mut [f64; N_SONARS],
    incidences: Option<&mut [f64; N_SONARS]>,
) {
    if targets.len() <= PRESELECT_ABOVE {
        return ring_among(pose, targets.iter(), out, incidences);
    }
    let offset = SONAR_MOUNTS
        .iter()
        .map(|m| m.x.hypot(m.y))
        .fold(0.0, f64::max);
    let reach = (SONAR_RANGE + offset + 1e-3) as f32;
    let centre = Vector::new(pose.x as f32, pose.y as f32);
    let near: Vec<&SonarTarget> = targets
        .iter()
        .filter(|t| aabb_distance(&t.aabb, centre) <= reach)
        .collect();
    ring_among(pose, near.iter().copied(), out, incidences);
}

/// Every cone of the ring over the targets `near`.
fn ring_among<'a>(
    pose: Pose,
    near: impl Iterator<Item = &'a SonarTarget> + Clone,
    out: &mut [f64; N_SONARS],
    mut incidences: Option<&mut [f64; N_SONARS]>,
) {
    let with_incidence = incidences.is_some();
    for (k, m) in SONAR_MOUNTS.iter().enumerate() {
        let apex = pose.transform_point([m.x, m.y]);
        let (reading, incidence) = cone_reading_among(
            apex,
            pose.theta + m.angle,
            SONAR_APERTURE / 2.0,
            SONAR_RANGE,
            near.clone(),
            with_incidence,
        );
        out[k] = reading;
        if let Some(angles) = incidences.as_deref_mut() {
            angles[k] = incidence;
        }
    }
}

/// Number of readings strictly below the safe distance `d`.
pub fn count_within(readings: &[f64], d: f64) -> usize {
    readings.iter().filter(|&&r| r < d).count()
}

/// Optional sonar noise, off by default: Gaussian range noise and dropouts (a dropped echo
/// reads the full range, as a real sonar that hears nothing).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SonarNoise {
    /// Standard deviation of the additive Gaussian range noise (m); 0 = none.
    pub range_std: f64,
    /// Probability that a reading drops out (reads the range); 0 = never.
    pub dropout: f64,
    /// Specular misses: a reading whose echo meets the surface at incidence φ reads the
    /// range with probability `specular · sin²φ` (0 = never, the default; at most 1 at
    /// grazing incidence; docs/design.md §4). A smooth wall seen at a slant reflects the
    /// pulse away from the sensor; seen head on, it always echoes.
    pub specular: f64,
}

impl SonarNoise {
    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        crate::error::check_non_negative("noise.range_std", self.range_std)?;
        if !(self.dropout.is_finite() && (0.0..=1.0).contains(&self.dropout)) {
            return Err(SimError::invalid(
                "noise.dropout",
                self.dropout,
                "must be a probability in [0, 1]",
            ));
        }
        if !(self.specular.is_finite() && (0.0..=1.0).contains(&self.specular)) {
            return Err(SimError::invalid(
                "noise.specular",
                self.specular,
                "must be a probability in [0, 1]",
            ));
        }
        Ok(())
    }

    /// Whether the noise does anything.
    pub fn is_active(&self) -> bool {
        self.range_std > 0.0 || self.dropout > 0.0 || self.specular > 0.0
    }

    /// The probability that an echo at incidence `phi` (rad) is a specular miss.
    pub fn specular_miss_probability(&self, phi: f64) -> f64 {
        self.specular * phi.sin().powi(2)
    }

    /// Specular misses (see [`SonarNoise::specular`]): each reading below the range whose
    /// echo had incidence `incidences[k]` becomes the range with its miss probability. Draws
    /// one uniform per reading below the range, nothing when `specular` is 0.
    ///
    /// ```
    /// use ibsr_core::Rng;
    /// use ibsr_sim::SonarNoise;
    /// let noise = SonarNoise { specular: 1.0, ..SonarNoise::default() };
    /// let mut readings = [0.5, 0.5];
    /// // Head on: always an echo; at grazing incidence: always a miss.
    /// noise.apply_specular(&mut readings, &[0.0, std::f64::consts::FRAC_PI_2], 1.0, &mut Rng::new(1));
    /// assert_eq!(readings, [0.5, 1.0]);
    /// ```
    pub fn apply_specular(
        &self,
        readings: &mut [f64],
        incidences: &[f64],
        range: f64,
        rng: &mut Rng,
    ) {
        if self.specular <= 0.0 {
            return;
        }
        for (r, &phi) in readings.iter_mut().zip(incidences) {
            if *r < range && rng.uniform() < self.specular_miss_probability(phi) {
                *r = range;
            }
        }
    }

    /// Applies the noise to every reading, drawing from `rng`; results stay in `[0, range]`.
    pub fn apply(&self, readings: &mut [f64], range: f64, rng: &mut Rng) {
        if !self.is_active() {
            return; // draw nothing: noise-free runs consume no random numbers
        }
        for r in readings.iter_mut() {
            if self.dropout > 0.0 && rng.uniform() < self.dropout {
                *r = range;
            } else if self.range_std > 0.0 {
                *r = (*r + self.range_std * rng.normal()).clamp(0.0, range);
            }
        }
    }
}
