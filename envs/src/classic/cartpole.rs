//! Gymnasium's `CartPole-v1`: keep a pole upright on a cart by pushing the cart left or right.
//!
//! A port of `gymnasium/envs/classic_control/cartpole.py` (Gymnasium 1.4) with the same
//! constants, equations and operation order, so that a trajectory replayed from the same
//! state reproduces Gymnasium's to the last bit on the same C library (see
//! `envs/tests/classic.rs`).
//!
//! * **State and observation** `[x, x_dot, theta, theta_dot]` (cart position in m and
//!   velocity, pole angle in rad from upright and angular velocity), float64 like
//!   Gymnasium's state; Gymnasium's observation is the same vector cast to float32.
//! * **Actions** [`ActionSpace::Discrete`] with `n = 2`: 0 pushes the cart left, 1 right,
//!   with a force of 10 N. Euler integration with `tau = 0.02` s, gravity 9.8, cart mass 1.0,
//!   pole mass 0.1, half pole length 0.5.
//! * **Reset**: each state component uniform in `[-0.05, 0.05)`.
//! * **Reward** 1.0 per step, the terminating step included (with `sutton_barto_reward`:
//!   0.0, and -1.0 on the terminating step).
//! * **Terminated** when `|x| > 2.4` or `|theta| > 12°` (`24 pi / 360` rad), **truncated**
//!   after `max_episode_steps` (500) steps, as Gymnasium's `TimeLimit`.
//!
//! # Deviations
//!
//! * After the episode ends (terminated or truncated), [`Environment::step`] returns an
//!   error: call [`Environment::reset`]. Gymnasium keeps integrating past termination, warns
//!   once and pays 0.0 (-1.0 with `sutton_barto_reward`) per extra step; the engine never
//!   steps an ended episode.
//! * The initial-state draws come from a `StpsRng` (ChaCha12) seeded by `reset`'s seed, not numpy's
//!   generator: same distribution, different numbers.
//!
//! # Config
//!
//! ```toml
//! [env]
//! type = "CartPole-v1"
//! # max_episode_steps = 500
//! # sutton_barto_reward = false
//! ```

use super::common::{check_max_episode_steps, discrete_action, state_array, uniform, EpisodeClock};
use gpstps_core::StpsRng;
use gpstps_core::{Action, ActionSpace, EnvError, EnvSpec, Environment, Step, TickContext};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

/// Gymnasium's id, the `type` of the config's `[env]` table.
pub const ID: &str = "CartPole-v1";
/// Gymnasium's time limit for `CartPole-v1`.
pub const MAX_EPISODE_STEPS: usize = 500;
/// Acceleration of gravity (m/s^2).
pub const GRAVITY: f64 = 9.8;
/// Mass of the cart (kg).
pub const MASS_CART: f64 = 1.0;
/// Mass of the pole (kg).
pub const MASS_POLE: f64 = 0.1;
/// Half the pole's length (m).
pub const HALF_LENGTH: f64 = 0.5;
/// Magnitude of the push (N).
pub const FORCE_MAG: f64 = 10.0;
/// Seconds between state updates.
pub const TAU: f64 = 0.02;
/// The cart position beyond which the episode terminates (m).
pub const X_THRESHOLD: f64 = 2.4;
/// The pole angle beyond which the episode terminates (rad): 12 degrees, computed as
/// Gymnasium does (`12 * 2 * pi / 360`).
pub const THETA_THRESHOLD: f64 = 24.0 * std::f64::consts::PI / 360.0;
/// Half-width of the uniform initial-state distribution, every component.
pub const RESET_HALF_WIDTH: f64 = 0.05;

fn default_max_episode_steps() -> usize {
    MAX_EPISODE_STEPS
}

/// Settings of `CartPole-v1`: the `[env]` table with `type = "CartPole-v1"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CartPoleSpec {
    /// Steps after which the episode is truncated (Gymnasium's `TimeLimit`: 500).
    #[serde(default = "default_max_episode_steps")]
    pub max_episode_steps: usize,
    /// Gymnasium's `sutton_barto_reward`: pay 0.0 per step and -1.0 on the terminating step
    /// instead of 1.0 per step.
    #[serde(default)]
    pub sutton_barto_reward: bool,
}

impl Default for CartPoleSpec {
    /// Gymnasium's `CartPole-v1`.
    fn default() -> Self {
        Self {
            max_episode_steps: MAX_EPISODE_STEPS,
            sutton_barto_reward: false,
        }
    }
}

impl CartPoleSpec {
    /// Check the settings and build the environment (as after `reset(0)`).
    pub fn build(&self) -> Result<CartPole, EnvError> {
        check_max_episode_steps(self.max_episode_steps)?;
        let mut env = CartPole {
            sutton_barto_reward: self.sutton_barto_reward,
            clock: EpisodeClock::new(self.max_episode_steps),
            state: [0.0; 4],
        };
        env.reset(0);
        Ok(env)
    }
}

