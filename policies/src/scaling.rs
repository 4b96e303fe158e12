//! Settings that scale with the task (docs/method.md, "Scaling and initial values"): the
//! input standardisation of a data-driven GP model and the initial hyperparameters and bounds
//! it takes from the data of its first fit.
//!
//! A GP model whose settings leave the kernel unset is *data-driven*: at its first fit it
//! standardises its inputs with the mean and standard deviation of that fit's inputs
//! ([`InputScaling`]) and starts from values read off the same data ([`DataScales`]):
//!
//! ```text
//! x~_d = (x_d - mu_d) / s_d                      s_d = std_d, or 1 where std_d <= 1e-9 max(1, |mu_d|)
//! l_0  = sqrt(D)                                 every lengthscale, on the standardised inputs
//! v_0  = var_w(y)                                the weighted variance of the targets (v_prior if it is ~0)
//! sigma_0^2 = max(var_w(y), 2 floor)             the initial noise
//! floor = share * v_prior                        the noise floor (share: the policy's, TargetScale)
//! lengthscale bounds  [l_0 / 10, 5 l_0],   variance bounds  [v_0 / 4, 10 v_0]
//! ```
//!
//! Any of these that the settings give explicitly wins. `v_prior`, the variance of the
//! untrained policy's targets, is the policy's [`TargetScale`]: `(tau_max^2 - 1) / 12` for a
//! duration (the variance of a uniform choice of `1..=tau_max`), `(high - low)^2 / 12` for a
//! continuous action, `p (1 - p)` with `p = 1 / n` for action indicators, 1 for standardised
//! returns. The transform and the initial values are learned state: saved with the model and
//! reused by every later fit, so that warm starts, relative bounds and predictions stay on one
//! scale for the whole run.

use ndarray::{Array1, Array2, Axis};
use serde::{Deserialize, Serialize};

/// Lower lengthscale bound of a data-driven model, as a multiple of the initial lengthscale.
pub const LENGTHSCALE_LOWER: f64 = 0.1;
/// Upper lengthscale bound of a data-driven model, as a multiple of the initial lengthscale.
pub const LENGTHSCALE_UPPER: f64 = 5.0;
/// Lower kernel-variance bound of a data-driven model, as a multiple of the initial variance.
pub const VARIANCE_LOWER: f64 = 0.25;
/// Upper kernel-variance bound of a data-driven model, as a multiple of the initial variance.
pub const VARIANCE_UPPER: f64 = 10.0;

/// What a policy's targets look like before any data: the scale a data-driven model starts
/// from before its first fit and falls back on when that fit's targets do not vary.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetScale {
    /// Variance of the untrained policy's targets (positive). An untrained data-driven model
    /// splits it evenly between kernel variance and noise, so that it samples with this
    /// variance.
    pub variance: f64,
    /// The noise floor of a data-driven model whose settings set none, as a share of
    /// `variance` (0: no floor).
    pub noise_floor_share: f64,
}

impl Default for TargetScale {
    fn default() -> Self {
        TargetScale {
            variance: 1.0,
            noise_floor_share: 0.0,
        }
    }
}

impl TargetScale {
    /// Targets that are indicators of one of `n` classes chosen uniformly: variance
    /// `p (1 - p)`, `p = 1 / n`; no noise floor (the policy reads the GP's mean only).
    pub fn indicator(n: usize) -> Self {
        let p = 1.0 / n.max(2) as f64;
        TargetScale {
            variance: p * (1.0 - p),
            noise_floor_share: 0.0,
        }
    }

    /// Durations `1..=tau_max` chosen uniformly: variance `(tau_max^2 - 1) / 12` (at least
    /// 1/4); a noise floor of a tenth of it keeps exploring durations.
    pub fn durations(tau_max: u32) -> Self {
        let t = f64::from(tau_max);
        TargetScale {
            variance: ((t * t - 1.0) / 12.0).max(0.25),
            noise_floor_share: 0.1,
        }
    }

    /// A continuous action in `[low, high]` chosen uniformly: variance `(high - low)^2 / 12`
    /// (1 for an empty or unbounded box); a noise floor of a twentieth of it.
    pub fn interval(low: f64, high: f64) -> Self {
        let width = high - low;
        let variance = if width.is_finite() && width > 0.0 {
            width * width / 12.0
        } else {
            1.0
        };
        TargetScale {
            variance,
            noise_floor_share: 0.05,
        }
    }

