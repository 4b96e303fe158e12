//! The results folder that users and scripts read, written in the results format
//! ([`gpstps_format`], docs/results.md).
//!
//! Layout of `DIR` (see README.md):
//! - `config.toml`: the config as run, every default filled in; a folder holds the runs
//!   of this one config, and refuses another;
//! - `manifest.json`: who made it, its task, each method's role and where every run stands
//!   ([`Manifest`]);
//! - `curves.csv`, `eval.csv`, `policy.csv` (1-D tasks): one row per iteration, evaluation
//!   and grid state ([`rows::CurveRow`], [`rows::EvalRow`], [`rows::PolicyRow`]);
//! - `policy-slice.csv` (tasks of two inputs or more): one row per point of each run's slice
//!   through two inputs ([`rows::PolicySliceRow`], [`crate::slice`]);
//! - `policies/<method>-seed<k>.json`: each learned agent ([`SavedAgent`]);
//! - `summary.json`, `summary.md`: per method, mean and std over seeds of the final
//!   returns and decisions, failed runs and fit fallbacks ([`Summary`]);
//! - `runs/<method>-seed<k>/`: each run's checkpoint, result and log ([`crate::store`]);
//! - `shards/<I>-of-<N>.json`: the manifests of shards run into this folder.
//!
//! Every file is written atomically, so a reader never sees half a file. The results
//! files are a function of the runs' results alone, so a resumed or a merged folder is
//! byte-identical to one made in a single uninterrupted run.

use crate::config::{first_difference, ExperimentConfig};
use crate::error::ExperimentError;
use crate::manifest::{method_facts, Manifest, MethodFacts};
use crate::run::{ExperimentResults, RunResult};
use crate::saved::SavedAgent;
use crate::store::{to_json, write_json};
use gpstps_format::manifest::{folder_of_manifest, parse_manifest};
use gpstps_format::{files, rows, FitOutcomes, FormatError};
use std::fs;
use std::path::{Path, PathBuf};

pub use crate::store::write_atomic;
pub use gpstps_format::files::{CONFIG as CONFIG_FILE, MANIFEST as MANIFEST_FILE, SHARDS_DIR};
pub use gpstps_format::summary::{MethodSummary, Spread, Summary};

/// Everything `stps` writes into a results folder, which `--restart` removes, but for the
/// lock files (`manifest.lock` and those in `shards/`): a process holds them while it
/// removes the rest, and a lock file removed while held would let another process take a
/// new one of the same name.
const OWN_ENTRIES: [&str; 13] = [
    files::CONFIG,
    files::MANIFEST,
    files::CURVES,
    files::EVAL,
    files::POLICY,
    files::POLICY_SLICE,
    files::SUMMARY,
    files::SUMMARY_MARKDOWN,
    files::REPORT,
    files::TIMINGS,
    files::POLICIES_DIR,
    files::RUNS_DIR,
    files::FIGURES_DIR,
];

/// The extension of a lock file.
const LOCK_EXTENSION: &str = "lock";

/// An error of the results format as the core reports it: on the file it names.
fn format_error(e: FormatError) -> ExperimentError {
    match e {
        FormatError::Io { path, source } => ExperimentError::io(path, source),
        FormatError::JsonRead { path, source } => {
            ExperimentError::format(path, "malformed JSON", Some(Box::new(source)))
        }
        FormatError::JsonWrite { path, source } => {
            ExperimentError::format(path, "cannot be written as JSON", Some(Box::new(source)))
        }
        FormatError::CsvWrite { path, source } => {
            ExperimentError::format(path, "cannot be written as CSV", Some(Box::new(source)))
        }
        FormatError::CsvRead { path, source } => {
            ExperimentError::format(path, "malformed CSV", Some(Box::new(source)))
        }
        FormatError::NewerFormat {
            path,
            found,
            oldest,
            newest,
        } => ExperimentError::format(
            path,
            format!(
                "manifest format {found} is newer than this stps reads (formats {oldest} to \
                 {newest}); use the stps that wrote it, or a newer one"
            ),
            None,
        ),
        FormatError::UnknownFormat {
            path,
            found,
            oldest,
            newest,
        } => ExperimentError::format(
            path,
            format!(
                "manifest format {found} is not a gpstps format (this stps reads formats \
                 {oldest} to {newest})"
            ),
            None,
        ),
        other => {
            let path = other.path().to_path_buf();
            ExperimentError::format(path, "cannot be read", Some(Box::new(other)))
        }
    }
}

