//! A simulated crane bucket for the paper's robot experiment (paper, "Robot Experiment";
//! docs/tasks.md, "The crane bucket"): `type = "crane-bucket"`.
//!
//! There is no robot here. The bucket's weight sensor is the only observation, and two kinds
//! of mock garbage (`garbage = "paper" | "magnet"`) differ in how they are grasped and how
//! they fall while scattering.
//!
//! # The task
//!
//! The observation is `[m]`, `m >= 0` the weight in the bucket in **kilograms**. An episode
//! starts empty at `u = 0` s. Actions ([`ActionSpace::Discrete`], `n = 2`): [`GRASP`] (0) and
//! [`SCATTER`] (1), as in the [crane](crate::crane).
//!
//! * **Grasp.** A grasp segment of `tau` ticks costs [`BucketSpec::grasp_seconds`] (10 s) a
//!   tick. When it ends, `m <- m + max(0, G(tau) * (1 + grasp_noise_sd * z))`, `z ~ N(0, 1)`,
//!   with `G(tau) = max(0, grasp_gain[tau] - grasp_leak * (tau - 1))` (`grasp_gain[tau]` the
//!   table entry of `tau` ticks, its last entry holding for longer grasps).
//!   - *paper*: `grasp_gain = [0.25, 0.26, 0.265, 0.27]` kg, `grasp_leak = 0.015` kg a tick,
//!     `grasp_noise_sd = 0.1`: almost all of the load comes in the first tick, and holding the
//!     closed bucket longer lets shredded paper leak through the gaps between the claws, so
//!     `G = 0.25, 0.245, 0.235, 0.225, ...`: **short grasps suffice**.
//!
//!   A grasp starts by opening the bucket, so **whatever it still holds drops back into the
//!   pit** at the segment's first tick (`m <- 0`, not counted as scattered): loads do not
//!   add up over repeated grasps, and re-grasping during scattering throws the rest away.
//!   - *magnet*: `grasp_gain = [0.08, 0.17, 0.25, 0.30]` kg, `grasp_leak = 0`,
//!     `grasp_noise_sd = 0.15`: the aggregated capsules fall off a partly closed bucket, so the
//!     load grows with the grasp duration up to 4 ticks: **longer grasps gain more**.
//! * **Scatter.** A scatter segment of `tau` ticks costs [`BucketSpec::scatter_seconds`] (5 s)
//!   a tick. Every scatter tick releases some garbage, relative to the *load* `L`, the weight
//!   at the start of the current run of scatter ticks (a run starts at a scatter tick that
//!   follows a grasp tick or opens the episode):
//!   - *paper* falls **gradually**: `fall = L * fall_fraction * max(0, 1 + fall_noise_sd * z)`
//!     with `fall_fraction = 0.25`, `fall_noise_sd = 0.3` (about four ticks to empty).
//!   - *magnet* falls **in clumps**: with probability `clump_probability = 0.6` a clump of
//!     `L * f`, `f ~ U(clump_min, clump_max) = U(0.2, 0.5)` falls, otherwise nothing; a rest
//!     smaller than the smallest clump (`clump_min * L`) is pulled out with the clump.
//!
//!   Then `m <- max(0, m - fall)`, and a rest below `empty_threshold` (5 g, the sensor's
//!   resolution) falls too: `m <- 0`.
//! * **Termination.** The episode terminates at the end of a scatter segment that leaves the
//!   bucket empty (also one that started empty); it is truncated after
//!   [`BucketSpec::max_ticks`] (40) ticks.
//! * **Return.** Let `m_1..m_K` be the weights after each of the episode's `K` scatter ticks,
//!   `W` the weight at the start of its first scatter tick (the *grasped weight*) and
//!   `m_I,k = W (1 - k / K)` the ideal linear decrease from `W` to 0 over the `K` ticks.
//!   `R = r_tau * r_a`, `r_a = w_max * exp(-gamma * RMS(m - m_I))` with `w_max = W` (in kg),
//!   `r_tau = exp(-beta (u - u_min)^2)`, `gamma = 7`, `beta = 2.5e-4`, `u_min = 30` s, `u`
//!   the episode's seconds. An episode without a scatter tick earns 0. `R` is paid as the
//!   reward of the episode's last tick (terminal or truncation tick), 0 before.
//!
//! # Modelling choices (the paper is silent)
//!
//! * **Units.** Kilograms: with `gamma = 7` an RMS error of a few tens of grams costs a
//!   factor `exp(-7 * 0.03) ~ 0.8`, so evenness matters without swamping the load. (In grams
//!   every `r_a` would be ~0.)
//! * **`w_max` is the grasped weight `W`**, not a constant: with a constant the best episode
//!   would grasp nothing (RMS 0); with `W` the task is the paper's "scatter a lot of garbage in
//!   a shorter time evenly". Grasping again after scattering started adds to the bucket but
//!   not to `W`; the ideal line still runs from `W`, so such refills are penalised by the RMS.
//! * **Why the optimal grasp differs.** For paper the load does not grow beyond one tick while
//!   each extra tick costs 10 s of `r_tau`; for magnet the load grows by 50 %, 20 % from
//!   2 to 3 and 3 to 4 ticks, more than `r_tau` and the (load-proportional) RMS take back. A
//!   Monte-Carlo check of "grasp `g` ticks at 0, scatter 1 tick otherwise" (see
//!   `examples/bucket_table.rs` and the tests) puts the best `g` at 1 for paper and at 3-4
//!   for magnet.
//! * **Re-grasping empties the bucket first.** Without this, several one-tick grasps would
//!   pile up loads of any size (there is no capacity), beating one long grasp for either
//!   garbage; a real clamshell bucket must open, and drop its content, to grasp.
//! * **Magnet rests go with their clump.** Capsules attract each other, so no few-gram rest
//!   stays behind after a clump; paper, which dribbles, can leave small rests (down to
//!   `empty_threshold`).
//! * **When weights arrive.** A grasped load arrives on the grasp segment's last tick (the
//!   observation of that tick shows it); garbage falls on every scatter tick.
//! * **Segments cut by truncation** close with the ticks they ran (`G(n)` for a cut grasp);
//!   the return of a truncated episode uses the scatter ticks run so far (a non-empty last
//!   weight is penalised by the RMS, `u` counts the ticks run).
//! * **Terminated vs truncated, tick contexts, bad actions:** exactly as in the
//!   [crane](crate::crane): contexts are checked, `terminated` wins on the last allowed tick.
//! * **Noise stream.** A `StpsRng` (ChaCha12) seeded by [`Environment::reset`]: one standard normal per
//!   completed grasp, one standard normal per paper scatter tick, two uniforms per magnet
//!   scatter tick (clump or not, then its size), drawn even when a noise parameter is 0, so
//!   the same seed and actions give the same episode.
//! * **Noise off.** `grasp_noise_sd = 0`, `fall_noise_sd = 0`, `clump_probability = 1` and
//!   `clump_min = clump_max` make every episode deterministic.
//! * **Kind-specific fields.** `fall_fraction`, `fall_noise_sd` only for paper;
//!   `clump_probability`, `clump_min`, `clump_max` only for magnet; giving one for the other
//!   kind is a [`EnvError::BadConfig`] naming it. `grasp_gain`, `grasp_leak`,
//!   `grasp_noise_sd` default by kind.
//!
//! # Config
//!
//! ```toml
//! [env]
//! type = "crane-bucket"
//! garbage = "magnet"    # or "paper" (the default)
//! # grasp_gain = [0.08, 0.17, 0.25, 0.30], grasp_leak = 0.0, grasp_noise_sd = 0.15,
//! # clump_probability = 0.6, clump_min = 0.2, clump_max = 0.5        (magnet only)
//! # fall_fraction = 0.25, fall_noise_sd = 0.3                        (paper only)
//! # empty_threshold = 0.005, gamma = 7.0, beta = 2.5e-4, u_min = 30.0,
//! # grasp_seconds = 10.0, scatter_seconds = 5.0, max_ticks = 40
//! ```

