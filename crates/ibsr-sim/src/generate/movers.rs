//! Moving obstacles for generated scenes: disks and boxes on short random paths through the
//! free space of a passable layout.
//!
//! Each mover is, with equal probability, a disk of radius [`DISK_RADIUS`] or a box of
//! [`BOX_SIZE`] at a random tilt; its path has 2 or 3 waypoints (the first uniform in the
//! area, each next one [`LEG_LENGTHS`] away in a uniform direction), `loop` or `bounce` with
//! equal probability, and a phase uniform over its period (so that the movers are not in
//! step). A path is kept only if every leg, swept by the mover's bounding disk, touches no
//! static collider and keeps [`MOVER_CLEARANCE`] beyond that disk from the start and goal
//! points: a mover never overlaps the robot's start pose or the goal disk, and never passes
//! through a wall (the robot is the only thing it can hit).

use ibsr_core::Rng;

use super::GenerateOptions;
use crate::error::{Result, SimError};
use crate::movers::{MAX_PHASE, Mover, MoverMode, MoverShape};
use crate::passability::segment_is_clear;
use crate::scene::{Obstacle, Scene};

/// The speed of generated movers unless asked otherwise (m/s): a third of the Pioneer's
/// top speed, a brisk walk for a robot of its size.
pub const DEFAULT_MOVER_SPEED: f64 = 0.4;
/// How far (m) a generated mover's path keeps from the start and goal points, beyond the
/// mover's bounding radius: more than the robot's reach from its rotation centre (0.3 m) and
/// than the paper's goal radius (0.5 m).
pub const MOVER_CLEARANCE: f64 = 0.6;
/// The random stream of the movers of layout attempt `a` is `STREAM + a`: apart from the
/// layouts' streams (0, 1, …), so that adding movers leaves the static layout unchanged.
pub(super) const STREAM: u64 = 1 << 32;
/// The radius of a generated disk mover (m).
const DISK_RADIUS: f64 = 0.2;
/// The size of a generated box mover (m).
const BOX_SIZE: [f64; 2] = [0.4, 0.25];
/// The range of a leg's length (m).
const LEG_LENGTHS: (f64, f64) = (1.0, 2.5);
/// Paths drawn for one mover before the generator gives up.
const MAX_DRAWS: usize = 500;

/// `v` rounded to `decimals` decimal places, as the nearest double of the decimal (so that
/// scene files read `12.431`, not `12.431000000000001`).
fn round_to(v: f64, decimals: i32) -> f64 {
    let scale = 10f64.powi(decimals);
    (v * scale).round() / scale
}

/// Distance (m) from `p` to the segment `a`–`b`.
fn point_segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

/// `o.movers` movers in `scene` (see the module documentation); fails, naming `movers`,
/// when one finds no clear path in [`MAX_DRAWS`] draws.
pub(super) fn place(o: &GenerateOptions, scene: &Scene, rng: &mut Rng) -> Result<Vec<Mover>> {
    let colliders = scene.colliders();
    let ends = [scene.start_pose().position(), scene.goal_position()];
    let mut movers = Vec::with_capacity(o.movers);
    for placed in 0..o.movers {
        let mover = (0..MAX_DRAWS)
            .find_map(|_| draw(o, &colliders, ends, rng))
            .ok_or_else(|| {
                SimError::invalid(
                    "movers",
                    o.movers,
                    format!(
                        "only {placed} movers found a path clear of the walls, the start and \
                         the goal in {MAX_DRAWS} draws each; ask for fewer movers or a lower \
                         density"
                    ),
                )
            })?;
        movers.push(mover);
    }
    Ok(movers)
}

/// One random mover, or `None` if its path is not clear.
fn draw(
    o: &GenerateOptions,
    colliders: &[Obstacle],
    ends: [[f64; 2]; 2],
    rng: &mut Rng,
) -> Option<Mover> {
    let shape = if rng.below(2) == 0 {
        MoverShape::Disk {
            radius: DISK_RADIUS,
        }
    } else {
        MoverShape::Box {
            size: BOX_SIZE,
            angle_deg: round_to(rng.uniform() * 180.0 - 90.0, 1),
        }
    };
    let mode = if rng.below(2) == 0 {
        MoverMode::Loop
    } else {
        MoverMode::Bounce
    };
    let n = 2 + rng.below(2);
    let mut mover = Mover {
        shape,
        waypoints: Vec::with_capacity(n),
        speed: o.mover_speed,
        mode,
        phase: 0.0,
    };
    let r = mover.bounding_radius();
    // The shape stays inside the area.
    let inside =
        |p: [f64; 2]| (r..=o.width - r).contains(&p[0]) && (r..=o.height - r).contains(&p[1]);
    let mut p = [
        r + rng.uniform() * (o.width - 2.0 * r),
        r + rng.uniform() * (o.height - 2.0 * r),
    ];
    for k in 0..n {
        if k > 0 {
            let (s, c) = (rng.uniform() * std::f64::consts::TAU).sin_cos();
            let leg = LEG_LENGTHS.0 + rng.uniform() * (LEG_LENGTHS.1 - LEG_LENGTHS.0);
            p = [p[0] + c * leg, p[1] + s * leg];
        }
        let q = [round_to(p[0], 3), round_to(p[1], 3)];
        if !inside(q) {
            return None;
        }
        mover.waypoints.push(q);
    }
    let phase = rng.uniform();
    let pairs: Vec<(usize, usize)> = match mode {
        MoverMode::Loop => (0..n).map(|k| (k, (k + 1) % n)).collect(),
        MoverMode::Bounce => (0..n - 1).map(|k| (k, k + 1)).collect(),
    };
    let legs: Vec<([f64; 2], [f64; 2])> = pairs
        .into_iter()
        .map(|(a, b)| (mover.waypoints[a], mover.waypoints[b]))
        .collect();
    let clear_of_ends = legs.iter().all(|&(a, b)| {
        ends.iter()
            .all(|&e| point_segment_distance(e, a, b) >= r + MOVER_CLEARANCE)
    });
    if !clear_of_ends || !legs.iter().all(|&(a, b)| leg_is_clear(colliders, a, b, r)) {
        return None;
    }
    mover.phase = round_to(phase * mover.period().min(MAX_PHASE), 3).min(MAX_PHASE);
    Some(mover)
}

/// Whether the disk of `radius` swept from `a` to `b` touches none of `colliders` (only those
/// whose bounding boxes come near the leg are examined).
fn leg_is_clear(colliders: &[Obstacle], a: [f64; 2], b: [f64; 2], radius: f64) -> bool {
    let reach = radius + 0.1;
    let (x0, x1) = (a[0].min(b[0]) - reach, a[0].max(b[0]) + reach);
    let (y0, y1) = (a[1].min(b[1]) - reach, a[1].max(b[1]) + reach);
    let near: Vec<Obstacle> = colliders
        .iter()
        .filter(|c| {
            let [[cx0, cx1], [cy0, cy1]] = c.bounds();
            cx1 >= x0 && cx0 <= x1 && cy1 >= y0 && cy0 <= y1
        })
        .copied()
        .collect();
    segment_is_clear(&near, a, b, radius)
}
