//! How a run file (`checkpoint.json`, `result.json`) is written and read.
//!
//! Its `format` is read before the rest, so that a file of another format version is named
//! as such rather than as malformed. Its `digest` is the SHA-256 of the rest of the file (the
//! JSON value without `digest`, in serde_json's compact form, keys in the order serde_json
//! keeps them), so that a file damaged or edited after it was written is told from a whole
//! one: a run resumed from an edited checkpoint, or a folder written from an edited result,
//! would differ from the uninterrupted run. A file without a digest (written before there
//! was one) is read as it is.

use super::RUN_FILE_FORMAT;
use crate::error::ExperimentError;
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;
use sha2::{Digest, Sha256};
use std::path::Path;

/// The field of a run file that holds its digest.
const DIGEST_FIELD: &str = "digest";

/// What reading a run file found.
#[derive(Debug)]
pub enum Stored<T> {
    /// There is no such file.
    Missing,
    /// The file, whole.
    Read(T),
    /// A file that cannot be used: malformed, edited after it was written, of another run,
    /// or (where its reader says so) of an older format. The text says which, naming the
    /// file.
    Damaged(String),
}

impl<T> Stored<T> {
    /// The file's contents if it is whole, `None` if there is none; a damaged file is an
    /// error naming it.
    pub fn into_option(self, path: &Path) -> Result<Option<T>, ExperimentError> {
        match self {
            Stored::Missing => Ok(None),
            Stored::Read(t) => Ok(Some(t)),
            Stored::Damaged(why) => Err(ExperimentError::format(path, why, None)),
        }
    }
}

/// `value` as the JSON of a run file at `path`: with its digest, pretty or compact.
pub(super) fn sealed_json(
    path: &Path,
    value: &impl Serialize,
    pretty: bool,
) -> Result<Vec<u8>, ExperimentError> {
    let cannot = |e: serde_json::Error| {
        ExperimentError::format(path, "cannot be written as JSON", Some(Box::new(e)))
    };
    let mut value = serde_json::to_value(value).map_err(cannot)?;
    let digest = digest_of(&value).map_err(cannot)?;
    let Some(object) = value.as_object_mut() else {
        return Err(ExperimentError::format(
            path,
            "cannot be written: a run file is a JSON object",
            None,
        ));
    };
    object.insert(DIGEST_FIELD.into(), Value::String(digest));
    if pretty {
        serde_json::to_vec_pretty(&value)
    } else {
        serde_json::to_vec(&value)
    }
    .map_err(cannot)
}

/// `sha256:` and the hex SHA-256 of `value`'s compact JSON.
fn digest_of(value: &Value) -> Result<String, serde_json::Error> {
    let mut hasher = Sha256::new();
    serde_json::to_writer(&mut hasher, value)?;
    let hex: String = hasher
        .finalize()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    Ok(format!("sha256:{hex}"))
}

