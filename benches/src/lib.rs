//! criterion benchmarks of ibsr live in `benches/benches/`; run them with `cargo bench`.
//! This library holds the large scenes they share with the examples (`benches/examples/`):
//! a ROS office map and a kilometre-wide scene with a thousand obstacles, both built from a
//! seed, so every run measures the same scene.

use std::path::Path;

use ibsr_core::Rng;
use ibsr_sim::generate::{GenerateOptions, SceneKind, generate};
use ibsr_sim::{Goal, Obstacle, Pose, RosMapOptions, Scene, SceneParts, SimError, Start};

/// Pixels per side of [`office_map`]'s image.
pub const OFFICE_PIXELS: usize = 4000;
/// Metres per pixel of [`office_map`] (the common ROS 5 cm): 200 m across.
pub const OFFICE_RESOLUTION: f64 = 0.05;
/// The share of [`office_map`]'s free pixels turned into one-pixel speckles (laser noise).
pub const OFFICE_SPECKLE: f64 = 0.001;

/// A generated 200 × 200 m office (rooms along corridors, one door each; seed 5) rasterised
/// into a 4000 × 4000 ROS map with 0.1 % speckle, written as `office.pgm` and `office.yaml`
/// into `dir`, and loaded with [`Scene::from_ros_map`] (0.5 m cells: 400 × 400). The
/// speckles keep 1 m clear of the start and the goal.
pub fn office_map(dir: &Path) -> Result<Scene, SimError> {
    let office = generate(&GenerateOptions {
        kind: SceneKind::Office,
        width: OFFICE_PIXELS as f64 * OFFICE_RESOLUTION,
        height: OFFICE_PIXELS as f64 * OFFICE_RESOLUTION,
        density: 0.5,
        seed: 5,
        ..GenerateOptions::default()
    })?;
    let (n, res) = (OFFICE_PIXELS, OFFICE_RESOLUTION);
    // Image rows run down from the top; 0 is occupied, 254 free (map_server's trinary).
    let mut pixels = vec![254u8; n * n];
    let centre = |k: usize| (k as f64 + 0.5) * res;
    for o in office.obstacles() {
        let bounds = o.bounds();
        let span = |axis: usize| {
            let [lo, hi] = bounds[axis];
            ((lo / res).floor().max(0.0) as usize)..((hi / res).ceil() as usize).min(n)
        };
        for row_up in span(1) {
            for col in span(0) {
                if o.contains([centre(col), centre(row_up)]) {
                    pixels[(n - 1 - row_up) * n + col] = 0;
                }
            }
        }
    }
    let (start, goal) = (office.start_pose(), office.goal_position());
    let mut rng = Rng::new(5);
    let specks = (OFFICE_SPECKLE * (n * n) as f64) as usize;
    for _ in 0..specks {
        let (col, row_up) = (rng.below(n), rng.below(n));
        let p = [centre(col), centre(row_up)];
        let near = |q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) < 1.0;
        if !near(start.position()) && !near(goal) {
            pixels[(n - 1 - row_up) * n + col] = 0;
        }
    }
    let io = |e: std::io::Error| SimError::Io {
        origin: dir.display().to_string(),
        message: e.to_string(),
    };
    std::fs::create_dir_all(dir).map_err(io)?;
    let mut pgm = format!("P5\n{n} {n}\n255\n").into_bytes();
    pgm.extend_from_slice(&pixels);
    std::fs::write(dir.join("office.pgm"), pgm).map_err(io)?;
    let yaml = format!("image: office.pgm\nresolution: {res}\norigin: [0.0, 0.0, 0.0]\n");
    std::fs::write(dir.join("office.yaml"), yaml).map_err(io)?;
    let mut options = RosMapOptions::new(Pose::new(start.x, start.y, start.theta), goal);
    options.name = "office_4000".into();
    Scene::from_ros_map(dir.join("office.yaml"), &options)
}

/// A 1000 × 1000 m enclosed area with 1000 sticks (0.1–2 m long, 0.1 m thick, any angle)
/// placed uniformly from seed 3, 0.5 m cells (2000 × 2000), start and goal in opposite
/// corners with 2 m kept clear around each.
pub fn thousand_obstacles() -> Result<Scene, SimError> {
    let side = 1000.0;
    let (start, goal) = ([1.0, 1.0], [side - 1.0, side - 1.0]);
    let mut rng = Rng::new(3);
    let mut obstacles = Vec::with_capacity(1000);
    while obstacles.len() < 1000 {
        let stick = Obstacle {
            center: [rng.uniform() * side, rng.uniform() * side],
            size: [0.1 + 1.9 * rng.uniform(), 0.1],
            angle_deg: 180.0 * rng.uniform(),
        };
        let clear = |q: [f64; 2]| (stick.center[0] - q[0]).hypot(stick.center[1] - q[1]) > 3.0;
        if clear(start) && clear(goal) {
            obstacles.push(stick);
        }
    }
    let parts = SceneParts {
        name: "thousand_obstacles".into(),
        description: "1000 sticks over 1000 x 1000 m (benches)".into(),
        width: side,
        height: side,
        cell_size: 0.5,
        enclosed: true,
        boundary_thickness: 0.1,
        start: Start {
            x: start[0],
            y: start[1],
            heading_deg: 0.0,
        },
        goal: Goal {
            x: goal[0],
            y: goal[1],
            radius: 0.5,
        },
        obstacles,
        movers: Vec::new(),
    };
    Scene::new(parts, "benches::thousand_obstacles")
}
