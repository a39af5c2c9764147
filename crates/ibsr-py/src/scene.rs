//! `ibsr.Scene`: the area, walls and obstacles, start pose and goal of a navigation task.

use std::path::PathBuf;

use ibsr_sim::Scene;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::IntoPyResult;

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
    pub inner: Scene,
}

#[pymethods]
impl PyScene {
    /// A built-in scene by name.
    #[staticmethod]
    fn builtin(name: &str) -> PyResult<Self> {
        Ok(Self {
            inner: Scene::builtin(name).py()?,
        })
    }

    /// The names of the built-in scenes.
    #[staticmethod]
    fn builtin_names() -> Vec<&'static str> {
        Scene::builtin_names()
    }

    /// Reads and validates a TOML scene file.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Ok(Self {
            inner: Scene::load(&path).py()?,
        })
    }

    /// Parses and validates TOML text; ``origin`` prefixes every error message.
    #[staticmethod]
    #[pyo3(signature = (text, origin = "<string>"))]
    fn from_toml(text: &str, origin: &str) -> PyResult<Self> {
        Ok(Self {
            inner: Scene::from_toml_str(text, origin).py()?,
        })
    }

    /// A built-in name or a path to a TOML file, whichever ``name_or_path`` is.
    #[staticmethod]
    fn resolve(name_or_path: &str) -> PyResult<Self> {
        Ok(Self {
            inner: resolve_scene(name_or_path)?,
        })
    }

    /// The scene as TOML text (loads back to an equal scene).
    fn to_toml(&self) -> String {
        self.inner.to_toml()
    }

    /// Writes the scene as a TOML file, atomically.
    fn save(&self, path: PathBuf) -> PyResult<()> {
        self.inner.save(&path).py()
    }

    /// The scene's name.
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }

    /// A free-text description.
    #[getter]
    fn description(&self) -> String {
        self.inner.description.clone()
    }

    /// Width of the area (m).
    #[getter]
    fn width(&self) -> f64 {
        self.inner.width
    }

    /// Height of the area (m).
    #[getter]
    fn height(&self) -> f64 {
        self.inner.height
    }

    /// Side of a grid-task cell (m).
    #[getter]
    fn cell_size(&self) -> f64 {
        self.inner.cell_size
    }

    /// Whether boundary walls enclose the area.
    #[getter]
    fn enclosed(&self) -> bool {
        self.inner.enclosed
    }

    /// The start pose ``(x, y, heading_deg)``.
    #[getter]
    fn start(&self) -> (f64, f64, f64) {
        let s = &self.inner.start;
        (s.x, s.y, s.heading_deg)
    }

    /// The goal ``(x, y, radius)``.
    #[getter]
    fn goal(&self) -> (f64, f64, f64) {
        let g = &self.inner.goal;
        (g.x, g.y, g.radius)
    }

    /// The obstacles as dicts ``{"center": (x, y), "size": (sx, sy), "angle_deg": a}``.
    #[getter]
    fn obstacles<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        obstacle_dicts(py, &self.inner.obstacles)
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

    fn __repr__(&self) -> String {
        format!(
            "Scene({:?}, {} x {} m, {} obstacles)",
            self.inner.name,
            self.inner.width,
            self.inner.height,
            self.inner.obstacles.len()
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

/// A built-in scene if `name_or_path` names one, else the TOML file at that path.
pub fn resolve_scene(name_or_path: &str) -> PyResult<Scene> {
    if Scene::builtin_names().contains(&name_or_path) {
        Scene::builtin(name_or_path).py()
    } else if name_or_path.ends_with(".toml") || std::path::Path::new(name_or_path).exists() {
        Scene::load(name_or_path).py()
    } else {
        // Neither: report it as an unknown built-in (the message lists the known ones).
        Scene::builtin(name_or_path).py()
    }
}

/// A scene from a Python value: a Scene, a built-in name, or a path (str or os.PathLike).
pub fn scene_from_py(value: &Bound<'_, PyAny>) -> PyResult<Scene> {
    if let Ok(scene) = value.cast::<PyScene>() {
        return Ok(scene.get().inner.clone());
    }
    if let Ok(text) = value.extract::<String>() {
        return resolve_scene(&text);
    }
    let path: PathBuf = value.extract().map_err(|_| {
        pyo3::exceptions::PyTypeError::new_err(
            "`scene` must be a Scene, a built-in scene name or a path to a TOML file",
        )
    })?;
    Scene::load(&path).py()
}
