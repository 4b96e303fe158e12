//! The public policy checker: the core's uniform policies pass it, small policies written
//! against the public API pass it as written, and each seeded defect is found by the check
//! that names it.

use gpstps_core::check::{
    check_action_policy, check_duration_policy, check_policies, PolicyCheckOptions,
    PolicyCheckReport,
};
use gpstps_core::policy::{check_input_len, not_prepared, round_duration};
use gpstps_core::simple::{UniformAction, UniformDuration};
use gpstps_core::{
    Action, ActionSpace, Agent, DecisionData, DurationInput, DurationPolicy, FitReport, Policy,
    PolicyError, StpsRng, TaskInfo,
};
use rand::RngExt;
use serde::{Deserialize, Serialize};

fn task(n: usize, observation_dim: usize) -> TaskInfo {
    TaskInfo {
        observation_dim,
        action_space: ActionSpace::Discrete { n },
        tau_max: 5,
        seed: 0,
    }
}

fn failed(report: &PolicyCheckReport) -> Vec<&str> {
    report.failures().iter().map(|c| c.name.as_str()).collect()
}

#[test]
fn uniform_policies_pass() {
    for (n, d) in [(2, 1), (3, 2), (5, 4)] {
        let agent = Agent {
            action: Box::new(UniformAction::default()),
            duration: Box::new(UniformDuration::default()),
        };
        let report = check_policies(&agent, &task(n, d), &PolicyCheckOptions::default());
        assert!(report.is_ok(), "{report}");
        // They keep the observation length they were prepared for and refuse others.
        let wrong = report.get("action: wrong observation length").unwrap();
        assert!(wrong.detail.contains("refused"), "{report}");
    }
    // A prepared (saved) uniform policy passes too.
    let mut prepared = UniformDuration::default();
    prepared.prepare(&task(2, 1)).unwrap();
    let report = check_duration_policy(&prepared, &task(2, 1), &Default::default());
    assert!(report.is_ok(), "{report}");
}

/// One thing wrong with a test policy.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Defect {
    /// What `fit` learns is not serialised: a saved policy forgets it.
    Forgets,
    /// The observation is indexed without a length check.
    NoLengthCheck,
    /// Durations are drawn from `0..=tau_max`.
    SamplesZero,
}

/// A learned preference over discrete actions, tilted by the first observation entry:
/// p_k proportional to exp(logit_k + 0.3 k obs[0]).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
struct Preference {
    #[serde(default)]
    actions: usize,
    #[serde(default)]
    observation_dim: usize,
    #[serde(default)]
    logits: Vec<f64>,
    #[serde(default)]
    defect: Option<Defect>,
    /// Where the `Forgets` defect keeps what it learns.
    #[serde(skip)]
    unsaved: Vec<f64>,
}

impl Preference {
    fn with(defect: Option<Defect>) -> Self {
        Preference {
            defect,
            ..Preference::default()
        }
    }

    fn probs(&self, obs: &[f64]) -> Result<Vec<f64>, PolicyError> {
        if self.actions == 0 {
            return Err(not_prepared("preference"));
        }
        if self.defect == Some(Defect::NoLengthCheck) {
            // Reads the last entry it expects, unchecked.
            let _ = obs[self.observation_dim - 1];
        } else {
            check_input_len("the observation", self.observation_dim, obs.len())?;
        }
        let learned = if self.defect == Some(Defect::Forgets) {
            &self.unsaved
        } else {
            &self.logits
        };
        let z: Vec<f64> = (0..self.actions)
            .map(|k| learned.get(k).copied().unwrap_or(0.0) + 0.3 * k as f64 * obs[0])
            .collect();
        let top = z.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let e: Vec<f64> = z.iter().map(|v| (v - top).exp()).collect();
        let sum: f64 = e.iter().sum();
        Ok(e.iter().map(|v| v / sum).collect())
    }
}

