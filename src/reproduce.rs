//! `stps reproduce`: the paper's simulation study on built-in defaults.
//!
//! For each crane setting it runs GPSTPS, GPPS with each fixed duration 1..6 and
//! NN-STPS with H = 10, 100, 300 over 10 seeds (the configs
//! `experiments/paper-sim-setting{1,2}.toml`, compiled in), writes each setting's
//! results folder, its figures, and one report for the study. GP and NN methods
//! run as two passes so that their times are measured apart (`timings.json`);
//! both passes use the same seeds, so results are as if run together. Each setting's
//! folder resumes like `stps run`'s: a killed study, run again, continues its runs.
//! `--quick` is a smoke run of the whole study: 3 seeds, 8 iterations, 50 evaluation episodes
//! and 2 training epochs per iteration for the NN baselines.

use crate::lifecycle::{finalize, run_in_folder, RunEnd, RunRequest};
use anyhow::{Context, Result};
use gpstps_core::experiment::ExperimentConfig;
use gpstps_core::format::files;
use gpstps_core::results::write_atomic;
use serde::Serialize;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

/// The study's settings: folder name, title, and built-in config.
pub const SETTINGS: [(&str, &str, &str); 2] = [
    (
        "setting1",
        "Setting 1 (soft garbage)",
        include_str!("../experiments/paper-sim-setting1.toml"),
    ),
    (
        "setting2",
        "Setting 2 (hard garbage)",
        include_str!("../experiments/paper-sim-setting2.toml"),
    ),
];

/// Whether a method of the study is a neural-network baseline (timed apart).
fn is_nn(method: &str) -> bool {
    method.starts_with("nn-")
}

#[derive(Debug, Serialize)]
struct Timing {
    setting: String,
    gp_seconds: f64,
    nn_seconds: f64,
}

/// Training epochs per iteration of the NN baselines under `--quick` (20 in the study):
/// NN training is nearly all of a quick study's time otherwise.
const QUICK_NN_EPOCHS: i64 = 2;

/// Parse a built-in config and apply `--quick`: 3 seeds, 8 iterations, 50 evaluation
/// episodes, and [`QUICK_NN_EPOCHS`] for the NN baselines.
fn config(text: &str, name: &str, quick: bool) -> Result<ExperimentConfig> {
    let text = if quick {
        quick_nn_epochs(text).with_context(|| format!("built-in config of {name}"))?
    } else {
        text.to_string()
    };
    let mut cfg =
        ExperimentConfig::from_toml(&text).with_context(|| format!("built-in config of {name}"))?;
    cfg.name = Some(format!("paper-sim {name}"));
    if quick {
        cfg.seeds = 3;
        cfg.iterations = 8;
        cfg.eval_episodes = 50;
    }
    Ok(cfg)
}

/// `text` with the `epochs` of every NN method's action and duration policy set to
/// [`QUICK_NN_EPOCHS`].
fn quick_nn_epochs(text: &str) -> Result<String> {
    let mut doc: toml::Table = toml::from_str(text)?;
    let methods = doc
        .get_mut("methods")
        .and_then(toml::Value::as_array_mut)
        .context("no [[methods]]")?;
    for method in methods.iter_mut().filter_map(toml::Value::as_table_mut) {
        let nn = method
            .get("name")
            .and_then(toml::Value::as_str)
            .is_some_and(is_nn);
        if !nn {
            continue;
        }
        for part in ["action", "duration"] {
            let table = method
                .get_mut(part)
                .and_then(toml::Value::as_table_mut)
                .with_context(|| format!("an NN method without [methods.{part}]"))?;
            table.insert("epochs".into(), toml::Value::Integer(QUICK_NN_EPOCHS));
        }
    }
    Ok(toml::to_string(&doc)?)
}

