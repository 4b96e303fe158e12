//! `gpstps._gpstps`, the extension module of the Python package `gpstps`: the Rust side of
//! its Gymnasium environments (every registered task and wrapper, stepped through the
//! engine's gate one tick or one segment at a time), saved agents, results folders and the
//! `stps` command line. The Python package (`python/gpstps/`) wraps these in Gymnasium's
//! types; users call that, not this module.

use gpstps::core::engine::{run_segment, EpisodeMode};
use gpstps::core::experiment::{evaluate, EvalSpec};
use gpstps::core::format::rows::{read_csv, CurveRow, EvalRow};
use gpstps::core::format::{files, Summary};
use gpstps::core::registry::{self, Kind};
use gpstps::core::rng::run_seed;
use gpstps::core::saved::SavedAgent;
use gpstps::core::{stream_rng, Action, ActionSpace, EnvSpec, Environment, StpsRng, TaskInfo};
use numpy::{IntoPyArray, PyArray1};
use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::error::Error;
use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard};

mod pyenv;

create_exception!(
    _gpstps,
    GpstpsError,
    PyRuntimeError,
    "An error of gpstps's Rust side while it ran: a task that failed or returned a non-finite \
     or wrongly sized observation or reward, an episode stepped before a reset or after its end, \
     a saved agent that does not fit its task."
);

/// `error` and its causes, as `stps` prints them (`a: b: c`).
fn chain(error: &dyn Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        let cause_text = cause.to_string();
        // thiserror messages often repeat their source: print each cause once.
        if !text.contains(&cause_text) {
            text.push_str(": ");
            text.push_str(&cause_text);
        }
        source = cause.source();
    }
    text
}

fn run_error(error: &dyn Error) -> PyErr {
    GpstpsError::new_err(chain(error))
}

fn value_error(error: &dyn Error) -> PyErr {
    PyValueError::new_err(chain(error))
}

/// The `[env]` types that run a Python environment: not Rust tasks to offer to Python.
const PYTHON_ENV_TYPES: [&str; 2] = ["gymnasium", "python"];

/// Every registered Rust environment as `(name, description, has_defaults)`: `has_defaults` is
/// whether it builds with no settings (tasks do; wrappers need `inner` and their own).
#[pyfunction]
fn registered_envs() -> Vec<(String, String, bool)> {
    gpstps::link_all();
    registry::registered(Some(Kind::Env))
        .into_iter()
        .filter(|r| !PYTHON_ENV_TYPES.contains(&r.name))
        .map(|r| {
            let has_defaults =
                serde_json::from_value::<Box<dyn EnvSpec>>(serde_json::json!({ "type": r.name }))
                    .is_ok_and(|spec| spec.make().is_ok());
            (r.name.to_string(), r.description.to_string(), has_defaults)
        })
        .collect()
}

/// An environment's settings from their JSON form (`{"type": ..., ...}`); an unknown type
/// is named with the registered ones, a bad field with typetag's message.
fn env_spec(spec_json: &str) -> PyResult<Box<dyn EnvSpec>> {
    gpstps::link_all();
    serde_json::from_str::<Box<dyn EnvSpec>>(spec_json).map_err(|e| {
        let name = serde_json::from_str::<serde_json::Value>(spec_json)
            .ok()
            .and_then(|v| v.get("type").and_then(|t| t.as_str()).map(str::to_string))
            .unwrap_or_default();
        if registry::is_registered(Kind::Env, &name) {
            PyValueError::new_err(format!("environment `{name}`: {e}"))
        } else {
            let known: Vec<&str> = registry::registered(Some(Kind::Env))
                .into_iter()
                .map(|r| r.name)
                .collect();
            PyValueError::new_err(format!(
                "unknown environment `{name}`; the registered ones are {}",
                known.join(", ")
            ))
        }
    })
}

/// What `RustEnv::step_segment` returns to Python: the observation after the segment, its
/// summed reward, terminated, truncated, the ticks it ran and the segments opened so far in
/// the episode.
type SegmentTuple<'py> = (Bound<'py, PyArray1<f64>>, f64, bool, bool, usize, usize);

