//! The GPPS fixed-duration policy.

use gpstps_baselines::{FixedDuration, FixedDurationSpec};
use gpstps_core::{
    Action, ActionSpace, DecisionData, DurationPolicy, DurationSpec, PolicyError, StpsRng, TaskInfo,
};
use ndarray::Array2;
use rand::SeedableRng;

fn task() -> TaskInfo {
    TaskInfo {
        observation_dim: 1,
        action_space: ActionSpace::Discrete { n: 2 },
        tau_max: 6,
        seed: 0,
    }
}

#[test]
fn always_the_same_duration() {
    let mut p = FixedDurationSpec::new(3)
        .build_policy(&task())
        .expect("valid");
    let mut rng = StpsRng::seed_from_u64(1);
    let a = Action::Discrete(1);
    for s in [0.0, 2.0, 7.5] {
        assert_eq!(p.sample(&[s], &a, &mut rng).unwrap(), 3);
        assert_eq!(p.mode(&[s], &a).unwrap(), 3);
        assert_eq!(p.mean(&[s], &a).unwrap(), 3.0);
        assert_eq!(p.std(&[s], &a).unwrap(), 0.0);
    }
    let data = DecisionData {
        observations: Array2::zeros((2, 1)),
        actions: vec![Action::Discrete(0), Action::Discrete(1)],
        durations: vec![1, 6],
        weights: vec![1.0, 0.0],
        duration_draws: Vec::new(),
    };
    let report = p.fit(&data).expect("no-op");
    assert_eq!(report.points, 1);
    assert!(report.note.contains("nothing to fit"));
    let built = FixedDurationSpec::new(3).build_policy(&task()).unwrap();
    assert_eq!(p, built, "fitting changes nothing");
    // An observation of the wrong length is an error.
    assert!(p.mode(&[0.0, 1.0], &a).is_err());
    assert!(p.sample(&[], &a, &mut rng).is_err());
}

#[test]
fn refuses_durations_outside_one_to_tau_max() {
    for d in [0, 7] {
        match FixedDurationSpec::new(d).build(&task()) {
            Err(PolicyError::BadConfig { field, .. }) => assert_eq!(field, "duration"),
            other => panic!("duration {d}: {other:?}"),
        }
    }
    FixedDurationSpec::new(6)
        .build(&task())
        .expect("6 = tau_max is allowed");
    let no_durations = TaskInfo {
        tau_max: 0,
        ..task()
    };
    assert!(matches!(
        FixedDurationSpec::new(1).build(&no_durations),
        Err(PolicyError::Incompatible(_))
    ));
}

#[test]
fn typetag_config_and_saved_round_trips() {
    let spec: Box<dyn DurationSpec> =
        serde_json::from_str(r#"{"type": "fixed", "duration": 2}"#).expect("parses");
    let json = serde_json::to_string(&spec).expect("serialises");
    assert_eq!(json, r#"{"type":"fixed","duration":2}"#);
    assert!(serde_json::from_str::<Box<dyn DurationSpec>>(
        r#"{"type":"fixed","duration":2,"x":1}"#
    )
    .is_err());
    // The built policy acts at once and keeps the task facts it acts on.
    let p = spec.build(&task()).expect("valid");
    assert_eq!(p.mode(&[0.0], &Action::Discrete(0)).unwrap(), 2);
    let saved = serde_json::to_string(&p).expect("serialises");
    assert_eq!(
        saved,
        r#"{"type":"fixed","duration":2,"observation_dim":1}"#
    );
    let back: Box<dyn DurationPolicy> = serde_json::from_str(&saved).expect("loads");
    assert_eq!(back.mode(&[5.0], &Action::Discrete(1)).unwrap(), 2);
    // A saved policy refuses an observation of another length.
    assert!(back.mode(&[5.0, 1.0], &Action::Discrete(1)).is_err());
    // A hand-edited saved duration of 0 is an error when it acts, not a duration.
    let zero: FixedDuration =
        serde_json::from_str(r#"{"duration":0,"observation_dim":1}"#).expect("parses");
    assert!(matches!(
        zero.mode(&[0.0], &Action::Discrete(0)),
        Err(PolicyError::Act { .. })
    ));
    assert!(serde_json::from_str::<Box<dyn DurationPolicy>>(
        r#"{"type":"fixed","duration":2,"observation_dim":1,"x":1}"#
    )
    .is_err());
}

const FIXED_SWEEP: &str = r#"
iterations = 1
episodes_per_iteration = 2
tau_max = 4
fixed_durations = [1, 4]
[env]
type = "counter"
actions = 2
truncate_after = 5
[[methods]]
name = "learned"
action = { type = "uniform_action" }
duration = { type = "uniform_duration" }
learner = { type = "none" }
"#;

#[test]
fn fixed_durations_expand_into_fixed_methods() {
    let cfg = gpstps_core::experiment::ExperimentConfig::from_toml(FIXED_SWEEP).expect("valid");
    let names: Vec<&str> = cfg.methods.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["learned", "gpps-d1", "gpps-d4"]);
    assert!(cfg.fixed_durations.is_empty());
    let a = Action::Discrete(0);
    let task = cfg.task().unwrap();
    let obs = [0.0; 5];
    let d4 = cfg.build_agent(&cfg.methods[2], &task).unwrap();
    let d1 = cfg.build_agent(&cfg.methods[1], &task).unwrap();
    assert_eq!(d4.duration.mode(&obs, &a).unwrap(), 4);
    assert_eq!(d1.duration.mode(&obs, &a).unwrap(), 1);
    // The fixed methods say their duration; the learned one has none.
    let fixed: Vec<Option<u32>> = cfg
        .methods
        .iter()
        .map(|m| m.duration.fixed_duration())
        .collect();
    assert_eq!(fixed, [None, Some(1), Some(4)]);
    // The copies keep the first method's action policy and learner.
    assert_eq!(
        serde_json::to_string(&cfg.methods[1].action).unwrap(),
        serde_json::to_string(&cfg.methods[0].action).unwrap()
    );
    assert_eq!(
        serde_json::to_string(&cfg.methods[1].learner).unwrap(),
        serde_json::to_string(&cfg.methods[0].learner).unwrap()
    );

    let bad = FIXED_SWEEP.replace("[1, 4]", "[1, 5]");
    let err = gpstps_core::experiment::ExperimentConfig::from_toml(&bad).unwrap_err();
    assert!(err.to_string().contains("fixed_durations[1]"), "{err}");
    let clash = FIXED_SWEEP.replace("name = \"learned\"", "name = \"gpps-d1\"");
    let err = gpstps_core::experiment::ExperimentConfig::from_toml(&clash).unwrap_err();
    assert!(err.to_string().contains("used twice"), "{err}");
}
