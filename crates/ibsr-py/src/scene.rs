//! `ibsr.Scene`: the area, walls and obstacles, start pose and goal of a navigation task.

use std::path::PathBuf;

use ibsr_sim::Scene;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{Flag, Float, FsPath, Int, Seed, Text, f64_vector};
use crate::errors::IntoPyResult;
use crate::errors::{Kind, new_err};
use crate::render;

/// A scene: a rectangular area (metres, origin at its bottom-left corner, x east, y north),
/// rectangular walls and obstacles, the robot's start pose and the goal disk, and the cell
/// size of the grid task.
///
/// Build one with ``Scene.builtin("maze4x4")`` (see ``Scene.builtin_names()``),
/// ``Scene.load(path)`` (a TOML scene file), or ``Scene.from_toml(text)``. Every malformed or
/// impossible scene raises SceneError naming the file and the offending field or line.
#[pyclass(module = "ibsr._core", name = "Scene", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyScene {
    inner: Scene,
    /// The scene's name.
    #[pyo3(get)]
    name: String,
    /// A free-text description.
    #[pyo3(get)]
    description: String,
    /// Width of the area (m).
    #[pyo3(get)]
    width: f64,
    /// Height of the area (m).
    #[pyo3(get)]
    height: f64,
    /// Side of a grid-task cell (m).
    #[pyo3(get)]
    cell_size: f64,
    /// Whether boundary walls enclose the area.
    #[pyo3(get)]
    enclosed: bool,
}

impl From<Scene> for PyScene {
    /// The Python view of a scene: its scalar fields copied once (a scene never changes).
    fn from(inner: Scene) -> Self {
        PyScene {
            name: inner.name().to_string(),
            description: inner.description().to_string(),
            width: inner.width(),
            height: inner.height(),
            cell_size: inner.cell_size(),
            enclosed: inner.enclosed(),
            inner,
        }
    }
}

impl PyScene {
    /// The scene.
    pub fn inner(&self) -> &Scene {
        &self.inner
    }
}

#[pymethods]
impl PyScene {
    /// A built-in scene by name.
    #[staticmethod]
    fn builtin(name: Text) -> PyResult<Self> {
        Ok(Self::from(Scene::builtin(&name.get("name")?).py()?))
    }

