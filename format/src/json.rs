//! Reading files and the JSON files of a results folder, with errors that name the file.

use crate::error::FormatError;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::path::Path;

/// The bytes of `path`; `None` when it does not exist.
pub fn read_bytes(path: &Path) -> Result<Option<Vec<u8>>, FormatError> {
    match std::fs::read(path) {
        Ok(bytes) => Ok(Some(bytes)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(source) => Err(FormatError::Io {
            path: path.to_path_buf(),
            source,
        }),
    }
}

/// Parse JSON `bytes` (the contents of `path`, named in errors) as a `T`.
pub fn parse_json<T: DeserializeOwned>(path: &Path, bytes: &[u8]) -> Result<T, FormatError> {
    serde_json::from_slice(bytes).map_err(|source| FormatError::JsonRead {
        path: path.to_path_buf(),
        source,
    })
}

/// Read the JSON file `path` as a `T`; `None` when the file does not exist.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<Option<T>, FormatError> {
    match read_bytes(path)? {
        Some(bytes) => parse_json(path, &bytes).map(Some),
        None => Ok(None),
    }
}

/// `value` as the bytes of the pretty-printed JSON file `path` (named in errors).
pub fn json_bytes<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<Vec<u8>, FormatError> {
    serde_json::to_vec_pretty(value).map_err(|source| FormatError::JsonWrite {
        path: path.to_path_buf(),
        source,
    })
}
