//! Core of gpstps: the traits every task, policy and learner implements, the
//! self-triggered episode engine, and the experiment loop that ties them together.
//!
//! The data path is visible in the module names:
//! [`config`] -> [`engine`] (ticks, decisions) -> [`episode`]s -> [`learner`] (with
//! [`weights`]) -> [`policy`]; the loop over runs is [`experiment`], each run's records
//! are [`run`] and its files [`store`]; a results folder is [`results`], [`manifest`]
//! and [`saved`] agents, with [slices](mod@slice) of the policies of tasks of several inputs;
//! [`shard`] splits the runs over processes.
//!
//! The results folder's format (file names, CSV rows, manifest, summary) is the
//! `gpstps-format` crate, re-exported as [`format`](mod@format).
//!
//! The core knows no concrete kernel, policy or task: those live in the other
//! crates of the workspace and are named in configs through `typetag`.

#![warn(missing_docs)]

pub mod check;
pub mod config;
pub mod diagnose;
pub mod engine;
pub mod env;
pub mod episode;
pub mod error;
pub mod experiment;
pub mod failpoint;
pub mod learner;
pub mod manifest;
pub mod path;
pub mod policy;
pub mod registry;
pub mod results;
pub mod rng;
pub mod run;
pub mod saved;
pub mod shard;
pub mod simple;
pub mod slice;
pub mod stats;
pub mod store;
pub mod weights;

pub use gpstps_format as format;
pub use gpstps_format::{BoundHits, FitOutcomes, FitStop, SideCounts};

pub use engine::{run_batch, run_episode, run_episode_from, EpisodeMode};
pub use env::{default_action_names, Action, ActionSpace, EnvSpec, Environment, Step, TickContext};
pub use episode::{Decision, Episode, Tick};
pub use error::{ConfigError, EngineError, EnvError, ExperimentError, LearnError, PolicyError};
pub use learner::{Agent, LearnReport, Learner, LearnerSpec};
pub use path::{FieldPath, PathSegment};
pub use policy::{
    DecisionData, DurationInput, DurationPolicy, DurationSpec, FitReport, Policy, PolicySpec,
    TaskInfo,
};
pub use rng::{derive_seed, stream_rng, StpsRng};
pub use weights::{ReturnTransform, Weights};
