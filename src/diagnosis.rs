//! `stps diagnose DIR`: what went wrong in a results folder's runs, each finding with the
//! setting to change.
//!
//! It reads the iteration records of every run (`runs/<method>-seed<k>/iter-*.json`), the
//! config as run (`config.toml`) and the final policies' table (`policy.csv`), and reports:
//!
//! - GP fits that mostly stopped at `max_iters` (their budget ended them, not convergence);
//! - fits that fell back to the previous model;
//! - a hyperparameter at one of its bounds in most fits, per GP, parameter and side;
//! - return weights concentrated on a few episodes, or spread almost evenly over all of
//!   them (the learner hardly moves the policies);
//! - an action policy whose final probability is the same strategy at every state;
//! - a learned duration policy whose mean duration stayed where it started;
//! - a seed whose greedy policy swings from episode to episode far more than the method's
//!   other seeds.
//!
//! Each threshold is a named constant below; docs/method.md ("Diagnosing a run") gives them.

use anyhow::{bail, Context, Result};
use gpstps_core::format::rows::{read_csv, EvalMode, EvalRow, PolicyRow};
use gpstps_core::store::{read_json, IterationRecord};
use gpstps_core::{BoundHits, FitOutcomes, FitReport};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A parameter is reported when it ended at one bound in more than this fraction of fits.
pub const AT_BOUND_SHARE: f64 = 0.5;
/// Weights whose effective sample size is below this fraction of a batch concentrate on a
/// few episodes.
pub const LOW_ESS_SHARE: f64 = 0.1;
/// Weights whose effective sample size is above this fraction of a batch are almost even.
pub const HIGH_ESS_SHARE: f64 = 0.95;
/// The last iterations whose effective sample size and mean duration are averaged.
pub const LAST_ITERATIONS: usize = 5;
/// A probability this close to 0 or 1 picks one strategy.
pub const COLLAPSED: f64 = 0.01;
/// A seed whose greedy return varies over its evaluation episodes (standard deviation) by more
/// than this many times the median over the method's seeds swings from episode to episode.
pub const SWING_FACTOR: f64 = 3.0;
/// A learned duration policy whose training batches' mean duration (ticks per decision) over
/// the last [`LAST_ITERATIONS`] iterations is within this share of `tau_max - 1` of the first
/// iteration's has stayed where it started.
pub const STILL_DURATION_SHARE: f64 = 0.1;

/// One thing that went wrong, and what to change.
#[derive(Clone, Debug, PartialEq)]
pub struct Finding {
    /// The method.
    pub method: String,
    /// Where: `action GP`, `duration GP`, `value GP`, `learner`, `action policy`.
    pub part: String,
    /// What was seen, with its counts.
    pub what: String,
    /// The setting to change (a `--set` path) and its value in the config.
    pub setting: String,
    /// Which way to change it, and why.
    pub advice: String,
}

/// Counts over one method's runs.
#[derive(Default)]
struct Tally {
    /// Per part (`action`, `duration`, `value`): fits, at max_iters, fell back, bounds.
    parts: BTreeMap<&'static str, PartTally>,
    /// Each run's mean effective sample size over its last iterations.
    ess: Vec<f64>,
    /// Each run's mean duration of its first training batch and over its last iterations.
    durations: Vec<(f64, f64)>,
}

#[derive(Default)]
struct PartTally {
    outcomes: FitOutcomes,
    fallbacks: u64,
    bounds: BoundHits,
}

impl PartTally {
    fn add(&mut self, report: &FitReport) {
        self.outcomes.add(&report.outcomes);
        self.fallbacks += u64::from(report.fell_back);
        self.bounds.add(&report.bounds);
    }
}

