//! Scenes: the area, its walls and obstacles, the start pose and the goal (docs/design.md §5).
//!
//! # Coordinates
//! Metres, in the scene frame: the origin is the **bottom-left corner of the area**, x points
//! east (right), y north (up); the area is `[0, width] × [0, height]`. Angles in scene files
//! are in **degrees**, counter-clockwise from +x; in code (`Pose::theta`) in radians. An
//! obstacle is a rectangle given by its centre, its `size` (extent along its own axes before
//! rotation) and its rotation `angle_deg` about the centre. An enclosed scene also has four
//! boundary walls of `boundary_thickness` just outside the area (see [`Scene::colliders`]).
//!
//! # File format (TOML)
//! ```toml
//! name = "my_scene"
//! description = "optional"
//! width = 4.0
//! height = 3.0
//! cell_size = 0.5           # the grid task's cells
//! enclosed = true           # optional, default true
//! boundary_thickness = 0.1  # optional, default 0.1
//!
//! [start]
//! x = 0.75
//! y = 0.75
//! heading_deg = 0.0         # optional, default 0
//!
//! [goal]
//! x = 3.25
//! y = 2.25
//! radius = 0.5
//!
//! [[obstacles]]             # any number, optional
//! center = [2.0, 1.5]
//! size = [0.1, 1.0]
//! angle_deg = 0.0           # optional, default 0
//!
//! [[movers]]                # moving obstacles, any number up to MAX_MOVERS, optional
//! shape = "disk"            # "disk" with `radius`, or "box" with `size` and `angle_deg`
//! radius = 0.2
//! waypoints = [[1.0, 2.5], [3.0, 2.5]]  # at least two, inside the area
//! speed = 0.4               # m/s, in (0, MAX_MOVER_SPEED]
//! mode = "bounce"           # optional: "loop" (default, last back to first) or "bounce"
//! phase = 0.0               # optional (s): starts where a phase-0 mover is at t = phase
//! ```
//! Movers follow the clock ([`crate::movers`]): where one is depends on the simulated time
//! only. A box mover (`shape = "box"`, `size = [w, h]`, optional `angle_deg`) translates
//! without turning.
//! Unknown keys are errors, and so is every impossible scene: see [`SceneParts::validate`].

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
pub use crate::movers::{MAX_MOVERS, Mover};
use crate::pose::Pose;
use crate::shapes;
pub use crate::shapes::Obstacle;

/// The largest side of a scene's area (m).
pub const MAX_EXTENT: f64 = 10_000.0;
/// The largest obstacle coordinate or size, in absolute value (m): the geometry is single
/// precision, so values far beyond any area would lose all precision or overflow.
pub const MAX_OBSTACLE_COORDINATE: f64 = 100.0 * MAX_EXTENT;
/// The most grid cells a scene may have (`⌈width / cell_size⌉ · ⌈height / cell_size⌉`).
pub const MAX_CELLS: usize = 1 << 22;
/// The most obstacles a scene may have: each becomes a rapier collider (about a kilobyte with
/// its sonar target) and a row of every cell test.
pub const MAX_OBSTACLES: usize = 1 << 18;
/// The most pairs of obstacles whose bounding boxes may overlap (touching counts; the world
/// counts its colliders' boxes loosened by rapier's margins, [`crate::World::new`]): rapier's broad phase keeps every such pair, about 10 bytes each, so tightly packed
/// obstacles would otherwise ask for gigabytes on the first step.
pub const MAX_CROWDED_PAIRS: usize = 1 << 22;
/// The largest `heading_deg` or `angle_deg`, in absolute value (degrees, ten turns): the
/// geometry turns them into single-precision radians, which stay accurate to 4·10⁻⁶ rad up
/// to here and become infinite (a NaN pose) beyond `f32::MAX`.
pub const MAX_ANGLE_DEG: f64 = 3600.0;
/// The thickest boundary wall (m): the walls' single-precision centres and half-widths then
/// place their inner faces within 4 µm of the area's edges (a wall of 10³⁰ m covers the whole
/// area once rounded, and every sonar reads 0).
pub const MAX_BOUNDARY_THICKNESS: f64 = 100.0;
/// The smallest obstacle size and boundary thickness (m): smaller ones round to a
/// degenerate (zero-width) single-precision box.
pub const MIN_LENGTH: f64 = 1e-6;

