//! Reading a results folder written by `stps run`, through the results format
//! ([`gpstps_format`]): `curves.csv`, `eval.csv`, `policy.csv` or `policy-slice.csv` and
//! (optionally) `summary.json`, `manifest.json` and `config.toml` (for the methods' roles,
//! see [`crate::manifest`]). A CSV file holding a number that is not finite is refused,
//! naming the file, row and column.

use crate::error::AnalysisError;
use crate::manifest::{config_roles, read_folder_manifest};
use gpstps_format::rows::read_csv;
use gpstps_format::summary::Summary;
use gpstps_format::{files, json, Manifest, MethodRole, ResultsRow, RunFailure, TaskFacts};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

pub use gpstps_format::rows::{CurveRow, EvalMode, EvalRow, PolicyRow, PolicySliceRow};

/// How many runs of one method succeeded and failed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RunCounts {
    /// Successful runs, as `summary.json` gives them (`None` when it does not list the
    /// method).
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
    /// `policy-slice.csv`, or `None` when the file is absent (`stps run` writes it for tasks
    /// whose observation has two inputs or more).
    pub policy_slice: Option<Vec<PolicySliceRow>>,
    /// Failed runs listed in `summary.json` (empty when there is none or no such file).
    pub failures: Vec<RunFailure>,
    /// Per method, `summary.json`'s counts of successful and failed runs (methods it does not
    /// list are absent; see [`Results::run_counts`]).
    pub summary_counts: BTreeMap<String, RunCounts>,
    /// `manifest.json` (of format 1, completed with the roles of `config.toml`), or `None`
    /// when the file is absent.
    pub manifest: Option<Manifest>,
    /// Each method's role: the manifest's, else (without a manifest) `config.toml`'s; empty
    /// when the folder has neither.
    pub roles: BTreeMap<String, MethodRole>,
}

/// Read the CSV file `path`, `None` when it is absent.
fn read_optional<T: ResultsRow>(path: &Path) -> Result<Option<Vec<T>>, AnalysisError> {
    Ok(read_csv(path)?)
}

/// Read a CSV file of the results folder; a missing file is [`AnalysisError::MissingFile`].
fn read_required<T: ResultsRow>(path: &Path) -> Result<Vec<T>, AnalysisError> {
    read_optional(path)?.ok_or_else(|| AnalysisError::MissingFile {
        path: path.to_path_buf(),
        what: "a results file".into(),
    })
}

/// Read `curves.csv` ([`CurveRow`]).
pub fn read_curves(path: &Path) -> Result<Vec<CurveRow>, AnalysisError> {
    read_required(path)
}

/// Read `eval.csv` ([`EvalRow`]).
pub fn read_eval(path: &Path) -> Result<Vec<EvalRow>, AnalysisError> {
    read_required(path)
}

/// Read `policy.csv` ([`PolicyRow`]).
pub fn read_policy(path: &Path) -> Result<Vec<PolicyRow>, AnalysisError> {
    read_required(path)
}

/// Read `policy-slice.csv` ([`PolicySliceRow`]).
pub fn read_policy_slice(path: &Path) -> Result<Vec<PolicySliceRow>, AnalysisError> {
    read_required(path)
}

fn push_unique(order: &mut Vec<String>, name: &str) {
    if !order.iter().any(|m| m == name) {
        order.push(name.to_string());
    }
}

