//! Evaluation of a trained agent: episodes without learning.
//!
//! Core's training loop always learns; evaluating a policy is a different loop (no updates,
//! an episode ends at the goal), kept here because only the bindings offer it.

use ibsr_core::agent::Agent;
use ibsr_core::select::argmax_random_ties;
use ibsr_core::{Env, Rng};

/// Which policy an evaluation follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Policy {
    /// The agent's own selection rule (softmax, bias, heuristic, annealing), without learning.
    Agent,
    /// Greedy in the learned Q table (ties broken at random).
    Greedy,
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
    /// Distance travelled (m).
    pub path_length: f64,
    /// Positions, the start first.
    pub positions: Vec<[f64; 2]>,
}

/// Runs `episodes` episodes of at most `steps` steps of `agent` (left unchanged: a copy
/// acts) on `env`. Episode `e` resets the environment with the first output of
/// `Rng::derive(seed, e)`, like core's training loop.
pub fn evaluate<E: Env + ?Sized>(
    env: &mut E,
    agent: &Agent,
    episodes: usize,
    steps: usize,
    seed: u64,
    policy: Policy,
) -> ibsr_core::Result<Vec<Episode>> {
    let mut agent = agent.clone();
    let n_actions = agent.n_actions();
    let mut heuristic = vec![0.0; n_actions];
    let mut tie_rng = Rng::derive(seed, u64::MAX);
    let mut out = Vec::with_capacity(episodes);
    for e in 0..episodes {
        let mut state = env.reset(Rng::derive(seed, e as u64).next_u64())?;
        agent.begin_episode();
        let mut episode = Episode {
            total_reward: 0.0,
            reached_goal: false,
            steps: 0,
            collisions: 0,
            path_length: 0.0,
            positions: vec![env.position()],
        };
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
            let last = episode.positions[episode.positions.len() - 1];
            episode.path_length += (p[0] - last[0]).hypot(p[1] - last[1]);
            episode.positions.push(p);
            episode.total_reward += t.reward;
            episode.steps += 1;
            episode.collisions += usize::from(t.collision);
            state = t.next_state;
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
