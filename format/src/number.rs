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
//! either way.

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
    use super::parse_count;

    #[test]
    fn counts() {
        assert_eq!(parse_count("10"), Ok(10));
        assert_eq!(parse_count(" 10.0 "), Ok(10));
        assert_eq!(parse_count("18446744073709551615"), Ok(u64::MAX));
        for bad in ["-1", "1.5", "NaN", "inf", "ten", ""] {
            assert!(parse_count(bad).is_err(), "{bad}");
        }
    }
}