    /// The names of the built-in scenes.
    #[staticmethod]
    fn builtin_names() -> Vec<&'static str> {
        Scene::builtin_names()
    }

    /// Reads and validates a TOML scene file.
    #[staticmethod]
    fn load(path: FsPath) -> PyResult<Self> {
        Ok(Self::from(Scene::load(&path.get("path")?).py()?))
    }

    /// Parses and validates TOML text; ``origin`` prefixes every error message.
    #[staticmethod]
    #[pyo3(
        signature = (text, origin = Text::of("<string>")),
        text_signature = "(text, origin='<string>')"
    )]
    fn from_toml(text: Text, origin: Text) -> PyResult<Self> {
        let (text, origin) = (text.get("text")?, origin.get("origin")?);
        Ok(Self::from(Scene::from_toml_str(&text, &origin).py()?))
    }

    /// A built-in name or a path to a TOML file, whichever ``name_or_path`` is.
    #[staticmethod]
    fn resolve(name_or_path: Text) -> PyResult<Self> {
        Ok(Self::from(
            Scene::resolve(&name_or_path.get("name_or_path")?).py()?,
        ))
    }

    /// A generated scene (docs/design.md §5): ``kind`` ``"scatter"`` (tilted sticks of the
    /// paper's sizes around a free route), ``"maze"`` (a perfect maze with extra openings) or
    /// ``"office"`` (rooms along corridors) over ``width`` x ``height`` m, ``density`` in
    /// [0, 1] (sticks per m² / share of maze walls kept / smaller rooms), the same scene for
    /// the same arguments. Every generated scene has a route for the robot's disk from start
    /// to goal; raises InvalidParameterError naming a bad argument and SceneError when no
    /// passable layout was found (lower the density).
    ///
    /// ``movers`` (an int >= 0) adds that many moving obstacles, disks and boxes moving at
    /// ``mover_speed`` m/s on random paths clear of the walls, the start and the goal
    /// (``Scene.movers``); the static layout is the same whatever their number.
    #[staticmethod]
    #[pyo3(
        signature = (
            kind, width, height, density, seed = Seed(0), *, cell_size = Float::of(0.5),
            reserve_route = Flag::of(true), movers = Int::Value(0),
            mover_speed = Float::of(ibsr_sim::generate::DEFAULT_MOVER_SPEED)
        ),
        text_signature = "(kind, width, height, density, seed=0, *, cell_size=0.5, reserve_route=True, movers=0, mover_speed=0.4)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn generate(
        kind: Text,
        width: Float,
        height: Float,
        density: Float,
        seed: Seed,
        cell_size: Float,
        reserve_route: Flag,
        movers: Int,
        mover_speed: Float,
    ) -> PyResult<Self> {
        let movers = crate::convert::count("movers", &movers)?;
        let options = ibsr_sim::GenerateOptions {
            kind: kind.get("kind")?.parse::<ibsr_sim::SceneKind>().py()?,
            width: width.get("width")?,
            height: height.get("height")?,
            density: density.get("density")?,
            seed: seed.0,
            cell_size: cell_size.get("cell_size")?,
            reserve_route: reserve_route.get("reserve_route")?,
            movers,
            mover_speed: mover_speed.get("mover_speed")?,
        };
        Ok(Self::from(ibsr_sim::generate(&options).py()?))
    }

    /// The kinds ``Scene.generate`` knows.
    #[staticmethod]
    fn generated_kinds() -> Vec<&'static str> {
        ibsr_sim::SceneKind::ALL
            .map(ibsr_sim::SceneKind::name)
            .to_vec()
    }

    /// The scene as TOML text (loads back to an equal scene).
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// Pickling support: a scene pickles as its TOML text (which loads back to an equal
    /// scene).
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (String, &'static str))> {
        let from_toml = slf.get_type().getattr("from_toml")?;
        Ok((from_toml, (slf.get().inner.to_toml(), "<pickled scene>")))
    }

    /// A scene never changes: its copy is itself.
    fn __copy__(slf: Bound<'_, Self>) -> Bound<'_, Self> {
        slf
    }

    /// A scene never changes: its deep copy is itself.
    fn __deepcopy__<'py>(slf: Bound<'py, Self>, _memo: &Bound<'py, PyAny>) -> Bound<'py, Self> {
        slf
    }

    /// Writes the scene as a TOML file, atomically.
    fn save(&self, path: FsPath) -> PyResult<()> {
        self.inner.save(&path.get("path")?).py()
    }

    /// The start pose ``(x, y, heading_deg)``.
    #[getter]
    fn start(&self) -> (f64, f64, f64) {
        let s = self.inner.start();
        (s.x, s.y, s.heading_deg)
    }

    /// The goal ``(x, y, radius)``.
    #[getter]
    fn goal(&self) -> (f64, f64, f64) {
        let g = self.inner.goal();
        (g.x, g.y, g.radius)
    }

    /// The obstacles as dicts ``{"center": (x, y), "size": (sx, sy), "angle_deg": a}``.
    #[getter]
    fn obstacles<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        obstacle_dicts(py, self.inner.obstacles())
    }

    /// The moving obstacles as dicts: ``{"shape": "disk", "radius": r, ...}`` or
    /// ``{"shape": "box", "size": (sx, sy), "angle_deg": a, ...}``, each with
    /// ``"waypoints"`` (a list of ``(x, y)``), ``"speed"`` (m/s), ``"mode"`` (``"loop"`` or
    /// ``"bounce"``) and ``"phase"`` (s).
    #[getter]
    fn movers<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.inner
            .movers()
            .iter()
            .map(|m| {
                let d = PyDict::new(py);
                match m.shape {
                    ibsr_sim::MoverShape::Box { size, angle_deg } => {
                        d.set_item("shape", "box")?;
                        d.set_item("size", (size[0], size[1]))?;
                        d.set_item("angle_deg", angle_deg)?;
                    }
                    ibsr_sim::MoverShape::Disk { radius } => {
                        d.set_item("shape", "disk")?;
                        d.set_item("radius", radius)?;
                    }
                }
                let waypoints: Vec<(f64, f64)> = m.waypoints.iter().map(|p| (p[0], p[1])).collect();
                d.set_item("waypoints", waypoints)?;
                d.set_item("speed", m.speed)?;
                let mode = match m.mode {
                    ibsr_sim::MoverMode::Loop => "loop",
                    ibsr_sim::MoverMode::Bounce => "bounce",
                };
                d.set_item("mode", mode)?;
                d.set_item("phase", m.phase)?;
                Ok(d)
            })
            .collect()
    }

    /// Where every mover's centre is at simulated time ``t`` (s, since the episode's reset):
    /// a list of ``(x, y)`` in the order of ``movers``. Raises InvalidParameterError for a
    /// ``t`` that is not a finite number >= 0.
    fn mover_positions(&self, t: f64) -> PyResult<Vec<(f64, f64)>> {
        if !(t.is_finite() && t >= 0.0) {
            return Err(ibsr_sim::SimError::invalid(
                "t",
                t,
                "must be a finite number >= 0 (s)",
            ))
            .py();
        }
        Ok(self
            .inner
            .movers()
            .iter()
            .map(|m| {
                let [x, y] = m.position_at(t);
                (x, y)
            })
            .collect())
    }

    /// Every collider (obstacles, then the boundary walls if enclosed), as ``obstacles``.
    #[getter]
    fn colliders<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        obstacle_dicts(py, &self.inner.colliders())
    }

    /// Number of grid cells ``(nx, ny)``.
    #[getter]
    fn grid_shape(&self) -> (usize, usize) {
        self.inner.grid_shape()
    }

    /// Loads a ROS map_server occupancy map (YAML + image: PGM, PPM, PNG or BMP) as an enclosed scene: occupied
    /// pixels become box obstacles (runs merged into rectangles). ``start`` is ``(x, y)`` or
    /// ``(x, y, theta)`` and ``goal`` ``(x, y)``, in the map frame (metres, radians).
    #[staticmethod]
    #[pyo3(signature = (
        yaml_path, *, start, goal, goal_radius = Float::of(0.5), cell_size = Float::of(0.5),
        name = Text::of("ros_map"), unknown_is_occupied = Flag::of(true)
    ),
    text_signature = "(yaml_path, *, start, goal, goal_radius=0.5, cell_size=0.5, name='ros_map', unknown_is_occupied=True)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn from_ros_map(
        yaml_path: FsPath,
        start: &Bound<'_, PyAny>,
        goal: &Bound<'_, PyAny>,
        goal_radius: Float,
        cell_size: Float,
        name: Text,
        unknown_is_occupied: Flag,
    ) -> PyResult<Self> {
        let yaml_path: PathBuf = yaml_path.get("yaml_path")?;
        let start = render::pose(Some(start))?.unwrap_or(ibsr_sim::Pose::new(0.0, 0.0, 0.0));
        let goal = match f64_vector("goal", goal)?[..] {
            [x, y] => [x, y],
            ref other => {
                return Err(new_err(
                    Kind::ShapeMismatch,
                    format!(
                        "shape mismatch for `goal`: expected (x, y), got {} values",
                        other.len()
                    ),
                ));
            }
        };
        let options = ibsr_sim::RosMapOptions {
            name: name.get("name")?,
            start,
            goal,
            goal_radius: goal_radius.get("goal_radius")?,
            cell_size: cell_size.get("cell_size")?,
            unknown_is_occupied: unknown_is_occupied.get("unknown_is_occupied")?,
        };
        Ok(Self::from(Scene::from_ros_map(&yaml_path, &options).py()?))
    }

    /// Draws the scene (walls, start, goal, cells, movers at simulated time ``time`` with
    /// their paths) as a (height, width, 3) uint8 array, with an optional ``robot`` pose
    /// ``(x, y[, theta])``, its 16 ``sonar`` readings as cones, and a ``trajectory`` of (k, 2)
    /// positions. ``pixels_per_metre=None`` is 100 px/m, lowered for a scene too large for a
    /// 2^24-pixel image; a number is that exact scale, at most 2000 (``InvalidParameterError``
    /// beyond, or when the image would be too large). ``margin`` is at most 1000 pixels.
    #[pyo3(signature = (
        *, robot = None, sonar = None, trajectory = None, pixels_per_metre = None,
        margin = Int::Value(12), show_cells = Flag::of(true), show_start = Flag::of(true),
        time = Float::of(0.0)
    ),
    text_signature = "($self, *, robot=None, sonar=None, trajectory=None, pixels_per_metre=None, margin=12, show_cells=True, show_start=True, time=0.0)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn render<'py>(
        &self,
        py: Python<'py>,
        robot: Option<&Bound<'py, PyAny>>,
        sonar: Option<&Bound<'py, PyAny>>,
        trajectory: Option<&Bound<'py, PyAny>>,
        pixels_per_metre: Option<Float>,
        margin: Int,
        show_cells: Flag,
        show_start: Flag,
        time: Float,
    ) -> PyResult<Bound<'py, numpy::PyArray3<u8>>> {
        let image = self.draw(
            robot,
            sonar,
            trajectory,
            pixels_per_metre,
            margin,
            show_cells,
            show_start,
            time,
        )?;
        render::image_to_numpy(py, image)
    }

    /// Writes the picture of ``render`` (same arguments) as a PNG file, atomically.
    #[pyo3(signature = (
        path, *, robot = None, sonar = None, trajectory = None, pixels_per_metre = None,
        margin = Int::Value(12), show_cells = Flag::of(true), show_start = Flag::of(true),
        time = Float::of(0.0)
    ),
    text_signature = "($self, path, *, robot=None, sonar=None, trajectory=None, pixels_per_metre=None, margin=12, show_cells=True, show_start=True, time=0.0)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn save_png(
        &self,
        path: FsPath,
        robot: Option<&Bound<'_, PyAny>>,
        sonar: Option<&Bound<'_, PyAny>>,
        trajectory: Option<&Bound<'_, PyAny>>,
        pixels_per_metre: Option<Float>,
        margin: Int,
        show_cells: Flag,
        show_start: Flag,
        time: Float,
    ) -> PyResult<()> {
        let path = path.get("path")?;
        let image = self.draw(
            robot,
            sonar,
            trajectory,
            pixels_per_metre,
            margin,
            show_cells,
            show_start,
            time,
        )?;
        image
            .save_png(&path)
            .map_err(|e| crate::errors::new_err(crate::errors::Kind::Ibsr, e.to_string()))
    }

    fn __repr__(&self) -> String {
        format!(
            "Scene({:?}, {} x {} m, {} obstacles{})",
            self.name,
            self.width,
            self.height,
            self.inner.obstacles().len(),
            match self.inner.movers().len() {
                0 => String::new(),
                n => format!(", {n} movers"),
            }
        )
    }
}

