//! The waste-crane garbage-grasping-scattering simulation (paper, "Simulation"; docs/tasks.md).
//!
//! # The task
//!
//! The observation is `[s]`, `s >= 0` the weight of garbage in the bucket. An episode
//! starts with `s = 0` and elapsed time `u = 0` s. There are two actions
//! ([`ActionSpace::Discrete`] with `n = 2`): [`GRASP`] (0) and [`SCATTER`] (1).
//!
//! * A **grasp** segment of `tau` ticks costs [`CraneSpec::grasp_seconds`] (10 s) a tick.
//!   When it ends, `s <- s + max(0, G(tau) + eps)`, `eps ~ N(0, noise_variance)` with
//!   `noise_variance = 0.7` (a variance, not a standard deviation). `G` is the paper's table:
//!   setting 1 (soft) `G(tau) = 3`; setting 2 (hard) `G(1) = 2`, `G(2) = 3`, `G(tau >= 3) = 5`.
//! * A **scatter** segment of `tau` ticks costs [`CraneSpec::scatter_seconds`] (5 s) a tick,
//!   releases up to 1 unit a tick (`s` never goes below 0) and earns
//!   `r_a = min(s0, tau) - alpha * |s0 - tau|`, `s0` the weight at its start, `alpha = 1.5`.
//!   The release rate of 1 unit a tick is fixed: `r_a` compares a weight with a tick count.
//! * The episode **terminates** at the end of a scatter segment that leaves the bucket empty
//!   (including one that started empty). It is **truncated** after
//!   [`CraneSpec::max_ticks`] (60) ticks.
//! * The return is `R = r_tau * sum(r_a)` over the scatter segments, with
//!   `r_tau = exp(-beta * (u - u_min)^2)`, `beta = 0.004`, `u_min = 30` s, `u` the total
//!   seconds of the episode (grasping and scattering). The whole of `R` is paid as the reward
//!   of the episode's last tick (terminal or truncation tick); every other tick pays 0.
//!
//! # Choices where the paper is silent
//!
//! * **When the grasped weight arrives.** On the segment's last tick (`remaining == 1`): the
//!   observation returned by that tick already shows the new weight, since the next decision
//!   reads it.
//! * **Segments cut by truncation.** A segment still running at the tick limit is closed as if
//!   its duration had been the number of ticks it actually ran, `n`: a cut grasp adds
//!   `max(0, G(n) + eps)`, a cut scatter earns `min(s0, n) - alpha * |s0 - n|`. `u` counts the
//!   seconds of the ticks run. (With the paper's constants `u >= 300` s at 60 ticks, so
//!   `r_tau < 1e-120` and the rule has no numerical effect on `R`; it matters only if
//!   `max_ticks` or `beta` are changed.)
//! * **Terminated vs truncated.** A scatter segment ending naturally (`remaining == 1`) with
//!   an empty bucket terminates the episode, even on the last allowed tick; then
//!   `terminated = true` and `truncated = false`. The tick limit sets `truncated = true` (and
//!   `terminated = false`) only when it cuts the episode short of a terminal state, also when
//!   it cuts a scatter that has already emptied the bucket.
//! * **Tick contexts are checked.** The engine's [`TickContext`]s must be consistent: a segment
//!   starts with `remaining == segment_duration >= 1`, continues with `remaining` counting down
//!   by one and the same action, and a new one starts only after `remaining == 1`. Anything
//!   else is an [`EnvError::Other`]; an action other than `Discrete(0 | 1)` is an
//!   [`EnvError::BadAction`]. The environment counts ticks itself (`ctx.tick` is not used).
//! * **Noise stream.** One standard-normal draw per completed grasp, scaled by
//!   `sqrt(noise_variance)` (drawn even when the variance is 0), from a `StpsRng` (ChaCha12) seeded by
//!   [`Environment::reset`]'s seed: the same seed and actions give the same episode.
//! * **Grasp gains.** `setting = 1 | 2` picks the paper's table; an explicit
//!   `grasp_gain = [G(1), G(2), ...]` overrides it, its last entry holding for longer grasps.
//!
//! # Config
//!
//! ```toml
//! [env]
//! type = "crane"
//! setting = 2          # 1 (soft) or 2 (hard); the only field most configs need
//! # grasp_gain = [2.0, 3.0, 5.0]   # overrides `setting`
//! # noise_variance = 0.7, alpha = 1.5, beta = 0.004, u_min = 30.0,
//! # grasp_seconds = 10.0, scatter_seconds = 5.0, max_ticks = 60
//! ```

