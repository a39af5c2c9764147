//! A core `RunRecord` as the Python dict of NumPy arrays documented in `_core.pyi`.

use ibsr_core::train::RunRecord;
use numpy::IntoPyArray;
use numpy::ndarray::{Array1, Array2, Array3};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{Kind, new_err};

/// The record's per-run dict:
/// `rewards`, `average_reward` (episodes, steps) float64; `reached_goal` (episodes,) bool;
/// `first_goal_step` (episodes,) int64, −1 for never; `collisions`, `traps`, `goal_steps`,
/// `learning_steps` (episodes,) int64; `path_length`, `total_reward`, `final_average_reward`
/// (episodes,) float64; `trajectory` (episodes, steps + 1, 2) float64 when recorded: row k is
/// the position after k steps (an episode latched at the goal repeats its last position; after
/// a restart it is the start again); `cpu_learner_s`, `cpu_env_s`, `cpu_total_s` (CPU time
/// of the run's thread) and `wall_learner_s`, `wall_env_s`, `wall_total_s` (wall time)
/// floats; `steps` (simulated steps) int; `seed` int; `agent` str.
pub fn record_to_dict<'py>(py: Python<'py>, record: &RunRecord) -> PyResult<Bound<'py, PyDict>> {
    let (episodes, steps) = (record.episodes, record.steps_per_episode);
    let shape_err = |e: numpy::ndarray::ShapeError| new_err(Kind::ShapeMismatch, e.to_string());
    let d = PyDict::new(py);
    d.set_item("agent", &record.agent)?;
    d.set_item("seed", record.seed)?;
    let rewards =
        Array2::from_shape_vec((episodes, steps), record.rewards.clone()).map_err(shape_err)?;
    d.set_item("rewards", rewards.into_pyarray(py))?;
    let average = Array2::from_shape_vec((episodes, steps), record.average_reward.clone())
        .map_err(shape_err)?;
    d.set_item("average_reward", average.into_pyarray(py))?;
    let stats = &record.episode_stats;
    let ints = |f: &dyn Fn(&ibsr_core::train::EpisodeStats) -> i64| {
        Array1::from_iter(stats.iter().map(f)).into_pyarray(py)
    };
    let floats = |f: &dyn Fn(&ibsr_core::train::EpisodeStats) -> f64| {
        Array1::from_iter(stats.iter().map(f)).into_pyarray(py)
    };
    d.set_item(
        "reached_goal",
        Array1::from_iter(stats.iter().map(|s| s.goal_reached)).into_pyarray(py),
    )?;
    d.set_item(
        "first_goal_step",
        ints(&|s| s.first_goal_step.map_or(-1, |t| t as i64)),
    )?;
    d.set_item("collisions", ints(&|s| s.collisions as i64))?;
    d.set_item("traps", ints(&|s| s.trap_count as i64))?;
    d.set_item("goal_steps", ints(&|s| s.goal_steps as i64))?;
    d.set_item("learning_steps", ints(&|s| s.learning_steps as i64))?;
    d.set_item("path_length", floats(&|s| s.path_length))?;
    d.set_item("total_reward", floats(&|s| s.total_reward))?;
    d.set_item("final_average_reward", floats(&|s| s.final_average_reward))?;
    if let Some(trajectories) = &record.trajectories {
        let mut t = Array3::<f64>::zeros((episodes, steps + 1, 2));
        for (e, trajectory) in trajectories.iter().enumerate().take(episodes) {
            let mut aligned = trajectory.after_each_step();
            let mut last = [f64::NAN; 2];
            for k in 0..=steps {
                if let Some(p) = aligned.next() {
                    last = p;
                }
                t[[e, k, 0]] = last[0];
                t[[e, k, 1]] = last[1];
            }
        }
        d.set_item("trajectory", t.into_pyarray(py))?;
    }
    d.set_item("cpu_learner_s", record.timing.learner_seconds)?;
    d.set_item("cpu_env_s", record.timing.env_seconds)?;
    d.set_item("cpu_total_s", record.timing.total_seconds)?;
    d.set_item("wall_learner_s", record.timing.wall_learner_seconds)?;
    d.set_item("wall_env_s", record.timing.wall_env_seconds)?;
    d.set_item("wall_total_s", record.timing.wall_total_seconds)?;
    d.set_item("steps", record.timing.steps)?;
    Ok(d)
}