impl PyScene {
    #[allow(clippy::too_many_arguments)]
    fn draw(
        &self,
        robot: Option<&Bound<'_, PyAny>>,
        sonar: Option<&Bound<'_, PyAny>>,
        trajectory: Option<&Bound<'_, PyAny>>,
        pixels_per_metre: Option<Float>,
        margin: Int,
        show_cells: Flag,
        show_start: Flag,
        time: Float,
    ) -> PyResult<ibsr_sim::Image> {
        let options = render::options(
            &self.inner,
            pixels_per_metre,
            margin,
            show_cells,
            show_start,
        )?;
        let robot = render::pose(robot)?;
        let sonar = render::sonar(sonar)?;
        let trajectory = render::trajectory(trajectory)?;
        let time = time.get("time")?;
        if !(time.is_finite() && time >= 0.0) {
            return Err(ibsr_sim::SimError::invalid(
                "time",
                time,
                "must be a finite number >= 0 (s)",
            ))
            .py();
        }
        render::draw(
            &self.inner,
            &options,
            robot,
            sonar.as_ref(),
            &trajectory,
            time,
        )
    }
}

fn obstacle_dicts<'py>(
    py: Python<'py>,
    obstacles: &[ibsr_sim::Obstacle],
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    obstacles
        .iter()
        .map(|o| {
            let d = PyDict::new(py);
            d.set_item("center", (o.center[0], o.center[1]))?;
            d.set_item("size", (o.size[0], o.size[1]))?;
            d.set_item("angle_deg", o.angle_deg)?;
            Ok(d)
        })
        .collect()
}

/// A scene from a Python value: a Scene, a built-in name, or a path (str or os.PathLike).
pub fn scene_from_py(value: &Bound<'_, PyAny>) -> PyResult<Scene> {
    if let Ok(scene) = value.cast::<PyScene>() {
        return Ok(scene.get().inner.clone());
    }
    if let Ok(text) = value.extract::<String>() {
        return Scene::resolve(&text).py();
    }
    let path: PathBuf = value.extract().map_err(|_| {
        new_err(
            Kind::InvalidType,
            format!(
                "invalid parameter `scene`: expected a Scene, a built-in scene name or a path \
                 to a TOML file, got {}",
                crate::convert::type_name(value)
            ),
        )
    })?;
    Scene::load(&path).py()
}
