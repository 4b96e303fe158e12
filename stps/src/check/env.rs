//! The environment checker, [`check_env`]: an [`EnvSpec`] and the environments it builds
//! against the [`Environment`] contract and what the task promises in [`EnvCheckOptions`].

use super::report::{guarded, Recorder};
use super::sample_action;
use super::EnvCheckReport;
use crate::env::{Action, ActionSpace, EnvSpec, Environment, Step, TickContext};
use crate::error::EnvError;
use crate::rng::StpsRng;
use rand::{RngExt, SeedableRng};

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
/// let spec = CounterTask { terminate_after: 0, truncate_after: 20, nan_at: None, fail_reset: false, actions: 2 };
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
        match guarded(&format!("reset({seed})"), || env.try_reset(seed)) {
            Ok(Ok(obs)) => {
                self.observation(&format!("reset({seed})"), &obs);
                Some(obs)
            }
            Ok(Err(e)) => {
                self.r.fail(check, format!("reset({seed}) failed: {e}"));
                None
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
