//! Saving and loading agents: identical tables and identical continued behaviour; every kind
//! of damaged file rejected with a typed error.

mod common;

use common::step;
use ibsr_core::files::TEMP_SUFFIX;
use ibsr_core::gridworld::GridWorld;
use ibsr_core::persist::{FORMAT_VERSION, MAGIC};
use ibsr_core::train::{GoalMode, TrainConfig, train};
use ibsr_core::{Agent, AgentConfig, Env, Error, TraceMode};

const GRID: &str = "\
.....G
..###.
......
S.....";

fn trained(config: &AgentConfig) -> (Agent, GridWorld) {
    let mut env = GridWorld::parse(GRID).unwrap();
    let mut agent = Agent::new(config, env.state_space(), 9, 11).unwrap();
    let tc = TrainConfig {
        episodes: 2,
        steps_per_episode: 300,
        goal_mode: GoalMode::Continue,
        record_trajectory: false,
        measure_time: false,
        trap_steps: 20,
    };
    train(&mut env, &mut agent, &tc, 11).unwrap();
    (agent, env)
}

/// Runs `steps` act/step/learn cycles and returns the actions and the final table.
fn continue_run(agent: &mut Agent, env: &mut GridWorld, steps: usize) -> (Vec<usize>, Vec<f64>) {
    let mut h = [0.0; 9];
    let mut s = env.state_space().index(&env.cell()).unwrap();
    env.heuristic(&mut h);
    let mut a = agent.act(s, &h).unwrap();
    let mut actions = vec![a];
    for _ in 0..steps {
        let t = env.step(a).unwrap();
        env.heuristic(&mut h);
        let a2 = agent.act(t.next_state, &h).unwrap();
        agent
            .learn(&step(s, a, t.reward, t.next_state, a2))
            .unwrap();
        actions.push(a2);
        (s, a) = (t.next_state, a2);
    }
    (actions, agent.q().to_vec())
}

