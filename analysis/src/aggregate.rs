//! Aggregate statistics of scores over runs and tasks, with stratified-bootstrap confidence
//! intervals, as rliable defines them (Agarwal et al., "Deep Reinforcement Learning at the
//! Edge of the Statistical Precipice", NeurIPS 2021; github.com/google-research/rliable).
//!
//! Scores are given per task (a stratum) as the scores of its runs (here, seeds):
//! `scores[m][i]` is run `i` on task `m`. Within one results folder there is one task.
//!
//! - [`mean`]: the mean over tasks of each task's mean over runs (rliable's `aggregate_mean`).
//! - [`iqm`]: the interquartile mean of all scores pooled, `scipy.stats.trim_mean(scores,
//!   0.25)` (rliable's `aggregate_iqm`): the scores sorted, `floor(n / 4)` cut from each end,
//!   the mean of the rest (so below 4 scores nothing is cut).
//! - [`median`]: the median of all scores pooled (for one task, the median over seeds).
//!   rliable's `aggregate_median` is the median over tasks of the per-task means, which for
//!   one task would be the mean; the pooled median is what a table over seeds means by it.
//! - [`probability_of_improvement`]: `P(X > Y)` of a run of method X against a run of
//!   method Y on the same task, ties counted as one half (the Mann-Whitney U statistic over
//!   `n_x n_y`), averaged over tasks (rliable's `probability_of_improvement`).
//! - [`fraction_above`]: the fraction of all scores above a threshold (strictly), the
//!   performance profile (score distribution) at that threshold (rliable's
//!   `_run_score_deviation`).
//!
//! [`Bootstrap`] gives the percentile interval of a statistic over resamples that draw each
//! task's runs with replacement, within the task (rliable's `StratifiedBootstrap` with
//! `method = "percentile"`; two methods' runs are drawn independently, as rliable's
//! `StratifiedIndependentBootstrap`). The quantiles interpolate linearly between order
//! statistics (numpy's default). Resamples are drawn from a seeded ChaCha12 stream, the
//! generator of every gpstps stream, so an interval is the same on every machine and run.

use chacha20::ChaCha12Rng;
use rand::{RngExt, SeedableRng};

/// Scores per task: `scores[m]` holds the runs' scores on task `m`.
pub type Scores = [Vec<f64>];

fn pooled(scores: &Scores) -> Vec<f64> {
    let mut all: Vec<f64> = scores.iter().flatten().copied().collect();
    all.sort_by(f64::total_cmp);
    all
}

/// The mean over tasks of each task's mean score (NaN without scores; a task without
/// runs is left out).
pub fn mean(scores: &Scores) -> f64 {
    let means: Vec<f64> = scores
        .iter()
        .filter(|t| !t.is_empty())
        .map(|t| t.iter().sum::<f64>() / t.len() as f64)
        .collect();
    if means.is_empty() {
        f64::NAN
    } else {
        means.iter().sum::<f64>() / means.len() as f64
    }
}

/// The interquartile mean of all scores: sorted, `floor(n / 4)` cut from each end, the mean
/// of the rest (NaN without scores).
pub fn iqm(scores: &Scores) -> f64 {
    let all = pooled(scores);
    let cut = all.len() / 4;
    let kept = &all[cut..all.len() - cut];
    if kept.is_empty() {
        f64::NAN
    } else {
        kept.iter().sum::<f64>() / kept.len() as f64
    }
}

/// The median of all scores (the mean of the two middle ones for an even count; NaN
/// without scores).
pub fn median(scores: &Scores) -> f64 {
    quantile_sorted(&pooled(scores), 0.5)
}

/// The fraction of all scores strictly above `threshold` (NaN without scores).
pub fn fraction_above(scores: &Scores, threshold: f64) -> f64 {
    let (above, n) = scores
        .iter()
        .flatten()
        .fold((0usize, 0usize), |(a, n), &s| {
            (a + usize::from(s > threshold), n + 1)
        });
    if n == 0 {
        f64::NAN
    } else {
        above as f64 / n as f64
    }
}

