//! t-tests against hand-checked values.

use gpstps_analysis::stats::{mean_std, paired_t_test, two_sided_p, welch_t_test};

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// Student's sleep data (Cushny & Peebles, R's `sleep`): extra hours of sleep with two drugs
/// on the same ten patients. R's `t.test(extra ~ group, data = sleep, paired = TRUE)` prints
/// t = -4.0621, df = 9, p-value = 0.002833 (mean difference -1.58); the unpaired Welch test
/// prints t = -1.8608, df = 17.776, p-value = 0.07939.
const SLEEP_1: [f64; 10] = [0.7, -1.6, -0.2, -1.2, -0.1, 3.4, 3.7, 0.8, 0.0, 2.0];
const SLEEP_2: [f64; 10] = [1.9, 0.8, 1.1, 0.1, -0.1, 4.4, 5.5, 1.6, 4.6, 3.4];

#[test]
fn paired_sleep_data() {
    let t = paired_t_test(&SLEEP_1, &SLEEP_2).unwrap();
    assert!(close(t.mean_diff, -1.58, 1e-12), "{t:?}");
    assert!(close(t.t, -4.0621, 5e-5), "{t:?}");
    assert_eq!(t.df, 9.0);
    assert!(close(t.p_value, 0.002833, 5e-7), "{t:?}");
    assert_eq!((t.n_a, t.n_b), (10, 10));
    // Swapping the samples flips t and keeps p.
    let s = paired_t_test(&SLEEP_2, &SLEEP_1).unwrap();
    assert!(close(s.t, -t.t, 1e-12) && close(s.p_value, t.p_value, 1e-15));
}

#[test]
fn welch_sleep_data() {
    let t = welch_t_test(&SLEEP_1, &SLEEP_2).unwrap();
    assert!(close(t.t, -1.8608, 5e-5), "{t:?}");
    assert!(close(t.df, 17.776, 5e-4), "{t:?}");
    assert!(close(t.p_value, 0.07939, 5e-6), "{t:?}");
    assert!(close(t.mean_diff, 0.75 - 2.33, 1e-12));
}

/// d = [1, 2, 3]: mean 2, sd 1, t = 2 / (1 / sqrt 3) = 2 sqrt 3, df = 2. For df = 2 the
/// two-sided p-value has the closed form 1 - |t| / sqrt(2 + t^2) = 1 - sqrt(12 / 14).
#[test]
fn paired_closed_form_df2() {
    let a = [2.0, 4.0, 6.0];
    let b = [1.0, 2.0, 3.0];
    let t = paired_t_test(&a, &b).unwrap();
    assert!(close(t.t, 2.0 * 3f64.sqrt(), 1e-12));
    assert_eq!(t.df, 2.0);
    let p = 1.0 - (12.0f64 / 14.0).sqrt();
    assert!(close(t.p_value, p, 1e-10), "{} vs {p}", t.p_value);
    assert!(close(p, 0.074180, 1e-6));
}

/// [1, 2, 3] vs [4, 5, 6]: equal sizes and variances, so Welch's df is 2 (n - 1) = 4 and
/// t = -3 / sqrt(1/3 + 1/3) = -3.674235. For df = 4 the CDF has the closed form
/// F(t) = 1/2 + (3/8) x (1 - x^2 / (12 q)) / sqrt(q), q = 1 + x^2 / 4.
#[test]
fn welch_closed_form_df4() {
    let t = welch_t_test(&[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0]).unwrap();
    assert!(close(t.t, -3.0 / (2.0f64 / 3.0).sqrt(), 1e-12));
    assert!(close(t.df, 4.0, 1e-12));
    let x = t.t.abs();
    let q = 1.0 + x * x / 4.0;
    let cdf = 0.5 + 3.0 / 8.0 * x / q.sqrt() * (1.0 - x * x / (12.0 * q));
    let p = 2.0 * (1.0 - cdf);
    assert!(close(t.p_value, p, 1e-10), "{} vs {p}", t.p_value);
    assert!(close(p, 0.021312, 1e-6));
}

/// [1, 2, 3] (var 1) vs [2, 4, 6] (var 4): t = -2 / sqrt(5/3), Welch df = 50/17.
#[test]
fn welch_unequal_variances() {
    let t = welch_t_test(&[1.0, 2.0, 3.0], &[2.0, 4.0, 6.0]).unwrap();
    assert!(close(t.t, -2.0 / (5.0f64 / 3.0).sqrt(), 1e-12));
    assert!(close(t.df, 50.0 / 17.0, 1e-12));
    // Between the p-values at df = 2 and df = 3 (the t tail shrinks as df grows).
    assert!(two_sided_p(t.t, 3.0) < t.p_value && t.p_value < two_sided_p(t.t, 2.0));
}

/// Textbook critical values: t(0.975; 4) = 2.776445, t(0.975; 10) = 2.228139,
/// t(0.995; 9) = 3.249836; and df = 1 is the Cauchy: p = 1 - (2 / pi) atan |t|.
#[test]
fn two_sided_p_table_values() {
    assert!(close(two_sided_p(2.776445, 4.0), 0.05, 1e-6));
    assert!(close(two_sided_p(-2.228139, 10.0), 0.05, 1e-6));
    assert!(close(two_sided_p(3.249836, 9.0), 0.01, 1e-6));
    for t in [0.3, 1.0, 4.0, 40.0] {
        let p = 1.0 - 2.0 / std::f64::consts::PI * f64::atan(t);
        assert!(close(two_sided_p(t, 1.0), p, 1e-10));
    }
    assert_eq!(two_sided_p(0.0, 5.0), 1.0);
    // A tiny p-value stays accurate (not 1 - 1): df = 2, t = 1000.
    let p = two_sided_p(1000.0, 2.0);
    let exact = 1.0 - 1000.0 / (2.0f64 + 1e6).sqrt();
    assert!(close(p / exact, 1.0, 1e-4), "{p} vs {exact}");
}

#[test]
fn too_few_values() {
    assert!(paired_t_test(&[1.0], &[1.0]).is_none());
    assert!(welch_t_test(&[1.0], &[1.0, 2.0]).is_none());
    let (m, s) = mean_std(&SLEEP_1);
    assert!(close(m, 0.75, 1e-12) && s > 0.0);
}
