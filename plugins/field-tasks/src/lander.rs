//! `lander`: land on the Moon with a main engine that is on or off, watched through a
//! coarse altimeter and a noisy speed indicator, with no fuel gauge. The whole reward comes
//! at the end.
//!
//! Altitude `h` (m) and vertical speed `v` (m/s, up positive) follow constant acceleration
//! over each tick of `dt` seconds: `a = -gravity`, plus `thrust` while the engine is on and
//! fuel is left (the engine burns `dt` seconds of fuel a tick):
//!
//! ```text
//! h' = h + v dt + a dt^2 / 2,    v' = v + a dt
//! ```
//!
//! When `h'` reaches 0 the lander touches down within the tick, at the speed
//! `|v_impact| = sqrt(v^2 - 2 a h)` (the same motion solved for the moment `h = 0`), and the
//! episode ends (terminated). The reward of every other tick is 0; the last tick's is
//!
//! ```text
//! landing_reward                       if |v_impact| <= safe_speed   (a landing)
//! -|v_impact|                          otherwise                     (a crash)
//! -timeout_penalty                     if the time limit ends the episode in the air
//! ```
//!
//! less `fuel_cost` per second of burn and `decision_cost` per decision of the whole episode
//! (each decision, the first tick of a segment, spends battery on a radar fix and a
//! command). With `thrust > gravity` the engine alone climbs and the lander alone falls: a
//! good pilot falls freely, then brakes in time, and near the ground decides often.
//!
//! **What the agent sees** is `[altimeter, speed]`: the altitude plus noise of standard
//! deviation `altimeter_std`, in steps of `altimeter_step` (never below 0), and the speed
//! plus noise of standard deviation `speed_std`, in steps of `speed_step`. The fuel left is
//! not seen. The start altitude is uniform in `[start_altitude_low, start_altitude_high]`,
//! the start speed uniform in `[start_speed_low, start_speed_high]`.
//!
//! **Noise stream.** A `StpsRng` seeded by `reset`: two uniforms for the start, then two
//! standard normals per observation (the altimeter's, then the speed indicator's).

use gpstps::prelude::*;
use gpstps::rand_distr::{Distribution, StandardNormal};

/// Settings of the task (every field has a default).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(crate = "gpstps::serde", deny_unknown_fields, default)]
pub struct LanderSpec {
    /// Gravity (m/s²).
    pub gravity: f64,
    /// The engine's acceleration (m/s²).
    pub thrust: f64,
    /// Seconds per tick.
    pub dt: f64,
    /// Seconds of burn in the tank.
    pub fuel: f64,
    /// Lowest start altitude (m).
    pub start_altitude_low: f64,
    /// Highest start altitude (m).
    pub start_altitude_high: f64,
    /// Lowest start speed (m/s, up positive).
    pub start_speed_low: f64,
    /// Highest start speed (m/s, up positive).
    pub start_speed_high: f64,
    /// Standard deviation of the altimeter's noise (m).
    pub altimeter_std: f64,
    /// The altimeter reads in steps of this (m).
    pub altimeter_step: f64,
    /// Standard deviation of the speed indicator's noise (m/s).
    pub speed_std: f64,
    /// The speed indicator reads in steps of this (m/s).
    pub speed_step: f64,
    /// The fastest touchdown that is a landing (m/s).
    pub safe_speed: f64,
    /// Reward of a landing.
    pub landing_reward: f64,
    /// Penalty of still flying at the time limit.
    pub timeout_penalty: f64,
    /// Cost per second of burn.
    pub fuel_cost: f64,
    /// Cost per decision.
    pub decision_cost: f64,
    /// Ticks per episode.
    pub max_ticks: usize,
}

