//! Command-line values whose messages misled: decision costs are checked before any run
//! (finite, positive, naming a folder that can exist) and said to be what they are, and a
//! config whose file name cannot name a results folder asks for `--out`.

mod common;
use common::{fails, read, stps, succeeds, TINY};

use std::path::{Path, PathBuf};

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir_in("messages", name)
}

fn config(dir: &Path, name: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, TINY).unwrap();
    p
}

fn tradeoff(cfg: &Path, out: &Path, costs: &str) -> std::process::Command {
    let mut cmd = stps();
    cmd.arg("tradeoff")
        .arg(cfg)
        .arg(format!("--costs={costs}"))
        .arg("--out")
        .arg(out)
        .arg("--quiet");
    cmd
}

#[test]
fn costs_are_checked_before_anything_runs() {
    let dir = temp_dir("costs");
    let cfg = config(&dir, "tiny.toml");
    let out = dir.join("study");
    for (costs, says) in [
        ("1e308", "--costs: 1e308 would be the folder `cost-1000"),
        (
            "0.5,1e-320",
            "--costs: 1e-320 would be the folder `cost-0.000",
        ),
        ("inf", "--costs: inf is not finite"),
        ("0.5,-inf", "--costs: -inf is not finite"),
        ("NaN", "--costs: NaN is not a number"),
        ("-1", "--costs: -1 is not a positive number"),
        ("0", "--costs: 0 is not a positive number"),
    ] {
        let err = fails(&mut tradeoff(&cfg, &out, costs));
        assert!(err.contains(says), "{costs}: {err}");
        assert!(
            !out.exists(),
            "{costs}: the refused study wrote {}",
            out.display()
        );
    }
    let err = fails(&mut tradeoff(&cfg, &out, "1e308"));
    assert!(
        err.contains("of 314 bytes, longer than the 255 bytes"),
        "{err}"
    );
    // A long but possible folder name is taken.
    succeeds(&mut tradeoff(&cfg, &out, "1e100"));
    assert!(out.join(format!("cost-1{}", "0".repeat(100))).is_dir());
}

#[test]
fn a_config_file_name_that_names_no_folder_asks_for_out() {
    let dir = temp_dir("dotdot");
    for name in ["..toml", "...toml"] {
        let cfg = config(&dir, name);
        for command in ["run", "slurm", "tradeoff"] {
            let mut cmd = stps();
            cmd.arg(command).arg(&cfg).current_dir(&dir);
            match command {
                "slurm" => cmd.args(["--shards", "1"]),
                "tradeoff" => cmd.args(["--costs", "1"]),
                _ => cmd.arg("--quiet"),
            };
            let err = fails(&mut cmd);
            assert!(
                err.contains("cannot name its results folder") && err.contains("pass --out"),
                "{command} {name}: {err}"
            );
            assert!(
                !dir.join("results").exists(),
                "{command} {name}: wrote into results/"
            );
        }
    }
    // With --out the experiment is named `experiment`.
    let cfg = config(&dir, "..toml");
    let out = dir.join("out");
    succeeds(
        stps()
            .arg("run")
            .arg(&cfg)
            .arg("--out")
            .arg(&out)
            .arg("--quiet"),
    );
    assert!(read(&out.join("config.toml")).starts_with("name = \"experiment\"\n"));
}

#[test]
fn a_config_name_that_names_no_folder_is_refused_naming_the_field() {
    let dir = temp_dir("names");
    for name in ["..", ".", "", "a/b", "tab\\there"] {
        let cfg = dir.join("named.toml");
        std::fs::write(&cfg, format!("name = \"{name}\"\n{TINY}")).unwrap();
        let err = fails(
            stps()
                .arg("run")
                .arg(&cfg)
                .arg("--out")
                .arg(dir.join("out")),
        );
        assert!(err.contains("line 1: field `name`"), "{name:?}: {err}");
    }
}
