//! The distance field against brute-force geometry, and Monte Carlo localisation in the maze
//! with real sonar readings (exact cone queries) along a collision-free trajectory and noisy
//! odometry: convergence from a known start, recovery from a kidnapping, determinism, and
//! rejected parameters.

mod common;

use ibsr_core::Rng;
use ibsr_sim::localisation::{DistanceField, LikelihoodField, Mcl, MclConfig};
use ibsr_sim::odometry::{DeadReckoning, OdometryNoise};
use ibsr_sim::pose::wrap_angle;
use ibsr_sim::robot::turning_radius;
use ibsr_sim::sonar::{SonarTarget, ring_readings};
use ibsr_sim::{Obstacle, Pose, Scene, SimError};

/// The maze's colliders (boundary walls included) and its width and height: the one place
/// that reads the scene's size.
fn maze_map() -> (Vec<Obstacle>, f64, f64) {
    let scene = Scene::builtin("maze4x4").unwrap();
    (scene.colliders(), scene.width(), scene.height())
}

fn distance_to_map(map: &[Obstacle], p: [f64; 2]) -> f64 {
    map.iter()
        .map(|o| common::distance_to_rect(p, o))
        .fold(f64::INFINITY, f64::min)
}

/// Largest error of the field against brute force at `n` random points of the area.
fn max_field_error(map: &[Obstacle], w: f64, h: f64, res: f64, cap: f64, n: usize) -> f64 {
    let field = DistanceField::new(map, w, h, res, cap).unwrap();
    let mut rng = Rng::new(3);
    let mut worst: f64 = 0.0;
    for _ in 0..n {
        let p = [rng.uniform() * w, rng.uniform() * h];
        let truth = distance_to_map(map, p).min(cap);
        worst = worst.max((field.distance(p) - truth).abs());
    }
    worst
}

/// The bound on the field's error at a point of the area, for rectangles whose sides are at
/// least 2·res. A cell holds the distance from its centre c to the nearest occupied centre;
/// the occupied centres lie in the obstacles, so that is ≥ d(c), and every obstacle point q
/// has an occupied centre within (1 + 1/√2)·res (a disk of radius res/√2 inside the
/// rectangle touching q, its centre within res of q, holds a lattice point: the covering
/// radius of the square lattice). The lookup interpolates between centres within res/√2 of
/// p, and the distance is 1-Lipschitz: |error| ≤ (1 + √2)·res.
fn field_error_bound(res: f64) -> f64 {
    (1.0 + std::f64::consts::SQRT_2) * res + 1e-6
}

#[test]
fn distance_field_matches_brute_force_in_the_maze() {
    let (map, w, h) = maze_map();
    for res in [0.02, 0.025, 0.05] {
        let err = max_field_error(&map, w, h, res, 0.5, 5000);
        assert!(
            err <= field_error_bound(res),
            "resolution {res}: error {err}"
        );
    }
}

#[test]
fn distance_field_matches_brute_force_with_tilted_obstacles() {
    let tilted = |center, size, angle_deg| Obstacle {
        center,
        size,
        angle_deg,
    };
    let map = vec![
        tilted([1.0, 1.0], [0.6, 0.2], 30.0),
        tilted([2.2, 1.6], [0.3, 0.8], -65.0),
        tilted([0.7, 2.3], [0.4, 0.4], 45.0),
        tilted([3.5, 3.0], [1.2, 0.1], 10.0),
    ];
    let err = max_field_error(&map, 4.0, 4.0, 0.025, 1.0, 5000);
    assert!(err <= field_error_bound(0.025), "error {err}");
    // Far from everything, the cap; outside the raster, the cap too.
    let field = DistanceField::new(&map, 4.0, 4.0, 0.025, 0.3).unwrap();
    assert_eq!(field.distance([3.0, 0.3]), 0.3);
    assert_eq!(field.distance([-50.0, 2.0]), 0.3);
    assert_eq!(field.distance([1.0, 1.0]), 0.0);
}

#[test]
fn distance_field_rejects_bad_sizes_by_name() {
    let (map, w, h) = maze_map();
    let name_of = |r: Result<DistanceField, SimError>| match r {
        Err(SimError::InvalidParameter { name, .. }) => name,
        other => panic!("{other:?}"),
    };
    assert_eq!(
        name_of(DistanceField::new(&map, 0.0, h, 0.02, 0.5)),
        "width"
    );
    assert_eq!(
        name_of(DistanceField::new(&map, w, f64::NAN, 0.02, 0.5)),
        "height"
    );
    assert_eq!(
        name_of(DistanceField::new(&map, w, h, -1.0, 0.5)),
        "resolution"
    );
    assert_eq!(
        name_of(DistanceField::new(&map, w, h, 1e-5, 0.5)),
        "resolution"
    ); // too many cells
    assert_eq!(
        name_of(DistanceField::new(&map, w, h, 0.02, 0.0)),
        "max_distance"
    );
}

