//! What the action and duration checkers share: their options, the synthetic decisions a
//! policy is fitted to, the test observations, and the checks that ask the same of both kinds
//! (the settings build and round-trip, acting repeats, wrong observation lengths are refused,
//! the saved form acts as the policy did).

use super::report::{guarded, Recorder};
use super::sample_action;
use crate::env::{Action, ActionSpace};
use crate::error::PolicyError;
use crate::policy::{DecisionData, DurationPolicy, FitReport, Policy, TaskInfo};
use crate::rng::{stream_rng, StpsRng};
use ndarray::Array2;
use rand::RngExt;
use serde::de::DeserializeOwned;
use serde::Serialize;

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
    let mut observations = Array2::zeros((rows, d));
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
        for (j, v) in o.into_iter().enumerate() {
            observations[[i, j]] = v;
        }
        actions.push(a);
        durations.push(tau);
        weights.push(w);
    }
    DecisionData {
        observations,
        actions,
        durations,
        weights,
        duration_draws: Vec::new(),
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

/// The test observations, each with an action drawn from the task's space (the input of a
/// duration policy pi_tau(tau | s, a)).
pub(super) type Probes = [(Vec<f64>, Action)];

pub(super) fn probes(task: &TaskInfo, o: &PolicyCheckOptions) -> Vec<(Vec<f64>, Action)> {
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

/// The `type` of a type-tagged value, for report subjects.
pub(super) fn type_name<T: Serialize + ?Sized>(value: &T) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v.get("type").and_then(|t| t.as_str()).map(str::to_string))
        .unwrap_or_else(|| "(unnamed)".into())
}

