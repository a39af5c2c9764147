//! Evaluation of a trained agent: episodes without learning (docs/design.md §7).
//!
//! The training loop always learns; evaluating a policy is a different loop: no updates, and
//! an episode ends at the goal (or when the environment truncates it).

use std::str::FromStr;

use crate::agent::Agent;
use crate::env::Env;
use crate::error::{Error, Result};
use crate::rng::Rng;
use crate::select::argmax_random_ties;
use crate::train::{check_env_fits, check_recorded_steps};

/// Which policy an evaluation follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Policy {
    /// The agent's own selection rule (softmax, bias, heuristic, annealing), without learning.
    Agent,
    /// Greedy in the learned Q table (ties broken at random).
    Greedy,
}

impl FromStr for Policy {
    type Err = Error;

    /// `"agent"` or `"greedy"`.
    fn from_str(name: &str) -> Result<Self> {
        match name {
            "agent" => Ok(Policy::Agent),
            "greedy" => Ok(Policy::Greedy),
            other => Err(Error::invalid(
                "policy",
                format!("{other:?}"),
                "must be \"agent\" or \"greedy\"",
            )),
        }
    }
}

/// The outcome of one evaluation episode.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    /// Sum of rewards.
    pub total_reward: f64,
    /// Whether the goal was reached (the episode then ends).
    pub reached_goal: bool,
    /// Steps simulated.
    pub steps: usize,
    /// Steps with a collision.
    pub collisions: usize,
    /// Distance travelled (m): the sum of the position changes between steps.
    pub path_length: f64,
    /// Positions, the start first, then one per step.
    pub positions: Vec<[f64; 2]>,
}

/// Runs `episodes` episodes of at most `steps` steps of `agent` on `env`, without learning:
/// the agent is left unchanged (a copy acts). Episode `e` resets the environment with the
/// first output of [`Rng::derive`]`(seed, e)`, like [`crate::train()`]; an episode ends at
/// the goal (`terminated`), when the environment truncates it, or after `steps` steps.
/// [`Policy::Greedy`] breaks ties with its own stream, derived from `seed`. `episodes` and
/// `steps` must be at least 1 and their product at most [`crate::train::MAX_RECORDED_STEPS`].
///
/// ```
/// use ibsr_core::evaluate::{Policy, evaluate};
/// use ibsr_core::{Agent, AgentConfig, Env, gridworld::GridWorld};
///
/// let mut env = GridWorld::parse("S..G")?;
/// let agent = Agent::new(&AgentConfig::tosl_ibsr(), env.state_space(), env.n_actions(), 1)?;
/// // Untrained, the informed selector already heads for the goal.
/// let episodes = evaluate(&mut env, &agent, 2, 50, 7, Policy::Agent)?;
/// assert!(episodes.iter().all(|e| e.reached_goal && e.positions.len() == e.steps + 1));
/// # Ok::<(), ibsr_core::Error>(())
/// ```
pub fn evaluate<E: Env + ?Sized>(
    env: &mut E,
    agent: &Agent,
    episodes: usize,
    steps: usize,
    seed: u64,
    policy: Policy,
) -> Result<Vec<Episode>> {
    if episodes == 0 {
        return Err(Error::invalid("episodes", 0, "must be at least 1"));
    }
    if steps == 0 {
        return Err(Error::invalid("steps", 0, "must be at least 1"));
    }
    check_recorded_steps("episodes × steps", episodes, steps)?;
    check_env_fits(env, agent)?;
    let mut agent = agent.clone();
    let n_actions = agent.n_actions();
    let mut heuristic = vec![0.0; n_actions];
    let mut tie_rng = Rng::derive(seed, u64::MAX);
    // Grows as episodes finish (an episode that reaches the goal early records less).
    let mut out = Vec::new();
    for e in 0..episodes {
        let mut state = agent
            .state_space()
            .check_state(env.reset(Rng::derive(seed, e as u64).next_u64())?)?;
        agent.begin_episode();
        let mut episode = Episode {
            total_reward: 0.0,
            reached_goal: false,
            steps: 0,
            collisions: 0,
            path_length: 0.0,
            positions: vec![env.position()],
        };
        let mut last = env.position();
        for _ in 0..steps {
            let action = match policy {
                Policy::Agent => {
                    if agent.uses_heuristic() {
                        env.heuristic(&mut heuristic);
                    }
                    agent.act(state, &heuristic)?
                }
                Policy::Greedy => {
                    let row = &agent.q()[state * n_actions..(state + 1) * n_actions];
                    argmax_random_ties(row, &mut tie_rng)?
                }
            };
            let t = env.step(action)?;
            let p = env.position();
            episode.path_length += (p[0] - last[0]).hypot(p[1] - last[1]);
            last = p;
            episode.positions.push(p);
            episode.total_reward += t.reward;
            episode.steps += 1;
            episode.collisions += usize::from(t.collision);
            state = agent.state_space().check_state(t.next_state)?;
            if t.terminated {
                episode.reached_goal = true;
                break;
            }
            if t.truncated {
                break;
            }
        }
        out.push(episode);
    }
    Ok(out)
}
