//! Public checkers for environments and policies, in the spirit of Gymnasium's `check_env`:
//! [`check_env`] for an [`EnvSpec`] and the environments it builds, [`check_policies`] (or
//! [`check_action_policy`], [`check_duration_policy`]) for policies against a task.
//!
//! Each returns a [`CheckReport`]: every check it made, by name, passed or failed with a
//! detail message. The checkers know no concrete task or policy; what a task promises beyond
//! the traits (a random start, observation bounds, a Markov state) is said in the options.
//! A panic inside the checked implementation is caught (`std::panic::catch_unwind`) and
//! reported as a failure of the check it happened in; the panic message is still printed by
//! the panic hook.

use crate::env::{Action, ActionSpace, EnvSpec, Environment, Step, TickContext};
use crate::error::EnvError;
use crate::learner::Agent;
use crate::policy::{round_duration, DecisionData, DurationPolicy, Policy, TaskInfo};
use crate::rng::{stream_rng, StpsRng};
use ndarray::Array2;
use rand::{RngExt, SeedableRng};
use std::fmt;
use std::panic::{catch_unwind, AssertUnwindSafe};

// ---------------------------------------------------------------------------------------
// Reports
// ---------------------------------------------------------------------------------------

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

/// The report of [`check_env`].
pub type EnvCheckReport = CheckReport;
/// The report of [`check_policies`], [`check_action_policy`] and [`check_duration_policy`].
pub type PolicyCheckReport = CheckReport;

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
struct Entry {
    name: String,
    /// The first problems found (a failed check has at least one).
    problems: Vec<String>,
    /// Problems beyond those kept.
    dropped: usize,
    /// The detail of a passed check.
    note: String,
}

/// Builds a report check by check; problems of one check are collected (capped, deduplicated).
struct Recorder {
    subject: String,
    entries: Vec<Entry>,
}

impl Recorder {
    fn new(subject: String) -> Self {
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
    fn start(&mut self, name: &str) {
        self.entry(name);
    }

    fn fail(&mut self, name: &str, problem: impl Into<String>) {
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

    fn note(&mut self, name: &str, note: impl Into<String>) {
        self.entry(name).note = note.into();
    }

    /// Drops the checks among `names` that recorded nothing (they were not run).
    fn discard_untouched(&mut self, names: &[&str]) {
        self.entries.retain(|e| {
            !(names.contains(&e.name.as_str()) && e.problems.is_empty() && e.note.is_empty())
        });
    }

    fn failed(&self, name: &str) -> bool {
        self.entries
            .iter()
            .any(|e| e.name == name && !e.problems.is_empty())
    }

    fn finish(self) -> CheckReport {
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
fn guarded<T>(what: &str, f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| {
        let msg = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "(no message)".into());
        format!("{what} panicked: {msg}")
    })
}

/// An action drawn uniformly from `space`.
fn sample_action(space: &ActionSpace, rng: &mut StpsRng) -> Action {
    match space {
        ActionSpace::Discrete { n } => Action::Discrete(rng.random_range(0..(*n).max(1))),
        ActionSpace::Continuous { low, high } => Action::Continuous(
            low.iter()
                .zip(high)
                .map(|(&l, &h)| if l < h { rng.random_range(l..h) } else { l })
                .collect(),
        ),
    }
}

// ---------------------------------------------------------------------------------------
// Environments
// ---------------------------------------------------------------------------------------

/// What the declared observation range ([`Environment::observation_range`]) means for one
/// observation dimension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObservationLimit {
    /// A true bound (Gymnasium's observation box): every observation lies inside.
    Bound,
    /// Only the lower end is a bound; the upper end is a plotting limit.
    Floor,
    /// A plotting range only (the trait's documented meaning): nothing is checked.
    Plot,
}

/// How the first observation depends on the reset seed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum StartKind {
    /// Drawn at random (or read through noise): different seeds must give different starts.
    Random,
    /// The same for every seed.
    Fixed,
    /// Not checked (the number of distinct starts is reported).
    #[default]
    Unchecked,
}

/// Settings of [`check_env`], and what the task promises beyond the traits.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvCheckOptions {
    /// Offset of the seeds of the random action plans.
    pub seed: u64,
    /// Reset seeds `0..reset_seeds` whose starts are compared.
    pub reset_seeds: u64,
    /// Episodes run under random actions (seeds `0..episodes`), twice each.
    pub episodes: u64,
    /// An episode that has not ended (terminated or truncated) after this many ticks fails
    /// `episodes end`.
    pub max_ticks: usize,
    /// Segments of the random plans last `1..=max_duration` ticks, with the tick contexts
    /// the engine would give.
    pub max_duration: u32,
    /// How the start depends on the seed.
    pub start: StartKind,
    /// What the observation range means, one entry per observation dimension; `None`: a
    /// plotting range only.
    pub limits: Option<Vec<ObservationLimit>>,
    /// Allowed excess over a declared bound (e.g. rounding by a quantiser).
    pub slack: f64,
    /// The next step is a function of `state()` and the action alone (no random stream or
    /// memory outside the state): a fresh instance put in a reported state must step exactly
    /// as the original (`state transfer`).
    pub markov: bool,
}

impl Default for EnvCheckOptions {
    fn default() -> Self {
        EnvCheckOptions {
            seed: 0,
            reset_seeds: 50,
            episodes: 4,
            max_ticks: 5000,
            max_duration: 3,
            start: StartKind::Unchecked,
            limits: None,
            slack: 0.0,
            markov: false,
        }
    }
}

/// The checks [`check_env`] makes, in report order.
pub const ENV_CHECKS: [&str; 21] = [
    "describe",
    "make",
    "action space",
    "action names",
    "observation range",
    "observation length",
    "finite observations",
    "declared bounds",
    "finite rewards",
    "reset determinism",
    "seed dependence",
    "episode determinism",
    "sampled actions accepted",
    "episodes end",
    "step after the end",
    "bad actions",
    "refused actions change nothing",
    "malformed tick contexts",
    "segment protocol",
    "state round trip",
    "state transfer",
];

/// Check an environment spec and the environments it builds; return a report naming each
/// check ([`ENV_CHECKS`]).
///
/// * `describe` is not empty; `make` builds (if not, nothing else is checked);
/// * `action space` is well formed (`n >= 1`; finite `low <= high` of one length);
///   `action names` has one non-empty name per action (discrete) or dimension (continuous);
///   `observation range`, if declared, is finite with `lo <= hi`, of the observation's length;
/// * every observation, at reset and at every step, has `observation_dim` entries
///   (`observation length`), all finite (`finite observations`), inside the range where
///   [`EnvCheckOptions::limits`] declare it a bound (`declared bounds`); every reward is
///   finite (`finite rewards`);
/// * `reset determinism`: `reset(seed)` gives the same start on a fresh and a used instance
///   and when repeated; `seed dependence`: different seeds give different starts
///   ([`StartKind::Random`]) or the same one ([`StartKind::Fixed`]);
/// * `episode determinism`: the same seed and actions give the same episode on a used and a
///   fresh instance; `sampled actions accepted`: actions drawn from the action space are never
///   refused; `episodes end`: every episode ends, terminated or truncated (both may hold),
///   within [`EnvCheckOptions::max_ticks`]; `step after the end` is an error;
/// * `bad actions` (out of range, of the wrong kind or length, non-finite) are refused with
///   [`EnvError::BadAction`], and `refused actions change nothing` in the episode;
/// * the episodes above step through segments of random durations (`1..=max_duration`) with
///   the tick contexts the engine gives; `malformed tick contexts` are refused or ignored,
///   never a panic; `segment protocol`: a segment started while another runs is either
///   ignored or refused (as by a task that tracks segments with
///   [`crate::env::check_segment`]), and a refused one leaves the episode as it was;
/// * when `state()` is `Some`: `state round trip` (setting the state an instance reports, at
///   segment boundaries, leaves its episode unchanged, and `state()` then returns it), and with
///   [`EnvCheckOptions::markov`], `state transfer` (a fresh instance put in that state steps
///   as the original does).
///
/// No panic escapes: one inside the environment fails the check it happened in.
///
/// ```
/// use gpstps_core::check::{check_env, EnvCheckOptions};
/// use gpstps_core::simple::CounterTask;
///
/// let spec = CounterTask { terminate_after: 0, truncate_after: 20, nan_at: None, actions: 2 };
/// let report = check_env(&spec, &EnvCheckOptions::default());
/// // The counter is a test double: it accepts steps after its end.
/// assert!(!report.get("step after the end").unwrap().passed, "{report}");
/// println!("{report}");
/// ```
pub fn check_env(spec: &dyn EnvSpec, options: &EnvCheckOptions) -> EnvCheckReport {
    let subject = match serde_json::to_string(&SpecRef(spec)) {
        Ok(json) => format!("environment {json}"),
        Err(_) => format!("environment {spec:?}"),
    };
    let mut c = EnvChecker {
        spec,
        o: options,
        r: Recorder::new(subject),
        dim: 0,
        space: ActionSpace::Discrete { n: 1 },
        range: None,
    };
    c.run();
    c.r.finish()
}

