//! Return-weight transforms.
//!
//! The variational bound weights each decision by w_d = R(d) / J_old. The paper
//! assumes R >= 0; these transforms make weights non-negative for any returns.
//! Every transform returns weights normalised to mean 1 over the episodes given,
//! so that the GP noise variance keeps its meaning whatever the transform.

use crate::error::LearnError;
use serde::{Deserialize, Serialize};
use std::fmt;

/// How episode returns become non-negative weights: a `type`-tagged config table
/// (`transform = { type = "reps", epsilon = 0.8 }`). The four below ship with gpstps; a new
/// one is one struct and one `impl ReturnTransform` marked
/// `#[typetag::serde(name = "...")]`.
///
/// An implementation only maps returns to unnormalised weights
/// ([`ReturnTransform::unnormalised`]); [`weights`](trait.ReturnTransform.html#method.weights)
/// checks the returns, handles a batch of equal returns and normalises to mean 1, for
/// every transform alike.
#[typetag::serde(tag = "type")]
pub trait ReturnTransform: Send + Sync + fmt::Debug + dyn_clone::DynClone {
    /// Check the parameters (field names as in the config).
    fn validate(&self) -> Result<(), LearnError> {
        Ok(())
    }
    /// Non-negative weights, one per return, not yet normalised, and the temperature used
    /// (in return units), if the transform has one. `returns` are finite and not all equal.
    fn unnormalised(&self, returns: &[f64]) -> Result<(Vec<f64>, Option<f64>), LearnError>;
}

dyn_clone::clone_trait_object!(ReturnTransform);

impl Default for Box<dyn ReturnTransform> {
    fn default() -> Self {
        Box::new(Reps { epsilon: 1.0 })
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

impl dyn ReturnTransform + '_ {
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
            self.unnormalised(returns)?
        };
        let total: f64 = raw.iter().sum();
        if raw.len() != returns.len()
            || raw.iter().any(|w| !(w.is_finite() && *w >= 0.0))
            || !(total.is_finite() && total > 0.0)
        {
            return Err(LearnError::BadBatch(format!(
                "the return transform {self:?} gave {} weights summing to {total}; \
                 it must give one finite non-negative weight per episode, not all 0",
                raw.len()
            )));
        }
        let values = raw.iter().map(|w| w * n / total).collect();
        Ok(Weights {
            values,
            temperature,
        })
    }
}

fn positive(field: &str, value: f64) -> Result<(), LearnError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(LearnError::BadConfig {
            field: format!("transform.{field}"),
            message: "must be a positive number".into(),
        })
    }
}

/// `raw`: w ∝ R, the paper's weights; every return must be >= 0.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Raw {}

crate::register!(Transform Raw as "raw": "w = R / mean R, the paper's weights (returns must be >= 0)"; example = Raw::default());

#[typetag::serde(name = "raw")]
impl ReturnTransform for Raw {
    fn unnormalised(&self, returns: &[f64]) -> Result<(Vec<f64>, Option<f64>), LearnError> {
        let min = returns.iter().cloned().fold(f64::INFINITY, f64::min);
        if min < 0.0 {
            return Err(LearnError::BadBatch(format!(
                "the `raw` transform needs non-negative returns, got {min}; use `shift_min`, `exponential` or `reps`"
            )));
        }
        Ok((returns.to_vec(), None))
    }
}

/// `shift_min`: w ∝ R - min R, the worst episode of the batch gets weight 0.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShiftMin {}

crate::register!(Transform ShiftMin as "shift_min": "w proportional to R - min R"; example = ShiftMin::default());

#[typetag::serde(name = "shift_min")]
impl ReturnTransform for ShiftMin {
    fn unnormalised(&self, returns: &[f64]) -> Result<(Vec<f64>, Option<f64>), LearnError> {
        let min = returns.iter().cloned().fold(f64::INFINITY, f64::min);
        Ok((returns.iter().map(|r| r - min).collect(), None))
    }
}

/// `exponential`: w ∝ exp((R - max R) / (temperature * std R)), a softmax of
/// standardised returns.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Exponential {
    /// Temperature in units of the returns' standard deviation.
    pub temperature: f64,
}

crate::register!(Transform Exponential as "exponential": "a softmax of the returns at temperature x their std; settings: temperature");

#[typetag::serde(name = "exponential")]
impl ReturnTransform for Exponential {
    fn validate(&self) -> Result<(), LearnError> {
        positive("temperature", self.temperature)
    }
    fn unnormalised(&self, returns: &[f64]) -> Result<(Vec<f64>, Option<f64>), LearnError> {
        let n = returns.len() as f64;
        let max = returns.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let mean = returns.iter().sum::<f64>() / n;
        let var = returns.iter().map(|r| (r - mean).powi(2)).sum::<f64>() / n;
        let eta = self.temperature * var.sqrt();
        Ok((softmax_weights(returns, max, eta), Some(eta)))
    }
}

