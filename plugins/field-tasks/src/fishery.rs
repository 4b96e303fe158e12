//! `fishery`: set a fishery's fishing effort (closed, light or heavy) from stock surveys
//! that come at random ticks and are noisy, to catch as much as possible over the horizon
//! without collapsing the stock.
//!
//! The stock `B` is a fraction of the carrying capacity. Each tick the effort `e` of the
//! chosen strategy takes the catch `e B` (the tick's reward), the rest grows logistically
//! and a lognormal shock multiplies it:
//!
//! ```text
//! B' = (B - e B) + r (B - e B) (1 - (B - e B))      then B' <- min(B' exp(s z - s^2 / 2), cap)
//! ```
//!
//! with `z` standard normal. A stock below `collapse` ends the episode (terminated: nothing
//! more to catch). Changing the regulation (every decision, the first tick of a segment)
//! costs `decision_cost`. Without shocks a constant effort `e` settles the stock at
//! `B* = (1 + r - 1 / (1 - e)) / (r (1 - e))` (0.70 for the default light effort, catching
//! 0.070 a tick) or collapses it where that is not positive (the default heavy effort). The
//! best steady catch, 0.075 a tick at `e` about 0.13, lies between the two efforts; a stock
//! far from `B*` is best rebuilt (closed) or fished down (heavy), and so is the stock left at
//! the end of the horizon.
//!
//! **What the agent sees** is `[index, elapsed]`: `index` is the latest survey's estimate,
//! `B exp(s_o z - s_o^2 / 2)`, taken at the start and after each tick with probability
//! `survey_probability` (otherwise the previous estimate stays, and nothing says how old it
//! is); `elapsed = tick / max_ticks` is the share of the horizon gone, as a manager knows
//! the calendar. The start stock is uniform in `[start_low, start_high]`.
//!
//! **Noise stream.** A `StpsRng` seeded by `reset`: one uniform for the start stock and one
//! standard normal for the first survey, then per tick one standard normal for the shock,
//! one uniform for whether a survey comes and one standard normal if it does.

use gpstps::prelude::*;
use gpstps::rand_distr::{Distribution, StandardNormal};

/// Settings of the task (every field has a default).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(crate = "gpstps::serde", deny_unknown_fields, default)]
pub struct FisherySpec {
    /// Logistic growth rate `r` per tick.
    pub growth_rate: f64,
    /// Share of the stock caught per tick under light effort.
    pub light_effort: f64,
    /// Share of the stock caught per tick under heavy effort.
    pub heavy_effort: f64,
    /// Standard deviation `s` of the log of the stock's shock per tick.
    pub shock_std: f64,
    /// Standard deviation `s_o` of the log of a survey's error.
    pub survey_std: f64,
    /// Chance that a survey comes after a tick.
    pub survey_probability: f64,
    /// A stock below this has collapsed and ends the episode.
    pub collapse: f64,
    /// The stock never exceeds this (a share of the carrying capacity).
    pub cap: f64,
    /// Lowest start stock.
    pub start_low: f64,
    /// Highest start stock.
    pub start_high: f64,
    /// Cost of each decision (a change of regulation).
    pub decision_cost: f64,
    /// Ticks per episode.
    pub max_ticks: usize,
}

impl Default for FisherySpec {
    fn default() -> Self {
        FisherySpec {
            growth_rate: 0.3,
            light_effort: 0.1,
            heavy_effort: 0.3,
            shock_std: 0.1,
            survey_std: 0.3,
            survey_probability: 0.2,
            collapse: 0.05,
            cap: 1.5,
            start_low: 0.2,
            start_high: 1.0,
            decision_cost: 0.01,
            max_ticks: 100,
        }
    }
}

impl FisherySpec {
    /// The effort of strategy `index` (0 closed, 1 light, 2 heavy).
    pub fn effort(&self, index: usize) -> Option<f64> {
        match index {
            0 => Some(0.0),
            1 => Some(self.light_effort),
            2 => Some(self.heavy_effort),
            _ => None,
        }
    }

    /// The stock after a tick of `effort` from `stock`, before the shock: what is left after
    /// the catch, grown logistically.
    pub fn grown(&self, stock: f64, effort: f64) -> f64 {
        let left = stock - effort * stock;
        left + self.growth_rate * left * (1.0 - left)
    }
}

/// One episode's fishery.
pub struct Fishery {
    spec: FisherySpec,
    stock: f64,
    index: f64,
    rng: StpsRng,
    ended: bool,
}

impl Fishery {
    fn standard_normal(&mut self) -> f64 {
        StandardNormal.sample(&mut self.rng)
    }

    fn survey(&mut self) {
        let s = self.spec.survey_std;
        self.index = self.stock * (s * self.standard_normal() - 0.5 * s * s).exp();
    }

