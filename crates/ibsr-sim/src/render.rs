//! Pictures of a scene: walls, start, goal, cells, movers (at a given time, with their
//! paths), the robot with its 16 sonar cones, and a trajectory, drawn into an RGB8 buffer (fast enough to call every frame, as Gymnasium's
//! `render_mode="rgb_array"` does) and saved as PNG.

use std::path::Path;

use crate::cells::CellGrid;
use crate::error::{Result, SimError};
use crate::pose::Pose;
use crate::robot::{N_SONARS, SONAR_APERTURE, SONAR_MOUNTS, body_corners};
use crate::scene::Scene;

/// An RGB8 image, row-major from the top-left pixel, 3 bytes per pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Image {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `width × height × 3` bytes.
    pub pixels: Vec<u8>,
}

impl Image {
    /// The colour of pixel `(x, y)` (x right, y down), if inside.
    pub fn pixel(&self, x: usize, y: usize) -> Option<[u8; 3]> {
        (x < self.width && y < self.height).then(|| {
            let k = 3 * (y * self.width + x);
            [self.pixels[k], self.pixels[k + 1], self.pixels[k + 2]]
        })
    }

    /// Encodes the image as PNG bytes.
    pub fn to_png(&self) -> Result<Vec<u8>> {
        let mut bytes = Vec::new();
        let err = |e: png::EncodingError| SimError::Io {
            origin: "PNG encoder".into(),
            message: e.to_string(),
        };
        {
            let mut encoder = png::Encoder::new(&mut bytes, self.width as u32, self.height as u32);
            encoder.set_color(png::ColorType::Rgb);
            encoder.set_depth(png::BitDepth::Eight);
            let mut writer = encoder.write_header().map_err(err)?;
            writer.write_image_data(&self.pixels).map_err(err)?;
            writer.finish().map_err(err)?;
        }
        Ok(bytes)
    }

    /// Writes the image as a PNG file, atomically.
    pub fn save_png(&self, path: impl AsRef<Path>) -> Result<()> {
        crate::io::write_atomic(path.as_ref(), &self.to_png()?)
    }
}

/// The largest image [`render_rgb`] draws (pixels); a larger request is an error (see
/// [`RenderOptions::fitted`] for the scale that fits).
pub const MAX_PIXELS: usize = 1 << 24;

/// The largest scale [`render_rgb`] accepts (pixels per metre): half a millimetre a pixel.
pub const MAX_PIXELS_PER_METRE: f64 = 2000.0;

/// The widest margin [`render_rgb`] accepts (pixels).
pub const MAX_MARGIN: usize = 1000;

/// Cell grids with more cells than this are not drawn (they would be solid grey lines).
const MAX_DRAWN_CELLS: usize = 40_000;

/// How to draw.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderOptions {
    /// Scale (pixels per metre).
    pub pixels_per_metre: f64,
    /// Blank border around the area (pixels).
    pub margin: usize,
    /// Draw the cell grid lines and shade the blocked cells (skipped for grids of more than
    /// 40 000 cells).
    pub show_cells: bool,
    /// Draw the start pose.
    pub show_start: bool,
}

impl RenderOptions {
    /// `SimError::InvalidParameter` naming the option and its limit unless
    /// `pixels_per_metre` is finite and in `(0, MAX_PIXELS_PER_METRE]` and `margin` at most
    /// [`MAX_MARGIN`].
    ///
    /// ```
    /// use ibsr_sim::RenderOptions;
    /// assert!(RenderOptions::default().validate().is_ok());
    /// let err = RenderOptions { pixels_per_metre: 0.0, ..RenderOptions::default() }.validate();
    /// assert!(err.unwrap_err().to_string().contains("pixels_per_metre"));
    /// ```
    pub fn validate(&self) -> Result<()> {
        let ppm = self.pixels_per_metre;
        if !(ppm.is_finite() && ppm > 0.0 && ppm <= MAX_PIXELS_PER_METRE) {
            return Err(SimError::invalid(
                "pixels_per_metre",
                ppm,
                format!("a finite number in (0, {MAX_PIXELS_PER_METRE}]"),
            ));
        }
        if self.margin > MAX_MARGIN {
            return Err(SimError::invalid(
                "margin",
                self.margin,
                format!("at most {MAX_MARGIN} pixels"),
            ));
        }
        Ok(())
    }

