//! Experiments: the config file, and the loop that learns every method on every
//! seed (the "executor" of gpstps).
//!
//! A config names the environment, the methods (each an action policy, a
//! duration policy and a learner, by `type`), and the schedule. Each
//! (method, seed) run is independent: it gets its own seed derived from
//! `base_seed`, its own copies of the policies and learner, and its own RNG
//! streams, so runs are parallel and bit-identical whatever the thread count.
//! Every method sees the same episode streams for a given seed (common random
//! numbers), which is what makes paired comparisons between methods fair.

use crate::engine::{run_batch, BatchSpec, EpisodeMode};
use crate::env::EnvSpec;
use crate::episode::{mean_return, std_return, Episode};
use crate::error::{EngineError, LearnError, PolicyError};
use crate::learner::{Agent, LearnReport, Learner};
use crate::policy::{DurationPolicy, Policy, TaskInfo};
use crate::rng::{derive_seed, purpose};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::sync::Arc;
use thiserror::Error;

/// Errors of an experiment.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// The config could not be read or is invalid.
    #[error("config: {0}")]
    Config(String),
    /// A policy refused the task or its configuration.
    #[error("method `{method}`: {source}")]
    Policy {
        /// The method.
        method: String,
        /// The policy's error.
        #[source]
        source: PolicyError,
    },
    /// A learner's configuration is invalid.
    #[error("method `{method}`: {source}")]
    LearnerConfig {
        /// The method.
        method: String,
        /// The learner's error.
        #[source]
        source: LearnError,
    },
    /// Running episodes failed.
    #[error("method `{method}`, seed {seed}, iteration {iteration}: {source}")]
    Engine {
        /// The method.
        method: String,
        /// Seed index.
        seed: usize,
        /// Iteration.
        iteration: usize,
        /// The engine's error.
        #[source]
        source: EngineError,
    },
    /// A learner update failed.
    #[error("method `{method}`, seed {seed}, iteration {iteration}: {source}")]
    Learn {
        /// The method.
        method: String,
        /// Seed index.
        seed: usize,
        /// Iteration.
        iteration: usize,
        /// The learner's error.
        #[source]
        source: LearnError,
    },
    /// Writing results failed.
    #[error("writing {path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// What failed.
        message: String,
    },
}

/// One method of an experiment: a pair of policies and the learner that updates them.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodConfig {
    /// Name used in results (letters, digits, `-`, `_`, `.`).
    pub name: String,
    /// The action policy, by `type`.
    pub action: Box<dyn Policy>,
    /// The duration policy, by `type`.
    pub duration: Box<dyn DurationPolicy>,
    /// The learner, by `type`.
    pub learner: Box<dyn Learner>,
}

/// A grid of 1-D states on which learned policies are tabulated (`policy.csv`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PolicyGrid {
    /// First state.
    pub min: f64,
    /// Last state.
    pub max: f64,
    /// Number of states (at least 2).
    pub points: usize,
}

fn default_tau_max() -> u32 {
    6
}
fn default_eval() -> usize {
    100
}
fn default_seeds() -> usize {
    10
}
fn one() -> usize {
    1
}
fn default_max_ticks() -> usize {
    100_000
}

