//! Weakly observable tasks for gpstps.
//!
//! * [`crane`]: the paper's waste-crane garbage-grasping-scattering simulation
//!   (`type = "crane"` in a config's `[env]` table).
//! * [`classic`]: Gymnasium's classic-control tasks (`CartPole-v1`, `Pendulum-v1`,
//!   `MountainCar-v0`, `MountainCarContinuous-v0`, `Acrobot-v1`), step for step.
//! * [`grid`]: a grid maze seen only through a noisy, coarse distance sensor (`grid-beacon`).
//! * [`wrappers`]: weak-observation wrappers around any task (`observation_noise`,
//!   `quantise`, `drop_dims`, `sample_and_hold`).
//! * [`decision_cost`]: a price on decisions, the reward lowered at every tick that opens a
//!   segment (`decision_cost`).
//! * [`rollout`]: policy-free rollouts under plain decision rules, used for the crane's
//!   reference figures.
//!
//! Environments are registered with `typetag`; a binary that only names them in configs
//! must call [`link`] so that this crate, and with it the registrations, are linked in.

#![warn(missing_docs)]

pub mod bucket;
pub mod checks;
pub mod classic;
pub mod crane;
pub mod decision_cost;
pub mod grid;
pub mod rollout;
pub mod wrappers;

pub use crane::{Crane, CraneSpec, GRASP, SCATTER};
pub use decision_cost::{DecisionCost, DecisionCostSpec};
pub use grid::{GridBeacon, GridBeaconSpec};
pub use rollout::{fixed_duration_rule, mean_return, run_rule, threshold_rule, Rollout};
pub use wrappers::{
    DropDimsSpec, ObservationNoiseSpec, ObservationWrapper, PerDimension, QuantiseSpec,
    SampleAndHoldSpec,
};

/// Does nothing; calling it makes sure this crate (and its `typetag` registrations of
/// [`gpstps_core::EnvSpec`] implementations) is linked into the binary.
pub fn link() {}
