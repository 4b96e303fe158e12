//! Task-neutral figures and reports: labels, duration limits and states from the results
//! folder's task, decisions per episode, and failed runs shown as failed.

mod common;

use common::{Synthetic, CRANE_WORDS};
use gpstps_analysis::{final_returns, learned_durations};
use gpstps_analysis::{load_results, plot_dir, report_dir, report_study, FigureOptions};
use std::path::{Path, PathBuf};

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap()
}

fn stems(files: &[PathBuf]) -> Vec<String> {
    files
        .iter()
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect()
}

fn grid_spec() -> Synthetic {
    Synthetic {
        states: (0..=24).map(f64::from).collect(),
        task: Some(common::grid_task()),
        ..Synthetic::new(
            &[("gpstps", 12.0), ("gpps-d2", 9.0), ("random", 1.0)],
            3,
            6,
            1.2,
        )
    }
}

#[test]
fn grid_task_report_is_neutral() {
    let (_keep, base) = common::figure_root();
    let dir = base.join("grid");
    common::write_synthetic_with(&dir, &grid_spec());
    let path = report_dir(&dir, &FigureOptions::default()).unwrap();
    let text = read(&path);
    std::fs::copy(&path, base.join("grid-report.md")).unwrap();
    assert!(common::crane_words_in(&text).is_empty(), "{text}");
    assert!(text.contains("| P(east) (mean over seeds) |"), "{text}");
    assert!(
        text.contains(
            "Task: grid beacon, default map; 4 discrete actions (north, east, south, west); \
             durations 1..6 steps."
        ),
        "{text}"
    );
    // About seven tidy states across the observation range 0..24.
    assert!(
        text.contains("| state s | 0 | 4 | 8 | 12 | 16 | 20 | 24 |"),
        "{text}"
    );
    assert!(text.contains("rounded and clipped to 1..6"), "{text}");
    assert!(
        text.contains("Duration at s = 0 per seed (seed: steps)"),
        "{text}"
    );
    let r = load_results(&dir).unwrap();
    let d = learned_durations(&r, &FigureOptions::default()).unwrap();
    assert_eq!(d.tau_max, 6);
    assert!(d.states.iter().all(|s| s.rounded_mean <= 6.0), "{d:?}");
    assert_eq!(d.states[6].rounded_mean, 6.0);
    // The figures too.
    let svg = read(&dir.join("figures/action-policy.svg"));
    assert!(svg.contains("P(east)"), "{svg}");
    for f in std::fs::read_dir(dir.join("figures")).unwrap() {
        let f = f.unwrap().path();
        if f.extension().is_some_and(|e| e == "svg") {
            let svg = read(&f).to_lowercase();
            for w in CRANE_WORDS {
                assert!(!svg.contains(w), "{} has {w}", f.display());
            }
        }
    }
    // The study page of the same folder.
    let root = base.join("grid-study");
    report_study(&root, &[("grid", dir.as_path())], &FigureOptions::default()).unwrap();
    let text = read(&root.join("report.md"));
    assert!(common::crane_words_in(&text).is_empty(), "{text}");
    assert!(text.contains("| P(east) (mean over seeds) |"), "{text}");
    assert!(text.contains("grid (tau_max 6):"), "{text}");
}

#[test]
fn crane_task_uses_its_own_names() {
    let (_keep, base) = common::figure_root();
    let dir = base.join("crane");
    let spec = Synthetic {
        task: Some(common::crane_task()),
        ..Synthetic::new(&[("gpstps", 2.0), ("gpps-d1", 0.2)], 3, 5, 1.2)
    };
    common::write_synthetic_with(&dir, &spec);
    let text = read(&report_dir(&dir, &FigureOptions::default()).unwrap());
    assert!(text.contains("| P(scatter) (mean over seeds) |"), "{text}");
    assert!(
        text.contains("2 discrete actions (grasp, scatter); durations 1..6 steps"),
        "{text}"
    );
    assert!(
        text.contains("| state s | 0 | 1 | 2 | 3 | 4 | 5 | 6 | 7 | 8 |"),
        "{text}"
    );
    let svg = read(&dir.join("figures/action-policy.svg"));
    assert!(svg.contains("P(scatter)"), "{svg}");
}