/// What a [`RustEnv`] holds between calls.
struct EnvState {
    env: Box<dyn Environment>,
    /// The observation the next tick starts from; `None` before the first reset.
    observation: Option<Vec<f64>>,
    /// Ticks stepped in this episode.
    tick: usize,
    /// Segments opened in this episode.
    decisions: usize,
    /// Resets so far, less one: the episode's index in error messages.
    episode: usize,
    /// The episode terminated, was truncated or failed.
    ended: bool,
}

/// A registered task (or a wrapper around one) built from its settings, stepped through the
/// engine's gate: one tick at a time (each tick its own segment, as `stps rollout` steps) or
/// one segment of a chosen duration at a time (the self-triggered view).
#[pyclass(module = "gpstps._gpstps", frozen)]
struct RustEnv {
    spec: Box<dyn EnvSpec>,
    observation_dim: usize,
    action_space: ActionSpace,
    action_names: Vec<String>,
    state: Mutex<EnvState>,
}

impl RustEnv {
    fn lock(&self) -> MutexGuard<'_, EnvState> {
        // A panic while the lock was held leaves a state that is still whole (every
        // field is written after the step that could fail), so a poisoned lock is usable.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// `obj` as an action of this environment, or a ValueError that names the space.
    fn action(&self, obj: &Bound<'_, PyAny>) -> PyResult<Action> {
        match &self.action_space {
            ActionSpace::Discrete { n } => {
                let bad = || {
                    PyValueError::new_err(format!(
                        "action {obj} is not one of the {n} discrete actions 0..{n}"
                    ))
                };
                let i: i64 = obj.extract().map_err(|_| bad())?;
                usize::try_from(i)
                    .ok()
                    .filter(|i| i < n)
                    .map(Action::Discrete)
                    .ok_or_else(bad)
            }
            ActionSpace::Continuous { low, .. } => {
                let values: Vec<f64> = match obj.extract::<f64>() {
                    Ok(x) => vec![x],
                    Err(_) => obj.extract().map_err(|_| {
                        PyValueError::new_err(format!(
                            "action {obj} is not a vector of {} numbers",
                            low.len()
                        ))
                    })?,
                };
                if values.len() != low.len() {
                    return Err(PyValueError::new_err(format!(
                        "action {obj} has {} numbers; the action space has {}",
                        values.len(),
                        low.len()
                    )));
                }
                if let Some(x) = values.iter().find(|x| !x.is_finite()) {
                    return Err(PyValueError::new_err(format!(
                        "action {obj} holds {x}, not a finite number"
                    )));
                }
                Ok(Action::Continuous(values))
            }
        }
    }

    /// Run one segment from the current observation; see [`RustEnv::step_segment`].
    fn segment(
        &self,
        action: Action,
        duration: u32,
        tau_max: u32,
    ) -> PyResult<(Vec<f64>, f64, bool, bool, usize, usize)> {
        let mut guard = self.lock();
        let state = &mut *guard;
        let Some(observation) = state.observation.clone() else {
            return Err(GpstpsError::new_err(
                "the environment has not been reset: call reset first",
            ));
        };
        if state.ended {
            return Err(GpstpsError::new_err(format!(
                "episode {} has ended: call reset first",
                state.episode
            )));
        }
        let (tick, episode) = (state.tick, state.episode);
        // The GIL is kept: a segment is at most tau_max ticks, and another Python thread
        // waiting for this environment's lock while holding the GIL would deadlock with a
        // segment waiting to take the GIL back.
        let outcome = run_segment(
            state.env.as_mut(),
            observation,
            &action,
            duration,
            tau_max,
            tick,
            usize::MAX,
            episode,
        );
        match outcome {
            Ok(segment) => {
                state.tick += segment.ticks.len();
                state.decisions += 1;
                state.ended = segment.terminated || segment.truncated;
                state.observation = Some(segment.observation.clone());
                Ok((
                    segment.observation,
                    segment.reward,
                    segment.terminated,
                    segment.truncated,
                    segment.ticks.len(),
                    state.decisions,
                ))
            }
            Err(e) => {
                state.ended = true;
                Err(run_error(&e))
            }
        }
    }
}

