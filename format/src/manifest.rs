//! `manifest.json` (and each shard's `shards/<I>-of-<N>.json`): what made a results folder,
//! its task, each method's role, and where every run stands.
//!
//! # Formats
//!
//! The manifest's `format` is the format of the whole folder. Format 2 ([`MANIFEST_FORMAT`])
//! adds the methods with their roles ([`MethodFacts`]) to format 1, which is otherwise the
//! same. [`parse_manifest`] reads both: a format-1 manifest comes back as
//! [`StoredManifest::Format1`], which the reader completes with the roles it derives from
//! the folder's `config.toml` ([`StoredManifest::with_roles`]). A newer format, or one that
//! never existed, is an error naming the file and the format.

use crate::error::FormatError;
use crate::fits::FitOutcomes;
use crate::json::{parse_json, read_bytes};
use crate::run::RunStatus;
use crate::task::TaskFacts;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// Format version of `manifest.json` that this crate writes.
pub const MANIFEST_FORMAT: u32 = 2;

/// The oldest manifest format this crate reads.
pub const OLDEST_MANIFEST_FORMAT: u32 = 1;

/// Shard `index` of `count` (1-based: `1/3`, `2/3`, `3/3`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct ShardSpec {
    /// Which shard, from 1.
    pub index: usize,
    /// How many shards.
    pub count: usize,
}

impl fmt::Display for ShardSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for ShardSpec {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || format!("`{s}`: a shard is I/N with 1 <= I <= N, e.g. 2/5");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let index: usize = i.trim().parse().map_err(|_| bad())?;
        let count: usize = n.trim().parse().map_err(|_| bad())?;
        if count == 0 || index == 0 || index > count {
            return Err(bad());
        }
        Ok(ShardSpec { index, count })
    }
}

impl ShardSpec {
    /// The file name of this shard's manifest: `<I>-of-<N>.json`.
    pub fn file_name(&self) -> String {
        format!("{}-of-{}.json", self.index, self.count)
    }
}

/// What a method is, for figures and tables that treat the fixed-duration baselines apart
/// (the trade-off front, for one). The core learns it from the method's duration policy
/// (`DurationSpec::fixed_duration`), never from its name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(tag = "role", rename_all = "snake_case")]
pub enum MethodRole {
    /// The duration policy chooses each segment's length.
    SelfTriggered,
    /// Every segment lasts `duration` ticks (GPPS with a fixed duration).
    FixedDuration {
        /// The duration, in ticks.
        duration: u32,
    },
}

impl MethodRole {
    /// The fixed duration, for [`MethodRole::FixedDuration`].
    pub fn fixed_duration(self) -> Option<u32> {
        match self {
            MethodRole::FixedDuration { duration } => Some(duration),
            MethodRole::SelfTriggered => None,
        }
    }
}

/// One method of the folder's config.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct MethodFacts {
    /// The method's name.
    pub name: String,
    /// What it is.
    #[serde(flatten)]
    pub role: MethodRole,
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
    /// `running`, `complete`, `interrupted`, `failed runs` or `merged`.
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
    /// How the run's GP fits stopped, and the evaluations they took (absent in manifests
    /// written before these counts, and for runs not finished: read as none).
    #[serde(default, skip_serializing_if = "FitOutcomes::is_empty")]
    pub fit_outcomes: FitOutcomes,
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
    /// Every method of the config, in config order, with its role.
    pub methods: Vec<MethodFacts>,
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
    /// A manifest of format [`MANIFEST_FORMAT`] written by this gpstps, with no invocation
    /// or run recorded yet.
    pub fn begin(
        name: &str,
        task: TaskFacts,
        methods: Vec<MethodFacts>,
        selection: Selection,
        git_commit: Option<String>,
    ) -> Self {
        Manifest {
            format: MANIFEST_FORMAT,
            gpstps_version: env!("CARGO_PKG_VERSION").to_string(),
            git_commit,
            name: name.to_string(),
            task,
            methods,
            selection,
            complete: false,
            invocations: Vec::new(),
            runs: Vec::new(),
            merged_from: Vec::new(),
        }
    }

    /// The role of `method`, if the manifest lists it.
    pub fn role(&self, method: &str) -> Option<MethodRole> {
        self.methods
            .iter()
            .find(|m| m.name == method)
            .map(|m| m.role)
    }
}

