//! Python environments stepped by the Rust engine: a config's `[env]` may name a Gymnasium
//! environment (`type = "gymnasium"`, made by `gymnasium.make(id, **kwargs)`) or a Python
//! factory (`type = "python"`, a zero-argument callable returning a `gymnasium.Env`), and
//! every learner, baseline and evaluation runs on it as on a Rust task.
//!
//! Each episode resets its environment with the seed the engine draws for it
//! (`reset(seed=...)`), so a deterministic Python environment gives bit-identical runs
//! whatever the thread count. Episodes running on several threads take turns at the GIL;
//! the fits between batches run without it.
//!
//! Making an environment costs far more than an episode of a fast one, so environments are
//! kept, per `[env]` table, when their episode ends and handed to the next episode, which
//! resets them with its own seed; their spaces are read once, when they are made. One that
//! raised is dropped.

use gpstps::core::{Action, ActionSpace, EnvError, EnvSpec, Environment, Step, TickContext};
use numpy::{IntoPyArray, PyArrayDyn, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// A Python thread state kept for the life of an engine thread that is not Python's.
///
/// Taking the GIL on such a thread makes a thread state and releasing it destroys it
/// again, which costs more than a step of a fast environment; with one kept (not holding
/// the GIL) each tick's take and release only switch to it.
struct KeptThreadState {
    gil: pyo3::ffi::PyGILState_STATE,
    thread: *mut pyo3::ffi::PyThreadState,
}

impl KeptThreadState {
    /// Keep a thread state for this thread unless it has one (a Python thread, whose own
    /// thread state lives as long as it does).
    fn keep() -> Option<KeptThreadState> {
        // SAFETY: the interpreter runs (this module was imported into it), and
        // GetThisThreadState only reads. A thread without a thread state does not hold the
        // GIL: Ensure takes it with a new thread state, and SaveThread releases it at once,
        // keeping the thread state; `drop` undoes both in reverse on the same thread.
        unsafe {
            if !pyo3::ffi::PyGILState_GetThisThreadState().is_null() {
                return None;
            }
            let gil = pyo3::ffi::PyGILState_Ensure();
            let thread = pyo3::ffi::PyEval_SaveThread();
            Some(KeptThreadState { gil, thread })
        }
    }
}

impl Drop for KeptThreadState {
    fn drop(&mut self) {
        // SAFETY: runs on the thread that kept the state (a thread-local's destructor),
        // which does not hold the GIL; RestoreThread takes it back, Release drops the
        // thread state if this was its last use.
        unsafe {
            pyo3::ffi::PyEval_RestoreThread(self.thread);
            pyo3::ffi::PyGILState_Release(self.gil);
        }
    }
}

thread_local! {
    static KEPT_THREAD_STATE: std::cell::OnceCell<Option<KeptThreadState>> =
        const { std::cell::OnceCell::new() };
}

/// Make sure this thread keeps a Python thread state between ticks (see [`KeptThreadState`]).
fn keep_thread_state() {
    KEPT_THREAD_STATE.with(|kept| {
        kept.get_or_init(KeptThreadState::keep);
    });
}

/// `[env] type = "gymnasium"`: an environment of Gymnasium's registry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GymnasiumSpec {
    /// The id `gymnasium.make` takes (`Pendulum-v1`).
    pub id: String,
    /// Its keyword arguments.
    #[serde(default, skip_serializing_if = "serde_json::Map::is_empty")]
    pub kwargs: serde_json::Map<String, serde_json::Value>,
}

gpstps::core::register!(Env GymnasiumSpec as "gymnasium": "a Gymnasium environment made in Python by `gymnasium.make(id, **kwargs)`, from the Python package only (settings: id, kwargs)");

#[typetag::serde(name = "gymnasium")]
impl EnvSpec for GymnasiumSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        PythonEnv::take(&Source::Gymnasium(self.clone()))
    }

    fn describe(&self) -> String {
        format!("Gymnasium's {} (Python)", self.id)
    }
}

/// `[env] type = "python"`: a zero-argument Python callable that returns a `gymnasium.Env`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PythonFactorySpec {
    /// `module:function` (importable, so that `python -m gpstps run` finds it), or the
    /// name under which `gpstps.run(env=factory)` registered a callable in this process.
    pub factory: String,
}

