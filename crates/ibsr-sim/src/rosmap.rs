//! ROS `map_server` occupancy maps (a YAML file and an image) loaded as scenes.
//!
//! # The YAML file
//! A YAML mapping with the keys of `map_server`: `image` (the image file, with map_server's
//! semantics: a relative path is relative to the YAML file's folder, not the working
//! directory; an absolute one is used as is; a name with ` #` in it must be quoted, else
//! YAML reads a comment, and an unquoted one is an error), `resolution` (m per
//! pixel), `origin: [x, y, yaw]` (the map-frame pose of the lower-left pixel's corner),
//! and optionally `negate` (0 or 1, default 0), `occupied_thresh` (default 0.65),
//! `free_thresh` (default 0.196) and `mode` (`trinary`, the default, `scale` or `raw`).
//! Unknown and duplicate keys are errors; so are thresholds outside `[0, 1]`, a
//! `free_thresh` above `occupied_thresh`, a `resolution` outside [1 µm, 10 km], an `origin`
//! beyond 10^6 m, and a non-zero yaw. The YAML file is at most 1 MiB and the image at most
//! [`MAX_IMAGE_FILE_BYTES`], both regular files (a FIFO or a device is refused without
//! blocking); errors name the file and the place, and show none of its content.
//!
//! # The image
//! Any format map_server reads, recognised by its content whatever its file name: PGM (P2
//! ASCII, P5 binary, 8 or 16 bits), PPM (P6, which some map bundles save under a `.pgm`
//! name), PNG (grey, grey + alpha, RGB, RGBA, 8 or 16 bits) and BMP. A colour pixel counts
//! as the mean of its colour channels. At most [`MAX_PIXELS`] pixels; data after the last
//! pixel of a PGM or PPM is an error.
//!
//! # From pixels to occupancy (map_server's semantics)
//! A pixel's shade `x ∈ [0, 1]` (0 black, 1 white; samples scaled by the format's maximum)
//! gives its occupancy probability `p = 1 − x`, or `p = x` with `negate: 1` (black is
//! occupied unless negated). Then, by `mode`:
//! - `trinary`: occupied (100) when `p > occupied_thresh`, free (0) when `p < free_thresh`,
//!   unknown (−1) otherwise.
//! - `scale`: as `trinary` at both ends; between the thresholds the value is the gradient
//!   `⌊99 · (p − free_thresh) / (occupied_thresh − free_thresh)⌋`, and a pixel that is not
//!   fully opaque is unknown.
//! - `raw`: the value is the pixel's own `v = round(255 · x)` (`255 · (1 − x)` with
//!   `negate`), an occupancy in percent when `v ≤ 100`, unknown above.
//!
//! [`OccupancyMap::occupancy`] holds these published values. A scene needs each pixel
//! blocked or not, so [`OccupancyMap::cells`] classifies it: in `trinary` and `scale` modes
//! occupied when `p > occupied_thresh`, free when `p < free_thresh`, unknown otherwise (the
//! gradient of `scale` lies between the thresholds: neither free nor occupied); in `raw` mode
//! by the same thresholds applied to `v / 100`, and unknown above 100.
//!
//! # Coordinates
//! The scene frame is the map frame shifted so that the map's lower-left corner (the ROS
//! `origin`) is the scene's origin: scene = map − (origin x, origin y). Start and goal are
//! given in the **map** frame. Maps with a non-zero origin yaw are rejected.
//!
//! Occupied (and, by default, unknown) pixels become box obstacles; runs of pixels are merged
//! greedily into maximal rectangles, so a straight wall costs one collider, not one per pixel.

use std::path::{Path, PathBuf};

use image::{ImageError, ImageReader};
use serde_norway::Value;

use crate::error::{Result, SimError};
use crate::pose::Pose;
use crate::scene::{
    Goal, MAX_EXTENT, MAX_OBSTACLE_COORDINATE, MAX_OBSTACLES, MIN_LENGTH, Obstacle, Scene,
    SceneParts, Start,
};

