//! The CSV files of a results folder, one row type each: the header is the fields' names
//! in order, so each column is named once. [`csv_bytes`] writes rows (with
//! `csv::Writer::serialize`), [`read_csv`] reads them back.
//!
//! Reading is lenient where hand-made and older files differ from what `stps` writes: cells
//! are trimmed, extra columns are ignored, the columns marked so may be absent (older files
//! have no decisions or ticks) and optional cells may be empty. Floats are written so that
//! they read back bit-identically (see the `number` module). It is strict about the numbers
//! themselves: a NaN or an infinity is refused, naming the file, row and column
//! ([`ResultsRow`]).

use crate::error::FormatError;
use crate::number::{
    read_count, read_floats, read_optional_count, write_float, write_floats, write_optional_float,
};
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

/// How the two inputs of a policy slice were chosen (`policy-slice.csv`'s `chosen_by`): the
/// two that matter most to the learned policies, by the first of these that applies.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum SliceChoice {
    /// The shortest lengthscales of the learned action policy, each relative to its input's
    /// spread over the visited states (so that units do not decide).
    #[default]
    ActionLengthscales,
    /// The same of the learned duration policy (its state inputs), when the action policy
    /// has no lengthscales.
    DurationLengthscales,
    /// The largest spread over the visited states, when neither policy has lengthscales.
    VisitedSpread,
}

impl SliceChoice {
    /// The name written in `policy-slice.csv`.
    pub fn as_str(self) -> &'static str {
        match self {
            SliceChoice::ActionLengthscales => "action_lengthscales",
            SliceChoice::DurationLengthscales => "duration_lengthscales",
            SliceChoice::VisitedSpread => "visited_spread",
        }
    }
}

/// One row of `policy-slice.csv` (tasks whose observation has two inputs or more): a learned
/// policy at one point of a grid over two inputs, every other input held at its median over
/// the states the run's final greedy evaluation decided at.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PolicySliceRow {
    /// The method.
    pub method: String,
    /// Seed index.
    pub seed: u64,
    /// The input varied along the slice's x axis (its index in the observation): the one
    /// that matters most.
    pub input_x: u64,
    /// The input varied along the y axis: the one that matters second most.
    pub input_y: u64,
    /// The value of input `input_x`.
    #[serde(serialize_with = "write_float")]
    pub x: f64,
    /// The value of input `input_y`.
    #[serde(serialize_with = "write_float")]
    pub y: f64,
    /// The greedy action: its index for discrete actions, its value (one number per
    /// dimension, `;`-separated) for continuous ones.
    #[serde(serialize_with = "write_floats", deserialize_with = "read_floats")]
    pub action: Vec<f64>,
    /// The probability of that action; empty for continuous actions.
    #[serde(serialize_with = "write_optional_float")]
    pub p_action: Option<f64>,
    /// Mean duration before rounding, at the greedy action for pi_tau(tau | s, a).
    #[serde(serialize_with = "write_float")]
    pub duration_mean: f64,
    /// Standard deviation of the sampled duration before rounding.
    #[serde(serialize_with = "write_float")]
    pub duration_std: f64,
    /// How `input_x` and `input_y` were chosen.
    pub chosen_by: SliceChoice,
    /// The median of every input over the visited states (`;`-separated, one per input,
    /// `input_x` and `input_y` included): the slice holds every other input at its median.
    #[serde(serialize_with = "write_floats", deserialize_with = "read_floats")]
    pub medians: Vec<f64>,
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

