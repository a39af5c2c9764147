//! The training loop and the run record (docs/design.md §7), and independent runs in parallel.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::agent::{Agent, AgentConfig};
use crate::clock::{Spent, Stamp};
use crate::env::Env;
use crate::error::{Error, Result};
use crate::learner::Step;
use crate::rng::Rng;

/// The most steps one run or one evaluation records: `episodes × steps_per_episode` of
/// [`TrainConfig`] (a run keeps two `f64` per step, 4 GiB at the limit) and `episodes × steps`
/// of [`crate::evaluate()`] (one position per step). Checked before anything is allocated.
pub const MAX_RECORDED_STEPS: usize = 1 << 28;

/// The most runs one call of [`run_many`] or [`run_range_with_progress`] makes (each run
/// returns a record; a billion of them would not fit in memory).
pub const MAX_RUNS: usize = 1 << 20;

/// The most steps one batch of runs records, over all its runs: `n_runs × episodes ×
/// steps_per_episode` (16 GiB of records at the limit).
pub const MAX_BATCH_RECORDED_STEPS: usize = 1 << 30;

/// The most worker threads one batch of runs may ask for: each is an OS thread with its own
/// stack, and a request of millions would exhaust the process's address space or thread
/// limit while the pool starts (far beyond any machine's cores, so never a real constraint).
pub const MAX_THREADS: usize = 4096;

/// `Ok(a × b)` if it is at most [`MAX_RECORDED_STEPS`], else [`Error::InvalidParameter`]
/// naming `name` (the product, as the user spells it) and the limit.
pub(crate) fn check_recorded_steps(name: &'static str, a: usize, b: usize) -> Result<usize> {
    a.checked_mul(b)
        .filter(|&n| n <= MAX_RECORDED_STEPS)
        .ok_or_else(|| {
            Error::invalid(
                name,
                format!("{a} × {b}"),
                "must not exceed 268435456 = 2^28 recorded steps (train::MAX_RECORDED_STEPS)",
            )
        })
}

/// What happens when the goal is reached (`Transition::terminated`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum GoalMode {
    /// The reference framework's latch: the goal step is learned as terminal and the robot goes
    /// on from the goal; after more than `steps` consecutive steps at the goal it stops, and
    /// the rest of the episode is logged at the last goal step's reward, without learning.
    Latch {
        /// Consecutive steps at the goal before the latch closes (the reference uses 5).
        steps: usize,
    },
    /// The goal step is learned as terminal, the traces are cut, the environment is reset to
    /// its start, and learning continues until the episode's step budget is spent.
    Restart,
    /// The goal is not treated as terminal: the step is learned with bootstrapping and the
    /// episode goes on (a continuing task).
    Continue,
}

impl GoalMode {
    /// The mode called `name` (`"latch"`, `"restart"` or `"continue"`, as the Python API and
    /// the JSON form spell them); `latch_steps` is the latch's `steps` (ignored otherwise).
    ///
    /// ```
    /// use ibsr_core::GoalMode;
    /// assert_eq!(GoalMode::parse("latch", 5)?, GoalMode::Latch { steps: 5 });
    /// assert_eq!(GoalMode::parse("restart", 5)?, GoalMode::Restart);
    /// assert!(GoalMode::parse("stop", 5).is_err());
    /// # Ok::<(), ibsr_core::Error>(())
    /// ```
    pub fn parse(name: &str, latch_steps: usize) -> Result<Self> {
        match name {
            "latch" => Ok(GoalMode::Latch { steps: latch_steps }),
            "restart" => Ok(GoalMode::Restart),
            "continue" => Ok(GoalMode::Continue),
            other => Err(Error::invalid(
                "goal_mode",
                format!("{other:?}"),
                "must be \"latch\", \"restart\" or \"continue\"",
            )),
        }
    }
}

