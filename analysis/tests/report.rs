//! Reports: tables, t-tests and figure links.

mod common;

use gpstps_analysis::report::format_p;
use gpstps_analysis::stats::{paired_t_test, welch_t_test};
use gpstps_analysis::{compare_to_reference, final_returns, learned_durations};
use gpstps_analysis::{load_results, report_dir, report_study, FigureOptions};
use std::path::Path;

/// A small folder whose numbers are easy to check: reference `gpstps` and `gpps-d1` with
/// greedy returns on seeds 0..3, `nn-stps-h10` with one seed only.
fn write_small(dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    let mut curves = String::from("method,seed,iteration,episodes,mean_return\n");
    for m in ["gpstps", "gpps-d1", "nn-stps-h10"] {
        for seed in 0..3 {
            for it in 0..3 {
                curves.push_str(&format!(
                    "{m},{seed},{it},{},{}\n",
                    10 * (it + 1),
                    it as f64 * 0.5
                ));
            }
        }
    }
    std::fs::write(dir.join("curves.csv"), curves).unwrap();
    std::fs::write(
        dir.join("eval.csv"),
        "method,seed,mode,mean_return,std_return,episodes\n\
         gpstps,0,greedy,2,0,10\ngpstps,1,greedy,4,0,10\ngpstps,2,greedy,6,0,10\n\
         gpstps,0,stochastic,1,0,10\ngpstps,1,stochastic,2,0,10\ngpstps,2,stochastic,3,0,10\n\
         gpps-d1,0,greedy,1,0,10\ngpps-d1,1,greedy,2,0,10\ngpps-d1,2,greedy,3,0,10\n\
         nn-stps-h10,0,greedy,0.5,0,10\n",
    )
    .unwrap();
    let mut policy = String::from("method,seed,state,p_action1,duration_mean,duration_std\n");
    for seed in 0..3 {
        for k in 0..=8 {
            let s = k as f64;
            let low = [1.2, 1.4, 2.6][seed];
            let d = if k == 0 { low } else { s + 0.1 };
            let p = if k == 0 { 0.0 } else { 1.0 };
            policy.push_str(&format!("gpstps,{seed},{s},{p},{d},0.3\n"));
        }
    }
    std::fs::write(dir.join("policy.csv"), policy).unwrap();
}

#[test]
fn tables_and_tests() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("small");
    write_small(&dir);
    let r = load_results(&dir).unwrap();
    let opts = FigureOptions::default();
    let finals = final_returns(&r);
    assert_eq!(finals[0].method, "gpstps");
    assert_eq!((finals[0].greedy.mean, finals[0].greedy.std), (4.0, 2.0));
    assert_eq!(finals[0].greedy.display(), "4.000 ± 2.000");
    assert_eq!(finals[2].greedy.display(), "0.500 ± 0.000");
    assert_eq!(finals[2].stochastic.display(), "n/a");

    let cmps = compare_to_reference(&r, &opts);
    assert_eq!(cmps.len(), 2);
    // gpstps - gpps-d1 per seed: [1, 2, 3]: the df = 2 closed form of the stats tests.
    let c = &cmps[0];
    assert_eq!((c.method.as_str(), c.pairs), ("gpps-d1", 3));
    let paired = c.paired.as_ref().unwrap();
    assert!((paired.t - 2.0 * 3f64.sqrt()).abs() < 1e-12);
    assert!((paired.p_value - (1.0 - (12.0f64 / 14.0).sqrt())).abs() < 1e-10);
    assert_eq!(c.verdict("gpstps", 0.05), "gpstps (n.s.)");
    let welch = c.welch.as_ref().unwrap();
    assert_eq!(
        welch,
        &welch_t_test(&[2.0, 4.0, 6.0], &[1.0, 2.0, 3.0]).unwrap()
    );
    // One seed only: no test.
    assert_eq!(cmps[1].pairs, 1);
    assert!(cmps[1].paired.is_none() && cmps[1].welch.is_none());
    assert_eq!(cmps[1].verdict("gpstps", 0.05), "n/a");

    let d = learned_durations(&r, &opts).unwrap();
    // No manifest: the states are tidy ones across policy.csv's grid 0..8, and durations are
    // clipped to the largest rounded duration there (8.1 gives 8).
    let states: Vec<f64> = d.states.iter().map(|s| s.requested).collect();
    assert_eq!(states, (0..=8).map(f64::from).collect::<Vec<_>>());
    assert_eq!(d.tau_max, 8);
    assert_eq!(d.action_label.as_deref(), Some("P(action 1)"));
    assert_eq!(d.states[8].rounded_mean, 8.0);
    // Rounded durations at s = 0: 1, 1, 3: mean 5/3.
    assert!((d.states[0].rounded_mean - 5.0 / 3.0).abs() < 1e-12);
    assert_eq!(d.states[0].p_action1, 0.0);
    assert_eq!(d.states[4].rounded_mean, 4.0);
    assert_eq!(d.per_seed, vec![(0, Some(1)), (1, Some(1)), (2, Some(3))]);
    assert_eq!(d.per_seed_state_used, Some(0.0));
    // Options override the folder.
    let opts = FigureOptions {
        tau_max: Some(6),
        report_states: Some(vec![0.0, 7.0]),
        duration_state: Some(2.0),
        action_label: Some("P(go)".into()),
        ..FigureOptions::default()
    };
    let d = learned_durations(&r, &opts).unwrap();
    assert_eq!(d.states.len(), 2);
    assert_eq!(d.states[1].rounded_mean, 6.0);
    assert_eq!(d.per_seed, vec![(0, Some(2)), (1, Some(2)), (2, Some(2))]);
    assert_eq!(d.action_label.as_deref(), Some("P(go)"));
}