    /// Whether the scale is usable: a positive finite variance and a share in `[0, 1)`.
    pub fn is_valid(&self) -> bool {
        self.variance.is_finite()
            && self.variance > 0.0
            && self.noise_floor_share.is_finite()
            && (0.0..1.0).contains(&self.noise_floor_share)
    }

    /// The noise floor of a data-driven model whose settings set none.
    pub fn noise_floor(&self) -> f64 {
        self.noise_floor_share * self.variance
    }
}

/// The affine map of a data-driven model's inputs, `x~_d = (x_d - offset_d) / scale_d`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputScaling {
    /// The mean of each input over the first fit's rows.
    pub offset: Vec<f64>,
    /// The standard deviation of each input over the first fit's rows (1 for an input that
    /// did not vary).
    pub scale: Vec<f64>,
}

impl InputScaling {
    /// Mean and population standard deviation of each column of `x` (no row: offset 0 and
    /// scale 1). A column whose deviation is below `1e-9 max(1, |mean|)` (constant up to
    /// rounding) keeps its units, scale 1: its spread is unknown, and dividing by a
    /// rounding error would blow up every later value.
    pub fn from_rows(x: &Array2<f64>) -> Self {
        let d = x.ncols();
        if x.nrows() == 0 {
            return InputScaling {
                offset: vec![0.0; d],
                scale: vec![1.0; d],
            };
        }
        let mut offset = Vec::with_capacity(d);
        let mut scale = Vec::with_capacity(d);
        for col in x.axis_iter(Axis(1)) {
            let mean = col.sum() / col.len() as f64;
            let var = col.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / col.len() as f64;
            let std = var.sqrt();
            offset.push(mean);
            scale.push(if std > 1e-9 * mean.abs().max(1.0) && std.is_finite() {
                std
            } else {
                1.0
            });
        }
        InputScaling { offset, scale }
    }

    /// Number of inputs.
    pub fn len(&self) -> usize {
        self.offset.len()
    }

    /// Whether it maps no input.
    pub fn is_empty(&self) -> bool {
        self.offset.is_empty()
    }

    /// One standardised input.
    pub fn apply(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(self.offset.iter().zip(&self.scale))
            .map(|(v, (o, s))| (v - o) / s)
            .collect()
    }

    /// Every row of `x` standardised.
    pub fn apply_rows(&self, x: &Array2<f64>) -> Array2<f64> {
        let mut out = x.clone();
        for mut row in out.axis_iter_mut(Axis(0)) {
            for (k, v) in row.iter_mut().enumerate() {
                *v = (*v - self.offset[k]) / self.scale[k];
            }
        }
        out
    }

    /// Whether every scale is positive and finite and every offset finite.
    pub fn is_valid(&self) -> bool {
        self.offset.len() == self.scale.len()
            && self.offset.iter().all(|o| o.is_finite())
            && self.scale.iter().all(|s| s.is_finite() && *s > 0.0)
    }
}

/// What a data-driven model took from its first fit's data: the input standardisation and the
/// initial values its later fits restart from and its bounds are relative to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DataScales {
    /// The input standardisation.
    pub inputs: InputScaling,
    /// The initial lengthscale of every input, on the standardised inputs.
    pub lengthscale: f64,
    /// The initial kernel variance.
    pub variance: f64,
    /// The initial noise variance (above `noise_floor`).
    pub noise_variance: f64,
    /// The noise floor.
    pub noise_floor: f64,
}

impl DataScales {
    /// The scales of a first fit to rows `x` (already without rows of weight 0), targets `y`
    /// and weights `w`; `noise_floor` is the floor in force (configured or
    /// [`TargetScale::noise_floor`]), `noise_variance` the configured initial noise, if any.
    pub fn from_data(
        x: &Array2<f64>,
        y: &Array1<f64>,
        w: &Array1<f64>,
        target: &TargetScale,
        noise_floor: f64,
        noise_variance: Option<f64>,
    ) -> Self {
        let inputs = InputScaling::from_rows(x);
        let spread = weighted_variance(y, w);
        let variance = if spread.is_finite() && spread > 1e-6 * target.variance {
            spread
        } else {
            target.variance
        };
        DataScales {
            lengthscale: (x.ncols().max(1) as f64).sqrt(),
            variance,
            noise_variance: noise_variance.unwrap_or_else(|| variance.max(2.0 * noise_floor)),
            noise_floor,
            inputs,
        }
    }

    /// Lengthscale bounds relative to the initial lengthscale.
    pub fn lengthscale_bounds(&self) -> [f64; 2] {
        [
            LENGTHSCALE_LOWER * self.lengthscale,
            LENGTHSCALE_UPPER * self.lengthscale,
        ]
    }