/// How a run is trained. Serialises with unknown fields rejected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Number of episodes (≥ 1); Q carries over between them.
    pub episodes: usize,
    /// Steps per episode (≥ 1).
    pub steps_per_episode: usize,
    /// What happens at the goal.
    pub goal_mode: GoalMode,
    /// Keep every position, state and action.
    pub record_trajectory: bool,
    /// Time the learner and the environment, in CPU time of the run's thread and in wall
    /// time ([`Timing`]; changes no result).
    pub measure_time: bool,
    /// A "trap" is this many consecutive steps choosing the same action in the same state with
    /// zero reward (e.g. "stay" in open space under argmax selection); each such run of
    /// steps counts once. 0 disables the detector.
    #[serde(default = "default_trap_steps")]
    pub trap_steps: usize,
}

fn default_trap_steps() -> usize {
    20
}

impl TrainConfig {
    /// The paper's protocol: 6 episodes × 3600 steps, goal latch after 5 steps, timing on.
    pub fn paper() -> Self {
        TrainConfig {
            episodes: 6,
            steps_per_episode: 3600,
            goal_mode: GoalMode::Latch { steps: 5 },
            record_trajectory: false,
            measure_time: true,
            trap_steps: default_trap_steps(),
        }
    }

    /// `episodes` episodes of `steps_per_episode` steps with `goal_mode`, the rest as in
    /// [`TrainConfig::paper`], validated.
    pub fn new(episodes: usize, steps_per_episode: usize, goal_mode: GoalMode) -> Result<Self> {
        let config = TrainConfig {
            episodes,
            steps_per_episode,
            goal_mode,
            ..TrainConfig::paper()
        };
        config.validate()?;
        Ok(config)
    }

    /// Checks the configuration.
    pub fn validate(&self) -> Result<()> {
        if self.episodes == 0 {
            return Err(Error::invalid("episodes", 0, "must be at least 1"));
        }
        if self.steps_per_episode == 0 {
            return Err(Error::invalid("steps_per_episode", 0, "must be at least 1"));
        }
        check_recorded_steps(
            "episodes × steps_per_episode",
            self.episodes,
            self.steps_per_episode,
        )?;
        Ok(())
    }

    /// A configuration from JSON (unknown fields rejected), validated.
    pub fn from_json(json: &str) -> Result<Self> {
        let c: TrainConfig =
            serde_json::from_str(json).map_err(|e| Error::InvalidConfig(e.to_string()))?;
        c.validate()?;
        Ok(c)
    }
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self::paper()
    }
}

/// Per-episode figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeStats {
    /// Step (0-based, within the episode) of the first arrival at the goal.
    pub first_goal_step: Option<usize>,
    /// Whether the goal was reached at all.
    pub goal_reached: bool,
    /// Number of steps that ended at the goal (arrivals and stays).
    pub goal_steps: usize,
    /// Number of steps with a collision.
    pub collisions: usize,
    /// Distance travelled, metres (sum of position changes between steps).
    pub path_length: f64,
    /// Number of detected traps (see [`TrainConfig::trap_steps`]).
    pub trap_count: usize,
    /// Sum of the episode's logged rewards.
    pub total_reward: f64,
    /// The running mean of reward at the episode's last step.
    pub final_average_reward: f64,
    /// Steps actually simulated and learned (the rest, if any, were latched at the goal).
    pub learning_steps: usize,
    /// Mean over the simulated steps of the environment's [`Env::localisation_error`] (m);
    /// `None` for an environment that sees its true pose.
    #[serde(default)]
    pub localisation_error: Option<f64>,
}

/// Positions, states and actions of one episode (recorded on request). `positions[0]` and
/// `states[0]` are the start; each simulated step appends its action and the position and
/// state it reached. Each restart inside the episode (the `restart` goal mode, or a
/// truncation by the environment) then also appends the new start, so `positions` and
/// `states` hold `actions.len() + 1 + restarts` entries and, without restarts, `actions[t]`
/// was taken from `states[t]`. Latched steps append nothing. [`Trajectory::restarts`] says
/// where the restart entries are, and [`Trajectory::after_each_step`] gives the step-aligned
/// view.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Trajectory {
    /// Robot positions, metres.
    pub positions: Vec<[f64; 2]>,
    /// State indices.
    pub states: Vec<usize>,
    /// Actions.
    pub actions: Vec<usize>,
    /// Indices into `positions`/`states` of the entries a restart appended (each follows the
    /// entry of the step that ended at the goal or was truncated), in increasing order.
    #[serde(default)]
    pub restarts: Vec<usize>,
}

