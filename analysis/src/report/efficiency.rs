//! The sample-efficiency section of a folder's report: per method, the episodes until the
//! runs' training batch mean return first reached a threshold ([`crate::efficiency`]).

use crate::data::Results;
use crate::efficiency::episodes_to_threshold;
use std::fmt::Write as _;

/// The section (with its heading) for `threshold`; without `curves.csv` it says so.
pub(super) fn efficiency_section(out: &mut String, results: &Results, threshold: f64) {
    let _ = writeln!(out, "\n## Episodes to a training return of {threshold}\n");
    let Some(curves) = &results.curves else {
        out.push_str("No `curves.csv`: no training returns.\n");
        return;
    };
    out.push_str(
        "Episodes sampled until a run's training batch mean return first reached the threshold \
         (from `curves.csv`), median over seeds; a seed that never reached it counts as never \
         (`-`), and a median over more than half such seeds is `not reached`.\n\n\
         | method | median episodes | seeds that reached it | per seed |\n\
         |---|---:|---:|---|\n",
    );
    for m in episodes_to_threshold(curves, &results.methods, threshold) {
        let median = m
            .median
            .map_or_else(|| "not reached".to_string(), |e| format!("{e:.0}"));
        let per_seed: Vec<String> = m
            .per_seed
            .iter()
            .map(|(_, e)| e.map_or_else(|| "-".to_string(), |e| e.to_string()))
            .collect();
        let _ = writeln!(
            out,
            "| {} | {median} | {} / {} | {} |",
            m.method,
            m.reached(),
            m.per_seed.len(),
            per_seed.join(", ")
        );
    }
}
