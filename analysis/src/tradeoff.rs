//! Return against decisions: one point per method (and decision cost) with its seed spread,
//! the fixed durations' non-dominated front, and where each self-triggered point lies
//! against it.
//!
//! The inputs are results folders, each made at one decision cost `c` (the `decision_cost`
//! wrapper, docs/tasks.md). Every return is put back on the task's scale with the wrapper's
//! identity, per seed: `R_task = R_cost + c * decisions`, from the greedy rows of `eval.csv`.
//! Fixed-duration methods are those whose role in the folder's manifest (or `config.toml`)
//! is [`MethodRole::FixedDuration`]; a method whose role the folder does not give counts as
//! self-triggered.

use crate::data::{load_results, EvalMode, EvalRow};
use crate::error::AnalysisError;
use crate::output::write_atomic;
use crate::plot::{format_tick, palette, Annotation, Figure, Line};
use crate::stats::mean_std;
use gpstps_format::rows::{csv_bytes, TradeoffRow};
use gpstps_format::{files, MethodRole};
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
    /// What the method is (self-triggered when its folder does not say).
    pub role: MethodRole,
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

    /// The duration of a fixed-duration method.
    pub fn fixed_duration(&self) -> Option<u32> {
        self.role.fixed_duration()
    }

    /// The label used in tables and the figure.
    pub fn label(&self) -> String {
        if self.fixed_duration().is_some() || self.cost == 0.0 {
            self.method.clone()
        } else {
            format!("{} (cost {})", self.method, format_tick(self.cost))
        }
    }
}

/// The points of every method in every folder (fixed durations are taken from folders of
/// cost 0 only, where their return is the task's). A greedy row without decisions is an
/// error naming the file.
pub fn tradeoff_points(folders: &[CostFolder]) -> Result<Vec<TradeoffPoint>, AnalysisError> {
    let mut points = Vec::new();
    for folder in folders {
        let results = load_results(&folder.dir)?;
        let rows = results.require_eval()?;
        let path = folder.dir.join(files::EVAL);
        let mut by_method: BTreeMap<&str, Vec<&EvalRow>> = BTreeMap::new();
        for row in rows.iter().filter(|r| r.mode == EvalMode::Greedy) {
            by_method.entry(&row.method).or_default().push(row);
        }
        // Keep the file's method order (first appearance).
        let mut order: Vec<&str> = Vec::new();
        for r in rows {
            if !order.contains(&r.method.as_str()) {
                order.push(&r.method);
            }
        }
        for method in order {
            let role = results.role(method).unwrap_or(MethodRole::SelfTriggered);
            if role.fixed_duration().is_some() && folder.cost != 0.0 {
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
                role,
                per_seed,
            });
        }
    }
    Ok(points)
}

/// The fixed durations' `(decisions, return)` means.
fn fixed_means(points: &[TradeoffPoint]) -> Vec<(f64, f64)> {
    points
        .iter()
        .filter(|p| p.fixed_duration().is_some())
        .map(|p| (p.decisions().0, p.task_return().0))
        .collect()
}

/// The non-dominated fixed durations, by increasing decisions (and so increasing return):
/// those that no other fixed duration matches in return with no more decisions and beats in
/// one of the two. Of points with equal means, one is kept.
pub fn fixed_front(points: &[TradeoffPoint]) -> Vec<(f64, f64)> {
    let means = fixed_means(points);
    let mut front: Vec<(f64, f64)> = means
        .iter()
        .copied()
        .filter(|&(d, r)| {
            !means
                .iter()
                .any(|&(qd, qr)| qd <= d && qr >= r && (qd < d || qr > r))
        })
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    front.dedup();
    front
}

/// Return over the front at the same budget: `R` minus the best mean return of a fixed
/// duration that makes at most `decisions` decisions per episode; `None` if every fixed
/// duration makes more (or there is none).
pub fn return_margin(points: &[TradeoffPoint], decisions: f64, task_return: f64) -> Option<f64> {
    fixed_means(points)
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
    fixed_means(points)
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
    let csv_path = out.join(files::TRADEOFF);
    let rows = points.iter().flat_map(|p| {
        p.per_seed.iter().map(|&(seed, d, r)| TradeoffRow {
            method: p.method.clone(),
            cost: p.cost,
            seed,
            mean_decisions: d,
            task_return: r,
        })
    });
    let csv = csv_bytes(&csv_path, rows)?;
    write_atomic(&csv_path, &csv)?;

    let md_path = out.join(files::TRADEOFF_MARKDOWN);
    write_atomic(&md_path, tradeoff_markdown(title, points).as_bytes())?;

    let mut files = vec![csv_path, md_path];
    files.extend(tradeoff_figure(title, points).write(&out.join("tradeoff"), 1100, 700)?);
    Ok(files)
}

