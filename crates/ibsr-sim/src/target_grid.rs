//! A uniform grid over a scene's static sonar targets, so that the contact test and the
//! sonar's pre-selection visit the targets near the robot instead of all of them
//! (docs/design.md §8): each cell lists the targets whose bounding boxes meet it.
//!
//! Built once per scene with its [`crate::Walls`]; only for scenes of more than
//! [`INDEX_ABOVE`] targets (fewer are scanned faster than looked up), and only when the lists
//! stay small (a few huge targets covering every cell would make the grid larger than the
//! scan it saves): otherwise [`TargetGrid::new`] gives `None` and the callers scan.

use rapier2d::math::Vector;

use crate::sonar::SonarTarget;

/// Scenes with at most this many static targets are scanned, not indexed.
pub(crate) const INDEX_ABOVE: usize = 32;
/// The smallest cell side (m): about the sonar's reach, so that a ring's query meets a few
/// cells.
const MIN_CELL: f32 = 1.0;
/// At most this many cells per target (the grid stays proportional to the scene).
const CELLS_PER_TARGET: usize = 4;
/// At most this many list entries per target (a target meets `1 +` a few cells unless it is
/// much larger than a cell).
const ENTRIES_PER_TARGET: usize = 16;

/// Target indices per cell, in compressed rows: cell `k` lists `items[starts[k]..starts[k+1]]`,
/// each list in increasing target order.
#[derive(Debug)]
pub(crate) struct TargetGrid {
    min: [f32; 2],
    cell: f32,
    nx: usize,
    ny: usize,
    starts: Vec<u32>,
    items: Vec<u32>,
}

