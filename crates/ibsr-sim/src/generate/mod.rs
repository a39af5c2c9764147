//! Generated scenes (issue 9 §2): `scatter`, `maze` and `office` layouts of any size, built
//! deterministically from a seed and checked for passability like the built-in scenes
//! (docs/design.md §5).
//!
//! Every generated scene is enclosed, uses the paper's 0.1 m wall thickness and 0.5 m goal
//! radius, starts bottom-left (heading east) and has its goal top-right. It is accepted only
//! when a disk of [`ROUTE_RADIUS`] has a route from start to goal
//! ([`passability::disk_route_exists`]); otherwise the generator tries again with a seed
//! derived from the requested one and the attempt number, at most [`MAX_ATTEMPTS`] times, and
//! then fails with [`SimError::NoPassableScene`].
//!
//! What `density` (in `[0, 1]`) means depends on the kind:
//! - [`SceneKind::Scatter`]: `round(density · SCATTER_MAX_PER_M2 · width · height)` sticks,
//!   i.e. up to [`SCATTER_MAX_PER_M2`] obstacles per square metre;
//! - [`SceneKind::Maze`]: the share of the perfect maze's walls that stay, the others being
//!   removed at random as extra openings (1: the perfect maze; 0: no inner wall);
//! - [`SceneKind::Office`]: smaller rooms, hence more walls and doors: rooms are
//!   `4 − 2·density` m wide on average (rows of rooms need 5.7 m of height; a lower area
//!   is one open corridor).
//!
//! ```
//! use ibsr_sim::generate::{GenerateOptions, SceneKind, generate};
//! let options = GenerateOptions {
//!     kind: SceneKind::Maze,
//!     width: 9.0,
//!     height: 6.0,
//!     density: 1.0,
//!     ..Default::default()
//! };
//! let maze = generate(&options)?;
//! assert_eq!((maze.width(), maze.height()), (9.0, 6.0));
//! assert_eq!(maze.to_toml(), generate(&options)?.to_toml()); // same seed, same scene
//! assert!(ibsr_sim::passability::disk_route_exists(&maze, 0.3)?);
//! # Ok::<(), ibsr_sim::SimError>(())
//! ```

mod maze;
mod movers;
mod office;
mod scatter;

use std::fmt;
use std::str::FromStr;

use ibsr_core::Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::passability;
use crate::scene::{Goal, Obstacle, Scene, SceneParts, Start};

pub use movers::{DEFAULT_MOVER_SPEED, MOVER_CLEARANCE};
pub use scatter::SCATTER_MAX_PER_M2;

/// The radius (m) of the disk that must have a route from start to goal: the robot's.
pub const ROUTE_RADIUS: f64 = 0.3;
/// How many layouts the generator tries (the first from the requested seed, then from
/// seeds derived from it) before it reports that none is passable.
pub const MAX_ATTEMPTS: usize = 20;
/// The smallest and largest area side (m).
pub const SIDE_RANGE: (f64, f64) = (2.0, 200.0);
/// The smallest and largest grid cell side (m).
pub const CELL_SIZE_RANGE: (f64, f64) = (0.1, 2.0);
/// The thickness of generated walls (m), the paper's.
pub const WALL_THICKNESS: f64 = 0.1;
/// The goal radius of generated scenes (m), the paper's.
pub const GOAL_RADIUS: f64 = 0.5;

/// The layouts the generator knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SceneKind {
    /// Randomly placed and tilted sticks of the paper's sizes (0.1 × 0.5 m and 0.1 × 1.0 m),
    /// around a reserved random route unless [`GenerateOptions::reserve_route`] is off.
    Scatter,
    /// A perfect maze of corridors at least 0.9 m wide, with extra openings.
    Maze,
    /// Rows of rooms along corridors, one door per room, one cross passage per row.
    Office,
}

impl SceneKind {
    /// Every kind, in documentation order.
    pub const ALL: [SceneKind; 3] = [SceneKind::Scatter, SceneKind::Maze, SceneKind::Office];

    /// The kind's name (`scatter`, `maze`, `office`).
    pub fn name(self) -> &'static str {
        match self {
            SceneKind::Scatter => "scatter",
            SceneKind::Maze => "maze",
            SceneKind::Office => "office",
        }
    }
}

