//! Gymnasium's classic-control benchmarks, ported faithfully.
//!
//! | config `type`              | spec                          | environment              |
//! |----------------------------|-------------------------------|--------------------------|
//! | `CartPole-v1`              | [`CartPoleSpec`]              | [`CartPole`]             |
//! | `Pendulum-v1`              | [`PendulumSpec`]              | [`Pendulum`]             |
//! | `MountainCar-v0`           | [`MountainCarSpec`]           | [`MountainCar`]          |
//! | `MountainCarContinuous-v0` | [`MountainCarContinuousSpec`] | [`MountainCarContinuous`]|
//! | `Acrobot-v1`               | [`AcrobotSpec`]               | [`Acrobot`]              |
//!
//! Each port keeps Gymnasium 1.4's constants, equations, integrator, clipping, bounds,
//! initial-state ranges, rewards and termination rule, and its operation order, so that
//! replaying Gymnasium's actions from Gymnasium's state gives Gymnasium's trajectory
//! (checked against recorded fixtures by `envs/tests/classic.rs`; the recorder is
//! `scripts/gymnasium_fixtures.py`). What differs:
//!
//! * **Time limit inside.** Gymnasium's `TimeLimit` wrapper (applied by `gymnasium.make`) is
//!   part of each environment: step `max_episode_steps` (a config field with Gymnasium's
//!   default) returns `truncated = true`, also when it is terminal.
//! * **Nothing after the end.** A step after a terminated or truncated one is an error
//!   ([`EnvError::Other`](gpstps_core::EnvError::Other)); call `reset`. (Gymnasium keeps
//!   stepping: CartPole warns and pays 0.0.)
//! * **Seeds.** `reset(seed)` draws the initial state from a `StpsRng` (ChaCha12) seeded with `seed`,
//!   with Gymnasium's distribution but not numpy's numbers; to replay a Gymnasium episode,
//!   `reset` then `set_state` with Gymnasium's `env.unwrapped.state`.
//! * **Observations in f64.** Gymnasium returns float32 observations computed from its
//!   state; these are the same values before the cast to float32.
//! * **Actions.** Continuous actions are taken as float64 (as Gymnasium fed a float64 array)
//!   and clipped as Gymnasium clips them; non-finite ones are refused
//!   ([`EnvError::BadAction`](gpstps_core::EnvError::BadAction)), as are discrete indices out
//!   of range.
//!
//! The self-triggered engine holds an action over several ticks; every tick is one
//! Gymnasium step (the [`TickContext`](gpstps_core::TickContext) is not used).
//! A freshly built environment is in the state `reset(0)` gives.

mod common;

pub mod acrobot;
pub mod cartpole;
pub mod mountain_car;
pub mod mountain_car_continuous;
pub mod pendulum;

pub use acrobot::{Acrobot, AcrobotSpec};
pub use cartpole::{CartPole, CartPoleSpec};
pub use mountain_car::{MountainCar, MountainCarSpec};
pub use mountain_car_continuous::{MountainCarContinuous, MountainCarContinuousSpec};
pub use pendulum::{Pendulum, PendulumSpec};
