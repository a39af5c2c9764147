//! ROS `map_server` occupancy maps (a YAML file and a PGM image) loaded as scenes.
//!
//! The YAML is the flat `key: value` format of `map_server`: `image`, `resolution`,
//! `origin: [x, y, yaw]`, `negate`, `occupied_thresh`, `free_thresh` and optionally `mode`
//! (`trinary`, the default, or `scale`/`raw`, which ibsr reads like `trinary`). The image is a
//! binary (P5) or ASCII (P2) PGM. As in `map_server`, a pixel of value `v` (scaled to
//! `[0, 1]` by the PGM's maxval) has occupancy `p = 1 − v` (or `p = v` when `negate: 1`); it
//! is occupied when `p > occupied_thresh`, free when `p < free_thresh`, unknown otherwise.
//!
//! # Coordinates
//! The scene frame is the map frame shifted so that the map's lower-left corner (the ROS
//! `origin`) is the scene's origin: scene = map − (origin x, origin y). Start and goal are
//! given in the **map** frame. Maps with a non-zero origin yaw are rejected.
//!
//! Occupied (and, by default, unknown) pixels become box obstacles; runs of pixels are merged
//! greedily into maximal rectangles, so a straight wall costs one collider, not one per pixel.

use std::path::{Path, PathBuf};

use crate::error::{Result, SimError};
use crate::pose::Pose;
use crate::scene::{Goal, Obstacle, Scene, Start};

/// How to turn a map into a scene.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RosMapOptions {
    /// The scene's name.
    pub name: String,
    /// The robot's start pose, in the map frame (m, rad).
    pub start: Pose,
    /// The goal position, in the map frame (m).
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
    /// Per pixel, row-major from the **top** row (as in the image): `Some(true)` occupied,
    /// `Some(false)` free, `None` unknown.
    pub cells: Vec<Option<bool>>,
}

fn map_err(origin: &Path, location: impl Into<String>, message: impl Into<String>) -> SimError {
    SimError::Map {
        origin: origin.display().to_string(),
        location: location.into(),
        message: message.into(),
    }
}

/// The YAML keys, parsed.
struct MapYaml {
    image: String,
    resolution: f64,
    origin: [f64; 3],
    negate: bool,
    occupied_thresh: f64,
    free_thresh: f64,
}

fn parse_yaml(text: &str, path: &Path) -> Result<MapYaml> {
    let (mut image, mut resolution, mut origin) = (None, None, None);
    let (mut negate, mut occupied, mut free) = (None, None, None);
    for (n, raw) in text.lines().enumerate() {
        let line_no = format!("line {}", n + 1);
        let line = raw.split('#').next().unwrap_or("").trim();
        if line.is_empty() || line == "---" {
            continue;
        }
        let (key, value) = line.split_once(':').ok_or_else(|| {
            map_err(
                path,
                &line_no,
                format!("expected `key: value`, got `{line}`"),
            )
        })?;
        let (key, value) = (key.trim(), value.trim());
        let number = |v: &str| {
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| {
                    map_err(
                        path,
                        &line_no,
                        format!("`{key}` must be a number, got `{v}`"),
                    )
                })
        };
        match key {
            "image" => image = Some(value.trim_matches(|c| c == '"' || c == '\'').to_string()),
            "resolution" => resolution = Some(number(value)?),
            "origin" => {
                let inner = value
                    .strip_prefix('[')
                    .and_then(|v| v.strip_suffix(']'))
                    .ok_or_else(|| {
                        map_err(path, &line_no, "`origin` must be a list `[x, y, yaw]`")
                    })?;
                let parts: Vec<&str> = inner.split(',').map(str::trim).collect();
                if parts.len() != 3 {
                    return Err(map_err(
                        path,
                        &line_no,
                        "`origin` must have three numbers `[x, y, yaw]`",
                    ));
                }
                origin = Some([number(parts[0])?, number(parts[1])?, number(parts[2])?]);
            }
            "negate" => {
                negate = Some(match value {
                    "0" | "false" => false,
                    "1" | "true" => true,
                    _ => {
                        return Err(map_err(
                            path,
                            &line_no,
                            format!("`negate` must be 0 or 1, got `{value}`"),
                        ));
                    }
                })
            }
            "occupied_thresh" => occupied = Some(number(value)?),
            "free_thresh" => free = Some(number(value)?),
            "mode" => {
                if !["trinary", "scale", "raw"].contains(&value) {
                    return Err(map_err(path, &line_no, format!("unknown `mode` `{value}`")));
                }
            }
            _ => return Err(map_err(path, &line_no, format!("unknown key `{key}`"))),
        }
    }
    let missing = |k: &str| map_err(path, format!("key {k}"), "missing");
    let y = MapYaml {
        image: image.ok_or_else(|| missing("image"))?,
        resolution: resolution.ok_or_else(|| missing("resolution"))?,
        origin: origin.ok_or_else(|| missing("origin"))?,
        negate: negate.unwrap_or(false),
        occupied_thresh: occupied.unwrap_or(0.65),
        free_thresh: free.unwrap_or(0.196),
    };
    if y.resolution <= 0.0 {
        return Err(map_err(path, "key resolution", "must be > 0"));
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

/// Reads a PGM (P5 or P2): `(width, height, maxval, values)`, values row-major from the top.
pub fn read_pgm(path: &Path) -> Result<(usize, usize, u32, Vec<u32>)> {
    let bytes = std::fs::read(path).map_err(|e| SimError::Io {
        origin: path.display().to_string(),
        message: e.to_string(),
    })?;
    let mut pos = 0usize;
    // Header tokens, skipping whitespace and `#` comments.
    let token = |pos: &mut usize| -> Option<String> {
        loop {
            while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
                *pos += 1;
            }
            if *pos < bytes.len() && bytes[*pos] == b'#' {
                while *pos < bytes.len() && bytes[*pos] != b'\n' {
                    *pos += 1;
                }
                continue;
            }
            break;
        }
        let start = *pos;
        while *pos < bytes.len() && !bytes[*pos].is_ascii_whitespace() {
            *pos += 1;
        }
        (start < *pos).then(|| String::from_utf8_lossy(&bytes[start..*pos]).into_owned())
    };
    let magic = token(&mut pos).ok_or_else(|| map_err(path, "header", "empty file"))?;
    if magic != "P5" && magic != "P2" {
        return Err(map_err(
            path,
            "header",
            format!("not a PGM (P5 or P2): magic `{magic}`"),
        ));
    }
    let mut dims = [0usize; 3];
    for (d, name) in dims.iter_mut().zip(["width", "height", "maxval"]) {
        let t =
            token(&mut pos).ok_or_else(|| map_err(path, "header", format!("missing {name}")))?;
        *d = t
            .parse()
            .ok()
            .filter(|&v| v > 0)
            .ok_or_else(|| map_err(path, "header", format!("bad {name} `{t}`")))?;
    }
    let [w, h, maxval] = dims;
    if maxval > 65535 {
        return Err(map_err(
            path,
            "header",
            format!("maxval {maxval} exceeds 65535"),
        ));
    }
    let n = w
        .checked_mul(h)
        .filter(|&n| n <= 1 << 28)
        .ok_or_else(|| map_err(path, "header", format!("image too large: {w} x {h}")))?;
    let mut values = Vec::with_capacity(n);
    if magic == "P5" {
        pos += 1; // the single whitespace byte after maxval
        let bpp = if maxval > 255 { 2 } else { 1 };
        let data = bytes.get(pos..pos + n * bpp).ok_or_else(|| {
            map_err(
                path,
                "pixel data",
                format!("truncated: expected {} bytes", n * bpp),
            )
        })?;
        if bpp == 1 {
            values.extend(data.iter().map(|&b| u32::from(b)));
        } else {
            values.extend(
                data.chunks_exact(2)
                    .map(|c| u32::from(c[0]) << 8 | u32::from(c[1])),
            );
        }
    } else {
        for k in 0..n {
            let t = token(&mut pos).ok_or_else(|| {
                map_err(
                    path,
                    "pixel data",
                    format!("truncated after {k} of {n} values"),
                )
            })?;
            values.push(
                t.parse()
                    .ok()
                    .ok_or_else(|| map_err(path, "pixel data", format!("bad value `{t}`")))?,
            );
        }
    }
    if let Some(v) = values.iter().find(|&&v| v > maxval as u32) {
        return Err(map_err(
            path,
            "pixel data",
            format!("value {v} exceeds maxval {maxval}"),
        ));
    }
    Ok((w, h, maxval as u32, values))
}

