//! Weak-observation wrappers, composable around any environment.
//!
//! Each wrapper is an [`EnvSpec`] holding its settings and the spec of the environment it
//! wraps (`inner`, itself any spec, a wrapper included), and builds an [`ObservationWrapper`]
//! that changes only what the policies see:
//!
//! | `type`              | setting          | observation                                        |
//! |---------------------|------------------|----------------------------------------------------|
//! | `observation_noise` | `std`            | `x_i + std_i * z_i`, `z_i ~ N(0, 1)` per dimension  |
//! | `quantise`          | `step`           | `step_i * round(x_i / step_i)` (0: unchanged)       |
//! | `drop_dims`         | `keep`           | `[x_keep[0], x_keep[1], ...]`, in the order listed  |
//! | `sample_and_hold`   | `every`          | a fresh reading every `every` ticks, else the last  |
//!
//! `std` and `step` are one number for every dimension or a list with one entry per
//! dimension of the inner observation.
//!
//! ```toml
//! [env]
//! type = "observation_noise"
//! std = 0.1
//! [env.inner]
//! type = "quantise"
//! step = 0.5
//! [env.inner.inner]
//! type = "crane"
//! setting = 2
//! ```
//!
//! # What is forwarded unchanged
//!
//! `step`'s reward, `terminated` and `truncated` (exactly, both flags), the action space,
//! `reset`'s seed (the inner environment sees the same seed, hence the same random stream, as
//! without the wrapper), [`Environment::set_state`] and [`Environment::state`] (the inner
//! environment's full state; the wrapper's own state, such as a held reading, is not part of
//! it). The tick context is passed on as received.
//!
//! # Choices
//!
//! * **Noise stream.** `observation_noise` draws one standard normal per dimension per
//!   observation (at reset and after every tick, also where `std_i = 0`) from a `StpsRng` (ChaCha12)
//!   seeded by `derive_seed(seed, [NOISE_STREAM, fnv1a(inner.describe())])`. Keying on the
//!   inner description keeps stacked noise wrappers independent of each other while a sweep
//!   over `std` around the same inner environment reuses the same draws (common random
//!   numbers).
//! * **Rounding** in `quantise` is to the nearest multiple, halves away from zero
//!   ([`f64::round`]).
//! * **Sample and hold.** The reading at reset is a report; after that the sensor reports
//!   after ticks `every, 2 * every, ...` of the episode and repeats its last report after
//!   all other ticks, whatever the segments do. `every = 1` changes nothing.
//! * **Observation range.** `drop_dims` keeps the inner range of the dimensions it keeps;
//!   the others report the inner range unchanged (noise can leave it: it is a plotting range).
//! * **Dimensions** are checked when the environment is built: a `std`/`step` list must have
//!   one entry per inner dimension and `keep` must name distinct dimensions that exist.

use gpstps_core::rng::derive_seed;
use gpstps_core::StpsRng;
use gpstps_core::{Action, ActionSpace, EnvError, EnvSpec, Environment, Step, TickContext};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Stream tag of `observation_noise`'s generator (see the module docs).
pub const NOISE_STREAM: u64 = 0x6f62_735f_6e6f_6973;

/// A setting given once for every dimension or once per dimension.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PerDimension {
    /// The same value for every dimension.
    All(f64),
    /// One value per dimension of the inner observation.
    Each(Vec<f64>),
}

impl PerDimension {
    /// The values for an observation of `dim` dimensions, checked with `ok` (which says what
    /// a valid value is); errors name `field`.
    fn resolve(
        &self,
        field: &str,
        dim: usize,
        ok: fn(f64) -> bool,
        requirement: &str,
    ) -> Result<Vec<f64>, EnvError> {
        let values = match self {
            PerDimension::All(v) => vec![*v; dim],
            PerDimension::Each(vs) => {
                if vs.len() != dim {
                    return Err(bad(
                        field,
                        format!(
                            "has {} entries; the inner observation has {dim} dimensions",
                            vs.len()
                        ),
                    ));
                }
                vs.clone()
            }
        };
        if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| !ok(**v)) {
            let which = match self {
                PerDimension::All(_) => String::new(),
                PerDimension::Each(_) => format!(" (entry {i})"),
            };
            return Err(bad(field, format!("is {v}{which}; must be {requirement}")));
        }
        Ok(values)
    }
}

impl std::fmt::Display for PerDimension {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PerDimension::All(v) => write!(f, "{v}"),
            PerDimension::Each(vs) => write!(f, "{vs:?}"),
        }
    }
}

fn bad(field: &str, message: String) -> EnvError {
    EnvError::BadConfig {
        field: field.to_string(),
        message,
    }
}

fn finite_non_negative(v: f64) -> bool {
    v.is_finite() && v >= 0.0
}