/// Serialises a `&dyn EnvSpec` (serde implements it for the boxed form only).
struct SpecRef<'a>(&'a dyn EnvSpec);

impl serde::Serialize for SpecRef<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        serde::Serialize::serialize(self.0, s)
    }
}

/// A segment of a pre-drawn plan: the action and its duration.
type Plan = Vec<(Action, u32)>;

/// The context of tick `k` (from 0) of a segment of `tau` ticks starting at `tick - k`.
fn ctx(tick: usize, k: u32, tau: u32) -> TickContext {
    TickContext {
        tick,
        starts_segment: k == 0,
        remaining: tau - k,
        segment_duration: tau,
    }
}

/// Bad actions for `space`.
fn bad_actions(space: &ActionSpace) -> Vec<Action> {
    match space {
        ActionSpace::Discrete { n } => vec![
            Action::Discrete(*n),
            Action::Discrete(usize::MAX),
            Action::Continuous(vec![0.0]),
            Action::Continuous(vec![]),
        ],
        ActionSpace::Continuous { low, .. } => {
            let d = low.len();
            vec![
                Action::Discrete(0),
                Action::Continuous(vec![]),
                Action::Continuous(vec![0.0; d + 1]),
                Action::Continuous(vec![f64::NAN; d]),
                Action::Continuous(vec![f64::INFINITY; d]),
                Action::Continuous(vec![f64::NEG_INFINITY; d]),
            ]
        }
    }
}

struct EnvChecker<'a> {
    spec: &'a dyn EnvSpec,
    o: &'a EnvCheckOptions,
    r: Recorder,
    dim: usize,
    space: ActionSpace,
    /// The declared range, when it is well formed.
    range: Option<(Vec<f64>, Vec<f64>)>,
}