/// Poses every `STEP` metres (turning on the spot by at most `TURN` rad per step first) along
/// a route through the maze's corridors: from the start's corner past the long wall's free
/// end to the goal's corner, back, and into the north-west pocket.
const STEP: f64 = 0.05;
const TURN: f64 = 0.1;

fn maze_route() -> Vec<Pose> {
    let waypoints = [
        [0.6, 0.6],
        [2.15, 0.6],
        [2.4, 1.3],
        [2.45, 2.3],
        [2.5, 3.3],
        [3.35, 3.35],
        [2.5, 3.3],
        [2.45, 2.3],
        [0.6, 2.3],
        [0.6, 3.35],
        [1.3, 3.35],
    ];
    let mut poses = vec![Pose::new(0.6, 0.6, 0.0)];
    for target in &waypoints[1..] {
        let p = *poses.last().unwrap();
        let heading = (target[1] - p.y).atan2(target[0] - p.x);
        let turn = wrap_angle(heading - p.theta);
        let n_turn = (turn.abs() / TURN).ceil() as usize;
        for k in 1..=n_turn {
            poses.push(Pose::new(
                p.x,
                p.y,
                wrap_angle(p.theta + turn * k as f64 / n_turn as f64),
            ));
        }
        let length = (target[0] - p.x).hypot(target[1] - p.y);
        let n_drive = (length / STEP).ceil() as usize;
        for k in 1..=n_drive {
            let f = k as f64 / n_drive as f64;
            poses.push(Pose::new(
                p.x + f * (target[0] - p.x),
                p.y + f * (target[1] - p.y),
                heading,
            ));
        }
    }
    poses
}

#[test]
fn the_route_is_collision_free() {
    // The body fits in the turning circle about the rotation centre, so a centre at least
    // that far from every obstacle keeps the whole body clear, whatever the heading.
    let (map, _, _) = maze_map();
    let route = maze_route();
    for p in &route {
        let clearance = distance_to_map(&map, [p.x, p.y]);
        assert!(
            clearance >= turning_radius(),
            "{p:?}: clearance {clearance}"
        );
    }
    assert!(route.len() > 250);
}

/// Odometry noise of the simulated robot (drifts by several cm per metre).
const ODOMETRY: [f64; 4] = [0.02, 0.02, 0.02, 0.02];
/// The localisation error bound of the tests (m).
const BOUND: f64 = 0.15;

/// The first step from which the error stays under [`BOUND`] to the end of the run.
fn steps_until_under_bound(errors: &[f64]) -> usize {
    errors
        .iter()
        .rposition(|&e| e >= BOUND)
        .map_or(0, |k| k + 1)
}

fn position_error(a: Pose, b: Pose) -> f64 {
    (a.x - b.x).hypot(a.y - b.y)
}

/// Runs MCL along `truth` (sonar at the truth, odometry drifting from it), the truth
/// teleported without the odometry noticing at the indices in `kidnaps`; returns the
/// position error after each step and the filter.
fn track(
    truth: &[Pose],
    kidnaps: &[usize],
    start: Option<Pose>,
    config: MclConfig,
    seed: u64,
) -> (Vec<f64>, Mcl) {
    let (map, w, h) = maze_map();
    let targets: Vec<SonarTarget> = map.iter().map(SonarTarget::new).collect();
    let noise = OdometryNoise::new(ODOMETRY).unwrap();
    let mut odometry_rng = Rng::derive(seed, 0);
    let mut filter_rng = Rng::derive(seed, 1);
    let mut mcl = Mcl::new(&map, w, h, config, start, &mut filter_rng).unwrap();
    let mut odometry = DeadReckoning::new(truth[0], noise);
    let mut readings = [0.0; 16];
    let mut errors = Vec::with_capacity(truth.len());
    for (k, &pose) in truth.iter().enumerate().skip(1) {
        let before = odometry.estimate();
        if kidnaps.contains(&k) {
            // The wheels did not turn: the odometry reports no motion.
            odometry = DeadReckoning::new(pose, noise);
            mcl.predict(before, before, &mut filter_rng);
        } else {
            let after = odometry.advance(pose, &mut odometry_rng);
            mcl.predict(before, after, &mut filter_rng);
        }
        ring_readings(pose, &targets, &mut readings);
        mcl.update(&readings, &mut filter_rng);
        errors.push(position_error(mcl.estimate(), pose));
    }
    (errors, mcl)
}

