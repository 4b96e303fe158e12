//! gpstps: Gaussian process self-triggered policy search.
//!
//! This facade re-exports the workspace's crates and links every part that a
//! config can name, so `typetag` finds them all:
//! - [`core`]: traits, the self-triggered engine, experiments, results;
//! - [`kernels`]: covariance kernels with analytic gradients;
//! - [`policies`]: sparse GPs, GP policies and the variational learner;
//! - [`envs`]: tasks (the paper's waste crane, ...);
//! - [`baselines`]: fixed-duration GPPS and NN-based STPS;
//! - [`analysis`]: figures, t-tests and reports from results folders.
//!
//! A task, kernel, policy, learner or return transform of your own, in your own crate,
//! needs only this crate: [`prelude`] brings the traits, the types they exchange, `serde`,
//! `typetag` and the [`register!`](gpstps_core::register) macro, and [`run_cli`] is the
//! whole `main` of a `stps` that knows your types (README.md, "Your own task, kernel,
//! policy or learner, in your own crate").

#![warn(missing_docs)]

pub use gpstps_analysis as analysis;
pub use gpstps_baselines as baselines;
pub use gpstps_core as core;
pub use gpstps_envs as envs;
pub use gpstps_kernels as kernels;
pub use gpstps_policies as policies;

/// `serde`, as gpstps uses it: derive with `#[serde(crate = "gpstps::serde")]` to need no
/// `serde` dependency of your own.
pub use serde;
/// `typetag`, as gpstps registers its types with it. `#[typetag::serde(name = "...")]` on
/// an impl needs `typetag` in scope: `use gpstps::prelude::*;` brings it (one registry,
/// whatever other version your crate depends on).
pub use typetag;

pub use gpstps_core::register;

/// `rand`, whose generator ([`StpsRng`](gpstps_core::StpsRng)) every gpstps stream is: a
/// task or policy draws from the stream it is given with `gpstps::rand::RngExt`.
pub use rand;

/// `rand_distr`, at the exact version gpstps pins (its samplers define the random streams):
/// a task draws a standard normal with
/// `gpstps::rand_distr::{Distribution, StandardNormal}.sample(&mut rng)`.
pub use rand_distr;

/// What a crate that adds its own types to gpstps imports: `use gpstps::prelude::*;`.
pub mod prelude {
    pub use crate::rand::RngExt;
    pub use crate::serde::{self, Deserialize, Serialize};
    pub use crate::typetag;
    pub use gpstps_core::policy::{check_input_len, round_duration, task_tau_max};
    pub use gpstps_core::{
        register, stream_rng, Action, ActionSpace, Agent, DecisionData, DurationInput,
        DurationPolicy, DurationSpec, EnvError, EnvSpec, Environment, Episode, FitReport,
        LearnError, LearnReport, Learner, LearnerSpec, Policy, PolicyError, PolicySpec,
        ReturnTransform, Step, StpsRng, TaskInfo, TickContext, Weights,
    };
    pub use gpstps_kernels::{Kernel, KernelError};
}

/// The README's code, compiled as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

pub mod ablation;
pub mod cli;
pub mod diagnosis;
pub mod evaluate;
pub mod exit_codes;
pub mod inputs;
pub mod lifecycle;
pub mod overrides;
pub mod progress;
pub mod provenance;
pub mod reproduce;
pub mod rollout;
pub mod signals;
pub mod slurm;
pub mod sweep;
pub mod tradeoff;
pub mod workers;

/// Make sure every crate whose types a config can name is linked into the
/// program (an implementation in a crate that is never linked is not
/// registered with `typetag`). Call once before parsing a config.
pub fn link_all() {
    gpstps_envs::link();
    gpstps_policies::link();
    gpstps_baselines::link();
}

/// The whole `stps` command line: links gpstps's own types, runs the command the
/// arguments name, prints an error with its causes. The `main` of your own `stps`, after
/// linking your crate:
///
/// ```no_run
/// fn main() -> std::process::ExitCode {
///     // my_tasks::link();   // your crate's types, so that configs can name them
///     gpstps::run_cli()
/// }
/// ```
pub fn run_cli() -> std::process::ExitCode {
    link_all();
    match cli::main() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