/// What a whole run file of an older format is to its reader.
pub(super) enum Older {
    /// Damaged: what it holds is made again (a checkpoint: its run starts again).
    AreDamaged,
    /// An error, with this remedy (a result: what it holds is a finished run, not to be
    /// thrown away by this stps).
    AreErrors(&'static str),
}

/// Read the run file `path`: its format first, then its digest, then its contents. A file
/// of a newer format is an error (a newer stps wrote it; this one must not replace it), one
/// of an older format is what `older_files` says; an I/O error is an error; everything else
/// that is wrong makes the file [`Stored::Damaged`].
pub(super) fn read_sealed<T: DeserializeOwned>(
    path: &Path,
    older_files: Older,
) -> Result<Stored<T>, ExperimentError> {
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Stored::Missing),
        Err(e) => return Err(ExperimentError::io(path, e)),
    };
    let damaged = |why: String| Ok(Stored::Damaged(format!("{}: {why}", path.display())));
    let mut value: Value = match serde_json::from_slice(&bytes) {
        Ok(v) => v,
        Err(e) => return damaged(format!("malformed JSON ({e})")),
    };
    let Some(object) = value.as_object_mut() else {
        return damaged("not a JSON object".into());
    };
    let older = match object.get("format") {
        None => {
            return damaged(format!(
                "has no `format` (this stps reads format {RUN_FILE_FORMAT})"
            ))
        }
        Some(Value::Number(n)) => match n.as_u64() {
            Some(f) if f == u64::from(RUN_FILE_FORMAT) => None,
            Some(f) if f > u64::from(RUN_FILE_FORMAT) => {
                return Err(ExperimentError::format(
                    path,
                    format!(
                        "format {f} is newer than this stps reads (format {RUN_FILE_FORMAT}); \
                         use the stps that wrote it, or a newer one"
                    ),
                    None,
                ))
            }
            Some(f) => Some(f),
            None => {
                return damaged(format!(
                    "its `format` is {n}, not a format number (this stps reads format \
                     {RUN_FILE_FORMAT})"
                ))
            }
        },
        Some(other) => {
            return damaged(format!(
                "its `format` is {other}, not a format number (this stps reads format \
                 {RUN_FILE_FORMAT})"
            ))
        }
    };
    // A digest that does not match makes even a format number untrustworthy.
    if let Some(recorded) = object.remove(DIGEST_FIELD) {
        let actual = digest_of(&value)
            .map_err(|e| ExperimentError::format(path, "cannot be read", Some(Box::new(e))))?;
        if recorded.as_str() != Some(actual.as_str()) {
            return damaged(
                "its contents do not match its digest (damaged or edited after it was written)"
                    .into(),
            );
        }
    }
    if let Some(f) = older {
        let why = format!("format {f}, older than this stps reads (format {RUN_FILE_FORMAT})");
        return match older_files {
            Older::AreDamaged => damaged(why),
            Older::AreErrors(remedy) => Err(ExperimentError::format(
                path,
                format!("{why}; {remedy}"),
                None,
            )),
        };
    }
    match serde_path_to_error::deserialize(value) {
        Ok(t) => Ok(Stored::Read(t)),
        Err(e) => damaged(format!("malformed at `{}` ({})", e.path(), e.inner())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct File {
        format: u32,
        weights: Vec<f64>,
        name: String,
    }

    fn file() -> File {
        File {
            format: RUN_FILE_FORMAT,
            weights: vec![0.1, -2.5e-7, 3.0],
            name: "gpstps".into(),
        }
    }

    fn read(text: &[u8]) -> Result<Stored<File>, ExperimentError> {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("result.json");
        std::fs::write(&path, text).unwrap();
        read_sealed(&path, Older::AreDamaged)
    }

    fn damage(text: &[u8]) -> String {
        match read(text).unwrap() {
            Stored::Damaged(why) => why,
            other => panic!("read as {other:?}"),
        }
    }

    #[test]
    fn a_sealed_file_reads_back_pretty_or_compact() {
        for pretty in [false, true] {
            let bytes = sealed_json(Path::new("r.json"), &file(), pretty).unwrap();
            match read(&bytes).unwrap() {
                Stored::Read(f) => assert_eq!(f, file()),
                other => panic!("read as {other:?}"),
            }
        }
    }

    #[test]
    fn any_edit_of_a_sealed_file_is_damage() {
        let bytes = sealed_json(Path::new("r.json"), &file(), false).unwrap();
        let text = String::from_utf8(bytes).unwrap();
        // A changed number, a changed string, and a changed digest.
        for (from, to) in [
            ("3.0", "3.5"),
            ("gpstps", "gpstpt"),
            ("sha256:", "sha256:0"),
        ] {
            assert!(text.contains(from), "{text}");
            let why = damage(text.replacen(from, to, 1).as_bytes());
            assert!(why.contains("digest"), "{why}");
        }
        // Truncated.
        let why = damage(&text.as_bytes()[..text.len() / 2]);
        assert!(why.contains("malformed JSON"), "{why}");
        // Without a digest (an older file), it is read as it is.
        let plain = serde_json::to_vec(&file()).unwrap();
        assert!(matches!(read(&plain).unwrap(), Stored::Read(f) if f == file()));
    }

    #[test]
    fn the_format_is_read_first() {
        let why = damage(br#"{"format": 1, "whatever": []}"#);
        assert!(
            why.contains("format 1, older than this stps reads (format 2)"),
            "{why}"
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("result.json");
        std::fs::write(&path, br#"{"format": 1}"#).unwrap();
        let err = read_sealed::<File>(&path, Older::AreErrors("use the stps that wrote it"))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("format 1, older") && err.contains("use the stps"),
            "{err}"
        );
        // An edited format number is damage when the digest says so.
        let bytes = sealed_json(Path::new("r.json"), &file(), false).unwrap();
        let text = String::from_utf8(bytes)
            .unwrap()
            .replace("\"format\":2", "\"format\":1");
        assert!(damage(text.as_bytes()).contains("digest"), "{text}");
        let why = damage(br#"{"format": "2", "weights": []}"#);
        assert!(
            why.contains("`format` is \"2\", not a format number"),
            "{why}"
        );
        let why = damage(br#"{"weights": []}"#);
        assert!(why.contains("has no `format`"), "{why}");
        let err = read(br#"{"format": 7}"#).unwrap_err().to_string();
        assert!(err.contains("format 7 is newer"), "{err}");
        let why = damage(br#"{"format": 2, "weights": "none"}"#);
        assert!(why.contains("malformed at `weights`"), "{why}");
    }
}
