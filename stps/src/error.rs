//! Error types of the core. Each names what went wrong and where.

use crate::path::FieldPath;
use std::fmt;
use thiserror::Error;

/// A config that cannot be used, pointed at the field at fault: its full path and, once the
/// config's text is known, the line of its key.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ConfigError {
    /// The field (empty: the config as a whole).
    pub path: FieldPath,
    /// The line (from 1) of the field's key, or of the nearest enclosing key found.
    pub line: Option<usize>,
    /// What is wrong with it.
    pub message: String,
}

impl ConfigError {
    /// An error about the field at `path`.
    pub fn at(path: FieldPath, message: impl Into<String>) -> Self {
        ConfigError {
            path,
            line: None,
            message: message.into(),
        }
    }

    /// An error about the top-level field `key`.
    pub fn field(key: &str, message: impl Into<String>) -> Self {
        Self::at(FieldPath::key(key), message)
    }

    /// An error about the config as a whole (or about something that is not one field).
    pub fn whole(message: impl Into<String>) -> Self {
        Self::at(FieldPath::default(), message)
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(line) = self.line {
            write!(f, "line {line}: ")?;
        }
        if !self.path.is_empty() {
            write!(f, "field `{}`: ", self.path)?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for ConfigError {}

/// Errors raised by an environment.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum EnvError {
    /// A configuration field is out of range or inconsistent.
    #[error("environment config field `{field}`: {message}")]
    BadConfig {
        /// The field at fault.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// The action does not belong to the environment's action space.
    #[error("invalid action {action}: {message}")]
    BadAction {
        /// The action, printed.
        action: String,
        /// Why it was refused.
        message: String,
    },
    /// Anything else.
    #[error("{0}")]
    Other(String),
}

/// Errors raised by a policy (configuration, fitting or loading).
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum PolicyError {
    /// A configuration field is out of range or inconsistent.
    #[error("policy config field `{field}`: {message}")]
    BadConfig {
        /// The field at fault, as a path below the policy's table (`gp.noise_variance`).
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// The policy does not support the task (wrong action space, dimension).
    #[error("policy does not fit the task: {0}")]
    Incompatible(String),
    /// Fitting to data failed (numerical failure that could not be recovered).
    #[error("policy fit failed: {message}")]
    Fit {
        /// What failed.
        message: String,
        /// The underlying error (a GP's, a network's), if any.
        #[source]
        source: Option<Box<dyn std::error::Error + Send + Sync>>,
    },
    /// The policy could not act (an input of the wrong length, a failed prediction, a saved
    /// policy whose learned state does not fit its inputs).
    #[error("policy cannot act: {message}")]
    Act {
        /// What failed.
        message: String,
        /// The underlying error, if any.
        #[source]
        source: Option<Box<dyn std::error::Error + Send + Sync>>,
    },
}

/// Errors raised by a learner.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum LearnError {
    /// A configuration field is out of range or inconsistent.
    #[error("learner config field `{field}`: {message}")]
    BadConfig {
        /// The field at fault, as a path below the learner's table (`transform.epsilon`).
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// The batch cannot be learned from (no decisions, non-finite returns).
    #[error("bad batch: {0}")]
    BadBatch(String),
    /// A policy failed to fit.
    #[error(transparent)]
    Policy(#[from] PolicyError),
    /// A learner's saved state could not be written or restored.
    #[error("learner state: {message}")]
    State {
        /// What failed.
        message: String,
        /// The underlying error, if any.
        #[source]
        source: Option<serde_json::Error>,
    },
}

/// Errors raised while running episodes.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum EngineError {
    /// The environment failed.
    #[error("episode {episode}, tick {tick}: {source}")]
    Env {
        /// Index of the episode in its batch.
        episode: usize,
        /// Tick at which it failed.
        tick: usize,
        /// The environment's error.
        #[source]
        source: EnvError,
    },
    /// The environment returned a NaN or infinite reward.
    #[error(
        "episode {episode}, tick {tick}: the environment returned a non-finite reward ({reward})"
    )]
    NonFiniteReward {
        /// Index of the episode in its batch.
        episode: usize,
        /// Tick at which it happened.
        tick: usize,
        /// The reward.
        reward: f64,
    },
    /// The environment returned a non-finite observation.
    #[error(
        "episode {episode}, tick {tick}: the environment returned a non-finite observation {obs:?}"
    )]
    NonFiniteObservation {
        /// Index of the episode in its batch.
        episode: usize,
        /// Tick at which it happened.
        tick: usize,
        /// The observation.
        obs: Vec<f64>,
    },
    /// The environment returned an observation of another length than its
    /// `observation_dim`.
    #[error(
        "episode {episode}, tick {tick}: the environment returned an observation of length {found}, its observation_dim is {expected}"
    )]
    ObservationLength {
        /// Index of the episode in its batch.
        episode: usize,
        /// Tick at which it happened (0 for the observation from `reset`).
        tick: usize,
        /// The environment's `observation_dim`.
        expected: usize,
        /// The length returned.
        found: usize,
    },
    /// A policy failed to act.
    #[error("episode {episode}, tick {tick}: the {part} policy: {source}")]
    PolicyFailed {
        /// Index of the episode in its batch.
        episode: usize,
        /// Tick at which it happened.
        tick: usize,
        /// `action` or `duration`.
        part: &'static str,
        /// The policy's error.
        #[source]
        source: PolicyError,
    },
    /// A policy produced something outside its contract.
    #[error("episode {episode}, tick {tick}: {message}")]
    Policy {
        /// Index of the episode in its batch.
        episode: usize,
        /// Tick at which it happened.
        tick: usize,
        /// What went wrong.
        message: String,
    },
    /// The engine was configured wrongly.
    #[error("engine: {0}")]
    Config(String),
}

