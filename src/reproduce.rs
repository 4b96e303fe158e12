//! `stps reproduce`: the paper's simulation study on built-in defaults.
//!
//! For each crane setting it runs GPSTPS, GPPS with each fixed duration 1..6 and
//! NN-STPS with H = 10, 100, 300 over 10 seeds (the configs
//! `experiments/paper-sim-setting{1,2}.toml`, compiled in), writes each setting's
//! results folder, its figures, and one report for the study. GP and NN methods
//! run as two passes so that their times are measured apart (`timings.json`);
//! both passes use the same seeds, so results are as if run together.

use crate::cli::run_with_progress;
use anyhow::{Context, Result};
use gpstps_core::experiment::{ExperimentConfig, ExperimentResults};
use gpstps_core::results::{write_atomic, write_results};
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

/// Parse a built-in config, keep the methods `keep` selects, and apply `--quick`.
fn config(
    text: &str,
    name: &str,
    quick: bool,
    keep: impl Fn(&str) -> bool,
) -> Result<ExperimentConfig> {
    let mut cfg =
        ExperimentConfig::from_toml(text).with_context(|| format!("built-in config of {name}"))?;
    cfg.methods.retain(|m| keep(&m.name));
    cfg.name = Some(format!("paper-sim {name}"));
    if quick {
        cfg.seeds = 3;
        cfg.iterations = 8;
        cfg.eval_episodes = 50;
    }
    Ok(cfg)
}

/// Run the study into `out`; see the module docs.
pub fn reproduce(out: &Path, quick: bool, threads: Option<usize>, quiet: bool) -> Result<ExitCode> {
    let started = Instant::now();
    let mut timings = Vec::new();
    let mut settings = Vec::new();
    let mut failed = false;
    for (folder, title, text) in SETTINGS {
        let dir = out.join(folder);
        let mut merged: Option<ExperimentResults> = None;
        let mut seconds = [0.0; 2];
        for (pass, nn) in [false, true].into_iter().enumerate() {
            let cfg = config(text, folder, quick, |m| is_nn(m) == nn)?;
            if cfg.methods.is_empty() {
                continue;
            }
            let t = Instant::now();
            let results = run_with_progress(&cfg, &dir, threads, quiet)?;
            seconds[pass] = t.elapsed().as_secs_f64();
            merged = Some(match merged {
                None => results,
                Some(mut m) => {
                    m.methods.extend(results.methods);
                    m.runs.extend(results.runs);
                    m.failures.extend(results.failures);
                    m
                }
            });
        }
        let results = merged.context("the built-in config has no methods")?;
        for f in &results.failures {
            eprintln!(
                "run failed: {folder} {} seed {}: {}",
                f.method, f.seed, f.error
            );
            failed = true;
        }
        let summary = write_results(&dir, &format!("paper-sim {folder}"), &results)?;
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
    write_atomic(&out.join("timings.json"), &json)?;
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