/// An experiment config (a TOML file). Unknown fields are errors.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentConfig {
    /// Name of the experiment (defaults to the config file's stem).
    #[serde(default)]
    pub name: Option<String>,
    /// The environment, by `type`.
    pub env: Box<dyn EnvSpec>,
    /// Longest duration a decision may choose (paper: 6).
    #[serde(default = "default_tau_max")]
    pub tau_max: u32,
    /// Learning iterations per run.
    pub iterations: usize,
    /// Episodes sampled per iteration.
    pub episodes_per_iteration: usize,
    /// Consecutive training episodes that share a start (reset seed), so that a
    /// learner can compare episodes from the same start (`group_by_start` of the
    /// `variational` learner). 1: every episode has its own start. Evaluation
    /// episodes always have their own starts.
    #[serde(default = "one")]
    pub episodes_per_start: usize,
    /// Episodes per final evaluation (each of stochastic and greedy).
    #[serde(default = "default_eval")]
    pub eval_episodes: usize,
    /// Number of seeds (runs per method).
    #[serde(default = "default_seeds")]
    pub seeds: usize,
    /// Base seed from which each run's seed is derived.
    #[serde(default)]
    pub base_seed: u64,
    /// Safety cap on ticks per episode, on top of the environment's own limit.
    #[serde(default = "default_max_ticks")]
    pub max_ticks: usize,
    /// States on which to tabulate 1-D policies (default: the environment's range, 81 points).
    #[serde(default)]
    pub policy_grid: Option<PolicyGrid>,
    /// The methods to compare.
    pub methods: Vec<MethodConfig>,
    /// Also run the first method with each of these fixed durations, as methods
    /// `gpps-d<d>` (its action policy and learner, the `fixed` duration policy of
    /// gpstps-baselines): the paper's GPPS comparison in one line. Expanded by
    /// [`ExperimentConfig::from_toml`] (or [`ExperimentConfig::expand_fixed_durations`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub fixed_durations: Vec<u32>,
}

impl ExperimentConfig {
    /// Parse a TOML config; errors name the offending field by its path.
    pub fn from_toml(text: &str) -> Result<Self, ExperimentError> {
        let de =
            toml::Deserializer::parse(text).map_err(|e| ExperimentError::Config(e.to_string()))?;
        let cfg: ExperimentConfig = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner().to_string();
            let inner = inner.trim();
            if path.is_empty() || path == "." {
                ExperimentError::Config(inner.to_string())
            } else {
                ExperimentError::Config(format!("field `{path}`: {inner}"))
            }
        })?;
        let mut cfg = cfg;
        cfg.expand_fixed_durations()?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Turn `fixed_durations` into methods `gpps-d<d>` (copies of the first method
    /// with `{ type = "fixed", duration = d }`) and empty the list.
    pub fn expand_fixed_durations(&mut self) -> Result<(), ExperimentError> {
        if self.fixed_durations.is_empty() {
            return Ok(());
        }
        let Some(first) = self.methods.first() else {
            return Err(ExperimentError::Config(
                "field `fixed_durations`: needs a method to copy (the first of `methods`)".into(),
            ));
        };
        let mut added = Vec::new();
        for (i, &d) in self.fixed_durations.iter().enumerate() {
            if d == 0 || d > self.tau_max {
                return Err(ExperimentError::Config(format!(
                    "field `fixed_durations[{i}]`: must be in 1..={} (tau_max), got {d}",
                    self.tau_max
                )));
            }
            // Built by name through the registry: the core knows no concrete policy.
            let table = format!("type = \"fixed\"\nduration = {d}\n");
            let duration: Box<dyn DurationPolicy> = toml::from_str(&table).map_err(|e| {
                ExperimentError::Config(format!(
                    "field `fixed_durations`: the `fixed` duration policy is not available ({e})"
                ))
            })?;
            added.push(MethodConfig {
                name: format!("gpps-d{d}"),
                action: first.action.clone(),
                duration,
                learner: first.learner.clone(),
            });
        }
        self.methods.extend(added);
        self.fixed_durations.clear();
        Ok(())
    }

    /// Check everything that can be checked before a run: schedule, names,
    /// the environment's settings, and each method's policies and learner.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        let bad = |field: &str, message: &str| {
            Err(ExperimentError::Config(format!(
                "field `{field}`: {message}"
            )))
        };
        if self.tau_max == 0 {
            return bad("tau_max", "must be at least 1");
        }
        if self.iterations == 0 {
            return bad("iterations", "must be at least 1");
        }
        if self.episodes_per_iteration == 0 {
            return bad("episodes_per_iteration", "must be at least 1");
        }
        if self.episodes_per_start == 0 || self.episodes_per_start > self.episodes_per_iteration {
            return bad(
                "episodes_per_start",
                "must be between 1 and episodes_per_iteration",
            );
        }
        if self.seeds == 0 {
            return bad("seeds", "must be at least 1");
        }
        if self.max_ticks == 0 {
            return bad("max_ticks", "must be at least 1");
        }
        if self.methods.is_empty() {
            return bad("methods", "at least one method is needed");
        }
        if let Some(g) = &self.policy_grid {
            if g.points < 2 || !(g.min.is_finite() && g.max.is_finite() && g.max > g.min) {
                return bad(
                    "policy_grid",
                    "needs finite min < max and at least 2 points",
                );
            }
        }
        for (i, m) in self.methods.iter().enumerate() {
            let valid_name = !m.name.is_empty()
                && m.name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c));
            if !valid_name {
                return bad(
                    &format!("methods[{i}].name"),
                    "use letters, digits, '-', '_' or '.'",
                );
            }
            if self.methods[..i].iter().any(|o| o.name == m.name) {
                return bad(
                    &format!("methods[{i}].name"),
                    &format!("`{}` is used twice", m.name),
                );
            }
        }
        let task = self.task()?;
        for m in &self.methods {
            let mut agent = Agent {
                action: m.action.clone(),
                duration: m.duration.clone(),
            };
            agent
                .prepare(&task)
                .map_err(|source| ExperimentError::Policy {
                    method: m.name.clone(),
                    source,
                })?;
            m.learner
                .validate()
                .map_err(|source| ExperimentError::LearnerConfig {
                    method: m.name.clone(),
                    source,
                })?;
        }
        Ok(())
    }

    /// The task as the policies see it (builds one environment to ask).
    pub fn task(&self) -> Result<TaskInfo, ExperimentError> {
        let env = self
            .env
            .make()
            .map_err(|e| ExperimentError::Config(format!("field `env`: {e}")))?;
        Ok(TaskInfo {
            observation_dim: env.observation_dim(),
            action_space: env.action_space(),
            tau_max: self.tau_max,
            seed: self.base_seed,
        })
    }

    /// The seed of run `seed_index` (shared by all methods).
    pub fn run_seed(&self, seed_index: usize) -> u64 {
        derive_seed(self.base_seed, &[seed_index as u64])
    }

    /// The policy grid to tabulate, if the task has 1-D observations.
    pub fn grid(&self) -> Option<Vec<f64>> {
        let env = self.env.make().ok()?;
        if env.observation_dim() != 1 {
            return None;
        }
        let g = match &self.policy_grid {
            Some(g) => g.clone(),
            None => {
                let (lo, hi) = env.observation_range()?;
                PolicyGrid {
                    min: lo[0],
                    max: hi[0],
                    points: 81,
                }
            }
        };
        let step = (g.max - g.min) / (g.points - 1) as f64;
        Some((0..g.points).map(|i| g.min + step * i as f64).collect())
    }
}

