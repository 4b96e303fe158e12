//! The names of the files and folders of a results folder (README.md, "Results layout").

/// The config as run, every default filled in: `config.toml`.
pub const CONFIG: &str = "config.toml";
/// Who made the folder and where its runs stand ([`crate::Manifest`]): `manifest.json`.
pub const MANIFEST: &str = "manifest.json";
/// The lock a running `stps` holds beside its manifest: `manifest.lock`.
pub const MANIFEST_LOCK: &str = "manifest.lock";
/// The learning curves ([`crate::CurveRow`]): `curves.csv`.
pub const CURVES: &str = "curves.csv";
/// The final evaluations ([`crate::EvalRow`]): `eval.csv`.
pub const EVAL: &str = "eval.csv";
/// The learned policies on a grid of states, for 1-D tasks ([`crate::PolicyRow`]):
/// `policy.csv`.
pub const POLICY: &str = "policy.csv";
/// The learned policies on a grid over two inputs, for tasks whose observation has two
/// inputs or more ([`crate::PolicySliceRow`]): `policy-slice.csv`.
pub const POLICY_SLICE: &str = "policy-slice.csv";
/// The per-method summary ([`crate::Summary`]): `summary.json`.
pub const SUMMARY: &str = "summary.json";
/// The summary as a Markdown table: `summary.md`.
pub const SUMMARY_MARKDOWN: &str = "summary.md";
/// The report of `stps report`: `report.md`.
pub const REPORT: &str = "report.md";
/// The times of the passes of `stps reproduce`: `timings.json`.
pub const TIMINGS: &str = "timings.json";
/// The folder of the saved agents, `policies/<method>-seed<k>.json`.
pub const POLICIES_DIR: &str = "policies";
/// The folder of each run's checkpoint, result and log, `runs/<method>-seed<k>/`.
pub const RUNS_DIR: &str = "runs";
/// The folder of the shard manifests, `shards/<I>-of-<N>.json`.
pub const SHARDS_DIR: &str = "shards";
/// The folder of the figures of `stps plot`.
pub const FIGURES_DIR: &str = "figures";
/// The return-against-decisions table of `stps tradeoff` ([`crate::TradeoffRow`]), in the
/// study folder: `tradeoff.csv`.
pub const TRADEOFF: &str = "tradeoff.csv";
/// The same as a Markdown page: `tradeoff.md`.
pub const TRADEOFF_MARKDOWN: &str = "tradeoff.md";
