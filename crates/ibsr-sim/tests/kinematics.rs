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
