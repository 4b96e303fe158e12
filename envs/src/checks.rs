//! Checks every task shares.

use gpstps_core::{Action, EnvError};

/// The index of a discrete action in `0..n`, or a [`EnvError::BadAction`] naming `what` the
/// environment takes.
pub fn discrete_action(action: &Action, n: usize, what: &str) -> Result<usize, EnvError> {
    match action {
        Action::Discrete(i) if *i < n => Ok(*i),
        other => Err(EnvError::BadAction {
            action: other.to_string(),
            message: format!("this environment takes {what}"),
        }),
    }
}