#[test]
fn the_report_counts_the_fits_of_the_manifests_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("fits");
    write_small(&dir);
    let methods: Vec<(String, f64)> = ["gpstps", "gpps-d1", "nn-stps-h10"]
        .iter()
        .map(|m| (m.to_string(), 0.0))
        .collect();
    let manifest = common::manifest_json("fits", &common::crane_task(), &methods);
    // gpstps: 3 runs, 10 GP fits, 7 at max_iters; gpps-d1: one run with a fallback and 2
    // converged fits; nn-stps-h10: no GP fit.
    let runs = r#"[
        {"method":"gpstps","seed":0,"status":"done","fit_fallbacks":0,
         "fit_outcomes":{"converged":1,"max_iters":3,"line_search":0,"evaluations":400,"at_bound":2}},
        {"method":"gpstps","seed":1,"status":"done","fit_fallbacks":0,
         "fit_outcomes":{"converged":0,"max_iters":3,"line_search":1,"evaluations":310}},
        {"method":"gpstps","seed":2,"status":"done","fit_fallbacks":0,
         "fit_outcomes":{"converged":1,"max_iters":1,"line_search":0,"evaluations":190}},
        {"method":"gpps-d1","seed":0,"status":"done","fit_fallbacks":1,
         "fit_outcomes":{"converged":2,"max_iters":0,"line_search":0,"evaluations":50}},
        {"method":"nn-stps-h10","seed":0,"status":"done","fit_fallbacks":0}
    ]"#;
    let manifest = manifest.replace(r#""runs":[]"#, &format!(r#""runs":{runs}"#));
    std::fs::write(dir.join("manifest.json"), manifest).unwrap();
    let opts = FigureOptions {
        render_figures: false,
        ..FigureOptions::default()
    };
    let text = std::fs::read_to_string(report_dir(&dir, &opts).unwrap()).unwrap();
    let rows = common::table_after(&text, "## Fits");
    assert!(
        rows.contains(&"| gpstps | 3 | 0 | 10 | 2 | 7 | 1 | 90.0 | 2 |"),
        "{text}"
    );
    assert!(
        rows.contains(&"| gpps-d1 | 1 | 1 | 2 | 2 | 0 | 0 | 25.0 | 0 |"),
        "{text}"
    );
    assert!(
        rows.contains(&"| nn-stps-h10 | 1 | 0 | 0 | 0 | 0 | 0 | - | 0 |"),
        "{text}"
    );
    assert!(
        text.contains("Most GP fits of gpstps (7 of 10) stopped at `max_iters`"),
        "{text}"
    );
    // A manifest whose runs record no fit (one of an earlier stps) adds no section.
    write_small(&dir);
    std::fs::write(
        dir.join("manifest.json"),
        common::manifest_json("fits", &common::crane_task(), &methods),
    )
    .unwrap();
    let text = std::fs::read_to_string(report_dir(&dir, &opts).unwrap()).unwrap();
    assert!(!text.contains("## Fits"), "{text}");
}

