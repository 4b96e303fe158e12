//! `stps diagnose DIR`: each defect seeded into a run (or into its files) is named, with the
//! setting to change.

mod common;
use common::{fails, read, stps, stps_run, succeeds, temp_dir_in};

use std::path::{Path, PathBuf};

/// GPSTPS on the crane, 2 seeds x 4 iterations of 8 episodes, with `action_optimiser`,
/// `transform` and the action GP's kernel variance as given.
fn config(action_optimiser: &str, transform: &str) -> String {
    format!(
        r#"
seeds = 2
iterations = 4
episodes_per_iteration = 8
eval_episodes = 5
tau_max = 6

[env]
type = "crane"
setting = 1

[[methods]]
name = "gpstps"
[methods.action]
type = "gp_binary"
[methods.action.gp]
inducing_points = 4
kernel = {{ type = "se_ard", variance = 0.25, lengthscales = [1.0] }}
optimiser = {action_optimiser}
[methods.duration]
type = "gp_duration"
input = "state_action"
[methods.duration.gp]
inducing_points = 4
noise_floor = 0.3
optimiser = {{ max_iters = 200 }}
[methods.learner]
type = "variational"
transform = {transform}
"#
    )
}

/// Run `config` into a fresh folder `name` and return the folder.
fn run(name: &str, config: &str) -> PathBuf {
    let dir = temp_dir_in("diagnose", name);
    let path = dir.join("config.toml");
    std::fs::write(&path, config).unwrap();
    let out = dir.join("out");
    succeeds(&mut stps_run(&path, &out));
    out
}

