//! The action-policy checker, [`check_action_policy`]: what only an action policy must do
//! (its samples and modes lie in the action space, its probabilities are a distribution that
//! its samples follow), on top of the checks both kinds share ([`super::policy`]).

use super::policy::{check_kind, task_summary, type_name, PolicyCheckOptions, Probes};
use super::report::{guarded, CheckReport, Recorder};
use crate::env::{Action, ActionSpace};
use crate::policy::{Policy, PolicySpec, TaskInfo};
use crate::rng::stream_rng;

/// Check the settings `spec` of an action policy, and the policy it builds, against the
/// [`PolicySpec`] and [`Policy`] contracts on `task`.
///
/// The checks (by name): `settings round trip` (through TOML, as a results folder keeps
/// them), `build` (the settings build a policy for the task, twice alike), `samples in the
/// action space` and `modes in the action space` (bounds included) at the test observations,
/// `probabilities` (discrete: one per action, finite, non-negative, summing to 1, the mode
/// among the most probable; continuous: `None`), `samples follow probabilities` (sampled
/// frequencies within 4.5 standard errors), `same stream, same samples` (acting repeats;
/// equal RNG streams give equal samples), `wrong observation length` (an error from every
/// acting method, never a panic; allowed only for a policy whose outputs do not depend on the
/// observation at all), `JSON round trip` (the saved form, with serde alone: the same modes,
/// probabilities and samples from equal streams, and the same JSON again). With
/// [`PolicyCheckOptions::fit`]: `fit` on [`synthetic_decisions`](super::synthetic_decisions)
/// returns a report, and every acting check is repeated on the fitted policy (`... after
/// fit`).
///
/// ```
/// use gpstps_core::check::{check_action_policy, PolicyCheckOptions};
/// use gpstps_core::simple::UniformActionSpec;
/// use gpstps_core::{ActionSpace, TaskInfo};
///
/// let task = TaskInfo {
///     observation_dim: 2,
///     action_space: ActionSpace::Discrete { n: 3 },
///     tau_max: 4,
///     seed: 0,
/// };
/// let report = check_action_policy(&UniformActionSpec::default(), &task, &PolicyCheckOptions::default());
/// assert!(report.is_ok(), "{report}");
/// ```
pub fn check_action_policy(
    spec: &(dyn PolicySpec + 'static),
    task: &TaskInfo,
    options: &PolicyCheckOptions,
) -> CheckReport {
    let subject = format!(
        "action policy {} on {}",
        type_name(spec),
        task_summary(task)
    );
    let mut r = Recorder::new(subject);
    action_checks(&mut r, "", spec, task, options);
    r.finish()
}

/// Every check of [`check_action_policy`], names prefixed by `prefix`; the built policy.
pub(super) fn action_checks(
    r: &mut Recorder,
    prefix: &str,
    spec: &(dyn PolicySpec + 'static),
    task: &TaskInfo,
    o: &PolicyCheckOptions,
) -> Option<Box<dyn Policy>> {
    let boxed = dyn_clone::clone_box(spec);
    let checks =
        |r: &mut Recorder,
         prefix: &str,
         suffix: &str,
         p: &(dyn Policy + 'static),
         probes: &Probes| { acting_checks(r, prefix, suffix, p, task, o, probes) };
    check_kind(r, prefix, &boxed, || spec.build(task), task, o, &checks)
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

/// The checks only an action policy has, names `{prefix}{check}{suffix}`.
fn acting_checks(
    r: &mut Recorder,
    prefix: &str,
    suffix: &str,
    p: &(dyn Policy + 'static),
    task: &TaskInfo,
    o: &PolicyCheckOptions,
    probes: &Probes,
) {
    let n = |s: &str| format!("{prefix}{s}{suffix}");
    let space = &task.action_space;
    let (samples, modes, probs, freq) = (
        n("samples in the action space"),
        n("modes in the action space"),
        n("probabilities"),
        n("samples follow probabilities"),
    );
    for name in [&samples, &modes, &probs, &freq] {
        r.start(name);
    }
    // The probabilities at each probe, where they are valid (for the frequencies below).
    let mut valid: Vec<Option<Vec<f64>>> = Vec::new();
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
                valid.push(None);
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
        valid.push(match (pr, space) {
            (Err(e), _) => {
                r.fail(&probs, format!("at {obs:?}: probabilities failed: {e}"));
                None
            }
            (Ok(None), ActionSpace::Continuous { .. }) => None,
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
                    Some(v)
                }
            }
        });
    }
    let ActionSpace::Discrete { n } = space else {
        r.note(&probs, "None, as a continuous policy should");
        r.note(&freq, "not applicable: continuous actions");
        return;
    };
    // Sampled frequencies against the probabilities, at the first two probes.
    let mut worst = 0.0f64;
    for (i, (obs, _)) in probes.iter().take(2).enumerate() {
        let Some(Some(pv)) = valid.get(i) else {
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
