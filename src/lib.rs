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

pub use gpstps_analysis as analysis;
pub use gpstps_baselines as baselines;
pub use gpstps_core as core;
pub use gpstps_envs as envs;
pub use gpstps_kernels as kernels;
pub use gpstps_policies as policies;

pub mod ablation;
pub mod cli;
pub mod evaluate;
pub mod lifecycle;
pub mod reproduce;
pub mod slurm;

/// Make sure every crate whose types a config can name is linked into the
/// program (an implementation in a crate that is never linked is not
/// registered with `typetag`). Call once before parsing a config.
pub fn link_all() {
    gpstps_envs::link();
    gpstps_policies::link();
    gpstps_baselines::link();
}
