//! The static parts of a scene that every task built in it shares — its cells, its walls and
//! the map of its MCL filters — each built on first use and then shared by reference count,
//! so that the tasks of an experiment's runs (one per run, on worker threads) do not rebuild
//! them (docs/design.md §8).

use std::sync::{Arc, Mutex, OnceLock, PoisonError};

use crate::cells::CellGrid;
use crate::error::Result;
use crate::localisation::{MclConfig, MclMap};
use crate::scene::Scene;
use crate::world::Walls;

/// The cells, walls and MCL maps of one scene, built at most once each (a map once per
/// configuration of its parameters). Whoever holds it must always pass the same scene.
#[derive(Debug, Default)]
pub(crate) struct SceneStatics {
    cells: OnceLock<Arc<CellGrid>>,
    walls: OnceLock<Arc<Walls>>,
    /// One map per distinct set of map parameters ([`MclMap::fits`]); a spec's tasks share
    /// one configuration, so this holds one map at most in practice.
    mcl_maps: Mutex<Vec<Arc<MclMap>>>,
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

    /// The scene's map for MCL filters configured by `config` ([`MclMap::new`] of its
    /// colliders): built by the first caller (the others of that moment wait for it), shared
    /// after. A failed build is not kept: its error goes to its caller.
    pub fn mcl_map(&self, scene: &Scene, config: &MclConfig) -> Result<Arc<MclMap>> {
        // A panic while the lock was held cannot leave a half-built map in the list: a map
        // is pushed whole or not at all.
        let mut maps = self.mcl_maps.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(map) = maps.iter().find(|m| m.fits(config)) {
            return Ok(Arc::clone(map));
        }
        let map = Arc::new(MclMap::new(
            &scene.colliders(),
            scene.width(),
            scene.height(),
            config,
        )?);
        maps.push(Arc::clone(&map));
        Ok(map)
    }
}
