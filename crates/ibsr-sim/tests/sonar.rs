//! Sonar readings against analytic geometry and a brute-force reference.

mod common;

use ibsr_sim::rapier2d::math::{Pose as RPose, Vector};
use ibsr_sim::rapier2d::parry::query::{Ray, RayCast};
use ibsr_sim::rapier2d::parry::shape::Cuboid;
use ibsr_sim::sonar::{SonarTarget, cone_reading, count_within};
use ibsr_sim::{Obstacle, PhysicsConfig, Pose, SonarNoise, World};
use proptest::prelude::*;

/// Tolerance on readings (m): single-precision parry queries.
const TOL: f64 = 1e-4;
const HALF: f64 = 15.0 * std::f64::consts::PI / 180.0;

/// The sonar poses from docs/design.md §4, written here independently of the crate's table.
const MOUNTS: [(f64, f64, f64); 16] = [
    (0.069, 0.136, 90.0),
    (0.114, 0.119, 50.0),
    (0.148, 0.078, 30.0),
    (0.166, 0.027, 10.0),
    (0.166, -0.027, -10.0),
    (0.148, -0.078, -30.0),
    (0.114, -0.119, -50.0),
    (0.069, -0.136, -90.0),
    (-0.157, -0.136, -90.0),
    (-0.203, -0.119, -130.0),
    (-0.237, -0.078, -150.0),
    (-0.255, -0.027, -170.0),
    (-0.255, 0.027, 170.0),
    (-0.237, 0.078, 150.0),
    (-0.203, 0.119, 130.0),
    (-0.157, 0.136, 90.0),
];

fn readings(obstacles: Vec<Obstacle>, pose: Pose) -> [f64; 16] {
    let scene = common::open_scene(8.0, obstacles, (pose.x, pose.y, pose.theta.to_degrees()));
    let world = World::with_robot_at(&scene, &PhysicsConfig::default(), pose).unwrap();
    let mut out = [0.0; 16];
    world.sonar(&mut out);
    out
}

/// Sensor `i`'s apex and axis (rad) in the world for a robot at `pose`.
fn sensor(pose: Pose, i: usize) -> ([f64; 2], f64) {
    let (x, y, deg) = MOUNTS[i];
    let (s, c) = pose.theta.sin_cos();
    (
        [pose.x + c * x - s * y, pose.y + s * x + c * y],
        pose.theta + deg.to_radians(),
    )
}

#[test]
fn a_wall_ahead_reads_its_perpendicular_or_edge_distance() {
    // Wall face at x = 2.95, spanning y in [0, 4].
    let wall = Obstacle::axis_aligned([3.0, 2.0], [0.1, 4.0]);
    for &heading_deg in &[0.0f64, 20.0, -8.0] {
        let pose = Pose::new(2.0, 2.0, heading_deg.to_radians());
        let r = readings(vec![wall], pose);
        for (i, &reading) in r.iter().enumerate() {
            let (apex, axis) = sensor(pose, i);
            let gap = 2.95 - apex[0];
            // Angle between the cone's axis and the wall normal (+x): if the normal lies in
            // the cone, the perpendicular distance; otherwise the nearer edge ray's hit.
            let off = axis.sin().atan2(axis.cos()).abs();
            let expected = if off <= HALF {
                gap
            } else if off - HALF < std::f64::consts::FRAC_PI_2 {
                gap / (off - HALF).cos()
            } else {
                f64::INFINITY
            };
            let expected = expected.min(1.0);
            assert!(
                (reading - expected).abs() < TOL,
                "heading {heading_deg}, sensor {i}: {reading} vs {expected}"
            );
        }
        assert!(r[3] < 1.0 && r[4] < 1.0, "the front sensors see the wall");
        assert!(
            r[8..].iter().all(|&x| x == 1.0),
            "the rear ring sees nothing"
        );
    }
}

#[test]
fn an_obstacle_at_the_cone_edge_is_seen_only_inside() {
    // A small box whose nearest corner sits just inside / just outside sensor 3's left edge.
    let pose = Pose::new(2.0, 2.0, 0.0);
    let (apex, axis) = sensor(pose, 3);
    for &(delta_deg, seen) in &[(-0.5f64, true), (0.5, false)] {
        let ang = axis + HALF + delta_deg.to_radians();
        let d = 0.6;
        // The box's bottom-right corner at distance d along `ang`, the box extending up-left,
        // away from the cone.
        let corner = [apex[0] + d * ang.cos(), apex[1] + d * ang.sin()];
        let b = Obstacle::axis_aligned([corner[0] - 0.05, corner[1] + 0.05], [0.1, 0.1]);
        let r = readings(vec![b], pose);
        if seen {
            assert!(r[3] < d + 0.01, "inside the edge: {}", r[3]);
            assert!(r[3] > d - 0.05);
        } else {
            assert_eq!(r[3], 1.0, "outside the edge");
        }
    }
}

