//! Options for figures and reports: the reference method, the method groups and the layout.

use crate::data::EvalMode;

/// A group of methods compared with the reference method in one learning-curve figure,
/// selected by a name prefix.
#[derive(Clone, Debug, PartialEq)]
pub struct MethodGroup {
    /// Human-readable label, used in titles and (through [`MethodGroup::slug`]) in file names.
    pub label: String,
    /// Methods whose name starts with this prefix belong to the group.
    pub prefix: String,
}

impl MethodGroup {
    /// A group labelled `label` holding the methods whose name starts with `prefix`.
    pub fn new(label: impl Into<String>, prefix: impl Into<String>) -> Self {
        MethodGroup {
            label: label.into(),
            prefix: prefix.into(),
        }
    }

    /// Whether `method` belongs to the group.
    pub fn matches(&self, method: &str) -> bool {
        method.starts_with(&self.prefix)
    }

    /// The label as a file-name fragment: lower case, runs of other characters than ASCII
    /// letters and digits turned into one `-` (`"fixed duration"` gives `fixed-duration`).
    pub fn slug(&self) -> String {
        slugify(&self.label)
    }
}

/// Lower-case `text`, turning every run of non-alphanumeric ASCII characters into one `-`
/// (trimmed at both ends; `group` when nothing is left).
pub fn slugify(text: &str) -> String {
    let mut out = String::new();
    for c in text.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.is_empty() && !out.ends_with('-') {
            out.push('-');
        }
    }
    while out.ends_with('-') {
        out.pop();
    }
    if out.is_empty() {
        out.push_str("group");
    }
    out
}

/// Options of [`plot_dir`](crate::plot_dir), [`report_dir`](crate::report_dir) and
/// [`report_study`](crate::report_study). [`FigureOptions::default`] groups the methods like
/// the paper study and takes every task-specific label, duration limit and state from the
/// results folder (see [`ResolvedTask`](crate::task::ResolvedTask)).
#[derive(Clone, Debug, PartialEq)]
pub struct FigureOptions {
    /// The method every other one is compared with, and whose policies are plotted
    /// (default `gpstps`).
    pub reference: String,
    /// Method groups, each drawn in its own learning-curve figure `curves-<slug>` against the
    /// reference (default: "fixed duration" = prefix `gpps-`, "NN" = prefix `nn-`). A method
    /// belongs to the first group that matches; a group with no method present is skipped;
    /// methods in no group go into `curves-all` (also drawn when it would be the only curve
    /// figure, so that a single-method run still gets one).
    pub groups: Vec<MethodGroup>,
    /// Image width in pixels (default 1000).
    pub width: u32,
    /// Image height in pixels (default 600).
    pub height: u32,
    /// Text put before every figure title (default `None`: the experiment's name, i.e.
    /// `summary.json`'s `name` or else the folder's name).
    pub title_prefix: Option<String>,
    /// Label of the action-probability axis and report row (default `None`:
    /// `P(<name of action 1>)` with the task's action names, `P(action 1)` without them).
    /// A continuous-action task has no such figure or row whatever this says.
    pub action_label: Option<String>,
    /// Draw thin per-seed lines under the mean in the duration-policy figure (default true).
    pub per_seed_duration_lines: bool,
    /// For a task whose observation has two inputs or more, the slice figures show the
    /// reference's first this many seeds, one panel each (default 4).
    pub slice_seeds: usize,
    /// Sub-folder of the results folder that receives the figures (default `figures`).
    pub figures_subdir: String,
    /// Whether the report functions (re)draw the figures before linking them (default true;
    /// when false, the figures already on disk are linked).
    pub render_figures: bool,
    /// States at which the report lists the reference method's learned durations; the nearest
    /// grid state is used (default `None`: about 7 evenly spaced tidy states across the task's
    /// policy grid, else its 1-D observation range, else the states of `policy.csv`; see
    /// [`tidy_states`](crate::task::tidy_states)).
    pub report_states: Option<Vec<f64>>,
    /// The state whose rounded duration the report lists per seed (default `None`: the first
    /// report state).
    pub duration_state: Option<f64>,
    /// Durations are rounded and clipped to `1..=tau_max` as the policies do (default `None`:
    /// the task's `tau_max`, else the largest rounded duration in `policy.csv`, else 6).
    pub tau_max: Option<u32>,
    /// Evaluation mode that the t-tests compare (default greedy).
    pub test_mode: EvalMode,
    /// Significance level used to word the "better" column (default 0.05).
    pub alpha: f64,
    /// Report title (default: `Results: NAME` with the experiment's name for one folder, the
    /// root folder's name for a study).
    pub report_title: Option<String>,
    /// How the reports' confidence intervals are drawn (default: 10,000 stratified
    /// resamples of seed 0, 95%).
    pub bootstrap: crate::aggregate::Bootstrap,
    /// A training return: [`report_dir`](crate::report_dir) adds the episodes until each
    /// method's training batch mean first reached it (default `None`: no such section).
    pub threshold: Option<f64>,
    /// Markdown put at the end of the report, after the figures (default `None`): sections
    /// the caller computes from the same folders, such as `stps diagnose`'s findings.
    pub appendix: Option<String>,
}