/// How to turn a map into a scene.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RosMapOptions {
    /// The scene's name.
    pub name: String,
    /// The robot's start pose, in the map frame (m, rad).
    pub start: Pose,
    /// The goal position, in the map frame (m).
    #[serde(deserialize_with = "crate::shapes::exactly_two")]
    pub goal: [f64; 2],
    /// Goal radius (m).
    pub goal_radius: f64,
    /// The grid task's cell size (m).
    pub cell_size: f64,
    /// Treat unknown pixels as obstacles (the safe choice, and the default).
    pub unknown_is_occupied: bool,
}

impl RosMapOptions {
    /// Options with the start, goal and defaults: goal radius 0.5 m, cells 0.5 m, unknown =
    /// occupied.
    pub fn new(start: Pose, goal: [f64; 2]) -> Self {
        RosMapOptions {
            name: "ros_map".into(),
            start,
            goal,
            goal_radius: 0.5,
            cell_size: 0.5,
            unknown_is_occupied: true,
        }
    }
}

/// A `map_server` map: its metadata and per-pixel classification.
#[derive(Debug, Clone, PartialEq)]
pub struct OccupancyMap {
    /// Pixels per row.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Metres per pixel.
    pub resolution: f64,
    /// Map-frame pose of the lower-left pixel's corner `[x, y, yaw]`.
    pub origin: [f64; 3],
    /// The YAML's `mode`.
    pub mode: MapMode,
    /// Per pixel, row-major from the **top** row (as in the image): `Some(true)` occupied,
    /// `Some(false)` free, `None` unknown (see the module documentation for each mode).
    pub cells: Vec<Option<bool>>,
    /// Per pixel, in the same order, the value `map_server` publishes in its
    /// `OccupancyGrid`: 0–100 (occupancy in percent) or −1 (unknown).
    pub occupancy: Vec<i8>,
}

/// A pixel's class and published value, from its shade `s ∈ [0, 1]` (see the module
/// documentation).
fn classify(y: &MapYaml, shade: f64, opaque: bool) -> (Option<bool>, i8) {
    let (occupied, free) = (y.occupied_thresh, y.free_thresh);
    if y.mode == MapMode::Raw {
        let x = ((if y.negate { 1.0 - shade } else { shade }) * 255.0).round();
        if x > 100.0 {
            return (None, -1);
        }
        let class = if x / 100.0 > occupied {
            Some(true)
        } else if x / 100.0 < free {
            Some(false)
        } else {
            None
        };
        return (class, x as i8);
    }
    let p = if y.negate { shade } else { 1.0 - shade };
    if y.mode == MapMode::Scale && !opaque {
        (None, -1)
    } else if p > occupied {
        (Some(true), 100)
    } else if p < free {
        (Some(false), 0)
    } else if y.mode == MapMode::Scale {
        (None, (99.0 * (p - free) / (occupied - free)) as i8)
    } else {
        (None, -1)
    }
}

fn map_err(origin: &Path, location: impl Into<String>, message: impl Into<String>) -> SimError {
    SimError::Map {
        origin: origin.display().to_string(),
        location: location.into(),
        message: message.into(),
    }
}

/// How `map_server` turns a pixel's occupancy into the published value (the `mode` key).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MapMode {
    /// Occupied (100), free (0) or unknown (−1) by the two thresholds: the default.
    #[default]
    Trinary,
    /// As trinary, but the values between the thresholds become the gradient
    /// `⌊99 · (p − free_thresh) / (occupied_thresh − free_thresh)⌋`, and a pixel that is not
    /// fully opaque (PNG alpha) is unknown.
    Scale,
    /// The pixel's own value `x ∈ [0, 255]` (after `negate`) is published: 0–100 is an
    /// occupancy in percent, anything above is unknown; the thresholds do not apply.
    Raw,
}