/// The table of [`write_tradeoff`]'s `tradeoff.md`.
pub fn tradeoff_markdown(title: &str, points: &[TradeoffPoint]) -> String {
    let mut md = format!(
        "# {title}: greedy return against decisions per episode\n\n\
         Returns are the task's (a decision cost c is added back: R_task = R + c * decisions), \
         mean ± std over seeds. Against the fixed durations' front (those that no other \
         fixed duration beats with no more decisions): *return margin* is the point's return \
         minus the best fixed duration's that makes no more decisions; *decisions saved* is \
         the fewest decisions of a fixed duration that does at least as well, minus the \
         point's. A point is on or above the front when either is >= 0 and neither is < 0.\n\n\
         | method | cost | seeds | decisions per episode | return | return margin | decisions saved |\n\
         |---|---:|---:|---:|---:|---:|---:|\n"
    );
    let front = fixed_front(points);
    for p in points {
        let (d, ds) = p.decisions();
        let (r, rs) = p.task_return();
        let (margin, saved) = if p.fixed_duration().is_some() {
            let place = if front.contains(&(d, r)) {
                "(on the front)"
            } else {
                "(dominated)"
            };
            (place.to_string(), place.to_string())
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

/// The front as the figure draws it: a staircase through the non-dominated fixed durations,
/// the best return a fixed duration reaches with at most x decisions, carried on to
/// `x_end` (when it lies beyond the last of them).
fn front_staircase(front: &[(f64, f64)], x_end: f64) -> Vec<(f64, f64)> {
    let mut steps = Vec::new();
    for (i, &(d, r)) in front.iter().enumerate() {
        if i > 0 {
            steps.push((d, front[i - 1].1));
        }
        steps.push((d, r));
    }
    if let Some(&(d, r)) = front.last() {
        if x_end > d {
            steps.push((x_end, r));
        }
    }
    steps
}

/// The figure of [`write_tradeoff`]: every point with its seed spread, each fixed duration
/// labelled `d = <ticks>`, and the fixed durations' non-dominated front.
pub(crate) fn tradeoff_figure(title: &str, points: &[TradeoffPoint]) -> Figure {
    let mut lines = Vec::new();
    let mut annotations = Vec::new();
    let grey = plotters::style::RGBColor(90, 90, 90);
    let front = fixed_front(points);
    if !front.is_empty() {
        let x_end = points
            .iter()
            .map(|p| p.decisions().0)
            .fold(f64::NEG_INFINITY, f64::max);
        lines.push(Line {
            label: Some("front of the fixed durations (non-dominated)".into()),
            color: grey,
            width: 2,
            points: front_staircase(&front, x_end),
            band: Vec::new(),
            on_top: false,
        });
    }
    let mut colour = 0;
    let mut fixed_labelled = false;
    for p in points {
        let (d, ds) = p.decisions();
        let (r, rs) = p.task_return();
        let color = if p.fixed_duration().is_some() {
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
        let label = match p.fixed_duration() {
            Some(duration) => {
                annotations.push(Annotation {
                    at: (d, r),
                    text: format!("d = {duration}"),
                    color,
                });
                (!std::mem::replace(&mut fixed_labelled, true))
                    .then(|| "fixed duration d (ticks)".to_string())
            }
            None => Some(p.label()),
        };
        lines.push(Line {
            label,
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
        annotations,
        y_range: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(method: &str, cost: f64, d: f64, r: f64) -> TradeoffPoint {
        let role = match method.strip_prefix("fixed-") {
            Some(duration) => MethodRole::FixedDuration {
                duration: duration.parse().unwrap(),
            },
            None => MethodRole::SelfTriggered,
        };
        TradeoffPoint {
            method: method.into(),
            cost,
            role,
            per_seed: vec![(0, d, r)],
        }
    }

    #[test]
    fn points_are_placed_against_the_fixed_front() {
        let points = vec![
            point("fixed-1", 0.0, 100.0, 500.0),
            point("fixed-2", 0.0, 50.0, 300.0),
            point("fixed-3", 0.0, 34.0, 300.0),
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
        // fixed-2 is dominated by fixed-3 (as many returns, fewer decisions).
        assert!(
            md.contains("| fixed-2 | 0 | 1 | 50.00 ± 0.00 | 300.000 ± 0.000 | (dominated) |"),
            "{md}"
        );
        assert!(
            md.contains("| fixed-3 | 0 | 1 | 34.00 ± 0.00 | 300.000 ± 0.000 | (on the front) |"),
            "{md}"
        );
    }

    #[test]
    fn the_front_is_the_non_dominated_fixed_durations() {
        let points = vec![
            point("fixed-1", 0.0, 60.0, 5.0),
            point("fixed-2", 0.0, 30.0, 6.0),
            point("fixed-3", 0.0, 20.0, 4.0),
            point("fixed-4", 0.0, 15.0, 4.0),
            point("fixed-6", 0.0, 10.0, 1.0),
            point("gpstps", 0.0, 12.0, 7.0),
        ];
        // fixed-1 makes more decisions than fixed-2 for less return; fixed-3 as much return
        // as fixed-4 with more decisions. The self-triggered point is no part of it.
        let front = fixed_front(&points);
        assert_eq!(front, vec![(10.0, 1.0), (15.0, 4.0), (30.0, 6.0)]);
        let figure = tradeoff_figure("t", &points);
        let line = figure
            .lines
            .iter()
            .find(|l| l.label.as_deref().is_some_and(|l| l.contains("front")))
            .expect("a front line");
        assert!(line.label.as_deref().unwrap().contains("non-dominated"));
        // A staircase: the best return with at most x decisions, carried on to the last point.
        assert_eq!(
            line.points,
            vec![
                (10.0, 1.0),
                (15.0, 1.0),
                (15.0, 4.0),
                (30.0, 4.0),
                (30.0, 6.0),
                (60.0, 6.0)
            ]
        );
        let labels: Vec<(&str, (f64, f64))> = figure
            .annotations
            .iter()
            .map(|a| (a.text.as_str(), a.at))
            .collect();
        assert_eq!(
            labels,
            vec![
                ("d = 1", (60.0, 5.0)),
                ("d = 2", (30.0, 6.0)),
                ("d = 3", (20.0, 4.0)),
                ("d = 4", (15.0, 4.0)),
                ("d = 6", (10.0, 1.0)),
            ]
        );
        assert!(fixed_front(&points[5..]).is_empty());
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
        // Hand-made folders without a manifest: the roles come from `config.toml`, whatever
        // the methods are called.
        let config =
            "[[methods]]\nname = \"hold-1\"\nduration = { type = \"fixed\", duration = 1 }\n\n\
                      [[methods]]\nname = \"gpstps\"\nduration = { type = \"gp_duration\" }\n";
        for d in [&priced, &free] {
            std::fs::write(d.join("config.toml"), config).unwrap();
        }
        std::fs::write(
            free.join("eval.csv"),
            format!("{header}hold-1,0,greedy,10,0,5,4,0,4\ngpstps,0,greedy,9,0,5,2,0,4\ngpstps,0,stochastic,1,0,5,2,0,4\n"),
        )
        .unwrap();
        std::fs::write(
            priced.join("eval.csv"),
            format!("{header}hold-1,0,greedy,6,0,5,4,0,4\ngpstps,0,greedy,7.5,0,5,1.5,0,4\n"),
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
                ("hold-1".to_string(), 4.0, 10.0),
                ("gpstps".to_string(), 2.0, 9.0),
                ("gpstps (cost 1)".to_string(), 1.5, 9.0),
            ]
        );
        let files = write_tradeoff(&dir.join("out"), "test", &points).unwrap();
        assert!(files.iter().all(|f| f.exists()), "{files:?}");
        let csv = std::fs::read_to_string(dir.join("out/tradeoff.csv")).unwrap();
        assert_eq!(
            csv,
            "method,cost,seed,mean_decisions,task_return\n\
             hold-1,0,0,4,10\ngpstps,0,0,2,9\ngpstps,1,0,1.5,9\n"
        );
        let svg = std::fs::read_to_string(dir.join("out/tradeoff.svg")).unwrap();
        assert!(
            svg.contains("d = 1") && svg.contains("non-dominated"),
            "{svg}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