use crate::crane::{GRASP, SCATTER};
use gpstps_core::env::{check_segment, OpenSegment};
use gpstps_core::StpsRng;
use gpstps_core::{Action, ActionSpace, EnvError, EnvSpec, Environment, Step, TickContext};
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Upper end of [`Environment::observation_range`] in kg.
pub const BUCKET_PLOT_MAX_WEIGHT: f64 = 0.4;

/// The two kinds of mock garbage.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Garbage {
    /// Shredded paper and rubber balls: grasped in one tick, falls gradually, leaks.
    #[default]
    Paper,
    /// Magnet capsules and iron balls: needs long grasps, falls in clumps.
    Magnet,
}

/// Paper's default grasp-gain table (kg).
pub const PAPER_GRASP_GAIN: [f64; 4] = [0.25, 0.26, 0.265, 0.27];
/// Magnet's default grasp-gain table (kg).
pub const MAGNET_GRASP_GAIN: [f64; 4] = [0.08, 0.17, 0.25, 0.30];

fn d_empty() -> f64 {
    0.005
}
fn d_gamma() -> f64 {
    7.0
}
fn d_beta() -> f64 {
    2.5e-4
}
fn d_u_min() -> f64 {
    30.0
}
fn d_grasp_seconds() -> f64 {
    10.0
}
fn d_scatter_seconds() -> f64 {
    5.0
}
fn d_max_ticks() -> usize {
    40
}

