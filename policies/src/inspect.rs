//! Backend of `stps gp FILE.json`: evaluates the weighted sparse-GP bound, its gradient with
//! respect to the raw (positive) hyperparameters and, optionally, predictions, for an SE-ARD
//! kernel described in JSON. Meant for checking the implementation against other code (e.g.
//! a numpy or GPflow script).
//!
//! Input (all fields required except `Xtest`; unknown fields are refused):
//!
//! ```json
//! { "X": [[0.1, 0.2], ...], "y": [...], "w": [...], "Z": [[...], ...],
//!   "kernel_variance": 1.0, "lengthscales": [1.0, 2.0], "noise_variance": 0.1,
//!   "mean": 0.0, "jitter": 1e-6, "Xtest": [[...], ...] }
//! ```
//!
//! `D` is the length of `lengthscales`; every row of `X`, `Z` and `Xtest` must have `D`
//! entries. The noise floor is 0, so `noise_variance = exp(log_noise)`.
//!
//! Output: `bound` (the bound `F` of [`crate::sgp`]), `jitter_used`, `grad` with
//! `kernel_variance`, `lengthscales` (`D`), `noise_variance`, `mean`, `Z` (`M x D`) — all
//! derivatives of `F` with respect to the raw values — and, when `Xtest` is given, `predict`
//! with `mean` and `var_f` (latent variance) at each test row. Every output number is finite:
//! where one is not (inputs near the limits of `f64`), the evaluation fails with
//! [`GpError::NonFiniteOutput`] naming it.

use crate::sgp::{GpError, SparseGp, WeightedData};
use gpstps_kernels::{Kernel, SquaredExponentialArd};
use ndarray::{Array1, Array2};
use serde::{Deserialize, Serialize};

/// Parsed input of [`evaluate_json`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InspectInput {
    /// Training inputs, `N` rows of `D` numbers.
    #[serde(rename = "X")]
    pub x: Vec<Vec<f64>>,
    /// Training targets (`N`).
    pub y: Vec<f64>,
    /// Positive weights (`N`).
    pub w: Vec<f64>,
    /// Pseudo-inputs, `M` rows of `D` numbers.
    #[serde(rename = "Z")]
    pub z: Vec<Vec<f64>>,
    /// SE kernel variance (positive).
    pub kernel_variance: f64,
    /// SE lengthscales (`D`, positive).
    pub lengthscales: Vec<f64>,
    /// Noise variance (positive; no floor).
    pub noise_variance: f64,
    /// Constant prior mean.
    pub mean: f64,
    /// Jitter on `K_mm`'s diagonal (`>= 0`).
    pub jitter: f64,
    /// Optional test inputs for predictions.
    #[serde(rename = "Xtest", default, skip_serializing_if = "Option::is_none")]
    pub xtest: Option<Vec<Vec<f64>>>,
}

/// Gradient of the bound with respect to the raw values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InspectGrad {
    /// `dF / d kernel_variance`.
    pub kernel_variance: f64,
    /// `dF / d lengthscale_d`.
    pub lengthscales: Vec<f64>,
    /// `dF / d noise_variance`.
    pub noise_variance: f64,
    /// `dF / d mean`.
    pub mean: f64,
    /// `dF / dZ` (`M x D`).
    #[serde(rename = "Z")]
    pub z: Vec<Vec<f64>>,
}

/// Predictions at `Xtest`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InspectPredict {
    /// Predictive mean.
    pub mean: Vec<f64>,
    /// Predictive latent variance.
    pub var_f: Vec<f64>,
}

/// Output of [`evaluate_json`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InspectOutput {
    /// The bound `F`.
    pub bound: f64,
    /// Jitter actually added to `K_mm` (the requested one unless escalation was needed).
    pub jitter_used: f64,
    /// Raw-value gradient of `F`.
    pub grad: InspectGrad,
    /// Predictions, present only when `Xtest` was given.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub predict: Option<InspectPredict>,
}

fn positive(name: &str, v: f64) -> Result<(), GpError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(GpError::InvalidValue {
            name: name.into(),
            value: v,
            reason: "must be positive and finite",
        })
    }
}

/// `rows` as an `n x d` matrix, with errors naming `field` and the row.
fn matrix(field: &str, rows: &[Vec<f64>], d: usize) -> Result<Array2<f64>, GpError> {
    let mut out = Array2::zeros((rows.len(), d));
    for (i, row) in rows.iter().enumerate() {
        if row.len() != d {
            return Err(GpError::ShapeMismatch {
                what: format!("{field}[{i}] length (D = length of lengthscales)"),
                expected: d,
                found: row.len(),
            });
        }
        for (j, &v) in row.iter().enumerate() {
            out[[i, j]] = v;
        }
    }
    Ok(out)
}