/// The scenes shipped with the crate, as `(name, TOML text)`: the paper's two, then their
/// variants for 0.25 m cells (docs/design.md §12.1).
const BUILTIN: [(&str, &str); 4] = [
    ("maze4x4", include_str!("../scenes/maze4x4.toml")),
    ("scatter6x6", include_str!("../scenes/scatter6x6.toml")),
    ("maze4x4-fine", include_str!("../scenes/maze4x4-fine.toml")),
    (
        "scatter6x6-fine",
        include_str!("../scenes/scatter6x6-fine.toml"),
    ),
];

fn default_true() -> bool {
    true
}
fn default_thickness() -> f64 {
    0.1
}

/// The robot's start pose as written in a scene file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Start {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// Heading (degrees, counter-clockwise from east).
    #[serde(default)]
    pub heading_deg: f64,
}

/// The goal: reached when the robot's reference point is within `radius` of `(x, y)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Goal {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// Radius (m); the reference framework counts 0.5 m.
    pub radius: f64,
}

/// The parts of a scene, as a scene file writes them: public fields, not yet checked.
///
/// Build a [`Scene`] from them with [`Scene::new`], which validates them once; a `Scene`
/// cannot be changed afterwards (edit its [`Scene::to_parts`] and build a new one).
///
/// ```
/// use ibsr_sim::{Obstacle, Scene};
/// let mut parts = Scene::builtin("maze4x4")?.to_parts();
/// parts.obstacles.push(Obstacle::axis_aligned([3.0, 3.0], [0.2, 0.2]));
/// let scene = Scene::new(parts.clone(), "edited maze")?;
/// assert_eq!(scene.obstacles().len(), 5);
/// parts.width = -1.0;
/// assert!(Scene::new(parts, "broken maze").is_err());
/// # Ok::<(), ibsr_sim::SimError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneParts {
    /// A short identifier.
    pub name: String,
    /// Free text.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// Area extent along x (m).
    pub width: f64,
    /// Area extent along y (m).
    pub height: f64,
    /// Side of the grid task's square cells (m).
    pub cell_size: f64,
    /// Whether four boundary walls enclose the area.
    #[serde(default = "default_true")]
    pub enclosed: bool,
    /// Thickness of the boundary walls (m), outside the area.
    #[serde(default = "default_thickness")]
    pub boundary_thickness: f64,
    /// Start pose.
    pub start: Start,
    /// Goal.
    pub goal: Goal,
    /// Walls and obstacles inside the area (boundary walls not included).
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    /// Moving obstacles ([`crate::movers`]); none by default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub movers: Vec<Mover>,
}

/// A navigation scene: area, obstacles, start, goal and the grid task's cell size — always
/// a valid one: every constructor checks its parts ([`SceneParts::validate`]) and the scene
/// cannot be changed afterwards, so the simulator and the tasks never check it again.
///
/// ```
/// use ibsr_sim::Scene;
/// let maze = Scene::builtin("maze4x4")?;
/// assert_eq!((maze.width(), maze.height(), maze.obstacles().len()), (4.0, 4.0, 4));
/// let again = Scene::from_toml_str(&maze.to_toml(), "round trip")?;
/// assert_eq!(again, maze);
/// # Ok::<(), ibsr_sim::SimError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(transparent)]
pub struct Scene {
    parts: SceneParts,
}