    /// Kernel-variance bounds relative to the initial variance.
    pub fn variance_bounds(&self) -> [f64; 2] {
        [
            VARIANCE_LOWER * self.variance,
            VARIANCE_UPPER * self.variance,
        ]
    }
}

/// `sum_i w_i (y_i - ybar)^2 / sum_i w_i`, `ybar = sum_i w_i y_i / sum_i w_i`; 0 without
/// weight.
pub fn weighted_variance(y: &Array1<f64>, w: &Array1<f64>) -> f64 {
    let total: f64 = w.sum();
    if total.is_nan() || total <= 0.0 {
        return 0.0;
    }
    let mean = y.iter().zip(w).map(|(y, w)| w * y).sum::<f64>() / total;
    y.iter()
        .zip(w)
        .map(|(y, w)| w * (y - mean).powi(2))
        .sum::<f64>()
        / total
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::array;

    #[test]
    fn standardised_columns_have_zero_mean_and_unit_deviation() {
        let x = array![[1.0, 5.0, 1000.0], [3.0, 5.0, 3000.0], [8.0, 5.0, 2000.0]];
        let s = InputScaling::from_rows(&x);
        let z = s.apply_rows(&x);
        for k in [0, 2] {
            let col = z.column(k);
            let mean = col.sum() / 3.0;
            let var = col.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 3.0;
            assert!(mean.abs() < 1e-12, "column {k}: mean {mean}");
            assert!((var - 1.0).abs() < 1e-12, "column {k}: variance {var}");
        }
        // The constant column keeps its units.
        assert_eq!(s.scale[1], 1.0);
        assert_eq!(z.column(1).to_vec(), vec![0.0; 3]);
        assert_eq!(s.apply(&[3.0, 5.0, 3000.0]), z.row(1).to_vec());
    }

    #[test]
    fn weighted_variance_matches_the_repeated_rows() {
        // Weight 2 on a row is that row twice.
        let y = array![1.0, 4.0, 6.0];
        let w = array![2.0, 1.0, 1.0];
        let repeated = [1.0, 1.0, 4.0, 6.0];
        let mean = repeated.iter().sum::<f64>() / 4.0;
        let expected = repeated.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 4.0;
        assert!((weighted_variance(&y, &w) - expected).abs() < 1e-12);
        assert_eq!(weighted_variance(&y, &array![0.0, 0.0, 0.0]), 0.0);
    }

    #[test]
    fn initial_values_come_from_the_data_and_bounds_follow_them() {
        let x = array![[0.0, 10.0], [1.0, 20.0], [2.0, 40.0], [3.0, 30.0]];
        let y = array![1.0, 2.0, 3.0, 6.0];
        let w = Array1::from_elem(4, 1.0);
        let target = TargetScale::durations(8);
        let s = DataScales::from_data(&x, &y, &w, &target, target.noise_floor(), None);
        assert_eq!(s.lengthscale, 2f64.sqrt());
        assert!((s.variance - weighted_variance(&y, &w)).abs() < 1e-12);
        assert_eq!(s.noise_variance, s.variance);
        assert_eq!(
            s.lengthscale_bounds(),
            [0.1 * s.lengthscale, 5.0 * s.lengthscale]
        );
        assert_eq!(s.variance_bounds(), [0.25 * s.variance, 10.0 * s.variance]);
        // Targets that do not vary fall back on the policy's scale; a configured noise wins.
        let flat =
            DataScales::from_data(&x, &Array1::from_elem(4, 2.0), &w, &target, 0.1, Some(0.7));
        assert_eq!(flat.variance, target.variance);
        assert_eq!(flat.noise_variance, 0.7);
    }

    #[test]
    fn target_scales_are_the_uniform_choices_variances() {
        // Durations 1..=6 uniformly: E[tau^2] - E[tau]^2 = 91/6 - 49/4 = 35/12.
        let t: Vec<f64> = (1..=6).map(f64::from).collect();
        let mean = t.iter().sum::<f64>() / 6.0;
        let var = t.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 6.0;
        assert!((TargetScale::durations(6).variance - var).abs() < 1e-12);
        assert!((TargetScale::indicator(3).variance - 2.0 / 9.0).abs() < 1e-12);
        assert!((TargetScale::interval(-2.0, 2.0).variance - 16.0 / 12.0).abs() < 1e-12);
        assert!(TargetScale::durations(1).is_valid());
    }
}