/// A row of a results CSV file, as [`read_csv`] and [`parse_csv`] read it.
///
/// Results are finite numbers: a row holding a NaN or an infinity is refused, naming the
/// file, the row and the column, so that a damaged or hand-edited file never shows up as a
/// number in a figure or a report.
pub trait ResultsRow: DeserializeOwned {
    /// The first column holding a number that is not finite, with that number.
    fn non_finite(&self) -> Option<(&'static str, f64)>;
}

/// The first of `cells` (a column's name and the numbers of its cell) holding a number that
/// is not finite.
fn first_non_finite<const N: usize>(
    cells: [(&'static str, &[f64]); N],
) -> Option<(&'static str, f64)> {
    cells
        .into_iter()
        .find_map(|(column, values)| values.iter().find(|v| !v.is_finite()).map(|&v| (column, v)))
}

impl ResultsRow for CurveRow {
    fn non_finite(&self) -> Option<(&'static str, f64)> {
        first_non_finite([
            ("mean_return", std::slice::from_ref(&self.mean_return)),
            ("mean_decisions", self.mean_decisions.as_slice()),
            ("mean_ticks", self.mean_ticks.as_slice()),
        ])
    }
}

impl ResultsRow for EvalRow {
    fn non_finite(&self) -> Option<(&'static str, f64)> {
        first_non_finite([
            ("mean_return", std::slice::from_ref(&self.mean_return)),
            ("std_return", self.std_return.as_slice()),
            ("mean_decisions", self.mean_decisions.as_slice()),
            ("std_decisions", self.std_decisions.as_slice()),
            ("mean_ticks", self.mean_ticks.as_slice()),
        ])
    }
}

impl ResultsRow for PolicyRow {
    fn non_finite(&self) -> Option<(&'static str, f64)> {
        first_non_finite([
            ("state", std::slice::from_ref(&self.state)),
            ("p_action1", self.p_action1.as_slice()),
            ("duration_mean", self.duration_mean.as_slice()),
            ("duration_std", self.duration_std.as_slice()),
        ])
    }
}

impl ResultsRow for PolicySliceRow {
    fn non_finite(&self) -> Option<(&'static str, f64)> {
        first_non_finite([
            ("x", std::slice::from_ref(&self.x)),
            ("y", std::slice::from_ref(&self.y)),
            ("action", self.action.as_slice()),
            ("p_action", self.p_action.as_slice()),
            ("duration_mean", std::slice::from_ref(&self.duration_mean)),
            ("duration_std", std::slice::from_ref(&self.duration_std)),
            ("medians", self.medians.as_slice()),
        ])
    }
}

impl ResultsRow for TradeoffRow {
    fn non_finite(&self) -> Option<(&'static str, f64)> {
        first_non_finite([
            ("cost", std::slice::from_ref(&self.cost)),
            ("mean_decisions", std::slice::from_ref(&self.mean_decisions)),
            ("task_return", std::slice::from_ref(&self.task_return)),
        ])
    }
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

/// Parse CSV `bytes` (the contents of `path`, named in errors) into rows of `T`; a number
/// that is not finite is an error naming its row and column ([`ResultsRow`]).
pub fn parse_csv<T: ResultsRow>(path: &Path, bytes: &[u8]) -> Result<Vec<T>, FormatError> {
    let malformed = |source| FormatError::CsvRead {
        path: path.to_path_buf(),
        source,
    };
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(bytes);
    let headers = reader.headers().map_err(malformed)?.clone();
    let mut rows = Vec::new();
    let mut record = csv::StringRecord::new();
    while reader.read_record(&mut record).map_err(malformed)? {
        let row: T = record.deserialize(Some(&headers)).map_err(malformed)?;
        if let Some((column, value)) = row.non_finite() {
            return Err(FormatError::NonFinite {
                path: path.to_path_buf(),
                row: rows.len() as u64 + 1,
                line: record.position().map(csv::Position::line),
                column,
                value,
            });
        }
        rows.push(row);
    }
    Ok(rows)
}

/// Read the CSV file `path` into rows of `T`; `None` when the file does not exist.
pub fn read_csv<T: ResultsRow>(path: &Path) -> Result<Option<Vec<T>>, FormatError> {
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
    }

    #[test]
    fn numbers_that_are_not_finite_are_refused_by_row_and_column() {
        let path = Path::new("results/eval.csv");
        let good = EvalRow {
            method: "m".into(),
            mean_return: 1.0,
            ..EvalRow::default()
        };
        for (bad, column) in [
            (
                EvalRow {
                    mean_return: f64::NAN,
                    ..good.clone()
                },
                "mean_return",
            ),
            (
                EvalRow {
                    std_decisions: Some(f64::NEG_INFINITY),
                    ..good.clone()
                },
                "std_decisions",
            ),
        ] {
            let bytes = csv_bytes(path, [good.clone(), good.clone(), bad]).unwrap();
            let text = String::from_utf8(bytes.clone()).unwrap();
            assert!(text.contains("NaN") || text.contains("-inf"), "{text}");
            let err = parse_csv::<EvalRow>(path, &bytes).unwrap_err();
            match &err {
                FormatError::NonFinite {
                    row,
                    line,
                    column: c,
                    ..
                } => assert_eq!((*row, *line, *c), (3, Some(4), column)),
                other => panic!("{other}"),
            }
            let message = err.to_string();
            for needle in ["results/eval.csv", "row 3", "line 4", column] {
                assert!(message.contains(needle), "{message} lacks {needle}");
            }
        }
        // A hand-made `inf` in a list cell of the slice file.
        let err = parse_csv::<PolicySliceRow>(
            Path::new("policy-slice.csv"),
            b"method,seed,input_x,input_y,x,y,action,p_action,duration_mean,duration_std,chosen_by,medians\n\
              g,0,1,0,0.5,1,1,0.9,2,0.3,action_lengthscales,0;inf;1\n",
        )
        .unwrap_err();
        assert!(err.to_string().contains("`medians` is inf"), "{err}");
    }

    #[test]
    fn slice_rows_round_trip_with_their_lists() {
        let path = Path::new("policy-slice.csv");
        let rows = vec![
            PolicySliceRow {
                method: "gpstps".into(),
                seed: 1,
                input_x: 2,
                input_y: 0,
                x: -0.25,
                y: 0.1 + 0.2,
                action: vec![1.0],
                p_action: Some(0.75),
                duration_mean: 2.5,
                duration_std: 0.5,
                chosen_by: SliceChoice::DurationLengthscales,
                medians: vec![0.125, -3.0, 1e-7],
            },
            PolicySliceRow {
                action: vec![-0.5, 2.0],
                p_action: None,
                chosen_by: SliceChoice::VisitedSpread,
                ..PolicySliceRow::default()
            },
        ];
        let bytes = csv_bytes(path, rows.clone()).unwrap();
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert_eq!(
            text.lines().nth(1),
            Some(
                "gpstps,1,2,0,-0.25,0.30000000000000004,1,0.75,2.5,0.5,duration_lengthscales,\
                 0.125;-3;0.0000001"
            )
        );
        assert!(text.lines().nth(2).unwrap().contains(",-0.5;2,,"), "{text}");
        assert_eq!(parse_csv::<PolicySliceRow>(path, &bytes).unwrap(), rows);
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
