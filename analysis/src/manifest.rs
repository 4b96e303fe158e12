//! A results folder's manifest, of any format the results format reads, and the methods'
//! roles.
//!
//! A manifest of format 1 records no roles: they are derived from the folder's
//! `config.toml`, where a fixed-duration method's `duration` table is
//! `{ type = "fixed", duration = d }` (every other method is self-triggered). A folder
//! without a manifest (a hand-made one) gets its roles from its `config.toml` the same way
//! when it has one, else none.

use crate::error::AnalysisError;
use gpstps_format::manifest::{folder_of_manifest, read_manifest};
use gpstps_format::{files, Manifest, MethodFacts, MethodRole};
use std::path::Path;

/// The folder's manifest as of the current format (format 1 completed with the roles of
/// `config.toml`); `None` when the folder has none.
pub fn read_folder_manifest(dir: &Path) -> Result<Option<Manifest>, AnalysisError> {
    let Some(stored) = read_manifest(&dir.join(files::MANIFEST))? else {
        return Ok(None);
    };
    stored
        .with_roles(|path| {
            let config = folder_of_manifest(path).join(files::CONFIG);
            config_roles(&config)?.ok_or_else(|| AnalysisError::MissingFile {
                path: config,
                what: format!(
                    "the methods' roles of {}, a manifest of format 1 (which records none)",
                    path.display()
                ),
            })
        })
        .map(Some)
}

/// The methods of the config file `path`, in config order, with their roles; `None` when
/// the file does not exist.
pub fn config_roles(path: &Path) -> Result<Option<Vec<MethodFacts>>, AnalysisError> {
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(AnalysisError::io(path, e)),
    };
    let table: toml::Table = text.parse().map_err(|source| AnalysisError::ConfigToml {
        path: path.to_path_buf(),
        source,
    })?;
    let bad = |message: String| AnalysisError::Config {
        path: path.to_path_buf(),
        message,
    };
    let Some(methods) = table.get("methods") else {
        return Ok(Some(Vec::new()));
    };
    let methods = methods
        .as_array()
        .ok_or_else(|| bad("`methods` is not an array of tables".into()))?;
    methods
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let name = m
                .get("name")
                .and_then(toml::Value::as_str)
                .ok_or_else(|| bad(format!("`methods[{i}].name` is missing or not a string")))?;
            let duration = m.get("duration");
            let role = match duration
                .and_then(|d| d.get("type"))
                .and_then(toml::Value::as_str)
            {
                Some("fixed") => {
                    let d = duration
                        .and_then(|d| d.get("duration"))
                        .and_then(toml::Value::as_integer)
                        .and_then(|d| u32::try_from(d).ok())
                        .ok_or_else(|| {
                            bad(format!(
                                "`methods[{i}].duration.duration` (of a fixed duration) is \
                                 missing or not a duration"
                            ))
                        })?;
                    MethodRole::FixedDuration { duration: d }
                }
                _ => MethodRole::SelfTriggered,
            };
            Ok(MethodFacts {
                name: name.to_string(),
                role,
            })
        })
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}