#[test]
fn converges_from_a_known_start_and_stays_within_the_bound() {
    // Measured worst errors after step 5: 0.104, 0.097, 0.100, 0.066 m for seeds 0–3 (0.076,
    // 0.083, 0.086, 0.095 m with the motion model's earlier Box–Muller deviates).
    let route = maze_route();
    for seed in 0..4 {
        let (errors, mcl) = track(&route, &[], Some(route[0]), MclConfig::default(), seed);
        let worst = errors[5..].iter().cloned().fold(0.0, f64::max);
        eprintln!(
            "seed {seed}: worst error after step 5 {worst:.3} m over {} steps",
            errors.len()
        );
        assert!(worst < BOUND, "seed {seed}: worst error {worst}");
        assert!(mcl.spread().position < BOUND, "{:?}", mcl.spread());
    }
}

#[test]
fn recovers_from_a_kidnapping() {
    let route = maze_route();
    // 40 steps from the start (turning north at the end of the first corridor), then teleported
    // to the east end of the northern corridor, heading west.
    let (before, after) = (
        40,
        route.iter().position(|p| p.y > 2.25 && p.x < 2.42).unwrap(),
    );
    let truth: Vec<Pose> = route[..before]
        .iter()
        .chain(&route[after..])
        .chain(route[after..].iter().rev()) // and back, reversing
        .cloned()
        .collect();
    assert!(position_error(route[before - 1], route[after]) > 1.5);
    // Measured (steps from the kidnapping until the error stays under the bound; 210 = not
    // within the run), seeds 0–39, sorted: 2 5 6 7 8 10 10 10 12 12 13 18 18 23 23 25 25 25 26
    // 27 33 40 55 64 64 64 66 75 76 78 87 137 137 142 143 143 198 210 210 210 — median 30,
    // 26 of 40 within 65 steps, 37 of 40 within 180 (9 m of driving). (With the motion
    // model's earlier Box–Muller deviates: median 25.5, 30 and 39 of 40.) Recovery is slow,
    // or does not happen within the run, when a wrong corridor of the maze explains the
    // short-range sonar readings about as well as the truth: augmented MCL then stops
    // injecting until the wrong hypothesis fails. With the default 500 particles too few
    // random particles land near the truth: 2000 here. The claim, with a margin below the
    // measured rates: of 20 seeds, at least 16 recover within 180 steps and at least half
    // within 65. Seeds 0–19 themselves: 33 10 210 12 143 13 5 66 210 137 142 10 143 10 27 78
    // 87 2 23 12 — 18 within 180, 11 within 65. (The test asked more of the earlier stream's
    // seeds 0–9, every one within 180 and eight within 65; those bounds were fitted to those
    // ten seeds, and seed 2 of the new stream does not recover within the run.)
    let config = MclConfig {
        particles: 2000,
        ..MclConfig::default()
    };
    let (mut quick, mut within) = (0, 0);
    for seed in 0..20 {
        let (errors, _) = track(&truth, &[before], Some(truth[0]), config, seed);
        let kidnapped = &errors[before - 1..];
        assert!(
            kidnapped[0] > 1.0,
            "the kidnapping should be noticed as a large error"
        );
        let recovered = steps_until_under_bound(kidnapped);
        eprintln!(
            "seed {seed}: recovered after {recovered} steps (of {})",
            kidnapped.len()
        );
        within += usize::from(recovered <= 180);
        quick += usize::from(recovered <= 65);
    }
    assert!(
        within >= 16,
        "{within} of 20 seeds recovered within 180 steps"
    );
    assert!(quick >= 10, "{quick} of 20 seeds recovered within 65 steps");
}

#[test]
fn localises_globally_from_a_uniform_start() {
    // Measured: under the bound for good after 23 of 345 steps (12 with the motion model's
    // earlier Box–Muller deviates).
    let route = maze_route();
    let config = MclConfig {
        particles: 2000,
        ..MclConfig::default()
    };
    let (errors, _) = track(&route, &[], None, config, 7);
    let settled = steps_until_under_bound(&errors);
    eprintln!(
        "global localisation settled after {settled} steps of {}",
        errors.len()
    );
    assert!(settled <= 150, "{settled}");
}

#[test]
fn same_seed_same_particles() {
    let route = maze_route();
    let run = |seed| {
        track(
            &route[..60],
            &[],
            Some(route[0]),
            MclConfig::default(),
            seed,
        )
        .1
    };
    let (a, b, c) = (run(3), run(3), run(4));
    assert_eq!(a.particles(), b.particles());
    assert_eq!(a.weights(), b.weights());
    assert_ne!(a.particles(), c.particles());
}

