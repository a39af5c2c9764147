//! `ibsr.Agent`: a learner plus its action selector, built by name with overridable
//! parameters; acts and learns step by step from Python, or trains whole runs in Rust.

use ibsr_core::agent::{Agent, AgentConfig, ConfigBase};
use ibsr_core::evaluate::{Episode, Policy, evaluate};
use ibsr_core::train::{GoalMode, TrainConfig, train};
use ibsr_core::{Env, StateSpace};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyString};

use std::sync::{Mutex, MutexGuard};

use crate::convert::{
    Flag, Float, FsPath, Int, Seed, Text, f64_vector, state_index, table_to_numpy,
};
use crate::errors::{IntoPyResult, Kind, detach_guarded, new_err};
use crate::py_task::PyTask;
use crate::record::record_to_dict;
use crate::space::PyStateSpace;

/// Python spellings of configuration keys that cannot be used as keyword arguments.
const ALIASES: [(&str, &str); 1] = [("lam", "lambda")];

/// A dict of overrides as a configuration value (any JSON-like value works, see
/// [`crate::convert::config_value`]), with the aliases of [`ALIASES`] renamed.
fn overrides_value(py: Python<'_>, overrides: &Bound<'_, PyDict>) -> PyResult<serde_json::Value> {
    let renamed = PyDict::new(py);
    for (k, v) in overrides.iter() {
        let key = k.extract::<Text>()?.get("**overrides")?;
        let key = ALIASES
            .iter()
            .find(|(alias, _)| *alias == key)
            .map_or(key.clone(), |(_, real)| real.to_string());
        renamed.set_item(key, v)?;
    }
    crate::convert::config_value("agent parameters", &renamed)
}

/// A configuration as the dict of its JSON form (every field, in the form's order).
fn config_dict<'py>(py: Python<'py>, config: &AgentConfig) -> PyResult<Bound<'py, PyAny>> {
    pythonize::pythonize(py, config)
        .map_err(|e| new_err(Kind::Ibsr, format!("the agent's configuration: {e}")))
}

/// The agent configuration from a preset name or a complete config dict, then overrides
/// (resolved and validated by [`AgentConfig::resolve`]).
pub fn build_config(
    py: Python<'_>,
    name_or_config: &Bound<'_, PyAny>,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<AgentConfig> {
    let value = |dict: &Bound<'_, PyDict>| overrides_value(py, dict);
    let complete;
    let base = if let Ok(name) = name_or_config.cast::<PyString>() {
        ConfigBase::Preset(name.to_str()?)
    } else if let Ok(dict) = name_or_config.cast::<PyDict>() {
        complete = value(dict)?;
        ConfigBase::Complete(&complete)
    } else {
        return Err(new_err(
            Kind::InvalidType,
            format!(
                "invalid parameter `name_or_config`: expected an agent name (str) or a \
                 complete config (dict), got {}",
                crate::convert::type_name(name_or_config)
            ),
        ));
    };
    let overrides = overrides.filter(|o| !o.is_empty()).map(value).transpose()?;
    AgentConfig::resolve(base, overrides.as_ref()).py()
}

/// The state space and action count of a StateSpace, a Task, or a (wrapped) ibsr env.
fn space_of(
    space_or_env: &Bound<'_, PyAny>,
    n_actions: Option<usize>,
) -> PyResult<(StateSpace, usize)> {
    if let Ok(space) = space_or_env.cast::<PyStateSpace>() {
        return Ok((space.get().inner.clone(), n_actions.unwrap_or(9)));
    }
    let task = PyTask::unwrap_env("space_or_env", space_or_env).map_err(|_| {
        new_err(
            Kind::InvalidType,
            format!(
                "invalid parameter `space_or_env`: expected a StateSpace, an ibsr environment \
                 or a Task, got {}",
                crate::convert::type_name(space_or_env)
            ),
        )
    })?;
    let inner = task.get().lock()?;
    Ok((
        inner.state_space().clone(),
        n_actions.unwrap_or(inner.n_actions()),
    ))
}

/// A learning agent: a tabular learner, an action selector and its own seeded RNG.
///
/// ``Agent(name_or_config, space_or_env, *, n_actions=None, seed=0, **overrides)`` builds the
/// preset ``"q-sr"``, ``"tosl-qbiassr"`` or ``"tosl-ibsr"`` (or a complete config dict, as
/// returned by ``.config``) with any field overridden by keyword (``lam`` is accepted for
/// ``lambda``); every value is validated in Rust (ConfigError for unknown names or fields,
/// InvalidParameterError for bad values). ``space_or_env`` is a StateSpace (then
/// ``n_actions`` defaults to 9) or an ibsr environment (Gymnasium wrappers are unwrapped).
///
/// Step by step: ``begin_episode()`` at each episode start, ``a = act(s, heuristic)``, step the
/// environment, ``a2 = act(s2, heuristic2)``, ``learn(s, a, r, s2, a2, terminal)``. Or
/// ``train(env, ...)`` runs a whole run in Rust with the GIL released.
///
/// One call at a time: a call while another thread's call on the same agent runs (``train``
/// and ``evaluate`` release the GIL) raises ``BusyError``.
#[pyclass(module = "ibsr._core", name = "Agent", frozen)]
pub struct PyAgent {
    inner: Mutex<Agent>,
}

