//! `manifest.json`: what made a results folder and where its runs stand, and the task
//! facts that figures and reports need (so that they never assume a task).

use crate::config::ExperimentConfig;
use crate::env::ActionSpace;
use crate::error::ExperimentError;
use crate::run::RunStatus;
use crate::shard::ShardSpec;
use crate::store::RunStore;
use serde::{Deserialize, Serialize};

/// Format version of `manifest.json`.
pub const MANIFEST_FORMAT: u32 = 1;

/// The task as figures and reports need it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskFacts {
    /// The environment's one-line description.
    pub env: String,
    /// Length of the observation vector.
    pub observation_dim: usize,
    /// The action space.
    pub action_space: ActionSpace,
    /// One name per discrete action (or per continuous dimension).
    pub action_names: Vec<String>,
    /// Longest duration.
    pub tau_max: u32,
    /// The range of observations worth plotting over, if the task gives one.
    pub observation_range: Option<(Vec<f64>, Vec<f64>)>,
    /// The states of `policy.csv` (1-D tasks).
    pub policy_grid: Option<Vec<f64>>,
}

impl TaskFacts {
    /// The facts of `cfg`'s task.
    pub fn of(cfg: &ExperimentConfig) -> Result<Self, ExperimentError> {
        let env = cfg.env.make().map_err(crate::config::env_config_error)?;
        Ok(TaskFacts {
            env: cfg.env.describe(),
            observation_dim: env.observation_dim(),
            action_space: env.action_space(),
            action_names: env.action_names(),
            tau_max: cfg.tau_max,
            observation_range: env.observation_range(),
            policy_grid: cfg.grid(),
        })
    }
}

/// Which runs of the config an invocation ran.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Selection {
    /// The methods (`--method`); empty: every method.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub methods: Vec<String>,
    /// The shard (`--shard I/N`), if one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<ShardSpec>,
}

/// One invocation of `stps` on the folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Invocation {
    /// The command line.
    pub command: Vec<String>,
    /// When it started (RFC 3339, UTC).
    pub started: String,
    /// When it ended (absent while it runs, or if it was killed).
    #[serde(default)]
    pub finished: Option<String>,
    /// Worker threads.
    pub threads: usize,
    /// The host it ran on.
    pub hostname: String,
    /// `running`, `complete`, `interrupted` or `failed runs`.
    pub outcome: String,
}

/// One run's line in the manifest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// The method.
    pub method: String,
    /// Seed index.
    pub seed: usize,
    /// Where it stands.
    #[serde(flatten)]
    pub status: RunStatus,
    /// Policy fits that fell back (kept the previous policy).
    #[serde(default)]
    pub fit_fallbacks: usize,
    /// Policies of the run that never fitted (`action`, `duration`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub never_fitted: Vec<String>,
}

/// `manifest.json` (or, for a shard, `shards/<I>-of-<N>.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`MANIFEST_FORMAT`].
    pub format: u32,
    /// The gpstps version that wrote it.
    pub gpstps_version: String,
    /// The git commit it was built from, if known.
    #[serde(default)]
    pub git_commit: Option<String>,
    /// The experiment's name.
    pub name: String,
    /// The task.
    pub task: TaskFacts,
    /// The runs this folder (or shard) is made of.
    pub selection: Selection,
    /// Every run of the selection finished (done or failed) and the results files are written.
    pub complete: bool,
    /// Every invocation on this folder, oldest first.
    pub invocations: Vec<Invocation>,
    /// Every run of the selection.
    pub runs: Vec<RunRecord>,
    /// For a merged folder: the shard manifests it was merged from (folder, shard).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub merged_from: Vec<(String, ShardSpec)>,
}

impl Manifest {
    /// A new manifest for `cfg` named `name`, with no runs recorded yet.
    pub fn new(
        cfg: &ExperimentConfig,
        name: &str,
        selection: Selection,
        git_commit: Option<String>,
    ) -> Result<Self, ExperimentError> {
        Ok(Manifest {
            format: MANIFEST_FORMAT,
            gpstps_version: env!("CARGO_PKG_VERSION").to_string(),
            git_commit,
            name: name.to_string(),
            task: TaskFacts::of(cfg)?,
            selection,
            complete: false,
            invocations: Vec::new(),
            runs: Vec::new(),
            merged_from: Vec::new(),
        })
    }

    /// Record where each of `runs` stands in `store`.
    pub fn record_runs(
        &mut self,
        store: &RunStore,
        runs: &[crate::run::RunId],
    ) -> Result<(), ExperimentError> {
        self.runs = runs
            .iter()
            .map(|id| {
                let status = store.status(id)?;
                let (fit_fallbacks, never_fitted) = match &status {
                    RunStatus::Done => match store.load_result(id)? {
                        Some(r) => (
                            r.fits.fell_back(),
                            r.fits
                                .never_fitted()
                                .iter()
                                .map(|s| s.to_string())
                                .collect(),
                        ),
                        None => (0, Vec::new()),
                    },
                    _ => (0, Vec::new()),
                };
                Ok(RunRecord {
                    method: id.method.clone(),
                    seed: id.seed,
                    status,
                    fit_fallbacks,
                    never_fitted,
                })
            })
            .collect::<Result<_, ExperimentError>>()?;
        Ok(())
    }
}
