//! Results output: the results folder that users and scripts read.
//!
//! Layout of `DIR` (see README.md):
//! - `curves.csv`: `method,seed,iteration,episodes,mean_return`
//! - `eval.csv`: `method,seed,mode,mean_return,std_return,episodes`
//! - `policy.csv`: `method,seed,state,p_action1,duration_mean,duration_std` (1-D tasks)
//! - `policies/<method>-seed<k>.json`: each learned [`Agent`](crate::learner::Agent)
//! - `summary.json`, `summary.md`: mean and std of the final returns per method
//! - `runs/<method>-seed<k>/iter-<i>.json`: one record per iteration, written as
//!   the run goes (see [`CheckpointObserver`])
//!
//! Every file is written atomically (to a temporary name, then renamed), so a
//! reader never sees half a file and a killed run leaves whole files behind.

use crate::experiment::{CurvePoint, ExperimentError, ExperimentResults, Observer, RunResult};
use crate::learner::LearnReport;
use serde::{Deserialize, Serialize};
use std::fs;
use std::path::{Path, PathBuf};

/// Mean and sample standard deviation (n - 1 in the denominator; 0 for fewer than two values).
pub fn mean_std(values: &[f64]) -> (f64, f64) {
    let n = values.len();
    if n == 0 {
        return (0.0, 0.0);
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, 0.0);
    }
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0);
    (mean, var.sqrt())
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> ExperimentError {
    ExperimentError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Write `bytes` to `path` atomically: a temporary file in the same folder, then a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExperimentError> {
    if let Some(dir) = path.parent() {
        fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    }
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{file_name}.tmp{}", std::process::id()));
    fs::write(&tmp, bytes).map_err(|e| io_err(&tmp, e))?;
    fs::rename(&tmp, path).map_err(|e| io_err(path, e))
}

fn csv_bytes(
    header: &[&str],
    rows: impl Iterator<Item = Vec<String>>,
) -> Result<Vec<u8>, ExperimentError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| ExperimentError::Io {
        path: "csv".into(),
        message: e.to_string(),
    };
    w.write_record(header).map_err(err)?;
    for r in rows {
        w.write_record(&r).map_err(err)?;
    }
    w.into_inner().map_err(|e| ExperimentError::Io {
        path: "csv".into(),
        message: e.to_string(),
    })
}

/// Format a float so that it reads back bit-identically (Rust's shortest round-trip form).
fn num(v: f64) -> String {
    format!("{v}")
}

/// Per-method summary of final returns.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MethodSummary {
    /// The method.
    pub method: String,
    /// Successful runs.
    pub runs: usize,
    /// Mean over seeds of the greedy evaluation's mean return.
    pub greedy_mean: f64,
    /// Std over seeds of the greedy evaluation's mean return.
    pub greedy_std: f64,
    /// Mean over seeds of the stochastic evaluation's mean return.
    pub stochastic_mean: f64,
    /// Std over seeds of the stochastic evaluation's mean return.
    pub stochastic_std: f64,
    /// Mean over seeds of the last iteration's batch mean return.
    pub final_curve_mean: f64,
    /// Std over seeds of the last iteration's batch mean return.
    pub final_curve_std: f64,
    /// Greedy evaluation mean return per seed, in seed order.
    pub greedy_per_seed: Vec<f64>,
    /// Stochastic evaluation mean return per seed, in seed order.
    pub stochastic_per_seed: Vec<f64>,
}

/// The whole `summary.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Summary {
    /// Experiment name.
    pub name: String,
    /// One entry per method, in config order.
    pub methods: Vec<MethodSummary>,
    /// Runs that failed, with their errors.
    pub failures: Vec<crate::experiment::RunFailure>,
}

/// Summarise the runs per method.
pub fn summarise(name: &str, results: &ExperimentResults) -> Summary {
    let methods = results
        .methods
        .iter()
        .map(|m| {
            let runs: Vec<&RunResult> = results.runs.iter().filter(|r| &r.method == m).collect();
            let greedy: Vec<f64> = runs.iter().map(|r| r.eval_greedy.mean_return).collect();
            let stochastic: Vec<f64> = runs.iter().map(|r| r.eval_stochastic.mean_return).collect();
            let last: Vec<f64> = runs
                .iter()
                .filter_map(|r| r.curve.last().map(|p| p.mean_return))
                .collect();
            let (gm, gs) = mean_std(&greedy);
            let (sm, ss) = mean_std(&stochastic);
            let (lm, ls) = mean_std(&last);
            MethodSummary {
                method: m.clone(),
                runs: runs.len(),
                greedy_mean: gm,
                greedy_std: gs,
                stochastic_mean: sm,
                stochastic_std: ss,
                final_curve_mean: lm,
                final_curve_std: ls,
                greedy_per_seed: greedy,
                stochastic_per_seed: stochastic,
            }
        })
        .collect();
    Summary {
        name: name.to_string(),
        methods,
        failures: results.failures.clone(),
    }
}

