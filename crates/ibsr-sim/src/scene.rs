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
//! ```
//! Unknown keys are errors, and so is every impossible scene: see [`SceneParts::validate`].

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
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
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Scene> {
        let parts: SceneParts = toml::from_str(text).map_err(|e| SimError::Syntax {
            origin: origin.to_string(),
            message: e.to_string().trim_end().to_string(),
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
        let text = crate::io::read_text(path)?;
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
    /// Rejected: non-finite numbers; an area side above [`MAX_EXTENT`] or more than
    /// [`MAX_CELLS`] cells; an obstacle coordinate or size beyond
    /// [`MAX_OBSTACLE_COORDINATE`]; non-positive `width`, `height`, `cell_size`, goal
    /// `radius`, obstacle sizes, or `boundary_thickness` of an enclosed scene; a cell larger
    /// than the area; a start or goal outside the area; a goal inside an obstacle; a start
    /// pose at which the robot's body overlaps an obstacle or sticks out of the area.
    pub fn validate(&self, origin: &str) -> Result<()> {
        let err = |field: &str, message: String| SimError::InvalidField {
            origin: origin.to_string(),
            field: field.to_string(),
            message,
        };
        let positive = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(err(field, format!("must be a finite number > 0, got {v}")))
            }
        };
        let finite = |field: &str, v: f64| {
            if v.is_finite() {
                Ok(())
            } else {
                Err(err(field, format!("must be finite, got {v}")))
            }
        };
        positive("width", self.width)?;
        positive("height", self.height)?;
        positive("cell_size", self.cell_size)?;
        for (field, v) in [("width", self.width), ("height", self.height)] {
            if v > MAX_EXTENT {
                return Err(err(
                    field,
                    format!("{v} m exceeds the largest area side, {MAX_EXTENT} m"),
                ));
            }
        }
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
        if self.enclosed {
            positive("boundary_thickness", self.boundary_thickness)?;
        }
        let bounded = |field: &str, v: f64| {
            if v.abs() <= MAX_OBSTACLE_COORDINATE {
                Ok(())
            } else {
                Err(err(
                    field,
                    format!(
                        "{v} m exceeds the largest obstacle coordinate or size, {MAX_OBSTACLE_COORDINATE} m"
                    ),
                ))
            }
        };
        for (i, o) in self.obstacles.iter().enumerate() {
            let center = format!("obstacles[{i}].center");
            let size = format!("obstacles[{i}].size");
            for v in o.center {
                finite(&center, v)?;
                bounded(&center, v)?;
            }
            for v in o.size {
                positive(&size, v)?;
                bounded(&size, v)?;
            }
            finite(&format!("obstacles[{i}].angle_deg"), o.angle_deg)?;
        }
        finite("start.x", self.start.x)?;
        finite("start.y", self.start.y)?;
        finite("start.heading_deg", self.start.heading_deg)?;
        finite("goal.x", self.goal.x)?;
        finite("goal.y", self.goal.y)?;
        positive("goal.radius", self.goal.radius)?;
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
        Ok(())
    }
}