/// The YAML keys as written, each checked and converted by [`parse_yaml`] (kept as YAML
/// values so that a wrong value gets a message naming its key). Unknown and duplicate keys
/// are errors of the YAML reader itself.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct MapYamlKeys {
    image: Value,
    resolution: Value,
    origin: Value,
    negate: Option<Value>,
    occupied_thresh: Option<Value>,
    free_thresh: Option<Value>,
    mode: Option<Value>,
}

/// The YAML keys, parsed.
struct MapYaml {
    image: String,
    resolution: f64,
    origin: [f64; 3],
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
    mode: MapMode,
}

/// What kind of YAML value `value` is, for messages (never the value itself: the file may
/// be anything).
fn kind(value: &Value) -> &'static str {
    match value {
        Value::Null => "nothing",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Sequence(_) => "a list",
        Value::Mapping(_) => "a mapping",
        Value::Tagged(_) => "a tagged value",
    }
}

/// A number as written (numbers show no content), else the value's kind.
fn kind_or_number(value: &Value) -> String {
    match value {
        Value::Number(n) => format!("{n}"),
        other => kind(other).to_string(),
    }
}

/// A short identifier as written (as a key name would be), else the value's kind.
fn kind_or_word(value: &Value) -> String {
    match value.as_str() {
        Some(w) if w.len() <= 16 && w.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') => {
            format!("`{w}`")
        }
        _ => kind(value).to_string(),
    }
}

/// The YAML keys whose value is a file name: an unquoted one followed by ` #` loses the rest
/// of the line to a comment.
const FILE_NAME_KEYS: [&str; 1] = ["image"];

