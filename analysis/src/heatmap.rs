//! Heatmaps of the reference method's learned policies over the slices of
//! `policy-slice.csv` ([`crate::slices`]), one panel per seed for the first few seeds: the
//! greedy action (each action its colour, paler where it is less probable; for continuous
//! actions its value) and the mean duration before rounding.

use crate::data::Results;
use crate::options::FigureOptions;
use crate::output::{write_figure, Drawable};
use crate::slices::{input_name, policy_slices, PolicySlice};
use crate::style::{format_tick, palette, title_prefix, titled, FONT};
use crate::task::{action_name, ResolvedTask};
use crate::AnalysisError;
use gpstps_format::ActionSpace;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

/// The viridis colour map at five stops (matplotlib's), interpolated linearly.
const VIRIDIS: [(f64, f64, f64); 5] = [
    (68.0, 1.0, 84.0),
    (59.0, 82.0, 139.0),
    (33.0, 145.0, 140.0),
    (94.0, 201.0, 98.0),
    (253.0, 231.0, 37.0),
];

/// Colour of a cell whose value is not a number.
const MISSING: RGBColor = RGBColor(200, 200, 200);

/// Viridis at `t` in `[0, 1]` (clipped).
fn viridis(t: f64) -> RGBColor {
    if !t.is_finite() {
        return MISSING;
    }
    let t = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as f64;
    let k = (t.floor() as usize).min(VIRIDIS.len() - 2);
    let f = t - k as f64;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// `colour` at `strength` in `[0, 1]`: full at 1, blended towards white below.
fn shade(colour: RGBColor, strength: f64) -> RGBColor {
    let s = strength.clamp(0.0, 1.0);
    let mix = |c: u8| (255.0 + (f64::from(c) - 255.0) * s).round() as u8;
    RGBColor(mix(colour.0), mix(colour.1), mix(colour.2))
}

/// The cell boundaries of grid values `values` (ascending): halfway between neighbours, half
/// a step beyond the ends (a single value gets a cell of width 1).
fn edges(values: &[f64]) -> Vec<f64> {
    match values {
        [] => Vec::new(),
        [v] => vec![v - 0.5, v + 0.5],
        _ => {
            let n = values.len();
            let mut e = vec![values[0] - 0.5 * (values[1] - values[0])];
            e.extend(values.windows(2).map(|w| 0.5 * (w[0] + w[1])));
            e.push(values[n - 1] + 0.5 * (values[n - 1] - values[n - 2]));
            e
        }
    }
}

/// One seed's heatmap.
struct Panel {
    title: String,
    x_label: String,
    y_label: String,
    x_edges: Vec<f64>,
    y_edges: Vec<f64>,
    /// `(x index, y index, colour)` of each cell.
    cells: Vec<(usize, usize, RGBColor)>,
}

/// What the colours mean, drawn in the strip on the right.
enum Key {
    /// A swatch per category, and a note under them.
    Swatches {
        entries: Vec<(String, RGBColor)>,
        note: String,
    },
    /// A colour bar of viridis from `lo` to `hi`.
    Bar { label: String, lo: f64, hi: f64 },
}

/// A figure of heatmaps, one panel per seed, with a key.
struct Heatmap {
    title: String,
    panels: Vec<Panel>,
    key: Key,
}

impl Drawable for Heatmap {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(e)?;
        let (w, _) = root.dim_in_pixel();
        let area = root.titled(&self.title, (FONT, 24)).map_err(e)?;
        let key_w = 210.min(w / 3);
        let (plots, key) = area.split_horizontally(w - key_w);
        let cols = self.panels.len().clamp(1, 2);
        let rows = self.panels.len().div_ceil(cols).max(1);
        let areas = plots.split_evenly((rows, cols));
        for (panel, a) in self.panels.iter().zip(&areas) {
            let (Some(&x0), Some(&x1)) = (panel.x_edges.first(), panel.x_edges.last()) else {
                continue;
            };
            let (Some(&y0), Some(&y1)) = (panel.y_edges.first(), panel.y_edges.last()) else {
                continue;
            };
            let mut chart = ChartBuilder::on(a)
                .caption(&panel.title, (FONT, 16))
                .margin(10)
                .x_label_area_size(46)
                .y_label_area_size(64)
                .build_cartesian_2d(x0..x1, y0..y1)
                .map_err(e)?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc(panel.x_label.as_str())
                .y_desc(panel.y_label.as_str())
                .label_style((FONT, 13))
                .axis_desc_style((FONT, 15))
                .x_labels(6)
                .y_labels(6)
                .x_label_formatter(&|v| format_tick(*v))
                .y_label_formatter(&|v| format_tick(*v))
                .draw()
                .map_err(e)?;
            chart
                .draw_series(panel.cells.iter().map(|&(i, j, colour)| {
                    Rectangle::new(
                        [
                            (panel.x_edges[i], panel.y_edges[j]),
                            (panel.x_edges[i + 1], panel.y_edges[j + 1]),
                        ],
                        colour.filled(),
                    )
                }))
                .map_err(e)?;
        }
        let text = |t: &str, at: (i32, i32), size: u32| {
            Text::new(
                t.to_string(),
                at,
                (FONT, size)
                    .into_font()
                    .color(&BLACK)
                    .pos(Pos::new(HPos::Left, VPos::Center)),
            )
        };
        match &self.key {
            Key::Swatches { entries, note } => {
                for (k, (label, colour)) in entries.iter().enumerate() {
                    let y = 40 + 28 * k as i32;
                    key.draw(&Rectangle::new([(8, y - 9), (26, y + 9)], colour.filled()))
                        .map_err(e)?;
                    key.draw(&text(label, (34, y), 15)).map_err(e)?;
                }
                let y = 40 + 28 * entries.len() as i32 + 6;
                key.draw(&text(note, (8, y), 13)).map_err(e)?;
            }
            Key::Bar { label, lo, hi } => {
                let (_, kh) = key.dim_in_pixel();
                let (top, bottom) = (56, (kh as i32 - 40).max(120));
                key.draw(&text(label, (8, 28), 13)).map_err(e)?;
                let steps = 64;
                for s in 0..steps {
                    let y_hi = top + (bottom - top) * s / steps;
                    let y_lo = top + (bottom - top) * (s + 1) / steps;
                    let t = 1.0 - (f64::from(s) + 0.5) / f64::from(steps);
                    key.draw(&Rectangle::new(
                        [(8, y_hi), (30, y_lo)],
                        viridis(t).filled(),
                    ))
                    .map_err(e)?;
                }
                for (t, v) in [(0.0, *hi), (0.5, 0.5 * (lo + hi)), (1.0, *lo)] {
                    let y = top + ((bottom - top) as f64 * t).round() as i32;
                    key.draw(&text(&format_tick(v), (36, y), 13)).map_err(e)?;
                }
            }
        }
        root.present().map_err(e)?;
        Ok(())
    }
}

