//! Return against decisions: one point per method (and decision cost) with its seed spread,
//! the fixed durations' front, and where each self-triggered point lies against it.
//!
//! The inputs are results folders, each made at one decision cost `c` (the `decision_cost`
//! wrapper, docs/tasks.md). Every return is put back on the task's scale with the wrapper's
//! identity, per seed: `R_task = R_cost + c * decisions`, from the greedy rows of `eval.csv`.
//! Fixed-duration methods are those named `gpps-d<d>`.

use crate::data::{read_eval, EvalRow};
use crate::error::AnalysisError;
use crate::plot::{format_tick, palette, Figure, Line};
use crate::stats::mean_std;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A results folder made at one decision cost.
#[derive(Clone, Debug, PartialEq)]
pub struct CostFolder {
    /// The price of one decision in that folder's runs.
    pub cost: f64,
    /// The results folder (holds `eval.csv`).
    pub dir: PathBuf,
}

/// One method at one decision cost, over its seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct TradeoffPoint {
    /// The method.
    pub method: String,
    /// The decision cost it was trained under.
    pub cost: f64,
    /// Whether it is a fixed-duration method (`gpps-d<d>`).
    pub fixed: bool,
    /// Per seed: (seed, mean decisions per episode, mean task return), greedy evaluation.
    pub per_seed: Vec<(u64, f64, f64)>,
}

impl TradeoffPoint {
    /// Mean and std over seeds of the decisions per episode.
    pub fn decisions(&self) -> (f64, f64) {
        mean_std(&self.per_seed.iter().map(|p| p.1).collect::<Vec<_>>())
    }

    /// Mean and std over seeds of the task return.
    pub fn task_return(&self) -> (f64, f64) {
        mean_std(&self.per_seed.iter().map(|p| p.2).collect::<Vec<_>>())
    }

    /// The label used in tables and the figure.
    pub fn label(&self) -> String {
        if self.fixed || self.cost == 0.0 {
            self.method.clone()
        } else {
            format!("{} (cost {})", self.method, format_tick(self.cost))
        }
    }
}

/// Whether `method` is a fixed-duration method of a config's `fixed_durations`
/// (`gpps-d<d>`).
pub fn is_fixed_duration_method(method: &str) -> bool {
    method
        .strip_prefix("gpps-d")
        .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
}

/// The points of every method in every folder (fixed durations are taken from folders of
/// cost 0 only, where their return is the task's). A greedy row without decisions is an
/// error naming the file.
pub fn tradeoff_points(folders: &[CostFolder]) -> Result<Vec<TradeoffPoint>, AnalysisError> {
    let mut points = Vec::new();
    for folder in folders {
        let path = folder.dir.join("eval.csv");
        let rows = read_eval(&path)?;
        let mut by_method: BTreeMap<String, Vec<&EvalRow>> = BTreeMap::new();
        for row in rows.iter().filter(|r| r.mode == "greedy") {
            by_method.entry(row.method.clone()).or_default().push(row);
        }
        // Keep the file's method order (first appearance).
        let mut order: Vec<&str> = Vec::new();
        for r in &rows {
            if !order.contains(&r.method.as_str()) {
                order.push(&r.method);
            }
        }
        for method in order {
            let fixed = is_fixed_duration_method(method);
            if fixed && folder.cost != 0.0 {
                continue;
            }
            let Some(rows) = by_method.get(method) else {
                continue;
            };
            let mut per_seed = Vec::new();
            for r in rows {
                let decisions = r.mean_decisions.ok_or_else(|| {
                    AnalysisError::InvalidArgument(format!(
                        "{}: {method} seed {} has no mean_decisions (written by an older stps?)",
                        path.display(),
                        r.seed
                    ))
                })?;
                per_seed.push((r.seed, decisions, r.mean_return + folder.cost * decisions));
            }
            points.push(TradeoffPoint {
                method: method.to_string(),
                cost: folder.cost,
                fixed,
                per_seed,
            });
        }
    }
    Ok(points)
}

/// The fixed durations' `(decisions, return)` means.
fn fixed_front(points: &[TradeoffPoint]) -> Vec<(f64, f64)> {
    points
        .iter()
        .filter(|p| p.fixed)
        .map(|p| (p.decisions().0, p.task_return().0))
        .collect()
}

