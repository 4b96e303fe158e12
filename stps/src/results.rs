//! The results folder that users and scripts read.
//!
//! Layout of `DIR` (see README.md):
//! - `config.toml`: the config as run, every default filled in; a folder holds the runs
//!   of this one config, and refuses another;
//! - `manifest.json`: who made it and where every run stands ([`Manifest`]);
//! - `curves.csv`: `method,seed,iteration,episodes,mean_return,mean_decisions,mean_ticks`;
//! - `eval.csv`: `method,seed,mode,mean_return,std_return,episodes,mean_decisions,std_decisions,mean_ticks`;
//! - `policy.csv`: `method,seed,state,p_action1,duration_mean,duration_std` (1-D tasks);
//! - `policies/<method>-seed<k>.json`: each learned agent ([`SavedAgent`]);
//! - `summary.json`, `summary.md`: per method, mean and std over seeds of the final
//!   returns and decisions, failed runs and fit fallbacks;
//! - `runs/<method>-seed<k>/`: each run's checkpoint, result and log ([`crate::store`]);
//! - `shards/<I>-of-<N>.json`: the manifests of shards run into this folder.
//!
//! Every file is written atomically, so a reader never sees half a file. The results
//! files are a function of the runs' results alone, so a resumed or a merged folder is
//! byte-identical to one made in a single uninterrupted run.

use crate::config::{first_difference, ExperimentConfig};
use crate::error::ExperimentError;
use crate::manifest::Manifest;
use crate::run::{ExperimentResults, RunFailure, RunResult};
use crate::saved::SavedAgent;
use crate::stats::mean_std;
use crate::store::{read_json, write_json};
use serde::{Deserialize, Serialize};
use std::fs;
use std::path::Path;

pub use crate::store::write_atomic;

/// The config of a results folder.
pub const CONFIG_FILE: &str = "config.toml";
/// The manifest of a results folder.
pub const MANIFEST_FILE: &str = "manifest.json";
/// Folder of the shard manifests.
pub const SHARDS_DIR: &str = "shards";

/// Everything `stps` writes into a results folder, which `--restart` removes.
const OWN_ENTRIES: [&str; 14] = [
    "config.toml",
    "manifest.json",
    "manifest.lock",
    "curves.csv",
    "eval.csv",
    "policy.csv",
    "summary.json",
    "summary.md",
    "report.md",
    "timings.json",
    "policies",
    "runs",
    "shards",
    "figures",
];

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
            if dir.join("curves.csv").exists() || dir.join("runs").exists() {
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

/// Remove everything `stps` writes into a results folder (and nothing else).
pub fn discard_results(dir: &Path) -> Result<(), ExperimentError> {
    for entry in OWN_ENTRIES {
        let path = dir.join(entry);
        let removed = if path.is_dir() {
            fs::remove_dir_all(&path)
        } else {
            fs::remove_file(&path)
        };
        match removed {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(ExperimentError::io(&path, e)),
        }
    }
    Ok(())
}

/// Read a manifest file, if it exists.
pub fn read_manifest(path: &Path) -> Result<Option<Manifest>, ExperimentError> {
    let m: Option<Manifest> = read_json(path)?;
    if let Some(m) = &m {
        if m.format != crate::manifest::MANIFEST_FORMAT {
            return Err(ExperimentError::format(
                path,
                format!(
                    "manifest format {}; this stps reads format {}",
                    m.format,
                    crate::manifest::MANIFEST_FORMAT
                ),
                None,
            ));
        }
    }
    Ok(m)
}

/// Write a manifest file.
pub fn write_manifest(path: &Path, manifest: &Manifest) -> Result<(), ExperimentError> {
    write_json(path, manifest)
}

fn csv_bytes(
    header: &[&str],
    rows: impl Iterator<Item = Vec<String>>,
) -> Result<Vec<u8>, ExperimentError> {
    let err =
        |e: csv::Error| ExperimentError::format("csv", "cannot be written", Some(Box::new(e)));
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header).map_err(err)?;
    for r in rows {
        w.write_record(&r).map_err(err)?;
    }
    w.into_inner().map_err(|e| {
        ExperimentError::format("csv", "cannot be written", Some(Box::new(e.into_error())))
    })
}

/// Format a float so that it reads back bit-identically (Rust's shortest round-trip form).
fn num(v: f64) -> String {
    format!("{v}")
}

/// Mean and std over seeds of one quantity (`None` when no run succeeded).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// Mean over seeds.
    pub mean: f64,
    /// Sample standard deviation over seeds.
    pub std: f64,
}

impl Spread {
    fn of(values: &[f64]) -> Option<Spread> {
        if values.is_empty() {
            return None;
        }
        let (mean, std) = mean_std(values);
        Some(Spread { mean, std })
    }
}