/// A manifest as read from its file, by format.
#[derive(Clone, Debug, PartialEq)]
pub enum StoredManifest {
    /// Format [`MANIFEST_FORMAT`]: complete.
    Current(Manifest),
    /// Format 1, which has no method roles: its `methods` are empty and `format` is 1 until
    /// [`StoredManifest::with_roles`] fills them in.
    Format1 {
        /// The manifest read.
        manifest: Manifest,
        /// The file it was read from.
        path: PathBuf,
    },
}

impl StoredManifest {
    /// The manifest as of format [`MANIFEST_FORMAT`]: as read for the current format; for
    /// format 1, with the roles `roles` derives (from the folder's `config.toml`) for the
    /// file it was read from.
    pub fn with_roles<E>(
        self,
        roles: impl FnOnce(&Path) -> Result<Vec<MethodFacts>, E>,
    ) -> Result<Manifest, E> {
        match self {
            StoredManifest::Current(m) => Ok(m),
            StoredManifest::Format1 { mut manifest, path } => {
                manifest.methods = roles(&path)?;
                manifest.format = MANIFEST_FORMAT;
                Ok(manifest)
            }
        }
    }
}

/// Only the format of a manifest, read first so that another format gets a clear error
/// rather than one about its fields.
#[derive(Deserialize)]
struct FormatOnly {
    format: u32,
}

/// Parse the manifest `bytes` (the contents of `path`, named in errors), of any format this
/// crate reads.
pub fn parse_manifest(path: &Path, bytes: &[u8]) -> Result<StoredManifest, FormatError> {
    let FormatOnly { format } = parse_json(path, bytes)?;
    match format {
        MANIFEST_FORMAT => parse_json(path, bytes).map(StoredManifest::Current),
        1 => {
            // Format 1 is format 2 without `methods`.
            let mut value: serde_json::Value = parse_json(path, bytes)?;
            if let Some(object) = value.as_object_mut() {
                object
                    .entry("methods")
                    .or_insert_with(|| serde_json::Value::Array(Vec::new()));
            }
            let manifest: Manifest =
                serde_json::from_value(value).map_err(|source| FormatError::JsonRead {
                    path: path.to_path_buf(),
                    source,
                })?;
            Ok(StoredManifest::Format1 {
                manifest,
                path: path.to_path_buf(),
            })
        }
        f if f > MANIFEST_FORMAT => Err(FormatError::NewerFormat {
            path: path.to_path_buf(),
            found: f,
            oldest: OLDEST_MANIFEST_FORMAT,
            newest: MANIFEST_FORMAT,
        }),
        f => Err(FormatError::UnknownFormat {
            path: path.to_path_buf(),
            found: f,
            oldest: OLDEST_MANIFEST_FORMAT,
            newest: MANIFEST_FORMAT,
        }),
    }
}

/// Read the manifest file `path`, of any format this crate reads; `None` when the file does
/// not exist.
pub fn read_manifest(path: &Path) -> Result<Option<StoredManifest>, FormatError> {
    match read_bytes(path)? {
        Some(bytes) => parse_manifest(path, &bytes).map(Some),
        None => Ok(None),
    }
}

