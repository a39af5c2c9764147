//! Every float of a scene and of the task, sonar, reward, physics, odometry and localisation
//! configurations, set to a value the simulator cannot use (NaN, ±infinity, beyond `f32`,
//! near `f64::MAX`, negative where a length or a rate is expected), is rejected with an error
//! naming that field — never accepted to turn into a NaN or an infinity later (rapier's
//! geometry is single precision: `f32::MAX` ≈ 3.4·10³⁸).

mod common;

use ibsr_core::Env;
use ibsr_sim::{
    GridTask, GridTaskConfig, MclConfig, OdometryNoise, Scene, SceneParts, SimError, WheelsTask,
    WheelsTaskConfig, World,
};

/// The values a field must reject: [`common::NEVER_VALID`], and -1 unless negative values are allowed.
fn bad_values(negative_allowed: bool) -> Vec<f64> {
    let mut values = common::NEVER_VALID.to_vec();
    if !negative_allowed {
        values.push(-1.0);
    }
    values
}

type SceneEdit = fn(&mut SceneParts, f64);

/// (field as the error names it, whether -1 is a valid value of its kind, the edit).
const SCENE_FIELDS: [(&str, bool, SceneEdit); 16] = [
    ("width", false, |p, v| p.width = v),
    ("height", false, |p, v| p.height = v),
    ("cell_size", false, |p, v| p.cell_size = v),
    ("boundary_thickness", false, |p, v| p.boundary_thickness = v),
    ("start.x", true, |p, v| p.start.x = v),
    ("start.y", true, |p, v| p.start.y = v),
    ("start.heading_deg", true, |p, v| p.start.heading_deg = v),
    ("goal.x", true, |p, v| p.goal.x = v),
    ("goal.y", true, |p, v| p.goal.y = v),
    ("goal.radius", false, |p, v| p.goal.radius = v),
    ("obstacles[0].center", true, |p, v| {
        p.obstacles[0].center[0] = v
    }),
    ("obstacles[0].center", true, |p, v| {
        p.obstacles[0].center[1] = v
    }),
    ("obstacles[0].size", false, |p, v| {
        p.obstacles[0].size[0] = v
    }),
    ("obstacles[0].size", false, |p, v| {
        p.obstacles[0].size[1] = v
    }),
    ("obstacles[0].angle_deg", true, |p, v| {
        p.obstacles[0].angle_deg = v
    }),
    // Not enclosed: the thickness is unused, but saved, so it is still checked.
    ("boundary_thickness", false, |p, v| {
        p.enclosed = false;
        p.boundary_thickness = v
    }),
];

fn maze_parts() -> SceneParts {
    Scene::builtin("maze4x4").unwrap().into_parts()
}

#[test]
fn every_scene_float_rejects_what_the_simulator_cannot_use() {
    for (field, negative_allowed, edit) in SCENE_FIELDS {
        for v in bad_values(negative_allowed) {
            let mut parts = maze_parts();
            edit(&mut parts, v);
            match Scene::new(parts, "table") {
                Err(SimError::InvalidField {
                    field: f, origin, ..
                }) => {
                    assert_eq!(
                        (f.as_str(), origin.as_str()),
                        (field, "table"),
                        "{field} = {v}"
                    )
                }
                other => panic!("{field} = {v}: expected an error naming it, got {other:?}"),
            }
        }
    }
}

#[test]
fn the_same_values_are_rejected_when_read_from_toml() {
    // TOML spells the non-finite values nan, inf and -inf.
    let maze = Scene::builtin_toml("maze4x4").unwrap();
    for (key, text) in [
        ("heading_deg", "heading_deg = 0.0"),
        ("width", "width = 4.0"),
    ] {
        assert!(maze.contains(text));
        for v in ["nan", "inf", "-inf", "1e39", "1e308"] {
            let edited = maze.replace(text, &format!("{key} = {v}"));
            let e = Scene::from_toml_str(&edited, "file.toml").unwrap_err();
            assert!(
                matches!(&e, SimError::InvalidField { field, .. } if field.ends_with(key)),
                "{key} = {v}: {e}"
            );
        }
    }
}