gpstps::core::register!(Env PythonFactorySpec as "python": "a Python environment from a zero-argument factory, `module:function` or one passed to `gpstps.run(env=...)`, from the Python package only (settings: factory)");

#[typetag::serde(name = "python")]
impl EnvSpec for PythonFactorySpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        PythonEnv::take(&Source::Factory(self.factory.clone()))
    }

    fn describe(&self) -> String {
        format!("the Python environment of {}", self.factory)
    }
}

/// The callables `gpstps.run(env=factory)` registered, by name.
fn factories() -> &'static Mutex<HashMap<String, Py<PyAny>>> {
    static FACTORIES: OnceLock<Mutex<HashMap<String, Py<PyAny>>>> = OnceLock::new();
    FACTORIES.get_or_init(Default::default)
}

/// Make `factory` the one `[env] type = "python", factory = name` calls in this process.
pub fn register_factory(name: String, factory: Py<PyAny>) {
    // The environments an earlier factory of that name made are not this one's.
    idle()
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .remove(&pool_key(&Source::Factory(name.clone())));
    factories()
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .insert(name, factory);
}

/// Where a Python environment comes from.
#[derive(Clone, Debug)]
enum Source {
    Gymnasium(GymnasiumSpec),
    Factory(String),
}

/// The key of the idle environments of `source`.
fn pool_key(source: &Source) -> String {
    match source {
        Source::Gymnasium(spec) => format!(
            "gymnasium {} {}",
            spec.id,
            serde_json::Value::Object(spec.kwargs.clone())
        ),
        Source::Factory(name) => format!("factory {name}"),
    }
}

/// How the spaces of a Python environment map onto the engine's.
#[derive(Debug)]
struct Layout {
    observation_dim: usize,
    observation_range: Option<(Vec<f64>, Vec<f64>)>,
    action_space: ActionSpace,
    action: PythonAction,
}

/// The form a Python environment takes its actions in.
#[derive(Debug)]
enum PythonAction {
    /// `Discrete(n, start)`: the engine's index plus `start`.
    Discrete { start: i64 },
    /// `Box`: an array of the space's shape and dtype.
    Box { shape: Vec<usize>, dtype: BoxDtype },
}

/// The dtype of a `Box` action space: float32 and float64 arrays are made directly, any
/// other through `astype`.
#[derive(Debug)]
enum BoxDtype {
    F32,
    F64,
    Other(Py<PyAny>),
}

/// An environment waiting for its next episode, with the layout read from it when it was
/// made (its spaces are not read again).
type Idle = (Py<PyAny>, Arc<Layout>);

/// Environments whose episode ended, ready for the next one, by [`pool_key`].
fn idle() -> &'static Mutex<HashMap<String, Vec<Idle>>> {
    static IDLE: OnceLock<Mutex<HashMap<String, Vec<Idle>>>> = OnceLock::new();
    IDLE.get_or_init(Default::default)
}

/// A Python environment stepped by the engine.
pub struct PythonEnv {
    /// The `gymnasium.Env`; `None` once it raised (it is not handed on).
    env: Option<Py<PyAny>>,
    key: String,
    layout: Arc<Layout>,
    /// What `reset` raised, for the next `step` when the caller used the infallible
    /// [`Environment::reset`] (the engine calls [`Environment::try_reset`]).
    reset_failure: Option<String>,
}

impl std::fmt::Debug for PythonEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PythonEnv").field("key", &self.key).finish()
    }
}

/// `error` as the environment's error: Python's message and traceback, under `what`.
fn python_error(py: Python<'_>, what: &str, error: PyErr) -> EnvError {
    let traceback = error
        .traceback(py)
        .and_then(|t| t.format().ok())
        .unwrap_or_default();
    EnvError::Other(format!("{what} raised {error}\n{}", traceback.trim_end()))
}

/// `factory` as a callable: a registered one, else `module:attribute` imported.
fn resolve_factory(py: Python<'_>, factory: &str) -> Result<Py<PyAny>, EnvError> {
    let registered = factories()
        .lock()
        .unwrap_or_else(|p| p.into_inner())
        .get(factory)
        .map(|f| f.clone_ref(py));
    if let Some(f) = registered {
        return Ok(f);
    }
    let bad = |message: String| EnvError::BadConfig {
        field: "factory".into(),
        message,
    };
    let Some((module, attribute)) = factory.split_once(':') else {
        return Err(bad(format!(
            "`{factory}` was not passed to gpstps.run(env=...) in this process and is not \
             `module:function` to import"
        )));
    };
    let mut object = py
        .import(module)
        .map_err(|e| bad(format!("cannot import `{module}`: {e}")))?
        .into_any();
    for part in attribute.split('.') {
        object = object
            .getattr(part)
            .map_err(|e| bad(format!("`{module}` has no `{attribute}`: {e}")))?;
    }
    Ok(object.unbind())
}

