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
        assert_eq!(p.sample(&[s], &a, &mut rng), 3);
        assert_eq!(p.mode(&[s], &a), 3);
        assert_eq!(p.mean(&[s], &a), 3.0);
        assert_eq!(p.std(&[s], &a), 0.0);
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
    assert_eq!(p, FixedDuration::new(3));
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
    let p: Box<dyn DurationPolicy> =
        serde_json::from_str(r#"{"type": "fixed", "duration": 2}"#).expect("parses");
    assert_eq!(p.mode(&[0.0], &Action::Discrete(0)), 2);
    let json = serde_json::to_string(&p).expect("serialises");
    assert_eq!(json, r#"{"type":"fixed","duration":2}"#);
    assert!(serde_json::from_str::<Box<dyn DurationPolicy>>(
        r#"{"type":"fixed","duration":2,"x":1}"#
    )
    .is_err());
}
