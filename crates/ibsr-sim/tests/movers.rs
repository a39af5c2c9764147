//! Moving obstacles (`[[movers]]`): their motion against closed-form positions, the scene
//! file's fields and every bad value, the world's kinematic bodies (a mover pushes the robot
//! and its contact is counted and rewarded), the sonar's readings of disks and boxes at known
//! times, bit-identical runs, and a fuzz campaign over random movers.

mod common;

use ibsr_core::{Env, Rng};
use ibsr_sim::movers::{MAX_MOVER_SPEED, MAX_MOVERS, MAX_WAYPOINTS};
use ibsr_sim::robot::{BODY_LENGTH, BODY_OFFSET, MAX_WHEEL_SPEED, SONAR_MOUNTS, WHEEL_RADIUS};
use ibsr_sim::{
    GenerateOptions, Mover, MoverMode, MoverShape, PenaltyCount, PhysicsConfig, RewardConfig,
    Scene, SceneKind, SimError, WheelSpeeds, WheelsTask, WheelsTaskConfig, World, generate,
};

fn disk(radius: f64, waypoints: &[[f64; 2]], speed: f64, mode: MoverMode) -> Mover {
    Mover {
        shape: MoverShape::Disk { radius },
        waypoints: waypoints.to_vec(),
        speed,
        mode,
        phase: 0.0,
    }
}

fn close(a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
    (a[0] - b[0]).abs() <= tol && (a[1] - b[1]).abs() <= tol
}

// ---------------------------------------------------------------- motion by the clock

#[test]
fn a_loop_goes_round_the_closed_polygon_at_constant_speed() {
    // A 2 x 1 m rectangle anticlockwise from (1, 1): perimeter 6 m, at 0.5 m/s a 12 s lap.
    let m = disk(
        0.1,
        &[[1.0, 1.0], [3.0, 1.0], [3.0, 2.0], [1.0, 2.0]],
        0.5,
        MoverMode::Loop,
    );
    assert_eq!(m.path_length(), 6.0);
    assert_eq!(m.period(), 12.0);
    // s = 0.5 t metres along: legs end at s = 2, 3, 5, 6.
    let expected = |t: f64| -> [f64; 2] {
        let s = (0.5 * t) % 6.0;
        match s {
            s if s <= 2.0 => [1.0 + s, 1.0],
            s if s <= 3.0 => [3.0, 1.0 + (s - 2.0)],
            s if s <= 5.0 => [3.0 - (s - 3.0), 2.0],
            s => [1.0, 2.0 - (s - 5.0)],
        }
    };
    for k in 0..=480 {
        let t = k as f64 * 0.05;
        assert!(close(m.position_at(t), expected(t), 1e-12), "t = {t}");
    }
    assert_eq!(m.position_at(11.0), [1.0, 1.5]); // on the closing leg, back to the start
    assert!(close(m.position_at(12.0), [1.0, 1.0], 1e-12));
}

#[test]
fn a_bounce_retraces_its_path_and_phase_shifts_time() {
    // An L of legs 3 m and 4 m at 1 m/s: there in 7 s, back in 7 s.
    let mut m = disk(
        0.1,
        &[[0.5, 0.5], [3.5, 0.5], [3.5, 4.5]],
        1.0,
        MoverMode::Bounce,
    );
    assert_eq!(m.path_length(), 7.0);
    assert_eq!(m.period(), 14.0);
    let forward = |s: f64| -> [f64; 2] {
        if s <= 3.0 {
            [0.5 + s, 0.5]
        } else {
            [3.5, 0.5 + (s - 3.0)]
        }
    };
    for k in 0..=280 {
        let t = k as f64 * 0.1;
        let u = t % 14.0;
        let s = if u <= 7.0 { u } else { 14.0 - u };
        assert!(close(m.position_at(t), forward(s), 1e-9), "t = {t}");
    }
    m.phase = 2.5;
    for t in [0.0, 1.0, 4.5, 9.25] {
        let unshifted = disk(0.1, &m.waypoints, 1.0, MoverMode::Bounce);
        assert_eq!(m.position_at(t), unshifted.position_at(t + 2.5));
    }
    assert_eq!(m.position_at(0.0), [3.0, 0.5]);
}

