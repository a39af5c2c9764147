//! The odometry motion model (Thrun, Burgard & Fox, ch. 5.4) and dead reckoning: exact
//! without noise, noise statistics against the model's analytic variances, drift that grows
//! with the distance travelled, and rejected parameters.

use ibsr_core::Rng;
use ibsr_sim::odometry::{DeadReckoning, OdometryIncrement, OdometryNoise};
use ibsr_sim::pose::wrap_angle;
use ibsr_sim::{Pose, SimError};

/// A trajectory with forward arcs, a turn on the spot, a reverse and a pause.
fn mixed_trajectory() -> Vec<Pose> {
    let mut poses = vec![Pose::new(1.0, 1.0, 0.3)];
    let mut push = |dx_local: f64, dtheta: f64| {
        let p = *poses.last().unwrap();
        let (s, c) = p.theta.sin_cos();
        poses.push(Pose::new(
            p.x + c * dx_local,
            p.y + s * dx_local,
            wrap_angle(p.theta + dtheta),
        ));
    };
    for k in 0..400 {
        match (k / 50) % 4 {
            0 => push(0.05, 0.02),   // arc left
            1 => push(0.0, 0.15),    // turn on the spot
            2 => push(-0.03, -0.01), // reverse
            _ => push(0.0, 0.0),     // stand still
        }
    }
    poses
}

#[test]
fn without_noise_the_estimate_is_the_truth_and_draws_nothing() {
    let truth = mixed_trajectory();
    let mut odo = DeadReckoning::new(truth[0], OdometryNoise::default());
    let mut rng = Rng::new(5);
    for &p in &truth[1..] {
        let e = odo.advance(p, &mut rng);
        assert!(
            (e.x - p.x).abs() < 1e-9 && (e.y - p.y).abs() < 1e-9,
            "{e:?} vs {p:?}"
        );
        assert!(wrap_angle(e.theta - p.theta).abs() < 1e-9, "{e:?} vs {p:?}");
    }
    assert_eq!(
        rng,
        Rng::new(5),
        "noise-free odometry must not consume random numbers"
    );
    // 50 steps of 0.05 m and 50 of 0.03 m per 200-step cycle, two cycles.
    assert!((odo.distance() - 2.0 * (2.5 + 1.5)).abs() < 1e-9);
}

#[test]
fn increments_decompose_forward_backward_and_on_the_spot_motions() {
    let p = Pose::new(1.0, 1.0, 0.5);
    let fwd = OdometryIncrement::between(p, Pose::new(1.0, 2.0, 0.0));
    assert!((fwd.rot1 - (std::f64::consts::FRAC_PI_2 - 0.5)).abs() < 1e-12);
    assert!(
        (fwd.trans - 1.0).abs() < 1e-12 && (fwd.rot2 + std::f64::consts::FRAC_PI_2).abs() < 1e-12
    );
    // Straight back along the heading: a negative translation, no rotation.
    let (s, c) = 0.5f64.sin_cos();
    let back = OdometryIncrement::between(p, Pose::new(1.0 - 0.2 * c, 1.0 - 0.2 * s, 0.5));
    assert!(back.rot1.abs() < 1e-12 && (back.trans + 0.2).abs() < 1e-12 && back.rot2.abs() < 1e-12);
    let spin = OdometryIncrement::between(p, Pose::new(1.0, 1.0, 2.0));
    assert_eq!((spin.rot1, spin.trans), (0.0, 0.0));
    assert!((spin.rot2 - 1.5).abs() < 1e-12);
}

/// Sample mean and variance (n − 1 denominator).
fn mean_var(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let m = xs.iter().sum::<f64>() / n;
    (
        m,
        xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0),
    )
}

