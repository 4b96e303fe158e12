//! The Markdown reports: final returns and decisions per episode, t-tests of the reference
//! method against every other method, the reference's learned durations, failed runs, and
//! the figures. Every task-specific word (action names, the duration limit) comes from the
//! results folder's task, never from one task's vocabulary. The numbers come from
//! [`crate::finals`] and [`crate::durations`].

use crate::data::{load_results, Results};
use crate::error::AnalysisError;
use crate::finals::{compare_to_reference, final_returns, Comparison, FinalReturns};
use crate::options::FigureOptions;
use crate::output::write_atomic;
use crate::plot::plot_results;
use crate::stats::TTest;
use crate::task::ResolvedTask;
use aggregates::{aggregates_section, study_aggregates_section};
use durations::{durations_section, study_durations_section};
use efficiency::efficiency_section;
use fits::fits_section;
use gpstps_format::{files, ActionSpace, TaskFacts};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Component, Path, PathBuf};

/// File name of the report written into a results folder or a study root.
pub const REPORT_FILE: &str = files::REPORT;

mod aggregates;
mod durations;
mod efficiency;
mod fits;

/// A number in a short form: `n/a` for NaN, `inf` for infinities.
fn num(v: f64, decimals: usize) -> String {
    if v.is_nan() {
        "n/a".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{v:.decimals$}")
    }
}

/// A p-value: 4 decimals, scientific below 1e-4.
pub fn format_p(p: f64) -> String {
    if p.is_nan() {
        "n/a".into()
    } else if p == 0.0 {
        "0".into()
    } else if p < 1e-4 {
        format!("{p:.1e}")
    } else {
        format!("{p:.4}")
    }
}

fn format_df(df: f64) -> String {
    if (df - df.round()).abs() < 1e-9 {
        format!("{df:.0}")
    } else {
        num(df, 2)
    }
}

/// `t | df | p` cells of a test, or three `n/a`.
fn test_cells(t: Option<&TTest>) -> String {
    match t {
        Some(t) => format!(
            "{} | {} | {}",
            num(t.t, 3),
            format_df(t.df),
            format_p(t.p_value)
        ),
        None => "n/a | n/a | n/a".into(),
    }
}

fn signed(v: Option<f64>) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v:+.3}"),
        _ => "n/a".into(),
    }
}

/// Path of `target` relative to the folder `base`, with `/` separators (both are made
/// absolute first; `..` is used where needed). Falls back to `target` as given.
fn relative_link(target: &Path, base: &Path) -> String {
    let abs = |p: &Path| {
        p.canonicalize()
            .ok()
            .or_else(|| std::env::current_dir().ok().map(|c| c.join(p)))
    };
    let (Some(t), Some(b)) = (abs(target), abs(base)) else {
        return target.display().to_string();
    };
    let tc: Vec<Component> = t.components().collect();
    let bc: Vec<Component> = b.components().collect();
    let common = tc.iter().zip(&bc).take_while(|(x, y)| x == y).count();
    if common == 0 {
        return target.display().to_string();
    }
    let mut parts: Vec<String> = std::iter::repeat_n("..".to_string(), bc.len() - common).collect();
    parts.extend(
        tc[common..]
            .iter()
            .map(|c| c.as_os_str().to_string_lossy().into_owned()),
    );
    parts.join("/")
}

/// A Markdown image link, in `<...>` when the path holds spaces or parentheses.
fn image_link(alt: &str, link: &str) -> String {
    if link.contains([' ', '(', ')']) {
        format!("![{alt}](<{link}>)")
    } else {
        format!("![{alt}]({link})")
    }
}

/// Sort key of a figure file stem: group curves, the all-methods curves, the same for the
/// decisions, then the policies.
fn figure_rank(stem: &str) -> (u8, String) {
    let rank = match stem {
        "curves-all" => 1,
        "decisions-all" => 3,
        "action-policy" => 4,
        "duration-policy" => 5,
        "duration-slice" => 7,
        s if s.starts_with("curves-") => 0,
        s if s.starts_with("decisions-") => 2,
        s if s.starts_with("action-slice") => 6,
        _ => 8,
    };
    (rank, stem.to_string())
}

