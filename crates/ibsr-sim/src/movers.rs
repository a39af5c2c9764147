//! Moving obstacles (`[[movers]]` in a scene file, docs/design.md §5.1): a box or a disk that
//! travels along waypoints at a constant speed, and where it is at simulated time `t`.
//!
//! A mover's position is a pure function of the clock ([`Mover::position_at`]), not state
//! integrated step by step: the world asks where each mover is at the end of every physics
//! sub-step, so two runs with the same seed see every mover at the same place, bit for bit,
//! whatever the step sizes were before.
//!
//! The path runs through the waypoints in order at `speed` m/s, starting at the first
//! waypoint at `t = -phase`:
//! - [`MoverMode::Loop`]: after the last waypoint the mover goes straight back to the first
//!   one and starts again (a closed polygon, period `perimeter / speed`);
//! - [`MoverMode::Bounce`]: at the last waypoint it turns round and retraces the path back to
//!   the first (period `2 · length / speed`).
//!
//! A box keeps its `angle_deg` while it moves (it translates, never turns).
//!
//! ```
//! use ibsr_sim::movers::{Mover, MoverMode, MoverShape};
//! let m = Mover {
//!     shape: MoverShape::Disk { radius: 0.2 },
//!     waypoints: vec![[1.0, 1.0], [3.0, 1.0]],
//!     speed: 0.5,
//!     mode: MoverMode::Bounce,
//!     phase: 0.0,
//! };
//! assert_eq!(m.position_at(0.0), [1.0, 1.0]);
//! assert_eq!(m.position_at(2.0), [2.0, 1.0]); // 1 m along
//! assert_eq!(m.position_at(6.0), [2.0, 1.0]); // on its way back
//! assert_eq!(m.period(), 8.0);
//! ```

use serde::{Deserialize, Serialize};

use crate::pose::Pose;
use crate::scene::{MAX_ANGLE_DEG, MIN_LENGTH, Obstacle};

/// The most movers a scene may have: each is a rapier body, and every sub-step moves it and
/// tests it for contact with the robot.
pub const MAX_MOVERS: usize = 256;
/// The most waypoints of one mover.
pub const MAX_WAYPOINTS: usize = 1024;
/// The fastest mover (m/s): twice the Pioneer's top speed (`WHEEL_RADIUS · MAX_WHEEL_SPEED`
/// = 1.1993 m/s), rounded up. Rapier's speculative contacts are sized for the robot's and
/// the movers' speeds together (see [`crate::World`]), and a faster mover would cross the
/// robot's 0.43 m body within a few sub-steps.
pub const MAX_MOVER_SPEED: f64 = 2.4;
/// The largest `phase` (s).
pub const MAX_PHASE: f64 = 1e6;

/// How a mover's path continues after its last waypoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MoverMode {
    /// Straight back to the first waypoint, then round again (a closed path).
    #[default]
    Loop,
    /// Back along the same waypoints to the first one, then forward again.
    Bounce,
}

/// The shape of a mover.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MoverShape {
    /// A rectangle of `size` (m, along its own axes), turned by `angle_deg` about its centre.
    Box {
        /// Extent along the box's own x and y axes (m).
        size: [f64; 2],
        /// Rotation (degrees, counter-clockwise); constant while the box moves.
        angle_deg: f64,
    },
    /// A disk.
    Disk {
        /// Radius (m).
        radius: f64,
    },
}

/// A moving obstacle: its shape, its path and its timing (see the [module documentation](self)).
///
/// In a scene file, `shape = "box"` takes `size = [w, h]` and an optional `angle_deg`
/// (default 0), `shape = "disk"` takes `radius`; `mode` is optional (default `"loop"`) and so
/// is `phase` (default 0).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "MoverFields", into = "MoverFields")]
pub struct Mover {
    /// Its shape (centred on the position on the path).
    pub shape: MoverShape,
    /// The path's corners `[x, y]` (m), at least two, inside the area.
    pub waypoints: Vec<[f64; 2]>,
    /// Speed along the path (m/s), in `(0, MAX_MOVER_SPEED]`.
    pub speed: f64,
    /// What happens after the last waypoint.
    pub mode: MoverMode,
    /// Time offset (s, in `[0, MAX_PHASE]`): at `t = 0` the mover is where a mover without
    /// phase is at `t = phase`.
    pub phase: f64,
}

/// The shape's name as a scene file writes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
enum ShapeName {
    Box,
    Disk,
}