impl EnvChecker<'_> {
    /// A fresh environment, or `None` (recorded under `check`).
    fn make(&mut self, check: &str) -> Option<Box<dyn Environment>> {
        match guarded("make()", || self.spec.make()) {
            Ok(Ok(env)) => Some(env),
            Ok(Err(e)) => {
                self.r.fail(check, format!("make() failed: {e}"));
                None
            }
            Err(p) => {
                self.r.fail(check, p);
                None
            }
        }
    }

    /// `env.reset(seed)`, its observation checked; `None` on a panic (recorded under `check`).
    fn reset(&mut self, check: &str, env: &mut dyn Environment, seed: u64) -> Option<Vec<f64>> {
        match guarded(&format!("reset({seed})"), || env.reset(seed)) {
            Ok(obs) => {
                self.observation(&format!("reset({seed})"), &obs);
                Some(obs)
            }
            Err(p) => {
                self.r.fail(check, p);
                None
            }
        }
    }

    fn plan(&self, seed: u64) -> Plan {
        let mut rng = StpsRng::seed_from_u64(self.o.seed.wrapping_add(seed));
        let longest = self.o.max_duration.max(1);
        (0..self.o.max_ticks)
            .map(|_| {
                (
                    sample_action(&self.space, &mut rng),
                    rng.random_range(1..=longest),
                )
            })
            .collect()
    }

    fn observation(&mut self, where_: &str, obs: &[f64]) {
        if obs.len() != self.dim {
            self.r.fail(
                "observation length",
                format!(
                    "{where_}: observation has {} entries, observation_dim is {}",
                    obs.len(),
                    self.dim
                ),
            );
            return;
        }
        if obs.iter().any(|v| !v.is_finite()) {
            self.r.fail(
                "finite observations",
                format!("{where_}: observation {obs:?} is not finite"),
            );
            return;
        }
        let (Some((lo, hi)), Some(limits)) = (&self.range, &self.o.limits) else {
            return;
        };
        if limits.len() != self.dim {
            return;
        }
        let s = self.o.slack;
        let mut out = Vec::new();
        for (i, &v) in obs.iter().enumerate() {
            let below = matches!(limits[i], ObservationLimit::Bound | ObservationLimit::Floor)
                && v < lo[i] - s;
            let above = limits[i] == ObservationLimit::Bound && v > hi[i] + s;
            if below || above {
                out.push(format!(
                    "{where_}: observation[{i}] = {v} outside the declared range [{}, {}]",
                    lo[i], hi[i]
                ));
            }
        }
        for problem in out {
            self.r.fail("declared bounds", problem);
        }
    }

    /// Step `env` through `plan` from `reset(seed)` to the end of the episode, checking every
    /// observation and reward; `at_boundary(checker, env, segment)` runs before each segment
    /// starts. Returns the reset observation and the steps, or `None` if the episode could not
    /// be completed (recorded).
    fn episode(
        &mut self,
        env: &mut dyn Environment,
        seed: u64,
        plan: &Plan,
        mut at_boundary: impl FnMut(&mut Self, &mut dyn Environment, usize),
    ) -> Option<(Vec<f64>, Vec<Step>)> {
        let first = self.reset("sampled actions accepted", env, seed)?;
        let mut steps = Vec::new();
        let mut tick = 0;
        for (j, (action, tau)) in plan.iter().enumerate() {
            at_boundary(self, env, j);
            for k in 0..*tau {
                let context = ctx(tick, k, *tau);
                let step = match guarded("step", || env.step(action, &context)) {
                    Ok(Ok(step)) => step,
                    Ok(Err(e)) => {
                        self.r.fail(
                            "sampled actions accepted",
                            format!(
                                "seed {seed}, tick {tick}: sampled action {action} refused: {e}"
                            ),
                        );
                        return None;
                    }
                    Err(p) => {
                        self.r.fail(
                            "sampled actions accepted",
                            format!("seed {seed}, tick {tick}: {p}"),
                        );
                        return None;
                    }
                };
                tick += 1;
                self.observation(&format!("seed {seed}, tick {tick}"), &step.observation);
                if !step.reward.is_finite() {
                    self.r.fail(
                        "finite rewards",
                        format!("seed {seed}, tick {tick}: reward {}", step.reward),
                    );
                }
                let done = step.terminated || step.truncated;
                steps.push(step);
                if done {
                    return Some((first, steps));
                }
                if tick >= self.o.max_ticks {
                    self.r.fail(
                        "episodes end",
                        format!(
                            "seed {seed}: no end (terminated or truncated) after {} ticks",
                            self.o.max_ticks
                        ),
                    );
                    return None;
                }
            }
        }
        self.r.fail(
            "episodes end",
            format!("seed {seed}: no end after {tick} ticks"),
        );
        None
    }

    fn run(&mut self) {
        self.r.start("describe");
        match guarded("describe()", || self.spec.describe()) {
            Ok(d) if d.trim().is_empty() => self.r.fail("describe", "describe() is empty"),
            Ok(d) => self.r.note("describe", d),
            Err(p) => self.r.fail("describe", p),
        }
        self.r.start("make");
        let Some(mut env) = self.make("make") else {
            return;
        };
        for name in &ENV_CHECKS[2..] {
            self.r.start(name);
        }
        if !self.facts(env.as_mut()) {
            // The dynamic checks need a usable action space: they are left out, not passed.
            self.r.discard_untouched(&ENV_CHECKS[5..]);
            return;
        }
        let Some(mut fresh) = self.make("reset determinism") else {
            return;
        };
        self.starts(env.as_mut(), fresh.as_mut());
        self.episodes(env.as_mut(), fresh.as_mut());
        self.bad_input(env.as_mut());
        self.state(env.as_mut(), fresh.as_mut());
    }

    /// The static facts: action space, names, observation dimension and range. Returns
    /// whether the environment is usable for the dynamic checks.
    fn facts(&mut self, env: &mut dyn Environment) -> bool {
        let facts = guarded("observation_dim(), action_space()", || {
            (env.observation_dim(), env.action_space())
        });
        let (dim, space) = match facts {
            Ok(f) => f,
            Err(p) => {
                self.r.fail("action space", p);
                return false;
            }
        };
        self.dim = dim;
        let usable = match &space {
            ActionSpace::Discrete { n } if *n == 0 => {
                self.r.fail("action space", "Discrete { n: 0 }");
                false
            }
            ActionSpace::Continuous { low, high }
                if low.is_empty()
                    || low.len() != high.len()
                    || low
                        .iter()
                        .zip(high)
                        .any(|(l, h)| !(l.is_finite() && h.is_finite() && l <= h)) =>
            {
                self.r.fail(
                    "action space",
                    format!("bad continuous action space {low:?} .. {high:?}"),
                );
                false
            }
            _ => true,
        };
        self.r.note("action space", format!("{space:?}"));
        self.space = space;
        match guarded("action_names()", || env.action_names()) {
            Ok(names) => {
                let want = match &self.space {
                    ActionSpace::Discrete { n } => *n,
                    ActionSpace::Continuous { low, .. } => low.len(),
                };
                if names.len() != want {
                    self.r.fail(
                        "action names",
                        format!(
                            "{} names {names:?}, the action space has {want}",
                            names.len()
                        ),
                    );
                } else if names.iter().any(|n| n.trim().is_empty()) {
                    self.r
                        .fail("action names", format!("an empty name in {names:?}"));
                } else {
                    self.r.note("action names", names.join(", "));
                }
            }
            Err(p) => self.r.fail("action names", p),
        }
        match guarded("observation_range()", || env.observation_range()) {
            Ok(None) => self.r.note("observation range", "not declared"),
            Ok(Some((lo, hi))) => {
                if lo.len() != dim || hi.len() != dim {
                    self.r.fail(
                        "observation range",
                        format!(
                            "lengths {} and {}, observation_dim is {dim}",
                            lo.len(),
                            hi.len()
                        ),
                    );
                } else if lo
                    .iter()
                    .zip(&hi)
                    .any(|(l, h)| !(l.is_finite() && h.is_finite() && l <= h))
                {
                    self.r.fail(
                        "observation range",
                        format!("{lo:?} .. {hi:?} is not finite with lo <= hi"),
                    );
                } else {
                    self.r
                        .note("observation range", format!("{lo:?} .. {hi:?}"));
                    self.range = Some((lo, hi));
                }
            }
            Err(p) => self.r.fail("observation range", p),
        }
        if dim == 0 {
            self.r.fail("observation length", "observation_dim is 0");
        }
        self.r
            .note("observation length", format!("observation_dim {dim}"));
        match &self.o.limits {
            Some(limits) => self.r.note("declared bounds", format!("{limits:?}")),
            None => self.r.note(
                "declared bounds",
                "not applicable: the options declare the range a plotting range",
            ),
        }
        if let Some(limits) = &self.o.limits {
            if limits.len() != dim {
                let n = limits.len();
                self.r.fail(
                    "declared bounds",
                    format!("the options give {n} limits, observation_dim is {dim}"),
                );
            } else if self.range.is_none() {
                self.r.fail(
                    "declared bounds",
                    "the options declare limits, the environment no (valid) observation range",
                );
            }
        }
        usable
    }

    fn starts(&mut self, env: &mut dyn Environment, fresh: &mut dyn Environment) {
        let mut starts: Vec<Vec<f64>> = Vec::new();
        for s in 0..self.o.reset_seeds {
            let Some(obs) = self.reset("reset determinism", env, s) else {
                return;
            };
            let Some(other) = self.reset("reset determinism", fresh, s) else {
                return;
            };
            if other != obs {
                self.r.fail(
                    "reset determinism",
                    format!("reset({s}) differs between two instances: {obs:?} and {other:?}"),
                );
            }
            let Some(again) = self.reset("reset determinism", env, s) else {
                return;
            };
            if again != obs {
                self.r.fail(
                    "reset determinism",
                    format!("reset({s}) differs when repeated: {obs:?} and {again:?}"),
                );
            }
            starts.push(obs);
        }
        let distinct = starts
            .iter()
            .enumerate()
            .filter(|(i, o)| !starts[..*i].contains(o))
            .count();
        let n = starts.len();
        match self.o.start {
            StartKind::Random if distinct < 2 => self.r.fail(
                "seed dependence",
                format!("every one of {n} seeds gives the same start; the task starts at random"),
            ),
            StartKind::Fixed if distinct > 1 => self.r.fail(
                "seed dependence",
                format!("{distinct} different starts over {n} seeds; the task starts the same way"),
            ),
            _ => self.r.note(
                "seed dependence",
                format!("{distinct} distinct starts over {n} seeds"),
            ),
        }
    }

    fn episodes(&mut self, env: &mut dyn Environment, fresh: &mut dyn Environment) {
        let mut lengths = Vec::new();
        for seed in 0..self.o.episodes {
            let plan = self.plan(1000 + seed);
            // `env` has run other episodes, `fresh` was just reset with another seed.
            self.reset("episode determinism", fresh, seed + 77);
            let a = self.episode(env, seed, &plan, |_, _, _| {});
            let b = self.episode(fresh, seed, &plan, |_, _, _| {});
            let (Some(a), Some(b)) = (a, b) else {
                continue;
            };
            if a != b {
                let tick =
                    a.1.iter()
                        .zip(&b.1)
                        .position(|(x, y)| x != y)
                        .unwrap_or(a.1.len().min(b.1.len()));
                self.r.fail(
                    "episode determinism",
                    format!(
                        "seed {seed}: the same seed and actions gave different episodes \
                         from tick {tick} on"
                    ),
                );
            }
            let Some(last) = a.1.last() else {
                continue;
            };
            lengths.push(a.1.len());
            let tick = a.1.len();
            let action = plan[0].0.clone();
            let (terminated, truncated) = (last.terminated, last.truncated);
            match guarded("a step after the end", || {
                env.step(&action, &ctx(tick, 0, 1))
            }) {
                Ok(Ok(_)) => self.r.fail(
                    "step after the end",
                    format!(
                        "seed {seed}: a step after the episode ended (terminated {terminated}, \
                         truncated {truncated}) was accepted"
                    ),
                ),
                Ok(Err(_)) => {}
                Err(p) => self.r.fail("step after the end", p),
            }
        }
        self.r
            .note("episodes end", format!("episode lengths {lengths:?}"));
    }

    fn bad_input(&mut self, env: &mut dyn Environment) {
        let plan0 = self.plan(5);
        let Some(mut twin) = self.make("refused actions change nothing") else {
            return;
        };
        if self.reset("bad actions", env, 3).is_none()
            || self.reset("bad actions", twin.as_mut(), 3).is_none()
        {
            return;
        }
        for bad in bad_actions(&self.space) {
            match guarded("step", || env.step(&bad, &ctx(0, 0, 1))) {
                Ok(Ok(_)) => self
                    .r
                    .fail("bad actions", format!("bad action {bad} accepted")),
                Ok(Err(EnvError::BadAction { .. })) => {}
                Ok(Err(other)) => self.r.fail(
                    "bad actions",
                    format!("bad action {bad}: expected EnvError::BadAction, got `{other}`"),
                ),
                Err(p) => self.r.fail("bad actions", format!("bad action {bad}: {p}")),
            }
        }
        let good = plan0[0].0.clone();
        let malformed = [
            TickContext {
                tick: 0,
                starts_segment: true,
                remaining: 0,
                segment_duration: 0,
            },
            TickContext {
                tick: 0,
                starts_segment: false,
                remaining: u32::MAX,
                segment_duration: u32::MAX,
            },
            TickContext {
                tick: 1,
                starts_segment: false,
                remaining: u32::MAX,
                segment_duration: 5,
            },
            TickContext {
                tick: usize::MAX,
                starts_segment: true,
                remaining: u32::MAX,
                segment_duration: 3,
            },
        ];
        // Malformed contexts: an error or ignored (tasks that do not read the context), never
        // a panic. A long segment is opened first, so that continuing contexts meet a running
        // one.
        for (i, bad_ctx) in malformed.iter().enumerate() {
            let Some(mut probe) = self.make("malformed tick contexts") else {
                return;
            };
            if self
                .reset("malformed tick contexts", probe.as_mut(), 3)
                .is_none()
            {
                continue;
            }
            let opened = guarded("step", || probe.step(&good, &ctx(0, 0, 5)));
            if let Err(p) = opened {
                self.r.fail("segment protocol", p);
                continue;
            }
            if let Err(p) = guarded("a malformed tick context", || probe.step(&good, bad_ctx)) {
                self.r.fail(
                    "malformed tick contexts",
                    format!("context {i} {bad_ctx:?}: {p}"),
                );
            }
        }
        // A new segment while one runs: refused by tasks that track segments (and then the
        // episode goes on as if it was never tried), ignored by the others.
        let Some(mut probe) = self.make("segment protocol") else {
            return;
        };
        let Some(mut twin2) = self.make("segment protocol") else {
            return;
        };
        if self.reset("segment protocol", probe.as_mut(), 4).is_some()
            && self.reset("segment protocol", twin2.as_mut(), 4).is_some()
        {
            let first = guarded("step", || {
                (
                    probe.step(&good, &ctx(0, 0, 3)),
                    twin2.step(&good, &ctx(0, 0, 3)),
                )
            });
            match first {
                Ok((Ok(_), Ok(_))) => {
                    let early = guarded("a segment started early", || {
                        probe.step(&good, &ctx(1, 0, 2))
                    });
                    match early {
                        Ok(Err(_)) => {
                            let next = guarded("step", || {
                                (
                                    probe.step(&good, &ctx(1, 1, 3)),
                                    twin2.step(&good, &ctx(1, 1, 3)),
                                )
                            });
                            match next {
                                Ok((a, b)) if format!("{a:?}") == format!("{b:?}") => {
                                    self.r.note(
                                        "segment protocol",
                                        "segments tracked: an early start is refused",
                                    );
                                }
                                Ok((a, b)) => self.r.fail(
                                    "segment protocol",
                                    format!(
                                        "after a refused early segment start the next step is \
                                         {a:?}, without it {b:?}"
                                    ),
                                ),
                                Err(p) => self.r.fail("segment protocol", p),
                            }
                        }
                        Ok(Ok(_)) => self.r.note(
                            "segment protocol",
                            "segments not tracked: an early start is accepted",
                        ),
                        Err(p) => self.r.fail("segment protocol", p),
                    }
                }
                Ok((a, b)) => self.r.fail(
                    "segment protocol",
                    format!("the first tick of a 3-tick segment was refused: {a:?} / {b:?}"),
                ),
                Err(p) => self.r.fail("segment protocol", p),
            }
        }
        let after_bad = guarded("step", || env.step(&good, &ctx(0, 0, 1)));
        let clean = guarded("step", || twin.step(&good, &ctx(0, 0, 1)));
        match (after_bad, clean) {
            (Ok(Ok(a)), Ok(Ok(b))) if a == b => {}
            (a, b) => self.r.fail(
                "refused actions change nothing",
                format!("after refused actions the next step is {a:?}, without them {b:?}"),
            ),
        }
    }

    fn state(&mut self, env: &mut dyn Environment, fresh: &mut dyn Environment) {
        let has_state = match guarded("state()", || env.state()) {
            Ok(s) => s.is_some(),
            Err(p) => {
                self.r.fail("state round trip", p);
                return;
            }
        };
        if !has_state {
            self.r
                .note("state round trip", "not applicable: state() is None");
            self.r
                .note("state transfer", "not applicable: state() is None");
            return;
        }
        if !self.o.markov {
            self.r.note(
                "state transfer",
                "not applicable: the options do not declare the task Markov in its state",
            );
        }
        let markov = self.o.markov;
        let mut compared = 0usize;
        let mut restored = 0usize;
        for seed in 0..self.o.episodes {
            let plan = self.plan(2000 + seed);
            let Some(mut other) = self.make("state transfer") else {
                return;
            };
            let mut cross: Vec<(usize, Vec<f64>, Result<Step, String>)> = Vec::new();
            // At each segment boundary of `env`: set the state it reports (a no-op, it must
            // be) and, for Markov tasks, put a fresh instance in that state and record its
            // next tick.
            let a = self.episode(env, seed, &plan, |c, e, j| {
                let s = match guarded("state()", || e.state()) {
                    Ok(Some(s)) => s,
                    Ok(None) => {
                        c.r.fail(
                            "state round trip",
                            format!("segment {j}: state() became None"),
                        );
                        return;
                    }
                    Err(p) => {
                        c.r.fail("state round trip", p);
                        return;
                    }
                };
                if markov && j % 3 == 1 {
                    let next = guarded("set_state on a fresh instance", || {
                        other.reset(seed + 500);
                        match other.set_state(&s) {
                            Ok(()) => other
                                .step(&plan[j].0, &ctx(0, 0, 1))
                                .map_err(|e| e.to_string()),
                            Err(e) => Err(format!("set_state refused: {e}")),
                        }
                    })
                    .unwrap_or_else(Err);
                    cross.push((j, s.clone(), next));
                }
                restored += 1;
                match guarded("set_state", || e.set_state(&s).map(|()| e.state())) {
                    Ok(Ok(after)) => {
                        if after.as_ref() != Some(&s) {
                            c.r.fail(
                                "state round trip",
                                format!("segment {j}: state() after set_state({s:?}) is {after:?}"),
                            );
                        }
                    }
                    Ok(Err(err)) => c.r.fail(
                        "state round trip",
                        format!("segment {j}: set_state({s:?}) refused: {err}"),
                    ),
                    Err(p) => c.r.fail("state round trip", p),
                }
            });
            let b = self.episode(fresh, seed, &plan, |_, _, _| {});
            let (Some(a), Some(b)) = (a, b) else {
                continue;
            };
            if a != b {
                let tick =
                    a.1.iter()
                        .zip(&b.1)
                        .position(|(x, y)| x != y)
                        .unwrap_or(a.1.len().min(b.1.len()));
                self.r.fail(
                    "state round trip",
                    format!(
                        "seed {seed}: set_state(state()) at segment boundaries changed the \
                         episode from tick {tick} on: {:?} instead of {:?}",
                        a.1.get(tick),
                        b.1.get(tick)
                    ),
                );
                continue;
            }
            // The tick after each recorded boundary, in the untouched episode `b`.
            let mut tick = 0;
            let mut boundary_tick = Vec::new();
            for (_, tau) in &plan {
                boundary_tick.push(tick);
                tick += *tau as usize;
                if tick >= b.1.len() {
                    break;
                }
            }
            for (j, s, next) in cross {
                let Some(&t) = boundary_tick.get(j) else {
                    continue;
                };
                let Some(want) = b.1.get(t) else { continue };
                compared += 1;
                match next {
                    // The tick counter is not part of the state: compare all but the
                    // truncation flag.
                    Ok(got) => {
                        if got.observation != want.observation
                            || got.reward != want.reward
                            || got.terminated != want.terminated
                        {
                            self.r.fail(
                                "state transfer",
                                format!(
                                    "seed {seed}, segment {j}: a fresh instance set to {s:?} \
                                     steps to {got:?}, the original to {want:?}"
                                ),
                            );
                        }
                    }
                    Err(e) => self
                        .r
                        .fail("state transfer", format!("seed {seed}, segment {j}: {e}")),
                }
            }
        }
        self.r.note(
            "state round trip",
            format!("set_state(state()) at {restored} segment boundaries"),
        );
        if markov {
            self.r
                .note("state transfer", format!("{compared} states transferred"));
        }
    }
}