#[test]
fn two_waypoint_loops_go_there_and_back_and_repeated_waypoints_are_harmless() {
    let ab = [[1.0, 1.0], [2.0, 1.0]];
    let (l, b) = (
        disk(0.1, &ab, 0.25, MoverMode::Loop),
        disk(0.1, &ab, 0.25, MoverMode::Bounce),
    );
    assert_eq!((l.period(), b.period()), (8.0, 8.0));
    for k in 0..40 {
        let t = k as f64 * 0.3;
        assert!(close(l.position_at(t), b.position_at(t), 1e-12), "t = {t}");
    }
    // A repeated waypoint is a leg of length 0: the motion is the one without it.
    let repeated = disk(
        0.1,
        &[[1.0, 1.0], [2.0, 1.0], [2.0, 1.0]],
        0.25,
        MoverMode::Bounce,
    );
    for k in 0..40 {
        let t = k as f64 * 0.3;
        assert!(close(repeated.position_at(t), b.position_at(t), 1e-12));
    }
}

#[test]
fn the_speed_limit_is_twice_the_robots_top_speed() {
    let top = WHEEL_RADIUS * MAX_WHEEL_SPEED;
    assert!(MAX_MOVER_SPEED >= 2.0 * top && MAX_MOVER_SPEED < 2.0 * top + 0.01);
}

// ---------------------------------------------------------------- the scene file

/// The maze with `movers` (TOML tables) appended.
fn maze_with(movers: &str) -> String {
    format!("{}\n{movers}", Scene::builtin_toml("maze4x4").unwrap())
}

const DISK: &str = r#"
[[movers]]
shape = "disk"
radius = 0.2
waypoints = [[2.25, 2.25], [2.25, 3.25]]
speed = 0.5
"#;

const BOX: &str = r#"
[[movers]]
shape = "box"
size = [0.4, 0.2]
angle_deg = 30.0
waypoints = [[3.0, 1.0], [3.5, 1.0], [3.5, 1.5]]
speed = 0.25
mode = "bounce"
phase = 1.5
"#;

#[test]
fn movers_parse_with_their_defaults_and_round_trip() {
    let scene = Scene::from_toml_str(&maze_with(&format!("{DISK}{BOX}")), "m.toml").unwrap();
    let m = scene.movers();
    assert_eq!(m.len(), 2);
    assert_eq!(m[0].shape, MoverShape::Disk { radius: 0.2 });
    assert_eq!(
        (m[0].mode, m[0].phase, m[0].speed),
        (MoverMode::Loop, 0.0, 0.5)
    );
    assert_eq!(
        m[1].shape,
        MoverShape::Box {
            size: [0.4, 0.2],
            angle_deg: 30.0
        }
    );
    assert_eq!((m[1].mode, m[1].phase), (MoverMode::Bounce, 1.5));
    assert_eq!(m[1].waypoints, vec![[3.0, 1.0], [3.5, 1.0], [3.5, 1.5]]);
    let text = scene.to_toml();
    assert_eq!(Scene::from_toml_str(&text, "again").unwrap(), scene);
    // A box without `angle_deg` is unrotated; a scene without movers writes no `movers`.
    let plain = BOX.replace("angle_deg = 30.0\n", "");
    let scene = Scene::from_toml_str(&maze_with(&plain), "m.toml").unwrap();
    assert!(
        matches!(scene.movers()[0].shape, MoverShape::Box { angle_deg, .. } if angle_deg == 0.0)
    );
    assert!(
        !Scene::builtin("maze4x4")
            .unwrap()
            .to_toml()
            .contains("movers")
    );
}

/// The `InvalidField` of `text`: its field and message.
fn field_error(text: &str) -> (String, String) {
    match Scene::from_toml_str(text, "bad.toml") {
        Err(SimError::InvalidField {
            origin,
            field,
            message,
        }) => {
            assert_eq!(origin, "bad.toml");
            (field, message)
        }
        other => panic!("expected a field error, got {other:?}"),
    }
}

/// The `Syntax` error message of `text`.
fn syntax_error(text: &str) -> String {
    match Scene::from_toml_str(text, "bad.toml") {
        Err(e @ SimError::Syntax { .. }) => {
            let message = e.to_string();
            assert!(message.starts_with("bad.toml: line "), "{message}");
            message
        }
        other => panic!("expected a syntax error, got {other:?}"),
    }
}

