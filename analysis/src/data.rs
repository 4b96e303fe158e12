//! Reading a results folder written by `stps run`: `curves.csv`, `eval.csv`, `policy.csv` and
//! (optionally) `summary.json` and `manifest.json`'s task section.

use crate::error::AnalysisError;
use crate::task::{read_task, TaskInfo};
use serde::de::DeserializeOwned;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// File name of the learning curves in a results folder.
pub const CURVES_FILE: &str = "curves.csv";
/// File name of the final evaluations in a results folder.
pub const EVAL_FILE: &str = "eval.csv";
/// File name of the tabulated learned policies in a results folder.
pub const POLICY_FILE: &str = "policy.csv";
/// File name of the per-method summary in a results folder.
pub const SUMMARY_FILE: &str = "summary.json";

/// One row of `curves.csv`: the mean return (and decisions and ticks per episode) of one
/// training iteration's batch.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct CurveRow {
    /// Method name.
    pub method: String,
    /// Seed index.
    pub seed: u64,
    /// Iteration index.
    pub iteration: u64,
    /// Episodes used so far, cumulative (read as a real so that `10` and `10.0` both parse).
    pub episodes: f64,
    /// Mean return of the iteration's batch.
    pub mean_return: f64,
    /// Mean decisions per episode of the batch (absent in older files, or empty).
    #[serde(default)]
    pub mean_decisions: Option<f64>,
    /// Mean ticks (environment steps) per episode of the batch (absent in older files).
    #[serde(default)]
    pub mean_ticks: Option<f64>,
}

/// The two ways a final policy is evaluated in `eval.csv`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum EvalMode {
    /// Actions and durations sampled from the policy.
    Stochastic,
    /// The most probable action and the mean duration.
    Greedy,
}

impl EvalMode {
    /// The name used in `eval.csv` (`stochastic` or `greedy`).
    pub fn as_str(self) -> &'static str {
        match self {
            EvalMode::Stochastic => "stochastic",
            EvalMode::Greedy => "greedy",
        }
    }
}

/// One row of `eval.csv`: one final policy evaluated on fresh episodes.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct EvalRow {
    /// Method name.
    pub method: String,
    /// Seed index.
    pub seed: u64,
    /// Evaluation mode as written (`stochastic` or `greedy`; other modes are kept but unused).
    pub mode: String,
    /// Mean return over the evaluation episodes.
    pub mean_return: f64,
    /// Std of the return over the evaluation episodes (may be empty).
    pub std_return: Option<f64>,
    /// Number of evaluation episodes (may be empty).
    pub episodes: Option<f64>,
    /// Mean decisions per evaluation episode (absent in older files, or empty).
    #[serde(default)]
    pub mean_decisions: Option<f64>,
    /// Std of the decisions per evaluation episode (absent in older files, or empty).
    #[serde(default)]
    pub std_decisions: Option<f64>,
    /// Mean ticks (environment steps) per evaluation episode (absent in older files).
    #[serde(default)]
    pub mean_ticks: Option<f64>,
}

/// One row of `policy.csv`: a learned policy at one state of a 1-D grid.
#[derive(Clone, Debug, PartialEq, Deserialize)]
pub struct PolicyRow {
    /// Method name.
    pub method: String,
    /// Seed index.
    pub seed: u64,
    /// The state.
    pub state: f64,
    /// Probability of action index 1; empty for continuous-action policies.
    pub p_action1: Option<f64>,
    /// Mean duration before rounding (may be empty).
    pub duration_mean: Option<f64>,
    /// Std of the sampled duration (may be empty).
    pub duration_std: Option<f64>,
}

/// A run that failed, as listed in `summary.json`.
#[derive(Clone, Debug, PartialEq)]
pub struct Failure {
    /// Method name (empty when `summary.json` does not say).
    pub method: String,
    /// Seed (as written in `summary.json`).
    pub seed: String,
    /// The error message.
    pub error: String,
    /// Iterations completed before the run failed (`None` when not given).
    pub iterations_done: Option<u64>,
}

