//! [`GpModel`]: the sparse GP that every GP policy is built on, from its settings
//! ([`GpSettings`], a config's `gp` table) and holding its learned state ([`FittedGp`]),
//! with its fitting routine.
//!
//! The GP policies differ only in their targets (actions or durations) and in
//! how a prediction becomes an action; everything else is here, once.

use crate::optimise::{fit_sparse_gp, FitOptions};
use crate::scaling::{DataScales, TargetScale};
use crate::sgp::{Posterior, SparseGp, WeightedData};
use gpstps_core::{FitReport, PolicyError};
use gpstps_kernels::{Kernel, SquaredExponentialArd};
use ndarray::{Array1, Array2};
use serde::{Deserialize, Serialize};

/// The pseudo-inputs of a configured model whose `inducing_points` is unset (the paper's).
pub const CONFIGURED_INDUCING: usize = 5;

/// How many pseudo-inputs a GP has: a number, or `"auto"`, chosen at the first fit from its
/// `N` rows and `D` inputs as `min(AUTO_CAP, 5 * 2^D, max(5, ceil(N / 10)))` (docs/method.md,
/// "Scaling and initial values").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InducingCount {
    /// This many.
    Fixed(usize),
    /// By the rule, at the first fit.
    Auto,
}

/// The most pseudo-inputs `"auto"` gives (a fit costs O(N M^2)).
pub const AUTO_CAP: usize = 50;

impl InducingCount {
    /// The number for a first fit on `rows` rows of `inputs` inputs.
    pub fn count(self, rows: usize, inputs: usize) -> usize {
        match self {
            InducingCount::Fixed(m) => m,
            InducingCount::Auto => {
                // Five per cell of a grid of two cells an input, and one per ten rows.
                let by_inputs = 5usize.saturating_mul(1usize << inputs.min(16));
                let by_rows = rows.div_ceil(10).max(5);
                AUTO_CAP.min(by_inputs).min(by_rows)
            }
        }
    }
}

impl Serialize for InducingCount {
    fn serialize<S: serde::Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            InducingCount::Fixed(m) => serializer.serialize_u64(*m as u64),
            InducingCount::Auto => serializer.serialize_str("auto"),
        }
    }
}

impl<'de> Deserialize<'de> for InducingCount {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct CountVisitor;
        impl serde::de::Visitor<'_> for CountVisitor {
            type Value = InducingCount;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a number of pseudo-inputs or \"auto\"")
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Self::Value, E> {
                usize::try_from(v)
                    .map(InducingCount::Fixed)
                    .map_err(|_| E::custom(format!("{v} pseudo-inputs is too many")))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Self::Value, E> {
                u64::try_from(v)
                    .map_err(|_| E::custom(format!("{v} pseudo-inputs: must be at least 1")))
                    .and_then(|v| self.visit_u64(v))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<Self::Value, E> {
                if v == "auto" {
                    Ok(InducingCount::Auto)
                } else {
                    Err(E::custom(format!(
                        "`{v}`: expected a number of pseudo-inputs or \"auto\""
                    )))
                }
            }
        }
        deserializer.deserialize_any(CountVisitor)
    }
}
fn default_jitter() -> f64 {
    1e-6
}
/// Initial noise of a configured model (one whose kernel is set) that sets none.
const CONFIGURED_NOISE: f64 = 1.0;

