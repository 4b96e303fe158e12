//! The [`Environment`] trait, the [`EnvSpec`] that builds one from a config, and the
//! action and step types they exchange with the engine.
//!
//! An environment is stepped once per *tick*. Self-triggering adds a
//! [`TickContext`] to Gymnasium's `step`: whether this tick opens a new segment
//! (a decision, o_t = 1) and how many ticks the segment has left, this one
//! included. Terminated (a terminal state) and truncated (a time limit) are
//! kept apart, as in Gymnasium, and both may hold at once.

use crate::error::EnvError;
use serde::{Deserialize, Serialize};
use std::fmt;

/// The set of actions an environment accepts, defined by the results format (a results
/// folder's task facts hold it); `gpstps_core::env::ActionSpace` names it too.
pub use gpstps_format::ActionSpace;

/// An action: a discrete choice or a continuous vector.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Action {
    /// Index of one of `n` predetermined strategies.
    Discrete(usize),
    /// A continuous action vector.
    Continuous(Vec<f64>),
}

impl Action {
    /// The action as numbers: the index for discrete actions, the vector otherwise.
    /// Used to feed the action into a duration policy pi_tau(tau | s, a).
    pub fn features(&self) -> Vec<f64> {
        match self {
            Action::Discrete(i) => vec![*i as f64],
            Action::Continuous(v) => v.clone(),
        }
    }

    /// The discrete index, if this is a discrete action.
    pub fn index(&self) -> Option<usize> {
        match self {
            Action::Discrete(i) => Some(*i),
            Action::Continuous(_) => None,
        }
    }

    /// Whether this action belongs to `space` (continuous actions are not bounds-checked:
    /// environments clip, as Gymnasium's do).
    pub fn is_in(&self, space: &ActionSpace) -> bool {
        match (space, self) {
            (ActionSpace::Discrete { n }, Action::Discrete(i)) => i < n,
            (ActionSpace::Continuous { low, .. }, Action::Continuous(v)) => v.len() == low.len(),
            _ => false,
        }
    }
}

impl fmt::Display for Action {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Action::Discrete(i) => write!(f, "{i}"),
            Action::Continuous(v) => write!(f, "{v:?}"),
        }
    }
}

/// What the engine tells the environment at each tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TickContext {
    /// Tick index within the episode, from 0.
    pub tick: usize,
    /// Whether this tick starts a new segment (a decision was just made, o_t = 1).
    pub starts_segment: bool,
    /// Ticks left in the current segment, this one included (tau_t); 1 on its last tick.
    pub remaining: u32,
    /// The duration chosen when the segment started.
    pub segment_duration: u32,
}

/// What one tick of the environment returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The observation after the tick.
    pub observation: Vec<f64>,
    /// The reward of the tick.
    pub reward: f64,
    /// A terminal state was reached.
    pub terminated: bool,
    /// A limit other than a terminal state ended the episode.
    pub truncated: bool,
}

/// A task. One instance runs one episode at a time; the engine builds one per
/// episode from an [`EnvSpec`], so instances are never shared between threads.
pub trait Environment: Send {
    /// Length of the observation vector.
    fn observation_dim(&self) -> usize;
    /// The actions this environment accepts.
    fn action_space(&self) -> ActionSpace;
    /// Start a new episode; all randomness of the episode comes from `seed`.
    fn reset(&mut self, seed: u64) -> Vec<f64>;
    /// [`Environment::reset`] for environments whose reset can fail (one written in Python
    /// raises): the engine calls this one. The default calls `reset`, which cannot fail.
    fn try_reset(&mut self, seed: u64) -> Result<Vec<f64>, EnvError> {
        Ok(self.reset(seed))
    }
    /// Advance one tick with `action`.
    fn step(&mut self, action: &Action, ctx: &TickContext) -> Result<Step, EnvError>;
    /// Set the full internal state (for replaying recorded trajectories, e.g.
    /// `stps rollout --init-state`); call after [`Environment::reset`]. Tasks whose
    /// state cannot be set say so.
    fn set_state(&mut self, state: &[f64]) -> Result<(), EnvError> {
        let _ = state;
        Err(EnvError::Other(
            "this environment cannot set its state".into(),
        ))
    }
    /// The full internal state, as [`Environment::set_state`] takes it, if the task exposes it.
    fn state(&self) -> Option<Vec<f64>> {
        None
    }
    /// The range of observations worth plotting a policy over, if known.
    fn observation_range(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        None
    }
    /// Names of the actions, for figures and reports: one per discrete action, or one
    /// per dimension of a continuous action (default: [`default_action_names`]).
    fn action_names(&self) -> Vec<String> {
        default_action_names(&self.action_space())
    }
}

