//! Baselines for gpstps (docs/method.md, "Baselines").
//!
//! - [`FixedDuration`] (`type = "fixed"`, settings [`FixedDurationSpec`]): the duration policy
//!   of GPPS, a GP action policy that always holds its action for the same number of ticks.
//! - [`NnActionPolicy`] (`type = "nn_action"`, settings [`NnActionSpec`]) and
//!   [`NnDurationPolicy`] (`type = "nn_duration"`, settings [`NnDurationSpec`]): the paper's
//!   NN-STPS, multilayer perceptrons with three fully connected layers (input -> H -> H ->
//!   output) trained with Adam on the return-weighted log-likelihood of the decisions.
//!
//! A config's table deserialises into the settings (a spec), which build the policy for the
//! task; the policy holds the settings, the task facts it needs and its learned state, and is
//! what a saved agent holds. The NN policies keep their learned weights as plain `f32` vectors
//! (so a saved policy loads and predicts identically) and predict and train with the same burn
//! network (`burn::nn::Linear` layers, CPU backend `flex`, single-threaded). See [`mlp`] for
//! the network, its initialisation, input scaling and training loop.

#![warn(missing_docs)]

pub mod fixed;
#[cfg(feature = "nn")]
pub mod mlp;
#[cfg(feature = "nn")]
pub mod nn_action;
#[cfg(feature = "nn")]
pub mod nn_duration;

pub use fixed::{FixedDuration, FixedDurationSpec};
#[cfg(feature = "nn")]
pub use mlp::{Activation, Init, InputScaling, Mlp, MlpParams, NetState, Scaler};
#[cfg(feature = "nn")]
pub use nn_action::{ActionState, NnActionPolicy, NnActionSpec};
#[cfg(feature = "nn")]
pub use nn_duration::{DurationState, NnDurationPolicy, NnDurationSpec};

/// Does nothing; the binary calls it so that the `typetag` registrations of this crate
/// (`fixed`, and with the `nn` feature `nn_action` and `nn_duration`) are linked in.
pub fn link() {}