    /// The largest scale (pixels per metre) at which `scene` with this margin fits
    /// [`MAX_PIXELS`] in all and in each side (at least 0).
    pub fn largest_scale(&self, scene: &Scene) -> f64 {
        let (w, h) = (scene.width(), scene.height());
        let m = 2.0 * self.margin as f64;
        let pixels = MAX_PIXELS as f64;
        // Each side: w · ppm + m ≤ MAX_PIXELS (rounded up: one pixel less); the area:
        // (w · ppm + m)(h · ppm + m) ≤ MAX_PIXELS, solved for ppm.
        let side = ((pixels - m - 1.0) / w).min((pixels - m - 1.0) / h);
        let (a, b, c) = (w * h, m * (w + h) + w + h, (m + 1.0) * (m + 1.0) - pixels);
        let area = (-b + (b * b - 4.0 * a * c).sqrt()) / (2.0 * a);
        side.min(area).max(0.0)
    }

    /// These options with the scale lowered, if need be, to the largest at which `scene`
    /// fits [`MAX_PIXELS`] (never raised): what a caller who wants *a* picture of any scene
    /// at up to this scale asks for. [`render_rgb`] itself never rescales.
    ///
    /// ```
    /// use ibsr_sim::{Overlay, RenderOptions, Scene, render_rgb};
    /// let scene = Scene::builtin("maze4x4")?;
    /// let huge = RenderOptions { pixels_per_metre: 2000.0, ..RenderOptions::default() };
    /// assert!(render_rgb(&scene, &huge, &Overlay::default()).is_err()); // 8 000² px
    /// let img = render_rgb(&scene, &huge.fitted(&scene), &Overlay::default())?;
    /// assert!(img.width * img.height <= ibsr_sim::render::MAX_PIXELS);
    /// # Ok::<(), ibsr_sim::SimError>(())
    /// ```
    pub fn fitted(&self, scene: &Scene) -> Self {
        RenderOptions {
            pixels_per_metre: self.pixels_per_metre.min(self.largest_scale(scene)),
            ..*self
        }
    }
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            pixels_per_metre: 100.0,
            margin: 12,
            show_cells: true,
            show_start: true,
        }
    }
}

/// What to draw on top of the scene.
#[derive(Debug, Clone, Copy, Default)]
pub struct Overlay<'a> {
    /// The robot's pose: its footprint and heading.
    pub robot: Option<Pose>,
    /// Sonar readings (m) to draw as cones from the robot (needs `robot`).
    pub sonar: Option<&'a [f64; N_SONARS]>,
    /// A path of positions.
    pub trajectory: &'a [[f64; 2]],
    /// The simulated time (s) at which the scene's movers are drawn (their paths are drawn
    /// as thin lines); 0 by default, where a scene file puts them.
    pub time: f64,
}

const WHITE: [u8; 3] = [255, 255, 255];
const GRID: [u8; 3] = [222, 222, 222];
const BLOCKED: [u8; 3] = [250, 228, 222];
const WALL: [u8; 3] = [60, 60, 70];
const GOAL: [u8; 3] = [60, 170, 80];
const START: [u8; 3] = [40, 90, 200];
const ROBOT: [u8; 3] = [200, 60, 40];
const SONAR: [u8; 3] = [250, 200, 40];
const PATH: [u8; 3] = [230, 120, 20];
const MOVER: [u8; 3] = [130, 60, 170];
const MOVER_PATH: [u8; 3] = [205, 185, 225];

