//! Public checkers for environments and policies, in the spirit of Gymnasium's `check_env`:
//! [`check_env`] for an [`EnvSpec`](crate::EnvSpec) and the environments it builds,
//! [`check_policies`] (or [`check_action_policy`], [`check_duration_policy`]) for the
//! settings of policies, the policies they build and the policies' saved forms, against a
//! task.
//!
//! Each returns a [`CheckReport`]: every check it made, by name, passed or failed with a
//! detail message. The checkers know no concrete task or policy; what a task promises beyond
//! the traits (a random start, observation bounds, a Markov state) is said in the options.
//! A panic inside the checked implementation is caught (`std::panic::catch_unwind`) and
//! reported as a failure of the check it happened in; the panic message is still printed by
//! the panic hook.

mod action;
mod agent;
mod duration;
mod env;
mod policy;
mod report;

pub use action::check_action_policy;
pub use agent::check_policies;
pub use duration::check_duration_policy;
pub use env::{check_env, EnvCheckOptions, ObservationLimit, StartKind, ENV_CHECKS};
pub use policy::{synthetic_decisions, PolicyCheckOptions};
pub use report::{Check, CheckReport};

/// The report of [`check_env`].
pub type EnvCheckReport = CheckReport;
/// The report of [`check_policies`], [`check_action_policy`] and [`check_duration_policy`].
pub type PolicyCheckReport = CheckReport;

use crate::env::{Action, ActionSpace};
use crate::rng::StpsRng;
use rand::RngExt;

/// An action drawn uniformly from `space`.
fn sample_action(space: &ActionSpace, rng: &mut StpsRng) -> Action {
    match space {
        ActionSpace::Discrete { n } => Action::Discrete(rng.random_range(0..(*n).max(1))),
        ActionSpace::Continuous { low, high } => Action::Continuous(
            low.iter()
                .zip(high)
                .map(|(&l, &h)| if l < h { rng.random_range(l..h) } else { l })
                .collect(),
        ),
    }
}
