//! Saving and loading agents: a versioned, checksummed binary format, written atomically.
//!
//! Layout (all integers and floats little-endian):
//!
//! | field | type |
//! |---|---|
//! | magic | 8 bytes `IBSRAGNT` |
//! | format version | `u32` ([`FORMAT_VERSION`]) |
//! | configuration | `u64` length + UTF-8 JSON of [`AgentConfig`] |
//! | state space | `u32` number of inputs + `u64` per size, `u64` number of actions |
//! | Q table | `u64` length + `f64` values, row-major |
//! | RNG | 4 × `u64` xoshiro256++ state |
//! | temperature | `f64` current temperature |
//! | LRLE window | `u64` length + (`u64` state, `f64` reward) pairs |
//! | Sarsa episode state | `f64` Q_old, `u32` compaction phase, `u64` count + (`u64` index, `f64` trace), `u64` count + `u64` recent states |
//! | Q-bias marginal sums | `u64` count, each `u64` length + `f64` values |
//! | checksum | `u64` FNV-1a of every preceding byte |
//!
//! Everything that influences later behaviour is stored, so a loaded agent continues exactly
//! as the saved one would have, even mid-episode.

use std::path::Path;

use crate::agent::{Agent, AgentConfig, SelectorState, Temperature};
use crate::error::{Error, Result};
use crate::files;
use crate::learner::Learner;
use crate::rng::Rng;
use crate::space::{MAX_TABLE_ENTRIES, StateSpace};

/// The first 8 bytes of a saved agent.
pub const MAGIC: &[u8; 8] = b"IBSRAGNT";
/// The version of the format this build writes and reads.
pub const FORMAT_VERSION: u32 = 1;
/// The largest agent file [`Agent::load`] reads and [`Agent::save`] writes: room for 32
/// bytes per entry of a [`MAX_TABLE_ENTRIES`] table (8 for its Q value, 16 for a trace,
/// 8 for Q-bias marginal sums), plus 1 MiB for the configuration and the small sections.
/// Only an agent of a near-maximal table with marginal sums for several inputs comes
/// close; bounding the read keeps a file that never ends (or a huge foreign file) from
/// filling memory.
pub const MAX_FILE_BYTES: u64 = 32 * MAX_TABLE_ENTRIES as u64 + (1 << 20);

/// 64-bit FNV-1a: detects truncation, bit flips and edits of the file.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

struct Writer(Vec<u8>);

