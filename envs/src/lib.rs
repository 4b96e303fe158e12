//! Weakly observable tasks for gpstps.
//!
//! * [`crane`]: the paper's waste-crane garbage-grasping-scattering simulation
//!   (`type = "crane"` in a config's `[env]` table).
//! * [`rollout`]: policy-free rollouts under plain decision rules, used for the SPEC's
//!   reference figures.
//!
//! Environments are registered with `typetag`; a binary that only names them in configs
//! must call [`link`] so that this crate, and with it the registrations, are linked in.

#![warn(missing_docs)]

pub mod classic;
pub mod crane;
pub mod grid;
pub mod rollout;
pub mod wrappers;

pub use crane::{Crane, CraneSpec, GRASP, SCATTER};
pub use rollout::{fixed_duration_rule, mean_return, run_rule, threshold_rule, Rollout};

/// Does nothing; calling it makes sure this crate (and its `typetag` registrations of
/// [`gpstps_core::EnvSpec`] implementations) is linked into the binary.
pub fn link() {}
