//! Gymnasium's `MountainCarContinuous-v0`: the mountain car with a continuous force.
//!
//! A port of `gymnasium/envs/classic_control/continuous_mountain_car.py` (Gymnasium 1.4)
//! with the same constants and equations, so that a trajectory replayed from the same state
//! and float64 actions reproduces Gymnasium's to the last bit on the same C library (see
//! `envs/tests/classic.rs`).
//!
//! * **State and observation** `[position, velocity]`. Positions in `[-1.2, 0.6]`,
//!   velocities in `[-0.07, 0.07]`.
//! * **Actions** [`ActionSpace::Continuous`] in `[-1, 1]`, one dimension; values outside are
//!   clipped for the dynamics (the reward uses the unclipped value, as in Gymnasium).
//!   Non-finite actions are refused.
//! * **Dynamics**: `velocity += clip(a) * 0.0015 - 0.0025 cos(3 position)`, clipped to
//!   `[-0.07, 0.07]`; `position += velocity`, clipped to `[-1.2, 0.6]`; at the left wall a
//!   negative velocity is reset to 0.
//! * **Reward** `-0.1 a^2` per step, plus 100 on the terminating step.
//! * **Terminated** when `position >= 0.45` and `velocity >= goal_velocity` (0);
//!   **truncated** after `max_episode_steps` (999) steps, as Gymnasium's `TimeLimit`. No step
//!   is accepted after the episode ended: call [`Environment::reset`].
//! * **Reset**: position uniform in `[-0.6, -0.4)`, velocity 0.
//!
//! # Float32, as in Gymnasium
//!
//! Gymnasium stores this environment's state as a float32 array after every step (after
//! `reset` it is float64), and numpy's promotion rules (NumPy 2, NEP 50) then decide, term
//! by term, whether a step computes in float32 or float64: a float32 state value combined
//! with a Python float stays float32, with a float64 becomes float64. Which one happens
//! depends on whether the action was clipped (the clip returns the Python float bound) and
//! whether the velocity hit its bound. This port follows those rules exactly (a small
//! model of numpy's scalar kinds), so its states are float32 values after every step,
//! bit-identical to Gymnasium's; [`Environment::state`] and the observation return them
//! widened to f64. [`Environment::reset`] gives a float64 state, like Gymnasium's `reset`;
//! [`Environment::set_state`] takes a state of float32 values (both entries exactly
//! representable in float32, as every state after a step is) as Gymnasium's float32 state and
//! any other as a float64 one, so that `set_state(state())` changes nothing.
//!
//! # Config
//!
//! ```toml
//! [env]
//! type = "MountainCarContinuous-v0"
//! # max_episode_steps = 999
//! # goal_velocity = 0.0
//! ```

use super::common::{
    check_finite, check_max_episode_steps, py_min_max, py_square, round_f32, scalar_action,
    state_array, uniform, EpisodeClock,
};
use gpstps_core::StpsRng;
use gpstps_core::{Action, ActionSpace, EnvError, EnvSpec, Environment, Step, TickContext};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

/// Gymnasium's id, the `type` of the config's `[env]` table.
pub const ID: &str = "MountainCarContinuous-v0";
/// Gymnasium's time limit for `MountainCarContinuous-v0`.
pub const MAX_EPISODE_STEPS: usize = 999;
/// Lower bound of the action.
pub const MIN_ACTION: f64 = -1.0;
/// Upper bound of the action.
pub const MAX_ACTION: f64 = 1.0;
/// The left wall.
pub const MIN_POSITION: f64 = -1.2;
/// The right end of the track.
pub const MAX_POSITION: f64 = 0.6;
/// Bound of the velocity.
pub const MAX_SPEED: f64 = 0.07;
/// The position to reach (0.45 here, 0.5 in the discrete version).
pub const GOAL_POSITION: f64 = 0.45;
/// Acceleration per unit of action.
pub const POWER: f64 = 0.0015;
/// Gravity's coefficient.
pub const GRAVITY: f64 = 0.0025;
/// Reward of reaching the goal.
pub const GOAL_REWARD: f64 = 100.0;
/// Range of the initial position (uniform); the initial velocity is 0.
pub const RESET_POSITION: (f64, f64) = (-0.6, -0.4);

fn default_max_episode_steps() -> usize {
    MAX_EPISODE_STEPS
}