#[test]
fn continuous_task_has_no_action_probability() {
    let (_keep, base) = common::figure_root();
    let dir = base.join("continuous");
    let spec = Synthetic {
        states: (0..21).map(|k| -1.0 + k as f64 * 0.1).collect(),
        discrete: false,
        task: Some(common::continuous_task()),
        ..Synthetic::new(&[("gpstps", -3.0), ("random", -9.0)], 3, 5, 2.2)
    };
    common::write_synthetic_with(&dir, &spec);
    let files = plot_dir(&dir, &FigureOptions::default()).unwrap();
    assert_eq!(
        stems(&files),
        vec!["curves-all", "decisions-all", "duration-policy"]
    );
    let text = read(&report_dir(&dir, &FigureOptions::default()).unwrap());
    assert!(!text.contains("P("), "{text}");
    assert!(!text.contains("action-policy"), "{text}");
    assert!(
        text.contains("continuous actions (torque) in [-2, 2]; durations 1..4 steps"),
        "{text}"
    );
    assert!(text.contains("rounded and clipped to 1..4"), "{text}");
    assert!(
        text.contains("| state s | -1 | -0.5 | 0 | 0.5 | 1 |"),
        "{text}"
    );
    assert!(
        text.contains("Duration at s = -1 per seed (seed: steps) 0: 2,"),
        "{text}"
    );
    assert!(common::crane_words_in(&text).is_empty(), "{text}");
    // Even an explicit action label gives no action figure for continuous actions.
    let opts = FigureOptions {
        action_label: Some("P(push)".into()),
        ..FigureOptions::default()
    };
    let r = load_results(&dir).unwrap();
    assert_eq!(learned_durations(&r, &opts).unwrap().action_label, None);
}

#[test]
fn folder_without_manifest_uses_neutral_defaults() {
    let (_keep, base) = common::figure_root();
    let dir = base.join("no-manifest");
    let spec = Synthetic {
        states: (0..=24).map(f64::from).collect(),
        ..grid_spec()
    };
    let spec = Synthetic { task: None, ..spec };
    common::write_synthetic_with(&dir, &spec);
    assert!(!dir.join("manifest.json").exists());
    let text = read(&report_dir(&dir, &FigureOptions::default()).unwrap());
    assert!(text.contains("| P(action 1) (mean over seeds) |"), "{text}");
    assert!(!text.contains("Task:"), "{text}");
    // States from policy.csv's grid; tau_max from the largest rounded duration (6.4 gives 6).
    assert!(
        text.contains("| state s | 0 | 4 | 8 | 12 | 16 | 20 | 24 |"),
        "{text}"
    );
    assert!(text.contains("rounded and clipped to 1..6"), "{text}");
    assert!(common::crane_words_in(&text).is_empty(), "{text}");
    let svg = read(&dir.join("figures/action-policy.svg"));
    assert!(svg.contains("P(action 1)"), "{svg}");
}

#[test]
fn decisions_shown_for_every_method() {
    let (_keep, base) = common::figure_root();
    let dir = base.join("decisions");
    common::write_synthetic_with(&dir, &grid_spec());
    let text = read(&report_dir(&dir, &FigureOptions::default()).unwrap());
    let table = common::table_after(&text, "## Final returns");
    assert_eq!(
        table[0],
        "| method | seeds | greedy return | stochastic return | greedy decisions | \
         stochastic decisions | greedy ticks |"
    );
    assert_eq!(table.len(), 2 + 3, "{text}");
    let r = load_results(&dir).unwrap();
    let finals = final_returns(&r);
    for (i, (row, f)) in table[2..].iter().zip(&finals).enumerate() {
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        assert_eq!(cells[2], "3", "{row}");
        assert_eq!(cells[5], f.greedy_decisions.display_with(2), "{row}");
        assert_eq!(cells[6], f.stochastic_decisions.display_with(2), "{row}");
        assert_eq!(cells[7], "59.9 ± 0.0", "{row}");
        assert!(
            (f.greedy_decisions.mean - common::decisions_of(i) - 0.1).abs() < 0.4,
            "{f:?}"
        );
        assert!(
            (f.stochastic_decisions.mean - common::decisions_of(i)).abs() < 0.4,
            "{f:?}"
        );
        assert_eq!(f.stochastic_ticks.mean, 60.0);
    }
    assert!(text.contains("Decisions are the policy's decisions per episode"));
    assert!(text.contains("(figures/decisions-all.png)"), "{text}");
    let svg = read(&dir.join("figures/decisions-fixed-duration.svg"));
    assert!(svg.contains("decisions per episode"), "{svg}");
}