/// Return over the front at the same budget: `R` minus the best mean return of a fixed
/// duration that makes at most `decisions` decisions per episode; `None` if every fixed
/// duration makes more (or there is none).
pub fn return_margin(points: &[TradeoffPoint], decisions: f64, task_return: f64) -> Option<f64> {
    fixed_front(points)
        .into_iter()
        .filter(|&(d, _)| d <= decisions)
        .map(|(_, r)| r)
        .max_by(f64::total_cmp)
        .map(|best| task_return - best)
}

/// Decisions saved against the front at the same return: the fewest mean decisions of a
/// fixed duration whose mean return is at least `task_return`, minus `decisions` (positive:
/// fewer decisions than any fixed duration that does as well); `None` if no fixed duration
/// does as well (or there is none).
pub fn decisions_saved(points: &[TradeoffPoint], decisions: f64, task_return: f64) -> Option<f64> {
    fixed_front(points)
        .into_iter()
        .filter(|&(_, r)| r >= task_return)
        .map(|(d, _)| d)
        .min_by(f64::total_cmp)
        .map(|fewest| fewest - decisions)
}

/// Writes `tradeoff.csv` (one row per method, cost and seed), `tradeoff.md` (the table, with
/// each self-triggered point against the fixed durations' front) and the figure
/// `tradeoff.png`/`.svg` into `out`; returns the files written.
pub fn write_tradeoff(
    out: &Path,
    title: &str,
    points: &[TradeoffPoint],
) -> Result<Vec<PathBuf>, AnalysisError> {
    std::fs::create_dir_all(out).map_err(|e| AnalysisError::io(out, e))?;
    let mut csv = String::from("method,cost,seed,mean_decisions,task_return\n");
    for p in points {
        for (seed, d, r) in &p.per_seed {
            let _ = writeln!(csv, "{},{},{seed},{d},{r}", p.method, p.cost);
        }
    }
    let csv_path = out.join("tradeoff.csv");
    std::fs::write(&csv_path, csv).map_err(|e| AnalysisError::io(&csv_path, e))?;

    let md_path = out.join("tradeoff.md");
    std::fs::write(&md_path, tradeoff_markdown(title, points))
        .map_err(|e| AnalysisError::io(&md_path, e))?;

    let mut files = vec![csv_path, md_path];
    files.extend(tradeoff_figure(title, points).write(&out.join("tradeoff"), 1100, 700)?);
    Ok(files)
}

/// The table of [`write_tradeoff`]'s `tradeoff.md`.
pub fn tradeoff_markdown(title: &str, points: &[TradeoffPoint]) -> String {
    let mut md = format!(
        "# {title}: greedy return against decisions per episode\n\n\
         Returns are the task's (a decision cost c is added back: R_task = R + c * decisions), \
         mean ± std over seeds. Against the fixed durations' front: *return margin* is the \
         point's return minus the best fixed duration's that makes no more decisions; \
         *decisions saved* is the fewest decisions of a fixed duration that does at least as \
         well, minus the point's. A point is on or above the front when either is >= 0 and \
         neither is < 0.\n\n\
         | method | cost | seeds | decisions per episode | return | return margin | decisions saved |\n\
         |---|---:|---:|---:|---:|---:|---:|\n"
    );
    for p in points {
        let (d, ds) = p.decisions();
        let (r, rs) = p.task_return();
        let (margin, saved) = if p.fixed {
            ("(front)".to_string(), "(front)".to_string())
        } else {
            (
                return_margin(points, d, r).map_or_else(
                    || "fewer decisions than every fixed duration".into(),
                    |m| format!("{m:+.3}"),
                ),
                decisions_saved(points, d, r).map_or_else(
                    || "higher return than every fixed duration".into(),
                    |s| format!("{s:+.2}"),
                ),
            )
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {d:.2} ± {ds:.2} | {r:.3} ± {rs:.3} | {margin} | {saved} |",
            p.method,
            format_tick(p.cost),
            p.per_seed.len()
        );
    }
    md
}