#[pymethods]
impl RustEnv {
    /// Build the environment from its settings in JSON (`{"type": name, ...}`, as a config's
    /// `[env]` table); bad settings raise ValueError naming the field.
    #[new]
    fn new(spec_json: &str) -> PyResult<Self> {
        let spec = env_spec(spec_json)?;
        let env = spec.make().map_err(|e| value_error(&e))?;
        Ok(RustEnv {
            observation_dim: env.observation_dim(),
            action_space: env.action_space(),
            action_names: env.action_names(),
            spec,
            state: Mutex::new(EnvState {
                env,
                observation: None,
                tick: 0,
                decisions: 0,
                episode: 0,
                ended: false,
            }),
        })
    }

    /// Length of the observation vector.
    #[getter]
    fn observation_dim(&self) -> usize {
        self.observation_dim
    }

    /// `("discrete", n, None)` or `("box", low, high)`.
    #[getter]
    fn action_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        match &self.action_space {
            ActionSpace::Discrete { n } => ("discrete", *n, py.None()).into_pyobject(py),
            ActionSpace::Continuous { low, high } => {
                ("box", low.clone(), high.clone()).into_pyobject(py)
            }
        }
    }

    /// One name per discrete action, or per dimension of a continuous one.
    #[getter]
    fn action_names(&self) -> Vec<String> {
        self.action_names.clone()
    }

    /// The environment's one-line description.
    fn describe(&self) -> String {
        self.spec.describe()
    }

    /// The settings as JSON, every default filled in.
    fn spec_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.spec).map_err(|e| value_error(&e))
    }

    /// Ticks stepped in the current episode.
    #[getter]
    fn tick(&self) -> usize {
        self.lock().tick
    }

    /// Segments opened in the current episode.
    #[getter]
    fn decisions(&self) -> usize {
        self.lock().decisions
    }

    /// Start an episode from `seed` (the task's own seed, as `stps rollout --seed` gives it).
    fn reset<'py>(&self, py: Python<'py>, seed: u64) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut state = self.lock();
        let reset = state.env.try_reset(seed);
        if state.observation.is_some() {
            state.episode += 1;
        }
        let observation = match reset {
            Ok(observation) => observation,
            Err(e) => {
                state.ended = true;
                return Err(GpstpsError::new_err(format!(
                    "episode {}: {}",
                    state.episode,
                    chain(&e)
                )));
            }
        };
        state.tick = 0;
        state.decisions = 0;
        if observation.len() != self.observation_dim {
            state.ended = true;
            state.observation = Some(observation.clone());
            return Err(GpstpsError::new_err(format!(
                "episode {}: reset returned an observation of length {}, its observation_dim is {}",
                state.episode,
                observation.len(),
                self.observation_dim
            )));
        }
        if let Some(x) = observation.iter().find(|x| !x.is_finite()) {
            state.ended = true;
            return Err(GpstpsError::new_err(format!(
                "episode {}: reset returned an observation holding {x}",
                state.episode
            )));
        }
        state.ended = false;
        state.observation = Some(observation.clone());
        Ok(observation.into_pyarray(py))
    }

    /// Set the task's full internal state (after a reset), as `stps rollout --init-state`.
    fn set_state(&self, state: Vec<f64>) -> PyResult<()> {
        let mut guard = self.lock();
        if guard.observation.is_none() {
            return Err(GpstpsError::new_err(
                "the environment has not been reset: call reset first",
            ));
        }
        guard.env.set_state(&state).map_err(|e| value_error(&e))
    }

    /// The task's full internal state, if it exposes it.
    fn state(&self) -> Option<Vec<f64>> {
        self.lock().env.state()
    }

    /// One tick, its own segment of one tick: `(observation, reward, terminated, truncated)`.
    fn step<'py>(
        &self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64, bool, bool)> {
        let action = self.action(action)?;
        let (observation, reward, terminated, truncated, _, _) = self.segment(action, 1, 1)?;
        Ok((observation.into_pyarray(py), reward, terminated, truncated))
    }

    /// One segment: `action` held for `duration` ticks (in `1..=tau_max`), fewer when the
    /// episode ends first, through the engine's gate. Returns `(observation, summed reward,
    /// terminated, truncated, ticks run, segments opened in the episode)`.
    fn step_segment<'py>(
        &self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
        duration: i64,
        tau_max: u32,
    ) -> PyResult<SegmentTuple<'py>> {
        let action = self.action(action)?;
        let duration = u32::try_from(duration)
            .ok()
            .filter(|d| (1..=tau_max).contains(d))
            .ok_or_else(|| {
                PyValueError::new_err(format!("duration {duration} is outside 1..={tau_max}"))
            })?;
        let (observation, reward, terminated, truncated, ticks, decisions) =
            self.segment(action, duration, tau_max)?;
        Ok((
            observation.into_pyarray(py),
            reward,
            terminated,
            truncated,
            ticks,
            decisions,
        ))
    }
}

