//! An environment checker in the spirit of Gymnasium's `check_env`, run over every task this
//! crate registers that builds with default settings (both crane settings, both bucket
//! garbages, `grid-beacon`, the five classic-control tasks) and over each weak-observation
//! wrapper around each of them. For every case it checks:
//!
//! * the spec builds through serde, as a config's `[env]` table does, and describes itself;
//! * the action space and the declared observation range are well formed;
//! * `reset(seed)` is deterministic (a fresh and a reused instance agree, and so do whole
//!   episodes under the same actions), and different seeds give different starts where the
//!   task starts at random (or has a noisy first reading), the same start where it does not;
//! * every observation has `observation_dim` finite entries, inside the declared range where
//!   that range is a bound (see [`Limit`]);
//! * actions sampled from the action space (random durations, engine-consistent tick
//!   contexts) are accepted, and episodes end (terminated or truncated) within a cap;
//! * bad actions and malformed tick contexts give an error (or, for contexts, are ignored),
//!   never a panic, and a refused action leaves the episode as it was;
//! * a step after the end of an episode is an error, not a panic;
//! * `state()` / `set_state()` round-trips: setting the state an instance reports leaves its
//!   next steps unchanged, and for tasks whose next step depends on the state alone, a fresh
//!   instance put in that state steps exactly as the original does.
//!
//! All problems of all cases are collected and reported together.

use gpstps_core::{Action, ActionSpace, EnvError, EnvSpec, Environment, Step, TickContext};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// What the declared observation range means for one dimension of a task.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Limit {
    /// A true bound (Gymnasium's observation box): every observation lies inside.
    Bound,
    /// Only the lower end is a bound; the upper end is a plotting limit (a weight, a distance
    /// reading with noise).
    Floor,
    /// A plotting range only (the trait's documented meaning): nothing is checked.
    Plot,
}

/// How the first observation depends on the reset seed.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Start {
    /// Drawn at random (or read through noise): different seeds give different starts.
    Random,
    /// The same for every seed.
    Fixed,
}

/// One environment to check, with what its documentation promises.
struct Case {
    label: String,
    /// The `[env]` table, as JSON.
    table: serde_json::Value,
    start: Start,
    /// One entry per observation dimension.
    limits: Vec<Limit>,
    /// Allowed excess over a bound (rounding by `quantise`).
    slack: f64,
    /// The next step is a function of `state()` and the action alone (no random stream or
    /// hidden memory outside the state).
    markov: bool,
}

impl Case {
    fn spec(&self) -> Box<dyn EnvSpec> {
        serde_json::from_value(self.table.clone())
            .unwrap_or_else(|e| panic!("{}: the [env] table does not parse: {e}", self.label))
    }
}

/// The tasks that build with default settings.
fn base_cases() -> Vec<Case> {
    use serde_json::json;
    let case = |label: &str, table: serde_json::Value, start, limits: Vec<Limit>, markov| Case {
        label: label.into(),
        table,
        start,
        limits,
        slack: 0.0,
        markov,
    };
    use Limit::*;
    vec![
        case(
            "crane setting 1",
            json!({"type": "crane", "setting": 1}),
            Start::Fixed,
            vec![Floor],
            false,
        ),
        case(
            "crane setting 2",
            json!({"type": "crane", "setting": 2}),
            Start::Fixed,
            vec![Floor],
            false,
        ),
        case(
            "crane-bucket paper",
            json!({"type": "crane-bucket", "garbage": "paper"}),
            Start::Fixed,
            vec![Floor],
            false,
        ),
        case(
            "crane-bucket magnet",
            json!({"type": "crane-bucket", "garbage": "magnet"}),
            Start::Fixed,
            vec![Floor],
            false,
        ),
        case(
            "grid-beacon",
            json!({"type": "grid-beacon"}),
            Start::Random,
            vec![Floor],
            false,
        ),
        case(
            "grid-beacon with bump sensor",
            json!({"type": "grid-beacon", "bump_sensor": true}),
            Start::Random,
            vec![Floor, Bound],
            false,
        ),
        // The terminal observation lies beyond the position and angle limits, the velocity
        // limits are typical values: a plotting range.
        case(
            "CartPole-v1",
            json!({"type": "CartPole-v1"}),
            Start::Random,
            vec![Plot; 4],
            true,
        ),
        case(
            "Pendulum-v1",
            json!({"type": "Pendulum-v1"}),
            Start::Random,
            vec![Bound; 3],
            true,
        ),
        case(
            "MountainCar-v0",
            json!({"type": "MountainCar-v0"}),
            Start::Random,
            vec![Bound; 2],
            true,
        ),
        case(
            "MountainCarContinuous-v0",
            json!({"type": "MountainCarContinuous-v0"}),
            Start::Random,
            vec![Bound; 2],
            true,
        ),
        case(
            "Acrobot-v1",
            json!({"type": "Acrobot-v1"}),
            Start::Random,
            vec![Bound; 6],
            true,
        ),
    ]
}

