//! The sonar ring: exact nearest-obstacle distance inside each 30° cone (docs/design.md §4).
//!
//! A fan of rays misses thin obstacles that fall between its rays. For a convex obstacle C
//! and a cone K (apex p, half-angle < 90°), the nearest point of C ∩ K to p is either the
//! nearest point of C to p, when that point lies in K, or otherwise lies on one of K's two
//! edge rays (the distance is convex and its minimiser over C ∩ K sits on K's boundary), where
//! the first hit of the ray is the answer. So each cone costs, per nearby obstacle, one point
//! projection and at most two ray casts — all parry queries — and is exact.

use rapier2d::math::{Pose as RPose, Vector};
use rapier2d::parry::bounding_volume::Aabb;
use rapier2d::parry::query::{PointProjection, PointQuery, Ray, RayCast, RayIntersection};
use rapier2d::parry::shape::{Ball, Cuboid, Shape};

use crate::error::{Result, SimError};
use crate::pose::Pose;
use crate::robot::{N_SONARS, SONAR_APERTURE, SONAR_MOUNTS, SONAR_RANGE};
use crate::scene::Obstacle;
use crate::target_grid::TargetGrid;
use ibsr_core::Rng;

/// The shape of a sonar target: a box (walls, obstacles, box movers) or a disk (disk
/// movers). An enum rather than a `dyn Shape` so that the cone queries dispatch without a
/// virtual call and the boxes' queries stay the ones the readings have always used.
#[derive(Debug, Clone, Copy)]
enum TargetShape {
    Cuboid(Cuboid),
    Ball(Ball),
}

impl TargetShape {
    fn as_shape(&self) -> &dyn Shape {
        match self {
            TargetShape::Cuboid(c) => c,
            TargetShape::Ball(b) => b,
        }
    }

    fn project_point(&self, pose: &RPose, p: Vector) -> PointProjection {
        match self {
            TargetShape::Cuboid(c) => c.project_point(pose, p, true),
            TargetShape::Ball(b) => b.project_point(pose, p, true),
        }
    }

    fn cast_ray(&self, pose: &RPose, ray: &Ray, max: f32) -> Option<f32> {
        match self {
            TargetShape::Cuboid(c) => c.cast_ray(pose, ray, max, true),
            TargetShape::Ball(b) => b.cast_ray(pose, ray, max, true),
        }
    }

    fn cast_ray_and_get_normal(
        &self,
        pose: &RPose,
        ray: &Ray,
        max: f32,
    ) -> Option<RayIntersection> {
        match self {
            TargetShape::Cuboid(c) => c.cast_ray_and_get_normal(pose, ray, max, true),
            TargetShape::Ball(b) => b.cast_ray_and_get_normal(pose, ray, max, true),
        }
    }
}

/// An obstacle prepared for sonar queries: a box ([`SonarTarget::new`]) or a disk
/// ([`SonarTarget::disk`]), at a fixed pose (a mover gets a new target wherever it is).
#[derive(Debug, Clone)]
pub struct SonarTarget {
    pose: RPose,
    shape: TargetShape,
    aabb: Aabb,
}

impl SonarTarget {
    /// Prepares a scene rectangle.
    pub fn new(o: &Obstacle) -> Self {
        let (pose, shape) = crate::shapes::obstacle_shape(o);
        let aabb = shape.aabb(&pose);
        SonarTarget {
            pose,
            shape: TargetShape::Cuboid(shape),
            aabb,
        }
    }

    /// Prepares a disk of `radius` (m) centred on `center`.
    ///
    /// ```
    /// use ibsr_sim::sonar::{SonarTarget, cone_reading};
    /// // A disk of radius 0.25 centred 0.75 m ahead: its near edge is 0.5 m away.
    /// let disk = SonarTarget::disk([0.75, 0.0], 0.25);
    /// let r = cone_reading([0.0, 0.0], 0.0, 15f64.to_radians(), 1.0, &[disk]);
    /// assert!((r - 0.5).abs() < 1e-6);
    /// ```
    pub fn disk(center: [f64; 2], radius: f64) -> Self {
        let pose = RPose::from_translation(Vector::new(center[0] as f32, center[1] as f32));
        let ball = Ball::new(radius as f32);
        SonarTarget {
            aabb: ball.aabb(&pose),
            pose,
            shape: TargetShape::Ball(ball),
        }
    }

    /// The centre `[x, y]` of the target's shape (m, single precision).
    pub fn centre(&self) -> [f64; 2] {
        let t = self.pose.translation;
        [f64::from(t.x), f64::from(t.y)]
    }

    /// The obstacle's pose.
    pub(crate) fn pose(&self) -> &RPose {
        &self.pose
    }

