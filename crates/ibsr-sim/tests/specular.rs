//! Specular misses of the sonar (docs/design.md §4): the echo's angle of incidence against
//! analytic geometry, the miss frequency against `specular · sin²φ`, the task's readings, and
//! bad input.

use std::f64::consts::{FRAC_PI_2, PI};

use ibsr_core::{Env, Rng};
use ibsr_sim::sonar::{
    SonarTarget, cone_reading, cone_reading_with_incidence, ring_readings,
    ring_readings_with_incidence,
};
use ibsr_sim::{GridTask, GridTaskConfig, Obstacle, Pose, Scene, SimError, SonarNoise};

const HALF: f64 = 15.0 * PI / 180.0;

fn target(center: [f64; 2], size: [f64; 2], angle_deg: f64) -> SonarTarget {
    SonarTarget::new(&Obstacle {
        center,
        size,
        angle_deg,
    })
}

#[test]
fn a_wall_seen_head_on_echoes_along_its_normal() {
    // A wall across the axis 0.5 m ahead: the nearest point is straight ahead, φ = 0.
    let wall = target([0.55, 0.0], [0.1, 2.0], 0.0);
    let (r, phi) =
        cone_reading_with_incidence([0.0, 0.0], 0.0, HALF, 1.0, std::slice::from_ref(&wall));
    assert!((r - 0.5).abs() < 1e-4 && phi == 0.0, "{r} {phi}");
    assert_eq!(r, cone_reading([0.0, 0.0], 0.0, HALF, 1.0, &[wall]));
}

#[test]
fn a_wall_beside_the_axis_is_hit_by_the_edge_ray_at_a_slant() {
    // The face y = 0.2 of a wall running east, its corner (0.2, 0.2) outside the cone (45°):
    // the cone's upper edge ray (15°) meets the face at 0.2 / sin 15°, at 90° − 15° from
    // the face's normal.
    let wall = target([1.1, 0.25], [1.8, 0.1], 0.0);
    let (r, phi) =
        cone_reading_with_incidence([0.0, 0.0], 0.0, HALF, 1.0, std::slice::from_ref(&wall));
    assert!((r - 0.2 / HALF.sin()).abs() < 1e-4, "{r}");
    assert!((phi - (FRAC_PI_2 - HALF)).abs() < 1e-4, "{phi}");
    assert_eq!(r, cone_reading([0.0, 0.0], 0.0, HALF, 1.0, &[wall]));
    // Nothing in the cone: the range, incidence 0.
    let behind = target([-0.5, 0.0], [0.1, 1.0], 0.0);
    assert_eq!(
        cone_reading_with_incidence([0.0, 0.0], 0.0, HALF, 1.0, &[behind]),
        (1.0, 0.0)
    );
}

#[test]
fn the_ring_with_incidence_reads_what_the_plain_ring_reads() {
    let scene = Scene::builtin("scatter6x6").unwrap();
    let targets: Vec<SonarTarget> = scene.colliders().iter().map(SonarTarget::new).collect();
    let mut rng = Rng::new(5);
    for _ in 0..200 {
        let pose = Pose::new(
            0.3 + 5.4 * rng.uniform(),
            0.3 + 5.4 * rng.uniform(),
            (rng.uniform() - 0.5) * 2.0 * PI,
        );
        let (mut plain, mut with, mut phi) = ([0.0; 16], [0.0; 16], [0.0; 16]);
        ring_readings(pose, &targets, &mut plain);
        ring_readings_with_incidence(pose, &targets, &mut with, &mut phi);
        assert_eq!(plain, with);
        assert!(phi.iter().all(|p| (0.0..=FRAC_PI_2 + 1e-6).contains(p)));
    }
}

#[test]
fn misses_occur_at_the_rate_specular_times_sin_squared() {
    let noise = SonarNoise {
        specular: 0.6,
        ..SonarNoise::default()
    };
    let n = 20_000;
    for phi in [0.0, PI / 6.0, PI / 3.0, FRAC_PI_2] {
        let mut rng = Rng::new(11);
        let mut misses = 0usize;
        for _ in 0..n / 4 {
            let mut r = [0.4; 4];
            noise.apply_specular(&mut r, &[phi; 4], 1.0, &mut rng);
            misses += r.iter().filter(|&&x| x == 1.0).count();
            assert!(r.iter().all(|&x| x == 0.4 || x == 1.0));
        }
        let p = 0.6 * phi.sin().powi(2);
        let rate = misses as f64 / n as f64;
        let sd = (p * (1.0 - p) / n as f64).sqrt();
        assert!(
            (rate - p).abs() <= 4.0 * sd + 1e-12,
            "φ {phi}: {rate} vs {p}"
        );
    }
    // A reading at the range has no echo to lose, and draws nothing.
    let mut rng = Rng::new(3);
    let before = rng.clone().next_u64();
    let mut r = [1.0; 3];
    noise.apply_specular(&mut r, &[FRAC_PI_2; 3], 1.0, &mut rng);
    assert_eq!((r, rng.next_u64()), ([1.0; 3], before));
}

/// Readings at the range over 200 random moves in the maze (seeded).
fn max_range_readings(noise: SonarNoise, seed: u64) -> (usize, Vec<[f64; 16]>) {
    let config = GridTaskConfig {
        noise,
        ..GridTaskConfig::default()
    };
    let mut task = GridTask::new(Scene::builtin("maze4x4").unwrap(), config).unwrap();
    task.reset(seed).unwrap();
    let mut rng = Rng::new(seed);
    let mut all = Vec::new();
    for _ in 0..200 {
        task.step(rng.below(9)).unwrap();
        all.push(task.sonar());
    }
    let count = all.iter().flatten().filter(|&&r| r >= 1.0).count();
    (count, all)
}

#[test]
fn the_task_loses_echoes_with_specular_misses_and_replays_by_seed() {
    let (clean, clean_readings) = max_range_readings(SonarNoise::default(), 4);
    let explicit_off = SonarNoise {
        specular: 0.0,
        ..SonarNoise::default()
    };
    assert_eq!(max_range_readings(explicit_off, 4).1, clean_readings);
    let on = SonarNoise {
        specular: 1.0,
        ..SonarNoise::default()
    };
    let (missed, a) = max_range_readings(on, 4);
    assert!(
        missed > clean,
        "{missed} readings at the range vs {clean} without misses"
    );
    assert_eq!(max_range_readings(on, 4).1, a);
}

#[test]
fn bad_specular_probabilities_are_rejected_by_name() {
    for bad in [f64::NAN, -0.1, 1.5, f64::INFINITY] {
        let noise = SonarNoise {
            specular: bad,
            ..SonarNoise::default()
        };
        assert!(
            matches!(noise.validate(), Err(SimError::InvalidParameter { name, .. }) if name == "noise.specular"),
            "{bad}"
        );
        let config = GridTaskConfig {
            noise,
            ..GridTaskConfig::default()
        };
        assert!(GridTask::new(Scene::builtin("maze4x4").unwrap(), config).is_err());
    }
}