/// Every base case, and each wrapper around each base case.
fn cases() -> Vec<Case> {
    use serde_json::json;
    let mut out = Vec::new();
    for base in base_cases() {
        let dim = base.limits.len();
        let inner = base.table.clone();
        out.push(Case {
            label: format!("observation_noise around {}", base.label),
            table: json!({"type": "observation_noise", "std": 0.1, "inner": inner}),
            start: Start::Random,
            limits: vec![Limit::Plot; dim],
            slack: 0.0,
            markov: false,
        });
        out.push(Case {
            label: format!("quantise around {}", base.label),
            table: json!({"type": "quantise", "step": 0.01, "inner": inner}),
            start: base.start,
            limits: base.limits.clone(),
            slack: 0.005,
            markov: base.markov,
        });
        // Keep the last dimension, then the first (a reordering when there are two or more).
        let keep: Vec<usize> = if dim > 1 { vec![dim - 1, 0] } else { vec![0] };
        out.push(Case {
            label: format!("drop_dims {keep:?} around {}", base.label),
            table: json!({"type": "drop_dims", "keep": keep, "inner": inner}),
            start: base.start,
            limits: keep.iter().map(|&k| base.limits[k]).collect(),
            slack: 0.0,
            markov: base.markov,
        });
        // The held reading is the wrapper's memory, outside the inner state.
        out.push(Case {
            label: format!("sample_and_hold around {}", base.label),
            table: json!({"type": "sample_and_hold", "every": 3, "inner": inner}),
            start: base.start,
            limits: base.limits.clone(),
            slack: 0.0,
            markov: false,
        });
        out.push(base);
    }
    out
}

/// A segment of a pre-drawn plan: the action and its duration.
type Plan = Vec<(Action, u32)>;

/// An action drawn uniformly from `space`.
fn sample_action(space: &ActionSpace, rng: &mut StdRng) -> Action {
    match space {
        ActionSpace::Discrete { n } => Action::Discrete(rng.random_range(0..*n)),
        ActionSpace::Continuous { low, high } => Action::Continuous(
            low.iter()
                .zip(high)
                .map(|(&l, &h)| if l < h { rng.random_range(l..h) } else { l })
                .collect(),
        ),
    }
}

/// Enough random segments (durations 1 to 3) for any episode of the cap.
fn plan(space: &ActionSpace, seed: u64) -> Plan {
    let mut rng = StdRng::seed_from_u64(seed);
    (0..MAX_TICKS)
        .map(|_| (sample_action(space, &mut rng), rng.random_range(1..=3)))
        .collect()
}

/// Episodes longer than this count as never ending (the longest default limit is 999).
const MAX_TICKS: usize = 5000;

fn ctx(tick: usize, k: u32, tau: u32) -> TickContext {
    TickContext {
        tick,
        starts_segment: k == 0,
        remaining: tau - k,
        segment_duration: tau,
    }
}

/// Run `f`, turning a panic into an error message.
fn no_panic<T>(what: &str, f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| {
        let msg = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        format!("{what} panicked: {msg}")
    })
}

/// Collects the problems of one case.
struct Checker<'a> {
    case: &'a Case,
    dim: usize,
    range: Option<(Vec<f64>, Vec<f64>)>,
    problems: Vec<String>,
}