// ---------------------------------------------------------------------------------------
// Policies
// ---------------------------------------------------------------------------------------

/// Settings of the policy checkers.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyCheckOptions {
    /// Seed of the test observations, the synthetic data and the sampling streams.
    pub seed: u64,
    /// Where the test observations are drawn (uniformly), one `(low, high)` pair of vectors of
    /// the observation's length; `None`: `[-2, 2]` in every dimension.
    pub observation_range: Option<(Vec<f64>, Vec<f64>)>,
    /// Number of test observations.
    pub observations: usize,
    /// Samples drawn at one observation to compare sampled frequencies with
    /// [`Policy::probabilities`].
    pub frequency_samples: usize,
    /// Also fit the policy to [`synthetic_decisions`] and repeat every acting check on the
    /// fitted policy (names end in `after fit`).
    pub fit: bool,
    /// Rows of the synthetic data.
    pub fit_rows: usize,
}

impl Default for PolicyCheckOptions {
    fn default() -> Self {
        PolicyCheckOptions {
            seed: 0,
            observation_range: None,
            observations: 12,
            frequency_samples: 2000,
            fit: true,
            fit_rows: 40,
        }
    }
}

/// Weighted decisions for fitting a policy in a check: `rows` observations drawn from `range`
/// (`[-2, 2]` by default), actions drawn uniformly from the task's space, durations uniformly
/// from `1..=tau_max`, and weights that favour one action and duration per region of the
/// first observation dimension (every seventh weight is 0, as a learner's data has them).
pub fn synthetic_decisions(
    task: &TaskInfo,
    range: Option<&(Vec<f64>, Vec<f64>)>,
    rows: usize,
    seed: u64,
) -> DecisionData {
    let mut rng = stream_rng(seed, &[0xDA7A]);
    let d = task.observation_dim;
    let mut obs = Vec::with_capacity(rows * d);
    let mut actions = Vec::with_capacity(rows);
    let mut durations = Vec::with_capacity(rows);
    let mut weights = Vec::with_capacity(rows);
    let tau_max = task.tau_max.max(1);
    for i in 0..rows {
        let o = observation(d, range, &mut rng);
        let s = o.first().copied().unwrap_or(0.0);
        let a = sample_action(&task.action_space, &mut rng);
        let tau = rng.random_range(1..=tau_max);
        // Region 0 (s < 0) favours action 0 (or a low action) and short durations.
        let high = s >= 0.0;
        let good_action = match (&task.action_space, &a) {
            (ActionSpace::Discrete { n }, Action::Discrete(k)) => {
                *k == if high { n.saturating_sub(1) } else { 0 }
            }
            (ActionSpace::Continuous { low, high: hi }, Action::Continuous(v)) => {
                match (low.first(), hi.first(), v.first()) {
                    (Some(l), Some(h), Some(x)) => (*x >= (l + h) / 2.0) == high,
                    _ => false,
                }
            }
            _ => false,
        };
        let good_duration = (tau > tau_max / 2) == high;
        let w = if i % 7 == 6 {
            0.0
        } else {
            0.1 + 2.0 * f64::from(u8::from(good_action)) + f64::from(u8::from(good_duration))
        };
        obs.extend(o);
        actions.push(a);
        durations.push(tau);
        weights.push(w);
    }
    DecisionData {
        observations: Array2::from_shape_vec((rows, d), obs)
            .expect("rows * observation_dim values"),
        actions,
        durations,
        weights,
    }
}