/// Run the study into `out`; see the module docs. `restart` discards earlier runs.
pub fn reproduce(
    out: &Path,
    quick: bool,
    restart: bool,
    threads: Option<usize>,
    quiet: bool,
) -> Result<ExitCode> {
    let started = Instant::now();
    let mut timings = Vec::new();
    let mut settings = Vec::new();
    let mut failed = false;
    for (folder, title, text) in SETTINGS {
        let dir = out.join(folder);
        let cfg = config(text, folder, quick)?;
        let mut seconds = [0.0; 2];
        for (pass, nn) in [false, true].into_iter().enumerate() {
            let methods: Vec<String> = cfg
                .methods
                .iter()
                .filter(|m| is_nn(&m.name) == nn)
                .map(|m| m.name.clone())
                .collect();
            if methods.is_empty() {
                continue;
            }
            let t = Instant::now();
            let req = RunRequest {
                cfg: &cfg,
                dir: dir.clone(),
                methods,
                shard: None,
                threads,
                quiet,
                restart: restart && pass == 0,
                write_results: false,
                command: None,
                progress: None,
            };
            match run_in_folder(&req)? {
                RunEnd::Interrupted(runs) => {
                    let again = format!(
                        "stps reproduce{} --out {}",
                        if quick { " --quick" } else { "" },
                        out.display()
                    );
                    eprintln!(
                        "interrupted: {} runs are checkpointed and unfinished; resume with:\n  {again}",
                        runs.len()
                    );
                    return Ok(ExitCode::from(crate::exit_codes::EXIT_INTERRUPTED));
                }
                RunEnd::Finished { results, .. } => {
                    for f in &results.failures {
                        eprintln!(
                            "run failed: {folder} {} seed {}: {}",
                            f.method, f.seed, f.error
                        );
                        failed = true;
                    }
                }
                RunEnd::AlreadyComplete => {}
            }
            seconds[pass] = t.elapsed().as_secs_f64();
        }
        let pool_threads = crate::lifecycle::thread_pool(threads)?.current_num_threads();
        let summary = finalize(&dir, &cfg, &[], pool_threads)?;
        if !quiet {
            println!(
                "{title}: GP methods {:.1} s, NN methods {:.1} s",
                seconds[0], seconds[1]
            );
            print!("{}", gpstps_core::results::summary_markdown(&summary));
        }
        gpstps_analysis::plot_dir(&dir, &gpstps_analysis::FigureOptions::default())
            .with_context(|| format!("plotting {}", dir.display()))?;
        timings.push(Timing {
            setting: folder.to_string(),
            gp_seconds: seconds[0],
            nn_seconds: seconds[1],
        });
        settings.push((title, dir));
    }
    let refs: Vec<(&str, &Path)> = settings.iter().map(|(t, d)| (*t, d.as_path())).collect();
    let report =
        gpstps_analysis::report_study(out, &refs, &gpstps_analysis::FigureOptions::default())
            .with_context(|| format!("writing the report in {}", out.display()))?;
    let json = serde_json::to_vec_pretty(&serde_json::json!({
        "quick": quick,
        "total_seconds": started.elapsed().as_secs_f64(),
        "settings": timings,
    }))?;
    write_atomic(&out.join(files::TIMINGS), &json)?;
    if !quiet {
        println!(
            "\nreport: {}\ntotal {:.1} s",
            report.display(),
            started.elapsed().as_secs_f64()
        );
    }
    Ok(if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quick_sets_only_the_nn_methods_epochs() {
        for (name, _, text) in SETTINGS {
            let mut before: toml::Table = toml::from_str(text).unwrap();
            let mut after: toml::Table = toml::from_str(&quick_nn_epochs(text).unwrap()).unwrap();
            let methods = |t: &toml::Table| t["methods"].as_array().unwrap().clone();
            let (b, a) = (methods(&before), methods(&after));
            assert_eq!(b.len(), a.len());
            let mut nn = 0;
            for (mb, ma) in b.iter().zip(&a) {
                if is_nn(mb["name"].as_str().unwrap()) {
                    nn += 1;
                    for part in ["action", "duration"] {
                        assert_eq!(ma[part]["epochs"].as_integer(), Some(QUICK_NN_EPOCHS));
                        assert_ne!(mb[part]["epochs"].as_integer(), Some(QUICK_NN_EPOCHS));
                        let strip = |m: &toml::Value| {
                            let mut t = m[part].as_table().unwrap().clone();
                            t.remove("epochs");
                            t
                        };
                        assert_eq!(strip(mb), strip(ma), "{name}");
                    }
                } else {
                    assert_eq!(mb, ma, "{name}");
                }
            }
            assert_eq!(nn, 3, "{name}");
            before.remove("methods");
            after.remove("methods");
            assert_eq!(before, after, "{name}");
            let cfg = config(text, name, true).unwrap();
            assert_eq!((cfg.seeds, cfg.iterations), (3, 8));
        }
    }
}