/// Settings of `MountainCarContinuous-v0`: the `[env]` table with
/// `type = "MountainCarContinuous-v0"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MountainCarContinuousSpec {
    /// Steps after which the episode is truncated (Gymnasium's `TimeLimit`: 999).
    #[serde(default = "default_max_episode_steps")]
    pub max_episode_steps: usize,
    /// The velocity the car must have at the goal, Gymnasium's `goal_velocity` (0); finite.
    #[serde(default)]
    pub goal_velocity: f64,
}

impl Default for MountainCarContinuousSpec {
    /// Gymnasium's `MountainCarContinuous-v0`.
    fn default() -> Self {
        Self {
            max_episode_steps: MAX_EPISODE_STEPS,
            goal_velocity: 0.0,
        }
    }
}

impl MountainCarContinuousSpec {
    /// Check the settings and build the environment (as after `reset(0)`).
    pub fn build(&self) -> Result<MountainCarContinuous, EnvError> {
        check_max_episode_steps(self.max_episode_steps)?;
        check_finite("goal_velocity", self.goal_velocity)?;
        let mut env = MountainCarContinuous {
            goal_velocity: self.goal_velocity,
            clock: EpisodeClock::new(self.max_episode_steps),
            state: [0.0; 2],
            state_is_f32: false,
        };
        env.reset(0);
        Ok(env)
    }
}

gpstps_core::register!(Env MountainCarContinuousSpec as "MountainCarContinuous-v0": "Gymnasium's MountainCarContinuous-v0, step for step"; example = MountainCarContinuousSpec::default());

#[typetag::serde(name = "MountainCarContinuous-v0")]
impl EnvSpec for MountainCarContinuousSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        Ok(Box::new(self.build()?))
    }

    fn describe(&self) -> String {
        format!(
            "{ID} (Gymnasium mountain car, continuous), goal velocity {}, {} steps max",
            self.goal_velocity, self.max_episode_steps
        )
    }
}

/// What kind of number numpy holds in a step of Gymnasium's code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// A numpy float64 (strong).
    F64,
    /// A numpy float32 (strong).
    F32,
    /// A Python float or int (weak: takes the other operand's kind).
    Py,
}

/// A scalar of Gymnasium's step with its numpy kind; `value` is exact (an f32 value when
/// the kind is [`Kind::F32`]).
#[derive(Clone, Copy, Debug)]
struct Num {
    value: f64,
    kind: Kind,
}

impl Num {
    fn py(value: f64) -> Self {
        Self {
            value,
            kind: Kind::Py,
        }
    }

    fn of(value: f64, kind: Kind) -> Self {
        let value = if kind == Kind::F32 {
            round_f32(value)
        } else {
            value
        };
        Self { value, kind }
    }

    /// A binary operation under NEP 50: float64 wins, then float32 (a Python operand is
    /// converted to float32 and the operation is done in float32), else Python floats.
    fn op(self, other: Num, op64: fn(f64, f64) -> f64, op32: fn(f32, f32) -> f32) -> Num {
        use Kind::*;
        match (self.kind, other.kind) {
            (F64, _) | (_, F64) => Num::of(op64(self.value, other.value), F64),
            (F32, _) | (_, F32) => Num {
                value: f64::from(op32(self.value as f32, other.value as f32)),
                kind: F32,
            },
            (Py, Py) => Num::py(op64(self.value, other.value)),
        }
    }

    fn add(self, other: Num) -> Num {
        self.op(other, |a, b| a + b, |a, b| a + b)
    }

    fn sub(self, other: Num) -> Num {
        self.op(other, |a, b| a - b, |a, b| a - b)
    }

    fn mul(self, other: Num) -> Num {
        self.op(other, |a, b| a * b, |a, b| a * b)
    }

    /// Compare with a Python float: a float32 compares with the float converted to float32.
    fn cmp(self, literal: f64, test: fn(f64, f64) -> bool) -> bool {
        if self.kind == Kind::F32 {
            test(self.value, round_f32(literal))
        } else {
            test(self.value, literal)
        }
    }
}

/// The continuous mountain car, built by [`MountainCarContinuousSpec`]. See the
/// [module docs](self).
#[derive(Clone, Debug)]
pub struct MountainCarContinuous {
    goal_velocity: f64,
    clock: EpisodeClock,
    state: [f64; 2],
    /// Whether Gymnasium would hold the state as float32 (after a step) or float64.
    state_is_f32: bool,
}

impl MountainCarContinuous {
    /// The observation of the current state: the state itself.
    pub fn observation(&self) -> Vec<f64> {
        self.state.to_vec()
    }