/// A test observation drawn uniformly from `range` (default `[-2, 2]^d`).
fn observation(d: usize, range: Option<&(Vec<f64>, Vec<f64>)>, rng: &mut StpsRng) -> Vec<f64> {
    (0..d)
        .map(|i| {
            let (l, h) = match range {
                Some((lo, hi)) if i < lo.len() && i < hi.len() => (lo[i], hi[i]),
                _ => (-2.0, 2.0),
            };
            if l < h && l.is_finite() && h.is_finite() {
                rng.random_range(l..h)
            } else if l.is_finite() {
                l
            } else {
                0.0
            }
        })
        .collect()
}

fn type_name<T: serde::Serialize + ?Sized>(value: &T) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v.get("type").and_then(|t| t.as_str()).map(str::to_string))
        .unwrap_or_else(|| "(unnamed)".into())
}

fn task_summary(task: &TaskInfo) -> String {
    format!(
        "observation_dim {}, {:?}, tau_max {}",
        task.observation_dim, task.action_space, task.tau_max
    )
}

/// Whether `a` lies in `space`, bounds included.
fn in_space(space: &ActionSpace, a: &Action) -> bool {
    match (space, a) {
        (ActionSpace::Discrete { n }, Action::Discrete(i)) => i < n,
        (ActionSpace::Continuous { low, high }, Action::Continuous(v)) => {
            v.len() == low.len()
                && v.iter()
                    .zip(low.iter().zip(high))
                    .all(|(x, (l, h))| x.is_finite() && l <= x && x <= h)
        }
        _ => false,
    }
}

/// Observations of the wrong length for a task with observation length `d`.
fn wrong_lengths(d: usize) -> Vec<usize> {
    let mut v = vec![d + 1, 0];
    if d >= 2 {
        v.push(d - 1);
    }
    v.retain(|&n| n != d);
    v.sort_unstable();
    v.dedup();
    v
}

/// Check `policy` against the [`Policy`] contract on `task`.
///
/// The checks (by name): `prepare` (a copy prepares for the task, and again when already
/// prepared), `no panic before prepare`, `samples in the action space` and `modes in the action
/// space` (bounds included) at the test observations, `probabilities` (discrete: one per
/// action, finite, non-negative, summing to 1, the mode among the most probable; continuous:
/// `None`), `samples follow probabilities` (sampled frequencies within 4.5 standard errors),
/// `same stream, same samples` (acting repeats; equal RNG streams give equal samples),
/// `wrong observation length` (an error from every acting method, never a panic; allowed
/// only for a policy whose outputs do not depend on the observation at all), `JSON round
/// trip` (serde alone, no `prepare`: the same modes, probabilities and samples from equal
/// streams, and the same JSON again). With [`PolicyCheckOptions::fit`]: `fit` on
/// [`synthetic_decisions`] returns a report, and every acting check is repeated on the fitted
/// policy (`... after fit`).
///
/// ```
/// use gpstps_core::check::{check_action_policy, PolicyCheckOptions};
/// use gpstps_core::simple::UniformAction;
/// use gpstps_core::{ActionSpace, TaskInfo};
///
/// let task = TaskInfo {
///     observation_dim: 2,
///     action_space: ActionSpace::Discrete { n: 3 },
///     tau_max: 4,
///     seed: 0,
/// };
/// let report = check_action_policy(&UniformAction::default(), &task, &PolicyCheckOptions::default());
/// assert!(report.is_ok(), "{report}");
/// ```
pub fn check_action_policy(
    policy: &dyn Policy,
    task: &TaskInfo,
    options: &PolicyCheckOptions,
) -> PolicyCheckReport {
    let subject = format!(
        "action policy {} on {}",
        type_name(&policy.clone_box()),
        task_summary(task)
    );
    let mut r = Recorder::new(subject);
    action_checks(&mut r, "", policy, task, options);
    r.finish()
}

/// Check `policy` against the [`DurationPolicy`] contract on `task`.
///
/// The checks (by name): `prepare` (and again when prepared), `no panic before prepare`,
/// `samples in 1..=tau_max` and `modes in 1..=tau_max` at the test observations and actions
/// drawn from the task's space, `moments` (finite mean, finite non-negative std, the mode the
/// mean rounded and clipped), `same stream, same samples`, `wrong observation length` (an
/// error, never a panic; allowed only for a policy that ignores the observation),
/// `JSON round trip` (serde alone: the same modes, means, stds and samples from equal
/// streams, the same JSON again). With [`PolicyCheckOptions::fit`]: `fit` on
/// [`synthetic_decisions`], and the acting checks again `... after fit`.
///
/// ```
/// use gpstps_core::check::{check_duration_policy, PolicyCheckOptions};
/// use gpstps_core::simple::UniformDuration;
/// use gpstps_core::{ActionSpace, TaskInfo};
///
/// let task = TaskInfo {
///     observation_dim: 1,
///     action_space: ActionSpace::Discrete { n: 2 },
///     tau_max: 6,
///     seed: 0,
/// };
/// let report = check_duration_policy(&UniformDuration::default(), &task, &Default::default());
/// assert!(report.is_ok(), "{report}");
/// ```
pub fn check_duration_policy(
    policy: &dyn DurationPolicy,
    task: &TaskInfo,
    options: &PolicyCheckOptions,
) -> PolicyCheckReport {
    let subject = format!(
        "duration policy {} on {}",
        type_name(&policy.clone_box()),
        task_summary(task)
    );
    let mut r = Recorder::new(subject);
    duration_checks(&mut r, "", policy, task, options);
    r.finish()
}

/// Check both policies of `agent` on `task`: the checks of [`check_action_policy`] (named
/// `action: ...`) and of [`check_duration_policy`] (`duration: ...`), and `agent JSON round
/// trip`: the whole agent, through JSON with serde alone, makes the same decisions (action,
/// then duration) from equal RNG streams, before and (with [`PolicyCheckOptions::fit`]) after
/// a fit of both policies to [`synthetic_decisions`].
///
/// ```
/// use gpstps_core::check::{check_policies, PolicyCheckOptions};
/// use gpstps_core::simple::{UniformAction, UniformDuration};
/// use gpstps_core::{ActionSpace, Agent, TaskInfo};
///
/// let agent = Agent {
///     action: Box::new(UniformAction::default()),
///     duration: Box::new(UniformDuration::default()),
/// };
/// let task = TaskInfo {
///     observation_dim: 3,
///     action_space: ActionSpace::Discrete { n: 2 },
///     tau_max: 5,
///     seed: 0,
/// };
/// let report = check_policies(&agent, &task, &PolicyCheckOptions::default());
/// assert!(report.is_ok(), "{report}");
/// ```
pub fn check_policies(
    agent: &Agent,
    task: &TaskInfo,
    options: &PolicyCheckOptions,
) -> PolicyCheckReport {
    let subject = format!(
        "agent ({} and {}) on {}",
        type_name(&agent.action),
        type_name(&agent.duration),
        task_summary(task)
    );
    let mut r = Recorder::new(subject);
    action_checks(&mut r, "action: ", agent.action.as_ref(), task, options);
    duration_checks(&mut r, "duration: ", agent.duration.as_ref(), task, options);
    agent_round_trip(&mut r, agent, task, options);
    r.finish()
}

/// The test observations (and, for duration policies, actions).
fn probes(task: &TaskInfo, o: &PolicyCheckOptions) -> Vec<(Vec<f64>, Action)> {
    let mut rng = stream_rng(o.seed, &[0x0B5]);
    (0..o.observations.max(1))
        .map(|_| {
            (
                observation(task.observation_dim, o.observation_range.as_ref(), &mut rng),
                sample_action(&task.action_space, &mut rng),
            )
        })
        .collect()
}