#[test]
fn every_bad_mover_value_is_an_error_naming_its_field() {
    // (replace this line of the second mover (BOX), by this one) -> field named, message part
    let cases: &[(&str, &str, &str, &str)] = &[
        ("speed = 0.25", "speed = 0.0", "movers[1].speed", "(0, 2.4]"),
        ("speed = 0.25", "speed = -1.0", "movers[1].speed", "got -1"),
        ("speed = 0.25", "speed = nan", "movers[1].speed", "got NaN"),
        ("speed = 0.25", "speed = 2.5", "movers[1].speed", "got 2.5"),
        (
            "phase = 1.5",
            "phase = -0.5",
            "movers[1].phase",
            "[0, 1000000]",
        ),
        ("phase = 1.5", "phase = inf", "movers[1].phase", "got inf"),
        (
            "phase = 1.5",
            "phase = 2e6",
            "movers[1].phase",
            "got 2000000",
        ),
        (
            "size = [0.4, 0.2]",
            "size = [0.4, 0.0]",
            "movers[1].size",
            "got 0",
        ),
        (
            "size = [0.4, 0.2]",
            "size = [5.0, 0.2]",
            "movers[1].size",
            "got 5",
        ),
        (
            "size = [0.4, 0.2]",
            "size = [nan, 0.2]",
            "movers[1].size",
            "got NaN",
        ),
        (
            "angle_deg = 30.0",
            "angle_deg = 4000.0",
            "movers[1].angle_deg",
            "got 4000",
        ),
        (
            "waypoints = [[3.0, 1.0], [3.5, 1.0], [3.5, 1.5]]",
            "waypoints = [[3.0, 1.0]]",
            "movers[1].waypoints",
            "1 waypoints",
        ),
        (
            "waypoints = [[3.0, 1.0], [3.5, 1.0], [3.5, 1.5]]",
            "waypoints = [[3.0, 1.0], [4.5, 1.0]]",
            "movers[1].waypoints[1]",
            "outside the area",
        ),
        (
            "waypoints = [[3.0, 1.0], [3.5, 1.0], [3.5, 1.5]]",
            "waypoints = [[3.0, -0.1], [3.5, 1.0]]",
            "movers[1].waypoints[0]",
            "outside the area",
        ),
        (
            "waypoints = [[3.0, 1.0], [3.5, 1.0], [3.5, 1.5]]",
            "waypoints = [[3.0, 1.0], [nan, 1.0]]",
            "movers[1].waypoints[1]",
            "outside the area",
        ),
        (
            "waypoints = [[3.0, 1.0], [3.5, 1.0], [3.5, 1.5]]",
            "waypoints = [[3.0, 1.0], [3.0, 1.0], [3.0, 1.0]]",
            "movers[1].waypoints",
            "0 m long",
        ),
    ];
    for &(from, to, field, part) in cases {
        assert!(BOX.contains(from), "{from}");
        let text = maze_with(&format!("{DISK}{}", BOX.replace(from, to)));
        let (f, message) = field_error(&text);
        assert_eq!(f, field, "{to}: {message}");
        assert!(message.contains(part), "{to}: {message}");
    }
    // The disk's radius: positive, at most half the area's larger side.
    for (radius, part) in [("0.0", "got 0"), ("2.5", "got 2.5"), ("-0.1", "got -0.1")] {
        let text = maze_with(&DISK.replace("radius = 0.2", &format!("radius = {radius}")));
        let (f, message) = field_error(&text);
        assert_eq!(f, "movers[0].radius", "{radius}");
        assert!(message.contains(part), "{message}");
    }
    // Too many waypoints, too many movers.
    let many: Vec<String> = (0..=MAX_WAYPOINTS)
        .map(|k| format!("[{}, 2.25]", 2.0 + (k % 2) as f64 * 0.5))
        .collect();
    let text = maze_with(&DISK.replace(
        "[[2.25, 2.25], [2.25, 3.25]]",
        &format!("[{}]", many.join(", ")),
    ));
    let (f, message) = field_error(&text);
    assert_eq!(f, "movers[0].waypoints");
    assert!(message.contains(&MAX_WAYPOINTS.to_string()), "{message}");
    let text = maze_with(&DISK.repeat(MAX_MOVERS + 1));
    let (f, message) = field_error(&text);
    assert_eq!(f, "movers");
    assert!(message.contains(&MAX_MOVERS.to_string()), "{message}");
    assert!(Scene::from_toml_str(&maze_with(&DISK.repeat(MAX_MOVERS)), "ok").is_ok());
}

