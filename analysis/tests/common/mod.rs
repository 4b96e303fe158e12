//! A synthetic results folder in the layout `stps run` writes, shaped like the paper study.
#![allow(dead_code)]

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A small deterministic generator (SplitMix64) so that the tests need no extra crate.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9e37_79b9_7f4a_7c15)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Roughly standard normal (sum of 12 uniforms minus 6).
    pub fn normal(&mut self) -> f64 {
        (0..12).map(|_| self.uniform()).sum::<f64>() - 6.0
    }
}

/// The paper study's methods with a plateau return each.
pub fn paper_methods() -> Vec<(&'static str, f64)> {
    vec![
        ("gpstps", 2.0),
        ("gpps-d1", 0.15),
        ("gpps-d2", 0.22),
        ("gpps-d3", 0.30),
        ("gpps-d4", 0.25),
        ("gpps-d5", 0.18),
        ("gpps-d6", 0.12),
        ("nn-stps-h10", 0.9),
        ("nn-stps-h100", 1.9),
        ("nn-stps-h300", 0.6),
    ]
}

/// How [`write_synthetic_with`] shapes a results folder.
#[derive(Clone, Debug)]
pub struct Synthetic {
    /// Methods with their plateau returns.
    pub methods: Vec<(String, f64)>,
    /// Seeds per method.
    pub seeds: u64,
    /// Iterations of 20 episodes.
    pub iterations: u64,
    /// The reference's duration at low states (before noise).
    pub low_duration: f64,
    /// The states of `policy.csv`.
    pub states: Vec<f64>,
    /// Whether `policy.csv` has `p_action1` (false: continuous actions, the cell is empty).
    pub discrete: bool,
    /// Whether `curves.csv` and `eval.csv` have the decisions and ticks columns.
    pub decisions: bool,
    /// Runs that failed: they leave no rows and are listed in `summary.json`.
    pub failed: Vec<(String, u64)>,
    /// `manifest.json`'s `task` section (JSON), or no manifest.
    pub task: Option<String>,
}

impl Synthetic {
    /// The paper-like shape: grid 0..8 (81 states), discrete actions, decisions, no failures,
    /// no manifest.
    pub fn new(methods: &[(&str, f64)], seeds: u64, iterations: u64, low_duration: f64) -> Self {
        Synthetic {
            methods: methods.iter().map(|(m, p)| (m.to_string(), *p)).collect(),
            seeds,
            iterations,
            low_duration,
            states: (0..81).map(|k| k as f64 * 0.1).collect(),
            discrete: true,
            decisions: true,
            failed: Vec::new(),
            task: None,
        }
    }
}

/// Decisions per episode of method `mi` (deterministic and distinct per method).
pub fn decisions_of(mi: usize) -> f64 {
    10.0 + 2.5 * mi as f64
}

/// Write a realistic results folder into `dir`: `methods` with plateau returns, `seeds`
/// seeds, `iterations` iterations of 20 episodes, a policy grid 0..8 (81 states) for every
/// method, and a `summary.json` giving the method order. `low_duration` is the reference's
/// duration at low states (before noise).
pub fn write_synthetic(
    dir: &Path,
    methods: &[(&str, f64)],
    seeds: u64,
    iterations: u64,
    low_duration: f64,
) {
    write_synthetic_with(
        dir,
        &Synthetic::new(methods, seeds, iterations, low_duration),
    );
}

/// Write a results folder shaped by `spec` into `dir`.
pub fn write_synthetic_with(dir: &Path, spec: &Synthetic) {
    std::fs::create_dir_all(dir).unwrap();
    let (mut curves, mut eval) = if spec.decisions {
        (
            String::from("method,seed,iteration,episodes,mean_return,mean_decisions,mean_ticks\n"),
            String::from(
                "method,seed,mode,mean_return,std_return,episodes,mean_decisions,std_decisions,mean_ticks\n",
            ),
        )
    } else {
        (
            String::from("method,seed,iteration,episodes,mean_return\n"),
            String::from("method,seed,mode,mean_return,std_return,episodes\n"),
        )
    };
    let mut policy = String::from("method,seed,state,p_action1,duration_mean,duration_std\n");
    for (mi, (m, plateau)) in spec.methods.iter().enumerate() {
        let plateau = *plateau;
        for seed in 0..spec.seeds {
            if spec.failed.iter().any(|(fm, fs)| fm == m && *fs == seed) {
                continue;
            }
            let mut rng = Rng::new(seed * 1000 + mi as u64);
            let speed = 0.12 + 0.04 * rng.uniform();
            let decisions = decisions_of(mi);
            for it in 0..spec.iterations {
                let progress = 1.0 - (-(speed * it as f64)).exp();
                let r = -0.2 + (plateau + 0.2) * progress + 0.08 * plateau.max(0.3) * rng.normal();
                let _ = write!(curves, "{m},{seed},{it},{},{r}", 20 * (it + 1));
                if spec.decisions {
                    let d = decisions + 0.5 * rng.normal();
                    let _ = write!(curves, ",{d},60");
                }
                curves.push('\n');
            }
            for mode in ["stochastic", "greedy"] {
                let bonus = if mode == "greedy" { 0.1 } else { 0.0 };
                let r = plateau + bonus + 0.1 * plateau.max(0.3) * rng.normal();
                let _ = write!(
                    eval,
                    "{m},{seed},{mode},{r},{},100",
                    0.3 + 0.05 * rng.uniform()
                );
                if spec.decisions {
                    let d = decisions + bonus + 0.2 * rng.normal();
                    let _ = write!(eval, ",{d},0.5,{}", 60.0 - bonus);
                }
                eval.push('\n');
            }
            let threshold = 0.5 + 0.3 * rng.uniform();
            let g = spec.low_duration + 0.35 * rng.normal();
            for &s in &spec.states {
                let p = 1.0 / (1.0 + (-(s - threshold) * 12.0).exp());
                let d = if s < threshold {
                    g
                } else {
                    (s + 0.2 * rng.normal()).min(6.4)
                };
                let p = if spec.discrete {
                    p.to_string()
                } else {
                    String::new()
                };
                let _ = writeln!(policy, "{m},{seed},{s},{p},{d},0.4");
            }
        }
    }
    std::fs::write(dir.join("curves.csv"), curves).unwrap();
    std::fs::write(dir.join("eval.csv"), eval).unwrap();
    std::fs::write(dir.join("policy.csv"), policy).unwrap();
    let ms: Vec<String> = spec
        .methods
        .iter()
        .map(|(m, _)| {
            let failed = spec.failed.iter().filter(|(fm, _)| fm == m).count() as u64;
            let runs = spec.seeds - failed;
            let spread = if runs == 0 {
                "null"
            } else {
                "{\"mean\":0.0,\"std\":0.0}"
            };
            format!(
                "{{\"method\":\"{m}\",\"runs\":{runs},\"failed\":{failed},\"greedy\":{spread},\"stochastic\":{spread}}}"
            )
        })
        .collect();
    let fs: Vec<String> = spec
        .failed
        .iter()
        .map(|(m, seed)| {
            format!(
                "{{\"method\":\"{m}\",\"seed\":{seed},\"error\":\"GP fit diverged\",\"iterations_done\":2}}"
            )
        })
        .collect();
    let name = dir.file_name().unwrap().to_string_lossy();
    std::fs::write(
        dir.join("summary.json"),
        format!(
            "{{\"name\":\"{name}\",\"methods\":[{}],\"failures\":[{}]}}",
            ms.join(","),
            fs.join(",")
        ),
    )
    .unwrap();
    if let Some(task) = &spec.task {
        std::fs::write(
            dir.join("manifest.json"),
            manifest_json(&name, task, &spec.methods),
        )
        .unwrap();
    }
}

