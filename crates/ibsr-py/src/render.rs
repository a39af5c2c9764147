//! Pictures: sim's renderer as NumPy RGB frames and PNG files.

use ibsr_sim::{Image, Overlay, Pose, RenderOptions, Scene, render_rgb};
use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray3};
use pyo3::prelude::*;

use crate::convert::{Int, f64_array, f64_vector};
use crate::errors::{Kind, new_err};

/// The drawing options of the Python keyword arguments, checked.
pub fn options(
    pixels_per_metre: f64,
    margin: Int,
    show_cells: bool,
    show_start: bool,
) -> PyResult<RenderOptions> {
    if !(pixels_per_metre.is_finite() && pixels_per_metre > 0.0 && pixels_per_metre <= 2000.0) {
        return Err(new_err(
            Kind::InvalidParameter,
            format!(
                "invalid parameter `pixels_per_metre` = {pixels_per_metre}: must be a finite \
                 number in (0, 2000]"
            ),
        ));
    }
    let margin = margin.get("margin")?;
    let margin = usize::try_from(margin)
        .ok()
        .filter(|&m| m <= 10_000)
        .ok_or_else(|| {
            new_err(
                Kind::InvalidParameter,
                format!("invalid parameter `margin` = {margin}: must be in [0, 10000] pixels"),
            )
        })?;
    Ok(RenderOptions {
        pixels_per_metre,
        margin,
        show_cells,
        show_start,
    })
}

/// An image as a new (height, width, 3) uint8 array.
pub fn image_to_numpy<'py>(py: Python<'py>, image: Image) -> PyResult<Bound<'py, PyArray3<u8>>> {
    Array3::from_shape_vec((image.height, image.width, 3), image.pixels)
        .map(|a| a.into_pyarray(py))
        .map_err(|e| new_err(Kind::ShapeMismatch, e.to_string()))
}

/// A trajectory from a (k, 2) array-like of positions (metres).
pub fn trajectory(value: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<[f64; 2]>> {
    let Some(value) = value else {
        return Ok(Vec::new());
    };
    let (data, shape) = f64_array("trajectory", value)?;
    if shape.len() != 2 || shape[1] != 2 {
        return Err(new_err(
            Kind::ShapeMismatch,
            format!("shape mismatch for `trajectory`: expected (k, 2) positions, got {shape:?}"),
        ));
    }
    Ok(data.chunks_exact(2).map(|p| [p[0], p[1]]).collect())
}

/// A robot pose from `(x, y)` or `(x, y, theta)` (radians).
pub fn pose(value: Option<&Bound<'_, PyAny>>) -> PyResult<Option<Pose>> {
    let Some(value) = value else {
        return Ok(None);
    };
    let v = f64_vector("robot", value)?;
    match v[..] {
        [x, y] => Ok(Some(Pose::new(x, y, 0.0))),
        [x, y, theta] => Ok(Some(Pose::new(x, y, theta))),
        _ => Err(new_err(
            Kind::ShapeMismatch,
            format!(
                "shape mismatch for `robot`: expected (x, y) or (x, y, theta), got {} values",
                v.len()
            ),
        )),
    }
}

/// 16 sonar readings.
pub fn sonar(
    value: Option<&Bound<'_, PyAny>>,
) -> PyResult<Option<[f64; ibsr_sim::robot::N_SONARS]>> {
    let Some(value) = value else {
        return Ok(None);
    };
    let v = f64_vector("sonar", value)?;
    let readings: [f64; ibsr_sim::robot::N_SONARS] = v.as_slice().try_into().map_err(|_| {
        new_err(
            Kind::ShapeMismatch,
            format!(
                "shape mismatch for `sonar`: expected {} readings, got {}",
                ibsr_sim::robot::N_SONARS,
                v.len()
            ),
        )
    })?;
    Ok(Some(readings))
}

/// Draws `scene` with the optional robot, sonar cones and trajectory.
pub fn draw(
    scene: &Scene,
    options: &RenderOptions,
    robot: Option<Pose>,
    sonar: Option<&[f64; ibsr_sim::robot::N_SONARS]>,
    trajectory: &[[f64; 2]],
    time: f64,
) -> PyResult<Image> {
    if sonar.is_some() && robot.is_none() {
        return Err(new_err(
            Kind::InvalidParameter,
            "invalid parameter `sonar`: sonar cones are drawn from the robot: give `robot` too",
        ));
    }
    Ok(render_rgb(
        scene,
        options,
        &Overlay {
            robot,
            sonar,
            trajectory,
            time,
        },
    ))
}