/// Prepare a copy; `None` if that fails (recorded).
fn prepared<P: ?Sized>(
    r: &mut Recorder,
    name: &str,
    copy: Box<P>,
    prepare: impl Fn(&mut P) -> Result<(), crate::error::PolicyError>,
) -> Option<Box<P>> {
    let mut p = copy;
    r.start(name);
    match guarded("prepare", || prepare(&mut *p)) {
        Ok(Ok(())) => {}
        Ok(Err(e)) => {
            r.fail(name, format!("prepare failed: {e}"));
            return None;
        }
        Err(msg) => {
            r.fail(name, msg);
            return None;
        }
    }
    match guarded("a second prepare", || prepare(&mut *p)) {
        Ok(Ok(())) => {}
        Ok(Err(e)) => r.fail(
            name,
            format!("a prepared policy refuses to be prepared again for the same task: {e}"),
        ),
        Err(msg) => r.fail(name, msg),
    }
    Some(p)
}

fn action_checks(
    r: &mut Recorder,
    prefix: &str,
    policy: &dyn Policy,
    task: &TaskInfo,
    o: &PolicyCheckOptions,
) {
    let n = |s: &str| format!("{prefix}{s}");
    let name = n("no panic before prepare");
    r.start(&name);
    let unprepared = policy.clone_box();
    let obs0 = vec![0.0; task.observation_dim];
    let mut rng = stream_rng(o.seed, &[1]);
    if let Err(p) = guarded("acting before prepare", || {
        let _ = unprepared.sample(&obs0, &mut rng);
        let _ = unprepared.mode(&obs0);
        let _ = unprepared.probabilities(&obs0);
    }) {
        r.fail(&name, p);
    }
    let Some(mut p) = prepared(r, &n("prepare"), policy.clone_box(), |p| p.prepare(task)) else {
        return;
    };
    let probes = probes(task, o);
    acting_checks(r, prefix, "", p.as_ref(), task, o, &probes);
    if !o.fit {
        return;
    }
    let name = n("fit");
    r.start(&name);
    let data = synthetic_decisions(task, o.observation_range.as_ref(), o.fit_rows, o.seed);
    match guarded("fit", || p.fit(&data)) {
        Ok(Ok(report)) => r.note(&name, fit_note(&data, &report)),
        Ok(Err(e)) => {
            r.fail(&name, format!("fit failed: {e}"));
            return;
        }
        Err(msg) => {
            r.fail(&name, msg);
            return;
        }
    }
    acting_checks(r, prefix, " after fit", p.as_ref(), task, o, &probes);
}

/// The acting checks of an action policy, names `{prefix}{check}{suffix}`.
fn acting_checks(
    r: &mut Recorder,
    prefix: &str,
    suffix: &str,
    p: &dyn Policy,
    task: &TaskInfo,
    o: &PolicyCheckOptions,
    probes: &[(Vec<f64>, Action)],
) {
    let n = |s: &str| format!("{prefix}{s}{suffix}");
    let space = &task.action_space;
    let (samples, modes, probs, freq, stream, wrong, json) = (
        n("samples in the action space"),
        n("modes in the action space"),
        n("probabilities"),
        n("samples follow probabilities"),
        n("same stream, same samples"),
        n("wrong observation length"),
        n("JSON round trip"),
    );
    for name in [&samples, &modes, &probs, &freq, &stream, &wrong, &json] {
        r.start(name);
    }
    // Everything the policy says at each probe (for the comparisons below).
    let mut seen: Vec<Option<(Action, Option<Vec<f64>>)>> = Vec::new();
    for (i, (obs, _)) in probes.iter().enumerate() {
        let mut rng = stream_rng(o.seed, &[2, i as u64]);
        let out = guarded("acting", || {
            let s: Vec<_> = (0..20).map(|_| p.sample(obs, &mut rng)).collect();
            (s, p.mode(obs), p.probabilities(obs))
        });
        let (s, m, pr) = match out {
            Ok(out) => out,
            Err(msg) => {
                r.fail(&samples, format!("at {obs:?}: {msg}"));
                seen.push(None);
                continue;
            }
        };
        for a in s {
            match a {
                Ok(a) if in_space(space, &a) => {}
                Ok(a) => r.fail(
                    &samples,
                    format!("at {obs:?}: sampled {a}, outside {space:?}"),
                ),
                Err(e) => r.fail(&samples, format!("at {obs:?}: sample failed: {e}")),
            }
        }
        let m = match m {
            Ok(m) if in_space(space, &m) => Some(m),
            Ok(m) => {
                r.fail(&modes, format!("at {obs:?}: mode {m}, outside {space:?}"));
                None
            }
            Err(e) => {
                r.fail(&modes, format!("at {obs:?}: mode failed: {e}"));
                None
            }
        };
        let pr = match (pr, space) {
            (Err(e), _) => {
                r.fail(&probs, format!("at {obs:?}: probabilities failed: {e}"));
                None
            }
            (Ok(None), ActionSpace::Continuous { .. }) => Some(None),
            (Ok(Some(v)), ActionSpace::Continuous { .. }) => {
                r.fail(
                    &probs,
                    format!("at {obs:?}: {v:?} for a continuous action space"),
                );
                None
            }
            (Ok(None), ActionSpace::Discrete { .. }) => {
                r.fail(
                    &probs,
                    format!("at {obs:?}: None for a discrete action space"),
                );
                None
            }
            (Ok(Some(v)), ActionSpace::Discrete { n }) => {
                let sum: f64 = v.iter().sum();
                if v.len() != *n {
                    r.fail(
                        &probs,
                        format!("at {obs:?}: {} probabilities for {n} actions", v.len()),
                    );
                    None
                } else if v.iter().any(|x| !x.is_finite() || *x < 0.0) {
                    r.fail(
                        &probs,
                        format!("at {obs:?}: {v:?} are not finite and non-negative"),
                    );
                    None
                } else if (sum - 1.0).abs() > 1e-9 {
                    r.fail(&probs, format!("at {obs:?}: {v:?} sum to {sum}"));
                    None
                } else {
                    if let Some(Action::Discrete(k)) = &m {
                        let best = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                        if v[*k] < best - 1e-12 {
                            r.fail(
                                &probs,
                                format!("at {obs:?}: the mode {k} is not most probable in {v:?}"),
                            );
                        }
                    }
                    Some(Some(v))
                }
            }
        };
        seen.push(m.zip(pr));
    }
    if matches!(space, ActionSpace::Continuous { .. }) {
        r.note(&probs, "None, as a continuous policy should");
    }

    // Sampled frequencies against the probabilities, at the first two probes.
    match space {
        ActionSpace::Discrete { n } => {
            let mut worst = 0.0f64;
            for (i, (obs, _)) in probes.iter().take(2).enumerate() {
                let Some(Some((_, Some(pv)))) = seen.get(i) else {
                    continue;
                };
                let mut rng = stream_rng(o.seed, &[3, i as u64]);
                let total = o.frequency_samples.max(1);
                let counts = guarded("sample", || {
                    let mut counts = vec![0usize; *n];
                    for _ in 0..total {
                        if let Ok(Action::Discrete(k)) = p.sample(obs, &mut rng) {
                            if k < *n {
                                counts[k] += 1;
                            }
                        }
                    }
                    counts
                });
                let counts = match counts {
                    Ok(c) => c,
                    Err(msg) => {
                        r.fail(&freq, msg);
                        continue;
                    }
                };
                for (k, (&c, &pk)) in counts.iter().zip(pv).enumerate() {
                    let f = c as f64 / total as f64;
                    let se = (pk * (1.0 - pk) / total as f64).sqrt();
                    let gap = (f - pk).abs();
                    if se > 0.0 {
                        worst = worst.max(gap / se);
                    }
                    if gap > 4.5 * se + 2.0 / total as f64 {
                        r.fail(
                            &freq,
                            format!(
                                "at {obs:?}: action {k} sampled with frequency {f:.4}, \
                                 probability {pk:.4} ({total} samples)"
                            ),
                        );
                    }
                }
            }
            if !r.failed(&freq) {
                r.note(&freq, format!("largest gap {worst:.1} standard errors"));
            }
        }
        ActionSpace::Continuous { .. } => r.note(&freq, "not applicable: continuous actions"),
    }

    // Repeatability: modes and probabilities repeat; equal streams give equal samples.
    for (i, (obs, _)) in probes.iter().enumerate().take(4) {
        let out = guarded("acting", || {
            let mut r1 = stream_rng(o.seed, &[4, i as u64]);
            let mut r2 = stream_rng(o.seed, &[4, i as u64]);
            let a: Vec<String> = (0..10)
                .map(|_| format!("{:?}", p.sample(obs, &mut r1)))
                .collect();
            let b: Vec<String> = (0..10)
                .map(|_| format!("{:?}", p.sample(obs, &mut r2)))
                .collect();
            let m = (format!("{:?}", p.mode(obs)), format!("{:?}", p.mode(obs)));
            let q = (
                format!("{:?}", p.probabilities(obs)),
                format!("{:?}", p.probabilities(obs)),
            );
            (a == b, m.0 == m.1, q.0 == q.1)
        });
        match out {
            Ok((true, true, true)) => {}
            Ok((s, m, q)) => r.fail(
                &stream,
                format!(
                    "at {obs:?}: repeated calls differ (samples from equal streams equal: {s}, \
                     modes equal: {m}, probabilities equal: {q})"
                ),
            ),
            Err(msg) => r.fail(&stream, msg),
        }
    }

    // Wrong observation lengths.
    let d = task.observation_dim;
    let mut accepted = Vec::new();
    for len in wrong_lengths(d) {
        let obs = vec![0.5; len];
        let mut rng = stream_rng(o.seed, &[5]);
        match guarded("acting on a wrong-length observation", || {
            (
                p.sample(&obs, &mut rng).map(|a| format!("{a:?}")),
                p.mode(&obs).map(|a| format!("{a:?}")),
                p.probabilities(&obs).map(|a| format!("{a:?}")),
            )
        }) {
            Ok((Err(_), Err(_), Err(_))) => {}
            Ok((s, m, q)) => {
                let ok: Vec<&str> = [
                    ("sample", s.is_ok()),
                    ("mode", m.is_ok()),
                    ("probabilities", q.is_ok()),
                ]
                .iter()
                .filter(|(_, ok)| *ok)
                .map(|(w, _)| *w)
                .collect();
                accepted.push((len, ok.join(", "), m.ok(), q.ok()));
            }
            Err(msg) => r.fail(&wrong, format!("length {len}: {msg}")),
        }
    }
    if accepted.is_empty() && !r.failed(&wrong) {
        r.note(&wrong, format!("refused at lengths {:?}", wrong_lengths(d)));
    }
    if !accepted.is_empty() {
        // Allowed only if nothing the policy says depends on the observation.
        let first = seen.first().cloned().flatten();
        let constant = first.is_some()
            && seen.iter().all(|s| *s == first)
            && accepted.iter().all(|(_, _, m, q)| {
                let (fm, fq) = first.as_ref().expect("checked");
                m.as_ref().is_none_or(|m| *m == format!("{fm:?}"))
                    && q.as_ref().is_none_or(|q| *q == format!("{:?}", fq))
            });
        if constant {
            r.note(
                &wrong,
                format!(
                    "accepted ({}), allowed: the policy's outputs do not depend on the observation",
                    accepted
                        .iter()
                        .map(|(l, w, _, _)| format!("length {l}: {w}"))
                        .collect::<Vec<_>>()
                        .join("; ")
                ),
            );
        } else {
            for (len, what, _, _) in accepted {
                r.fail(
                    &wrong,
                    format!("an observation of length {len} (observation_dim {d}) was accepted by {what}"),
                );
            }
        }
    }

    // JSON round trip with serde alone.
    let boxed = p.clone_box();
    let text = match guarded("serialising", || serde_json::to_string(&boxed)) {
        Ok(Ok(text)) => text,
        Ok(Err(e)) => {
            r.fail(&json, format!("does not serialise: {e}"));
            return;
        }
        Err(msg) => {
            r.fail(&json, msg);
            return;
        }
    };
    let back: Box<dyn Policy> = match serde_json::from_str(&text) {
        Ok(back) => back,
        Err(e) => {
            r.fail(&json, format!("does not deserialise: {e}"));
            return;
        }
    };
    match serde_json::to_string(&back) {
        Ok(again) if again == text => {}
        Ok(_) => r.fail(&json, "serialises differently after the round trip"),
        Err(e) => r.fail(
            &json,
            format!("does not serialise after the round trip: {e}"),
        ),
    }
    for (i, (obs, _)) in probes.iter().enumerate() {
        let same = guarded("acting after the round trip", || {
            let mut r1 = stream_rng(o.seed, &[6, i as u64]);
            let mut r2 = stream_rng(o.seed, &[6, i as u64]);
            let say = |q: &dyn Policy, rng: &mut StpsRng| {
                let s: Vec<String> = (0..5)
                    .map(|_| format!("{:?}", q.sample(obs, rng)))
                    .collect();
                (
                    format!("{:?}", q.mode(obs)),
                    format!("{:?}", q.probabilities(obs)),
                    s,
                )
            };
            let a = say(p, &mut r1);
            let b = say(back.as_ref(), &mut r2);
            (a.0 == b.0, a.1 == b.1, a.2 == b.2, a, b)
        });
        match same {
            Ok((true, true, true, _, _)) => {}
            Ok((m, q, s, a, b)) => {
                let what: Vec<&str> = [("modes", m), ("probabilities", q), ("samples", s)]
                    .iter()
                    .filter(|(_, same)| !*same)
                    .map(|(w, _)| *w)
                    .collect();
                r.fail(
                    &json,
                    format!(
                        "at {obs:?}: {} differ after the round trip (mode {} -> {}, \
                         probabilities {} -> {})",
                        what.join(", "),
                        a.0,
                        b.0,
                        a.1,
                        b.1
                    ),
                );
            }
            Err(msg) => r.fail(&json, msg),
        }
    }
    if !r.failed(&json) {
        r.note(&json, format!("{} bytes", text.len()));
    }
}

