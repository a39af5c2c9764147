//! The distance field of a map: on a square raster, the distance from each cell centre to the
//! nearest obstacle, by an exact Euclidean distance transform (Felzenszwalb & Huttenlocher,
//! "Distance Transforms of Sampled Functions", Theory of Computing 8, 2012: two passes of the
//! 1-D lower envelope of parabolas). Built once per map; a beam endpoint then costs one lookup
//! instead of a ray cast (docs/design.md §11).

use crate::error::{Result, SimError, check_positive};
use crate::scene::Obstacle;

/// The largest raster (cells) a field may have: 2^24 cells of `f32` are 64 MiB.
pub const MAX_FIELD_CELLS: usize = 1 << 24;

/// Stands for "no obstacle" in the squared-distance passes (F&H's ∞).
const FAR: f64 = 1e20;

/// A distance field over the rectangle `[-margin, width + margin] × [-margin, height + margin]`
/// of a map, with `margin = max_distance`, on square cells of side `resolution`.
///
/// A cell is occupied when its centre lies in an obstacle (so obstacles thinner than
/// `resolution` may be missed: choose it at most half the thinnest wall). Cell values are the
/// distances between cell centres and the nearest occupied centre, capped at `max_distance`.
/// Because every obstacle within `max_distance` of the area lies inside the raster, distances
/// at points of the area are exact to within the discretisation (about `2.5 · resolution`
/// at worst, see the tests); in the margin, obstacles beyond the raster are not seen.
///
/// ```
/// use ibsr_sim::{localisation::DistanceField, Obstacle};
/// let wall = Obstacle::axis_aligned([1.0, 0.5], [0.1, 1.0]); // x from 0.95 to 1.05
/// let field = DistanceField::new(&[wall], 2.0, 1.0, 0.02, 0.5)?;
/// assert!((field.distance([0.7, 0.5]) - 0.25).abs() < 0.03);
/// assert_eq!(field.distance([1.0, 0.5]), 0.0); // inside the wall
/// assert_eq!(field.distance([0.1, 0.5]), 0.5); // capped
/// # Ok::<(), ibsr_sim::SimError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceField {
    origin: [f64; 2],
    resolution: f64,
    /// `1 / resolution`: lookups multiply rather than divide.
    inv_resolution: f64,
    nx: usize,
    ny: usize,
    /// `[nx, ny]` as floats, for the bounds check of [`CellIndexer::index`]:
    /// converting a `usize` to `f64` takes about eight instructions on x86-64 (there is no
    /// unsigned conversion before AVX-512), twice per beam endpoint otherwise.
    extent: [f64; 2],
    max_distance: f64,
    cells: Vec<f32>,
}

impl DistanceField {
    /// The field of `obstacles` (scene frame, as from `Scene::colliders()`) over an area of
    /// `width × height` metres, cells of `resolution` metres, distances capped at
    /// `max_distance` metres (also the raster's margin around the area).
    ///
    /// Errors name the parameter: non-positive or non-finite sizes, or a raster of more than
    /// [`MAX_FIELD_CELLS`] cells.
    pub fn new(
        obstacles: &[Obstacle],
        width: f64,
        height: f64,
        resolution: f64,
        max_distance: f64,
    ) -> Result<Self> {
        check_positive("width", width)?;
        check_positive("height", height)?;
        check_positive("resolution", resolution)?;
        check_positive("max_distance", max_distance)?;
        let span = |extent: f64| ((extent + 2.0 * max_distance) / resolution).ceil();
        let (sx, sy) = (span(width), span(height));
        if sx * sy > MAX_FIELD_CELLS as f64 {
            return Err(SimError::invalid(
                "resolution",
                resolution,
                format!(
                    "gives a raster of {sx} x {sy} cells for a {width} x {height} m area; \
                     at most {MAX_FIELD_CELLS} cells"
                ),
            ));
        }
        let (nx, ny) = (sx as usize, sy as usize);
        let origin = [-max_distance, -max_distance];
        let mut squared = vec![FAR; nx * ny];
        for o in obstacles {
            mark_occupied(o, origin, resolution, nx, ny, &mut squared);
        }
        squared_distance_transform(&mut squared, nx, ny);
        let cells = squared
            .iter()
            .map(|&d2| (d2.sqrt() * resolution).min(max_distance) as f32)
            .collect();
        Ok(DistanceField {
            origin,
            resolution,
            inv_resolution: 1.0 / resolution,
            nx,
            ny,
            extent: [nx as f64, ny as f64],
            max_distance,
            cells,
        })
    }

