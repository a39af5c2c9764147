//! The training loop and the run record (docs/design.md §7), and independent runs in parallel.

use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::agent::{Agent, AgentConfig};
use crate::clock::{Spent, Stamp};
use crate::env::Env;
use crate::error::{Error, Result};
use crate::learner::Step;
use crate::rng::Rng;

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
        self.episodes
            .checked_mul(self.steps_per_episode)
            .filter(|&n| n <= crate::space::MAX_TABLE_ENTRIES)
            .ok_or_else(|| {
                Error::invalid(
                    "steps_per_episode",
                    self.steps_per_episode,
                    "episodes × steps_per_episode is too large to record",
                )
            })?;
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
    config.validate()?;
    check_env_fits(env, agent)?;
    let on = config.measure_time;
    let run_start = Stamp::now();
    let (mut t_learn, mut t_env) = (Spent::default(), Spent::default());
    let n_steps = config.steps_per_episode;
    let mut rewards = Vec::with_capacity(config.episodes * n_steps);
    let mut average_reward = Vec::with_capacity(config.episodes * n_steps);
    let mut episode_stats = Vec::with_capacity(config.episodes);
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
    let (train_seed, agent_seed) = run_seeds(base_seed, run);
    let mut env = make_env(run)?;
    let mut agent = Agent::new(agent_config, env.state_space(), env.n_actions(), agent_seed)?;
    train(&mut env, &mut agent, train_config, train_seed)
}

/// Runs `n_runs` independent seeded runs on a rayon pool of `threads` threads of its own (0:
/// as many as the machine has). Run `i` always uses [`run_seeds`]`(base_seed, i)`, so the records are identical
/// whatever `threads` is; they are returned in run order. The first error (by run index) is
/// returned if any run fails.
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
    let (first_run, n_runs) = (runs.start, runs.len());
    agent_config.validate()?;
    train_config.validate()?;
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
                let record = run_one(
                    first_run + i,
                    base_seed,
                    &make_env,
                    agent_config,
                    train_config,
                );
                progress(finished.fetch_add(1, Ordering::Relaxed) + 1);
                record
            })
            .collect()
    });
    records.into_iter().collect()
}