    fn observation(&self, tick: usize) -> Vec<f64> {
        vec![self.index, tick as f64 / self.spec.max_ticks as f64]
    }
}

impl Environment for Fishery {
    fn observation_dim(&self) -> usize {
        2
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete { n: 3 }
    }

    fn action_names(&self) -> Vec<String> {
        vec!["closed".into(), "light".into(), "heavy".into()]
    }

    fn reset(&mut self, seed: u64) -> Vec<f64> {
        self.rng = stream_rng(seed, &[]);
        let u: f64 = self.rng.random();
        self.stock = self.spec.start_low + u * (self.spec.start_high - self.spec.start_low);
        self.ended = false;
        self.survey();
        self.observation(0)
    }

    fn step(&mut self, action: &Action, ctx: &TickContext) -> Result<Step, EnvError> {
        if self.ended {
            return Err(EnvError::Other("the episode has ended; reset first".into()));
        }
        let Some(effort) = action.index().and_then(|i| self.spec.effort(i)) else {
            return Err(EnvError::BadAction {
                action: action.to_string(),
                message: "fishery has actions 0 (closed), 1 (light) and 2 (heavy)".into(),
            });
        };
        let catch = effort * self.stock;
        let s = self.spec.shock_std;
        let shock = (s * self.standard_normal() - 0.5 * s * s).exp();
        self.stock = (self.spec.grown(self.stock, effort) * shock).min(self.spec.cap);
        let surveyed: f64 = self.rng.random();
        if surveyed < self.spec.survey_probability {
            self.survey();
        }
        let decision = if ctx.starts_segment {
            self.spec.decision_cost
        } else {
            0.0
        };
        let terminated = self.stock < self.spec.collapse;
        let next = ctx.tick.saturating_add(1);
        let truncated = !terminated && next >= self.spec.max_ticks;
        self.ended = terminated || truncated;
        Ok(Step {
            observation: self.observation(next.min(self.spec.max_ticks)),
            reward: catch - decision,
            terminated,
            truncated,
        })
    }

    fn set_state(&mut self, state: &[f64]) -> Result<(), EnvError> {
        match state {
            [stock, index] if (0.0..=self.spec.cap).contains(stock) && index.is_finite() => {
                self.stock = *stock;
                self.index = *index;
                Ok(())
            }
            _ => Err(EnvError::Other(format!(
                "fishery's state is [stock, index] with stock in [0, {}], got {state:?}",
                self.spec.cap
            ))),
        }
    }

    fn state(&self) -> Option<Vec<f64>> {
        Some(vec![self.stock, self.index])
    }

    fn observation_range(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        Some((vec![0.0, 0.0], vec![self.spec.cap, 1.0]))
    }
}

gpstps::register!(Env FisherySpec as "fishery":
    "a fishery's effort (closed, light, heavy) set from noisy stock surveys at random ticks; catch every tick, a collapse ends it";
    example = FisherySpec::default());

#[typetag::serde(name = "fishery")]
impl EnvSpec for FisherySpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        let bad = |field: &str, message: String| EnvError::BadConfig {
            field: field.into(),
            message,
        };
        for (field, v) in [("growth_rate", self.growth_rate), ("cap", self.cap)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(field, format!("must be a positive number, got {v}")));
            }
        }
        for (field, v) in [
            ("light_effort", self.light_effort),
            ("heavy_effort", self.heavy_effort),
            ("survey_probability", self.survey_probability),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(bad(field, format!("must be in [0, 1], got {v}")));
            }
        }
        for (field, v) in [
            ("shock_std", self.shock_std),
            ("survey_std", self.survey_std),
            ("collapse", self.collapse),
            ("decision_cost", self.decision_cost),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(
                    field,
                    format!("must be a non-negative number, got {v}"),
                ));
            }
        }
        if !(self.collapse <= self.start_low
            && self.start_low <= self.start_high
            && self.start_high <= self.cap)
        {
            return Err(bad(
                "start_low",
                format!(
                    "needs collapse <= start_low <= start_high <= cap, got {} <= {} <= {} <= {}",
                    self.collapse, self.start_low, self.start_high, self.cap
                ),
            ));
        }
        if self.max_ticks == 0 {
            return Err(bad("max_ticks", "must be at least 1".into()));
        }
        Ok(Box::new(Fishery {
            spec: self.clone(),
            stock: self.start_low,
            index: self.start_low,
            rng: stream_rng(0, &[]),
            ended: false,
        }))
    }

    fn describe(&self) -> String {
        format!(
            "fishery, growth {}, efforts {} and {}, surveys with chance {} and log error {}, decision cost {}",
            self.growth_rate,
            self.light_effort,
            self.heavy_effort,
            self.survey_probability,
            self.survey_std,
            self.decision_cost
        )
    }
}