/// Errors of an experiment: its config, its runs, and its results folder.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// The config could not be read or is invalid (the error is shown, not chained: it is the
    /// whole message).
    #[error("config: {0}")]
    Config(ConfigError),
    /// A policy refused the task or its configuration.
    #[error("method `{method}`, {part} policy: {source}")]
    Policy {
        /// The method.
        method: String,
        /// `action` or `duration` (`action and duration` when it cannot be told).
        part: &'static str,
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
        /// Iteration (the number of iterations for the final evaluation).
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
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: std::path::PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A file of a results folder is malformed (or of another format version).
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong with it.
        message: String,
        /// The parser's error, if any.
        #[source]
        source: Option<Box<dyn std::error::Error + Send + Sync>>,
    },
    /// The results folder holds runs of another config.
    #[error(
        "{} holds runs of a different config: `{field}` is {there} there and {here} here \
         (use --restart to discard them, or another --out)",
        dir.display()
    )]
    ForeignResults {
        /// The results folder.
        dir: std::path::PathBuf,
        /// The first field that differs, by its path.
        field: String,
        /// Its value in the folder's `config.toml` (or `absent`).
        there: String,
        /// Its value in the config given (or `absent`).
        here: String,
    },
    /// The run was interrupted (Ctrl-C) at a safe point; it can be resumed.
    #[error("interrupted")]
    Interrupted,
}

impl From<ConfigError> for ExperimentError {
    fn from(e: ConfigError) -> Self {
        ExperimentError::Config(e)
    }
}

impl PolicyError {
    /// A fit that failed with `message` and no underlying error.
    pub fn fit(message: impl Into<String>) -> Self {
        PolicyError::Fit {
            message: message.into(),
            source: None,
        }
    }
}

impl ExperimentError {
    /// An invalid config field at `path` (see [`ConfigError`]).
    pub fn config(path: FieldPath, message: impl Into<String>) -> Self {
        ExperimentError::Config(ConfigError::at(path, message))
    }

    /// An I/O error on `path`.
    pub fn io(path: impl Into<std::path::PathBuf>, source: std::io::Error) -> Self {
        ExperimentError::Io {
            path: path.into(),
            source,
        }
    }

    /// A malformed file `path`.
    pub fn format(
        path: impl Into<std::path::PathBuf>,
        message: impl Into<String>,
        source: Option<Box<dyn std::error::Error + Send + Sync>>,
    ) -> Self {
        ExperimentError::Format {
            path: path.into(),
            message: message.into(),
            source,
        }
    }
}
