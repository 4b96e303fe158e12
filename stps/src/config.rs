//! The experiment config: what a TOML file names (the environment, the methods and the
//! schedule), parsed and checked once, and its canonical form (`config.toml` in a results
//! folder) by which a results folder knows the config that made it.
//!
//! A config names the environment, the methods (each an action policy, a duration policy
//! and a learner, by `type`), and the schedule. Each (method, seed) run is independent: it
//! gets its own seed derived from `base_seed`, its own copies of the policies and learner,
//! and its own RNG streams. Every method sees the same episode streams for a given seed
//! (common random numbers), which is what makes paired comparisons between methods fair.

use crate::diagnose;
use crate::env::EnvSpec;
use crate::episode::{Decision, Episode, Tick};
use crate::error::{ConfigError, EnvError, ExperimentError, LearnError, PolicyError};
use crate::learner::{Agent, Learner, LearnerSpec};
use crate::path::FieldPath;
use crate::policy::{DurationSpec, PolicySpec, TaskInfo};
use crate::registry;
use crate::run::{CurvePoint, RunId, RunResult};
use serde::{Deserialize, Serialize};

/// One method of an experiment: the settings of a pair of policies and of the learner that
/// updates them.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MethodConfig {
    /// Name used in results (letters, digits, `-`, `_`, `.`).
    pub name: String,
    /// The action policy, by `type`.
    pub action: Box<dyn PolicySpec>,
    /// The duration policy, by `type`.
    pub duration: Box<dyn DurationSpec>,
    /// The learner, by `type`.
    pub learner: Box<dyn LearnerSpec>,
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
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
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
    /// Also run the first method with each of these fixed durations, as methods
    /// `gpps-d<d>` (its action policy and learner, the `fixed` duration policy of
    /// gpstps-baselines): the paper's GPPS comparison in one line. Expanded by
    /// [`ExperimentConfig::from_toml`] (or [`ExperimentConfig::expand_fixed_durations`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub fixed_durations: Vec<u32>,
    /// States on which to tabulate 1-D policies (default: the environment's range, 81 points).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy_grid: Option<PolicyGrid>,
    /// The environment, by `type`.
    pub env: Box<dyn EnvSpec>,
    /// The methods to compare.
    pub methods: Vec<MethodConfig>,
}