/// A complete manifest of the current format for `methods` (a method named `gpps-d<d>` is a
/// fixed duration d, as `fixed_durations` names them) with the task section `task` (JSON).
pub fn manifest_json(name: &str, task: &str, methods: &[(String, f64)]) -> String {
    let facts: Vec<String> = methods
        .iter()
        .map(|(m, _)| match m.strip_prefix("gpps-d") {
            Some(d) => format!(r#"{{"name":"{m}","role":"fixed_duration","duration":{d}}}"#),
            None => format!(r#"{{"name":"{m}","role":"self_triggered"}}"#),
        })
        .collect();
    format!(
        r#"{{"format":2,"gpstps_version":"test","name":"{name}","task":{task},
            "methods":[{}],"selection":{{}},"complete":true,"invocations":[],"runs":[]}}"#,
        facts.join(",")
    )
}

/// The crane's task section, as `stps run` writes it (grid 0..8 by 0.1).
pub fn crane_task() -> String {
    let grid: Vec<String> = (0..81).map(|k| (k as f64 * 0.1).to_string()).collect();
    format!(
        r#"{{"env":"waste crane, setting 1","observation_dim":1,
            "action_space":{{"type":"discrete","n":2}},"action_names":["grasp","scatter"],
            "tau_max":6,"observation_range":[[0.0],[8.0]],"policy_grid":[{}]}}"#,
        grid.join(",")
    )
}

/// A grid-beacon-like task: 4 actions, distances 0..24, `tau_max` 6, no policy grid given.
pub fn grid_task() -> String {
    r#"{"env":"grid beacon, default map","observation_dim":1,
        "action_space":{"type":"discrete","n":4},
        "action_names":["north","east","south","west"],"tau_max":6,
        "observation_range":[[0.0],[24.0]],"policy_grid":null}"#
        .to_string()
}

/// A continuous-action task: one torque in [-2, 2], `tau_max` 4, grid -1..1.
pub fn continuous_task() -> String {
    let grid: Vec<String> = (0..21)
        .map(|k| (-1.0 + k as f64 * 0.1).to_string())
        .collect();
    format!(
        r#"{{"env":"pendulum-like swing","observation_dim":1,
            "action_space":{{"type":"continuous","low":[-2.0],"high":[2.0]}},
            "action_names":["torque"],"tau_max":4,"observation_range":null,
            "policy_grid":[{}]}}"#,
        grid.join(",")
    )
}

/// Words of the crane task that must not appear in the report of another task.
pub const CRANE_WORDS: [&str; 4] = ["grasp", "scatter", "garbage", "crane"];

/// The crane words found in `text` (case-insensitive).
pub fn crane_words_in(text: &str) -> Vec<&'static str> {
    let lower = text.to_lowercase();
    CRANE_WORDS
        .iter()
        .copied()
        .filter(|w| lower.contains(w))
        .collect()
}

/// The Markdown table (header and rows) that follows `heading` in `text`.
pub fn table_after<'a>(text: &'a str, heading: &str) -> Vec<&'a str> {
    let start = text.find(heading).unwrap_or_else(|| panic!("no {heading}"));
    text[start..]
        .lines()
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .collect()
}

/// Where to write figures and reports: `ANALYSIS_FIGURE_DIR` when set (to look at them),
/// else a temporary folder (kept alive by the returned guard).
pub fn figure_root() -> (Option<tempfile::TempDir>, PathBuf) {
    match std::env::var_os("ANALYSIS_FIGURE_DIR") {
        Some(d) => (None, PathBuf::from(d)),
        None => {
            let t = tempfile::tempdir().unwrap();
            let p = t.path().to_path_buf();
            (Some(t), p)
        }
    }
}
