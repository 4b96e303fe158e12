//! The table of a sweep (`stps sweep`): one row per point and method, read from each
//! point's results folder, written as `sweep.md` and `sweep.csv`.
//!
//! Per row: the greedy and stochastic final returns over seeds as mean, interquartile mean
//! and median, each with its stratified-bootstrap interval ([`crate::aggregate`]); the seeds
//! whose greedy return reaches the sweep's goal; the greedy evaluation's decisions and ticks
//! per episode (mean over seeds); the fit fallbacks and the GP fits that stopped at
//! `max_iters`, with the evaluations per fit (`summary.json`); the wall time of the
//! point's invocations (`manifest.json`); and a paired t-test of the greedy returns against
//! the same method at the base point (pairs by seed: every point runs seed k with the same
//! streams), its p-value adjusted by Holm's step-down method over every test of the table.
//! The best point of each method is the one of highest greedy IQM.

use crate::aggregate::{iqm, mean, median, Bootstrap, Interval};
use crate::data::{load_results, EvalMode, Results};
use crate::error::AnalysisError;
use crate::output::write_atomic;
use crate::plot::{palette, Figure, Line};
use crate::stats::{paired_t_test, TTest};
use gpstps_format::summary::Summary;
use gpstps_format::{files, json, FitOutcomes};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// File names of the table.
pub const SWEEP_MD: &str = "sweep.md";
/// File name of the table as CSV.
pub const SWEEP_CSV: &str = "sweep.csv";

/// One point of a sweep, as the table names it.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepPoint {
    /// Its name (`p03`).
    pub name: String,
    /// Its results folders: one, or several pooled into one row (their seeds together, as
    /// `(folder, seed)`; a pooled point is tested against the base point folder by folder,
    /// so the points' folders must be in the same order of the pooled values).
    pub dirs: Vec<PathBuf>,
    /// Its swept settings: key and value (as TOML), in axis order.
    pub settings: Vec<(String, String)>,
}

/// What the table is made of.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepTable {
    /// The points, in order.
    pub points: Vec<SweepPoint>,
    /// The index of the base point.
    pub base: usize,
    /// A greedy return whose seeds are counted.
    pub goal: Option<f64>,
    /// The page's title.
    pub title: String,
    /// How the intervals are drawn.
    pub bootstrap: Bootstrap,
    /// The family-wise error rate of the Holm-adjusted tests.
    pub alpha: f64,
    /// The swept keys whose points are pooled into one row (for the page's text).
    pub pooled: Vec<String>,
}

impl Default for SweepTable {
    fn default() -> Self {
        SweepTable {
            points: Vec::new(),
            base: 0,
            goal: None,
            title: "Sweep".into(),
            bootstrap: Bootstrap::default(),
            alpha: 0.05,
            pooled: Vec::new(),
        }
    }
}

/// Mean, IQM and median of one evaluation mode's per-seed returns.
#[derive(Clone, Debug, PartialEq)]
pub struct ModeStats {
    /// Seeds with a return.
    pub seeds: usize,
    /// Mean over seeds.
    pub mean: Interval,
    /// Interquartile mean.
    pub iqm: Interval,
    /// Median.
    pub median: Interval,
}

impl ModeStats {
    fn of(values: &[f64], boot: &Bootstrap) -> Self {
        let scores = vec![values.to_vec()];
        ModeStats {
            seeds: values.len(),
            mean: boot.interval(&scores, mean),
            iqm: boot.interval(&scores, iqm),
            median: boot.interval(&scores, median),
        }
    }
}