fn diagnose(dir: &Path) -> String {
    let out = succeeds(stps().arg("diagnose").arg(dir));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

const REPS: &str = r#"{ type = "reps", epsilon = 0.8 }"#;

#[test]
fn fits_out_of_iterations_are_named_with_their_budget() {
    let out = run(
        "max-iters",
        &config("{ max_iters = 2, lengthscale_bounds = [0.05, 20.0] }", REPS),
    );
    let text = diagnose(&out);
    assert!(
        text.contains("gpstps action GP: ") && text.contains("fits stopped at max_iters"),
        "{text}"
    );
    assert!(
        text.contains("setting: methods.gpstps.action.gp.optimiser.max_iters (2)"),
        "{text}"
    );
    // summary.md carries them after its own text, and a complete folder with them still
    // verifies: running the same command again finds nothing to redo or rewrite.
    let summary = read(&out.join("summary.md"));
    let (own, added) = summary
        .split_once("## Findings of `stps diagnose`")
        .unwrap_or_else(|| panic!("no findings in\n{summary}"));
    assert!(own.contains("| gpstps | 2 |"), "{own}");
    assert!(
        added.contains("- **gpstps action GP**: ") && added.contains("fits stopped at max_iters"),
        "{added}"
    );
    let config_path = out.parent().unwrap().join("config.toml");
    let again = succeeds(&mut stps_run(&config_path, &out));
    let again = String::from_utf8_lossy(&again.stderr);
    assert!(!again.contains("summary.md"), "{again}");
    assert_eq!(read(&out.join("summary.md")), summary);
    // `stps report` ends with the same findings; with `--threshold` it also counts the
    // episodes to that training return (every first batch of 8 is above -1000).
    succeeds(
        stps()
            .arg("report")
            .arg(&out)
            .args(["--threshold", "-1000"]),
    );
    let report = read(&out.join("report.md"));
    assert!(
        report.contains("## Episodes to a training return of -1000")
            && report.contains("| gpstps | 8 | 2 / 2 | 8, 8 |"),
        "{report}"
    );
    let section = report
        .split("## Findings of `stps diagnose`")
        .nth(1)
        .unwrap_or_else(|| panic!("no findings section in\n{report}"));
    assert!(
        section.contains("- **gpstps action GP**: ")
            && section.contains("fits stopped at max_iters")
            && section.contains("Setting `methods.gpstps.action.gp.optimiser.max_iters (2)`"),
        "{section}"
    );
}

#[test]
fn a_lengthscale_held_at_its_bound_is_named_with_the_side() {
    // A lengthscale range of 1 % around 0.02 of the crane's weight scale: every fit ends at
    // one end of it.
    let out = run(
        "bounds",
        &config(
            "{ max_iters = 100, lengthscale_bounds = [0.0198, 0.0202], variance_bounds = [1e-4, 1.01e-4] }",
            REPS,
        ),
    );
    let text = diagnose(&out);
    assert!(
        text.contains("input 0's lengthscale ended at its"),
        "{text}"
    );
    assert!(
        text.contains(
            "setting: methods.gpstps.action.gp.optimiser.lengthscale_bounds ([0.0198, 0.0202])"
        ),
        "{text}"
    );
    assert!(text.contains("the kernel variance ended at its"), "{text}");
    assert!(
        text.contains("methods.gpstps.action.gp.optimiser.variance_bounds"),
        "{text}"
    );
}

#[test]
fn weights_on_few_episodes_or_spread_evenly_are_named() {
    // Batches of 30 episodes, so that a few of them are under a tenth of a batch.
    let batches_of_30 = |transform: &str| {
        config("{ max_iters = 100 }", transform)
            .replace("episodes_per_iteration = 8", "episodes_per_iteration = 30")
    };
    let sharp = run(
        "ess-low",
        &batches_of_30(r#"{ type = "reps", epsilon = 50.0 }"#),
    );
    let text = diagnose(&sharp);
    assert!(
        text.contains("gpstps learner: in ") && text.contains("concentrate on a few episodes"),
        "{text}"
    );
    assert!(
        text.contains("setting: methods.gpstps.learner.transform"),
        "{text}"
    );
    let flat = run(
        "ess-high",
        &batches_of_30(r#"{ type = "reps", epsilon = 1e-6 }"#),
    );
    let text = diagnose(&flat);
    assert!(text.contains("almost even"), "{text}");
}

#[test]
fn fallbacks_and_collapsed_policies_written_into_the_files_are_named() {
    let out = run("files", &config("{ max_iters = 100 }", REPS));
    // A fit that fell back, as the run would have recorded it.
    let record = out.join("runs/gpstps-seed0/iter-00002.json");
    let text = read(&record);
    let fell_back = text.replacen("\"action\":{", "\"action\":{\"fell_back\":true,", 1);
    assert_ne!(text, fell_back, "no action report in {text}");
    std::fs::write(&record, fell_back).unwrap();
    // A final policy that scatters everywhere in seed 1.
    let table = read(&out.join("policy.csv"));
    let mut lines: Vec<String> = table.lines().map(str::to_string).collect();
    for line in lines.iter_mut().skip(1) {
        let mut cells: Vec<String> = line.split(',').map(str::to_string).collect();
        if cells[0] == "gpstps" && cells[1] == "1" {
            cells[3] = "0.999".into();
        }
        *line = cells.join(",");
    }
    std::fs::write(out.join("policy.csv"), lines.join("\n") + "\n").unwrap();
    let text = diagnose(&out);
    assert!(
        text.contains("gpstps action GP: 1 fits fell back"),
        "{text}"
    );
    assert!(
        text.contains("setting: methods.gpstps.action.gp.noise_floor"),
        "{text}"
    );
    assert!(
        text.contains("gpstps action policy: in 1 of 2 seeds the final policy picks one strategy"),
        "{text}"
    );
    assert!(
        text.contains("setting: methods.gpstps.action.min_probability"),
        "{text}"
    );
}

#[test]
fn a_seed_whose_greedy_policy_swings_is_named() {
    let out = run(
        "swing",
        &config("{ max_iters = 100 }", REPS).replace("seeds = 2", "seeds = 3"),
    );
    // Every greedy evaluation's spread over episodes set to 1, but seed 2's to `seed2`.
    let set_spreads = |seed2: &str| {
        let table = read(&out.join("eval.csv"));
        let mut lines: Vec<String> = table.lines().map(str::to_string).collect();
        for line in lines.iter_mut().skip(1) {
            let mut cells: Vec<String> = line.split(',').map(str::to_string).collect();
            if cells[2] == "greedy" {
                cells[4] = if cells[1] == "2" { seed2 } else { "1.0" }.into();
            }
            *line = cells.join(",");
        }
        std::fs::write(out.join("eval.csv"), lines.join("\n") + "\n").unwrap();
    };
    set_spreads("10.0");
    let text = diagnose(&out);
    assert!(
        text.contains("gpstps greedy policy: in 1 of 3 seeds")
            && text.contains("seed 2: 10.000")
            && text.contains("median over seeds (1.000)"),
        "{text}"
    );
    set_spreads("2.9");
    let text = diagnose(&out);
    assert!(!text.contains("greedy policy"), "{text}");
}

#[test]
fn a_folder_without_runs_is_refused_with_what_it_lacks() {
    let dir = temp_dir_in("diagnose", "empty");
    let e = fails(stps().arg("diagnose").arg(&dir));
    assert!(e.contains("no runs folder"), "{e}");
    std::fs::create_dir_all(dir.join("runs/gpstps-seed0")).unwrap();
    let e = fails(stps().arg("diagnose").arg(&dir));
    assert!(e.contains("no iteration records"), "{e}");
}

#[test]
fn durations_that_stay_where_they_started_are_named() {
    // A learner that never fits the duration policy: its durations cannot move. The fixed
    // durations of `gpps-d2` do not move either, by design, and are not named.
    let frozen = config("{ max_iters = 100 }", REPS)
        .replace(
            "[methods.learner]\ntype = \"variational\"",
            "[methods.learner]\ntype = \"variational\"\nfit_duration = false",
        )
        .replace("tau_max = 6", "tau_max = 6\nfixed_durations = [2]");
    assert!(frozen.contains("fit_duration = false"), "{frozen}");
    let text = diagnose(&run("frozen-durations", &frozen));
    assert!(
        text.contains("gpstps duration policy: in 2 of 2 runs")
            && text.contains("on average the durations stayed where they started"),
        "{text}"
    );
    assert!(!text.contains("gpps-d2 duration policy"), "{text}");
}

/// `stps run` ends its summary with what the diagnosis finds (without `--quiet`).
#[test]
fn a_run_ends_with_the_findings() {
    let dir = temp_dir_in("diagnose", "hint");
    let path = dir.join("config.toml");
    std::fs::write(
        &path,
        config("{ max_iters = 2, lengthscale_bounds = [0.05, 20.0] }", REPS),
    )
    .unwrap();
    let out = succeeds(
        stps()
            .arg("run")
            .arg(&path)
            .arg("--out")
            .arg(dir.join("out")),
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("`stps diagnose "), "{text}");
    assert!(
        text.contains("- gpstps action GP: ") && text.contains("fits stopped at max_iters"),
        "{text}"
    );
}