#[test]
fn the_documented_limits_themselves_are_accepted() {
    use ibsr_sim::scene::{MAX_ANGLE_DEG, MAX_BOUNDARY_THICKNESS, MIN_LENGTH};
    let mut parts = maze_parts();
    parts.start.heading_deg = MAX_ANGLE_DEG; // ten whole turns: east again
    parts.obstacles[0].angle_deg = -MAX_ANGLE_DEG;
    parts.boundary_thickness = MAX_BOUNDARY_THICKNESS;
    parts.obstacles[1].size[0] = MIN_LENGTH;
    assert!(Scene::new(parts, "limits").is_ok());
    let mut parts = maze_parts();
    parts.start.heading_deg = MAX_ANGLE_DEG.next_up();
    assert!(Scene::new(parts, "beyond").is_err());
    let mut parts = maze_parts();
    parts.obstacles[1].size[0] = MIN_LENGTH.next_down();
    assert!(Scene::new(parts, "below").is_err());
}

#[test]
fn the_thickest_boundary_walls_keep_their_inner_faces_on_the_area_edges() {
    // A wall thicker outwards changes nothing inside: at the start (0.75, 0.75) heading east
    // the rear sonars see the west and south walls at the same distances as with 0.1 m walls
    // (before, a thickness of 1e30 m rounded the walls over the whole area: every reading 0).
    let reading = |thickness: f64| {
        let mut parts = maze_parts();
        parts.boundary_thickness = thickness;
        let scene = Scene::new(parts, "thick").unwrap();
        let world = World::new(&scene, &Default::default()).unwrap();
        let mut out = [0.0; 16];
        world.sonar(&mut out);
        out
    };
    let (thin, thick) = (
        reading(0.1),
        reading(ibsr_sim::scene::MAX_BOUNDARY_THICKNESS),
    );
    assert!(thin.iter().any(|&r| r > 0.1 && r < 1.0), "{thin:?}");
    for (a, b) in thin.iter().zip(thick) {
        assert!((a - b).abs() < 1e-5, "{thin:?} vs {thick:?}");
    }
}

/// The name an error gives its parameter, from either crate.
fn parameter_name(e: &SimError) -> Option<String> {
    match e {
        SimError::InvalidParameter { name, .. } => Some(name.clone()),
        SimError::Core(ibsr_core::Error::InvalidParameter { name, .. }) => Some(name.to_string()),
        _ => None,
    }
}

type GridEdit = fn(&mut GridTaskConfig, f64);

const GRID_FIELDS: [(&str, bool, GridEdit); 16] = [
    ("move_time_limit", false, |c, v| c.move_time_limit = v),
    ("stay_duration", false, |c, v| c.stay_duration = v),
    ("max_wheel_speed", false, |c, v| c.max_wheel_speed = v),
    ("position_tolerance", false, |c, v| c.position_tolerance = v),
    ("turn_threshold_deg", false, |c, v| c.turn_threshold_deg = v),
    ("heading_gain", false, |c, v| c.heading_gain = v),
    ("speed_gain", false, |c, v| c.speed_gain = v),
    ("stall_time", false, |c, v| c.stall_time = v),
    ("physics.dt", false, |c, v| c.physics.dt = v),
    ("goal_radius", false, |c, v| c.goal_radius = Some(v)),
    ("reward.goal_reward", true, |c, v| c.reward.goal_reward = v),
    ("reward.safe_distance", false, |c, v| {
        c.reward.safe_distance = v
    }),
    ("reward.progress_threshold", false, |c, v| {
        c.reward.progress_threshold = v
    }),
    ("noise.range_std", false, |c, v| c.noise.range_std = v),
    ("noise.dropout", false, |c, v| c.noise.dropout = v),
    ("sonar_bounds", true, |c, v| c.sonar_bounds = vec![v]),
];

#[test]
fn every_grid_task_float_rejects_what_the_simulator_cannot_use() {
    let scene = Scene::builtin("maze4x4").unwrap();
    for (field, negative_allowed, edit) in GRID_FIELDS {
        let mut values = bad_values(negative_allowed);
        if field == "sonar_bounds" {
            values.retain(|v| !v.is_finite()); // any finite increasing values are bounds
        }
        for v in values {
            let mut config = GridTaskConfig::default();
            edit(&mut config, v);
            let e = GridTask::new(scene.clone(), config).unwrap_err();
            let name = parameter_name(&e);
            assert!(
                name.as_deref().is_some_and(|n| n.ends_with(field)
                    || field == "sonar_bounds" && n.contains("interval")
                    || field == "sonar_bounds" && n.contains("bounds")),
                "{field} = {v}: {e}"
            );
        }
    }
}