impl Checker<'_> {
    fn fail(&mut self, message: String) {
        let line = format!("{}: {message}", self.case.label);
        if self.problems.len() < 20 && !self.problems.contains(&line) {
            self.problems.push(line);
        }
    }

    fn observation(&mut self, where_: &str, obs: &[f64]) {
        if obs.len() != self.dim {
            self.fail(format!(
                "{where_}: observation has {} entries, observation_dim is {}",
                obs.len(),
                self.dim
            ));
            return;
        }
        if obs.iter().any(|v| !v.is_finite()) {
            self.fail(format!("{where_}: observation {obs:?} is not finite"));
            return;
        }
        let Some((lo, hi)) = self.range.clone() else {
            return;
        };
        for (i, &v) in obs.iter().enumerate() {
            let limit = self.case.limits.get(i).copied().unwrap_or(Limit::Plot);
            let s = self.case.slack;
            let below = matches!(limit, Limit::Bound | Limit::Floor) && v < lo[i] - s;
            let above = limit == Limit::Bound && v > hi[i] + s;
            if below || above {
                self.fail(format!(
                    "{where_}: observation[{i}] = {v} outside the declared range [{}, {}]",
                    lo[i], hi[i]
                ));
            }
        }
    }

    /// Step `env` through `plan` from `reset(seed)` to the end of the episode, checking every
    /// observation; `at_boundary(env, segment)` runs before each segment starts. Returns the
    /// reset observation and the steps.
    fn episode(
        &mut self,
        env: &mut dyn Environment,
        seed: u64,
        plan: &Plan,
        mut at_boundary: impl FnMut(&mut Self, &mut dyn Environment, usize),
    ) -> Option<(Vec<f64>, Vec<Step>)> {
        let first = env.reset(seed);
        self.observation("reset", &first);
        let mut steps = Vec::new();
        let mut tick = 0;
        for (j, (action, tau)) in plan.iter().enumerate() {
            at_boundary(self, env, j);
            for k in 0..*tau {
                let step = match env.step(action, &ctx(tick, k, *tau)) {
                    Ok(step) => step,
                    Err(e) => {
                        self.fail(format!(
                            "seed {seed}, tick {tick}: sampled action {action} refused: {e}"
                        ));
                        return None;
                    }
                };
                tick += 1;
                self.observation(&format!("seed {seed}, tick {tick}"), &step.observation);
                if !step.reward.is_finite() {
                    self.fail(format!("seed {seed}, tick {tick}: reward {}", step.reward));
                }
                let done = step.terminated || step.truncated;
                steps.push(step);
                if done {
                    return Some((first, steps));
                }
            }
        }
        self.fail(format!("seed {seed}: no end after {MAX_TICKS} ticks"));
        None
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

fn check_case(case: &Case) -> Vec<String> {
    let spec = case.spec();
    let mut problems = Vec::new();
    if spec.describe().trim().is_empty() {
        problems.push(format!("{}: describe() is empty", case.label));
    }
    let make = || spec.make();
    let mut env = match make() {
        Ok(env) => env,
        Err(e) => return vec![format!("{}: make() failed: {e}", case.label)],
    };
    let dim = env.observation_dim();
    let space = env.action_space();
    let range = env.observation_range();
    let mut c = Checker {
        case,
        dim,
        range: range.clone(),
        problems,
    };
    if dim == 0 {
        c.fail("observation_dim is 0".into());
    }
    if dim != case.limits.len() {
        c.fail(format!(
            "observation_dim is {dim}, the case expects {}",
            case.limits.len()
        ));
    }
    match &space {
        ActionSpace::Discrete { n } if *n == 0 => c.fail("Discrete { n: 0 }".into()),
        ActionSpace::Continuous { low, high }
            if low.is_empty()
                || low.len() != high.len()
                || low
                    .iter()
                    .zip(high)
                    .any(|(l, h)| !(l.is_finite() && h.is_finite() && l <= h)) =>
        {
            c.fail(format!("bad continuous action space {low:?} .. {high:?}"))
        }
        _ => {}
    }
    if let Some((lo, hi)) = &range {
        if lo.len() != dim
            || hi.len() != dim
            || lo
                .iter()
                .zip(hi)
                .any(|(l, h)| l.partial_cmp(h).is_none_or(|o| o.is_gt()))
        {
            c.fail(format!("bad observation range {lo:?} .. {hi:?}"));
            c.range = None;
        }
    }

    // Reset determinism and seed dependence.
    let mut fresh = make().expect("built once");
    let starts: Vec<Vec<f64>> = (0..50).map(|s| env.reset(s)).collect();
    for (s, obs) in starts.iter().enumerate() {
        if fresh.reset(s as u64) != *obs {
            c.fail(format!("reset({s}) differs between two instances"));
        }
        if env.reset(s as u64) != *obs {
            c.fail(format!("reset({s}) differs when repeated"));
        }
    }
    let distinct = starts
        .iter()
        .enumerate()
        .filter(|(i, o)| !starts[..*i].contains(o))
        .count();
    match case.start {
        Start::Random if distinct < 2 => {
            c.fail("every seed gives the same start; the task starts at random".into())
        }
        Start::Fixed if distinct > 1 => c.fail(format!(
            "{distinct} different starts over 50 seeds; the task starts the same way"
        )),
        _ => {}
    }

    // Episodes under sampled actions: determinism, and a step after the end.
    for seed in 0..4u64 {
        let plan = plan(&space, 1000 + seed);
        // `env` has run other episodes, `fresh` was just reset with another seed.
        fresh.reset(seed + 77);
        let a = c.episode(env.as_mut(), seed, &plan, |_, _, _| {});
        let b = c.episode(fresh.as_mut(), seed, &plan, |_, _, _| {});
        let (Some(a), Some(b)) = (a, b) else {
            continue;
        };
        if a != b {
            c.fail(format!(
                "seed {seed}: the same seed and actions gave different episodes"
            ));
        }
        let last = a.1.last().expect("an episode has a step");
        if last.terminated == last.truncated && !last.terminated {
            c.fail("an episode ended without terminated or truncated".into());
        }
        let tick = a.1.len();
        let (action, _) = &plan[0];
        match no_panic("step after the end", || env.step(action, &ctx(tick, 0, 1))) {
            Ok(Ok(_)) => c.fail(format!(
                "seed {seed}: a step after the episode ended (terminated {}, truncated {}) \
                 was accepted",
                last.terminated, last.truncated
            )),
            Ok(Err(_)) => {}
            Err(p) => c.fail(p),
        }
    }
    if c.problems.len() > 5 {
        return c.problems;
    }

    // Bad actions: an error, never a panic, and the episode goes on as if never tried.
    let plan0 = plan(&space, 5);
    let mut twin = make().expect("built once");
    env.reset(3);
    twin.reset(3);
    for bad in bad_actions(&space) {
        match no_panic("a bad action", || env.step(&bad, &ctx(0, 0, 1))) {
            Ok(Ok(_)) => c.fail(format!("bad action {bad} accepted")),
            Ok(Err(EnvError::BadAction { .. })) => {}
            Ok(Err(other)) => c.fail(format!(
                "bad action {bad}: expected EnvError::BadAction, got {other}"
            )),
            Err(p) => c.fail(p),
        }
    }
    // Malformed tick contexts: an error or ignored (tasks that do not read the context),
    // never a panic.
    let (good, _) = &plan0[0];
    let malformed = [
        ctx(0, 0, 1),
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
    for (i, bad_ctx) in malformed.iter().enumerate().skip(1) {
        let mut probe = make().expect("built once");
        probe.reset(3);
        // Open a long segment first, so that continuing contexts meet a running one.
        let _ = probe.step(good, &ctx(0, 0, 5));
        if let Err(p) = no_panic("a malformed tick context", || probe.step(good, bad_ctx)) {
            c.fail(format!("context {i} {bad_ctx:?}: {p}"));
        }
    }
    let after_bad = env.step(good, &malformed[0]);
    let clean = twin.step(good, &malformed[0]);
    match (after_bad, clean) {
        (Ok(a), Ok(b)) if a == b => {}
        (a, b) => c.fail(format!(
            "after refused actions the next step is {a:?}, without them {b:?}"
        )),
    }

    // state() / set_state() round trip.
    if env.state().is_some() {
        for seed in 0..4u64 {
            let plan = plan(&space, 2000 + seed);
            let mut other = make().expect("built once");
            let mut cross: Vec<(usize, Vec<f64>, Result<Step, String>)> = Vec::new();
            let markov = case.markov;
            // Each segment boundary of `env`: set the state it reports (a no-op, it must
            // be) and, for Markov tasks, put a fresh instance in that state and record its
            // next tick.
            let a = c.episode(env.as_mut(), seed, &plan, |c, e, j| {
                let Some(s) = e.state() else {
                    c.fail(format!("segment {j}: state() became None"));
                    return;
                };
                if markov && j % 3 == 1 {
                    other.reset(seed + 500);
                    let next = match other.set_state(&s) {
                        Ok(()) => other
                            .step(&plan[j].0, &ctx(0, 0, 1))
                            .map_err(|e| e.to_string()),
                        Err(e) => Err(format!("set_state refused: {e}")),
                    };
                    cross.push((j, s.clone(), next));
                }
                match e.set_state(&s) {
                    Ok(()) => {
                        if e.state().as_ref() != Some(&s) {
                            c.fail(format!(
                                "segment {j}: state() after set_state({s:?}) is {:?}",
                                e.state()
                            ));
                        }
                    }
                    Err(err) => c.fail(format!("segment {j}: set_state({s:?}) refused: {err}")),
                }
            });
            let b = c.episode(fresh.as_mut(), seed, &plan, |_, _, _| {});
            let (Some(a), Some(b)) = (a, b) else {
                continue;
            };
            if a != b {
                let tick =
                    a.1.iter()
                        .zip(&b.1)
                        .position(|(x, y)| x != y)
                        .unwrap_or(a.1.len().min(b.1.len()));
                c.fail(format!(
                    "seed {seed}: set_state(state()) at segment boundaries changed the \
                     episode from tick {tick} on: {:?} instead of {:?}",
                    a.1.get(tick),
                    b.1.get(tick)
                ));
                continue;
            }
            // The tick after each recorded boundary, in the untouched episode `b`.
            let mut tick = 0;
            let mut boundary_tick = Vec::new();
            for (action, tau) in &plan {
                boundary_tick.push(tick);
                tick += *tau as usize;
                let _ = action;
                if tick >= b.1.len() {
                    break;
                }
            }
            for (j, s, next) in cross {
                let Some(&t) = boundary_tick.get(j) else {
                    continue;
                };
                let Some(want) = b.1.get(t) else { continue };
                match next {
                    Ok(got) => {
                        // The tick counter is not part of the state: compare all but the
                        // truncation flag.
                        if got.observation != want.observation
                            || got.reward != want.reward
                            || got.terminated != want.terminated
                        {
                            c.fail(format!(
                                "seed {seed}, segment {j}: a fresh instance set to {s:?} \
                                 steps to {got:?}, the original to {want:?}"
                            ));
                        }
                    }
                    Err(e) => c.fail(format!("seed {seed}, segment {j}: {e}")),
                }
            }
        }
    }
    c.problems
}

#[test]
fn every_registered_task_passes_the_checker() {
    let mut problems = Vec::new();
    let all = cases();
    for case in &all {
        match no_panic(&case.label, || check_case(case)) {
            Ok(p) => problems.extend(p),
            Err(p) => problems.push(format!("{}: the checker hit a panic: {p}", case.label)),
        }
    }
    assert!(
        problems.is_empty(),
        "{} problem(s) over {} environments:\n{}",
        problems.len(),
        all.len(),
        problems.join("\n")
    );
}

/// The registered environment types (typetag names them all in its unknown-type error).
fn registered() -> Vec<String> {
    let probe = serde_json::from_str::<Box<dyn EnvSpec>>(r#"{"type": "\u0000"}"#);
    let message = probe.err().map(|e| e.to_string()).unwrap_or_default();
    message
        .split("expected one of ")
        .nth(1)
        .map(|list| {
            list.split(", ")
                .filter_map(|n| n.trim().strip_prefix('`').and_then(|n| n.split('`').next()))
                .map(str::to_string)
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn the_checker_covers_every_registered_task() {
    gpstps_envs::link();
    let types: Vec<String> = cases()
        .iter()
        .filter_map(|c| c.table["type"].as_str().map(str::to_string))
        .collect();
    let names = registered();
    assert!(names.len() >= 12, "{names:?}");
    for name in names {
        // `counter` is the core crate's test double, not a task.
        if name != "counter" {
            assert!(
                types.contains(&name),
                "`{name}` is registered but not checked"
            );
        }
    }
    // The wrappers' listing (`stps envs`) names each wrapper once.
    let listed: Vec<&str> = gpstps_envs::wrappers::WRAPPERS
        .iter()
        .map(|(n, _)| *n)
        .collect();
    for wrapper in [
        "observation_noise",
        "quantise",
        "drop_dims",
        "sample_and_hold",
    ] {
        assert_eq!(
            listed.iter().filter(|n| **n == wrapper).count(),
            1,
            "{wrapper}"
        );
        assert!(
            serde_json::from_value::<Box<dyn EnvSpec>>(serde_json::json!({ "type": wrapper }))
                .is_err(),
            "{wrapper} needs settings"
        );
    }
}