#[test]
fn report_dir_contents() {
    let (_keep, base) = common::figure_root();
    let dir = base.join("small");
    write_small(&dir);
    let path = report_dir(&dir, &FigureOptions::default()).unwrap();
    assert_eq!(path, dir.join("report.md"));
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text.contains("| **gpstps** | 3 | 4.000 ± 2.000 | 2.000 ± 1.000 |"),
        "{text}"
    );
    assert!(
        text.contains("| gpps-d1 | 3 | 2.000 ± 1.000 | n/a |"),
        "{text}"
    );
    let p = paired_t_test(&[2.0, 4.0, 6.0], &[1.0, 2.0, 3.0])
        .unwrap()
        .p_value;
    let pw = welch_t_test(&[2.0, 4.0, 6.0], &[1.0, 2.0, 3.0]).unwrap();
    let row = format!(
        "| gpps-d1 | 3 | +2.000 | 3.464 | 2 | {} | {:.3} | {:.2} | {} | gpstps (n.s.) |",
        format_p(p),
        pw.t,
        pw.df,
        format_p(pw.p_value)
    );
    assert!(text.contains(&row), "{row}\n{text}");
    assert!(text.contains("0.0742"), "{text}");
    assert!(
        text.contains("| nn-stps-h10 | 1 | n/a | n/a | n/a | n/a | n/a | n/a | n/a | n/a |"),
        "{text}"
    );
    assert!(
        text.contains("| duration, rounded (mean over seeds) | 1.67 |"),
        "{text}"
    );
    assert!(
        text.contains(
            "Duration at s = 0 per seed (seed: steps) 0: 1, 1: 1, 2: 3; counts 1 × 2, 3 × 1"
        ),
        "{text}"
    );
    assert!(text.contains("| P(action 1) (mean over seeds) |"), "{text}");
    assert!(text.contains("rounded and clipped to 1..8"), "{text}");
    // An old folder (no decisions columns, no manifest): no decisions columns, no task line.
    assert!(
        text.contains("| method | seeds | greedy return | stochastic return |\n"),
        "{text}"
    );
    assert!(!text.contains("Task:"), "{text}");
    assert!(common::crane_words_in(&text).is_empty(), "{text}");
    assert!(text.contains("![small: learning curves, gpstps vs fixed duration](figures/curves-fixed-duration.png)"), "{text}");
    assert!(text.contains("(figures/duration-policy.png)"), "{text}");
    assert!(dir.join("figures/curves-nn.svg").is_file());

    std::fs::copy(&path, base.join("small-report.md")).unwrap();
    // Without eval.csv: an error naming it.
    std::fs::remove_file(dir.join("eval.csv")).unwrap();
    let err = report_dir(&dir, &FigureOptions::default()).unwrap_err();
    assert!(err.to_string().contains("eval.csv"), "{err}");
}

