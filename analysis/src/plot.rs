//! Figures: learning curves (return and decisions per episode) per method group, the
//! reference method's action and duration policies. Every figure is written as PNG and SVG.
//! Methods with failed runs say so in the legend, so that a missing line is never silent.

use crate::data::{load_results, CurveRow, Results};
use crate::error::AnalysisError;
use crate::options::{FigureOptions, MethodGrouping};
use crate::output::{write_figure, Drawable};
use crate::stats::mean_std;
pub use crate::style::{ensure_font, format_tick, palette};
use crate::style::{title_prefix, titled, FONT, TAB10, TAB10_RED};
use crate::task::ResolvedTask;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Colour of the reference method (matplotlib's tab:red).
const REFERENCE_COLOR: RGBColor = TAB10[TAB10_RED];

/// The `i`-th of the other nine colours of [`TAB10`], in its order without red, cycling.
fn other_color(i: usize) -> RGBColor {
    let k = i % (TAB10.len() - 1);
    TAB10[if k < TAB10_RED { k } else { k + 1 }]
}
/// Opacity of the ±1 std bands.
const BAND_ALPHA: f64 = 0.18;

/// One line of a figure, optionally with a shaded band.
#[derive(Clone, Debug)]
pub(crate) struct Line {
    /// Legend label (`None`: not in the legend).
    pub(crate) label: Option<String>,
    pub(crate) color: RGBColor,
    pub(crate) width: u32,
    /// `(x, y)`, sorted by x.
    pub(crate) points: Vec<(f64, f64)>,
    /// `(x, low, high)` of the band, sorted by x; empty for none.
    pub(crate) band: Vec<(f64, f64, f64)>,
    /// Drawn after the other lines (the legend keeps the list order).
    pub(crate) on_top: bool,
}

impl Line {
    /// Whether the band has some width somewhere (a single seed gives none).
    fn has_visible_band(&self) -> bool {
        self.band.len() >= 2 && self.band.iter().any(|b| b.2 - b.1 > 0.0)
    }
}

/// A figure to draw: lines and bands in one chart, with a legend strip on the right.
#[derive(Clone, Debug)]
pub(crate) struct Figure {
    pub(crate) title: String,
    pub(crate) x_label: String,
    pub(crate) y_label: String,
    /// Drawn in order (bands of all lines first, then the lines).
    pub(crate) lines: Vec<Line>,
    /// Extra legend entries drawn as a shaded box: `(label, colour)`.
    pub(crate) band_notes: Vec<(String, RGBColor)>,
    /// Legend entries without a sample, such as methods whose every run failed.
    pub(crate) notes: Vec<String>,
    /// Text drawn beside points of the chart.
    pub(crate) annotations: Vec<Annotation>,
    /// Fixed y range, else the data's range padded by 5 %.
    pub(crate) y_range: Option<(f64, f64)>,
}

/// A text drawn beside a point of a chart (to its upper right).
#[derive(Clone, Debug)]
pub(crate) struct Annotation {
    /// The point, in data coordinates.
    pub(crate) at: (f64, f64),
    pub(crate) text: String,
    pub(crate) color: RGBColor,
}

fn padded(lo: f64, hi: f64, pad: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= f64::EPSILON * hi.abs().max(1.0) {
        let d = if lo.abs() > 0.0 { lo.abs() * 0.1 } else { 1.0 };
        return (lo - d, hi + d);
    }
    (lo - pad * span, hi + pad * span)
}

impl Figure {
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let xs = self.lines.iter().flat_map(|l| {
            l.points
                .iter()
                .map(|p| p.0)
                .chain(l.band.iter().map(|b| b.0))
        });
        let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
        for x in xs.filter(|x| x.is_finite()) {
            x0 = x0.min(x);
            x1 = x1.max(x);
        }
        let ys = self.lines.iter().flat_map(|l| {
            l.points
                .iter()
                .map(|p| p.1)
                .chain(l.band.iter().flat_map(|b| [b.1, b.2]))
        });
        let (mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY);
        for y in ys.filter(|y| y.is_finite()) {
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        let x = padded(x0, x1, 0.0);
        let y = self.y_range.unwrap_or_else(|| padded(y0, y1, 0.05));
        (x, y)
    }

    /// Write `<base>.png` and `<base>.svg`, atomically.
    pub(crate) fn write(
        &self,
        base: &Path,
        width: u32,
        height: u32,
    ) -> Result<Vec<PathBuf>, AnalysisError> {
        write_figure(self, base, width, height)
    }
}

impl Drawable for Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let (w, _) = root.dim_in_pixel();
        let area = root.titled(&self.title, (FONT, 26)).map_err(e)?;

        // Legend strip on the right, as wide as its longest label.
        let legend_font: TextStyle = (FONT, 16).into_font().color(&BLACK);
        let mut labels: Vec<&str> = self
            .lines
            .iter()
            .filter_map(|l| l.label.as_deref())
            .collect();
        labels.extend(self.band_notes.iter().map(|(l, _)| l.as_str()));
        labels.extend(self.notes.iter().map(String::as_str));
        let mut text_w = 0;
        for l in &labels {
            let (tw, _) = area.estimate_text_size(l, &legend_font).map_err(e)?;
            text_w = text_w.max(tw);
        }
        let legend_w = (text_w + 42 + 36).clamp(120, w / 3);
        let (plot, legend) = area.split_horizontally(w - legend_w);

        let ((x0, x1), (y0, y1)) = self.ranges();
        let mut chart = ChartBuilder::on(&plot)
            .margin_top(12)
            .margin_left(12)
            .margin_right(20)
            .margin_bottom(8)
            .x_label_area_size(54)
            .y_label_area_size(76)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(self.x_label.as_str())
            .y_desc(self.y_label.as_str())
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 18))
            .bold_line_style(RGBColor(215, 215, 215))
            .light_line_style(RGBColor(240, 240, 240))
            .x_labels(10)
            .y_labels(8)
            .x_label_formatter(&|v| format_tick(*v))
            .y_label_formatter(&|v| format_tick(*v))
            .draw()
            .map_err(e)?;

        let ordered: Vec<&Line> = self
            .lines
            .iter()
            .filter(|l| !l.on_top)
            .chain(self.lines.iter().filter(|l| l.on_top))
            .collect();
        for line in ordered.iter().filter(|l| l.band.len() >= 2) {
            let mut poly: Vec<(f64, f64)> = line.band.iter().map(|b| (b.0, b.2)).collect();
            poly.extend(line.band.iter().rev().map(|b| (b.0, b.1)));
            chart
                .draw_series(std::iter::once(Polygon::new(
                    poly,
                    line.color.mix(BAND_ALPHA).filled(),
                )))
                .map_err(e)?;
        }
        for line in &ordered {
            let style = line.color.stroke_width(line.width);
            if line.points.len() == 1 {
                chart
                    .draw_series(std::iter::once(Circle::new(
                        line.points[0],
                        3,
                        style.filled(),
                    )))
                    .map_err(e)?;
            } else {
                chart
                    .draw_series(LineSeries::new(line.points.iter().copied(), style))
                    .map_err(e)?;
            }
        }

        let label_font = (FONT, 14).into_font();
        for a in &self.annotations {
            let style = label_font
                .color(&a.color)
                .pos(Pos::new(HPos::Left, VPos::Bottom));
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at(a.at) + Text::new(a.text.clone(), (5, -4), style),
                ))
                .map_err(e)?;
        }

        // The legend: a sample (line, and shaded box for lines with a band) and the label;
        // notes (next to the lines, as they are about methods) get no sample.
        let entries: Vec<(&str, RGBColor, u32, bool, bool)> = self
            .lines
            .iter()
            .filter_map(|l| {
                l.label
                    .as_deref()
                    .map(|t| (t, l.color, l.width, true, l.has_visible_band()))
            })
            .chain(
                self.notes
                    .iter()
                    .map(|t| (t.as_str(), BLACK, 1, false, false)),
            )
            .chain(
                self.band_notes
                    .iter()
                    .filter(|_| self.lines.iter().any(Line::has_visible_band))
                    .map(|(t, c)| (t.as_str(), *c, 1, false, true)),
            )
            .collect();
        let (_, lh) = legend.dim_in_pixel();
        let step = if entries.is_empty() {
            24
        } else {
            ((lh.saturating_sub(40)) / entries.len() as u32).clamp(12, 26) as i32
        };
        let x = 6;
        for (i, (text, color, width, has_line, has_band)) in entries.into_iter().enumerate() {
            let y = 24 + step * i as i32;
            if has_band {
                legend
                    .draw(&Rectangle::new(
                        [(x, y - 7), (x + 34, y + 7)],
                        color.mix(BAND_ALPHA).filled(),
                    ))
                    .map_err(e)?;
            }
            if has_line {
                legend
                    .draw(&PathElement::new(
                        vec![(x, y), (x + 34, y)],
                        color.stroke_width(width),
                    ))
                    .map_err(e)?;
            }
            legend
                .draw(&Text::new(
                    text.to_string(),
                    (x + 42, y),
                    legend_font.pos(Pos::new(HPos::Left, VPos::Center)),
                ))
                .map_err(e)?;
        }
        root.present().map_err(e)?;
        Ok(())
    }
}

