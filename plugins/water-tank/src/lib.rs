//! Types of one's own for gpstps, from outside its workspace: each is one file against
//! one trait, registered with one `register!` line beside its `typetag` line.
//!
//! - [`tank`]: the task `water-tank`;
//! - [`matern32`]: the kernel `matern32_ard`, from its radial profile alone;
//! - [`binned`]: the duration policy `binned_duration`;
//! - [`rank`]: the return transform `rank`.

pub mod binned;
pub mod matern32;
pub mod rank;
pub mod tank;

/// Call before a config is read (the `main` of `tank-stps` does), so that this crate is
/// linked into the program and its types are registered.
pub fn link() {}