/// The settings of one sparse GP policy model: the `gp` table of a config.
///
/// A model whose `kernel` is left unset is **data-driven** (docs/method.md, "Scaling and
/// initial values", and [`crate::scaling`]): its inputs are standardised by its first fit's
/// data, it starts from an SE-ARD kernel whose lengthscales, variance and noise come from that
/// data, and every bound it does not set is relative to those initial values. Its
/// lengthscale settings (`optimiser.lengthscale_bounds`) are then in standardised units. A
/// model whose `kernel` is set is **configured**: raw inputs, the kernel's values as given,
/// noise 1, noise floor 0 and no bounds unless set.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpSettings {
    /// The kernel and its initial hyperparameters in the inputs' own units (a single
    /// lengthscale is broadcast to every input dimension); unset: data-driven.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kernel: Option<Box<dyn Kernel>>,
    /// Number of pseudo-inputs M, or `"auto"`: chosen at the first fit from the rows and
    /// the inputs ([`InducingCount`]); unset: `"auto"` (data-driven) or 5, the paper's
    /// (configured).
    #[serde(default, skip_serializing_if = "Option::is_none", alias = "m")]
    pub inducing_points: Option<InducingCount>,
    /// Initial likelihood noise variance sigma² (greater than the noise floor); unset: the
    /// targets' variance (data-driven) or 1 (configured).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_variance: Option<f64>,
    /// Floor of the noise variance: keeps exploration from collapsing; unset: the policy's
    /// share of its target variance (data-driven) or 0 (configured).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_floor: Option<f64>,
    /// Jitter added to K_mm's diagonal before its Cholesky factorisation.
    #[serde(default = "default_jitter")]
    pub jitter: f64,
    /// Optimiser settings (iterations, tolerances, bounds).
    #[serde(default)]
    pub optimiser: FitOptions,
    /// Re-place the pseudo-inputs on each new batch's data before optimising
    /// (the kernel and noise still warm-start); otherwise they warm-start too.
    #[serde(default)]
    pub reinit_inducing: bool,
    /// Learn the constant prior mean with the other hyperparameters (it starts
    /// at the policy's `prior_mean`); otherwise it stays fixed, as in the paper.
    #[serde(default)]
    pub optimise_mean: bool,
}

impl Default for GpSettings {
    fn default() -> Self {
        GpSettings::data_driven()
    }
}

impl GpSettings {
    /// The settings of a data-driven model with every other setting at its default.
    pub fn data_driven() -> Self {
        GpSettings {
            kernel: None,
            inducing_points: None,
            noise_variance: None,
            noise_floor: None,
            jitter: default_jitter(),
            optimiser: FitOptions::default(),
            reinit_inducing: false,
            optimise_mean: false,
        }
    }

    /// Whether the model takes its scales from the data (its kernel is unset).
    pub fn is_data_driven(&self) -> bool {
        self.kernel.is_none()
    }

    /// The number of pseudo-inputs in force: as set, else `"auto"` for a data-driven model
    /// and [`CONFIGURED_INDUCING`] for a configured one.
    pub fn effective_inducing(&self) -> InducingCount {
        match (self.inducing_points, self.is_data_driven()) {
            (Some(count), _) => count,
            (None, true) => InducingCount::Auto,
            (None, false) => InducingCount::Fixed(CONFIGURED_INDUCING),
        }
    }

    /// The noise floor in force for targets of scale `target`.
    pub fn effective_noise_floor(&self, target: &TargetScale) -> f64 {
        match (self.noise_floor, self.is_data_driven()) {
            (Some(floor), _) => floor,
            (None, true) => target.noise_floor(),
            (None, false) => 0.0,
        }
    }
}

fn bad(field: &str, message: &str) -> PolicyError {
    PolicyError::BadConfig {
        field: field.into(),
        message: message.into(),
    }
}

/// A settings error of a model whose settings are the table `table` of a policy's (`gp`):
/// its field named from the policy's table (`gp.noise_variance`).
pub fn under(table: &'static str) -> impl Fn(PolicyError) -> PolicyError {
    move |e| match e {
        PolicyError::BadConfig { field, message } => PolicyError::BadConfig {
            field: format!("{table}.{field}"),
            message,
        },
        other => other,
    }
}

/// Check a GP policy's `prior_mean` setting.
pub fn check_prior_mean(prior_mean: f64) -> Result<(), PolicyError> {
    if prior_mean.is_finite() {
        Ok(())
    } else {
        Err(bad("prior_mean", "must be a finite number"))
    }
}

