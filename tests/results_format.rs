//! The results format across versions: a folder of manifest format 1 resumes (its methods'
//! roles taken from its config) into a format-2 folder with byte-identical results files; a
//! manifest newer than this stps reads is refused by its format; `stps tradeoff` reuses a
//! complete `stps run` of the same config as its cost-0 point.

mod common;
use common::{fails, read, stps, stps_run, succeeds};

use std::path::{Path, PathBuf};

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir_in("results-format", name)
}

const CONFIG: &str = r#"
seeds = 2
iterations = 2
episodes_per_iteration = 6
eval_episodes = 6
tau_max = 6
fixed_durations = [2]

[env]
type = "crane"
setting = 2

[[methods]]
name = "gpstps"
action = { type = "gp_binary" }
duration = { type = "gp_duration", input = "state_action" }
learner = { type = "variational" }
"#;

const RESULTS: [&str; 4] = ["curves.csv", "eval.csv", "policy.csv", "summary.json"];

fn manifest(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&read(&dir.join("manifest.json"))).unwrap()
}

#[test]
fn a_format_1_folder_resumes_into_format_2() {
    let dir = temp_dir("resume");
    let cfg = dir.join("crane.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let out = dir.join("out");
    succeeds(&mut stps_run(&cfg, &out));
    let m = manifest(&out);
    assert_eq!(m["format"], 2);
    assert_eq!(
        m["methods"],
        serde_json::json!([
            {"name": "gpstps", "role": "self_triggered"},
            {"name": "gpps-d2", "role": "fixed_duration", "duration": 2}
        ])
    );
    let before: Vec<String> = RESULTS.iter().map(|f| read(&out.join(f))).collect();

    // The folder as the stps of manifest format 1 leaves it when killed before its last
    // run finished: no roles, incomplete, one run without its result.
    let mut old = m.clone();
    old["format"] = 1.into();
    old["complete"] = false.into();
    old.as_object_mut().unwrap().remove("methods");
    std::fs::write(out.join("manifest.json"), old.to_string()).unwrap();
    std::fs::remove_file(out.join("runs/gpps-d2-seed1/result.json")).unwrap();
    for f in RESULTS {
        std::fs::remove_file(out.join(f)).unwrap();
    }

    succeeds(&mut stps_run(&cfg, &out));
    let after: Vec<String> = RESULTS.iter().map(|f| read(&out.join(f))).collect();
    assert_eq!(after, before);
    let m2 = manifest(&out);
    assert_eq!(
        (&m2["format"], &m2["methods"]),
        (&m["format"], &m["methods"])
    );
    assert_eq!(m2["complete"], true);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_newer_manifest_format_is_refused_by_its_number() {
    let dir = temp_dir("newer");
    let cfg = dir.join("crane.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let out = dir.join("out");
    succeeds(&mut stps_run(&cfg, &out));
    let mut m = manifest(&out);
    m["format"] = 99.into();
    std::fs::write(out.join("manifest.json"), m.to_string()).unwrap();
    for cmd in [stps_run(&cfg, &out), {
        let mut c = stps();
        c.arg("report").arg(&out);
        c
    }] {
        let mut cmd = cmd;
        let err = fails(&mut cmd);
        assert!(
            err.contains("manifest.json") && err.contains("manifest format 99"),
            "{err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn tradeoff_reuses_a_complete_run_of_the_config() {
    let dir = temp_dir("tradeoff-reuse");
    std::fs::write(dir.join("crane.toml"), CONFIG).unwrap();
    // Both commands' default folders: results/crane and results/crane-tradeoff.
    succeeds(
        stps()
            .current_dir(&dir)
            .args(["run", "crane.toml", "--quiet"]),
    );
    let run = dir.join("results/crane");
    let invocations = manifest(&run)["invocations"].as_array().unwrap().len();
    let o = succeeds(
        stps()
            .current_dir(&dir)
            .args(["tradeoff", "crane.toml", "--costs", "0.05"]),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("results/crane (a complete run of this config, reused)"),
        "{err}"
    );
    let study = dir.join("results/crane-tradeoff");
    assert!(!study.join("cost-0").exists(), "cost 0 was run again");
    assert!(study.join("cost-0.05/eval.csv").exists());
    assert_eq!(
        manifest(&run)["invocations"].as_array().unwrap().len(),
        invocations,
        "the reused folder is left as it was"
    );
    let table = read(&study.join("tradeoff.md"));
    for row in [
        "| gpstps | 0 | 2 |",
        "| gpps-d2 | 0 | 2 |",
        "| gpstps | 0.05 | 2 |",
    ] {
        assert!(table.contains(row), "missing {row:?} in\n{table}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
