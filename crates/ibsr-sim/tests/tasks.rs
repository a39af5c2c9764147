//! The grid and wheels tasks: states, actions, heuristic, rewards, configuration and
//! determinism.

use ibsr_core::{Env, Rng};
use ibsr_sim::{
    Goal, GridTask, GridTaskConfig, RewardConfig, RewardKind, Scene, SimError, SonarNoise,
    TaskConfig, WHEELS_ACTIONS, WheelsTask, WheelsTaskConfig,
};

mod common;

fn maze() -> Scene {
    Scene::builtin("maze4x4").unwrap()
}

/// Runs `steps` random actions (from a fixed action seed) after `reset(seed)` and returns
/// every transition and pose, as raw bits.
fn rollout(
    env: &mut dyn Env,
    pose: impl Fn(&dyn Env) -> [f64; 2],
    seed: u64,
    steps: usize,
) -> Vec<u64> {
    let mut out = vec![env.reset(seed).unwrap() as u64];
    let mut actions = Rng::new(99);
    for _ in 0..steps {
        let t = env.step(actions.below(env.n_actions())).unwrap();
        out.extend([
            t.next_state as u64,
            t.reward.to_bits(),
            u64::from(t.collision),
            u64::from(t.terminated),
        ]);
        let p = pose(env);
        out.extend([p[0].to_bits(), p[1].to_bits()]);
    }
    out
}

#[test]
fn same_seed_gives_bit_identical_trajectories_in_fresh_and_reused_tasks() {
    let noisy = SonarNoise {
        range_std: 0.02,
        dropout: 0.05,
    };
    let grid_cfg = GridTaskConfig {
        noise: noisy,
        sonar_bounds: vec![0.3],
        ..GridTaskConfig::default()
    };
    let wheels_cfg = WheelsTaskConfig {
        noise: noisy,
        ..WheelsTaskConfig::default()
    };
    let mut g1 = GridTask::new(maze(), grid_cfg.clone()).unwrap();
    let mut g2 = GridTask::new(maze(), grid_cfg).unwrap();
    let a = assert_fresh_and_reused_tasks_agree("grid", &mut g1, &mut g2, (6, 70));
    assert_ne!(
        a,
        rollout(&mut g1, position, 6, 150),
        "the seed changes nothing?"
    );

    let mut w1 = WheelsTask::new(maze(), wheels_cfg.clone()).unwrap();
    let mut w2 = WheelsTask::new(maze(), wheels_cfg).unwrap();
    assert_fresh_and_reused_tasks_agree("wheels", &mut w1, &mut w2, (8, 33));
}

/// The heuristic of each of the 9 actions after `reset(0)`.
fn heuristic_after_reset(task: &mut dyn Env) -> [f64; 9] {
    task.reset(0).unwrap();
    let mut h = [0.0; 9];
    task.heuristic(&mut h);
    h
}

fn position(env: &dyn Env) -> [f64; 2] {
    env.position()
}

/// Seed 5 for 150 steps gives the same rollout in two fresh tasks, and again in the first
/// after another episode (`between`: its seed and steps); returns that rollout.
fn assert_fresh_and_reused_tasks_agree(
    kind: &str,
    first: &mut dyn Env,
    second: &mut dyn Env,
    between: (u64, usize),
) -> Vec<u64> {
    let a = rollout(first, position, 5, 150);
    assert_eq!(
        a,
        rollout(second, position, 5, 150),
        "two fresh {kind} tasks differ"
    );
    let _ = rollout(first, position, between.0, between.1); // another episode in between
    assert_eq!(
        a,
        rollout(first, position, 5, 150),
        "a reused {kind} task differs"
    );
    a
}

