//! `decision_cost`: decisions as a measured cost, around any environment.
//!
//! The reward of every tick that opens a segment (the engine's
//! [`TickContext::starts_segment`], a tick at which the policies were asked) is lowered by
//! `cost`; every other tick, the observation, the flags, the action space, the state and the
//! seed are the inner environment's, unchanged. So an episode's return is the task's return
//! minus `cost` times its decisions, exactly:
//!
//! ```text
//! R_cost = R_task - cost * decisions
//! ```
//!
//! which is how results made under a cost are put back on the task's scale.
//!
//! ```toml
//! [env]
//! type = "decision_cost"
//! cost = 0.5
//! [env.inner]
//! type = "CartPole-v1"
//! ```
//!
//! It composes with the observation wrappers in either order (they do not touch rewards).

use gpstps_core::{Action, ActionSpace, EnvError, EnvSpec, Environment, Step, TickContext};
use serde::{Deserialize, Serialize};

/// A price on decisions: the `[env]` table with `type = "decision_cost"`.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DecisionCostSpec {
    /// Subtracted from the reward of every tick that opens a segment (finite, >= 0).
    pub cost: f64,
    /// The wrapped environment.
    pub inner: Box<dyn EnvSpec>,
}

gpstps_core::register!(Env DecisionCostSpec as "decision_cost": "wrapper: reward minus `cost` at every tick that opens a segment (settings: cost, inner)");

#[typetag::serde(name = "decision_cost")]
impl EnvSpec for DecisionCostSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        if !(self.cost.is_finite() && self.cost >= 0.0) {
            return Err(EnvError::BadConfig {
                field: "cost".into(),
                message: format!("is {}; must be finite and >= 0", self.cost),
            });
        }
        Ok(Box::new(DecisionCost {
            inner: self.inner.make()?,
            cost: self.cost,
        }))
    }

    fn describe(&self) -> String {
        format!(
            "decision cost {} around [{}]",
            self.cost,
            self.inner.describe()
        )
    }
}

/// An environment whose decisions cost `cost` each, built by [`DecisionCostSpec`].
pub struct DecisionCost {
    inner: Box<dyn Environment>,
    cost: f64,
}

impl std::fmt::Debug for DecisionCost {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DecisionCost")
            .field("cost", &self.cost)
            .finish_non_exhaustive()
    }
}

impl DecisionCost {
    /// The price of one decision.
    pub fn cost(&self) -> f64 {
        self.cost
    }
}

impl Environment for DecisionCost {
    fn observation_dim(&self) -> usize {
        self.inner.observation_dim()
    }

    fn action_space(&self) -> ActionSpace {
        self.inner.action_space()
    }

    fn action_names(&self) -> Vec<String> {
        self.inner.action_names()
    }

    fn reset(&mut self, seed: u64) -> Vec<f64> {
        self.inner.reset(seed)
    }

    fn try_reset(&mut self, seed: u64) -> Result<Vec<f64>, EnvError> {
        self.inner.try_reset(seed)
    }

    fn step(&mut self, action: &Action, ctx: &TickContext) -> Result<Step, EnvError> {
        let mut step = self.inner.step(action, ctx)?;
        if ctx.starts_segment {
            step.reward -= self.cost;
        }
        Ok(step)
    }

    fn set_state(&mut self, state: &[f64]) -> Result<(), EnvError> {
        self.inner.set_state(state)
    }

    fn state(&self) -> Option<Vec<f64>> {
        self.inner.state()
    }

    fn observation_range(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        self.inner.observation_range()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cost_is_charged_once_per_decision_and_only_there() {
        let inner: Box<dyn EnvSpec> =
            serde_json::from_value(serde_json::json!({"type": "CartPole-v1"})).unwrap();
        let spec = DecisionCostSpec { cost: 0.25, inner };
        let mut env = spec.make().unwrap();
        let mut plain = spec.inner.make().unwrap();
        // Segments of 3 ticks: rewards differ by exactly the cost on their first ticks.
        env.reset(5);
        plain.reset(5);
        let action = Action::Discrete(1);
        for tick in 0..9usize {
            let ctx = TickContext {
                tick,
                starts_segment: tick % 3 == 0,
                remaining: 3 - (tick % 3) as u32,
                segment_duration: 3,
            };
            let a = env.step(&action, &ctx).unwrap();
            let b = plain.step(&action, &ctx).unwrap();
            assert_eq!(a.observation, b.observation);
            let expected = if ctx.starts_segment {
                b.reward - 0.25
            } else {
                b.reward
            };
            assert_eq!(a.reward, expected);
        }
    }
}