fn duration_checks(
    r: &mut Recorder,
    prefix: &str,
    policy: &dyn DurationPolicy,
    task: &TaskInfo,
    o: &PolicyCheckOptions,
) {
    let n = |s: &str| format!("{prefix}{s}");
    let name = n("no panic before prepare");
    r.start(&name);
    let unprepared = policy.clone_box();
    let obs0 = vec![0.0; task.observation_dim];
    let a0 = sample_action(&task.action_space, &mut stream_rng(o.seed, &[7]));
    let mut rng = stream_rng(o.seed, &[1]);
    if let Err(p) = guarded("acting before prepare", || {
        let _ = unprepared.sample(&obs0, &a0, &mut rng);
        let _ = unprepared.mode(&obs0, &a0);
        let _ = unprepared.mean(&obs0, &a0);
        let _ = unprepared.std(&obs0, &a0);
    }) {
        r.fail(&name, p);
    }
    let Some(mut p) = prepared(r, &n("prepare"), policy.clone_box(), |p| p.prepare(task)) else {
        return;
    };
    let probes = probes(task, o);
    duration_acting_checks(r, prefix, "", p.as_ref(), task, o, &probes);
    if !o.fit {
        return;
    }
    let name = n("fit");
    r.start(&name);
    let data = synthetic_decisions(task, o.observation_range.as_ref(), o.fit_rows, o.seed);
    match guarded("fit", || p.fit(&data)) {
        Ok(Ok(report)) => r.note(&name, fit_note(&data, &report)),
        Ok(Err(e)) => {
            r.fail(&name, format!("fit failed: {e}"));
            return;
        }
        Err(msg) => {
            r.fail(&name, msg);
            return;
        }
    }
    duration_acting_checks(r, prefix, " after fit", p.as_ref(), task, o, &probes);
}

fn fit_note(data: &DecisionData, report: &crate::policy::FitReport) -> String {
    let mut note = format!("{} rows", data.len());
    if report.fell_back {
        note.push_str(", fell back");
    }
    if !report.note.is_empty() {
        note.push_str(": ");
        note.push_str(&report.note);
    }
    note
}

/// What a duration policy says at one probe: mode, mean and std (as printed, so that equal
/// means bit-equal).
type DurationSays = (String, String, String);

fn duration_says(p: &dyn DurationPolicy, obs: &[f64], a: &Action) -> DurationSays {
    (
        format!("{:?}", p.mode(obs, a)),
        format!("{:?}", p.mean(obs, a)),
        format!("{:?}", p.std(obs, a)),
    )
}