impl Trajectory {
    /// The positions step by step: entry `k` is where the robot was after `k` simulated steps
    /// (entry 0 the start), one per action plus one. After a step that restarted the episode
    /// it is the start the robot was put back at, so the arrival of that step is left out.
    pub fn after_each_step(&self) -> impl Iterator<Item = [f64; 2]> + '_ {
        let mut restarts = self.restarts.iter().peekable();
        self.positions
            .iter()
            .enumerate()
            .filter_map(move |(i, &p)| {
                // Skip entry i when entry i + 1 is a restart: the restart replaces it.
                if restarts.peek().is_some_and(|&&r| r == i + 1) {
                    restarts.next();
                    None
                } else {
                    Some(p)
                }
            })
    }
}

/// The time a run took, seconds (0 when not measured): CPU time of the thread that ran it
/// ([`crate::clock::thread_cpu_time`], which a loaded machine does not inflate) and, apart,
/// wall-clock time (which it does). Reading the clocks costs a little of both, inside the
/// timed sections.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Timing {
    /// CPU time in the agent (selection and learning).
    pub learner_seconds: f64,
    /// CPU time in the environment (reset, step, heuristic).
    pub env_seconds: f64,
    /// CPU time of the whole run.
    pub total_seconds: f64,
    /// Wall time in the agent.
    #[serde(default)]
    pub wall_learner_seconds: f64,
    /// Wall time in the environment.
    #[serde(default)]
    pub wall_env_seconds: f64,
    /// Wall time of the whole run.
    #[serde(default)]
    pub wall_total_seconds: f64,
    /// Number of simulated steps (the denominator for per-step costs).
    pub steps: usize,
}

/// Everything one run produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// The agent's configuration name.
    pub agent: String,
    /// The seed the run was trained with.
    pub seed: u64,
    /// Number of episodes.
    pub episodes: usize,
    /// Steps per episode.
    pub steps_per_episode: usize,
    /// Logged reward of every step, episode-major (`episodes × steps_per_episode`).
    pub rewards: Vec<f64>,
    /// Running mean of reward from step 0 of each episode (same shape as `rewards`): the
    /// paper's "average reward" curve.
    pub average_reward: Vec<f64>,
    /// Per-episode figures.
    pub episode_stats: Vec<EpisodeStats>,
    /// Per-episode trajectories, if recorded.
    pub trajectories: Option<Vec<Trajectory>>,
    /// CPU time.
    pub timing: Timing,
}

impl RunRecord {
    /// The rewards of episode `e`.
    pub fn episode_rewards(&self, e: usize) -> &[f64] {
        &self.rewards[e * self.steps_per_episode..(e + 1) * self.steps_per_episode]
    }

    /// The average-reward curve of episode `e`.
    pub fn episode_average_reward(&self, e: usize) -> &[f64] {
        &self.average_reward[e * self.steps_per_episode..(e + 1) * self.steps_per_episode]
    }
}

/// [`Error::ShapeMismatch`] unless `env` has the agent's state space and number of actions.
pub(crate) fn check_env_fits<E: Env + ?Sized>(env: &E, agent: &Agent) -> Result<()> {
    if env.state_space() != agent.state_space() || env.n_actions() != agent.n_actions() {
        return Err(Error::ShapeMismatch {
            name: "environment",
            expected: format!(
                "the agent's state space {:?} and {} actions",
                agent.state_space().sizes(),
                agent.n_actions()
            ),
            actual: format!(
                "state space {:?} and {} actions",
                env.state_space().sizes(),
                env.n_actions()
            ),
        });
    }
    Ok(())
}

/// Adds the CPU and wall time of `f` to `acc` when timing is on.
#[inline]
fn timed<T>(on: bool, acc: &mut Spent, f: impl FnOnce() -> T) -> T {
    if on {
        let t0 = Stamp::now();
        let out = f();
        *acc += t0.elapsed();
        out
    } else {
        f()
    }
}