impl ExperimentConfig {
    /// Parse a TOML config; an error names the offending field by its full path and the
    /// line of its key (see [`crate::diagnose`]).
    pub fn from_toml(text: &str) -> Result<Self, ExperimentError> {
        let de = toml::Deserializer::parse(text)
            .map_err(|e| ConfigError::whole(e.to_string().trim().to_string()))?;
        let mut cfg: ExperimentConfig = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = registry::segments(e.path());
            let message = e.into_inner().message().trim().to_string();
            diagnose::locate(text, path, message)
        })?;
        if let Some(e) = diagnose::unregistered(text) {
            return Err(e.into());
        }
        cfg.expand_fixed_durations()
            .and_then(|()| cfg.validate())
            .and_then(|()| cfg.check_toml_integers())
            .map_err(|e| cfg.locate_invalid(text, e))?;
        Ok(cfg)
    }

    /// A validation error of the config parsed from `text`, pointed at its field and line.
    fn locate_invalid(&self, text: &str, e: ExperimentError) -> ExperimentError {
        let method_path = |name: &str| match self.method_index(name) {
            Some(i) => FieldPath::key("methods").index(i),
            None => FieldPath::default(),
        };
        let in_method = |base: FieldPath, field: &str, message: String, method: &str| {
            let path = FieldPath(diagnose::find_field(text, base.segments(), field));
            ConfigError {
                line: diagnose::line_of(text, path.segments()),
                path,
                message: format!("{message} (method `{method}`)"),
            }
        };
        match e {
            ExperimentError::Config(mut c) => {
                c.line = c
                    .line
                    .or_else(|| diagnose::line_of(text, c.path.segments()));
                ExperimentError::Config(c)
            }
            ExperimentError::Policy {
                method,
                part,
                source: PolicyError::BadConfig { field, message },
            } if part == "action" || part == "duration" => {
                in_method(method_path(&method).join(part), &field, message, &method).into()
            }
            ExperimentError::LearnerConfig {
                method,
                source: LearnError::BadConfig { field, message },
            } => in_method(
                method_path(&method).join("learner"),
                &field,
                message,
                &method,
            )
            .into(),
            other => other,
        }
    }

    /// The config as run, every default filled in and `fixed_durations` expanded: what a
    /// results folder keeps as `config.toml`. Parsing it gives the same config back.
    pub fn to_toml(&self) -> Result<String, ExperimentError> {
        self.check_toml_integers()?;
        toml::to_string(self).map_err(|e| {
            ConfigError::whole(format!("the config cannot be written as TOML: {e}")).into()
        })
    }

    /// The canonical form as a TOML value (see [`ExperimentConfig::to_toml`]).
    pub fn to_toml_value(&self) -> Result<toml::Value, ExperimentError> {
        self.check_toml_integers()?;
        toml::Value::try_from(self).map_err(|e| {
            ConfigError::whole(format!("the config cannot be written as TOML: {e}")).into()
        })
    }

    /// Refuse an integer setting above `i64::MAX`, which a config may be parsed with but
    /// TOML cannot hold (so neither can the results folder's `config.toml`), naming its
    /// field.
    fn check_toml_integers(&self) -> Result<(), ExperimentError> {
        let value = serde_json::to_value(self)
            .map_err(|e| ConfigError::whole(format!("the config cannot be written out: {e}")))?;
        match first_integer_above_i64(&value, FieldPath::default()) {
            Some((path, n)) => Err(ConfigError::at(
                path,
                format!(
                    "{n} is above {}, the largest integer TOML holds (a results folder keeps \
                     its config as TOML)",
                    i64::MAX
                ),
            )
            .into()),
            None => Ok(()),
        }
    }

    /// Turn `fixed_durations` into methods `gpps-d<d>` (copies of the first method
    /// with `{ type = "fixed", duration = d }`) and empty the list.
    pub fn expand_fixed_durations(&mut self) -> Result<(), ExperimentError> {
        if self.fixed_durations.is_empty() {
            return Ok(());
        }
        if self.tau_max == 0 {
            return Err(ConfigError::field("tau_max", "must be at least 1").into());
        }
        let Some(first) = self.methods.first() else {
            return Err(ConfigError::field(
                "fixed_durations",
                "needs a method to copy (the first of `methods`)",
            )
            .into());
        };
        let mut added = Vec::new();
        for (i, &d) in self.fixed_durations.iter().enumerate() {
            if d == 0 || d > self.tau_max {
                return Err(ConfigError::at(
                    FieldPath::key("fixed_durations").index(i),
                    format!("must be in 1..={} (tau_max), got {d}", self.tau_max),
                )
                .into());
            }
            // Built by name through the registry: the core knows no concrete policy.
            let table = format!("type = \"fixed\"\nduration = {d}\n");
            let duration: Box<dyn DurationSpec> = toml::from_str(&table).map_err(|e| {
                ConfigError::field(
                    "fixed_durations",
                    format!("the `fixed` duration policy is not available ({e})"),
                )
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
        let bad = |field: &str, message: &str| Err(ConfigError::field(field, message).into());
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
        if self.eval_episodes == 0 {
            return bad("eval_episodes", "must be at least 1");
        }
        if self.seeds == 0 {
            return bad("seeds", "must be at least 1");
        }
        if let Some(name) = &self.name {
            if let Err(why) = check_experiment_name(name) {
                return bad("name", why);
            }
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
            let name_field = FieldPath::key("methods").index(i).join("name");
            if !valid_name {
                return Err(
                    ConfigError::at(name_field, "use letters, digits, '-', '_' or '.'").into(),
                );
            }
            if self.methods[..i].iter().any(|o| o.name == m.name) {
                return Err(
                    ConfigError::at(name_field, format!("`{}` is used twice", m.name)).into(),
                );
            }
        }
        let task = self.task()?;
        for m in &self.methods {
            self.build_agent(m, &task)?;
            self.build_learner(m, &task)?;
        }
        Ok(())
    }

    /// The method's untrained policies, built for `task` (whose `seed` is the run's).
    pub fn build_agent(
        &self,
        method: &MethodConfig,
        task: &TaskInfo,
    ) -> Result<Agent, ExperimentError> {
        let failed = |part| {
            move |source| ExperimentError::Policy {
                method: method.name.clone(),
                part,
                source,
            }
        };
        Ok(Agent {
            action: method.action.build(task).map_err(failed("action"))?,
            duration: method.duration.build(task).map_err(failed("duration"))?,
        })
    }

    /// The method's learner, built for one run on `task`.
    pub fn build_learner(
        &self,
        method: &MethodConfig,
        task: &TaskInfo,
    ) -> Result<Box<dyn Learner>, ExperimentError> {
        method
            .learner
            .build(task)
            .map_err(|source| ExperimentError::LearnerConfig {
                method: method.name.clone(),
                source,
            })
    }

    /// The task as the policies see it (builds one environment to ask).
    pub fn task(&self) -> Result<TaskInfo, ExperimentError> {
        let env = self.env.make().map_err(env_config_error)?;
        Ok(TaskInfo {
            observation_dim: env.observation_dim(),
            action_space: env.action_space(),
            tau_max: self.tau_max,
            seed: self.base_seed,
        })
    }

    /// The seed of run `seed_index` (shared by all methods); see [`crate::rng::run_seed`].
    pub fn run_seed(&self, seed_index: usize) -> u64 {
        crate::rng::run_seed(self.base_seed, seed_index as u64)
    }

    /// The number of (method, seed) runs, counted without listing them.
    pub fn run_count(&self) -> u128 {
        (self.methods.len() as u128).saturating_mul(self.seeds as u128)
    }

    /// What `runs` runs of this config ask of the machine ([`ExperimentConfig::run_count`]
    /// for all of them). The memory is a lower bound: what the runs' results hold until
    /// they are written (each run's id and result, its learning curve of one point per
    /// iteration, the returns and decisions of its two evaluations of `eval_episodes`), and
    /// one training batch of `episodes_per_iteration` episodes, each of at least one tick
    /// and one decision (a learner gets a whole batch at once). The checkpoints count
    /// their curves only, each point at the length of its JSON with every number 0.
    pub fn workload(&self, runs: u128) -> Workload {
        let per_run_episodes = (self.iterations as u128)
            .saturating_mul(self.episodes_per_iteration as u128)
            .saturating_add((self.eval_episodes as u128).saturating_mul(2));
        let per_run_memory = ((size_of::<RunId>() + size_of::<RunResult>()) as u128)
            .saturating_add(
                (self.iterations as u128).saturating_mul(size_of::<CurvePoint>() as u128),
            )
            .saturating_add(
                (self.eval_episodes as u128)
                    .saturating_mul(2 * (size_of::<f64>() + size_of::<usize>()) as u128),
            );
        let episode = size_of::<Episode>() + size_of::<Tick>() + size_of::<Decision>();
        let zero = CurvePoint {
            iteration: 0,
            episodes: 0,
            mean_return: 0.0,
            mean_decisions: 0.0,
            mean_ticks: 0.0,
        };
        let point_bytes = serde_json::to_vec(&zero).map_or(0, |v| v.len()) as u128;
        let iterations = self.iterations as u128;
        // Checkpoint k holds k points, k = 1..=iterations.
        let points_written = if iterations.is_multiple_of(2) {
            (iterations / 2).saturating_mul(iterations.saturating_add(1))
        } else {
            iterations.saturating_mul(iterations.saturating_add(1) / 2)
        };
        Workload {
            runs,
            episodes: runs.saturating_mul(per_run_episodes),
            memory: runs.saturating_mul(per_run_memory).saturating_add(
                (self.episodes_per_iteration as u128).saturating_mul(episode as u128),
            ),
            checkpoint_bytes: runs
                .saturating_mul(points_written)
                .saturating_mul(point_bytes),
        }
    }

    /// Every (method, seed) run, by method (config order) then seed.
    pub fn runs(&self) -> Vec<RunId> {
        self.methods
            .iter()
            .flat_map(|m| (0..self.seeds).map(move |seed| RunId::new(&m.name, seed)))
            .collect()
    }

    /// The index of the method named `name`.
    pub fn method_index(&self, name: &str) -> Option<usize> {
        self.methods.iter().position(|m| m.name == name)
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

/// What a command's runs ask of the machine, counted from the schedule alone before any of
/// them starts, so that a run that cannot finish is refused before it allocates or writes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Workload {
    /// (method, seed) runs.
    pub runs: u128,
    /// Episodes simulated: training batches and final evaluations.
    pub episodes: u128,
    /// A lower bound on the bytes held at once.
    pub memory: u128,
    /// A lower bound on the bytes of checkpoints written: a run's checkpoint after each
    /// iteration holds its learning curve so far, so they grow with the square of the
    /// iterations.
    pub checkpoint_bytes: u128,
}

impl Workload {
    /// What an evaluation of `episodes` episodes ([`crate::experiment::evaluate`]) asks:
    /// it holds each episode's return, decisions and ticks, and the decisions as floats
    /// for their statistics.
    pub fn evaluation(episodes: usize) -> Self {
        Workload {
            runs: 1,
            episodes: episodes as u128,
            memory: (episodes as u128)
                .saturating_mul((3 * size_of::<f64>() + size_of::<usize>()) as u128),
            checkpoint_bytes: 0,
        }
    }

    /// This workload, then `next` after it (the memory of the larger, as the first is
    /// freed before the next starts).
    pub fn then(self, next: Workload) -> Self {
        Workload {
            runs: self.runs.saturating_add(next.runs),
            episodes: self.episodes.saturating_add(next.episodes),
            memory: self.memory.max(next.memory),
            checkpoint_bytes: self.checkpoint_bytes.saturating_add(next.checkpoint_bytes),
        }
    }
}

/// Why `name` cannot name an experiment, whose default results folder is
/// `results/<name>`: it must be one ordinary folder name (not empty, `.` or `..`, without
/// `/`, `\` or control characters).
pub fn check_experiment_name(name: &str) -> Result<(), &'static str> {
    if name.is_empty() || name == "." || name == ".." {
        return Err("must be a folder name (not empty, `.` or `..`)");
    }
    if name.contains(['/', '\\']) {
        return Err("must be one folder name, without `/` or `\\`");
    }
    if name.chars().any(char::is_control) {
        return Err("must not hold control characters (a newline, a tab, ...)");
    }
    Ok(())
}

/// The first integer above `i64::MAX` in `value` (below `path`), with its path.
fn first_integer_above_i64(value: &serde_json::Value, path: FieldPath) -> Option<(FieldPath, u64)> {
    use serde_json::Value;
    match value {
        Value::Number(n) => n
            .as_u64()
            .filter(|&n| i64::try_from(n).is_err())
            .map(|n| (path, n)),
        Value::Array(items) => items
            .iter()
            .enumerate()
            .find_map(|(i, v)| first_integer_above_i64(v, path.index(i))),
        Value::Object(fields) => fields
            .iter()
            .find_map(|(k, v)| first_integer_above_i64(v, path.join(k))),
        _ => None,
    }
}

/// An environment's error while it is built from the config's `env` table, pointed at
/// that table's field when it names one.
pub fn env_config_error(e: EnvError) -> ExperimentError {
    match e {
        EnvError::BadConfig { field, message } => ConfigError::at(
            FieldPath::key("env").then(&FieldPath::dotted(&field)),
            message,
        )
        .into(),
        other => ConfigError::field("env", other.to_string()).into(),
    }
}

/// The first field in which two configs' canonical forms differ.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ConfigDifference {
    /// The field's full path, e.g. `methods[0].learner.transform.epsilon`.
    pub field: String,
    /// Its value in the first config (or `absent`).
    pub left: String,
    /// Its value in the second config (or `absent`).
    pub right: String,
}

/// The first difference between two canonical configs, in the order of `right`'s fields
/// (then fields only `left` has); `None` when they are equal. Floats compare exactly.
pub fn first_difference(left: &toml::Value, right: &toml::Value) -> Option<ConfigDifference> {
    difference_at(String::new(), left, right)
}

fn show(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => format!("{s:?}"),
        toml::Value::Table(_) => "a table".into(),
        other => other.to_string(),
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn difference_at(
    path: String,
    left: &toml::Value,
    right: &toml::Value,
) -> Option<ConfigDifference> {
    use toml::Value;
    let differ = |l: String, r: String| {
        Some(ConfigDifference {
            field: if path.is_empty() {
                "(the whole config)".into()
            } else {
                path.clone()
            },
            left: l,
            right: r,
        })
    };
    match (left, right) {
        (Value::Table(l), Value::Table(r)) => {
            for (key, rv) in r {
                let here = join(&path, key);
                match l.get(key) {
                    None => {
                        return Some(ConfigDifference {
                            field: here,
                            left: "absent".into(),
                            right: show(rv),
                        })
                    }
                    Some(lv) => {
                        if let Some(d) = difference_at(here, lv, rv) {
                            return Some(d);
                        }
                    }
                }
            }
            l.iter()
                .find(|(key, _)| !r.contains_key(*key))
                .map(|(key, lv)| ConfigDifference {
                    field: join(&path, key),
                    left: show(lv),
                    right: "absent".into(),
                })
        }
        (Value::Array(l), Value::Array(r)) => {
            for (i, (lv, rv)) in l.iter().zip(r).enumerate() {
                if let Some(d) = difference_at(format!("{path}[{i}]"), lv, rv) {
                    return Some(d);
                }
            }
            if l.len() != r.len() {
                let i = l.len().min(r.len());
                let entry = |a: &Vec<Value>| a.get(i).map(show).unwrap_or_else(|| "absent".into());
                return Some(ConfigDifference {
                    field: format!("{path}[{i}]"),
                    left: entry(l),
                    right: entry(r),
                });
            }
            None
        }
        (Value::Float(l), Value::Float(r)) if l.to_bits() == r.to_bits() => None,
        (Value::Float(_), Value::Float(_)) => differ(show(left), show(right)),
        (l, r) if l == r => None,
        _ => differ(show(left), show(right)),
    }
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
        // tau_max = 0 is the root cause, reported as such.
        let text = CONFIG.replace("tau_max = 3", "tau_max = 0\nfixed_durations = [1]");
        let err = ExperimentConfig::from_toml(&text).unwrap_err();
        assert!(err.to_string().contains("`tau_max`"), "{err}");
    }

    #[test]
    fn canonical_form_round_trips_and_names_the_first_difference() {
        let cfg = ExperimentConfig::from_toml(CONFIG).unwrap();
        let text = cfg.to_toml().unwrap();
        // Every default is filled in.
        for field in [
            "seeds = 10",
            "eval_episodes = 100",
            "base_seed = 0",
            "max_ticks",
        ] {
            assert!(text.contains(field), "{field} missing from\n{text}");
        }
        let again = ExperimentConfig::from_toml(&text).unwrap();
        assert_eq!(again.to_toml().unwrap(), text);
        let a = cfg.to_toml_value().unwrap();
        assert_eq!(first_difference(&a, &again.to_toml_value().unwrap()), None);
        let other = ExperimentConfig::from_toml(
            &CONFIG.replace("truncate_after = 5", "truncate_after = 6"),
        )
        .unwrap();
        let d = first_difference(&a, &other.to_toml_value().unwrap()).unwrap();
        assert_eq!(d.field, "env.truncate_after");
        assert_eq!((d.left.as_str(), d.right.as_str()), ("5", "6"));
        let more = ExperimentConfig::from_toml(&format!(
            "{CONFIG}[[methods]]\nname = \"n\"\naction = {{ type = \"uniform_action\" }}\nduration = {{ type = \"uniform_duration\" }}\nlearner = {{ type = \"none\" }}\n"
        ))
        .unwrap();
        let d = first_difference(&a, &more.to_toml_value().unwrap()).unwrap();
        assert_eq!(d.field, "methods[1]");
        assert_eq!(d.left, "absent");
    }
}