/// Rejects an unquoted file name with a ` #` in it: YAML (and map_server) read the rest of
/// the line as a comment, so `image: map #2.pgm` would silently name `map`.
fn check_no_comment_in_file_names(text: &str, path: &Path) -> Result<()> {
    for (i, line) in text.lines().enumerate() {
        for key in FILE_NAME_KEYS {
            let Some(value) = line
                .strip_prefix(key)
                .and_then(|rest| rest.trim_start().strip_prefix(':'))
            else {
                continue;
            };
            let value = value.trim_start();
            if !value.starts_with(['"', '\'', '#']) && value.contains([' ', '\t']) {
                let before_comment = value.find(" #").or_else(|| value.find("\t#"));
                if before_comment.is_some() {
                    return Err(map_err(
                        path,
                        format!("line {}", i + 1),
                        format!(
                            "`{key}`: an unquoted file name with ` #` in it: YAML reads the \
                             rest of the line as a comment; quote the name"
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

fn parse_yaml(text: &str, path: &Path) -> Result<MapYaml> {
    check_no_comment_in_file_names(text, path)?;
    let keys: MapYamlKeys = serde_norway::from_str(text).map_err(|e| {
        let message = e.to_string();
        // The reader appends the position to its message; it becomes the location instead.
        let message = message
            .split_once(" at line ")
            .map_or(message.as_str(), |(m, _)| m);
        let message = crate::parse_message::without_content(message);
        let location = e.location().map_or_else(
            || "document".to_string(),
            |l| format!("line {} column {}", l.line(), l.column()),
        );
        map_err(path, location, message)
    })?;
    let key_err = |key: &str, message: String| map_err(path, format!("key {key}"), message);
    let number = |key: &str, v: &Value| {
        v.as_f64().filter(|x| x.is_finite()).ok_or_else(|| {
            key_err(
                key,
                format!("`{key}` must be a finite number, got {}", kind(v)),
            )
        })
    };
    let image = match &keys.image {
        Value::String(s) => s.clone(),
        other => {
            return Err(key_err(
                "image",
                format!("`image` must be a file name, got {}", kind(other)),
            ));
        }
    };
    let origin = match &keys.origin {
        Value::Sequence(parts) if parts.len() == 3 => [
            number("origin", &parts[0])?,
            number("origin", &parts[1])?,
            number("origin", &parts[2])?,
        ],
        Value::Sequence(_) => {
            return Err(key_err(
                "origin",
                "`origin` must have three numbers `[x, y, yaw]`".into(),
            ));
        }
        _ => {
            return Err(key_err(
                "origin",
                "`origin` must be a list `[x, y, yaw]`".into(),
            ));
        }
    };
    let negate = match &keys.negate {
        None => false,
        Some(Value::Bool(b)) => *b,
        Some(v) if v.as_u64() == Some(0) => false,
        Some(v) if v.as_u64() == Some(1) => true,
        Some(v) => {
            return Err(key_err(
                "negate",
                format!("`negate` must be 0 or 1, got {}", kind_or_number(v)),
            ));
        }
    };
    let mode = match keys.mode.as_ref().map(|v| (v.as_str(), v)) {
        None | Some((Some("trinary"), _)) => MapMode::Trinary,
        Some((Some("scale"), _)) => MapMode::Scale,
        Some((Some("raw"), _)) => MapMode::Raw,
        Some((_, v)) => {
            return Err(key_err(
                "mode",
                format!(
                    "`mode` must be `trinary`, `scale` or `raw`, got {}",
                    kind_or_word(v)
                ),
            ));
        }
    };
    let threshold = |key: &str, v: &Option<Value>, default: f64| {
        v.as_ref().map_or(Ok(default), |v| number(key, v))
    };
    let y = MapYaml {
        image,
        resolution: number("resolution", &keys.resolution)?,
        origin,
        negate,
        occupied_thresh: threshold("occupied_thresh", &keys.occupied_thresh, 0.65)?,
        free_thresh: threshold("free_thresh", &keys.free_thresh, 0.196)?,
        mode,
    };
    if !(MIN_LENGTH..=MAX_EXTENT).contains(&y.resolution) {
        return Err(map_err(
            path,
            "key resolution",
            format!("must lie in [{MIN_LENGTH}, {MAX_EXTENT}] m per pixel"),
        ));
    }
    if y.origin.iter().any(|v| v.abs() > MAX_OBSTACLE_COORDINATE) {
        return Err(map_err(
            path,
            "key origin",
            format!("coordinates must lie within ±{MAX_OBSTACLE_COORDINATE} m"),
        ));
    }
    if !(0.0..=1.0).contains(&y.occupied_thresh) || !(0.0..=1.0).contains(&y.free_thresh) {
        return Err(map_err(
            path,
            "key occupied_thresh/free_thresh",
            "thresholds must lie in [0, 1]",
        ));
    }
    if y.free_thresh > y.occupied_thresh {
        return Err(map_err(
            path,
            "key free_thresh",
            "must not exceed occupied_thresh",
        ));
    }
    if y.origin[2] != 0.0 {
        return Err(map_err(
            path,
            "key origin",
            "maps with a non-zero yaw are not supported",
        ));
    }
    Ok(y)
}

/// The most pixels a map image may have (8192 × 8192): loading one takes about 24 bytes a
/// pixel at the peak (the decoded image, the shades, the classes), 1.5 GiB here.
pub const MAX_PIXELS: u64 = 1 << 26;
/// The largest map image file (bytes): an uncompressed 16-bit RGBA raster of
/// [`MAX_PIXELS`], or an ASCII PGM of them, fits.
pub const MAX_IMAGE_FILE_BYTES: u64 = 8 * MAX_PIXELS + (1 << 20);

/// A decoded map image: per pixel, row-major from the top, the mean of its colour channels
/// scaled to `[0, 1]` (0 black, 1 white) and whether it is fully opaque.
struct Shades {
    width: usize,
    height: usize,
    pixels: Vec<(f64, bool)>,
}

/// Reads a map image in any format `map_server` maps come in — PGM (P2, P5), PPM (P6, also
/// when saved under a `.pgm` name), PNG, BMP — recognised by its content, not its name.
/// Errors say where the file is wrong, never what it holds (it may be any file).
fn read_image(path: &Path) -> Result<Shades> {
    let not_an_image = || {
        map_err(
            path,
            "header",
            "not an image map_server reads (PGM P2/P5, PPM P6, PNG, BMP)",
        )
    };
    let image_err = |location: &str, e: ImageError| match e {
        ImageError::IoError(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => map_err(
            path,
            "pixel data",
            "truncated: the file ends before its last pixel",
        ),
        ImageError::Unsupported(_) => not_an_image(),
        ImageError::Limits(_) => map_err(path, location, "too large to decode"),
        // The decoders' messages may quote the file's bytes: say only where it failed.
        _ => map_err(
            path,
            location,
            format!("malformed {location} for its format"),
        ),
    };
    let bytes = crate::io::read_bytes(path, MAX_IMAGE_FILE_BYTES)?;
    let reader = || {
        ImageReader::new(std::io::Cursor::new(bytes.as_slice()))
            .with_guessed_format()
            .map_err(crate::io::io_error(path))
    };
    let probe = reader()?;
    if probe.format().is_none() {
        return Err(not_an_image());
    }
    let (w, h) = probe
        .into_dimensions()
        .map_err(|e| image_err("header", e))?;
    if u64::from(w) * u64::from(h) > MAX_PIXELS {
        return Err(map_err(
            path,
            "header",
            format!("image too large: {w} x {h}, more than {MAX_PIXELS} pixels"),
        ));
    }
    let image = reader()?.decode().map_err(|e| image_err("pixel data", e))?;
    crate::pnm::check_no_trailing_data(&bytes).map_err(|m| map_err(path, "end of file", m))?;
    // The mean of the colour channels over the format's maximum, and full opacity; 16-bit
    // images keep their precision, 8-bit ones divide by 255 exactly as map_server does.
    let shade = |c: [f64; 4], max: f64| ((c[0] + c[1] + c[2]) / 3.0 / max, c[3] == max);
    let pixels = if image.color().bytes_per_pixel() > image.color().channel_count() {
        let rgba = image.into_rgba16();
        rgba.pixels()
            .map(|p| shade(p.0.map(f64::from), 65535.0))
            .collect()
    } else {
        let rgba = image.into_rgba8();
        rgba.pixels()
            .map(|p| shade(p.0.map(f64::from), 255.0))
            .collect()
    };
    Ok(Shades {
        width: w as usize,
        height: h as usize,
        pixels,
    })
}

impl OccupancyMap {
    /// Loads a `map_server` YAML file and the image it names, as map_server does: a relative
    /// `image` path is relative to the YAML's folder, an absolute one is used as it is.
    ///
    /// ```
    /// use ibsr_sim::{MapMode, OccupancyMap};
    /// let dir = std::env::temp_dir().join(format!("ibsr_doc_map_{}", std::process::id()));
    /// std::fs::create_dir_all(&dir)?;
    /// // A 3 x 1 ASCII PGM: black (occupied), mid grey (unknown), white (free).
    /// std::fs::write(dir.join("m.pgm"), "P2 3 1 255\n0 128 255\n")?;
    /// std::fs::write(dir.join("m.yaml"), "image: m.pgm\nresolution: 0.05\norigin: [0, 0, 0]\n")?;
    /// let map = OccupancyMap::load(dir.join("m.yaml"))?;
    /// assert_eq!(map.cells, [Some(true), None, Some(false)]);
    /// assert_eq!((map.occupancy, map.mode), (vec![100, -1, 0], MapMode::Trinary));
    /// # std::fs::remove_dir_all(&dir)?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn load(yaml_path: impl AsRef<Path>) -> Result<Self> {
        let yaml_path = yaml_path.as_ref();
        let text = crate::io::read_text(yaml_path, crate::io::MAX_MAP_YAML_BYTES)?;
        let y = parse_yaml(&text, yaml_path)?;
        let image = PathBuf::from(&y.image);
        let image = if image.is_absolute() {
            image
        } else {
            yaml_path.parent().unwrap_or(Path::new(".")).join(image)
        };
        let shades = read_image(&image)?;
        let (cells, occupancy) = shades
            .pixels
            .iter()
            .map(|&(shade, opaque)| classify(&y, shade, opaque))
            .unzip();
        Ok(OccupancyMap {
            width: shades.width,
            height: shades.height,
            resolution: y.resolution,
            origin: y.origin,
            mode: y.mode,
            cells,
            occupancy,
        })
    }

    /// The blocked pixels merged into maximal rectangles (greedy: grow right, then down), in
    /// the scene frame. Every blocked pixel is covered by exactly one rectangle.
    pub fn obstacles(&self, unknown_is_occupied: bool) -> Vec<Obstacle> {
        self.obstacles_at_most(unknown_is_occupied, usize::MAX)
            .unwrap_or_default()
    }

    /// [`OccupancyMap::obstacles`], or `None` as soon as there are more than `limit` of them
    /// (a speckled map can have a rectangle per pixel: stop before allocating them all).
    fn obstacles_at_most(&self, unknown_is_occupied: bool, limit: usize) -> Option<Vec<Obstacle>> {
        let (w, h, res) = (self.width, self.height, self.resolution);
        let blocked = |k: usize| self.cells[k].unwrap_or(unknown_is_occupied);
        let mut used = vec![false; w * h];
        let mut out = Vec::new();
        for row in 0..h {
            for col in 0..w {
                if used[row * w + col] || !blocked(row * w + col) {
                    continue;
                }
                let mut c1 = col + 1;
                while c1 < w && !used[row * w + c1] && blocked(row * w + c1) {
                    c1 += 1;
                }
                let mut r1 = row + 1;
                while r1 < h && (col..c1).all(|c| !used[r1 * w + c] && blocked(r1 * w + c)) {
                    r1 += 1;
                }
                for r in row..r1 {
                    for c in col..c1 {
                        used[r * w + c] = true;
                    }
                }
                // Image rows run down from the top; scene y runs up from the bottom.
                let (x0, x1) = (col as f64 * res, c1 as f64 * res);
                let (y0, y1) = ((h - r1) as f64 * res, (h - row) as f64 * res);
                if out.len() == limit {
                    return None;
                }
                out.push(Obstacle::axis_aligned(
                    [(x0 + x1) / 2.0, (y0 + y1) / 2.0],
                    [x1 - x0, y1 - y0],
                ));
            }
        }
        Some(out)
    }
}

impl Scene {
    /// Loads a ROS `map_server` map (YAML + image) as an enclosed scene; see [`crate::rosmap`]
    /// for the coordinate convention. The scene is validated (start and goal inside, the
    /// start pose clear of obstacles).
    pub fn from_ros_map(yaml_path: impl AsRef<Path>, options: &RosMapOptions) -> Result<Scene> {
        let yaml_path = yaml_path.as_ref();
        let map = OccupancyMap::load(yaml_path)?;
        let [ox, oy, _] = map.origin;
        let obstacles = map
            .obstacles_at_most(options.unknown_is_occupied, MAX_OBSTACLES)
            .ok_or_else(|| SimError::InvalidField {
                origin: yaml_path.display().to_string(),
                field: "obstacles".into(),
                message: format!(
                    "the map's blocked pixels make more than the limit of {MAX_OBSTACLES} \
                     rectangles"
                ),
            })?;
        let parts = SceneParts {
            name: options.name.clone(),
            description: format!("ROS map {}", yaml_path.display()),
            width: map.width as f64 * map.resolution,
            height: map.height as f64 * map.resolution,
            cell_size: options.cell_size,
            enclosed: true,
            boundary_thickness: 0.1,
            start: Start {
                x: options.start.x - ox,
                y: options.start.y - oy,
                heading_deg: options.start.theta.to_degrees(),
            },
            goal: Goal {
                x: options.goal[0] - ox,
                y: options.goal[1] - oy,
                radius: options.goal_radius,
            },
            obstacles,
            movers: Vec::new(),
        };
        Scene::new(parts, &yaml_path.display().to_string())
    }
}
