//! Policy slices of tasks whose observation has several inputs (`policy-slice.csv`): read per
//! seed, drawn as heatmaps for the first few seeds, described in the report; continuous
//! actions get a heatmap per action dimension.

mod common;

use gpstps_analysis::slices::policy_slices;
use gpstps_analysis::{load_results, plot_dir, report_dir, FigureOptions};
use std::fmt::Write as _;
use std::path::Path;

/// A folder of `seeds` seeds of `gpstps` on a 4-input task with a continuous action of two
/// dimensions: a 3 x 4 slice through inputs 3 and 1 per seed, inputs 0 and 2 held at their
/// medians; duration mean `1 + x + y`.
fn write_folder(dir: &Path, seeds: u64) {
    std::fs::create_dir_all(dir).unwrap();
    let mut curves = String::from("method,seed,iteration,episodes,mean_return\n");
    let mut eval = String::from("method,seed,mode,mean_return,std_return,episodes\n");
    let mut slice = String::from(
        "method,seed,input_x,input_y,x,y,action,p_action,duration_mean,duration_std,chosen_by,medians\n",
    );
    for seed in 0..seeds {
        let _ = writeln!(curves, "gpstps,{seed},0,10,1");
        let _ = writeln!(eval, "gpstps,{seed},greedy,1,0,10");
        for x in [0.0, 0.5, 1.0] {
            for y in [0.0, 1.0, 2.0, 3.0] {
                let _ = writeln!(
                    slice,
                    "gpstps,{seed},3,1,{x},{y},{};-1,,{},0.5,duration_lengthscales,0.25;1.5;-2;0.5",
                    x - 0.5,
                    1.0 + x + y
                );
            }
        }
    }
    std::fs::write(dir.join("curves.csv"), curves).unwrap();
    std::fs::write(dir.join("eval.csv"), eval).unwrap();
    std::fs::write(dir.join("policy-slice.csv"), slice).unwrap();
    let task = r#"{"env":"four inputs","observation_dim":4,
        "action_space":{"type":"continuous","low":[-1.0,-1.0],"high":[1.0,1.0]},
        "action_names":["push","turn"],"tau_max":5,"observation_range":null,"policy_grid":null}"#;
    let name = dir.file_name().unwrap().to_string_lossy();
    std::fs::write(
        dir.join("manifest.json"),
        common::manifest_json(&name, task, &[("gpstps".to_string(), 1.0)]),
    )
    .unwrap();
}

#[test]
fn slices_read_per_seed_with_their_definition() {
    let (_keep, root) = common::figure_root();
    let dir = root.join("four-inputs");
    write_folder(&dir, 2);
    let results = load_results(&dir).unwrap();
    let slices = policy_slices(&results, "gpstps");
    assert_eq!(slices.len(), 2);
    let s = &slices[1];
    assert_eq!((s.seed, s.inputs), (1, [3, 1]));
    assert_eq!(s.xs, vec![0.0, 0.5, 1.0]);
    assert_eq!(s.ys, vec![0.0, 1.0, 2.0, 3.0]);
    assert_eq!(s.held(), vec![(0, 0.25), (2, -2.0)]);
    let (lo, mean, hi) = s.duration_spread();
    assert_eq!((lo, hi), (1.0, 5.0));
    assert!((mean - 3.0).abs() < 1e-12, "{mean}");
    assert!(
        s.action_shares().is_empty(),
        "continuous actions have no shares"
    );
}

#[test]
fn heatmaps_show_the_first_seeds_and_the_report_names_the_slices() {
    let (_keep, root) = common::figure_root();
    let dir = root.join("five-seeds");
    write_folder(&dir, 5);
    let files = plot_dir(&dir, &FigureOptions::default()).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for f in [
        "action-slice.png",
        "action-slice.svg",
        "action-slice-1.png",
        "action-slice-1.svg",
        "duration-slice.png",
        "duration-slice.svg",
    ] {
        assert!(names.iter().any(|n| n == f), "{f} not in {names:?}");
    }
    let svg = std::fs::read_to_string(dir.join("figures/duration-slice.svg")).unwrap();
    for needle in ["obs[3]", "obs[1]", "seed 3", "obs[0] = 0.25, obs[2] = -2"] {
        assert!(svg.contains(needle), "lacks {needle}");
    }
    assert!(!svg.contains("seed 4"), "four seeds by default");
    let svg = std::fs::read_to_string(dir.join("figures/action-slice-1.svg")).unwrap();
    assert!(svg.contains("greedy turn"), "the second dimension's name");

    let report = report_dir(&dir, &FigureOptions::default()).unwrap();
    let text = std::fs::read_to_string(report).unwrap();
    let table = common::table_after(&text, "## Learned durations");
    assert_eq!(table.len(), 2 + 5, "{table:?}");
    assert!(
        table[2].starts_with(
            "| 0 | obs[3], obs[1] | duration policy's lengthscales | obs[0] = 0.25, obs[2] = -2 \
             | 3.00 (1.00 – 5.00) | n/a (continuous) |"
        ),
        "{}",
        table[2]
    );
    assert!(text.contains("show seeds 0, 1, 2, 3."), "{text}");
    assert!(text.contains("](figures/action-slice-1.png)"), "{text}");
}
