//! `manifest.json`: what made a results folder and where its runs stand, the task facts
//! that figures and reports need (so that they never assume a task), and each method's role.
//!
//! The types are the results format's ([`gpstps_format::manifest`]); this module builds
//! them from a config and a run store ([`ManifestExt`], [`task_facts`], [`method_facts`]).

use crate::config::ExperimentConfig;
use crate::error::ExperimentError;
use crate::run::{RunResult, RunStatus};
use crate::store::{RunStore, Stored};

pub use gpstps_format::manifest::{
    Invocation, Manifest, MethodFacts, MethodRole, RunRecord, Selection, MANIFEST_FORMAT,
};
pub use gpstps_format::TaskFacts;

/// The facts of `cfg`'s task.
pub fn task_facts(cfg: &ExperimentConfig) -> Result<TaskFacts, ExperimentError> {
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

/// Every method of `cfg`, in config order, with its role: a fixed duration when its
/// duration policy says it always chooses one ([`crate::DurationSpec::fixed_duration`]).
pub fn method_facts(cfg: &ExperimentConfig) -> Vec<MethodFacts> {
    cfg.methods
        .iter()
        .map(|m| MethodFacts {
            name: m.name.clone(),
            role: match m.duration.fixed_duration() {
                Some(duration) => MethodRole::FixedDuration { duration },
                None => MethodRole::SelfTriggered,
            },
        })
        .collect()
}

/// The manifest's record of the finished run `result`.
pub fn run_record(result: &RunResult) -> RunRecord {
    RunRecord {
        method: result.method.clone(),
        seed: result.seed,
        status: RunStatus::Done,
        fit_fallbacks: result.fits.fell_back(),
        fit_outcomes: result.fits.outcomes.clone(),
        never_fitted: result
            .fits
            .never_fitted()
            .iter()
            .map(|s| s.to_string())
            .collect(),
    }
}

/// The core's side of [`Manifest`]: a manifest of a config, and the runs of a store.
pub trait ManifestExt: Sized {
    /// A new manifest for `cfg` named `name`, with no runs recorded yet.
    fn new(
        cfg: &ExperimentConfig,
        name: &str,
        selection: Selection,
        git_commit: Option<String>,
    ) -> Result<Self, ExperimentError>;

    /// Record where each of `runs` stands in `store`.
    fn record_runs(
        &mut self,
        store: &RunStore,
        runs: &[crate::run::RunId],
    ) -> Result<(), ExperimentError>;
}

impl ManifestExt for Manifest {
    fn new(
        cfg: &ExperimentConfig,
        name: &str,
        selection: Selection,
        git_commit: Option<String>,
    ) -> Result<Self, ExperimentError> {
        Ok(Manifest::begin(
            name,
            task_facts(cfg)?,
            method_facts(cfg),
            selection,
            git_commit,
        ))
    }

    fn record_runs(
        &mut self,
        store: &RunStore,
        runs: &[crate::run::RunId],
    ) -> Result<(), ExperimentError> {
        self.runs = runs
            .iter()
            .map(|id| {
                Ok(match store.read_result(id)? {
                    Stored::Read(r) => run_record(&r),
                    Stored::Missing | Stored::Damaged(_) => RunRecord {
                        method: id.method.clone(),
                        seed: id.seed,
                        status: store.status(id)?,
                        fit_fallbacks: 0,
                        fit_outcomes: Default::default(),
                        never_fitted: Vec::new(),
                    },
                })
            })
            .collect::<Result<_, ExperimentError>>()?;
        Ok(())
    }
}