impl Writer {
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn usize(&mut self, v: usize) {
        self.u64(v as u64);
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64s(&mut self, v: &[f64]) {
        self.usize(v.len());
        for &x in v {
            self.f64(x);
        }
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

fn bad(what: impl Into<String>) -> Error {
    Error::InvalidFile { what: what.into() }
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize, field: &str) -> Result<&'a [u8]> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.bytes.len())
            .ok_or_else(|| bad(format!("truncated while reading {field}")))?;
        let out = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(out)
    }
    fn u32(&mut self, field: &str) -> Result<u32> {
        Ok(u32::from_le_bytes(
            self.take(4, field)?.try_into().expect("4 bytes"),
        ))
    }
    fn u64(&mut self, field: &str) -> Result<u64> {
        Ok(u64::from_le_bytes(
            self.take(8, field)?.try_into().expect("8 bytes"),
        ))
    }
    /// A count or index; also bounded by the bytes left (`min_item_bytes` per item) so that a
    /// corrupt length cannot trigger a huge allocation.
    fn count(&mut self, field: &str, min_item_bytes: usize) -> Result<usize> {
        let v = self.u64(field)?;
        let left = (self.bytes.len() - self.pos) as u64;
        if min_item_bytes > 0 && v > left / min_item_bytes as u64 {
            return Err(bad(format!(
                "{field} = {v} exceeds the data left in the file"
            )));
        }
        usize::try_from(v).map_err(|_| bad(format!("{field} = {v} does not fit in memory")))
    }
    fn index(&mut self, field: &str) -> Result<usize> {
        let v = self.u64(field)?;
        usize::try_from(v).map_err(|_| bad(format!("{field} = {v} out of range")))
    }
    fn f64(&mut self, field: &str) -> Result<f64> {
        Ok(f64::from_le_bytes(
            self.take(8, field)?.try_into().expect("8 bytes"),
        ))
    }
    fn f64s(&mut self, field: &str) -> Result<Vec<f64>> {
        let n = self.count(field, 8)?;
        (0..n).map(|_| self.f64(field)).collect()
    }
}

impl Agent {
    /// The agent as bytes in the format of this module.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut w = Writer(Vec::new());
        w.0.extend_from_slice(MAGIC);
        w.u32(FORMAT_VERSION);
        let config = self.config.to_json();
        w.usize(config.len());
        w.0.extend_from_slice(config.as_bytes());
        w.u32(self.space.n_inputs() as u32);
        for &k in self.space.sizes() {
            w.usize(k);
        }
        w.usize(self.n_actions);
        w.f64s(self.learner.q());
        for word in self.rng.state() {
            w.u64(word);
        }
        w.f64(self.temperature());
        match &self.selector {
            SelectorState::Boltzmann(Temperature::Lrle(l))
            | SelectorState::QBiased(_, Temperature::Lrle(l)) => {
                let history: Vec<(usize, f64)> = l.history().collect();
                w.usize(history.len());
                for (s, r) in history {
                    w.usize(s);
                    w.f64(r);
                }
            }
            _ => w.usize(0),
        }
        match &self.learner {
            Learner::TrueOnlineSarsa(l) => {
                w.f64(l.q_old());
                w.u32(l.compaction_phase());
                w.usize(l.n_active_traces());
                for (index, value) in l.active_traces() {
                    w.usize(index);
                    w.f64(value);
                }
                let recent: Vec<usize> = l.recent_states().collect();
                w.usize(recent.len());
                for s in recent {
                    w.usize(s);
                }
            }
            Learner::QLearning(_) => {
                w.f64(0.0);
                w.u32(0);
                w.usize(0);
                w.usize(0);
            }
        }
        match self.selector.bias() {
            Some(bias) => {
                let sums = bias.marginal_sums();
                w.usize(sums.len());
                for s in sums {
                    w.f64s(s);
                }
            }
            None => w.usize(0),
        }
        let checksum = fnv1a(&w.0);
        w.u64(checksum);
        w.0
    }

