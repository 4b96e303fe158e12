//! The figures' common style: the shipped font, the colours, tick labels and titles, shared
//! by the line figures ([`crate::plot`]), the policy heatmaps and the figure writer.

use crate::data::Results;
use crate::error::AnalysisError;
use crate::options::FigureOptions;
use plotters::style::{register_font, FontStyle, RGBColor};
use std::sync::OnceLock;

/// The shipped font (DejaVu Sans, see `assets/DejaVuSans-LICENSE.txt`), registered with
/// plotters as `sans-serif` so that text renders without any system font library.
const FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
/// The font family name every text of the figures uses.
pub(crate) const FONT: &str = "sans-serif";

static FONT_REGISTERED: OnceLock<bool> = OnceLock::new();

/// Register the shipped font with plotters (once per process).
pub fn ensure_font() -> Result<(), AnalysisError> {
    let ok =
        *FONT_REGISTERED.get_or_init(|| register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok());
    if ok {
        Ok(())
    } else {
        Err(AnalysisError::Font)
    }
}

/// Matplotlib's `tab10`: ten distinct colours.
pub const TAB10: [RGBColor; 10] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x7f, 0x7f, 0x7f),
    RGBColor(0xbc, 0xbd, 0x22),
    RGBColor(0x17, 0xbe, 0xcf),
];

/// The index of `tab:red` in [`TAB10`].
pub const TAB10_RED: usize = 3;

/// The `i`-th of ten distinct colours (matplotlib's `tab10`), cycling after ten.
pub fn palette(i: usize) -> RGBColor {
    TAB10[i % TAB10.len()]
}

/// An axis tick label: integers without decimals, others with at most 3 decimals and no
/// trailing zeros (`100`, `0.25`, `-1.5`).
pub fn format_tick(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if (v - v.round()).abs() <= 1e-9 * v.abs().max(1.0) {
        let r = v.round();
        return if r == 0.0 {
            "0".into()
        } else {
            format!("{r:.0}")
        };
    }
    let digits = if v.abs() >= 0.01 { 3 } else { 6 };
    let s = format!("{v:.digits$}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// The prefix of every figure title: the configured one, else the results' name.
pub(crate) fn title_prefix(results: &Results, opts: &FigureOptions) -> String {
    opts.title_prefix
        .clone()
        .unwrap_or_else(|| results.name.clone())
}

/// `prefix — rest`, or `rest` alone without a prefix.
pub(crate) fn titled(prefix: &str, rest: &str) -> String {
    if prefix.is_empty() {
        rest.to_string()
    } else {
        format!("{prefix} — {rest}")
    }
}