impl fmt::Display for SceneKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for SceneKind {
    type Err = SimError;

    /// Parses a kind's name.
    ///
    /// ```
    /// use ibsr_sim::generate::SceneKind;
    /// assert_eq!("maze".parse::<SceneKind>()?, SceneKind::Maze);
    /// assert!("forest".parse::<SceneKind>().is_err());
    /// # Ok::<(), ibsr_sim::SimError>(())
    /// ```
    fn from_str(s: &str) -> Result<Self> {
        SceneKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| SimError::invalid("kind", s, "one of scatter, maze, office"))
    }
}

fn default_true() -> bool {
    true
}

fn default_cell_size() -> f64 {
    0.5
}

fn default_mover_speed() -> f64 {
    DEFAULT_MOVER_SPEED
}

/// What to generate. Deserialises from JSON or TOML; unknown keys are errors; `seed`,
/// `cell_size`, `reserve_route`, `movers` and `mover_speed` are optional (0, 0.5 m, `true`,
/// 0, [`DEFAULT_MOVER_SPEED`]).
///
/// ```
/// use ibsr_sim::generate::{GenerateOptions, SceneKind};
/// let json = r#"{"kind": "office", "width": 30, "height": 20, "density": 0.5}"#;
/// let o: GenerateOptions = serde_json::from_str(json).unwrap();
/// assert_eq!((o.kind, o.seed, o.cell_size), (SceneKind::Office, 0, 0.5));
/// assert!(o.validate().is_ok());
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GenerateOptions {
    /// The layout.
    pub kind: SceneKind,
    /// Area extent along x (m), in [`SIDE_RANGE`].
    pub width: f64,
    /// Area extent along y (m), in [`SIDE_RANGE`].
    pub height: f64,
    /// In `[0, 1]`; its meaning per kind is in the [module documentation](self).
    pub density: f64,
    /// The seed: the same options give the same scene, bit for bit.
    #[serde(default)]
    pub seed: u64,
    /// Side of the grid task's cells (m), in [`CELL_SIZE_RANGE`]; mazes align their walls
    /// with the cells' centres.
    #[serde(default = "default_cell_size")]
    pub cell_size: f64,
    /// `scatter` only (the other kinds always have routes): keep a random route clear of
    /// sticks, so that any density is passable (see [`SceneKind::Scatter`]). Optional, default
    /// `true`; `false` lets sticks fall anywhere.
    #[serde(default = "default_true")]
    pub reserve_route: bool,
    /// How many moving obstacles to add (at most [`crate::movers::MAX_MOVERS`]): disks and
    /// boxes on random paths clear of the walls, the start and the goal (see
    /// [`MOVER_CLEARANCE`]). Optional, default 0; the static layout is the same whatever
    /// the number (the movers are drawn from a stream of their own).
    #[serde(default)]
    pub movers: usize,
    /// The movers' speed (m/s), in `(0, MAX_MOVER_SPEED]`
    /// ([`crate::movers::MAX_MOVER_SPEED`]). Optional, default [`DEFAULT_MOVER_SPEED`].
    #[serde(default = "default_mover_speed")]
    pub mover_speed: f64,
}

impl Default for GenerateOptions {
    /// A 6 × 6 m scatter scene of density 0.1 (7 sticks), seed 0, 0.5 m cells.
    fn default() -> Self {
        GenerateOptions {
            kind: SceneKind::Scatter,
            width: 6.0,
            height: 6.0,
            density: 0.1,
            seed: 0,
            cell_size: default_cell_size(),
            reserve_route: true,
            movers: 0,
            mover_speed: DEFAULT_MOVER_SPEED,
        }
    }
}