impl GpSettings {
    /// Check the settings and build the untrained model for inputs of length `input_dim`
    /// (the kernel sized for them) and targets of scale `target`. Errors name the field of
    /// these settings (`noise_variance`); see [`under`] for the path from a policy's table.
    pub fn build(&self, input_dim: usize, target: TargetScale) -> Result<GpModel, PolicyError> {
        if input_dim == 0 {
            return Err(PolicyError::Incompatible(
                "a GP needs inputs of at least one dimension".into(),
            ));
        }
        if !target.is_valid() {
            return Err(PolicyError::Incompatible(format!(
                "the targets' scale must have a positive finite variance and a noise floor \
                 share in [0, 1), not {target:?}"
            )));
        }
        if self.inducing_points == Some(InducingCount::Fixed(0)) {
            return Err(bad("inducing_points", "must be at least 1"));
        }
        if let Some(noise) = self.noise_variance {
            if !(noise.is_finite() && noise > 0.0) {
                return Err(bad("noise_variance", "must be a positive number"));
            }
        }
        if let Some(floor) = self.noise_floor {
            if !(floor.is_finite() && floor >= 0.0) {
                return Err(bad("noise_floor", "must be a non-negative number"));
            }
        }
        let floor = self.effective_noise_floor(&target);
        let noise = match (self.noise_variance, self.is_data_driven()) {
            (Some(noise), _) => Some(noise),
            (None, false) => Some(CONFIGURED_NOISE),
            (None, true) => None,
        };
        if let Some(noise) = noise {
            if noise <= floor {
                return Err(bad(
                    "noise_variance",
                    &format!("is {noise}; it must be greater than the noise floor {floor}"),
                ));
            }
        }
        if !(self.jitter.is_finite() && self.jitter >= 0.0) {
            return Err(bad("jitter", "must be a non-negative number"));
        }
        self.optimiser
            .validate()
            .map_err(|e| bad("optimiser", &e.to_string()))?;
        let mut settings = self.clone();
        if let Some(kernel) = settings.kernel.as_mut() {
            kernel
                .resize(input_dim)
                .map_err(|e| bad("kernel", &e.to_string()))?;
        }
        Ok(GpModel {
            settings,
            input_dim,
            target,
            fitted: None,
        })
    }
}

/// What a fit learned: the GP's hyperparameters, noise and pseudo-inputs, and q(u), ready for
/// prediction, and for a data-driven model the scales it took from its first fit.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FittedGp {
    /// The learned GP (on standardised inputs if `scales` is present).
    pub gp: SparseGp,
    /// The learned q(u).
    pub posterior: Posterior,
    /// A data-driven model's input standardisation and initial values, fixed at its first
    /// fit (absent for a configured model, whose GP works on the raw inputs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scales: Option<DataScales>,
}

/// One sparse GP policy model, built for inputs of one length: its checked settings and, after
/// the first fit, what it learned ([`FittedGp`]), so that a saved policy predicts exactly as
/// the learned one did.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpModel {
    /// The checked settings, the kernel sized for the inputs.
    pub settings: GpSettings,
    /// Length of the inputs.
    pub input_dim: usize,
    /// The scale of the targets before any data (used by a data-driven model).
    #[serde(default)]
    pub target: TargetScale,
    /// What the last successful fit learned (absent before the first).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fitted: Option<FittedGp>,
}

impl GpModel {
    /// The latent predictive mean and variance at one input; the prior (`prior_mean` and the
    /// kernel variance: the configured one, or half the target variance for a data-driven
    /// model) before the first fit. Fails on an input of the wrong length, on a saved model
    /// whose learned GP has another input length, or if the prediction fails.
    pub fn predict(&self, x: &[f64], prior_mean: f64) -> Result<(f64, f64), PolicyError> {
        gpstps_core::policy::check_input_len("the GP input", self.input_dim, x.len())?;
        match &self.fitted {
            Some(f) => {
                let scaled_len = f.scales.as_ref().map_or(self.input_dim, |s| s.inputs.len());
                if f.gp.input_dim() != self.input_dim || scaled_len != self.input_dim {
                    return Err(PolicyError::Act {
                        message: format!(
                            "the learned GP has inputs of length {} (standardised: {}), the \
                             model {}",
                            f.gp.input_dim(),
                            scaled_len,
                            self.input_dim
                        ),
                        source: None,
                    });
                }
                let prediction = match &f.scales {
                    Some(s) => f.posterior.predict_point(&s.inputs.apply(x)),
                    None => f.posterior.predict_point(x),
                };
                prediction.map_err(|e| PolicyError::Act {
                    message: "the GP prediction failed".into(),
                    source: Some(Box::new(e)),
                })
            }
            None => Ok((prior_mean, self.untrained_variance())),
        }
    }

    /// The kernel variance before the first fit.
    fn untrained_variance(&self) -> f64 {
        match &self.settings.kernel {
            Some(k) => k.variance(),
            None => 0.5 * self.target.variance,
        }
    }