impl Default for LanderSpec {
    fn default() -> Self {
        LanderSpec {
            gravity: 1.62,
            thrust: 3.0,
            dt: 0.5,
            fuel: 30.0,
            start_altitude_low: 50.0,
            start_altitude_high: 100.0,
            start_speed_low: -5.0,
            start_speed_high: -1.0,
            altimeter_std: 1.0,
            altimeter_step: 5.0,
            speed_std: 0.5,
            speed_step: 1.0,
            safe_speed: 2.0,
            landing_reward: 10.0,
            timeout_penalty: 20.0,
            fuel_cost: 0.05,
            decision_cost: 0.02,
            max_ticks: 300,
        }
    }
}

impl LanderSpec {
    /// The end of one tick from altitude `h` and speed `v` under acceleration `a`: the next
    /// `(h, v)`, or `Err(impact speed)` if the lander touches down within the tick.
    pub fn motion(&self, h: f64, v: f64, a: f64) -> Result<(f64, f64), f64> {
        let dt = self.dt;
        let next = h + v * dt + 0.5 * a * dt * dt;
        if next > 0.0 {
            Ok((next, v + a * dt))
        } else {
            Err((v * v - 2.0 * a * h).max(0.0).sqrt())
        }
    }

    /// The final reward of a touchdown at `impact` m/s, before the costs.
    pub fn touchdown_reward(&self, impact: f64) -> f64 {
        if impact <= self.safe_speed {
            self.landing_reward
        } else {
            -impact
        }
    }
}

/// One episode's lander.
pub struct Lander {
    spec: LanderSpec,
    altitude: f64,
    speed: f64,
    fuel: f64,
    costs: f64,
    rng: StpsRng,
    ended: bool,
}

impl Lander {
    fn reading(&mut self) -> Vec<f64> {
        let s = &self.spec;
        let (h_std, h_step, v_std, v_step) =
            (s.altimeter_std, s.altimeter_step, s.speed_std, s.speed_step);
        let zh: f64 = StandardNormal.sample(&mut self.rng);
        let zv: f64 = StandardNormal.sample(&mut self.rng);
        let altimeter = ((self.altitude + h_std * zh) / h_step).round() * h_step;
        let speed = ((self.speed + v_std * zv) / v_step).round() * v_step;
        vec![altimeter.max(0.0), speed]
    }
}

impl Environment for Lander {
    fn observation_dim(&self) -> usize {
        2
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete { n: 2 }
    }

    fn action_names(&self) -> Vec<String> {
        vec!["coast".into(), "burn".into()]
    }

    fn reset(&mut self, seed: u64) -> Vec<f64> {
        self.rng = stream_rng(seed, &[]);
        let s = &self.spec;
        let (u, w): (f64, f64) = (self.rng.random(), self.rng.random());
        self.altitude = s.start_altitude_low + u * (s.start_altitude_high - s.start_altitude_low);
        self.speed = s.start_speed_low + w * (s.start_speed_high - s.start_speed_low);
        self.fuel = s.fuel;
        self.costs = 0.0;
        self.ended = false;
        self.reading()
    }

    fn step(&mut self, action: &Action, ctx: &TickContext) -> Result<Step, EnvError> {
        if self.ended {
            return Err(EnvError::Other("the episode has ended; reset first".into()));
        }
        let burn = match action.index() {
            Some(0) => false,
            Some(1) => self.fuel > 0.0,
            _ => {
                return Err(EnvError::BadAction {
                    action: action.to_string(),
                    message: "lander has actions 0 (coast) and 1 (burn)".into(),
                })
            }
        };
        let s = &self.spec;
        let acceleration = if burn {
            s.thrust - s.gravity
        } else {
            -s.gravity
        };
        if burn {
            self.fuel -= s.dt;
            self.costs += s.fuel_cost * s.dt;
        }
        if ctx.starts_segment {
            self.costs += s.decision_cost;
        }
        let (reward, terminated) = match s.motion(self.altitude, self.speed, acceleration) {
            Ok((h, v)) => {
                self.altitude = h;
                self.speed = v;
                (0.0, false)
            }
            Err(impact) => {
                self.altitude = 0.0;
                self.speed = -impact;
                (s.touchdown_reward(impact) - self.costs, true)
            }
        };
        let truncated = !terminated && ctx.tick.saturating_add(1) >= s.max_ticks;
        let reward = if truncated {
            -s.timeout_penalty - self.costs
        } else {
            reward
        };
        self.ended = terminated || truncated;
        Ok(Step {
            observation: self.reading(),
            reward,
            terminated,
            truncated,
        })
    }