/// Settings of the bucket simulation: the `[env]` table with `type = "crane-bucket"`.
/// `None` fields take the [`garbage`](Self::garbage) kind's default (see the
/// [module docs](self)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BucketSpec {
    /// The kind of garbage.
    #[serde(default)]
    pub garbage: Garbage,
    /// Mean load `[G(1), G(2), ...]` in kg before leakage; last entry holds for longer grasps.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grasp_gain: Option<Vec<f64>>,
    /// Load lost per grasp tick after the first (kg; paper 0.015, magnet 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grasp_leak: Option<f64>,
    /// Relative standard deviation of the grasped load (paper 0.1, magnet 0.15).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grasp_noise_sd: Option<f64>,
    /// Paper only: fraction of the load falling per scatter tick (0.25).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fall_fraction: Option<f64>,
    /// Paper only: relative standard deviation of each tick's fall (0.3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fall_noise_sd: Option<f64>,
    /// Magnet only: probability that a clump falls in a scatter tick (0.6).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clump_probability: Option<f64>,
    /// Magnet only: smallest clump, as a fraction of the load (0.2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clump_min: Option<f64>,
    /// Magnet only: largest clump, as a fraction of the load (0.5).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clump_max: Option<f64>,
    /// A rest below this weight (kg) falls out too (0.005).
    #[serde(default = "d_empty")]
    pub empty_threshold: f64,
    /// RMS weight of the action reward (paper: 7).
    #[serde(default = "d_gamma")]
    pub gamma: f64,
    /// Width of the time reward (paper: `beta_robot = 2.5e-4`).
    #[serde(default = "d_beta")]
    pub beta: f64,
    /// Ideal execution time in seconds (paper: 30).
    #[serde(default = "d_u_min")]
    pub u_min: f64,
    /// Seconds per grasp tick (10, as the crane).
    #[serde(default = "d_grasp_seconds")]
    pub grasp_seconds: f64,
    /// Seconds per scatter tick (5, as the crane).
    #[serde(default = "d_scatter_seconds")]
    pub scatter_seconds: f64,
    /// Ticks after which the episode is truncated (40).
    #[serde(default = "d_max_ticks")]
    pub max_ticks: usize,
}

impl Default for BucketSpec {
    /// Paper-like garbage with every default.
    fn default() -> Self {
        Self::new(Garbage::Paper)
    }
}

fn bad(field: &str, message: String) -> EnvError {
    EnvError::BadConfig {
        field: field.to_string(),
        message,
    }
}

fn non_negative(field: &str, value: f64) -> Result<f64, EnvError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(bad(field, format!("is {value}; must be finite and >= 0")))
    }
}

fn unit(field: &str, value: f64) -> Result<f64, EnvError> {
    if value.is_finite() && (0.0..=1.0).contains(&value) {
        Ok(value)
    } else {
        Err(bad(field, format!("is {value}; must be in [0, 1]")))
    }
}

