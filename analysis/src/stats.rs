//! Two-sample t-tests (paired and Welch), with two-sided p-values from the Student t
//! distribution of `statrs`; the mean and standard deviation are the results format's
//! ([`mean_std`], an empty slice gives `(0, 0)`).

use statrs::distribution::{ContinuousCDF, StudentsT};

pub use gpstps_format::stats::{mean_std, mean_variance};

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
    let ((ma, va), (mb, vb)) = (mean_variance(a), mean_variance(b));
    let qa = va / na as f64;
    let qb = vb / nb as f64;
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