#[typetag::serde(name = "check-test-preference")]
impl Policy for Preference {
    fn prepare(&mut self, task: &TaskInfo) -> Result<(), PolicyError> {
        match task.action_space {
            ActionSpace::Discrete { n } if n >= 1 && task.observation_dim >= 1 => {
                self.actions = n;
                self.observation_dim = task.observation_dim;
                Ok(())
            }
            _ => Err(PolicyError::Incompatible("discrete actions only".into())),
        }
    }
    fn sample(&self, obs: &[f64], rng: &mut StpsRng) -> Result<Action, PolicyError> {
        let p = self.probs(obs)?;
        let u: f64 = rng.random();
        let mut acc = 0.0;
        for (k, pk) in p.iter().enumerate() {
            acc += pk;
            if u < acc {
                return Ok(Action::Discrete(k));
            }
        }
        Ok(Action::Discrete(p.len() - 1))
    }
    fn mode(&self, obs: &[f64]) -> Result<Action, PolicyError> {
        let p = self.probs(obs)?;
        let best = (0..p.len()).fold(0, |b, k| if p[k] > p[b] { k } else { b });
        Ok(Action::Discrete(best))
    }
    fn probabilities(&self, obs: &[f64]) -> Result<Option<Vec<f64>>, PolicyError> {
        self.probs(obs).map(Some)
    }
    fn fit(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError> {
        // Log of the weighted share of each action.
        let mut w = vec![1e-3; self.actions];
        for (a, &wi) in data.actions.iter().zip(&data.weights) {
            if let Action::Discrete(k) = a {
                if *k < self.actions {
                    w[*k] += wi;
                }
            }
        }
        let logits: Vec<f64> = w.iter().map(|v| v.ln()).collect();
        if self.defect == Some(Defect::Forgets) {
            self.unsaved = logits;
        } else {
            self.logits = logits;
        }
        Ok(FitReport::default())
    }
    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}

/// Durations uniform on `1..=tau_max` (or, with `SamplesZero`, on `0..=tau_max`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
struct Spread {
    #[serde(default)]
    tau_max: u32,
    #[serde(default)]
    observation_dim: usize,
    #[serde(default)]
    defect: Option<Defect>,
}

impl Spread {
    fn ready(&self, obs: &[f64]) -> Result<u32, PolicyError> {
        if self.tau_max == 0 {
            return Err(not_prepared("spread"));
        }
        check_input_len("the observation", self.observation_dim, obs.len())?;
        Ok(self.tau_max)
    }
}

#[typetag::serde(name = "check-test-spread")]
impl DurationPolicy for Spread {
    fn prepare(&mut self, task: &TaskInfo) -> Result<(), PolicyError> {
        gpstps_core::policy::prepare_tau_max(&mut self.tau_max, task, "spread")?;
        self.observation_dim = task.observation_dim;
        Ok(())
    }
    fn input(&self) -> DurationInput {
        DurationInput::State
    }
    fn sample(&self, obs: &[f64], _a: &Action, rng: &mut StpsRng) -> Result<u32, PolicyError> {
        let t = self.ready(obs)?;
        let low = if self.defect == Some(Defect::SamplesZero) {
            0
        } else {
            1
        };
        Ok(rng.random_range(low..=t))
    }
    fn mean(&self, obs: &[f64], _a: &Action) -> Result<f64, PolicyError> {
        Ok((1.0 + self.ready(obs)? as f64) / 2.0)
    }
    fn std(&self, obs: &[f64], _a: &Action) -> Result<f64, PolicyError> {
        let n = self.ready(obs)? as f64;
        Ok(((n * n - 1.0) / 12.0).sqrt())
    }
    fn mode(&self, obs: &[f64], a: &Action) -> Result<u32, PolicyError> {
        Ok(round_duration(self.mean(obs, a)?, self.ready(obs)?))
    }
    fn fit(&mut self, _data: &DecisionData) -> Result<FitReport, PolicyError> {
        Ok(FitReport::default())
    }
    fn clone_box(&self) -> Box<dyn DurationPolicy> {
        Box::new(self.clone())
    }
}

#[test]
fn the_test_policies_as_written_pass() {
    let agent = Agent {
        action: Box::new(Preference::with(None)),
        duration: Box::new(Spread::default()),
    };
    let report = check_policies(&agent, &task(3, 2), &PolicyCheckOptions::default());
    eprintln!("{report}");
    assert!(report.is_ok(), "{report}");
    assert!(report.get("action: JSON round trip after fit").is_some());
    assert!(report.get("agent JSON round trip").is_some());
}

#[test]
fn a_round_trip_that_loses_the_learned_state_is_found() {
    let report = check_action_policy(
        &Preference::with(Some(Defect::Forgets)),
        &task(3, 2),
        &PolicyCheckOptions::default(),
    );
    eprintln!("{report}");
    // Before any fit there is nothing to lose.
    assert_eq!(failed(&report), ["JSON round trip after fit"], "{report}");
    assert!(
        report
            .get("JSON round trip after fit")
            .unwrap()
            .detail
            .contains("differ after the round trip"),
        "{report}"
    );
    // The agent-level check finds it too.
    let agent = Agent {
        action: Box::new(Preference::with(Some(Defect::Forgets))),
        duration: Box::new(Spread::default()),
    };
    let report = check_policies(&agent, &task(3, 2), &PolicyCheckOptions::default());
    assert_eq!(
        failed(&report),
        ["action: JSON round trip after fit", "agent JSON round trip"],
        "{report}"
    );
}

#[test]
fn a_duration_of_zero_is_found() {
    let report = check_duration_policy(
        &Spread {
            defect: Some(Defect::SamplesZero),
            ..Spread::default()
        },
        &task(2, 1),
        &PolicyCheckOptions::default(),
    );
    eprintln!("{report}");
    assert_eq!(
        failed(&report),
        ["samples in 1..=tau_max", "samples in 1..=tau_max after fit"],
        "{report}"
    );
    assert!(
        report
            .get("samples in 1..=tau_max")
            .unwrap()
            .detail
            .contains("sampled duration 0"),
        "{report}"
    );
}

#[test]
fn a_panic_on_a_short_observation_is_reported_not_raised() {
    let report = check_action_policy(
        &Preference::with(Some(Defect::NoLengthCheck)),
        &task(2, 3),
        &PolicyCheckOptions::default(),
    );
    eprintln!("{report}");
    assert_eq!(
        failed(&report),
        [
            "wrong observation length",
            "wrong observation length after fit"
        ],
        "{report}"
    );
    assert!(
        report
            .get("wrong observation length")
            .unwrap()
            .detail
            .contains("panicked"),
        "{report}"
    );
}

#[test]
fn a_policy_that_does_not_fit_the_task_fails_prepare_only() {
    let continuous = TaskInfo {
        observation_dim: 1,
        action_space: ActionSpace::Continuous {
            low: vec![-1.0],
            high: vec![1.0],
        },
        tau_max: 3,
        seed: 0,
    };
    let report = check_action_policy(&UniformAction::default(), &continuous, &Default::default());
    assert_eq!(failed(&report), ["prepare"], "{report}");
    assert!(report.to_string().contains("FAIL prepare"), "{report}");
}
