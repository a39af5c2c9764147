//! Helpers shared by the integration tests.
#![allow(dead_code)]

use ibsr_sim::{Goal, Obstacle, Scene, SceneParts, Start};

/// The 8 compass moves E, NE, N, NW, W, SW, S, SE as `(dx, dy)` cell offsets, written here
/// independently of the crate's table (the tests check the crate against it).
pub const COMPASS: [(i64, i64); 8] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
];

/// Distance from a point to a rotated rectangle, computed here independently.
pub fn distance_to_rect(p: [f64; 2], o: &Obstacle) -> f64 {
    let a = o.angle_deg.to_radians();
    let (dx, dy) = (p[0] - o.center[0], p[1] - o.center[1]);
    let (lx, ly) = (a.cos() * dx + a.sin() * dy, -a.sin() * dx + a.cos() * dy);
    let ex = (lx.abs() - o.size[0] / 2.0).max(0.0);
    let ey = (ly.abs() - o.size[1] / 2.0).max(0.0);
    ex.hypot(ey)
}

/// An open (not enclosed) square area with the given obstacles; start and goal far apart
/// in free space (panics if that is not a valid scene).
pub fn open_scene(size: f64, obstacles: Vec<Obstacle>, start: (f64, f64, f64)) -> Scene {
    let parts = SceneParts {
        name: "test".into(),
        description: String::new(),
        width: size,
        height: size,
        cell_size: 0.5,
        enclosed: false,
        boundary_thickness: 0.1,
        start: Start {
            x: start.0,
            y: start.1,
            heading_deg: start.2,
        },
        goal: Goal {
            x: size - 0.1,
            y: size - 0.1,
            radius: 0.05,
        },
        obstacles,
        movers: Vec::new(),
    };
    Scene::new(parts, "open test scene").expect("a valid test scene")
}

/// A fresh directory under the system's temporary folder, removed on drop.
pub struct TempDir(pub std::path::PathBuf);

impl TempDir {
    /// A new empty directory whose name contains `tag` and the process id.
    pub fn new(tag: &str) -> Self {
        Self::under(&std::env::temp_dir(), tag)
    }

    /// As [`TempDir::new`], but in `/dev/shm` (memory) when the system has it.
    pub fn in_memory(tag: &str) -> Self {
        let shm = std::path::PathBuf::from("/dev/shm");
        Self::under(
            &if shm.is_dir() {
                shm
            } else {
                std::env::temp_dir()
            },
            tag,
        )
    }

    fn under(parent: &std::path::Path, tag: &str) -> Self {
        let d = parent.join(format!("ibsr_sim_{tag}_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        TempDir(d)
    }

    /// The path of `name` in the directory.
    pub fn join(&self, name: &str) -> std::path::PathBuf {
        self.0.join(name)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Floats no field of a scene or configuration accepts: not finite, or finite in `f64` but
/// beyond `f32` (rapier's geometry) or any scene.
pub const NEVER_VALID: [f64; 7] = [
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    1e39,
    -1e39,
    1e308,
    -1e308,
];