    /// The cell side (m).
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// The cap on distances (m), also the raster's margin around the area.
    pub fn max_distance(&self) -> f64 {
        self.max_distance
    }

    /// Number of cells along x and y.
    pub fn shape(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// The scene-frame position of the raster's bottom-left corner.
    pub fn origin(&self) -> [f64; 2] {
        self.origin
    }

    /// The distances, row by row from the bottom (`cells()[j * nx + i]` is cell `(i, j)`).
    pub fn cells(&self) -> &[f32] {
        &self.cells
    }

    /// The centre of cell `(i, j)`.
    pub fn cell_centre(&self, i: usize, j: usize) -> [f64; 2] {
        [
            self.origin[0] + (i as f64 + 0.5) * self.resolution,
            self.origin[1] + (j as f64 + 0.5) * self.resolution,
        ]
    }

    /// The index into [`DistanceField::cells`] of the cell containing `p`, if it is in the
    /// raster.
    #[inline]
    pub fn cell_index(&self, p: [f64; 2]) -> Option<usize> {
        let [u, v] = self.to_cell_units(p);
        self.cell_index_of_units(u, v)
    }

    /// `p` in cell units: the raster's column and row coordinates (cell `(i, j)` spans
    /// `[i, i + 1) × [j, j + 1)`).
    #[inline]
    pub fn to_cell_units(&self, p: [f64; 2]) -> [f64; 2] {
        [
            (p[0] - self.origin[0]) * self.inv_resolution,
            (p[1] - self.origin[1]) * self.inv_resolution,
        ]
    }

    /// [`DistanceField::cell_index`] of a point given in cell units.
    #[inline]
    pub fn cell_index_of_units(&self, u: f64, v: f64) -> Option<usize> {
        // No cell has the index u32::MAX: there are at most 2^24.
        let index = self.indexer(u32::MAX).index(u, v);
        (index != u32::MAX).then_some(index as usize)
    }

    /// [`DistanceField::cell_index_of_units`] as a value that gives `outside` for a point
    /// outside the raster: a loop that holds it in a local keeps it in registers, where the
    /// field's own members would be loaded again at every point when the compiler cannot tell
    /// that the loop's output does not overlap the field.
    #[inline]
    pub(crate) fn indexer(&self, outside: u32) -> CellIndexer {
        CellIndexer {
            extent: self.extent,
            // At most MAX_FIELD_CELLS (2^24) cells.
            nx: self.nx as u32,
            outside,
        }
    }

    /// The distance (m) from `p` to the nearest obstacle, bilinearly interpolated between the
    /// four surrounding cell centres; `max_distance` outside the raster.
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        let u = (p[0] - self.origin[0]) / self.resolution - 0.5;
        let v = (p[1] - self.origin[1]) / self.resolution - 0.5;
        let (last_i, last_j) = ((self.nx - 1) as f64, (self.ny - 1) as f64);
        if !(u >= -0.5 && v >= -0.5 && u <= last_i + 0.5 && v <= last_j + 0.5) {
            return self.max_distance;
        }
        // Within half a cell of the border, hold the border cells' values.
        let (u, v) = (u.clamp(0.0, last_i), v.clamp(0.0, last_j));
        let (i0, j0) = (
            (u as usize).min(self.nx.saturating_sub(2)),
            (v as usize).min(self.ny.saturating_sub(2)),
        );
        let (i1, j1) = ((i0 + 1).min(self.nx - 1), (j0 + 1).min(self.ny - 1));
        let (fu, fv) = (u - i0 as f64, v - j0 as f64);
        let at = |i: usize, j: usize| f64::from(self.cells[j * self.nx + i]);
        let bottom = at(i0, j0) * (1.0 - fu) + at(i1, j0) * fu;
        let top = at(i0, j1) * (1.0 - fu) + at(i1, j1) * fu;
        // The f32 cells round the cap up by up to half an ulp: clip it again.
        (bottom * (1.0 - fv) + top * fv).min(self.max_distance)
    }
}

/// The cell index of a point in cell units without a branch, for loops over many points
/// that the compiler turns into vector instructions ([`DistanceField::indexer`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct CellIndexer {
    extent: [f64; 2],
    nx: u32,
    outside: u32,
}