gpstps_core::register!(Env CartPoleSpec as "CartPole-v1": "Gymnasium's CartPole-v1, step for step"; example = CartPoleSpec::default());

#[typetag::serde(name = "CartPole-v1")]
impl EnvSpec for CartPoleSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        Ok(Box::new(self.build()?))
    }

    fn describe(&self) -> String {
        format!(
            "{ID} (Gymnasium cart-pole), {} steps max{}",
            self.max_episode_steps,
            if self.sutton_barto_reward {
                ", Sutton-Barto reward"
            } else {
                ""
            }
        )
    }
}

/// The cart-pole, built by [`CartPoleSpec`]. See the [module docs](self).
#[derive(Clone, Debug)]
pub struct CartPole {
    sutton_barto_reward: bool,
    clock: EpisodeClock,
    state: [f64; 4],
}

impl CartPole {
    /// The observation of the current state: the state itself.
    pub fn observation(&self) -> Vec<f64> {
        self.state.to_vec()
    }

    /// Steps taken in the episode so far.
    pub fn ticks(&self) -> usize {
        self.clock.ticks()
    }

    /// Whether `[x, x_dot, theta, theta_dot]` is terminal (outside the position or angle
    /// limits).
    #[allow(clippy::manual_range_contains)] // Gymnasium's comparisons, verbatim
    pub fn is_terminal(state: &[f64; 4]) -> bool {
        let [x, _, theta, _] = *state;
        x < -X_THRESHOLD || x > X_THRESHOLD || theta < -THETA_THRESHOLD || theta > THETA_THRESHOLD
    }

    /// One Euler step of the dynamics under `force` (N), in Gymnasium's operation order.
    pub fn dynamics(state: &[f64; 4], force: f64) -> [f64; 4] {
        let [x, x_dot, theta, theta_dot] = *state;
        let total_mass = MASS_POLE + MASS_CART;
        let polemass_length = MASS_POLE * HALF_LENGTH;
        let costheta = theta.cos();
        let sintheta = theta.sin();
        let temp = (force + polemass_length * (theta_dot * theta_dot) * sintheta) / total_mass;
        let thetaacc = (GRAVITY * sintheta - costheta * temp)
            / (HALF_LENGTH * (4.0 / 3.0 - MASS_POLE * (costheta * costheta) / total_mass));
        let xacc = temp - polemass_length * thetaacc * costheta / total_mass;
        [
            x + TAU * x_dot,
            x_dot + TAU * xacc,
            theta + TAU * theta_dot,
            theta_dot + TAU * thetaacc,
        ]
    }
}

impl Environment for CartPole {
    fn action_names(&self) -> Vec<String> {
        ["push left", "push right"].map(String::from).to_vec()
    }

    fn observation_dim(&self) -> usize {
        4
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete { n: 2 }
    }

    fn reset(&mut self, seed: u64) -> Vec<f64> {
        let mut rng = StpsRng::seed_from_u64(seed);
        for v in &mut self.state {
            *v = uniform(&mut rng, -RESET_HALF_WIDTH, RESET_HALF_WIDTH);
        }
        self.clock.reset();
        self.observation()
    }

    fn step(&mut self, action: &Action, _ctx: &TickContext) -> Result<Step, EnvError> {
        self.clock.check_running(ID)?;
        let a = discrete_action(
            action,
            2,
            "Discrete(0) (push left) or Discrete(1) (push right)",
        )?;
        let force = if a == 1 { FORCE_MAG } else { -FORCE_MAG };
        self.state = Self::dynamics(&self.state, force);
        let terminated = Self::is_terminal(&self.state);
        let reward = match (self.sutton_barto_reward, terminated) {
            (false, _) => 1.0,
            (true, false) => 0.0,
            (true, true) => -1.0,
        };
        let truncated = self.clock.tick(terminated);
        Ok(Step {
            observation: self.observation(),
            reward,
            terminated,
            truncated,
        })
    }

    /// Sets `[x, x_dot, theta, theta_dot]`; the step count of the episode is kept.
    fn set_state(&mut self, state: &[f64]) -> Result<(), EnvError> {
        self.state = state_array(state, "x, x_dot, theta, theta_dot")?;
        Ok(())
    }

    fn state(&self) -> Option<Vec<f64>> {
        Some(self.state.to_vec())
    }

    /// The terminal box for the position and angle, and +-3 m/s, +-3.5 rad/s (typical of
    /// balancing) for the velocities.
    fn observation_range(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        let high = vec![X_THRESHOLD, 3.0, THETA_THRESHOLD, 3.5];
        Some((high.iter().map(|h| -h).collect(), high))
    }
}