#[test]
fn grid_moves_reach_the_neighbour_centres_in_free_space() {
    let mut task = GridTask::new(maze(), GridTaskConfig::default()).unwrap();
    task.reset(0).unwrap();
    let tol = task.config().position_tolerance;
    // From cell (1, 1), every action once, staying in the open cells below the long wall.
    let moves = [
        (0, (2, 1)),
        (1, (3, 2)),
        (4, (2, 2)),
        (5, (1, 1)),
        (2, (1, 2)),
        (7, (2, 1)),
        (3, (1, 2)),
        (6, (1, 1)),
        (8, (1, 1)),
    ];
    for (a, cell) in moves {
        let t = task.step(a).unwrap();
        assert_eq!(task.cell(), cell, "action {a}");
        let c = task.cells().centre(cell.0, cell.1);
        let p = task.pose();
        assert!(
            (p.x - c[0]).hypot(p.y - c[1]) <= tol + 1e-9,
            "action {a}: {p:?} vs {c:?}"
        );
        let (nx, _) = task.cells().shape();
        assert_eq!(t.next_state, cell.0 + nx * cell.1);
    }
    // The trajectory holds the start and the end of every step.
    let traj = task.trajectory();
    assert_eq!(traj.len(), moves.len() + 1);
    assert_eq!(traj[0], [0.75, 0.75]);
    assert_eq!(*traj.last().unwrap(), task.pose().position());
}

#[test]
fn grid_heuristic_is_the_neighbour_centre_distance_to_the_goal() {
    let h = heuristic_after_reset(&mut GridTask::new(maze(), GridTaskConfig::default()).unwrap());
    // From cell (1, 1), centre (0.75, 0.75); goal (3.25, 3.25).
    let mut offsets = common::COMPASS.to_vec();
    offsets.push((0, 0)); // stay
    for (a, (dx, dy)) in offsets.iter().enumerate() {
        let (x, y) = (0.75 + 0.5 * *dx as f64, 0.75 + 0.5 * *dy as f64);
        assert!(
            (h[a] - (x - 3.25f64).hypot(y - 3.25)).abs() < 1e-12,
            "action {a}"
        );
    }
}

#[test]
fn grid_state_space_grows_with_the_optional_inputs() {
    let task = GridTask::new(maze(), GridTaskConfig::default()).unwrap();
    assert_eq!(task.state_space().sizes(), &[8, 8]);
    let cfg = GridTaskConfig {
        heading_sectors: 4,
        sonar_bounds: vec![0.2, 0.5],
        ..GridTaskConfig::default()
    };
    let mut task = GridTask::new(maze(), cfg).unwrap();
    assert_eq!(task.state_space().sizes(), &[8, 8, 4, 3, 3, 3]);
    let s = task.reset(0).unwrap();
    // Heading east (sector 0); the front groups see nothing within 0.5 m at the start.
    let f = task.state_space().features(s).unwrap();
    assert_eq!(f, vec![1, 1, 0, 2, 2, 2]);
}

#[test]
fn wheels_actions_and_their_remaps() {
    // Index 3i + j for left {-1, 0, 1}[i], right {-1, 0, 1}[j].
    let speeds = [-1.0, 0.0, 1.0];
    for i in 0..3 {
        for j in 0..3 {
            let (l, r) = (speeds[i], speeds[j]);
            let expected = match (l, r) {
                (-1.0, -1.0) => (2.0, 2.0),
                (-1.0, 0.0) | (0.0, -1.0) => (0.0, 0.0),
                other => other,
            };
            assert_eq!(WHEELS_ACTIONS[3 * i + j], expected, "({l}, {r})");
        }
    }
}

#[test]
fn wheels_state_space_and_features() {
    let mut task = WheelsTask::new(maze(), WheelsTaskConfig::default()).unwrap();
    assert_eq!(task.state_space().n_states(), 1024);
    assert_eq!(task.state_space().sizes(), &[4, 4, 8, 2, 2, 2]);
    task.reset(0).unwrap();
    // Start (0.75, 0.75) heading east: x, y in the first quarter, sector 0, sonars clear.
    assert_eq!(task.features(), [0, 0, 0, 1, 1, 1]);
    // Spin on the spot (left back, right forward) for 1 s: ω = 0.0975·2/0.33 rad/s.
    task.step(2).unwrap();
    let theta = 0.0975 * 2.0 / 0.33;
    assert!((task.pose().theta - theta).abs() < 1e-4);
    let sector =
        ((theta + std::f64::consts::PI / 8.0) / (std::f64::consts::PI / 4.0)).floor() as usize;
    assert_eq!(task.features()[2], sector);
}

