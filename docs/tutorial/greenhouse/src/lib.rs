//! A greenhouse kept warm through a thermometer that reads whole degrees and is read only
//! every few ticks: the task of gpstps's tutorial (docs/tutorial.md).
//!
//! - [`task`]: the task `greenhouse`;
//! - [`kernel`]: the kernel `rq2_ard`, from its radial profile.

pub mod kernel;
pub mod task;

/// Call before a config is read (the `main` of `greenhouse-stps` does), so that this crate is
/// linked into the program and its types are registered.
pub fn link() {}
