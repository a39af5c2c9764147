//! Pictures: sim's renderer as NumPy RGB frames and PNG files.

use ibsr_sim::{Image, Overlay, Pose, RenderOptions, Scene, render_rgb};
use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray3};
use pyo3::prelude::*;

use crate::convert::{Flag, Float, Int, f64_array, f64_vector};
use crate::errors::{IntoPyResult, Kind, new_err};

/// The drawing options of the Python keyword arguments, as Rust checks them
/// ([`RenderOptions::validate`], and the image size when drawn).
///
/// `pixels_per_metre = None` (the default) is 100 px/m, lowered for a scene too large to draw
/// at that scale ([`RenderOptions::fitted`]): a picture of any scene. A number given is
/// drawn at exactly that scale, or is an `InvalidParameterError` naming its limit.
pub fn options(
    scene: &Scene,
    pixels_per_metre: Option<Float>,
    margin: Int,
    show_cells: Flag,
    show_start: Flag,
) -> PyResult<RenderOptions> {
    let (show_cells, show_start) = (show_cells.get("show_cells")?, show_start.get("show_start")?);
    let margin = margin.get("margin")?;
    let margin = usize::try_from(margin).map_err(|_| {
        new_err(
            Kind::InvalidParameter,
            format!(
                "invalid parameter `margin` = {margin}: must be in [0, {}] pixels",
                ibsr_sim::render::MAX_MARGIN
            ),
        )
    })?;
    let explicit = pixels_per_metre
        .map(|p| p.get("pixels_per_metre"))
        .transpose()?;
    let options = RenderOptions {
        pixels_per_metre: explicit.unwrap_or(RenderOptions::default().pixels_per_metre),
        margin,
        show_cells,
        show_start,
    };
    options.validate().py()?;
    Ok(match explicit {
        Some(_) => options,
        None => options.fitted(scene),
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
    render_rgb(
        scene,
        options,
        &Overlay {
            robot,
            sonar,
            trajectory,
            time,
        },
    )
    .py()
}
