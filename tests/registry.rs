//! The registry behind `stps list` and precise config errors: every type a config can
//! name is registered under its typetag name with a description, and config errors point
//! at the field (full path and line) below `type` tables too.

mod common;
use common::{fails, stps, succeeds};

use gpstps::core::experiment::ExperimentConfig;
use gpstps::core::registry::{registered, Kind};
use serde::de::DeserializeOwned;

/// The names typetag knows for `T` (read from its error for an unknown name: fine in a
/// test, which checks that the registry agrees with it).
fn typetag_names<T: DeserializeOwned>() -> Vec<String> {
    let message = serde_json::from_str::<T>(r#"{"type": "\u0000"}"#)
        .err()
        .map(|e| e.to_string())
        .unwrap_or_default();
    // "expected one of `a`, `b`, `c`", "expected `a` or `b`" or "expected `a`".
    let list = message.split("expected ").nth(1).unwrap_or("");
    let mut names: Vec<String> = list
        .split('`')
        .enumerate()
        .filter(|(i, _)| i % 2 == 1)
        .map(|(_, n)| n.to_string())
        .collect();
    names.sort();
    names
}

fn registered_names(kind: Kind) -> Vec<String> {
    let mut names: Vec<String> = registered(Some(kind))
        .iter()
        .map(|r| r.name.to_string())
        .collect();
    names.sort();
    names
}

#[test]
fn every_type_a_config_can_name_is_registered() {
    gpstps::link_all();
    use gpstps::core::{
        DurationPolicy, DurationSpec, EnvSpec, LearnerSpec, Policy, PolicySpec, ReturnTransform,
    };
    use gpstps::kernels::Kernel;
    let cases = [
        (Kind::Env, typetag_names::<Box<dyn EnvSpec>>()),
        (Kind::Policy, typetag_names::<Box<dyn PolicySpec>>()),
        (Kind::Duration, typetag_names::<Box<dyn DurationSpec>>()),
        (Kind::Learner, typetag_names::<Box<dyn LearnerSpec>>()),
        (Kind::Kernel, typetag_names::<Box<dyn Kernel>>()),
        (Kind::Transform, typetag_names::<Box<dyn ReturnTransform>>()),
    ];
    for (kind, names) in cases {
        assert!(!names.is_empty(), "{kind}: no typetag names");
        // Types that exist only in the core's own tests are not registered.
        let names: Vec<String> = names
            .into_iter()
            .filter(|n| !n.starts_with("test_"))
            .collect();
        assert_eq!(registered_names(kind), names, "{kind}");
    }
    // Each example (settings with every default) is a valid config table of its type.
    for r in registered(None) {
        let Some(example) = r.example.and_then(|f| f()) else {
            continue;
        };
        let mut table = example.as_table().cloned().unwrap_or_default();
        table.insert("type".into(), r.name.into());
        let value = toml::Value::Table(table);
        let ok = match r.kind {
            Kind::Env => value.try_into::<Box<dyn EnvSpec>>().map(|_| ()),
            Kind::Policy => value.try_into::<Box<dyn PolicySpec>>().map(|_| ()),
            Kind::Duration => value.try_into::<Box<dyn DurationSpec>>().map(|_| ()),
            Kind::Learner => value.try_into::<Box<dyn LearnerSpec>>().map(|_| ()),
            Kind::Kernel => value.try_into::<Box<dyn Kernel>>().map(|_| ()),
            Kind::Transform => value.try_into::<Box<dyn ReturnTransform>>().map(|_| ()),
        };
        assert!(ok.is_ok(), "{} {}: {ok:?}", r.kind, r.name);
        assert!(!r.description.is_empty());
    }
    // A saved policy is read back under the name of the settings that built it.
    assert_eq!(
        typetag_names::<Box<dyn Policy>>(),
        typetag_names::<Box<dyn PolicySpec>>()
    );
    assert_eq!(
        typetag_names::<Box<dyn DurationPolicy>>(),
        typetag_names::<Box<dyn DurationSpec>>()
    );
}

#[test]
fn stps_list_prints_every_kind_from_the_registry() {
    let out = succeeds(stps().arg("list"));
    let text = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "envs (",
        "policies (",
        "durations (",
        "learners (",
        "kernels (",
        "transforms (",
        "  crane ",
        "  gp_binary ",
        "  reps ",
        "  se_ard ",
        "defaults: alpha = 1.5",
    ] {
        assert!(text.contains(needle), "`{needle}` missing from:\n{text}");
    }
    let one = succeeds(stps().args(["list", "kernels"]));
    let one = String::from_utf8_lossy(&one.stdout);
    assert!(
        one.starts_with("kernels (") && !one.contains("envs ("),
        "{one}"
    );
    let err = fails(stps().args(["list", "kernel"]));
    assert!(err.contains("kernels"), "{err}");
}

