//! The public policy checker: the core's uniform policies pass it, small policies written
//! against the public API pass it as written, and each seeded defect is found by the check
//! that names it.

use gpstps_core::check::{
    check_action_policy, check_duration_policy, check_policies, PolicyCheckOptions,
    PolicyCheckReport,
};
use gpstps_core::policy::{check_input_len, round_duration, task_tau_max};
use gpstps_core::simple::{UniformActionSpec, UniformDurationSpec};
use gpstps_core::{
    Action, ActionSpace, DecisionData, DurationInput, DurationPolicy, DurationSpec, FitReport,
    Policy, PolicyError, PolicySpec, StpsRng, TaskInfo,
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
        let report = check_policies(
            &UniformActionSpec::default(),
            &UniformDurationSpec::default(),
            &task(n, d),
            &PolicyCheckOptions::default(),
        );
        assert!(report.is_ok(), "{report}");
        // They keep the observation length they were built for and refuse others.
        let wrong = report.get("action: wrong observation length").unwrap();
        assert!(wrong.detail.contains("refused"), "{report}");
    }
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
    /// `sample_draw` reports a real draw that does not round to its duration.
    DrawsElsewhere,
    /// The settings are written under another name than they are read.
    MisnamedSetting,
}

/// The settings of [`Preference`]: which defect it has, and a prior tilt.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PreferenceSpec {
    #[serde(default)]
    defect: Option<Defect>,
    #[serde(default)]
    tilt: f64,
}

impl PreferenceSpec {
    fn with(defect: Option<Defect>) -> Self {
        PreferenceSpec { defect, tilt: 0.3 }
    }
}

#[typetag::serde(name = "check-test-preference")]
impl PolicySpec for PreferenceSpec {
    fn build(&self, task: &TaskInfo) -> Result<Box<dyn Policy>, PolicyError> {
        match task.action_space {
            ActionSpace::Discrete { n } if n >= 1 && task.observation_dim >= 1 => {
                Ok(Box::new(Preference {
                    actions: n,
                    observation_dim: task.observation_dim,
                    tilt: self.tilt,
                    logits: Vec::new(),
                    defect: self.defect,
                    unsaved: Vec::new(),
                }))
            }
            _ => Err(PolicyError::Incompatible("discrete actions only".into())),
        }
    }
}

/// A learned preference over discrete actions, tilted by the first observation entry:
/// p_k proportional to exp(logit_k + tilt k obs[0]).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Preference {
    actions: usize,
    observation_dim: usize,
    tilt: f64,
    logits: Vec<f64>,
    defect: Option<Defect>,
    /// Where the `Forgets` defect keeps what it learns.
    #[serde(skip)]
    unsaved: Vec<f64>,
}

impl Preference {
    fn probs(&self, obs: &[f64]) -> Result<Vec<f64>, PolicyError> {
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
            .map(|k| learned.get(k).copied().unwrap_or(0.0) + self.tilt * k as f64 * obs[0])
            .collect();
        let top = z.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let e: Vec<f64> = z.iter().map(|v| (v - top).exp()).collect();
        let sum: f64 = e.iter().sum();
        Ok(e.iter().map(|v| v / sum).collect())
    }
}

#[typetag::serde(name = "check-test-preference")]
impl Policy for Preference {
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
}

/// The settings of [`Spread`]: which defect it has (a misnamed setting is written as
/// `flaw` and read as `defect`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SpreadSpec {
    #[serde(default, rename(serialize = "flaw", deserialize = "defect"))]
    defect: Option<Defect>,
}

#[typetag::serde(name = "check-test-spread")]
impl DurationSpec for SpreadSpec {
    fn build(&self, task: &TaskInfo) -> Result<Box<dyn DurationPolicy>, PolicyError> {
        Ok(Box::new(Spread {
            tau_max: task_tau_max(task)?,
            observation_dim: task.observation_dim,
            defect: self.defect,
        }))
    }
}

/// Durations uniform on `1..=tau_max` (or, with `SamplesZero`, on `0..=tau_max`).
#[derive(Clone, Debug, Serialize, Deserialize)]
struct Spread {
    tau_max: u32,
    observation_dim: usize,
    defect: Option<Defect>,
}

impl Spread {
    fn ready(&self, obs: &[f64]) -> Result<u32, PolicyError> {
        check_input_len("the observation", self.observation_dim, obs.len())?;
        Ok(self.tau_max)
    }
}

