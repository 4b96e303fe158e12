//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong while reading a results folder or writing figures and reports.
///
/// Every variant that concerns a file names it.
#[derive(Debug, thiserror::Error)]
pub enum AnalysisError {
    /// A file the operation needs is not there.
    #[error("missing file {}: {what}", path.display())]
    MissingFile {
        /// The file looked for.
        path: PathBuf,
        /// What the file would have been used for.
        what: String,
    },
    /// Reading, writing or creating a file or folder failed.
    #[error("I/O error on {}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A CSV file could not be parsed (a missing column, a bad number, a ragged row, ...).
    #[error("cannot parse {}: {source}", path.display())]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// The underlying error (names the record and line).
        #[source]
        source: csv::Error,
    },
    /// A JSON file could not be parsed.
    #[error("cannot parse {}: {source}", path.display())]
    Json {
        /// The JSON file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: serde_json::Error,
    },
    /// Drawing a figure failed.
    #[error("cannot draw {}: {message}", path.display())]
    Plot {
        /// The image file being written.
        path: PathBuf,
        /// The plotting library's message.
        message: String,
    },
    /// The shipped font could not be registered with the plotting library.
    #[error("cannot register the shipped font (assets/DejaVuSans.ttf) with plotters")]
    Font,
    /// The arguments make no sense (for instance a study with no settings).
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
}

impl AnalysisError {
    /// An [`AnalysisError::Io`] for `path`.
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        AnalysisError::Io {
            path: path.into(),
            source,
        }
    }
}
