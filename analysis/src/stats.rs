//! Descriptive statistics and two-sample t-tests (paired and Welch), with two-sided p-values
//! from the Student t distribution of `statrs`.

use statrs::distribution::{ContinuousCDF, StudentsT};

/// Mean of `values` (NaN for an empty slice).
pub fn mean(values: &[f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.iter().sum::<f64>() / values.len() as f64
}

/// Sample variance with `n - 1` in the denominator (0 for a single value, NaN for none).
pub fn sample_variance(values: &[f64]) -> f64 {
    match values.len() {
        0 => f64::NAN,
        1 => 0.0,
        n => {
            let m = mean(values);
            values.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n as f64 - 1.0)
        }
    }
}

/// Sample standard deviation with `n - 1` in the denominator (0 for a single value, NaN for none).
pub fn sample_std(values: &[f64]) -> f64 {
    sample_variance(values).sqrt()
}

/// Mean and sample standard deviation (see [`mean`] and [`sample_std`]).
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    (mean(values), sample_std(values))
}

/// The outcome of a two-sample t-test of `a` against `b`.
#[derive(Clone, Debug, PartialEq)]
pub struct TTest {
    /// The t statistic; positive when `a` has the larger mean.
    pub t: f64,
    /// Degrees of freedom (`n - 1` for the paired test, Welch–Satterthwaite for Welch's).
    pub df: f64,
    /// Two-sided p-value, `P(|T| >= |t|)` for `T ~ t(df)`.
    pub p_value: f64,
    /// Mean of `a` minus mean of `b` (for the paired test, the mean of the differences, which
    /// is the same number).
    pub mean_diff: f64,
    /// Number of values of `a` used (pairs, for the paired test).
    pub n_a: usize,
    /// Number of values of `b` used (pairs, for the paired test).
    pub n_b: usize,
}

/// Two-sided p-value of a t statistic with `df` degrees of freedom: `2 P(T >= |t|)`.
///
/// An infinite `t` gives 0; a NaN `t` or an invalid `df` gives NaN.
pub fn two_sided_p(t: f64, df: f64) -> f64 {
    if t.is_nan() || df.is_nan() || df <= 0.0 {
        return f64::NAN;
    }
    if t.is_infinite() {
        return 0.0;
    }
    match StudentsT::new(0.0, 1.0, df) {
        Ok(dist) => (2.0 * dist.sf(t.abs())).min(1.0),
        Err(_) => f64::NAN,
    }
}

/// `t = diff / se` with the conventions for a zero standard error: `t = 0` when the difference
/// is 0 too (identical samples), `t = ±inf` otherwise.
fn t_ratio(diff: f64, se: f64) -> f64 {
    if se > 0.0 {
        diff / se
    } else if diff == 0.0 {
        0.0
    } else {
        diff.signum() * f64::INFINITY
    }
}

/// Paired t-test of `a` against `b`, where `a[i]` and `b[i]` form a pair (for instance the same
/// seed): `t = mean(d) / (sd(d) / sqrt(n))`, `d = a - b`, `df = n - 1`.
///
/// Returns `None` when the slices differ in length or hold fewer than 2 pairs.
pub fn paired_t_test(a: &[f64], b: &[f64]) -> Option<TTest> {
    let n = a.len();
    if n != b.len() || n < 2 {
        return None;
    }
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let (md, sd) = mean_std(&d);
    let t = t_ratio(md, sd / (n as f64).sqrt());
    let df = n as f64 - 1.0;
    Some(TTest {
        t,
        df,
        p_value: two_sided_p(t, df),
        mean_diff: md,
        n_a: n,
        n_b: n,
    })
}

/// Welch's (unequal variances, unpaired) t-test of `a` against `b`:
/// `t = (mean(a) - mean(b)) / sqrt(va / na + vb / nb)` with the Welch–Satterthwaite degrees of
/// freedom `(va/na + vb/nb)^2 / ((va/na)^2 / (na-1) + (vb/nb)^2 / (nb-1))` (sample variances).
/// When both variances are 0 the degrees of freedom are taken as `na + nb - 2`.
///
/// Returns `None` when either sample has fewer than 2 values.
pub fn welch_t_test(a: &[f64], b: &[f64]) -> Option<TTest> {
    let (na, nb) = (a.len(), b.len());
    if na < 2 || nb < 2 {
        return None;
    }
    let (ma, mb) = (mean(a), mean(b));
    let qa = sample_variance(a) / na as f64;
    let qb = sample_variance(b) / nb as f64;
    let se2 = qa + qb;
    let diff = ma - mb;
    let t = t_ratio(diff, se2.sqrt());
    let df = if se2 > 0.0 {
        se2 * se2 / (qa * qa / (na as f64 - 1.0) + qb * qb / (nb as f64 - 1.0))
    } else {
        (na + nb) as f64 - 2.0
    };
    Some(TTest {
        t,
        df,
        p_value: two_sided_p(t, df),
        mean_diff: diff,
        n_a: na,
        n_b: nb,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn descriptive() {
        assert!(mean(&[]).is_nan());
        assert_eq!(sample_std(&[3.0]), 0.0);
        let (m, s) = mean_std(&[2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0]);
        assert!((m - 5.0).abs() < 1e-12);
        // Sum of squares 32, n - 1 = 7.
        assert!((s - (32.0f64 / 7.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn degenerate_cases() {
        assert!(paired_t_test(&[1.0], &[2.0]).is_none());
        assert!(paired_t_test(&[1.0, 2.0], &[2.0]).is_none());
        assert!(welch_t_test(&[1.0, 2.0], &[2.0]).is_none());
        let same = paired_t_test(&[1.0, 2.0], &[1.0, 2.0]).unwrap();
        assert_eq!((same.t, same.p_value), (0.0, 1.0));
        let shifted = paired_t_test(&[2.0, 3.0], &[1.0, 2.0]).unwrap();
        assert_eq!((shifted.t, shifted.p_value), (f64::INFINITY, 0.0));
        assert!(two_sided_p(f64::NAN, 3.0).is_nan());
        assert!(two_sided_p(1.0, 0.0).is_nan());
    }
}