    fn set_state(&mut self, state: &[f64]) -> Result<(), EnvError> {
        match state {
            [h, v, fuel, costs]
                if *h >= 0.0
                    && v.is_finite()
                    && h.is_finite()
                    && fuel.is_finite()
                    && costs.is_finite() =>
            {
                self.altitude = *h;
                self.speed = *v;
                self.fuel = *fuel;
                self.costs = *costs;
                Ok(())
            }
            _ => Err(EnvError::Other(format!(
                "lander's state is [altitude >= 0, speed, fuel, costs so far], got {state:?}"
            ))),
        }
    }

    fn state(&self) -> Option<Vec<f64>> {
        Some(vec![self.altitude, self.speed, self.fuel, self.costs])
    }

    fn observation_range(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        let s = &self.spec;
        let fall = (2.0 * s.gravity * s.start_altitude_high).sqrt() - s.start_speed_low;
        Some((
            vec![0.0, -fall],
            vec![
                s.start_altitude_high,
                s.start_speed_high.max(0.0) + s.thrust,
            ],
        ))
    }
}

gpstps::register!(Env LanderSpec as "lander":
    "a Moon landing with an on/off engine, a coarse altimeter, a noisy speed indicator and no fuel gauge; reward only at the end";
    example = LanderSpec::default());

#[typetag::serde(name = "lander")]
impl EnvSpec for LanderSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        let bad = |field: &str, message: String| EnvError::BadConfig {
            field: field.into(),
            message,
        };
        for (field, v) in [
            ("gravity", self.gravity),
            ("dt", self.dt),
            ("altimeter_step", self.altimeter_step),
            ("speed_step", self.speed_step),
            ("start_altitude_low", self.start_altitude_low),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(field, format!("must be a positive number, got {v}")));
            }
        }
        for (field, v) in [
            ("thrust", self.thrust),
            ("fuel", self.fuel),
            ("altimeter_std", self.altimeter_std),
            ("speed_std", self.speed_std),
            ("safe_speed", self.safe_speed),
            ("fuel_cost", self.fuel_cost),
            ("decision_cost", self.decision_cost),
            ("timeout_penalty", self.timeout_penalty),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(
                    field,
                    format!("must be a non-negative number, got {v}"),
                ));
            }
        }
        if !self.landing_reward.is_finite() {
            return Err(bad("landing_reward", "must be a finite number".into()));
        }
        if !(self.start_altitude_low <= self.start_altitude_high
            && self.start_altitude_high.is_finite())
        {
            return Err(bad(
                "start_altitude_high",
                format!(
                    "must be finite and at least start_altitude_low ({}), got {}",
                    self.start_altitude_low, self.start_altitude_high
                ),
            ));
        }
        if !(self.start_speed_low <= self.start_speed_high
            && self.start_speed_low.is_finite()
            && self.start_speed_high.is_finite())
        {
            return Err(bad(
                "start_speed_high",
                format!(
                    "must be finite and at least start_speed_low ({}), got {}",
                    self.start_speed_low, self.start_speed_high
                ),
            ));
        }
        if self.max_ticks == 0 {
            return Err(bad("max_ticks", "must be at least 1".into()));
        }
        Ok(Box::new(Lander {
            spec: self.clone(),
            altitude: self.start_altitude_low,
            speed: 0.0,
            fuel: self.fuel,
            costs: 0.0,
            rng: stream_rng(0, &[]),
            ended: false,
        }))
    }

    fn describe(&self) -> String {
        format!(
            "lander, gravity {}, thrust {}, {} s of fuel, altimeter in steps of {} m, safe below {} m/s, decision cost {}",
            self.gravity,
            self.thrust,
            self.fuel,
            self.altimeter_step,
            self.safe_speed,
            self.decision_cost
        )
    }
}
