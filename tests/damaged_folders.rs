//! Results folders are verified, not trusted: a checkpoint that disagrees with its curve,
//! its records or the config, a complete folder with a file deleted, truncated or edited, a
//! run file of another format, a refused run, shards of two splits in one folder, merges
//! that cannot go ahead and a full disk, each through the `stps` binary as a user meets it.

mod common;
mod folders;

use common::{fails, stps, stps_run, succeeds};
use folders::{
    all_files, assert_same_outputs, clean_run, copy_dir, kill_when_paused, killed_run,
    manifest_facts, tiny_config, RUNS,
};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::SystemTime;

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir_in("damaged", name)
}

fn stderr_of(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&common::read(path)).unwrap()
}

fn write_json(path: &Path, value: &Value) {
    std::fs::write(path, serde_json::to_vec(value).unwrap()).unwrap();
}

/// The first number below `value` (depth first), changed.
fn edit_first_number(value: &mut Value) -> bool {
    match value {
        Value::Number(n) => {
            let x = n.as_f64().unwrap_or(0.0);
            *value = serde_json::json!(x + 0.5);
            true
        }
        Value::Array(a) => a.iter_mut().any(edit_first_number),
        Value::Object(o) => o.values_mut().any(edit_first_number),
        _ => false,
    }
}

/// When each run's `result.json` was last written (`None`: it has none).
fn result_times(dir: &Path) -> Vec<Option<SystemTime>> {
    RUNS.iter()
        .map(|r| {
            std::fs::metadata(dir.join("runs").join(r).join("result.json"))
                .and_then(|m| m.modified())
                .ok()
        })
        .collect()
}

#[test]
fn a_checkpoint_must_agree_with_its_curve_its_records_and_the_config() {
    let dir = temp_dir("checkpoint");
    let cfg = tiny_config(&dir);
    let reference = dir.join("reference");
    clean_run(&cfg, &reference);
    // Killed at its third batch, the first run has checkpointed 2 iterations.
    let killed = dir.join("killed");
    killed_run(&cfg, &killed, "iteration:3");
    let run = RUNS
        .iter()
        .map(|r| (*r, killed.join("runs").join(r).join("checkpoint.json")))
        .find(|(_, p)| p.exists() && read_json(p)["iterations_done"] == 2)
        .expect("a checkpoint of 2 iterations")
        .0;

    type Edit = fn(&Path);
    let cases: Vec<(&str, Edit, &str)> = vec![
        (
            "more iterations than the config",
            |p| {
                let mut v = read_json(p);
                v["iterations_done"] = 40.into();
                write_json(p, &v);
            },
            "digest",
        ),
        (
            "more iterations than the config, no digest",
            |p| {
                let mut v = read_json(p);
                v.as_object_mut().unwrap().remove("digest");
                v["iterations_done"] = 40.into();
                write_json(p, &v);
            },
            "the config has 3",
        ),
        (
            "fewer iterations than its curve, no digest",
            |p| {
                let mut v = read_json(p);
                v.as_object_mut().unwrap().remove("digest");
                v["iterations_done"] = 1.into();
                write_json(p, &v);
            },
            "holds 2 curve points",
        ),
        (
            "a shorter curve than its records, no digest",
            |p| {
                let mut v = read_json(p);
                v.as_object_mut().unwrap().remove("digest");
                v["iterations_done"] = 1.into();
                v["curve"].as_array_mut().unwrap().pop();
                write_json(p, &v);
            },
            "last report differs",
        ),
        (
            "an edited agent",
            |p| {
                let mut v = read_json(p);
                assert!(edit_first_number(&mut v["agent"]));
                write_json(p, &v);
            },
            "digest",
        ),
        (
            "truncated",
            |p| {
                let text = common::read(p);
                std::fs::write(p, &text[..text.len() / 3]).unwrap();
            },
            "malformed JSON",
        ),
        (
            "of format 1 (which had no digest)",
            |p| {
                let mut v = read_json(p);
                v.as_object_mut().unwrap().remove("digest");
                v["format"] = 1.into();
                write_json(p, &v);
            },
            "format 1, older than this stps reads (format 2)",
        ),
        (
            "with an edited format",
            |p| {
                let mut v = read_json(p);
                v["format"] = 1.into();
                write_json(p, &v);
            },
            "digest",
        ),
        (
            "with a format that is not a number",
            |p| {
                let mut v = read_json(p);
                v["format"] = "2".into();
                write_json(p, &v);
            },
            "not a format number",
        ),
    ];
    // And a record that disagrees with the checkpoint.
    let record_case = |p: &Path| {
        let record = p.with_file_name("iter-00001.json");
        let mut v = read_json(&record);
        v["point"]["episodes"] = 999.into();
        write_json(&record, &v);
    };
    for (k, (name, edit, why)) in cases
        .iter()
        .map(|(n, e, w)| (*n, e as &dyn Fn(&Path), *w))
        .chain([(
            "a record that disagrees",
            &record_case as &dyn Fn(&Path),
            "differs from the record",
        )])
        .enumerate()
    {
        let case = dir.join(format!("case-{k}"));
        copy_dir(&killed, &case);
        edit(&case.join("runs").join(run).join("checkpoint.json"));
        let o = succeeds(stps_run(&cfg, &case).args(["--threads", "1"]));
        let err = stderr_of(&o);
        assert!(
            err.contains(&format!(
                "{}: its checkpoint cannot be resumed",
                run.replace("-seed", " seed ")
            )) && err.contains(why)
                && err.contains("the run starts again"),
            "{name}: {err}"
        );
        assert_same_outputs(&reference, &case, &[]);
    }
}