/// A mover as a scene file writes it: one flat table, the shape's fields beside the path's.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct MoverFields {
    shape: ShapeName,
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "optional_pair"
    )]
    size: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    angle_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    radius: Option<f64>,
    #[serde(deserialize_with = "pairs")]
    waypoints: Vec<[f64; 2]>,
    speed: f64,
    #[serde(default)]
    mode: MoverMode,
    #[serde(default)]
    phase: f64,
}

fn optional_pair<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    crate::shapes::exactly_two(d).map(Some)
}

/// A list of `[x, y]` pairs, each of exactly two numbers.
fn pairs<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<[f64; 2]>, D::Error> {
    let lists = Vec::<Vec<f64>>::deserialize(d)?;
    lists
        .iter()
        .map(|p| {
            <[f64; 2]>::try_from(p.as_slice()).map_err(|_| {
                serde::de::Error::invalid_length(
                    p.len(),
                    &"waypoints of exactly two numbers `[x, y]`",
                )
            })
        })
        .collect()
}

impl TryFrom<MoverFields> for Mover {
    type Error = String;

    /// The mover of a file's table; the shape's fields must match `shape` (messages quote
    /// key names only, in backticks, as every scene-file syntax error).
    fn try_from(f: MoverFields) -> Result<Self, String> {
        let shape = match f.shape {
            ShapeName::Box => {
                if f.radius.is_some() {
                    return Err("a `box` mover takes `size` (and `angle_deg`), not `radius`".into());
                }
                let size = f
                    .size
                    .ok_or("a `box` mover needs `size` (two numbers, [w, h])".to_string())?;
                MoverShape::Box {
                    size,
                    angle_deg: f.angle_deg.unwrap_or(0.0),
                }
            }
            ShapeName::Disk => {
                if f.size.is_some() || f.angle_deg.is_some() {
                    return Err("a `disk` mover takes `radius`, not `size` or `angle_deg`".into());
                }
                MoverShape::Disk {
                    radius: f
                        .radius
                        .ok_or("a `disk` mover needs `radius`".to_string())?,
                }
            }
        };
        Ok(Mover {
            shape,
            waypoints: f.waypoints,
            speed: f.speed,
            mode: f.mode,
            phase: f.phase,
        })
    }
}

impl From<Mover> for MoverFields {
    fn from(m: Mover) -> Self {
        let (shape, size, angle_deg, radius) = match m.shape {
            MoverShape::Box { size, angle_deg } => {
                (ShapeName::Box, Some(size), Some(angle_deg), None)
            }
            MoverShape::Disk { radius } => (ShapeName::Disk, None, None, Some(radius)),
        };
        MoverFields {
            shape,
            size,
            angle_deg,
            radius,
            waypoints: m.waypoints,
            speed: m.speed,
            mode: m.mode,
            phase: m.phase,
        }
    }
}