/// The PNG figures of `results`: drawn now (when `opts.render_figures`) or found on disk.
fn figure_pngs(results: &Results, opts: &FigureOptions) -> Result<Vec<PathBuf>, AnalysisError> {
    let mut pngs: Vec<PathBuf> = if opts.render_figures {
        plot_results(results, opts)?
            .into_iter()
            .filter(|p| p.extension().is_some_and(|e| e == "png"))
            .collect()
    } else {
        let dir = results.dir.join(&opts.figures_subdir);
        match std::fs::read_dir(&dir) {
            Ok(entries) => entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e == "png"))
                .collect(),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => return Err(AnalysisError::io(&dir, e)),
        }
    };
    pngs.sort_by_key(|p| {
        figure_rank(
            &p.file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default(),
        )
    });
    Ok(pngs)
}

fn figure_alt(setting: &str, png: &Path, results: &Results, opts: &FigureOptions) -> String {
    let ungrouped = crate::plot::ungrouped_label(&opts.group_methods(&results.methods));
    let stem = png
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let group = |slug: &str| {
        opts.groups
            .iter()
            .find(|g| g.slug() == slug)
            .map(|g| g.label.clone())
            .unwrap_or_else(|| slug.to_string())
    };
    let what = match stem.as_str() {
        "curves-all" => format!("learning curves, {} vs {ungrouped}", opts.reference),
        "decisions-all" => format!("decisions per episode, {} vs {ungrouped}", opts.reference),
        "action-policy" => format!("action policy of {}", opts.reference),
        "duration-policy" => format!("duration policy of {}", opts.reference),
        "duration-slice" => format!("mean duration of {} on a slice", opts.reference),
        s if s.starts_with("action-slice") => {
            format!("greedy action of {} on a slice", opts.reference)
        }
        s => {
            if let Some(slug) = s.strip_prefix("curves-") {
                format!("learning curves, {} vs {}", opts.reference, group(slug))
            } else if let Some(slug) = s.strip_prefix("decisions-") {
                format!(
                    "decisions per episode, {} vs {}",
                    opts.reference,
                    group(slug)
                )
            } else {
                s.to_string()
            }
        }
    };
    format!("{setting}: {what}")
}

fn seeds_text(results: &Results) -> String {
    let seeds = results.seeds();
    match (seeds.first(), seeds.last()) {
        (Some(a), Some(b)) if seeds.len() as u64 == b - a + 1 && seeds.len() > 1 => {
            format!("{} seeds ({a}–{b})", seeds.len())
        }
        (Some(_), _) => format!(
            "{} seed{} ({})",
            seeds.len(),
            if seeds.len() == 1 { "" } else { "s" },
            seeds
                .iter()
                .map(u64::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        ),
        _ => "no seeds".into(),
    }
}

const PAIRING_NOTE: &str =
    "Paired t-test over seeds (pairs by seed): it is the test that applies, \
because every method runs seed k with the same seed's random streams, so the pairs share their \
randomness. Welch's t-test (unpaired, unequal variances) is shown as a check. Difference = \
reference − method; two-sided p-values; a t-test needs at least 2 pairs (n/a otherwise).";

fn failures_section(out: &mut String, setting: Option<&str>, results: &Results) {
    if results.failures.is_empty() {
        return;
    }
    let _ = write!(out, "\nFailed runs");
    if let Some(s) = setting {
        let _ = write!(out, " ({s})");
    }
    out.push_str(": ");
    let items: Vec<String> = results
        .failures
        .iter()
        .map(|f| {
            let error: String = f.error.chars().take(120).collect();
            let after = match f.iterations_done {
                1 => " after 1 iteration".to_string(),
                n => format!(" after {n} iterations"),
            };
            format!(
                "{} seed {}{after} ({})",
                f.method,
                f.seed,
                error.replace('|', "/")
            )
        })
        .collect();
    out.push_str(&items.join("; "));
    out.push('\n');
}

fn comparisons_rows(
    out: &mut String,
    setting: Option<&str>,
    cmps: &[Comparison],
    opts: &FigureOptions,
) {
    for c in cmps {
        if let Some(s) = setting {
            let _ = write!(out, "| {s} ");
        }
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} |",
            c.method,
            c.pairs,
            signed(c.mean_diff()),
            test_cells(c.paired.as_ref()),
            test_cells(c.welch.as_ref()),
            c.verdict(&opts.reference, opts.alpha)
        );
    }
}