struct Canvas {
    img: Image,
    ppm: f64,
    margin: f64,
    height_m: f64,
}

impl Canvas {
    fn to_px(&self, p: [f64; 2]) -> [f64; 2] {
        [
            self.margin + p[0] * self.ppm,
            self.margin + (self.height_m - p[1]) * self.ppm,
        ]
    }

    #[inline]
    fn blend(&mut self, x: usize, y: usize, c: [u8; 3], alpha: f64) {
        let k = 3 * (y * self.img.width + x);
        if alpha >= 1.0 {
            self.img.pixels[k..k + 3].copy_from_slice(&c);
            return;
        }
        for (i, &ch) in c.iter().enumerate() {
            let old = f64::from(self.img.pixels[k + i]);
            self.img.pixels[k + i] = (old + alpha * (f64::from(ch) - old)).round() as u8;
        }
    }

    /// Pixel rows and columns covering a box of pixel coordinates, clipped.
    fn clip(&self, min: [f64; 2], max: [f64; 2]) -> Option<(usize, usize, usize, usize)> {
        let x0 = min[0].floor().max(0.0) as usize;
        let y0 = min[1].floor().max(0.0) as usize;
        let x1 = (max[0].ceil() as usize).min(self.img.width);
        let y1 = (max[1].ceil() as usize).min(self.img.height);
        (x0 < x1 && y0 < y1 && max[0] >= 0.0 && max[1] >= 0.0).then_some((x0, y0, x1, y1))
    }

