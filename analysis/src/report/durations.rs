//! The learned-durations section of the reports: the reference's durations at a few states
//! of a 1-D task ([`crate::durations`]), or for a task of several inputs its policy slices
//! ([`crate::slices`]), one row per seed saying which slice the figures show.

use super::num;
use crate::data::Results;
use crate::durations::{learned_durations, LearnedDurations, StateDurations};
use crate::options::FigureOptions;
use crate::slices::{choice_text, input_name, policy_slices, PolicySlice};
use gpstps_format::{SliceChoice, TaskFacts};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// The learned-durations section of one folder's report (after its heading): the durations
/// at a few states of a 1-D task, else the slices of a task of several inputs.
pub(super) fn durations_section(out: &mut String, results: &Results, opts: &FigureOptions) {
    match learned_durations(results, opts) {
        Some(d) => {
            let _ = writeln!(
                out,
                "Duration policy mean at a few states (rounded and clipped to 1..{} as the \
                 policy does, then averaged over seeds).\n",
                d.tau_max
            );
            durations_table(out, &d);
            if let Some(t) = per_seed_text(&d) {
                let _ = writeln!(out, "\n{t}.");
            }
        }
        None => {
            if !slices_section(out, results, opts) {
                let _ = writeln!(
                    out,
                    "No duration policy of `{}` in policy.csv or policy-slice.csv.",
                    opts.reference
                );
            }
        }
    }
}

/// The learned durations of the setting `name` in a study's report.
pub(super) fn study_durations_section(
    out: &mut String,
    name: &str,
    results: &Results,
    opts: &FigureOptions,
) {
    match learned_durations(results, opts) {
        Some(d) => {
            let _ = writeln!(out, "{name} (tau_max {}):\n", d.tau_max);
            durations_table(out, &d);
            match per_seed_text(&d) {
                Some(t) => {
                    let _ = writeln!(out, "\n{name}: {t}.\n");
                }
                None => out.push('\n'),
            }
        }
        None => {
            let mut slices = String::new();
            if slices_section(&mut slices, results, opts) {
                let _ = writeln!(out, "{name}:\n\n{slices}");
            } else {
                let _ = writeln!(
                    out,
                    "{name}: no duration policy of `{}` in policy.csv or policy-slice.csv.\n",
                    opts.reference
                );
            }
        }
    }
}

fn state_label(s: &StateDurations) -> String {
    match s.used {
        Some(u) if (u - s.requested).abs() > 1e-6 => format!(
            "{} (grid {})",
            crate::plot::format_tick(s.requested),
            crate::plot::format_tick(u)
        ),
        _ => crate::plot::format_tick(s.requested),
    }
}

/// The per-seed durations sentence (`None` without a per-seed state).
fn per_seed_text(d: &LearnedDurations) -> Option<String> {
    let state = d.per_seed_state_used.or(d.per_seed_state)?;
    let state = crate::plot::format_tick(state);
    let per_seed: Vec<String> = d
        .per_seed
        .iter()
        .map(|(seed, v)| {
            format!(
                "{seed}: {}",
                v.map(|v| v.to_string()).unwrap_or("n/a".into())
            )
        })
        .collect();
    let mut counts: BTreeMap<u32, usize> = BTreeMap::new();
    for v in d.per_seed.iter().filter_map(|(_, v)| *v) {
        *counts.entry(v).or_default() += 1;
    }
    let counts: Vec<String> = counts.iter().map(|(v, n)| format!("{v} × {n}")).collect();
    Some(format!(
        "Duration at s = {state} per seed (seed: steps) {}; counts {}",
        per_seed.join(", "),
        counts.join(", ")
    ))
}