/// The environment `source` makes, fresh.
fn create(py: Python<'_>, source: &Source) -> Result<Py<PyAny>, EnvError> {
    match source {
        Source::Gymnasium(spec) => {
            let gymnasium = py
                .import("gymnasium")
                .map_err(|e| python_error(py, "import gymnasium", e))?;
            let kwargs = json_kwargs(py, &spec.kwargs).map_err(|e| EnvError::BadConfig {
                field: "kwargs".into(),
                message: e.to_string(),
            })?;
            gymnasium
                .call_method("make", (spec.id.as_str(),), Some(&kwargs))
                .map(Bound::unbind)
                .map_err(|e| EnvError::BadConfig {
                    field: "id".into(),
                    message: format!("gymnasium.make({:?}) raised {e}", spec.id),
                })
        }
        Source::Factory(name) => {
            let factory = resolve_factory(py, name)?;
            factory
                .call0(py)
                .map_err(|e| python_error(py, &format!("the factory {name}"), e))
        }
    }
}

/// `kwargs` as a Python dict (through `json.loads`, so that numbers, lists and tables keep
/// their JSON types).
fn json_kwargs<'py>(
    py: Python<'py>,
    kwargs: &serde_json::Map<String, serde_json::Value>,
) -> PyResult<Bound<'py, PyDict>> {
    let text = serde_json::Value::Object(kwargs.clone()).to_string();
    let value = py.import("json")?.call_method1("loads", (text,))?;
    Ok(value.cast_into::<PyDict>()?)
}

/// The total number of elements of a space of `shape`.
fn shape_of(space: &Bound<'_, PyAny>) -> PyResult<Vec<usize>> {
    space.getattr("shape")?.extract()
}

/// A `Box` space's `low` or `high`, flattened.
fn bound_of(space: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let numpy = space.py().import("numpy")?;
    let flat = numpy
        .call_method1("asarray", (space.getattr(name)?, "float64"))?
        .call_method0("ravel")?;
    flat.extract()
}

/// How `env`'s spaces map onto the engine's, or what is wrong with them.
fn layout_of(py: Python<'_>, env: &Bound<'_, PyAny>, what: &str) -> Result<Layout, EnvError> {
    let spaces = py
        .import("gymnasium.spaces")
        .map_err(|e| python_error(py, "import gymnasium.spaces", e))?;
    let class = |name: &str| {
        spaces
            .getattr(name)
            .map_err(|e| python_error(py, "gymnasium.spaces", e))
    };
    let (box_space, discrete) = (class("Box")?, class("Discrete")?);
    let attribute = |name: &str| {
        env.getattr(name).map_err(|_| {
            EnvError::Other(format!(
                "{what} gave {}, which has no `{name}`: not a gymnasium.Env",
                env.repr().map(|r| r.to_string()).unwrap_or_default()
            ))
        })
    };
    let space_error = |e: PyErr| python_error(py, what, e);
    let observation = attribute("observation_space")?;
    let (observation_dim, observation_range) =
        if observation.is_instance(&box_space).map_err(space_error)? {
            let dim = shape_of(&observation)
                .map_err(space_error)?
                .iter()
                .product();
            let low = bound_of(&observation, "low").map_err(space_error)?;
            let high = bound_of(&observation, "high").map_err(space_error)?;
            let finite = low.iter().chain(&high).all(|x| x.is_finite());
            (dim, finite.then_some((low, high)))
        } else if observation.is_instance(&discrete).map_err(space_error)? {
            (1, None)
        } else {
            return Err(EnvError::Other(format!(
                "{what}: observation space {} is neither a Box nor Discrete",
                observation
                    .repr()
                    .map(|r| r.to_string())
                    .unwrap_or_default()
            )));
        };
    let action = attribute("action_space")?;
    let (action_space, python_action) = if action.is_instance(&discrete).map_err(space_error)? {
        let n: usize = action
            .getattr("n")
            .and_then(|n| n.extract())
            .map_err(space_error)?;
        let start: i64 = action
            .getattr("start")
            .and_then(|s| s.extract())
            .map_err(space_error)?;
        (
            ActionSpace::Discrete { n },
            PythonAction::Discrete { start },
        )
    } else if action.is_instance(&box_space).map_err(space_error)? {
        let low = bound_of(&action, "low").map_err(space_error)?;
        let high = bound_of(&action, "high").map_err(space_error)?;
        let shape = shape_of(&action).map_err(space_error)?;
        let dtype = action.getattr("dtype").map_err(space_error)?;
        let name: String = dtype
            .getattr("name")
            .and_then(|n| n.extract())
            .map_err(space_error)?;
        let dtype = match name.as_str() {
            "float32" => BoxDtype::F32,
            "float64" => BoxDtype::F64,
            _ => BoxDtype::Other(dtype.unbind()),
        };
        (
            ActionSpace::Continuous { low, high },
            PythonAction::Box { shape, dtype },
        )
    } else {
        return Err(EnvError::Other(format!(
            "{what}: action space {} is neither Discrete nor Box",
            action.repr().map(|r| r.to_string()).unwrap_or_default()
        )));
    };
    Ok(Layout {
        observation_dim,
        observation_range,
        action_space,
        action: python_action,
    })
}