#[test]
fn a_mover_on_the_start_pose_at_time_zero_is_rejected_but_one_crossing_it_later_is_not() {
    // The maze's robot starts at (0.75, 0.75) heading east: its body spans x 0.49..0.96.
    let on_start = DISK.replace(
        "[[2.25, 2.25], [2.25, 3.25]]",
        "[[0.75, 0.75], [1.5, 0.75]]",
    );
    let (f, message) = field_error(&maze_with(&on_start));
    assert_eq!(f, "movers[0]");
    assert!(message.contains("start pose"), "{message}");
    // Just clear of the body's front (0.9605 + 0.2 < 1.17) at t = 0, crossing it later.
    let later = DISK.replace(
        "[[2.25, 2.25], [2.25, 3.25]]",
        "[[1.17, 0.75], [0.3, 0.75]]",
    );
    assert!(Scene::from_toml_str(&maze_with(&later), "ok").is_ok());
    // With a phase that puts it on the start at t = 0, it is rejected again.
    let phased = later.replace("speed = 0.5", "speed = 0.5\nphase = 0.9");
    assert_eq!(field_error(&maze_with(&phased)).0, "movers[0]");
}

#[test]
fn malformed_mover_tables_are_syntax_errors_with_a_line() {
    let cases = [
        (DISK.replace("\"disk\"", "\"triangle\""), "unknown variant"),
        (
            DISK.replace("radius = 0.2", "size = [0.2, 0.2]"),
            "`disk` mover takes `radius`",
        ),
        (
            DISK.replace("radius = 0.2", "radius = 0.2\nangle_deg = 5.0"),
            "`disk` mover takes",
        ),
        (
            DISK.replace("radius = 0.2", ""),
            "`disk` mover needs `radius`",
        ),
        (
            BOX.replace("size = [0.4, 0.2]", "radius = 0.2"),
            "`box` mover takes `size`",
        ),
        (
            BOX.replace("size = [0.4, 0.2]", ""),
            "`box` mover needs `size",
        ),
        (
            BOX.replace("size = [0.4, 0.2]", "size = [0.4, 0.2, 0.1]"),
            "exactly two",
        ),
        (
            DISK.replace("[2.25, 3.25]]", "[2.25, 3.25, 1.0]]"),
            "exactly two",
        ),
        (DISK.replace("speed = 0.5", ""), "missing field `speed`"),
        (
            DISK.replace("\nwaypoints", "\nwaypoint"),
            "unknown field `waypoint`",
        ),
        (
            DISK.replace("speed = 0.5", "speed = 0.5\ncolour = 1"),
            "unknown field `colour`",
        ),
        (BOX.replace("\"bounce\"", "\"pingpong\""), "unknown variant"),
        (
            DISK.replace("speed = 0.5", "speed = \"fast\""),
            "invalid type",
        ),
    ];
    for (mover, part) in cases {
        let message = syntax_error(&maze_with(&mover));
        assert!(message.contains(part), "{mover}: {message}");
    }
}

// ---------------------------------------------------------------- the world

/// An open 6 x 4 m area, the robot at (2, 2) heading east, and `movers`.
fn open_with(movers: Vec<Mover>) -> Scene {
    let mut parts = common::open_scene(6.0, Vec::new(), (2.0, 2.0, 0.0)).into_parts();
    parts.height = 4.0;
    parts.goal.y = 3.9;
    parts.movers = movers;
    Scene::new(parts, "open with movers").unwrap()
}