#[test]
fn a_complete_folder_is_verified_and_only_what_is_missing_is_made_again() {
    let dir = temp_dir("complete");
    let cfg = tiny_config(&dir);
    let reference = dir.join("reference");
    clean_run(&cfg, &reference);
    let truncate = |p: &Path| {
        let text = std::fs::read(p).unwrap();
        std::fs::write(p, &text[..text.len() / 2]).unwrap();
    };
    type Damage<'a> = (&'a str, Box<dyn Fn(&Path) + 'a>, &'a str, Option<usize>);
    let cases: Vec<Damage> = vec![
        (
            "a deleted result",
            Box::new(|d| std::fs::remove_file(d.join("runs/gpstps-seed1/result.json")).unwrap()),
            "gpstps seed 1 has no result: it runs again",
            Some(1),
        ),
        (
            "a truncated result",
            Box::new(|d| truncate(&d.join("runs/gpps-d2-seed0/result.json"))),
            "result.json: malformed JSON",
            Some(2),
        ),
        (
            "an edited result",
            Box::new(|d| {
                let p = d.join("runs/gpstps-seed0/result.json");
                let mut v = read_json(&p);
                assert!(edit_first_number(&mut v["result"]["eval_greedy"]));
                write_json(&p, &v);
            }),
            "do not match its digest",
            Some(0),
        ),
        (
            "a deleted eval.csv",
            Box::new(|d| std::fs::remove_file(d.join("eval.csv")).unwrap()),
            "eval.csv is missing",
            None,
        ),
        (
            "a truncated curves.csv",
            Box::new(|d| truncate(&d.join("curves.csv"))),
            "curves.csv differs from the runs' results",
            None,
        ),
        (
            "an edited saved agent",
            Box::new(|d| {
                let p = d.join("policies/gpstps-seed1.json");
                let mut v = read_json(&p);
                assert!(edit_first_number(&mut v));
                write_json(&p, &v);
            }),
            "gpstps-seed1.json differs",
            None,
        ),
        (
            "a garbled manifest",
            Box::new(|d| std::fs::write(d.join("manifest.json"), "{\"format\": 2, [").unwrap()),
            "manifest.json: malformed JSON",
            None,
        ),
        (
            "a manifest with an edited run",
            Box::new(|d| {
                let p = d.join("manifest.json");
                let mut v = read_json(&p);
                v["runs"][3]["seed"] = 7.into();
                write_json(&p, &v);
            }),
            "its manifest does not match its config and runs",
            None,
        ),
    ];
    for (k, (name, damage, why, rerun)) in cases.iter().enumerate() {
        let case = dir.join(format!("case-{k}"));
        copy_dir(&reference, &case);
        damage(&case);
        let before = result_times(&case);
        let o = succeeds(stps_run(&cfg, &case).args(["--threads", "1"]));
        let err = stderr_of(&o);
        assert!(err.contains(why), "{name}: {err}");
        assert_same_outputs(&reference, &case, &[]);
        assert_eq!(manifest_facts(&case), manifest_facts(&reference), "{name}");
        // Only the damaged run ran again.
        let after = result_times(&case);
        for (i, (b, a)) in before.iter().zip(&after).enumerate() {
            if Some(i) != *rerun {
                assert_eq!(b, a, "{name}: {} was written again", RUNS[i]);
            }
        }
        // The folder is whole again: complete, and it reports.
        let o = succeeds(&mut stps_run(&cfg, &case));
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("complete, nothing to do"),
            "{name}"
        );
        succeeds(stps().arg("report").arg(&case));
    }
}