#[test]
fn wheels_heuristic_integrates_each_action_for_one_step() {
    let h =
        heuristic_after_reset(&mut WheelsTask::new(maze(), WheelsTaskConfig::default()).unwrap());
    let (r, w) = (0.0975, 0.33);
    for (a, &(wl, wr)) in WHEELS_ACTIONS.iter().enumerate() {
        // Closed form from (0.75, 0.75, 0) over 1 s.
        let (v, om) = (r * (wl + wr) / 2.0, r * (wr - wl) / w);
        let (x, y) = if om == 0.0 {
            (0.75 + v, 0.75)
        } else {
            (0.75 + v / om * om.sin(), 0.75 + v / om * (1.0 - om.cos()))
        };
        assert!(
            (h[a] - (x - 3.25f64).hypot(y - 3.25)).abs() < 1e-12,
            "action {a}"
        );
        // The physics agrees with the prediction in free space.
        let mut probe = WheelsTask::new(maze(), WheelsTaskConfig::default()).unwrap();
        probe.reset(0).unwrap();
        probe.step(a).unwrap();
        let p = probe.pose();
        assert!(
            (p.x - x).hypot(p.y - y) < 1e-3,
            "action {a}: {p:?} vs ({x}, {y})"
        );
    }
}

#[test]
fn paper_and_shaped_rewards() {
    let paper = RewardConfig::default();
    assert_eq!(
        (paper.goal_reward, paper.safe_distance, paper.kind),
        (10.0, 0.2, RewardKind::Paper)
    );
    let mut s = [1.0; 16];
    assert_eq!(paper.reward(false, &s, 0, 2.0, 2.0), 0.0);
    s[3] = 0.1;
    assert_eq!(paper.reward(false, &s, 0, 2.0, 2.0), -2.0);
    s[9] = 0.15;
    assert_eq!(paper.reward(false, &s, 0, 2.0, 2.0), -10.0);
    assert_eq!(paper.reward(true, &s, 0, 2.0, 2.0), 10.0);
    let shaped = RewardConfig {
        kind: RewardKind::Shaped,
        ..RewardConfig::default()
    };
    let clear = [1.0; 16];
    assert_eq!(shaped.reward(false, &clear, 0, 2.0, 1.9), 3.0); // round(1 + 4/1.9) = 3
    assert_eq!(shaped.reward(false, &clear, 0, 1.0, 0.5), 5.0); // 9, capped at 5
    assert_eq!(shaped.reward(false, &clear, 0, 2.0, 2.1), -1.0);
    assert_eq!(shaped.reward(false, &clear, 0, 2.0, 2.05), -0.1);
    assert_eq!(shaped.reward(true, &clear, 0, 2.0, 0.1), 10.0);
}

/// Regression: the shaped reward dropped the collision penalties. The reference framework
/// (docs/design.md §6) keeps Eq. 6's `−R` (more than one sensor inside `d`) and `−0.2R` (exactly
/// one) and only replaces its `0` by the progress terms; the goal still comes first.
#[test]
fn issue_shaped_reward_ignored_collisions() {
    let shaped = RewardConfig {
        kind: RewardKind::Shaped,
        ..RewardConfig::default()
    };
    let mut one = [1.0; 16];
    one[4] = 0.1;
    let mut two = one;
    two[12] = 0.05;
    for (before, after) in [(2.0, 1.0), (2.0, 3.0), (2.0, 2.0)] {
        // Approaching, retreating or standing: the sensors decide first.
        assert_eq!(shaped.reward(false, &one, 0, before, after), -2.0);
        assert_eq!(shaped.reward(false, &two, 0, before, after), -10.0);
        assert_eq!(shaped.reward(true, &two, 0, before, after), 10.0);
    }
    let r20 = RewardConfig {
        goal_reward: 20.0,
        ..shaped
    };
    assert_eq!(r20.reward(false, &one, 0, 2.0, 1.0), -4.0);
    assert_eq!(r20.reward(false, &two, 0, 2.0, 1.0), -20.0);
}

#[test]
fn reaching_the_goal_terminates_and_stays_rewarded() {
    // A goal radius covering the start's eastern neighbour.
    let mut parts = maze().into_parts();
    parts.goal = Goal {
        x: 1.25,
        y: 0.75,
        radius: 0.2,
    };
    let scene = Scene::new(parts, "maze with a near goal").unwrap();
    let mut task = GridTask::new(scene, GridTaskConfig::default()).unwrap();
    task.reset(0).unwrap();
    let t = task.step(0).unwrap();
    assert!(t.terminated && !t.truncated && t.reward == 10.0, "{t:?}");
    let t = task.step(8).unwrap(); // stay inside the goal
    assert!(t.terminated && t.reward == 10.0);
    let t = task.step(4).unwrap(); // leave it
    assert!(!t.terminated && t.reward <= 0.0);
}