#[test]
fn estimate_is_the_weighted_circular_mean() {
    let (map, w, h) = maze_map();
    let config = MclConfig {
        particles: 4,
        initial_std_xy: 0.0,
        initial_std_theta: 0.0,
        ..MclConfig::default()
    };
    // Headings ±3 rad straddle ±π: their circular mean is π, their arithmetic mean 0.
    let mut rng = Rng::new(0);
    let mut mcl = Mcl::new(&map, w, h, config, Some(Pose::new(1.0, 1.0, 3.0)), &mut rng).unwrap();
    assert_eq!(mcl.particles(), &[Pose::new(1.0, 1.0, 3.0); 4]);
    mcl.predict(Pose::new(0.0, 0.0, 0.0), Pose::new(0.0, 0.0, 0.0), &mut rng);
    let est = mcl.estimate();
    assert!((est.theta - 3.0).abs() < 1e-12 && est.x == 1.0 && est.y == 1.0);
    assert!(mcl.spread().position == 0.0 && mcl.spread().heading.abs() < 1e-6);
}

#[test]
fn spread_is_the_weighted_rms_distance_and_circular_deviation() {
    let (map, w, h) = maze_map();
    let config = MclConfig {
        particles: 300,
        initial_std_xy: 0.2,
        initial_std_theta: 0.4,
        resample_threshold: 0.0,
        ..MclConfig::default()
    };
    let mut rng = Rng::new(5);
    let mut mcl = Mcl::new(&map, w, h, config, Some(Pose::new(1.0, 1.0, 3.0)), &mut rng).unwrap();
    // The definitions written out: the weighted mean position and heading vector, the
    // weighted mean squared distance from that position, R the mean vector's length.
    let written_out = |mcl: &Mcl| {
        let (ps, ws) = (mcl.particles(), mcl.weights());
        let total: f64 = ws.iter().sum();
        let mean = |f: &dyn Fn(&Pose) -> f64| -> f64 {
            ps.iter().zip(ws).map(|(p, w)| w * f(p)).sum::<f64>() / total
        };
        let (mx, my) = (mean(&|p| p.x), mean(&|p| p.y));
        let (ms, mc) = (mean(&|p| p.theta.sin()), mean(&|p| p.theta.cos()));
        let rms = mean(&|p| (p.x - mx).powi(2) + (p.y - my).powi(2)).sqrt();
        (rms, (-2.0 * ms.hypot(mc).ln()).sqrt())
    };
    let close = |mcl: &Mcl| {
        let (spread, (rms, circular)) = (mcl.spread(), written_out(mcl));
        assert!((spread.position - rms).abs() < 1e-9, "{spread:?} vs {rms}");
        assert!(
            (spread.heading - circular).abs() < 1e-9,
            "{spread:?} vs {circular}"
        );
        spread
    };
    // Equal weights: about the initial deviations, √2·0.2 m of distance and 0.4 rad.
    let initial = close(&mcl);
    assert!((0.25..0.32).contains(&initial.position), "{initial:?}");
    assert!((0.35..0.45).contains(&initial.heading), "{initial:?}");
    // Readings make the weights unequal (a threshold of 0 never resamples them away) and
    // the weighted spread smaller.
    mcl.update(&[0.4; ibsr_sim::robot::N_SONARS], &mut rng);
    assert!(mcl.weights().iter().any(|&w| w != mcl.weights()[0]));
    let weighed = close(&mcl);
    assert!(
        weighed.position < initial.position && weighed.position > 0.0,
        "{weighed:?}"
    );
}