/// The config a results folder was made by (its `config.toml`), if it has one.
pub fn read_folder_config(dir: &Path) -> Result<Option<toml::Value>, ExperimentError> {
    let path = dir.join(CONFIG_FILE);
    let text = match fs::read_to_string(&path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(ExperimentError::io(&path, e)),
    };
    text.parse::<toml::Table>()
        .map(|t| Some(toml::Value::Table(t)))
        .map_err(|e| ExperimentError::format(&path, "malformed TOML", Some(Box::new(e))))
}

/// Check that `dir` can hold `cfg`'s runs: it is new, empty, or made by this very config
/// (then its runs are resumed). With `restart`, whatever `stps` wrote there is removed
/// first. Writes `config.toml` when it is absent. Returns whether runs of this config
/// were already there.
pub fn open_results_folder(
    dir: &Path,
    cfg: &ExperimentConfig,
    restart: bool,
) -> Result<bool, ExperimentError> {
    if restart {
        discard_results(dir)?;
    }
    let here = cfg.to_toml_value()?;
    match read_folder_config(dir)? {
        Some(there) => match first_difference(&there, &here) {
            None => Ok(true),
            Some(d) => Err(ExperimentError::ForeignResults {
                dir: dir.to_path_buf(),
                field: d.field,
                there: d.left,
                here: d.right,
            }),
        },
        None => {
            if dir.join(files::CURVES).exists() || dir.join(files::RUNS_DIR).exists() {
                return Err(ExperimentError::format(
                    dir,
                    "holds results without a config.toml (made by an older stps?); use \
                     --restart to discard them, or another --out",
                    None,
                ));
            }
            write_atomic(&dir.join(CONFIG_FILE), cfg.to_toml()?.as_bytes())?;
            Ok(false)
        }
    }
}

/// Remove everything `stps` writes into a results folder (and nothing else), but for its
/// lock files.
pub fn discard_results(dir: &Path) -> Result<(), ExperimentError> {
    for entry in OWN_ENTRIES {
        remove_entry(&dir.join(entry))?;
    }
    let shards = dir.join(SHARDS_DIR);
    let entries = match fs::read_dir(&shards) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(ExperimentError::io(&shards, e)),
    };
    for entry in entries {
        let path = entry.map_err(|e| ExperimentError::io(&shards, e))?.path();
        if path.extension().is_none_or(|e| e != LOCK_EXTENSION) {
            remove_entry(&path)?;
        }
    }
    Ok(())
}

/// Remove a file or a folder with everything in it; one that is already gone is no error.
fn remove_entry(path: &Path) -> Result<(), ExperimentError> {
    let removed = if path.is_dir() {
        fs::remove_dir_all(path)
    } else {
        fs::remove_file(path)
    };
    match removed {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(ExperimentError::io(path, e)),
    }
}

/// Read a manifest file, if it exists, as of format [`crate::manifest::MANIFEST_FORMAT`].
///
/// A format-1 manifest (which records no method roles) is read with the roles of the config
/// of its folder (`config.toml` beside it, or beside the `shards/` folder of a shard
/// manifest). A newer format is an error naming the file and its format.
pub fn read_manifest(path: &Path) -> Result<Option<Manifest>, ExperimentError> {
    let text = match fs::read(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(ExperimentError::io(path, e)),
    };
    parse_manifest(path, &text)
        .map_err(format_error)?
        .with_roles(format1_roles)
        .map(Some)
}

/// A manifest file as found.
#[derive(Debug)]
pub enum ManifestFile {
    /// There is none.
    Missing,
    /// The manifest, as of format [`crate::manifest::MANIFEST_FORMAT`].
    Read(Box<Manifest>),
    /// It cannot be read: malformed JSON, or fields missing or of the wrong type (the error
    /// says which). Its runs are on disk; only its record of earlier invocations is lost.
    Damaged(ExperimentError),
}

/// Read a manifest file like [`read_manifest`], telling a damaged one apart. A newer or
/// unknown format, a format-1 manifest whose folder has no readable config, and an I/O
/// error stay errors: rewriting such a manifest would lose what a reader needs.
pub fn read_manifest_file(path: &Path) -> Result<ManifestFile, ExperimentError> {
    let text = match fs::read(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(ManifestFile::Missing),
        Err(e) => return Err(ExperimentError::io(path, e)),
    };
    match parse_manifest(path, &text) {
        Ok(stored) => stored
            .with_roles(format1_roles)
            .map(|m| ManifestFile::Read(Box::new(m))),
        Err(e @ FormatError::JsonRead { .. }) => Ok(ManifestFile::Damaged(format_error(e))),
        Err(e) => Err(format_error(e)),
    }
}