/// Per-method summary of the final policies and of the runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MethodSummary {
    /// The method.
    pub method: String,
    /// Successful runs.
    pub runs: usize,
    /// Failed runs.
    pub failed: usize,
    /// Greedy evaluation's mean return, over seeds.
    pub greedy: Option<Spread>,
    /// Stochastic evaluation's mean return, over seeds.
    pub stochastic: Option<Spread>,
    /// The last iteration's batch mean return, over seeds.
    pub final_curve: Option<Spread>,
    /// Greedy evaluation's mean decisions per episode, over seeds.
    pub greedy_decisions: Option<Spread>,
    /// Stochastic evaluation's mean decisions per episode, over seeds.
    pub stochastic_decisions: Option<Spread>,
    /// Greedy evaluation's mean ticks per episode, over seeds.
    pub greedy_ticks: Option<Spread>,
    /// Policy fits that fell back, all runs together.
    pub fit_fallbacks: usize,
    /// Seeds whose action or duration policy never fitted.
    pub never_fitted: Vec<usize>,
    /// Greedy evaluation mean return per seed, in seed order.
    pub greedy_per_seed: Vec<f64>,
    /// Stochastic evaluation mean return per seed, in seed order.
    pub stochastic_per_seed: Vec<f64>,
    /// Greedy evaluation mean decisions per episode per seed, in seed order.
    pub greedy_decisions_per_seed: Vec<f64>,
}

/// The whole `summary.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Summary {
    /// Experiment name.
    pub name: String,
    /// One entry per method, in config order.
    pub methods: Vec<MethodSummary>,
    /// Runs that failed, with their errors.
    pub failures: Vec<RunFailure>,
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
                runs: runs.len(),
                failed: results.failures.iter().filter(|f| &f.method == m).count(),
                greedy: Spread::of(&greedy),
                stochastic: Spread::of(&stochastic),
                final_curve: Spread::of(&last),
                greedy_decisions: Spread::of(&greedy_decisions),
                stochastic_decisions: Spread::of(&of(&|r| r.eval_stochastic.mean_decisions)),
                greedy_ticks: Spread::of(&of(&|r| r.eval_greedy.mean_ticks)),
                fit_fallbacks: runs.iter().map(|r| r.fits.fell_back()).sum(),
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
        let runs = if m.failed > 0 {
            format!("{} ({} failed)", m.runs, m.failed)
        } else {
            m.runs.to_string()
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
            m.method,
            runs,
            cell(&m.greedy, m.failed),
            cell(&m.stochastic, m.failed),
            cell(&m.final_curve, m.failed),
            cell(&m.greedy_decisions, m.failed),
            cell(&m.greedy_ticks, m.failed),
            m.fit_fallbacks
        ));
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

/// Write the results files of `results` (runs of `cfg`) into `dir`: the CSV files, the
/// saved agents, `summary.json` and `summary.md`.
pub fn write_results(
    dir: &Path,
    cfg: &ExperimentConfig,
    name: &str,
    results: &ExperimentResults,
) -> Result<Summary, ExperimentError> {
    fs::create_dir_all(dir).map_err(|e| ExperimentError::io(dir, e))?;
    let curves = csv_bytes(
        &[
            "method",
            "seed",
            "iteration",
            "episodes",
            "mean_return",
            "mean_decisions",
            "mean_ticks",
        ],
        results.runs.iter().flat_map(|r| {
            r.curve.iter().map(move |p| {
                vec![
                    r.method.clone(),
                    r.seed.to_string(),
                    p.iteration.to_string(),
                    p.episodes.to_string(),
                    num(p.mean_return),
                    num(p.mean_decisions),
                    num(p.mean_ticks),
                ]
            })
        }),
    )?;
    write_atomic(&dir.join("curves.csv"), &curves)?;
    crate::failpoint::hit("results");
    let eval = csv_bytes(
        &[
            "method",
            "seed",
            "mode",
            "mean_return",
            "std_return",
            "episodes",
            "mean_decisions",
            "std_decisions",
            "mean_ticks",
        ],
        results.runs.iter().flat_map(|r| {
            [
                ("stochastic", &r.eval_stochastic),
                ("greedy", &r.eval_greedy),
            ]
            .map(|(mode, e)| {
                vec![
                    r.method.clone(),
                    r.seed.to_string(),
                    mode.to_string(),
                    num(e.mean_return),
                    num(e.std_return),
                    e.episodes.to_string(),
                    num(e.mean_decisions),
                    num(e.std_decisions),
                    num(e.mean_ticks),
                ]
            })
        }),
    )?;
    write_atomic(&dir.join("eval.csv"), &eval)?;
    if results.runs.iter().any(|r| !r.policy.is_empty()) {
        let policy = csv_bytes(
            &[
                "method",
                "seed",
                "state",
                "p_action1",
                "duration_mean",
                "duration_std",
            ],
            results.runs.iter().flat_map(|r| {
                r.policy.iter().map(move |row| {
                    vec![
                        r.method.clone(),
                        r.seed.to_string(),
                        num(row.state),
                        row.p_action1.map(num).unwrap_or_default(),
                        num(row.duration_mean),
                        num(row.duration_std),
                    ]
                })
            }),
        )?;
        write_atomic(&dir.join("policy.csv"), &policy)?;
    }
    for r in &results.runs {
        let path = dir
            .join("policies")
            .join(format!("{}.json", r.id().file_stem()));
        let saved = SavedAgent::new(cfg, &r.method, r.seed, r.agent.clone())?;
        write_json(&path, &saved)?;
    }
    let summary = summarise(name, results);
    write_json(&dir.join("summary.json"), &summary)?;
    write_atomic(
        &dir.join("summary.md"),
        summary_markdown(&summary).as_bytes(),
    )?;
    Ok(summary)
}
