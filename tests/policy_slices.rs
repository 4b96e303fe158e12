//! Policies of tasks whose observation has several inputs: `stps run` writes
//! `policy-slice.csv` (the learned policies on a grid through the two inputs that matter
//! most, the others at their medians over the greedy evaluation's decisions), `stps plot`
//! draws its heatmaps and `stps report` says which slice it shows; a 1-D folder is as before.

mod common;

use common::{read, stps, stps_run, succeeds, temp_dir_in};
use gpstps::core::episode::Episode;
use gpstps::core::experiment::{evaluate_visiting, EvalSpec, ExperimentConfig};
use gpstps::core::format::rows::read_csv;
use gpstps::core::format::{PolicySliceRow, SliceChoice, TaskFacts};
use gpstps::core::saved::SavedAgent;
use gpstps::core::stats::mean_std;
use gpstps::core::EpisodeMode;
use std::path::{Path, PathBuf};

/// CartPole seen through three of its four inputs (position, angle, angular velocity).
const CARTPOLE_3D: &str = r#"
seeds = 2
iterations = 3
episodes_per_iteration = 10
eval_episodes = 5
tau_max = 4

[env]
type = "drop_dims"
keep = [0, 2, 3]
[env.inner]
type = "CartPole-v1"

[[methods]]
name = "gpstps"
action = { type = "gp_binary" }
duration = { type = "gp_duration", input = "state_action" }
learner = { type = "variational" }
"#;

fn temp_dir(name: &str) -> PathBuf {
    temp_dir_in("policy-slices", name)
}

fn config(dir: &Path) -> PathBuf {
    let path = dir.join("cartpole3d.toml");
    std::fs::write(&path, CARTPOLE_3D).unwrap();
    path
}

fn slice_rows(dir: &Path) -> Vec<PolicySliceRow> {
    read_csv(&dir.join("policy-slice.csv"))
        .unwrap()
        .expect("policy-slice.csv is written")
}

/// The median of `values`, the mean of the middle two for an even count.
fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

#[test]
fn a_task_of_three_inputs_gets_policy_slices_heatmaps_and_a_report() {
    gpstps::link_all();
    let dir = temp_dir("three-inputs");
    let out = dir.join("out");
    succeeds(&mut stps_run(&config(&dir), &out));
    assert!(
        !out.join("policy.csv").exists(),
        "policy.csv is for 1-D tasks"
    );
    let header = read(&out.join("policy-slice.csv"));
    assert!(header.starts_with(
        "method,seed,input_x,input_y,x,y,action,p_action,duration_mean,duration_std,chosen_by,medians\n"
    ));
    let rows = slice_rows(&out);
    assert_eq!(rows.len(), 2 * 25 * 25);
    let manifest: serde_json::Value =
        serde_json::from_str(&read(&out.join("manifest.json"))).unwrap();
    let task: TaskFacts = serde_json::from_value(manifest["task"].clone()).unwrap();
    let (lo, hi) = task
        .observation_range
        .clone()
        .expect("CartPole gives a range");
    let cfg = ExperimentConfig::from_toml(&read(&out.join("config.toml"))).unwrap();
    for seed in 0..2u64 {
        let of_seed: Vec<&PolicySliceRow> = rows.iter().filter(|r| r.seed == seed).collect();
        assert_eq!(of_seed.len(), 625);
        let first = of_seed[0];
        let (ix, iy) = (first.input_x as usize, first.input_y as usize);
        assert!(ix != iy && ix < 3 && iy < 3, "{ix}, {iy}");
        // The slice's definition is the same on every row of a run.
        for r in &of_seed {
            assert_eq!(
                (r.input_x, r.input_y, r.chosen_by, &r.medians),
                (
                    first.input_x,
                    first.input_y,
                    first.chosen_by,
                    &first.medians
                )
            );
        }
        // Each axis spans the task's range for its input, in 25 steps.
        for (i, values) in [
            (ix, of_seed.iter().map(|r| r.x).collect::<Vec<_>>()),
            (iy, of_seed.iter().map(|r| r.y).collect()),
        ] {
            let mut distinct = values.clone();
            distinct.sort_by(f64::total_cmp);
            distinct.dedup();
            assert_eq!(distinct.len(), 25);
            assert_eq!((distinct[0], distinct[24]), (lo[i], hi[i]));
        }

        // The medians are those of the observations the greedy evaluation decided at,
        // evaluated again here from the saved agent.
        let saved: SavedAgent = serde_json::from_str(&read(
            &out.join("policies").join(format!("gpstps-seed{seed}.json")),
        ))
        .unwrap();
        let agent = saved.agent;
        let spec = EvalSpec::of_run(&cfg, seed as usize, EpisodeMode::Greedy);
        let mut visited: Vec<Vec<f64>> = Vec::new();
        evaluate_visiting(cfg.env.as_ref(), &agent, &spec, |e: &Episode| {
            visited.extend(e.decisions.iter().map(|d| d.observation.clone()))
        })
        .unwrap();
        let column = |i: usize| visited.iter().map(|o| o[i]).collect::<Vec<f64>>();
        let medians: Vec<f64> = (0..3).map(|i| median(column(i))).collect();
        assert_eq!(first.medians, medians);

        // The inputs are the two of shortest lengthscales relative to the spread.
        let ls = agent
            .action
            .input_lengthscales()
            .expect("a fitted GP action policy");
        assert_eq!(first.chosen_by, SliceChoice::ActionLengthscales);
        let relative: Vec<f64> = (0..3).map(|i| ls[i] / mean_std(&column(i)).1).collect();
        let left_out = 3 - ix - iy;
        assert!(relative[ix] <= relative[iy] && relative[iy] <= relative[left_out]);

        // Each row is the saved agent's greedy decision at that point of the slice.
        for r in of_seed.iter().step_by(37) {
            let mut obs = medians.clone();
            obs[ix] = r.x;
            obs[iy] = r.y;
            let action = agent.action.mode(&obs).unwrap();
            let index = action.index().unwrap();
            assert_eq!(r.action, vec![index as f64]);
            let p = agent.action.probabilities(&obs).unwrap().unwrap()[index];
            assert_eq!(r.p_action.map(f64::to_bits), Some(p.to_bits()));
            let mean = agent.duration.mean(&obs, &action).unwrap();
            assert_eq!(r.duration_mean.to_bits(), mean.to_bits());
            let std = agent.duration.std(&obs, &action).unwrap();
            assert_eq!(r.duration_std.to_bits(), std.to_bits());
        }
    }

    let plotted = succeeds(stps().arg("plot").arg(&out));
    let listed = String::from_utf8_lossy(&plotted.stdout).into_owned();
    for figure in ["action-slice", "duration-slice"] {
        for ext in ["png", "svg"] {
            let path = out.join("figures").join(format!("{figure}.{ext}"));
            assert!(listed.contains(&format!("{figure}.{ext}")), "{listed}");
            let bytes = std::fs::read(&path).unwrap();
            match ext {
                "png" => assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n"),
                _ => {
                    let svg = String::from_utf8(bytes).unwrap();
                    assert!(svg.trim_end().ends_with("</svg>"));
                    assert!(svg.contains("obs["), "the axes name the inputs");
                    assert!(svg.contains("seed 1"), "a panel per seed");
                }
            }
        }
    }
    succeeds(stps().arg("report").arg(&out));
    let report = read(&out.join("report.md"));
    let section = &report[report.find("## Learned durations").unwrap()..];
    let section = &section[..section.find("## Figures").unwrap()];
    assert!(!section.contains("No duration policy"), "{section}");
    for seed in 0..2u64 {
        let first = rows.iter().find(|r| r.seed == seed).unwrap();
        let line = format!(
            "| {seed} | obs[{}], obs[{}] | action policy's lengthscales |",
            first.input_x, first.input_y
        );
        assert!(section.contains(&line), "{section} lacks {line}");
    }
    assert!(report.contains("](figures/duration-slice.png)"), "{report}");
    assert!(report.contains("](figures/action-slice.png)"), "{report}");
}