/// The panel of `slice`, each row coloured by `colour` (`None`: the row has no such value).
fn panel(slice: &PolicySlice, colour: impl Fn(&crate::data::PolicySliceRow) -> RGBColor) -> Panel {
    let index = |values: &[f64], v: f64| values.binary_search_by(|p| p.total_cmp(&v)).ok();
    let cells = slice
        .rows
        .iter()
        .filter_map(|r| Some((index(&slice.xs, r.x)?, index(&slice.ys, r.y)?, colour(r))))
        .collect();
    let held: Vec<String> = slice
        .held()
        .iter()
        .map(|(i, v)| format!("{} = {}", input_name(*i), format_tick(*v)))
        .collect();
    let title = if held.is_empty() {
        format!("seed {}", slice.seed)
    } else {
        format!("seed {}; {}", slice.seed, held.join(", "))
    };
    Panel {
        title,
        x_label: input_name(slice.inputs[0]),
        y_label: input_name(slice.inputs[1]),
        x_edges: edges(&slice.xs),
        y_edges: edges(&slice.ys),
        cells,
    }
}

/// `(value - lo) / (hi - lo)`, 0.5 for an empty range.
fn unit(value: f64, lo: f64, hi: f64) -> f64 {
    if hi > lo {
        (value - lo) / (hi - lo)
    } else {
        0.5
    }
}

/// The smallest and largest finite value of `values` (`(0, 1)` for none).
fn span(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if lo <= hi {
        (lo, hi)
    } else {
        (0.0, 1.0)
    }
}

