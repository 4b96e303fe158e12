//! What a checker reports: every check it made, by name, passed or failed with a detail
//! message; and the recorder the checkers build a report with.

use std::fmt;
use std::panic::{catch_unwind, AssertUnwindSafe};

/// One named check of a [`CheckReport`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Check {
    /// What was checked (e.g. `reset determinism`).
    pub name: String,
    /// Whether it held.
    pub passed: bool,
    /// What was found: the first problems of a failed check; a short summary, or why it did
    /// not apply, for a passed one.
    pub detail: String,
}

/// What a checker found: every check it made, in order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CheckReport {
    /// What was checked (an environment's `[env]` table, a policy's type and task).
    pub subject: String,
    /// The checks, in the order they were made.
    pub checks: Vec<Check>,
}

impl CheckReport {
    /// Whether every check passed.
    pub fn is_ok(&self) -> bool {
        self.checks.iter().all(|c| c.passed)
    }

    /// The failed checks.
    pub fn failures(&self) -> Vec<&Check> {
        self.checks.iter().filter(|c| !c.passed).collect()
    }

    /// The check named `name`, if it was made.
    pub fn get(&self, name: &str) -> Option<&Check> {
        self.checks.iter().find(|c| c.name == name)
    }
}

impl fmt::Display for CheckReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let failed = self.failures().len();
        if failed == 0 {
            writeln!(
                f,
                "{}: all {} checks passed",
                self.subject,
                self.checks.len()
            )?;
        } else {
            writeln!(
                f,
                "{}: {failed} of {} checks failed",
                self.subject,
                self.checks.len()
            )?;
        }
        for c in &self.checks {
            let mark = if c.passed { "ok  " } else { "FAIL" };
            if c.detail.is_empty() {
                writeln!(f, "  {mark} {}", c.name)?;
            } else {
                writeln!(f, "  {mark} {}: {}", c.name, c.detail)?;
            }
        }
        Ok(())
    }
}

/// One check being recorded.
pub(crate) struct Entry {
    name: String,
    /// The first problems found (a failed check has at least one).
    problems: Vec<String>,
    /// Problems beyond those kept.
    dropped: usize,
    /// The detail of a passed check.
    note: String,
}

/// Builds a report check by check; problems of one check are collected (capped, deduplicated).
pub(crate) struct Recorder {
    subject: String,
    entries: Vec<Entry>,
}

impl Recorder {
    pub(crate) fn new(subject: String) -> Self {
        Recorder {
            subject,
            entries: Vec::new(),
        }
    }

    fn entry(&mut self, name: &str) -> &mut Entry {
        let i = match self.entries.iter().position(|e| e.name == name) {
            Some(i) => i,
            None => {
                self.entries.push(Entry {
                    name: name.to_string(),
                    problems: Vec::new(),
                    dropped: 0,
                    note: String::new(),
                });
                self.entries.len() - 1
            }
        };
        &mut self.entries[i]
    }

    /// Starts check `name` (it is reported, passed unless a problem is recorded).
    pub(crate) fn start(&mut self, name: &str) {
        self.entry(name);
    }

    pub(crate) fn fail(&mut self, name: &str, problem: impl Into<String>) {
        const KEPT: usize = 8;
        let problem = problem.into();
        let e = self.entry(name);
        if e.problems.contains(&problem) {
            return;
        }
        if e.problems.len() < KEPT {
            e.problems.push(problem);
        } else {
            e.dropped += 1;
        }
    }

    pub(crate) fn note(&mut self, name: &str, note: impl Into<String>) {
        self.entry(name).note = note.into();
    }

    /// Drops the checks among `names` that recorded nothing (they were not run).
    pub(crate) fn discard_untouched(&mut self, names: &[&str]) {
        self.entries.retain(|e| {
            !(names.contains(&e.name.as_str()) && e.problems.is_empty() && e.note.is_empty())
        });
    }

    pub(crate) fn failed(&self, name: &str) -> bool {
        self.entries
            .iter()
            .any(|e| e.name == name && !e.problems.is_empty())
    }

    pub(crate) fn finish(self) -> CheckReport {
        const SHOWN: usize = 4;
        let checks = self
            .entries
            .into_iter()
            .map(|e| {
                if e.problems.is_empty() {
                    return Check {
                        name: e.name,
                        passed: true,
                        detail: e.note,
                    };
                }
                let more = e.problems.len().saturating_sub(SHOWN) + e.dropped;
                let mut detail = e
                    .problems
                    .iter()
                    .take(SHOWN)
                    .cloned()
                    .collect::<Vec<_>>()
                    .join("; ");
                if more > 0 {
                    detail.push_str(&format!("; and {more} more"));
                }
                Check {
                    name: e.name,
                    passed: false,
                    detail,
                }
            })
            .collect();
        CheckReport {
            subject: self.subject,
            checks,
        }
    }
}

/// Run `f`, turning a panic into an error message.
pub(crate) fn guarded<T>(what: &str, f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| {
        let msg = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "(no message)".into());
        format!("{what} panicked: {msg}")
    })
}
