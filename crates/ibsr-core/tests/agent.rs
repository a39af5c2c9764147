//! Agents and the training loop: presets, validation, determinism, thread-independence of
//! `run_many`, the goal modes, and that TOSL-iBSR actually learns the grid world.

mod common;

use common::step;
use ibsr_core::agent::InformedConfig;
use ibsr_core::gridworld::GridWorld;
use ibsr_core::select::{HeuristicSign, Selection};
use ibsr_core::train::{
    GoalMode, TrainConfig, run_many, run_range_with_progress, run_seeds, train,
};
use ibsr_core::{
    Agent, AgentConfig, Env, Error, LearnerKind, Selector, SelectorKind, StateSpace, TraceMode,
};

/// TOSL-iBSR with another `selection` and `heuristic_sign` than its defaults.
fn ibsr_with(selection: Selection, heuristic_sign: HeuristicSign) -> AgentConfig {
    let mut c = AgentConfig::tosl_ibsr();
    let Selector::Informed(informed) = &mut c.selector else {
        unreachable!("tosl-ibsr is informed")
    };
    (informed.selection, informed.heuristic_sign) = (selection, heuristic_sign);
    c
}

/// The robot starts under a wall that the heuristic pulls it into: it must learn to go round.
const CUP: &str = "\
......G.....
............
..########..
............
............
.....S......";

fn cup() -> GridWorld {
    GridWorld::parse(CUP).unwrap()
}

fn short(episodes: usize, steps: usize) -> TrainConfig {
    TrainConfig {
        episodes,
        steps_per_episode: steps,
        goal_mode: GoalMode::Latch { steps: 5 },
        record_trajectory: false,
        measure_time: false,
        trap_steps: 20,
    }
}

#[test]
fn presets_have_the_paper_defaults() {
    for name in AgentConfig::NAMES {
        let c = AgentConfig::by_name(name).unwrap();
        assert_eq!(c.name, name);
        let alpha = if name.contains("alpha0") { 0.0 } else { 0.1 };
        assert_eq!((c.alpha, c.gamma, c.lambda), (alpha, 0.9, 0.9));
        assert_eq!(c.trace_mode, TraceMode::Exact);
        c.validate().unwrap();
        // JSON round trip.
        assert_eq!(AgentConfig::from_json(&c.to_json()).unwrap(), c);
    }
    let q_sr = AgentConfig::q_sr();
    assert_eq!(q_sr.learner, LearnerKind::QLearning);
    assert_eq!(
        q_sr.selector,
        Selector::Boltzmann {
            temperature: 1.0,
            lrle: None
        }
    );
    let qb = AgentConfig::tosl_qbiassr();
    assert_eq!(
        (qb.learner, qb.selector.kind()),
        (LearnerKind::TrueOnlineSarsa, SelectorKind::QBiased)
    );
    assert!(matches!(
        qb.selector,
        Selector::QBiased {
            temperature: 1.0,
            lrle: Some(_),
            ..
        }
    ));
    let ib = AgentConfig::tosl_ibsr();
    let Selector::Informed(InformedConfig {
        heuristic_weight,
        heuristic_sign,
        selection,
        annealing,
        ..
    }) = ib.selector
    else {
        panic!("tosl-ibsr is informed: {:?}", ib.selector)
    };
    assert_eq!(
        (heuristic_weight, heuristic_sign, selection),
        (5.0, HeuristicSign::Subtract, Selection::Sample)
    );
    assert_eq!(
        (annealing.t_max(), annealing.t_min(), annealing.epsilon()),
        (1.0, 0.05, 0.001)
    );
    // The flat JSON form keeps the keys of every selector.
    let json: serde_json::Value = serde_json::from_str(&q_sr.to_json()).unwrap();
    assert_eq!(json["selector"], "boltzmann");
    assert_eq!(json["heuristic_weight"], 5.0);
    assert_eq!(json["lrle"], false);
    assert!(matches!(
        AgentConfig::by_name("sarsa"),
        Err(Error::InvalidConfig(_))
    ));
    assert_eq!(AgentConfig::by_name("TOSL_iBSR").unwrap(), ib);
}

