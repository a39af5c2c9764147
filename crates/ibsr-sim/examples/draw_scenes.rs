//! Draws the built-in scenes to `docs/scene_<name>.png` (or into the directory given as the
//! first argument): walls, cells (blocked ones shaded), start, goal, and the robot at its
//! start pose with its 16 sonar cones, plus the path of a short greedy cell-path drive.
//!
//! Run from the repository root: `cargo run -p ibsr-sim --example draw_scenes`.

use ibsr_core::Env;
use ibsr_sim::{GridTask, GridTaskConfig, Overlay, RenderOptions, Scene, cells::MOVES, render_rgb};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "docs".to_string());
    std::fs::create_dir_all(&dir)?;
    for name in Scene::builtin_names() {
        let scene = Scene::builtin(name)?;
        // Drive the shortest lane-free cell path with the grid task, to show a trajectory.
        let mut task = GridTask::new(scene.clone(), GridTaskConfig::default())?;
        task.reset(0)?;
        let grid = task.cells().clone();
        let start = grid.cell_of(scene.start_pose().position());
        let goal = grid.cell_of(scene.goal_position());
        let path = grid
            .shortest_path(start, goal, true)
            .ok_or("no cell path")?;
        for w in path.windows(2) {
            let d = (w[1].0 as i64 - w[0].0 as i64, w[1].1 as i64 - w[0].1 as i64);
            let action = MOVES.iter().position(|&m| m == d).ok_or("not a move")?;
            task.step(action)?;
        }
        let sonar = task.sonar();
        let overlay = Overlay {
            robot: Some(task.pose()),
            sonar: Some(&sonar),
            trajectory: task.trajectory(),
            time: task.time(),
        };
        let img = render_rgb(&scene, &RenderOptions::default(), &overlay)?;
        let path = format!("{dir}/scene_{name}.png");
        img.save_png(&path)?;
        println!("{path}: {} x {} px", img.width, img.height);
    }
    Ok(())
}
