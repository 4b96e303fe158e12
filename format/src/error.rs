//! The one error type of the format: every variant names the file.

use std::path::PathBuf;

/// Reading or writing a file of a results folder failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FormatError {
    /// The file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// A CSV file could not be parsed (a missing column, a bad number, a ragged row, ...).
    #[error("cannot parse {}: {source}", path.display())]
    CsvRead {
        /// The CSV file.
        path: PathBuf,
        /// The parser's error (it names the record and line).
        #[source]
        source: csv::Error,
    },
    /// A CSV file holds a number that is not finite (NaN or an infinity): results are finite
    /// numbers, so such a file is damaged or was made by hand.
    #[error(
        "{}: row {row}{}, column `{column}` is {value}, not a finite number",
        path.display(),
        line.map(|l| format!(" (line {l})")).unwrap_or_default()
    )]
    NonFinite {
        /// The CSV file.
        path: PathBuf,
        /// The row, counting from 1 after the header.
        row: u64,
        /// The line of the file the row starts on, when known.
        line: Option<u64>,
        /// The column.
        column: &'static str,
        /// The number found.
        value: f64,
    },
    /// Rows could not be written as CSV.
    #[error("cannot write {} as CSV: {source}", path.display())]
    CsvWrite {
        /// The CSV file being written.
        path: PathBuf,
        /// The writer's error.
        #[source]
        source: csv::Error,
    },
    /// A JSON file could not be parsed (not JSON, or a field missing or of the wrong type).
    #[error("cannot parse {}: {source}", path.display())]
    JsonRead {
        /// The JSON file.
        path: PathBuf,
        /// The parser's error (it names the line and column, or the field).
        #[source]
        source: serde_json::Error,
    },
    /// A value could not be written as JSON.
    #[error("cannot write {} as JSON: {source}", path.display())]
    JsonWrite {
        /// The JSON file being written.
        path: PathBuf,
        /// The serialiser's error.
        #[source]
        source: serde_json::Error,
    },
    /// The manifest is of a format newer than this version of gpstps reads.
    #[error(
        "{}: manifest format {found} is newer than this gpstps reads (formats {oldest} to \
         {newest}); read it with the gpstps that wrote it, or a newer one",
        path.display()
    )]
    NewerFormat {
        /// The manifest.
        path: PathBuf,
        /// Its format.
        found: u32,
        /// The oldest format read.
        oldest: u32,
        /// The newest format read ([`crate::MANIFEST_FORMAT`]).
        newest: u32,
    },
    /// The manifest gives a format that never existed.
    #[error(
        "{}: manifest format {found} is not a gpstps format (this gpstps reads formats \
         {oldest} to {newest})",
        path.display()
    )]
    UnknownFormat {
        /// The manifest.
        path: PathBuf,
        /// Its format.
        found: u32,
        /// The oldest format read.
        oldest: u32,
        /// The newest format read ([`crate::MANIFEST_FORMAT`]).
        newest: u32,
    },
}

impl FormatError {
    /// The file the error is about.
    pub fn path(&self) -> &std::path::Path {
        match self {
            FormatError::Io { path, .. }
            | FormatError::CsvRead { path, .. }
            | FormatError::NonFinite { path, .. }
            | FormatError::CsvWrite { path, .. }
            | FormatError::JsonRead { path, .. }
            | FormatError::JsonWrite { path, .. }
            | FormatError::NewerFormat { path, .. }
            | FormatError::UnknownFormat { path, .. } => path,
        }
    }
}