/// Detects "same action in the same state with zero reward" runs.
struct TrapDetector {
    threshold: usize,
    last: Option<(usize, usize)>,
    run: usize,
}

impl TrapDetector {
    /// Returns true when a run reaches the threshold (once per run).
    fn observe(&mut self, s: usize, a: usize, r: f64) -> bool {
        if self.threshold == 0 {
            return false;
        }
        if r != 0.0 {
            self.last = None;
            self.run = 0;
            return false;
        }
        if self.last == Some((s, a)) {
            self.run += 1;
        } else {
            self.last = Some((s, a));
            self.run = 1;
        }
        self.run == self.threshold
    }
}

/// Trains `agent` on `env` for `config.episodes` episodes (docs/design.md §7). Episode `e` resets
/// the environment with seed `Rng::derive(seed, e)`'s first output (restarts inside the
/// episode draw the following outputs); the agent's own RNG continues across episodes.
///
/// Per step: the agent acts in `s`, the environment steps, and the agent learns from
/// `(s, a, r, s', a')`, choosing `a'` before the update when it is on-policy (Sarsa) and after
/// it otherwise (Q-learning), so Q-learning selects with the freshest table.
pub fn train<E: Env + ?Sized>(
    env: &mut E,
    agent: &mut Agent,
    config: &TrainConfig,
    seed: u64,
) -> Result<RunRecord> {
    train_cancellable(env, agent, config, seed, &AtomicBool::new(false))
}

