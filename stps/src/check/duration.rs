//! The duration-policy checker, [`check_duration_policy`]: what only a duration policy must
//! do (its samples and modes lie in `1..=tau_max`, its moments are finite and its mode is its
//! mean rounded and clipped), on top of the checks both kinds share ([`super::policy`]).

use super::policy::{check_kind, task_summary, type_name, PolicyCheckOptions, Probes};
use super::report::{guarded, CheckReport, Recorder};
use crate::policy::{round_duration, DurationPolicy, DurationSpec, TaskInfo};
use crate::rng::stream_rng;

/// Check the settings `spec` of a duration policy, and the policy it builds, against the
/// [`DurationSpec`] and [`DurationPolicy`] contracts on `task`.
///
/// The checks (by name): `settings round trip`, `build` (as for
/// [`check_action_policy`](super::check_action_policy)), `samples in 1..=tau_max` and `modes in
/// 1..=tau_max` at the test observations and actions drawn from the task's space, `moments`
/// (finite mean, finite non-negative std, the mode the mean rounded and clipped), `draws round
/// to the samples` (`sample_draw` gives `sample`'s durations from equal streams, and each real
/// draw rounds and clips to its duration), `same
/// stream, same samples`, `wrong observation length` (an error, never a panic; allowed only
/// for a policy that ignores the observation), `JSON round trip` (the saved form, with serde
/// alone: the same modes, means, stds and samples from equal streams, the same JSON again).
/// With [`PolicyCheckOptions::fit`]: `fit` on
/// [`synthetic_decisions`](super::synthetic_decisions), and the acting checks again `... after
/// fit`.
///
/// ```
/// use gpstps_core::check::{check_duration_policy, PolicyCheckOptions};
/// use gpstps_core::simple::UniformDurationSpec;
/// use gpstps_core::{ActionSpace, TaskInfo};
///
/// let task = TaskInfo {
///     observation_dim: 1,
///     action_space: ActionSpace::Discrete { n: 2 },
///     tau_max: 6,
///     seed: 0,
/// };
/// let report = check_duration_policy(&UniformDurationSpec::default(), &task, &Default::default());
/// assert!(report.is_ok(), "{report}");
/// ```
pub fn check_duration_policy(
    spec: &(dyn DurationSpec + 'static),
    task: &TaskInfo,
    options: &PolicyCheckOptions,
) -> CheckReport {
    let subject = format!(
        "duration policy {} on {}",
        type_name(spec),
        task_summary(task)
    );
    let mut r = Recorder::new(subject);
    duration_checks(&mut r, "", spec, task, options);
    r.finish()
}

/// Every check of [`check_duration_policy`], names prefixed by `prefix`; the built policy.
pub(super) fn duration_checks(
    r: &mut Recorder,
    prefix: &str,
    spec: &(dyn DurationSpec + 'static),
    task: &TaskInfo,
    o: &PolicyCheckOptions,
) -> Option<Box<dyn DurationPolicy>> {
    let boxed = dyn_clone::clone_box(spec);
    let checks =
        |r: &mut Recorder,
         prefix: &str,
         suffix: &str,
         p: &(dyn DurationPolicy + 'static),
         probes: &Probes| { acting_checks(r, prefix, suffix, p, task, o, probes) };
    check_kind(r, prefix, &boxed, || spec.build(task), task, o, &checks)
}

/// The checks only a duration policy has, names `{prefix}{check}{suffix}`.
fn acting_checks(
    r: &mut Recorder,
    prefix: &str,
    suffix: &str,
    p: &(dyn DurationPolicy + 'static),
    task: &TaskInfo,
    o: &PolicyCheckOptions,
    probes: &Probes,
) {
    let n = |s: &str| format!("{prefix}{s}{suffix}");
    let tau_max = task.tau_max;
    let (samples, modes, moments) = (
        n("samples in 1..=tau_max"),
        n("modes in 1..=tau_max"),
        n("moments"),
    );
    for name in [&samples, &modes, &moments] {
        r.start(name);
    }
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
    }
    if !r.failed(&samples) {
        let hist: Vec<String> = (1..=tau_max as usize)
            .map(|t| format!("{t}: {}", counts[t]))
            .collect();
        r.note(&samples, format!("sampled {}", hist.join(", ")));
    }
    draw_checks(r, &n("draws round to the samples"), p, tau_max, o, probes);
}

/// `sample_draw` against `sample` from equal streams: the same durations, and each real draw
/// finite and rounding and clipping to its duration (what a fit on the draws relies on).
fn draw_checks(
    r: &mut Recorder,
    name: &str,
    p: &(dyn DurationPolicy + 'static),
    tau_max: u32,
    o: &PolicyCheckOptions,
    probes: &Probes,
) {
    r.start(name);
    for (i, (obs, a)) in probes.iter().enumerate() {
        let (mut plain, mut drawn) = (
            stream_rng(o.seed, &[9, i as u64]),
            stream_rng(o.seed, &[9, i as u64]),
        );
        let pairs = guarded("acting", || {
            (0..20)
                .map(|_| {
                    (
                        p.sample(obs, a, &mut plain),
                        p.sample_draw(obs, a, 0.0, &mut drawn),
                    )
                })
                .collect::<Vec<_>>()
        });
        let pairs = match pairs {
            Ok(pairs) => pairs,
            Err(msg) => {
                r.fail(name, format!("at {obs:?}, {a}: {msg}"));
                continue;
            }
        };
        for pair in pairs {
            match pair {
                // A duration outside the range is reported by `samples in 1..=tau_max`.
                (Ok(t), _) if !(1..=tau_max).contains(&t) => {}
                (Ok(t), Ok((t2, _))) if t != t2 => r.fail(
                    name,
                    format!(
                        "at {obs:?}, {a}: sample_draw gave duration {t2} where sample gave {t} \
                         from the same stream"
                    ),
                ),
                (Ok(t), Ok((_, Some(y)))) if !y.is_finite() || round_duration(y, tau_max) != t => r
                    .fail(
                        name,
                        format!(
                            "at {obs:?}, {a}: draw {y} does not round and clip to its duration \
                             {t} in 1..={tau_max}"
                        ),
                    ),
                (Ok(_), Err(e)) => r.fail(
                    name,
                    format!("at {obs:?}, {a}: sample_draw failed where sample did not: {e}"),
                ),
                // A failing `sample` is reported by `samples in 1..=tau_max`.
                _ => {}
            }
        }
    }
}
