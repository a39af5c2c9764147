//! The tasks' pose sources (docs/design.md §6.2): the truth as before, noise-free odometry
//! that is the truth, dead reckoning that drifts, MCL that drifts less, the learner's state
//! read from the estimate, the episode's mean error in the training loop, and bad input.

use ibsr_core::agent::{Agent, AgentConfig};
use ibsr_core::train::{TrainConfig, train};
use ibsr_core::{Env, Rng};
use ibsr_sim::{
    GridTask, GridTaskConfig, PoseSource, Scene, SimError, TaskConfig, WheelsTask, WheelsTaskConfig,
};

fn maze() -> Scene {
    Scene::builtin("maze4x4").unwrap()
}

fn grid(json: &str) -> GridTask {
    GridTask::new(maze(), GridTaskConfig::from_json(json).unwrap()).unwrap()
}

fn with_alpha(source: &str, alpha: f64) -> String {
    format!(
        r#"{{"pose_source": "{source}", "odometry": {{"alpha": [{alpha}, {alpha}, {alpha}, {alpha}]}}}}"#
    )
}

/// The robustness study's base scene: 7 sticks in 6 x 6 m (scatter, density 0.1, seed 7).
fn sparse_scatter() -> Scene {
    ibsr_sim::generate::generate(&ibsr_sim::generate::GenerateOptions {
        kind: ibsr_sim::generate::SceneKind::Scatter,
        width: 6.0,
        height: 6.0,
        density: 0.1,
        seed: 7,
        ..Default::default()
    })
    .unwrap()
}

/// Mean over seeds 0..8 of the mean localisation error of 200 random grid moves in
/// [`sparse_scatter`], for the grid task configured by `json`.
fn sparse_mean_error(json: &str) -> f64 {
    let mut task =
        GridTask::new(sparse_scatter(), GridTaskConfig::from_json(json).unwrap()).unwrap();
    let mut total = 0.0;
    for seed in 0..8 {
        rollout(&mut task, seed, 200);
        let e = task.localisation_errors();
        total += e.iter().sum::<f64>() / e.len() as f64 / 8.0;
    }
    total
}

/// Random moves from `seed`: the transitions and the true and estimated poses after each.
fn rollout(task: &mut impl Env, seed: u64, steps: usize) -> Vec<(ibsr_core::Transition, [f64; 2])> {
    task.reset(seed).unwrap();
    let mut rng = Rng::new(seed ^ 0xABCD);
    (0..steps)
        .map(|_| {
            let t = task.step(rng.below(task.n_actions())).unwrap();
            (t, task.position())
        })
        .collect()
}

/// Mean over seeds 0..8 of the mean localisation error of 60 random grid moves.
fn mean_error(json: &str) -> f64 {
    let mut task = grid(json);
    let seeds = 8;
    let mut total = 0.0;
    for seed in 0..seeds {
        rollout(&mut task, seed, 60);
        let e = task.localisation_errors();
        assert_eq!(e.len(), 60);
        total += e.iter().sum::<f64>() / e.len() as f64 / seeds as f64;
    }
    total
}