/// [`train`] that stops with [`Error::Cancelled`] at the first step after `cancel` is set
/// (docs/design.md §9: Ctrl-C takes effect within one environment step, not one run). The
/// flag is only read: a run that is not cancelled gives exactly [`train`]'s record.
pub fn train_cancellable<E: Env + ?Sized>(
    env: &mut E,
    agent: &mut Agent,
    config: &TrainConfig,
    seed: u64,
    cancel: &AtomicBool,
) -> Result<RunRecord> {
    config.validate()?;
    check_env_fits(env, agent)?;
    let on = config.measure_time;
    let run_start = Stamp::now();
    let (mut t_learn, mut t_env) = (Spent::default(), Spent::default());
    let n_steps = config.steps_per_episode;
    // The records grow one episode at a time (reserved as they are used, not for the whole
    // run up front), and a reservation that fails is an error, not an abort.
    let mut rewards = Vec::new();
    let mut average_reward = Vec::new();
    let mut episode_stats = Vec::new();
    let mut trajectories = config.record_trajectory.then(Vec::new);
    let mut heuristic = vec![0.0; agent.n_actions()];
    let uses_heuristic = agent.uses_heuristic();
    let on_policy = agent.is_on_policy();
    let mut simulated = 0usize;

    // Selects in `s` after refreshing the heuristic of the environment's current state.
    macro_rules! act {
        ($s:expr) => {{
            if uses_heuristic {
                timed(on, &mut t_env, || env.heuristic(&mut heuristic));
            }
            timed(on, &mut t_learn, || agent.act($s, &heuristic))?
        }};
    }

    for episode in 0..config.episodes {
        for record in [&mut rewards, &mut average_reward] {
            record.try_reserve(n_steps).map_err(|_| {
                Error::InvalidSize(format!(
                    "the records of episode {episode} ({n_steps} steps) do not fit in memory"
                ))
            })?;
        }
        let mut seeds = Rng::derive(seed, episode as u64);
        let mut s = timed(on, &mut t_env, || env.reset(seeds.next_u64()))?;
        agent.state_space().check_state(s)?;
        agent.begin_episode();
        let mut position = env.position();
        let mut trajectory = Trajectory::default();
        if config.record_trajectory {
            trajectory.positions.push(position);
            trajectory.states.push(s);
        }
        let mut stats = EpisodeStats {
            first_goal_step: None,
            goal_reached: false,
            goal_steps: 0,
            collisions: 0,
            path_length: 0.0,
            trap_count: 0,
            total_reward: 0.0,
            final_average_reward: 0.0,
            learning_steps: 0,
            localisation_error: None,
        };
        let mut traps = TrapDetector {
            threshold: config.trap_steps,
            last: None,
            run: 0,
        };
        let mut goal_streak = 0usize;
        let mut latched: Option<f64> = None;
        let mut sum = 0.0;
        let mut a = act!(s);
        // Back to the start inside the episode (a goal restart or an environment truncation):
        // the next state and action come from a fresh reset, recorded as a restart entry.
        macro_rules! restart {
            () => {{
                s = timed(on, &mut t_env, || env.reset(seeds.next_u64()))?;
                agent.state_space().check_state(s)?;
                position = env.position();
                a = act!(s);
                if config.record_trajectory {
                    trajectory.restarts.push(trajectory.positions.len());
                    trajectory.positions.push(position);
                    trajectory.states.push(s);
                }
            }};
        }

        for t in 0..n_steps {
            // One relaxed load per step: nothing next to a simulated step.
            if cancel.load(Ordering::Relaxed) {
                return Err(Error::Cancelled);
            }
            let r = match latched {
                Some(r) => r,
                None => {
                    let tr = timed(on, &mut t_env, || env.step(a))?;
                    let s_next = agent.state_space().check_state(tr.next_state)?;
                    simulated += 1;
                    stats.learning_steps += 1;
                    let new_position = env.position();
                    stats.path_length +=
                        (new_position[0] - position[0]).hypot(new_position[1] - position[1]);
                    position = new_position;
                    stats.collisions += usize::from(tr.collision);
                    if let Some(error) = env.localisation_error() {
                        // A running sum here; divided by the steps at the episode's end.
                        *stats.localisation_error.get_or_insert(0.0) += error;
                    }
                    if traps.observe(s, a, tr.reward) {
                        stats.trap_count += 1;
                    }
                    if config.record_trajectory {
                        trajectory.actions.push(a);
                        trajectory.positions.push(position);
                        trajectory.states.push(s_next);
                    }
                    let goal = tr.terminated;
                    if goal {
                        stats.goal_steps += 1;
                        stats.first_goal_step.get_or_insert(t);
                        stats.goal_reached = true;
                    }
                    let terminal = goal && !matches!(config.goal_mode, GoalMode::Continue);
                    if terminal {
                        // No bootstrap from a terminal: a_next is not used.
                        let step = Step {
                            state: s,
                            action: a,
                            reward: tr.reward,
                            next_state: s_next,
                            next_action: 0,
                            terminal: true,
                        };
                        timed(on, &mut t_learn, || agent.learn(&step))?;
                        agent.end_trajectory();
                        goal_streak += 1;
                        match config.goal_mode {
                            GoalMode::Latch { steps } if goal_streak > steps => {
                                latched = Some(tr.reward);
                            }
                            GoalMode::Restart => restart!(),
                            _ => {
                                s = s_next;
                                a = act!(s);
                            }
                        }
                    } else {
                        goal_streak = 0;
                        let mut step = Step {
                            state: s,
                            action: a,
                            reward: tr.reward,
                            next_state: s_next,
                            next_action: 0,
                            terminal: false,
                        };
                        let a_next = if on_policy {
                            step.next_action = act!(s_next);
                            timed(on, &mut t_learn, || agent.learn(&step))?;
                            step.next_action
                        } else {
                            timed(on, &mut t_learn, || agent.learn(&step))?;
                            act!(s_next)
                        };
                        s = s_next;
                        a = a_next;
                        if tr.truncated {
                            // A time limit inside the environment: learned with bootstrap
                            // above, then the environment starts over.
                            agent.end_trajectory();
                            restart!();
                        }
                    }
                    tr.reward
                }
            };
            rewards.push(r);
            sum += r;
            average_reward.push(sum / (t + 1) as f64);
        }
        stats.total_reward = sum;
        stats.final_average_reward = sum / n_steps as f64;
        if let Some(total) = &mut stats.localisation_error {
            *total /= stats.learning_steps.max(1) as f64;
        }
        episode_stats.push(stats);
        if let Some(ts) = trajectories.as_mut() {
            ts.push(trajectory);
        }
    }
    let timing = if on {
        let total = run_start.elapsed();
        Timing {
            learner_seconds: t_learn.cpu.as_secs_f64(),
            env_seconds: t_env.cpu.as_secs_f64(),
            total_seconds: total.cpu.as_secs_f64(),
            wall_learner_seconds: t_learn.wall.as_secs_f64(),
            wall_env_seconds: t_env.wall.as_secs_f64(),
            wall_total_seconds: total.wall.as_secs_f64(),
            steps: simulated,
        }
    } else {
        Timing {
            steps: simulated,
            ..Timing::default()
        }
    };
    Ok(RunRecord {
        agent: agent.config().name.clone(),
        seed,
        episodes: config.episodes,
        steps_per_episode: n_steps,
        rewards,
        average_reward,
        episode_stats,
        trajectories,
        timing,
    })
}

