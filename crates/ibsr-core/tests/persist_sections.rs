//! The saved-agent format section by section, read and written here from the layout that
//! `ibsr_core::persist` documents (not through its own reader and writer): real files
//! decode into the documented sections and encode back to the same bytes; files whose
//! sections are each well formed but disagree with each other or with the configuration,
//! and counts that promise more than the bytes left, load as `Error::InvalidFile` naming
//! the section; the file-size limit has its documented value and is enforced before reading.

mod common;

use common::step;
use ibsr_core::gridworld::GridWorld;
use ibsr_core::persist::{FORMAT_VERSION, MAGIC, MAX_FILE_BYTES};
use ibsr_core::space::MAX_TABLE_ENTRIES;
use ibsr_core::train::{GoalMode, TrainConfig, train};
use ibsr_core::{Agent, AgentConfig, Env, Error, TraceMode};

const GRID: &str = "\
.....G
..###.
......
S.....";

/// FNV-1a 64 as documented.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Every section of the documented layout, in file order.
#[derive(Debug, Clone, PartialEq)]
struct Sections {
    config: Vec<u8>,
    sizes: Vec<u64>,
    n_actions: u64,
    q: Vec<f64>,
    rng: [u64; 4],
    temperature: f64,
    lrle: Vec<(u64, f64)>,
    q_old: f64,
    phase: u32,
    traces: Vec<(u64, f64)>,
    recent: Vec<u64>,
    marginals: Vec<Vec<f64>>,
}

/// A cursor over the body of a file (the checksum removed).
struct Cursor<'a>(&'a [u8]);

impl Cursor<'_> {
    fn bytes(&mut self, n: usize) -> Vec<u8> {
        let (head, rest) = self.0.split_at(n);
        self.0 = rest;
        head.to_vec()
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes(self.bytes(4).try_into().unwrap())
    }
    fn u64(&mut self) -> u64 {
        u64::from_le_bytes(self.bytes(8).try_into().unwrap())
    }
    fn f64(&mut self) -> f64 {
        f64::from_bits(self.u64())
    }
    fn f64s(&mut self) -> Vec<f64> {
        let n = self.u64();
        (0..n).map(|_| self.f64()).collect()
    }
}

fn decode(file: &[u8]) -> Sections {
    let (body, tail) = file.split_at(file.len() - 8);
    assert_eq!(u64::from_le_bytes(tail.try_into().unwrap()), fnv1a(body));
    let mut c = Cursor(body);
    assert_eq!(&c.bytes(8)[..], MAGIC);
    assert_eq!(c.u32(), FORMAT_VERSION);
    let config_len = c.u64() as usize;
    let config = c.bytes(config_len);
    let n_inputs = c.u32();
    let sizes = (0..n_inputs).map(|_| c.u64()).collect();
    let n_actions = c.u64();
    let q = c.f64s();
    let rng = [c.u64(), c.u64(), c.u64(), c.u64()];
    let temperature = c.f64();
    let n_lrle = c.u64();
    let lrle = (0..n_lrle).map(|_| (c.u64(), c.f64())).collect();
    let q_old = c.f64();
    let phase = c.u32();
    let n_traces = c.u64();
    let traces = (0..n_traces).map(|_| (c.u64(), c.f64())).collect();
    let n_recent = c.u64();
    let recent = (0..n_recent).map(|_| c.u64()).collect();
    let n_marginals = c.u64();
    let marginals = (0..n_marginals).map(|_| c.f64s()).collect();
    assert!(c.0.is_empty(), "{} bytes after the last section", c.0.len());
    Sections {
        config,
        sizes,
        n_actions,
        q,
        rng,
        temperature,
        lrle,
        q_old,
        phase,
        traces,
        recent,
        marginals,
    }
}