/// The roles of the methods of the format-1 manifest `path`, from its folder's config.
fn format1_roles(path: &Path) -> Result<Vec<MethodFacts>, ExperimentError> {
    let config = folder_of_manifest(path).join(CONFIG_FILE);
    let unknown = |why: String, source: Option<Box<dyn std::error::Error + Send + Sync>>| {
        ExperimentError::format(
            path,
            format!(
                "manifest format 1 records no method roles, which come from {}: {why}; use \
                 --restart to discard the folder's runs, or another --out",
                config.display()
            ),
            source,
        )
    };
    let text = fs::read_to_string(&config).map_err(|e| unknown(e.to_string(), None))?;
    let cfg = ExperimentConfig::from_toml(&text)
        .map_err(|e| unknown("it cannot be read".into(), Some(Box::new(e))))?;
    Ok(method_facts(&cfg))
}

/// Write a manifest file.
pub fn write_manifest(path: &Path, manifest: &Manifest) -> Result<(), ExperimentError> {
    write_json(path, manifest)
}

/// Summarise the runs per method.
pub fn summarise(name: &str, results: &ExperimentResults) -> Summary {
    let methods = results
        .methods
        .iter()
        .map(|m| {
            let runs: Vec<&RunResult> = results.runs.iter().filter(|r| &r.method == m).collect();
            let of =
                |f: &dyn Fn(&RunResult) -> f64| -> Vec<f64> { runs.iter().map(|r| f(r)).collect() };
            let greedy = of(&|r| r.eval_greedy.mean_return);
            let stochastic = of(&|r| r.eval_stochastic.mean_return);
            let last: Vec<f64> = runs
                .iter()
                .filter_map(|r| r.curve.last().map(|p| p.mean_return))
                .collect();
            let greedy_decisions = of(&|r| r.eval_greedy.mean_decisions);
            MethodSummary {
                method: m.clone(),
                runs: Some(runs.len()),
                failed: Some(results.failures.iter().filter(|f| &f.method == m).count()),
                greedy: Spread::of(&greedy),
                stochastic: Spread::of(&stochastic),
                final_curve: Spread::of(&last),
                greedy_decisions: Spread::of(&greedy_decisions),
                stochastic_decisions: Spread::of(&of(&|r| r.eval_stochastic.mean_decisions)),
                greedy_ticks: Spread::of(&of(&|r| r.eval_greedy.mean_ticks)),
                fit_fallbacks: runs.iter().map(|r| r.fits.fell_back()).sum(),
                fit_outcomes: runs.iter().fold(FitOutcomes::default(), |mut total, r| {
                    total.add(&r.fits.outcomes);
                    total
                }),
                never_fitted: runs
                    .iter()
                    .filter(|r| !r.fits.never_fitted().is_empty())
                    .map(|r| r.seed)
                    .collect(),
                greedy_per_seed: greedy,
                stochastic_per_seed: stochastic,
                greedy_decisions_per_seed: greedy_decisions,
            }
        })
        .collect();
    Summary {
        name: name.to_string(),
        methods,
        failures: results.failures.clone(),
    }
}

fn cell(s: &Option<Spread>, failed: usize) -> String {
    match s {
        Some(s) => format!("{:.3} ± {:.3}", s.mean, s.std),
        None if failed > 0 => "failed".into(),
        None => "-".into(),
    }
}