impl BucketSpec {
    /// Every default for garbage `garbage`.
    pub fn new(garbage: Garbage) -> Self {
        Self {
            garbage,
            grasp_gain: None,
            grasp_leak: None,
            grasp_noise_sd: None,
            fall_fraction: None,
            fall_noise_sd: None,
            clump_probability: None,
            clump_min: None,
            clump_max: None,
            empty_threshold: d_empty(),
            gamma: d_gamma(),
            beta: d_beta(),
            u_min: d_u_min(),
            grasp_seconds: d_grasp_seconds(),
            scatter_seconds: d_scatter_seconds(),
            max_ticks: d_max_ticks(),
        }
    }

    /// Defaults for `garbage` with every noise switched off (deterministic episodes; magnet
    /// clumps of 0.35 of the load fall on every scatter tick).
    pub fn noiseless(garbage: Garbage) -> Self {
        let mut s = Self::new(garbage);
        s.grasp_noise_sd = Some(0.0);
        match garbage {
            Garbage::Paper => s.fall_noise_sd = Some(0.0),
            Garbage::Magnet => {
                s.clump_probability = Some(1.0);
                s.clump_min = Some(0.35);
                s.clump_max = Some(0.35);
            }
        }
        s
    }

    /// Check the settings and build the environment.
    pub fn build(&self) -> Result<Bucket, EnvError> {
        let paper = self.garbage == Garbage::Paper;
        let (only, other) = if paper {
            (["fall_fraction", "fall_noise_sd", ""], "paper")
        } else {
            (["clump_probability", "clump_min", "clump_max"], "magnet")
        };
        let given = [
            ("fall_fraction", self.fall_fraction.is_some()),
            ("fall_noise_sd", self.fall_noise_sd.is_some()),
            ("clump_probability", self.clump_probability.is_some()),
            ("clump_min", self.clump_min.is_some()),
            ("clump_max", self.clump_max.is_some()),
        ];
        if let Some((f, _)) = given.iter().find(|(f, g)| *g && !only.contains(f)) {
            return Err(bad(f, format!("does not apply to garbage = \"{other}\"")));
        }
        let gain = match &self.grasp_gain {
            Some(t) => {
                if t.is_empty() {
                    return Err(bad("grasp_gain", "must have at least one entry".into()));
                }
                if let Some((i, g)) = t
                    .iter()
                    .enumerate()
                    .find(|(_, g)| !(g.is_finite() && **g >= 0.0))
                {
                    return Err(bad(
                        "grasp_gain",
                        format!("entry {i} is {g}; entries must be finite and >= 0"),
                    ));
                }
                t.clone()
            }
            None if paper => PAPER_GRASP_GAIN.to_vec(),
            None => MAGNET_GRASP_GAIN.to_vec(),
        };
        let leak = non_negative(
            "grasp_leak",
            self.grasp_leak.unwrap_or(if paper { 0.015 } else { 0.0 }),
        )?;
        let grasp_sd = non_negative(
            "grasp_noise_sd",
            self.grasp_noise_sd
                .unwrap_or(if paper { 0.1 } else { 0.15 }),
        )?;
        let fall = if paper {
            Fall::Gradual {
                fraction: unit("fall_fraction", self.fall_fraction.unwrap_or(0.25))?,
                sd: non_negative("fall_noise_sd", self.fall_noise_sd.unwrap_or(0.3))?,
            }
        } else {
            let p = unit("clump_probability", self.clump_probability.unwrap_or(0.6))?;
            let lo = unit("clump_min", self.clump_min.unwrap_or(0.2))?;
            let hi = unit("clump_max", self.clump_max.unwrap_or(0.5))?;
            if hi < lo {
                return Err(bad(
                    "clump_max",
                    format!("is {hi}; must be >= clump_min ({lo})"),
                ));
            }
            Fall::Clumps { p, lo, hi }
        };
        if let Fall::Gradual { fraction, .. } = fall {
            if fraction <= 0.0 {
                return Err(bad("fall_fraction", "must be > 0".into()));
            }
        }
        if let Fall::Clumps { p, hi, .. } = fall {
            if p <= 0.0 || hi <= 0.0 {
                return Err(bad(
                    "clump_probability",
                    "clumps must be able to fall (> 0)".into(),
                ));
            }
        }
        non_negative("empty_threshold", self.empty_threshold)?;
        non_negative("gamma", self.gamma)?;
        non_negative("beta", self.beta)?;
        if !self.u_min.is_finite() {
            return Err(bad("u_min", format!("is {}; must be finite", self.u_min)));
        }
        non_negative("grasp_seconds", self.grasp_seconds)?;
        non_negative("scatter_seconds", self.scatter_seconds)?;
        if self.max_ticks == 0 {
            return Err(bad("max_ticks", "must be at least 1".into()));
        }
        Ok(Bucket {
            gain,
            leak,
            grasp_sd,
            fall,
            empty_threshold: self.empty_threshold,
            gamma: self.gamma,
            beta: self.beta,
            u_min: self.u_min,
            grasp_seconds: self.grasp_seconds,
            scatter_seconds: self.scatter_seconds,
            max_ticks: self.max_ticks,
            rng: StpsRng::seed_from_u64(0),
            weight: 0.0,
            seconds: 0.0,
            ticks: 0,
            load: 0.0,
            last_action: None,
            grasped: None,
            scatter_weights: Vec::new(),
            segment: None,
            done: false,
        })
    }
}

