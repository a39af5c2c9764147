//! The grid task's view of a scene: square cells, which of them are blocked, and paths.

use std::collections::VecDeque;

use rapier2d::math::{Pose as RPose, Vector};
use rapier2d::parry::query::intersection_test;
use rapier2d::parry::shape::Cuboid;

use ibsr_core::gridworld::GridWorld;

use crate::scene::{Obstacle, Scene};

/// The 8 compass moves and "stay", in the grid task's action order: E, NE, N, NW, W, SW, S,
/// SE, stay, as `(dx, dy)` cell offsets — `ibsr-core`'s move table, shared with its grid
/// world, so the two tasks can never disagree on what an action means.
pub use ibsr_core::moves::MOVES;

/// A scene's cells: `nx × ny` squares of side `cell_size`, cell `(0, 0)` at the origin.
/// Cell `(i, j)` covers `[i·c, (i+1)·c] × [j·c, (j+1)·c]`.
#[derive(Debug, Clone, PartialEq)]
pub struct CellGrid {
    nx: usize,
    ny: usize,
    cell_size: f64,
    blocked: Vec<bool>,
}

impl CellGrid {
    /// The cells of `scene`; a cell is blocked when an obstacle overlaps its interior
    /// (touching its boundary does not count).
    ///
    /// Each obstacle is tested only against the cells near its bounding box (docs/design.md
    /// §8): the cost grows with the cells the obstacles cover, not with cells × obstacles.
    pub fn new(scene: &Scene) -> Self {
        let (nx, ny) = scene.grid_shape();
        let c = scene.cell_size();
        let test = CellTest::new(c);
        let mut blocked = vec![false; nx * ny];
        for o in scene.obstacles() {
            let (pose, shape) = crate::shapes::obstacle_shape(o);
            let (is, js) = candidate_cells(o, c, nx, ny);
            for j in js {
                for i in is.clone() {
                    let k = j * nx + i;
                    blocked[k] = blocked[k] || test.overlaps(i, j, &pose, &shape);
                }
            }
        }
        CellGrid {
            nx,
            ny,
            cell_size: c,
            blocked,
        }
    }

    /// `(nx, ny)`.
    pub fn shape(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// The cell side (m).
    pub fn cell_size(&self) -> f64 {
        self.cell_size
    }

    /// The cell containing a point (points outside the grid go to the nearest cell).
    pub fn cell_of(&self, p: [f64; 2]) -> (usize, usize) {
        let idx = |v: f64, n: usize| {
            let k = (v / self.cell_size).floor();
            if k.is_nan() || k < 0.0 {
                0
            } else {
                (k as usize).min(n - 1)
            }
        };
        (idx(p[0], self.nx), idx(p[1], self.ny))
    }

    /// The centre of cell `(i, j)`.
    pub fn centre(&self, i: usize, j: usize) -> [f64; 2] {
        [
            (i as f64 + 0.5) * self.cell_size,
            (j as f64 + 0.5) * self.cell_size,
        ]
    }

    /// The neighbour of `(i, j)` after move `m` (an index into [`MOVES`]), or `None` if it
    /// would leave the grid.
    pub fn neighbour(&self, i: usize, j: usize, m: usize) -> Option<(usize, usize)> {
        let (dx, dy) = *MOVES.get(m)?;
        let ni = i as i64 + dx;
        let nj = j as i64 + dy;
        (ni >= 0 && nj >= 0 && (ni as usize) < self.nx && (nj as usize) < self.ny)
            .then_some((ni as usize, nj as usize))
    }

    /// Whether cell `(i, j)` is blocked; cells outside the grid count as blocked.
    pub fn is_blocked(&self, i: i64, j: i64) -> bool {
        if i < 0 || j < 0 || i as usize >= self.nx || j as usize >= self.ny {
            return true;
        }
        self.blocked[j as usize * self.nx + i as usize]
    }

    /// Whether a free cell is a one-cell lane: blocked (or the edge) on both its east and west
    /// sides, or on both its north and south sides (docs/design.md §6.1).
    pub fn is_lane(&self, i: usize, j: usize) -> bool {
        let (i, j) = (i as i64, j as i64);
        !self.is_blocked(i, j)
            && ((self.is_blocked(i - 1, j) && self.is_blocked(i + 1, j))
                || (self.is_blocked(i, j - 1) && self.is_blocked(i, j + 1)))
    }

    /// A shortest path of free cells from `from` to `to` by the 8 compass moves (a diagonal
    /// move needs both cells it cuts past to be free), optionally avoiding one-cell lanes.
    /// `None` if there is none.
    pub fn shortest_path(
        &self,
        from: (usize, usize),
        to: (usize, usize),
        avoid_lanes: bool,
    ) -> Option<Vec<(usize, usize)>> {
        let usable = |i: usize, j: usize| {
            !(self.is_blocked(i as i64, j as i64) || (avoid_lanes && self.is_lane(i, j)))
        };
        if !usable(from.0, from.1) || !usable(to.0, to.1) {
            return None;
        }
        let mut prev = vec![usize::MAX; self.nx * self.ny];
        let id = |i: usize, j: usize| j * self.nx + i;
        prev[id(from.0, from.1)] = id(from.0, from.1);
        let mut queue = VecDeque::from([from]);
        while let Some((i, j)) = queue.pop_front() {
            if (i, j) == to {
                let mut path = vec![to];
                let mut k = id(to.0, to.1);
                while k != id(from.0, from.1) {
                    k = prev[k];
                    path.push((k % self.nx, k / self.nx));
                }
                path.reverse();
                return Some(path);
            }
            for (m, &(dx, dy)) in MOVES.iter().enumerate().take(8) {
                let Some((ni, nj)) = self.neighbour(i, j, m) else {
                    continue;
                };
                if dx != 0
                    && dy != 0
                    && (self.is_blocked(ni as i64, j as i64)
                        || self.is_blocked(i as i64, nj as i64))
                {
                    continue;
                }
                if usable(ni, nj) && prev[id(ni, nj)] == usize::MAX {
                    prev[id(ni, nj)] = id(i, j);
                    queue.push_back((ni, nj));
                }
            }
        }
        None
    }
}

/// The overlap test of one cell against one obstacle, in single precision like rapier: the
/// cell as a parry square shrunk by 0.1 mm, so that touching along a cell boundary is not
/// overlapping.
struct CellTest {
    cell_size: f64,
    square: Cuboid,
}

impl CellTest {
    fn new(cell_size: f64) -> Self {
        let shrink = 1e-4;
        CellTest {
            cell_size,
            square: Cuboid::new(Vector::splat((cell_size / 2.0 - shrink) as f32)),
        }
    }