/// Mean over seeds (and std over seeds) of a per-seed series keyed by an ordered key:
/// `(mean x, mean y, std y, number of seeds)` per key.
fn aggregate<K: Ord>(values: impl Iterator<Item = (K, f64, f64)>) -> Vec<(f64, f64, f64, usize)> {
    let mut by_key: BTreeMap<K, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    for (k, x, y) in values.filter(|(_, x, y)| x.is_finite() && y.is_finite()) {
        let e = by_key.entry(k).or_default();
        e.0.push(x);
        e.1.push(y);
    }
    by_key
        .into_values()
        .map(|(xs, ys)| {
            let (my, sy) = mean_std(&ys);
            (mean_std(&xs).0, my, sy, ys.len())
        })
        .collect()
}

/// A state as an ordered key (states are tabulated on a grid; equal floats group).
struct StateKey(f64);
impl PartialEq for StateKey {
    fn eq(&self, other: &Self) -> bool {
        self.0.total_cmp(&other.0).is_eq()
    }
}
impl Eq for StateKey {}
impl PartialOrd for StateKey {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for StateKey {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

fn mean_band_line(
    label: Option<String>,
    color: RGBColor,
    width: u32,
    agg: &[(f64, f64, f64, usize)],
) -> Line {
    Line {
        label,
        color,
        width,
        points: agg.iter().map(|a| (a.0, a.1)).collect(),
        band: agg.iter().map(|a| (a.0, a.1 - a.2, a.1 + a.2)).collect(),
        on_top: false,
    }
}

/// What a learning-curve figure plots against the episodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum CurveMetric {
    /// The batch's mean return.
    Return,
    /// The batch's mean decisions per episode.
    Decisions,
}

impl CurveMetric {
    fn value(self, r: &CurveRow) -> Option<f64> {
        match self {
            CurveMetric::Return => Some(r.mean_return),
            CurveMetric::Decisions => r.mean_decisions,
        }
    }