/// How many runs of one method succeeded and failed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RunCounts {
    /// Successful runs, as `summary.json` gives them (`None` when it does not say).
    pub succeeded: Option<usize>,
    /// Failed runs: `summary.json`'s count, else the number of its listed failures.
    pub failed: usize,
}

impl RunCounts {
    /// Whether runs failed and none succeeded, judging successes by `succeeded` when known,
    /// else by `seeds_with_data` (the seeds that left results).
    pub fn all_failed(&self, seeds_with_data: usize) -> bool {
        self.failed > 0 && self.succeeded.unwrap_or(seeds_with_data) == 0
    }
}

/// Everything read from one results folder.
#[derive(Clone, Debug, PartialEq)]
pub struct Results {
    /// The folder.
    pub dir: PathBuf,
    /// Experiment name: `summary.json`'s `name`, else the folder's name.
    pub name: String,
    /// Methods in order: `summary.json`'s order, then first appearance in `curves.csv`,
    /// `eval.csv` and `policy.csv`.
    pub methods: Vec<String>,
    /// `curves.csv`, or `None` when the file is absent.
    pub curves: Option<Vec<CurveRow>>,
    /// `eval.csv`, or `None` when the file is absent.
    pub eval: Option<Vec<EvalRow>>,
    /// `policy.csv`, or `None` when the file is absent (`stps run` writes it only for 1-D tasks).
    pub policy: Option<Vec<PolicyRow>>,
    /// Failed runs listed in `summary.json` (empty when there is none or no such file).
    pub failures: Vec<Failure>,
    /// Per method, `summary.json`'s counts of successful and failed runs (methods it does not
    /// list are absent; see [`Results::run_counts`]).
    pub summary_counts: BTreeMap<String, RunCounts>,
    /// `manifest.json`'s task section (all `None` without the file).
    pub task: TaskInfo,
}

/// Read a CSV file whose header names the fields of `T` (extra columns are ignored; cells are
/// trimmed; an empty cell reads as `None` for optional fields).
pub fn read_csv<T: DeserializeOwned>(path: &Path) -> Result<Vec<T>, AnalysisError> {
    let file = std::fs::File::open(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            AnalysisError::MissingFile {
                path: path.to_path_buf(),
                what: "a results file".into(),
            }
        } else {
            AnalysisError::io(path, e)
        }
    })?;
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(std::io::BufReader::new(file));
    reader
        .deserialize()
        .collect::<Result<Vec<T>, _>>()
        .map_err(|source| AnalysisError::Csv {
            path: path.to_path_buf(),
            source,
        })
}

/// Read `curves.csv` (header `method,seed,iteration,episodes,mean_return`, optionally followed
/// by `mean_decisions,mean_ticks`).
pub fn read_curves(path: &Path) -> Result<Vec<CurveRow>, AnalysisError> {
    read_csv(path)
}

/// Read `eval.csv` (header `method,seed,mode,mean_return,std_return,episodes`, optionally
/// followed by `mean_decisions,std_decisions,mean_ticks`).
pub fn read_eval(path: &Path) -> Result<Vec<EvalRow>, AnalysisError> {
    read_csv(path)
}

/// Read `policy.csv` (header `method,seed,state,p_action1,duration_mean,duration_std`).
pub fn read_policy(path: &Path) -> Result<Vec<PolicyRow>, AnalysisError> {
    read_csv(path)
}

fn read_optional<T: DeserializeOwned>(path: &Path) -> Result<Option<Vec<T>>, AnalysisError> {
    if path.exists() {
        read_csv(path).map(Some)
    } else {
        Ok(None)
    }
}

/// What `summary.json` contributes: the name, the method order, the run counts and the
/// failures.
struct SummaryInfo {
    name: Option<String>,
    methods: Vec<(String, Option<usize>, Option<usize>)>,
    failures: Vec<Failure>,
}

fn json_count(v: Option<&serde_json::Value>) -> Option<usize> {
    v.and_then(serde_json::Value::as_u64)
        .and_then(|n| usize::try_from(n).ok())
}

fn json_text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        serde_json::Value::Null => String::new(),
        other => other.to_string(),
    }
}

