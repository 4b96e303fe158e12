//! Return-weight transforms.
//!
//! The variational bound weights each decision by w_d = R(d) / J_old. The paper
//! assumes R >= 0; these transforms make weights non-negative for any returns.
//! Every transform returns weights normalised to mean 1 over the episodes given,
//! so that the GP noise variance keeps its meaning whatever the transform.

use crate::error::LearnError;
use serde::{Deserialize, Serialize};

/// How episode returns become non-negative weights.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReturnTransform {
    /// w ∝ R: the paper's weights; every return must be >= 0.
    Raw,
    /// w ∝ R - min R: the worst episode of the batch gets weight 0.
    ShiftMin,
    /// w ∝ exp((R - max R) / (temperature * std R)): a softmax of standardised returns.
    Exponential {
        /// Temperature in units of the returns' standard deviation.
        temperature: f64,
    },
    /// w ∝ exp(R / eta) with eta from the dual of REPS, so that the KL divergence
    /// between the weighted and the uniform distribution of episodes is at most `epsilon`.
    Reps {
        /// KL bound (nats).
        epsilon: f64,
    },
}

impl Default for ReturnTransform {
    fn default() -> Self {
        ReturnTransform::Reps { epsilon: 1.0 }
    }
}

/// Weights and what was needed to compute them.
#[derive(Clone, Debug, PartialEq)]
pub struct Weights {
    /// Non-negative, mean 1.
    pub values: Vec<f64>,
    /// The temperature used (for `Exponential` and `Reps`), in return units.
    pub temperature: Option<f64>,
}

impl Weights {
    /// Kish's effective sample size, (sum w)^2 / sum w^2.
    pub fn effective_size(&self) -> f64 {
        let s: f64 = self.values.iter().sum();
        let s2: f64 = self.values.iter().map(|w| w * w).sum();
        if s2 > 0.0 {
            s * s / s2
        } else {
            0.0
        }
    }
}

impl ReturnTransform {
    /// Check the parameters.
    pub fn validate(&self) -> Result<(), LearnError> {
        let bad = |field: &str, message: &str| {
            Err(LearnError::BadConfig {
                field: field.into(),
                message: message.into(),
            })
        };
        match self {
            ReturnTransform::Exponential { temperature }
                if !(temperature.is_finite() && *temperature > 0.0) =>
            {
                bad("transform.temperature", "must be a positive number")
            }
            ReturnTransform::Reps { epsilon } if !(epsilon.is_finite() && *epsilon > 0.0) => {
                bad("transform.epsilon", "must be a positive number")
            }
            _ => Ok(()),
        }
    }

    /// Weights for `returns`, normalised to mean 1.
    ///
    /// When all returns are equal every transform gives weight 1 everywhere.
    pub fn weights(&self, returns: &[f64]) -> Result<Weights, LearnError> {
        if returns.is_empty() {
            return Err(LearnError::BadBatch("no episodes to weight".into()));
        }
        if let Some((i, r)) = returns.iter().enumerate().find(|(_, r)| !r.is_finite()) {
            return Err(LearnError::BadBatch(format!(
                "episode {i} has a non-finite return ({r})"
            )));
        }
        let n = returns.len() as f64;
        let max = returns.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let min = returns.iter().cloned().fold(f64::INFINITY, f64::min);
        let (raw, temperature) = if max - min <= 1e-12 * max.abs().max(1.0) {
            (vec![1.0; returns.len()], None)
        } else {
            match self {
                ReturnTransform::Raw => {
                    if min < 0.0 {
                        return Err(LearnError::BadBatch(format!(
                            "the `raw` transform needs non-negative returns, got {min}; use `shift_min`, `exponential` or `reps`"
                        )));
                    }
                    (returns.to_vec(), None)
                }
                ReturnTransform::ShiftMin => (returns.iter().map(|r| r - min).collect(), None),
                ReturnTransform::Exponential { temperature } => {
                    let mean = returns.iter().sum::<f64>() / n;
                    let var = returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n;
                    let eta = temperature * var.sqrt();
                    (softmax_weights(returns, max, eta), Some(eta))
                }
                ReturnTransform::Reps { epsilon } => {
                    let eta = reps_temperature(returns, *epsilon);
                    (softmax_weights(returns, max, eta), Some(eta))
                }
            }
        };
        let total: f64 = raw.iter().sum();
        let values = raw.iter().map(|w| w * n / total).collect();
        Ok(Weights {
            values,
            temperature,
        })
    }
}

fn softmax_weights(returns: &[f64], max: f64, eta: f64) -> Vec<f64> {
    returns.iter().map(|r| ((r - max) / eta).exp()).collect()
}