    /// File-name prefix of its figures.
    fn prefix(self) -> &'static str {
        match self {
            CurveMetric::Return => "curves",
            CurveMetric::Decisions => "decisions",
        }
    }
}

/// Legend label of a method with a curve over `seeds` seeds, saying how many runs failed.
fn curve_label(results: &Results, method: &str, seeds: usize) -> String {
    let counts = results.run_counts(method);
    if counts.failed == 0 {
        return format!("{method} (n={seeds})");
    }
    let total = counts.succeeded.unwrap_or(seeds) + counts.failed;
    format!(
        "{method} (n={seeds}; {} of {total} runs failed)",
        counts.failed
    )
}

/// Legend note of a method without a curve whose runs all failed (`None` otherwise).
fn failed_note(results: &Results, method: &str) -> Option<String> {
    let counts = results.run_counts(method);
    counts.all_failed(0).then(|| {
        let runs = if counts.failed == 1 { "run" } else { "runs" };
        format!("{method}: failed (all {} {runs})", counts.failed)
    })
}

/// Learning-curve line of `method`: mean over seeds of the metric per iteration, x = mean
/// episodes at that iteration, band = ±1 std over seeds.
fn curve_line(
    results: &Results,
    method: &str,
    metric: CurveMetric,
    color: RGBColor,
    width: u32,
) -> Option<Line> {
    let rows = results.curves.as_deref()?;
    let agg = aggregate(
        rows.iter()
            .filter(|r| r.method == method)
            .filter_map(|r| metric.value(r).map(|v| (r.iteration, r.episodes as f64, v))),
    );
    if agg.is_empty() {
        return None;
    }
    let seeds = agg.iter().map(|a| a.3).max().unwrap_or(0);
    Some(mean_band_line(
        Some(curve_label(results, method, seeds)),
        color,
        width,
        &agg,
    ))
}

