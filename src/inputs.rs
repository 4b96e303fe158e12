//! Reading what a command names: experiment configs and environments.

use crate::overrides::{config_with_overrides, Override};
use anyhow::{bail, Context, Result};
use gpstps_core::config::check_experiment_name;
use gpstps_core::experiment::ExperimentConfig;
use std::path::{Path, PathBuf};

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
    load_config_with(path, &[])
}

/// Read a config file, apply `overrides` (`--set`) to it and check it; an error names the
/// file, and the override when it is at a field one set.
pub fn load_config_with(path: &Path, overrides: &[Override]) -> Result<ExperimentConfig> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    config_with_overrides(&text, overrides).with_context(|| format!("in {}", path.display()))
}

/// The config file's stem, used as the default experiment name and results folder.
pub fn config_stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "experiment".into())
}

/// The default results folder of a config file: `results/<stem><suffix>`. A stem that
/// cannot name a folder (that of `..toml` is `.`, which would be `results/` itself) is an
/// error asking for `--out`.
pub fn default_folder(config: &Path, suffix: &str) -> Result<PathBuf> {
    let stem = config_stem(config);
    if check_experiment_name(&stem).is_err() {
        bail!(
            "{}: the file's name cannot name its results folder (`results/{}`); pass --out \
             DIR, or rename the file",
            config.display(),
            stem.escape_debug()
        );
    }
    Ok(Path::new("results").join(format!("{stem}{suffix}")))
}

/// Read a config, apply its `--set` overrides and `--seeds`; name it after the file when it
/// has no name (and `experiment` when the file's stem cannot name a folder).
pub fn config_as_run(
    config: &Path,
    overrides: &[Override],
    seeds: Option<usize>,
) -> Result<ExperimentConfig> {
    let mut cfg = load_config_with(config, overrides)?;
    if let Some(s) = seeds {
        if s == 0 {
            bail!("--seeds must be at least 1");
        }
        cfg.seeds = s;
    }
    if cfg.name.is_none() {
        let stem = config_stem(config);
        cfg.name = Some(if check_experiment_name(&stem).is_ok() {
            stem
        } else {
            "experiment".into()
        });
    }
    Ok(cfg)
}
