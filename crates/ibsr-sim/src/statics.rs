//! The static parts of a scene that every task built in it shares — its cells and its walls
//! — each built on first use and then shared by reference count, so that the tasks of an
//! experiment's runs (one per run, on worker threads) do not rebuild them (docs/design.md §8).

use std::sync::{Arc, OnceLock};

use crate::cells::CellGrid;
use crate::scene::Scene;
use crate::world::Walls;

/// The cells and walls of one scene, built at most once each. Whoever holds it must always
/// pass the same scene.
#[derive(Debug, Default)]
pub(crate) struct SceneStatics {
    cells: OnceLock<Arc<CellGrid>>,
    walls: OnceLock<Arc<Walls>>,
}

impl SceneStatics {
    /// The scene's cells ([`CellGrid::new`]).
    pub fn cells(&self, scene: &Scene) -> Arc<CellGrid> {
        Arc::clone(self.cells.get_or_init(|| Arc::new(CellGrid::new(scene))))
    }

    /// The scene's static colliders ([`Walls::new`]).
    pub fn walls(&self, scene: &Scene) -> Arc<Walls> {
        Arc::clone(self.walls.get_or_init(|| Arc::new(Walls::new(scene))))
    }
}