/// One learning-curve figure of `metric`: `methods` and the reference (if it has a curve),
/// with a legend note for each of them whose runs all failed. `None` when none of `methods`
/// has a curve or a note (or, for an empty `methods`, the reference has neither), and for
/// decisions also when no line has data (older files have no decisions).
fn curves_figure(
    results: &Results,
    opts: &FigureOptions,
    metric: CurveMetric,
    what: &str,
    methods: &[String],
) -> Option<Figure> {
    let mut others = Vec::new();
    let mut notes = Vec::new();
    for (i, m) in methods.iter().enumerate() {
        let color = other_color(i);
        match curve_line(results, m, metric, color, 2) {
            Some(l) => others.push(l),
            None => notes.extend(failed_note(results, m)),
        }
    }
    if others.is_empty() && notes.is_empty() && !methods.is_empty() {
        return None;
    }
    let reference =
        curve_line(results, &opts.reference, metric, REFERENCE_COLOR, 3).map(|mut l| {
            l.on_top = true;
            l
        });
    if reference.is_none() && results.methods.contains(&opts.reference) {
        if let Some(n) = failed_note(results, &opts.reference) {
            notes.insert(0, n);
        }
    }
    let has_reference = reference.is_some();
    let n_others = others.len() + notes.len();
    let mut lines: Vec<Line> = reference.into_iter().collect();
    lines.extend(others);
    if lines.is_empty() && (notes.is_empty() || metric == CurveMetric::Decisions) {
        return None;
    }
    let (what_of, y_label) = match metric {
        CurveMetric::Return => ("learning curve", "return (mean over seeds)"),
        CurveMetric::Decisions => (
            "decisions per episode",
            "decisions per episode (mean over seeds)",
        ),
    };
    let plural = match metric {
        CurveMetric::Return => "learning curves",
        CurveMetric::Decisions => what_of,
    };
    let title = match (n_others, has_reference) {
        (0, _) => format!("{what_of} of {}", opts.reference),
        (_, true) => format!("{plural}, {} vs {what}", opts.reference),
        (_, false) => format!("{plural}, {what}"),
    };
    Some(Figure {
        title: titled(&title_prefix(results, opts), &title),
        x_label: "episodes".into(),
        y_label: y_label.into(),
        lines,
        band_notes: vec![("±1 std over seeds".into(), RGBColor(120, 120, 120))],
        notes,
        annotations: Vec::new(),
        y_range: None,
    })
}

/// The action-policy figure of the reference: the probability of action index 1 against the
/// state, one line per seed (`None` for a continuous-action task or without such data).
fn action_figure(results: &Results, opts: &FigureOptions, task: &ResolvedTask) -> Option<Figure> {
    let label = task.action_label.clone()?;
    let by_seed = results.policy_by_seed(&opts.reference);
    let mut lines = Vec::new();
    for (i, (seed, rows)) in by_seed.iter().enumerate() {
        let points: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| r.p_action1.map(|p| (r.state, p)))
            .filter(|(s, p)| s.is_finite() && p.is_finite())
            .collect();
        if points.is_empty() {
            continue;
        }
        lines.push(Line {
            label: Some(format!("seed {seed}")),
            color: palette(i),
            width: 2,
            points,
            band: Vec::new(),
            on_top: false,
        });
    }
    if lines.is_empty() {
        return None;
    }
    Some(Figure {
        title: titled(
            &title_prefix(results, opts),
            &format!("action policy of {}", opts.reference),
        ),
        x_label: "state s".into(),
        y_label: label,
        lines,
        band_notes: Vec::new(),
        notes: Vec::new(),
        annotations: Vec::new(),
        y_range: Some((-0.03, 1.03)),
    })
}

/// The duration-policy figure of the reference: mean over seeds of `duration_mean` against the
/// state with a ±1 std band over seeds, optionally over thin per-seed lines.
fn duration_figure(results: &Results, opts: &FigureOptions) -> Option<Figure> {
    let by_seed = results.policy_by_seed(&opts.reference);
    let per_seed: Vec<Vec<(f64, f64)>> = by_seed
        .values()
        .map(|rows| {
            rows.iter()
                .filter_map(|r| r.duration_mean.map(|d| (r.state, d)))
                .filter(|(s, d)| s.is_finite() && d.is_finite())
                .collect::<Vec<_>>()
        })
        .filter(|p| !p.is_empty())
        .collect();
    if per_seed.is_empty() {
        return None;
    }
    let mut lines = Vec::new();
    if opts.per_seed_duration_lines {
        for (i, points) in per_seed.iter().enumerate() {
            lines.push(Line {
                label: (i == 0).then(|| "individual seeds".to_string()),
                color: RGBColor(150, 150, 150),
                width: 1,
                points: points.clone(),
                band: Vec::new(),
                on_top: false,
            });
        }
    }
    let agg = aggregate(per_seed.iter().flatten().map(|&(s, d)| (StateKey(s), s, d)));
    let mut mean = mean_band_line(
        Some(format!("mean over {} seeds, ±1 std", per_seed.len())),
        REFERENCE_COLOR,
        3,
        &agg,
    );
    mean.on_top = true;
    lines.insert(0, mean);
    Some(Figure {
        title: titled(
            &title_prefix(results, opts),
            &format!("duration policy of {}", opts.reference),
        ),
        x_label: "state s".into(),
        y_label: "duration mean (steps, before rounding)".into(),
        lines,
        band_notes: Vec::new(),
        notes: Vec::new(),
        annotations: Vec::new(),
        y_range: None,
    })
}