/// The iteration records of every run under `dir/runs`, by method, in seed and iteration
/// order.
fn records(dir: &Path) -> Result<BTreeMap<String, Vec<Vec<IterationRecord>>>> {
    let runs = dir.join("runs");
    let mut run_dirs: Vec<PathBuf> = std::fs::read_dir(&runs)
        .with_context(|| {
            format!(
                "{}: no runs folder (is it a results folder?)",
                dir.display()
            )
        })?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.is_dir())
        .collect();
    run_dirs.sort();
    let mut by_method: BTreeMap<String, Vec<Vec<IterationRecord>>> = BTreeMap::new();
    for run in run_dirs {
        let mut files: Vec<PathBuf> = std::fs::read_dir(&run)
            .with_context(|| format!("reading {}", run.display()))?
            .flatten()
            .map(|e| e.path())
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("iter-") && n.ends_with(".json"))
            })
            .collect();
        files.sort();
        let mut run_records = Vec::with_capacity(files.len());
        for f in files {
            if let Some(r) = read_json::<IterationRecord>(&f)? {
                run_records.push(r);
            }
        }
        if let Some(first) = run_records.first() {
            by_method
                .entry(first.method.clone())
                .or_default()
                .push(run_records);
        }
    }
    if by_method.is_empty() {
        bail!(
            "{}: no iteration records under runs/ (a run writes runs/<method>-seed<k>/iter-*.json \
             as it goes)",
            dir.display()
        );
    }
    Ok(by_method)
}

/// The config as run, as TOML, for the settings' values.
struct ConfigView {
    doc: toml::Value,
}

impl ConfigView {
    /// The method whose table holds `method`'s settings: itself, or for the `gpps-d<d>`
    /// methods of `fixed_durations`, the first method they are made from.
    fn owner(&self, method: &str) -> String {
        let names: Vec<&str> = self
            .doc
            .get("methods")
            .and_then(|m| m.as_array())
            .map(|a| {
                a.iter()
                    .filter_map(|m| m.get("name").and_then(|n| n.as_str()))
                    .collect()
            })
            .unwrap_or_default();
        if names.contains(&method) || names.is_empty() {
            method.to_string()
        } else {
            names[0].to_string()
        }
    }

    /// The value at `methods.<owner>.<path>`, as TOML text, or `default` when the config
    /// does not set it.
    fn value(&self, owner: &str, path: &[&str]) -> String {
        let method = self
            .doc
            .get("methods")
            .and_then(|m| m.as_array())
            .and_then(|a| {
                a.iter()
                    .find(|m| m.get("name").and_then(|n| n.as_str()) == Some(owner))
            });
        let mut at = method;
        for key in path {
            at = at.and_then(|v| v.get(*key));
        }
        at.map_or_else(|| "not set: its default".to_string(), |v| v.to_string())
    }

    /// `methods.<owner>.<path>` with its value.
    fn setting(&self, method: &str, path: &[&str]) -> String {
        let owner = self.owner(method);
        format!(
            "methods.{owner}.{} ({})",
            path.join("."),
            self.value(&owner, path)
        )
    }

    /// Whether `method` learns its durations: it is one of the config's methods (not a
    /// `gpps-d<d>` of `fixed_durations`), its duration policy is neither `fixed` nor
    /// `uniform_duration`, and its learner is not `none`.
    fn learns_durations(&self, method: &str) -> bool {
        if self.owner(method) != method {
            return false;
        }
        let duration = self.value(method, &["duration", "type"]);
        let learner = self.value(method, &["learner", "type"]);
        !["\"fixed\"", "\"uniform_duration\""].contains(&duration.as_str()) && learner != "\"none\""
    }

    fn tau_max(&self) -> Option<f64> {
        self.doc
            .get("tau_max")
            .and_then(|v| v.as_integer())
            .map(|v| v as f64)
    }

    fn episodes_per_iteration(&self) -> Option<f64> {
        self.doc
            .get("episodes_per_iteration")
            .and_then(|v| v.as_integer())
            .map(|v| v as f64)
    }
}

/// The config path of a part's GP table.
fn gp_path(part: &str) -> Vec<&'static str> {
    match part {
        "action" => vec!["action", "gp"],
        "duration" => vec!["duration", "gp"],
        _ => vec!["learner", "baseline"],
    }
}

