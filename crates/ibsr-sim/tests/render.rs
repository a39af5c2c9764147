//! Rendering: pixels land where the geometry says, and PNGs decode back to the buffer.

use ibsr_sim::render::{MAX_MARGIN, MAX_PIXELS, MAX_PIXELS_PER_METRE};
use ibsr_sim::{Overlay, Pose, RenderOptions, Scene, SceneParts, SimError, render_rgb};

/// The pixel of scene point `p` for 100 px/m and a 12 px margin, in a `height_m` scene.
fn px(p: [f64; 2], height_m: f64) -> (usize, usize) {
    (
        (12.0 + p[0] * 100.0) as usize,
        (12.0 + (height_m - p[1]) * 100.0) as usize,
    )
}

#[test]
fn walls_goal_robot_and_free_space_are_drawn_where_they_are() {
    let scene = Scene::builtin("maze4x4").unwrap();
    let opts = RenderOptions {
        show_cells: false,
        ..RenderOptions::default()
    };
    let robot = Pose::new(2.25, 2.25, 0.0);
    let sonar = [0.5; 16];
    let img = render_rgb(
        &scene,
        &opts,
        &Overlay {
            robot: Some(robot),
            sonar: Some(&sonar),
            trajectory: &[],
            time: 0.0,
        },
    )
    .unwrap();
    assert_eq!((img.width, img.height), (424, 424));
    let at = |p: [f64; 2]| {
        let (x, y) = px(p, 4.0);
        img.pixel(x, y).unwrap()
    };
    // Centre of the long wall: dark.
    let wall = at([1.0, 1.75]);
    assert!(wall.iter().all(|&c| c < 100), "{wall:?}");
    // The boundary wall just outside the area: dark.
    assert!(at([-0.05, 2.0]).iter().all(|&c| c < 100));
    // Free space far from everything: white.
    assert_eq!(at([0.5, 3.0]), [255, 255, 255]);
    // Goal disk, off its centre dot: tinted green.
    let g = at([3.25 + 0.3, 3.25]);
    assert!(g[1] > g[0] && g[1] > g[2], "{g:?}");
    // Robot body (behind the axle): red-dominant.
    let r = at([2.1, 2.25]);
    assert!(r[0] > r[1] + 50 && r[0] > r[2] + 50, "{r:?}");
    // A front sonar cone at 0.4 m ahead of sonar 3 is tinted; beyond its 0.5 m reading not.
    let inside = at([2.25 + 0.166 + 0.4, 2.25 + 0.027]);
    assert!(inside != [255, 255, 255] && inside[2] < 250, "{inside:?}");
    assert_eq!(at([2.25 + 0.166 + 0.6, 2.25]), [255, 255, 255]);
}

#[test]
fn trajectories_and_cells_are_drawn() {
    let scene = Scene::builtin("maze4x4").unwrap();
    let path = [[0.75, 0.75], [2.25, 0.75]];
    let img = render_rgb(
        &scene,
        &RenderOptions::default(),
        &Overlay {
            trajectory: &path,
            ..Overlay::default()
        },
    )
    .unwrap();
    let (x, y) = px([1.5, 0.75], 4.0);
    let c = img.pixel(x, y).unwrap();
    assert!(c[0] > 200 && c[2] < 100, "trajectory pixel {c:?}");
    // A cell boundary line (x = 0.5) is grey, a blocked cell (under the long wall, off the
    // wall itself) is shaded.
    let (x, y) = px([0.5, 3.0], 4.0);
    let grid = img.pixel(x, y).unwrap();
    assert!(grid[0] < 255 && grid[0] == grid[1], "{grid:?}");
    let (x, y) = px([0.25, 1.55], 4.0);
    let shade = img.pixel(x, y).unwrap();
    assert!(shade[0] > shade[2] && shade != [255, 255, 255], "{shade:?}");
}