/// `value` (an observation) as numbers, flattened: float64 and float32 arrays directly,
/// anything else through `numpy.asarray(value, float64)`.
fn observation_of(value: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(array) = value.cast::<PyArrayDyn<f64>>() {
        return Ok(array.readonly().as_array().iter().copied().collect());
    }
    if let Ok(array) = value.cast::<PyArrayDyn<f32>>() {
        return Ok(array
            .readonly()
            .as_array()
            .iter()
            .map(|&x| f64::from(x))
            .collect());
    }
    let numpy = value.py().import("numpy")?;
    let array = numpy
        .call_method1("asarray", (value, "float64"))?
        .call_method0("ravel")?;
    let array = array.cast_into::<PyArrayDyn<f64>>()?;
    let numbers = array.readonly().as_array().iter().copied().collect();
    Ok(numbers)
}

impl PythonEnv {
    /// An environment of `source`: an idle one if there is one, else a fresh one.
    fn take(source: &Source) -> Result<Box<dyn Environment>, EnvError> {
        let key = pool_key(source);
        let kept = idle()
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get_mut(&key)
            .and_then(Vec::pop);
        keep_thread_state();
        Python::attach(|py| {
            let (env, layout) = match kept {
                Some(kept) => kept,
                None => {
                    let env = create(py, source)?;
                    let what = match source {
                        Source::Gymnasium(spec) => format!("gymnasium.make({:?})", spec.id),
                        Source::Factory(name) => format!("the factory {name}"),
                    };
                    let layout = Arc::new(layout_of(py, env.bind(py), &what)?);
                    (env, layout)
                }
            };
            Ok(Box::new(PythonEnv {
                env: Some(env),
                key,
                layout,
                reset_failure: None,
            }) as Box<dyn Environment>)
        })
    }

    /// The Python action for `action`.
    fn python_action<'py>(
        &self,
        py: Python<'py>,
        action: &Action,
    ) -> Result<Bound<'py, PyAny>, EnvError> {
        let failed = |e: PyErr| python_error(py, "converting the action", e);
        match (&self.layout.action, action) {
            (PythonAction::Discrete { start }, Action::Discrete(i)) => {
                let index = i64::try_from(*i).map_err(|_| EnvError::BadAction {
                    action: action.to_string(),
                    message: "index too large".into(),
                })?;
                let Ok(number) = index.saturating_add(*start).into_pyobject(py);
                Ok(number.into_any())
            }
            (PythonAction::Box { shape, dtype }, Action::Continuous(values)) => {
                let array = match dtype {
                    BoxDtype::F32 => values
                        .iter()
                        .map(|&x| x as f32)
                        .collect::<Vec<f32>>()
                        .into_pyarray(py)
                        .into_any(),
                    BoxDtype::F64 | BoxDtype::Other(_) => {
                        values.clone().into_pyarray(py).into_any()
                    }
                };
                let array = if shape.len() == 1 {
                    array
                } else {
                    array
                        .call_method1("reshape", (PyTuple::new(py, shape).map_err(failed)?,))
                        .map_err(failed)?
                };
                match dtype {
                    BoxDtype::Other(d) => {
                        array.call_method1("astype", (d.bind(py),)).map_err(failed)
                    }
                    BoxDtype::F32 | BoxDtype::F64 => Ok(array),
                }
            }
            _ => Err(EnvError::BadAction {
                action: action.to_string(),
                message: format!("not an action of {:?}", self.layout.action_space),
            }),
        }
    }

    /// The environment, or the error that says it failed before.
    fn live(&self) -> Result<&Py<PyAny>, EnvError> {
        if let Some(failure) = &self.reset_failure {
            return Err(EnvError::Other(failure.clone()));
        }
        self.env.as_ref().ok_or_else(|| {
            EnvError::Other("the Python environment raised before; it is not stepped again".into())
        })
    }
}