fn temp_path(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("ibsr-persist-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn save_load_continues_identically() {
    let mut truncated = AgentConfig::tosl_ibsr();
    truncated.trace_mode = TraceMode::REFERENCE;
    // Exercise the saved marginal sums.
    truncated = truncated
        .with_overrides_json(r#"{"bias_naive_max_size": 0}"#)
        .unwrap();
    for config in [
        AgentConfig::q_sr(),
        AgentConfig::tosl_qbiassr(),
        AgentConfig::tosl_ibsr(),
        truncated,
    ] {
        let (mut agent, mut env) = trained(&config);
        // Mid-episode: traces, temperature, LRLE window and RNG are all live.
        let _ = continue_run(&mut agent, &mut env, 37);
        let path = temp_path(&format!("{}.agent", config.name));
        agent.save(&path).unwrap();
        let mut loaded = Agent::load(&path).unwrap();
        assert_eq!(loaded.q(), agent.q());
        assert_eq!(loaded.config(), agent.config());
        assert_eq!(loaded.temperature(), agent.temperature());
        assert_eq!(loaded, agent, "{}", config.name);
        let mut env2 = env.clone();
        let (a1, q1) = continue_run(&mut agent, &mut env, 400);
        let (a2, q2) = continue_run(&mut loaded, &mut env2, 400);
        assert_eq!(a1, a2, "{}", config.name);
        assert_eq!(q1, q2);
        // Bytes round trip too, and no temporary file is left behind.
        assert_eq!(
            Agent::from_bytes(&agent.to_bytes()).unwrap().to_bytes(),
            agent.to_bytes()
        );
        let dir = path.parent().unwrap();
        assert!(std::fs::read_dir(dir).unwrap().all(|e| {
            !e.unwrap()
                .file_name()
                .to_string_lossy()
                .ends_with(TEMP_SUFFIX)
        }));
    }
}

fn invalid_file(bytes: &[u8]) -> String {
    match Agent::from_bytes(bytes) {
        Err(Error::InvalidFile { what }) => what,
        other => panic!("expected InvalidFile, got {:?}", other.map(|_| "an agent")),
    }
}

/// FNV-1a as documented, to re-seal deliberately inconsistent files.
fn reseal(mut body: Vec<u8>) -> Vec<u8> {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in &body {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    body.extend_from_slice(&h.to_le_bytes());
    body
}

#[test]
fn damaged_files_are_rejected() {
    let (agent, _) = trained(&AgentConfig::tosl_ibsr());
    let bytes = agent.to_bytes();
    assert_eq!(&bytes[..8], MAGIC);
    // Every truncation.
    for len in [
        0,
        4,
        8,
        11,
        12,
        20,
        bytes.len() / 2,
        bytes.len() - 9,
        bytes.len() - 1,
    ] {
        let what = invalid_file(&bytes[..len]);
        assert!(
            what.contains("magic") || what.contains("truncated") || what.contains("checksum"),
            "{len}: {what}"
        );
    }
    // Bit flips anywhere after the header.
    for pos in [12, 40, bytes.len() / 2, bytes.len() - 3] {
        let mut b = bytes.clone();
        b[pos] ^= 0x10;
        assert!(invalid_file(&b).contains("checksum"));
    }
    // Wrong magic, other version.
    let mut b = bytes.clone();
    b[0] = b'X';
    assert!(invalid_file(&b).contains("magic"));
    let mut b = bytes[..bytes.len() - 8].to_vec();
    b[8..12].copy_from_slice(&(FORMAT_VERSION + 1).to_le_bytes());
    assert!(invalid_file(&reseal(b)).contains("version"));
    // A consistent checksum over an inconsistent body: Q length vs shape.
    let config_len = u64::from_le_bytes(bytes[12..20].try_into().unwrap()) as usize;
    let shape_at = 20 + config_len;
    let mut b = bytes[..bytes.len() - 8].to_vec();
    // sizes: n_inputs (u32) then the first size (u64): make the grid wider.
    let first = shape_at + 4;
    let w = u64::from_le_bytes(b[first..first + 8].try_into().unwrap());
    b[first..first + 8].copy_from_slice(&(w + 1).to_le_bytes());
    assert!(
        invalid_file(&reseal(b)).contains("Q table"),
        "shape mismatch"
    );
    // A configuration with an unknown field.
    let config = std::str::from_utf8(&bytes[20..20 + config_len]).unwrap();
    let edited = config.replacen("\"alpha\"", "\"alpah\"", 1);
    let mut b = bytes[..12].to_vec();
    b.extend_from_slice(&(edited.len() as u64).to_le_bytes());
    b.extend_from_slice(edited.as_bytes());
    b.extend_from_slice(&bytes[20 + config_len..bytes.len() - 8]);
    assert!(invalid_file(&reseal(b)).contains("configuration"));
    // Trailing garbage.
    let mut b = bytes[..bytes.len() - 8].to_vec();
    b.extend_from_slice(&[0; 8]);
    assert!(invalid_file(&reseal(b)).contains("unexpected bytes"));
    // A missing file is an I/O error naming the path.
    match Agent::load(temp_path("does-not-exist.agent")) {
        Err(Error::Io { path, .. }) => assert!(path.contains("does-not-exist")),
        other => panic!("{:?}", other.map(|_| ())),
    }
    // A damaged file on disk names the path.
    let path = temp_path("damaged.agent");
    std::fs::write(&path, &bytes[..bytes.len() - 1]).unwrap();
    match Agent::load(&path) {
        Err(Error::InvalidFile { what }) => assert!(what.contains("damaged.agent")),
        other => panic!("{:?}", other.map(|_| ())),
    }
}

/// Agents saved by the release before the typed selector configuration (format 1, written
/// from Python after 30 act/learn steps on a 6-state space) load, keep the overridden
/// parameters they were saved with, and save back to the very same bytes.
#[test]
fn files_of_the_flat_configuration_release_load_unchanged() {
    let cases: [(&str, &[u8], &str, serde_json::Value); 3] = [
        (
            "q-sr",
            include_bytes!("data/format1-q-sr.agent"),
            "temperature",
            0.5.into(),
        ),
        (
            "tosl-qbiassr",
            include_bytes!("data/format1-tosl-qbiassr.agent"),
            "lrle_window",
            7.into(),
        ),
        (
            "tosl-ibsr",
            include_bytes!("data/format1-tosl-ibsr.agent"),
            "t_max",
            2.0.into(),
        ),
    ];
    for (name, bytes, key, value) in cases {
        let agent = Agent::from_bytes(bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(agent.config().name, name);
        assert_eq!(agent.config().to_value()[key], value, "{name}: {key}");
        assert_eq!(agent.state_space().sizes(), &[3, 2]);
        assert_eq!(agent.to_bytes(), bytes, "{name}: saved back differently");
    }
}

/// Threads saving different agents to one path: every save succeeds, and the file always
/// loads as one of the agents, whole (the old per-process temporary name made threads share
/// one temporary file, so saves failed and mixed files replaced good ones).
#[test]
fn concurrent_saves_of_agents_to_one_path() {
    let agents: Vec<Agent> = [
        AgentConfig::q_sr(),
        AgentConfig::tosl_qbiassr(),
        AgentConfig::tosl_ibsr(),
        AgentConfig::tosl_ibsr(),
    ]
    .iter()
    .enumerate()
    .map(|(i, c)| {
        let env = GridWorld::parse(GRID).unwrap();
        // Distinct seeds: distinct RNG states, so no two agents are equal.
        Agent::new(c, env.state_space(), 9, 100 + i as u64).unwrap()
    })
    .collect();
    // A directory of its own: other tests check theirs for leftover temporaries.
    let dir = temp_path("concurrent");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("concurrent.agent");
    std::thread::scope(|scope| {
        for agent in &agents {
            let path = &path;
            scope.spawn(move || {
                for _ in 0..25 {
                    agent.save(path).unwrap();
                }
            });
        }
        let (path, agents) = (&path, &agents);
        scope.spawn(move || {
            for _ in 0..100 {
                if let Ok(loaded) = Agent::load(path) {
                    assert!(agents.contains(&loaded), "a reader saw a mixed file");
                }
            }
        });
    });
    let loaded = Agent::load(&path).unwrap();
    assert!(agents.contains(&loaded));
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["concurrent.agent"]);
}

/// What is not a regular file is an I/O error naming the path at once: no hang on a FIFO,
/// no endless read of `/dev/zero`, no attempt to read a directory.
#[cfg(unix)]
#[test]
fn loading_what_is_not_a_regular_file_fails_at_once() {
    let dir = temp_path("not-regular");
    std::fs::create_dir_all(&dir).unwrap();
    let fifo = temp_path("agent.fifo");
    let _ = std::fs::remove_file(&fifo);
    let c_path = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: a valid NUL-terminated path; mkfifo only creates a directory entry.
    assert_eq!(unsafe { libc::mkfifo(c_path.as_ptr(), 0o600) }, 0);
    let paths = [dir.clone(), fifo.clone(), "/dev/zero".into()];
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for p in paths {
            tx.send((p.clone(), Agent::load(&p).map(|_| ()))).unwrap();
        }
    });
    for _ in 0..3 {
        let (p, result) = rx
            .recv_timeout(std::time::Duration::from_secs(10))
            .expect("Agent::load blocked");
        match result {
            Err(Error::Io { path, reason }) => {
                assert_eq!(path, p.display().to_string());
                assert!(reason.contains("not a regular file"), "{reason}");
            }
            other => panic!("{}: {other:?}", p.display()),
        }
    }
    std::fs::remove_file(&fifo).unwrap();
}