fn with(mut base: Vec<&'static str>, more: &[&'static str]) -> Vec<&'static str> {
    base.extend_from_slice(more);
    base
}

fn share(count: u64, of: u64) -> f64 {
    if of == 0 {
        0.0
    } else {
        count as f64 / of as f64
    }
}

/// The findings of the results folder `dir`.
pub fn diagnose(dir: &Path) -> Result<Vec<Finding>> {
    let by_method = records(dir)?;
    let config_text = std::fs::read_to_string(dir.join("config.toml"))
        .with_context(|| format!("reading {}", dir.join("config.toml").display()))?;
    let config = ConfigView {
        doc: config_text
            .parse::<toml::Table>()
            .map(toml::Value::Table)
            .with_context(|| format!("parsing {}", dir.join("config.toml").display()))?,
    };
    let mut findings = Vec::new();
    for (method, runs) in &by_method {
        let mut tally = Tally::default();
        for run in runs {
            for r in run {
                tally
                    .parts
                    .entry("action")
                    .or_default()
                    .add(&r.report.action);
                tally
                    .parts
                    .entry("duration")
                    .or_default()
                    .add(&r.report.duration);
                if let Some(v) = &r.report.value {
                    tally.parts.entry("value").or_default().add(v);
                }
            }
            let last: Vec<f64> = run
                .iter()
                .rev()
                .take(LAST_ITERATIONS)
                .map(|r| r.report.effective_episodes)
                .filter(|e| e.is_finite() && *e > 0.0)
                .collect();
            if !last.is_empty() {
                tally.ess.push(last.iter().sum::<f64>() / last.len() as f64);
            }
            let mean_duration = |r: &IterationRecord| {
                let p = &r.point;
                (p.mean_decisions > 0.0).then(|| p.mean_ticks / p.mean_decisions)
            };
            let late: Vec<f64> = run
                .iter()
                .rev()
                .take(LAST_ITERATIONS)
                .filter_map(mean_duration)
                .collect();
            if let (Some(first), false) = (run.first().and_then(mean_duration), late.is_empty()) {
                let last = late.iter().sum::<f64>() / late.len() as f64;
                tally.durations.push((first, last));
            }
        }
        fit_findings(method, &tally, &config, &mut findings);
        ess_findings(method, &tally, &config, &mut findings);
        duration_findings(method, &tally, &config, &mut findings);
    }
    collapse_findings(dir, &config, &mut findings)?;
    swing_findings(dir, &config, &mut findings)?;
    Ok(findings)
}

