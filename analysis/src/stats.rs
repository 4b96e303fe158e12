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

/// The largest absolute value of `v`, or 1 when that is 0 or not finite (nothing to scale).
fn largest_magnitude(v: &[f64]) -> f64 {
    let m = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if m > 0.0 && m.is_finite() {
        m
    } else {
        1.0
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
    // t does not change when every difference is scaled: scaled to at most 1 in size, tiny
    // differences (returns of 1e-300) do not underflow to a standard deviation of 0.
    let scale = largest_magnitude(&d);
    let scaled: Vec<f64> = d.iter().map(|x| x / scale).collect();
    let (ms, ss) = mean_std(&scaled);
    let md = mean_std(&d).0;
    let t = t_ratio(ms, ss / (n as f64).sqrt());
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
    let diff = mean_variance(a).0 - mean_variance(b).0;
    // t and the degrees of freedom do not change when both samples are scaled alike.
    let scale = largest_magnitude(a).max(largest_magnitude(b));
    let scaled = |v: &[f64]| -> Vec<f64> { v.iter().map(|x| x / scale).collect() };
    let ((ma, va), (mb, vb)) = (mean_variance(&scaled(a)), mean_variance(&scaled(b)));
    let qa = va / na as f64;
    let qb = vb / nb as f64;
    let se2 = qa + qb;
    let t = t_ratio(ma - mb, se2.sqrt());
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

    #[test]
    fn tiny_values_do_not_underflow_to_a_zero_spread() {
        // The same samples scaled by 1e-300: their squares underflow, their t does not.
        let (a, b) = ([1.0, 3.0, 2.5], [0.0, 0.5, 0.25]);
        let tiny = |v: &[f64]| -> Vec<f64> { v.iter().map(|x| x * 1e-300).collect() };
        let (p, q) = (
            paired_t_test(&a, &b).unwrap(),
            paired_t_test(&tiny(&a), &tiny(&b)).unwrap(),
        );
        assert!(
            (p.t - q.t).abs() < 1e-9 * p.t.abs() && p.t.is_finite(),
            "{p:?} {q:?}"
        );
        assert!((p.p_value - q.p_value).abs() < 1e-9);
        assert!((q.mean_diff / 1e-300 - p.mean_diff).abs() < 1e-9);
        let (w, v) = (
            welch_t_test(&a, &b).unwrap(),
            welch_t_test(&tiny(&a), &tiny(&b)).unwrap(),
        );
        assert!(
            (w.t - v.t).abs() < 1e-9 * w.t.abs() && (w.df - v.df).abs() < 1e-9,
            "{w:?} {v:?}"
        );
    }
}