impl PyAgent {
    fn new_from(agent: Agent) -> Self {
        Self {
            inner: Mutex::new(agent),
        }
    }

    /// The agent, or `BusyError` if another call holds it.
    fn lock(&self) -> PyResult<MutexGuard<'_, Agent>> {
        crate::exclusive::lock(&self.inner, "this Agent")
    }
}

#[pymethods]
impl PyAgent {
    #[new]
    #[pyo3(
        signature = (name_or_config, space_or_env, *, n_actions = None, seed = Seed(0), **overrides),
        text_signature = "(name_or_config, space_or_env, *, n_actions=None, seed=0, **overrides)"
    )]
    fn new(
        py: Python<'_>,
        name_or_config: &Bound<'_, PyAny>,
        space_or_env: &Bound<'_, PyAny>,
        n_actions: Option<Int>,
        seed: Seed,
        overrides: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let config = build_config(py, name_or_config, overrides)?;
        let n_actions = n_actions
            .map(|n| crate::convert::count("n_actions", &n))
            .transpose()?;
        let (space, n_actions) = space_of(space_or_env, n_actions)?;
        Ok(Self::new_from(
            Agent::new(&config, &space, n_actions, seed.0).py()?,
        ))
    }

    /// The preset names ``Agent`` accepts.
    #[staticmethod]
    fn presets() -> Vec<&'static str> {
        AgentConfig::NAMES.to_vec()
    }

    /// The complete configuration of a preset, as a dict (what ``.config`` would return).
    #[staticmethod]
    fn preset_config<'py>(py: Python<'py>, name: Text) -> PyResult<Bound<'py, PyAny>> {
        config_dict(py, &AgentConfig::by_name(&name.get("name")?).py()?)
    }

    /// Starts an episode: traces, temperature and the LRLE window reset; Q carries over.
    fn begin_episode(&self) -> PyResult<()> {
        self.lock()?.begin_episode();
        Ok(())
    }

    /// Cuts the eligibility traces without resetting the temperature (a restart inside an
    /// episode).
    fn end_trajectory(&self) -> PyResult<()> {
        self.lock()?.end_trajectory();
        Ok(())
    }

    /// Chooses an action in ``state``. ``heuristic`` holds I(s'_a) for every action (the
    /// env's ``info["heuristic"]``): required by the informed selector (tosl-ibsr), ignored
    /// otherwise.
    #[pyo3(signature = (state, heuristic = None))]
    fn act(&self, state: Int, heuristic: Option<&Bound<'_, PyAny>>) -> PyResult<usize> {
        let (s, uses_heuristic) = {
            let agent = self.lock()?;
            let s = state_index(&state, agent.state_space().n_states())?;
            (s, agent.uses_heuristic())
        };
        if !uses_heuristic {
            return self.lock()?.act(s, &[]).py();
        }
        // Fast path: a contiguous float64 array (what envs return) is read in place. Any
        // other array-like is converted before the agent is locked: converting it may run
        // Python code, which may call into this agent.
        let fast = heuristic
            .and_then(|h| h.cast::<PyArray1<f64>>().ok())
            .and_then(|a| a.try_readonly().ok())
            .filter(|view| view.as_slice().is_ok());
        let converted = match (&fast, heuristic) {
            (Some(_), _) => Vec::new(),
            (None, Some(h)) => f64_vector("heuristic", h)?,
            (None, None) => Vec::new(),
        };
        let h = match &fast {
            Some(view) => view.as_slice().unwrap_or(&[]),
            None => converted.as_slice(),
        };
        let mut agent = self.lock()?;
        check_heuristic(&agent, h.len())?;
        agent.act(s, h).py()
    }

    /// Learns from the transition (state, action, reward, next_state, next_action);
    /// ``terminal`` means next_state ends the episode. ``next_action`` is the action ``act``
    /// chose in next_state (ignored by Q-learning).
    #[pyo3(signature = (state, action, reward, next_state, next_action, terminal))]
    fn learn(
        &self,
        state: Int,
        action: Int,
        reward: Float,
        next_state: Int,
        next_action: Int,
        terminal: Flag,
    ) -> PyResult<()> {
        let mut agent = self.lock()?;
        let step = crate::learners::step(
            agent.state_space().n_states(),
            agent.n_actions(),
            (state, action, reward, next_state, next_action, terminal),
        )?;
        agent.learn(&step).py()
    }

    /// Trains on ``env`` (an ibsr env or Task) for a whole run, in Rust with the GIL released:
    /// ``episodes`` episodes of ``steps`` steps; Q carries over, traces/temperature/pose reset
    /// per episode. ``goal_mode``: ``"latch"`` (after more than ``latch_steps`` steps at the
    /// goal the rest of the episode is logged at the goal reward, without learning),
    /// ``"restart"`` or ``"continue"``. Returns the run's dict of NumPy arrays (see
    /// ``run_experiment``). The same seeds give bit-identical results. The environment is
    /// left where the run ended: reset it before stepping it from Python again.
    #[pyo3(signature = (
        env, episodes = Int::Value(6), steps = Int::Value(3600), seed = Seed(0), goal_mode = Text::of("latch"), *,
        latch_steps = Int::Value(5), record_trajectory = Flag::of(false), measure_time = Flag::of(true)
    ),
    text_signature = "($self, env, episodes=6, steps=3600, seed=0, goal_mode='latch', *, latch_steps=5, record_trajectory=False, measure_time=True)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn train<'py>(
        &self,
        py: Python<'py>,
        env: &Bound<'py, PyAny>,
        episodes: Int,
        steps: Int,
        seed: Seed,
        goal_mode: Text,
        latch_steps: Int,
        record_trajectory: Flag,
        measure_time: Flag,
    ) -> PyResult<Bound<'py, PyDict>> {
        let config = train_config(
            &episodes,
            &steps,
            &goal_mode.get("goal_mode")?,
            &latch_steps,
            record_trajectory.get("record_trajectory")?,
            measure_time.get("measure_time")?,
        )?;
        let task = PyTask::unwrap_env("env", env)?;
        let mut task = task.get().lock()?;
        let task = &mut *task;
        let mut agent = self.lock()?;
        let agent = &mut *agent;
        let record = detach_guarded(py, || train(task, agent, &config, seed.0))?.py()?;
        record_to_dict(py, &record)
    }

    /// Runs ``episodes`` evaluation episodes on ``env`` without learning (the agent itself
    /// is not changed: a copy acts). ``policy="agent"`` follows the agent's own selection
    /// rule; ``"greedy"`` takes the best action of the learned Q table. An episode ends at
    /// the goal or after ``steps`` steps. Returns a dict of per-episode NumPy arrays
    /// ``total_reward``, ``reached_goal``, ``steps``, ``collisions``, ``path_length`` and
    /// ``trajectories`` (a list of (steps + 1, 2) position arrays).
    #[pyo3(
        signature = (env, episodes = Int::Value(1), steps = Int::Value(3600), seed = Seed(0), *, policy = Text::of("agent")),
        text_signature = "($self, env, episodes=1, steps=3600, seed=0, *, policy='agent')"
    )]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        env: &Bound<'py, PyAny>,
        episodes: Int,
        steps: Int,
        seed: Seed,
        policy: Text,
    ) -> PyResult<Bound<'py, PyDict>> {
        let policy = policy.get("policy")?.parse::<Policy>().py()?;
        // Every episode's result is kept (with its trajectory of up to steps + 1 positions):
        // both are bounded before anything is allocated, as for a training run.
        let (episodes, steps) = crate::limits::run_shape(&episodes, &steps)?;
        let task = PyTask::unwrap_env("env", env)?;
        let mut task = task.get().lock()?;
        let task = &mut *task;
        let agent = self.lock()?;
        let agent = &*agent;
        let result = detach_guarded(py, || {
            evaluate(task, agent, episodes, steps, seed.0, policy)
        })?
        .py()?;
        let d = PyDict::new(py);
        let floats = |f: fn(&Episode) -> f64| PyArray1::from_iter(py, result.iter().map(f));
        let ints = |f: fn(&Episode) -> i64| PyArray1::from_iter(py, result.iter().map(f));
        d.set_item("total_reward", floats(|e| e.total_reward))?;
        d.set_item(
            "reached_goal",
            PyArray1::from_iter(py, result.iter().map(|e| e.reached_goal)),
        )?;
        d.set_item("steps", ints(|e| e.steps as i64))?;
        d.set_item("collisions", ints(|e| e.collisions as i64))?;
        d.set_item("path_length", floats(|e| e.path_length))?;
        let trajectories = result
            .iter()
            .map(|e| {
                let flat: Vec<f64> = e.positions.iter().flatten().copied().collect();
                table_to_numpy(py, &flat, e.positions.len(), 2)
            })
            .collect::<PyResult<Vec<_>>>()?;
        d.set_item("trajectories", trajectories)?;
        Ok(d)
    }

    /// The Q table as a new float64 array of shape (n_states, n_actions).
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let agent = self.lock()?;
        table_to_numpy(
            py,
            agent.q(),
            agent.state_space().n_states(),
            agent.n_actions(),
        )
    }

    /// The QBIASSR bias vector of ``state`` under the current Q table.
    fn bias<'py>(&self, py: Python<'py>, state: Int) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let agent = self.lock()?;
        let space = agent.state_space();
        let s = state_index(&state, space.n_states())?;
        let mut out = vec![0.0; agent.n_actions()];
        ibsr_core::select::q_bias::q_bias(space, agent.q(), agent.n_actions(), s, &mut out).py()?;
        Ok(PyArray1::from_vec(py, out))
    }

    /// The temperature the next selection starts from.
    #[getter]
    fn temperature(&self) -> PyResult<f64> {
        Ok(self.lock()?.temperature())
    }

    /// The complete configuration as a dict (pass it back to ``Agent`` to rebuild the agent).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        config_dict(py, self.lock()?.config())
    }

    /// The configuration's name (the preset's, unless overridden).
    #[getter]
    fn name(&self) -> PyResult<String> {
        Ok(self.lock()?.config().name.clone())
    }

    /// The state space.
    #[getter]
    fn state_space(&self) -> PyResult<PyStateSpace> {
        Ok(PyStateSpace::from(self.lock()?.state_space()))
    }

    /// Number of actions.
    #[getter]
    fn n_actions(&self) -> PyResult<usize> {
        Ok(self.lock()?.n_actions())
    }

    /// Writes the agent (config, Q table, RNG and episode state) to ``path`` atomically.
    /// Raises PersistError if the file cannot be written.
    fn save(&self, py: Python<'_>, path: FsPath) -> PyResult<()> {
        let path = path.get("path")?;
        let agent = self.lock()?;
        let agent = &*agent;
        detach_guarded(py, || agent.save(&path))?.py()
    }

    /// Reads an agent written by ``save``; continues exactly where the saved one stopped.
    /// Raises PersistError for a missing, truncated, corrupt or mismatched file.
    #[staticmethod]
    fn load(py: Python<'_>, path: FsPath) -> PyResult<Self> {
        let path = path.get("path")?;
        let inner = detach_guarded(py, || Agent::load(&path))?.py()?;
        Ok(Self::new_from(inner))
    }

    /// The agent in the binary format of ``save``.
    fn to_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        Ok(PyBytes::new(py, &self.lock()?.to_bytes()))
    }

    /// An agent from the bytes of ``to_bytes``.
    #[staticmethod]
    fn from_bytes(data: &Bound<'_, PyAny>) -> PyResult<Self> {
        let data = crate::convert::byte_string("data", data)?;
        Ok(Self::new_from(Agent::from_bytes(&data).py()?))
    }

    /// Pickling support: an agent pickles as the bytes of ``to_bytes``.
    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
        py: Python<'py>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>,))> {
        let from_bytes = slf.get_type().getattr("from_bytes")?;
        Ok((
            from_bytes,
            (PyBytes::new(py, &slf.get().lock()?.to_bytes()),),
        ))
    }

    fn __repr__(&self) -> String {
        match self.inner.try_lock() {
            Ok(agent) => format!(
                "Agent({:?}, states={}, actions={})",
                agent.config().name,
                agent.state_space().n_states(),
                agent.n_actions()
            ),
            Err(_) => "Agent(<in use by another call>)".to_string(),
        }
    }
}

/// ShapeMismatchError unless `len` is the agent's number of actions.
fn check_heuristic(agent: &Agent, len: usize) -> PyResult<()> {
    if len != agent.n_actions() {
        return Err(new_err(
            Kind::ShapeMismatch,
            format!(
                "shape mismatch for `heuristic`: expected {} values (one per action), got {len}",
                agent.n_actions()
            ),
        ));
    }
    Ok(())
}

/// A validated `TrainConfig` from the Python keyword arguments.
pub fn train_config(
    episodes: &Int,
    steps: &Int,
    goal_mode_name: &str,
    latch_steps: &Int,
    record_trajectory: bool,
    measure_time: bool,
) -> PyResult<TrainConfig> {
    let (episodes, steps) = crate::limits::run_shape(episodes, steps)?;
    let latch_steps = crate::convert::count("latch_steps", latch_steps)?;
    let goal_mode = GoalMode::parse(goal_mode_name, latch_steps).py()?;
    Ok(TrainConfig {
        record_trajectory,
        measure_time,
        ..TrainConfig::new(episodes, steps, goal_mode).py()?
    })
}