/// Evaluates a parsed input (see the module docs).
pub fn evaluate(input: &InspectInput) -> Result<InspectOutput, GpError> {
    let d = input.lengthscales.len();
    if d == 0 {
        return Err(GpError::InvalidInput(
            "`lengthscales` must hold at least one value".into(),
        ));
    }
    positive("kernel_variance", input.kernel_variance)?;
    for (i, &l) in input.lengthscales.iter().enumerate() {
        positive(&format!("lengthscales[{i}]"), l)?;
    }
    positive("noise_variance", input.noise_variance)?;
    let n = input.x.len();
    if input.y.len() != n {
        return Err(GpError::ShapeMismatch {
            what: "y length (rows of X)".into(),
            expected: n,
            found: input.y.len(),
        });
    }
    if input.w.len() != n {
        return Err(GpError::ShapeMismatch {
            what: "w length (rows of X)".into(),
            expected: n,
            found: input.w.len(),
        });
    }
    let x = matrix("X", &input.x, d)?;
    let z = matrix("Z", &input.z, d)?;
    let data = WeightedData::new(
        x,
        Array1::from(input.y.clone()),
        Array1::from(input.w.clone()),
    )?;
    let kernel: Box<dyn Kernel> = Box::new(SquaredExponentialArd::new(
        input.kernel_variance,
        input.lengthscales.clone(),
    )?);
    let gp = SparseGp::new(
        kernel,
        z,
        input.noise_variance,
        0.0,
        input.mean,
        input.jitter,
    )?;
    let (bound, g) = gp.bound_and_grad(&data)?;

    // Unconstrained -> raw: d/dv = d/dlog v / v, d/dl = d/dlog l / l.
    let k = gp.kernel();
    let vi = k.log_variance_index().unwrap_or(0);
    let grad = InspectGrad {
        kernel_variance: g.kernel[vi] / k.variance(),
        lengthscales: k
            .log_lengthscale_indices()
            .iter()
            .zip(k.lengthscales())
            .map(|(&i, &l)| g.kernel[i] / l)
            .collect(),
        noise_variance: g.noise_variance,
        mean: g.mean,
        z: g.inducing.rows().into_iter().map(|r| r.to_vec()).collect(),
    };
    let predict = match &input.xtest {
        None => None,
        Some(rows) => {
            let xs = matrix("Xtest", rows, d)?;
            let p = gp.posterior(&data)?.predict(xs.view())?;
            Some(InspectPredict {
                mean: p.mean.to_vec(),
                var_f: p.var_f.to_vec(),
            })
        }
    };
    let out = InspectOutput {
        bound,
        jitter_used: g.jitter_used,
        grad,
        predict,
    };
    check_output_finite(&out)?;
    Ok(out)
}

/// Refuses an output holding a non-finite number, naming the first one: JSON cannot represent
/// it (serde would write `null`), and a script comparing outputs must not take it for a value.
fn check_output_finite(out: &InspectOutput) -> Result<(), GpError> {
    fn finite(value: f64, field: impl FnOnce() -> String) -> Result<(), GpError> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(GpError::NonFiniteOutput {
                field: field(),
                value,
            })
        }
    }
    finite(out.bound, || "bound".into())?;
    finite(out.jitter_used, || "jitter_used".into())?;
    let g = &out.grad;
    finite(g.kernel_variance, || "grad.kernel_variance".into())?;
    for (i, &v) in g.lengthscales.iter().enumerate() {
        finite(v, || format!("grad.lengthscales[{i}]"))?;
    }
    finite(g.noise_variance, || "grad.noise_variance".into())?;
    finite(g.mean, || "grad.mean".into())?;
    for (i, row) in g.z.iter().enumerate() {
        for (j, &v) in row.iter().enumerate() {
            finite(v, || format!("grad.Z[{i}][{j}]"))?;
        }
    }
    if let Some(p) = &out.predict {
        for (i, &v) in p.mean.iter().enumerate() {
            finite(v, || format!("predict.mean[{i}]"))?;
        }
        for (i, &v) in p.var_f.iter().enumerate() {
            finite(v, || format!("predict.var_f[{i}]"))?;
        }
    }
    Ok(())
}