#[test]
fn failed_runs_show_as_failed() {
    let (_keep, base) = common::figure_root();
    let dir = base.join("failures");
    let spec = Synthetic {
        failed: vec![
            ("gpps-d1".into(), 1),
            ("nn-stps-h10".into(), 0),
            ("nn-stps-h10".into(), 1),
            ("nn-stps-h10".into(), 2),
        ],
        ..Synthetic::new(
            &[("gpstps", 2.0), ("gpps-d1", 0.2), ("nn-stps-h10", 0.9)],
            3,
            5,
            1.2,
        )
    };
    common::write_synthetic_with(&dir, &spec);
    let path = report_dir(&dir, &FigureOptions::default()).unwrap();
    let text = read(&path);
    std::fs::copy(&path, base.join("failures-report.md")).unwrap();
    assert!(
        text.contains(
            "| nn-stps-h10 | 0 (3 failed) | failed (3 runs) | failed (3 runs) | failed | \
             failed | failed |"
        ),
        "{text}"
    );
    assert!(text.contains("| gpps-d1 | 2 (1 failed) | "), "{text}");
    assert!(!text.contains("0.000 ± 0.000"), "{text}");
    assert!(
        text.contains("nn-stps-h10 seed 0 after 2 iterations (GP fit diverged)"),
        "{text}"
    );
    assert!(text.contains("| n/a (nn-stps-h10 failed) |"), "{text}");
    let svg = read(&dir.join("figures/curves-fixed-duration.svg"));
    assert!(svg.contains("gpps-d1 (n=2; 1 of 3 runs failed)"), "{svg}");
    // The group whose only method failed still gets its figure, saying so.
    let svg = read(&dir.join("figures/curves-nn.svg"));
    assert!(svg.contains("nn-stps-h10: failed (all 3 runs)"), "{svg}");
    assert!(svg.contains("gpstps (n=3)"), "{svg}");

    // The study page says so too.
    let root = base.join("failures-study");
    report_study(&root, &[("s", dir.as_path())], &FigureOptions::default()).unwrap();
    let text = read(&root.join("report.md"));
    assert!(
        text.contains("| nn-stps-h10 | 0 (3 failed) | failed (3 runs) |"),
        "{text}"
    );

    // The reference itself failed: listed in the legend, the tests say why they are n/a.
    let dir = base.join("reference-failed");
    let spec = Synthetic {
        failed: vec![("gpstps".into(), 0), ("gpstps".into(), 1)],
        ..Synthetic::new(&[("gpstps", 2.0), ("random", 0.1)], 2, 4, 1.2)
    };
    common::write_synthetic_with(&dir, &spec);
    let files = plot_dir(&dir, &FigureOptions::default()).unwrap();
    assert_eq!(stems(&files), vec!["curves-all", "decisions-all"]);
    let svg = read(&dir.join("figures/curves-all.svg"));
    assert!(svg.contains("gpstps: failed (all 2 runs)"), "{svg}");
    assert!(svg.contains("random (n=2)"), "{svg}");
    let text = read(&report_dir(&dir, &FigureOptions::default()).unwrap());
    assert!(
        text.contains("| **gpstps** | 0 (2 failed) | failed (2 runs) |"),
        "{text}"
    );
    assert!(text.contains("| n/a (gpstps failed) |"), "{text}");
    assert!(
        text.contains("No duration policy of `gpstps` in policy.csv or policy-slice.csv."),
        "{text}"
    );
}
