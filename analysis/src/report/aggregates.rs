//! The aggregate-statistics sections of the reports ([`crate::aggregate`]): per method the
//! interquartile mean, median and mean of the final returns over seeds with their
//! stratified-bootstrap intervals, and the probability that the reference improves on each
//! method; across the settings of a study, the same on scores normalised per setting, and
//! the performance profile.

use crate::aggregate::{
    fraction_above, iqm, mean, median, probability_of_improvement, Bootstrap, Interval,
};
use crate::data::{EvalMode, Results};
use crate::options::FigureOptions;
use std::fmt::Write as _;

/// The thresholds of the performance profile on normalised scores.
const PROFILE_THRESHOLDS: [f64; 4] = [0.25, 0.5, 0.75, 0.9];

/// How the intervals are made, for the sections' notes.
fn bootstrap_note(boot: &Bootstrap) -> String {
    format!(
        "Intervals: {:.0}% percentile intervals of {} stratified bootstrap resamples over \
         seeds (each setting's seeds drawn with replacement within it; the stream of seed {}, \
         so the report is the same every time). IQM = interquartile mean (the mean of the \
         middle half of the scores, a quarter cut from each end, rounded down), as rliable \
         defines it; Pr(ref > method) = the probability that a seed of the reference has a \
         higher return than a seed of the method (ties count one half).",
        boot.confidence * 100.0,
        boot.reps,
        boot.seed
    )
}

fn cell(i: Interval) -> String {
    i.display_with(3)
}

/// Per method, its per-seed returns of `mode`, as one task.
fn scores(results: &Results, method: &str, mode: EvalMode) -> Vec<Vec<f64>> {
    vec![results.eval_by_seed(method, mode).into_values().collect()]
}

/// The aggregate section of one folder's report (after its heading).
pub(super) fn aggregates_section(out: &mut String, results: &Results, opts: &FigureOptions) {
    let boot = &opts.bootstrap;
    let _ = writeln!(out, "{}\n", bootstrap_note(boot));
    let test = opts.test_mode.as_str();
    let _ = writeln!(
        out,
        "| method | seeds | greedy IQM | greedy median | greedy mean | stochastic IQM | \
         Pr({} > method), {test} |",
        opts.reference
    );
    out.push_str("|---|---|---|---|---|---|---|\n");
    let reference = scores(results, &opts.reference, opts.test_mode);
    for m in &results.methods {
        let greedy = scores(results, m, EvalMode::Greedy);
        let stochastic = scores(results, m, EvalMode::Stochastic);
        let improvement = if *m == opts.reference {
            "—".to_string()
        } else {
            let other = scores(results, m, opts.test_mode);
            cell(boot.interval2(&reference, &other, probability_of_improvement))
        };
        let _ = writeln!(
            out,
            "| {m} | {} | {} | {} | {} | {} | {improvement} |",
            greedy[0].len(),
            cell(boot.interval(&greedy, iqm)),
            cell(boot.interval(&greedy, median)),
            cell(boot.interval(&greedy, mean)),
            cell(boot.interval(&stochastic, iqm)),
        );
    }
}

/// Every method's per-seed returns of `mode` in each setting, normalised per setting to
/// `(r - lo) / (hi - lo)` with `lo` and `hi` the lowest and highest per-seed return of any
/// method in that setting; settings where every return is the same are left out.
fn normalised(
    loaded: &[(&str, &Results)],
    methods: &[String],
    mode: EvalMode,
) -> (Vec<Vec<Vec<f64>>>, Vec<String>) {
    let mut per_method = vec![Vec::new(); methods.len()];
    let mut skipped = Vec::new();
    for (name, r) in loaded {
        let raw: Vec<Vec<f64>> = methods
            .iter()
            .map(|m| r.eval_by_seed(m, mode).into_values().collect())
            .collect();
        let all = raw.iter().flatten();
        // Finite: the results format refuses other numbers (no returns: lo > hi).
        let lo = all.clone().copied().fold(f64::INFINITY, f64::min);
        let hi = all.copied().fold(f64::NEG_INFINITY, f64::max);
        if hi <= lo {
            skipped.push(name.to_string());
            continue;
        }
        for (task, values) in per_method.iter_mut().zip(raw) {
            task.push(values.iter().map(|v| (v - lo) / (hi - lo)).collect());
        }
    }
    (per_method, skipped)
}

/// The across-settings section of a study's report (after its heading): per method the
/// IQM and mean of the normalised scores, the probability of improvement over settings, and
/// the performance profile.
pub(super) fn study_aggregates_section(
    out: &mut String,
    loaded: &[(&str, &Results)],
    methods: &[String],
    opts: &FigureOptions,
) {
    let boot = &opts.bootstrap;
    let mode = opts.test_mode;
    let (scores, skipped) = normalised(loaded, methods, mode);
    let _ = writeln!(
        out,
        "Scores: each seed's {} return, normalised per setting to 0 at the lowest and 1 at \
         the highest per-seed return of any method in that setting. {}\n",
        mode.as_str(),
        bootstrap_note(boot)
    );
    if !skipped.is_empty() {
        let _ = writeln!(
            out,
            "Left out (every return the same): {}.\n",
            skipped.join(", ")
        );
    }
    let reference = methods.iter().position(|m| *m == opts.reference);
    let thresholds: Vec<String> = PROFILE_THRESHOLDS
        .iter()
        .map(|t| format!("share > {t}"))
        .collect();
    let _ = writeln!(
        out,
        "| method | IQM | mean | Pr({} > method) | {} |",
        opts.reference,
        thresholds.join(" | ")
    );
    let _ = writeln!(out, "|---|---|---|---|{}", "---|".repeat(thresholds.len()));
    for (i, m) in methods.iter().enumerate() {
        let s = &scores[i];
        let improvement = match reference {
            Some(r) if r != i => cell(boot.interval2(&scores[r], s, probability_of_improvement)),
            Some(_) => "—".into(),
            None => "n/a".into(),
        };
        let profile: Vec<String> = PROFILE_THRESHOLDS
            .iter()
            .map(|&t| cell(boot.interval(s, |x| fraction_above(x, t))))
            .collect();
        let _ = writeln!(
            out,
            "| {m} | {} | {} | {improvement} | {} |",
            cell(boot.interval(s, iqm)),
            cell(boot.interval(s, mean)),
            profile.join(" | ")
        );
    }
}