/// `action 0`, `action 1`, ... for discrete actions; `action` (one dimension) or
/// `action[0]`, `action[1]`, ... for continuous ones.
pub fn default_action_names(space: &ActionSpace) -> Vec<String> {
    match space {
        ActionSpace::Discrete { n } => (0..*n).map(|i| format!("action {i}")).collect(),
        ActionSpace::Continuous { low, .. } if low.len() == 1 => vec!["action".into()],
        ActionSpace::Continuous { low, .. } => {
            (0..low.len()).map(|i| format!("action[{i}]")).collect()
        }
    }
}

/// A serialisable description of an environment: what a config's `[env]` table
/// deserialises into (by its `type` field), and what builds environments.
///
/// Adding a task is one file: a struct with the task's settings that derives
/// `Serialize`/`Deserialize`, an `impl EnvSpec` marked
/// `#[typetag::serde(name = "my-task")]`, and the [`Environment`] itself.
#[typetag::serde(tag = "type")]
pub trait EnvSpec: Send + Sync + fmt::Debug {
    /// Check the settings and build a fresh environment.
    fn make(&self) -> Result<Box<dyn Environment>, EnvError>;
    /// A one-line description, for listings and reports.
    fn describe(&self) -> String;
}

/// The segment a tick runs in, as [`check_segment`] tracks it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct OpenSegment {
    /// The discrete action held during the segment.
    pub action: usize,
    /// The duration chosen when it started.
    pub duration: u32,
    /// `remaining` of the last tick stepped in it.
    pub remaining: u32,
}

/// Check that `ctx` continues the sequence of tick contexts the engine produces and
/// return the segment this tick runs in. A segment starts with
/// `remaining == segment_duration >= 1`, then counts down by one a tick with the same
/// action; a new one starts only after the previous one's last tick (`open` is `None`
/// then: tasks drop it when `remaining` reaches 1). `tick` is used in messages.
///
/// Tasks that read the segment structure (the crane's rewards need the chosen
/// duration) call this at every step, so a caller that drives them wrongly gets an
/// error instead of a silently wrong reward.
pub fn check_segment(
    open: Option<OpenSegment>,
    tick: usize,
    action: usize,
    ctx: &TickContext,
) -> Result<OpenSegment, EnvError> {
    if ctx.starts_segment {
        if let Some(open) = open {
            return Err(EnvError::Other(format!(
                "tick {tick}: a new segment starts while the previous one has {} ticks left",
                open.remaining - 1
            )));
        }
        if ctx.remaining == 0 || ctx.remaining != ctx.segment_duration {
            return Err(EnvError::Other(format!(
                "tick {tick}: a segment must start with remaining == segment_duration >= 1 \
                 (got remaining {}, segment_duration {})",
                ctx.remaining, ctx.segment_duration
            )));
        }
        return Ok(OpenSegment {
            action,
            duration: ctx.segment_duration,
            remaining: ctx.remaining,
        });
    }
    let Some(open) = open else {
        return Err(EnvError::Other(format!(
            "tick {tick}: no segment is running and the context does not start one"
        )));
    };
    if open.action != action {
        return Err(EnvError::Other(format!(
            "tick {tick}: action {action} changed within a segment of action {}",
            open.action
        )));
    }
    if ctx.segment_duration != open.duration || ctx.remaining.checked_add(1) != Some(open.remaining)
    {
        return Err(EnvError::Other(format!(
            "tick {tick}: inconsistent tick context (remaining {}, segment_duration {}) \
             after remaining {} of a segment of {}",
            ctx.remaining, ctx.segment_duration, open.remaining, open.duration
        )));
    }
    Ok(OpenSegment {
        remaining: ctx.remaining,
        ..open
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ctx(
        tick: usize,
        starts_segment: bool,
        remaining: u32,
        segment_duration: u32,
    ) -> TickContext {
        TickContext {
            tick,
            starts_segment,
            remaining,
            segment_duration,
        }
    }

    #[test]
    fn segments_follow_the_engine() {
        let s = check_segment(None, 0, 1, &ctx(0, true, 3, 3)).unwrap();
        let s = check_segment(Some(s), 1, 1, &ctx(1, false, 2, 3)).unwrap();
        let s = check_segment(Some(s), 2, 1, &ctx(2, false, 1, 3)).unwrap();
        assert_eq!(
            s,
            OpenSegment {
                action: 1,
                duration: 3,
                remaining: 1
            }
        );
        // Starting while a segment runs, a changed action, a skipped count, no segment.
        let open = OpenSegment {
            action: 0,
            duration: 3,
            remaining: 2,
        };
        assert!(check_segment(Some(open), 5, 0, &ctx(5, true, 2, 2)).is_err());
        assert!(check_segment(Some(open), 5, 1, &ctx(5, false, 1, 3)).is_err());
        assert!(check_segment(Some(open), 5, 0, &ctx(5, false, 0, 3)).is_err());
        assert!(check_segment(Some(open), 5, 0, &ctx(5, false, u32::MAX, 3)).is_err());
        assert!(check_segment(None, 5, 0, &ctx(5, false, 1, 3)).is_err());
        assert!(check_segment(None, 5, 0, &ctx(5, true, 2, 3)).is_err());
    }
}