/// Render the summary as a short Markdown page.
pub fn summary_markdown(summary: &Summary) -> String {
    let mut s = format!(
        "# {}\n\nFinal policies, mean ± std over seeds. Decisions and ticks are per \
         episode of the greedy evaluation.\n\n",
        summary.name
    );
    s.push_str(
        "| method | runs | greedy return | stochastic return | last training batch | decisions | ticks | fit fallbacks |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for m in &summary.methods {
        let failed = m.failed.unwrap_or(0);
        let runs = m.runs.unwrap_or(0);
        let runs = if failed > 0 {
            format!("{runs} ({failed} failed)")
        } else {
            runs.to_string()
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
            m.method,
            runs,
            cell(&m.greedy, failed),
            cell(&m.stochastic, failed),
            cell(&m.final_curve, failed),
            cell(&m.greedy_decisions, failed),
            cell(&m.greedy_ticks, failed),
            m.fit_fallbacks
        ));
    }
    if summary.methods.iter().any(|m| !m.fit_outcomes.is_empty()) {
        s.push_str(
            "\n## GP fits\n\nHow every GP fit of the runs stopped (action, duration and value \
             function together; fallbacks are counted above), the bound evaluations per fit, and \
             the fits that ended with a lengthscale or the kernel variance at one of its bounds \
             (the data pull it past what the bounds allow).\n\n\
             | method | fits | converged | at max_iters | stopped by the line search | evaluations per fit | at a bound |\n\
             |---|---|---|---|---|---|---|\n",
        );
        for m in &summary.methods {
            let o = &m.fit_outcomes;
            let per_fit = o.evaluations_per_fit_text();
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} |\n",
                m.method,
                o.fits(),
                o.converged,
                o.max_iters,
                o.line_search,
                per_fit,
                o.at_bound
            ));
        }
        let budget_bound: Vec<String> = summary
            .methods
            .iter()
            .filter(|m| m.fit_outcomes.mostly_at_max_iters())
            .map(|m| {
                format!(
                    "- {}: {} of {} fits",
                    m.method,
                    m.fit_outcomes.max_iters,
                    m.fit_outcomes.fits()
                )
            })
            .collect();
        if !budget_bound.is_empty() {
            s.push_str(
                "\n**Most fits stopped at `max_iters`**, not by the stopping rule: their \
                 iteration budget ended them before they converged (raise `max_iters`, or \
                 loosen `tolerance_grad`/`tolerance_cost`, in the GP's `optimiser` table):\n\n",
            );
            s.push_str(&budget_bound.join("\n"));
            s.push('\n');
        }
    }
    let never: Vec<String> = summary
        .methods
        .iter()
        .filter(|m| !m.never_fitted.is_empty())
        .map(|m| {
            let seeds: Vec<String> = m.never_fitted.iter().map(|s| s.to_string()).collect();
            format!("- {} seeds {}", m.method, seeds.join(", "))
        })
        .collect();
    if !never.is_empty() {
        s.push_str("\n## Policies that never fitted\n\nEvery fit of these runs' action or duration policy fell back (kept the untrained policy):\n\n");
        s.push_str(&never.join("\n"));
        s.push('\n');
    }
    if !summary.failures.is_empty() {
        s.push_str("\n## Failed runs\n\n");
        for f in &summary.failures {
            s.push_str(&format!(
                "- {} seed {} (after {} iterations): {}\n",
                f.method, f.seed, f.iterations_done, f.error
            ));
        }
    }
    s
}

/// One results file: where it goes and what it holds.
pub struct ResultsFile {
    /// Its path.
    pub path: PathBuf,
    /// Its contents.
    pub bytes: Vec<u8>,
}