/// Render the summary as a short Markdown page.
pub fn summary_markdown(summary: &Summary) -> String {
    let mut s = format!(
        "# {}\n\nFinal returns, mean ± std over seeds.\n\n",
        summary.name
    );
    s.push_str(
        "| method | runs | greedy | stochastic | last training batch |\n|---|---|---|---|---|\n",
    );
    for m in &summary.methods {
        s.push_str(&format!(
            "| {} | {} | {:.3} ± {:.3} | {:.3} ± {:.3} | {:.3} ± {:.3} |\n",
            m.method,
            m.runs,
            m.greedy_mean,
            m.greedy_std,
            m.stochastic_mean,
            m.stochastic_std,
            m.final_curve_mean,
            m.final_curve_std
        ));
    }
    if !summary.failures.is_empty() {
        s.push_str("\n## Failed runs\n\n");
        for f in &summary.failures {
            s.push_str(&format!("- {} seed {}: {}\n", f.method, f.seed, f.error));
        }
    }
    s
}

/// Write the whole results folder for `results` into `dir`.
pub fn write_results(
    dir: &Path,
    name: &str,
    results: &ExperimentResults,
) -> Result<Summary, ExperimentError> {
    fs::create_dir_all(dir).map_err(|e| io_err(dir, e))?;
    let curves = csv_bytes(
        &["method", "seed", "iteration", "episodes", "mean_return"],
        results.runs.iter().flat_map(|r| {
            r.curve.iter().map(move |p| {
                vec![
                    r.method.clone(),
                    r.seed.to_string(),
                    p.iteration.to_string(),
                    p.episodes.to_string(),
                    num(p.mean_return),
                ]
            })
        }),
    )?;
    write_atomic(&dir.join("curves.csv"), &curves)?;
    let eval = csv_bytes(
        &[
            "method",
            "seed",
            "mode",
            "mean_return",
            "std_return",
            "episodes",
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
            .join(format!("{}-seed{}.json", r.method, r.seed));
        let json = serde_json::to_vec_pretty(&r.agent).map_err(|e| io_err(&path, e))?;
        write_atomic(&path, &json)?;
    }
    let summary = summarise(name, results);
    let json =
        serde_json::to_vec_pretty(&summary).map_err(|e| io_err(&dir.join("summary.json"), e))?;
    write_atomic(&dir.join("summary.json"), &json)?;
    write_atomic(
        &dir.join("summary.md"),
        summary_markdown(&summary).as_bytes(),
    )?;
    Ok(summary)
}

/// One iteration's record, as the checkpoint observer writes it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct IterationRecord {
    /// The method.
    pub method: String,
    /// Seed index.
    pub seed: usize,
    /// The curve point of this iteration.
    pub point: CurvePoint,
    /// What the learner reported.
    pub report: LearnReport,
}

/// Writes `runs/<method>-seed<k>/iter-<i>.json` after every iteration, atomically,
/// so that a killed run leaves every finished iteration on disk.
pub struct CheckpointObserver {
    dir: PathBuf,
    errors: std::sync::Mutex<Vec<String>>,
}

impl CheckpointObserver {
    /// Checkpoints go under `dir/runs/`.
    pub fn new(dir: &Path) -> Self {
        CheckpointObserver {
            dir: dir.join("runs"),
            errors: std::sync::Mutex::new(Vec::new()),
        }
    }

    /// Errors met while writing (writing never stops a run).
    pub fn errors(&self) -> Vec<String> {
        self.errors.lock().map(|e| e.clone()).unwrap_or_default()
    }
}

impl Observer for CheckpointObserver {
    fn iteration(&self, method: &str, seed: usize, point: &CurvePoint, report: &LearnReport) {
        let record = IterationRecord {
            method: method.to_string(),
            seed,
            point: point.clone(),
            report: report.clone(),
        };
        let path = self
            .dir
            .join(format!("{method}-seed{seed}"))
            .join(format!("iter-{:05}.json", point.iteration));
        let result = serde_json::to_vec(&record)
            .map_err(|e| io_err(&path, e))
            .and_then(|json| write_atomic(&path, &json));
        if let Err(e) = result {
            if let Ok(mut errors) = self.errors.lock() {
                errors.push(e.to_string());
            }
        }
    }
}

/// Observers called in turn.
pub struct Observers(pub Vec<std::sync::Arc<dyn Observer>>);

impl Observer for Observers {
    fn iteration(&self, method: &str, seed: usize, point: &CurvePoint, report: &LearnReport) {
        for o in &self.0 {
            o.iteration(method, seed, point, report);
        }
    }
    fn run_finished(&self, method: &str, seed: usize) {
        for o in &self.0 {
            o.run_finished(method, seed);
        }
    }
}