#[test]
fn png_round_trip() {
    let scene = Scene::builtin("scatter6x6").unwrap();
    let img = render_rgb(&scene, &RenderOptions::default(), &Overlay::default()).unwrap();
    let dir = std::env::temp_dir().join(format!("ibsr_sim_render_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("scatter.png");
    img.save_png(&path).unwrap();
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!(
        (info.width as usize, info.height as usize),
        (img.width, img.height)
    );
    assert_eq!(info.color_type, png::ColorType::Rgb);
    assert_eq!(&buf[..info.buffer_size()], &img.pixels[..]);
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Regression: `render_rgb` took any `Scene` (its fields were public, so it need not have
/// been validated) and panicked with a multiplication overflow when the cell size was 0 or
/// tiny, or the area infinite, counting the cells to draw. A `Scene` is now always valid:
/// such parts are rejected when the scene is built, so they never reach the renderer.
#[test]
fn issue_render_of_an_unvalidated_scene_panicked() {
    let maze = Scene::builtin("maze4x4").unwrap().into_parts();
    for cell_size in [0.0, 1e-300, -1.0, f64::NAN] {
        let parts = SceneParts {
            cell_size,
            ..maze.clone()
        };
        let e = Scene::new(parts, "in code").unwrap_err();
        assert!(e.to_string().contains("cell_size"), "{cell_size}: {e}");
    }
    for (width, height) in [(f64::INFINITY, 4.0), (-4.0, 4.0), (1e300, 1e-300)] {
        let parts = SceneParts {
            width,
            height,
            ..maze.clone()
        };
        assert!(Scene::new(parts, "in code").is_err(), "{width} x {height}");
    }
}

/// The option an error names, and the limit its message states.
fn rejected(scene: &Scene, options: RenderOptions) -> (String, String) {
    match render_rgb(scene, &options, &Overlay::default()) {
        Err(SimError::InvalidParameter { name, expected, .. }) => (name, expected),
        other => panic!("{options:?}: expected InvalidParameter, got {other:?}"),
    }
}

/// Regression: `render_rgb` replaced a non-finite or non-positive scale by 100 px/m, cut
/// one above 2000 to 2000 and a margin above 1000 to 1000, and scaled a picture of more than
/// MAX_PIXELS down, all silently. Each is now an error naming the option and its limit.
#[test]
fn issue_render_options_outside_their_limits_were_silently_replaced() {
    let maze = Scene::builtin("maze4x4").unwrap();
    for ppm in [
        0.0,
        -1.0,
        f64::NAN,
        f64::INFINITY,
        MAX_PIXELS_PER_METRE * 1.0001,
    ] {
        let (name, expected) = rejected(
            &maze,
            RenderOptions {
                pixels_per_metre: ppm,
                ..RenderOptions::default()
            },
        );
        assert_eq!(name, "pixels_per_metre", "{ppm}");
        assert!(expected.contains("2000"), "{expected}");
    }
    let (name, expected) = rejected(
        &maze,
        RenderOptions {
            margin: MAX_MARGIN + 1,
            ..RenderOptions::default()
        },
    );
    assert_eq!(name, "margin");
    assert!(expected.contains("1000"), "{expected}");
    // Both limits themselves are accepted, and drawn at exactly that scale and margin.
    let at_limits = RenderOptions {
        pixels_per_metre: 500.0,
        margin: MAX_MARGIN,
        ..RenderOptions::default()
    };
    let img = render_rgb(&maze, &at_limits, &Overlay::default()).unwrap();
    assert_eq!((img.width, img.height), (4 * 500 + 2000, 4 * 500 + 2000));
    // 4 m at 2000 px/m is 8024 x 8024 px, beyond MAX_PIXELS (2^24 = 4096²): refused, with the
    // largest scale that fits in the message.
    let (name, expected) = rejected(
        &maze,
        RenderOptions {
            pixels_per_metre: MAX_PIXELS_PER_METRE,
            ..RenderOptions::default()
        },
    );
    assert_eq!(name, "pixels_per_metre");
    assert!(
        expected.contains("1017.") && expected.contains("8024 × 8024"),
        "{expected}"
    );
}

/// `fitted` lowers the scale to the largest at which the image fits MAX_PIXELS (by hand for
/// a square scene: (4 ppm + 1 + 24)² ≤ 2^24 gives ppm ≤ (4096 − 25) / 4 = 1017.75), never
/// raises it, and the image drawn at that scale fits.
#[test]
fn fitted_options_take_the_largest_scale_that_fits() {
    let maze = Scene::builtin("maze4x4").unwrap();
    let asked = RenderOptions {
        pixels_per_metre: MAX_PIXELS_PER_METRE,
        ..RenderOptions::default()
    };
    let fitted = asked.fitted(&maze);
    assert!(
        (fitted.pixels_per_metre - 1017.75).abs() < 1e-9,
        "{fitted:?}"
    );
    let img = render_rgb(&maze, &fitted, &Overlay::default()).unwrap();
    assert!(img.width * img.height <= MAX_PIXELS);
    assert_eq!(
        RenderOptions::default().fitted(&maze),
        RenderOptions::default()
    );
    // A long thin scene (100 m x 2 m): the area binds, (100 ppm + 25)(2 ppm + 25) ≤ 2^24.
    let strip = Scene::new(
        SceneParts {
            width: 100.0,
            height: 2.0,
            cell_size: 0.5,
            obstacles: Vec::new(),
            start: ibsr_sim::scene::Start {
                x: 1.0,
                y: 1.0,
                heading_deg: 0.0,
            },
            goal: ibsr_sim::scene::Goal {
                x: 99.0,
                y: 1.0,
                radius: 0.5,
            },
            ..maze.into_parts()
        },
        "in code",
    )
    .unwrap();
    let f = asked.fitted(&strip);
    let side = |m: f64, ppm: f64| (m * ppm).ceil() + 24.0;
    assert!(side(100.0, f.pixels_per_metre) * side(2.0, f.pixels_per_metre) <= MAX_PIXELS as f64);
    // Within a pixel row of the limit: 1 % more scale does not fit.
    let more = f.pixels_per_metre * 1.01;
    assert!(side(100.0, more) * side(2.0, more) > MAX_PIXELS as f64);
    assert!(render_rgb(&strip, &f, &Overlay::default()).is_ok());
    let bigger = RenderOptions {
        pixels_per_metre: more,
        ..f
    };
    assert!(render_rgb(&strip, &bigger, &Overlay::default()).is_err());
}

#[test]
fn movers_are_drawn_where_the_clock_puts_them() {
    // A 0.3 m disk bouncing east along y = 2.25 from x = 2.5 at 0.5 m/s, on the maze's open
    // middle row: at t = 0 at x = 2.5, at t = 1 at x = 3.0.
    let mut parts = Scene::builtin("maze4x4").unwrap().into_parts();
    parts.movers.push(ibsr_sim::Mover {
        shape: ibsr_sim::MoverShape::Disk { radius: 0.15 },
        waypoints: vec![[2.5, 2.25], [3.5, 2.25]],
        speed: 0.5,
        mode: ibsr_sim::MoverMode::Bounce,
        phase: 0.0,
    });
    let scene = Scene::new(parts, "moving maze").unwrap();
    let opts = RenderOptions {
        show_cells: false,
        ..RenderOptions::default()
    };
    let draw = |time: f64| {
        render_rgb(
            &scene,
            &opts,
            &Overlay {
                time,
                ..Overlay::default()
            },
        )
        .unwrap()
    };
    let purple = |c: [u8; 3]| c[2] > c[1] + 50 && c[0] > c[1] + 30;
    let (at_start, at_one) = (draw(0.0), draw(1.0));
    let (x0, y) = px([2.5, 2.25], 4.0);
    let (x1, _) = px([3.0, 2.25], 4.0);
    assert!(purple(at_start.pixel(x0, y).unwrap()));
    assert!(!purple(at_start.pixel(x1, y).unwrap()));
    assert!(purple(at_one.pixel(x1, y).unwrap()));
    assert!(!purple(at_one.pixel(x0, y).unwrap()));
    // Outside the path and the disk: still white.
    let (xf, yf) = px([2.5, 2.75], 4.0);
    assert_eq!(at_one.pixel(xf, yf).unwrap(), [255, 255, 255]);
}
