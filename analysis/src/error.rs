//! The crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong while reading a results folder or writing figures and reports.
///
/// Every variant that concerns a file names it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AnalysisError {
    /// A file the operation needs is not there.
    #[error("missing file {}: {what}", path.display())]
    MissingFile {
        /// The file looked for.
        path: PathBuf,
        /// What the file would have been used for.
        what: String,
    },
    /// A file the operation needs holds no row (it is empty or has its header only) and no
    /// failed run explains that: the folder is damaged or was never finished.
    #[error(
        "{} holds no rows ({what}): the file is empty or has its header only, and no failed run \
         explains that; the folder is damaged or unfinished",
        path.display()
    )]
    EmptyFile {
        /// The file.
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
    /// A file of the results format could not be read or written (a malformed CSV or JSON
    /// file, a manifest of a format this version does not read, ...).
    #[error(transparent)]
    Format(#[from] gpstps_format::FormatError),
    /// A folder's `config.toml` is not TOML.
    #[error("cannot parse {}: {source}", path.display())]
    ConfigToml {
        /// The config file.
        path: PathBuf,
        /// The TOML parser's error.
        #[source]
        source: toml::de::Error,
    },
    /// A folder's `config.toml` lacks what the methods' roles are read from.
    #[error("{}: {message}", path.display())]
    Config {
        /// The config file.
        path: PathBuf,
        /// What is wrong, by field.
        message: String,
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
