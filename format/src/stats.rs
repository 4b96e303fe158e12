//! The mean and standard deviation every crate of the workspace uses.

/// Mean and sample variance (`n - 1` in the denominator) of `values`.
///
/// An empty slice gives `(0, 0)` and a single value a variance of 0. The results files never
/// hold a NaN for "no values" (JSON cannot carry one), so a caller that must tell an empty
/// slice apart checks its length.
pub fn mean_variance(values: &[f64]) -> (f64, f64) {
    let n = values.len();
    if n == 0 {
        return (0.0, 0.0);
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, 0.0);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0);
    (mean, var)
}

/// Mean and sample standard deviation (`n - 1` in the denominator) of `values`: the square
/// root of [`mean_variance`]'s variance, with its rule for an empty slice (`(0, 0)`) and a
/// single value (std 0).
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    let (mean, var) = mean_variance(values);
    (mean, var.sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form() {
        assert_eq!(mean_std(&[]), (0.0, 0.0));
        assert_eq!(mean_std(&[3.0]), (3.0, 0.0));
        // 1, 2, ..., n: mean (n + 1) / 2, sample variance n (n + 1) / 12.
        for n in [2usize, 3, 10, 101] {
            let values: Vec<f64> = (1..=n).map(|k| k as f64).collect();
            let nf = n as f64;
            let (m, v) = mean_variance(&values);
            assert_eq!(m, (nf + 1.0) / 2.0);
            assert!(
                (v - nf * (nf + 1.0) / 12.0).abs() <= 1e-12 * v,
                "n = {n}: {v}"
            );
            let (m2, s) = mean_std(&values);
            assert_eq!((m2, s), (m, v.sqrt()));
        }
        // A shifted and scaled sample: mean a + b mean(x), std |b| std(x).
        let (m, s) = mean_std(&[-7.0, -3.0, 1.0]);
        assert_eq!((m, s), (-3.0, 4.0));
    }
}
