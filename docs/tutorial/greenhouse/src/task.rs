//! `greenhouse`: keep a greenhouse near a target temperature over two days by heating,
//! venting or leaving it be, watched through a thermometer that reads whole degrees and is
//! read only every `read_every` ticks.
//!
//! Each tick (15 minutes by default) the inside temperature loses a share `loss` of its gap
//! to the outside (and `vent_loss` more with the vents open), gains `heater` degrees while
//! heating and up to `sun` degrees from the sun around midday, and drifts by N(0,
//! drift_std²). The outside follows the day: `outside_mean - outside_swing` at midnight,
//! `outside_mean + outside_swing` at noon. A tick costs the squared distance to the target
//! over 25 (5 degrees off costs 1) and `heating_cost` while heating. The episode starts at a
//! random time of day, the inside temperature uniform within 4 degrees of the target.
//!
//! The observation is `[reading, sin(2 pi h), cos(2 pi h)]`: the last thermometer reading and
//! the time of day `h` in `[0, 1)` (0 at midnight).

use gpstps::prelude::*;
use std::f64::consts::TAU;

/// Settings of the task (every field has a default).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(crate = "gpstps::serde", deny_unknown_fields, default)]
pub struct GreenhouseSpec {
    /// The temperature to keep, in degrees.
    pub target: f64,
    /// Mean outside temperature over a day.
    pub outside_mean: f64,
    /// Half the outside temperature's range over a day.
    pub outside_swing: f64,
    /// Share of the inside-outside gap lost per tick, in [0, 1].
    pub loss: f64,
    /// Extra share lost per tick with the vents open, in [0, 1].
    pub vent_loss: f64,
    /// Degrees gained per tick of heating.
    pub heater: f64,
    /// Degrees gained per tick from the sun at noon (`sun * sin` of the day's phase by day).
    pub sun: f64,
    /// Standard deviation of the inside temperature's drift per tick.
    pub drift_std: f64,
    /// Cost of one tick of heating.
    pub heating_cost: f64,
    /// The thermometer is read every this many ticks (1: every tick).
    pub read_every: usize,
    /// Ticks per day.
    pub ticks_per_day: usize,
    /// Ticks per episode.
    pub max_ticks: usize,
}

impl Default for GreenhouseSpec {
    fn default() -> Self {
        GreenhouseSpec {
            target: 20.0,
            outside_mean: 10.0,
            outside_swing: 6.0,
            loss: 0.03,
            vent_loss: 0.25,
            heater: 0.8,
            sun: 0.8,
            drift_std: 0.1,
            heating_cost: 0.05,
            read_every: 4,
            ticks_per_day: 96,
            max_ticks: 192,
        }
    }
}

/// The strategies, in action order.
const ACTIONS: [&str; 3] = ["heat", "vent", "idle"];

/// One episode's greenhouse.
pub struct Greenhouse {
    spec: GreenhouseSpec,
    /// Inside temperature.
    inside: f64,
    /// Ticks since midnight of the first day.
    clock: usize,
    /// The thermometer's last reading.
    reading: f64,
    /// Ticks run in this episode.
    elapsed: usize,
    rng: StpsRng,
    ended: bool,
}

impl Greenhouse {
    /// The day's phase at the current clock, in `[0, 1)` (0 at midnight).
    fn phase(&self) -> f64 {
        (self.clock % self.spec.ticks_per_day) as f64 / self.spec.ticks_per_day as f64
    }

    fn observation(&self) -> Vec<f64> {
        let angle = TAU * self.phase();
        vec![self.reading, angle.sin(), angle.cos()]
    }

    fn standard_normal(&mut self) -> f64 {
        // Box-Muller: two uniforms, one standard normal.
        let u: f64 = 1.0 - self.rng.random::<f64>();
        let v: f64 = self.rng.random::<f64>();
        (-2.0 * u.ln()).sqrt() * (TAU * v).cos()
    }
}

impl Environment for Greenhouse {
    fn observation_dim(&self) -> usize {
        3
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete { n: 3 }
    }

    fn action_names(&self) -> Vec<String> {
        ACTIONS.iter().map(|a| a.to_string()).collect()
    }

    fn reset(&mut self, seed: u64) -> Vec<f64> {
        // All of the episode's randomness comes from its seed.
        self.rng = stream_rng(seed, &[]);
        self.clock = self.rng.random_range(0..self.spec.ticks_per_day);
        self.inside = self.spec.target + self.rng.random_range(-4.0..4.0);
        self.reading = self.inside.round();
        self.elapsed = 0;
        self.ended = false;
        self.observation()
    }