#[test]
fn a_result_of_another_format_is_refused_by_its_number_and_kept() {
    let dir = temp_dir("format");
    let cfg = tiny_config(&dir);
    let out = dir.join("out");
    clean_run(&cfg, &out);
    let result = out.join("runs/gpstps-seed0/result.json");
    let original = read_json(&result);
    // A newer stps's, and an older one's (format 1 had no digest).
    for (format, why) in [
        (
            3,
            "result.json: format 3 is newer than this stps reads (format 2)",
        ),
        (
            1,
            "result.json: format 1, older than this stps reads (format 2); use the stps",
        ),
    ] {
        let mut v = original.clone();
        v["format"] = format.into();
        if format == 1 {
            v.as_object_mut().unwrap().remove("digest");
        }
        write_json(&result, &v);
        let text = common::read(&result);
        let err = fails(&mut stps_run(&cfg, &out));
        assert!(err.contains(why), "{err}");
        assert!(err.contains("delete the file") || format == 3, "{err}");
        assert_eq!(
            common::read(&result),
            text,
            "the format-{format} file was replaced"
        );
    }
}

#[test]
fn a_refused_run_leaves_nothing_behind() {
    let dir = temp_dir("refused");
    let cfg = tiny_config(&dir);
    let out = dir.join("out");
    for args in [
        &["--method", "nosuch"][..],
        &["--threads", "0"],
        &["--shard", "1/2", "--method", "nosuch"],
    ] {
        let err = fails(stps_run(&cfg, &out).args(args));
        assert!(err.contains("nosuch") || err.contains("--threads"), "{err}");
        assert!(!out.exists(), "{args:?} left {:?}", all_files(&out));
    }
    // The next valid run is not refused, and a refused run into a finished folder changes
    // nothing in it.
    clean_run(&cfg, &out);
    let files: Vec<(PathBuf, Vec<u8>)> = all_files(&out)
        .into_iter()
        .map(|p| {
            let bytes = std::fs::read(out.join(&p)).unwrap();
            (p, bytes)
        })
        .collect();
    fails(stps_run(&cfg, &out).args(["--method", "nosuch"]));
    fails(stps_run(&cfg, &out).args(["--threads", "0"]));
    for (p, bytes) in &files {
        assert!(
            std::fs::read(out.join(p)).unwrap() == *bytes,
            "{p:?} changed"
        );
    }
    assert_eq!(all_files(&out).len(), files.len());
}

