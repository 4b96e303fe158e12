//! The GPPS fixed-duration policy.

use gpstps_baselines::FixedDuration;
use gpstps_core::{
    Action, ActionSpace, DecisionData, DurationPolicy, PolicyError, StpsRng, TaskInfo,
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
    let mut p = FixedDuration::new(3);
    p.prepare(&task()).expect("valid");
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
    };
    let report = p.fit(&data).expect("no-op");
    assert_eq!(report.points, 1);
    assert!(report.note.contains("nothing to fit"));
    let mut prepared = FixedDuration::new(3);
    prepared.prepare(&task()).unwrap();
    assert_eq!(p, prepared, "fitting changes nothing");
    // Used before prepare, or on an observation of the wrong length: an error.
    assert!(FixedDuration::new(3).mode(&[0.0], &a).is_err());
    assert!(p.mode(&[0.0, 1.0], &a).is_err());
}

#[test]
fn refuses_durations_outside_one_to_tau_max() {
    for d in [0, 7] {
        match FixedDuration::new(d).prepare(&task()) {
            Err(PolicyError::BadConfig { field, .. }) => assert_eq!(field, "duration"),
            other => panic!("duration {d}: {other:?}"),
        }
    }
    FixedDuration::new(6)
        .prepare(&task())
        .expect("6 = tau_max is allowed");
}

#[test]
fn typetag_config_round_trip() {
    let mut p: Box<dyn DurationPolicy> =
        serde_json::from_str(r#"{"type": "fixed", "duration": 2}"#).expect("parses");
    let json = serde_json::to_string(&p).expect("serialises");
    assert_eq!(json, r#"{"type":"fixed","duration":2}"#);
    p.prepare(&task()).unwrap();
    assert_eq!(p.mode(&[0.0], &Action::Discrete(0)).unwrap(), 2);
    // A prepared policy keeps the task facts it acts on.
    let json = serde_json::to_string(&p).expect("serialises");
    assert_eq!(json, r#"{"type":"fixed","duration":2,"observation_dim":1}"#);
    assert!(serde_json::from_str::<Box<dyn DurationPolicy>>(
        r#"{"type":"fixed","duration":2,"x":1}"#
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
    let d4 = cfg.prepared_agent(&cfg.methods[2], &task).unwrap();
    let d1 = cfg.prepared_agent(&cfg.methods[1], &task).unwrap();
    assert_eq!(d4.duration.mode(&obs, &a).unwrap(), 4);
    assert_eq!(d1.duration.mode(&obs, &a).unwrap(), 1);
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