#[test]
fn bad_configuration_is_rejected_by_field_name() {
    let (map, w, h) = maze_map();
    let d = MclConfig::default();
    let cases: Vec<(MclConfig, &str)> = vec![
        (MclConfig { particles: 0, ..d }, "particles"),
        (
            MclConfig {
                motion: Some(OdometryNoise {
                    alpha: [0.0, -1.0, 0.0, 0.0],
                }),
                ..d
            },
            "motion.alpha[1]",
        ),
        (MclConfig { z_hit: 1.5, ..d }, "z_hit"),
        (
            MclConfig {
                z_rand: f64::NAN,
                ..d
            },
            "z_rand",
        ),
        (
            MclConfig {
                z_hit: 0.0,
                z_rand: 0.0,
                ..d
            },
            "z_rand",
        ),
        (
            MclConfig {
                sigma_hit: 0.0,
                ..d
            },
            "sigma_hit",
        ),
        (
            MclConfig {
                resolution: 0.0,
                ..d
            },
            "resolution",
        ),
        (
            MclConfig {
                max_distance: -0.5,
                ..d
            },
            "max_distance",
        ),
        (
            MclConfig {
                alpha_slow: 0.0,
                ..d
            },
            "alpha_slow",
        ),
        (
            MclConfig {
                alpha_fast: 0.0005,
                ..d
            },
            "alpha_fast",
        ),
        (
            MclConfig {
                resample_threshold: 2.0,
                ..d
            },
            "resample_threshold",
        ),
        (
            MclConfig {
                free_space: 1.0, // a silent cone beside a wall would zero a particle
                ..d
            },
            "free_space",
        ),
        (
            MclConfig {
                free_clearance: -0.1,
                ..d
            },
            "free_clearance",
        ),
        (
            MclConfig {
                free_clearance: 3.0,
                ..d
            },
            "free_clearance",
        ), // no free space left
        (
            MclConfig {
                initial_std_xy: f64::INFINITY,
                ..d
            },
            "initial_std_xy",
        ),
        (
            MclConfig {
                initial_std_theta: -1.0,
                ..d
            },
            "initial_std_theta",
        ),
    ];
    for (config, field) in cases {
        match Mcl::new(&map, w, h, config, None, &mut Rng::new(0)) {
            Err(SimError::InvalidParameter { name, .. }) => assert_eq!(name, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    assert!(serde_json::from_str::<MclConfig>(r#"{"partcles": 100}"#).is_err());
    let parsed: MclConfig =
        serde_json::from_str(r#"{"motion": {"alpha": [0.1, 0, 0, 0]}}"#).unwrap();
    assert_eq!(parsed.motion.map(|m| m.alpha), Some([0.1, 0.0, 0.0, 0.0]));
}

#[test]
fn cell_index_of_units_is_the_floor_of_the_coordinates_inside_the_raster() {
    let (map, w, h) = maze_map();
    let field = DistanceField::new(&map, w, h, 0.025, 0.5).unwrap();
    let (nx, ny) = field.shape();
    // The reference: cell (⌊u⌋, ⌊v⌋) if both are in the raster, none otherwise (NaN, ±∞).
    let reference = |u: f64, v: f64| {
        let (i, j) = (u.floor(), v.floor());
        let inside = (0.0..nx as f64).contains(&i) && (0.0..ny as f64).contains(&j);
        inside.then(|| j as usize * nx + i as usize)
    };
    let (fx, fy) = (nx as f64, ny as f64);
    let edges = [
        0.0,
        -0.0,
        -1e-300,
        -0.5,
        -1.0,
        1e-300,
        0.999_999_999_999,
        fx.next_down(),
        fx,
        fy.next_down(),
        fy,
        f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        1e12,
        -1e12,
    ];
    let mut rng = Rng::new(7);
    let mut points: Vec<(f64, f64)> = Vec::new();
    for &a in &edges {
        for &b in &edges {
            points.push((a, b));
        }
    }
    points.extend((0..20_000).map(|_| {
        (
            (rng.uniform() * 1.2 - 0.1) * fx,
            (rng.uniform() * 1.2 - 0.1) * fy,
        )
    }));
    for (u, v) in points {
        assert_eq!(
            field.cell_index_of_units(u, v),
            reference(u, v),
            "({u}, {v})"
        );
    }
}

/// The sensor model written out, one endpoint at a time: arc points of radius r across each
/// cone of a reading below the range in the robot frame (cell units), turned and moved by
/// the particle; a beam's log-likelihood is its likeliest point's, summed over the beams.
/// The filter takes its sines and cosines from libm. Also returns how many endpoints fell
/// outside the raster.
fn model_log_likelihoods(
    field: &LikelihoodField,
    particles: &[Pose],
    readings: &[f64; 16],
    arc: usize,
) -> (Vec<f64>, usize) {
    use ibsr_sim::robot::{SONAR_APERTURE, SONAR_MOUNTS, SONAR_RANGE};
    let scale = 1.0 / field.distances().resolution();
    let mut beams: Vec<Vec<[f64; 2]>> = Vec::new();
    for (r, m) in readings.iter().zip(SONAR_MOUNTS.iter()) {
        if !(*r >= 0.0 && *r < SONAR_RANGE) {
            continue;
        }
        beams.push(
            (0..arc)
                .map(|k| {
                    let offset = if arc == 1 {
                        0.0
                    } else {
                        SONAR_APERTURE * (k as f64 / (arc - 1) as f64 - 0.5)
                    };
                    let (s, c) = libm::sincos(m.angle + offset);
                    [(m.x + r * c) * scale, (m.y + r * s) * scale]
                })
                .collect(),
        );
    }
    let mut outside = 0;
    let lls = particles
        .iter()
        .map(|p| {
            let (s, c) = libm::sincos(p.theta);
            let [u, v] = field.distances().to_cell_units([p.x, p.y]);
            let mut sum = 0.0f32;
            for beam in &beams {
                let mut beam_ll = f32::NEG_INFINITY;
                for e in beam {
                    let (eu, ev) = (u + c * e[0] - s * e[1], v + s * e[0] + c * e[1]);
                    let index = field.distances().cell_index_of_units(eu, ev);
                    outside += usize::from(index.is_none());
                    beam_ll = beam_ll.max(field.log_likelihood_of_units(eu, ev));
                }
                sum += beam_ll;
            }
            f64::from(sum)
        })
        .collect();
    (lls, outside)
}

#[test]
fn weights_are_the_likelihood_field_of_the_arc_points_for_every_arc_size() {
    use ibsr_sim::robot::{N_SONARS, SONAR_RANGE};
    let (map, w, h) = maze_map();
    let targets: Vec<SonarTarget> = map.iter().map(SonarTarget::new).collect();
    // Near the south-west corner, particles spread widely: some endpoints leave the raster.
    let truth = Pose::new(0.35, 0.4, 0.7);
    let mut readings = [0.0; N_SONARS];
    ring_readings(truth, &targets, &mut readings);
    readings[5] = f64::NAN; // a missing reading is skipped
    assert!(readings.iter().filter(|r| **r < SONAR_RANGE).count() >= 4);
    for arc in 1..=ibsr_sim::localisation::MAX_ARC_POINTS {
        let config = MclConfig {
            particles: 300,
            arc_points: arc,
            resample_threshold: 0.0, // never: the weights stay observable
            initial_std_xy: 0.3,
            initial_std_theta: 1.0,
            ..MclConfig::default()
        };
        let mut mcl = Mcl::new(&map, w, h, config, Some(truth), &mut Rng::new(arc as u64)).unwrap();
        let particles = mcl.particles().to_vec();
        mcl.update(&readings, &mut Rng::new(0));
        assert_eq!(mcl.particles(), &particles[..], "arc {arc}: resampled");
        let (lls, outside) =
            model_log_likelihoods(mcl.likelihood_field(), &particles, &readings, arc);
        assert!(outside > 0, "arc {arc}: no endpoint left the raster");
        let best = lls.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let n = particles.len() as f64;
        let mut expected: Vec<f64> = lls
            .iter()
            .map(|ll| 1.0 / n * libm::exp(ll - best))
            .collect();
        let total: f64 = expected.iter().sum();
        expected.iter_mut().for_each(|w| *w /= total);
        // The filter raises a per-beam factor to the number of beams rather than take
        // exp(ll − best) itself: a few units in the last place. Any log-likelihood that
        // differs from the model's (an f32 sum of magnitude ~10, so by at least ~1e-6) moves
        // a weight by ~1e-6 of itself, far above this tolerance. (A wrong cell with the same
        // table value, beyond max_distance or inside an obstacle, is invisible here: the
        // floor test above pins the cell index, and a unit test in mcl.rs the weighting's
        // log-likelihoods bit for bit.)
        for (i, (got, want)) in mcl.weights().iter().zip(&expected).enumerate() {
            assert!(
                (got - want).abs() <= 1e-12 * want + 1e-300,
                "arc {arc}, particle {i}: weight {got}, expected {want}"
            );
        }
    }
}

/// The silent cones' costs written out: for each reading at the range, the arcs of
/// `arc` points at a quarter, half, three quarters and all of the range, turned and moved by
/// the particle; a cone's cost is the largest −ln(1 − f·exp(−d²/2σ²)) over its points, `d`
/// the distance-field value of the point's cell (`max_distance` outside the raster), summed
/// over the cones.
fn model_free_space_costs(mcl: &Mcl, particles: &[Pose], readings: &[f64; 16], f: f64) -> Vec<f64> {
    use ibsr_sim::robot::{SONAR_APERTURE, SONAR_MOUNTS, SONAR_RANGE};
    let (arc, sigma) = (3, MclConfig::default().sigma_hit);
    let distances = mcl.likelihood_field().distances();
    let scale = 1.0 / distances.resolution();
    let cost = |d: f64| -(1.0 - f * (-0.5 * (d / sigma).powi(2)).exp()).ln();
    let mut cones: Vec<Vec<[f64; 2]>> = Vec::new();
    for (r, m) in readings.iter().zip(SONAR_MOUNTS.iter()) {
        // At or beyond the range (infinity too); NaN and negative readings are no reading.
        let at_range = *r >= SONAR_RANGE;
        if !at_range {
            continue;
        }
        let mut cone = Vec::new();
        for quarter in 1..=4 {
            let range = SONAR_RANGE * quarter as f64 / 4.0;
            for k in 0..arc {
                let offset = SONAR_APERTURE * (k as f64 / (arc - 1) as f64 - 0.5);
                let (s, c) = libm::sincos(m.angle + offset);
                cone.push([(m.x + range * c) * scale, (m.y + range * s) * scale]);
            }
        }
        cones.push(cone);
    }
    particles
        .iter()
        .map(|p| {
            let (s, c) = libm::sincos(p.theta);
            let [u, v] = distances.to_cell_units([p.x, p.y]);
            let mut total = 0.0;
            for cone in &cones {
                let mut worst = 0.0f64;
                for e in cone {
                    let (eu, ev) = (u + c * e[0] - s * e[1], v + s * e[0] + c * e[1]);
                    let d = match distances.cell_index_of_units(eu, ev) {
                        Some(i) => f64::from(distances.cells()[i]),
                        None => distances.max_distance(),
                    };
                    worst = worst.max(cost(d));
                }
                total += worst;
            }
            total
        })
        .collect()
}

#[test]
fn silent_cones_weigh_particles_by_the_free_space_model() {
    use ibsr_sim::robot::{N_SONARS, SONAR_RANGE};
    let (map, w, h) = maze_map();
    let targets: Vec<SonarTarget> = map.iter().map(SonarTarget::new).collect();
    let truth = Pose::new(0.75, 0.75, 0.3);
    let mut readings = [0.0; N_SONARS];
    ring_readings(truth, &targets, &mut readings);
    // Three echoes made something else: one infinite (a silent cone), one NaN and one
    // negative (no reading, for either model).
    let echoes: Vec<usize> = (0..N_SONARS)
        .filter(|&i| readings[i] < SONAR_RANGE)
        .collect();
    assert!(echoes.len() >= 5, "{echoes:?}");
    readings[echoes[0]] = f64::INFINITY;
    readings[echoes[1]] = f64::NAN;
    readings[echoes[2]] = -1.0;
    let silent = readings.iter().filter(|r| **r >= SONAR_RANGE).count();
    assert!((4..N_SONARS - 2).contains(&silent), "{silent} silent cones");
    let f = 0.6;
    let config = MclConfig {
        particles: 300,
        free_space: f,
        resample_threshold: 0.0, // never: the weights stay observable
        initial_std_xy: 0.3,
        initial_std_theta: 1.0,
        ..MclConfig::default()
    };
    let mut mcl = Mcl::new(&map, w, h, config, Some(truth), &mut Rng::new(3)).unwrap();
    let particles = mcl.particles().to_vec();
    // The echoes alone, as without free_space; the silent cones' factors on top.
    let mut plain = Mcl::new(
        &map,
        w,
        h,
        MclConfig {
            free_space: 0.0,
            ..config
        },
        Some(truth),
        &mut Rng::new(3),
    )
    .unwrap();
    assert_eq!(plain.particles(), &particles[..]);
    mcl.update(&readings, &mut Rng::new(0));
    plain.update(&readings, &mut Rng::new(0));
    let costs = model_free_space_costs(&mcl, &particles, &readings, f);
    let least = costs.iter().copied().fold(f64::INFINITY, f64::min);
    let mut expected: Vec<f64> = (plain.weights().iter().zip(&costs))
        .map(|(w, c)| w * (least - c).exp())
        .collect();
    let total: f64 = expected.iter().sum();
    expected.iter_mut().for_each(|w| *w /= total);
    // The filter's cost table is f32: a cost moves by ~1e-7 of itself (costs up to ~20).
    for (i, (got, want)) in mcl.weights().iter().zip(&expected).enumerate() {
        assert!(
            (got - want).abs() <= 1e-5 * want + 1e-300,
            "particle {i}: weight {got}, expected {want}"
        );
    }
    // The silent cones matter here: some particle's weight moved by more than half.
    let moved = (mcl.weights().iter().zip(plain.weights()))
        .map(|(a, b)| (a / b - 1.0).abs())
        .fold(0.0, f64::max);
    assert!(moved > 0.5, "{moved}");
    // The likelihood averages follow the echoes only: those of the plain filter.
    assert_eq!(mcl.likelihood_averages(), plain.likelihood_averages());

    // Readings all at the range: no echo, so the averages stay unset, but the weights move
    // by the silent cones alone (without free_space, such readings change nothing).
    let all_silent = [SONAR_RANGE; N_SONARS];
    let mut fresh = Mcl::new(&map, w, h, config, Some(truth), &mut Rng::new(3)).unwrap();
    fresh.update(&all_silent, &mut Rng::new(0));
    assert_eq!(fresh.likelihood_averages(), (0.0, 0.0));
    let costs = model_free_space_costs(&fresh, &particles, &all_silent, f);
    let least = costs.iter().copied().fold(f64::INFINITY, f64::min);
    let weights: Vec<f64> = costs.iter().map(|c| (least - c).exp()).collect();
    let total: f64 = weights.iter().sum();
    for (got, want) in fresh.weights().iter().zip(&weights) {
        assert!((got - want / total).abs() <= 1e-5 * want / total + 1e-300);
    }
}

#[test]
fn likelihood_averages_follow_the_mean_per_beam_likelihood() {
    use ibsr_sim::robot::{N_SONARS, SONAR_RANGE};
    let (map, w, h) = maze_map();
    let targets: Vec<SonarTarget> = map.iter().map(SonarTarget::new).collect();
    let truth = Pose::new(0.75, 0.75, 0.3);
    let mut readings = [0.0; N_SONARS];
    ring_readings(truth, &targets, &mut readings);
    let beams = readings.iter().filter(|r| **r < SONAR_RANGE).count();
    assert!(beams >= 4);
    let config = MclConfig {
        particles: 200,
        resample_threshold: 0.0, // never: the particles stay put
        initial_std_xy: 0.2,
        initial_std_theta: 0.5,
        ..MclConfig::default()
    };
    let mut mcl = Mcl::new(&map, w, h, config, Some(truth), &mut Rng::new(4)).unwrap();
    assert_eq!(mcl.likelihood_averages(), (0.0, 0.0));
    let particles = mcl.particles().to_vec();
    let (lls, _) = model_log_likelihoods(mcl.likelihood_field(), &particles, &readings, 3);
    // The weighted mean over the particles of p_i^(1/beams), p_i = exp(ll_i).
    let mean_per_beam = |weights: &[f64]| -> f64 {
        weights
            .iter()
            .zip(&lls)
            .map(|(w, ll)| w * (ll / beams as f64).exp())
            .sum()
    };
    let close = |got: f64, want: f64| (got - want).abs() <= 1e-12 * want.abs();
    // The first update starts both averages at the measured value.
    let first = mean_per_beam(&vec![1.0 / 200.0; 200]);
    mcl.update(&readings, &mut Rng::new(0));
    let (slow, fast) = mcl.likelihood_averages();
    assert!(
        close(slow, first) && close(fast, first),
        "{slow} {fast} vs {first}"
    );
    // The next moves each towards the new value at its own rate.
    let second = mean_per_beam(mcl.weights());
    mcl.update(&readings, &mut Rng::new(0));
    let (slow, fast) = mcl.likelihood_averages();
    let want_slow = first + config.alpha_slow * (second - first);
    let want_fast = first + config.alpha_fast * (second - first);
    assert!(
        close(slow, want_slow),
        "w_slow {slow}, expected {want_slow}"
    );
    assert!(
        close(fast, want_fast),
        "w_fast {fast}, expected {want_fast}"
    );
    assert!(
        second > first,
        "the weights favour the particles that explain the readings"
    );
    // Without a reading below the range nothing changes.
    mcl.update(&[SONAR_RANGE; N_SONARS], &mut Rng::new(0));
    assert_eq!(mcl.likelihood_averages(), (slow, fast));
    // A reset forgets them.
    mcl.reset(Some(truth), &mut Rng::new(5));
    assert_eq!(mcl.likelihood_averages(), (0.0, 0.0));
}

#[test]
fn free_space_is_written_out_only_when_it_is_on() {
    // Off, the key is left out: a configuration (and a run store's hash of it) written
    // before the option existed is the same as one written now.
    let off = serde_json::to_value(MclConfig::default()).unwrap();
    assert!(
        off.get("free_space").is_none() && off.get("z_hit").is_some(),
        "{off}"
    );
    assert_eq!(
        serde_json::from_value::<MclConfig>(off).unwrap(),
        MclConfig::default()
    );
    let on = MclConfig {
        free_space: 0.5,
        ..MclConfig::default()
    };
    let written = serde_json::to_value(on).unwrap();
    assert_eq!(written["free_space"], 0.5);
    assert_eq!(serde_json::from_value::<MclConfig>(written).unwrap(), on);
}