/// Parses `input` (JSON), evaluates it and returns the output as JSON. Parse errors (unknown or
/// missing fields, wrong types) and invalid values are [`GpError`]s naming the field.
pub fn evaluate_json(input: &str) -> Result<serde_json::Value, GpError> {
    let parsed: InspectInput =
        serde_json::from_str(input).map_err(|source| GpError::Json { source })?;
    let out = evaluate(&parsed)?;
    serde_json::to_value(out).map_err(|source| GpError::Json { source })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sgp::tests::{dense_bound, Lcg};
    use gpstps_kernels::KernelError;

    fn rows(a: &Array2<f64>) -> Vec<Vec<f64>> {
        a.rows().into_iter().map(|r| r.to_vec()).collect()
    }

    fn sample_input(with_test: bool) -> InspectInput {
        let mut rng = Lcg::new(17);
        InspectInput {
            x: rows(&rng.matrix(7, 2, -2.0, 2.0)),
            y: rng.vector(7, -1.0, 1.0).to_vec(),
            w: rng.vector(7, 0.3, 2.0).to_vec(),
            z: rows(&rng.matrix(3, 2, -1.0, 1.0)),
            kernel_variance: 1.4,
            lengthscales: vec![0.8, 1.3],
            noise_variance: 0.2,
            mean: 0.3,
            jitter: 1e-8,
            xtest: with_test.then(|| rows(&rng.matrix(4, 2, -2.0, 2.0))),
        }
    }

    /// The dense bound of `input`, built independently of `evaluate`.
    fn dense(input: &InspectInput) -> f64 {
        let d = input.lengthscales.len();
        let k: Box<dyn Kernel> = Box::new(
            SquaredExponentialArd::new(input.kernel_variance, input.lengthscales.clone()).unwrap(),
        );
        let gp = SparseGp::new(
            k,
            matrix("Z", &input.z, d).unwrap(),
            input.noise_variance,
            0.0,
            input.mean,
            input.jitter,
        )
        .unwrap();
        let data = WeightedData::new(
            matrix("X", &input.x, d).unwrap(),
            Array1::from(input.y.clone()),
            Array1::from(input.w.clone()),
        )
        .unwrap();
        dense_bound(&gp, &data)
    }

    #[test]
    fn json_matches_dense_bound_and_raw_finite_differences() {
        let input = sample_input(true);
        let json = serde_json::to_string(&input).unwrap();
        let out: InspectOutput = serde_json::from_value(evaluate_json(&json).unwrap()).unwrap();
        let db = dense(&input);
        assert!(
            (out.bound - db).abs() < 1e-8 * db.abs(),
            "{} vs {db}",
            out.bound
        );

        // Central differences of the dense bound in the raw values.
        let fd = |f: &dyn Fn(&mut InspectInput, f64), h: f64| {
            let mut a = input.clone();
            f(&mut a, h);
            let mut b = input.clone();
            f(&mut b, -h);
            (dense(&a) - dense(&b)) / (2.0 * h)
        };
        let close = |a: f64, b: f64, what: &str| {
            assert!(
                (a - b).abs() <= 1e-5 * b.abs().max(1e-3),
                "{what}: {a} vs fd {b}"
            );
        };
        close(
            out.grad.kernel_variance,
            fd(&|i, h| i.kernel_variance += h, 1e-6),
            "kernel_variance",
        );
        for dd in 0..2 {
            close(
                out.grad.lengthscales[dd],
                fd(&|i, h| i.lengthscales[dd] += h, 1e-6),
                "lengthscale",
            );
        }
        close(
            out.grad.noise_variance,
            fd(&|i, h| i.noise_variance += h, 1e-7),
            "noise_variance",
        );
        close(out.grad.mean, fd(&|i, h| i.mean += h, 1e-6), "mean");
        for m in 0..3 {
            for dd in 0..2 {
                close(
                    out.grad.z[m][dd],
                    fd(&|i, h| i.z[m][dd] += h, 1e-6),
                    &format!("Z[{m}][{dd}]"),
                );
            }
        }
        let p = out.predict.expect("predictions");
        assert_eq!(p.mean.len(), 4);
        assert!(p.var_f.iter().all(|v| *v >= 0.0));
        assert_eq!(out.jitter_used, 1e-8);
    }

    #[test]
    fn json_without_xtest_omits_predict() {
        let json = serde_json::to_string(&sample_input(false)).unwrap();
        let v = evaluate_json(&json).unwrap();
        assert!(v.get("predict").is_none());
        assert!(v["bound"].is_f64());
        assert_eq!(v["grad"]["Z"].as_array().map(|a| a.len()), Some(3));
        assert_eq!(
            v["grad"]["lengthscales"].as_array().map(|a| a.len()),
            Some(2)
        );
    }

    #[test]
    fn json_errors_name_the_field() {
        let good = serde_json::to_value(sample_input(true)).unwrap();
        let err = |v: &serde_json::Value| evaluate_json(&v.to_string()).unwrap_err().to_string();

        let mut v = good.clone();
        v["extra"] = serde_json::json!(1);
        assert!(err(&v).contains("extra"), "{}", err(&v));
        let mut v = good.clone();
        v.as_object_mut().unwrap().remove("Z");
        assert!(err(&v).contains("`Z`"), "{}", err(&v));
        let mut v = good.clone();
        v["X"][2] = serde_json::json!([1.0]);
        assert!(err(&v).contains("X[2]"), "{}", err(&v));
        let mut v = good.clone();
        v["Z"][1] = serde_json::json!([1.0, 2.0, 3.0]);
        assert!(err(&v).contains("Z[1]"), "{}", err(&v));
        let mut v = good.clone();
        v["Xtest"][0] = serde_json::json!([]);
        assert!(err(&v).contains("Xtest[0]"), "{}", err(&v));
        let mut v = good.clone();
        v["y"] = serde_json::json!([1.0]);
        assert!(err(&v).contains("y length"), "{}", err(&v));
        let mut v = good.clone();
        v["w"][3] = serde_json::json!(0.0);
        assert!(err(&v).contains("w[3]"), "{}", err(&v));
        let mut v = good.clone();
        v["lengthscales"][1] = serde_json::json!(-1.0);
        assert!(err(&v).contains("lengthscales[1]"), "{}", err(&v));
        let mut v = good.clone();
        v["noise_variance"] = serde_json::json!(0.0);
        assert!(err(&v).contains("noise_variance"), "{}", err(&v));
        let mut v = good.clone();
        v["kernel_variance"] = serde_json::json!("one");
        assert!(err(&v).contains("invalid type"), "{}", err(&v));
        assert!(evaluate_json("not json").is_err());
    }

    #[test]
    fn pseudo_inputs_at_the_limits_of_f64_give_an_error_naming_the_entry() {
        // The distances between these pseudo-inputs overflow: the lengthscale and Z gradients
        // are NaN while the bound stays finite.
        let mut v = serde_json::to_value(sample_input(true)).unwrap();
        v["Z"] = serde_json::json!([[1e308, 0.0], [-1e308, 0.0], [0.0, 0.0]]);
        match evaluate_json(&v.to_string()) {
            Err(GpError::NonFiniteOutput { field, value }) => {
                assert_eq!(field, "grad.lengthscales[0]");
                assert!(!value.is_finite());
            }
            other => panic!("a non-finite gradient was not refused: {other:?}"),
        }
    }

    #[test]
    fn each_non_finite_output_entry_is_named() {
        let out: InspectOutput = serde_json::from_value(
            evaluate_json(&serde_json::to_string(&sample_input(true)).unwrap()).unwrap(),
        )
        .unwrap();
        assert!(check_output_finite(&out).is_ok());
        type Entry = fn(&mut InspectOutput) -> &mut f64;
        let entries: [(&str, Entry); 9] = [
            ("bound", |o| &mut o.bound),
            ("jitter_used", |o| &mut o.jitter_used),
            ("grad.kernel_variance", |o| &mut o.grad.kernel_variance),
            ("grad.lengthscales[1]", |o| &mut o.grad.lengthscales[1]),
            ("grad.noise_variance", |o| &mut o.grad.noise_variance),
            ("grad.mean", |o| &mut o.grad.mean),
            ("grad.Z[2][1]", |o| &mut o.grad.z[2][1]),
            ("predict.mean[3]", |o| {
                &mut o.predict.as_mut().unwrap().mean[3]
            }),
            ("predict.var_f[0]", |o| {
                &mut o.predict.as_mut().unwrap().var_f[0]
            }),
        ];
        for (name, entry) in entries {
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let mut o = out.clone();
                *entry(&mut o) = bad;
                match check_output_finite(&o) {
                    Err(GpError::NonFiniteOutput { field, value }) => {
                        assert_eq!(field, name);
                        assert_eq!(value.to_bits(), bad.to_bits());
                    }
                    other => panic!("{name} = {bad} accepted: {other:?}"),
                }
            }
        }
    }

    #[test]
    fn wrapped_errors_keep_their_source() {
        use std::error::Error;
        let parse = evaluate_json("{\"X\": [[1.0]],").unwrap_err();
        let source = parse
            .source()
            .expect("a parse error keeps the parser's error");
        let json = source
            .downcast_ref::<serde_json::Error>()
            .expect("the source is serde_json's error");
        assert!(json.is_eof(), "{json}");

        let mut v = serde_json::to_value(sample_input(false)).unwrap();
        // Positive, so past the input checks, but too small for the kernel.
        v["lengthscales"][0] = serde_json::json!(1e-200);
        let kernel = evaluate_json(&v.to_string()).unwrap_err();
        assert!(
            matches!(kernel, GpError::Kernel(_)),
            "a kernel's refusal is a kernel error: {kernel}"
        );
        let source = kernel.source().expect("a kernel error keeps its source");
        assert!(source.downcast_ref::<KernelError>().is_some(), "{source}");
    }
}