/// Read whatever of `curves.csv`, `eval.csv`, `policy.csv`, `policy-slice.csv`,
/// `summary.json`, `manifest.json` and `config.toml` is in `dir`.
///
/// Absent files give `None` (the functions that need a file report it as
/// [`AnalysisError::MissingFile`]) or neutral defaults; a file that is there but malformed,
/// or a manifest of a format this version does not read, is an error naming it. The folder
/// itself must exist.
pub fn load_results(dir: &Path) -> Result<Results, AnalysisError> {
    if !dir.is_dir() {
        return Err(AnalysisError::MissingFile {
            path: dir.to_path_buf(),
            what: "the results folder".into(),
        });
    }
    let curves: Option<Vec<CurveRow>> = read_optional(&dir.join(files::CURVES))?;
    let eval: Option<Vec<EvalRow>> = read_optional(&dir.join(files::EVAL))?;
    let policy: Option<Vec<PolicyRow>> = read_optional(&dir.join(files::POLICY))?;
    let policy_slice: Option<Vec<PolicySliceRow>> = read_optional(&dir.join(files::POLICY_SLICE))?;
    let summary: Option<Summary> = json::read_json(&dir.join(files::SUMMARY))?;
    let manifest = read_folder_manifest(dir)?;
    let role_list = match &manifest {
        Some(m) => m.methods.clone(),
        None => config_roles(&dir.join(files::CONFIG))?.unwrap_or_default(),
    };
    let roles = role_list.into_iter().map(|m| (m.name, m.role)).collect();
    let mut methods = Vec::new();
    let mut name = None;
    let mut failures = Vec::new();
    let mut summary_counts = BTreeMap::new();
    if let Some(s) = summary {
        for m in &s.methods {
            push_unique(&mut methods, &m.method);
            let listed = s.failures.iter().filter(|f| f.method == m.method).count();
            summary_counts.insert(
                m.method.clone(),
                RunCounts {
                    succeeded: m.runs,
                    failed: m.failed.unwrap_or(listed),
                },
            );
        }
        name = Some(s.name);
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
    for r in policy_slice.iter().flatten() {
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
        policy_slice,
        failures,
        summary_counts,
        manifest,
        roles,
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
    /// The task, from the manifest (`None` without one).
    pub fn task(&self) -> Option<&TaskFacts> {
        self.manifest.as_ref().map(|m| &m.task)
    }

    /// The role of `method`, if the folder says (see [`Results::roles`]).
    pub fn role(&self, method: &str) -> Option<MethodRole> {
        self.roles.get(method).copied()
    }

    /// Whether the folder records runs and every one of them failed (`summary.json`), which
    /// leaves its CSV files with their header only.
    pub fn all_runs_failed(&self) -> bool {
        !self.methods.is_empty()
            && self
                .methods
                .iter()
                .all(|m| self.run_counts(m).all_failed(0))
    }

    /// The rows of a required file: [`AnalysisError::MissingFile`] when it was absent,
    /// [`AnalysisError::EmptyFile`] when it has no row although not every run failed.
    fn require<'a, T>(
        &self,
        rows: Option<&'a [T]>,
        file: &str,
        what: &str,
    ) -> Result<&'a [T], AnalysisError> {
        let path = self.dir.join(file);
        match rows {
            None => Err(AnalysisError::MissingFile {
                path,
                what: what.into(),
            }),
            Some([]) if !self.all_runs_failed() => Err(AnalysisError::EmptyFile {
                path,
                what: what.into(),
            }),
            Some(rows) => Ok(rows),
        }
    }

    /// `curves.csv`'s rows: [`AnalysisError::MissingFile`] when the file was absent,
    /// [`AnalysisError::EmptyFile`] when it has no row and no failed run explains that.
    pub fn require_curves(&self) -> Result<&[CurveRow], AnalysisError> {
        self.require(self.curves.as_deref(), files::CURVES, "the learning curves")
    }

    /// `eval.csv`'s rows: [`AnalysisError::MissingFile`] when the file was absent,
    /// [`AnalysisError::EmptyFile`] when it has no row and no failed run explains that.
    pub fn require_eval(&self) -> Result<&[EvalRow], AnalysisError> {
        self.require(self.eval.as_deref(), files::EVAL, "the final evaluations")
    }

    /// Per-seed evaluation mean returns of `method` in `mode`, keyed by seed (the last row wins
    /// when a seed is repeated; non-finite returns are left out).
    pub fn eval_by_seed(&self, method: &str, mode: EvalMode) -> BTreeMap<u64, f64> {
        self.eval
            .iter()
            .flatten()
            .filter(|r| r.method == method && r.mode == mode && r.mean_return.is_finite())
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
            .filter(|r| r.method == method && r.mode == mode)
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
            .chain(self.policy_slice.iter().flatten().map(|r| r.seed))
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
