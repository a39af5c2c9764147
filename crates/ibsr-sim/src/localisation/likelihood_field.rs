//! The likelihood-field sensor model (Thrun, Burgard & Fox, *Probabilistic Robotics*,
//! ch. 6.4, table 6.3) precomputed on a [`DistanceField`]'s raster: each cell holds the log of
//! `p = z_hit · N(d; 0, σ_hit) + z_rand / z_max`, `d` the cell's distance to the nearest
//! obstacle, so that a beam endpoint costs one table lookup.

use crate::localisation::DistanceField;
use crate::localisation::distance_field::CellIndexer;

/// The log-likelihood of a beam endpoint, per cell of a map's [`DistanceField`].
///
/// ```
/// use ibsr_sim::{localisation::{DistanceField, LikelihoodField}, Obstacle};
/// let wall = Obstacle::axis_aligned([1.0, 0.5], [0.1, 1.0]);
/// let field = LikelihoodField::new(DistanceField::new(&[wall], 2.0, 1.0, 0.02, 0.5)?, 0.9, 0.1, 0.1, 1.0);
/// // An endpoint on the wall's face is far likelier than one 0.4 m away from it.
/// assert!(field.log_likelihood([0.95, 0.5]) > field.log_likelihood([0.55, 0.5]) + 1.0);
/// # Ok::<(), ibsr_sim::SimError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct LikelihoodField {
    distances: DistanceField,
    /// `ln p` per cell of `distances`, then one entry more: `ln p` beyond the raster, at
    /// index `far` (= the number of cells), so that every lookup is one load.
    log_p: Vec<f32>,
    far: u32,
}

impl LikelihoodField {
    /// The model with mixture weights `z_hit`, `z_rand`, hit deviation `sigma_hit` (m) and
    /// maximum range `z_max` (m) over `distances`. The parameters are taken as given
    /// (`MclConfig::validate` checks them); beyond the raster, `d = max_distance`.
    pub fn new(
        distances: DistanceField,
        z_hit: f64,
        z_rand: f64,
        sigma_hit: f64,
        z_max: f64,
    ) -> Self {
        let norm = z_hit / (sigma_hit * (std::f64::consts::TAU).sqrt());
        let log_p_of =
            |d: f64| (norm * (-0.5 * (d / sigma_hit).powi(2)).exp() + z_rand / z_max).ln() as f32;
        let log_p: Vec<f32> = distances
            .cells()
            .iter()
            .map(|&d| log_p_of(f64::from(d)))
            .chain([log_p_of(distances.max_distance())])
            .collect();
        // At most MAX_FIELD_CELLS (2^24) cells.
        let far = distances.cells().len() as u32;
        LikelihoodField {
            distances,
            log_p,
            far,
        }
    }

    /// The distance field the model was built on.
    pub fn distances(&self) -> &DistanceField {
        &self.distances
    }

    /// `ln p` of a beam endpoint at `p` (scene frame), from the cell containing it.
    #[inline]
    pub fn log_likelihood(&self, p: [f64; 2]) -> f32 {
        let [u, v] = self.distances.to_cell_units(p);
        self.log_likelihood_of_units(u, v)
    }

    /// [`LikelihoodField::log_likelihood`] of a point in cell units
    /// ([`DistanceField::to_cell_units`]).
    #[inline]
    pub fn log_likelihood_of_units(&self, u: f64, v: f64) -> f32 {
        self.log_p[self.indexer().index(u, v) as usize]
    }

    /// The index into [`LikelihoodField::log_p`] of a point in cell units, as a value for
    /// loops over many points: its cell's, or the entry beyond the raster's.
    #[inline]
    pub(crate) fn indexer(&self) -> CellIndexer {
        self.distances.indexer(self.far)
    }

    /// `ln p` per cell (row by row, as [`DistanceField::cells`]), then `ln p` beyond the
    /// raster: the table that [`LikelihoodField::indexer`] indexes.
    #[inline]
    pub(crate) fn log_p(&self) -> &[f32] {
        &self.log_p
    }
}