#[test]
fn slices_do_not_depend_on_threads_or_shards() {
    let dir = temp_dir("shards");
    let cfg = config(&dir);
    let whole = dir.join("whole");
    succeeds(stps_run(&cfg, &whole).args(["--threads", "1"]));
    let mut parts = Vec::new();
    for shard in ["1/2", "2/2"] {
        let part = dir.join(format!("shard-{}", &shard[..1]));
        succeeds(stps_run(&cfg, &part).args(["--shard", shard, "--threads", "2"]));
        parts.push(part);
    }
    let merged = dir.join("merged");
    succeeds(stps().arg("merge").arg(&merged).args(&parts));
    assert_eq!(
        std::fs::read(whole.join("policy-slice.csv")).unwrap(),
        std::fs::read(merged.join("policy-slice.csv")).unwrap()
    );
}

#[test]
fn a_one_input_folder_is_what_it_was() {
    // The fixture is a folder that an earlier stps (before policy slices) wrote from its own
    // config.toml: run again, its files are the same bytes, and nothing is added.
    let fixture =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("analysis/tests/fixtures/format1-crane");
    let dir = temp_dir("one-input");
    let out = dir.join("out");
    succeeds(&mut stps_run(&fixture.join("config.toml"), &out));
    for file in ["config.toml", "curves.csv", "eval.csv", "policy.csv"] {
        assert_eq!(
            read(&out.join(file)),
            read(&fixture.join(file)),
            "{file} differs from the earlier stps's"
        );
    }
    // The summary adds the fits' outcomes, which the earlier stps did not count; every
    // other value is the same.
    let mut summary: serde_json::Value =
        serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    for method in summary["methods"].as_array_mut().unwrap() {
        let outcomes = method.as_object_mut().unwrap().remove("fit_outcomes");
        assert!(outcomes.is_some_and(|o| o["evaluations"].as_u64() > Some(0)));
    }
    let earlier: serde_json::Value =
        serde_json::from_str(&read(&fixture.join("summary.json"))).unwrap();
    assert_eq!(
        summary, earlier,
        "summary.json differs from the earlier stps's"
    );
    assert!(!out.join("policy-slice.csv").exists());
    let result = read(&out.join("runs/gpstps-seed0/result.json"));
    assert!(!result.contains("policy_slice"), "{result}");
}
