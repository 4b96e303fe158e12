//! Gymnasium's `Acrobot-v1`: swing the tip of a two-link chain, actuated at the middle
//! joint, above a line.
//!
//! A port of `gymnasium/envs/classic_control/acrobot.py` (Gymnasium 1.4): the "book"
//! dynamics (Sutton and Barto), one fourth-order Runge-Kutta step of `dt = 0.2` s per step,
//! the same constants and operation order (including `x ** 2` as the C library's `pow`), so
//! that a trajectory replayed from the same state reproduces Gymnasium's to the last bit on
//! the same C library (see `envs/tests/classic.rs`).
//!
//! * **State** `[theta1, theta2, dtheta1, dtheta2]`: the angle of the first link from
//!   hanging down, of the second relative to the first, and their angular velocities; float64
//!   like Gymnasium's. After each step the angles are wrapped into `[-pi, pi]` and the
//!   velocities bounded to `[-4 pi, 4 pi]` and `[-9 pi, 9 pi]`.
//! * **Observation** `[cos theta1, sin theta1, cos theta2, sin theta2, dtheta1, dtheta2]`
//!   (Gymnasium casts it to float32; here it stays f64).
//! * **Actions** [`ActionSpace::Discrete`] with `n = 3`: torque -1, 0 or +1 on the middle
//!   joint (no torque noise, as Gymnasium's default).
//! * **Reward** -1.0 per step, 0.0 on the terminating step.
//! * **Terminated** when `-cos theta1 - cos(theta2 + theta1) > 1` (the tip is more than one
//!   link length above the pivot); **truncated** after `max_episode_steps` (500) steps, as
//!   Gymnasium's `TimeLimit`. No step is accepted after the episode ended: call
//!   [`Environment::reset`].
//! * **Reset**: each state component uniform in `[-0.1, 0.1)`, rounded to float32 as
//!   Gymnasium does (`.astype(np.float32)`).
//!
//! # Config
//!
//! ```toml
//! [env]
//! type = "Acrobot-v1"
//! # max_episode_steps = 500
//! ```

use super::common::{
    check_max_episode_steps, discrete_action, py_min_max, py_square, round_f32, state_array,
    uniform, EpisodeClock,
};
use gpstps_core::StpsRng;
use gpstps_core::{Action, ActionSpace, EnvError, EnvSpec, Environment, Step, TickContext};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Gymnasium's id, the `type` of the config's `[env]` table.
pub const ID: &str = "Acrobot-v1";
/// Gymnasium's time limit for `Acrobot-v1`.
pub const MAX_EPISODE_STEPS: usize = 500;
/// Integration time step (s).
pub const DT: f64 = 0.2;
/// Length of the first link (m).
pub const LINK_LENGTH_1: f64 = 1.0;
/// Mass of the first link (kg).
pub const LINK_MASS_1: f64 = 1.0;
/// Mass of the second link (kg).
pub const LINK_MASS_2: f64 = 1.0;
/// Position of the centre of mass of the first link (m).
pub const LINK_COM_POS_1: f64 = 0.5;
/// Position of the centre of mass of the second link (m).
pub const LINK_COM_POS_2: f64 = 0.5;
/// Moment of inertia of both links.
pub const LINK_MOI: f64 = 1.0;
/// Bound of the first joint's angular velocity.
pub const MAX_VEL_1: f64 = 4.0 * PI;
/// Bound of the second joint's angular velocity.
pub const MAX_VEL_2: f64 = 9.0 * PI;
/// The torques of actions 0, 1 and 2.
pub const AVAIL_TORQUE: [f64; 3] = [-1.0, 0.0, 1.0];
/// Half-width of the uniform initial-state distribution, every component.
pub const RESET_HALF_WIDTH: f64 = 0.1;
/// Acceleration of gravity used by the dynamics.
pub const GRAVITY: f64 = 9.8;

fn default_max_episode_steps() -> usize {
    MAX_EPISODE_STEPS
}

