//! The CSV files of a results folder, one row type each: the header is the fields' names
//! in order, so each column is named once. [`csv_bytes`] writes rows (with
//! `csv::Writer::serialize`), [`read_csv`] reads them back.
//!
//! Reading is lenient where hand-made and older files differ from what `stps` writes: cells
//! are trimmed, extra columns are ignored, the columns marked so may be absent (older files
//! have no decisions or ticks) and optional cells may be empty. Floats are written so that
//! they read back bit-identically (see the `number` module).

use crate::error::FormatError;
use crate::number::{read_count, read_optional_count, write_float, write_optional_float};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The two ways a final policy is evaluated (`eval.csv`'s `mode`).
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum EvalMode {
    /// Actions and durations sampled from the policy.
    Stochastic,
    /// The most probable action (the mean one for continuous actions) and the mean duration,
    /// rounded and clipped. The default: what reports test.
    #[default]
    Greedy,
}

impl EvalMode {
    /// The name written in `eval.csv` (`stochastic` or `greedy`).
    pub fn as_str(self) -> &'static str {
        match self {
            EvalMode::Stochastic => "stochastic",
            EvalMode::Greedy => "greedy",
        }
    }
}

/// One row of `curves.csv`: one training iteration's batch of one run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CurveRow {
    /// The method.
    pub method: String,
    /// Seed index.
    pub seed: u64,
    /// Iteration (0: the initial policies).
    pub iteration: u64,
    /// Episodes sampled so far, this iteration's included.
    #[serde(deserialize_with = "read_count")]
    pub episodes: u64,
    /// Mean return of the batch.
    #[serde(serialize_with = "write_float")]
    pub mean_return: f64,
    /// Mean decisions (segments) per episode of the batch (absent in older files).
    #[serde(default, serialize_with = "write_optional_float")]
    pub mean_decisions: Option<f64>,
    /// Mean ticks per episode of the batch (absent in older files).
    #[serde(default, serialize_with = "write_optional_float")]
    pub mean_ticks: Option<f64>,
}

/// One row of `eval.csv`: one final policy evaluated on fresh episodes in one mode.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalRow {
    /// The method.
    pub method: String,
    /// Seed index.
    pub seed: u64,
    /// How the policy decided.
    pub mode: EvalMode,
    /// Mean return over the evaluation episodes.
    #[serde(serialize_with = "write_float")]
    pub mean_return: f64,
    /// Sample standard deviation of the returns (may be empty in hand-made files).
    #[serde(serialize_with = "write_optional_float")]
    pub std_return: Option<f64>,
    /// Episodes evaluated (may be empty in hand-made files).
    #[serde(deserialize_with = "read_optional_count")]
    pub episodes: Option<u64>,
    /// Mean decisions per episode (absent in older files).
    #[serde(default, serialize_with = "write_optional_float")]
    pub mean_decisions: Option<f64>,
    /// Sample standard deviation of the decisions per episode (absent in older files).
    #[serde(default, serialize_with = "write_optional_float")]
    pub std_decisions: Option<f64>,
    /// Mean ticks per episode (absent in older files).
    #[serde(default, serialize_with = "write_optional_float")]
    pub mean_ticks: Option<f64>,
}

/// One row of `policy.csv` (1-D tasks): a learned policy at one state of the grid.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PolicyRow {
    /// The method.
    pub method: String,
    /// Seed index.
    pub seed: u64,
    /// The state.
    #[serde(serialize_with = "write_float")]
    pub state: f64,
    /// P(a = 1 | s); empty for continuous actions (and policies of one action).
    #[serde(serialize_with = "write_optional_float")]
    pub p_action1: Option<f64>,
    /// Mean duration before rounding, at the greedy action for pi_tau(tau | s, a) (may be
    /// empty in hand-made files).
    #[serde(serialize_with = "write_optional_float")]
    pub duration_mean: Option<f64>,
    /// Standard deviation of the sampled duration before rounding (may be empty in
    /// hand-made files).
    #[serde(serialize_with = "write_optional_float")]
    pub duration_std: Option<f64>,
}

/// One row of `tradeoff.csv` (`stps tradeoff`): one seed of one method at one decision
/// cost, on the task's scale.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TradeoffRow {
    /// The method.
    pub method: String,
    /// The price of one decision the method was trained under.
    #[serde(serialize_with = "write_float")]
    pub cost: f64,
    /// Seed index.
    pub seed: u64,
    /// Mean decisions per episode of the greedy evaluation.
    #[serde(serialize_with = "write_float")]
    pub mean_decisions: f64,
    /// Mean return of the greedy evaluation with the cost added back,
    /// `mean_return + cost * mean_decisions`.
    #[serde(serialize_with = "write_float")]
    pub task_return: f64,
}