/// The results files of `results` (runs of `cfg`) in `dir`, in the order [`write_results`]
/// writes them, and the summary: the CSV files (with `policy.csv` for a 1-D task and
/// `policy-slice.csv` for a task of several inputs), the saved agents, `summary.json` and
/// `summary.md`. They are a function of the runs' results alone.
pub fn results_files(
    dir: &Path,
    cfg: &ExperimentConfig,
    name: &str,
    results: &ExperimentResults,
) -> Result<(Vec<ResultsFile>, Summary), ExperimentError> {
    let mut out = Vec::new();
    let seed = |r: &RunResult| r.seed as u64;
    let path = dir.join(files::CURVES);
    let curves = rows::csv_bytes(
        &path,
        results.runs.iter().flat_map(|r| {
            r.curve.iter().map(move |p| rows::CurveRow {
                method: r.method.clone(),
                seed: seed(r),
                iteration: p.iteration as u64,
                episodes: p.episodes as u64,
                mean_return: p.mean_return,
                mean_decisions: Some(p.mean_decisions),
                mean_ticks: Some(p.mean_ticks),
            })
        }),
    )
    .map_err(format_error)?;
    out.push(ResultsFile {
        path,
        bytes: curves,
    });
    let path = dir.join(files::EVAL);
    let eval = rows::csv_bytes(
        &path,
        results.runs.iter().flat_map(|r| {
            [
                (rows::EvalMode::Stochastic, &r.eval_stochastic),
                (rows::EvalMode::Greedy, &r.eval_greedy),
            ]
            .map(|(mode, e)| rows::EvalRow {
                method: r.method.clone(),
                seed: seed(r),
                mode,
                mean_return: e.mean_return,
                std_return: Some(e.std_return),
                episodes: Some(e.episodes as u64),
                mean_decisions: Some(e.mean_decisions),
                std_decisions: Some(e.std_decisions),
                mean_ticks: Some(e.mean_ticks),
            })
        }),
    )
    .map_err(format_error)?;
    out.push(ResultsFile { path, bytes: eval });
    if results.runs.iter().any(|r| !r.policy.is_empty()) {
        let path = dir.join(files::POLICY);
        let policy = rows::csv_bytes(
            &path,
            results.runs.iter().flat_map(|r| {
                r.policy.iter().map(move |row| rows::PolicyRow {
                    method: r.method.clone(),
                    seed: seed(r),
                    state: row.state,
                    p_action1: row.p_action1,
                    duration_mean: Some(row.duration_mean),
                    duration_std: Some(row.duration_std),
                })
            }),
        )
        .map_err(format_error)?;
        out.push(ResultsFile {
            path,
            bytes: policy,
        });
    }
    if results.runs.iter().any(|r| r.policy_slice.is_some()) {
        let path = dir.join(files::POLICY_SLICE);
        let rows = results.runs.iter().flat_map(|r| {
            r.policy_slice.iter().flat_map(move |slice| {
                slice.points.iter().map(move |p| rows::PolicySliceRow {
                    method: r.method.clone(),
                    seed: seed(r),
                    input_x: slice.inputs[0] as u64,
                    input_y: slice.inputs[1] as u64,
                    x: p.x,
                    y: p.y,
                    action: p.action.features(),
                    p_action: p.p_action,
                    duration_mean: p.duration_mean,
                    duration_std: p.duration_std,
                    chosen_by: slice.chosen_by,
                    medians: slice.medians.clone(),
                })
            })
        });
        let bytes = rows::csv_bytes(&path, rows).map_err(format_error)?;
        out.push(ResultsFile { path, bytes });
    }
    for r in &results.runs {
        let path = dir
            .join(files::POLICIES_DIR)
            .join(format!("{}.json", r.id().file_stem()));
        let saved = SavedAgent::new(cfg, &r.method, r.seed, r.agent.clone())?;
        let bytes = to_json(&path, &saved)?;
        out.push(ResultsFile { path, bytes });
    }
    let summary = summarise(name, results);
    let path = dir.join(files::SUMMARY);
    let bytes = to_json(&path, &summary)?;
    out.push(ResultsFile { path, bytes });
    out.push(ResultsFile {
        path: dir.join(files::SUMMARY_MARKDOWN),
        bytes: summary_markdown(&summary).into_bytes(),
    });
    Ok((out, summary))
}

/// Write the results files of `results` (runs of `cfg`) into `dir`: the CSV files, the
/// saved agents, `summary.json` and `summary.md` ([`results_files`]). The first write that
/// fails is the error.
pub fn write_results(
    dir: &Path,
    cfg: &ExperimentConfig,
    name: &str,
    results: &ExperimentResults,
) -> Result<Summary, ExperimentError> {
    fs::create_dir_all(dir).map_err(|e| ExperimentError::io(dir, e))?;
    let (files, summary) = results_files(dir, cfg, name, results)?;
    for (i, f) in files.iter().enumerate() {
        write_atomic(&f.path, &f.bytes)?;
        if i == 0 {
            crate::failpoint::hit("results");
        }
    }
    Ok(summary)
}

/// Where `summary.md`'s own text ends: what follows was added after the runs by a tool (the
/// command line adds the findings of its diagnosis), is not part of the runs' results and is
/// not compared by [`stale_results_files`].
pub const SUMMARY_ADDENDUM_MARKER: &str = "\n<!-- added after the runs, from their records -->\n";

/// `summary.md`'s own text: `text` up to [`SUMMARY_ADDENDUM_MARKER`], if it has one.
pub fn summary_without_addendum(text: &[u8]) -> &[u8] {
    split_summary(text).0
}