/// One row of a learning curve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Iteration (0 = the initial policies).
    pub iteration: usize,
    /// Cumulative episodes sampled, this iteration's included.
    pub episodes: usize,
    /// Mean return of the iteration's batch.
    pub mean_return: f64,
}

/// Evaluation of final policies on fresh episodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Mean return.
    pub mean_return: f64,
    /// Sample standard deviation of the returns.
    pub std_return: f64,
    /// Episodes evaluated.
    pub episodes: usize,
    /// Every return, in episode order (for paired tests).
    pub returns: Vec<f64>,
}

impl Evaluation {
    fn of(episodes: &[Episode]) -> Self {
        Evaluation {
            mean_return: mean_return(episodes),
            std_return: std_return(episodes),
            episodes: episodes.len(),
            returns: episodes.iter().map(|e| e.episode_return).collect(),
        }
    }
}

/// A learned policy on one grid state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyRow {
    /// The state.
    pub state: f64,
    /// P(a = 1 | s), for discrete policies with at least two actions.
    pub p_action1: Option<f64>,
    /// Mean duration before rounding (at the greedy action for pi_tau(tau | s, a)).
    pub duration_mean: f64,
    /// Standard deviation of the sampled duration before rounding.
    pub duration_std: f64,
}

/// Everything one (method, seed) run produced.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunResult {
    /// The method.
    pub method: String,
    /// Seed index.
    pub seed: usize,
    /// The learning curve.
    pub curve: Vec<CurvePoint>,
    /// Final policies evaluated with sampled decisions.
    pub eval_stochastic: Evaluation,
    /// Final policies evaluated greedily.
    pub eval_greedy: Evaluation,
    /// The learned policies on the grid (1-D tasks).
    pub policy: Vec<PolicyRow>,
    /// The learned agent.
    pub agent: Agent,
    /// The last learner report.
    pub last_report: Option<LearnReport>,
}