#[test]
fn a_thin_post_between_the_rays_of_a_fan_is_still_seen() {
    let pose = Pose::new(2.0, 2.0, 0.0);
    let (apex, axis) = sensor(pose, 3);
    let ang = axis + 4.0f64.to_radians();
    let d = 0.7;
    let post = Obstacle::axis_aligned(
        [apex[0] + d * ang.cos(), apex[1] + d * ang.sin()],
        [0.01, 0.01],
    );
    // A five-ray fan over the cone (every 7.5°) misses the post entirely...
    let (pp, ps) = (
        RPose::new(
            Vector::new(post.center[0] as f32, post.center[1] as f32),
            0.0,
        ),
        Cuboid::new(Vector::new(0.005, 0.005)),
    );
    for k in -2..=2 {
        let a = axis + f64::from(k) * 7.5f64.to_radians();
        let ray = Ray::new(
            Vector::new(apex[0] as f32, apex[1] as f32),
            Vector::new(a.cos() as f32, a.sin() as f32),
        );
        assert!(
            ps.cast_ray(&pp, &ray, 1.0, true).is_none(),
            "fan ray {k} hit"
        );
    }
    // ...but the cone reads the distance to its nearest point.
    let r = readings(vec![post], pose);
    assert!((r[3] - (d - 0.005)).abs() < 0.002, "{}", r[3]);
}

#[test]
fn nothing_in_range_reads_the_range_and_the_own_body_is_ignored() {
    // Some apexes of the rear ring lie inside the robot's own body box (it reaches 0.30 m
    // behind the axle): were the body a target they would read 0.
    let far = Obstacle::axis_aligned([7.5, 7.5], [0.2, 0.2]);
    for &theta in &[0.0, 1.0, -2.5] {
        let r = readings(vec![far], Pose::new(2.0, 2.0, theta));
        assert_eq!(r, [1.0; 16]);
    }
}

#[test]
fn safe_distance_counts() {
    assert_eq!(count_within(&[0.1, 0.3, 0.19, 1.0], 0.2), 2);
    assert_eq!(count_within(&[0.2, 1.0], 0.2), 0);
}

#[test]
fn noise_is_seeded_bounded_and_off_by_default() {
    let clean = [0.5; 16];
    let mut a = clean;
    SonarNoise::default().apply(&mut a, 1.0, &mut ibsr_core::Rng::new(1));
    assert_eq!(a, clean);
    let noise = SonarNoise {
        range_std: 0.05,
        dropout: 0.2,
        ..SonarNoise::default()
    };
    noise.validate().unwrap();
    let (mut a, mut b) = (clean, clean);
    noise.apply(&mut a, 1.0, &mut ibsr_core::Rng::new(7));
    noise.apply(&mut b, 1.0, &mut ibsr_core::Rng::new(7));
    assert_eq!(a, b);
    assert!(a.iter().all(|&x| (0.0..=1.0).contains(&x)));
    assert!(a.iter().any(|&x| x != 0.5));
    // Over many draws the dropout rate and the noise spread match their parameters.
    let mut rng = ibsr_core::Rng::new(3);
    let (mut drops, mut sum2, mut n) = (0usize, 0.0, 0usize);
    for _ in 0..2000 {
        let mut r = clean;
        noise.apply(&mut r, 1.0, &mut rng);
        for x in r {
            if x == 1.0 {
                drops += 1;
            } else {
                sum2 += (x - 0.5) * (x - 0.5);
                n += 1;
            }
        }
    }
    let rate = drops as f64 / 32000.0;
    assert!((rate - 0.2).abs() < 0.01, "dropout rate {rate}");
    let std = (sum2 / n as f64).sqrt();
    assert!((std - 0.05).abs() < 0.003, "noise std {std}");
    assert!(
        SonarNoise {
            range_std: -1.0,
            dropout: 0.0,
            ..SonarNoise::default()
        }
        .validate()
        .is_err()
    );
    assert!(
        SonarNoise {
            range_std: 0.0,
            dropout: 1.5,
            ..SonarNoise::default()
        }
        .validate()
        .is_err()
    );
}

