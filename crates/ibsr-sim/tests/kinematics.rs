//! Constant wheel speeds through the real rapier physics trace the analytic line / arc.

mod common;

use ibsr_sim::robot::{WHEEL_BASE, WHEEL_RADIUS, integrate};
use ibsr_sim::{PhysicsConfig, Pose, WheelSpeeds, World};

/// Position tolerance (m) over the whole trajectory: single-precision rapier positions.
const TOL: f64 = 1e-3;

fn open_world(start: Pose, dt: f64) -> World {
    let scene = common::open_scene(40.0, vec![], (20.0, 20.0, 0.0));
    World::with_robot_at(
        &scene,
        &PhysicsConfig {
            dt,
            ..PhysicsConfig::default()
        },
        start,
    )
    .unwrap()
}

#[test]
fn equal_wheel_speeds_trace_a_straight_line() {
    let start = Pose::new(20.0, 20.0, 0.3);
    let mut world = open_world(start, 0.05);
    let w = 4.0;
    let v = WHEEL_RADIUS * w; // r (ω + ω) / 2
    for k in 1..=100 {
        world.step(WheelSpeeds::new(w, w));
        let t = k as f64 * 0.05;
        let p = world.pose();
        let (ex, ey) = (20.0 + v * t * 0.3f64.cos(), 20.0 + v * t * 0.3f64.sin());
        assert!(
            (p.x - ex).hypot(p.y - ey) < TOL,
            "step {k}: {p:?} vs ({ex}, {ey})"
        );
        assert!((p.theta - 0.3).abs() < 1e-5);
    }
}

#[test]
fn unequal_wheel_speeds_trace_the_analytic_circle() {
    for &(wl, wr, dt) in &[
        (2.0, 4.0, 0.05),
        (5.0, -1.0, 0.05),
        (1.0, 6.0, 0.2),
        (-3.0, 3.0, 0.05),
    ] {
        let start = Pose::new(20.0, 20.0, -0.7);
        let mut world = open_world(start, dt);
        // Radius of the circle traced by the rotation centre, and its centre (to the left
        // of the heading for a positive radius).
        let radius = WHEEL_BASE * (wr + wl) / (2.0 * (wr - wl));
        let omega = WHEEL_RADIUS * (wr - wl) / WHEEL_BASE;
        let centre = (
            start.x - radius * start.theta.sin(),
            start.y + radius * start.theta.cos(),
        );
        for k in 1..=(4.0 / dt) as usize {
            world.step(WheelSpeeds::new(wl, wr));
            let t = k as f64 * dt;
            let p = world.pose();
            let theta = start.theta + omega * t;
            let expected = (
                centre.0 + radius * theta.sin(),
                centre.1 - radius * theta.cos(),
            );
            assert!(
                (p.x - expected.0).hypot(p.y - expected.1) < TOL,
                "wheels ({wl}, {wr}), t = {t}: {p:?} vs {expected:?}"
            );
            assert!(
                ibsr_sim::pose::wrap_angle(p.theta - theta).abs() < 1e-4,
                "wheels ({wl}, {wr}) heading at t = {t}: {} vs {theta}",
                p.theta
            );
            // The radius is the closed form W(ω_r + ω_l) / (2(ω_r − ω_l)).
            let r = (p.x - centre.0).hypot(p.y - centre.1);
            assert!((r - radius.abs()).abs() < TOL);
        }
    }
}

#[test]
fn integrate_matches_the_physics_in_free_space() {
    let start = Pose::new(20.0, 20.0, 1.0);
    let mut world = open_world(start, 0.05);
    let wheels = WheelSpeeds::new(3.0, 2.0);
    for _ in 0..20 {
        world.step(wheels);
    }
    let predicted = integrate(start, wheels, 1.0);
    let p = world.pose();
    assert!((p.x - predicted.x).hypot(p.y - predicted.y) < TOL);
}

#[test]
fn wheel_speeds_are_clipped_to_the_pioneer_limit() {
    let start = Pose::new(20.0, 20.0, 0.0);
    let mut world = open_world(start, 0.05);
    for _ in 0..20 {
        world.step(WheelSpeeds::new(100.0, 100.0));
    }
    let expected = 20.0 + WHEEL_RADIUS * 12.3 * 1.0;
    assert!((world.pose().x - expected).abs() < TOL);
    assert_eq!(world.wheels(), WheelSpeeds::new(12.3, 12.3));
    // NaN commands stop the robot instead of poisoning the simulation.
    world.step(WheelSpeeds::new(f64::NAN, 1.0));
    assert_eq!(world.wheels().left, 0.0);
    assert!(world.pose().x.is_finite());
}

/// Regression: rapier caps a body's rotation at π/4 per physics step, so with sub-steps that
/// the configuration allows (up to 1 s) a fast turn was silently cut (heading 0.78 rad instead
/// of 1.45 after one 0.2 s sub-step at full spin) or even reversed (the tan correction wrapped
/// past π/2). Every allowed sub-step must follow the analytic arc.
#[test]
fn issue_fast_turns_with_long_sub_steps_lost_their_heading() {
    for &(wl, wr) in &[(-12.3, 12.3), (12.3, -12.3), (2.0, 12.3), (-3.0, 3.0)] {
        for &dt in &[0.2, 0.25, 0.5, 1.0] {
            for &iterations in &[1, 4] {
                let start = Pose::new(20.0, 20.0, 0.4);
                let scene = common::open_scene(40.0, vec![], (20.0, 20.0, 0.0));
                let config = PhysicsConfig {
                    dt,
                    solver_iterations: iterations,
                };
                let mut world = World::with_robot_at(&scene, &config, start).unwrap();
                let wheels = WheelSpeeds::new(wl, wr);
                let mut expected = start;
                for k in 1..=(2.0 / dt) as usize {
                    world.step(wheels);
                    expected = integrate(expected, wheels, dt);
                    let p = world.pose();
                    let what = format!("wheels ({wl}, {wr}), dt {dt}, {iterations} its, step {k}");
                    assert!(
                        ibsr_sim::pose::wrap_angle(p.theta - expected.theta).abs() < 1e-3,
                        "{what}: heading {} vs {}",
                        p.theta,
                        expected.theta
                    );
                    assert!(
                        (p.x - expected.x).hypot(p.y - expected.y) < 2.0 * TOL,
                        "{what}: {p:?} vs {expected:?}"
                    );
                }
                assert!((world.time() - 2.0).abs() < 1e-9);
            }
        }
    }
}
