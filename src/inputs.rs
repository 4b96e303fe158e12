//! Reading what a command names: experiment configs and environments.

use anyhow::{bail, Context, Result};
use gpstps_core::experiment::ExperimentConfig;
use std::path::Path;

/// Build an environment spec from a type name (default settings) or a TOML file (its
/// `[env]` table, or its top level).
pub fn env_spec(env: &str) -> Result<Box<dyn gpstps_core::EnvSpec>> {
    let path = Path::new(env);
    if path.extension().is_some_and(|e| e == "toml") {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let value: toml::Value =
            toml::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        let table = value.get("env").cloned().unwrap_or(value);
        return table
            .try_into()
            .map_err(|e: toml::de::Error| anyhow::anyhow!("{}: {e}", path.display()));
    }
    serde_json::from_value(serde_json::json!({ "type": env }))
        .with_context(|| format!("environment `{env}` (see `stps envs`)"))
}

/// Read and check a config file.
pub fn load_config(path: &Path) -> Result<ExperimentConfig> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    ExperimentConfig::from_toml(&text).with_context(|| format!("in {}", path.display()))
}

/// The config file's stem, used as the default experiment name and results folder.
pub fn config_stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "experiment".into())
}

/// Read a config and apply `--seeds`; name it after the file when it has no name.
pub fn config_as_run(config: &Path, seeds: Option<usize>) -> Result<ExperimentConfig> {
    let mut cfg = load_config(config)?;
    if let Some(s) = seeds {
        if s == 0 {
            bail!("--seeds must be at least 1");
        }
        cfg.seeds = s;
    }
    if cfg.name.is_none() {
        cfg.name = Some(config_stem(config));
    }
    Ok(cfg)
}