/// `P(X > Y)`, ties one half, of a run of `x` against a run of `y` on the same task,
/// averaged over the tasks both have runs on (`x[m]` and `y[m]` are task `m`'s; NaN
/// without such a task).
pub fn probability_of_improvement(x: &Scores, y: &Scores) -> f64 {
    let per_task: Vec<f64> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| !a.is_empty() && !b.is_empty())
        .map(|(a, b)| {
            let wins: f64 = a
                .iter()
                .map(|xa| {
                    b.iter()
                        .map(|yb| match xa.total_cmp(yb) {
                            std::cmp::Ordering::Greater => 1.0,
                            std::cmp::Ordering::Equal => 0.5,
                            std::cmp::Ordering::Less => 0.0,
                        })
                        .sum::<f64>()
                })
                .sum();
            wins / (a.len() * b.len()) as f64
        })
        .collect();
    if per_task.is_empty() {
        f64::NAN
    } else {
        per_task.iter().sum::<f64>() / per_task.len() as f64
    }
}

/// The `q` quantile (0 to 1) of sorted values, interpolating linearly between the order
/// statistics at `(n - 1) q` (numpy's default method; NaN for no values).
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    match sorted.len() {
        0 => f64::NAN,
        1 => sorted[0],
        n => {
            let h = (n - 1) as f64 * q.clamp(0.0, 1.0);
            let lo = h.floor() as usize;
            let hi = (lo + 1).min(n - 1);
            sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
        }
    }
}

/// A statistic with its bootstrap confidence interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// The statistic of the scores themselves.
    pub estimate: f64,
    /// The interval's lower end.
    pub low: f64,
    /// The interval's upper end.
    pub high: f64,
}

impl Interval {
    /// `estimate [low, high]` with `decimals` decimals, or `n/a` for NaN.
    pub fn display_with(&self, decimals: usize) -> String {
        if self.estimate.is_nan() {
            "n/a".into()
        } else {
            format!(
                "{:.decimals$} [{:.decimals$}, {:.decimals$}]",
                self.estimate, self.low, self.high
            )
        }
    }
}

/// How confidence intervals are drawn: `reps` stratified resamples from the ChaCha12
/// stream of `seed`, and the central `confidence` of their statistics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bootstrap {
    /// Resamples.
    pub reps: usize,
    /// Seed of the resamples' stream (the same for every statistic, so that a report is
    /// deterministic).
    pub seed: u64,
    /// Central probability of the interval (0.95).
    pub confidence: f64,
}

impl Default for Bootstrap {
    /// 10,000 resamples (rliable's figures use 2,000 to 50,000; at 10 seeds the ends of a
    /// 95% interval then move by about 0.01 of the scores' spread between seeds), seed 0,
    /// 95%.
    fn default() -> Self {
        Bootstrap {
            reps: 10_000,
            seed: 0,
            confidence: 0.95,
        }
    }
}

/// A stratified resample of `scores` (each task's runs drawn with replacement, as many as
/// it has) into `out`.
fn resample(rng: &mut ChaCha12Rng, scores: &Scores, out: &mut [Vec<f64>]) {
    for (task, drawn) in scores.iter().zip(out.iter_mut()) {
        drawn.clear();
        let n = task.len() as u64;
        drawn.extend((0..n).map(|_| task[rng.random_range(0..n) as usize]));
    }
}

impl Bootstrap {
    fn rng(&self) -> ChaCha12Rng {
        ChaCha12Rng::seed_from_u64(self.seed)
    }

    /// The percentile interval of the statistics of `draws` resamples.
    fn interval_of(&self, estimate: f64, mut stats: Vec<f64>) -> Interval {
        stats.retain(|s| !s.is_nan());
        stats.sort_by(f64::total_cmp);
        let tail = (1.0 - self.confidence.clamp(0.0, 1.0)) / 2.0;
        if estimate.is_nan() || stats.is_empty() {
            return Interval {
                estimate,
                low: f64::NAN,
                high: f64::NAN,
            };
        }
        Interval {
            estimate,
            low: quantile_sorted(&stats, tail),
            high: quantile_sorted(&stats, 1.0 - tail),
        }
    }

    /// `statistic` of `scores` with its interval over stratified resamples.
    pub fn interval(&self, scores: &Scores, statistic: impl Fn(&Scores) -> f64) -> Interval {
        let mut rng = self.rng();
        let mut drawn = vec![Vec::new(); scores.len()];
        let stats = (0..self.reps)
            .map(|_| {
                resample(&mut rng, scores, &mut drawn);
                statistic(&drawn)
            })
            .collect();
        self.interval_of(statistic(scores), stats)
    }

