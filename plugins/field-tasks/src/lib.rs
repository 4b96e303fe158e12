//! Two weakly observable tasks for gpstps, from outside its workspace, each one file against
//! `EnvSpec` and `Environment`, registered with one `register!` line beside its `typetag` line:
//!
//! - [`fishery`]: the task `fishery`: set a fishery's effort from stock surveys that come
//!   every few ticks and are noisy; reward (the catch) every tick, and a collapsed stock ends
//!   the episode;
//! - [`lander`]: the task `lander`: land on the Moon with an engine that is on or off, a
//!   coarse altimeter, a noisy speed indicator and no fuel gauge; the whole reward comes at
//!   touchdown (or at the time limit).
//!
//! Both charge for each decision, so a policy that decides less often can do better.

pub mod fishery;
pub mod lander;

/// Call before a config is read (the `main` of `field-stps` does), so that this crate is
/// linked into the program and its tasks are registered.
pub fn link() {}