#[typetag::serde(name = "check-test-spread")]
impl DurationPolicy for Spread {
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
    fn sample_draw(
        &self,
        obs: &[f64],
        a: &Action,
        _offset: f64,
        rng: &mut StpsRng,
    ) -> Result<(u32, Option<f64>), PolicyError> {
        let t = self.sample(obs, a, rng)?;
        let off = if self.defect == Some(Defect::DrawsElsewhere) {
            1.0
        } else {
            0.2
        };
        Ok((t, Some(f64::from(t) + off)))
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
}

#[test]
fn the_test_policies_as_written_pass() {
    let report = check_policies(
        &PreferenceSpec::with(None),
        &SpreadSpec::default(),
        &task(3, 2),
        &PolicyCheckOptions::default(),
    );
    eprintln!("{report}");
    assert!(report.is_ok(), "{report}");
    for name in [
        "action: settings round trip",
        "action: build",
        "action: JSON round trip after fit",
        "duration: JSON round trip after fit",
        "agent JSON round trip",
    ] {
        assert!(report.get(name).is_some(), "{name} missing: {report}");
    }
}

#[test]
fn a_round_trip_that_loses_the_learned_state_is_found() {
    let report = check_action_policy(
        &PreferenceSpec::with(Some(Defect::Forgets)),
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
            .contains("after the round trip it says"),
        "{report}"
    );
    // The agent-level check finds it too.
    let report = check_policies(
        &PreferenceSpec::with(Some(Defect::Forgets)),
        &SpreadSpec::default(),
        &task(3, 2),
        &PolicyCheckOptions::default(),
    );
    assert_eq!(
        failed(&report),
        ["action: JSON round trip after fit", "agent JSON round trip"],
        "{report}"
    );
}

/// The duration checker on a [`Spread`] with `defect`: the checks that fail (the spec writes
/// its defect under another name than it reads, so `settings round trip` is among them) are
/// `failing`, and `check`'s detail says `detail`.
fn duration_defect_is_found(defect: Defect, failing: [&str; 3], check: &str, detail: &str) {
    let report = check_duration_policy(
        &SpreadSpec {
            defect: Some(defect),
        },
        &task(2, 1),
        &PolicyCheckOptions::default(),
    );
    eprintln!("{report}");
    assert_eq!(failed(&report), failing, "{report}");
    assert!(
        report.get(check).unwrap().detail.contains(detail),
        "{report}"
    );
}

#[test]
fn a_duration_of_zero_is_found() {
    duration_defect_is_found(
        Defect::SamplesZero,
        [
            "settings round trip",
            "samples in 1..=tau_max",
            "samples in 1..=tau_max after fit",
        ],
        "samples in 1..=tau_max",
        "sampled duration 0",
    );
}

#[test]
fn a_draw_that_does_not_round_to_its_duration_is_found() {
    duration_defect_is_found(
        Defect::DrawsElsewhere,
        [
            "settings round trip",
            "draws round to the samples",
            "draws round to the samples after fit",
        ],
        "draws round to the samples",
        "does not round and clip to its duration",
    );
}

#[test]
fn settings_that_do_not_read_back_are_found() {
    // Written as `flaw`, read as `defect` (which denies unknown fields): what a results
    // folder's `config.toml` keeps would not parse again.
    let spec = SpreadSpec {
        defect: Some(Defect::MisnamedSetting),
    };
    let report = check_duration_policy(&spec, &task(2, 1), &PolicyCheckOptions::default());
    assert_eq!(failed(&report), ["settings round trip"], "{report}");
    assert!(
        report
            .get("settings round trip")
            .unwrap()
            .detail
            .contains("do not read back"),
        "{report}"
    );
    // Settings without the defect have nothing to misname.
    let report = check_duration_policy(&SpreadSpec::default(), &task(2, 1), &Default::default());
    assert!(report.is_ok(), "{report}");
}

#[test]
fn a_panic_on_a_short_observation_is_reported_not_raised() {
    let report = check_action_policy(
        &PreferenceSpec::with(Some(Defect::NoLengthCheck)),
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
fn settings_that_do_not_suit_the_task_fail_build_only() {
    let continuous = TaskInfo {
        observation_dim: 1,
        action_space: ActionSpace::Continuous {
            low: vec![-1.0],
            high: vec![1.0],
        },
        tau_max: 3,
        seed: 0,
    };
    let report = check_action_policy(
        &UniformActionSpec::default(),
        &continuous,
        &Default::default(),
    );
    assert_eq!(failed(&report), ["build"], "{report}");
    assert!(report.to_string().contains("FAIL build"), "{report}");
}
