//! The multi-class GP action policy `gp_categorical`, for `Discrete { n }` tasks with
//! `n >= 2`: **one-vs-rest probability regression**, the paper's binary `m_f = 0.5` policy
//! ([`GpBinaryPolicy`](crate::GpBinaryPolicy), docs/method.md) generalised to `n` classes.
//!
//! # Model
//!
//! One sparse GP per class `k` regresses the indicator `[a = k]` of the weighted decisions,
//! with prior mean `1 / n` (no preference, as 0.5 is for two classes). The probabilities are
//! the predictive means `f_k(s)`, clipped and renormalised:
//!
//! ```text
//! p_k(s) = c_k / sum_j c_j,   c_k = clip(f_k(s), min_probability, 1)
//! ```
//!
//! If `sum_j c_j` is 0 (every mean `<= 0` with `min_probability = 0`) or not finite, the
//! probabilities are uniform. The predictive uncertainty is ignored, as in the paper.
//! [`Policy::mode`] is the most probable class (the lowest index among ties),
//! [`Policy::sample`] draws from `p` with one uniform number.
//!
//! Each GP is fitted on its own (its own hyperparameters, noise and pseudo-inputs), by
//! [`GpModel::fit`] with the decisions' weights: zero-weight rows are dropped, the first fit
//! places the pseudo-inputs on the data and later fits warm-start. With two classes the
//! two indicators are complements, so the policy is close to, but not the same as,
//! `gp_binary` (which fits one GP and clips to `[min_probability, 1 - min_probability]`).
//! The [`FitReport`] of a fit sums the classes' bounds and iterations (the objective is
//! `None` if any class has none) and joins their notes.
//!
//! # Config
//!
//! ```toml
//! [methods.action]
//! type = "gp_categorical"
//! min_probability = 0.02     # default 0; must be below 1 / n
//! [methods.action.gp]        # the template every class's GP starts from (see GpModel)
//! inducing_points = 5
//! ```
//!
//! [`PolicySpec::build`] builds one model per class from the `gp` settings; the fitted
//! per-class models are saved in `models`, so a saved policy predicts exactly as the learned
//! one did.

use crate::model::{under, GpModel, GpSettings};
use crate::scaling::TargetScale;
use gpstps_core::{
    Action, ActionSpace, DecisionData, FitReport, Policy, PolicyError, PolicySpec, StpsRng,
    TaskInfo,
};
use rand::RngExt;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The settings of [`GpCategoricalPolicy`] (`type = "gp_categorical"`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpCategoricalSpec {
    /// The GP settings every class's model is built from: the `gp` table of a config.
    #[serde(default)]
    pub gp: GpSettings,
    /// The clipped predictive means are at least this before renormalisation (in
    /// `[0, 1 / n)`); 0 is the plain clip, a small positive value keeps every action explored.
    #[serde(default)]
    pub min_probability: f64,
}

gpstps_core::register!(Policy GpCategoricalSpec as "gp_categorical": "n actions: one-vs-rest GP probability regression, clipped and renormalised"; example = GpCategoricalSpec::default());

#[typetag::serde(name = "gp_categorical")]
impl PolicySpec for GpCategoricalSpec {
    fn build(&self, task: &TaskInfo) -> Result<Box<dyn Policy>, PolicyError> {
        Ok(Box::new(self.build_policy(task)?))
    }
}

impl GpCategoricalSpec {
    /// [`PolicySpec::build`], as the concrete policy.
    pub fn build_policy(&self, task: &TaskInfo) -> Result<GpCategoricalPolicy, PolicyError> {
        let n = match task.action_space {
            ActionSpace::Discrete { n } if n >= 2 => n,
            ref other => {
                return Err(PolicyError::Incompatible(format!(
                    "gp_categorical needs at least two discrete actions, the task has {other:?}"
                )))
            }
        };
        if !(self.min_probability.is_finite()
            && self.min_probability >= 0.0
            && self.min_probability * (n as f64) < 1.0)
        {
            return Err(PolicyError::BadConfig {
                field: "min_probability".into(),
                message: format!(
                    "is {}; must be in [0, 1/n) = [0, {}) for n = {n} actions",
                    self.min_probability,
                    1.0 / n as f64
                ),
            });
        }
        // Built once and copied, so that an error names its field only once.
        let model = self
            .gp
            .build(task.observation_dim, TargetScale::indicator(n))
            .map_err(under("gp"))?;
        Ok(GpCategoricalPolicy {
            min_probability: self.min_probability,
            models: vec![model; n],
        })
    }
}

/// `n`-class action policy by one-vs-rest GP probability regression (see the
/// [module docs](self)).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpCategoricalPolicy {
    /// The clipped predictive means are at least this before renormalisation.
    pub min_probability: f64,
    /// One GP per class (class `k` regresses `[a = k]`), each with its checked settings and
    /// learned state.
    pub models: Vec<GpModel>,
}