#[test]
fn truth_is_the_default_and_records_no_error() {
    assert_eq!(GridTaskConfig::default().pose_source, PoseSource::Truth);
    assert_eq!(WheelsTaskConfig::default().pose_source, PoseSource::Truth);
    let (mut implicit, mut explicit) = (grid("{}"), grid(r#"{"pose_source": "truth"}"#));
    assert_eq!(rollout(&mut implicit, 5, 30), rollout(&mut explicit, 5, 30));
    assert_eq!(explicit.estimated_pose(), explicit.pose());
    assert!(explicit.localisation_errors().is_empty());
    assert_eq!(explicit.localisation_error(), None);
}

#[test]
fn noise_free_odometry_is_the_truth() {
    // Dead reckoning of exact increments reproduces the true pose up to rounding, so the
    // states, rewards and motions are those of the truth.
    for kind in ["grid", "wheels"] {
        let (truth, odometry): (Vec<_>, Vec<_>) = if kind == "grid" {
            let mut a = grid("{}");
            let mut b = grid(r#"{"pose_source": "odometry"}"#);
            let ra = rollout(&mut a, 2, 40);
            let rb = rollout(&mut b, 2, 40);
            assert!(b.localisation_errors().iter().all(|&e| e < 1e-9), "{kind}");
            (ra, rb)
        } else {
            let cfg = WheelsTaskConfig::from_json(r#"{"pose_source": "odometry"}"#).unwrap();
            let mut a = WheelsTask::new(maze(), WheelsTaskConfig::default()).unwrap();
            let mut b = WheelsTask::new(maze(), cfg).unwrap();
            let ra = rollout(&mut a, 2, 40);
            let rb = rollout(&mut b, 2, 40);
            assert!(b.localisation_errors().iter().all(|&e| e < 1e-9), "{kind}");
            (ra, rb)
        };
        for ((ta, pa), (tb, pb)) in truth.iter().zip(&odometry) {
            assert_eq!(ta.next_state, tb.next_state, "{kind}");
            assert_eq!(
                (ta.reward, ta.collision),
                (tb.reward, tb.collision),
                "{kind}"
            );
            assert!(
                (pa[0] - pb[0]).abs() < 1e-6 && (pa[1] - pb[1]).abs() < 1e-6,
                "{kind}"
            );
        }
    }
}

#[test]
fn the_recorded_error_is_the_distance_from_estimate_to_truth() {
    let mut task = grid(&with_alpha("odometry", 0.05));
    rollout(&mut task, 1, 20);
    let (est, truth) = (task.estimated_pose(), task.pose());
    let expected = (est.x - truth.x).hypot(est.y - truth.y);
    assert_eq!(task.localisation_errors().last(), Some(&expected));
    assert_eq!(task.localisation_error(), Some(expected));
    // The state is the estimated cell's, not the true one's.
    let (nx, _) = task.cells().shape();
    let (i, j) = task.estimated_cell();
    assert_eq!(task.state(), i + nx * j);
    // A reset forgets the errors and starts the estimate at the true start.
    task.reset(9).unwrap();
    assert!(task.localisation_errors().is_empty());
    assert_eq!(task.estimated_pose(), task.pose());
}

#[test]
fn odometry_drifts_more_with_more_noise_and_mcl_corrects_it() {
    let small = mean_error(&with_alpha("odometry", 0.005));
    let large = mean_error(&with_alpha("odometry", 0.05));
    let mcl = mean_error(&with_alpha("mcl", 0.05));
    eprintln!("odometry α 0.005 {small:.3} m, α 0.05 {large:.3} m, mcl α 0.05 {mcl:.3} m");
    // Measured (seeds 0–7, 60 random moves): α 0.005 → 1.14 m, α 0.05 → 2.16 m, MCL at
    // α 0.05 → 1.49 m (the maze's repeated corridors fool the filter at times). With the
    // motion model's earlier Box–Muller deviates: 0.99, 2.45 and 1.43 m.
    assert!(small < large, "drift {small} (α 0.005) vs {large} (α 0.05)");
    assert!(mcl < large, "mcl {mcl} vs odometry {large} at α 0.05");
}

#[test]
fn same_seed_same_estimate() {
    for source in ["odometry", "mcl"] {
        let json = with_alpha(source, 0.05);
        let (mut a, mut b) = (grid(&json), grid(&json));
        assert_eq!(rollout(&mut a, 4, 25), rollout(&mut b, 4, 25), "{source}");
        assert_eq!(a.localisation_errors(), b.localisation_errors(), "{source}");
        rollout(&mut a, 4, 25); // a reused task replays too
        assert_eq!(a.localisation_errors(), b.localisation_errors(), "{source}");
    }
}

#[test]
fn the_wheels_state_and_heuristic_use_the_estimate() {
    let cfg = WheelsTaskConfig::from_json(&with_alpha("odometry", 0.2)).unwrap();
    let mut task = WheelsTask::new(maze(), cfg).unwrap();
    rollout(&mut task, 3, 30);
    let est = task.estimated_pose();
    assert!(task.localisation_error().unwrap() > 0.0);
    let slice = |v: f64, extent: f64| ((v / extent * 4.0).floor().max(0.0) as usize).min(3);
    let f = task.features();
    assert_eq!((f[0], f[1]), (slice(est.x, 4.0), slice(est.y, 4.0)));
    // Action 4 stands still: its predicted position is the estimated one.
    let mut h = [0.0; 9];
    task.heuristic(&mut h);
    let goal = task.scene().goal_position();
    assert!((h[4] - (est.x - goal[0]).hypot(est.y - goal[1])).abs() < 1e-12);
}

#[test]
fn training_averages_the_error_per_episode() {
    let config = TrainConfig {
        episodes: 2,
        steps_per_episode: 30,
        trap_steps: 0,
        ..TrainConfig::default()
    };
    for (json, recorded) in [("{}", false), (&*with_alpha("odometry", 0.05), true)] {
        let mut task = grid(json);
        let mut agent = Agent::new(
            &AgentConfig::default(),
            task.state_space(),
            task.n_actions(),
            1,
        )
        .unwrap();
        let record = train(&mut task, &mut agent, &config, 3).unwrap();
        let last = record.episode_stats.last().unwrap();
        match last.localisation_error {
            None => assert!(!recorded),
            Some(mean) => {
                assert!(recorded);
                // The task's per-step errors of the last episode, averaged independently.
                let e = task.localisation_errors();
                assert_eq!(e.len(), last.learning_steps);
                let expected = e.iter().sum::<f64>() / e.len() as f64;
                assert!((mean - expected).abs() < 1e-12, "{mean} vs {expected}");
            }
        }
    }
}

#[test]
fn bad_localisation_settings_are_rejected_by_name() {
    let e = GridTaskConfig::from_json(r#"{"pose_source": "gps"}"#).unwrap_err();
    assert!(
        matches!(&e, SimError::Config { message, .. } if message.contains("gps")
            && message.contains("truth")),
        "{e}"
    );
    let field = |config: GridTaskConfig| match GridTask::new(maze(), config) {
        Err(SimError::InvalidParameter { name, .. }) => name,
        other => panic!("expected an invalid parameter, got {other:?}"),
    };
    for (i, bad) in [f64::NAN, -0.1, f64::INFINITY].into_iter().enumerate() {
        let mut config = GridTaskConfig::default();
        config.odometry.alpha[i] = bad;
        assert_eq!(field(config), format!("odometry.alpha[{i}]"));
    }
    let mut config = GridTaskConfig::default();
    config.mcl.particles = 0;
    assert_eq!(field(config), "mcl.particles");
    let mut config = GridTaskConfig::default();
    config.mcl.particles = usize::MAX;
    assert_eq!(field(config), "mcl.particles");
    let mut config = GridTaskConfig::default();
    config.mcl.sigma_hit = f64::NAN;
    assert_eq!(field(config), "mcl.sigma_hit");
    // The filter's map is checked when the task is built for the mcl source.
    let mut config = GridTaskConfig {
        pose_source: PoseSource::Mcl,
        ..GridTaskConfig::default()
    };
    config.mcl.free_clearance = 100.0;
    assert_eq!(field(config), "mcl.free_clearance");
    let wheels = WheelsTaskConfig::from_json(r#"{"mcl": {"particle": 3}}"#).unwrap_err();
    assert!(wheels.to_string().contains("particle"), "{wheels}");
}

#[test]
fn the_filter_models_the_tasks_odometry_noise_unless_told_otherwise() {
    let motion = |alpha: &str| {
        format!(
            r#"{{"pose_source": "mcl", "odometry": {{"alpha": [0.001, 0.001, 0.001, 0.001]}}, "mcl": {{"motion": {{"alpha": {alpha}}}}}}}"#
        )
    };
    let unset = with_alpha("mcl", 0.001);
    let same = motion("[0.001, 0.001, 0.001, 0.001]");
    let wide = motion("[0.05, 0.05, 0.05, 0.02]"); // DEFAULT_MOTION, a filter's on its own
    // Unset is the odometry's own model, bit for bit; another model is another filter.
    let (mut a, mut b, mut c) = (grid(&unset), grid(&same), grid(&wide));
    assert_eq!(rollout(&mut a, 3, 40), rollout(&mut b, 3, 40));
    assert_eq!(a.localisation_errors(), b.localisation_errors());
    rollout(&mut c, 3, 40);
    assert_ne!(a.localisation_errors(), c.localisation_errors());
    // Where it matters: a sparse scene (the robustness study's base, 7 sticks in 6 x 6 m),
    // where the 1 m sonar often sees nothing and a model wider than the robot's drift
    // spreads the particles for nothing. Mean error over seeds 0–7 of 200 random moves.
    let (matched, wider) = (sparse_mean_error(&unset), sparse_mean_error(&wide));
    // Measured: matched 0.50 m, wide 2.25 m.
    eprintln!("mean error in the scatter scene: matched {matched:.3} m, wide {wider:.3} m");
    assert!(matched < 0.5 * wider, "matched {matched} vs wide {wider}");
}

#[test]
fn silent_cones_make_the_filter_track_better_in_a_sparse_scene() {
    // The robustness study's base scene (7 sticks in 6 x 6 m) at its MCL point's odometry
    // noise: the 1 m sonar mostly reads its range, which the likelihood field ignores and
    // `free_space` weighs. Mean error over seeds 0-7 of 200 random moves.
    let error = |free_space: f64| {
        sparse_mean_error(&format!(
            r#"{{"pose_source": "mcl", "odometry": {{"alpha": [0.005, 0.005, 0.005, 0.005]}}, "mcl": {{"free_space": {free_space}}}}}"#
        ))
    };
    let (without, with) = (error(0.0), error(0.5));
    // Measured: 1.52 m without, 0.74 m with.
    eprintln!("mean error in the scatter scene: free_space 0 {without:.3} m, 0.5 {with:.3} m");
    assert!(
        with < 0.7 * without,
        "free_space 0.5: {with} vs 0: {without}"
    );
}