/// The seeds of run `run` of a batch started from `base_seed`: `(train seed, agent seed)`.
/// [`run_many`] uses exactly these, so any single run can be repeated on its own.
pub fn run_seeds(base_seed: u64, run: usize) -> (u64, u64) {
    let mut rng = Rng::derive(base_seed, run as u64);
    (rng.next_u64(), rng.next_u64())
}

/// Trains run `run` of a batch: a fresh environment from `make_env(run)`, a fresh agent, the
/// seeds of [`run_seeds`].
pub fn run_one<E: Env>(
    run: usize,
    base_seed: u64,
    make_env: &(impl Fn(usize) -> Result<E> + ?Sized),
    agent_config: &AgentConfig,
    train_config: &TrainConfig,
) -> Result<RunRecord> {
    run_one_cancellable(
        run,
        base_seed,
        make_env,
        agent_config,
        train_config,
        &AtomicBool::new(false),
    )
}

/// [`run_one`] that stops with [`Error::Cancelled`] once `cancel` is set (see
/// [`train_cancellable`]).
fn run_one_cancellable<E: Env>(
    run: usize,
    base_seed: u64,
    make_env: &(impl Fn(usize) -> Result<E> + ?Sized),
    agent_config: &AgentConfig,
    train_config: &TrainConfig,
    cancel: &AtomicBool,
) -> Result<RunRecord> {
    if cancel.load(Ordering::Relaxed) {
        return Err(Error::Cancelled);
    }
    let (train_seed, agent_seed) = run_seeds(base_seed, run);
    let mut env = make_env(run)?;
    let mut agent = Agent::new(agent_config, env.state_space(), env.n_actions(), agent_seed)?;
    train_cancellable(&mut env, &mut agent, train_config, train_seed, cancel)
}

/// Checks a batch of `n_runs` runs of `train_config` against [`MAX_RUNS`] and
/// [`MAX_BATCH_RECORDED_STEPS`].
fn check_batch_size(n_runs: usize, train_config: &TrainConfig) -> Result<()> {
    if n_runs > MAX_RUNS {
        return Err(Error::invalid(
            "n_runs",
            n_runs,
            "must not exceed 1048576 = 2^20 runs per call (train::MAX_RUNS)",
        ));
    }
    let per_run = train_config.episodes * train_config.steps_per_episode;
    if per_run
        .checked_mul(n_runs)
        .is_none_or(|n| n > MAX_BATCH_RECORDED_STEPS)
    {
        return Err(Error::invalid(
            "n_runs",
            format!("{n_runs} (× {per_run} steps per run)"),
            "n_runs × episodes × steps_per_episode must not exceed 1073741824 = 2^30 recorded \
             steps (train::MAX_BATCH_RECORDED_STEPS)",
        ));
    }
    Ok(())
}

/// Runs `n_runs` independent seeded runs on a rayon pool of `threads` threads of its own (0:
/// as many as the machine has). Run `i` always uses [`run_seeds`]`(base_seed, i)`, so the records are identical
/// whatever `threads` is; they are returned in run order. The first error (by run index) is
/// returned if any run fails. `n_runs` is at most [`MAX_RUNS`], and the runs together record
/// at most [`MAX_BATCH_RECORDED_STEPS`] steps.
pub fn run_many<E: Env>(
    n_runs: usize,
    base_seed: u64,
    threads: usize,
    make_env: impl Fn(usize) -> Result<E> + Sync,
    agent_config: &AgentConfig,
    train_config: &TrainConfig,
) -> Result<Vec<RunRecord>> {
    run_range_with_progress(
        0..n_runs,
        base_seed,
        threads,
        make_env,
        agent_config,
        train_config,
        &|_| {},
    )
}