/// `summary.md`'s text `text` as its own text and what follows
/// [`SUMMARY_ADDENDUM_MARKER`] (`None` without the marker).
pub fn split_summary(text: &[u8]) -> (&[u8], Option<&[u8]>) {
    let marker = SUMMARY_ADDENDUM_MARKER.as_bytes();
    match text.windows(marker.len()).position(|w| w == marker) {
        Some(at) => (&text[..at], Some(&text[at + marker.len()..])),
        None => (text, None),
    }
}

/// Writes `addendum` after the own text of `dir`'s `summary.md` (replacing an earlier
/// addendum), behind [`SUMMARY_ADDENDUM_MARKER`].
pub fn write_summary_addendum(dir: &Path, addendum: &str) -> Result<(), ExperimentError> {
    let path = dir.join(files::SUMMARY_MARKDOWN);
    let text = fs::read(&path).map_err(|e| ExperimentError::io(&path, e))?;
    let mut bytes = summary_without_addendum(&text).to_vec();
    bytes.extend_from_slice(SUMMARY_ADDENDUM_MARKER.as_bytes());
    bytes.extend_from_slice(addendum.as_bytes());
    write_atomic(&path, &bytes)
}

/// The results files of `results` in `dir` that are missing or differ from what
/// [`results_files`] makes of them, each with what is wrong (`summary.md` without its
/// addendum, [`SUMMARY_ADDENDUM_MARKER`]).
pub fn stale_results_files(
    dir: &Path,
    cfg: &ExperimentConfig,
    name: &str,
    results: &ExperimentResults,
) -> Result<Vec<(PathBuf, &'static str)>, ExperimentError> {
    let (files, _) = results_files(dir, cfg, name, results)?;
    let mut stale = Vec::new();
    let summary_md = dir.join(files::SUMMARY_MARKDOWN);
    for ResultsFile { path, bytes } in files {
        match fs::read(&path) {
            Ok(there) if path == summary_md && summary_without_addendum(&there) == bytes => {}
            Ok(there) if there == bytes => {}
            Ok(_) => stale.push((path, "differs from the runs' results")),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => stale.push((path, "is missing")),
            Err(e) => return Err(ExperimentError::io(&path, e)),
        }
    }
    Ok(stale)
}

#[cfg(test)]
mod tests {
    use super::*;
    use gpstps_format::{FitStop, MethodSummary};

    fn method(name: &str, stops: &[(FitStop, u64)]) -> MethodSummary {
        let mut fit_outcomes = FitOutcomes::default();
        for (i, &(stop, evaluations)) in stops.iter().enumerate() {
            // The first fit of each method ends at a bound.
            fit_outcomes.add(&FitOutcomes::one(stop, evaluations, i == 0));
        }
        MethodSummary {
            method: name.into(),
            runs: Some(1),
            failed: Some(0),
            greedy: None,
            stochastic: None,
            final_curve: None,
            greedy_decisions: None,
            stochastic_decisions: None,
            greedy_ticks: None,
            fit_fallbacks: 0,
            fit_outcomes,
            never_fitted: Vec::new(),
            greedy_per_seed: Vec::new(),
            stochastic_per_seed: Vec::new(),
            greedy_decisions_per_seed: Vec::new(),
        }
    }

    #[test]
    fn the_summary_counts_fit_outcomes_and_flags_budget_bound_methods() {
        use FitStop::*;
        let summary = Summary {
            name: "x".into(),
            methods: vec![
                method(
                    "budget",
                    &[(MaxIters, 110), (MaxIters, 104), (Converged, 30)],
                ),
                method(
                    "settled",
                    &[(Converged, 20), (Converged, 10), (LineSearch, 6)],
                ),
            ],
            failures: Vec::new(),
        };
        let md = summary_markdown(&summary);
        assert!(md.contains("| budget | 3 | 1 | 2 | 0 | 81.3 | 1 |"), "{md}");
        assert!(
            md.contains("| settled | 3 | 2 | 0 | 1 | 12.0 | 1 |"),
            "{md}"
        );
        assert!(md.contains("Most fits stopped at `max_iters`"), "{md}");
        assert!(md.contains("- budget: 2 of 3 fits"), "{md}");
        assert!(!md.contains("- settled:"), "{md}");
        // Without outcomes (a summary of fits that have no optimiser) no table is drawn.
        let none = Summary {
            name: "x".into(),
            methods: vec![method("fixed", &[])],
            failures: Vec::new(),
        };
        assert!(!summary_markdown(&none).contains("## GP fits"));
    }
}
