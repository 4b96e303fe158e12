//! Gymnasium's `Pendulum-v1`: swing a torque-limited pendulum up and keep it upright.
//!
//! A port of `gymnasium/envs/classic_control/pendulum.py` (Gymnasium 1.4) with the same
//! constants, equations and operation order (including `x ** 2` as the C library's
//! `pow`), so that a trajectory replayed from the same state and float64 actions reproduces
//! Gymnasium's to the last bit on the same C library (see `envs/tests/classic.rs`).
//!
//! * **State** `[theta, theta_dot]` (angle in rad, 0 upright, not wrapped; angular velocity),
//!   float64 like Gymnasium's. **Observation** `[cos theta, sin theta, theta_dot]`
//!   (Gymnasium casts it to float32; here it stays f64).
//! * **Actions** [`ActionSpace::Continuous`] in `[-2, 2]` (torque, N m), one dimension;
//!   values outside are clipped, as `np.clip` does in Gymnasium. Non-finite actions are
//!   refused.
//! * **Dynamics** (`dt = 0.05`, `m = l = 1`, `g = 10` by default):
//!   `theta_dot' = clip(theta_dot + (3 g / (2 l) sin theta + 3 / (m l^2) u) dt, -8, 8)`,
//!   `theta' = theta + theta_dot' dt`.
//! * **Reward** `-(angle_normalize(theta)^2 + 0.1 theta_dot^2 + 0.001 u^2)` of the state
//!   *before* the step and the clipped torque, `angle_normalize(x) = ((x + pi) mod 2 pi) - pi`.
//! * **Reset**: `theta` uniform in `[-pi, pi)`, `theta_dot` uniform in `[-1, 1)`.
//! * Never **terminated**; **truncated** after `max_episode_steps` (200) steps, as
//!   Gymnasium's `TimeLimit`. No step is accepted after that: call [`Environment::reset`].
//!
//! Gymnasium fed a *float32* action computes `3 u` and `0.001 u^2` in float32 (numpy's
//! promotion rules); this port, like Gymnasium fed float64 actions, computes in f64. The
//! difference is below 1e-7 relative in the torque term.
//!
//! # Config
//!
//! ```toml
//! [env]
//! type = "Pendulum-v1"
//! # max_episode_steps = 200
//! # g = 10.0
//! ```

use super::common::{
    check_finite, check_max_episode_steps, py_mod, py_square, scalar_action, state_array, uniform,
    EpisodeClock,
};
use gpstps_core::StpsRng;
use gpstps_core::{Action, ActionSpace, EnvError, EnvSpec, Environment, Step, TickContext};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Gymnasium's id, the `type` of the config's `[env]` table.
pub const ID: &str = "Pendulum-v1";
/// Gymnasium's time limit for `Pendulum-v1`.
pub const MAX_EPISODE_STEPS: usize = 200;
/// Bound of the angular velocity (rad/s).
pub const MAX_SPEED: f64 = 8.0;
/// Bound of the torque (N m).
pub const MAX_TORQUE: f64 = 2.0;
/// Seconds per step.
pub const DT: f64 = 0.05;
/// Mass (kg).
pub const MASS: f64 = 1.0;
/// Length (m).
pub const LENGTH: f64 = 1.0;
/// Gymnasium's default gravity (`g=10.0`).
pub const DEFAULT_G: f64 = 10.0;
/// Half-width of the initial angular velocity distribution (the angle's is `pi`).
pub const RESET_THETA_DOT: f64 = 1.0;

fn default_max_episode_steps() -> usize {
    MAX_EPISODE_STEPS
}
fn default_g() -> f64 {
    DEFAULT_G
}

/// Settings of `Pendulum-v1`: the `[env]` table with `type = "Pendulum-v1"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PendulumSpec {
    /// Steps after which the episode is truncated (Gymnasium's `TimeLimit`: 200).
    #[serde(default = "default_max_episode_steps")]
    pub max_episode_steps: usize,
    /// Acceleration of gravity, Gymnasium's `g` argument (10.0); finite.
    #[serde(default = "default_g")]
    pub g: f64,
}

impl Default for PendulumSpec {
    /// Gymnasium's `Pendulum-v1`.
    fn default() -> Self {
        Self {
            max_episode_steps: MAX_EPISODE_STEPS,
            g: DEFAULT_G,
        }
    }
}

