//! The fits section of a folder's report: per method, the policy fits that fell back and
//! how the GP fits stopped, summed over the finished runs of `manifest.json`.

use crate::data::Results;
use gpstps_format::FitOutcomes;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// One method's fit counts over its finished runs.
#[derive(Default)]
struct MethodFits {
    runs: usize,
    fallbacks: usize,
    outcomes: FitOutcomes,
}

/// The section (with its heading), or nothing when the folder's manifest records no fit at
/// all (no manifest, or one written before the counts existed).
pub(super) fn fits_section(out: &mut String, results: &Results) {
    let Some(manifest) = &results.manifest else {
        return;
    };
    let mut per_method: BTreeMap<&str, MethodFits> = BTreeMap::new();
    for run in &manifest.runs {
        let m = per_method.entry(run.method.as_str()).or_default();
        m.runs += 1;
        m.fallbacks += run.fit_fallbacks;
        m.outcomes.add(&run.fit_outcomes);
    }
    if per_method
        .values()
        .all(|m| m.fallbacks == 0 && m.outcomes.is_empty())
    {
        return;
    }
    out.push_str(
        "\n## Fits\n\nEvery policy fit of the runs: those that fell back (kept the previous \
         policy), and how the GP fits stopped (action, duration and value function together), \
         from `manifest.json`; \"at a bound\": fits that ended with a lengthscale or the kernel \
         variance at one of its bounds.\n\n\
         | method | runs | fallbacks | GP fits | converged | at max_iters | stopped by the line \
         search | evaluations per fit | at a bound |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    let order = results
        .methods
        .iter()
        .map(String::as_str)
        .filter(|m| per_method.contains_key(m));
    for method in order {
        let m = &per_method[method];
        let o = &m.outcomes;
        let per_fit = o.evaluations_per_fit_text();
        let _ = writeln!(
            out,
            "| {method} | {} | {} | {} | {} | {} | {} | {per_fit} | {} |",
            m.runs,
            m.fallbacks,
            o.fits(),
            o.converged,
            o.max_iters,
            o.line_search,
            o.at_bound
        );
    }
    let budget_bound: Vec<String> = per_method
        .iter()
        .filter(|(_, m)| m.outcomes.mostly_at_max_iters())
        .map(|(name, m)| format!("{name} ({} of {})", m.outcomes.max_iters, m.outcomes.fits()))
        .collect();
    if !budget_bound.is_empty() {
        let _ = writeln!(
            out,
            "\nMost GP fits of {} stopped at `max_iters`: their budget, not the stopping rule, \
             ended them (raise `max_iters`, or loosen `tolerance_grad`/`tolerance_cost`, in \
             the GP's `optimiser` table).",
            budget_bound.join(", ")
        );
    }
}