/// A run that failed, kept so that the others are still written.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunFailure {
    /// The method.
    pub method: String,
    /// Seed index.
    pub seed: usize,
    /// The error, printed.
    pub error: String,
}

/// All runs of an experiment.
#[derive(Debug)]
pub struct ExperimentResults {
    /// Method names, in config order.
    pub methods: Vec<String>,
    /// Successful runs, ordered by method (config order) then seed.
    pub runs: Vec<RunResult>,
    /// Failed runs.
    pub failures: Vec<RunFailure>,
}

/// Something that watches a run: progress bars, logs, checkpoints.
pub trait Observer: Send + Sync {
    /// Called after each iteration of each run (from worker threads).
    fn iteration(&self, method: &str, seed: usize, point: &CurvePoint, report: &LearnReport) {
        let _ = (method, seed, point, report);
    }
    /// Called when a run ends.
    fn run_finished(&self, method: &str, seed: usize) {
        let _ = (method, seed);
    }
}

/// An observer that does nothing.
pub struct NoObserver;
impl Observer for NoObserver {}

/// Run every method on every seed. Runs are spread over rayon's threads; a
/// failed run is recorded in [`ExperimentResults::failures`] and does not stop
/// the others.
pub fn run_experiment(
    cfg: &ExperimentConfig,
    observer: Arc<dyn Observer>,
) -> Result<ExperimentResults, ExperimentError> {
    cfg.validate()?;
    let task = cfg.task()?;
    let grid = cfg.grid();
    let jobs: Vec<(usize, usize)> = (0..cfg.methods.len())
        .flat_map(|m| (0..cfg.seeds).map(move |s| (m, s)))
        .collect();
    let outcomes: Vec<Result<RunResult, ExperimentError>> = jobs
        .par_iter()
        .map(|&(m, s)| {
            let out = run_one(cfg, &task, grid.as_deref(), m, s, observer.as_ref());
            observer.run_finished(&cfg.methods[m].name, s);
            out
        })
        .collect();
    let mut runs = Vec::new();
    let mut failures = Vec::new();
    for ((m, s), out) in jobs.into_iter().zip(outcomes) {
        match out {
            Ok(r) => runs.push(r),
            Err(e) => failures.push(RunFailure {
                method: cfg.methods[m].name.clone(),
                seed: s,
                error: e.to_string(),
            }),
        }
    }
    Ok(ExperimentResults {
        methods: cfg.methods.iter().map(|m| m.name.clone()).collect(),
        runs,
        failures,
    })
}