/// FNV-1a, 64 bit: a stable hash of a description string.
fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Gaussian observation noise: the `[env]` table with `type = "observation_noise"`.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationNoiseSpec {
    /// Standard deviation of the noise added to each dimension (finite, `>= 0`).
    pub std: PerDimension,
    /// The wrapped environment.
    pub inner: Box<dyn EnvSpec>,
}

/// Rounding to a grid: the `[env]` table with `type = "quantise"`.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuantiseSpec {
    /// Quantisation step of each dimension (finite, `>= 0`; 0 leaves a dimension unchanged).
    pub step: PerDimension,
    /// The wrapped environment.
    pub inner: Box<dyn EnvSpec>,
}

/// Dimension selection: the `[env]` table with `type = "drop_dims"`.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DropDimsSpec {
    /// Indices of the inner observation's dimensions to keep, in the order they are reported
    /// (non-empty, distinct, each below the inner dimension).
    pub keep: Vec<usize>,
    /// The wrapped environment.
    pub inner: Box<dyn EnvSpec>,
}

/// A slow sensor: the `[env]` table with `type = "sample_and_hold"`.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SampleAndHoldSpec {
    /// The sensor reports after every `every`-th tick (`>= 1`) and repeats its last report
    /// in between.
    pub every: usize,
    /// The wrapped environment.
    pub inner: Box<dyn EnvSpec>,
}

gpstps_core::register!(Env ObservationNoiseSpec as "observation_noise": "wrapper: adds Gaussian noise to each observation dimension (settings: std, inner)");

#[typetag::serde(name = "observation_noise")]
impl EnvSpec for ObservationNoiseSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        let inner = self.inner.make()?;
        let std = self.std.resolve(
            "std",
            inner.observation_dim(),
            finite_non_negative,
            "finite and >= 0",
        )?;
        let key = fnv1a(&self.inner.describe());
        Ok(Box::new(ObservationWrapper::new(
            inner,
            Transform::Noise {
                std,
                key,
                rng: Box::new(StpsRng::seed_from_u64(0)),
            },
        )))
    }

    fn describe(&self) -> String {
        format!(
            "observation noise (std {}) around [{}]",
            self.std,
            self.inner.describe()
        )
    }
}

gpstps_core::register!(Env QuantiseSpec as "quantise": "wrapper: rounds each observation dimension to a multiple of step (settings: step, inner)");

#[typetag::serde(name = "quantise")]
impl EnvSpec for QuantiseSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        let inner = self.inner.make()?;
        let step = self.step.resolve(
            "step",
            inner.observation_dim(),
            finite_non_negative,
            "finite and >= 0",
        )?;
        Ok(Box::new(ObservationWrapper::new(
            inner,
            Transform::Quantise { step },
        )))
    }

    fn describe(&self) -> String {
        format!("quantised (step {}) [{}]", self.step, self.inner.describe())
    }
}

gpstps_core::register!(Env DropDimsSpec as "drop_dims": "wrapper: reports only the observation dimensions listed in keep (settings: keep, inner)");

#[typetag::serde(name = "drop_dims")]
impl EnvSpec for DropDimsSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        if self.keep.is_empty() {
            return Err(bad("keep", "must list at least one dimension".into()));
        }
        let inner = self.inner.make()?;
        let dim = inner.observation_dim();
        if let Some(&k) = self.keep.iter().find(|&&k| k >= dim) {
            return Err(bad(
                "keep",
                format!("names dimension {k}; the inner observation has {dim} (0..{dim})"),
            ));
        }
        for (i, k) in self.keep.iter().enumerate() {
            if self.keep[..i].contains(k) {
                return Err(bad("keep", format!("names dimension {k} twice")));
            }
        }
        Ok(Box::new(ObservationWrapper::new(
            inner,
            Transform::Keep {
                keep: self.keep.clone(),
            },
        )))
    }

    fn describe(&self) -> String {
        format!("dimensions {:?} of [{}]", self.keep, self.inner.describe())
    }
}

gpstps_core::register!(Env SampleAndHoldSpec as "sample_and_hold": "wrapper: a slow sensor, a fresh observation every `every` ticks, held in between (settings: every, inner)");

#[typetag::serde(name = "sample_and_hold")]
impl EnvSpec for SampleAndHoldSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        if self.every == 0 {
            return Err(bad("every", "must be at least 1".into()));
        }
        let inner = self.inner.make()?;
        Ok(Box::new(ObservationWrapper::new(
            inner,
            Transform::Hold {
                every: self.every,
                ticks: 0,
                held: Vec::new(),
            },
        )))
    }

    fn describe(&self) -> String {
        format!(
            "sampled every {} ticks and held [{}]",
            self.every,
            self.inner.describe()
        )
    }
}