use gpstps_core::env::{check_segment, OpenSegment};
use gpstps_core::StpsRng;
use gpstps_core::{Action, ActionSpace, EnvError, EnvSpec, Environment, Step, TickContext};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Index of the grasping strategy.
pub const GRASP: usize = 0;
/// Index of the scattering strategy.
pub const SCATTER: usize = 1;
/// Upper end of [`Environment::observation_range`]: the weights worth plotting a policy over.
pub const PLOT_MAX_WEIGHT: f64 = 8.0;

/// The paper's grasp-gain table of setting 1 (soft garbage): `G(tau) = 3` for all `tau`.
pub const SETTING_1_GAIN: [f64; 1] = [3.0];
/// The paper's grasp-gain table of setting 2 (hard garbage): `G(1) = 2`, `G(2) = 3`,
/// `G(tau >= 3) = 5`.
pub const SETTING_2_GAIN: [f64; 3] = [2.0, 3.0, 5.0];

fn default_setting() -> u32 {
    1
}
fn default_noise_variance() -> f64 {
    0.7
}
fn default_alpha() -> f64 {
    1.5
}
fn default_beta() -> f64 {
    0.004
}
fn default_u_min() -> f64 {
    30.0
}
fn default_grasp_seconds() -> f64 {
    10.0
}
fn default_scatter_seconds() -> f64 {
    5.0
}
fn default_max_ticks() -> usize {
    60
}

/// Settings of the crane simulation: the `[env]` table with `type = "crane"`.
///
/// Every field has a serde default equal to the paper's value, so `type = "crane"` with
/// `setting = 1` or `2` reproduces the paper. See the [module docs](self) for the dynamics.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CraneSpec {
    /// The paper's garbage setting: 1 (soft, [`SETTING_1_GAIN`]) or 2 (hard,
    /// [`SETTING_2_GAIN`]). Ignored when [`grasp_gain`](Self::grasp_gain) is given.
    #[serde(default = "default_setting")]
    pub setting: u32,
    /// An explicit grasp-gain table `[G(1), G(2), ...]` (finite, `>= 0`, non-empty); its last
    /// entry holds for all longer grasps. Overrides [`setting`](Self::setting).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grasp_gain: Option<Vec<f64>>,
    /// Variance of the grasp noise `eps` (paper: 0.7).
    #[serde(default = "default_noise_variance")]
    pub noise_variance: f64,
    /// Weight of the mismatch penalty in `r_a` (paper: `alpha_sim = 1.5`).
    #[serde(default = "default_alpha")]
    pub alpha: f64,
    /// Width parameter of the time reward `r_tau` (paper: `beta_sim = 0.004`).
    #[serde(default = "default_beta")]
    pub beta: f64,
    /// The ideal episode time in seconds (paper: `u_min = 30`).
    #[serde(default = "default_u_min")]
    pub u_min: f64,
    /// Seconds one tick of grasping takes (paper: 10).
    #[serde(default = "default_grasp_seconds")]
    pub grasp_seconds: f64,
    /// Seconds one tick of scattering takes (paper: 5).
    #[serde(default = "default_scatter_seconds")]
    pub scatter_seconds: f64,
    /// Ticks after which the episode is truncated (default 60; the paper sets no limit).
    #[serde(default = "default_max_ticks")]
    pub max_ticks: usize,
}

impl Default for CraneSpec {
    /// The paper's setting 1.
    fn default() -> Self {
        Self::setting(1)
    }
}

impl CraneSpec {
    /// The paper's constants with garbage setting `setting` (1 or 2; checked by
    /// [`EnvSpec::make`]).
    pub fn setting(setting: u32) -> Self {
        Self {
            setting,
            grasp_gain: None,
            noise_variance: default_noise_variance(),
            alpha: default_alpha(),
            beta: default_beta(),
            u_min: default_u_min(),
            grasp_seconds: default_grasp_seconds(),
            scatter_seconds: default_scatter_seconds(),
            max_ticks: default_max_ticks(),
        }
    }

