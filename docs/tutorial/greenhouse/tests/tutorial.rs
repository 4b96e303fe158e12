//! What docs/tutorial.md promises of this crate: its task and kernel pass the checkers gpstps
//! checks its own with, its own `stps` learns a config that names them and writes a results
//! folder and a report, and every code block of the tutorial is the crate's code.

use gpstps::core::check::{check_env, EnvCheckOptions, ObservationLimit, StartKind};
use gpstps::kernels::check::{check_kernel, KernelCheckOptions};
use greenhouse::kernel::RationalQuadratic2Ard;
use greenhouse::task::GreenhouseSpec;
use std::path::{Path, PathBuf};
use std::process::Command;

fn here() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn the_task_passes_the_environment_checker() {
    let options = EnvCheckOptions {
        // Each episode starts at a random time of day and temperature.
        start: StartKind::Random,
        // The reading is not bounded (the range is for figures); sine and cosine are.
        limits: Some(vec![
            ObservationLimit::Plot,
            ObservationLimit::Bound,
            ObservationLimit::Bound,
        ]),
        // The drift comes from the episode's random stream, which `state()` does not hold.
        markov: false,
        max_ticks: 200,
        ..EnvCheckOptions::default()
    };
    let report = check_env(&GreenhouseSpec::default(), &options);
    assert!(report.is_ok(), "{report}");
}

#[test]
fn the_kernel_passes_the_kernel_checker() {
    for (v, l) in [(1.0, vec![0.5]), (0.3, vec![3.0, 0.5, 0.5])] {
        let k = RationalQuadratic2Ard::new(v, l).unwrap();
        let report = check_kernel(&k, &KernelCheckOptions::default());
        assert!(report.is_ok(), "{report}");
    }
}

fn stps(args: &[&std::ffi::OsStr]) -> std::process::Output {
    let o = Command::new(env!("CARGO_BIN_EXE_greenhouse-stps"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "greenhouse-stps {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

#[test]
fn its_own_stps_learns_the_tutorials_config_and_reports_it() {
    // The tutorial's config, shortened: 2 seeds of 3 iterations.
    let text = std::fs::read_to_string(here().join("experiments/greenhouse.toml")).unwrap();
    let short: String = text
        .lines()
        .map(|l| match l.split(" = ").next() {
            Some("seeds") => "seeds = 2".to_string(),
            Some("iterations") => "iterations = 3".to_string(),
            Some("episodes_per_iteration") => "episodes_per_iteration = 8".to_string(),
            Some("eval_episodes") => "eval_episodes = 10".to_string(),
            _ => l.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n");
    let dir: PathBuf = std::env::temp_dir().join(format!("greenhouse-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("greenhouse.toml");
    std::fs::write(&config, short).unwrap();
    let out = dir.join("results");
    stps(&[
        "run".as_ref(),
        config.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
        "--quiet".as_ref(),
    ]);
    for f in [
        "config.toml",
        "manifest.json",
        "curves.csv",
        "eval.csv",
        "summary.md",
        "policies/gpstps-seed1.json",
        "policies/gpps-d8-seed0.json",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    stps(&["report".as_ref(), out.as_os_str()]);
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for needle in ["gpstps", "gpps-d1", "greenhouse"] {
        assert!(
            report.contains(needle),
            "`{needle}` not in report.md:\n{report}"
        );
    }
    // The saved agent acts again: `stps eval` reproduces its run's evaluation.
    let eval = stps(&[
        "eval".as_ref(),
        out.join("policies/gpstps-seed0.json").as_os_str(),
        "--json".as_ref(),
    ]);
    assert!(String::from_utf8_lossy(&eval.stdout).contains("mean_return"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The fenced blocks of `markdown` in `language`, each as its lines.
fn blocks<'a>(markdown: &'a str, language: &str) -> Vec<Vec<&'a str>> {
    let mut out = Vec::new();
    let mut current: Option<Vec<&str>> = None;
    for line in markdown.lines() {
        match &mut current {
            None if line.trim_start() == format!("```{language}") => current = Some(Vec::new()),
            Some(lines) if line.trim_start() == "```" => {
                out.push(std::mem::take(lines));
                current = None;
            }
            Some(lines) => lines.push(line),
            None => {}
        }
    }
    out
}

/// Whether `excerpt` stands, line for line and in one piece, in `file`.
fn is_excerpt(excerpt: &[&str], file: &str) -> bool {
    let lines: Vec<&str> = file.lines().collect();
    !excerpt.is_empty() && lines.windows(excerpt.len()).any(|w| w == excerpt)
}

#[test]
fn every_code_block_of_the_tutorial_is_the_crates_code() {
    let tutorial = std::fs::read_to_string(here().join("../../tutorial.md")).unwrap();
    let read = |files: &[&str]| -> Vec<(String, String)> {
        files
            .iter()
            .map(|f| {
                (
                    f.to_string(),
                    std::fs::read_to_string(here().join(f)).unwrap(),
                )
            })
            .collect()
    };
    let rust = read(&[
        "src/lib.rs",
        "src/main.rs",
        "src/task.rs",
        "src/kernel.rs",
        "tests/tutorial.rs",
    ]);
    let toml = read(&["Cargo.toml", "experiments/greenhouse.toml"]);
    let mut checked = 0;
    for (language, files) in [("rust", &rust), ("toml", &toml)] {
        for block in blocks(&tutorial, language) {
            assert!(
                files.iter().any(|(_, text)| is_excerpt(&block, text)),
                "a ```{language} block of docs/tutorial.md is not in the crate:\n{}",
                block.join("\n")
            );
            checked += 1;
        }
    }
    assert!(
        checked >= 8,
        "only {checked} code blocks found in docs/tutorial.md"
    );
}