/// A saved agent (`policies/<method>-seed<k>.json`), acting and evaluated as in its run.
#[pyclass(module = "gpstps._gpstps", frozen)]
struct RustAgent {
    saved: SavedAgent,
    path: PathBuf,
    /// The stream stochastic `act` draws from.
    rng: Mutex<StpsRng>,
}

fn mode_of(mode: &str) -> PyResult<EpisodeMode> {
    match mode {
        "greedy" => Ok(EpisodeMode::Greedy),
        "stochastic" => Ok(EpisodeMode::Stochastic),
        other => Err(PyValueError::new_err(format!(
            "mode `{other}`: use \"greedy\" or \"stochastic\""
        ))),
    }
}

#[pymethods]
impl RustAgent {
    /// Read a saved agent; a file that is not one raises ValueError naming it.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        gpstps::link_all();
        let text = std::fs::read_to_string(&path).map_err(|e| {
            pyo3::exceptions::PyOSError::new_err(format!("reading {}: {e}", path.display()))
        })?;
        let saved = SavedAgent::from_json(&text, &path).map_err(|e| value_error(&e))?;
        Ok(RustAgent {
            saved,
            path,
            rng: Mutex::new(stream_rng(0, &[])),
        })
    }

    /// The method that learned it.
    #[getter]
    fn method(&self) -> String {
        self.saved.method.clone()
    }

    /// The seed index of its run.
    #[getter]
    fn seed_index(&self) -> usize {
        self.saved.seed
    }

    /// Longest duration.
    #[getter]
    fn tau_max(&self) -> u32 {
        self.saved.task.tau_max
    }

    /// Length of the observations it takes.
    #[getter]
    fn observation_dim(&self) -> usize {
        self.saved.task.observation_dim
    }

    /// The settings of the environment it was learned in, as JSON.
    fn origin_env_json(&self) -> String {
        self.saved.origin.env.to_string()
    }

    /// Restart the stream that stochastic `act` draws from.
    fn seed(&self, seed: u64) {
        *self.rng.lock().unwrap_or_else(|p| p.into_inner()) = stream_rng(seed, &[]);
    }

    /// The action (an int, or a list of floats) and the duration for `observation`.
    fn act<'py>(
        &self,
        py: Python<'py>,
        observation: Vec<f64>,
        mode: &str,
    ) -> PyResult<(Bound<'py, PyAny>, u32)> {
        let mode = mode_of(mode)?;
        let agent = &self.saved.agent;
        let failed = |part: &'static str| {
            move |e: gpstps::core::PolicyError| {
                GpstpsError::new_err(format!("the {part} policy: {}", chain(&e)))
            }
        };
        let (action, duration) = match mode {
            EpisodeMode::Greedy => {
                let action = agent.action.mode(&observation).map_err(failed("action"))?;
                let duration = agent
                    .duration
                    .mode(&observation, &action)
                    .map_err(failed("duration"))?;
                (action, duration)
            }
            EpisodeMode::Stochastic => {
                let mut rng = self.rng.lock().unwrap_or_else(|p| p.into_inner());
                let action = agent
                    .action
                    .sample(&observation, &mut rng)
                    .map_err(failed("action"))?;
                let duration = agent
                    .duration
                    .sample(&observation, &action, &mut rng)
                    .map_err(failed("duration"))?;
                (action, duration)
            }
        };
        let action = match action {
            Action::Discrete(i) => i.into_pyobject(py)?.into_any(),
            Action::Continuous(v) => v.into_pyarray(py).into_any(),
        };
        Ok((action, duration))
    }

    /// Evaluate as `stps eval` does: in the environment given by its settings in JSON (or,
    /// `None`, the one it was learned in), with the run's tau_max, tick limit and base seed,
    /// `episodes` (default: its run's `eval_episodes`) drawn with seed index `seed` (default:
    /// its run's). Returns `stps eval --json`'s fields.
    #[pyo3(signature = (env_json=None, episodes=None, seed=None, mode="greedy"))]
    fn evaluate<'py>(
        &self,
        py: Python<'py>,
        env_json: Option<&str>,
        episodes: Option<usize>,
        seed: Option<usize>,
        mode: &str,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mode = mode_of(mode)?;
        let saved = &self.saved;
        let spec = match env_json {
            Some(json) => env_spec(json)?,
            None => serde_json::from_value::<Box<dyn EnvSpec>>(saved.origin.env.clone())
                .map_err(|e| value_error(&e))?,
        };
        let episodes = episodes.unwrap_or(saved.origin.eval_episodes);
        if episodes == 0 {
            return Err(PyValueError::new_err("episodes must be at least 1"));
        }
        let seed = seed.unwrap_or(saved.seed);
        let env = spec.make().map_err(|e| value_error(&e))?;
        let run_seed = run_seed(saved.origin.base_seed, seed as u64);
        let task = TaskInfo {
            observation_dim: env.observation_dim(),
            action_space: env.action_space(),
            tau_max: saved.task.tau_max,
            seed: run_seed,
        };
        saved.check_task(&task).map_err(|e| {
            PyValueError::new_err(format!("{}: {}", self.path.display(), chain(&e)))
        })?;
        let eval_spec = EvalSpec {
            run_seed,
            mode,
            episodes,
            tau_max: saved.task.tau_max,
            max_ticks: saved.origin.max_ticks,
        };
        let result = py.detach(|| evaluate(spec.as_ref(), &saved.agent, &eval_spec));
        let e = result.map_err(|e| {
            GpstpsError::new_err(format!("evaluating {}: {}", self.path.display(), chain(&e)))
        })?;
        let out = PyDict::new(py);
        out.set_item("method", &saved.method)?;
        out.set_item("agent_seed", saved.seed)?;
        out.set_item("seed", seed)?;
        out.set_item(
            "mode",
            match mode {
                EpisodeMode::Greedy => "greedy",
                EpisodeMode::Stochastic => "stochastic",
            },
        )?;
        out.set_item("env", spec.describe())?;
        out.set_item("episodes", e.episodes)?;
        out.set_item("mean_return", e.mean_return)?;
        out.set_item("std_return", e.std_return)?;
        out.set_item("mean_decisions", e.mean_decisions)?;
        out.set_item("std_decisions", e.std_decisions)?;
        out.set_item("mean_ticks", e.mean_ticks)?;
        Ok(out)
    }
}