    /// `statistic` of two methods' scores with its interval over resamples that draw each
    /// method's runs independently, within each task.
    pub fn interval2(
        &self,
        x: &Scores,
        y: &Scores,
        statistic: impl Fn(&Scores, &Scores) -> f64,
    ) -> Interval {
        let mut rng = self.rng();
        let (mut dx, mut dy) = (vec![Vec::new(); x.len()], vec![Vec::new(); y.len()]);
        let stats = (0..self.reps)
            .map(|_| {
                resample(&mut rng, x, &mut dx);
                resample(&mut rng, y, &mut dy);
                statistic(&dx, &dy)
            })
            .collect();
        self.interval_of(statistic(x, y), stats)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one(task: &[f64]) -> Vec<Vec<f64>> {
        vec![task.to_vec()]
    }

    #[test]
    fn point_statistics_by_hand() {
        // scipy.stats.trim_mean([1..10], 0.25): cut int(2.5) = 2 from each end, the mean of
        // 3..=8 is 5.5; for 7 scores int(1.75) = 1 is cut.
        let s = one(&[10.0, 1.0, 9.0, 2.0, 8.0, 3.0, 7.0, 4.0, 6.0, 5.0]);
        assert_eq!(iqm(&s), 5.5);
        let s = one(&[0.0, 100.0, 1.0, 2.0, 3.0, 4.0, -100.0]);
        assert_eq!(iqm(&s), (0.0 + 1.0 + 2.0 + 3.0 + 4.0) / 5.0);
        // Below 4 scores nothing is cut.
        assert_eq!(iqm(&one(&[1.0, 2.0, 6.0])), 3.0);
        // Pooled over tasks: 8 scores, 2 cut from each end.
        let two = vec![vec![1.0, 2.0, 3.0, 4.0], vec![5.0, 6.0, 7.0, 80.0]];
        assert_eq!(iqm(&two), (3.0 + 4.0 + 5.0 + 6.0) / 4.0);
        assert_eq!(median(&two), 4.5);
        assert_eq!(median(&one(&[3.0, 1.0, 2.0])), 2.0);
        // The mean of the task means (2.5 and 24.5).
        assert_eq!(mean(&two), 13.5);
        assert_eq!(mean(&[vec![1.0], vec![2.0, 4.0]]), 2.0);
        assert_eq!(fraction_above(&two, 4.0), 0.5);
        assert_eq!(fraction_above(&two, 0.0), 1.0);
        assert!(iqm(&[]).is_nan() && median(&one(&[])).is_nan() && mean(&[]).is_nan());
        // numpy.quantile([1, 2, 4, 8], q): h = 3q; 0.25 -> 1.75, 0.9 -> 4 + 0.7 * 4.
        let q = [1.0, 2.0, 4.0, 8.0];
        assert_eq!(quantile_sorted(&q, 0.25), 1.75);
        assert!((quantile_sorted(&q, 0.9) - 6.8).abs() < 1e-12);
        assert_eq!(quantile_sorted(&q, 0.0), 1.0);
        assert_eq!(quantile_sorted(&q, 1.0), 8.0);
    }

    #[test]
    fn probability_of_improvement_by_hand() {
        // x = {1, 3}, y = {2, 3}: pairs (1,2) 0, (1,3) 0, (3,2) 1, (3,3) 1/2 -> 1.5 / 4.
        let p = probability_of_improvement(&one(&[1.0, 3.0]), &one(&[2.0, 3.0]));
        assert_eq!(p, 0.375);
        // P(X > Y) + P(Y > X) = 1, ties counted half each way.
        let q = probability_of_improvement(&one(&[2.0, 3.0]), &one(&[1.0, 3.0]));
        assert_eq!(p + q, 1.0);
        // Averaged over tasks: 1 on the first, 0 on the second.
        let x = vec![vec![5.0], vec![0.0, 0.0]];
        let y = vec![vec![1.0, 2.0], vec![1.0]];
        assert_eq!(probability_of_improvement(&x, &y), 0.5);
    }

    /// Every stratified resample of 2 scores on one task and 2 on another, equally likely:
    /// the exact bootstrap distribution of a statistic, to check the sampled one against.
    fn exact_distribution(scores: &Scores, statistic: impl Fn(&Scores) -> f64) -> Vec<f64> {
        let choices: Vec<Vec<Vec<f64>>> = scores
            .iter()
            .map(|task| {
                let n = task.len();
                (0..n.pow(n as u32))
                    .map(|mut code| {
                        (0..n)
                            .map(|_| {
                                let i = code % n;
                                code /= n;
                                task[i]
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect();
        let mut out = Vec::new();
        for a in &choices[0] {
            for b in &choices[1] {
                out.push(statistic(&[a.clone(), b.clone()]));
            }
        }
        out.sort_by(f64::total_cmp);
        out
    }

    /// The fraction of `sorted` at or below `v`.
    fn cdf(sorted: &[f64], v: f64) -> f64 {
        sorted.iter().filter(|&&s| s <= v).count() as f64 / sorted.len() as f64
    }

    #[test]
    fn bootstrap_matches_the_exact_resampling_distribution() {
        // 3 runs on each of two tasks: 27 x 27 equally likely stratified resamples.
        let scores = vec![vec![0.0, 1.0, 5.0], vec![2.0, 3.0, 10.0]];
        let boot = Bootstrap {
            reps: 40_000,
            seed: 3,
            confidence: 0.9,
        };
        for statistic in [mean as fn(&Scores) -> f64, iqm, median] {
            let exact = exact_distribution(&scores, statistic);
            let ci = boot.interval(&scores, statistic);
            assert_eq!(ci.estimate, statistic(&scores));
            // The sampled 5% and 95% quantiles fall where the exact distribution puts
            // 5% and 95% of its mass (within the sampling error of 40,000 resamples, and
            // the width of the atom at each end).
            let below_low = cdf(&exact, ci.low - 1e-9);
            let up_to_low = cdf(&exact, ci.low + 1e-9);
            assert!(
                below_low <= 0.05 + 0.006 && up_to_low >= 0.05 - 0.006,
                "{ci:?}"
            );
            let below_high = cdf(&exact, ci.high - 1e-9);
            let up_to_high = cdf(&exact, ci.high + 1e-9);
            assert!(
                below_high <= 0.95 + 0.006 && up_to_high >= 0.95 - 0.006,
                "{ci:?}"
            );
        }
        // Also for two methods drawn independently (the exact distribution over 27 x 27
        // pairs of resamples of one task each).
        let (x, y) = (vec![vec![0.0, 1.0, 5.0]], vec![vec![2.0, 3.0, 10.0]]);
        let joint = vec![x[0].clone(), y[0].clone()];
        let exact = exact_distribution(&joint, |s| probability_of_improvement(&s[..1], &s[1..]));
        let ci = boot.interval2(&x, &y, probability_of_improvement);
        // 5 beats 2 and 3; nothing else wins: 2 of 9 pairs.
        assert_eq!(ci.estimate, 2.0 / 9.0);
        assert!(cdf(&exact, ci.low - 1e-9) <= 0.056 && cdf(&exact, ci.low + 1e-9) >= 0.044);
        assert!(cdf(&exact, ci.high - 1e-9) <= 0.956 && cdf(&exact, ci.high + 1e-9) >= 0.944);
    }

    #[test]
    fn bootstrap_is_seeded_and_degenerate_cases_hold() {
        let scores = one(&[0.3, 1.2, 0.9, 1.5, 1.4, 0.2, 1.6, 1.1]);
        let boot = Bootstrap::default();
        let a = boot.interval(&scores, iqm);
        assert_eq!(a, boot.interval(&scores, iqm));
        assert!(
            a.low <= a.estimate && a.estimate <= a.high && a.low < a.high,
            "{a:?}"
        );
        // Another seed draws other resamples (the mean of 8 draws seldom lands on the same
        // interpolated quantiles; the IQM's ends above do, at its few attainable values).
        let m = boot.interval(&scores, mean);
        let other = Bootstrap { seed: 1, ..boot }.interval(&scores, mean);
        assert_ne!((m.low, m.high), (other.low, other.high));
        // Identical scores: every resample is the same.
        let flat = boot.interval(&one(&[2.0; 5]), median);
        assert_eq!((flat.estimate, flat.low, flat.high), (2.0, 2.0, 2.0));
        // No scores: no interval.
        let none = boot.interval(&one(&[]), iqm);
        assert!(none.estimate.is_nan() && none.low.is_nan());
        assert_eq!(none.display_with(2), "n/a");
        assert_eq!(flat.display_with(1), "2.0 [2.0, 2.0]");
    }
}