impl TargetGrid {
    /// The grid of `targets`, or `None` when scanning them is as good (see the module
    /// documentation).
    pub fn new(targets: &[SonarTarget]) -> Option<TargetGrid> {
        let n = targets.len();
        if n <= INDEX_ABOVE || u32::try_from(n).is_err() {
            return None;
        }
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        for t in targets {
            let b = t.aabb();
            lo = [lo[0].min(b.mins.x), lo[1].min(b.mins.y)];
            hi = [hi[0].max(b.maxs.x), hi[1].max(b.maxs.y)];
        }
        let extent = [hi[0] - lo[0], hi[1] - lo[1]];
        if !(extent[0].is_finite() && extent[1].is_finite()) {
            return None;
        }
        let area = f64::from(extent[0].max(MIN_CELL)) * f64::from(extent[1].max(MIN_CELL));
        let cell = ((area / (CELLS_PER_TARGET * n) as f64).sqrt() as f32).max(MIN_CELL);
        let cells_along = |e: f32| ((e / cell).floor() as usize + 1).max(1);
        let (nx, ny) = (cells_along(extent[0]), cells_along(extent[1]));
        let mut grid = TargetGrid {
            min: lo,
            cell,
            nx,
            ny,
            starts: Vec::new(),
            items: Vec::new(),
        };
        // Count first: give up before allocating lists that would outgrow the scan.
        let mut counts = vec![0u32; nx * ny];
        let mut entries = 0usize;
        for t in targets {
            let (i0, i1, j0, j1) = grid.span(t.aabb().mins, t.aabb().maxs);
            entries += (i1 - i0 + 1) * (j1 - j0 + 1);
            if entries > ENTRIES_PER_TARGET * n {
                return None;
            }
            for j in j0..=j1 {
                for i in i0..=i1 {
                    counts[j * nx + i] += 1;
                }
            }
        }
        let mut starts = Vec::with_capacity(nx * ny + 1);
        let mut total = 0u32;
        starts.push(0);
        for c in &counts {
            total += c;
            starts.push(total);
        }
        let mut next: Vec<u32> = starts[..nx * ny].to_vec();
        let mut items = vec![0u32; total as usize];
        for (k, t) in targets.iter().enumerate() {
            let (i0, i1, j0, j1) = grid.span(t.aabb().mins, t.aabb().maxs);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let slot = &mut next[j * nx + i];
                    items[*slot as usize] = k as u32;
                    *slot += 1;
                }
            }
        }
        grid.starts = starts;
        grid.items = items;
        Some(grid)
    }

    /// The cells `(i0, i1, j0, j1)` (inclusive) that the box `[mins, maxs]` meets, clamped
    /// to the grid.
    fn span(&self, mins: Vector, maxs: Vector) -> (usize, usize, usize, usize) {
        let index = |v: f32, origin: f32, n: usize| {
            let k = ((v - origin) / self.cell).floor();
            if k.is_nan() || k < 0.0 {
                0
            } else {
                (k as usize).min(n - 1)
            }
        };
        (
            index(mins.x, self.min[0], self.nx),
            index(maxs.x, self.min[0], self.nx),
            index(mins.y, self.min[1], self.ny),
            index(maxs.y, self.min[1], self.ny),
        )
    }

    /// Calls `f` with the index of every target whose bounding box meets a cell within
    /// `reach` of `centre` (each target once per cell it lists: some more than once), until
    /// `f` returns `true`; returns whether one did.
    pub fn any_near(&self, centre: Vector, reach: f32, mut f: impl FnMut(usize) -> bool) -> bool {
        let r = Vector::new(reach, reach);
        let (i0, i1, j0, j1) = self.span(centre - r, centre + r);
        for j in j0..=j1 {
            for i in i0..=i1 {
                let k = j * self.nx + i;
                let list = &self.items[self.starts[k] as usize..self.starts[k + 1] as usize];
                if list.iter().any(|&t| f(t as usize)) {
                    return true;
                }
            }
        }
        false
    }

    /// The indices of the targets whose bounding boxes meet a cell within `reach` of
    /// `centre`, each once, in increasing order (the order of a scan), into `out`.
    pub fn near(&self, centre: Vector, reach: f32, out: &mut Vec<usize>) {
        out.clear();
        self.any_near(centre, reach, |t| {
            out.push(t);
            false
        });
        out.sort_unstable();
        out.dedup();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Obstacle;
    use ibsr_core::Rng;

    /// Random sticks and a few long walls over a 30 x 20 m area.
    fn targets(rng: &mut Rng, n: usize) -> Vec<SonarTarget> {
        (0..n)
            .map(|k| {
                let long = k % 50 == 0;
                SonarTarget::new(&Obstacle {
                    center: [rng.uniform() * 30.0, rng.uniform() * 20.0],
                    size: [0.1, if long { 12.0 } else { 0.2 + rng.uniform() }],
                    angle_deg: rng.uniform() * 180.0,
                })
            })
            .collect()
    }

    #[test]
    fn the_grid_finds_every_target_a_scan_finds_in_the_scans_order() {
        let mut rng = Rng::new(5);
        let all = targets(&mut rng, 600);
        let grid = TargetGrid::new(&all).expect("600 small targets are indexed");
        let mut near = Vec::new();
        for _ in 0..2000 {
            let centre = Vector::new(
                (rng.uniform() * 36.0 - 3.0) as f32,
                (rng.uniform() * 26.0 - 3.0) as f32,
            );
            let reach = (rng.uniform() * 2.0) as f32;
            let scan: Vec<usize> = (0..all.len())
                .filter(|&k| crate::sonar::aabb_distance(all[k].aabb(), centre) <= reach)
                .collect();
            grid.near(centre, reach, &mut near);
            // A superset, in increasing order, without repeats.
            assert!(scan.iter().all(|k| near.contains(k)), "{centre:?} {reach}");
            assert!(near.windows(2).all(|w| w[0] < w[1]));
            let filtered: Vec<usize> = near
                .iter()
                .copied()
                .filter(|&k| crate::sonar::aabb_distance(all[k].aabb(), centre) <= reach)
                .collect();
            assert_eq!(filtered, scan);
            for &k in &scan {
                assert!(grid.any_near(centre, reach, |t| t == k));
            }
        }
    }

    #[test]
    fn few_or_huge_targets_are_scanned_not_indexed() {
        let mut rng = Rng::new(6);
        assert!(TargetGrid::new(&targets(&mut rng, INDEX_ABOVE)).is_none());
        // Every target covers the whole area: the lists would hold n² entries.
        let huge: Vec<SonarTarget> = (0..200)
            .map(|k| {
                SonarTarget::new(&Obstacle::axis_aligned(
                    [100.0 + k as f64 * 0.01, 100.0],
                    [200.0, 200.0],
                ))
            })
            .collect();
        assert!(TargetGrid::new(&huge).is_none());
    }
}