/// The rows of a results folder's `curves.csv` and `eval.csv` as lists of tuples, and its
/// `summary.json` as JSON text (`None` for a file the folder does not have). A damaged file
/// raises ValueError naming it, its row and column.
#[pyfunction]
fn read_results<'py>(py: Python<'py>, dir: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    let format_error = |e: gpstps::core::format::FormatError| value_error(&e);
    let curves = read_csv::<CurveRow>(&dir.join(files::CURVES)).map_err(format_error)?;
    let curves = curves.map(|rows| {
        rows.into_iter()
            .map(|r| {
                (
                    r.method,
                    r.seed,
                    r.iteration,
                    r.episodes,
                    r.mean_return,
                    r.mean_decisions.unwrap_or(f64::NAN),
                    r.mean_ticks.unwrap_or(f64::NAN),
                )
            })
            .collect::<Vec<_>>()
    });
    out.set_item("curves", curves)?;
    let eval = read_csv::<EvalRow>(&dir.join(files::EVAL)).map_err(format_error)?;
    let eval = eval.map(|rows| {
        rows.into_iter()
            .map(|r| {
                (
                    r.method,
                    r.seed,
                    r.mode.as_str(),
                    r.mean_return,
                    r.std_return.unwrap_or(f64::NAN),
                    r.episodes.unwrap_or(0),
                    r.mean_decisions.unwrap_or(f64::NAN),
                    r.std_decisions.unwrap_or(f64::NAN),
                    r.mean_ticks.unwrap_or(f64::NAN),
                )
            })
            .collect::<Vec<_>>()
    });
    out.set_item("eval", eval)?;
    let summary_path = dir.join(files::SUMMARY);
    let summary = gpstps::core::format::json::read_json::<Summary>(&summary_path)
        .map_err(format_error)?
        .map(|s| serde_json::to_string(&s))
        .transpose()
        .map_err(|e| value_error(&e))?;
    out.set_item("summary", summary)?;
    Ok(out)
}