/// Asserts that `xs` look like `n` draws of N(0, var).
///
/// The sample mean of n iid N(0, σ²) draws has standard deviation σ/√n; the sample variance
/// s² has standard deviation σ²·√(2/(n − 1)) (s²(n − 1)/σ² is χ² with n − 1 degrees of
/// freedom, of variance 2(n − 1)). Five standard deviations: a false failure about once in
/// 3.5 million runs per check (and the seed is fixed, so a pass is reproducible).
fn assert_gaussian(name: &str, xs: &[f64], var: f64) {
    let n = xs.len() as f64;
    let (m, v) = mean_var(xs);
    let mean_tol = 5.0 * (var / n).sqrt();
    let var_tol = 5.0 * var * (2.0 / (n - 1.0)).sqrt();
    assert!(m.abs() < mean_tol, "{name}: mean {m} beyond ±{mean_tol}");
    assert!(
        (v - var).abs() < var_tol,
        "{name}: variance {v} vs {var} ± {var_tol}"
    );
}

#[test]
fn sampled_increments_have_the_models_variances() {
    let alpha = [0.01, 0.02, 0.03, 0.04];
    let noise = OdometryNoise::new(alpha).unwrap();
    let [a1, a2, a3, a4] = alpha;
    // The true motion: turn 0.4 rad, drive 1 m, turn −0.2 rad (from a rotated start, so the
    // frame matters).
    let (rot1, trans, rot2) = (0.4f64, 1.0f64, -0.2f64);
    let prev = Pose::new(2.0, -1.0, 1.1);
    let (s, c) = (prev.theta + rot1).sin_cos();
    let next = Pose::new(
        prev.x + trans * c,
        prev.y + trans * s,
        prev.theta + rot1 + rot2,
    );
    let start = Pose::new(-3.0, 5.0, -2.0); // the pose the noisy motion is applied to
    let n = 200_000;
    let mut rng = Rng::new(11);
    let (mut e1, mut et, mut e2) = (vec![], vec![], vec![]);
    for _ in 0..n {
        let q = noise.sample(start, prev, next, &mut rng);
        // Recover the sampled (rot1, trans, rot2) from the geometry (trans stays > 0: it is
        // 1 m with a noise deviation of 0.2 m).
        let (dx, dy) = (q.x - start.x, q.y - start.y);
        let r1 = wrap_angle(dy.atan2(dx) - start.theta);
        let r2 = wrap_angle(q.theta - start.theta - r1);
        e1.push(r1 - rot1);
        et.push(dx.hypot(dy) - trans);
        e2.push(r2 - rot2);
    }
    assert_gaussian("rot1", &e1, a1 * rot1 * rot1 + a2 * trans * trans);
    assert_gaussian(
        "trans",
        &et,
        a3 * trans * trans + a4 * (rot1 * rot1 + rot2 * rot2),
    );
    assert_gaussian("rot2", &e2, a1 * rot2 * rot2 + a2 * trans * trans);
}

#[test]
fn a_turn_on_the_spot_has_the_noise_of_its_rotation() {
    let alpha = [0.02, 0.0, 0.0, 0.01];
    let noise = OdometryNoise::new(alpha).unwrap();
    let turn = 1.2f64;
    let prev = Pose::new(0.0, 0.0, 0.3);
    let next = Pose::new(0.0, 0.0, 0.3 + turn);
    let n = 100_000;
    let mut rng = Rng::new(12);
    let (mut heading, mut x, mut y) = (vec![], vec![], vec![]);
    for _ in 0..n {
        let q = noise.sample(prev, prev, next, &mut rng);
        heading.push(wrap_angle(q.theta - prev.theta - turn));
        x.push(q.x);
        y.push(q.y);
    }
    // δrot1 = 0 (no noise: its variance α1·0 + α2·0), δrot2 = turn: the heading noise has
    // variance α1·turn²; the translation noise α4·turn² moves the robot along its heading.
    assert_gaussian("heading", &heading, alpha[0] * turn * turn);
    let (s, c) = prev.theta.sin_cos();
    let along: Vec<f64> = x.iter().zip(&y).map(|(x, y)| c * x + s * y).collect();
    let across: Vec<f64> = x.iter().zip(&y).map(|(x, y)| -s * x + c * y).collect();
    assert_gaussian("translation", &along, alpha[3] * turn * turn);
    assert!(across.iter().all(|d| d.abs() < 1e-12));
}