    /// The obstacle's shape.
    pub(crate) fn shape(&self) -> &dyn Shape {
        self.shape.as_shape()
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
        let proj = t.shape.project_point(&t.pose, p);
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
                if let Some(hit) = t.shape.cast_ray_and_get_normal(&t.pose, ray, best)
                    && hit.time_of_impact < best
                {
                    best = hit.time_of_impact;
                    incidence = (-hit.normal.dot(ray.dir)).clamp(-1.0, 1.0).abs().acos();
                }
            } else if let Some(toi) = t.shape.cast_ray(&t.pose, ray, best) {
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
    ring(pose, targets, &[], out, None);
}

/// [`ring_readings`] over two sets of targets: the scene's `statics` (pre-selected by
/// distance as in [`ring_readings`]) and its `movers` where they are now (few: every cone
/// examines each).
///
/// ```
/// use ibsr_sim::{Pose, sonar::{SonarTarget, ring_readings, ring_readings_with_movers}};
/// let wall = SonarTarget::new(&ibsr_sim::Obstacle::axis_aligned([2.0, 0.0], [0.1, 4.0]));
/// let disk = SonarTarget::disk([0.9, 0.0], 0.1);
/// let (mut alone, mut both) = ([0.0; 16], [0.0; 16]);
/// ring_readings(Pose::new(0.0, 0.0, 0.0), &[wall.clone()], &mut alone);
/// ring_readings_with_movers(Pose::new(0.0, 0.0, 0.0), &[wall], &[disk], &mut both);
/// // Sonars 3 and 4 look ahead (±10°): the wall is out of range, the disk is not.
/// assert_eq!(alone[3], 1.0);
/// assert!(both[3] < 0.7 && both[4] < 0.7);
/// ```
pub fn ring_readings_with_movers(
    pose: Pose,
    statics: &[SonarTarget],
    movers: &[SonarTarget],
    out: &mut [f64; N_SONARS],
) {
    ring(pose, statics, movers, out, None);
}

/// [`ring_readings`], and each echo's angle of incidence (rad, as
/// [`cone_reading_with_incidence`]) into `incidences`.
pub fn ring_readings_with_incidence(
    pose: Pose,
    targets: &[SonarTarget],
    out: &mut [f64; N_SONARS],
    incidences: &mut [f64; N_SONARS],
) {
    ring(pose, targets, &[], out, Some(incidences));
}

/// [`ring_readings_with_incidence`] over the scene's `statics` and its `movers` (as
/// [`ring_readings_with_movers`]).
pub fn ring_readings_with_movers_and_incidence(
    pose: Pose,
    statics: &[SonarTarget],
    movers: &[SonarTarget],
    out: &mut [f64; N_SONARS],
    incidences: &mut [f64; N_SONARS],
) {
    ring(pose, statics, movers, out, Some(incidences));
}

fn ring(
    pose: Pose,
    targets: &[SonarTarget],
    movers: &[SonarTarget],
    out: &mut [f64; N_SONARS],
    incidences: Option<&mut [f64; N_SONARS]>,
) {
    ring_indexed(pose, targets, None, movers, out, incidences);
}

/// [`ring`] with the static targets' grid, if the scene has one (the pre-selection then
/// examines the targets of the cells in reach, in the same order as a scan: the same
/// readings, bit for bit).
pub(crate) fn ring_indexed(
    pose: Pose,
    targets: &[SonarTarget],
    grid: Option<&TargetGrid>,
    movers: &[SonarTarget],
    out: &mut [f64; N_SONARS],
    incidences: Option<&mut [f64; N_SONARS]>,
) {
    if targets.len() <= PRESELECT_ABOVE {
        return ring_among(pose, targets.iter().chain(movers), out, incidences);
    }
    let offset = SONAR_MOUNTS
        .iter()
        .map(|m| m.x.hypot(m.y))
        .fold(0.0, f64::max);
    let reach = (SONAR_RANGE + offset + 1e-3) as f32;
    let centre = Vector::new(pose.x as f32, pose.y as f32);
    let in_reach = |t: &&SonarTarget| aabb_distance(&t.aabb, centre) <= reach;
    let near: Vec<&SonarTarget> = match grid {
        Some(grid) => {
            let mut candidates = Vec::new();
            grid.near(centre, reach, &mut candidates);
            candidates
                .iter()
                .map(|&k| &targets[k])
                .filter(in_reach)
                .collect()
        }
        None => targets.iter().filter(in_reach).collect(),
    };
    ring_among(pose, near.iter().copied().chain(movers), out, incidences);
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
    /// Standard deviation of the additive Gaussian range noise of an echo (m); 0 = none. A
    /// reading at the range (no echo) has none: noise there would make phantom echoes just
    /// short of the range.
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
    /// Range noise perturbs echoes only: a reading at the range (no echo) stays there, as a
    /// sonar that hears nothing reports its range. Its normal deviate is drawn all the same,
    /// so that every reading draws the same numbers whatever the readings are.
    pub fn apply(&self, readings: &mut [f64], range: f64, rng: &mut Rng) {
        if !self.is_active() {
            return; // draw nothing: noise-free runs consume no random numbers
        }
        for r in readings.iter_mut() {
            if self.dropout > 0.0 && rng.uniform() < self.dropout {
                *r = range;
            } else if self.range_std > 0.0 {
                let deviate = rng.normal();
                if *r < range {
                    *r = (*r + self.range_std * deviate).clamp(0.0, range);
                }
            }
        }
    }
}