#[test]
fn the_movers_bodies_follow_the_clock() {
    let scene = open_with(vec![
        disk(
            0.2,
            &[[4.0, 1.0], [5.0, 3.0], [3.0, 3.5]],
            0.7,
            MoverMode::Loop,
        ),
        Mover {
            shape: MoverShape::Box {
                size: [0.3, 0.2],
                angle_deg: 20.0,
            },
            waypoints: vec![[0.5, 3.5], [0.5, 0.5]],
            speed: 0.3,
            mode: MoverMode::Bounce,
            phase: 4.0,
        },
    ]);
    let mut world = World::new(&scene, &PhysicsConfig::default()).unwrap();
    for k in 1..=200 {
        world.step(WheelSpeeds::new(0.0, 0.0));
        let t = k as f64 * 0.05;
        assert!((world.time() - t).abs() < 1e-9);
        for (m, p) in scene.movers().iter().zip(world.mover_positions()) {
            // Single-precision bodies, on the double-precision clock.
            assert!(close(p, m.position_at(world.time()), 1e-5), "t = {t}");
        }
    }
    // The box translates without turning.
    let box_body = world
        .physics()
        .bodies
        .iter()
        .filter(|(_, b)| b.is_kinematic())
        .nth(1);
    let angle = box_body.unwrap().1.rotation().angle();
    assert!((f64::from(angle) - 20f64.to_radians()).abs() < 1e-6);
}

/// The robot's body front, from its rotation centre (m).
const FRONT: f64 = BODY_LENGTH / 2.0 - BODY_OFFSET;

#[test]
fn a_mover_pushes_a_standing_robot_and_the_contact_is_counted() {
    // A disk of radius 0.2 m comes from the east along the robot's axis at 0.5 m/s; its edge
    // meets the body's front (x = 2 + FRONT) when 4 - 0.5 t - 0.2 = 2 + FRONT.
    let scene = open_with(vec![disk(
        0.2,
        &[[4.0, 2.0], [0.5, 2.0]],
        0.5,
        MoverMode::Bounce,
    )]);
    let meet = (4.0 - 0.2 - 2.0 - FRONT) / 0.5;
    let mut world = World::new(&scene, &PhysicsConfig::default()).unwrap();
    let mut first_contact = None;
    for k in 1..=120 {
        let touching = world.step(WheelSpeeds::new(0.0, 0.0));
        let t = world.time();
        let edge = scene.movers()[0].position_at(t)[0] - 0.2;
        let front = world.pose().x + FRONT * world.pose().theta.cos();
        // Never pushed into: the front stays behind the disk's edge (rapier's tolerance).
        assert!(
            front <= edge + 0.005,
            "step {k}: front {front}, edge {edge}"
        );
        if touching && first_contact.is_none() {
            first_contact = Some(t);
        }
    }
    let first = first_contact.expect("the mover reaches the robot");
    // Within a sub-step (and the 5 mm contact distance) of the closed-form meeting time.
    assert!(
        (first - meet).abs() <= 0.05 + 0.005 / 0.5 + 1e-9,
        "{first} vs {meet}"
    );
    // After 6 s the disk's edge is at 4 - 3 - 0.2 = 0.8: the robot was pushed 1.2 - FRONT m.
    let x = world.pose().x;
    assert!((x - (0.8 - FRONT)).abs() < 0.01, "x = {x}");
    assert!(world.in_contact());
}

#[test]
fn a_task_counts_and_rewards_a_collision_with_a_mover_as_eq_6() {
    let scene = open_with(vec![disk(
        0.2,
        &[[4.0, 2.0], [0.5, 2.0]],
        0.5,
        MoverMode::Bounce,
    )]);
    let config = WheelsTaskConfig {
        reward: RewardConfig {
            penalty_count: PenaltyCount::Collisions,
            ..RewardConfig::default()
        },
        ..WheelsTaskConfig::default()
    };
    let mut task = WheelsTask::new(scene, config).unwrap();
    task.reset(0).unwrap();
    let stop = 1; // WHEELS_ACTIONS[1] = (0, 0)
    let steps: Vec<_> = (0..6).map(|_| task.step(stop).unwrap()).collect();
    // The disk meets the body at t = 3.18 s: steps 0-2 (t <= 3 s) are clear and pay 0;
    // step 3 is the first contact (-0.2 R), every later step in contact pays -R.
    let meet = (4.0 - 0.2 - 2.0 - FRONT) / 0.5;
    assert!((3.0..4.0).contains(&meet));
    for (k, t) in steps.iter().enumerate() {
        match k {
            0..=2 => assert!(!t.collision && t.reward == 0.0, "step {k}: {t:?}"),
            3 => assert!(t.collision && t.reward == -2.0, "step {k}: {t:?}"),
            _ => assert!(t.collision && t.reward == -10.0, "step {k}: {t:?}"),
        }
    }
}

// ---------------------------------------------------------------- the sonar