/// Start `stps run` into `out` with `extra` arguments, paused at its second batch.
fn paused(cfg: &Path, out: &Path, extra: &[&str]) -> std::process::Child {
    stps()
        .arg("run")
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .args(["--quiet", "--threads", "1"])
        .args(extra)
        .env("GPSTPS_PAUSE_AT", "iteration:2")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Wait until `out` holds a checkpoint (the paused run holds the folder's locks by then).
fn wait_for_checkpoint(out: &Path) {
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while !all_files(out)
        .iter()
        .any(|p| p.ends_with("checkpoint.json"))
    {
        assert!(
            std::time::Instant::now() < deadline,
            "no checkpoint written"
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
}

#[test]
fn shards_in_one_folder_are_of_one_split_and_exclude_an_unsharded_run() {
    let dir = temp_dir("split");
    let cfg = tiny_config(&dir);
    let reference = dir.join("reference");
    clean_run(&cfg, &reference);

    // A shard of another split is refused, and says which split the folder holds.
    let shared = dir.join("shared");
    succeeds(stps_run(&cfg, &shared).args(["--shard", "1/2"]));
    let err = fails(stps_run(&cfg, &shared).args(["--shard", "1/3"]));
    assert!(
        err.contains("holds shards of 2 (not of 3)") && err.contains("--shard I/2"),
        "{err}"
    );
    assert!(!shared.join("shards/1-of-3.json").exists());
    // Shards of two splits in separate folders: merge says what to do.
    let other = dir.join("other");
    succeeds(stps_run(&cfg, &other).args(["--shard", "1/3"]));
    let err = fails(
        stps()
            .arg("merge")
            .arg(dir.join("mixed"))
            .arg(&shared)
            .arg(&other),
    );
    assert!(
        err.contains("shards of different splits") && err.contains("merge the shards of one split"),
        "{err}"
    );
    succeeds(stps_run(&cfg, &shared).args(["--shard", "2/2"]));
    succeeds(stps().arg("merge").arg(&shared).arg(&shared));
    assert_same_outputs(&reference, &shared, &[]);
    // More shards than runs are refused before anything is written (no shard would hold
    // nothing, and nothing grows with their number).
    let many = dir.join("many");
    let err = fails(stps_run(&cfg, &many).args(["--shard", "1/1000000000000"]));
    assert!(err.contains("1000000000000 shards for 4 runs"), "{err}");
    assert!(!many.exists(), "{:?}", all_files(&many));

    // While an unsharded run holds a folder, a shard is refused, and the other way round.
    let busy = dir.join("busy");
    let mut whole = paused(&cfg, &busy, &[]);
    wait_for_checkpoint(&busy);
    let err = fails(stps_run(&cfg, &busy).args(["--shard", "1/2"]));
    assert!(err.contains("another stps is running every run"), "{err}");
    let _ = whole.kill();
    whole.wait().unwrap();
    let busy = dir.join("busy-shard");
    let shard = paused(&cfg, &busy, &["--shard", "1/2"]);
    wait_for_checkpoint(&busy);
    let err = fails(&mut stps_run(&cfg, &busy));
    assert!(err.contains("another stps is running"), "{err}");
    // A shard with --restart discards the other shards' runs too: not while one runs.
    let err = fails(stps_run(&cfg, &busy).args(["--shard", "2/2", "--restart"]));
    assert!(err.contains("another stps is running in"), "{err}");
    kill_when_paused(shard);

    // A run with --restart keeps the folder's lock while it discards the runs and runs.
    let restarted = dir.join("restarted");
    clean_run(&cfg, &restarted);
    let again = paused(&cfg, &restarted, &["--restart"]);
    wait_for_checkpoint(&restarted);
    let err = fails(&mut stps_run(&cfg, &restarted));
    assert!(err.contains("another stps is running"), "{err}");
    kill_when_paused(again);
}

#[test]
fn merge_says_what_to_do() {
    let dir = temp_dir("merge");
    let cfg = tiny_config(&dir);
    let err = fails(
        stps()
            .arg("merge")
            .arg(dir.join("out"))
            .arg(dir.join("nosuch")),
    );
    assert!(err.contains("nosuch: no such folder"), "{err}");

    let shards = dir.join("shards");
    for i in 1..=2 {
        succeeds(stps_run(&cfg, &shards).args(["--shard", &format!("{i}/2")]));
    }
    // Into a folder of another config: no --restart (merge has none).
    let foreign = dir.join("foreign");
    let other = dir.join("other.toml");
    std::fs::write(
        &other,
        common::read(&cfg).replace("epsilon = 0.8", "epsilon = 0.7"),
    )
    .unwrap();
    succeeds(stps_run(&other, &foreign).args(["--method", "gpps-d2"]));
    let err = fails(stps().arg("merge").arg(&foreign).arg(&shards));
    assert!(
        err.contains("holds runs of a different config")
            && err.contains("merge into another folder")
            && !err.contains("--restart"),
        "{err}"
    );
    // A damaged run of a shard: named, with the command that runs it again.
    let result = shards.join("runs/gpstps-seed0/result.json");
    let text = common::read(&result);
    std::fs::write(&result, &text[..10]).unwrap();
    let err = fails(stps().arg("merge").arg(dir.join("merged")).arg(&shards));
    assert!(
        err.contains("gpstps-seed0/result.json: malformed JSON") && err.contains("stps run"),
        "{err}"
    );
}

/// The path a `GPSTPS_FAIL_AT` write failure names on stderr, if one failed.
fn failed_write(stderr: &str) -> Option<String> {
    stderr
        .lines()
        .find_map(|l| l.strip_prefix("gpstps: failing write "))
        .and_then(|l| l.split_once(": "))
        .map(|(_, path)| path.to_string())
}

#[test]
fn a_full_disk_names_the_first_failed_write_and_the_manifest_says_so() {
    let dir = temp_dir("disk");
    let cfg = tiny_config(&dir);
    let reference = dir.join("reference");
    clean_run(&cfg, &reference);
    let mut n = 1;
    loop {
        // Every write from the n-th on fails, as on a full disk.
        let out = dir.join(format!("full-{n}"));
        let o = stps_run(&cfg, &out)
            .args(["--threads", "1"])
            .env("GPSTPS_FAIL_AT", format!("write:{n}"))
            .output()
            .unwrap();
        let err = stderr_of(&o);
        let Some(path) = failed_write(&err) else {
            assert!(o.status.success(), "write {n}: {err}");
            break;
        };
        assert_eq!(o.status.code(), Some(1), "write {n}: {err}");
        let error = err.lines().find(|l| l.starts_with("error: ")).unwrap_or("");
        assert!(
            error.starts_with(&format!("error: {path}: ")),
            "write {n} failed on {path}, but: {err}"
        );
        if n % 3 == 1 {
            once(&cfg, &reference, &dir.join(format!("once-{n}")), n);
        }
        n += 1;
        assert!(n < 200, "more writes than expected");
    }
    assert!(n > 20, "only {n} writes");
}

/// Only the n-th write fails (then space is freed): the error is recorded in the manifest as
/// the invocation's outcome, and the folder `out` resumes to the clean run's (`reference`).
fn once(cfg: &Path, reference: &Path, out: &Path, n: usize) {
    let o = stps_run(cfg, out)
        .args(["--threads", "1"])
        .env("GPSTPS_FAIL_AT", format!("write:{n}:1"))
        .output()
        .unwrap();
    let err = stderr_of(&o);
    assert_eq!(o.status.code(), Some(1), "write {n}: {err}");
    let path = failed_write(&err).unwrap_or_default();
    if out.join("manifest.json").exists() {
        let m = read_json(&out.join("manifest.json"));
        let outcome = m["invocations"][0]["outcome"].as_str().unwrap().to_string();
        assert!(
            outcome.starts_with("error: ") && outcome.contains(&path),
            "write {n} ({path}): outcome {outcome}"
        );
    }
    succeeds(&mut stps_run(cfg, out));
    assert_same_outputs(reference, out, &[]);
}
