//! Helpers shared by the classic-control ports: config checks, action decoding, the episode
//! clock (Gymnasium's `TimeLimit`), and the few numerical primitives whose rounding must
//! follow Python's and numpy's to reproduce Gymnasium's trajectories bit for bit.

pub(crate) use crate::checks::discrete_action;
use gpstps_core::StpsRng;
use gpstps_core::{Action, EnvError};
use rand::RngExt;

/// A [`EnvError::BadConfig`] for `field`.
pub(crate) fn bad(field: &str, message: String) -> EnvError {
    EnvError::BadConfig {
        field: field.to_string(),
        message,
    }
}

/// `max_episode_steps` must be at least 1.
pub(crate) fn check_max_episode_steps(value: usize) -> Result<(), EnvError> {
    if value == 0 {
        Err(bad("max_episode_steps", "must be at least 1".into()))
    } else {
        Ok(())
    }
}

/// A parameter that must be a finite number.
pub(crate) fn check_finite(field: &str, value: f64) -> Result<(), EnvError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(bad(field, format!("is {value}; must be finite")))
    }
}

/// The value of a one-dimensional continuous action. It must be finite (Gymnasium would let
/// a NaN through into the state); out-of-bounds values are the environment's to clip.
pub(crate) fn scalar_action(action: &Action, what: &str) -> Result<f64, EnvError> {
    match action {
        Action::Continuous(v) if v.len() == 1 && v[0].is_finite() => Ok(v[0]),
        other => Err(EnvError::BadAction {
            action: other.to_string(),
            message: format!("this environment takes {what}, a finite one-element vector"),
        }),
    }
}

/// A state for `set_state`: exactly `N` finite numbers, named by `names` in errors.
pub(crate) fn state_array<const N: usize>(
    state: &[f64],
    names: &str,
) -> Result<[f64; N], EnvError> {
    let array: [f64; N] = state.try_into().map_err(|_| {
        EnvError::Other(format!(
            "set_state takes {N} numbers [{names}], got {}",
            state.len()
        ))
    })?;
    if array.iter().any(|v| !v.is_finite()) {
        return Err(EnvError::Other(format!(
            "set_state takes finite numbers [{names}], got {state:?}"
        )));
    }
    Ok(array)
}

/// A uniform draw from `[low, high)`, as numpy's `uniform(low, high)` (not the same stream).
pub(crate) fn uniform(rng: &mut StpsRng, low: f64, high: f64) -> f64 {
    rng.random_range(low..high)
}

/// Counts the steps of an episode and applies the time limit, as Gymnasium's `TimeLimit`
/// wrapper does: step `max_episode_steps` (1-based) is truncated, whether or not it is also
/// terminal. Unlike Gymnasium, no step is accepted after the episode ended.
#[derive(Clone, Debug)]
pub(crate) struct EpisodeClock {
    max_episode_steps: usize,
    ticks: usize,
    done: bool,
}

impl EpisodeClock {
    pub(crate) fn new(max_episode_steps: usize) -> Self {
        Self {
            max_episode_steps,
            ticks: 0,
            done: false,
        }
    }

    /// Start a new episode.
    pub(crate) fn reset(&mut self) {
        self.ticks = 0;
        self.done = false;
    }

    /// Refuse a step after the end of the episode.
    pub(crate) fn check_running(&self, env: &str) -> Result<(), EnvError> {
        if self.done {
            Err(EnvError::Other(format!(
                "{env}: step called after the episode ended (terminated or truncated after \
                 {} steps); call reset first",
                self.ticks
            )))
        } else {
            Ok(())
        }
    }

    /// Count a step that reached a terminal state or not; returns `truncated`.
    pub(crate) fn tick(&mut self, terminated: bool) -> bool {
        self.ticks += 1;
        let truncated = self.ticks >= self.max_episode_steps;
        self.done = terminated || truncated;
        truncated
    }

    /// Steps taken in the episode so far.
    pub(crate) fn ticks(&self) -> usize {
        self.ticks
    }
}

/// `x` rounded to the nearest float32 (numpy's cast to `np.float32`), widened back to f64.
pub(crate) fn round_f32(x: f64) -> f64 {
    f64::from(x as f32)
}

/// `x ** 2` as Python and numpy compute it for a float64: the C library's `pow(x, 2.0)`.
///
/// glibc's `pow` is not correctly rounded, so for about one argument in a thousand it differs
/// by one ulp from `x * x` (which LLVM would otherwise substitute for `pow(x, 2.0)`; the
/// `black_box` keeps the library call). Gymnasium's Pendulum cost and Acrobot dynamics use
/// `**2` on float64 values; CartPole uses `np.square`, which is `x * x`.
pub(crate) fn py_square(x: f64) -> f64 {
    x.powf(std::hint::black_box(2.0))
}

/// Python's (and numpy's) float `a % b`: the remainder with the sign of `b`.
pub(crate) fn py_mod(a: f64, b: f64) -> f64 {
    let m = a % b;
    if m == 0.0 {
        0.0_f64.copysign(b)
    } else if (b < 0.0) != (m < 0.0) {
        m + b
    } else {
        m
    }
}

/// Python's `min(max(x, low), high)` (what Gymnasium's Acrobot `bound` and
/// MountainCarContinuous's action clip compute).
pub(crate) fn py_min_max(x: f64, low: f64, high: f64) -> f64 {
    let m = if low > x { low } else { x };
    if high < m {
        high
    } else {
        m
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn py_square_is_the_library_pow() {
        // A case where glibc's pow(x, 2) and x * x differ by one ulp (checked against
        // Python's `x ** 2` and numpy's `np.float64(x) ** 2`: 0.043780678895126844).
        let x = -0.2092383303678531_f64;
        let libm = py_square(x);
        assert_eq!(x * x, 0.04378067889512684);
        #[cfg(all(target_os = "linux", target_env = "gnu"))]
        assert_eq!(libm, 0.043780678895126844, "glibc's pow(x, 2)");
        assert!((libm - x * x).abs() <= f64::EPSILON * libm);
        assert_eq!(py_square(3.0), 9.0);
        assert_eq!(py_square(-0.5), 0.25);
    }

    #[test]
    fn py_mod_follows_python() {
        assert_eq!(py_mod(5.5, 2.0), 1.5);
        assert_eq!(py_mod(-5.5, 2.0), 0.5);
        assert_eq!(py_mod(5.5, -2.0), -0.5);
        assert!(py_mod(-4.0, 2.0) == 0.0 && py_mod(-4.0, 2.0).is_sign_positive());
        let two_pi = 2.0 * std::f64::consts::PI;
        assert_eq!(
            py_mod(-0.1 + std::f64::consts::PI, two_pi),
            -0.1 + std::f64::consts::PI
        );
    }

    #[test]
    fn py_min_max_clips() {
        assert_eq!(py_min_max(2.0, -1.0, 1.0), 1.0);
        assert_eq!(py_min_max(-2.0, -1.0, 1.0), -1.0);
        assert_eq!(py_min_max(0.25, -1.0, 1.0), 0.25);
    }
}