/// The body of a file (no checksum) and, by field name, the offset of each count field.
fn encode_body(s: &Sections) -> (Vec<u8>, Vec<(&'static str, usize)>) {
    let mut b = Vec::new();
    let mut counts = Vec::new();
    let u64s = |b: &mut Vec<u8>, v: u64| b.extend_from_slice(&v.to_le_bytes());
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    counts.push(("configuration length", b.len()));
    u64s(&mut b, s.config.len() as u64);
    b.extend_from_slice(&s.config);
    b.extend_from_slice(&(s.sizes.len() as u32).to_le_bytes());
    for &k in &s.sizes {
        u64s(&mut b, k);
    }
    u64s(&mut b, s.n_actions);
    counts.push(("Q table", b.len()));
    u64s(&mut b, s.q.len() as u64);
    for &v in &s.q {
        u64s(&mut b, v.to_bits());
    }
    for w in s.rng {
        u64s(&mut b, w);
    }
    u64s(&mut b, s.temperature.to_bits());
    counts.push(("LRLE window length", b.len()));
    u64s(&mut b, s.lrle.len() as u64);
    for &(state, reward) in &s.lrle {
        u64s(&mut b, state);
        u64s(&mut b, reward.to_bits());
    }
    u64s(&mut b, s.q_old.to_bits());
    b.extend_from_slice(&s.phase.to_le_bytes());
    counts.push(("number of traces", b.len()));
    u64s(&mut b, s.traces.len() as u64);
    for &(index, value) in &s.traces {
        u64s(&mut b, index);
        u64s(&mut b, value.to_bits());
    }
    counts.push(("number of recent states", b.len()));
    u64s(&mut b, s.recent.len() as u64);
    for &state in &s.recent {
        u64s(&mut b, state);
    }
    counts.push(("number of marginal sums", b.len()));
    u64s(&mut b, s.marginals.len() as u64);
    for sums in &s.marginals {
        counts.push(("marginal sums", b.len()));
        u64s(&mut b, sums.len() as u64);
        for &v in sums {
            u64s(&mut b, v.to_bits());
        }
    }
    (b, counts)
}

fn seal(mut body: Vec<u8>) -> Vec<u8> {
    let h = fnv1a(&body);
    body.extend_from_slice(&h.to_le_bytes());
    body
}

fn encode(s: &Sections) -> Vec<u8> {
    seal(encode_body(s).0)
}

/// An agent of `config` on the grid after one training episode and 30 more steps of an
/// unfinished episode: traces, `Q_old`, temperature, LRLE window and marginal sums are live.
fn mid_episode(config: &AgentConfig) -> Agent {
    let mut env = GridWorld::parse(GRID).unwrap();
    let mut agent = Agent::new(config, env.state_space(), 9, 5).unwrap();
    let tc = TrainConfig {
        episodes: 1,
        steps_per_episode: 200,
        goal_mode: GoalMode::Continue,
        record_trajectory: false,
        measure_time: false,
        trap_steps: 20,
    };
    train(&mut env, &mut agent, &tc, 5).unwrap();
    let mut h = [0.0; 9];
    let mut s = env.state_space().index(&env.cell()).unwrap();
    env.heuristic(&mut h);
    let mut a = agent.act(s, &h).unwrap();
    for _ in 0..30 {
        let t = env.step(a).unwrap();
        env.heuristic(&mut h);
        let a2 = agent.act(t.next_state, &h).unwrap();
        agent
            .learn(&step(s, a, t.reward, t.next_state, a2))
            .unwrap();
        (s, a) = (t.next_state, a2);
    }
    agent
}

/// Q-biased selection with LRLE and marginal sums for both inputs, exact traces.
fn qbiased_with_marginals() -> AgentConfig {
    AgentConfig::tosl_qbiassr()
        .with_overrides_json(r#"{"bias_naive_max_size": 0}"#)
        .unwrap()
}

fn invalid_file(bytes: &[u8]) -> String {
    match Agent::from_bytes(bytes) {
        Err(Error::InvalidFile { what }) => what,
        other => panic!("expected InvalidFile, got {:?}", other.map(|_| "an agent")),
    }
}

#[test]
fn files_decode_into_the_documented_sections_and_encode_back() {
    let mut truncated = AgentConfig::tosl_ibsr()
        .with_overrides_json(r#"{"bias_naive_max_size": 0}"#)
        .unwrap();
    truncated.trace_mode = TraceMode::REFERENCE;
    for config in [
        AgentConfig::q_sr(),
        qbiased_with_marginals(),
        AgentConfig::tosl_ibsr(),
        truncated,
    ] {
        let agent = mid_episode(&config);
        let bytes = agent.to_bytes();
        let s = decode(&bytes);
        assert_eq!(encode(&s), bytes, "{}", config.name);
        // The sections hold what the agent reports.
        assert_eq!(s.config, config.to_json().as_bytes());
        let sizes: Vec<u64> = agent
            .state_space()
            .sizes()
            .iter()
            .map(|&k| k as u64)
            .collect();
        assert_eq!((s.sizes, s.n_actions), (sizes, 9));
        assert_eq!(s.q, agent.q());
        assert_eq!(s.temperature, agent.temperature());
        match agent.learner() {
            ibsr_core::learner::Learner::TrueOnlineSarsa(l) => {
                assert_eq!(s.q_old, l.q_old());
                assert_eq!(s.phase, l.compaction_phase());
                let traces: Vec<(u64, f64)> =
                    l.active_traces().map(|(i, v)| (i as u64, v)).collect();
                assert!(!traces.is_empty());
                assert_eq!(s.traces, traces);
                let recent: Vec<u64> = l.recent_states().map(|r| r as u64).collect();
                assert_eq!(s.recent, recent);
            }
            ibsr_core::learner::Learner::QLearning(_) => {
                assert_eq!((s.q_old, s.phase), (0.0, 0));
                assert!(s.traces.is_empty() && s.recent.is_empty());
            }
        }
    }
    // The Q-biased agent stores its LRLE window and one marginal-sum vector per input, each
    // summing Q over the input: (states / k) projections × 9 actions.
    let agent = mid_episode(&qbiased_with_marginals());
    let s = decode(&agent.to_bytes());
    assert!(!s.lrle.is_empty());
    assert_eq!(s.marginals.len(), s.sizes.len());
    let n_states: u64 = s.sizes.iter().product();
    for (sums, &k) in s.marginals.iter().zip(&s.sizes) {
        assert_eq!(sums.len() as u64, n_states / k * 9);
        let total: f64 = sums.iter().sum();
        let q_total: f64 = s.q.iter().sum();
        assert!((total - q_total).abs() <= 1e-9 * q_total.abs().max(1.0));
    }
}

/// Each edit keeps every section well formed on its own; the file is re-sealed, so only the
/// disagreement between sections (or with the configuration) can reject it.
#[test]
fn sections_that_disagree_are_invalid_files_naming_the_section() {
    type Edit = fn(&mut Sections);
    let qbiased = decode(&mid_episode(&qbiased_with_marginals()).to_bytes());
    let q_sr = decode(&mid_episode(&AgentConfig::q_sr()).to_bytes());
    let ibsr = decode(&mid_episode(&AgentConfig::tosl_ibsr()).to_bytes());
    let cases: [(&Sections, Edit, &str); 27] = [
        // Q-bias marginal sums: one vector too few or too many, a vector one value short or
        // long, a non-finite sum.
        (
            &qbiased,
            |s| s.marginals.truncate(s.marginals.len() - 1),
            "Q-bias state",
        ),
        (&qbiased, |s| s.marginals.push(vec![0.0; 3]), "Q-bias state"),
        (
            &qbiased,
            |s| {
                let n = s.marginals[0].len();
                s.marginals[0].truncate(n - 1);
            },
            "Q-bias state",
        ),
        (&qbiased, |s| s.marginals[1].push(0.0), "Q-bias state"),
        (
            &qbiased,
            |s| s.marginals[0][2] = f64::INFINITY,
            "Q-bias state",
        ),
        (
            &q_sr,
            |s| s.marginals = vec![vec![0.0; 9]],
            "without Q-bias",
        ),
        // Trace state: for a Q-learning agent at all; an index outside the table or twice;
        // a non-finite trace; a recent state outside the space; a phase of 8; a NaN Q_old.
        (&q_sr, |s| s.traces = vec![(0, 1.0)], "Q-learning"),
        (&q_sr, |s| s.recent = vec![0], "Q-learning"),
        (&q_sr, |s| s.phase = 1, "Q-learning"),
        (&q_sr, |s| s.q_old = 1.0, "Q-learning"),
        (
            &qbiased,
            |s| s.traces[0].0 = s.q.len() as u64,
            "trace state",
        ),
        (&qbiased, |s| s.traces[1].0 = s.traces[0].0, "trace state"),
        (&qbiased, |s| s.traces[0].1 = f64::NAN, "trace state"),
        (
            &qbiased,
            |s| s.recent = vec![s.sizes.iter().product()],
            "trace state",
        ),
        (&qbiased, |s| s.phase = 8, "trace state"),
        (&qbiased, |s| s.q_old = f64::NAN, "trace state"),
        // Temperature and LRLE window against the selector.
        (&q_sr, |s| s.temperature = 2.0, "temperature state"),
        (&q_sr, |s| s.lrle = vec![(0, 0.0)], "temperature state"),
        (&qbiased, |s| s.lrle = vec![(0, 0.0); 10_000], "LRLE state"),
        (&qbiased, |s| s.lrle[0].1 = f64::NAN, "LRLE state"),
        (&qbiased, |s| s.temperature = -1.0, "LRLE state"),
        (&ibsr, |s| s.lrle = vec![(0, 0.0)], "without LRLE"),
        (&ibsr, |s| s.temperature = 1e9, "annealing state"),
        // Table, shape and RNG.
        (&ibsr, |s| s.q[3] = f64::NAN, "Q table"),
        (&ibsr, |s| s.q.truncate(s.q.len() - 1), "Q table"),
        (
            &ibsr,
            |s| {
                s.n_actions = 0;
                s.q.clear();
            },
            "agent",
        ),
        (&ibsr, |s| s.rng = [0; 4], "RNG state"),
    ];
    for (i, (base, edit, section)) in cases.into_iter().enumerate() {
        let mut s = base.clone();
        edit(&mut s);
        let what = invalid_file(&encode(&s));
        assert!(
            what.contains(section),
            "case {i}: {what:?} lacks {section:?}"
        );
    }
}

/// A count is accepted up to the items the bytes left could hold and refused one above,
/// by the count check itself (its message), before anything is allocated or read.
#[test]
fn counts_are_bounded_by_the_bytes_left() {
    let s = decode(&mid_episode(&qbiased_with_marginals()).to_bytes());
    let (body, counts) = encode_body(&s);
    let item_bytes = |field: &str| match field {
        "configuration length" => 1,
        "LRLE window length" | "number of traces" => 16,
        _ => 8,
    };
    assert_eq!(counts.len(), 6 + s.marginals.len());
    let last = counts.last().unwrap().1;
    for (field, at) in counts {
        let left = (body.len() - (at + 8)) as u64;
        let fits = left / item_bytes(field);
        let with_count = |v: u64| {
            let mut b = body.clone();
            b[at..at + 8].copy_from_slice(&v.to_le_bytes());
            seal(b)
        };
        let refused = invalid_file(&with_count(fits + 1));
        assert!(
            refused.contains(&format!(
                "{field} = {} exceeds the data left in the file",
                fits + 1
            )),
            "{field}: {refused}"
        );
        // At the bound the count is taken: the last section's true count fills the file
        // exactly and loads; elsewhere a later read runs out (or fails) instead.
        if at == last {
            assert_eq!(
                Agent::from_bytes(&with_count(fits)).unwrap().to_bytes(),
                seal(body.clone())
            );
        } else {
            let taken = invalid_file(&with_count(fits));
            assert!(!taken.contains("exceeds"), "{field}: {taken}");
        }
        assert!(invalid_file(&with_count(u64::MAX)).contains("exceeds the data left"));
    }
}

/// 32 bytes per entry of a maximal table plus 1 MiB, as documented; a file one byte longer
/// is refused by its size before a byte is read.
#[cfg(unix)]
#[test]
fn the_file_size_limit_is_documented_and_enforced_before_reading() {
    // Checked before the sparse file is made: a mutated, much larger limit must fail here
    // rather than read gigabytes.
    assert_eq!(MAX_FILE_BYTES, 32 * (1 << 28) + (1 << 20));
    assert_eq!(MAX_FILE_BYTES, 32 * MAX_TABLE_ENTRIES as u64 + 1024 * 1024);
    let dir = std::env::temp_dir().join(format!("ibsr-persist-limit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("huge.agent");
    // Sparse: no disk space is used.
    let file = std::fs::File::create(&path).unwrap();
    file.set_len(MAX_FILE_BYTES + 1).unwrap();
    drop(file);
    let result = Agent::load(&path);
    std::fs::remove_dir_all(&dir).unwrap();
    match result {
        Err(Error::Io { path: p, reason }) => {
            assert_eq!(p, path.display().to_string());
            assert!(
                reason.contains(&format!("limit of {MAX_FILE_BYTES} bytes")),
                "{reason}"
            );
        }
        other => panic!("{:?}", other.map(|_| ())),
    }
}

/// The header checks at their boundaries: 8 bytes of magic alone, and every length up to
/// the 20 bytes of magic, version and checksum, are "truncated before the checksum"; from 20
/// bytes on (re-sealed, so the checksum holds) the file gets as far as the reader, which
/// finds the configuration length missing, then longer than the bytes left.
#[test]
fn headers_shorter_than_magic_version_and_checksum_are_truncated() {
    let bytes = mid_episode(&AgentConfig::q_sr()).to_bytes();
    for len in 0..8 {
        assert!(invalid_file(&bytes[..len]).contains("magic"), "{len}");
    }
    for len in 8..20 {
        let what = invalid_file(&bytes[..len]);
        assert!(
            what.contains("truncated before the checksum"),
            "{len}: {what}"
        );
    }
    for len in 20..48 {
        let what = invalid_file(&seal(bytes[..len - 8].to_vec()));
        let expected = if len < 28 {
            "truncated while reading configuration length"
        } else {
            "exceeds the data left"
        };
        assert!(what.contains(expected), "{len}: {what}");
    }
}