fn comparisons_header(out: &mut String, with_setting: bool) {
    if with_setting {
        out.push_str("| setting ");
    }
    out.push_str(
        "| method | pairs | mean diff | paired t | df | p | Welch t | df | p | better |\n",
    );
    if with_setting {
        out.push_str("|---");
    }
    out.push_str("|---|---:|---:|---:|---:|---:|---:|---:|---:|---|\n");
}

fn write_report(path: &Path, text: &str) -> Result<PathBuf, AnalysisError> {
    write_atomic(path, text.as_bytes())?;
    Ok(path.to_path_buf())
}

/// What the returns, decisions and ticks are, for the paragraph under the title.
fn measures_text(decisions: bool) -> &'static str {
    if decisions {
        "Returns are the per-seed evaluation mean returns of the final policies (greedy: the \
         most probable action, or the mean action for continuous actions, and the mean \
         duration; stochastic: sampled), mean ± std over seeds (n − 1). Decisions are the \
         policy's decisions per episode (each picks an action and how long to hold it) and \
         ticks the environment steps per episode, from the same evaluations."
    } else {
        "Returns are the per-seed evaluation mean returns of the final policies (greedy: the \
         most probable action, or the mean action for continuous actions, and the mean \
         duration; stochastic: sampled), mean ± std over seeds (n − 1)."
    }
}