gpstps_core::register!(Env BucketSpec as "crane-bucket": "a robot crane grasping from a bucket of paper- or magnet-like garbage, weighed after each grasp"; example = BucketSpec::default());

#[typetag::serde(name = "crane-bucket")]
impl EnvSpec for BucketSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        Ok(Box::new(self.build()?))
    }

    fn describe(&self) -> String {
        format!(
            "crane bucket, {:?} garbage, gamma {}, beta {}, u_min {} s, grasp {} s/tick, \
             scatter {} s/tick, {} ticks max",
            self.garbage,
            self.gamma,
            self.beta,
            self.u_min,
            self.grasp_seconds,
            self.scatter_seconds,
            self.max_ticks
        )
    }
}

#[derive(Clone, Copy, Debug)]
enum Fall {
    Gradual { fraction: f64, sd: f64 },
    Clumps { p: f64, lo: f64, hi: f64 },
}

#[derive(Clone, Copy, Debug)]
struct Segment {
    action: usize,
    duration: u32,
    remaining: u32,
    ticks_run: u32,
}

/// The bucket simulation, built by [`BucketSpec`]. See the [module docs](self).
#[derive(Debug)]
pub struct Bucket {
    gain: Vec<f64>,
    leak: f64,
    grasp_sd: f64,
    fall: Fall,
    empty_threshold: f64,
    gamma: f64,
    beta: f64,
    u_min: f64,
    grasp_seconds: f64,
    scatter_seconds: f64,
    max_ticks: usize,
    rng: StpsRng,
    weight: f64,
    seconds: f64,
    ticks: usize,
    load: f64,
    last_action: Option<usize>,
    grasped: Option<f64>,
    scatter_weights: Vec<f64>,
    segment: Option<Segment>,
    done: bool,
}

/// The RMS of `m - m_I`, `m_I,k = w (1 - k / K)` for `k = 1..=K` (0 for an empty `m`).
pub fn rms_from_ideal(w: f64, m: &[f64]) -> f64 {
    if m.is_empty() {
        return 0.0;
    }
    let k_total = m.len() as f64;
    let ss: f64 = m
        .iter()
        .enumerate()
        .map(|(i, mi)| {
            let ideal = w * (1.0 - (i as f64 + 1.0) / k_total);
            (mi - ideal).powi(2)
        })
        .sum();
    (ss / k_total).sqrt()
}