#[test]
fn drift_grows_with_distance_travelled() {
    // Straight east in 0.05 m steps; the position error at 1, 2, 4 and 8 m over many seeds.
    let alpha = [0.01, 0.01, 0.01, 0.01];
    let noise = OdometryNoise::new(alpha).unwrap();
    let step = 0.05;
    let checkpoints = [20usize, 40, 80, 160]; // steps: 1, 2, 4, 8 m
    let runs = 2000;
    let mut sq_error = [0.0; 4];
    let mut along_at_1m = Vec::with_capacity(runs);
    for seed in 0..runs {
        let mut rng = Rng::derive(99, seed as u64);
        let mut odo = DeadReckoning::new(Pose::new(0.0, 0.0, 0.0), noise);
        for k in 1..=160 {
            let truth = Pose::new(step * k as f64, 0.0, 0.0);
            let e = odo.advance(truth, &mut rng);
            if let Some(i) = checkpoints.iter().position(|&c| c == k) {
                sq_error[i] += (e.x - truth.x).powi(2) + (e.y - truth.y).powi(2);
                if i == 0 {
                    along_at_1m.push(e.x - truth.x);
                }
            }
        }
        assert!((odo.distance() - 8.0).abs() < 1e-9);
    }
    let rms: Vec<f64> = sq_error.iter().map(|s| (s / runs as f64).sqrt()).collect();
    assert!(rms.windows(2).all(|w| w[1] > w[0]), "rms error {rms:?}");
    // A random walk alone grows as √d (×2.83 from 1 to 8 m); heading drift makes it faster.
    assert!(rms[3] > 2.83 * rms[0], "rms error {rms:?}");
    // Along the track, to first order each step adds an independent translation error of
    // variance α3·step² (the true rotations are 0): after 1 m, 20·α3·step². (The heading
    // error's effect on x, −d·φ²/2 with Var φ ≈ 2·α2·step·d = 1e-3, is 5e-4 m: negligible
    // against the 0.022 m deviation.)
    assert_gaussian(
        "along-track error at 1 m",
        &along_at_1m,
        20.0 * alpha[2] * step * step,
    );
}

#[test]
fn bad_alphas_are_rejected_by_name() {
    for (i, bad) in [(0, -0.1), (1, f64::NAN), (3, f64::INFINITY)] {
        let mut alpha = [0.0; 4];
        alpha[i] = bad;
        match OdometryNoise::new(alpha) {
            Err(SimError::InvalidParameter { name, .. }) => assert_eq!(name, format!("alpha[{i}]")),
            other => panic!("{other:?}"),
        }
    }
    let parsed: Result<OdometryNoise, _> =
        serde_json::from_str(r#"{"alpha": [0, 0, 0, 0], "beta": 1}"#);
    assert!(parsed.is_err());
    assert!(!OdometryNoise::default().is_active());
}

#[test]
fn moving_many_poses_at_once_is_moving_each_in_turn() {
    let start: Vec<Pose> = (0..50)
        .map(|k| Pose::new(0.1 * k as f64, 1.0, wrap_angle(0.3 * k as f64)))
        .collect();
    let (prev, next) = (Pose::new(1.0, 1.0, 0.2), Pose::new(1.04, 1.02, 0.25));
    let inc = OdometryIncrement::between(prev, next);
    for alpha in [[0.0; 4], [0.05, 0.01, 0.05, 0.02]] {
        let noise = OdometryNoise::new(alpha).unwrap();
        let (mut rng_all, mut rng_each) = (Rng::new(9), Rng::new(9));
        let mut all = start.clone();
        noise.move_all(&inc, &mut all, &mut rng_all);
        let each: Vec<Pose> = start
            .iter()
            .map(|&p| noise.perturb(&inc, &mut rng_each).apply(p))
            .collect();
        assert_eq!(all, each, "alpha {alpha:?}");
        assert_eq!(rng_all.state(), rng_each.state(), "the same draws");
    }
}