#[test]
fn a_wall_ahead_is_a_collision_with_a_penalty() {
    let mut task = GridTask::new(maze(), GridTaskConfig::default()).unwrap();
    task.reset(0).unwrap();
    // West of the start: the robot reaches (0.25, 0.75) with its front 4 cm from the west
    // wall (no contact, but the front sonars read inside the safe distance) ...
    let t = task.step(4).unwrap();
    assert!(!t.collision);
    assert_eq!(task.cell(), (0, 1));
    assert!(
        t.reward < 0.0,
        "a sonar reads inside the safe distance: {:?}",
        task.sonar()
    );
    // ... and a second move west drives into the wall: a collision, the body stays out.
    let t = task.step(4).unwrap();
    assert!(t.collision);
    assert_eq!(task.cell(), (0, 1));
    let front = task.pose().x - 0.2105;
    assert!(
        front >= -0.005,
        "body inside the west wall: {:?}",
        task.pose()
    );
}

#[test]
fn configs_parse_json_overrides_and_reject_bad_values() {
    let cfg =
        GridTaskConfig::from_json(r#"{"heading_sectors": 8, "reward": {"safe_distance": 0.3}}"#)
            .unwrap();
    assert_eq!(cfg.heading_sectors, 8);
    assert_eq!(cfg.reward.safe_distance, 0.3);
    assert_eq!(cfg.reward.goal_reward, 10.0);
    assert_eq!(
        GridTaskConfig::from_json(&GridTaskConfig::default().to_json()).unwrap(),
        GridTaskConfig::default()
    );
    let e = GridTaskConfig::from_json(r#"{"heading_sector": 8}"#).unwrap_err();
    assert!(
        matches!(e, SimError::Config { .. }) && e.to_string().contains("heading_sector"),
        "{e}"
    );
    let e = WheelsTaskConfig::from_json(r#"{"reward": {"kind": "nope"}}"#).unwrap_err();
    assert!(e.to_string().contains("nope"), "{e}");
    let w = WheelsTaskConfig::from_json(r#"{"reward": {"kind": "shaped"}, "step_duration": 0.5}"#)
        .unwrap();
    assert_eq!((w.reward.kind, w.step_duration), (RewardKind::Shaped, 0.5));

    let bad_grid = [
        r#"{"max_wheel_speed": 20.0}"#,
        r#"{"move_time_limit": 0.0}"#,
        r#"{"heading_sectors": 1}"#,
        r#"{"sonar_bounds": [0.5, 0.2]}"#,
        r#"{"physics": {"dt": -0.1}}"#,
        r#"{"physics": {"solver_iterations": 0}}"#,
        r#"{"goal_radius": 0.0}"#,
        r#"{"reward": {"safe_distance": -1.0}}"#,
        r#"{"noise": {"dropout": 2.0}}"#,
    ];
    for json in bad_grid {
        let cfg = GridTaskConfig::from_json(json).unwrap();
        let e = GridTask::new(maze(), cfg).unwrap_err();
        assert!(
            matches!(e, SimError::InvalidParameter { .. } | SimError::Core(_)),
            "{json}: {e}"
        );
    }
    for json in [
        r#"{"x_levels": 0}"#,
        r#"{"step_duration": -1.0}"#,
        r#"{"sonar_bounds": [0.2, 0.2]}"#,
    ] {
        let cfg = WheelsTaskConfig::from_json(json).unwrap();
        assert!(WheelsTask::new(maze(), cfg).is_err(), "{json}");
    }
}

#[test]
fn bad_actions_are_typed_errors() {
    let mut g = GridTask::new(maze(), GridTaskConfig::default()).unwrap();
    let mut w = WheelsTask::new(maze(), WheelsTaskConfig::default()).unwrap();
    for e in [g.step(9).unwrap_err(), w.step(42).unwrap_err()] {
        assert!(
            matches!(e, ibsr_core::Error::ActionOutOfRange { .. }),
            "{e}"
        );
    }
}

/// Regression: the public `heading_sector` panicked (`n - 1` underflow) when asked for zero
/// sectors. Zero or one sector means a single sector, 0; otherwise sector 0 is centred on
/// east and sectors count counter-clockwise.
#[test]
fn issue_heading_sector_with_zero_sectors_panicked() {
    use ibsr_sim::heading_sector;
    for theta in [0.0, 1.0, -3.0, 100.0, f64::NAN] {
        assert_eq!(heading_sector(theta, 0), 0);
        assert_eq!(heading_sector(theta, 1), 0);
    }
    let deg = |d: f64| d.to_radians();
    assert_eq!(heading_sector(deg(44.0), 4), 0);
    assert_eq!(heading_sector(deg(46.0), 4), 1);
    assert_eq!(heading_sector(deg(-46.0), 4), 3);
    assert_eq!(heading_sector(deg(180.0), 8), 4);
}

/// Regression: durations were only checked to be positive, so a finite but huge one
/// (`step_duration`, `stay_duration`, `move_time_limit` of 1e12 s) was accepted and a single
/// step then ran ~10^13 physics sub-steps: the task hung instead of rejecting the value.
#[test]
fn issue_huge_step_durations_hung_instead_of_being_rejected() {
    let named = |e: SimError, name: &str| match e {
        SimError::InvalidParameter { name: n, .. } => assert_eq!(n, name),
        other => panic!("{name}: {other}"),
    };
    let wheels = WheelsTaskConfig {
        step_duration: 1e12,
        ..WheelsTaskConfig::default()
    };
    named(
        WheelsTask::new(maze(), wheels).unwrap_err(),
        "step_duration",
    );
    for (json, name) in [
        (r#"{"stay_duration": 1e12}"#, "stay_duration"),
        (r#"{"move_time_limit": 1e12}"#, "move_time_limit"),
        (r#"{"stall_time": 1e12}"#, "stall_time"),
    ] {
        let cfg = GridTaskConfig::from_json(json).unwrap();
        named(GridTask::new(maze(), cfg).unwrap_err(), name);
    }
    // Long but sensible durations stay allowed.
    let wheels = WheelsTaskConfig {
        step_duration: 60.0,
        ..WheelsTaskConfig::default()
    };
    assert!(WheelsTask::new(maze(), wheels).is_ok());
    let cfg = GridTaskConfig::from_json(r#"{"stay_duration": 30.0, "move_time_limit": 60.0}"#);
    assert!(GridTask::new(maze(), cfg.unwrap()).is_ok());
}

/// Regression: a step ran `round(step_duration / dt)` physics sub-steps, so a step duration
/// that is not a whole number of sub-steps silently simulated another time (1 s at 0.3 s
/// sub-steps ran 0.9 s) while the heuristic `I(s'_a)` still integrated the full
/// `step_duration`: predicted and simulated motion disagreed. Such durations are rejected.
#[test]
fn issue_wheels_step_duration_not_a_multiple_of_the_sub_step_was_silently_changed() {
    for (dt, step) in [(0.3, 1.0), (0.05, 0.01), (0.05, 0.125)] {
        let mut config = WheelsTaskConfig::default();
        config.physics.dt = dt;
        config.step_duration = step;
        match WheelsTask::new(maze(), config) {
            Err(SimError::InvalidParameter { name, .. }) => assert_eq!(name, "step_duration"),
            other => panic!("dt {dt}, step {step}: {other:?}"),
        }
    }
    // Whole numbers of sub-steps (up to rounding of the division) are fine, and the
    // heuristic then predicts where each action really goes in free space.
    for (dt, step) in [(0.05, 1.0), (0.1, 0.5), (0.1, 0.3), (0.25, 1.0)] {
        let mut config = WheelsTaskConfig::default();
        config.physics.dt = dt;
        config.step_duration = step;
        let mut task = WheelsTask::new(maze(), config).unwrap();
        for a in 0..WHEELS_ACTIONS.len() {
            task.reset(0).unwrap();
            let mut predicted = [0.0; 9];
            task.heuristic(&mut predicted);
            task.step(a).unwrap();
            let p = task.pose();
            let goal = *task.scene().goal();
            let actual = (p.x - goal.x).hypot(p.y - goal.y);
            assert!(
                (predicted[a] - actual).abs() < 2e-3,
                "dt {dt}, step {step}, action {a}: {} vs {actual}",
                predicted[a]
            );
        }
    }
}