fn fit_findings(method: &str, tally: &Tally, config: &ConfigView, out: &mut Vec<Finding>) {
    for (part, t) in &tally.parts {
        let gp = gp_path(part);
        let name = format!("{part} GP");
        let fits = t.outcomes.fits();
        // Reported as summary.md notes it: more than half of the fits.
        if t.outcomes.mostly_at_max_iters() {
            out.push(Finding {
                method: method.to_string(),
                part: name.clone(),
                what: format!(
                    "{} of {fits} fits stopped at max_iters ({} evaluations per fit)",
                    t.outcomes.max_iters,
                    t.outcomes.evaluations_per_fit_text()
                ),
                setting: config.setting(method, &with(gp.clone(), &["optimiser", "max_iters"])),
                advice: "their budget ended them, not convergence: raise it (each fit costs \
                         more), or accept it (the next iteration's fit starts where this one \
                         stopped)"
                    .into(),
            });
        }
        if t.fallbacks > 0 {
            out.push(Finding {
                method: method.to_string(),
                part: name.clone(),
                what: format!(
                    "{} fits fell back to the previous model (the new one could not be fitted)",
                    t.fallbacks
                ),
                setting: config.setting(method, &with(gp.clone(), &["noise_floor"])),
                advice: "raise it (or `jitter`) so that the fit's matrices stay well \
                         conditioned"
                    .into(),
            });
        }
        let side_advice = |high: bool, what: &str| -> String {
            if high {
                format!(
                    "the data push {what} past its upper bound: raise the upper bound if that is \
                     plausible"
                )
            } else {
                format!(
                    "the data pull {what} below its lower bound: lower the lower bound if that \
                     is plausible"
                )
            }
        };
        for (high, count) in [
            (false, t.bounds.variance.low),
            (true, t.bounds.variance.high),
        ] {
            if share(count, fits) > AT_BOUND_SHARE {
                out.push(Finding {
                    method: method.to_string(),
                    part: name.clone(),
                    what: format!(
                        "the kernel variance ended at its {} bound in {count} of {} fits",
                        if high { "upper" } else { "lower" },
                        fits
                    ),
                    setting: config
                        .setting(method, &with(gp.clone(), &["optimiser", "variance_bounds"])),
                    advice: side_advice(high, "the kernel variance"),
                });
            }
        }
        for (input, sides) in t.bounds.lengthscales.iter().enumerate() {
            for (high, count) in [(false, sides.low), (true, sides.high)] {
                if share(count, fits) <= AT_BOUND_SHARE {
                    continue;
                }
                let advice = if high {
                    format!(
                        "the GP hardly varies along input {input}: harmless if the input does \
                         not matter here (`drop_dims` can remove it); if it should, the GP may \
                         have too few pseudo-inputs to follow it (raise `inducing_points`, \
                         beside this table's `optimiser`), or raise the upper bound"
                    )
                } else {
                    side_advice(false, &format!("input {input}'s lengthscale"))
                        + " (or add `inducing_points`: a shorter lengthscale needs more of them)"
                };
                out.push(Finding {
                    method: method.to_string(),
                    part: name.clone(),
                    what: format!(
                        "input {input}'s lengthscale ended at its {} bound in {count} of {} fits",
                        if high { "upper" } else { "lower" },
                        fits
                    ),
                    setting: config.setting(
                        method,
                        &with(gp.clone(), &["optimiser", "lengthscale_bounds"]),
                    ),
                    advice,
                });
            }
        }
    }
}

fn ess_findings(method: &str, tally: &Tally, config: &ConfigView, out: &mut Vec<Finding>) {
    let (Some(batch), false) = (config.episodes_per_iteration(), tally.ess.is_empty()) else {
        return;
    };
    let runs = tally.ess.len();
    let low: Vec<f64> = tally
        .ess
        .iter()
        .copied()
        .filter(|e| *e < LOW_ESS_SHARE * batch)
        .collect();
    let high = tally
        .ess
        .iter()
        .filter(|e| **e > HIGH_ESS_SHARE * batch)
        .count();
    let setting = config.setting(method, &["learner", "transform"]);
    let what = |count: usize, side: &str| {
        format!(
            "in {count} of {runs} runs the return weights' effective sample size over the last \
             {LAST_ITERATIONS} iterations is {side} of a batch of {batch:.0} episodes (mean over \
             runs {:.1})",
            tally.ess.iter().sum::<f64>() / runs as f64
        )
    };
    // Reported when at least half of the runs show it.
    if 2 * low.len() >= runs {
        out.push(Finding {
            method: method.to_string(),
            part: "learner".into(),
            what: what(low.len(), &format!("under {:.0}%", 100.0 * LOW_ESS_SHARE)),
            setting,
            advice: "the weights concentrate on a few episodes, so each fit follows their \
                     noise: lower the transform's `epsilon` (REPS) or raise \
                     `episodes_per_iteration`"
                .into(),
        });
    } else if 2 * high >= runs {
        out.push(Finding {
            method: method.to_string(),
            part: "learner".into(),
            what: what(high, &format!("over {:.0}%", 100.0 * HIGH_ESS_SHARE)),
            setting,
            advice: "the weights are almost even, so the policies barely move towards the \
                     better episodes: raise the transform's `epsilon` (REPS)"
                .into(),
        });
    }
}