fn duration_acting_checks(
    r: &mut Recorder,
    prefix: &str,
    suffix: &str,
    p: &dyn DurationPolicy,
    task: &TaskInfo,
    o: &PolicyCheckOptions,
    probes: &[(Vec<f64>, Action)],
) {
    let n = |s: &str| format!("{prefix}{s}{suffix}");
    let tau_max = task.tau_max;
    let (samples, modes, moments, stream, wrong, json) = (
        n("samples in 1..=tau_max"),
        n("modes in 1..=tau_max"),
        n("moments"),
        n("same stream, same samples"),
        n("wrong observation length"),
        n("JSON round trip"),
    );
    for name in [&samples, &modes, &moments, &stream, &wrong, &json] {
        r.start(name);
    }
    let mut seen: Vec<Option<DurationSays>> = Vec::new();
    let mut counts = vec![0usize; tau_max as usize + 1];
    for (i, (obs, a)) in probes.iter().enumerate() {
        let mut rng = stream_rng(o.seed, &[8, i as u64]);
        let out = guarded("acting", || {
            let s: Vec<_> = (0..20).map(|_| p.sample(obs, a, &mut rng)).collect();
            (s, p.mode(obs, a), p.mean(obs, a), p.std(obs, a))
        });
        let (s, m, mean, std) = match out {
            Ok(out) => out,
            Err(msg) => {
                r.fail(&samples, format!("at {obs:?}, {a}: {msg}"));
                seen.push(None);
                continue;
            }
        };
        for tau in s {
            match tau {
                Ok(t) if (1..=tau_max).contains(&t) => counts[t as usize] += 1,
                Ok(t) => r.fail(
                    &samples,
                    format!("at {obs:?}, {a}: sampled duration {t}, outside 1..={tau_max}"),
                ),
                Err(e) => r.fail(&samples, format!("at {obs:?}, {a}: sample failed: {e}")),
            }
        }
        match &m {
            Ok(t) if (1..=tau_max).contains(t) => {}
            Ok(t) => r.fail(
                &modes,
                format!("at {obs:?}, {a}: mode {t}, outside 1..={tau_max}"),
            ),
            Err(e) => r.fail(&modes, format!("at {obs:?}, {a}: mode failed: {e}")),
        }
        match (&mean, &std) {
            (Ok(mu), Ok(sd)) => {
                if !mu.is_finite() {
                    r.fail(&moments, format!("at {obs:?}, {a}: mean {mu}"));
                } else if let Ok(t) = m {
                    if t != round_duration(*mu, tau_max) {
                        r.fail(
                            &moments,
                            format!(
                                "at {obs:?}, {a}: mode {t} is not the mean {mu} rounded and \
                                 clipped to 1..={tau_max}"
                            ),
                        );
                    }
                }
                if !(sd.is_finite() && *sd >= 0.0) {
                    r.fail(&moments, format!("at {obs:?}, {a}: std {sd}"));
                }
            }
            (Err(e), _) | (_, Err(e)) => r.fail(
                &moments,
                format!("at {obs:?}, {a}: mean or std failed: {e}"),
            ),
        }
        seen.push(Some(duration_says(p, obs, a)));
    }
    if !r.failed(&samples) {
        let hist: Vec<String> = (1..=tau_max as usize)
            .map(|t| format!("{t}: {}", counts[t]))
            .collect();
        r.note(&samples, format!("sampled {}", hist.join(", ")));
    }

    for (i, (obs, a)) in probes.iter().enumerate().take(4) {
        let out = guarded("acting", || {
            let mut r1 = stream_rng(o.seed, &[9, i as u64]);
            let mut r2 = stream_rng(o.seed, &[9, i as u64]);
            let x: Vec<String> = (0..10)
                .map(|_| format!("{:?}", p.sample(obs, a, &mut r1)))
                .collect();
            let y: Vec<String> = (0..10)
                .map(|_| format!("{:?}", p.sample(obs, a, &mut r2)))
                .collect();
            (x == y, duration_says(p, obs, a) == duration_says(p, obs, a))
        });
        match out {
            Ok((true, true)) => {}
            Ok((s, m)) => r.fail(
                &stream,
                format!(
                    "at {obs:?}, {a}: repeated calls differ (samples from equal streams equal: \
                     {s}, mode, mean and std equal: {m})"
                ),
            ),
            Err(msg) => r.fail(&stream, msg),
        }
    }

    let d = task.observation_dim;
    let a0 = probes[0].1.clone();
    let mut accepted = Vec::new();
    for len in wrong_lengths(d) {
        let obs = vec![0.5; len];
        let mut rng = stream_rng(o.seed, &[10]);
        match guarded("acting on a wrong-length observation", || {
            (
                p.sample(&obs, &a0, &mut rng).is_ok(),
                duration_says(p, &obs, &a0),
                p.mode(&obs, &a0).is_ok() || p.mean(&obs, &a0).is_ok() || p.std(&obs, &a0).is_ok(),
            )
        }) {
            Ok((false, _, false)) => {}
            Ok((_, says, _)) => accepted.push((len, says)),
            Err(msg) => r.fail(&wrong, format!("length {len}: {msg}")),
        }
    }
    if accepted.is_empty() && !r.failed(&wrong) {
        r.note(&wrong, format!("refused at lengths {:?}", wrong_lengths(d)));
    }
    if !accepted.is_empty() {
        let first = seen.first().cloned().flatten();
        let constant = first.is_some()
            && seen.iter().all(|s| *s == first)
            && accepted
                .iter()
                .all(|(_, says)| Some(says) == first.as_ref());
        if constant {
            r.note(
                &wrong,
                "accepted, allowed: the policy's outputs do not depend on the observation",
            );
        } else {
            for (len, _) in accepted {
                r.fail(
                    &wrong,
                    format!("an observation of length {len} (observation_dim {d}) was accepted"),
                );
            }
        }
    }

    let boxed = p.clone_box();
    let text = match guarded("serialising", || serde_json::to_string(&boxed)) {
        Ok(Ok(text)) => text,
        Ok(Err(e)) => {
            r.fail(&json, format!("does not serialise: {e}"));
            return;
        }
        Err(msg) => {
            r.fail(&json, msg);
            return;
        }
    };
    let back: Box<dyn DurationPolicy> = match serde_json::from_str(&text) {
        Ok(back) => back,
        Err(e) => {
            r.fail(&json, format!("does not deserialise: {e}"));
            return;
        }
    };
    match serde_json::to_string(&back) {
        Ok(again) if again == text => {}
        Ok(_) => r.fail(&json, "serialises differently after the round trip"),
        Err(e) => r.fail(
            &json,
            format!("does not serialise after the round trip: {e}"),
        ),
    }
    for (i, (obs, a)) in probes.iter().enumerate() {
        let same = guarded("acting after the round trip", || {
            let mut r1 = stream_rng(o.seed, &[11, i as u64]);
            let mut r2 = stream_rng(o.seed, &[11, i as u64]);
            let x: Vec<String> = (0..5)
                .map(|_| format!("{:?}", p.sample(obs, a, &mut r1)))
                .collect();
            let y: Vec<String> = (0..5)
                .map(|_| format!("{:?}", back.sample(obs, a, &mut r2)))
                .collect();
            (
                x == y,
                duration_says(p, obs, a),
                duration_says(back.as_ref(), obs, a),
            )
        });
        match same {
            Ok((true, before, after)) if before == after => {}
            Ok((s, before, after)) => r.fail(
                &json,
                format!(
                    "at {obs:?}, {a}: after the round trip (mode, mean, std) {before:?} -> \
                     {after:?}{}",
                    if s { "" } else { ", and the samples differ" }
                ),
            ),
            Err(msg) => r.fail(&json, msg),
        }
    }
    if !r.failed(&json) {
        r.note(&json, format!("{} bytes", text.len()));
    }
}

fn agent_round_trip(r: &mut Recorder, agent: &Agent, task: &TaskInfo, o: &PolicyCheckOptions) {
    let name = "agent JSON round trip";
    r.start(name);
    let mut agent = agent.clone();
    match guarded("prepare", || agent.prepare(task)) {
        Ok(Ok(())) => {}
        // Reported by the policies' own `prepare` checks.
        Ok(Err(_)) | Err(_) => {
            r.note(name, "not run: the agent does not prepare");
            return;
        }
    }
    let probes = probes(task, o);
    let mut stages = vec![("", agent.clone())];
    if o.fit {
        let data = synthetic_decisions(task, o.observation_range.as_ref(), o.fit_rows, o.seed);
        let fitted = guarded("fit", || {
            let mut a = agent.clone();
            let ok = a.action.fit(&data).is_ok() && a.duration.fit(&data).is_ok();
            ok.then_some(a)
        });
        if let Ok(Some(a)) = fitted {
            stages.push((" after fit", a));
        }
    }
    for (stage, agent) in stages {
        let json = match serde_json::to_string(&agent) {
            Ok(json) => json,
            Err(e) => {
                r.fail(name, format!("the agent{stage} does not serialise: {e}"));
                continue;
            }
        };
        let back: Agent = match serde_json::from_str(&json) {
            Ok(back) => back,
            Err(e) => {
                r.fail(name, format!("the agent{stage} does not deserialise: {e}"));
                continue;
            }
        };
        for (i, (obs, _)) in probes.iter().enumerate() {
            let decide = |a: &Agent| {
                guarded("deciding", || {
                    let mut rng = stream_rng(o.seed, &[12, i as u64]);
                    (0..5)
                        .map(|_| {
                            let act = a.action.sample(obs, &mut rng);
                            let tau = act
                                .as_ref()
                                .map(|act| a.duration.sample(obs, act, &mut rng));
                            format!("{act:?} {tau:?}")
                        })
                        .collect::<Vec<_>>()
                })
            };
            match (decide(&agent), decide(&back)) {
                (Ok(x), Ok(y)) if x == y => {}
                (Ok(x), Ok(y)) => r.fail(
                    name,
                    format!(
                        "at {obs:?}{stage}: decisions {} before, {} after the round trip",
                        x[0], y[0]
                    ),
                ),
                (Err(m), _) | (_, Err(m)) => r.fail(name, m),
            }
        }
    }
}