/// The apex of sonar `k` of a robot at `(x, y)` heading east.
fn apex(k: usize, x: f64, y: f64) -> [f64; 2] {
    [x + SONAR_MOUNTS[k].x, y + SONAR_MOUNTS[k].y]
}

#[test]
fn the_sonar_reads_a_disk_mover_where_the_clock_puts_it() {
    // A disk of radius 0.2 m approaching along y = 2 from x = 3.5 at 0.1 m/s: its centre
    // stays within 2° of the robot's axis, inside the cones of sonars 3 (10°) and 4 (-10°),
    // so each reads the distance from its apex to the centre minus the radius.
    let scene = open_with(vec![disk(
        0.2,
        &[[3.5, 2.0], [2.9, 2.0]],
        0.1,
        MoverMode::Bounce,
    )]);
    let mut world = World::new(&scene, &PhysicsConfig::default()).unwrap();
    let mut readings = [0.0; 16];
    let mut previous = f64::INFINITY;
    for k in 0..=100 {
        if k > 0 {
            world.step(WheelSpeeds::new(0.0, 0.0));
        }
        let t = world.time();
        let centre = [3.5 - 0.1 * t, 2.0];
        world.sonar(&mut readings);
        for s in [3, 4] {
            let a = apex(s, 2.0, 2.0);
            let expected = ((centre[0] - a[0]).hypot(centre[1] - a[1]) - 0.2).min(1.0);
            assert!(
                (readings[s] - expected).abs() < 1e-5,
                "t = {t}, sonar {s}: {} vs {expected}",
                readings[s]
            );
        }
        // Out of range at first (1.13 m), then strictly nearer as it comes.
        if t > 1.5 {
            assert!(readings[3] < previous, "t = {t}");
        }
        previous = readings[3];
        // The rear ring sees nothing.
        assert!(readings[8..].iter().all(|&r| r == 1.0));
    }
    assert!((previous - (0.834_f64.hypot(0.027) - 0.2)).abs() < 1e-3);
}

#[test]
fn the_sonar_reads_a_box_mover_face_on_and_its_incidence() {
    // An axis-aligned 0.2 x 1.0 m box moving west along y = 2: its west face is at
    // x = c - 0.1, and the nearest point of it to sonar 3's apex (y = 2.027, inside the face's
    // span) lies straight ahead (0°, inside the 10° cone), so the reading is c - 0.1 - apex x.
    let mover = Mover {
        shape: MoverShape::Box {
            size: [0.2, 1.0],
            angle_deg: 0.0,
        },
        waypoints: vec![[3.4, 2.0], [2.6, 2.0]],
        speed: 0.2,
        mode: MoverMode::Loop,
        phase: 0.0,
    };
    let scene = open_with(vec![mover]);
    let mut world = World::new(&scene, &PhysicsConfig::default()).unwrap();
    let (mut readings, mut incidences) = ([0.0; 16], [0.0; 16]);
    for k in 0..=60 {
        if k > 0 {
            world.step(WheelSpeeds::new(0.0, 0.0));
        }
        let t = world.time();
        let c = 3.4 - 0.2 * t;
        world.sonar_with_incidence(&mut readings, &mut incidences);
        let a = apex(3, 2.0, 2.0);
        let expected = (c - 0.1 - a[0]).min(1.0);
        assert!(
            (readings[3] - expected).abs() < 1e-5,
            "t = {t}: {} vs {expected}",
            readings[3]
        );
        if expected < 1.0 {
            assert_eq!(incidences[3], 0.0); // face on: the echo returns along the normal
        }
        let mut plain = [0.0; 16];
        world.sonar(&mut plain);
        assert_eq!(plain, readings);
    }
}

// ---------------------------------------------------------------- determinism

/// Poses, rewards and sonar readings (as bits) of `steps` pseudo-random steps from seed 9.
fn run_bits(scene: &Scene, steps: usize) -> Vec<u64> {
    let mut task = WheelsTask::new(
        scene.clone(),
        WheelsTaskConfig {
            step_duration: 0.25,
            ..WheelsTaskConfig::default()
        },
    )
    .unwrap();
    task.reset(9).unwrap();
    let mut rng = Rng::new(3);
    let mut bits = Vec::new();
    for _ in 0..steps {
        let t = task.step(rng.below(9)).unwrap();
        let p = task.pose();
        bits.extend([
            p.x.to_bits(),
            p.y.to_bits(),
            p.theta.to_bits(),
            t.reward.to_bits(),
        ]);
        bits.extend(task.sonar().map(f64::to_bits));
        bits.push(u64::from(t.collision));
    }
    bits
}