impl GpCategoricalPolicy {
    /// Number of classes.
    pub fn classes(&self) -> usize {
        self.models.len()
    }

    /// The GP prior mean of every class: `1 / n`.
    pub fn prior_mean(&self) -> f64 {
        1.0 / self.models.len().max(1) as f64
    }

    /// The action probabilities at `obs` (see the [module docs](self)); an error for a saved
    /// policy without classes.
    pub fn class_probabilities(&self, obs: &[f64]) -> Result<Vec<f64>, PolicyError> {
        let n = self.models.len();
        if n == 0 {
            return Err(PolicyError::Act {
                message: "gp_categorical has no classes".into(),
                source: None,
            });
        }
        let prior = self.prior_mean();
        let clipped: Vec<f64> = self
            .models
            .iter()
            .map(|m| {
                let (mean, _) = m.predict(obs, prior)?;
                let mean = if mean.is_finite() { mean } else { prior };
                Ok(mean.clamp(self.min_probability, 1.0))
            })
            .collect::<Result<_, PolicyError>>()?;
        let total: f64 = clipped.iter().sum();
        Ok(if total > 0.0 && total.is_finite() {
            clipped.iter().map(|c| c / total).collect()
        } else {
            vec![prior; n]
        })
    }
}

#[typetag::serde(name = "gp_categorical")]
impl Policy for GpCategoricalPolicy {
    fn sample(&self, obs: &[f64], rng: &mut StpsRng) -> Result<Action, PolicyError> {
        let p = self.class_probabilities(obs)?;
        let u: f64 = rng.random();
        let mut cumulative = 0.0;
        for (k, pk) in p.iter().enumerate() {
            cumulative += pk;
            if u < cumulative {
                return Ok(Action::Discrete(k));
            }
        }
        // Rounding left the sum just below u: the last class with positive probability.
        Ok(Action::Discrete(
            p.iter().rposition(|&pk| pk > 0.0).unwrap_or(0),
        ))
    }

    fn mode(&self, obs: &[f64]) -> Result<Action, PolicyError> {
        let p = self.class_probabilities(obs)?;
        let best = p
            .iter()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |acc, (k, &pk)| {
                if pk > acc.1 {
                    (k, pk)
                } else {
                    acc
                }
            });
        Ok(Action::Discrete(best.0))
    }

    fn probabilities(&self, obs: &[f64]) -> Result<Option<Vec<f64>>, PolicyError> {
        Ok(Some(self.class_probabilities(obs)?))
    }

    fn fit(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError> {
        let n = self.models.len();
        let labels: Vec<usize> = data
            .actions
            .iter()
            .map(|a| match a {
                Action::Discrete(k) if *k < n => Ok(*k),
                other => Err(PolicyError::fit(format!(
                    "gp_categorical with {n} classes got action {other}"
                ))),
            })
            .collect::<Result<_, _>>()?;
        let prior = 1.0 / n as f64;
        let mut total = FitReport {
            objective: Some(0.0),
            ..FitReport::default()
        };
        let mut notes = Vec::with_capacity(n);
        // The classes' fits are independent: they run side by side, their reports are
        // summed in class order (the first class's error comes first).
        let reports: Vec<Result<FitReport, PolicyError>> = self
            .models
            .par_iter_mut()
            .enumerate()
            .map(|(k, model)| {
                let targets: Vec<f64> = labels
                    .iter()
                    .map(|&a| if a == k { 1.0 } else { 0.0 })
                    .collect();
                model.fit(&data.observations, &targets, &data.weights, prior)
            })
            .collect();
        for (k, report) in reports.into_iter().enumerate() {
            let report = report?;
            total.objective = match (total.objective, report.objective) {
                (Some(a), Some(b)) => Some(a + b),
                _ => None,
            };
            total.iterations += report.iterations;
            total.outcomes.add(&report.outcomes);
            total.bounds.add(&report.bounds);
            total.fell_back |= report.fell_back;
            total.points = total.points.max(report.points);
            if !report.note.is_empty() {
                notes.push(format!("class {k}: {}", report.note));
            }
        }
        total.note = notes.join("; ");
        Ok(total)
    }
    /// Per input, the shortest lengthscale over the classes whose model has been fitted: an
    /// input matters to the policy as soon as it matters to one class.
    fn input_lengthscales(&self) -> Option<Vec<f64>> {
        let mut fitted = self.models.iter().filter_map(GpModel::lengthscales);
        let first = fitted.next()?;
        Some(fitted.fold(first, |shortest, ls| {
            shortest.iter().zip(&ls).map(|(a, b)| a.min(*b)).collect()
        }))
    }
}