const CONFIG: &str = include_str!("../experiments/crane-setting1.toml");

fn error_of(text: &str) -> String {
    gpstps::link_all();
    ExperimentConfig::from_toml(text).unwrap_err().to_string()
}

/// The line of the first line of `CONFIG` that contains `needle`.
fn line_with(needle: &str) -> usize {
    CONFIG
        .lines()
        .position(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("`{needle}` not in the config"))
        + 1
}

#[test]
fn config_errors_name_the_full_path_and_line_below_type_tables() {
    let cases = [
        (
            CONFIG.replace("epsilon = 0.8", "epsilonn = 0.8"),
            line_with("epsilon = 0.8"),
            "field `methods[0].learner.transform.epsilonn`: unknown field `epsilonn`, expected `epsilon`",
        ),
        (
            CONFIG.replacen("inducing_points = 5", "inducing_pointz = 5", 1),
            line_with("inducing_points = 5"),
            "field `methods[0].action.gp.inducing_pointz`: unknown field `inducing_pointz`",
        ),
        (
            CONFIG.replacen("inducing_points = 5", "inducing_points = 0", 1),
            line_with("inducing_points = 5"),
            "field `methods[0].action.gp.inducing_points`: must be at least 1",
        ),
        (
            CONFIG.replace("epsilon = 0.8", "epsilon = -0.8"),
            line_with("epsilon = 0.8"),
            "field `methods[0].learner.transform.epsilon`: must be a positive number",
        ),
        (
            CONFIG.replace("setting = 1", "setting = 7"),
            line_with("setting = 1"),
            "field `env.setting`",
        ),
        (
            CONFIG.replace("tau_max = 6", "tau_max = 0"),
            line_with("tau_max = 6"),
            "field `tau_max`: must be at least 1",
        ),
        (
            CONFIG.replace("type = \"gp_binary\"", "type = \"gp_bianry\""),
            line_with("type = \"gp_binary\""),
            "field `methods[0].action.type`: unknown variant `gp_bianry`",
        ),
    ];
    for (text, line, expect) in cases {
        let err = error_of(&text);
        assert!(
            err.contains(&format!("line {line}: ")),
            "line {line} not in: {err}"
        );
        assert!(err.contains(expect), "`{expect}` not in: {err}");
        // Learned state is never offered as a config field.
        for learned in ["`fitted`", "`posterior`", "`input_dim`"] {
            assert!(!err.contains(learned), "{learned} offered in: {err}");
        }
    }
    // The root cause first: tau_max = 0 with fixed durations names tau_max.
    let err = error_of(&CONFIG.replace("tau_max = 6", "tau_max = 0\nfixed_durations = [1]"));
    assert!(err.contains("field `tau_max`"), "{err}");
    // A type no linked crate registers says how to link it.
    let err = error_of(&CONFIG.replace("type = \"crane\"", "type = \"water-tank\""));
    assert!(
        err.contains("unknown variant `water-tank`") && err.contains("not linked"),
        "{err}"
    );
}