impl Bucket {
    /// The weight in the bucket (kg).
    pub fn weight(&self) -> f64 {
        self.weight
    }
    /// Seconds elapsed in the episode.
    pub fn elapsed_seconds(&self) -> f64 {
        self.seconds
    }
    /// Ticks stepped.
    pub fn ticks(&self) -> usize {
        self.ticks
    }
    /// The weights after each scatter tick so far (`m`).
    pub fn scatter_weights(&self) -> &[f64] {
        &self.scatter_weights
    }
    /// The grasped weight `W` (weight at the start of the first scatter tick), once scattering
    /// started.
    pub fn grasped_weight(&self) -> Option<f64> {
        self.grasped
    }
    /// The mean load of a grasp of `tau` ticks, `max(0, table(tau) - leak (tau - 1))`.
    pub fn grasp_gain(&self, tau: u32) -> f64 {
        let tau = tau.max(1);
        let i = (tau as usize - 1).min(self.gain.len() - 1);
        (self.gain[i] - self.leak * f64::from(tau - 1)).max(0.0)
    }
    /// The time reward `exp(-beta (u - u_min)^2)`.
    pub fn time_reward(&self, u: f64) -> f64 {
        (-self.beta * (u - self.u_min).powi(2)).exp()
    }
    /// The RMS of the scatter weights so far against the ideal line.
    pub fn rms(&self) -> f64 {
        rms_from_ideal(self.grasped.unwrap_or(0.0), &self.scatter_weights)
    }
    /// The return `r_tau * W * exp(-gamma RMS)` of the episode so far (0 without scatter).
    pub fn episode_return(&self) -> f64 {
        match self.grasped {
            None => 0.0,
            Some(w) => self.time_reward(self.seconds) * w * (-self.gamma * self.rms()).exp(),
        }
    }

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
                duration: checked.duration,
                remaining: checked.remaining,
                ticks_run: 0,
            },
        })
    }

    fn scatter_tick(&mut self) {
        if self.last_action != Some(SCATTER) {
            self.load = self.weight;
        }
        if self.grasped.is_none() {
            self.grasped = Some(self.weight);
        }
        let fall = match self.fall {
            Fall::Gradual { fraction, sd } => {
                let z: f64 = StandardNormal.sample(&mut self.rng);
                self.load * fraction * (1.0 + sd * z).max(0.0)
            }
            Fall::Clumps { p, lo, hi } => {
                let u1: f64 = self.rng.random::<f64>();
                let u2: f64 = self.rng.random::<f64>();
                if u1 < p {
                    self.load * (lo + (hi - lo) * u2)
                } else {
                    0.0
                }
            }
        };
        self.weight = (self.weight - fall).max(0.0);
        if let Fall::Clumps { lo, .. } = self.fall {
            // Magnets attract each other: a rest smaller than the smallest clump goes with it.
            if fall > 0.0 && self.weight < lo * self.load {
                self.weight = 0.0;
            }
        }
        if self.weight < self.empty_threshold {
            self.weight = 0.0;
        }
        self.scatter_weights.push(self.weight);
    }
}

impl Environment for Bucket {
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
        self.ticks = 0;
        self.load = 0.0;
        self.last_action = None;
        self.grasped = None;
        self.scatter_weights.clear();
        self.segment = None;
        self.done = false;
        vec![0.0]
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
            if ctx.starts_segment {
                // The bucket opens to grasp: whatever it holds drops back into the pit.
                self.weight = 0.0;
            }
            self.seconds += self.grasp_seconds;
        } else {
            self.seconds += self.scatter_seconds;
            self.scatter_tick();
        }
        self.last_action = Some(action);
        let completes = ctx.remaining == 1;
        let at_limit = self.ticks >= self.max_ticks;
        let mut terminated = false;
        if completes || at_limit {
            if action == GRASP {
                let z: f64 = StandardNormal.sample(&mut self.rng);
                let g = self.grasp_gain(segment.ticks_run);
                self.weight += (g * (1.0 + self.grasp_sd * z)).max(0.0);
            } else {
                terminated = completes && self.weight <= 0.0;
            }
            self.segment = None;
        } else {
            self.segment = Some(segment);
        }
        let truncated = at_limit && !terminated;
        let reward = if terminated || truncated {
            self.done = true;
            self.episode_return()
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
        Some((vec![0.0], vec![BUCKET_PLOT_MAX_WEIGHT]))
    }
}