/// The task, for report subjects.
pub(super) fn task_summary(task: &TaskInfo) -> String {
    format!(
        "observation_dim {}, {:?}, tau_max {}",
        task.observation_dim, task.action_space, task.tau_max
    )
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

/// A built policy of either kind, as the shared checks see it.
pub(super) trait Checked: Clone + Serialize + DeserializeOwned {
    /// The policy behind the box.
    type Inner: ?Sized;
    /// The policy behind the box.
    fn inner(&self) -> &Self::Inner;
    /// What the policy says at a probe without sampling (mode and probabilities, or mode, mean
    /// and std), printed, so that equal text means bit-equal values; an error is part of it.
    fn says(&self, obs: &[f64], action: &Action) -> String;
    /// `n` samples at a probe from `rng`, printed.
    fn samples(&self, obs: &[f64], action: &Action, rng: &mut StpsRng, n: usize) -> Vec<String>;
    /// The acting methods that accept `obs` (one of a wrong length) rather than fail.
    fn accepted_by(&self, obs: &[f64], action: &Action, rng: &mut StpsRng) -> Vec<&'static str>;
    /// Fit to weighted decisions.
    fn fit_to(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError>;
}

impl Checked for Box<dyn Policy> {
    type Inner = dyn Policy;
    fn inner(&self) -> &(dyn Policy + 'static) {
        self.as_ref()
    }
    fn says(&self, obs: &[f64], _action: &Action) -> String {
        format!(
            "mode {:?}, probabilities {:?}",
            self.mode(obs),
            self.probabilities(obs)
        )
    }
    fn samples(&self, obs: &[f64], _action: &Action, rng: &mut StpsRng, n: usize) -> Vec<String> {
        (0..n)
            .map(|_| format!("{:?}", self.sample(obs, rng)))
            .collect()
    }
    fn accepted_by(&self, obs: &[f64], _action: &Action, rng: &mut StpsRng) -> Vec<&'static str> {
        [
            ("sample", self.sample(obs, rng).is_ok()),
            ("mode", self.mode(obs).is_ok()),
            ("probabilities", self.probabilities(obs).is_ok()),
        ]
        .into_iter()
        .filter_map(|(m, ok)| ok.then_some(m))
        .collect()
    }
    fn fit_to(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError> {
        self.fit(data)
    }
}

impl Checked for Box<dyn DurationPolicy> {
    type Inner = dyn DurationPolicy;
    fn inner(&self) -> &(dyn DurationPolicy + 'static) {
        self.as_ref()
    }
    fn says(&self, obs: &[f64], action: &Action) -> String {
        format!(
            "mode {:?}, mean {:?}, std {:?}",
            self.mode(obs, action),
            self.mean(obs, action),
            self.std(obs, action)
        )
    }
    fn samples(&self, obs: &[f64], action: &Action, rng: &mut StpsRng, n: usize) -> Vec<String> {
        (0..n)
            .map(|_| format!("{:?}", self.sample(obs, action, rng)))
            .collect()
    }
    fn accepted_by(&self, obs: &[f64], action: &Action, rng: &mut StpsRng) -> Vec<&'static str> {
        [
            ("sample", self.sample(obs, action, rng).is_ok()),
            ("mode", self.mode(obs, action).is_ok()),
            ("mean", self.mean(obs, action).is_ok()),
            ("std", self.std(obs, action).is_ok()),
        ]
        .into_iter()
        .filter_map(|(m, ok)| ok.then_some(m))
        .collect()
    }
    fn fit_to(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError> {
        self.fit(data)
    }
}

/// The checks a policy kind adds to the shared ones, at one stage (`""` before a fit,
/// `" after fit"` after): `(recorder, prefix, suffix, policy, probes)`.
pub(super) type KindChecks<'a, I> = &'a dyn Fn(&mut Recorder, &str, &str, &I, &Probes);

/// Every check of one policy kind, names prefixed by `prefix`: `build` (the settings build a
/// policy for the task, twice alike), `settings round trip` (through TOML, as `config.toml`
/// keeps them), then at each stage the kind's own checks and `same stream, same samples`,
/// `wrong observation length` and `JSON round trip`; with [`PolicyCheckOptions::fit`], `fit`
/// on [`synthetic_decisions`] and every stage check again `... after fit`. Returns the
/// policy as built, if it was.
pub(super) fn check_kind<S, P>(
    r: &mut Recorder,
    prefix: &str,
    spec: &S,
    build: impl Fn() -> Result<P, PolicyError>,
    task: &TaskInfo,
    o: &PolicyCheckOptions,
    kind_checks: KindChecks<'_, P::Inner>,
) -> Option<P>
where
    S: Serialize + DeserializeOwned,
    P: Checked,
{
    let n = |s: &str| format!("{prefix}{s}");
    settings_round_trip(r, &n("settings round trip"), spec);
    let name = n("build");
    r.start(&name);
    let built = match guarded("build", &build) {
        Ok(Ok(p)) => p,
        Ok(Err(e)) => {
            r.fail(&name, format!("build failed: {e}"));
            return None;
        }
        Err(msg) => {
            r.fail(&name, msg);
            return None;
        }
    };
    match guarded("a second build", &build) {
        Ok(Ok(again)) => {
            if serde_json::to_string(&again).ok() != serde_json::to_string(&built).ok() {
                r.fail(&name, "two builds from the same settings and task differ");
            }
        }
        Ok(Err(e)) => r.fail(&name, format!("a second build failed: {e}")),
        Err(msg) => r.fail(&name, msg),
    }
    let probes = probes(task, o);
    let stage = |r: &mut Recorder, suffix: &str, p: &P| {
        kind_checks(r, prefix, suffix, p.inner(), &probes);
        shared_acting_checks(r, prefix, suffix, p, task, o, &probes);
    };
    stage(r, "", &built);
    if o.fit {
        let name = n("fit");
        r.start(&name);
        let data = synthetic_decisions(task, o.observation_range.as_ref(), o.fit_rows, o.seed);
        let mut fitted = built.clone();
        match guarded("fit", || fitted.fit_to(&data)) {
            Ok(Ok(report)) => {
                r.note(&name, fit_note(&data, &report));
                stage(r, " after fit", &fitted);
            }
            Ok(Err(e)) => r.fail(&name, format!("fit failed: {e}")),
            Err(msg) => r.fail(&name, msg),
        }
    }
    Some(built)
}

/// The settings serialise to TOML (as a results folder's `config.toml` keeps them) and read
/// back to the same settings.
fn settings_round_trip<S: Serialize + DeserializeOwned>(r: &mut Recorder, name: &str, spec: &S) {
    r.start(name);
    let value = match toml::Value::try_from(spec) {
        Ok(v) => v,
        Err(e) => {
            r.fail(name, format!("the settings do not serialise to TOML: {e}"));
            return;
        }
    };
    match value.clone().try_into::<S>() {
        Ok(back) => match toml::Value::try_from(&back) {
            Ok(again) if again == value => {}
            Ok(again) => r.fail(
                name,
                format!("the settings read back differently: {value} -> {again}"),
            ),
            Err(e) => r.fail(
                name,
                format!("the settings read back do not serialise: {e}"),
            ),
        },
        Err(e) => r.fail(
            name,
            format!("the settings do not read back from TOML: {e}"),
        ),
    }
}

fn fit_note(data: &DecisionData, report: &FitReport) -> String {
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

/// `same stream, same samples`, `wrong observation length` and `JSON round trip`.
fn shared_acting_checks<P: Checked>(
    r: &mut Recorder,
    prefix: &str,
    suffix: &str,
    p: &P,
    task: &TaskInfo,
    o: &PolicyCheckOptions,
    probes: &Probes,
) {
    let n = |s: &str| format!("{prefix}{s}{suffix}");
    let (stream, wrong, json) = (
        n("same stream, same samples"),
        n("wrong observation length"),
        n("JSON round trip"),
    );
    for name in [&stream, &wrong, &json] {
        r.start(name);
    }
    for (i, (obs, a)) in probes.iter().enumerate().take(4) {
        let out = guarded("acting", || {
            let mut r1 = stream_rng(o.seed, &[4, i as u64]);
            let mut r2 = stream_rng(o.seed, &[4, i as u64]);
            let same_samples = p.samples(obs, a, &mut r1, 10) == p.samples(obs, a, &mut r2, 10);
            (same_samples, p.says(obs, a) == p.says(obs, a))
        });
        match out {
            Ok((true, true)) => {}
            Ok((s, m)) => r.fail(
                &stream,
                format!(
                    "at {obs:?}, {a}: repeated calls differ (samples from equal streams equal: \
                     {s}, what it says without sampling equal: {m})"
                ),
            ),
            Err(msg) => r.fail(&stream, msg),
        }
    }

    // A wrong-length observation is refused, unless nothing the policy says depends on the
    // observation at all.
    let d = task.observation_dim;
    let seen: Vec<String> = probes.iter().map(|(obs, a)| p.says(obs, a)).collect();
    let a0 = &probes[0].1;
    let mut accepted = Vec::new();
    for len in wrong_lengths(d) {
        let obs = vec![0.5; len];
        let mut rng = stream_rng(o.seed, &[5]);
        match guarded("acting on a wrong-length observation", || {
            (p.accepted_by(&obs, a0, &mut rng), p.says(&obs, a0))
        }) {
            Ok((methods, _)) if methods.is_empty() => {}
            Ok((methods, says)) => accepted.push((len, methods, says)),
            Err(msg) => r.fail(&wrong, format!("length {len}: {msg}")),
        }
    }
    if accepted.is_empty() {
        if !r.failed(&wrong) {
            r.note(&wrong, format!("refused at lengths {:?}", wrong_lengths(d)));
        }
    } else {
        let constant = seen.iter().all(|s| *s == seen[0])
            && accepted.iter().all(|(_, _, says)| *says == seen[0]);
        let listed: Vec<String> = accepted
            .iter()
            .map(|(len, methods, _)| format!("length {len} by {}", methods.join(", ")))
            .collect();
        if constant {
            r.note(
                &wrong,
                format!(
                    "accepted ({}), allowed: the policy's outputs do not depend on the observation",
                    listed.join("; ")
                ),
            );
        } else {
            for l in listed {
                r.fail(
                    &wrong,
                    format!("an observation of the wrong length was accepted: {l} (observation_dim {d})"),
                );
            }
        }
    }

    // The saved form, with serde alone, acts exactly as the policy.
    let text = match guarded("serialising", || serde_json::to_string(p)) {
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
    let back: P = match serde_json::from_str(&text) {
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
            let mut r1 = stream_rng(o.seed, &[6, i as u64]);
            let mut r2 = stream_rng(o.seed, &[6, i as u64]);
            let before = (p.says(obs, a), p.samples(obs, a, &mut r1, 5));
            let after = (back.says(obs, a), back.samples(obs, a, &mut r2, 5));
            (before, after)
        });
        match same {
            Ok((before, after)) if before == after => {}
            Ok((before, after)) => r.fail(
                &json,
                format!(
                    "at {obs:?}, {a}: after the round trip it says {} (was {}){}",
                    after.0,
                    before.0,
                    if before.1 == after.1 {
                        ""
                    } else {
                        ", and the samples differ"
                    }
                ),
            ),
            Err(msg) => r.fail(&json, msg),
        }
    }
    if !r.failed(&json) {
        r.note(&json, format!("{} bytes", text.len()));
    }
}