/// One line about the task (`None` for a folder without a manifest).
fn task_text(task: Option<&TaskFacts>, tau_max: u32) -> Option<String> {
    let task = task?;
    let mut parts = Vec::new();
    if !task.env.trim().is_empty() {
        parts.push(task.env.trim().to_string());
    }
    let names = |n: usize| {
        (0..n)
            .map(|i| task.action_name(i))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match &task.action_space {
        ActionSpace::Discrete { n } => {
            parts.push(format!("{n} discrete actions ({})", names(*n)));
        }
        ActionSpace::Continuous { low, high } => {
            let bounds: Vec<String> = low
                .iter()
                .zip(high)
                .map(|(l, h)| {
                    format!(
                        "[{}, {}]",
                        crate::plot::format_tick(*l),
                        crate::plot::format_tick(*h)
                    )
                })
                .collect();
            parts.push(format!(
                "continuous actions ({}) in {}",
                names(low.len()),
                bounds.join(" × ")
            ));
        }
    }
    parts.push(format!("durations 1..{tau_max} steps"));
    Some(parts.join("; "))
}

/// Header and alignment rows of a final-returns table, one block of columns per setting.
fn finals_header(out: &mut String, settings: &[Option<&str>], decisions: bool) {
    let mut cols = vec!["seeds", "greedy return", "stochastic return"];
    if decisions {
        cols.extend(["greedy decisions", "stochastic decisions", "greedy ticks"]);
    }
    out.push_str("| method |");
    for s in settings {
        for c in &cols {
            match s {
                Some(s) => {
                    let _ = write!(out, " {s} {c} |");
                }
                None => {
                    let _ = write!(out, " {c} |");
                }
            }
        }
    }
    out.push_str("\n|---|");
    for _ in settings {
        for _ in &cols {
            out.push_str("---:|");
        }
    }
    out.push('\n');
}

/// The cells of one method in one setting (`n/a` throughout when the setting lacks it).
fn finals_cells(out: &mut String, f: Option<&FinalReturns>, decisions: bool) {
    let cells = match f {
        Some(f) => {
            let mut c = vec![f.seeds_cell()];
            c.extend(f.value_cells(decisions));
            c
        }
        None => vec!["n/a".to_string(); if decisions { 6 } else { 3 }],
    };
    for c in cells {
        let _ = write!(out, " {c} |");
    }
}

fn method_cell(m: &str, opts: &FigureOptions) -> String {
    if m == opts.reference {
        format!("**{m}**")
    } else {
        m.to_string()
    }
}

/// Write `dir/report.md` for one results folder: the task, final returns (greedy and
/// stochastic, mean ± std over seeds) with the decisions and ticks per episode, failed runs,
/// the reference method tested against every other method (paired and Welch's t-tests over
/// seeds), the reference's learned durations, the episodes to `opts.threshold` (when it is
/// set), the fits (fallbacks and how the GP fits stopped, when the manifest records them),
/// and the figures (drawn into `dir/figures/`
/// unless `opts.render_figures` is false) as relative image links.
///
/// Needs `eval.csv` and, to draw figures, `curves.csv`; `policy.csv`, `summary.json` and
/// `manifest.json` are optional.
pub fn report_dir(dir: &Path, opts: &FigureOptions) -> Result<PathBuf, AnalysisError> {
    let results = load_results(dir)?;
    results.require_eval()?;
    let pngs = figure_pngs(&results, opts)?;
    let task = ResolvedTask::new(&results, opts);
    let finals = final_returns(&results);
    let decisions = finals.iter().any(FinalReturns::has_decisions);
    let mut out = String::new();
    let title = opts
        .report_title
        .clone()
        .unwrap_or_else(|| format!("Results: {}", results.name));
    let _ = writeln!(out, "# {title}\n");
    let _ = writeln!(
        out,
        "Results folder `{}`: {} methods, {}; reference method `{}`. {}",
        results.name,
        results.methods.len(),
        seeds_text(&results),
        opts.reference,
        measures_text(decisions)
    );
    if let Some(t) = task_text(results.task(), task.tau_max) {
        let _ = writeln!(out, "\nTask: {t}.");
    }
    failures_section(&mut out, None, &results);

    out.push_str("\n## Final returns\n\n");
    finals_header(&mut out, &[None], decisions);
    for f in &finals {
        let _ = write!(out, "| {} |", method_cell(&f.method, opts));
        finals_cells(&mut out, Some(f), decisions);
        out.push('\n');
    }

    let _ = writeln!(
        out,
        "\n## {} against each method ({} returns)\n\n{PAIRING_NOTE}\n",
        opts.reference,
        opts.test_mode.as_str()
    );
    let cmps = compare_to_reference(&results, opts);
    if cmps.is_empty() {
        out.push_str("No other method.\n");
    } else {
        comparisons_header(&mut out, false);
        comparisons_rows(&mut out, None, &cmps, opts);
    }

    out.push_str("\n## Interquartile means, medians and probabilities of improvement\n\n");
    aggregates_section(&mut out, &results, opts);

    let _ = writeln!(out, "\n## Learned durations of {}\n", opts.reference);
    durations_section(&mut out, &results, opts);

    if let Some(threshold) = opts.threshold {
        efficiency_section(&mut out, &results, threshold);
    }

    fits_section(&mut out, &results);

    out.push_str("\n## Figures\n\n");
    if pngs.is_empty() {
        out.push_str("No figures.\n");
    }
    for png in &pngs {
        let _ = writeln!(
            out,
            "{}\n",
            image_link(
                &figure_alt(&results.name, png, &results, opts),
                &relative_link(png, dir)
            )
        );
    }
    out.push_str(opts.appendix.as_deref().unwrap_or_default());
    write_report(&dir.join(REPORT_FILE), &out)
}

/// Write `root/report.md`: one page covering several settings (each a results folder, named
/// by the first element of its pair), e.g. the paper's settings 1 and 2. It holds each
/// setting's task, one final-returns table with a block of columns per setting (seeds,
/// greedy and stochastic returns, and the decisions and ticks per episode), the t-tests of
/// the reference against every method per setting, the reference's learned durations per
/// setting, and every setting's figures (drawn into `<setting>/figures/` unless
/// `opts.render_figures` is false) as image links relative to `root`.
pub fn report_study(
    root: &Path,
    settings: &[(&str, &Path)],
    opts: &FigureOptions,
) -> Result<PathBuf, AnalysisError> {
    if settings.is_empty() {
        return Err(AnalysisError::InvalidArgument(
            "a study needs at least one setting".into(),
        ));
    }
    std::fs::create_dir_all(root).map_err(|e| AnalysisError::io(root, e))?;
    let mut loaded: Vec<(&str, Results, Vec<PathBuf>)> = Vec::new();
    for (name, dir) in settings {
        let results = load_results(dir)?;
        results.require_eval()?;
        let pngs = figure_pngs(&results, opts)?;
        loaded.push((name, results, pngs));
    }
    let finals: Vec<BTreeMap<String, FinalReturns>> = loaded
        .iter()
        .map(|(_, r, _)| {
            final_returns(r)
                .into_iter()
                .map(|f| (f.method.clone(), f))
                .collect()
        })
        .collect();
    let decisions = finals
        .iter()
        .flat_map(BTreeMap::values)
        .any(FinalReturns::has_decisions);
    let mut out = String::new();
    let title = opts
        .report_title
        .clone()
        .unwrap_or_else(|| format!("Results: {}", crate::data::folder_name(root)));
    let _ = writeln!(out, "# {title}\n");
    let described: Vec<String> = loaded
        .iter()
        .map(|(name, r, _)| {
            format!(
                "{name} (`{}`: {} methods, {})",
                relative_link(&r.dir, root),
                r.methods.len(),
                seeds_text(r)
            )
        })
        .collect();
    let _ = writeln!(
        out,
        "Settings: {}. Reference method `{}`. {}",
        described.join("; "),
        opts.reference,
        measures_text(decisions)
    );
    let tasks: Vec<String> = loaded
        .iter()
        .filter_map(|(name, r, _)| {
            let tau_max = ResolvedTask::new(r, opts).tau_max;
            task_text(r.task(), tau_max).map(|t| format!("- {name}: {t}."))
        })
        .collect();
    if !tasks.is_empty() {
        let _ = writeln!(out, "\nTasks:\n\n{}", tasks.join("\n"));
    }
    for (name, r, _) in &loaded {
        failures_section(&mut out, Some(name), r);
    }

    // Final returns: methods in order of first appearance over the settings.
    let mut methods: Vec<String> = Vec::new();
    for (_, r, _) in &loaded {
        for m in &r.methods {
            if !methods.contains(m) {
                methods.push(m.clone());
            }
        }
    }
    out.push_str("\n## Final returns\n\n");
    let names: Vec<Option<&str>> = loaded.iter().map(|(n, _, _)| Some(*n)).collect();
    finals_header(&mut out, &names, decisions);
    for m in &methods {
        let _ = write!(out, "| {} |", method_cell(m, opts));
        for f in &finals {
            finals_cells(&mut out, f.get(m), decisions);
        }
        out.push('\n');
    }

    let _ = writeln!(
        out,
        "\n## {} against each method ({} returns)\n\n{PAIRING_NOTE}\n",
        opts.reference,
        opts.test_mode.as_str()
    );
    comparisons_header(&mut out, true);
    for (name, r, _) in &loaded {
        comparisons_rows(&mut out, Some(name), &compare_to_reference(r, opts), opts);
    }

    for (name, r, _) in &loaded {
        let _ = writeln!(
            out,
            "\n## Interquartile means, medians and probabilities of improvement: {name}\n"
        );
        aggregates_section(&mut out, r, opts);
    }
    out.push_str("\n## Across settings: normalised scores and performance profile\n\n");
    let settings: Vec<(&str, &Results)> = loaded.iter().map(|(n, r, _)| (*n, r)).collect();
    study_aggregates_section(&mut out, &settings, &methods, opts);

    let _ = writeln!(
        out,
        "\n## Learned durations of {}\n\nDuration policy mean (rounded and clipped to \
         1..tau_max as the policy does, then averaged over seeds).\n",
        opts.reference
    );
    for (name, r, _) in &loaded {
        study_durations_section(&mut out, name, r, opts);
    }

    out.push_str("## Figures\n");
    for (name, r, pngs) in &loaded {
        let _ = writeln!(out, "\n### {name}\n");
        if pngs.is_empty() {
            out.push_str("No figures.\n");
        }
        for png in pngs {
            let _ = writeln!(
                out,
                "{}\n",
                image_link(&figure_alt(name, png, r, opts), &relative_link(png, root))
            );
        }
    }
    out.push_str(opts.appendix.as_deref().unwrap_or_default());
    write_report(&root.join(REPORT_FILE), &out)
}
