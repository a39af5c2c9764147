//! Scene rectangles and the robot body as parry shapes (single precision, like rapier2d).

use rapier2d::math::{Pose as RPose, Vector};
use rapier2d::parry::query::intersection_test;
use rapier2d::parry::shape::Cuboid;

use crate::pose::Pose;
use crate::robot::{BODY_LENGTH, BODY_OFFSET, BODY_WIDTH};
use crate::scene::Obstacle;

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