    /// Check the settings and build the environment itself (what [`EnvSpec::make`] boxes).
    pub fn build(&self) -> Result<Crane, EnvError> {
        let gain: Vec<f64> = match &self.grasp_gain {
            Some(table) => {
                if table.is_empty() {
                    return Err(bad("grasp_gain", "must have at least one entry".into()));
                }
                if let Some((i, g)) = table
                    .iter()
                    .enumerate()
                    .find(|(_, g)| !(g.is_finite() && **g >= 0.0))
                {
                    return Err(bad(
                        "grasp_gain",
                        format!("entry {i} is {g}; entries must be finite and >= 0"),
                    ));
                }
                table.clone()
            }
            None => match self.setting {
                1 => SETTING_1_GAIN.to_vec(),
                2 => SETTING_2_GAIN.to_vec(),
                other => {
                    return Err(bad(
                        "setting",
                        format!("is {other}; must be 1 (soft) or 2 (hard), or give grasp_gain"),
                    ))
                }
            },
        };
        non_negative("noise_variance", self.noise_variance)?;
        non_negative("alpha", self.alpha)?;
        non_negative("beta", self.beta)?;
        if !self.u_min.is_finite() {
            return Err(bad("u_min", format!("is {}; must be finite", self.u_min)));
        }
        non_negative("grasp_seconds", self.grasp_seconds)?;
        non_negative("scatter_seconds", self.scatter_seconds)?;
        if self.max_ticks == 0 {
            return Err(bad("max_ticks", "must be at least 1".into()));
        }
        Ok(Crane {
            gain,
            noise_sd: self.noise_variance.sqrt(),
            alpha: self.alpha,
            beta: self.beta,
            u_min: self.u_min,
            grasp_seconds: self.grasp_seconds,
            scatter_seconds: self.scatter_seconds,
            max_ticks: self.max_ticks,
            rng: StpsRng::seed_from_u64(0),
            weight: 0.0,
            seconds: 0.0,
            action_reward_sum: 0.0,
            ticks: 0,
            segment: None,
            done: false,
        })
    }
}

fn bad(field: &str, message: String) -> EnvError {
    EnvError::BadConfig {
        field: field.to_string(),
        message,
    }
}

fn non_negative(field: &str, value: f64) -> Result<(), EnvError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(bad(field, format!("is {value}; must be finite and >= 0")))
    }
}

gpstps_core::register!(Env CraneSpec as "crane": "the paper's waste-crane simulation: grasp or scatter garbage of unobserved hardness, observed through its weight (settings 1 and 2)"; example = CraneSpec::default());

#[typetag::serde(name = "crane")]
impl EnvSpec for CraneSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        Ok(Box::new(self.build()?))
    }

    fn describe(&self) -> String {
        let gain = match &self.grasp_gain {
            Some(table) => format!("grasp_gain {table:?}"),
            None => format!("setting {}", self.setting),
        };
        format!(
            "waste crane, {gain}, noise variance {}, alpha {}, beta {}, u_min {} s, \
             grasp {} s/tick, scatter {} s/tick, {} ticks max",
            self.noise_variance,
            self.alpha,
            self.beta,
            self.u_min,
            self.grasp_seconds,
            self.scatter_seconds,
            self.max_ticks
        )
    }
}

/// The segment in progress.
#[derive(Clone, Copy, Debug)]
struct Segment {
    /// [`GRASP`] or [`SCATTER`].
    action: usize,
    /// Weight at the segment's start.
    start_weight: f64,
    /// Duration chosen at the start.
    duration: u32,
    /// `remaining` of the last tick stepped.
    remaining: u32,
    /// Ticks run so far.
    ticks_run: u32,
}

/// The crane simulation, built by [`CraneSpec`]. See the [module docs](self).
#[derive(Debug)]
pub struct Crane {
    gain: Vec<f64>,
    noise_sd: f64,
    alpha: f64,
    beta: f64,
    u_min: f64,
    grasp_seconds: f64,
    scatter_seconds: f64,
    max_ticks: usize,
    rng: StpsRng,
    weight: f64,
    seconds: f64,
    action_reward_sum: f64,
    ticks: usize,
    segment: Option<Segment>,
    done: bool,
}

impl Crane {
    /// The weight `s` in the bucket now.
    pub fn weight(&self) -> f64 {
        self.weight
    }

    /// The seconds `u` elapsed in the episode so far.
    pub fn elapsed_seconds(&self) -> f64 {
        self.seconds
    }

    /// The sum of the action rewards `r_a` of the scatter segments closed so far.
    pub fn action_reward_sum(&self) -> f64 {
        self.action_reward_sum
    }

    /// Ticks stepped in the episode so far.
    pub fn ticks(&self) -> usize {
        self.ticks
    }

    /// The mean grasp gain `G(tau)` (the table's last entry for longer grasps; `G(0) = G(1)`).
    pub fn grasp_gain(&self, tau: u32) -> f64 {
        let i = (tau.max(1) as usize - 1).min(self.gain.len() - 1);
        self.gain[i]
    }

    /// The action reward of a scatter segment of `tau` ticks started at weight `s0`:
    /// `min(s0, tau) - alpha * |s0 - tau|`.
    pub fn action_reward(&self, s0: f64, tau: u32) -> f64 {
        let tau = f64::from(tau);
        s0.min(tau) - self.alpha * (s0 - tau).abs()
    }

