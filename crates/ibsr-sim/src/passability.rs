//! Passability: whether a disk (the robot, seen from above) can travel from a scene's start to
//! its goal without touching a collider — the check every built-in and generated scene passes
//! (docs/design.md §5).
//!
//! The search runs on a square lattice of candidate disk centres, 8-connected. A node is free
//! when its clearance (distance to the nearest collider, boundary walls included) is at least
//! `radius + h/√2`, `h` the lattice spacing: distance is 1-Lipschitz and a lattice edge is at
//! most `h√2` long, so every point of an edge between two free nodes is at least `radius` from
//! every collider, and the swept disk is collision-free. The answer is therefore conservative:
//! `true` proves a route; `false` may miss a passage narrower than `2·(radius + h/√2)`.

use std::collections::VecDeque;

use crate::cells::MOVES;
use crate::error::{Result, SimError};
use crate::scene::{Obstacle, Scene};

/// The lattice spacing (m) on scenes of up to [`MAX_NODES`] nodes at this spacing.
pub const LATTICE_SPACING: f64 = 0.02;
/// The most lattice nodes a search allocates: larger scenes use a coarser spacing,
/// `√(width · height / MAX_NODES)`, which makes the check more conservative.
pub const MAX_NODES: usize = 1 << 22;

/// Distance (m) from point `p` to rectangle `o` (0 inside it).
pub(crate) fn distance_to_obstacle(p: [f64; 2], o: &Obstacle) -> f64 {
    let (s, c) = o.angle().sin_cos();
    let (dx, dy) = (p[0] - o.center[0], p[1] - o.center[1]);
    let (lx, ly) = (c * dx + s * dy, -s * dx + c * dy);
    let ex = (lx.abs() - o.size[0] / 2.0).max(0.0);
    let ey = (ly.abs() - o.size[1] / 2.0).max(0.0);
    ex.hypot(ey)
}

/// The spacing (m) of the points [`segment_is_clear`] checks along a segment.
const SEGMENT_SPACING: f64 = 0.01;

/// Whether every point of the segment `a`–`b` is at least `radius` from every one of
/// `colliders`: the disk of `radius` swept along it touches none. Points at most
/// [`SEGMENT_SPACING`] apart are checked for a distance of `radius + spacing / 2`, which
/// bounds the distance of the points between them (distance is 1-Lipschitz), so `true`
/// holds exactly.
pub(crate) fn segment_is_clear(
    colliders: &[Obstacle],
    a: [f64; 2],
    b: [f64; 2],
    radius: f64,
) -> bool {
    let n = ((a[0] - b[0]).hypot(a[1] - b[1]) / SEGMENT_SPACING)
        .ceil()
        .max(1.0) as usize;
    let spacing = (a[0] - b[0]).hypot(a[1] - b[1]) / n as f64;
    let need = radius + spacing / 2.0;
    (0..=n).all(|k| {
        let t = k as f64 / n as f64;
        let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
        colliders.iter().all(|o| distance_to_obstacle(p, o) >= need)
    })
}

/// The lattice spacing used for `scene` (see [`LATTICE_SPACING`] and [`MAX_NODES`]).
pub fn lattice_spacing(scene: &Scene) -> f64 {
    LATTICE_SPACING.max((scene.width() * scene.height() / MAX_NODES as f64).sqrt())
}

/// Whether a disk of `radius` (m) has a collision-free route from the scene's start point to
/// its goal point, both free themselves (see the module documentation for the method and its
/// guarantee). The route stays inside the area.
///
/// Errors: a `radius` that is not a finite number ≥ 0 ([`SimError::InvalidParameter`]).
///
/// ```
/// use ibsr_sim::{Obstacle, Scene, passability::disk_route_exists};
/// let maze = Scene::builtin("maze4x4")?;
/// assert!(disk_route_exists(&maze, 0.3)?);
/// // A wall across the maze's only passage north leaves no route.
/// let mut parts = maze.to_parts();
/// parts.obstacles.push(Obstacle::axis_aligned([3.0, 1.75], [2.0, 0.1]));
/// assert!(!disk_route_exists(&Scene::new(parts, "sealed")?, 0.3)?);
/// # Ok::<(), ibsr_sim::SimError>(())
/// ```
pub fn disk_route_exists(scene: &Scene, radius: f64) -> Result<bool> {
    if !(radius.is_finite() && radius >= 0.0) {
        return Err(SimError::invalid(
            "radius",
            radius,
            "must be a finite number >= 0 (m)",
        ));
    }
    let h = lattice_spacing(scene);
    let need = radius + h / std::f64::consts::SQRT_2;
    let nx = (scene.width() / h) as usize + 1;
    let ny = (scene.height() / h) as usize + 1;
    let mut free = vec![true; nx * ny];
    // Each collider blocks only the nodes near its bounding box.
    for o in scene.colliders() {
        let corners = o.corners();
        let lo = |k: usize, n: usize| {
            let v = corners.iter().map(|c| c[k]).fold(f64::INFINITY, f64::min) - need;
            ((v / h).ceil().max(0.0) as usize).min(n)
        };
        let hi = |k: usize, n: usize| {
            let v = corners
                .iter()
                .map(|c| c[k])
                .fold(f64::NEG_INFINITY, f64::max)
                + need;
            if v < 0.0 {
                0
            } else {
                ((v / h).floor() as usize + 1).min(n)
            }
        };
        for j in lo(1, ny)..hi(1, ny) {
            for i in lo(0, nx)..hi(0, nx) {
                let k = j * nx + i;
                if free[k] && distance_to_obstacle([i as f64 * h, j as f64 * h], &o) < need {
                    free[k] = false;
                }
            }
        }
    }
    let node = |p: [f64; 2]| {
        (
            ((p[0] / h).round() as usize).min(nx - 1),
            ((p[1] / h).round() as usize).min(ny - 1),
        )
    };
    let start = node(scene.start_pose().position());
    let goal = node(scene.goal_position());
    let id = |(i, j): (usize, usize)| j * nx + i;
    if !(free[id(start)] && free[id(goal)]) {
        return Ok(false);
    }
    let mut seen = vec![false; nx * ny];
    seen[id(start)] = true;
    let mut queue = VecDeque::from([start]);
    while let Some((i, j)) = queue.pop_front() {
        if (i, j) == goal {
            return Ok(true);
        }
        for &(dx, dy) in MOVES.iter().take(8) {
            let (ni, nj) = (i as i64 + dx, j as i64 + dy);
            if ni < 0 || nj < 0 || ni as usize >= nx || nj as usize >= ny {
                continue;
            }
            let k = id((ni as usize, nj as usize));
            if free[k] && !seen[k] {
                seen[k] = true;
                queue.push_back((ni as usize, nj as usize));
            }
        }
    }
    Ok(false)
}
