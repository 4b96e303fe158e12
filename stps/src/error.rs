//! Error types of the core. Each names what went wrong and where.

use thiserror::Error;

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
        /// The field at fault.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// The policy does not support the task (wrong action space, dimension).
    #[error("policy does not fit the task: {0}")]
    Incompatible(String),
    /// Fitting to data failed (numerical failure that could not be recovered).
    #[error("policy fit failed: {0}")]
    Fit(String),
}

/// Errors raised by a learner.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum LearnError {
    /// A configuration field is out of range or inconsistent.
    #[error("learner config field `{field}`: {message}")]
    BadConfig {
        /// The field at fault.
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
