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
    cone_reading_among(apex, axis, half_aperture, range, targets.iter())
}

fn cone_reading_among<'a>(
    apex: [f64; 2],
    axis: f64,
    half_aperture: f64,
    range: f64,
    targets: impl Iterator<Item = &'a SonarTarget>,
) -> f64 {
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
    for t in targets {
        if aabb_distance(&t.aabb, p) >= best {
            continue; // nothing of this obstacle can beat the current reading
        }
        let proj = t.shape.project_point(&t.pose, p, true);
        if proj.is_inside {
            return 0.0;
        }
        let u = proj.point - p;
        let d = u.length();
        if d >= best {
            continue; // the edge-ray hits are at least as far as the closest point
        }
        if u.dot(dir) >= cos_half * d {
            best = d;
            continue; // the closest point lies in the cone: nothing in the cone is nearer
        }
        for ray in &edges {
            if let Some(toi) = t.shape.cast_ray(&t.pose, ray, best, true) {
                best = best.min(toi);
            }
        }
    }
    f64::from(best).min(range)
}

/// Scenes with more colliders than this get a per-ring pre-selection of the nearby ones.
const PRESELECT_ABOVE: usize = 32;

/// All 16 readings of a robot at `pose` (its own body is never a target).
///
/// In scenes with many colliders (ROS maps), the colliders within reach of any cone (range
/// plus the largest sonar offset from the rotation centre) are selected once per ring, so
/// each cone only examines those.
pub fn ring_readings(pose: Pose, targets: &[SonarTarget], out: &mut [f64; N_SONARS]) {
    let cone = |m: &crate::robot::SonarMount, near: &mut dyn Iterator<Item = &SonarTarget>| {
        let apex = pose.transform_point([m.x, m.y]);
        cone_reading_among(
            apex,
            pose.theta + m.angle,
            SONAR_APERTURE / 2.0,
            SONAR_RANGE,
            near,
        )
    };
    if targets.len() <= PRESELECT_ABOVE {
        for (reading, m) in out.iter_mut().zip(SONAR_MOUNTS.iter()) {
            *reading = cone(m, &mut targets.iter());
        }
        return;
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
    for (reading, m) in out.iter_mut().zip(SONAR_MOUNTS.iter()) {
        *reading = cone(m, &mut near.iter().copied());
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
        Ok(())
    }

    /// Whether the noise does anything.
    pub fn is_active(&self) -> bool {
        self.range_std > 0.0 || self.dropout > 0.0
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