    /// Whether cell `(i, j)` overlaps the obstacle cuboid `shape` at `pose` (a pair parry
    /// cannot test counts as overlapping).
    fn overlaps(&self, i: usize, j: usize, pose: &RPose, shape: &Cuboid) -> bool {
        let c = self.cell_size;
        let centre = Vector::new(((i as f64 + 0.5) * c) as f32, ((j as f64 + 0.5) * c) as f32);
        intersection_test(&RPose::from_translation(centre), &self.square, pose, shape)
            .map(|r| r.intersecting)
            .unwrap_or(true)
    }
}

/// The cells (column and row ranges, clipped to the `nx × ny` grid) that obstacle `o` may
/// overlap: those meeting its bounding box grown by one cell plus a relative 10⁻⁵ of the
/// largest coordinate involved. The overlap test runs in `f32` (rounding of the order of
/// 10⁻⁷ relative) and fails on a cell's own axes whenever the box is clear of the cell, so
/// every cell outside these ranges tests clear — the ranges only skip work.
fn candidate_cells(
    o: &Obstacle,
    c: f64,
    nx: usize,
    ny: usize,
) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
    let [x, y] = o.bounds();
    let range = |[lo, hi]: [f64; 2], n: usize| {
        let slack = c + 1e-5 * lo.abs().max(hi.abs()).max(n as f64 * c);
        // Casts saturate: far below the grid gives 0, far above gives n.
        let first = ((lo - slack) / c).floor().max(0.0) as usize;
        let last = (((hi + slack) / c).floor() as usize).saturating_add(1);
        first.min(n)..last.min(n)
    };
    (range(x, nx), range(y, ny))
}

/// Core's grid world over a scene's cells: a cell is a wall when it is blocked
/// ([`CellGrid::new`]); the start and goal are the cells holding the scene's start and goal
/// points, and the cells keep the scene's cell size. No physics, no sonars: the reward is +R
/// on the goal cell and −R for bumping into a wall or the edge.
///
/// ```
/// use ibsr_core::Env;
/// use ibsr_sim::{Scene, cells::gridworld_of_scene};
/// let maze = Scene::builtin("maze4x4")?;
/// let mut world = gridworld_of_scene(&maze)?;
/// assert_eq!(world.state_space().n_states(), 64);
/// world.reset(0)?;
/// assert_eq!(world.position(), [0.75, 0.75]); // the start cell's centre
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn gridworld_of_scene(scene: &Scene) -> ibsr_core::Result<GridWorld> {
    gridworld_of_cells(scene, &CellGrid::new(scene))
}

/// [`gridworld_of_scene`] with the scene's cells already built.
pub(crate) fn gridworld_of_cells(scene: &Scene, cells: &CellGrid) -> ibsr_core::Result<GridWorld> {
    let (nx, ny) = cells.shape();
    let walls: Vec<[usize; 2]> = (0..ny)
        .flat_map(|j| (0..nx).map(move |i| [i, j]))
        .filter(|&[i, j]| cells.is_blocked(i as i64, j as i64))
        .collect();
    let (sx, sy) = cells.cell_of(scene.start_pose().position());
    let (gx, gy) = cells.cell_of(scene.goal_position());
    GridWorld::new(nx, ny, &walls, [sx, sy], [gx, gy])?.with_cell_size(scene.cell_size())
}