/// Read `summary.json` leniently: only `name`, `methods[].method`, `methods[].runs`,
/// `methods[].failed` and `failures[]` are used, and any of them may be absent. Invalid JSON is
/// an error naming the file.
fn read_summary(path: &Path) -> Result<Option<SummaryInfo>, AnalysisError> {
    if !path.exists() {
        return Ok(None);
    }
    let bytes = std::fs::read(path).map_err(|e| AnalysisError::io(path, e))?;
    let value: serde_json::Value =
        serde_json::from_slice(&bytes).map_err(|source| AnalysisError::Json {
            path: path.to_path_buf(),
            source,
        })?;
    let name = value.get("name").and_then(|n| n.as_str()).map(String::from);
    let methods = value
        .get("methods")
        .and_then(|m| m.as_array())
        .map(|ms| {
            ms.iter()
                .filter_map(|m| {
                    let name = m.get("method").and_then(|n| n.as_str())?;
                    Some((
                        name.to_string(),
                        json_count(m.get("runs")),
                        json_count(m.get("failed")),
                    ))
                })
                .collect()
        })
        .unwrap_or_default();
    let failures = value
        .get("failures")
        .and_then(|f| f.as_array())
        .map(|fs| {
            fs.iter()
                .map(|f| match f {
                    serde_json::Value::Object(o) => Failure {
                        method: o.get("method").map(json_text).unwrap_or_default(),
                        seed: o.get("seed").map(json_text).unwrap_or_default(),
                        error: o.get("error").map(json_text).unwrap_or_default(),
                        iterations_done: o
                            .get("iterations_done")
                            .and_then(serde_json::Value::as_u64),
                    },
                    other => Failure {
                        method: String::new(),
                        seed: String::new(),
                        error: json_text(other),
                        iterations_done: None,
                    },
                })
                .collect()
        })
        .unwrap_or_default();
    Ok(Some(SummaryInfo {
        name,
        methods,
        failures,
    }))
}

fn push_unique(order: &mut Vec<String>, name: &str) {
    if !order.iter().any(|m| m == name) {
        order.push(name.to_string());
    }
}

/// Read whatever of `curves.csv`, `eval.csv`, `policy.csv`, `summary.json` and
/// `manifest.json` is in `dir`.
///
/// Absent files give `None` (the functions that need a file report it as
/// [`AnalysisError::MissingFile`]) or neutral defaults; a file that is there but malformed is
/// an error naming it (`manifest.json`'s task fields of an unexpected shape are ignored, see
/// [`crate::task`]). The folder itself must exist.
pub fn load_results(dir: &Path) -> Result<Results, AnalysisError> {
    if !dir.is_dir() {
        return Err(AnalysisError::MissingFile {
            path: dir.to_path_buf(),
            what: "the results folder".into(),
        });
    }
    let curves: Option<Vec<CurveRow>> = read_optional(&dir.join(CURVES_FILE))?;
    let eval: Option<Vec<EvalRow>> = read_optional(&dir.join(EVAL_FILE))?;
    let policy: Option<Vec<PolicyRow>> = read_optional(&dir.join(POLICY_FILE))?;
    let summary = read_summary(&dir.join(SUMMARY_FILE))?;
    let task = read_task(dir)?;
    let mut methods = Vec::new();
    let mut name = None;
    let mut failures = Vec::new();
    let mut summary_counts = BTreeMap::new();
    if let Some(s) = summary {
        for (m, runs, failed) in &s.methods {
            push_unique(&mut methods, m);
            let listed = s.failures.iter().filter(|f| f.method == *m).count();
            summary_counts.insert(
                m.clone(),
                RunCounts {
                    succeeded: *runs,
                    failed: failed.unwrap_or(listed),
                },
            );
        }
        name = s.name;
        failures = s.failures;
    }
    for r in curves.iter().flatten() {
        push_unique(&mut methods, &r.method);
    }
    for r in eval.iter().flatten() {
        push_unique(&mut methods, &r.method);
    }
    for r in policy.iter().flatten() {
        push_unique(&mut methods, &r.method);
    }
    for f in failures.iter().filter(|f| !f.method.is_empty()) {
        push_unique(&mut methods, &f.method);
    }
    let name = name
        .filter(|n| !n.is_empty())
        .unwrap_or_else(|| folder_name(dir));
    Ok(Results {
        dir: dir.to_path_buf(),
        name,
        methods,
        curves,
        eval,
        policy,
        failures,
        summary_counts,
        task,
    })
}