/// [`run_many`] of the runs `runs` of a batch only, calling `progress(finished)` (the number of
/// runs of this range finished so far) each time a run finishes, from the worker thread that
/// finished it. Run `i` of the range (and `make_env(i)`) is run `i` of the whole batch, with
/// its [`run_seeds`], so a batch split into ranges (a run store's chunks, a cluster's tasks)
/// gives the records of the whole batch. Records come back in run order.
///
/// ```
/// use ibsr_core::{AgentConfig, TrainConfig, gridworld::GridWorld};
/// use ibsr_core::train::{run_many, run_range_with_progress};
///
/// let env = |_run: usize| GridWorld::parse("S....\n.....\n....G");
/// // Without CPU timing, the only part of a record that differs between two executions.
/// let config = TrainConfig { episodes: 2, steps_per_episode: 60, measure_time: false, ..TrainConfig::paper() };
/// let agent = AgentConfig::tosl_ibsr();
/// let all = run_many(4, 7, 1, env, &agent, &config)?;
/// let tail = run_range_with_progress(2..4, 7, 2, env, &agent, &config, &|_| {})?;
/// assert_eq!(tail, all[2..]);
/// # Ok::<(), ibsr_core::Error>(())
/// ```
pub fn run_range_with_progress<E: Env>(
    runs: std::ops::Range<usize>,
    base_seed: u64,
    threads: usize,
    make_env: impl Fn(usize) -> Result<E> + Sync,
    agent_config: &AgentConfig,
    train_config: &TrainConfig,
    progress: &(dyn Fn(usize) + Sync),
) -> Result<Vec<RunRecord>> {
    run_range_cancellable(
        runs,
        base_seed,
        threads,
        make_env,
        agent_config,
        train_config,
        progress,
        &AtomicBool::new(false),
    )
}

/// [`run_range_with_progress`] that stops once `cancel` is set: runs not yet started are
/// skipped, runs in progress stop at their next step (see [`train_cancellable`]), and the
/// result is [`Error::Cancelled`] (unless a run failed first, by run index), the runs that
/// had finished discarded ([`run_range_interruptible`] keeps them). The flag is only read,
/// so records of a batch that is not cancelled are exactly those of
/// [`run_range_with_progress`].
///
/// ```
/// use std::sync::atomic::AtomicBool;
/// use ibsr_core::{AgentConfig, Error, TrainConfig, gridworld::GridWorld};
/// use ibsr_core::train::run_range_cancellable;
///
/// let env = |_run: usize| GridWorld::parse("S....\n.....\n....G");
/// let config = TrainConfig { episodes: 2, steps_per_episode: 60, ..TrainConfig::paper() };
/// let agent = AgentConfig::tosl_ibsr();
/// let cancelled = AtomicBool::new(true);
/// let result = run_range_cancellable(0..4, 7, 2, env, &agent, &config, &|_| {}, &cancelled);
/// assert!(matches!(result, Err(Error::Cancelled)));
/// ```
#[allow(clippy::too_many_arguments)]
pub fn run_range_cancellable<E: Env>(
    runs: std::ops::Range<usize>,
    base_seed: u64,
    threads: usize,
    make_env: impl Fn(usize) -> Result<E> + Sync,
    agent_config: &AgentConfig,
    train_config: &TrainConfig,
    progress: &(dyn Fn(usize) + Sync),
    cancel: &AtomicBool,
) -> Result<Vec<RunRecord>> {
    let outcome = run_range_interruptible(
        runs,
        base_seed,
        threads,
        make_env,
        agent_config,
        train_config,
        progress,
        cancel,
    )?;
    if outcome.cancelled {
        return Err(Error::Cancelled);
    }
    Ok(outcome.finished.into_iter().map(|(_, r)| r).collect())
}