/// Settings of `Acrobot-v1`: the `[env]` table with `type = "Acrobot-v1"`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AcrobotSpec {
    /// Steps after which the episode is truncated (Gymnasium's `TimeLimit`: 500).
    #[serde(default = "default_max_episode_steps")]
    pub max_episode_steps: usize,
}

impl Default for AcrobotSpec {
    /// Gymnasium's `Acrobot-v1`.
    fn default() -> Self {
        Self {
            max_episode_steps: MAX_EPISODE_STEPS,
        }
    }
}

impl AcrobotSpec {
    /// Check the settings and build the environment (as after `reset(0)`).
    pub fn build(&self) -> Result<Acrobot, EnvError> {
        check_max_episode_steps(self.max_episode_steps)?;
        let mut env = Acrobot {
            clock: EpisodeClock::new(self.max_episode_steps),
            state: [0.0; 4],
        };
        env.reset(0);
        Ok(env)
    }
}

gpstps_core::register!(Env AcrobotSpec as "Acrobot-v1": "Gymnasium's Acrobot-v1, step for step"; example = AcrobotSpec::default());

#[typetag::serde(name = "Acrobot-v1")]
impl EnvSpec for AcrobotSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        Ok(Box::new(self.build()?))
    }

    fn describe(&self) -> String {
        format!(
            "{ID} (Gymnasium acrobot, book dynamics), {} steps max",
            self.max_episode_steps
        )
    }
}

/// Gymnasium's `wrap(x, m, M)`: add or subtract `M - m` until `m <= x <= M`.
pub fn wrap(mut x: f64, m: f64, big_m: f64) -> f64 {
    let diff = big_m - m;
    while x > big_m {
        x -= diff;
    }
    while x < m {
        x += diff;
    }
    x
}

/// Gymnasium's `bound(x, m, M)`: `min(max(x, m), M)`.
pub fn bound(x: f64, m: f64, big_m: f64) -> f64 {
    py_min_max(x, m, big_m)
}

/// The time derivative of `[theta1, theta2, dtheta1, dtheta2, torque]` under the book
/// dynamics (Gymnasium's `_dsdt`), in its operation order.
pub fn dsdt(s: &[f64; 5]) -> [f64; 5] {
    let m1 = LINK_MASS_1;
    let m2 = LINK_MASS_2;
    let l1 = LINK_LENGTH_1;
    let lc1 = LINK_COM_POS_1;
    let lc2 = LINK_COM_POS_2;
    let i1 = LINK_MOI;
    let i2 = LINK_MOI;
    let g = GRAVITY;
    let [theta1, theta2, dtheta1, dtheta2, a] = *s;
    let d1 = m1 * py_square(lc1)
        + m2 * (py_square(l1) + py_square(lc2) + 2.0 * l1 * lc2 * theta2.cos())
        + i1
        + i2;
    let d2 = m2 * (py_square(lc2) + l1 * lc2 * theta2.cos()) + i2;
    let phi2 = m2 * lc2 * g * (theta1 + theta2 - PI / 2.0).cos();
    let phi1 = -m2 * l1 * lc2 * py_square(dtheta2) * theta2.sin()
        - 2.0 * m2 * l1 * lc2 * dtheta2 * dtheta1 * theta2.sin()
        + (m1 * lc1 + m2 * l1) * g * (theta1 - PI / 2.0).cos()
        + phi2;
    let ddtheta2 = (a + d2 / d1 * phi1 - m2 * l1 * lc2 * py_square(dtheta1) * theta2.sin() - phi2)
        / (m2 * py_square(lc2) + i2 - py_square(d2) / d1);
    let ddtheta1 = -(d2 * ddtheta2 + phi1) / d1;
    [dtheta1, dtheta2, ddtheta1, ddtheta2, 0.0]
}

