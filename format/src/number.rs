//! How numbers are written and read in the CSV files.
//!
//! Floats are written in Rust's `Display` form, the shortest decimal that reads back to the
//! same bits, without an exponent (`60`, `0.1`, `0.30000000000000004`, `NaN`, `inf`). It is
//! deterministic, so the files of a resumed or merged folder are byte-identical to an
//! uninterrupted run's. The csv crate's own float form (ryu's) also round-trips but writes
//! `60.0` and `1e-7`: using `Display` keeps the files byte-identical to those of manifest
//! format 1.
//!
//! Counts are read leniently (`10` and `10.0` both give 10), as hand-made files write them
//! either way. A list of floats in one cell (an action vector, an observation) is written as
//! their `Display` forms joined by `;` (`0.5;-1`), so that the cell needs no quoting.

use serde::de::Error as _;
use serde::{Deserialize, Deserializer, Serializer};

/// Write a float in its `Display` form.
pub(crate) fn write_float<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    s.collect_str(v)
}

/// Write an optional float in its `Display` form, `None` as an empty cell.
pub(crate) fn write_optional_float<S: Serializer>(
    v: &Option<f64>,
    s: S,
) -> Result<S::Ok, S::Error> {
    match v {
        Some(v) => s.collect_str(v),
        None => s.serialize_none(),
    }
}

/// Separates the numbers of a list in one cell.
const LIST_SEPARATOR: char = ';';

/// Write a list of floats as their `Display` forms joined by `;` (an empty list as an empty
/// cell).
pub(crate) fn write_floats<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
    let cell: Vec<String> = v.iter().map(f64::to_string).collect();
    s.collect_str(&cell.join(&LIST_SEPARATOR.to_string()))
}

/// Read a list of floats joined by `;` (an empty cell is the empty list).
pub(crate) fn read_floats<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    let text = String::deserialize(d)?;
    parse_floats(&text).map_err(D::Error::custom)
}

fn parse_floats(text: &str) -> Result<Vec<f64>, String> {
    let text = text.trim();
    if text.is_empty() {
        return Ok(Vec::new());
    }
    text.split(LIST_SEPARATOR)
        .map(|part| {
            let part = part.trim();
            part.parse::<f64>().map_err(|_| {
                format!(
                    "expected numbers separated by `{LIST_SEPARATOR}`, got `{part}` in `{text}`"
                )
            })
        })
        .collect()
}

/// Read a count written as `10` or `10.0`.
pub(crate) fn read_count<'de, D: Deserializer<'de>>(d: D) -> Result<u64, D::Error> {
    let text = String::deserialize(d)?;
    parse_count(&text).map_err(D::Error::custom)
}

/// Read an optional count (an empty cell is `None`).
pub(crate) fn read_optional_count<'de, D: Deserializer<'de>>(
    d: D,
) -> Result<Option<u64>, D::Error> {
    let text = Option::<String>::deserialize(d)?;
    match text.as_deref().map(str::trim) {
        None | Some("") => Ok(None),
        Some(t) => parse_count(t).map(Some).map_err(D::Error::custom),
    }
}

fn parse_count(text: &str) -> Result<u64, String> {
    let text = text.trim();
    if let Ok(n) = text.parse::<u64>() {
        return Ok(n);
    }
    // 2^53: every whole number up to it is exact in an f64.
    const EXACT: f64 = 9_007_199_254_740_992.0;
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v >= 0.0 && v.fract() == 0.0 && v <= EXACT => Ok(v as u64),
        _ => Err(format!(
            "expected a count (a whole number >= 0), got `{text}`"
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::{parse_count, parse_floats};

    #[test]
    fn counts() {
        assert_eq!(parse_count("10"), Ok(10));
        assert_eq!(parse_count(" 10.0 "), Ok(10));
        assert_eq!(parse_count("18446744073709551615"), Ok(u64::MAX));
        for bad in ["-1", "1.5", "NaN", "inf", "ten", ""] {
            assert!(parse_count(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn lists() {
        assert_eq!(parse_floats(""), Ok(vec![]));
        assert_eq!(parse_floats(" 1 "), Ok(vec![1.0]));
        assert_eq!(parse_floats("0.5;-1e-3; 2"), Ok(vec![0.5, -0.001, 2.0]));
        for bad in ["1;;2", "1;x", ";"] {
            assert!(parse_floats(bad).is_err(), "{bad}");
        }
    }
}
