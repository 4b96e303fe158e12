//! `water-tank`: keep a tank's level inside a band with a fill valve and a drain valve,
//! watched through a level sensor that is noisy and reads in steps of `resolution`.
//!
//! Each tick the open valve moves the level by `flow` (fill up, drain down), a random leak
//! adds N(0, leak_std²), and the level stays in [0, 1]. A tick outside the band
//! `target ± band` costs its distance to the band, and operating a valve (every decision,
//! the first tick of a segment) costs `switch_cost`: deciding every tick is expensive, and
//! a policy that holds each valve as long as it should does best. The start level is
//! uniform in [0, 1].

use gpstps::prelude::*;

/// Settings of the task (every field has a default).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(crate = "gpstps::serde", deny_unknown_fields, default)]
pub struct WaterTankSpec {
    /// Middle of the good band.
    pub target: f64,
    /// Half width of the good band.
    pub band: f64,
    /// Level change per tick of an open valve.
    pub flow: f64,
    /// Standard deviation of the leak per tick.
    pub leak_std: f64,
    /// Standard deviation of the sensor's noise.
    pub sensor_std: f64,
    /// The sensor reads in steps of this.
    pub resolution: f64,
    /// Cost of operating a valve (each decision).
    pub switch_cost: f64,
    /// Ticks per episode.
    pub max_ticks: usize,
}

impl Default for WaterTankSpec {
    fn default() -> Self {
        WaterTankSpec {
            target: 0.5,
            band: 0.1,
            flow: 0.06,
            leak_std: 0.01,
            sensor_std: 0.03,
            resolution: 0.05,
            switch_cost: 0.3,
            max_ticks: 60,
        }
    }
}

/// One episode's tank.
pub struct WaterTank {
    spec: WaterTankSpec,
    level: f64,
    rng: StpsRng,
    ended: bool,
}

impl WaterTank {
    fn normal(&mut self) -> f64 {
        // Box-Muller: two uniforms, one standard normal.
        let u: f64 = 1.0 - self.rng.random::<f64>();
        let v: f64 = self.rng.random::<f64>();
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    fn reading(&mut self) -> Vec<f64> {
        let noisy = self.level + self.spec.sensor_std * self.normal();
        let r = self.spec.resolution;
        vec![((noisy / r).round() * r).clamp(0.0, 1.0)]
    }
}

impl Environment for WaterTank {
    fn observation_dim(&self) -> usize {
        1
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete { n: 2 }
    }

    fn action_names(&self) -> Vec<String> {
        vec!["drain".into(), "fill".into()]
    }

    fn reset(&mut self, seed: u64) -> Vec<f64> {
        self.rng = stream_rng(seed, &[]);
        self.level = self.rng.random::<f64>();
        self.ended = false;
        self.reading()
    }

    fn step(&mut self, action: &Action, ctx: &TickContext) -> Result<Step, EnvError> {
        if self.ended {
            return Err(EnvError::Other(
                "the episode has ended (truncated); reset first".into(),
            ));
        }
        let direction = match action.index() {
            Some(0) => -1.0,
            Some(1) => 1.0,
            _ => {
                return Err(EnvError::BadAction {
                    action: action.to_string(),
                    message: "water-tank has actions 0 (drain) and 1 (fill)".into(),
                })
            }
        };
        let leak = self.spec.leak_std * self.normal();
        self.level = (self.level + direction * self.spec.flow + leak).clamp(0.0, 1.0);
        let outside = ((self.level - self.spec.target).abs() - self.spec.band).max(0.0);
        let switch = if ctx.starts_segment {
            self.spec.switch_cost
        } else {
            0.0
        };
        let truncated = ctx.tick.saturating_add(1) >= self.spec.max_ticks;
        self.ended = truncated;
        Ok(Step {
            observation: self.reading(),
            reward: -outside - switch,
            terminated: false,
            truncated,
        })
    }

    fn set_state(&mut self, state: &[f64]) -> Result<(), EnvError> {
        match state {
            [level] if (0.0..=1.0).contains(level) => {
                self.level = *level;
                Ok(())
            }
            _ => Err(EnvError::Other(format!(
                "water-tank's state is [level] with level in [0, 1], got {state:?}"
            ))),
        }
    }

    fn state(&self) -> Option<Vec<f64>> {
        Some(vec![self.level])
    }

    fn observation_range(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        Some((vec![0.0], vec![1.0]))
    }
}

gpstps::register!(Env WaterTankSpec as "water-tank":
    "a tank kept in a band with fill and drain valves, seen through a noisy quantised level sensor";
    example = WaterTankSpec::default());

#[typetag::serde(name = "water-tank")]
impl EnvSpec for WaterTankSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        let positive = [
            ("band", self.band),
            ("flow", self.flow),
            ("resolution", self.resolution),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(EnvError::BadConfig {
                    field: field.into(),
                    message: format!("must be a positive number, got {v}"),
                });
            }
        }
        for (field, v) in [
            ("leak_std", self.leak_std),
            ("sensor_std", self.sensor_std),
            ("switch_cost", self.switch_cost),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(EnvError::BadConfig {
                    field: field.into(),
                    message: format!("must be a non-negative number, got {v}"),
                });
            }
        }
        if !(0.0..=1.0).contains(&self.target) {
            return Err(EnvError::BadConfig {
                field: "target".into(),
                message: format!("must be in [0, 1], got {}", self.target),
            });
        }
        if self.max_ticks == 0 {
            return Err(EnvError::BadConfig {
                field: "max_ticks".into(),
                message: "must be at least 1".into(),
            });
        }
        Ok(Box::new(WaterTank {
            spec: self.clone(),
            level: 0.0,
            rng: stream_rng(0, &[]),
            ended: false,
        }))
    }

    fn describe(&self) -> String {
        format!(
            "water tank, band {} ± {}, sensor noise {} in steps of {}, switch cost {}",
            self.target, self.band, self.sensor_std, self.resolution, self.switch_cost
        )
    }
}