    /// Fills a convex polygon given in metres (any orientation).
    fn fill_convex(&mut self, pts: &[[f64; 2]], c: [u8; 3], alpha: f64) {
        let px: Vec<[f64; 2]> = pts.iter().map(|&p| self.to_px(p)).collect();
        let (mut min, mut max) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &px {
            for k in 0..2 {
                min[k] = min[k].min(p[k]);
                max[k] = max[k].max(p[k]);
            }
        }
        let Some((x0, y0, x1, y1)) = self.clip(min, max) else {
            return;
        };
        let n = px.len();
        for y in y0..y1 {
            for x in x0..x1 {
                let q = [x as f64 + 0.5, y as f64 + 0.5];
                let (mut pos, mut neg) = (false, false);
                for i in 0..n {
                    let (a, b) = (px[i], px[(i + 1) % n]);
                    let cross = (b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]);
                    pos |= cross > 0.0;
                    neg |= cross < 0.0;
                }
                if !(pos && neg) {
                    self.blend(x, y, c, alpha);
                }
            }
        }
    }

    /// A line of `width` pixels between two points in metres.
    fn line(&mut self, a: [f64; 2], b: [f64; 2], width: f64, c: [u8; 3]) {
        let (pa, pb) = (self.to_px(a), self.to_px(b));
        let r = width / 2.0;
        let min = [pa[0].min(pb[0]) - r, pa[1].min(pb[1]) - r];
        let max = [pa[0].max(pb[0]) + r, pa[1].max(pb[1]) + r];
        let Some((x0, y0, x1, y1)) = self.clip(min, max) else {
            return;
        };
        let d = [pb[0] - pa[0], pb[1] - pa[1]];
        let len2 = d[0] * d[0] + d[1] * d[1];
        for y in y0..y1 {
            for x in x0..x1 {
                let q = [x as f64 + 0.5 - pa[0], y as f64 + 0.5 - pa[1]];
                let t = if len2 > 0.0 {
                    ((q[0] * d[0] + q[1] * d[1]) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let dist = (q[0] - t * d[0]).hypot(q[1] - t * d[1]);
                if dist <= r {
                    self.blend(x, y, c, 1.0);
                }
            }
        }
    }

    /// A disk (filled, blended) of radius `r` metres.
    fn disk(&mut self, centre: [f64; 2], r: f64, c: [u8; 3], alpha: f64) {
        let p = self.to_px(centre);
        let rp = r * self.ppm;
        let Some((x0, y0, x1, y1)) = self.clip([p[0] - rp, p[1] - rp], [p[0] + rp, p[1] + rp])
        else {
            return;
        };
        for y in y0..y1 {
            let dy = y as f64 + 0.5 - p[1];
            for x in x0..x1 {
                let dx = x as f64 + 0.5 - p[0];
                if dx * dx + dy * dy <= rp * rp {
                    self.blend(x, y, c, alpha);
                }
            }
        }
    }

    /// A circular sector (apex, axis angle, half-angle, radius in metres), blended.
    fn wedge(&mut self, apex: [f64; 2], axis: f64, half: f64, r: f64, c: [u8; 3], alpha: f64) {
        let p = self.to_px(apex);
        let rp = r * self.ppm;
        let Some((x0, y0, x1, y1)) = self.clip([p[0] - rp, p[1] - rp], [p[0] + rp, p[1] + rp])
        else {
            return;
        };
        let (s, co) = axis.sin_cos();
        let cos2 = half.cos().powi(2);
        let rp2 = rp * rp;
        for y in y0..y1 {
            // Pixel y grows downwards: flip to the scene's y-up frame.
            let dy = p[1] - (y as f64 + 0.5);
            for x in x0..x1 {
                let dx = x as f64 + 0.5 - p[0];
                let d2 = dx * dx + dy * dy;
                let along = dx * co + dy * s;
                // Inside the range, ahead of the apex, and within the half-angle (squared
                // forms: no square root per pixel).
                if d2 <= rp2 && along >= 0.0 && along * along >= cos2 * d2 {
                    self.blend(x, y, c, alpha);
                }
            }
        }
    }
}

/// Draws `scene` with `overlay` on top, at exactly the scale and margin of `options`.
///
/// Options outside their limits ([`RenderOptions::validate`]) and an image of more than
/// [`MAX_PIXELS`] pixels (in all, or on one side) are `SimError::InvalidParameter` naming
/// the option and its limit, not silently replaced or scaled down: use
/// [`RenderOptions::fitted`] to ask for the largest scale that fits.
///
/// ```
/// use ibsr_sim::{render::{render_rgb, Overlay, RenderOptions}, Scene};
/// let scene = Scene::builtin("maze4x4")?;
/// let img = render_rgb(&scene, &RenderOptions::default(), &Overlay::default())?;
/// assert_eq!((img.width, img.height), (424, 424)); // 4 m at 100 px/m + 2 × 12 px
/// assert_eq!(img.pixels.len(), 424 * 424 * 3);
/// let bad = RenderOptions { margin: 5000, ..RenderOptions::default() };
/// assert!(render_rgb(&scene, &bad, &Overlay::default()).is_err());
/// # Ok::<(), ibsr_sim::SimError>(())
/// ```
pub fn render_rgb(scene: &Scene, options: &RenderOptions, overlay: &Overlay<'_>) -> Result<Image> {
    options.validate()?;
    let (ppm, margin) = (options.pixels_per_metre, options.margin);
    let side = |metres: f64| (metres * ppm).ceil() + 2.0 * margin as f64;
    let (w, h) = (side(scene.width()), side(scene.height()));
    if w * h > MAX_PIXELS as f64 || w > MAX_PIXELS as f64 || h > MAX_PIXELS as f64 {
        return Err(SimError::invalid(
            "pixels_per_metre",
            ppm,
            format!(
                "at most {:.6} for this {} × {} m scene with a {margin}-pixel margin (the \
                 image would be {w} × {h} pixels, more than {MAX_PIXELS})",
                options.largest_scale(scene),
                scene.width(),
                scene.height()
            ),
        ));
    }
    let (width, height) = (w as usize, h as usize);
    let mut cv = Canvas {
        img: Image {
            width,
            height,
            pixels: WHITE.repeat(width * height),
        },
        ppm,
        margin: margin as f64,
        height_m: scene.height(),
    };
    // Counted in floating point, so that no cell size or area can overflow the count (a
    // scene is validated, but this keeps the renderer total on its own).
    let c = scene.cell_size();
    let n_cells = (scene.width() / c).ceil() * (scene.height() / c).ceil();
    let drawable = c.is_finite() && c > 0.0 && n_cells.is_finite();
    if options.show_cells && drawable && n_cells <= MAX_DRAWN_CELLS as f64 {
        let grid = CellGrid::new(scene);
        let (nx, ny) = grid.shape();
        let c = grid.cell_size();
        for j in 0..ny {
            for i in 0..nx {
                if grid.is_blocked(i as i64, j as i64) {
                    let (x0, y0) = (i as f64 * c, j as f64 * c);
                    let (x1, y1) = ((x0 + c).min(scene.width()), (y0 + c).min(scene.height()));
                    cv.fill_convex(&[[x0, y0], [x1, y0], [x1, y1], [x0, y1]], BLOCKED, 1.0);
                }
            }
        }
        for i in 0..=nx {
            let x = (i as f64 * c).min(scene.width());
            cv.line([x, 0.0], [x, scene.height()], 1.0, GRID);
        }
        for j in 0..=ny {
            let y = (j as f64 * c).min(scene.height());
            cv.line([0.0, y], [scene.width(), y], 1.0, GRID);
        }
    }
    cv.disk(scene.goal_position(), scene.goal().radius, GOAL, 0.25);
    cv.disk(scene.goal_position(), 0.05, GOAL, 1.0);
    for o in scene.colliders() {
        cv.fill_convex(&o.corners(), WALL, 1.0);
    }
    for m in scene.movers() {
        let closing = (m.mode == crate::movers::MoverMode::Loop)
            .then(|| [*m.waypoints.last().unwrap_or(&[0.0; 2]), m.waypoints[0]]);
        for w in m
            .waypoints
            .windows(2)
            .chain(closing.as_ref().map(|c| &c[..]))
        {
            cv.line(w[0], w[1], 1.0, MOVER_PATH);
        }
    }
    for m in scene.movers() {
        let time = if overlay.time.is_finite() {
            overlay.time
        } else {
            0.0
        };
        match (m.shape, m.box_at(time)) {
            (_, Some(b)) => cv.fill_convex(&b.corners(), MOVER, 1.0),
            (crate::movers::MoverShape::Disk { radius }, None) => {
                cv.disk(m.position_at(time), radius, MOVER, 1.0)
            }
            (crate::movers::MoverShape::Box { .. }, None) => {}
        }
    }
    if options.show_start {
        let s = scene.start_pose();
        let tri = [[0.18, 0.0], [-0.1, 0.1], [-0.1, -0.1]].map(|p| s.transform_point(p));
        cv.fill_convex(&tri, START, 0.8);
    }
    for w in overlay.trajectory.windows(2) {
        cv.line(w[0], w[1], 2.0, PATH);
    }
    if let Some(pose) = overlay.robot {
        if let Some(readings) = overlay.sonar {
            for (m, &r) in SONAR_MOUNTS.iter().zip(readings.iter()) {
                let apex = pose.transform_point([m.x, m.y]);
                cv.wedge(
                    apex,
                    pose.theta + m.angle,
                    SONAR_APERTURE / 2.0,
                    r,
                    SONAR,
                    0.35,
                );
            }
        }
        let body = body_corners().map(|c| pose.transform_point(c));
        cv.fill_convex(&body, ROBOT, 0.75);
        for k in 0..4 {
            cv.line(body[k], body[(k + 1) % 4], 1.5, ROBOT);
        }
        cv.line(
            pose.position(),
            pose.transform_point([0.25, 0.0]),
            2.0,
            WHITE,
        );
    }
    Ok(cv.img)
}
