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

/// Write a realistic results folder into `dir`: `methods` with plateau returns, `seeds`
/// seeds, `iterations` iterations of 20 episodes, a policy grid 0..8 (81 states) for every
/// method, and a `summary.json` giving the method order. `grasp` is the reference's grasp
/// duration (before noise).
pub fn write_synthetic(
    dir: &Path,
    methods: &[(&str, f64)],
    seeds: u64,
    iterations: u64,
    grasp: f64,
) {
    std::fs::create_dir_all(dir).unwrap();
    let mut curves = String::from("method,seed,iteration,episodes,mean_return\n");
    let mut eval = String::from("method,seed,mode,mean_return,std_return,episodes\n");
    let mut policy = String::from("method,seed,state,p_action1,duration_mean,duration_std\n");
    for (mi, (m, plateau)) in methods.iter().enumerate() {
        for seed in 0..seeds {
            let mut rng = Rng::new(seed * 1000 + mi as u64);
            let speed = 0.12 + 0.04 * rng.uniform();
            for it in 0..iterations {
                let progress = 1.0 - (-(speed * it as f64)).exp();
                let r = -0.2 + (plateau + 0.2) * progress + 0.08 * plateau.max(0.3) * rng.normal();
                let _ = writeln!(curves, "{m},{seed},{it},{},{r}", 20 * (it + 1));
            }
            for mode in ["stochastic", "greedy"] {
                let bonus = if mode == "greedy" { 0.1 } else { 0.0 };
                let r = plateau + bonus + 0.1 * plateau.max(0.3) * rng.normal();
                let _ = writeln!(
                    eval,
                    "{m},{seed},{mode},{r},{},100",
                    0.3 + 0.05 * rng.uniform()
                );
            }
            let threshold = 0.5 + 0.3 * rng.uniform();
            let g = grasp + 0.35 * rng.normal();
            for k in 0..81 {
                let s = k as f64 * 0.1;
                let p = 1.0 / (1.0 + (-(s - threshold) * 12.0).exp());
                let d = if s < threshold {
                    g
                } else {
                    (s + 0.2 * rng.normal()).min(6.4)
                };
                let _ = writeln!(policy, "{m},{seed},{s},{p},{d},0.4");
            }
        }
    }
    std::fs::write(dir.join("curves.csv"), curves).unwrap();
    std::fs::write(dir.join("eval.csv"), eval).unwrap();
    std::fs::write(dir.join("policy.csv"), policy).unwrap();
    let ms: Vec<String> = methods
        .iter()
        .map(|(m, _)| format!("{{\"method\":\"{m}\",\"runs\":{seeds}}}"))
        .collect();
    let name = dir.file_name().unwrap().to_string_lossy();
    std::fs::write(
        dir.join("summary.json"),
        format!(
            "{{\"name\":\"{name}\",\"methods\":[{}],\"failures\":[]}}",
            ms.join(",")
        ),
    )
    .unwrap();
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