fn tradeoff_figure(title: &str, points: &[TradeoffPoint]) -> Figure {
    let mut lines = Vec::new();
    let mut fixed = fixed_front(points);
    fixed.sort_by(|a, b| a.0.total_cmp(&b.0));
    let grey = plotters::style::RGBColor(90, 90, 90);
    if !fixed.is_empty() {
        let names: Vec<&str> = points
            .iter()
            .filter(|p| p.fixed)
            .map(|p| p.method.trim_start_matches("gpps-"))
            .collect();
        lines.push(Line {
            label: Some(format!("fixed durations ({})", names.join(", "))),
            color: grey,
            width: 2,
            points: fixed,
            band: Vec::new(),
            on_top: false,
        });
    }
    let mut colour = 0;
    for p in points {
        let (d, ds) = p.decisions();
        let (r, rs) = p.task_return();
        let color = if p.fixed {
            grey
        } else {
            colour += 1;
            palette(colour - 1)
        };
        // Seed spread as a cross of error bars, the mean as a dot.
        for segment in [[(d, r - rs), (d, r + rs)], [(d - ds, r), (d + ds, r)]] {
            lines.push(Line {
                label: None,
                color,
                width: 1,
                points: segment.to_vec(),
                band: Vec::new(),
                on_top: true,
            });
        }
        lines.push(Line {
            label: (!p.fixed).then(|| p.label()),
            color,
            width: 2,
            points: vec![(d, r)],
            band: Vec::new(),
            on_top: true,
        });
    }
    Figure {
        title: format!("{title}: return against decisions"),
        x_label: "decisions per episode (greedy, mean over seeds)".into(),
        y_label: "task return (greedy, mean ± std over seeds)".into(),
        lines,
        band_notes: Vec::new(),
        notes: Vec::new(),
        y_range: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(method: &str, cost: f64, d: f64, r: f64) -> TradeoffPoint {
        TradeoffPoint {
            method: method.into(),
            cost,
            fixed: is_fixed_duration_method(method),
            per_seed: vec![(0, d, r)],
        }
    }

    #[test]
    fn points_are_placed_against_the_fixed_front() {
        let points = vec![
            point("gpps-d1", 0.0, 100.0, 500.0),
            point("gpps-d2", 0.0, 50.0, 300.0),
            point("gpps-d3", 0.0, 34.0, 300.0),
            point("gpstps", 0.0, 75.0, 450.0),
        ];
        // At 75 decisions the best fixed duration within budget (d2, d3) returns 300; the
        // fewest decisions of one that returns at least 450 is d1's 100.
        assert_eq!(return_margin(&points, 75.0, 450.0), Some(150.0));
        assert_eq!(decisions_saved(&points, 75.0, 450.0), Some(25.0));
        // Dominated: d3 returns as much with fewer decisions.
        assert_eq!(return_margin(&points, 40.0, 300.0), Some(0.0));
        assert_eq!(decisions_saved(&points, 40.0, 300.0), Some(-6.0));
        assert_eq!(return_margin(&points, 10.0, 100.0), None);
        assert_eq!(decisions_saved(&points, 75.0, 600.0), None);
        let md = tradeoff_markdown("t", &points);
        let row = "| gpstps | 0 | 1 | 75.00 ± 0.00 | 450.000 ± 0.000 | +150.000 | +25.00 |";
        assert!(md.contains(row), "{md}");
        assert_eq!(return_margin(&points[3..], 75.0, 450.0), None);
    }

    #[test]
    fn costs_are_added_back_and_fixed_durations_come_from_cost_zero() {
        let dir = std::env::temp_dir().join(format!("gpstps-tradeoff-{}", std::process::id()));
        let priced = dir.join("c1");
        let free = dir.join("c0");
        for d in [&priced, &free] {
            std::fs::create_dir_all(d).unwrap();
        }
        let header = "method,seed,mode,mean_return,std_return,episodes,mean_decisions,std_decisions,mean_ticks\n";
        std::fs::write(
            free.join("eval.csv"),
            format!("{header}gpps-d1,0,greedy,10,0,5,4,0,4\ngpstps,0,greedy,9,0,5,2,0,4\ngpstps,0,stochastic,1,0,5,2,0,4\n"),
        )
        .unwrap();
        std::fs::write(
            priced.join("eval.csv"),
            format!("{header}gpps-d1,0,greedy,6,0,5,4,0,4\ngpstps,0,greedy,7.5,0,5,1.5,0,4\n"),
        )
        .unwrap();
        let points = tradeoff_points(&[
            CostFolder {
                cost: 0.0,
                dir: free,
            },
            CostFolder {
                cost: 1.0,
                dir: priced,
            },
        ])
        .unwrap();
        let summary: Vec<(String, f64, f64)> = points
            .iter()
            .map(|p| (p.label(), p.decisions().0, p.task_return().0))
            .collect();
        assert_eq!(
            summary,
            vec![
                ("gpps-d1".to_string(), 4.0, 10.0),
                ("gpstps".to_string(), 2.0, 9.0),
                ("gpstps (cost 1)".to_string(), 1.5, 9.0),
            ]
        );
        let files = write_tradeoff(&dir.join("out"), "test", &points).unwrap();
        assert!(files.iter().all(|f| f.exists()), "{files:?}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