/// One step of Gymnasium's `rk4` over `[0, dt]` (the torque is the fifth component).
pub fn rk4(y0: &[f64; 5], dt: f64) -> [f64; 5] {
    let dt2 = dt / 2.0;
    let shifted = |k: &[f64; 5], h: f64| -> [f64; 5] { std::array::from_fn(|i| y0[i] + h * k[i]) };
    let k1 = dsdt(y0);
    let k2 = dsdt(&shifted(&k1, dt2));
    let k3 = dsdt(&shifted(&k2, dt2));
    let k4 = dsdt(&shifted(&k3, dt));
    let w = dt / 6.0;
    std::array::from_fn(|i| y0[i] + w * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// The acrobot, built by [`AcrobotSpec`]. See the [module docs](self).
#[derive(Clone, Debug)]
pub struct Acrobot {
    clock: EpisodeClock,
    state: [f64; 4],
}

impl Acrobot {
    /// The observation of the current state,
    /// `[cos theta1, sin theta1, cos theta2, sin theta2, dtheta1, dtheta2]`.
    pub fn observation(&self) -> Vec<f64> {
        let [t1, t2, d1, d2] = self.state;
        vec![t1.cos(), t1.sin(), t2.cos(), t2.sin(), d1, d2]
    }

    /// Steps taken in the episode so far.
    pub fn ticks(&self) -> usize {
        self.clock.ticks()
    }

    /// Whether `[theta1, theta2, dtheta1, dtheta2]` is terminal: the tip above the line.
    pub fn is_terminal(state: &[f64; 4]) -> bool {
        -state[0].cos() - (state[1] + state[0]).cos() > 1.0
    }
}

impl Environment for Acrobot {
    fn action_names(&self) -> Vec<String> {
        ["torque -1", "torque 0", "torque +1"]
            .map(String::from)
            .to_vec()
    }

    fn observation_dim(&self) -> usize {
        6
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete { n: 3 }
    }

    fn reset(&mut self, seed: u64) -> Vec<f64> {
        let mut rng = StpsRng::seed_from_u64(seed);
        for v in &mut self.state {
            let x = uniform(&mut rng, -RESET_HALF_WIDTH, RESET_HALF_WIDTH);
            *v = round_f32(x);
        }
        self.clock.reset();
        self.observation()
    }

    fn step(&mut self, action: &Action, _ctx: &TickContext) -> Result<Step, EnvError> {
        self.clock.check_running(ID)?;
        let a = discrete_action(action, 3, "Discrete(0) (torque -1), 1 (0) or 2 (+1)")?;
        let [t1, t2, d1, d2] = self.state;
        let ns = rk4(&[t1, t2, d1, d2, AVAIL_TORQUE[a]], DT);
        self.state = [
            wrap(ns[0], -PI, PI),
            wrap(ns[1], -PI, PI),
            bound(ns[2], -MAX_VEL_1, MAX_VEL_1),
            bound(ns[3], -MAX_VEL_2, MAX_VEL_2),
        ];
        let terminated = Self::is_terminal(&self.state);
        let reward = if terminated { 0.0 } else { -1.0 };
        let truncated = self.clock.tick(terminated);
        Ok(Step {
            observation: self.observation(),
            reward,
            terminated,
            truncated,
        })
    }

    /// Sets `[theta1, theta2, dtheta1, dtheta2]` (not wrapped or bounded); the step count
    /// of the episode is kept.
    fn set_state(&mut self, state: &[f64]) -> Result<(), EnvError> {
        self.state = state_array(state, "theta1, theta2, dtheta1, dtheta2")?;
        Ok(())
    }

    fn state(&self) -> Option<Vec<f64>> {
        Some(self.state.to_vec())
    }

    /// Gymnasium's observation box: `[-1, -1, -1, -1, -4 pi, -9 pi]` to its negative.
    fn observation_range(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        let high = vec![1.0, 1.0, 1.0, 1.0, MAX_VEL_1, MAX_VEL_2];
        Some((high.iter().map(|h| -h).collect(), high))
    }
}