impl Mover {
    /// The path's legs, in travel order: consecutive waypoints, and for [`MoverMode::Loop`]
    /// the closing leg from the last waypoint back to the first.
    fn legs(&self) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
        let closing = match self.mode {
            MoverMode::Loop => self.waypoints.last().zip(self.waypoints.first()),
            MoverMode::Bounce => None,
        };
        self.waypoints
            .windows(2)
            .map(|w| (w[0], w[1]))
            .chain(closing.map(|(a, b)| (*a, *b)))
    }

    /// The length (m) of one pass through the waypoints: the closed polygon's perimeter for
    /// [`MoverMode::Loop`], the open polyline's length for [`MoverMode::Bounce`].
    pub fn path_length(&self) -> f64 {
        Track::new(self).length
    }

    /// The time (s) after which the motion repeats: `path_length / speed` for a loop, twice
    /// that for a bounce (there and back).
    pub fn period(&self) -> f64 {
        match self.mode {
            MoverMode::Loop => self.path_length() / self.speed,
            MoverMode::Bounce => 2.0 * self.path_length() / self.speed,
        }
    }

    /// The centre's position `[x, y]` (m) at simulated time `t` (s): `speed · (t + phase)`
    /// metres along the path (see the [module documentation](self)), linear along each leg.
    ///
    /// ```
    /// use ibsr_sim::movers::{Mover, MoverMode, MoverShape};
    /// // A 1 m square, anticlockwise from (1, 1), at 0.5 m/s: 8 s per lap.
    /// let square = Mover {
    ///     shape: MoverShape::Box { size: [0.2, 0.2], angle_deg: 0.0 },
    ///     waypoints: vec![[1.0, 1.0], [2.0, 1.0], [2.0, 2.0], [1.0, 2.0]],
    ///     speed: 0.5,
    ///     mode: MoverMode::Loop,
    ///     phase: 0.0,
    /// };
    /// assert_eq!(square.position_at(3.0), [2.0, 1.5]);
    /// assert_eq!(square.position_at(7.0), [1.0, 1.5]); // on the closing leg
    /// assert_eq!(square.position_at(11.0), [2.0, 1.5]); // one lap later
    /// ```
    pub fn position_at(&self, t: f64) -> [f64; 2] {
        Track::new(self).position_at(t)
    }

    /// The mover at time `t` as a rectangle, for a box; `None` for a disk.
    pub fn box_at(&self, t: f64) -> Option<Obstacle> {
        match self.shape {
            MoverShape::Box { size, angle_deg } => Some(Obstacle {
                center: self.position_at(t),
                size,
                angle_deg,
            }),
            MoverShape::Disk { .. } => None,
        }
    }

    /// The radius (m) of the smallest disk about the centre that holds the shape.
    pub fn bounding_radius(&self) -> f64 {
        match self.shape {
            MoverShape::Box { size, .. } => size[0].hypot(size[1]) / 2.0,
            MoverShape::Disk { radius } => radius,
        }
    }

    /// The mover centred on `p`, as a sonar (and contact) target.
    fn target_at(&self, p: [f64; 2]) -> crate::sonar::SonarTarget {
        match self.shape {
            MoverShape::Box { size, angle_deg } => crate::sonar::SonarTarget::new(&Obstacle {
                center: p,
                size,
                angle_deg,
            }),
            MoverShape::Disk { radius } => crate::sonar::SonarTarget::disk(p, radius),
        }
    }

    /// The rapier pose of the mover centred on `p` (single precision, like rapier).
    fn rapier_pose(&self, p: [f64; 2]) -> rapier2d::math::Pose {
        use rapier2d::math::{Pose as RPose, Vector};
        let centre = Vector::new(p[0] as f32, p[1] as f32);
        match self.shape {
            MoverShape::Box { angle_deg, .. } => RPose::new(centre, angle_deg.to_radians() as f32),
            MoverShape::Disk { .. } => RPose::from_translation(centre),
        }
    }

    /// The mover's parry shape (single precision, like rapier).
    pub(crate) fn parry_shape(&self) -> rapier2d::parry::shape::SharedShape {
        use rapier2d::parry::shape::SharedShape;
        match self.shape {
            MoverShape::Box { size, .. } => {
                SharedShape::cuboid(size[0] as f32 / 2.0, size[1] as f32 / 2.0)
            }
            MoverShape::Disk { radius } => SharedShape::ball(radius as f32),
        }
    }
}

/// A mover's path with the lengths of its legs computed once, for the world's every
/// sub-step; [`Mover::position_at`] builds one per call, so both give the same bits.
#[derive(Debug, Clone)]
pub(crate) struct Track {
    mover: Mover,
    /// The legs in travel order (see `Mover::legs`) and their lengths.
    legs: Vec<([f64; 2], [f64; 2], f64)>,
    length: f64,
}

impl Track {
    pub fn new(mover: &Mover) -> Track {
        let legs: Vec<_> = mover
            .legs()
            .map(|(a, b)| (a, b, (b[0] - a[0]).hypot(b[1] - a[1])))
            .collect();
        Track {
            length: legs.iter().map(|l| l.2).sum(),
            legs,
            mover: mover.clone(),
        }
    }

