//! [`check_policies`]: an action and a duration policy checked as one agent, on top of the
//! checks of each kind.

use super::policy::{probes, synthetic_decisions, task_summary, type_name, PolicyCheckOptions};
use super::report::{guarded, CheckReport, Recorder};
use crate::learner::Agent;
use crate::policy::{DurationSpec, PolicySpec, TaskInfo};
use crate::rng::stream_rng;

/// Check the settings of an action and a duration policy on `task`: every check of
/// [`check_action_policy`](super::check_action_policy) (named `action: ...`) and of
/// [`check_duration_policy`](super::check_duration_policy) (`duration: ...`), and `agent JSON
/// round trip`: the agent of both built policies, through JSON with serde alone, makes the same
/// decisions (action, then duration) from equal RNG streams, before and (with
/// [`PolicyCheckOptions::fit`]) after a fit of both policies to [`synthetic_decisions`].
///
/// ```
/// use gpstps_core::check::{check_policies, PolicyCheckOptions};
/// use gpstps_core::simple::{UniformActionSpec, UniformDurationSpec};
/// use gpstps_core::{ActionSpace, TaskInfo};
///
/// let task = TaskInfo {
///     observation_dim: 3,
///     action_space: ActionSpace::Discrete { n: 2 },
///     tau_max: 5,
///     seed: 0,
/// };
/// let report = check_policies(
///     &UniformActionSpec::default(),
///     &UniformDurationSpec::default(),
///     &task,
///     &PolicyCheckOptions::default(),
/// );
/// assert!(report.is_ok(), "{report}");
/// ```
pub fn check_policies(
    action: &(dyn PolicySpec + 'static),
    duration: &(dyn DurationSpec + 'static),
    task: &TaskInfo,
    options: &PolicyCheckOptions,
) -> CheckReport {
    let subject = format!(
        "agent ({} and {}) on {}",
        type_name(action),
        type_name(duration),
        task_summary(task)
    );
    let mut r = Recorder::new(subject);
    let a = super::action::action_checks(&mut r, "action: ", action, task, options);
    let d = super::duration::duration_checks(&mut r, "duration: ", duration, task, options);
    let name = "agent JSON round trip";
    r.start(name);
    match (a, d) {
        (Some(action), Some(duration)) => {
            agent_round_trip(&mut r, name, Agent { action, duration }, task, options)
        }
        _ => r.note(name, "not run: a policy does not build"),
    }
    r.finish()
}

fn agent_round_trip(
    r: &mut Recorder,
    name: &str,
    agent: Agent,
    task: &TaskInfo,
    o: &PolicyCheckOptions,
) {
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
