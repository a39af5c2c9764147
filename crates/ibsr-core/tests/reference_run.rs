//! A stored reference: short seeded runs of the three agents on a fixed grid world, and the
//! file of the TOSL-iBSR agent they leave. Any change that shifts results (a different
//! random stream, update, selection or training loop) or changes the file format — even
//! identically in writer and reader — fails here.
//!
//! The stored files pin this code's output on purpose (the other tests check the behaviour
//! against independent expectations); regenerate them only for an intended change of
//! results or format, with `IBSR_UPDATE_REFERENCE=1 cargo test -p ibsr-core --release
//! --test reference_run`, and say so in the commit.

use ibsr_core::gridworld::GridWorld;
use ibsr_core::train::{GoalMode, RunRecord, TrainConfig, train};
use ibsr_core::{Agent, AgentConfig, Env};

const GRID: &str = "\
S.....
.####.
......
...#.G";

fn data(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn reference_runs() -> Vec<(Agent, RunRecord)> {
    [
        AgentConfig::q_sr(),
        AgentConfig::tosl_qbiassr(),
        AgentConfig::tosl_ibsr(),
    ]
    .iter()
    .map(|config| {
        let mut env = GridWorld::parse(GRID).unwrap();
        let mut agent = Agent::new(config, env.state_space(), env.n_actions(), 2024).unwrap();
        let tc = TrainConfig {
            episodes: 3,
            steps_per_episode: 120,
            goal_mode: GoalMode::Latch { steps: 5 },
            record_trajectory: true,
            measure_time: false,
            trap_steps: 20,
        };
        let record = train(&mut env, &mut agent, &tc, 7).unwrap();
        (agent, record)
    })
    .collect()
}

#[test]
fn short_runs_and_the_saved_agent_match_the_stored_reference() {
    let runs = reference_runs();
    let records: Vec<&RunRecord> = runs.iter().map(|(_, r)| r).collect();
    let agent_bytes = runs[2].0.to_bytes();
    // Compared as JSON text: serde_json writes each f64 as the shortest decimal that
    // identifies it, so equal text is equal records, bit for bit (parsing the text back is
    // not exact without serde_json's float_roundtrip feature).
    let json: Vec<String> = records
        .iter()
        .map(|r| serde_json::to_string(r).unwrap())
        .collect();
    if std::env::var_os("IBSR_UPDATE_REFERENCE").is_some() {
        std::fs::write(data("reference-runs.json"), json.join("\n") + "\n").unwrap();
        std::fs::write(data("reference-tosl-ibsr.agent"), &agent_bytes).unwrap();
    }
    let stored_text = std::fs::read_to_string(data("reference-runs.json")).unwrap();
    let stored_lines: Vec<&str> = stored_text.lines().collect();
    assert_eq!(stored_lines.len(), 3);
    for (got, want) in json.iter().zip(&stored_lines) {
        assert!(
            got == want,
            "{}: the run differs from the reference",
            &want[..40]
        );
    }
    let stored: Vec<RunRecord> = stored_lines
        .iter()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    // The runs are not degenerate: the agents move, and TOSL-iBSR finds the goal.
    assert!(stored.iter().all(|r| r.rewards.iter().any(|&x| x != 0.0)));
    assert!(stored[2].episode_stats.iter().any(|e| e.goal_reached));
    let stored_agent = std::fs::read(data("reference-tosl-ibsr.agent")).unwrap();
    assert_eq!(
        agent_bytes, stored_agent,
        "the saved agent differs from the reference"
    );
    assert_eq!(Agent::from_bytes(&stored_agent).unwrap(), runs[2].0);
}