impl CellIndexer {
    /// The index of the cell containing the point `(u, v)` (cell units), or `outside`.
    #[inline]
    pub(crate) fn index(self, u: f64, v: f64) -> u32 {
        // `&`, not `&&`: four comparisons and no branch. They also reject NaN.
        let inside = (u >= 0.0) & (v >= 0.0) & (u < self.extent[0]) & (v < self.extent[1]);
        let (u, v) = if inside { (u, v) } else { (0.0, 0.0) };
        // SAFETY: `u` and `v` are now in `[0, nx)` and `[0, ny)` (or 0), finite and in the
        // range of `i32` (the raster has at most 2^24 cells): the casts' results are
        // defined, and `j · nx + i < nx · ny ≤ 2^24` fits a `u32`. The checked `as i32`
        // saturates, costing several instructions more per cast, and this is a filter's
        // innermost operation (twice per beam endpoint).
        let (i, j) = unsafe { (u.to_int_unchecked::<i32>(), v.to_int_unchecked::<i32>()) };
        let index = j as u32 * self.nx + i as u32;
        if inside { index } else { self.outside }
    }
}

/// Sets to 0 the cells of `squared` whose centres lie in `o`.
fn mark_occupied(
    o: &Obstacle,
    origin: [f64; 2],
    resolution: f64,
    nx: usize,
    ny: usize,
    squared: &mut [f64],
) {
    let corners = o.corners();
    let range = |axis: usize, n: usize| {
        let lo = corners
            .iter()
            .map(|c| c[axis])
            .fold(f64::INFINITY, f64::min);
        let hi = corners
            .iter()
            .map(|c| c[axis])
            .fold(f64::NEG_INFINITY, f64::max);
        // Cells whose centre (origin + (k + 0.5)·res) can lie in [lo, hi].
        let first = ((lo - origin[axis]) / resolution - 0.5).ceil().max(0.0);
        let last = ((hi - origin[axis]) / resolution - 0.5)
            .floor()
            .min(n as f64 - 1.0);
        (first as usize, last)
    };
    let ((i0, i1), (j0, j1)) = (range(0, nx), range(1, ny));
    if i1 < i0 as f64 || j1 < j0 as f64 {
        return; // outside the raster (or thinner than a cell between centres)
    }
    for j in j0..=j1 as usize {
        for i in i0..=i1 as usize {
            let c = [
                origin[0] + (i as f64 + 0.5) * resolution,
                origin[1] + (j as f64 + 0.5) * resolution,
            ];
            if o.contains(c) {
                squared[j * nx + i] = 0.0;
            }
        }
    }
}

/// Replaces `f` (0 at occupied cells, [`FAR`] elsewhere; `nx × ny`, row-major) by each cell's
/// squared distance (in cells²) to the nearest occupied cell: the 1-D transform along
/// columns, then along rows (F&H §2, exact because the squared Euclidean distance separates).
fn squared_distance_transform(f: &mut [f64], nx: usize, ny: usize) {
    let n = nx.max(ny);
    let mut line = vec![0.0; n];
    let mut out = vec![0.0; n];
    let mut envelope = Envelope::with_capacity(n);
    for i in 0..nx {
        for j in 0..ny {
            line[j] = f[j * nx + i];
        }
        envelope.transform(&line[..ny], &mut out[..ny]);
        for j in 0..ny {
            f[j * nx + i] = out[j];
        }
    }
    for row in f.chunks_exact_mut(nx) {
        line[..nx].copy_from_slice(row);
        envelope.transform(&line[..nx], row);
    }
}

/// Scratch space of the 1-D transform: the lower envelope's parabola vertices and the
/// boundaries between them.
struct Envelope {
    vertices: Vec<usize>,
    bounds: Vec<f64>,
}

impl Envelope {
    fn with_capacity(n: usize) -> Self {
        Envelope {
            vertices: vec![0; n],
            bounds: vec![0.0; n + 1],
        }
    }

    /// `d[q] = min_p (q − p)² + f[p]` (F&H's algorithm DT(f), linear time).
    fn transform(&mut self, f: &[f64], d: &mut [f64]) {
        let (v, z) = (&mut self.vertices, &mut self.bounds);
        let n = f.len();
        let intersection = |q: usize, p: usize| {
            let (qf, pf) = (q as f64, p as f64);
            ((f[q] + qf * qf) - (f[p] + pf * pf)) / (2.0 * (qf - pf))
        };
        let mut k = 0;
        v[0] = 0;
        z[0] = f64::NEG_INFINITY;
        z[1] = f64::INFINITY;
        for q in 1..n {
            let mut s = intersection(q, v[k]);
            while s <= z[k] {
                k -= 1;
                s = intersection(q, v[k]);
            }
            k += 1;
            v[k] = q;
            z[k] = s;
            z[k + 1] = f64::INFINITY;
        }
        k = 0;
        for (q, dq) in d.iter_mut().enumerate() {
            while z[k + 1] < q as f64 {
                k += 1;
            }
            let offset = q as f64 - v[k] as f64;
            *dq = offset * offset + f[v[k]];
        }
    }
}
