//! Rendering: pixels land where the geometry says, and PNGs decode back to the buffer.

use ibsr_sim::{Overlay, Pose, RenderOptions, Scene, SceneParts, render_rgb};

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
    );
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
    );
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
    let img = render_rgb(&scene, &RenderOptions::default(), &Overlay::default());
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