    fn step(&mut self, action: &Action, _ctx: &TickContext) -> Result<Step, EnvError> {
        if self.ended {
            return Err(EnvError::Other(
                "the episode has ended (truncated); reset first".into(),
            ));
        }
        let (heat, vent) = match action.index() {
            Some(0) => (true, false),
            Some(1) => (false, true),
            Some(2) => (false, false),
            _ => {
                return Err(EnvError::BadAction {
                    action: action.to_string(),
                    message: "greenhouse has actions 0 (heat), 1 (vent) and 2 (idle)".into(),
                })
            }
        };
        let s = &self.spec;
        let day = TAU * self.phase();
        // Coldest at midnight, warmest at noon; the sun shines from 6:00 to 18:00.
        let outside = s.outside_mean - s.outside_swing * day.cos();
        let sun = s.sun * (day - TAU / 4.0).sin().max(0.0);
        let loss = s.loss + if vent { s.vent_loss } else { 0.0 };
        let heating = if heat { s.heater } else { 0.0 };
        let drift = s.drift_std * self.standard_normal();
        self.inside += loss * (outside - self.inside) + heating + sun + drift;
        self.clock += 1;
        self.elapsed += 1;
        if self.elapsed % self.spec.read_every == 0 {
            self.reading = self.inside.round();
        }
        let off = self.inside - self.spec.target;
        let reward = -off * off / 25.0 - if heat { self.spec.heating_cost } else { 0.0 };
        let truncated = self.elapsed >= self.spec.max_ticks;
        self.ended = truncated;
        Ok(Step {
            observation: self.observation(),
            reward,
            terminated: false,
            truncated,
        })
    }

    /// `[inside, clock, reading, elapsed]`: what `stps rollout --init-state` sets.
    fn set_state(&mut self, state: &[f64]) -> Result<(), EnvError> {
        let whole = |v: f64| v.is_finite() && v >= 0.0 && v.fract() == 0.0 && v < 1e15;
        match *state {
            [inside, clock, reading, elapsed]
                if inside.is_finite() && reading.is_finite() && whole(clock) && whole(elapsed) =>
            {
                self.inside = inside;
                self.clock = clock as usize;
                self.reading = reading;
                self.elapsed = elapsed as usize;
                self.ended = self.elapsed >= self.spec.max_ticks;
                Ok(())
            }
            _ => Err(EnvError::Other(format!(
                "greenhouse's state is [inside, clock, reading, elapsed] with finite \
                 temperatures and whole, non-negative ticks; got {state:?}"
            ))),
        }
    }

    fn state(&self) -> Option<Vec<f64>> {
        Some(vec![
            self.inside,
            self.clock as f64,
            self.reading,
            self.elapsed as f64,
        ])
    }

    /// Readings within 15 degrees of the target, and the time of day's sine and cosine.
    fn observation_range(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        let t = self.spec.target;
        Some((vec![t - 15.0, -1.0, -1.0], vec![t + 15.0, 1.0, 1.0]))
    }
}

gpstps::register!(Env GreenhouseSpec as "greenhouse":
    "a greenhouse kept warm by heating and venting, read through a whole-degree thermometer every few ticks";
    example = GreenhouseSpec::default());

#[typetag::serde(name = "greenhouse")]
impl EnvSpec for GreenhouseSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        let bad = |field: &str, message: String| EnvError::BadConfig {
            field: field.into(),
            message,
        };
        for (field, v) in [("target", self.target), ("outside_mean", self.outside_mean)] {
            if !v.is_finite() {
                return Err(bad(field, format!("must be a finite number, got {v}")));
            }
        }
        for (field, v) in [
            ("outside_swing", self.outside_swing),
            ("heater", self.heater),
            ("sun", self.sun),
            ("drift_std", self.drift_std),
            ("heating_cost", self.heating_cost),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(
                    field,
                    format!("must be a non-negative number, got {v}"),
                ));
            }
        }
        for (field, v) in [("loss", self.loss), ("vent_loss", self.vent_loss)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(bad(field, format!("must be in [0, 1], got {v}")));
            }
        }
        for (field, v) in [
            ("read_every", self.read_every),
            ("ticks_per_day", self.ticks_per_day),
            ("max_ticks", self.max_ticks),
        ] {
            if v == 0 {
                return Err(bad(field, "must be at least 1".into()));
            }
        }
        Ok(Box::new(Greenhouse {
            spec: self.clone(),
            inside: self.target,
            clock: 0,
            reading: self.target.round(),
            elapsed: 0,
            rng: stream_rng(0, &[]),
            ended: false,
        }))
    }

    fn describe(&self) -> String {
        format!(
            "greenhouse at {} degrees, read in whole degrees every {} ticks",
            self.target, self.read_every
        )
    }
}