impl Default for FigureOptions {
    fn default() -> Self {
        FigureOptions {
            reference: "gpstps".into(),
            groups: vec![
                MethodGroup::new("fixed duration", "gpps-"),
                MethodGroup::new("NN", "nn-"),
            ],
            width: 1000,
            height: 600,
            title_prefix: None,
            action_label: None,
            per_seed_duration_lines: true,
            slice_seeds: 4,
            figures_subdir: "figures".into(),
            render_figures: true,
            report_states: None,
            duration_state: None,
            tau_max: None,
            test_mode: EvalMode::Greedy,
            alpha: 0.05,
            report_title: None,
            bootstrap: crate::aggregate::Bootstrap::default(),
            threshold: None,
            appendix: None,
        }
    }
}

/// How the methods of an experiment split into the learning-curve figures.
#[derive(Clone, Debug, PartialEq)]
pub struct MethodGrouping {
    /// Whether the reference method is among the methods.
    pub has_reference: bool,
    /// Each configured group with its methods present (possibly none), in method order.
    pub groups: Vec<(MethodGroup, Vec<String>)>,
    /// Methods other than the reference that belong to no group.
    pub ungrouped: Vec<String>,
}

impl FigureOptions {
    /// Split `methods` (in their order) into the configured groups.
    pub fn group_methods(&self, methods: &[String]) -> MethodGrouping {
        let mut groups: Vec<(MethodGroup, Vec<String>)> = self
            .groups
            .iter()
            .map(|g| (g.clone(), Vec::new()))
            .collect();
        let mut ungrouped = Vec::new();
        for m in methods.iter().filter(|m| **m != self.reference) {
            match groups.iter_mut().find(|(g, _)| g.matches(m)) {
                Some((_, members)) => members.push(m.clone()),
                None => ungrouped.push(m.clone()),
            }
        }
        MethodGrouping {
            has_reference: methods.contains(&self.reference),
            groups,
            ungrouped,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slugs() {
        assert_eq!(slugify("fixed duration"), "fixed-duration");
        assert_eq!(slugify("NN"), "nn");
        assert_eq!(slugify("  H = 10 / 100 "), "h-10-100");
        assert_eq!(slugify("--"), "group");
    }

    #[test]
    fn grouping() {
        let opts = FigureOptions::default();
        let methods: Vec<String> = ["gpstps", "gpps-d1", "nn-stps-h10", "random", "gpps-d2"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let g = opts.group_methods(&methods);
        assert!(g.has_reference);
        assert_eq!(g.groups[0].1, vec!["gpps-d1", "gpps-d2"]);
        assert_eq!(g.groups[1].1, vec!["nn-stps-h10"]);
        assert_eq!(g.ungrouped, vec!["random"]);
    }
}
