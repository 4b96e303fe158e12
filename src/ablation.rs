//! Ablations: run variants of a config (each a few edits to its TOML) and print a
//! table of final greedy returns. The `examples/ablation_*.rs` programs use this.

use anyhow::{anyhow, Context, Result};
use gpstps_core::experiment::{run_experiment, ExperimentConfig, NoObserver};
use gpstps_core::stats::mean_std;
use std::sync::Arc;

/// One variant: a name and edits `(dotted.path, value)` applied to the base config
/// (`methods.0.learner.replay_batches`, with list indices as numbers).
#[derive(Clone, Debug)]
pub struct Variant {
    /// Name shown in the table.
    pub name: String,
    /// Edits applied to the base config.
    pub edits: Vec<(String, toml::Value)>,
}

impl Variant {
    /// A variant named `name` with `edits`.
    pub fn new(name: &str, edits: &[(&str, toml::Value)]) -> Self {
        Variant {
            name: name.into(),
            edits: edits
                .iter()
                .map(|(p, v)| (p.to_string(), v.clone()))
                .collect(),
        }
    }
}

/// Set `path` (dotted; numbers index arrays; missing tables are created) in `value`.
pub fn set_path(value: &mut toml::Value, path: &str, new: toml::Value) -> Result<()> {
    let mut cur = value;
    let parts: Vec<&str> = path.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let last = i + 1 == parts.len();
        cur = match cur {
            toml::Value::Array(items) => {
                let k: usize = part
                    .parse()
                    .with_context(|| format!("`{part}` in `{path}` is not an index"))?;
                items
                    .get_mut(k)
                    .ok_or_else(|| anyhow!("`{path}`: no element {k}"))?
            }
            toml::Value::Table(t) => {
                if last {
                    t.insert(part.to_string(), new);
                    return Ok(());
                }
                t.entry(part.to_string())
                    .or_insert_with(|| toml::Value::Table(Default::default()))
            }
            _ => {
                return Err(anyhow!(
                    "`{path}`: `{part}` is inside a value that is not a table"
                ))
            }
        };
        if last {
            *cur = new;
            return Ok(());
        }
    }
    Ok(())
}

/// The crane configs shipped with the project, by setting.
pub const CRANE: [(&str, &str); 2] = [
    (
        "setting 1",
        include_str!("../experiments/crane-setting1.toml"),
    ),
    (
        "setting 2",
        include_str!("../experiments/crane-setting2.toml"),
    ),
];

/// Run every variant on every `(label, config)` and return a Markdown table:
/// greedy final return (mean ± std over seeds) and the share of seeds reaching
/// `bar * reference` where a reference is given.
pub fn ablation_table(
    bases: &[(&str, &str)],
    variants: &[Variant],
    seeds: usize,
    references: &[f64],
) -> Result<String> {
    crate::link_all();
    let mut out = String::from("| variant |");
    for (label, _) in bases {
        out.push_str(&format!(" {label} greedy | {label} seeds at 80% |"));
    }
    out.push_str("\n|---|");
    for _ in bases {
        out.push_str("---|---|");
    }
    out.push('\n');
    for v in variants {
        out.push_str(&format!("| {} |", v.name));
        for (i, (label, text)) in bases.iter().enumerate() {
            let mut value: toml::Value =
                toml::from_str(text).with_context(|| format!("{label}: base config"))?;
            for (path, new) in &v.edits {
                set_path(&mut value, path, new.clone())
                    .with_context(|| format!("variant {}", v.name))?;
            }
            let text = toml::to_string(&value)?;
            let mut cfg = ExperimentConfig::from_toml(&text)
                .with_context(|| format!("variant {} on {label}", v.name))?;
            cfg.seeds = seeds;
            let results = run_experiment(&cfg, Arc::new(NoObserver))?;
            let greedy: Vec<f64> = results
                .runs
                .iter()
                .map(|r| r.eval_greedy.mean_return)
                .collect();
            let (m, s) = mean_std(&greedy);
            let reach = references
                .get(i)
                .map(|r| {
                    format!(
                        "{}/{}",
                        greedy.iter().filter(|&&g| g >= 0.8 * r).count(),
                        greedy.len()
                    )
                })
                .unwrap_or_else(|| "-".into());
            out.push_str(&format!(" {m:.3} ± {s:.3} | {reach} |"));
        }
        out.push('\n');
    }
    Ok(out)
}

/// Run an ablation on both crane settings (references 2.1 and 1.6) and print it.
pub fn crane_ablation(title: &str, variants: &[Variant]) -> Result<()> {
    let seeds = std::env::var("SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    println!("# {title}\n\nCrane, {seeds} seeds, greedy final returns (mean ± std over seeds).\n");
    print!("{}", ablation_table(&CRANE, variants, seeds, &[2.1, 1.6])?);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_path_edits_nested_values() {
        let mut v: toml::Value =
            toml::from_str("[[methods]]\nname = \"a\"\n[methods.learner]\ntype = \"x\"\n").unwrap();
        set_path(
            &mut v,
            "methods.0.learner.replay_batches",
            toml::Value::Integer(3),
        )
        .unwrap();
        set_path(
            &mut v,
            "methods.0.duration.gp.inducing_points",
            toml::Value::Integer(7),
        )
        .unwrap();
        assert_eq!(
            v["methods"][0]["learner"]["replay_batches"].as_integer(),
            Some(3)
        );
        assert_eq!(
            v["methods"][0]["duration"]["gp"]["inducing_points"].as_integer(),
            Some(7)
        );
        assert!(set_path(&mut v, "methods.5.name", toml::Value::Integer(1)).is_err());
    }
}
