//! Gymnasium's `MountainCar-v0`: drive an underpowered car up a hill by rocking it, with
//! three discrete actions.
//!
//! A port of `gymnasium/envs/classic_control/mountain_car.py` (Gymnasium 1.4) with the same
//! constants, equations and operation order, so that a trajectory replayed from the same
//! state reproduces Gymnasium's to the last bit on the same C library (see
//! `envs/tests/classic.rs`).
//!
//! * **State and observation** `[position, velocity]`, float64 like Gymnasium's state (its
//!   observation is the state cast to float32). Positions in `[-1.2, 0.6]`, velocities in
//!   `[-0.07, 0.07]`.
//! * **Actions** [`ActionSpace::Discrete`] with `n = 3`: 0 accelerates left, 1 not at all,
//!   2 right.
//! * **Dynamics**: `velocity += (action - 1) * 0.001 + cos(3 position) * (-0.0025)`, clipped
//!   to `[-0.07, 0.07]`; `position += velocity`, clipped to `[-1.2, 0.6]`; at the left wall
//!   (`position == -1.2`) a negative velocity is reset to 0.
//! * **Reward** -1.0 per step.
//! * **Terminated** when `position >= 0.5` and `velocity >= goal_velocity` (0);
//!   **truncated** after `max_episode_steps` (200) steps, as Gymnasium's `TimeLimit`. No step
//!   is accepted after the episode ended: call [`Environment::reset`].
//! * **Reset**: position uniform in `[-0.6, -0.4)`, velocity 0.
//!
//! # Config
//!
//! ```toml
//! [env]
//! type = "MountainCar-v0"
//! # max_episode_steps = 200
//! # goal_velocity = 0.0
//! ```

use super::common::{
    check_finite, check_max_episode_steps, discrete_action, state_array, uniform, EpisodeClock,
};
use gpstps_core::StpsRng;
use gpstps_core::{Action, ActionSpace, EnvError, EnvSpec, Environment, Step, TickContext};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

/// Gymnasium's id, the `type` of the config's `[env]` table.
pub const ID: &str = "MountainCar-v0";
/// Gymnasium's time limit for `MountainCar-v0`.
pub const MAX_EPISODE_STEPS: usize = 200;
/// The left wall.
pub const MIN_POSITION: f64 = -1.2;
/// The right end of the track.
pub const MAX_POSITION: f64 = 0.6;
/// Bound of the velocity.
pub const MAX_SPEED: f64 = 0.07;
/// The position to reach.
pub const GOAL_POSITION: f64 = 0.5;
/// Acceleration of the engine per step.
pub const FORCE: f64 = 0.001;
/// Gravity's coefficient.
pub const GRAVITY: f64 = 0.0025;
/// Range of the initial position (uniform); the initial velocity is 0.
pub const RESET_POSITION: (f64, f64) = (-0.6, -0.4);

fn default_max_episode_steps() -> usize {
    MAX_EPISODE_STEPS
}

/// Settings of `MountainCar-v0`: the `[env]` table with `type = "MountainCar-v0"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MountainCarSpec {
    /// Steps after which the episode is truncated (Gymnasium's `TimeLimit`: 200).
    #[serde(default = "default_max_episode_steps")]
    pub max_episode_steps: usize,
    /// The velocity the car must have at the goal, Gymnasium's `goal_velocity` (0); finite.
    #[serde(default)]
    pub goal_velocity: f64,
}

impl Default for MountainCarSpec {
    /// Gymnasium's `MountainCar-v0`.
    fn default() -> Self {
        Self {
            max_episode_steps: MAX_EPISODE_STEPS,
            goal_velocity: 0.0,
        }
    }
}

impl MountainCarSpec {
    /// Check the settings and build the environment (as after `reset(0)`).
    pub fn build(&self) -> Result<MountainCar, EnvError> {
        check_max_episode_steps(self.max_episode_steps)?;
        check_finite("goal_velocity", self.goal_velocity)?;
        let mut env = MountainCar {
            goal_velocity: self.goal_velocity,
            clock: EpisodeClock::new(self.max_episode_steps),
            state: [0.0; 2],
        };
        env.reset(0);
        Ok(env)
    }
}

gpstps_core::register!(Env MountainCarSpec as "MountainCar-v0": "Gymnasium's MountainCar-v0, step for step"; example = MountainCarSpec::default());

#[typetag::serde(name = "MountainCar-v0")]
impl EnvSpec for MountainCarSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        Ok(Box::new(self.build()?))
    }

    fn describe(&self) -> String {
        format!(
            "{ID} (Gymnasium mountain car, discrete), goal velocity {}, {} steps max",
            self.goal_velocity, self.max_episode_steps
        )
    }
}

/// The mountain car with discrete actions, built by [`MountainCarSpec`]. See the
/// [module docs](self).
#[derive(Clone, Debug)]
pub struct MountainCar {
    goal_velocity: f64,
    clock: EpisodeClock,
    state: [f64; 2],
}

impl MountainCar {
    /// The observation of the current state: the state itself.
    pub fn observation(&self) -> Vec<f64> {
        self.state.to_vec()
    }

    /// Steps taken in the episode so far.
    pub fn ticks(&self) -> usize {
        self.clock.ticks()
    }
}

impl Environment for MountainCar {
    fn action_names(&self) -> Vec<String> {
        ["accelerate left", "coast", "accelerate right"]
            .map(String::from)
            .to_vec()
    }

    fn observation_dim(&self) -> usize {
        2
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete { n: 3 }
    }

    fn reset(&mut self, seed: u64) -> Vec<f64> {
        let mut rng = StpsRng::seed_from_u64(seed);
        self.state = [uniform(&mut rng, RESET_POSITION.0, RESET_POSITION.1), 0.0];
        self.clock.reset();
        self.observation()
    }

    fn step(&mut self, action: &Action, _ctx: &TickContext) -> Result<Step, EnvError> {
        self.clock.check_running(ID)?;
        let a = discrete_action(action, 3, "Discrete(0) (left), 1 (none) or 2 (right)")?;
        let [mut position, mut velocity] = self.state;
        velocity += (a as f64 - 1.0) * FORCE + (3.0 * position).cos() * (-GRAVITY);
        velocity = velocity.clamp(-MAX_SPEED, MAX_SPEED);
        position += velocity;
        position = position.clamp(MIN_POSITION, MAX_POSITION);
        if position == MIN_POSITION && velocity < 0.0 {
            velocity = 0.0;
        }
        let terminated = position >= GOAL_POSITION && velocity >= self.goal_velocity;
        self.state = [position, velocity];
        let truncated = self.clock.tick(terminated);
        Ok(Step {
            observation: self.observation(),
            reward: -1.0,
            terminated,
            truncated,
        })
    }

    /// Sets `[position, velocity]`; the step count of the episode is kept.
    fn set_state(&mut self, state: &[f64]) -> Result<(), EnvError> {
        self.state = state_array(state, "position, velocity")?;
        Ok(())
    }

    fn state(&self) -> Option<Vec<f64>> {
        Some(self.state.to_vec())
    }

    /// Gymnasium's observation box: `[-1.2, -0.07]` to `[0.6, 0.07]`.
    fn observation_range(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        Some((
            vec![MIN_POSITION, -MAX_SPEED],
            vec![MAX_POSITION, MAX_SPEED],
        ))
    }
}