#[test]
fn every_invalid_parameter_is_named() {
    let cases: Vec<(&str, &str)> = vec![
        (r#"{"alpha": 1.5}"#, "alpha"),
        (r#"{"alpha": -0.1}"#, "alpha"),
        (r#"{"gamma": 2}"#, "gamma"),
        (r#"{"lambda": -1}"#, "lambda"),
        (r#"{"temperature": -1}"#, "temperature"),
        (r#"{"heuristic_weight": -2}"#, "heuristic_weight"),
        (r#"{"t_max": -1}"#, "t_max"),
        (r#"{"t_min": 5}"#, "t_min"),
        (r#"{"epsilon": 1.5}"#, "epsilon"),
        (
            r#"{"trace_mode": {"truncated": {"max_states": 0, "min_trace": 0.01}}}"#,
            "max_states",
        ),
        (
            r#"{"trace_mode": {"truncated": {"max_states": 3, "min_trace": -0.01}}}"#,
            "min_trace",
        ),
        (r#"{"lrle": true}"#, "lrle"),
    ];
    for (json, name) in cases {
        match AgentConfig::tosl_ibsr().with_overrides_json(json) {
            Err(Error::InvalidParameter { name: n, .. }) => assert_eq!(n, name, "{json}"),
            other => panic!("{json}: expected InvalidParameter({name}), got {other:?}"),
        }
    }
    match AgentConfig::tosl_qbiassr().with_overrides_json(r#"{"lrle_window": 0}"#) {
        Err(Error::InvalidParameter { name, .. }) => assert_eq!(name, "lrle_window"),
        other => panic!("{other:?}"),
    }
    // Unknown fields, wrong types, non-objects, and NaN (not JSON) are configuration errors.
    for json in [
        r#"{"alpah": 0.1}"#,
        r#"{"alpha": "high"}"#,
        "[1]",
        r#"{"alpha": NaN}"#,
    ] {
        assert!(
            matches!(
                AgentConfig::q_sr().with_overrides_json(json),
                Err(Error::InvalidConfig(_))
            ),
            "{json}"
        );
    }
    // NaN set directly in Rust.
    let mut c = AgentConfig::q_sr();
    c.gamma = f64::NAN;
    assert!(matches!(
        c.validate(),
        Err(Error::InvalidParameter { name: "gamma", .. })
    ));
    let space = StateSpace::new(vec![3]).unwrap();
    assert!(matches!(
        Agent::new(&c, &space, 2, 0),
        Err(Error::InvalidParameter { name: "gamma", .. })
    ));
    // A table that could never be allocated.
    let huge = StateSpace::new(vec![1 << 14, 1 << 13]).unwrap(); // 2^27 states × 9 actions
    for preset in [AgentConfig::q_sr(), AgentConfig::tosl_ibsr()] {
        assert!(matches!(
            Agent::new(&preset, &huge, 9, 0),
            Err(Error::InvalidSize(_))
        ));
    }
    c.gamma = 0.9;
    c.initial_q = f64::INFINITY;
    assert!(matches!(
        Agent::new(&c, &space, 2, 0),
        Err(Error::InvalidParameter {
            name: "initial_q",
            ..
        })
    ));
}

#[test]
fn act_and_learn_reject_bad_indices() {
    let space = StateSpace::new(vec![3, 2]).unwrap();
    let mut agent = Agent::new(&AgentConfig::tosl_ibsr(), &space, 4, 1).unwrap();
    assert!(matches!(
        agent.act(6, &[0.0; 4]),
        Err(Error::StateOutOfRange { state: 6, .. })
    ));
    assert!(matches!(
        agent.act(0, &[0.0; 3]),
        Err(Error::ShapeMismatch { .. })
    ));
    assert!(matches!(
        agent.act(0, &[0.0, f64::NAN, 0.0, 0.0]),
        Err(Error::InvalidParameter { .. })
    ));
    assert!(matches!(
        agent.learn(&step(0, 4, 0.0, 1, 0)),
        Err(Error::ActionOutOfRange { .. })
    ));
    assert!(matches!(
        agent.learn(&step(0, 0, 0.0, 9, 0)),
        Err(Error::StateOutOfRange { .. })
    ));
    // Non-informed agents ignore the heuristic.
    let mut q_sr = Agent::new(&AgentConfig::q_sr(), &space, 4, 1).unwrap();
    assert!(q_sr.act(0, &[]).unwrap() < 4);
}

#[test]
fn informed_selection_follows_the_heuristic() {
    // With Q = 0 and argmax, the action of smallest I is chosen; with the paper's sign, the
    // largest.
    let space = StateSpace::new(vec![1]).unwrap();
    let h = [3.0, 1.0, 2.0];
    let c = ibsr_with(Selection::Argmax, HeuristicSign::Subtract);
    let mut agent = Agent::new(&c, &space, 3, 0).unwrap();
    assert_eq!(agent.act(0, &h).unwrap(), 1);
    let c = ibsr_with(Selection::Argmax, HeuristicSign::PaperLiteral);
    let mut agent = Agent::new(&c, &space, 3, 0).unwrap();
    assert_eq!(agent.act(0, &h).unwrap(), 0);
    // Annealing runs per act (T ← T (1 − ε) from T_max = 1, ε = 0.001) and resets per
    // episode.
    assert_eq!(agent.temperature(), 1.0 * (1.0 - 0.001));
    agent.act(0, &h).unwrap();
    assert_eq!(agent.temperature(), 1.0 * (1.0 - 0.001) * (1.0 - 0.001));
    agent.begin_episode();
    assert_eq!(agent.temperature(), 1.0);
}

#[test]
fn identical_seeds_give_identical_runs() {
    for config in [
        AgentConfig::q_sr(),
        AgentConfig::tosl_qbiassr(),
        AgentConfig::tosl_ibsr(),
    ] {
        let run = |seed| {
            let mut env = cup();
            let mut agent = Agent::new(&config, env.state_space(), 9, seed).unwrap();
            let rec = train(&mut env, &mut agent, &short(3, 300), seed).unwrap();
            (agent.q().to_vec(), rec)
        };
        let (q1, r1) = run(5);
        let (q2, r2) = run(5);
        assert_eq!(q1, q2);
        assert_eq!(r1, r2);
        let (q3, _) = run(6);
        assert_ne!(
            q1, q3,
            "{}: another seed should explore differently",
            config.name
        );
    }
}

#[test]
fn timing_changes_no_result() {
    let config = AgentConfig::tosl_ibsr();
    let run = |measure_time| {
        let mut env = cup();
        let mut agent = Agent::new(&config, env.state_space(), 9, 3).unwrap();
        let mut tc = short(2, 400);
        tc.measure_time = measure_time;
        let rec = train(&mut env, &mut agent, &tc, 3).unwrap();
        (
            agent.q().to_vec(),
            rec.rewards,
            rec.episode_stats,
            rec.timing,
        )
    };
    let (q1, r1, s1, t1) = run(true);
    let (q2, r2, s2, t2) = run(false);
    assert_eq!((q1, r1, s1), (q2, r2, s2));
    assert!(t1.total_seconds > 0.0 && t1.learner_seconds > 0.0);
    assert!(t1.wall_total_seconds > 0.0 && t1.wall_learner_seconds > 0.0);
    // The parts are timed inside the whole, on both clocks.
    assert!(t1.learner_seconds + t1.env_seconds <= t1.total_seconds);
    assert!(t1.wall_learner_seconds + t1.wall_env_seconds <= t1.wall_total_seconds);
    assert_eq!((t2.total_seconds, t2.wall_total_seconds), (0.0, 0.0));
    assert_eq!(t1.steps, t2.steps);
}

#[test]
fn run_many_is_independent_of_threads() {
    let config = AgentConfig::tosl_qbiassr();
    let tc = short(2, 200);
    let one = run_many(5, 42, 1, |_| Ok(cup()), &config, &tc).unwrap();
    let finished = std::sync::atomic::AtomicUsize::new(0);
    let two = run_range_with_progress(0..5, 42, 2, |_| Ok(cup()), &config, &tc, &|n| {
        finished.fetch_max(n, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(one, two);
    assert_eq!(finished.into_inner(), 5);
    // Run i is reproducible alone with run_seeds.
    let (train_seed, agent_seed) = run_seeds(42, 3);
    let mut env = cup();
    let mut agent = Agent::new(&config, env.state_space(), 9, agent_seed).unwrap();
    assert_eq!(
        train(&mut env, &mut agent, &tc, train_seed).unwrap(),
        one[3]
    );
    // Runs differ from each other.
    assert_ne!(one[0].rewards, one[1].rewards);
    // A range of the batch is that part of the batch: run i keeps the seeds of run i.
    let finished = std::sync::atomic::AtomicUsize::new(0);
    let tail = run_range_with_progress(3..5, 42, 2, |_| Ok(cup()), &config, &tc, &|_| {
        finished.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(tail, one[3..]);
    assert_eq!(finished.into_inner(), 2);
    assert!(
        run_range_with_progress(2..2, 42, 2, |_| Ok(cup()), &config, &tc, &|_| {})
            .unwrap()
            .is_empty()
    );
    // An environment error is reported, not a panic.
    let err = run_many(
        3,
        1,
        2,
        |i| {
            if i == 1 {
                Err(Error::Env("no".into()))
            } else {
                Ok(cup())
            }
        },
        &config,
        &tc,
    );
    assert!(matches!(err, Err(Error::Env(_))));
}

#[test]
fn record_shapes_and_running_mean() {
    let mut env = cup();
    let mut agent = Agent::new(&AgentConfig::tosl_ibsr(), env.state_space(), 9, 1).unwrap();
    let mut tc = short(3, 250);
    tc.record_trajectory = true;
    let rec = train(&mut env, &mut agent, &tc, 1).unwrap();
    assert_eq!(rec.rewards.len(), 750);
    assert_eq!(rec.average_reward.len(), 750);
    for e in 0..3 {
        let r = rec.episode_rewards(e);
        let avg = rec.episode_average_reward(e);
        for t in [0, 10, 249] {
            let mean = r[..=t].iter().sum::<f64>() / (t + 1) as f64;
            assert!((avg[t] - mean).abs() < 1e-12);
        }
        let st = &rec.episode_stats[e];
        assert_eq!(st.collisions, r.iter().filter(|&&x| x == -10.0).count());
        let traj = &rec.trajectories.as_ref().unwrap()[e];
        assert_eq!(traj.actions.len(), st.learning_steps);
        assert_eq!(traj.positions.len(), st.learning_steps + 1);
        // Path length: 0.5 m per straight move, 0.5·√2 per diagonal one, 0 for a bump or stay.
        let len: f64 = traj
            .positions
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum();
        assert!((len - st.path_length).abs() < 1e-9);
        if let Some(g) = st.first_goal_step {
            // Latch: after more than 5 consecutive goal steps, +R for the rest of the episode.
            assert!(r[g..].iter().take(6).all(|&x| x == 10.0));
            assert!(st.learning_steps < 250);
            assert!(r[st.learning_steps..].iter().all(|&x| x == 10.0));
        }
    }
}

#[test]
fn restart_mode_returns_to_start() {
    let mut env = GridWorld::parse("S.G").unwrap();
    // Argmax heads E at once: the goal every 2 steps.
    let c = ibsr_with(Selection::Argmax, HeuristicSign::Subtract);
    let mut agent = Agent::new(&c, env.state_space(), 9, 1).unwrap();
    let mut tc = short(1, 10);
    tc.goal_mode = GoalMode::Restart;
    tc.record_trajectory = true;
    let rec = train(&mut env, &mut agent, &tc, 1).unwrap();
    assert_eq!(
        rec.rewards,
        vec![0.0, 10.0, 0.0, 10.0, 0.0, 10.0, 0.0, 10.0, 0.0, 10.0]
    );
    assert_eq!(rec.episode_stats[0].first_goal_step, Some(1));
    assert_eq!(rec.episode_stats[0].goal_steps, 5);
    assert_eq!(rec.episode_stats[0].learning_steps, 10);
}

#[test]
fn argmax_stay_trap_is_detected() {
    // Paper-literal sign with argmax: the agent prefers the farthest neighbour; in a corridor
    // against the west edge with the goal east, "W" bumps (−10), so Q(W) drops and the next
    // farthest ... until "stay" (Q = 0, the current distance) wins for ever: a trap.
    let mut env = GridWorld::parse("S.......G").unwrap();
    let c = ibsr_with(Selection::Argmax, HeuristicSign::PaperLiteral);
    let mut agent = Agent::new(&c, env.state_space(), 9, 1).unwrap();
    let rec = train(&mut env, &mut agent, &short(1, 500), 1).unwrap();
    assert!(
        rec.episode_stats[0].trap_count >= 1,
        "{:?}",
        rec.episode_stats[0]
    );
    assert!(!rec.episode_stats[0].goal_reached);
}

/// A wall blocks the straight line from start to goal: the example's 12 × 8 grid.
const WALL: &str = include_str!("../examples/wall_12x8.txt");

/// TOSL-iBSR learns: over 10 seeds, the first arrival at the goal comes sooner in the last
/// episodes than in the first, and collisions fall.
#[test]
fn tosl_ibsr_learns_the_grid_world() {
    let tc = short(6, 1000);
    let grid = || GridWorld::parse(WALL);
    let records = run_many(10, 7, 2, |_| grid(), &AgentConfig::tosl_ibsr(), &tc).unwrap();
    let mean_first = |e: usize| {
        records
            .iter()
            .map(|r| r.episode_stats[e].first_goal_step.unwrap_or(1000) as f64)
            .sum::<f64>()
            / records.len() as f64
    };
    let mean_coll = |e: usize| {
        records
            .iter()
            .map(|r| r.episode_stats[e].collisions as f64)
            .sum::<f64>()
            / 10.0
    };
    let first = mean_first(0);
    let late = (mean_first(4) + mean_first(5)) / 2.0;
    assert!(
        late < 0.75 * first,
        "first episode {first}, last episodes {late}"
    );
    assert!(
        mean_coll(5) < 0.25 * mean_coll(0),
        "{} vs {}",
        mean_coll(5),
        mean_coll(0)
    );
    assert!(records.iter().all(|r| r.episode_stats[5].goal_reached));
}

#[test]
fn train_config_json_and_validation() {
    let paper = TrainConfig::paper();
    assert_eq!(
        (paper.episodes, paper.steps_per_episode, paper.goal_mode),
        (6, 3600, GoalMode::Latch { steps: 5 })
    );
    let json = serde_json::to_string(&paper).unwrap();
    assert!(
        json.contains(r#""goal_mode":{"latch":{"steps":5}}"#),
        "{json}"
    );
    assert_eq!(TrainConfig::from_json(&json).unwrap(), paper);
    let restart = json.replace(r#"{"latch":{"steps":5}}"#, r#""restart""#);
    assert_eq!(
        TrainConfig::from_json(&restart).unwrap().goal_mode,
        GoalMode::Restart
    );
    assert!(matches!(
        TrainConfig::from_json(&json.replace("episodes", "epsiodes")),
        Err(Error::InvalidConfig(_))
    ));
    assert!(matches!(
        TrainConfig::from_json(&json.replace(r#""episodes":6"#, r#""episodes":0"#)),
        Err(Error::InvalidParameter {
            name: "episodes",
            ..
        })
    ));
    // A mismatched environment is refused.
    let mut env = GridWorld::parse("S.G").unwrap();
    let space = StateSpace::new(vec![4]).unwrap();
    let mut agent = Agent::new(&AgentConfig::q_sr(), &space, 9, 0).unwrap();
    assert!(matches!(
        train(&mut env, &mut agent, &paper, 0),
        Err(Error::ShapeMismatch {
            name: "environment",
            ..
        })
    ));
}

/// Regression: an agent configured with a huge LRLE window panicked while being built.
#[test]
fn issue_agent_with_huge_lrle_window_panicked() {
    let config = AgentConfig::tosl_qbiassr()
        .with_overrides_json(r#"{"lrle_window": 18446744073709551615}"#)
        .unwrap();
    let mut env = cup();
    let mut agent = Agent::new(&config, env.state_space(), env.n_actions(), 3).unwrap();
    let record = train(&mut env, &mut agent, &short(1, 50), 3).unwrap();
    assert_eq!(record.rewards.len(), 50);
    assert_eq!(agent.temperature(), 1.0); // T0 of tosl-qbiassr
}

/// Regression: in the grid world a blocked move made while standing on the goal cell paid
/// −R although the step still ended at the goal (`terminated`); the goal latch then logged the
/// rest of the episode at −R instead of +R (docs/design.md §7). The goal reward takes precedence,
/// as in the simulator's rewards and the reference framework.
#[test]
fn issue_bump_at_goal_paid_minus_r_and_latched_it() {
    // The goal is in a corridor's end: from it, every move but W and stay is blocked.
    let mut env = GridWorld::parse("S..G").unwrap();
    env.reset(0).unwrap();
    for _ in 0..3 {
        env.step(0).unwrap(); // E
    }
    assert_eq!(env.cell(), env.goal());
    let t = env.step(0).unwrap(); // E into the boundary, still on the goal
    assert!(t.collision && t.terminated);
    assert_eq!(t.reward, 10.0);
    // Latched episodes are logged at +R, whatever the last goal step did.
    for seed in 0..30 {
        let mut env = GridWorld::parse("S..G").unwrap();
        let mut agent = Agent::new(
            &AgentConfig::q_sr(),
            env.state_space(),
            env.n_actions(),
            seed,
        )
        .unwrap();
        let rec = train(&mut env, &mut agent, &short(2, 200), seed).unwrap();
        for (e, st) in rec.episode_stats.iter().enumerate() {
            if st.learning_steps < 200 {
                let latched = &rec.episode_rewards(e)[st.learning_steps..];
                assert!(
                    latched.iter().all(|&r| r == 10.0),
                    "seed {seed}: {latched:?}"
                );
            }
        }
    }
}

/// A grid world whose environment may cut episodes short (`truncated`) every
/// `truncate_every` steps, or fail with [`Jammed`] at its `jam_at`-th step (or at reset if 0).
struct FaultyGrid {
    grid: GridWorld,
    truncate_every: Option<usize>,
    jam_at: Option<usize>,
    steps: usize,
}

impl FaultyGrid {
    fn new(grid: GridWorld) -> Self {
        Self {
            grid,
            truncate_every: None,
            jam_at: None,
            steps: 0,
        }
    }
}

impl Env for FaultyGrid {
    fn state_space(&self) -> &StateSpace {
        self.grid.state_space()
    }
    fn n_actions(&self) -> usize {
        self.grid.n_actions()
    }
    fn reset(&mut self, seed: u64) -> ibsr_core::Result<usize> {
        if self.jam_at == Some(0) {
            return Err(Error::env(Jammed { at_step: 0 }));
        }
        // Truncation counts the steps of an episode; a jam, the steps since creation.
        if self.truncate_every.is_some() {
            self.steps = 0;
        }
        self.grid.reset(seed)
    }
    fn step(&mut self, action: usize) -> ibsr_core::Result<ibsr_core::Transition> {
        self.steps += 1;
        if self.jam_at == Some(self.steps) {
            return Err(Error::env(Jammed {
                at_step: self.steps,
            }));
        }
        let mut t = self.grid.step(action)?;
        if let Some(every) = self.truncate_every {
            t.truncated = self.steps.is_multiple_of(every);
        }
        Ok(t)
    }
    fn heuristic(&self, out: &mut [f64]) {
        self.grid.heuristic(out)
    }
    fn position(&self) -> [f64; 2] {
        self.grid.position()
    }
}

const TRUNCATED_GRID: &str = "S....\n.....\n....G";

/// 12 steps of Q-SR on a grid world whose environment truncates every 4 steps, trajectory on.
fn truncated_every_4_steps_run() -> ibsr_core::train::RunRecord {
    let mut env = FaultyGrid {
        truncate_every: Some(4),
        ..FaultyGrid::new(GridWorld::parse(TRUNCATED_GRID).unwrap())
    };
    let mut agent = Agent::new(&AgentConfig::q_sr(), env.state_space(), 9, 5).unwrap();
    let mut tc = short(1, 12);
    tc.goal_mode = GoalMode::Continue;
    tc.record_trajectory = true;
    train(&mut env, &mut agent, &tc, 5).unwrap()
}

/// Regression: after the environment truncated an episode and was reset, the recorded
/// trajectory did not get the new start (a restart at the goal does get it), so the positions
/// after it were not where the robot was: the jump back to the start vanished and
/// `positions`/`states` no longer matched the actions. Every restart, whatever its cause, now
/// appends the new start.
#[test]
fn issue_truncation_restarts_were_missing_from_the_trajectory() {
    let start = {
        let mut g = GridWorld::parse(TRUNCATED_GRID).unwrap();
        g.reset(0).unwrap();
        (g.position(), g.state_space().index(&g.start()).unwrap())
    };
    let rec = truncated_every_4_steps_run();
    let traj = &rec.trajectories.as_ref().unwrap()[0];
    // Start, then per step the position reached; after steps 4, 8 and 12 the new start.
    assert_eq!(traj.actions.len(), 12);
    assert_eq!(traj.positions.len(), 12 + 1 + 3);
    assert_eq!(traj.states.len(), traj.positions.len());
    for k in [0, 5, 10, 15] {
        assert_eq!((traj.positions[k], traj.states[k]), start, "entry {k}");
    }
    assert_eq!(traj.restarts, vec![5, 10, 15]);
}

/// With restarts, the Python bindings packed `positions` into `steps + 1` rows as if there were
/// none: every restart shifted the later rows by one and the tail was cut off. The step-aligned
/// view has exactly one row per step plus the start, the start again after each restart.
#[test]
fn issue_restart_trajectories_were_misaligned_with_steps() {
    let rec = truncated_every_4_steps_run();
    let traj = &rec.trajectories.as_ref().unwrap()[0];
    let aligned: Vec<[f64; 2]> = traj.after_each_step().collect();
    assert_eq!(aligned.len(), traj.actions.len() + 1);
    // Independent expectation: drop, by hand, the arrival entry before each restart entry.
    let mut expected = traj.positions.clone();
    for &r in traj.restarts.iter().rev() {
        expected.remove(r - 1);
    }
    assert_eq!(aligned, expected);
    // After steps 4, 8 and 12 the robot is back at the start.
    for k in [0, 4, 8, 12] {
        assert_eq!(aligned[k], traj.positions[0], "after step {k}");
    }
}

/// The environment's own error type, to check that it survives the training loop.
#[derive(Debug, PartialEq)]
struct Jammed {
    at_step: usize,
}

impl std::fmt::Display for Jammed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "wheels jammed at step {}", self.at_step)
    }
}

impl std::error::Error for Jammed {}

#[test]
fn an_environment_error_keeps_its_source() {
    use std::error::Error as _;
    for fail_at in [0, 7] {
        let mut env = FaultyGrid {
            jam_at: Some(fail_at),
            ..FaultyGrid::new(cup())
        };
        let mut agent = Agent::new(&AgentConfig::tosl_ibsr(), env.state_space(), 9, 1).unwrap();
        let err = train(&mut env, &mut agent, &short(1, 20), 1).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!("environment error: wheels jammed at step {fail_at}")
        );
        let source = err.source().expect("the environment's error is the source");
        assert_eq!(
            source.downcast_ref::<Jammed>(),
            Some(&Jammed { at_step: fail_at })
        );
    }
}