    /// The learned kernel's lengthscale per input, in the inputs' own units; `None` before
    /// the first fit (the initial lengthscales say nothing about the task).
    pub fn lengthscales(&self) -> Option<Vec<f64>> {
        self.fitted.as_ref().map(|f| {
            let ls = f.gp.kernel().lengthscales();
            match &f.scales {
                Some(s) => ls.iter().zip(&s.inputs.scale).map(|(l, s)| l * s).collect(),
                None => ls.to_vec(),
            }
        })
    }

    /// The current likelihood noise variance.
    pub fn noise(&self) -> f64 {
        match &self.fitted {
            Some(f) => f.gp.noise_variance(),
            None => match (self.settings.noise_variance, self.settings.is_data_driven()) {
                (Some(noise), _) => noise,
                (None, true) => 0.5 * self.target.variance,
                (None, false) => CONFIGURED_NOISE,
            },
        }
    }

    /// The scales a first fit to `x`, `y`, `w` takes (data-driven models only).
    fn first_scales(&self, x: &Array2<f64>, y: &Array1<f64>, w: &Array1<f64>) -> DataScales {
        let s = &self.settings;
        DataScales::from_data(
            x,
            y,
            w,
            &self.target,
            s.effective_noise_floor(&self.target),
            s.noise_variance,
        )
    }

    /// Fit to weighted targets: rows with zero weight are dropped (they carry no
    /// information about the policy), pseudo-inputs are placed on the data at the
    /// first fit (a data-driven model also fixes its scales then), and later fits
    /// warm-start from the previous optimum.
    pub fn fit(
        &mut self,
        inputs: &Array2<f64>,
        targets: &[f64],
        weights: &[f64],
        prior_mean: f64,
    ) -> Result<FitReport, PolicyError> {
        let keep: Vec<usize> = (0..targets.len()).filter(|&i| weights[i] > 0.0).collect();
        if keep.is_empty() {
            return Ok(FitReport {
                note: "no decision has a positive weight; policy unchanged".into(),
                fell_back: true,
                ..FitReport::default()
            });
        }
        let x = inputs.select(ndarray::Axis(0), &keep);
        let y: Array1<f64> = keep.iter().map(|&i| targets[i]).collect();
        let w: Array1<f64> = keep.iter().map(|&i| weights[i]).collect();
        let s = &self.settings;
        let scales = match &self.fitted {
            Some(f) => f.scales.clone(),
            None => s.is_data_driven().then(|| self.first_scales(&x, &y, &w)),
        };
        if let Some(sc) = &scales {
            if !sc.inputs.is_valid() || sc.inputs.len() != x.ncols() {
                return Ok(FitReport {
                    note: "the inputs cannot be standardised (a non-finite input); policy \
                           unchanged"
                        .into(),
                    fell_back: true,
                    points: x.nrows(),
                    ..FitReport::default()
                });
            }
        }
        let x = match &scales {
            Some(sc) => sc.inputs.apply_rows(&x),
            None => x,
        };
        let options = fit_options(&s.optimiser, scales.as_ref());
        let z = initial_inducing(&x, &w, s.effective_inducing().count(x.nrows(), x.ncols()));
        let data = WeightedData::new(x, y, w).map_err(fit_error("the weighted data"))?;
        let fresh = || {
            let (kernel, noise, floor): (Box<dyn Kernel>, f64, f64) = match (&s.kernel, &scales) {
                (Some(k), _) => (
                    k.clone(),
                    s.noise_variance.unwrap_or(CONFIGURED_NOISE),
                    s.noise_floor.unwrap_or(0.0),
                ),
                (None, Some(sc)) => (
                    Box::new(SquaredExponentialArd::new(
                        sc.variance,
                        vec![sc.lengthscale; self.input_dim],
                    )?),
                    sc.noise_variance,
                    sc.noise_floor,
                ),
                (None, None) => {
                    return Err(crate::sgp::GpError::InvalidValue {
                        name: "kernel".into(),
                        value: f64::NAN,
                        reason: "a data-driven model has no scales before its first fit",
                    })
                }
            };
            SparseGp::new(kernel, z.clone(), noise, floor, prior_mean, s.jitter).map(|mut gp| {
                gp.set_optimise_mean(s.optimise_mean);
                gp
            })
        };
        let attempt = |mut gp: SparseGp| -> Result<(FittedGp, FitReport), crate::sgp::GpError> {
            let outcome = fit_sparse_gp(&mut gp, &data, &options)?;
            let posterior = gp.posterior(&data)?;
            let report = FitReport {
                objective: Some(outcome.bound),
                iterations: outcome.iterations as usize,
                points: data.len(),
                note: outcome.termination,
                fell_back: false,
                outcomes: gpstps_core::FitOutcomes::one(
                    outcome.stop,
                    outcome.evaluations,
                    outcome.at_bound,
                ),
                bounds: outcome.bounds,
            };
            Ok((
                FittedGp {
                    gp,
                    posterior,
                    scales: scales.clone(),
                },
                report,
            ))
        };
        // Warm start from the previous optimum; if that point cannot even be
        // evaluated on the new data, start afresh from the configured values.
        let warm = match &self.fitted {
            Some(f) => {
                let mut gp = f.gp.clone();
                if s.reinit_inducing {
                    gp.set_inducing(z.clone())
                        .map_err(fit_error("the new pseudo-inputs"))?;
                }
                Some(attempt(gp))
            }
            None => None,
        };
        let result = match warm {
            Some(Ok(done)) => Ok(done),
            Some(Err(warm_err)) => fresh().and_then(attempt).map(|(fitted, mut report)| {
                report.note = format!(
                    "warm start failed ({warm_err}); refitted from the initial values: {}",
                    report.note
                );
                (fitted, report)
            }),
            None => fresh().and_then(attempt),
        };
        match result {
            Ok((fitted, report)) => {
                self.fitted = Some(fitted);
                Ok(report)
            }
            // Keep the previous policy: one failed fit must not end a run.
            Err(e) => Ok(FitReport {
                note: format!("fit failed ({e}); policy unchanged"),
                fell_back: true,
                points: data.len(),
                ..FitReport::default()
            }),
        }
    }
}