impl PendulumSpec {
    /// Check the settings and build the environment (as after `reset(0)`).
    pub fn build(&self) -> Result<Pendulum, EnvError> {
        check_max_episode_steps(self.max_episode_steps)?;
        check_finite("g", self.g)?;
        let mut env = Pendulum {
            g: self.g,
            clock: EpisodeClock::new(self.max_episode_steps),
            state: [0.0; 2],
        };
        env.reset(0);
        Ok(env)
    }
}

gpstps_core::register!(Env PendulumSpec as "Pendulum-v1": "Gymnasium's Pendulum-v1, step for step"; example = PendulumSpec::default());

#[typetag::serde(name = "Pendulum-v1")]
impl EnvSpec for PendulumSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        Ok(Box::new(self.build()?))
    }

    fn describe(&self) -> String {
        format!(
            "{ID} (Gymnasium pendulum swing-up), g {}, {} steps max",
            self.g, self.max_episode_steps
        )
    }
}

/// Gymnasium's `angle_normalize`: `x` wrapped into `[-pi, pi)`.
pub fn angle_normalize(x: f64) -> f64 {
    py_mod(x + PI, 2.0 * PI) - PI
}

/// The pendulum, built by [`PendulumSpec`]. See the [module docs](self).
#[derive(Clone, Debug)]
pub struct Pendulum {
    g: f64,
    clock: EpisodeClock,
    state: [f64; 2],
}

impl Pendulum {
    /// The observation of the current state, `[cos theta, sin theta, theta_dot]`.
    pub fn observation(&self) -> Vec<f64> {
        let [theta, theta_dot] = self.state;
        vec![theta.cos(), theta.sin(), theta_dot]
    }

    /// Steps taken in the episode so far.
    pub fn ticks(&self) -> usize {
        self.clock.ticks()
    }
}

impl Environment for Pendulum {
    fn action_names(&self) -> Vec<String> {
        ["torque"].map(String::from).to_vec()
    }

    fn observation_dim(&self) -> usize {
        3
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Continuous {
            low: vec![-MAX_TORQUE],
            high: vec![MAX_TORQUE],
        }
    }

    fn reset(&mut self, seed: u64) -> Vec<f64> {
        let mut rng = StpsRng::seed_from_u64(seed);
        let theta = uniform(&mut rng, -PI, PI);
        let theta_dot = uniform(&mut rng, -RESET_THETA_DOT, RESET_THETA_DOT);
        self.state = [theta, theta_dot];
        self.clock.reset();
        self.observation()
    }

    fn step(&mut self, action: &Action, _ctx: &TickContext) -> Result<Step, EnvError> {
        self.clock.check_running(ID)?;
        let u = scalar_action(action, "a torque")?.clamp(-MAX_TORQUE, MAX_TORQUE);
        let [th, thdot] = self.state;
        let costs = py_square(angle_normalize(th)) + 0.1 * py_square(thdot) + 0.001 * py_square(u);
        let gravity_term = 3.0 * self.g / (2.0 * LENGTH) * th.sin();
        let torque_term = 3.0 / (MASS * py_square(LENGTH)) * u;
        let newthdot = (thdot + (gravity_term + torque_term) * DT).clamp(-MAX_SPEED, MAX_SPEED);
        let newth = th + newthdot * DT;
        self.state = [newth, newthdot];
        let truncated = self.clock.tick(false);
        Ok(Step {
            observation: self.observation(),
            reward: -costs,
            terminated: false,
            truncated,
        })
    }

    /// Sets `[theta, theta_dot]`; the step count of the episode is kept.
    fn set_state(&mut self, state: &[f64]) -> Result<(), EnvError> {
        self.state = state_array(state, "theta, theta_dot")?;
        Ok(())
    }

    fn state(&self) -> Option<Vec<f64>> {
        Some(self.state.to_vec())
    }

    /// Gymnasium's observation box: `[-1, -1, -8]` to `[1, 1, 8]`.
    fn observation_range(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        Some((vec![-1.0, -1.0, -MAX_SPEED], vec![1.0, 1.0, MAX_SPEED]))
    }
}