/// The folder whose `config.toml` describes the manifest `path`: the manifest's own folder,
/// or for a shard manifest (`DIR/shards/<I>-of-<N>.json`) the folder holding `shards/`.
pub fn folder_of_manifest(path: &Path) -> PathBuf {
    let parent = path.parent().unwrap_or(Path::new("."));
    match parent.file_name() {
        Some(name) if name == crate::files::SHARDS_DIR => {
            parent.parent().unwrap_or(Path::new(".")).to_path_buf()
        }
        _ => parent.to_path_buf(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::ActionSpace;

    fn manifest() -> Manifest {
        let task = TaskFacts {
            env: "e".into(),
            observation_dim: 1,
            action_space: ActionSpace::Discrete { n: 2 },
            action_names: vec!["a".into(), "b".into()],
            tau_max: 6,
            observation_range: None,
            policy_grid: Some(vec![0.0, 0.5]),
        };
        let methods = vec![
            MethodFacts {
                name: "gpstps".into(),
                role: MethodRole::SelfTriggered,
            },
            MethodFacts {
                name: "every-third-tick".into(),
                role: MethodRole::FixedDuration { duration: 3 },
            },
        ];
        let mut m = Manifest::begin("x", task, methods, Selection::default(), None);
        m.runs.push(RunRecord {
            method: "gpstps".into(),
            seed: 0,
            status: RunStatus::Incomplete { iterations_done: 2 },
            fit_fallbacks: 0,
            fit_outcomes: FitOutcomes::default(),
            never_fitted: Vec::new(),
        });
        m
    }

    #[test]
    fn current_format_round_trips_with_roles() {
        let m = manifest();
        let path = Path::new("manifest.json");
        let bytes = crate::json::json_bytes(path, &m).unwrap();
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert!(text.contains("\"role\": \"fixed_duration\""), "{text}");
        assert_eq!(
            parse_manifest(path, &bytes).unwrap(),
            StoredManifest::Current(m.clone())
        );
        assert_eq!(
            m.role("every-third-tick"),
            Some(MethodRole::FixedDuration { duration: 3 })
        );
        assert_eq!(m.role("nope"), None);
    }

    #[test]
    fn format_1_is_completed_with_roles() {
        let m = manifest();
        let mut value = serde_json::to_value(&m).unwrap();
        value["format"] = 1.into();
        value.as_object_mut().unwrap().remove("methods");
        let path = Path::new("dir/shards/1-of-2.json");
        let bytes = serde_json::to_vec(&value).unwrap();
        let stored = parse_manifest(path, &bytes).unwrap();
        assert!(matches!(stored, StoredManifest::Format1 { .. }));
        let upgraded = stored
            .with_roles(|p| {
                assert_eq!(folder_of_manifest(p), Path::new("dir"));
                Ok::<_, ()>(m.methods.clone())
            })
            .unwrap();
        assert_eq!(upgraded, m);
    }

    #[test]
    fn other_formats_are_refused_by_number() {
        let path = Path::new("manifest.json");
        let err = parse_manifest(path, br#"{"format": 3, "anything": true}"#).unwrap_err();
        assert!(
            matches!(err, FormatError::NewerFormat { found: 3, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("manifest format 3"), "{err}");
        let err = parse_manifest(path, br#"{"format": 0}"#).unwrap_err();
        assert!(
            matches!(err, FormatError::UnknownFormat { found: 0, .. }),
            "{err}"
        );
        let err = parse_manifest(path, b"{not json").unwrap_err();
        assert!(matches!(err, FormatError::JsonRead { .. }));
        assert!(err.to_string().contains("manifest.json"), "{err}");
        // Format 2 without its methods is damaged, not format 1.
        let mut value = serde_json::to_value(manifest()).unwrap();
        value.as_object_mut().unwrap().remove("methods");
        let err = parse_manifest(path, &serde_json::to_vec(&value).unwrap()).unwrap_err();
        assert!(err.to_string().contains("methods"), "{err}");
    }

    #[test]
    fn shard_specs_parse() {
        assert_eq!("2/5".parse(), Ok(ShardSpec { index: 2, count: 5 }));
        for bad in ["0/3", "4/3", "1/0", "x", "1-3"] {
            assert!(bad.parse::<ShardSpec>().is_err(), "{bad}");
        }
        assert_eq!(ShardSpec { index: 2, count: 5 }.file_name(), "2-of-5.json");
    }
}