fn duration_findings(method: &str, tally: &Tally, config: &ConfigView, out: &mut Vec<Finding>) {
    let (Some(tau_max), false) = (config.tau_max(), tally.durations.is_empty()) else {
        return;
    };
    if tau_max <= 1.0 || !config.learns_durations(method) {
        return;
    }
    let runs = tally.durations.len();
    let reach = STILL_DURATION_SHARE * (tau_max - 1.0);
    let still = tally
        .durations
        .iter()
        .filter(|(first, last)| (last - first).abs() <= reach)
        .count();
    // Reported when at least half of the runs show it.
    if 2 * still < runs {
        return;
    }
    let mean = |f: fn(&(f64, f64)) -> f64| tally.durations.iter().map(f).sum::<f64>() / runs as f64;
    out.push(Finding {
        method: method.to_string(),
        part: "duration policy".into(),
        what: format!(
            "in {still} of {runs} runs the training batches' mean duration over the last \
             {LAST_ITERATIONS} iterations is within {reach:.2} ticks ({:.0}% of tau_max - 1) of the \
             first batch's (mean over runs {:.2} -> {:.2}): on average the durations stayed \
             where they started",
            100.0 * STILL_DURATION_SHARE,
            mean(|d| d.0),
            mean(|d| d.1)
        ),
        setting: config.setting(method, &["learner", "transform"]),
        advice: "the weights hardly tell the durations apart, so each fit returns about the \
                 durations it was given: compare with the fixed durations (`fixed_durations`); \
                 a higher `epsilon` moves the policies faster, more episodes per iteration \
                 separate the durations' effect from the noise, and the duration's \
                 `prior_mean` sets where it starts"
            .into(),
    });
}

fn collapse_findings(dir: &Path, config: &ConfigView, out: &mut Vec<Finding>) -> Result<()> {
    let Some(rows) = read_csv::<PolicyRow>(&dir.join("policy.csv"))? else {
        return Ok(());
    };
    // Per method and seed: whether every state's probability is near 0, near 1.
    let mut seen: BTreeMap<(String, u64), (bool, bool)> = BTreeMap::new();
    for r in &rows {
        let Some(p) = r.p_action1 else { continue };
        let entry = seen
            .entry((r.method.clone(), r.seed))
            .or_insert((true, true));
        entry.0 &= p < COLLAPSED;
        entry.1 &= p > 1.0 - COLLAPSED;
    }
    let mut per_method: BTreeMap<String, (usize, usize)> = BTreeMap::new();
    for ((method, _), (all_zero, all_one)) in seen {
        let e = per_method.entry(method).or_default();
        e.1 += 1;
        if all_zero || all_one {
            e.0 += 1;
        }
    }
    for (method, (collapsed, seeds)) in per_method {
        if collapsed > 0 {
            out.push(Finding {
                method: method.clone(),
                part: "action policy".into(),
                what: format!(
                    "in {collapsed} of {seeds} seeds the final policy picks one strategy at every \
                     state of policy.csv (probability within {COLLAPSED} of 0 or 1)"
                ),
                setting: config.setting(&method, &["action", "min_probability"]),
                advice: "the stochastic policy stopped exploring: raise it to keep every \
                         strategy tried, or lower the transform's `epsilon` so that the \
                         policy moves more slowly"
                    .into(),
            });
        }
    }
    Ok(())
}

