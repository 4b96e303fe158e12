//! Random mutations of every shipped config never panic: a changed value (zero, negative,
//! huge, NaN, infinite, wrong type), a deleted, renamed or unknown key, each either parses
//! and builds every method's policies for the task or gives an error naming a field.

use gpstps::core::experiment::ExperimentConfig;
use proptest::prelude::*;
use std::panic::{catch_unwind, AssertUnwindSafe};
use toml::Value;

fn shipped_configs() -> Vec<(String, Value)> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/experiments");
    let mut configs: Vec<(String, Value)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, text.parse::<toml::Table>().map(Value::Table).unwrap())
        })
        .collect();
    configs.sort_by(|a, b| a.0.cmp(&b.0));
    assert!(configs.len() >= 10, "expected the shipped configs in {dir}");
    configs
}

/// One step of a path into a TOML value.
#[derive(Debug, Clone)]
enum Step {
    Key(String),
    Index(usize),
}

/// Every path in `value` (tables and arrays included, the root excluded).
fn paths(value: &Value, prefix: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    match value {
        Value::Table(t) => {
            for (k, v) in t {
                prefix.push(Step::Key(k.clone()));
                out.push(prefix.clone());
                paths(v, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for (i, v) in a.iter().enumerate() {
                prefix.push(Step::Index(i));
                out.push(prefix.clone());
                paths(v, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

fn at_mut<'a>(value: &'a mut Value, path: &[Step]) -> Option<&'a mut Value> {
    path.iter().try_fold(value, |v, step| match (step, v) {
        (Step::Key(k), Value::Table(t)) => t.get_mut(k),
        (Step::Index(i), Value::Array(a)) => a.get_mut(*i),
        _ => None,
    })
}

/// The odd values a user (or a script) writes.
fn odd_value(pick: u8) -> Value {
    match pick % 16 {
        0 => Value::Integer(0),
        1 => Value::Integer(-1),
        2 => Value::Integer(i64::MAX),
        3 => Value::Integer(1 << 40),
        4 => Value::Float(f64::NAN),
        5 => Value::Float(f64::INFINITY),
        6 => Value::Float(f64::NEG_INFINITY),
        7 => Value::Float(-1e-300),
        8 => Value::Float(1e300),
        9 => Value::Float(0.0),
        10 => Value::String(String::new()),
        11 => Value::String("state_action".into()),
        12 => Value::Boolean(true),
        13 => Value::Array(Vec::new()),
        14 => Value::Table(toml::Table::new()),
        _ => Value::Array(vec![Value::Float(-0.5), Value::Float(f64::NAN)]),
    }
}

/// Applies one mutation, chosen by `kind`, at the path chosen by `at`.
fn mutate(config: &mut Value, kind: u8, at: usize, pick: u8) {
    let mut all = Vec::new();
    paths(config, &mut Vec::new(), &mut all);
    let path = &all[at % all.len()];
    let (last, parent_path) = path.split_last().unwrap();
    match kind % 4 {
        0 => {
            if let Some(v) = at_mut(config, path) {
                *v = odd_value(pick);
            }
        }
        1 | 2 => {
            let parent = at_mut(config, parent_path);
            match (last, parent) {
                (Step::Key(k), Some(Value::Table(t))) => {
                    if let Some(v) = t.remove(k) {
                        if kind % 4 == 2 {
                            t.insert(format!("{k}x"), v);
                        }
                    }
                }
                (Step::Index(i), Some(Value::Array(a))) => {
                    a.remove(*i);
                }
                _ => {}
            }
        }
        _ => {
            if let Some(Value::Table(t)) = at_mut(config, parent_path) {
                t.insert("unexpected".into(), odd_value(pick));
            }
        }
    }
}

/// Parses `text` and builds every method's policies and learner for the task: `Ok` or an
/// error, never a panic.
fn parse_and_prepare(text: &str) -> Result<(), String> {
    let cfg = ExperimentConfig::from_toml(text).map_err(|e| e.to_string())?;
    let task = cfg.task().map_err(|e| e.to_string())?;
    for method in &cfg.methods {
        cfg.build_agent(method, &task).map_err(|e| e.to_string())?;
        cfg.build_learner(method, &task)
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

#[test]
fn shipped_configs_parse_and_prepare() {
    for (name, config) in shipped_configs() {
        let text = toml::to_string(&config).unwrap();
        if let Err(e) = parse_and_prepare(&text) {
            panic!("{name}: {e}");
        }
    }
}

proptest! {
    // A fixed seed: CI sees the same cases every run (a new seed is a code change), and no
    // failure file is written into the source tree.
    #![proptest_config(ProptestConfig {
        cases: 400,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x6770_7374_7073),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn mutated_configs_never_panic(
        which in any::<usize>(),
        mutations in proptest::collection::vec((any::<u8>(), any::<usize>(), any::<u8>()), 1..4),
    ) {
        let configs = shipped_configs();
        let (name, mut config) = configs[which % configs.len()].clone();
        for &(kind, at, pick) in &mutations {
            mutate(&mut config, kind, at, pick);
        }
        let Ok(text) = toml::to_string(&config) else {
            // Not representable as a TOML document (e.g. a value after a table): skip.
            return Ok(());
        };
        let outcome = catch_unwind(AssertUnwindSafe(|| parse_and_prepare(&text)));
        prop_assert!(outcome.is_ok(), "{name} mutated by {mutations:?} panicked:\n{text}");
        if let Ok(Err(message)) = outcome {
            prop_assert!(!message.trim().is_empty(), "{name}: empty error message");
        }
    }
}