/// Brute force: the nearest of dense samples of the box boundary that lie in the cone of
/// half-angle `half` and within the range.
fn brute_force(apex: [f64; 2], axis: f64, half: f64, o: &Obstacle) -> f64 {
    let c = o.corners();
    let mut best = 1.0f64;
    let n = 4000;
    for k in 0..4 {
        let (a, b) = (c[k], c[(k + 1) % 4]);
        for j in 0..=n {
            let t = j as f64 / n as f64;
            let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
            let (dx, dy) = (p[0] - apex[0], p[1] - apex[1]);
            let d = dx.hypot(dy);
            let off = (dy.atan2(dx) - axis)
                .sin()
                .atan2((dy.atan2(dx) - axis).cos());
            if off.abs() <= half && d < best {
                best = d;
            }
        }
    }
    best
}

/// The distance from `apex` to the nearest of `brute_force`'s boundary samples of `o`.
fn nearest_sample(apex: [f64; 2], o: &Obstacle) -> f64 {
    brute_force(apex, 0.0, std::f64::consts::PI, o).min(
        o.corners()
            .iter()
            .map(|c| (c[0] - apex[0]).hypot(c[1] - apex[1]))
            .fold(f64::INFINITY, f64::min),
    )
}

/// Regression (a case proptest found during mutation testing, on the unmutated code): the
/// apex lies 0.03 mm outside a face of the box and the cone looks into the box, so both edge
/// rays enter it at once: the reading is the rays' entry distance (well below 0.1 mm), which
/// the boundary samples could not bound from below.
#[test]
fn an_apex_just_outside_a_face_the_cone_faces_reads_almost_zero() {
    let o = Obstacle {
        center: [-0.11812994603879308, -0.264187802511459],
        size: [0.3792935771498048, 0.5490282880314469],
        angle_deg: 16.861311053126013,
    };
    assert!(!o.contains([0.0, 0.0]));
    let target = SonarTarget::new(&o);
    let exact = cone_reading([0.0, 0.0], 3.0398462789745473, HALF, 1.0, &[target]);
    // The apex's distance from the face (x' = half width in the box's frame), in f64.
    let (s, c) = o.angle_deg.to_radians().sin_cos();
    let (dx, dy) = (0.0 - o.center[0], 0.0 - o.center[1]);
    let gap = (c * dx + s * dy) - o.size[0] / 2.0;
    assert!(gap > 0.0 && gap < 1e-4, "{gap}");
    // Each edge ray meets the face within gap / cos(38°) (the cone spans 8°–38° off the
    // inward normal); single precision moves the face by at most ~1e-7 m.
    assert!(
        exact < gap / 38f64.to_radians().cos() + 1e-6,
        "{exact} vs gap {gap}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    #[test]
    fn cone_reading_matches_brute_force_over_random_boxes(
        cx in -1.2f64..1.2, cy in -1.2f64..1.2,
        w in 0.01f64..0.6, h in 0.01f64..0.6,
        angle in -180.0f64..180.0,
        axis in -3.1f64..3.1,
    ) {
        let o = Obstacle { center: [cx, cy], size: [w, h], angle_deg: angle };
        prop_assume!(!o.contains([0.0, 0.0]));
        // The sampled bound below needs the boundary samples (≤ 0.15 mm apart) to be dense
        // beside the box's distance from the apex: an apex 0.03 mm from a face the cone looks
        // into reads 0.03 mm, while the samples near the foot of the perpendicular all lie
        // outside the cone (see the pinned case below).
        prop_assume!(nearest_sample([0.0, 0.0], &o) > 2e-3);
        let target = SonarTarget::new(&o);
        let exact = cone_reading([0.0, 0.0], axis, HALF, 1.0, std::slice::from_ref(&target));
        // Sampling can only miss the true minimum, so it bounds the exact reading from
        // above; a slightly wider cone's samples (spacing ≤ 0.15 mm) bound it from below.
        let upper = brute_force([0.0, 0.0], axis, HALF, &o);
        let lower = brute_force([0.0, 0.0], axis, HALF + 0.2f64.to_radians(), &o);
        prop_assert!(exact <= upper + TOL, "exact {exact} > brute force {upper}");
        prop_assert!(exact >= lower - 5e-3 * lower.max(0.01) - TOL, "exact {exact} < wide brute force {lower}");
    }
}

/// Many colliders (as a ROS map gives) take the ring's pre-selection path: it must read
/// exactly what every cone reads over all colliders.
#[test]
fn preselection_in_cluttered_scenes_changes_no_reading() {
    let mut rng = ibsr_core::Rng::new(11);
    let mut obstacles = Vec::new();
    while obstacles.len() < 300 {
        let o = Obstacle {
            center: [rng.uniform() * 8.0, rng.uniform() * 8.0],
            size: [0.05 + rng.uniform() * 0.3, 0.05 + rng.uniform() * 0.3],
            angle_deg: rng.uniform() * 180.0,
        };
        if (o.center[0] - 4.0).hypot(o.center[1] - 4.0) > 0.6 {
            obstacles.push(o);
        }
    }
    let targets: Vec<SonarTarget> = obstacles.iter().map(SonarTarget::new).collect();
    for k in 0..20 {
        let pose = Pose::new(4.0 + 0.01 * f64::from(k), 4.0, 0.3 * f64::from(k));
        let r = readings(obstacles.clone(), pose);
        for (i, &reading) in r.iter().enumerate() {
            let (apex, axis) = sensor(pose, i);
            let all = cone_reading(apex, axis, HALF, 1.0, &targets);
            // (1e-5: this test computes the apexes itself, in f64, as the crate does in f64
            // from its own table; single-precision ray casts amplify last-bit differences.)
            assert!(
                (reading - all).abs() < 1e-5,
                "pose {k}, sensor {i}: {reading} vs {all}"
            );
        }
        assert!(r.iter().any(|&x| x < 1.0), "the clutter is visible");
    }
}

/// The ring computes the pose's rotation and the cones' half-angle cosine once per ring and
/// the cone directions only when an obstacle needs them: the readings must be bit-identical
/// to each cone computed on its own from the crate's mount table.
#[test]
fn ring_readings_are_bit_identical_to_cones_computed_one_by_one() {
    use ibsr_sim::robot::{SONAR_APERTURE, SONAR_MOUNTS, SONAR_RANGE};
    let maze = ibsr_sim::Scene::builtin("maze4x4").unwrap();
    let mut rng = ibsr_core::Rng::new(5);
    for _ in 0..300 {
        let pose = Pose::new(
            0.3 + 3.4 * rng.uniform(),
            0.3 + 3.4 * rng.uniform(),
            (rng.uniform() - 0.5) * 20.0,
        );
        let world = World::with_robot_at(&maze, &PhysicsConfig::default(), pose).unwrap();
        let mut ring = [0.0; 16];
        world.sonar(&mut ring);
        let pose = world.pose(); // as rapier holds it (single precision)
        for (reading, m) in ring.iter().zip(SONAR_MOUNTS.iter()) {
            let alone = cone_reading(
                pose.transform_point([m.x, m.y]),
                pose.theta + m.angle,
                SONAR_APERTURE / 2.0,
                SONAR_RANGE,
                world.targets(),
            );
            assert_eq!(reading.to_bits(), alone.to_bits(), "{pose:?}");
        }
    }
}

#[test]
fn an_obstacle_just_inside_the_farthest_sonars_range_is_seen_among_many() {
    // More than 32 colliders: the ring pre-selects those within reach of its centre. The
    // farthest sonar from the centre (rear, (-0.255, 0.027), axis 170°) sees a 0.2 mm box
    // placed on the line from the centre through that sonar, 0.5 mm inside the sonar's
    // range: its reading is the analytic distance, not the range.
    let pose = Pose::new(4.0, 4.0, 0.0);
    let (apex, _) = sensor(pose, 12);
    let (mx, my, _) = MOUNTS[12];
    let offset = mx.hypot(my);
    let dir = [mx / offset, my / offset];
    let d = offset + 1.0 - 5e-4;
    let post = Obstacle::axis_aligned([4.0 + d * dir[0], 4.0 + d * dir[1]], [2e-4, 2e-4]);
    let mut obstacles: Vec<Obstacle> = (0..33)
        .map(|i| Obstacle::axis_aligned([7.5, 0.3 + 0.2 * i as f64], [0.05, 0.05]))
        .collect();
    obstacles.push(post);
    let r = readings(obstacles, pose);
    let expected = common::distance_to_rect(apex, &post);
    assert!(expected < 1.0 - 4e-4, "{expected}");
    assert!((r[12] - expected).abs() < TOL, "{} vs {expected}", r[12]);
}

#[test]
fn contact_is_measured_against_each_walls_own_geometry() {
    // The body's front face is 0.2105 m ahead of the axle (docs/design.md §4): a wall 3 mm
    // beyond it is touching (within 5 mm), one 20 mm beyond is not.
    let pose = Pose::new(4.0, 4.0, 0.0);
    for (gap, touching) in [(0.003, true), (0.02, false)] {
        let wall = Obstacle::axis_aligned([4.0 + 0.2105 + gap + 0.05, 4.0], [0.1, 2.0]);
        let scene = common::open_scene(8.0, vec![wall], (4.0, 4.0, 0.0));
        let world = World::with_robot_at(&scene, &PhysicsConfig::default(), pose).unwrap();
        assert_eq!(world.in_contact(), touching, "gap {gap}");
    }
}

#[test]
fn noise_is_active_exactly_when_a_parameter_is_positive() {
    let noise = |range_std, dropout| SonarNoise {
        range_std,
        dropout,
        ..SonarNoise::default()
    };
    assert!(!noise(0.0, 0.0).is_active());
    assert!(noise(0.1, 0.0).is_active());
    assert!(noise(0.0, 0.1).is_active());
    assert!(noise(0.1, 0.1).is_active());
}

#[test]
fn noise_draws_exactly_the_numbers_of_its_definition() {
    // Written here from the definition: per reading, a dropout draw (if dropout > 0) that
    // reads the range when below `dropout`, else (if range_std > 0) a normal deviate, which
    // an echo (a reading below the range) gets as `r + std·N(0, 1)` clamped to [0, range]
    // and a reading at the range ignores; nothing is drawn for a parameter that is 0.
    let reference = |noise: &SonarNoise, readings: &mut [f64], rng: &mut ibsr_core::Rng| {
        for r in readings.iter_mut() {
            if noise.dropout > 0.0 && rng.uniform() < noise.dropout {
                *r = 1.0;
            } else if noise.range_std > 0.0 {
                let deviate = rng.normal();
                if *r < 1.0 {
                    *r = (*r + noise.range_std * deviate).clamp(0.0, 1.0);
                }
            }
        }
    };
    // Every fourth reading at the range (no echo).
    let clean: [f64; 16] = std::array::from_fn(|i| if i % 4 == 3 { 1.0 } else { 0.05 * i as f64 });
    for (range_std, dropout) in [(0.05, 0.0), (0.0, 0.5), (0.05, 0.3)] {
        let noise = SonarNoise {
            range_std,
            dropout,
            ..SonarNoise::default()
        };
        for seed in 0..20 {
            let (mut got, mut want) = (clean, clean);
            let mut rng = ibsr_core::Rng::new(seed);
            let mut twin = rng.clone();
            noise.apply(&mut got, 1.0, &mut rng);
            reference(&noise, &mut want, &mut twin);
            assert_eq!(got, want, "{noise:?}, seed {seed}");
            assert_eq!(rng, twin, "the same numbers were drawn");
        }
    }
    // Range noise never moves a reading at the range (no phantom echo just short of it),
    // and moves echoes.
    let noisy = SonarNoise {
        range_std: 0.2,
        ..SonarNoise::default()
    };
    let mut rng = ibsr_core::Rng::new(5);
    for _ in 0..1000 {
        let mut pair = [1.0, 0.5];
        noisy.apply(&mut pair, 1.0, &mut rng);
        assert_eq!(pair[0], 1.0);
        assert_ne!(pair[1], 0.5);
    }
    // A dropout probability equal to the drawn number does not drop: the test is `u < p`.
    let mut rng = ibsr_core::Rng::new(11);
    let u = rng.clone().uniform();
    let mut one = [0.25];
    SonarNoise {
        range_std: 0.0,
        dropout: u,
        ..SonarNoise::default()
    }
    .apply(&mut one, 1.0, &mut rng);
    assert_eq!(one, [0.25]);
}

/// The reading of a cone of apex `a`, axis `axis` and half-angle `HALF` of the disk of centre
/// `c` and radius `r`, by brute force: the nearest intersection of a fine fan of rays across
/// the cone with the circle (each ray solved in closed form), capped at the range 1 m. The
/// distance along the fan is smooth, so the fan's minimum is within 1e-6 m of the exact one.
fn disk_reading_brute_force(a: [f64; 2], axis: f64, c: [f64; 2], r: f64) -> f64 {
    let n = 20_000;
    let (fx, fy) = (a[0] - c[0], a[1] - c[1]);
    let mut best = 1.0f64;
    for k in 0..=n {
        let phi = axis - HALF + 2.0 * HALF * k as f64 / n as f64;
        let (s, co) = phi.sin_cos();
        // |a + t·d − c|² = r² with |d| = 1: t² + 2 (f·d) t + |f|² − r² = 0.
        let b = fx * co + fy * s;
        let disc = b * b - (fx * fx + fy * fy - r * r);
        if disc >= 0.0 {
            let t = -b - disc.sqrt();
            if t >= 0.0 {
                best = best.min(t);
            }
        }
    }
    best
}

/// The movers' ring functions see a disk mover where it is: every cone's reading equals the
/// brute-force one, with or without angles of incidence, and the movers are seen beside the
/// static targets (a wall out of range changes nothing; one in range still counts).
#[test]
fn ring_readings_with_movers_see_a_disk_where_it_is() {
    use ibsr_sim::sonar::{ring_readings_with_movers, ring_readings_with_movers_and_incidence};
    let (c, r) = ([1.9, 1.1], 0.1);
    let disk = SonarTarget::disk(c, r);
    let far_wall = SonarTarget::new(&Obstacle::axis_aligned([4.0, 1.0], [0.1, 4.0]));
    for pose in [
        Pose::new(1.0, 1.0, 0.0),
        Pose::new(1.2, 1.6, -0.9),
        Pose::new(2.6, 1.0, 2.8),
    ] {
        let mut plain = [0.0; 16];
        ring_readings_with_movers(
            pose,
            std::slice::from_ref(&far_wall),
            std::slice::from_ref(&disk),
            &mut plain,
        );
        let (mut with_angles, mut angles) = ([0.0; 16], [f64::NAN; 16]);
        ring_readings_with_movers_and_incidence(
            pose,
            std::slice::from_ref(&far_wall),
            std::slice::from_ref(&disk),
            &mut with_angles,
            &mut angles,
        );
        let mut seen = 0;
        for i in 0..16 {
            let (apex, axis) = sensor(pose, i);
            let expected = disk_reading_brute_force(apex, axis, c, r);
            assert!(
                (plain[i] - expected).abs() < TOL,
                "{pose:?} sonar {i}: {} vs brute force {expected}",
                plain[i]
            );
            assert_eq!(with_angles[i], plain[i], "{pose:?} sonar {i}");
            assert!((0.0..=std::f64::consts::FRAC_PI_2).contains(&angles[i]));
            if expected < 1.0 {
                seen += 1;
            } else {
                assert_eq!(angles[i], 0.0, "no echo, no incidence");
            }
        }
        assert!(
            seen >= 2,
            "{pose:?}: the disk should be in at least two cones"
        );
    }
    // Facing the disk's centre head on, the front sonars' echo is the disk's nearest point:
    // incidence 0, reading |centre − apex| − r.
    let pose = Pose::new(1.0, 1.1, 0.0);
    let (mut out, mut angles) = ([0.0; 16], [f64::NAN; 16]);
    ring_readings_with_movers_and_incidence(
        pose,
        &[],
        std::slice::from_ref(&disk),
        &mut out,
        &mut angles,
    );
    let (apex, _) = sensor(pose, 3);
    let nearest = (c[0] - apex[0]).hypot(c[1] - apex[1]) - r;
    assert!((out[3] - nearest).abs() < TOL, "{} vs {nearest}", out[3]);
    assert_eq!(angles[3], 0.0);
    // A static wall in range still counts beside the mover: a wall nearer than the disk wins,
    // read at its perpendicular distance (the perpendicular, 10° off sonar 3's axis, lies in
    // its cone).
    let near_wall = SonarTarget::new(&Obstacle::axis_aligned([1.5, 1.1], [0.05, 2.0]));
    let mut both = [0.0; 16];
    ring_readings_with_movers(pose, &[near_wall], &[disk], &mut both);
    assert!(
        (both[3] - (1.5 - 0.025 - apex[0])).abs() < TOL,
        "{}",
        both[3]
    );
    assert!(both[3] < out[3]);
}