/// What the `curves-all` and `decisions-all` figures show besides the reference: the
/// methods in no group, which are all of them only when no group has a member.
pub(crate) fn ungrouped_label(grouping: &MethodGrouping) -> &'static str {
    if grouping
        .groups
        .iter()
        .any(|(_, members)| !members.is_empty())
    {
        "the methods in no group"
    } else {
        "all methods"
    }
}

/// Draw every figure of an already-loaded results folder into `results.dir/<figures_subdir>/`
/// and return the files written (PNG and SVG of each figure).
///
/// Needs `curves.csv` with rows (a file without rows is an error unless every run failed);
/// `policy.csv` and `policy-slice.csv` are optional (without them, or without rows of the
/// reference method, the policy figures are skipped).
pub fn plot_results(
    results: &Results,
    opts: &FigureOptions,
) -> Result<Vec<PathBuf>, AnalysisError> {
    results.require_curves()?;
    let out_dir = results.dir.join(&opts.figures_subdir);
    std::fs::create_dir_all(&out_dir).map_err(|e| AnalysisError::io(&out_dir, e))?;
    let grouping = opts.group_methods(&results.methods);
    let task = ResolvedTask::new(results, opts);
    let mut figures: Vec<(String, Figure)> = Vec::new();
    for metric in [CurveMetric::Return, CurveMetric::Decisions] {
        let prefix = metric.prefix();
        let first = figures.len();
        for (group, members) in &grouping.groups {
            if members.is_empty() {
                continue;
            }
            if let Some(f) = curves_figure(results, opts, metric, &group.label, members) {
                figures.push((format!("{prefix}-{}", group.slug()), f));
            }
        }
        if !grouping.ungrouped.is_empty() || figures.len() == first {
            let what = ungrouped_label(&grouping);
            if let Some(f) = curves_figure(results, opts, metric, what, &grouping.ungrouped) {
                figures.push((format!("{prefix}-all"), f));
            }
        }
    }
    if let Some(f) = action_figure(results, opts, &task) {
        figures.push(("action-policy".into(), f));
    }
    if let Some(f) = duration_figure(results, opts) {
        figures.push(("duration-policy".into(), f));
    }
    let mut written = Vec::new();
    for (name, fig) in figures {
        written.extend(fig.write(&out_dir.join(name), opts.width, opts.height)?);
    }
    written.extend(crate::heatmap::write_slice_figures(
        results, opts, &task, &out_dir,
    )?);
    Ok(written)
}

/// Read the results folder `dir` and draw its figures into `dir/figures/` (see
/// [`FigureOptions`] for the grouping): `curves-<group>.png/svg` per non-empty method group
/// (the reference against the group), `curves-all.png/svg` for the methods in no group
/// (titled "all methods" only when no group has a member), the
/// same as `decisions-<group>` and `decisions-all` for the decisions per episode when
/// `curves.csv` has them, and for the reference method `action-policy.png/svg` (discrete
/// actions only) and `duration-policy.png/svg` from `policy.csv`, or the heatmaps
/// `action-slice.png/svg` (`action-slice-<k>` for further dimensions of a continuous action)
/// and `duration-slice.png/svg` from `policy-slice.csv`, a panel per seed for the first
/// [`FigureOptions::slice_seeds`] seeds.
///
/// Returns the files written. Errors name the missing or malformed file.
pub fn plot_dir(dir: &Path, opts: &FigureOptions) -> Result<Vec<PathBuf>, AnalysisError> {
    let results = load_results(dir)?;
    plot_results(&results, opts)
}

#[cfg(test)]
mod tests {
    use super::format_tick;

    #[test]
    fn ticks() {
        assert_eq!(format_tick(100.0), "100");
        assert_eq!(format_tick(-0.0), "0");
        assert_eq!(format_tick(0.25), "0.25");
        assert_eq!(format_tick(-1.5), "-1.5");
        assert_eq!(format_tick(0.30000000000000004), "0.3");
        assert_eq!(format_tick(0.0005), "0.0005");
        assert_eq!(format_tick(12000.0), "12000");
    }
}