#[test]
fn runs_with_movers_are_bit_identical_by_seed() {
    let options = GenerateOptions {
        kind: SceneKind::Scatter,
        width: 6.0,
        height: 6.0,
        density: 0.2,
        seed: 4,
        movers: 6,
        ..GenerateOptions::default()
    };
    let scene = generate(&options).unwrap();
    assert_eq!(scene.movers().len(), 6);
    assert_eq!(scene, generate(&options).unwrap());
    let a = run_bits(&scene, 400);
    assert_eq!(a, run_bits(&scene, 400));
    // The movers matter: the same layout without them drives differently.
    let mut parts = scene.to_parts();
    parts.movers.clear();
    let still = Scene::new(parts, "no movers").unwrap();
    assert_ne!(a, run_bits(&still, 400));
}

#[test]
fn generated_movers_keep_clear_of_start_goal_and_walls_and_leave_the_layout_alone() {
    for kind in SceneKind::ALL {
        let options = GenerateOptions {
            kind,
            width: 10.0,
            height: 8.0,
            density: 0.5,
            seed: 11,
            movers: 5,
            mover_speed: 0.3,
            ..GenerateOptions::default()
        };
        let scene = generate(&options).unwrap();
        let plain = generate(&GenerateOptions {
            movers: 0,
            ..options.clone()
        })
        .unwrap();
        assert_eq!(scene.obstacles(), plain.obstacles(), "{kind}");
        assert_eq!(scene.movers().len(), 5);
        let colliders = scene.colliders();
        let ends = [scene.start_pose().position(), scene.goal_position()];
        for m in scene.movers() {
            assert_eq!(m.speed, 0.3);
            let reach = m.bounding_radius();
            // Sampled over a period: never near the start or goal, never in a wall.
            for k in 0..=400 {
                let p = m.position_at(m.period() * k as f64 / 400.0);
                for e in ends {
                    assert!((p[0] - e[0]).hypot(p[1] - e[1]) >= reach + 0.6 - 1e-9);
                }
                for o in &colliders {
                    assert!(
                        common::distance_to_rect(p, o) >= reach - 1e-9,
                        "{kind} {p:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn bad_generator_mover_options_name_the_option() {
    let base = GenerateOptions::default();
    for (options, name) in [
        (
            GenerateOptions {
                movers: MAX_MOVERS + 1,
                ..base.clone()
            },
            "movers",
        ),
        (
            GenerateOptions {
                movers: 1,
                mover_speed: 0.0,
                ..base.clone()
            },
            "mover_speed",
        ),
        (
            GenerateOptions {
                movers: 1,
                mover_speed: f64::NAN,
                ..base.clone()
            },
            "mover_speed",
        ),
        (
            GenerateOptions {
                movers: 1,
                mover_speed: MAX_MOVER_SPEED * 1.01,
                ..base.clone()
            },
            "mover_speed",
        ),
    ] {
        match generate(&options) {
            Err(SimError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{options:?}: {other:?}"),
        }
    }
    // More movers than a tiny cluttered area has room for: a clear error, not a hang.
    let crowded = GenerateOptions {
        width: 2.0,
        height: 2.0,
        movers: 3,
        ..base
    };
    match generate(&crowded) {
        Err(SimError::InvalidParameter { name, expected, .. }) => {
            assert_eq!(name, "movers");
            assert!(expected.contains("fewer movers"), "{expected}");
        }
        other => panic!("{other:?}"),
    }
}

// ---------------------------------------------------------------- fuzzing

/// A number, mostly in `[lo, hi)`, sometimes one no field accepts or one at a limit.
fn number(lo: f64, hi: f64) -> impl proptest::strategy::Strategy<Value = f64> {
    use proptest::prelude::*;
    prop_oneof![
        10 => lo..hi,
        1 => proptest::sample::select(vec![
            f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0, 0.0, 1e-7, 2.4, 2.5, 1e6, 1e300,
        ]),
    ]
}

fn mover() -> impl proptest::strategy::Strategy<Value = Mover> {
    use proptest::prelude::*;
    let shape = prop_oneof![
        number(0.0, 0.5).prop_map(|radius| MoverShape::Disk { radius }),
        (number(0.0, 0.8), number(0.0, 0.8), number(-90.0, 90.0)).prop_map(|(w, h, a)| {
            MoverShape::Box {
                size: [w, h],
                angle_deg: a,
            }
        }),
    ];
    let waypoint = (number(0.0, 4.0), number(0.0, 4.0)).prop_map(|(x, y)| [x, y]);
    (
        shape,
        prop::collection::vec(waypoint, 1..5),
        number(0.0, 2.4),
        any::<bool>(),
        number(0.0, 20.0),
    )
        .prop_map(|(shape, waypoints, speed, bounce, phase)| Mover {
            shape,
            waypoints,
            speed,
            mode: if bounce {
                MoverMode::Bounce
            } else {
                MoverMode::Loop
            },
            phase,
        })
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: 1500,
        failure_persistence: None,
        ..proptest::prelude::ProptestConfig::default()
    })]

    /// Whatever the movers, a scene is valid or a field error naming a mover, and a valid
    /// one simulates without a panic: finite poses, readings in [0, 1], movers in the area.
    #[test]
    fn random_movers_are_valid_or_a_named_error_and_simulate(
        movers in proptest::collection::vec(mover(), 1..4),
        wheels in proptest::collection::vec((-13.0f64..13.0, -13.0f64..13.0), 10),
    ) {
        let mut parts = Scene::builtin("maze4x4").unwrap().into_parts();
        parts.movers = movers;
        let scene = match Scene::new(parts, "fuzz") {
            Ok(scene) => scene,
            Err(SimError::InvalidField { field, .. }) => {
                proptest::prop_assert!(field.starts_with("movers["), "{}", field);
                return Ok(());
            }
            Err(e) => panic!("untyped error {e:?}"),
        };
        proptest::prop_assert_eq!(&Scene::from_toml_str(&scene.to_toml(), "again").unwrap(), &scene);
        let mut world = World::new(&scene, &PhysicsConfig::default()).unwrap();
        let mut readings = [0.0; 16];
        for (l, r) in wheels {
            world.step(WheelSpeeds::new(l, r));
            let p = world.pose();
            proptest::prop_assert!(p.x.is_finite() && p.y.is_finite() && p.theta.is_finite());
            world.sonar(&mut readings);
            proptest::prop_assert!(readings.iter().all(|r| (0.0..=1.0).contains(r)));
            for q in world.mover_positions() {
                proptest::prop_assert!((-1e-4..=4.0 + 1e-4).contains(&q[0]));
                proptest::prop_assert!((-1e-4..=4.0 + 1e-4).contains(&q[1]));
            }
        }
    }
}

#[test]
fn the_indexed_sonar_of_a_dense_scene_reads_what_a_scan_reads_bit_for_bit() {
    use ibsr_sim::sonar::{ring_readings, ring_readings_with_incidence};
    let scene = generate(&GenerateOptions {
        kind: SceneKind::Scatter,
        width: 20.0,
        height: 20.0,
        density: 0.5,
        seed: 42,
        ..GenerateOptions::default()
    })
    .unwrap();
    let mut rng = Rng::new(1);
    let (mut indexed, mut scanned) = ([0.0; 16], [0.0; 16]);
    let (mut inc_indexed, mut inc_scanned) = ([0.0; 16], [0.0; 16]);
    for _ in 0..300 {
        let pose = ibsr_sim::Pose::new(
            0.5 + rng.uniform() * 19.0,
            0.5 + rng.uniform() * 19.0,
            rng.uniform() * 6.3,
        );
        let world = World::with_robot_at(&scene, &PhysicsConfig::default(), pose).unwrap();
        let pose = world.pose(); // in rapier's single precision
        world.sonar(&mut indexed);
        ring_readings(pose, world.targets(), &mut scanned);
        assert_eq!(indexed.map(f64::to_bits), scanned.map(f64::to_bits));
        world.sonar_with_incidence(&mut indexed, &mut inc_indexed);
        ring_readings_with_incidence(pose, world.targets(), &mut scanned, &mut inc_scanned);
        assert_eq!(inc_indexed.map(f64::to_bits), inc_scanned.map(f64::to_bits));
    }
}