/// What [`run_range_interruptible`] gives back: the runs that finished, and whether the
/// cancel flag stopped any.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeOutcome {
    /// `(run index in the whole batch, record)` of every run that finished, in run order.
    /// Without cancellation: every run of the range.
    pub finished: Vec<(usize, RunRecord)>,
    /// Whether the flag stopped or skipped at least one run (those are not in `finished`).
    pub cancelled: bool,
}

/// [`run_range_cancellable`] that keeps the runs that finished before the flag was set:
/// a cancelled batch (Ctrl-C in the middle of a chunk of a study) returns them with
/// `cancelled = true`, each exactly the record it has in an uncancelled batch (its seeds
/// depend on `(base_seed, run index)` only), so that a run store can keep them and a
/// resume runs only the others. `progress(finished)` is called for runs that finished only:
/// a count reported is a count of records returned. An error of a run (not a cancellation)
/// is the result, the first by run index.
///
/// ```
/// use std::sync::atomic::{AtomicBool, Ordering};
/// use ibsr_core::{AgentConfig, TrainConfig, gridworld::GridWorld};
/// use ibsr_core::train::{run_range_interruptible, run_range_with_progress};
///
/// let env = |_run: usize| GridWorld::parse("S....\n.....\n....G");
/// let config = TrainConfig { episodes: 2, steps_per_episode: 60, measure_time: false, ..TrainConfig::paper() };
/// let agent = AgentConfig::tosl_ibsr();
/// let cancel = AtomicBool::new(false);
/// // One thread: the flag is set when the second run has finished.
/// let stop_after_two = |n: usize| if n == 2 { cancel.store(true, Ordering::Relaxed) };
/// let outcome = run_range_interruptible(3..7, 7, 1, env, &agent, &config, &stop_after_two, &cancel)?;
/// assert!(outcome.cancelled);
/// let all = run_range_with_progress(3..7, 7, 1, env, &agent, &config, &|_| {})?;
/// assert_eq!(outcome.finished, vec![(3, all[0].clone()), (4, all[1].clone())]);
/// # Ok::<(), ibsr_core::Error>(())
/// ```
#[allow(clippy::too_many_arguments)]
pub fn run_range_interruptible<E: Env>(
    runs: std::ops::Range<usize>,
    base_seed: u64,
    threads: usize,
    make_env: impl Fn(usize) -> Result<E> + Sync,
    agent_config: &AgentConfig,
    train_config: &TrainConfig,
    progress: &(dyn Fn(usize) + Sync),
    cancel: &AtomicBool,
) -> Result<RangeOutcome> {
    let (first_run, n_runs) = (runs.start, runs.len());
    agent_config.validate()?;
    train_config.validate()?;
    check_batch_size(n_runs, train_config)?;
    if threads > MAX_THREADS {
        return Err(Error::invalid(
            "threads",
            threads,
            "must not exceed 4096 worker threads (train::MAX_THREADS)",
        ));
    }
    let threads = match threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        t => t,
    }
    .min(n_runs.max(1));
    // A pool of our own: the thread count is the caller's, not the global pool's.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("ibsr-run-{i}"))
        .build()
        .map_err(|e| Error::InvalidConfig(format!("cannot start {threads} threads: {e}")))?;
    let finished = AtomicUsize::new(0);
    // An indexed parallel iterator collects in index order, whichever thread ran each run.
    let records: Vec<Result<RunRecord>> = pool.install(|| {
        (0..n_runs)
            .into_par_iter()
            .map(|i| {
                let record = run_one_cancellable(
                    first_run + i,
                    base_seed,
                    &make_env,
                    agent_config,
                    train_config,
                    cancel,
                );
                if record.is_ok() {
                    progress(finished.fetch_add(1, Ordering::Relaxed) + 1);
                }
                record
            })
            .collect()
    });
    let mut outcome = RangeOutcome {
        finished: Vec::with_capacity(n_runs),
        cancelled: false,
    };
    for (i, record) in records.into_iter().enumerate() {
        match record {
            Ok(r) => outcome.finished.push((first_run + i, r)),
            Err(Error::Cancelled) => outcome.cancelled = true,
            Err(e) => return Err(e),
        }
    }
    Ok(outcome)
}
