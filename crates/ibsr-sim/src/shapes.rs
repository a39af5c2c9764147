//! Geometry: the scene's rectangles ([`Obstacle`]) and the robot body, and their parry shapes
//! (single precision, like rapier2d). Scenes, cells and the world build on this module; it
//! depends on none of them.

use rapier2d::math::{Pose as RPose, Vector};
use rapier2d::parry::query::intersection_test;
use rapier2d::parry::shape::Cuboid;

use crate::pose::Pose;
use crate::robot::{BODY_LENGTH, BODY_OFFSET, BODY_WIDTH};
use serde::{Deserialize, Serialize};

/// A rectangular wall or obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    /// Centre `[x, y]` (m).
    #[serde(deserialize_with = "exactly_two")]
    pub center: [f64; 2],
    /// Extent along the rectangle's own x and y axes, before rotation (m).
    #[serde(deserialize_with = "exactly_two")]
    pub size: [f64; 2],
    /// Rotation about the centre (degrees, counter-clockwise).
    #[serde(default)]
    pub angle_deg: f64,
}

/// Reads a pair `[x, y]`, rejecting a list of any other length (serde's fixed-size arrays
/// take the first two elements and let some formats, TOML's among them, drop the rest).
pub(crate) fn exactly_two<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[f64; 2], D::Error> {
    let values = Vec::<f64>::deserialize(d)?;
    <[f64; 2]>::try_from(values.as_slice()).map_err(|_| {
        serde::de::Error::invalid_length(values.len(), &"exactly two numbers `[x, y]`")
    })
}

impl Obstacle {
    /// An axis-aligned obstacle.
    pub fn axis_aligned(center: [f64; 2], size: [f64; 2]) -> Self {
        Obstacle {
            center,
            size,
            angle_deg: 0.0,
        }
    }

    /// The rotation in radians.
    pub fn angle(&self) -> f64 {
        self.angle_deg.to_radians()
    }

    /// The four corners, counter-clockwise.
    pub fn corners(&self) -> [[f64; 2]; 4] {
        let (s, c) = self.angle().sin_cos();
        let (hx, hy) = (self.size[0] / 2.0, self.size[1] / 2.0);
        [[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]].map(|[x, y]| {
            [
                self.center[0] + c * x - s * y,
                self.center[1] + s * x + c * y,
            ]
        })
    }

    /// The axis-aligned bounding box `[[x_min, x_max], [y_min, y_max]]` of the corners.
    ///
    /// ```
    /// use ibsr_sim::Obstacle;
    /// let o = Obstacle { center: [1.0, 2.0], size: [2.0, 2.0], angle_deg: 45.0 };
    /// let [[x0, x1], [y0, y1]] = o.bounds();
    /// let r = 2f64.sqrt();
    /// assert!((x0 - (1.0 - r)).abs() < 1e-12 && (x1 - (1.0 + r)).abs() < 1e-12);
    /// assert!((y0 - (2.0 - r)).abs() < 1e-12 && (y1 - (2.0 + r)).abs() < 1e-12);
    /// ```
    pub fn bounds(&self) -> [[f64; 2]; 2] {
        let corners = self.corners();
        [0, 1].map(|axis| {
            corners
                .iter()
                .fold([f64::INFINITY, f64::NEG_INFINITY], |[lo, hi], c| {
                    [lo.min(c[axis]), hi.max(c[axis])]
                })
        })
    }

    /// Whether the point lies inside or on the rectangle.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        let (s, c) = self.angle().sin_cos();
        let (dx, dy) = (p[0] - self.center[0], p[1] - self.center[1]);
        let (lx, ly) = (c * dx + s * dy, -s * dx + c * dy);
        lx.abs() <= self.size[0] / 2.0 && ly.abs() <= self.size[1] / 2.0
    }
}

/// An obstacle as a parry cuboid and its pose.
pub(crate) fn obstacle_shape(o: &Obstacle) -> (RPose, Cuboid) {
    (
        RPose::new(
            Vector::new(o.center[0] as f32, o.center[1] as f32),
            o.angle() as f32,
        ),
        Cuboid::new(Vector::new(o.size[0] as f32 / 2.0, o.size[1] as f32 / 2.0)),
    )
}

/// The robot body's cuboid.
pub(crate) fn body_cuboid() -> Cuboid {
    Cuboid::new(Vector::new(
        BODY_LENGTH as f32 / 2.0,
        BODY_WIDTH as f32 / 2.0,
    ))
}

/// The body box's offset in the robot frame.
pub(crate) fn body_offset() -> Vector {
    Vector::new(-BODY_OFFSET as f32, 0.0)
}

/// The world pose of the body box when the robot is at `pose`.
pub(crate) fn body_pose(pose: Pose) -> RPose {
    let p = pose.transform_point([-BODY_OFFSET, 0.0]);
    RPose::new(Vector::new(p[0] as f32, p[1] as f32), pose.theta as f32)
}

/// Whether the robot's body at `pose` overlaps obstacle `o`.
pub(crate) fn robot_overlaps(pose: Pose, o: &Obstacle) -> bool {
    let (opose, oshape) = obstacle_shape(o);
    intersection_test(&body_pose(pose), &body_cuboid(), &opose, &oshape)
        .map(|r| r.intersecting)
        .unwrap_or(true)
}