    /// An agent from bytes written by [`Agent::to_bytes`]. Truncated, corrupt, foreign,
    /// other-version or inconsistent data is an [`Error::InvalidFile`] naming what was wrong.
    pub fn from_bytes(bytes: &[u8]) -> Result<Agent> {
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err(bad("not an ibsr agent file (wrong magic bytes)"));
        }
        if bytes.len() < MAGIC.len() + 4 + 8 {
            return Err(bad("truncated before the checksum"));
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if version != FORMAT_VERSION {
            return Err(bad(format!(
                "format version {version}, this build reads version {FORMAT_VERSION}"
            )));
        }
        let (body, tail) = bytes.split_at(bytes.len() - 8);
        let stored = u64::from_le_bytes(tail.try_into().expect("8 bytes"));
        if fnv1a(body) != stored {
            return Err(bad("checksum mismatch: the file is truncated or corrupt"));
        }
        let mut r = Reader {
            bytes: body,
            pos: 12,
        };
        let config_len = r.count("configuration length", 1)?;
        let config_json = std::str::from_utf8(r.take(config_len, "configuration")?)
            .map_err(|_| bad("configuration is not UTF-8"))?;
        let config =
            AgentConfig::from_json(config_json).map_err(|e| bad(format!("configuration: {e}")))?;
        let n_inputs = r.u32("number of inputs")? as usize;
        let sizes = (0..n_inputs)
            .map(|_| r.index("state-space size"))
            .collect::<Result<Vec<_>>>()?;
        let space = StateSpace::new(sizes).map_err(|e| bad(format!("state space: {e}")))?;
        let n_actions = r.index("number of actions")?;
        let q = r.f64s("Q table")?;
        let expected = space.n_states().checked_mul(n_actions);
        if expected != Some(q.len()) {
            return Err(bad(format!(
                "Q table has {} values, the shape says {} states × {n_actions} actions",
                q.len(),
                space.n_states()
            )));
        }
        let mut agent =
            Agent::new(&config, &space, n_actions, 0).map_err(|e| bad(format!("agent: {e}")))?;
        agent
            .learner
            .set_q(q)
            .map_err(|e| bad(format!("Q table: {e}")))?;
        let mut words = [0u64; 4];
        for w in &mut words {
            *w = r.u64("RNG state")?;
        }
        agent.rng = Rng::from_state(words).map_err(|e| bad(format!("RNG state: {e}")))?;
        let temperature = r.f64("temperature")?;
        let n_history = r.count("LRLE window length", 16)?;
        let mut history = Vec::with_capacity(n_history);
        for _ in 0..n_history {
            history.push((r.index("LRLE state")?, r.f64("LRLE reward")?));
        }
        match &mut agent.selector {
            SelectorState::Boltzmann(Temperature::Fixed(t))
            | SelectorState::QBiased(_, Temperature::Fixed(t)) => {
                if temperature != *t || n_history != 0 {
                    return Err(bad("temperature state does not match the configuration"));
                }
            }
            SelectorState::Boltzmann(Temperature::Lrle(l))
            | SelectorState::QBiased(_, Temperature::Lrle(l)) => {
                l.restore(&history, temperature)
                    .map_err(|e| bad(format!("LRLE state: {e}")))?
            }
            SelectorState::Informed { params, .. } => {
                if n_history != 0 {
                    return Err(bad("LRLE window stored for an agent without LRLE"));
                }
                params
                    .annealing
                    .set_temperature(temperature)
                    .map_err(|e| bad(format!("annealing state: {e}")))?
            }
        }
        let q_old = r.f64("Q_old")?;
        let phase = r.u32("trace compaction phase")?;
        let n_traces = r.count("number of traces", 16)?;
        let mut traces = Vec::with_capacity(n_traces);
        for _ in 0..n_traces {
            traces.push((r.index("trace index")?, r.f64("trace value")?));
        }
        let n_recent = r.count("number of recent states", 8)?;
        let recent = (0..n_recent)
            .map(|_| r.index("recent state"))
            .collect::<Result<Vec<_>>>()?;
        match &mut agent.learner {
            Learner::TrueOnlineSarsa(l) => l
                .restore_episode_state(q_old, &traces, &recent, phase)
                .map_err(|e| bad(format!("trace state: {e}")))?,
            Learner::QLearning(_) => {
                if q_old != 0.0 || phase != 0 || n_traces != 0 || n_recent != 0 {
                    return Err(bad("trace state stored for a Q-learning agent"));
                }
            }
        }
        let n_marginals = r.count("number of marginal sums", 8)?;
        let sums = (0..n_marginals)
            .map(|_| r.f64s("marginal sums"))
            .collect::<Result<Vec<_>>>()?;
        match agent.selector.bias_mut() {
            Some(bias) => bias
                .restore_marginal_sums(&sums)
                .map_err(|e| bad(format!("Q-bias state: {e}")))?,
            None if n_marginals == 0 => {}
            None => return Err(bad("Q-bias state stored for an agent without Q-bias")),
        }
        if r.pos != body.len() {
            return Err(bad(format!(
                "{} unexpected bytes after the Q-bias state",
                body.len() - r.pos
            )));
        }
        Ok(agent)
    }

    /// Writes the agent to `path` atomically with [`files::write_atomic`]: the bytes go to
    /// a uniquely named temporary file in the same directory (`.NAME.XXXXXXXX.tmp`, see
    /// [`files::TEMP_SUFFIX`]), which is synced and renamed over `path`, so `path` never
    /// holds a partial agent, even when several threads or processes save to it at once.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let bytes = self.to_bytes();
        if bytes.len() as u64 > MAX_FILE_BYTES {
            return Err(Error::invalid(
                "agent size in bytes",
                bytes.len(),
                "must not exceed persist::MAX_FILE_BYTES (Agent::load would refuse the file)",
            ));
        }
        files::write_atomic(path, |w| w.write_all(&bytes))?;
        Ok(())
    }

    /// Reads an agent saved by [`Agent::save`]. Anything but a regular file (a FIFO, a
    /// device, a directory) is an [`Error::Io`] at once, without blocking, and at most
    /// [`MAX_FILE_BYTES`] are read.
    pub fn load(path: impl AsRef<Path>) -> Result<Agent> {
        let path = path.as_ref();
        let bytes = files::read_regular_file(path, MAX_FILE_BYTES)?;
        Agent::from_bytes(&bytes).map_err(|e| match e {
            Error::InvalidFile { what } => Error::InvalidFile {
                what: format!("{}: {what}", path.display()),
            },
            e => e,
        })
    }
}