/// Run the `stps` command line with `args` (the first is the program's name) and return its
/// exit code, the GIL released while it runs (so that the engine's threads can step Python
/// environments). A stop request of an earlier command is withdrawn first. A bad argument,
/// `--help` and `--version` print as `stps` does and give clap's exit code; an error of the
/// command raises GpstpsError with its message and causes.
#[pyfunction]
fn stps(py: Python<'_>, args: Vec<String>) -> PyResult<u8> {
    gpstps::link_all();
    gpstps::signals::clear_stop_request();
    let code = match py.detach(|| gpstps::cli::try_main_from(args)) {
        Ok(code) => code,
        Err(e) => match e.downcast_ref::<clap::Error>() {
            Some(clap_error) => {
                let _ = clap_error.print();
                return Ok(u8::try_from(clap_error.exit_code()).unwrap_or(2));
            }
            None => return Err(GpstpsError::new_err(format!("{e:#}"))),
        },
    };
    Ok((0..=u8::MAX)
        .find(|&k| std::process::ExitCode::from(k) == code)
        .unwrap_or(1))
}

/// Ask a command under way (`stps` on another thread) to stop at its next checkpoint, as a
/// first Ctrl-C stops `stps run`.
#[pyfunction]
fn request_stop() {
    gpstps::signals::request_stop();
}

/// Make `factory` (a zero-argument callable returning a `gymnasium.Env`) the environment of
/// `[env] type = "python", factory = name` in this process.
#[pyfunction]
fn register_env_factory(name: String, factory: Py<PyAny>) {
    pyenv::register_factory(name, factory);
}

/// `json` (a JSON value) as TOML: a document for a table, an inline value otherwise (as
/// `--set KEY=VALUE` takes it). A JSON null, which TOML cannot hold, raises ValueError.
#[pyfunction]
#[pyo3(signature = (json, inline=false))]
fn toml_text(json: &str, inline: bool) -> PyResult<String> {
    let value: toml::Value = serde_json::from_str(json).map_err(|e| {
        PyValueError::new_err(format!("cannot be written as TOML (a None in it?): {e}"))
    })?;
    if inline {
        return Ok(gpstps::overrides::inline_value(&value));
    }
    match value {
        toml::Value::Table(table) => toml::to_string(&table).map_err(|e| value_error(&e)),
        other => Err(PyValueError::new_err(format!(
            "a config is a table, not {}",
            other.type_str()
        ))),
    }
}

/// The extension module.
#[pymodule]
fn _gpstps(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<RustEnv>()?;
    m.add_class::<RustAgent>()?;
    m.add_function(wrap_pyfunction!(registered_envs, m)?)?;
    m.add_function(wrap_pyfunction!(read_results, m)?)?;
    m.add_function(wrap_pyfunction!(stps, m)?)?;
    m.add_function(wrap_pyfunction!(request_stop, m)?)?;
    m.add_function(wrap_pyfunction!(register_env_factory, m)?)?;
    m.add_function(wrap_pyfunction!(toml_text, m)?)?;
    // Python keeps its own SIGINT handler (KeyboardInterrupt); `gpstps.run` turns a
    // Ctrl-C into a stop request.
    gpstps::signals::leave_signals_to_host();
    m.add("GpstpsError", m.py().get_type::<GpstpsError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("EXIT_INTERRUPTED", gpstps::exit_codes::EXIT_INTERRUPTED)?;
    Ok(())
}