impl GenerateOptions {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<()> {
        let in_range = |name: &str, v: f64, (lo, hi): (f64, f64), unit: &str| {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(SimError::invalid(
                    name,
                    v,
                    format!("must be a finite number in [{lo}, {hi}]{unit}"),
                ))
            }
        };
        in_range("width", self.width, SIDE_RANGE, " (m)")?;
        in_range("height", self.height, SIDE_RANGE, " (m)")?;
        in_range("density", self.density, (0.0, 1.0), "")?;
        in_range("cell_size", self.cell_size, CELL_SIZE_RANGE, " (m)")?;
        if self.movers > crate::movers::MAX_MOVERS {
            return Err(SimError::invalid(
                "movers",
                self.movers,
                format!("must be at most {}", crate::movers::MAX_MOVERS),
            ));
        }
        let max_speed = crate::movers::MAX_MOVER_SPEED;
        if !(self.mover_speed.is_finite()
            && self.mover_speed > 0.0
            && self.mover_speed <= max_speed)
        {
            return Err(SimError::invalid(
                "mover_speed",
                self.mover_speed,
                format!("must be a finite number in (0, {max_speed}] (m/s)"),
            ));
        }
        Ok(())
    }
}

/// A layout before it becomes a scene: the obstacles and the start and goal points.
pub(crate) struct Layout {
    obstacles: Vec<Obstacle>,
    start: [f64; 2],
    goal: [f64; 2],
}

/// The scene `options` describe (see the [module documentation](self)).
///
/// Errors: a bad option ([`SimError::InvalidParameter`] naming it); no passable layout in
/// [`MAX_ATTEMPTS`] attempts ([`SimError::NoPassableScene`]).
///
/// ```
/// use ibsr_sim::{SimError, generate::{GenerateOptions, SceneKind, generate}};
/// let dense = GenerateOptions {
///     kind: SceneKind::Scatter,
///     width: 20.0,
///     height: 20.0,
///     density: 0.5,
///     seed: 42,
///     ..Default::default()
/// };
/// // One stick per m², around a free route.
/// assert_eq!(generate(&dense)?.obstacles().len(), 400);
/// // Two sticks per m² falling anywhere leave no route.
/// let anywhere = GenerateOptions {
///     width: 10.0,
///     height: 10.0,
///     density: 1.0,
///     reserve_route: false,
///     ..dense.clone()
/// };
/// assert!(matches!(generate(&anywhere), Err(SimError::NoPassableScene { .. })));
/// let bad = GenerateOptions { width: 500.0, ..dense };
/// let e = generate(&bad);
/// assert!(matches!(e, Err(SimError::InvalidParameter { name, .. }) if name == "width"));
/// # Ok::<(), SimError>(())
/// ```
pub fn generate(options: &GenerateOptions) -> Result<Scene> {
    options.validate()?;
    let o = options;
    let mut name = format!(
        "{}_{}x{}_d{}_s{}",
        o.kind, o.width, o.height, o.density, o.seed
    );
    if o.movers > 0 {
        name.push_str(&format!("_m{}", o.movers));
    }
    for attempt in 0..MAX_ATTEMPTS {
        let mut rng = Rng::derive(o.seed, attempt as u64);
        let layout = match o.kind {
            SceneKind::Scatter => scatter::layout(o, &mut rng),
            SceneKind::Maze => maze::layout(o, &mut rng),
            SceneKind::Office => office::layout(o, &mut rng),
        };
        let Some(layout) = layout else { continue };
        let parts = SceneParts {
            name: name.clone(),
            description: format!(
                "generated: {} {} x {} m, density {}, seed {}, attempt {}",
                o.kind, o.width, o.height, o.density, o.seed, attempt
            ),
            width: o.width,
            height: o.height,
            cell_size: o.cell_size,
            enclosed: true,
            boundary_thickness: WALL_THICKNESS,
            start: Start {
                x: layout.start[0],
                y: layout.start[1],
                heading_deg: 0.0,
            },
            goal: Goal {
                x: layout.goal[0],
                y: layout.goal[1],
                radius: GOAL_RADIUS,
            },
            obstacles: layout.obstacles,
            movers: Vec::new(),
        };
        let origin = format!("generated scene `{name}`");
        let scene = Scene::new(parts, &origin)?;
        if passability::disk_route_exists(&scene, ROUTE_RADIUS)? {
            if o.movers == 0 {
                return Ok(scene);
            }
            let mut rng = Rng::derive(o.seed, movers::STREAM + attempt as u64);
            let placed = movers::place(o, &scene, &mut rng)?;
            let mut parts = scene.into_parts();
            parts.movers = placed;
            return Scene::new(parts, &origin);
        }
    }
    Err(SimError::NoPassableScene {
        kind: o.kind.name(),
        density: o.density,
        attempts: MAX_ATTEMPTS,
    })
}