/// The REPS dual g(eta) = eta * epsilon + eta * log mean exp(R / eta), computed
/// with the maximum return factored out for stability.
pub fn reps_dual(returns: &[f64], epsilon: f64, eta: f64) -> f64 {
    let max = returns.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let n = returns.len() as f64;
    let mean_exp = returns.iter().map(|r| ((r - max) / eta).exp()).sum::<f64>() / n;
    eta * epsilon + max + eta * mean_exp.ln()
}

/// The temperature eta > 0 that minimises the REPS dual (a convex function of eta).
///
/// Golden-section search on log eta over a bracket wide enough for any scale of
/// returns (1e-6 to 1e6 times their range); 200 steps reach relative precision
/// far below what the weights need.
pub fn reps_temperature(returns: &[f64], epsilon: f64) -> f64 {
    let max = returns.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let min = returns.iter().cloned().fold(f64::INFINITY, f64::min);
    let range = (max - min).max(1e-300);
    let (mut lo, mut hi) = ((range * 1e-6).ln(), (range * 1e6).ln());
    let g = |log_eta: f64| reps_dual(returns, epsilon, log_eta.exp());
    let phi = (5f64.sqrt() - 1.0) / 2.0;
    let mut a = hi - phi * (hi - lo);
    let mut b = lo + phi * (hi - lo);
    let (mut ga, mut gb) = (g(a), g(b));
    for _ in 0..200 {
        if ga < gb {
            hi = b;
            b = a;
            gb = ga;
            a = hi - phi * (hi - lo);
            ga = g(a);
        } else {
            lo = a;
            a = b;
            ga = gb;
            b = lo + phi * (hi - lo);
            gb = g(b);
        }
    }
    (0.5 * (lo + hi)).exp()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn kl_to_uniform(w: &[f64]) -> f64 {
        let n = w.len() as f64;
        let s: f64 = w.iter().sum();
        w.iter()
            .map(|x| x / s)
            .filter(|p| *p > 0.0)
            .map(|p| p * (p * n).ln())
            .sum()
    }

    #[test]
    fn weights_have_mean_one() {
        let r = [0.5, -1.0, 2.0, 3.0, 0.0];
        for t in [
            ReturnTransform::ShiftMin,
            ReturnTransform::Exponential { temperature: 1.0 },
            ReturnTransform::Reps { epsilon: 1.0 },
        ] {
            let w = t.weights(&r).unwrap();
            let mean = w.values.iter().sum::<f64>() / r.len() as f64;
            assert!((mean - 1.0).abs() < 1e-12, "{t:?}");
            assert!(w.values.iter().all(|&x| x >= 0.0));
            // Monotone in the return.
            assert!(
                w.values[3] > w.values[2] && w.values[2] > w.values[0] && w.values[0] > w.values[1]
            );
        }
    }

    #[test]
    fn shift_min_gives_zero_to_worst() {
        let w = ReturnTransform::ShiftMin.weights(&[1.0, 2.0, 4.0]).unwrap();
        assert_eq!(w.values[0], 0.0);
        assert!((w.values[2] / w.values[1] - 3.0).abs() < 1e-12);
    }

    #[test]
    fn raw_refuses_negative_returns() {
        assert!(ReturnTransform::Raw.weights(&[1.0, -2.0]).is_err());
        let w = ReturnTransform::Raw.weights(&[1.0, 3.0]).unwrap();
        assert!((w.values[0] - 0.5).abs() < 1e-12 && (w.values[1] - 1.5).abs() < 1e-12);
    }

    #[test]
    fn reps_meets_its_kl_bound() {
        // The dual's optimum makes the KL constraint active (when the bound binds).
        let r: Vec<f64> = (0..40)
            .map(|i| ((i * 37 % 11) as f64).sin() * 3.0 + i as f64 * 0.1)
            .collect();
        for eps in [0.1, 0.5, 1.0, 2.0] {
            let w = ReturnTransform::Reps { epsilon: eps }.weights(&r).unwrap();
            let kl = kl_to_uniform(&w.values);
            assert!((kl - eps).abs() < 1e-6, "eps {eps}: kl {kl}");
        }
    }

    #[test]
    fn reps_temperature_minimises_dual() {
        let r = [0.1, 0.4, 2.0, -1.0, 0.7, 1.1];
        let eta = reps_temperature(&r, 0.5);
        let g0 = reps_dual(&r, 0.5, eta);
        for f in [0.9, 0.99, 1.01, 1.1] {
            assert!(reps_dual(&r, 0.5, eta * f) >= g0 - 1e-12);
        }
    }

    #[test]
    fn equal_returns_give_unit_weights() {
        let w = ReturnTransform::Reps { epsilon: 1.0 }
            .weights(&[2.0; 4])
            .unwrap();
        assert_eq!(w.values, vec![1.0; 4]);
    }

    #[test]
    fn non_finite_return_is_named() {
        let e = ReturnTransform::ShiftMin
            .weights(&[1.0, f64::NAN])
            .unwrap_err();
        assert!(e.to_string().contains("episode 1"), "{e}");
    }
}