fn swing_findings(dir: &Path, config: &ConfigView, out: &mut Vec<Finding>) -> Result<()> {
    let Some(rows) = read_csv::<EvalRow>(&dir.join("eval.csv"))? else {
        return Ok(());
    };
    // Per method: each seed's greedy standard deviation over its evaluation episodes.
    let mut spreads: BTreeMap<&str, Vec<(u64, f64)>> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.mode == EvalMode::Greedy) {
        if let Some(std) = r.std_return.filter(|s| s.is_finite()) {
            spreads.entry(&r.method).or_default().push((r.seed, std));
        }
    }
    for (method, seeds) in spreads {
        // A median of two seeds is their mean, which neither can exceed threefold.
        if seeds.len() < 3 {
            continue;
        }
        let mut sorted: Vec<f64> = seeds.iter().map(|(_, s)| *s).collect();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len();
        let median = gpstps_analysis::aggregate::quantile_sorted(&sorted, 0.5);
        if median <= 0.0 {
            continue;
        }
        let swinging: Vec<String> = seeds
            .iter()
            .filter(|(_, s)| *s > SWING_FACTOR * median)
            .map(|(seed, s)| format!("seed {seed}: {s:.3}"))
            .collect();
        if swinging.is_empty() {
            continue;
        }
        out.push(Finding {
            method: method.to_string(),
            part: "greedy policy".into(),
            what: format!(
                "in {} of {n} seeds the greedy return's standard deviation over the evaluation \
                 episodes is over {SWING_FACTOR} times the median over seeds ({median:.3}): {}",
                swinging.len(),
                swinging.join(", ")
            ),
            setting: config.setting(method, &["learner", "transform"]),
            advice: "that seed's final policy acts very differently from episode to episode: a \
                     boundary between strategies or durations runs where its episodes pass \
                     (compare its policy slice with the other seeds'); a lower `epsilon`, or \
                     more episodes per iteration, make the fits steadier"
                .into(),
        });
    }
    Ok(())
}

/// The heading of the findings section that `stps report` adds to `report.md`.
pub const REPORT_SECTION: &str = "## Findings of `stps diagnose`";

/// The findings of each named results folder as the last section of a report: one list per
/// folder (headed by its name when there are several), each finding with its setting and
/// which way to change it.
pub fn findings_markdown(folders: &[(String, Result<Vec<Finding>>)]) -> String {
    let mut text = format!("\n{REPORT_SECTION}\n\n");
    text.push_str(
        "What went wrong in the runs, from their iteration records, config and final \
         policies (docs/method.md, \"Diagnosing a run\"), each with the setting to change.\n",
    );
    for (name, findings) in folders {
        if folders.len() > 1 {
            let _ = writeln!(text, "\n### {name}");
        }
        let findings = match findings {
            Ok(f) if f.is_empty() => {
                text.push_str("\nNo findings.\n");
                continue;
            }
            Ok(f) => f,
            Err(e) => {
                let _ = writeln!(text, "\nNot diagnosed: {e:#}.");
                continue;
            }
        };
        text.push('\n');
        for f in findings {
            let _ = writeln!(
                text,
                "- **{} {}**: {}. Setting `{}`: {}.",
                f.method, f.part, f.what, f.setting, f.advice
            );
        }
    }
    text
}

/// The findings section of the results folders `folders` (name, folder) for a report
/// ([`findings_markdown`]); a folder that cannot be diagnosed (one without iteration
/// records, say) says why there instead.
pub fn findings_section(folders: &[(String, PathBuf)]) -> String {
    let found: Vec<(String, Result<Vec<Finding>>)> = folders
        .iter()
        .map(|(name, dir)| (name.clone(), diagnose(dir)))
        .collect();
    findings_markdown(&found)
}

/// The findings as `stps diagnose` prints them.
pub fn findings_text(dir: &Path, findings: &[Finding]) -> String {
    let mut text = String::new();
    if findings.is_empty() {
        let _ = writeln!(text, "{}: no findings", dir.display());
        return text;
    }
    let _ = writeln!(
        text,
        "{}: {} finding{}",
        dir.display(),
        findings.len(),
        if findings.len() == 1 { "" } else { "s" }
    );
    for f in findings {
        let _ = writeln!(text, "\n- {} {}: {}", f.method, f.part, f.what);
        let _ = writeln!(text, "  setting: {}", f.setting);
        let _ = writeln!(text, "  {}", f.advice);
    }
    text
}
