//! Saved agents (`policies/<method>-seed<k>.json`): self-contained and versioned.
//!
//! A file holds its format version, the task facts the policies were built for, where
//! they were learned (the environment's settings, the base seed and seed index, the
//! evaluation schedule) and the agent itself with its learned state. Deserialised with
//! serde alone it acts exactly as it did at the end of its run; `stps eval` with the run's
//! config and seed reproduces the run's `eval.csv` row.

use crate::config::ExperimentConfig;
use crate::env::ActionSpace;
use crate::error::{ExperimentError, PolicyError};
use crate::learner::Agent;
use crate::policy::{DurationInput, TaskInfo};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Format version of a saved agent file. Format 3 adds what a data-driven GP model learns
/// from its first fit (its input standardisation and initial values) and the targets' scale;
/// format 2 files, which have neither (their models are all configured), load as they are.
/// Format 2 keeps each policy's settings apart from its learned state; format 1 files (which
/// mixed them) cannot be loaded.
pub const AGENT_FORMAT: u32 = 3;

/// The oldest saved agent format this stps loads.
pub const OLDEST_AGENT_FORMAT: u32 = 2;

/// The task facts a saved agent was built for.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentTask {
    /// Length of the observation vector.
    pub observation_dim: usize,
    /// The action space.
    pub action_space: ActionSpace,
    /// Longest duration.
    pub tau_max: u32,
    /// What the duration policy conditions on.
    pub duration_input: DurationInput,
}

/// Where a saved agent was learned, so that it can be evaluated as its run evaluated it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentOrigin {
    /// The environment's settings (the config's `[env]` table, as JSON).
    pub env: serde_json::Value,
    /// The config's `base_seed`.
    pub base_seed: u64,
    /// The config's `max_ticks`.
    pub max_ticks: usize,
    /// The config's `eval_episodes`.
    pub eval_episodes: usize,
}

impl AgentOrigin {
    /// Check the counts an evaluation takes from the origin, as a config's are checked;
    /// the error names the field.
    pub fn check(&self) -> Result<(), String> {
        if self.eval_episodes == 0 {
            return Err("`origin.eval_episodes` is 0; it must be at least 1".into());
        }
        if self.max_ticks == 0 {
            return Err("`origin.max_ticks` is 0; it must be at least 1".into());
        }
        Ok(())
    }
}

/// A saved agent file.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SavedAgent {
    /// [`AGENT_FORMAT`].
    pub format: u32,
    /// The method that learned it.
    pub method: String,
    /// The seed index of its run.
    pub seed: usize,
    /// The task facts it was built for.
    pub task: AgentTask,
    /// Where it was learned.
    pub origin: AgentOrigin,
    /// The action and duration policies with their learned state.
    pub agent: Agent,
}

impl SavedAgent {
    /// The file for `agent`, learned by `method` on seed index `seed` of `cfg`.
    pub fn new(
        cfg: &ExperimentConfig,
        method: &str,
        seed: usize,
        agent: Agent,
    ) -> Result<Self, ExperimentError> {
        let task = cfg.task()?;
        let env = serde_json::to_value(&cfg.env).map_err(|e| {
            ExperimentError::from(crate::error::ConfigError::field(
                "env",
                format!("cannot be written as JSON: {e}"),
            ))
        })?;
        Ok(SavedAgent {
            format: AGENT_FORMAT,
            method: method.to_string(),
            seed,
            task: AgentTask {
                observation_dim: task.observation_dim,
                action_space: task.action_space,
                tau_max: task.tau_max,
                duration_input: agent.duration.input(),
            },
            origin: AgentOrigin {
                env,
                base_seed: cfg.base_seed,
                max_ticks: cfg.max_ticks,
                eval_episodes: cfg.eval_episodes,
            },
            agent,
        })
    }

    /// Parse a saved agent file: its format version first (a clear error for another
    /// version or for a file that is not one), then the whole file.
    pub fn from_json(text: &str, path: &Path) -> Result<Self, ExperimentError> {
        let value: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| ExperimentError::format(path, "not a JSON file", Some(Box::new(e))))?;
        match value.get("format").and_then(|f| f.as_u64()) {
            Some(f) if (u64::from(OLDEST_AGENT_FORMAT)..=u64::from(AGENT_FORMAT)).contains(&f) => {}
            Some(1) => {
                return Err(ExperimentError::format(
                    path,
                    format!(
                        "a saved agent of format 1, whose policies mix their settings with their \
                         learned state; this stps reads formats {OLDEST_AGENT_FORMAT} to {AGENT_FORMAT} \
                         and cannot convert \
                         it: learn the agent again (`stps run CONFIG --restart`) or load it with \
                         the gpstps that wrote it"
                    ),
                    None,
                ))
            }
            Some(f) => {
                return Err(ExperimentError::format(
                    path,
                    format!(
                        "a saved agent of format {f}; this stps reads formats \
                         {OLDEST_AGENT_FORMAT} to {AGENT_FORMAT}"
                    ),
                    None,
                ))
            }
            None => {
                let message = match value.get("format") {
                    Some(f) => format!(
                        "its `format` is {f}, not a format number (this stps reads formats \
                         {OLDEST_AGENT_FORMAT} to {AGENT_FORMAT})"
                    ),
                    None => "not a saved agent (it has no `format` field; files written before \
                             format 1 cannot be loaded)"
                        .into(),
                };
                return Err(ExperimentError::format(path, message, None));
            }
        }
        let saved: SavedAgent = serde_json::from_str(text).map_err(|e| {
            ExperimentError::format(path, "malformed saved agent", Some(Box::new(e)))
        })?;
        saved
            .origin
            .check()
            .map_err(|message| ExperimentError::format(path, format!("its {message}"), None))?;
        Ok(saved)
    }

    /// Check that `task` is the task the agent was built for.
    pub fn check_task(&self, task: &TaskInfo) -> Result<(), PolicyError> {
        let t = &self.task;
        let mismatch = |message: String| {
            Err(PolicyError::Incompatible(format!(
                "the saved agent was built for {message}"
            )))
        };
        if t.observation_dim != task.observation_dim {
            return mismatch(format!(
                "observations of length {}, the task has {}",
                t.observation_dim, task.observation_dim
            ));
        }
        if t.action_space != task.action_space {
            return mismatch(format!(
                "the action space {:?}, the task has {:?}",
                t.action_space, task.action_space
            ));
        }
        if t.tau_max != task.tau_max {
            return mismatch(format!(
                "tau_max {}, the task has tau_max {}",
                t.tau_max, task.tau_max
            ));
        }
        Ok(())
    }
}