#[test]
fn every_wheels_task_float_rejects_what_the_simulator_cannot_use() {
    let scene = Scene::builtin("maze4x4").unwrap();
    type WheelsEdit = fn(&mut WheelsTaskConfig, f64);
    let fields: [(&str, bool, WheelsEdit); 6] = [
        ("step_duration", false, |c, v| c.step_duration = v),
        ("physics.dt", false, |c, v| c.physics.dt = v),
        ("goal_radius", false, |c, v| c.goal_radius = Some(v)),
        ("reward.goal_reward", true, |c, v| c.reward.goal_reward = v),
        ("reward.safe_distance", false, |c, v| {
            c.reward.safe_distance = v
        }),
        ("noise.range_std", false, |c, v| c.noise.range_std = v),
    ];
    for (field, negative_allowed, edit) in fields {
        for v in bad_values(negative_allowed) {
            let mut config = WheelsTaskConfig::default();
            edit(&mut config, v);
            let e = WheelsTask::new(scene.clone(), config).unwrap_err();
            assert_eq!(
                parameter_name(&e).as_deref(),
                Some(field),
                "{field} = {v}: {e}"
            );
        }
    }
}

#[test]
fn odometry_and_localisation_floats_reject_what_the_simulator_cannot_use() {
    for i in 0..4 {
        for v in bad_values(false) {
            let mut alpha = [0.0; 4];
            alpha[i] = v;
            let e = OdometryNoise::new(alpha).unwrap_err();
            assert_eq!(parameter_name(&e), Some(format!("alpha[{i}]")), "{v}: {e}");
        }
    }
    type MclEdit = fn(&mut MclConfig, f64);
    let fields: [(&str, MclEdit); 13] = [
        ("motion.alpha[0]", |c, v| {
            c.motion
                .get_or_insert(ibsr_sim::localisation::DEFAULT_MOTION)
                .alpha[0] = v
        }),
        ("z_hit", |c, v| c.z_hit = v),
        ("z_rand", |c, v| c.z_rand = v),
        ("sigma_hit", |c, v| c.sigma_hit = v),
        ("resolution", |c, v| c.resolution = v),
        ("max_distance", |c, v| c.max_distance = v),
        ("alpha_slow", |c, v| c.alpha_slow = v),
        ("alpha_fast", |c, v| c.alpha_fast = v),
        ("resample_threshold", |c, v| c.resample_threshold = v),
        ("free_clearance", |c, v| c.free_clearance = v),
        ("free_space", |c, v| c.free_space = v),
        ("initial_std_xy", |c, v| c.initial_std_xy = v),
        ("initial_std_theta", |c, v| c.initial_std_theta = v),
    ];
    for (field, edit) in fields {
        for v in bad_values(false) {
            let mut config = MclConfig::default();
            edit(&mut config, v);
            let e = config.validate().unwrap_err();
            assert_eq!(
                parameter_name(&e).as_deref(),
                Some(field),
                "{field} = {v}: {e}"
            );
        }
    }
}

#[test]
fn a_scene_at_the_limits_still_steps_to_finite_values() {
    // The extreme accepted values give finite poses, sonars and heuristics.
    use ibsr_sim::scene::{MAX_ANGLE_DEG, MAX_BOUNDARY_THICKNESS};
    let mut parts = maze_parts();
    parts.start.heading_deg = -MAX_ANGLE_DEG;
    parts.boundary_thickness = MAX_BOUNDARY_THICKNESS;
    parts.cell_size = 2.0; // 2 x 2 cells
    let scene = Scene::new(parts, "extreme").unwrap();
    let mut task = GridTask::new(scene, GridTaskConfig::default()).unwrap();
    task.reset(1).unwrap();
    for action in 0..9 {
        task.step(action).unwrap();
        let mut costs = [0.0; 9];
        task.heuristic(&mut costs);
        let pose = task.pose();
        assert!(pose.x.is_finite() && pose.y.is_finite() && pose.theta.is_finite());
        assert!(task.sonar().iter().all(|r| (0.0..=1.0).contains(r)));
        assert!(costs.iter().all(|c| c.is_finite()), "{costs:?}");
    }
}