/// Run one method on one seed: learn, evaluate, tabulate.
pub fn run_one(
    cfg: &ExperimentConfig,
    task: &TaskInfo,
    grid: Option<&[f64]>,
    method_index: usize,
    seed: usize,
    observer: &dyn Observer,
) -> Result<RunResult, ExperimentError> {
    let method = &cfg.methods[method_index];
    let name = method.name.clone();
    let run_seed = cfg.run_seed(seed);
    let task = &TaskInfo {
        seed: run_seed,
        ..task.clone()
    };
    let mut agent = Agent {
        action: method.action.clone(),
        duration: method.duration.clone(),
    };
    agent
        .prepare(task)
        .map_err(|source| ExperimentError::Policy {
            method: name.clone(),
            source,
        })?;
    let mut learner = method.learner.clone();
    let batch_spec = |iteration: u64, purpose: u64, episodes: usize, mode: EpisodeMode| BatchSpec {
        seed: run_seed,
        iteration,
        purpose,
        episodes,
        tau_max: cfg.tau_max,
        max_ticks: cfg.max_ticks,
        mode,
        episodes_per_start: if purpose == purpose::TRAIN {
            cfg.episodes_per_start
        } else {
            1
        },
    };
    let mut curve = Vec::with_capacity(cfg.iterations);
    let mut last_report = None;
    for iteration in 0..cfg.iterations {
        let spec = batch_spec(
            iteration as u64,
            purpose::TRAIN,
            cfg.episodes_per_iteration,
            EpisodeMode::Stochastic,
        );
        let batch = run_batch(cfg.env.as_ref(), &agent, &spec).map_err(|source| {
            ExperimentError::Engine {
                method: name.clone(),
                seed,
                iteration,
                source,
            }
        })?;
        let point = CurvePoint {
            iteration,
            episodes: (iteration + 1) * cfg.episodes_per_iteration,
            mean_return: mean_return(&batch),
        };
        let report = learner
            .update(&mut agent, &batch, iteration)
            .map_err(|source| ExperimentError::Learn {
                method: name.clone(),
                seed,
                iteration,
                source,
            })?;
        observer.iteration(&name, seed, &point, &report);
        curve.push(point);
        last_report = Some(report);
    }
    let eval = |purpose: u64, mode: EpisodeMode| {
        let spec = batch_spec(u64::MAX, purpose, cfg.eval_episodes, mode);
        run_batch(cfg.env.as_ref(), &agent, &spec)
            .map(|episodes| Evaluation::of(&episodes))
            .map_err(|source| ExperimentError::Engine {
                method: name.clone(),
                seed,
                iteration: cfg.iterations,
                source,
            })
    };
    let eval_stochastic = eval(purpose::EVAL_STOCHASTIC, EpisodeMode::Stochastic)?;
    let eval_greedy = eval(purpose::EVAL_GREEDY, EpisodeMode::Greedy)?;
    let policy = grid.map(|g| tabulate(&agent, g)).unwrap_or_default();
    Ok(RunResult {
        method: name,
        seed,
        curve,
        eval_stochastic,
        eval_greedy,
        policy,
        agent,
        last_report,
    })
}

/// The agent's policies on a grid of 1-D states.
pub fn tabulate(agent: &Agent, states: &[f64]) -> Vec<PolicyRow> {
    states
        .iter()
        .map(|&s| {
            let obs = [s];
            let action = agent.action.mode(&obs);
            PolicyRow {
                state: s,
                p_action1: agent
                    .action
                    .probabilities(&obs)
                    .and_then(|p| p.get(1).copied()),
                duration_mean: agent.duration.mean(&obs, &action),
                duration_std: agent.duration.std(&obs, &action),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const CONFIG: &str = r#"
iterations = 1
episodes_per_iteration = 4
tau_max = 3
[env]
type = "counter"
truncate_after = 5
[[methods]]
name = "m"
action = { type = "uniform_action" }
duration = { type = "uniform_duration" }
learner = { type = "none" }
"#;

    #[test]
    fn episodes_per_start_is_checked() {
        let cfg = ExperimentConfig::from_toml(CONFIG).unwrap();
        assert_eq!(cfg.episodes_per_start, 1);
        let ok = CONFIG.replace("tau_max = 3", "tau_max = 3\nepisodes_per_start = 4");
        assert_eq!(
            ExperimentConfig::from_toml(&ok).unwrap().episodes_per_start,
            4
        );
        for bad in ["0", "5"] {
            let text = CONFIG.replace(
                "tau_max = 3",
                &format!("tau_max = 3\nepisodes_per_start = {bad}"),
            );
            let err = ExperimentConfig::from_toml(&text).unwrap_err();
            assert!(err.to_string().contains("episodes_per_start"), "{err}");
        }
    }

    #[test]
    fn fixed_durations_need_the_fixed_policy_registered() {
        // The core alone does not link gpstps-baselines, where `fixed` lives.
        let text = CONFIG.replace("tau_max = 3", "tau_max = 3\nfixed_durations = [2]");
        let err = ExperimentConfig::from_toml(&text).unwrap_err();
        assert!(
            err.to_string()
                .contains("`fixed` duration policy is not available"),
            "{err}"
        );
        let text = CONFIG.replace("tau_max = 3", "tau_max = 3\nfixed_durations = [0]");
        let err = ExperimentConfig::from_toml(&text).unwrap_err();
        assert!(err.to_string().contains("fixed_durations[0]"), "{err}");
    }
}
