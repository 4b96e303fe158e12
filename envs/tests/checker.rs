//! The public environment checker ([`gpstps_core::check::check_env`], Gymnasium's `check_env`
//! in spirit) run over every task this crate registers that builds with default settings
//! (both crane settings, both bucket garbages, `grid-beacon` with and without its bump
//! sensor, the five classic-control tasks) and over each weak-observation wrapper around each
//! of them. Each case says what its task promises beyond the traits (a random or fixed start,
//! which observation dimensions are bounded by the declared range, whether its next step is a
//! function of `state()` alone); the checker does the rest. Every spec is built through serde,
//! as a config's `[env]` table is.
//!
//! All failures of all cases are reported together.

use gpstps_core::check::{
    check_env, EnvCheckOptions, ObservationLimit as Limit, StartKind as Start,
};
use gpstps_core::EnvSpec;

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
        out.push(Case {
            label: format!("decision_cost around {}", base.label),
            table: json!({"type": "decision_cost", "cost": 0.5, "inner": inner}),
            start: base.start,
            limits: base.limits.clone(),
            slack: 0.0,
            markov: base.markov,
        });
        out.push(base);
    }
    out
}

impl Case {
    fn options(&self) -> EnvCheckOptions {
        EnvCheckOptions {
            start: self.start,
            limits: Some(self.limits.clone()),
            slack: self.slack,
            markov: self.markov,
            ..EnvCheckOptions::default()
        }
    }
}

#[test]
fn every_registered_task_passes_the_checker() {
    let all = cases();
    let mut failed = Vec::new();
    for case in &all {
        let report = check_env(case.spec().as_ref(), &case.options());
        if !report.is_ok() {
            failed.push(format!("{}:\n{report}", case.label));
        }
    }
    assert!(
        failed.is_empty(),
        "{} of {} environments fail the checker:\n{}",
        failed.len(),
        all.len(),
        failed.join("\n")
    );
}

/// The registered environment types (the registry behind `stps list`).
fn registered() -> Vec<String> {
    gpstps_core::registry::registered(Some(gpstps_core::registry::Kind::Env))
        .iter()
        .map(|r| r.name.to_string())
        .collect()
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
}