    /// See [`Mover::position_at`].
    pub fn position_at(&self, t: f64) -> [f64; 2] {
        let m = &self.mover;
        let length = self.length;
        let first = m.waypoints.first().copied().unwrap_or([0.0, 0.0]);
        if length.is_nan() || length <= 0.0 {
            return first;
        }
        let travelled = m.speed * (t + m.phase);
        let mut s = match m.mode {
            MoverMode::Loop => travelled.rem_euclid(length),
            MoverMode::Bounce => {
                let s = travelled.rem_euclid(2.0 * length);
                if s > length { 2.0 * length - s } else { s }
            }
        };
        let mut last = first;
        for &(a, b, leg) in &self.legs {
            if s <= leg && leg > 0.0 {
                let f = s / leg;
                return [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])];
            }
            s -= leg;
            last = b;
        }
        last // rounding left `s` a hair beyond the path's end
    }

    /// The mover at time `t`: its rapier pose and its sonar (and contact) target.
    pub fn placed_at(&self, t: f64) -> (rapier2d::math::Pose, crate::sonar::SonarTarget) {
        let p = self.position_at(t);
        (self.mover.rapier_pose(p), self.mover.target_at(p))
    }

    /// The fastest of `tracks` (m/s; 0 without any).
    pub fn fastest(tracks: &[Track]) -> f64 {
        tracks.iter().map(|t| t.mover.speed).fold(0.0, f64::max)
    }
}

/// Checks a scene's movers: `Err((field, message))` names the first bad field as a scene
/// file writes it (`movers[2].speed`). The limits are in [`crate::scene::SceneParts::validate`].
pub(crate) fn check(
    movers: &[Mover],
    width: f64,
    height: f64,
    start: Pose,
) -> Result<(), (String, String)> {
    if movers.len() > MAX_MOVERS {
        return Err((
            "movers".into(),
            format!(
                "{} movers, more than the limit of {MAX_MOVERS}",
                movers.len()
            ),
        ));
    }
    let max_size = width.max(height);
    let within = |field: String, v: f64, min: f64, min_open: bool, max: f64| {
        let above_min = if min_open { v > min } else { v >= min };
        if v.is_finite() && above_min && v <= max {
            Ok(())
        } else {
            let low = if min_open { "(" } else { "[" };
            Err((
                field,
                format!("must be a finite number in {low}{min}, {max}], got {v}"),
            ))
        }
    };
    for (i, m) in movers.iter().enumerate() {
        let field = |name: &str| format!("movers[{i}].{name}");
        match m.shape {
            MoverShape::Box { size, angle_deg } => {
                for v in size {
                    within(field("size"), v, MIN_LENGTH, false, max_size)?;
                }
                within(
                    field("angle_deg"),
                    angle_deg,
                    -MAX_ANGLE_DEG,
                    false,
                    MAX_ANGLE_DEG,
                )?;
            }
            MoverShape::Disk { radius } => {
                within(field("radius"), radius, MIN_LENGTH, false, max_size / 2.0)?;
            }
        }
        let n = m.waypoints.len();
        if !(2..=MAX_WAYPOINTS).contains(&n) {
            return Err((
                field("waypoints"),
                format!("{n} waypoints; a mover needs 2 to {MAX_WAYPOINTS}"),
            ));
        }
        for (k, p) in m.waypoints.iter().enumerate() {
            let inside = p[0].is_finite()
                && p[1].is_finite()
                && (0.0..=width).contains(&p[0])
                && (0.0..=height).contains(&p[1]);
            if !inside {
                return Err((
                    format!("movers[{i}].waypoints[{k}]"),
                    format!(
                        "({}, {}) lies outside the area [0, {width}] x [0, {height}]",
                        p[0], p[1]
                    ),
                ));
            }
        }
        let length = m.path_length();
        if length.is_nan() || length < MIN_LENGTH {
            return Err((
                field("waypoints"),
                format!(
                    "the path is {length} m long: a mover needs a path of at least {MIN_LENGTH} m"
                ),
            ));
        }
        within(field("speed"), m.speed, 0.0, true, MAX_MOVER_SPEED)?;
        within(field("phase"), m.phase, 0.0, false, MAX_PHASE)?;
        if overlaps_robot(m, 0.0, start) {
            return Err((
                format!("movers[{i}]"),
                format!(
                    "at t = 0 it is at ({}, {}) and overlaps the robot's body at its start pose",
                    m.position_at(0.0)[0],
                    m.position_at(0.0)[1]
                ),
            ));
        }
    }
    Ok(())
}

/// Whether mover `m` at time `t` overlaps the robot's body at `pose`.
pub(crate) fn overlaps_robot(m: &Mover, t: f64, pose: Pose) -> bool {
    let (mpose, shape) = (m.rapier_pose(m.position_at(t)), m.parry_shape());
    rapier2d::parry::query::intersection_test(
        &crate::shapes::body_pose(pose),
        &crate::shapes::body_cuboid(),
        &mpose,
        shape.as_ref(),
    )
    .map(|r| r.intersecting)
    .unwrap_or(true)
}