impl OccupancyMap {
    /// Loads a `map_server` YAML file and the image it names (relative to the YAML's folder).
    pub fn load(yaml_path: impl AsRef<Path>) -> Result<Self> {
        let yaml_path = yaml_path.as_ref();
        let text = std::fs::read_to_string(yaml_path).map_err(|e| SimError::Io {
            origin: yaml_path.display().to_string(),
            message: e.to_string(),
        })?;
        let y = parse_yaml(&text, yaml_path)?;
        let image = PathBuf::from(&y.image);
        let image = if image.is_absolute() {
            image
        } else {
            yaml_path.parent().unwrap_or(Path::new(".")).join(image)
        };
        let (width, height, maxval, values) = read_pgm(&image)?;
        let cells = values
            .iter()
            .map(|&v| {
                let x = f64::from(v) / f64::from(maxval);
                let p = if y.negate { x } else { 1.0 - x };
                if p > y.occupied_thresh {
                    Some(true)
                } else if p < y.free_thresh {
                    Some(false)
                } else {
                    None
                }
            })
            .collect();
        Ok(OccupancyMap {
            width,
            height,
            resolution: y.resolution,
            origin: y.origin,
            cells,
        })
    }

    /// The blocked pixels merged into maximal rectangles (greedy: grow right, then down), in
    /// the scene frame. Every blocked pixel is covered by exactly one rectangle.
    pub fn obstacles(&self, unknown_is_occupied: bool) -> Vec<Obstacle> {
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
                out.push(Obstacle::axis_aligned(
                    [(x0 + x1) / 2.0, (y0 + y1) / 2.0],
                    [x1 - x0, y1 - y0],
                ));
            }
        }
        out
    }
}

impl Scene {
    /// Loads a ROS `map_server` map (YAML + PGM) as an enclosed scene; see [`crate::rosmap`]
    /// for the coordinate convention. The scene is validated (start and goal inside, the
    /// start pose clear of obstacles).
    pub fn from_ros_map(yaml_path: impl AsRef<Path>, options: &RosMapOptions) -> Result<Scene> {
        let yaml_path = yaml_path.as_ref();
        let map = OccupancyMap::load(yaml_path)?;
        let [ox, oy, _] = map.origin;
        let scene = Scene {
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
            obstacles: map.obstacles(options.unknown_is_occupied),
        };
        scene.validate(&yaml_path.display().to_string())?;
        Ok(scene)
    }
}