/// `reps`: w ∝ exp(R / eta) with eta from the dual of REPS, so that the KL divergence
/// between the weighted and the uniform distribution of episodes is at most `epsilon`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reps {
    /// KL bound (nats).
    pub epsilon: f64,
}

crate::register!(Transform Reps as "reps": "exp(R / eta), eta from the REPS dual so that the weights are within epsilon nats (KL) of uniform; settings: epsilon");

#[typetag::serde(name = "reps")]
impl ReturnTransform for Reps {
    fn validate(&self) -> Result<(), LearnError> {
        positive("epsilon", self.epsilon)
    }
    fn unnormalised(&self, returns: &[f64]) -> Result<(Vec<f64>, Option<f64>), LearnError> {
        let max = returns.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let eta = reps_temperature(returns, self.epsilon);
        Ok((softmax_weights(returns, max, eta), Some(eta)))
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

    #[test]
    fn configs_read_as_before() {
        let t: Box<dyn ReturnTransform> = toml::from_str("type = \"reps\"\nepsilon = 0.8").unwrap();
        // It is REPS with that bound: the same weights, and the same table written back.
        let returns = [0.5, -1.0, 2.0, 3.0, 0.0];
        assert_eq!(
            t.weights(&returns).unwrap(),
            (&Reps { epsilon: 0.8 } as &dyn ReturnTransform)
                .weights(&returns)
                .unwrap()
        );
        let written: toml::Value = toml::Value::try_from(&t).unwrap();
        assert_eq!(written.get("epsilon").and_then(|e| e.as_float()), Some(0.8));
        let t: Box<dyn ReturnTransform> = toml::from_str("type = \"shift_min\"").unwrap();
        assert_eq!(toml::to_string(&t).unwrap().trim(), "type = \"shift_min\"");
        assert!(
            toml::from_str::<Box<dyn ReturnTransform>>("type = \"reps\"\nepsilonn = 1.0").is_err()
        );
        let bad = Reps { epsilon: -1.0 };
        assert!(bad.validate().unwrap_err().to_string().contains("epsilon"));
    }

    /// A transform with a bug: a negative weight.
    #[derive(Clone, Debug, Serialize, Deserialize)]
    struct Negative {}

    #[typetag::serde(name = "test_negative")]
    impl ReturnTransform for Negative {
        fn unnormalised(&self, returns: &[f64]) -> Result<(Vec<f64>, Option<f64>), LearnError> {
            Ok((returns.iter().map(|_| -1.0).collect(), None))
        }
    }

    #[test]
    fn a_transform_that_gives_bad_weights_is_refused() {
        let bad: &dyn ReturnTransform = &Negative {};
        let e = bad.weights(&[1.0, 2.0]).unwrap_err();
        assert!(e.to_string().contains("non-negative"), "{e}");
    }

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
        let all: [Box<dyn ReturnTransform>; 3] = [
            Box::new(ShiftMin {}),
            Box::new(Exponential { temperature: 1.0 }),
            Box::new(Reps { epsilon: 1.0 }),
        ];
        for t in all {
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
        let w = (&ShiftMin {} as &dyn ReturnTransform)
            .weights(&[1.0, 2.0, 4.0])
            .unwrap();
        assert_eq!(w.values[0], 0.0);
        assert!((w.values[2] / w.values[1] - 3.0).abs() < 1e-12);
    }

    #[test]
    fn raw_refuses_negative_returns() {
        let raw: &dyn ReturnTransform = &Raw {};
        assert!(raw.weights(&[1.0, -2.0]).is_err());
        let w = raw.weights(&[1.0, 3.0]).unwrap();
        assert!((w.values[0] - 0.5).abs() < 1e-12 && (w.values[1] - 1.5).abs() < 1e-12);
    }

    #[test]
    fn reps_meets_its_kl_bound() {
        // The dual's optimum makes the KL constraint active (when the bound binds).
        let r: Vec<f64> = (0..40)
            .map(|i| ((i * 37 % 11) as f64).sin() * 3.0 + i as f64 * 0.1)
            .collect();
        for eps in [0.1, 0.5, 1.0, 2.0] {
            let reps: &dyn ReturnTransform = &Reps { epsilon: eps };
            let w = reps.weights(&r).unwrap();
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
        let reps: &dyn ReturnTransform = &Reps { epsilon: 1.0 };
        let w = reps.weights(&[2.0; 4]).unwrap();
        assert_eq!(w.values, vec![1.0; 4]);
    }

    #[test]
    fn non_finite_return_is_named() {
        let e = (&ShiftMin {} as &dyn ReturnTransform)
            .weights(&[1.0, f64::NAN])
            .unwrap_err();
        assert!(e.to_string().contains("episode 1"), "{e}");
    }
}