    /// Steps taken in the episode so far.
    pub fn ticks(&self) -> usize {
        self.clock.ticks()
    }

    /// Gymnasium's step on `state` with action `action` (unclipped); returns the new state
    /// (float32 values) and whether it is terminal.
    fn dynamics(&self, action: f64) -> ([f64; 2], bool) {
        let kind = if self.state_is_f32 {
            Kind::F32
        } else {
            Kind::F64
        };
        let position = Num::of(self.state[0], kind);
        let velocity = Num::of(self.state[1], kind);
        // `min(max(action[0], min_action), max_action)`: the Python float bound when clipped.
        let clipped = py_min_max(action, MIN_ACTION, MAX_ACTION);
        let force = if clipped == action {
            Num::of(action, Kind::F64)
        } else {
            Num::py(clipped)
        };
        // `velocity += force * power - 0.0025 * math.cos(3 * position)`
        let three_position = Num::py(3.0).mul(position);
        let gravity = Num::py(GRAVITY * three_position.value.cos());
        let mut velocity = velocity.add(force.mul(Num::py(POWER)).sub(gravity));
        if velocity.cmp(MAX_SPEED, |a, b| a > b) {
            velocity = Num::py(MAX_SPEED);
        }
        if velocity.cmp(-MAX_SPEED, |a, b| a < b) {
            velocity = Num::py(-MAX_SPEED);
        }
        let mut position = position.add(velocity);
        if position.cmp(MAX_POSITION, |a, b| a > b) {
            position = Num::py(MAX_POSITION);
        }
        if position.cmp(MIN_POSITION, |a, b| a < b) {
            position = Num::py(MIN_POSITION);
        }
        if position.cmp(MIN_POSITION, |a, b| a == b) && velocity.cmp(0.0, |a, b| a < b) {
            velocity = Num::py(0.0);
        }
        let terminated = position.cmp(GOAL_POSITION, |a, b| a >= b)
            && velocity.cmp(self.goal_velocity, |a, b| a >= b);
        let state = [round_f32(position.value), round_f32(velocity.value)];
        (state, terminated)
    }
}

impl Environment for MountainCarContinuous {
    fn action_names(&self) -> Vec<String> {
        ["force"].map(String::from).to_vec()
    }

    fn observation_dim(&self) -> usize {
        2
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Continuous {
            low: vec![MIN_ACTION],
            high: vec![MAX_ACTION],
        }
    }

    fn reset(&mut self, seed: u64) -> Vec<f64> {
        let mut rng = StpsRng::seed_from_u64(seed);
        self.state = [uniform(&mut rng, RESET_POSITION.0, RESET_POSITION.1), 0.0];
        self.state_is_f32 = false;
        self.clock.reset();
        self.observation()
    }

    fn step(&mut self, action: &Action, _ctx: &TickContext) -> Result<Step, EnvError> {
        self.clock.check_running(ID)?;
        let a = scalar_action(action, "a force")?;
        let (state, terminated) = self.dynamics(a);
        self.state = state;
        self.state_is_f32 = true;
        let reward = (if terminated { GOAL_REWARD } else { 0.0 }) - py_square(a) * 0.1;
        let truncated = self.clock.tick(terminated);
        Ok(Step {
            observation: self.observation(),
            reward,
            terminated,
            truncated,
        })
    }

    /// Sets `[position, velocity]`; the step count of the episode is kept. A state of float32
    /// values (what [`Environment::state`] reports after a step) is held as Gymnasium's
    /// float32 state, any other as a float64 one (like Gymnasium's `reset`), so that
    /// `set_state(state())` leaves the next steps unchanged.
    fn set_state(&mut self, state: &[f64]) -> Result<(), EnvError> {
        self.state = state_array(state, "position, velocity")?;
        self.state_is_f32 = self.state.iter().all(|&v| round_f32(v) == v);
        Ok(())
    }

    fn state(&self) -> Option<Vec<f64>> {
        Some(self.state.to_vec())
    }

    /// Gymnasium's observation box: `[-1.2, -0.07]` to `[0.6, 0.07]` in float32, as the
    /// observations are (float32 `-1.2` is just below `-1.2`, which the clipped position
    /// reaches).
    fn observation_range(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        Some((
            vec![round_f32(MIN_POSITION), round_f32(-MAX_SPEED)],
            vec![round_f32(MAX_POSITION), round_f32(MAX_SPEED)],
        ))
    }
}