/// `rows` as the bytes of a CSV file (header first, even without rows); `path` is the file
/// they are for, named in errors.
pub fn csv_bytes<T: Serialize + Default>(
    path: &Path,
    rows: impl IntoIterator<Item = T>,
) -> Result<Vec<u8>, FormatError> {
    let err = |source: csv::Error| FormatError::CsvWrite {
        path: path.to_path_buf(),
        source,
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    let mut any = false;
    for row in rows {
        w.serialize(row).map_err(err)?;
        any = true;
    }
    let mut bytes = w
        .into_inner()
        .map_err(|e| err(csv::Error::from(e.into_error())))?;
    if !any {
        // The header alone: serde names the columns only for a value, so write a default
        // row and keep its first line.
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(T::default()).map_err(err)?;
        let full = w
            .into_inner()
            .map_err(|e| err(csv::Error::from(e.into_error())))?;
        let end = full
            .iter()
            .position(|&b| b == b'\n')
            .map_or(full.len(), |i| i + 1);
        bytes = full[..end].to_vec();
    }
    Ok(bytes)
}

/// Parse CSV `bytes` (the contents of `path`, named in errors) into rows of `T`.
pub fn parse_csv<T: DeserializeOwned>(path: &Path, bytes: &[u8]) -> Result<Vec<T>, FormatError> {
    csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(bytes)
        .deserialize()
        .collect::<Result<Vec<T>, _>>()
        .map_err(|source| FormatError::CsvRead {
            path: path.to_path_buf(),
            source,
        })
}

/// Read the CSV file `path` into rows of `T`; `None` when the file does not exist.
pub fn read_csv<T: DeserializeOwned>(path: &Path) -> Result<Option<Vec<T>>, FormatError> {
    match crate::json::read_bytes(path)? {
        Some(bytes) => parse_csv(path, &bytes).map(Some),
        None => Ok(None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_read_back_bit_identically() {
        let awkward = [
            0.1 + 0.2,
            -1e-300,
            f64::MIN_POSITIVE,
            5e-324,
            1.7976931348623157e308,
            123456789.12345679,
            -0.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let rows: Vec<CurveRow> = awkward
            .iter()
            .enumerate()
            .map(|(i, &v)| CurveRow {
                method: "m".into(),
                seed: i as u64,
                iteration: 0,
                episodes: 10,
                mean_return: v,
                mean_decisions: Some(-v),
                mean_ticks: None,
            })
            .collect();
        let path = Path::new("curves.csv");
        let bytes = csv_bytes(path, rows.clone()).unwrap();
        let back: Vec<CurveRow> = parse_csv(path, &bytes).unwrap();
        for (a, b) in rows.iter().zip(&back) {
            assert_eq!(a.mean_return.to_bits(), b.mean_return.to_bits());
            assert_eq!(
                a.mean_decisions.map(f64::to_bits),
                b.mean_decisions.map(f64::to_bits)
            );
            assert_eq!(b.mean_ticks, None);
        }
        let nan: Vec<EvalRow> = parse_csv(
            path,
            &csv_bytes(
                path,
                [EvalRow {
                    mean_return: f64::NAN,
                    ..EvalRow::default()
                }],
            )
            .unwrap(),
        )
        .unwrap();
        assert!(nan[0].mean_return.is_nan());
    }

    #[test]
    fn the_header_is_the_fields_and_is_written_without_rows() {
        let path = Path::new("eval.csv");
        let empty = csv_bytes::<EvalRow>(path, []).unwrap();
        assert_eq!(
            String::from_utf8(empty).unwrap(),
            "method,seed,mode,mean_return,std_return,episodes,mean_decisions,std_decisions,mean_ticks\n"
        );
        let one = csv_bytes(
            path,
            [EvalRow {
                method: "gpstps".into(),
                seed: 2,
                mode: EvalMode::Stochastic,
                mean_return: 60.0,
                std_return: Some(0.5),
                episodes: Some(100),
                mean_decisions: Some(12.25),
                std_decisions: None,
                mean_ticks: Some(60.0),
            }],
        )
        .unwrap();
        let text = String::from_utf8(one).unwrap();
        assert_eq!(
            text.lines().nth(1),
            Some("gpstps,2,stochastic,60,0.5,100,12.25,,60")
        );
    }

    #[test]
    fn hand_made_files_read_leniently() {
        let path = Path::new("curves.csv");
        let rows: Vec<CurveRow> = parse_csv(
            path,
            b"method, seed,iteration,episodes,mean_return,extra\n a ,0,1,10.0,-1e-2,x\n",
        )
        .unwrap();
        assert_eq!(
            rows,
            vec![CurveRow {
                method: "a".into(),
                seed: 0,
                iteration: 1,
                episodes: 10,
                mean_return: -0.01,
                mean_decisions: None,
                mean_ticks: None,
            }]
        );
        let err = parse_csv::<CurveRow>(
            path,
            b"method,seed,iteration,episodes,mean_return\na,0,0,1.5,1\n",
        )
        .unwrap_err();
        assert!(err.to_string().contains("curves.csv"), "{err}");
        assert!(err.to_string().contains("count"), "{err}");
        let err =
            parse_csv::<PolicyRow>(Path::new("policy.csv"), b"method,seed,p_action1\na,0,0.5\n")
                .unwrap_err();
        assert!(err.to_string().contains("state"), "{err}");
    }
}