    /// The time reward `exp(-beta * (u - u_min)^2)` of an episode lasting `u` seconds.
    pub fn time_reward(&self, u: f64) -> f64 {
        (-self.beta * (u - self.u_min).powi(2)).exp()
    }

    /// Open or continue the segment for this tick, checking the context.
    fn enter_segment(&mut self, action: usize, ctx: &TickContext) -> Result<Segment, EnvError> {
        let open = self.segment.map(|s| OpenSegment {
            action: s.action,
            duration: s.duration,
            remaining: s.remaining,
        });
        let checked = check_segment(open, self.ticks, action, ctx)?;
        Ok(match self.segment {
            Some(segment) if !ctx.starts_segment => Segment {
                remaining: checked.remaining,
                ..segment
            },
            _ => Segment {
                action,
                start_weight: self.weight,
                duration: checked.duration,
                remaining: checked.remaining,
                ticks_run: 0,
            },
        })
    }
}

impl Environment for Crane {
    fn action_names(&self) -> Vec<String> {
        ["grasp", "scatter"].map(String::from).to_vec()
    }

    fn observation_dim(&self) -> usize {
        1
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete { n: 2 }
    }

    fn reset(&mut self, seed: u64) -> Vec<f64> {
        self.rng = StpsRng::seed_from_u64(seed);
        self.weight = 0.0;
        self.seconds = 0.0;
        self.action_reward_sum = 0.0;
        self.ticks = 0;
        self.segment = None;
        self.done = false;
        vec![self.weight]
    }

    fn step(&mut self, action: &Action, ctx: &TickContext) -> Result<Step, EnvError> {
        if self.done {
            return Err(EnvError::Other(
                "step called after the episode ended; call reset first".into(),
            ));
        }
        let action = crate::checks::discrete_action(
            action,
            2,
            "Discrete(0) (grasp) or Discrete(1) (scatter)",
        )?;
        let mut segment = self.enter_segment(action, ctx)?;
        segment.ticks_run += 1;
        self.ticks += 1;
        if action == GRASP {
            self.seconds += self.grasp_seconds;
        } else {
            self.seconds += self.scatter_seconds;
            self.weight = (self.weight - 1.0).max(0.0);
        }
        let completes = ctx.remaining == 1;
        let at_limit = self.ticks >= self.max_ticks;
        let mut terminated = false;
        if completes || at_limit {
            // Close the segment with the ticks it actually ran (== its duration unless cut).
            let n = segment.ticks_run;
            if action == GRASP {
                let z: f64 = StandardNormal.sample(&mut self.rng);
                let grasped = (self.grasp_gain(n) + self.noise_sd * z).max(0.0);
                self.weight += grasped;
            } else {
                self.action_reward_sum += self.action_reward(segment.start_weight, n);
                terminated = completes && self.weight <= 0.0;
            }
            self.segment = None;
        } else {
            self.segment = Some(segment);
        }
        let truncated = at_limit && !terminated;
        let reward = if terminated || truncated {
            self.done = true;
            self.time_reward(self.seconds) * self.action_reward_sum
        } else {
            0.0
        };
        Ok(Step {
            observation: vec![self.weight],
            reward,
            terminated,
            truncated,
        })
    }

    fn observation_range(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        Some((vec![0.0], vec![PLOT_MAX_WEIGHT]))
    }

    /// The state between segments: `[weight, elapsed seconds, sum of r_a so far, ticks run]`
    /// (the last three may be left out: they then start at 0). Only between segments:
    /// a segment in progress is dropped.
    fn set_state(&mut self, state: &[f64]) -> Result<(), EnvError> {
        let bad = |message: &str| EnvError::BadConfig {
            field: "state".into(),
            message: message.into(),
        };
        if state.is_empty() || state.len() > 4 {
            return Err(bad(
                "expected 1 to 4 numbers: weight, elapsed seconds, sum of r_a, ticks",
            ));
        }
        if !state.iter().all(|v| v.is_finite()) || state[0] < 0.0 {
            return Err(bad("the weight must be >= 0 and every value finite"));
        }
        let ticks = state.get(3).copied().unwrap_or(0.0);
        if ticks < 0.0 || ticks.fract() != 0.0 || ticks as usize >= self.max_ticks {
            return Err(bad("ticks must be a whole number below max_ticks"));
        }
        self.weight = state[0];
        self.seconds = state.get(1).copied().unwrap_or(0.0);
        self.action_reward_sum = state.get(2).copied().unwrap_or(0.0);
        self.ticks = ticks as usize;
        self.segment = None;
        self.done = false;
        Ok(())
    }

    fn state(&self) -> Option<Vec<f64>> {
        Some(vec![
            self.weight,
            self.seconds,
            self.action_reward_sum,
            self.ticks as f64,
        ])
    }
}