impl Environment for PythonEnv {
    fn observation_dim(&self) -> usize {
        self.layout.observation_dim
    }

    fn action_space(&self) -> ActionSpace {
        self.layout.action_space.clone()
    }

    fn observation_range(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        self.layout.observation_range.clone()
    }

    /// See [`Environment::try_reset`], which says what failed; here a failure is kept for
    /// the next step, and the observation is empty.
    fn reset(&mut self, seed: u64) -> Vec<f64> {
        match self.try_reset(seed) {
            Ok(observation) => observation,
            Err(e) => {
                self.reset_failure = Some(e.to_string());
                Vec::new()
            }
        }
    }

    fn try_reset(&mut self, seed: u64) -> Result<Vec<f64>, EnvError> {
        self.reset_failure = None;
        let outcome = Python::attach(|py| {
            let env = self.live()?.bind(py);
            let kwargs = PyDict::new(py);
            kwargs
                .set_item("seed", seed)
                .map_err(|e| python_error(py, "reset", e))?;
            let returned = env
                .call_method("reset", (), Some(&kwargs))
                .map_err(|e| python_error(py, &format!("reset(seed={seed})"), e))?;
            let observation = returned
                .cast::<PyTuple>()
                .ok()
                .filter(|t| t.len() == 2)
                .map(|t| t.get_item(0))
                .transpose()
                .map_err(|e| python_error(py, "reset", e))?
                .ok_or_else(|| {
                    EnvError::Other(format!(
                        "reset(seed={seed}) returned {}, not (observation, info)",
                        returned.repr().map(|r| r.to_string()).unwrap_or_default()
                    ))
                })?;
            observation_of(&observation)
                .map_err(|e| python_error(py, "reading reset's observation", e))
        });
        if outcome.is_err() {
            self.env = None;
        }
        outcome
    }

    fn step(&mut self, action: &Action, _ctx: &TickContext) -> Result<Step, EnvError> {
        let outcome = Python::attach(|py| {
            let env = self.live()?.bind(py);
            let python_action = self.python_action(py, action)?;
            let returned = env
                .call_method1("step", (python_action,))
                .map_err(|e| python_error(py, &format!("step({action})"), e))?;
            let not_five = || {
                EnvError::Other(format!(
                    "step({action}) returned {}, not (observation, reward, terminated, \
                     truncated, info)",
                    returned.repr().map(|r| r.to_string()).unwrap_or_default()
                ))
            };
            let parts = returned.cast::<PyTuple>().map_err(|_| not_five())?;
            if parts.len() != 5 {
                return Err(not_five());
            }
            let item = |i: usize| parts.get_item(i).map_err(|e| python_error(py, "step", e));
            let read =
                |what: &str, e: PyErr| python_error(py, &format!("reading step's {what}"), e);
            Ok(Step {
                observation: observation_of(&item(0)?).map_err(|e| read("observation", e))?,
                reward: item(1)?.extract().map_err(|e| read("reward", e))?,
                terminated: item(2)?.is_truthy().map_err(|e| read("terminated", e))?,
                truncated: item(3)?.is_truthy().map_err(|e| read("truncated", e))?,
            })
        });
        if outcome.is_err() {
            self.env = None;
        }
        outcome
    }
}

impl Drop for PythonEnv {
    fn drop(&mut self) {
        // An environment that raised is not handed on; a whole one waits for the next
        // episode (without the GIL: pushing a reference takes none).
        if let Some(env) = self.env.take() {
            idle()
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .entry(std::mem::take(&mut self.key))
                .or_default()
                .push((env, self.layout.clone()));
        }
    }
}
