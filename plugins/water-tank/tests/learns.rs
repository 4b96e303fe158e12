//! This crate's own `stps` runs a config that names all four of its types, learns (beats
//! every fixed duration, deciding every tick first of all) and writes a full results
//! folder.

use std::path::Path;
use std::process::Command;

#[test]
fn its_own_stps_learns_with_all_four_types_and_writes_a_results_folder() {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = std::env::temp_dir().join(format!("water-tank-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let o = Command::new(env!("CARGO_BIN_EXE_tank-stps"))
        .arg("run")
        .arg(here.join("experiments/water-tank.toml"))
        .arg("--out")
        .arg(&out)
        .arg("--quiet")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "config.toml",
        "manifest.json",
        "curves.csv",
        "eval.csv",
        "policy.csv",
        "summary.json",
        "summary.md",
        "policies/gpstps-seed0.json",
        "policies/gpps-d1-seed3.json",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let config = std::fs::read_to_string(out.join("config.toml")).unwrap();
    for t in ["water-tank", "matern32_ard", "binned_duration", "rank"] {
        assert!(
            config.contains(&format!("type = \"{t}\"")),
            "{t} not in the config as run"
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let greedy = |m: &str| -> Vec<f64> {
        summary["methods"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["method"] == m)
            .unwrap_or_else(|| panic!("{m} not in the summary"))["greedy_per_seed"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    let learned = greedy("gpstps");
    for fixed in ["gpps-d1", "gpps-d3", "gpps-d5"] {
        for (seed, (a, b)) in learned.iter().zip(greedy(fixed)).enumerate() {
            assert!(*a > b, "seed {seed}: gpstps {a} does not beat {fixed} {b}");
        }
    }
    // The report reads the task's own action names.
    let o = Command::new(env!("CARGO_BIN_EXE_tank-stps"))
        .arg("report")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("P(fill)") && report.contains("(drain, fill)"),
        "{report}"
    );
    // `stps list` shows this crate's types beside gpstps's.
    let o = Command::new(env!("CARGO_BIN_EXE_tank-stps"))
        .arg("list")
        .output()
        .unwrap();
    let listing = String::from_utf8_lossy(&o.stdout);
    for t in [
        "water-tank",
        "matern32_ard",
        "binned_duration",
        "rank",
        "crane",
    ] {
        assert!(
            listing.contains(&format!("  {t} ")),
            "{t} not listed:\n{listing}"
        );
    }
}