/// What a wrapper does to the inner observation, with its own state.
#[derive(Debug)]
enum Transform {
    Noise {
        std: Vec<f64>,
        key: u64,
        rng: Box<StpsRng>,
    },
    Quantise {
        step: Vec<f64>,
    },
    Keep {
        keep: Vec<usize>,
    },
    Hold {
        every: usize,
        ticks: usize,
        held: Vec<f64>,
    },
}

impl Transform {
    /// Start an episode seeded `seed` with the inner reset observation `obs`.
    fn reset(&mut self, seed: u64, obs: Vec<f64>) -> Vec<f64> {
        match self {
            Transform::Noise { key, rng, .. } => {
                **rng = StpsRng::seed_from_u64(derive_seed(seed, &[NOISE_STREAM, *key]));
            }
            Transform::Hold { ticks, held, .. } => {
                *ticks = 0;
                *held = obs.clone();
                return obs;
            }
            Transform::Quantise { .. } | Transform::Keep { .. } => {}
        }
        self.apply(obs)
    }

    /// Transform the observation after a tick.
    fn step(&mut self, obs: Vec<f64>) -> Vec<f64> {
        if let Transform::Hold { every, ticks, held } = self {
            *ticks += 1;
            if *ticks % *every == 0 {
                *held = obs;
            }
            return held.clone();
        }
        self.apply(obs)
    }

    /// The stateless part: noise, rounding or selection.
    fn apply(&mut self, mut obs: Vec<f64>) -> Vec<f64> {
        match self {
            Transform::Noise { std, rng, .. } => {
                for (x, s) in obs.iter_mut().zip(std.iter()) {
                    let z: f64 = StandardNormal.sample(rng.as_mut());
                    *x += s * z;
                }
                obs
            }
            Transform::Quantise { step } => {
                for (x, q) in obs.iter_mut().zip(step.iter()) {
                    if *q > 0.0 {
                        *x = q * (*x / q).round();
                    }
                }
                obs
            }
            Transform::Keep { keep } => keep.iter().map(|&k| obs[k]).collect(),
            Transform::Hold { .. } => obs,
        }
    }
}

/// An environment seen through one weak-observation wrapper, built by
/// [`ObservationNoiseSpec`], [`QuantiseSpec`], [`DropDimsSpec`] or [`SampleAndHoldSpec`].
/// See the [module docs](self) for what it forwards.
pub struct ObservationWrapper {
    inner: Box<dyn Environment>,
    transform: Transform,
}

impl std::fmt::Debug for ObservationWrapper {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ObservationWrapper")
            .field("transform", &self.transform)
            .field("inner_observation_dim", &self.inner.observation_dim())
            .finish_non_exhaustive()
    }
}

impl ObservationWrapper {
    fn new(inner: Box<dyn Environment>, transform: Transform) -> Self {
        Self { inner, transform }
    }

    /// The wrapped environment.
    pub fn inner(&self) -> &dyn Environment {
        self.inner.as_ref()
    }
}

impl Environment for ObservationWrapper {
    fn observation_dim(&self) -> usize {
        match &self.transform {
            Transform::Keep { keep } => keep.len(),
            _ => self.inner.observation_dim(),
        }
    }

    fn action_space(&self) -> ActionSpace {
        self.inner.action_space()
    }

    fn action_names(&self) -> Vec<String> {
        self.inner.action_names()
    }

    fn reset(&mut self, seed: u64) -> Vec<f64> {
        let obs = self.inner.reset(seed);
        self.transform.reset(seed, obs)
    }

    fn try_reset(&mut self, seed: u64) -> Result<Vec<f64>, EnvError> {
        let obs = self.inner.try_reset(seed)?;
        Ok(self.transform.reset(seed, obs))
    }

    fn step(&mut self, action: &Action, ctx: &TickContext) -> Result<Step, EnvError> {
        let step = self.inner.step(action, ctx)?;
        Ok(Step {
            observation: self.transform.step(step.observation),
            ..step
        })
    }

    fn set_state(&mut self, state: &[f64]) -> Result<(), EnvError> {
        self.inner.set_state(state)
    }

    fn state(&self) -> Option<Vec<f64>> {
        self.inner.state()
    }

    fn observation_range(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        let (lo, hi) = self.inner.observation_range()?;
        match &self.transform {
            Transform::Keep { keep } => Some((
                keep.iter()
                    .map(|&k| lo.get(k).copied())
                    .collect::<Option<_>>()?,
                keep.iter()
                    .map(|&k| hi.get(k).copied())
                    .collect::<Option<_>>()?,
            )),
            _ => Some((lo, hi)),
        }
    }
}