fn durations_table(out: &mut String, d: &LearnedDurations) {
    out.push_str("| state s |");
    for s in &d.states {
        let _ = write!(out, " {} |", state_label(s));
    }
    out.push_str("\n|---|");
    for _ in &d.states {
        out.push_str("---:|");
    }
    out.push_str("\n| duration, rounded (mean over seeds) |");
    for s in &d.states {
        let _ = write!(
            out,
            " {} |",
            if s.n == 0 {
                "n/a".into()
            } else {
                num(s.rounded_mean, 2)
            }
        );
    }
    out.push_str("\n| duration before rounding (mean ± std) |");
    for s in &d.states {
        let _ = write!(
            out,
            " {} |",
            if s.n == 0 {
                "n/a".into()
            } else {
                format!("{} ± {}", num(s.raw.0, 2), num(s.raw.1, 2))
            }
        );
    }
    let label = d
        .action_label
        .as_deref()
        .filter(|_| d.states.iter().any(|s| s.p_action1.is_finite()));
    if let Some(label) = label {
        let _ = write!(out, "\n| {} (mean over seeds) |", label.replace('|', "/"));
        for s in &d.states {
            let _ = write!(out, " {} |", num(s.p_action1, 2));
        }
    }
    out.push('\n');
}

/// The sentence before the slice tables: how the slices are made.
const SLICE_NOTE: &str = "The task's observation has several inputs, so the policies are shown \
on a slice through the two inputs that matter most: those with the shortest lengthscales of the \
action policy relative to their spread over the visited states (else of the duration policy, \
else the two of widest spread), each other input held at its median over the states the \
run's greedy evaluation decided at. Durations are before rounding.";

/// A slice's "chosen by" cell.
fn choice_cell(choice: SliceChoice) -> &'static str {
    match choice {
        SliceChoice::ActionLengthscales => "action policy's lengthscales",
        SliceChoice::DurationLengthscales => "duration policy's lengthscales",
        SliceChoice::VisitedSpread => "widest spread",
    }
}

/// The table of the reference's slices, one row per seed: which slice, how it was chosen,
/// where the other inputs are held, the durations over it and the greedy actions' shares.
fn slices_table(out: &mut String, slices: &[PolicySlice], task: Option<&TaskFacts>) {
    out.push_str(
        "| seed | slice (x, y) | chosen by | other inputs held at | duration mean (min – max) \
         | greedy action (share of the slice) |\n|---:|---|---|---|---:|---|\n",
    );
    for s in slices {
        let held: Vec<String> = s
            .held()
            .iter()
            .map(|(i, v)| format!("{} = {}", input_name(*i), crate::plot::format_tick(*v)))
            .collect();
        let (lo, mean, hi) = s.duration_spread();
        let shares: Vec<String> = s
            .action_shares()
            .iter()
            .map(|(a, share)| {
                format!(
                    "{} {:.0} %",
                    crate::task::action_name(task, *a).replace('|', "/"),
                    100.0 * share
                )
            })
            .collect();
        let _ = writeln!(
            out,
            "| {} | {}, {} | {} | {} | {} ({} – {}) | {} |",
            s.seed,
            input_name(s.inputs[0]),
            input_name(s.inputs[1]),
            choice_cell(s.chosen_by),
            if held.is_empty() {
                "none".into()
            } else {
                held.join(", ")
            },
            num(mean, 2),
            num(lo, 2),
            num(hi, 2),
            if shares.is_empty() {
                "n/a (continuous)".into()
            } else {
                shares.join(", ")
            }
        );
    }
}

/// The learned-durations text of a folder with slices of the reference (`false`: none).
fn slices_section(out: &mut String, results: &Results, opts: &FigureOptions) -> bool {
    let slices = policy_slices(results, &opts.reference);
    if slices.is_empty() {
        return false;
    }
    let shown: Vec<String> = slices
        .iter()
        .take(opts.slice_seeds.max(1))
        .map(|s| s.seed.to_string())
        .collect();
    let seeds = if shown.len() == 1 { "seed" } else { "seeds" };
    let _ = writeln!(
        out,
        "{SLICE_NOTE} The slice figures show {seeds} {}.\n",
        shown.join(", ")
    );
    slices_table(out, &slices, results.task());
    let choices: Vec<&str> = slices.iter().map(|s| choice_text(s.chosen_by)).collect();
    if let Some(first) = choices.first() {
        if choices.iter().all(|c| c == first) {
            let _ = writeln!(out, "\nEvery seed's inputs are chosen by {first}.");
        }
    }
    true
}