/// The greedy-action figures of `slices`: one for discrete actions, one per dimension for
/// continuous ones (`action-slice`, `action-slice-1`, ...).
fn action_figures(
    results: &Results,
    opts: &FigureOptions,
    slices: &[PolicySlice],
) -> Vec<(String, Heatmap)> {
    let task = results.task();
    let prefix = title_prefix(results, opts);
    let discrete = slices.iter().all(|s| {
        s.rows
            .iter()
            .all(|r| r.p_action.is_some() && r.action.len() == 1)
    });
    if discrete {
        let largest = slices
            .iter()
            .flat_map(|s| s.rows.iter().map(|r| r.action[0]))
            .fold(0.0, f64::max);
        let n = match task.map(|t| &t.action_space) {
            Some(ActionSpace::Discrete { n }) => *n,
            _ => largest as usize + 1,
        }
        .max(1);
        // Paler as the action's probability falls towards a uniform choice's.
        let strength = |p: f64| 0.3 + 0.7 * unit(p, 1.0 / n as f64, 1.0).clamp(0.0, 1.0);
        let panels = slices
            .iter()
            .map(|s| {
                panel(s, |r| {
                    shade(
                        palette(r.action[0] as usize),
                        strength(r.p_action.unwrap_or(1.0)),
                    )
                })
            })
            .collect();
        let entries = (0..n).map(|i| (action_name(task, i), palette(i))).collect();
        let title = titled(
            &prefix,
            &format!("greedy action of {} on a slice", opts.reference),
        );
        return vec![(
            "action-slice".into(),
            Heatmap {
                title,
                panels,
                key: Key::Swatches {
                    entries,
                    note: "paler: less probable".into(),
                },
            },
        )];
    }
    let dims = slices
        .iter()
        .flat_map(|s| s.rows.iter().map(|r| r.action.len()))
        .max()
        .unwrap_or(0);
    (0..dims)
        .map(|k| {
            let (lo, hi) = match task.map(|t| &t.action_space) {
                Some(ActionSpace::Continuous { low, high })
                    if low.get(k).is_some_and(|l| l.is_finite())
                        && high.get(k).is_some_and(|h| h.is_finite() && *h > low[k]) =>
                {
                    (low[k], high[k])
                }
                _ => span(
                    slices
                        .iter()
                        .flat_map(|s| s.rows.iter().filter_map(|r| r.action.get(k).copied())),
                ),
            };
            let panels = slices
                .iter()
                .map(|s| {
                    panel(s, |r| match r.action.get(k) {
                        Some(&a) => viridis(unit(a, lo, hi)),
                        None => MISSING,
                    })
                })
                .collect();
            let name = action_name(task, k);
            let stem = if k == 0 {
                "action-slice".to_string()
            } else {
                format!("action-slice-{k}")
            };
            let title = titled(
                &prefix,
                &format!("greedy {name} of {} on a slice", opts.reference),
            );
            (
                stem,
                Heatmap {
                    title,
                    panels,
                    key: Key::Bar {
                        label: format!("greedy {name}"),
                        lo,
                        hi,
                    },
                },
            )
        })
        .collect()
}

/// The mean-duration figure of `slices`, coloured over `1..=tau_max`.
fn duration_figure(
    results: &Results,
    opts: &FigureOptions,
    task: &ResolvedTask,
    slices: &[PolicySlice],
) -> Heatmap {
    let (lo, hi) = (1.0, f64::from(task.tau_max.max(1)));
    let panels = slices
        .iter()
        .map(|s| panel(s, |r| viridis(unit(r.duration_mean, lo, hi))))
        .collect();
    Heatmap {
        title: titled(
            &title_prefix(results, opts),
            &format!(
                "mean duration of {} on a slice (before rounding)",
                opts.reference
            ),
        ),
        panels,
        key: Key::Bar {
            label: "duration mean (steps)".into(),
            lo,
            hi,
        },
    }
}

/// Draw the reference method's slice figures into `out_dir` (`action-slice` and
/// `duration-slice`, PNG and SVG, for its first `opts.slice_seeds` seeds); nothing when
/// `policy-slice.csv` has no rows of it. Returns the files written.
pub(crate) fn write_slice_figures(
    results: &Results,
    opts: &FigureOptions,
    task: &ResolvedTask,
    out_dir: &Path,
) -> Result<Vec<PathBuf>, AnalysisError> {
    let mut slices = policy_slices(results, &opts.reference);
    slices.truncate(opts.slice_seeds.max(1));
    if slices.is_empty() {
        return Ok(Vec::new());
    }
    let mut figures = action_figures(results, opts, &slices);
    figures.push((
        "duration-slice".into(),
        duration_figure(results, opts, task, &slices),
    ));
    let rows = slices.len().div_ceil(2) as u32;
    let height = opts.height / 10 + rows * (opts.height * 7 / 10);
    let mut written = Vec::new();
    for (stem, figure) in figures {
        written.extend(write_figure(
            &figure,
            &out_dir.join(stem),
            opts.width,
            height,
        )?);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_edges_lie_halfway() {
        assert_eq!(edges(&[0.0, 1.0, 3.0]), vec![-0.5, 0.5, 2.0, 4.0]);
        assert_eq!(edges(&[2.0]), vec![1.5, 2.5]);
        assert!(edges(&[]).is_empty());
    }

    #[test]
    fn colours() {
        assert_eq!(viridis(0.0), RGBColor(68, 1, 84));
        assert_eq!(viridis(1.0), RGBColor(253, 231, 37));
        assert_eq!(viridis(2.0), viridis(1.0));
        assert_eq!(viridis(f64::NAN), MISSING);
        assert_eq!(shade(RGBColor(0, 100, 255), 1.0), RGBColor(0, 100, 255));
        assert_eq!(shade(RGBColor(0, 100, 255), 0.0), RGBColor(255, 255, 255));
    }
}