impl Scene {
    /// The names of the built-in scenes.
    pub fn builtin_names() -> Vec<&'static str> {
        BUILTIN.iter().map(|(n, _)| *n).collect()
    }

    /// A built-in scene by name (`maze4x4`, `scatter6x6`, and their 0.25 m cell variants
    /// `maze4x4-fine`, `scatter6x6-fine`).
    pub fn builtin(name: &str) -> Result<Scene> {
        let (_, text) =
            BUILTIN
                .iter()
                .find(|(n, _)| *n == name)
                .ok_or_else(|| SimError::UnknownScene {
                    name: name.to_string(),
                    known: Self::builtin_names().join(", "),
                })?;
        Scene::from_toml_str(text, &format!("builtin scene `{name}`"))
    }

    /// The TOML text of a built-in scene.
    pub fn builtin_toml(name: &str) -> Option<&'static str> {
        BUILTIN.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
    }

    /// A scene of `parts`, validated; `origin` (a file name, or what the parts came from)
    /// prefixes every error message (see [`SceneParts::validate`]).
    pub fn new(parts: SceneParts, origin: &str) -> Result<Scene> {
        parts.validate(origin)?;
        Ok(Scene { parts })
    }

    /// Parses and validates a scene; `origin` (a file name) prefixes every error message.
    ///
    /// A syntax error gives the line, the column and what was expected, but none of the
    /// text: the only words of it a message repeats are key names (``unknown field
    /// `colour` ``).
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Scene> {
        let parts: SceneParts = toml::from_str(text).map_err(|e| {
            let message = crate::parse_message::without_content(e.message());
            let message = match e.span() {
                Some(span) => {
                    let (line, column) = crate::parse_message::line_column(text, span.start);
                    format!("line {line} column {column}: {message}")
                }
                None => message,
            };
            SimError::Syntax {
                origin: origin.to_string(),
                message,
            }
        })?;
        Scene::new(parts, origin)
    }

    /// A built-in scene if `name_or_path` names one, else the TOML scene file at that path:
    /// what every "scene" argument of ibsr's command line and Python API accepts.
    ///
    /// A string that is neither a built-in name nor a path ending in `.toml` or naming an
    /// existing file is reported as an unknown built-in scene (the message lists them).
    ///
    /// ```
    /// use ibsr_sim::{Scene, SimError};
    /// assert_eq!(Scene::resolve("maze4x4")?, Scene::builtin("maze4x4")?);
    /// assert!(matches!(Scene::resolve("maze5x5"), Err(SimError::UnknownScene { .. })));
    /// assert!(matches!(Scene::resolve("no/such.toml"), Err(SimError::Io { .. })));
    /// # Ok::<(), SimError>(())
    /// ```
    pub fn resolve(name_or_path: &str) -> Result<Scene> {
        if Self::builtin_toml(name_or_path).is_some()
            || !(name_or_path.ends_with(".toml") || Path::new(name_or_path).exists())
        {
            Scene::builtin(name_or_path)
        } else {
            Scene::load(name_or_path)
        }
    }

    /// Reads, parses and validates a scene file.
    pub fn load(path: impl AsRef<Path>) -> Result<Scene> {
        let path = path.as_ref();
        let origin = path.display().to_string();
        let text = crate::io::read_text(path, crate::io::MAX_SCENE_FILE_BYTES)?;
        Scene::from_toml_str(&text, &origin)
    }

    /// The scene as TOML (loads back to an equal scene).
    pub fn to_toml(&self) -> String {
        // Serialising plain numbers and strings cannot fail.
        toml::to_string(self).unwrap_or_default()
    }

    /// Writes the scene as TOML, atomically (a temporary file renamed into place).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        crate::io::write_atomic(path.as_ref(), self.to_toml().as_bytes())
    }

    /// The parts the scene was built from (a copy: edit it and [`Scene::new`] a new scene).
    pub fn to_parts(&self) -> SceneParts {
        self.parts.clone()
    }

    /// The scene's parts, consumed.
    pub fn into_parts(self) -> SceneParts {
        self.parts
    }

    /// A short identifier.
    pub fn name(&self) -> &str {
        &self.parts.name
    }

    /// Free text.
    pub fn description(&self) -> &str {
        &self.parts.description
    }

    /// Area extent along x (m).
    pub fn width(&self) -> f64 {
        self.parts.width
    }

    /// Area extent along y (m).
    pub fn height(&self) -> f64 {
        self.parts.height
    }

    /// Side of the grid task's square cells (m).
    pub fn cell_size(&self) -> f64 {
        self.parts.cell_size
    }

    /// Whether four boundary walls enclose the area.
    pub fn enclosed(&self) -> bool {
        self.parts.enclosed
    }

    /// Thickness of the boundary walls (m), outside the area.
    pub fn boundary_thickness(&self) -> f64 {
        self.parts.boundary_thickness
    }

    /// The start pose as written in the scene (heading in degrees).
    pub fn start(&self) -> &Start {
        &self.parts.start
    }

    /// The goal.
    pub fn goal(&self) -> &Goal {
        &self.parts.goal
    }

    /// Walls and obstacles inside the area (boundary walls not included).
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.parts.obstacles
    }

    /// The moving obstacles ([`crate::movers`]).
    pub fn movers(&self) -> &[Mover] {
        &self.parts.movers
    }

    /// The start pose (heading in radians).
    pub fn start_pose(&self) -> Pose {
        self.parts.start_pose()
    }

    /// The goal position.
    pub fn goal_position(&self) -> [f64; 2] {
        self.parts.goal_position()
    }

    /// Every collider of the scene: the obstacles, then (if enclosed) the boundary walls
    /// west, east, south, north, each `boundary_thickness` thick just outside the area.
    pub fn colliders(&self) -> Vec<Obstacle> {
        let p = &self.parts;
        let mut all = p.obstacles.clone();
        if p.enclosed {
            let (w, h, t) = (p.width, p.height, p.boundary_thickness);
            all.push(Obstacle::axis_aligned(
                [-t / 2.0, h / 2.0],
                [t, h + 2.0 * t],
            ));
            all.push(Obstacle::axis_aligned(
                [w + t / 2.0, h / 2.0],
                [t, h + 2.0 * t],
            ));
            all.push(Obstacle::axis_aligned([w / 2.0, -t / 2.0], [w, t]));
            all.push(Obstacle::axis_aligned([w / 2.0, h + t / 2.0], [w, t]));
        }
        all
    }

    /// Number of grid cells along x and y (the last cell may stick out of the area when the
    /// size is not a multiple of the cell size).
    pub fn grid_shape(&self) -> (usize, usize) {
        let p = &self.parts;
        (
            (p.width / p.cell_size - 1e-9).ceil().max(1.0) as usize,
            (p.height / p.cell_size - 1e-9).ceil().max(1.0) as usize,
        )
    }
}

