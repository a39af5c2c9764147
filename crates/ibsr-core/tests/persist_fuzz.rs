//! Property tests over damaged agent files: bit flips, truncations and splices of real files,
//! each tried as written (the checksum catches it) and re-sealed with a correct checksum (so
//! that every section's own checks are reached). Loading never panics: it gives an agent or
//! `Error::InvalidFile`; whatever loads saves back to bytes that load to the same agent.

mod common;

use std::sync::OnceLock;

use common::step;
use ibsr_core::gridworld::GridWorld;
use ibsr_core::train::{GoalMode, TrainConfig, train};
use ibsr_core::{Agent, AgentConfig, Env, Error, TraceMode};
use proptest::prelude::*;

/// Good files of every kind of agent, saved mid-episode (live traces, LRLE window, Q-bias
/// marginal sums under `bias_naive_max_size = 0`).
fn good_files() -> &'static [Vec<u8>] {
    static FILES: OnceLock<Vec<Vec<u8>>> = OnceLock::new();
    FILES.get_or_init(|| {
        let mut truncated = AgentConfig::tosl_ibsr();
        truncated.trace_mode = TraceMode::REFERENCE;
        let marginals = AgentConfig::tosl_qbiassr()
            .with_overrides_json(r#"{"bias_naive_max_size": 0}"#)
            .unwrap();
        [
            AgentConfig::q_sr(),
            AgentConfig::tosl_qbiassr(),
            AgentConfig::tosl_ibsr(),
            truncated,
            marginals,
        ]
        .iter()
        .enumerate()
        .map(|(i, config)| {
            let mut env = GridWorld::parse("S...\n.#..\n...G").unwrap();
            let mut agent = Agent::new(config, env.state_space(), 9, i as u64).unwrap();
            let tc = TrainConfig {
                episodes: 1,
                steps_per_episode: 60,
                goal_mode: GoalMode::Continue,
                measure_time: false,
                ..TrainConfig::paper()
            };
            train(&mut env, &mut agent, &tc, 3).unwrap();
            // A few more steps so that the episode state is live.
            let h = [0.0; 9];
            let a = agent.act(0, &h).unwrap();
            let a2 = agent.act(1, &h).unwrap();
            agent.learn(&step(0, a, -1.0, 1, a2)).unwrap();
            agent.to_bytes()
        })
        .collect()
    })
}

/// FNV-1a as the format documents it, over `body`, appended.
fn reseal(body: &[u8]) -> Vec<u8> {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in body {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    let mut out = body.to_vec();
    out.extend_from_slice(&h.to_le_bytes());
    out
}

/// The body of a file (without its checksum), or all of it if shorter than a checksum.
fn body(bytes: &[u8]) -> &[u8] {
    &bytes[..bytes.len().saturating_sub(8)]
}

/// Loading `bytes` gives an agent that round-trips, or a typed error; never a panic or
/// another kind of error.
fn load_is_safe(bytes: &[u8]) -> Result<(), TestCaseError> {
    match Agent::from_bytes(bytes) {
        Ok(agent) => {
            let again = Agent::from_bytes(&agent.to_bytes());
            prop_assert!(
                again.is_ok(),
                "a loaded agent did not load back: {:?}",
                again.err()
            );
            prop_assert_eq!(again.unwrap(), agent);
        }
        Err(Error::InvalidFile { what }) => prop_assert!(!what.is_empty()),
        Err(other) => prop_assert!(false, "not an InvalidFile: {other:?}"),
    }
    Ok(())
}

#[test]
fn good_files_round_trip() {
    for bytes in good_files() {
        let agent = Agent::from_bytes(bytes).unwrap();
        assert_eq!(&agent.to_bytes(), bytes);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12_000, failure_persistence: None, ..ProptestConfig::default() })]

    /// One to four bits flipped anywhere.
    #[test]
    fn bit_flips(file in 0usize..5, flips in prop::collection::vec((any::<prop::sample::Index>(), 0u8..8), 1..5)) {
        let mut bytes = good_files()[file].clone();
        for (at, bit) in &flips {
            let i = at.index(bytes.len());
            bytes[i] ^= 1 << bit;
        }
        load_is_safe(&bytes)?;
        // Flips in the checksum alone leave a body that is still good.
        load_is_safe(&reseal(body(&bytes)))?;
    }

    /// Cut anywhere, optionally with random bytes appended.
    #[test]
    fn truncations(file in 0usize..5, cut in any::<prop::sample::Index>(), tail in prop::collection::vec(any::<u8>(), 0..24)) {
        let good = &good_files()[file];
        let mut bytes = good[..cut.index(good.len())].to_vec();
        bytes.extend_from_slice(&tail);
        load_is_safe(&bytes)?;
        load_is_safe(&reseal(body(&bytes)))?;
        load_is_safe(&reseal(&bytes))?;
    }

    /// The start of one file joined to the end of another (sections of different agents side
    /// by side, individually well formed but inconsistent with each other).
    #[test]
    fn splices(a in 0usize..5, b in 0usize..5, cut_a in any::<prop::sample::Index>(), cut_b in any::<prop::sample::Index>()) {
        let (fa, fb) = (&good_files()[a], body(&good_files()[b]));
        let mut bytes = fa[..cut_a.index(fa.len())].to_vec();
        bytes.extend_from_slice(&fb[cut_b.index(fb.len())..]);
        load_is_safe(&bytes)?;
        load_is_safe(&reseal(&bytes))?;
    }
}