#[test]
fn study_report() {
    let (_keep, base) = common::figure_root();
    let root = base.join("paper-sim");
    let s1 = root.join("setting1");
    let s2 = root.join("setting2");
    common::write_synthetic(&s1, &common::paper_methods(), 10, 6, 1.2);
    common::write_synthetic(&s2, &common::paper_methods(), 10, 6, 2.6);
    let path = report_study(
        &root,
        &[("setting1", s1.as_path()), ("setting2", s2.as_path())],
        &FigureOptions::default(),
    )
    .unwrap();
    assert_eq!(path, root.join("report.md"));
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.contains("| method | setting1 seeds | setting1 greedy return | setting1 stochastic return | setting1 greedy decisions | setting1 stochastic decisions | setting1 greedy ticks | setting2 seeds | setting2 greedy return |"), "{text}");
    // Decisions per episode for every method in both settings (10 + 2.5 i, greedy + 0.1).
    let table = common::table_after(&text, "## Final returns");
    assert_eq!(table.len(), 2 + 10, "{text}");
    for (i, row) in table[2..].iter().enumerate() {
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        for block in [0, 6] {
            let greedy: f64 = cells[5 + block].split(' ').next().unwrap().parse().unwrap();
            let expected = common::decisions_of(i) + 0.1;
            assert!((greedy - expected).abs() < 0.3, "{row}");
            assert!(cells[7 + block].starts_with("59.9 ± "), "{row}");
        }
    }
    assert!(text.contains("| setting1 | gpps-d1 | 10 |"), "{text}");
    assert!(text.contains("| setting2 | nn-stps-h300 | 10 |"), "{text}");
    assert!(text.contains("**gpstps** (p < 0.05)"), "{text}");
    assert!(
        text.contains("(setting1/figures/curves-fixed-duration.png)"),
        "{text}"
    );
    assert!(
        text.contains("(setting2/figures/duration-policy.png)"),
        "{text}"
    );
    // The synthetic low-state durations are about 1.2 and 2.6.
    let r2 = load_results(&s2).unwrap();
    let d = learned_durations(&r2, &FigureOptions::default()).unwrap();
    assert!(d.states[0].rounded_mean > 2.0, "{:?}", d.states[0]);
    // Settings outside the root are linked with `..`.
    std::fs::copy(root.join("report.md"), base.join("paper-sim-report.md")).unwrap();
    let other = base.join("elsewhere");
    common::write_synthetic(&other, &[("gpstps", 1.0), ("b", 0.5)], 2, 3, 1.0);
    let opts = FigureOptions {
        render_figures: false,
        ..FigureOptions::default()
    };
    report_study(&root, &[("x", other.as_path())], &opts).unwrap();
    let text = std::fs::read_to_string(root.join("report.md")).unwrap();
    assert!(text.contains("No figures."), "{text}");
    gpstps_analysis::plot_dir(&other, &opts).unwrap();
    report_study(&root, &[("x", other.as_path())], &opts).unwrap();
    let text = std::fs::read_to_string(root.join("report.md")).unwrap();
    assert!(
        text.contains("(../elsewhere/figures/curves-all.png)"),
        "{text}"
    );
    assert!(report_study(&root, &[], &opts).is_err());
}

#[test]
fn report_has_interquartile_means_with_intervals() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("small");
    write_small(&dir);
    let opts = FigureOptions {
        render_figures: false,
        ..FigureOptions::default()
    };
    let text = std::fs::read_to_string(report_dir(&dir, &opts).unwrap()).unwrap();
    assert!(text.contains("## Interquartile means, medians and probabilities of improvement"));
    // gpstps greedy 2, 4, 6: 3 scores, nothing cut, IQM = median = mean = 4. A resample of
    // 3 draws is all 2s with probability 1/27 > 2.5% (all 6s likewise), so the 95%
    // interval of each runs from 2 to 6; stochastic 1, 2, 3 likewise.
    let row = "| gpstps | 3 | 4.000 [2.000, 6.000] | 4.000 [2.000, 6.000] | \
               4.000 [2.000, 6.000] | 2.000 [1.000, 3.000] | — |";
    assert!(text.contains(row), "{text}");
    // P(gpstps > gpps-d1): {2, 4, 6} against {1, 2, 3}: 2 beats 1 and ties 2 (1.5), 4 and
    // 6 beat all three (6): 7.5 of 9 pairs.
    assert!(
        text.contains("| gpps-d1 | 3 | 2.000 [1.000, 3.000] |"),
        "{text}"
    );
    assert!(text.contains("| 0.833 ["), "{text}");
    // One seed: its interval is the point.
    assert!(
        text.contains("| nn-stps-h10 | 1 | 0.500 [0.500, 0.500] |"),
        "{text}"
    );
    // Deterministic.
    let again = std::fs::read_to_string(report_dir(&dir, &opts).unwrap()).unwrap();
    assert_eq!(text, again);

    // A study of two settings: across settings, scores normalised per setting.
    let other = tmp.path().join("other");
    write_small(&other);
    let text = std::fs::read_to_string(
        report_study(tmp.path(), &[("a", &dir), ("b", &other)], &opts).unwrap(),
    )
    .unwrap();
    assert!(text.contains("## Across settings: normalised scores and performance profile"));
    // Each setting: lowest 0.5 (nn), highest 6 (gpstps): gpstps's 2, 4, 6 normalise to
    // 1.5/5.5, 3.5/5.5, 1; pooled over the two settings (6 scores, 1 cut from each end):
    // IQM = (2 * 3.5/5.5 + 1.5/5.5 + 1) / 4.
    let iqm = (2.0 * 3.5 / 5.5 + 1.5 / 5.5 + 1.0) / 4.0;
    assert!(text.contains(&format!("| gpstps | {iqm:.3} [")), "{text}");
}