/// The optimiser's options for a fit: a data-driven model's unset bounds relative to its
/// initial values (`scales`), every other option as configured.
fn fit_options(configured: &FitOptions, scales: Option<&DataScales>) -> FitOptions {
    let mut options = configured.clone();
    if let Some(sc) = scales {
        options
            .lengthscale_bounds
            .get_or_insert(sc.lengthscale_bounds());
        options.variance_bounds.get_or_insert(sc.variance_bounds());
    }
    options
}

/// A GP error as a failed fit of `what`, keeping the error as its source.
fn fit_error(what: &'static str) -> impl Fn(crate::sgp::GpError) -> PolicyError {
    move |e| PolicyError::Fit {
        message: format!("{what} cannot be fitted"),
        source: Some(Box::new(e)),
    }
}

/// Pseudo-inputs for a first fit: M points spread by farthest-point selection
/// over the inputs that carry the weight (the highest-weight points holding 99%
/// of the total weight), starting from the highest-weight point; deterministic.
/// Points of negligible weight are left out because they barely touch the
/// bound (their noise sigma²/w is huge) and farthest-point selection would
/// otherwise spend pseudo-inputs on such outliers. With fewer distinct inputs
/// than M, the rest are spread evenly between the extremes along the first
/// axis, slightly apart so that K_mm stays well conditioned.
pub fn initial_inducing(x: &Array2<f64>, w: &Array1<f64>, m: usize) -> Array2<f64> {
    let d = x.ncols();
    let mut order: Vec<usize> = (0..x.nrows()).collect();
    order.sort_by(|&a, &b| {
        w[b].partial_cmp(&w[a])
            .unwrap_or(std::cmp::Ordering::Equal)
            .then(a.cmp(&b))
    });
    let total: f64 = w.iter().sum();
    let mut mass = 0.0;
    let candidates: Vec<usize> = order
        .into_iter()
        .take_while(|&i| {
            let take = mass < 0.99 * total;
            mass += w[i];
            take
        })
        .collect();
    let n = candidates.len();
    let dist2 =
        |a: usize, b: usize| -> f64 { (0..d).map(|k| (x[[a, k]] - x[[b, k]]).powi(2)).sum() };
    let mut chosen: Vec<usize> = Vec::with_capacity(m);
    if let Some(&first) = candidates.first() {
        chosen.push(first);
        let mut nearest: Vec<f64> = candidates.iter().map(|&i| dist2(i, first)).collect();
        while chosen.len() < m.min(n) {
            let (best, far) =
                nearest.iter().enumerate().fold(
                    (0, -1.0),
                    |acc, (j, &v)| if v > acc.1 { (j, v) } else { acc },
                );
            if far <= 1e-12 {
                break;
            }
            let pick = candidates[best];
            chosen.push(pick);
            for (j, &i) in candidates.iter().enumerate() {
                nearest[j] = nearest[j].min(dist2(i, pick));
            }
        }
    }
    let mut z = Array2::zeros((m, d));
    for (row, &i) in chosen.iter().enumerate() {
        z.row_mut(row).assign(&x.row(i));
    }
    let extra = m - chosen.len();
    if extra > 0 && !chosen.is_empty() {
        let values: Vec<f64> = chosen.iter().map(|&i| x[[i, 0]]).collect();
        let lo = values.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let span = if hi - lo > 1e-9 { hi - lo } else { 1.0 };
        for k in 0..extra {
            let row = chosen.len() + k;
            z.row_mut(row).assign(&x.row(chosen[k % chosen.len()]));
            z[[row, 0]] = lo
                + span * (k as f64 + 1.0) / (extra as f64 + 1.0)
                + 0.01 * span * (k as f64 + 1.0);
        }
    }
    z
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn auto_pseudo_inputs_follow_the_rows_and_the_inputs() {
        let auto = InducingCount::Auto;
        // min(50, 5 * 2^D, max(5, ceil(N / 10))).
        assert_eq!(auto.count(62, 1), 7);
        assert_eq!(auto.count(4_000, 3), 40);
        assert_eq!(auto.count(11_000, 4), 50);
        assert_eq!(auto.count(20, 2), 5);
        assert_eq!(auto.count(1_000_000, 64), AUTO_CAP);
        assert_eq!(InducingCount::Fixed(9).count(4_000, 3), 9);
        let parse = |text: &str| {
            toml::from_str::<GpSettings>(&format!("inducing_points = {text}"))
                .map(|s| s.inducing_points)
        };
        assert_eq!(parse("\"auto\"").unwrap(), Some(InducingCount::Auto));
        assert_eq!(parse("40").unwrap(), Some(InducingCount::Fixed(40)));
        // Unset: the rule for a data-driven model, the paper's 5 for a configured one.
        let unset: GpSettings = toml::from_str("").unwrap();
        assert_eq!(unset.effective_inducing(), InducingCount::Auto);
        let configured: GpSettings =
            toml::from_str("kernel = { type = \"se_ard\", variance = 1.0, lengthscales = [1.0] }")
                .unwrap();
        assert_eq!(
            configured.effective_inducing(),
            InducingCount::Fixed(CONFIGURED_INDUCING)
        );
        let e = parse("\"many\"").unwrap_err().to_string();
        assert!(
            e.contains("expected a number of pseudo-inputs or \"auto\""),
            "{e}"
        );
        let e = parse("-3").unwrap_err().to_string();
        assert!(e.contains("must be at least 1"), "{e}");
        let back = toml::to_string(&GpSettings {
            inducing_points: Some(InducingCount::Auto),
            ..GpSettings::data_driven()
        })
        .unwrap();
        assert!(back.contains("inducing_points = \"auto\""), "{back}");
    }

    #[test]
    fn inducing_points_spread_over_the_data() {
        let x = array![[0.0], [0.0], [3.0], [3.1], [6.0], [1.5]];
        let w = array![1.0, 1.0, 2.0, 1.0, 1.0, 1.0];
        let z = initial_inducing(&x, &w, 3);
        let mut v: Vec<f64> = z.column(0).to_vec();
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(v, vec![0.0, 3.0, 6.0]);
    }

    #[test]
    fn inducing_points_fill_in_when_data_repeat() {
        let x = array![[2.0], [2.0], [2.0]];
        let w = array![1.0, 1.0, 1.0];
        let z = initial_inducing(&x, &w, 4);
        let mut v: Vec<f64> = z.column(0).to_vec();
        v.sort_by(|a, b| a.partial_cmp(b).unwrap());
        v.dedup();
        assert_eq!(v.len(), 4, "{v:?}");
    }
}
