//! `stps eval`: evaluate a saved agent, by default exactly as its run evaluated it.

use crate::inputs::env_spec;
use crate::workers::{check_workload, WorkloadCheck};
use anyhow::{bail, Context, Result};
use gpstps_core::config::{ExperimentConfig, Workload};
use gpstps_core::engine::EpisodeMode;
use gpstps_core::experiment::{evaluate, EvalSpec, Evaluation};
use gpstps_core::rng::run_seed;
use gpstps_core::saved::SavedAgent;
use gpstps_core::{EnvSpec, TaskInfo};
use std::path::Path;

/// What `stps eval` is asked to do.
pub struct EvalRequest<'a> {
    /// The saved agent file.
    pub policy: &'a Path,
    /// `--env`: a config (TOML, an experiment config or an `[env]` table) or an
    /// environment type with default settings; `None`: where the agent was learned.
    pub env: Option<&'a str>,
    /// `--episodes` (default: the config's `eval_episodes`).
    pub episodes: Option<usize>,
    /// `--seed`: the seed index to evaluate with (default: the agent's run's).
    pub seed: Option<usize>,
    /// `--mode`.
    pub mode: EpisodeMode,
    /// `--yes`: evaluate even when the episodes would take longer than the time limit.
    pub yes: bool,
}

/// The result of `stps eval`.
#[derive(Debug, serde::Serialize)]
pub struct EvalReport {
    /// The method that learned the agent.
    pub method: String,
    /// The seed index of the run that learned the agent.
    pub agent_seed: usize,
    /// The seed index the evaluation's episodes were drawn with (the agent's run's unless
    /// `--seed` named another).
    pub seed: usize,
    /// `greedy` or `stochastic`.
    pub mode: String,
    /// The environment's description.
    pub env: String,
    /// Episodes.
    pub episodes: usize,
    /// Mean return.
    pub mean_return: f64,
    /// Sample std of the return.
    pub std_return: f64,
    /// Mean decisions per episode.
    pub mean_decisions: f64,
    /// Sample std of the decisions per episode.
    pub std_decisions: f64,
    /// Mean ticks per episode.
    pub mean_ticks: f64,
}

/// The environment, tau_max, max_ticks, base seed and episodes to evaluate with.
struct Setting {
    env: Box<dyn EnvSpec>,
    tau_max: u32,
    max_ticks: usize,
    base_seed: u64,
    eval_episodes: usize,
    /// The schedule came from an experiment config (not the agent's origin).
    from_config: bool,
}

fn setting(saved: &SavedAgent, env: Option<&str>) -> Result<Setting> {
    let origin = &saved.origin;
    let from_origin = |env: Box<dyn EnvSpec>| Setting {
        env,
        tau_max: saved.task.tau_max,
        max_ticks: origin.max_ticks,
        base_seed: origin.base_seed,
        eval_episodes: origin.eval_episodes,
        from_config: false,
    };
    match env {
        None => {
            let env: Box<dyn EnvSpec> = serde_json::from_value(origin.env.clone())
                .context("the environment the agent was learned in (its `origin.env`); if its type is unknown, the crate that defines it is not linked into this stps")?;
            Ok(from_origin(env))
        }
        Some(e) if e.ends_with(".toml") => {
            let text = std::fs::read_to_string(e).with_context(|| format!("reading {e}"))?;
            let table: toml::Table = text.parse().with_context(|| format!("parsing {e}"))?;
            if table.contains_key("methods") {
                let cfg = ExperimentConfig::from_toml(&text).with_context(|| format!("in {e}"))?;
                Ok(Setting {
                    env: cfg.env,
                    tau_max: cfg.tau_max,
                    max_ticks: cfg.max_ticks,
                    base_seed: cfg.base_seed,
                    eval_episodes: cfg.eval_episodes,
                    from_config: true,
                })
            } else {
                Ok(from_origin(env_spec(e)?))
            }
        }
        Some(name) => Ok(from_origin(env_spec(name)?)),
    }
}

/// Evaluate a saved agent; see [`EvalRequest`]. Runs on the current rayon pool, whose
/// threads the time estimate counts.
pub fn eval_saved(req: &EvalRequest) -> Result<EvalReport> {
    let text = std::fs::read_to_string(req.policy)
        .with_context(|| format!("reading {}", req.policy.display()))?;
    let saved = SavedAgent::from_json(&text, req.policy)?;
    let s = setting(&saved, req.env)?;
    let episodes = req.episodes.unwrap_or(s.eval_episodes);
    if episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let source = match req.episodes {
        Some(_) => "--episodes",
        None if s.from_config => "the config's eval_episodes",
        None => "the agent's origin.eval_episodes",
    };
    check_workload(
        &Workload::evaluation(episodes),
        &WorkloadCheck {
            what: format!("{} ({source}: {episodes})", req.policy.display()),
            memory_of: "the return, decisions and ticks of every episode",
            counts: "--episodes",
            threads: rayon::current_num_threads(),
            yes: req.yes,
        },
    )?;
    let seed = req.seed.unwrap_or(saved.seed);
    let env = s.env.make().context("building the environment")?;
    let run_seed = run_seed(s.base_seed, seed as u64);
    let task = TaskInfo {
        observation_dim: env.observation_dim(),
        action_space: env.action_space(),
        tau_max: s.tau_max,
        seed: run_seed,
    };
    saved
        .check_task(&task)
        .with_context(|| format!("{}", req.policy.display()))?;
    let spec = EvalSpec {
        run_seed,
        mode: req.mode,
        episodes,
        tau_max: s.tau_max,
        max_ticks: s.max_ticks,
    };
    let e: Evaluation = evaluate(s.env.as_ref(), &saved.agent, &spec)
        .with_context(|| format!("evaluating {}", req.policy.display()))?;
    Ok(EvalReport {
        method: saved.method.clone(),
        agent_seed: saved.seed,
        seed,
        mode: match req.mode {
            EpisodeMode::Greedy => "greedy".into(),
            EpisodeMode::Stochastic => "stochastic".into(),
        },
        env: s.env.describe(),
        episodes: e.episodes,
        mean_return: e.mean_return,
        std_return: e.std_return,
        mean_decisions: e.mean_decisions,
        std_decisions: e.std_decisions,
        mean_ticks: e.mean_ticks,
    })
}