/// One row: a method at a point.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRow {
    /// Index of the point.
    pub point: usize,
    /// The method.
    pub method: String,
    /// Greedy returns.
    pub greedy: ModeStats,
    /// Stochastic returns.
    pub stochastic: ModeStats,
    /// Seeds whose greedy return is at least the goal (with a goal).
    pub at_goal: Option<usize>,
    /// Mean over seeds of the greedy evaluation's decisions per episode.
    pub decisions: f64,
    /// Mean over seeds of the greedy evaluation's ticks per episode.
    pub ticks: f64,
    /// Fits that kept the previous policy, over the method's runs.
    pub fit_fallbacks: Option<usize>,
    /// How the GP fits of the method's runs stopped, and their evaluations (none when a
    /// point's summary is missing).
    pub fit_outcomes: Option<FitOutcomes>,
    /// Failed runs.
    pub failed: usize,
    /// Seconds between the start and the end of the point's invocations, summed.
    pub wall_seconds: Option<u64>,
    /// Paired t-test of the greedy returns against the base point's (none at the base
    /// point, or with fewer than 2 common seeds).
    pub against_base: Option<TTest>,
    /// Its p-value adjusted by Holm's method over every test of the table.
    pub holm_p: Option<f64>,
}

/// Seconds since 1970 of an RFC 3339 time in UTC to the second (`2026-12-18T08:18:21Z`, as
/// the manifest writes them).
fn epoch_seconds(text: &str) -> Option<i64> {
    let b = text.as_bytes();
    if b.len() != 20 || b[4] != b'-' || b[7] != b'-' || b[10] != b'T' || b[19] != b'Z' {
        return None;
    }
    let n = |r: std::ops::Range<usize>| text.get(r)?.parse::<i64>().ok();
    let (y, m, d) = (n(0..4)?, n(5..7)?, n(8..10)?);
    let (hh, mm, ss) = (n(11..13)?, n(14..16)?, n(17..19)?);
    if !(1..=12).contains(&m) || !(1..=31).contains(&d) || hh > 23 || mm > 59 || ss > 60 {
        return None;
    }
    // Days from civil (H. Hinnant's algorithm).
    let y = if m <= 2 { y - 1 } else { y };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (m + 9) % 12;
    let doy = (153 * mp + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    let days = era * 146_097 + doe - 719_468;
    Some(days * 86_400 + hh * 3_600 + mm * 60 + ss)
}

/// The wall time of a folder's finished invocations, summed (`None` without a manifest).
fn wall_seconds(results: &Results) -> Option<u64> {
    let m = results.manifest.as_ref()?;
    Some(
        m.invocations
            .iter()
            .filter_map(|i| {
                let start = epoch_seconds(&i.started)?;
                let end = epoch_seconds(i.finished.as_deref()?)?;
                u64::try_from(end - start).ok()
            })
            .sum(),
    )
}

/// Holm's step-down adjustment of `p` (NaN-free entries; the others stay `None`):
/// the i-th smallest of m becomes `max over j <= i of min(1, (m - j + 1) p_(j))`.
pub fn holm(p: &[Option<f64>]) -> Vec<Option<f64>> {
    let mut order: Vec<usize> = (0..p.len()).filter(|&i| p[i].is_some()).collect();
    order.sort_by(|&a, &b| p[a].unwrap_or(1.0).total_cmp(&p[b].unwrap_or(1.0)));
    let m = order.len();
    let mut out = vec![None; p.len()];
    let mut running: f64 = 0.0;
    for (rank, &i) in order.iter().enumerate() {
        let adjusted = ((m - rank) as f64 * p[i].unwrap_or(1.0)).min(1.0);
        running = running.max(adjusted);
        out[i] = Some(running);
    }
    out
}

/// The rows of a sweep: every method of every point, in point then method order.
pub fn sweep_rows(table: &SweepTable) -> Result<Vec<SweepRow>, AnalysisError> {
    if table.base >= table.points.len() {
        return Err(AnalysisError::InvalidArgument(format!(
            "base point {} of {} points",
            table.base,
            table.points.len()
        )));
    }
    let mut loaded: Vec<Vec<(Results, Option<Summary>)>> = Vec::new();
    for p in &table.points {
        if p.dirs.is_empty() {
            return Err(AnalysisError::InvalidArgument(format!(
                "point {} has no results folder",
                p.name
            )));
        }
        let mut members = Vec::new();
        for dir in &p.dirs {
            let results = load_results(dir)?;
            results.require_eval()?;
            let summary: Option<Summary> = json::read_json(&dir.join(files::SUMMARY))?;
            members.push((results, summary));
        }
        loaded.push(members);
    }
    let boot = &table.bootstrap;
    let mut rows = Vec::new();
    // Per-seed values of a method over a row's folders, keyed by (folder, seed).
    type BySeed = BTreeMap<(usize, u64), f64>;
    let values = |members: &[(Results, Option<Summary>)],
                  m: &str,
                  mode: EvalMode,
                  pick: fn(&gpstps_format::rows::EvalRow) -> Option<f64>|
     -> BySeed {
        members
            .iter()
            .enumerate()
            .flat_map(|(k, (r, _))| {
                r.eval_values_by_seed(m, mode, pick)
                    .into_iter()
                    .map(move |(seed, v)| ((k, seed), v))
            })
            .collect()
    };
    let returns = |r: &gpstps_format::rows::EvalRow| Some(r.mean_return);
    let base = &loaded[table.base];
    for (point, members) in loaded.iter().enumerate() {
        let wall = members
            .iter()
            .map(|(r, _)| wall_seconds(r))
            .try_fold(0u64, |sum, w| w.map(|w| sum + w));
        let mut methods: Vec<&String> = Vec::new();
        for (r, _) in members {
            for m in &r.methods {
                if !methods.contains(&m) {
                    methods.push(m);
                }
            }
        }
        for m in methods {
            let greedy = values(members, m, EvalMode::Greedy, returns);
            let g: Vec<f64> = greedy.values().copied().collect();
            let s: Vec<f64> = values(members, m, EvalMode::Stochastic, returns)
                .into_values()
                .collect();
            let avg = |pick: fn(&gpstps_format::rows::EvalRow) -> Option<f64>| {
                mean(&[values(members, m, EvalMode::Greedy, pick)
                    .into_values()
                    .collect()])
            };
            let against_base = if point == table.base {
                None
            } else {
                let theirs = values(base, m, EvalMode::Greedy, returns);
                let (a, b): (Vec<f64>, Vec<f64>) = greedy
                    .iter()
                    .filter_map(|(key, r)| theirs.get(key).map(|t| (*r, *t)))
                    .unzip();
                paired_t_test(&a, &b)
            };
            let fallbacks: Option<usize> = members
                .iter()
                .map(|(_, summary)| {
                    summary.as_ref().map(|s| {
                        s.methods
                            .iter()
                            .find(|x| x.method == *m)
                            .map_or(0, |x| x.fit_fallbacks)
                    })
                })
                .sum();
            let outcomes: Option<FitOutcomes> =
                members
                    .iter()
                    .try_fold(FitOutcomes::default(), |mut total, (_, summary)| {
                        let summary = summary.as_ref()?;
                        if let Some(x) = summary.methods.iter().find(|x| x.method == *m) {
                            total.add(&x.fit_outcomes);
                        }
                        Some(total)
                    });
            rows.push(SweepRow {
                point,
                method: m.clone(),
                greedy: ModeStats::of(&g, boot),
                stochastic: ModeStats::of(&s, boot),
                at_goal: table
                    .goal
                    .map(|goal| g.iter().filter(|&&r| r >= goal).count()),
                decisions: avg(|r| r.mean_decisions),
                ticks: avg(|r| r.mean_ticks),
                fit_fallbacks: fallbacks,
                fit_outcomes: outcomes,
                failed: members.iter().map(|(r, _)| r.run_counts(m).failed).sum(),
                wall_seconds: wall,
                against_base,
                holm_p: None,
            });
        }
    }
    let p: Vec<Option<f64>> = rows
        .iter()
        .map(|r| {
            r.against_base
                .as_ref()
                .map(|t| t.p_value)
                .filter(|p| !p.is_nan())
        })
        .collect();
    for (row, adjusted) in rows.iter_mut().zip(holm(&p)) {
        row.holm_p = adjusted;
    }
    Ok(rows)
}

fn settings_text(p: &SweepPoint) -> String {
    if p.settings.is_empty() {
        return "(base config)".into();
    }
    p.settings
        .iter()
        .map(|(k, v)| format!("{k}={v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn number(v: f64, decimals: usize) -> String {
    if v.is_nan() {
        "n/a".into()
    } else {
        format!("{v:.decimals$}")
    }
}

fn duration_text(s: Option<u64>) -> String {
    match s {
        None => "n/a".into(),
        Some(s) if s >= 3600 => format!("{}h{:02}m", s / 3600, (s % 3600) / 60),
        Some(s) if s >= 60 => format!("{}m{:02}s", s / 60, s % 60),
        Some(s) => format!("{s}s"),
    }
}

/// The best point of each method (highest greedy IQM; the first on a tie), in method
/// order of first appearance.
pub fn best_points(rows: &[SweepRow]) -> Vec<(String, usize)> {
    let mut best: Vec<(String, usize, f64)> = Vec::new();
    for r in rows {
        let v = r.greedy.iqm.estimate;
        match best.iter_mut().find(|(m, _, _)| *m == r.method) {
            Some(b) => {
                if v > b.2 || (b.2.is_nan() && !v.is_nan()) {
                    b.1 = r.point;
                    b.2 = v;
                }
            }
            None => best.push((r.method.clone(), r.point, v)),
        }
    }
    best.into_iter().map(|(m, p, _)| (m, p)).collect()
}

fn markdown(table: &SweepTable, rows: &[SweepRow]) -> String {
    let boot = &table.bootstrap;
    let base = &table.points[table.base];
    let tests = rows.iter().filter(|r| r.holm_p.is_some()).count();
    let mut out = String::new();
    let _ = writeln!(out, "# {}\n", table.title);
    let _ = writeln!(
        out,
        "{} points; base point {} ({}). Returns are the per-seed evaluation mean returns of \
         the final policies, over seeds: mean, IQM (interquartile mean, a quarter of the \
         seeds cut from each end, rounded down) and median, each with its {:.0}% percentile \
         interval of {} stratified bootstrap resamples (seed {}). Decisions and ticks per \
         episode are the greedy evaluation's, mean over seeds. Against base: paired t-test \
         of the greedy returns against the same method at the base point (pairs by seed), \
         difference = point − base; p (Holm) is the p-value adjusted by Holm's step-down \
         method over the {tests} tests of this table, so that every verdict at {} holds \
         together (family-wise error rate).",
        table.points.len(),
        base.name,
        settings_text(base),
        boot.confidence * 100.0,
        boot.reps,
        boot.seed,
        table.alpha
    );
    if !table.pooled.is_empty() {
        let _ = writeln!(
            out,
            "\nEach row pools the points that differ only in {}: their seeds together (a \
             point's name lists its folders), tested against the base row folder by folder.",
            table
                .pooled
                .iter()
                .map(|k| format!("`{k}`"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let best = best_points(rows);
    if !best.is_empty() {
        out.push_str("\nBest point (highest greedy IQM):\n\n");
        for (m, p) in &best {
            let row = rows.iter().find(|r| r.point == *p && r.method == *m);
            let _ = writeln!(
                out,
                "- {m}: {} ({}), greedy IQM {}",
                table.points[*p].name,
                settings_text(&table.points[*p]),
                row.map(|r| r.greedy.iqm.display_with(3))
                    .unwrap_or_else(|| "n/a".into())
            );
        }
    }
    let goal = table
        .goal
        .map(|g| format!(" | seeds ≥ {g}"))
        .unwrap_or_default();
    let _ = writeln!(
        out,
        "\n| point | settings | method | seeds | greedy mean | greedy IQM | greedy median | \
         stochastic mean | stochastic IQM | stochastic median{goal} | decisions | ticks | \
         fit fallbacks | fits at max_iters | evaluations per fit | wall time | \
         against base: diff | p | p (Holm) |"
    );
    let columns = 19 + usize::from(table.goal.is_some());
    let _ = writeln!(out, "|{}", "---|".repeat(columns));
    for r in rows {
        let p = &table.points[r.point];
        let seeds = if r.failed > 0 {
            format!("{} ({} failed)", r.greedy.seeds, r.failed)
        } else {
            r.greedy.seeds.to_string()
        };
        let goal = match r.at_goal {
            Some(n) => format!(" | {n}/{}", r.greedy.seeds),
            None => String::new(),
        };
        let (diff, p_raw, p_holm) = match (&r.against_base, r.holm_p) {
            (Some(t), Some(h)) => {
                let verdict = if h < table.alpha { " *" } else { "" };
                (
                    format!("{:+.3}", t.mean_diff),
                    crate::report::format_p(t.p_value),
                    format!("{}{verdict}", crate::report::format_p(h)),
                )
            }
            (Some(t), None) => (format!("{:+.3}", t.mean_diff), "n/a".into(), "n/a".into()),
            _ if r.point == table.base => ("base".into(), "—".into(), "—".into()),
            _ => ("n/a".into(), "n/a".into(), "n/a".into()),
        };
        let _ = writeln!(
            out,
            "| {} | {} | {} | {seeds} | {} | {} | {} | {} | {} | {}{goal} | {} | {} | {} | {} | \
             {} | {} | {diff} | {p_raw} | {p_holm} |",
            p.name,
            settings_text(p),
            r.method,
            r.greedy.mean.display_with(3),
            r.greedy.iqm.display_with(3),
            r.greedy.median.display_with(3),
            r.stochastic.mean.display_with(3),
            r.stochastic.iqm.display_with(3),
            r.stochastic.median.display_with(3),
            number(r.decisions, 2),
            number(r.ticks, 1),
            r.fit_fallbacks
                .map(|f| f.to_string())
                .unwrap_or_else(|| "n/a".into()),
            r.fit_outcomes
                .as_ref()
                .map_or_else(|| "n/a".into(), at_max_iters_text),
            r.fit_outcomes
                .as_ref()
                .and_then(FitOutcomes::evaluations_per_fit)
                .map_or_else(|| "n/a".into(), |e| format!("{e:.1}")),
            duration_text(r.wall_seconds),
        );
    }
    let _ = writeln!(
        out,
        "\n`*`: significant at {} after Holm's correction.",
        table.alpha
    );
    out
}

/// `k of n` fits at `max_iters` (`-` without GP fits: no optimiser).
fn at_max_iters_text(o: &FitOutcomes) -> String {
    if o.fits() == 0 {
        "-".into()
    } else {
        format!("{} of {}", o.max_iters, o.fits())
    }
}

/// A number at full precision, in exponent form when it is very small or large (`1e-300`
/// rather than 300 zeros).
fn csv_number(v: f64) -> String {
    format!("{v:?}")
}

fn csv_text(table: &SweepTable, rows: &[SweepRow]) -> Result<Vec<u8>, AnalysisError> {
    let mut keys: Vec<&str> = Vec::new();
    for p in &table.points {
        for (k, _) in &p.settings {
            if !keys.contains(&k.as_str()) {
                keys.push(k);
            }
        }
    }
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut header: Vec<String> = vec!["point".into()];
    header.extend(keys.iter().map(|k| k.to_string()));
    header.extend(["method", "seeds", "failed"].map(String::from));
    for mode in ["greedy", "stochastic"] {
        for stat in ["mean", "iqm", "median"] {
            for part in ["", "_low", "_high"] {
                header.push(format!("{mode}_{stat}{part}"));
            }
        }
    }
    header.extend(
        [
            "seeds_at_goal",
            "mean_decisions",
            "mean_ticks",
            "fit_fallbacks",
            "fits",
            "fits_at_max_iters",
            "fit_evaluations",
            "wall_seconds",
            "diff_vs_base",
            "p_vs_base",
            "p_holm",
        ]
        .map(String::from),
    );
    let io = |e: csv::Error| AnalysisError::InvalidArgument(format!("writing sweep.csv: {e}"));
    w.write_record(&header).map_err(io)?;
    let opt = |v: Option<String>| v.unwrap_or_default();
    for r in rows {
        let p = &table.points[r.point];
        let mut rec: Vec<String> = vec![p.name.clone()];
        for k in &keys {
            rec.push(opt(p
                .settings
                .iter()
                .rev()
                .find(|(key, _)| key == k)
                .map(|(_, v)| v.clone())));
        }
        rec.extend([
            r.method.clone(),
            r.greedy.seeds.to_string(),
            r.failed.to_string(),
        ]);
        for m in [&r.greedy, &r.stochastic] {
            for i in [m.mean, m.iqm, m.median] {
                rec.extend([i.estimate, i.low, i.high].map(csv_number));
            }
        }
        rec.push(opt(r.at_goal.map(|n| n.to_string())));
        rec.push(csv_number(r.decisions));
        rec.push(csv_number(r.ticks));
        rec.push(opt(r.fit_fallbacks.map(|n| n.to_string())));
        let outcomes = r.fit_outcomes.as_ref();
        rec.push(opt(outcomes.map(|o| o.fits().to_string())));
        rec.push(opt(outcomes.map(|o| o.max_iters.to_string())));
        rec.push(opt(outcomes.map(|o| o.evaluations.to_string())));
        rec.push(opt(r.wall_seconds.map(|n| n.to_string())));
        rec.push(opt(r
            .against_base
            .as_ref()
            .map(|t| t.mean_diff.to_string())));
        rec.push(opt(r.against_base.as_ref().map(|t| t.p_value.to_string())));
        rec.push(opt(r.holm_p.map(|p| p.to_string())));
        w.write_record(&rec).map_err(io)?;
    }
    w.into_inner()
        .map_err(|e| AnalysisError::InvalidArgument(format!("writing sweep.csv: {e}")))
}

/// A file name part for a key: its letters, digits and `_`, other characters as `-`.
fn slug(key: &str) -> String {
    key.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '-'
            }
        })
        .collect()
}

/// The figures of a sweep: for each swept key whose values are all numbers, the greedy IQM
/// (with its interval as a band) against the key's value, one line per method and per
/// combination of the other swept values.
fn sweep_figures(table: &SweepTable, rows: &[SweepRow]) -> Vec<(String, Figure)> {
    let mut keys: Vec<&str> = Vec::new();
    for p in &table.points {
        for (k, _) in &p.settings {
            if !keys.contains(&k.as_str()) {
                keys.push(k);
            }
        }
    }
    let value_of = |point: usize, key: &str| -> Option<String> {
        table.points[point]
            .settings
            .iter()
            .rev()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.clone())
    };
    let mut figures = Vec::new();
    for key in keys {
        let numeric = (0..table.points.len())
            .all(|p| value_of(p, key).is_some_and(|v| v.parse::<f64>().is_ok()));
        let distinct: Vec<String> = (0..table.points.len())
            .filter_map(|p| value_of(p, key))
            .fold(Vec::new(), |mut acc, v| {
                if !acc.contains(&v) {
                    acc.push(v);
                }
                acc
            });
        if !numeric || distinct.len() < 2 {
            continue;
        }
        // Series: a method and the other swept values, in order of first appearance.
        let mut series: Vec<(String, Vec<(f64, Interval)>)> = Vec::new();
        for r in rows {
            let others: Vec<String> = table.points[r.point]
                .settings
                .iter()
                .filter(|(k, _)| k != key)
                .map(|(k, v)| format!("{}={v}", k.rsplit('.').next().unwrap_or(k)))
                .collect();
            let label = if others.is_empty() {
                r.method.clone()
            } else {
                format!("{}, {}", r.method, others.join(", "))
            };
            let x: f64 = value_of(r.point, key)
                .and_then(|v| v.parse().ok())
                .unwrap_or(f64::NAN);
            match series.iter_mut().find(|(l, _)| *l == label) {
                Some((_, pts)) => pts.push((x, r.greedy.iqm)),
                None => series.push((label, vec![(x, r.greedy.iqm)])),
            }
        }
        let lines = series
            .into_iter()
            .enumerate()
            .map(|(i, (label, mut pts))| {
                pts.retain(|(x, v)| x.is_finite() && v.estimate.is_finite());
                pts.sort_by(|a, b| a.0.total_cmp(&b.0));
                Line {
                    label: Some(label),
                    color: palette(i),
                    width: 2,
                    points: pts.iter().map(|(x, v)| (*x, v.estimate)).collect(),
                    band: pts.iter().map(|(x, v)| (*x, v.low, v.high)).collect(),
                    on_top: false,
                }
            })
            .collect();
        figures.push((
            format!("sweep-{}", slug(key)),
            Figure {
                title: format!("{}: greedy return against {key}", table.title),
                x_label: key.to_string(),
                y_label: format!(
                    "greedy return, IQM over seeds ({:.0}% interval)",
                    table.bootstrap.confidence * 100.0
                ),
                lines,
                band_notes: Vec::new(),
                notes: Vec::new(),
                annotations: Vec::new(),
                y_range: None,
            },
        ));
    }
    figures
}

/// Write `dir/sweep.md`, `dir/sweep.csv` and the figures `dir/figures/sweep-<key>.{png,svg}`
/// (one per swept key of numbers); returns their paths.
pub fn write_sweep_table(dir: &Path, table: &SweepTable) -> Result<Vec<PathBuf>, AnalysisError> {
    let rows = sweep_rows(table)?;
    let figures = sweep_figures(table, &rows);
    let mut text = markdown(table, &rows);
    let mut files = Vec::new();
    if !figures.is_empty() {
        let fig_dir = dir.join("figures");
        std::fs::create_dir_all(&fig_dir).map_err(|e| AnalysisError::io(&fig_dir, e))?;
        text.push_str("\n## Figures\n\n");
        for (name, figure) in &figures {
            files.extend(figure.write(&fig_dir.join(name), 1000, 600)?);
            let _ = writeln!(text, "![{}](figures/{name}.png)\n", figure.title);
        }
    }
    let md = dir.join(SWEEP_MD);
    write_atomic(&md, text.as_bytes())?;
    let csv = dir.join(SWEEP_CSV);
    write_atomic(&csv, &csv_text(table, &rows)?)?;
    let mut written = vec![md, csv];
    written.extend(files);
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn holm_by_hand() {
        // Sorted 0.01, 0.02, 0.03, 0.5 of m = 4: 0.04, 0.06, 0.06 (monotone), 0.5.
        let p = [Some(0.03), None, Some(0.01), Some(0.5), Some(0.02)];
        let h = holm(&p);
        let expect = [Some(0.06), None, Some(0.04), Some(0.5), Some(0.06)];
        for (a, b) in h.iter().zip(expect) {
            match (a, b) {
                (Some(a), Some(b)) => assert!((a - b).abs() < 1e-12, "{h:?}"),
                (None, None) => {}
                _ => panic!("{h:?}"),
            }
        }
        assert_eq!(holm(&[Some(0.6), Some(0.7)]), vec![Some(1.0), Some(1.0)]);
    }

    #[test]
    fn manifest_times() {
        assert_eq!(epoch_seconds("1970-01-01T00:00:00Z"), Some(0));
        assert_eq!(epoch_seconds("2000-03-01T00:00:00Z"), Some(951_868_800));
        // 2026-12-18: 20,805 days after 1970-01-01.
        assert_eq!(
            epoch_seconds("2026-12-18T08:18:21Z"),
            Some(20_805 * 86_400 + 8 * 3600 + 18 * 60 + 21)
        );
        assert_eq!(epoch_seconds("2026-12-18 08:18:21Z"), None);
        assert_eq!(epoch_seconds("2026-13-18T08:18:21Z"), None);
        assert_eq!(duration_text(Some(3725)), "1h02m");
        assert_eq!(duration_text(Some(65)), "1m05s");
    }
}