/// The last component of `dir` (or the whole path when it has none, like `.`).
pub(crate) fn folder_name(dir: &Path) -> String {
    dir.canonicalize()
        .ok()
        .as_deref()
        .and_then(Path::file_name)
        .or_else(|| dir.file_name())
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| dir.display().to_string())
}

impl Results {
    /// `curves.csv`'s rows, or [`AnalysisError::MissingFile`] when the file was absent.
    pub fn require_curves(&self) -> Result<&[CurveRow], AnalysisError> {
        self.curves
            .as_deref()
            .ok_or_else(|| AnalysisError::MissingFile {
                path: self.dir.join(CURVES_FILE),
                what: "the learning curves".into(),
            })
    }

    /// `eval.csv`'s rows, or [`AnalysisError::MissingFile`] when the file was absent.
    pub fn require_eval(&self) -> Result<&[EvalRow], AnalysisError> {
        self.eval
            .as_deref()
            .ok_or_else(|| AnalysisError::MissingFile {
                path: self.dir.join(EVAL_FILE),
                what: "the final evaluations".into(),
            })
    }

    /// Per-seed evaluation mean returns of `method` in `mode`, keyed by seed (the last row wins
    /// when a seed is repeated; non-finite returns are left out).
    pub fn eval_by_seed(&self, method: &str, mode: EvalMode) -> BTreeMap<u64, f64> {
        self.eval
            .iter()
            .flatten()
            .filter(|r| r.method == method && r.mode == mode.as_str() && r.mean_return.is_finite())
            .map(|r| (r.seed, r.mean_return))
            .collect()
    }

    /// Successful and failed runs of `method`: `summary.json`'s counts, else the failures it
    /// lists (with `succeeded` unknown).
    pub fn run_counts(&self, method: &str) -> RunCounts {
        self.summary_counts
            .get(method)
            .copied()
            .unwrap_or_else(|| RunCounts {
                succeeded: None,
                failed: self.failures.iter().filter(|f| f.method == method).count(),
            })
    }

    /// Per-seed evaluation values of `method` in `mode` picked by `value` (for instance the
    /// mean decisions), keyed by seed (the last row wins when a seed is repeated; missing and
    /// non-finite values are left out).
    pub fn eval_values_by_seed(
        &self,
        method: &str,
        mode: EvalMode,
        value: impl Fn(&EvalRow) -> Option<f64>,
    ) -> BTreeMap<u64, f64> {
        self.eval
            .iter()
            .flatten()
            .filter(|r| r.method == method && r.mode == mode.as_str())
            .filter_map(|r| value(r).filter(|v| v.is_finite()).map(|v| (r.seed, v)))
            .collect()
    }

    /// All seeds that appear anywhere, sorted.
    pub fn seeds(&self) -> Vec<u64> {
        let mut s: Vec<u64> = self
            .curves
            .iter()
            .flatten()
            .map(|r| r.seed)
            .chain(self.eval.iter().flatten().map(|r| r.seed))
            .chain(self.policy.iter().flatten().map(|r| r.seed))
            .collect();
        s.sort_unstable();
        s.dedup();
        s
    }

    /// Policy rows of `method`, grouped by seed and sorted by state within each seed.
    pub fn policy_by_seed(&self, method: &str) -> BTreeMap<u64, Vec<PolicyRow>> {
        let mut out: BTreeMap<u64, Vec<PolicyRow>> = BTreeMap::new();
        for r in self.policy.iter().flatten().filter(|r| r.method == method) {
            out.entry(r.seed).or_default().push(r.clone());
        }
        for rows in out.values_mut() {
            rows.sort_by(|a, b| a.state.total_cmp(&b.state));
        }
        out
    }
}