impl SceneParts {
    /// The start pose (heading in radians).
    pub fn start_pose(&self) -> Pose {
        Pose::new(
            self.start.x,
            self.start.y,
            self.start.heading_deg.to_radians(),
        )
    }

    /// The goal position.
    pub fn goal_position(&self) -> [f64; 2] {
        [self.goal.x, self.goal.y]
    }

    /// Checks that the scene is possible; errors name `origin` and the offending field.
    ///
    /// Every number is checked in the units and the type the simulator uses (rapier's
    /// geometry is single precision), so that a value that passes never turns into an
    /// infinity or a NaN later. Rejected: non-finite numbers; an area side above
    /// [`MAX_EXTENT`] or more than [`MAX_CELLS`] cells; an obstacle coordinate or size, or a
    /// goal radius, beyond [`MAX_OBSTACLE_COORDINATE`]; an angle (`start.heading_deg`,
    /// `angle_deg`) beyond [`MAX_ANGLE_DEG`]; a `boundary_thickness` above
    /// [`MAX_BOUNDARY_THICKNESS`] (whether enclosed or not); non-positive `width`, `height`,
    /// `cell_size`, goal `radius`; obstacle sizes, or the `boundary_thickness` of an enclosed
    /// scene, below [`MIN_LENGTH`]; more than [`MAX_OBSTACLES`] obstacles, or more than
    /// [`MAX_CROWDED_PAIRS`] pairs of them whose bounding boxes overlap; a cell larger than
    /// the area; a start or goal outside the area; a goal inside an obstacle; a start pose at
    /// which the robot's body overlaps an obstacle or sticks out of the area.
    ///
    /// Movers (`movers[i]`): more than [`MAX_MOVERS`]; a box `size` or disk `radius` below
    /// [`MIN_LENGTH`] or beyond the area's larger side (half of it for a radius); an
    /// `angle_deg` beyond [`MAX_ANGLE_DEG`]; fewer than 2 or more than
    /// [`crate::movers::MAX_WAYPOINTS`] waypoints, a waypoint outside the area, a path shorter
    /// than [`MIN_LENGTH`]; a `speed` not in `(0, MAX_MOVER_SPEED]`
    /// ([`crate::movers::MAX_MOVER_SPEED`]); a `phase` not in `[0, MAX_PHASE]`
    /// ([`crate::movers::MAX_PHASE`]); a mover that overlaps the robot's body at the start
    /// pose at `t = 0`. Movers may cross static obstacles, the goal and each other (they
    /// collide with the robot only), and the route checks ([`crate::passability`]) ignore
    /// them: a mover blocks a passage for a while, not for ever.
    pub fn validate(&self, origin: &str) -> Result<()> {
        let err = |field: &str, message: String| SimError::InvalidField {
            origin: origin.to_string(),
            field: field.to_string(),
            message,
        };
        // `v` lies in `[min, max]` (NaN never does); `min_open` excludes `min` itself.
        let within = |field: &str, v: f64, min: f64, min_open: bool, max: f64| {
            let above_min = if min_open { v > min } else { v >= min };
            if v.is_finite() && above_min && v <= max {
                Ok(())
            } else {
                let low = if min_open { "(" } else { "[" };
                Err(err(
                    field,
                    format!("must be a finite number in {low}{min}, {max}], got {v}"),
                ))
            }
        };
        let positive = |field: &str, v: f64, max: f64| within(field, v, 0.0, true, max);
        let length = |field: &str, v: f64, max: f64| within(field, v, MIN_LENGTH, false, max);
        let coordinate = |field: &str, v: f64| {
            within(
                field,
                v,
                -MAX_OBSTACLE_COORDINATE,
                false,
                MAX_OBSTACLE_COORDINATE,
            )
        };
        let angle = |field: &str, v: f64| within(field, v, -MAX_ANGLE_DEG, false, MAX_ANGLE_DEG);
        positive("width", self.width, MAX_EXTENT)?;
        positive("height", self.height, MAX_EXTENT)?;
        positive("cell_size", self.cell_size, MAX_EXTENT)?;
        let cells = (self.width / self.cell_size).ceil() * (self.height / self.cell_size).ceil();
        if cells > MAX_CELLS as f64 {
            return Err(err(
                "cell_size",
                format!(
                    "{} m gives {cells} cells, more than {MAX_CELLS}",
                    self.cell_size
                ),
            ));
        }
        if self.cell_size > self.width.min(self.height) {
            return Err(err(
                "cell_size",
                format!(
                    "{} is larger than the area ({} x {})",
                    self.cell_size, self.width, self.height
                ),
            ));
        }
        // Checked even when not enclosed: the value is saved and may be enclosed later.
        if self.enclosed {
            length(
                "boundary_thickness",
                self.boundary_thickness,
                MAX_BOUNDARY_THICKNESS,
            )?;
        } else {
            within(
                "boundary_thickness",
                self.boundary_thickness,
                0.0,
                false,
                MAX_BOUNDARY_THICKNESS,
            )?;
        }
        if self.obstacles.len() > MAX_OBSTACLES {
            return Err(err(
                "obstacles",
                format!(
                    "{} obstacles, more than the limit of {MAX_OBSTACLES}",
                    self.obstacles.len()
                ),
            ));
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            let center = format!("obstacles[{i}].center");
            let size = format!("obstacles[{i}].size");
            for v in o.center {
                coordinate(&center, v)?;
            }
            for v in o.size {
                length(&size, v, MAX_OBSTACLE_COORDINATE)?;
            }
            angle(&format!("obstacles[{i}].angle_deg"), o.angle_deg)?;
        }
        crate::crowding::check_crowding(&self.obstacles, 0.0).map_err(|m| err("obstacles", m))?;
        coordinate("start.x", self.start.x)?;
        coordinate("start.y", self.start.y)?;
        angle("start.heading_deg", self.start.heading_deg)?;
        coordinate("goal.x", self.goal.x)?;
        coordinate("goal.y", self.goal.y)?;
        positive("goal.radius", self.goal.radius, MAX_OBSTACLE_COORDINATE)?;
        let inside =
            |x: f64, y: f64| (0.0..=self.width).contains(&x) && (0.0..=self.height).contains(&y);
        let check_inside = |field: &str, x: f64, y: f64| {
            if inside(x, y) {
                Ok(())
            } else {
                Err(err(
                    field,
                    format!(
                        "({x}, {y}) lies outside the area [0, {}] x [0, {}]",
                        self.width, self.height
                    ),
                ))
            }
        };
        check_inside("goal", self.goal.x, self.goal.y)?;
        if let Some(i) = self
            .obstacles
            .iter()
            .position(|o| o.contains(self.goal_position()))
        {
            return Err(err(
                "goal",
                format!(
                    "({}, {}) lies inside obstacles[{i}]",
                    self.goal.x, self.goal.y
                ),
            ));
        }
        check_inside("start", self.start.x, self.start.y)?;
        let start = self.start_pose();
        if let Some(i) = self
            .obstacles
            .iter()
            .position(|o| shapes::robot_overlaps(start, o))
        {
            return Err(err(
                "start",
                format!(
                    "the robot's body at ({}, {}, {}°) overlaps obstacles[{i}]",
                    self.start.x, self.start.y, self.start.heading_deg
                ),
            ));
        }
        let corners = crate::robot::body_corners().map(|c| start.transform_point(c));
        if corners.iter().any(|c| !inside(c[0], c[1])) {
            return Err(err(
                "start",
                format!(
                    "the robot's body at ({}, {}, {}°) sticks out of the area",
                    self.start.x, self.start.y, self.start.heading_deg
                ),
            ));
        }
        crate::movers::check(&self.movers, self.width, self.height, start)
            .map_err(|(field, message)| err(&field, message))
    }
}
