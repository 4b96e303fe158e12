//! Random damage to results folders, then what a user does next: resume, report, plot,
//! merge. Whatever is truncated, deleted, garbled or has a number edited (checkpoints,
//! results, iteration records, manifests, configs, CSV files, saved agents), `stps` never
//! panics, never exits 0 with a folder that differs from a clean run's, and never loses
//! a finished run's files.
//!
//! The folders are of the tiny config of `folders` (4 runs of 3 iterations): a complete
//! one, one killed mid-run (finished runs, a checkpoint, a run not started), and one shared
//! by two finished shards. The cases are fixed (a seeded generator) and take a few seconds
//! in all.
//!
//! A finished run's iteration records are a log that only the diagnosis reads (its result
//! holds its curve): damage to them is not repaired, so they are left out of the comparison
//! for the runs whose records were damaged, and so are the findings at the end of
//! `summary.md`, which come from them.

mod common;
mod folders;

use common::{stps, stps_run};
use folders::{
    all_files, assert_same_outputs, clean_run, copy_dir, killed_run, manifest_facts, tiny_config,
};
use proptest::prelude::*;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;

/// The folders every case starts from, made once.
struct Snapshots {
    dir: PathBuf,
    cfg: PathBuf,
    reference: PathBuf,
    /// 0: complete, 1: killed mid-run, 2: two finished shards in one folder.
    folders: [PathBuf; 3],
}

fn snapshots() -> &'static Snapshots {
    static SNAPSHOTS: OnceLock<Snapshots> = OnceLock::new();
    SNAPSHOTS.get_or_init(|| {
        let dir = common::temp_dir_in("mutations", "snapshots");
        let cfg = tiny_config(&dir);
        let reference = dir.join("reference");
        clean_run(&cfg, &reference);
        let complete = dir.join("complete");
        copy_dir(&reference, &complete);
        // 12 batches in all: killed at the 8th, two runs are done, one has checkpoints.
        let killed = dir.join("killed");
        killed_run(&cfg, &killed, "iteration:8");
        assert!(
            all_files(&killed)
                .iter()
                .any(|p| p.ends_with("checkpoint.json")),
            "the killed folder has no checkpoint"
        );
        let shards = dir.join("shards");
        for i in 1..=2 {
            common::succeeds(stps_run(&cfg, &shards).args(["--shard", &format!("{i}/2")]));
        }
        Snapshots {
            dir,
            cfg,
            reference,
            folders: [complete, killed, shards],
        }
    })
}

/// Kinds of file, so that each is damaged often whatever its count.
fn category(p: &Path) -> usize {
    let s = p.to_string_lossy();
    if s.ends_with("checkpoint.json") {
        0
    } else if s.ends_with("result.json") {
        1
    } else if s.contains("iter-") {
        2
    } else if s.ends_with("manifest.json") || s.starts_with("shards/") {
        3
    } else if s.ends_with("config.toml") {
        4
    } else if s.ends_with(".csv") {
        5
    } else if s.starts_with("policies/") || s.ends_with("summary.json") {
        6
    } else {
        7
    }
}

/// One piece of damage: which kind of file, which file of that kind, what is done to it
/// and where.
#[derive(Debug, Clone)]
struct Damage {
    kind_of_file: usize,
    file: usize,
    what: u8,
    at: u64,
    value: u64,
}

fn damage() -> impl Strategy<Value = Damage> {
    (
        0..8usize,
        any::<usize>(),
        any::<u8>(),
        any::<u64>(),
        any::<u64>(),
    )
        .prop_map(|(kind_of_file, file, what, at, value)| Damage {
            kind_of_file,
            file,
            what,
            at,
            value,
        })
}

/// Do `d` to a file of `dir`; returns the file's path relative to `dir`.
fn apply(dir: &Path, d: &Damage) -> Option<PathBuf> {
    let files = all_files(dir);
    if files.is_empty() {
        return None;
    }
    let of_kind: Vec<&PathBuf> = files
        .iter()
        .filter(|p| category(p) == d.kind_of_file)
        .collect();
    let rel = if of_kind.is_empty() {
        files[d.file % files.len()].clone()
    } else {
        of_kind[d.file % of_kind.len()].clone()
    };
    let path = dir.join(&rel);
    let mut bytes = std::fs::read(&path).ok()?;
    match d.what % 4 {
        0 => bytes.truncate((d.at % (bytes.len() as u64 + 1)) as usize),
        1 => {
            std::fs::remove_file(&path).unwrap();
            return Some(rel);
        }
        2 => {
            const JUNK: &[u8] = b"{[\"0x\xff,:}]\n 9e999";
            if !bytes.is_empty() {
                for i in 0..1 + d.value % 4 {
                    let at = ((d.at + i * 7919) % bytes.len() as u64) as usize;
                    bytes[at] = JUNK[((d.value >> (8 * i)) % JUNK.len() as u64) as usize];
                }
            }
        }
        _ => {
            // A run of digits, replaced by another number.
            let runs: Vec<(usize, usize)> = digit_runs(&bytes);
            if let Some(&(start, end)) = runs.get((d.at % runs.len().max(1) as u64) as usize) {
                let old = String::from_utf8_lossy(&bytes[start..end]).into_owned();
                let old_n: u64 = old.parse().unwrap_or(0);
                let choices = [
                    0,
                    1,
                    2,
                    3,
                    7,
                    40,
                    old_n.saturating_add(1),
                    old_n.saturating_sub(1),
                    999_999_999_999,
                    u64::MAX,
                ];
                let mut new = choices[(d.value % choices.len() as u64) as usize].to_string();
                if new == old {
                    new.push('1');
                }
                bytes.splice(start..end, new.into_bytes());
            }
        }
    }
    std::fs::write(&path, bytes).unwrap();
    Some(rel)
}

fn digit_runs(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut runs = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i].is_ascii_digit() {
            let start = i;
            while i < bytes.len() && bytes[i].is_ascii_digit() {
                i += 1;
            }
            runs.push((start, i));
        } else {
            i += 1;
        }
    }
    runs
}

/// Run `cmd`; it must end with 0 or 1, without a panic.
fn no_panic(cmd: &mut Command, case: &str) -> Output {
    let o = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        matches!(o.status.code(), Some(0 | 1)) && !err.contains("panicked"),
        "{case}: {cmd:?} ended with {:?}: {err}",
        o.status
    );
    o
}

/// The files of each finished run of `dir` (its folder holds a `result.json`).
fn finished_run_files(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let finished: Vec<PathBuf> = all_files(dir)
        .into_iter()
        .filter(|p| p.ends_with("result.json"))
        .filter_map(|p| p.parent().map(Path::to_path_buf))
        .collect();
    all_files(dir)
        .into_iter()
        .filter(|p| finished.iter().any(|f| p.starts_with(f)))
        .map(|p| {
            let bytes = std::fs::read(dir.join(&p)).unwrap();
            (p, bytes)
        })
        .collect()
}

/// The run folder (`gpstps-seed0`) of a file under `runs/`.
fn run_of(rel: &Path) -> Option<String> {
    rel.starts_with("runs")
        .then(|| rel.components().nth(1))
        .flatten()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
}

fn case_dir() -> PathBuf {
    static NEXT: AtomicUsize = AtomicUsize::new(0);
    let k = NEXT.fetch_add(1, Ordering::SeqCst);
    let dir = snapshots().dir.join(format!("case-{k}"));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn check_case(snapshot: usize, damages: &[Damage], action: u8) {
    let s = snapshots();
    let from = &s.folders[snapshot];
    let dir = case_dir();
    copy_dir(from, &dir);
    let finished = finished_run_files(from);
    let mut damaged = Vec::new();
    for d in damages {
        damaged.extend(apply(&dir, d));
    }
    let case = format!("{} damaged at {damaged:?} ({damages:?})", dir.display());
    // The records of finished runs are a log (see the module docs).
    let except: Vec<String> = damaged
        .iter()
        .filter(|p| p.to_string_lossy().contains("iter-"))
        .filter(|p| finished.contains_key(*p))
        .filter_map(|p| run_of(p))
        .collect();
    let run = |dir: &Path| {
        let mut cmd = stps_run(&s.cfg, dir);
        cmd.args(["--threads", "1"]);
        cmd
    };
    let whole = |dir: &Path, what: &str| {
        assert_same_outputs(&s.reference, dir, &except);
        assert_eq!(
            manifest_facts(dir),
            manifest_facts(&s.reference),
            "{case}: {what}: the manifest"
        );
        // Whole again: complete, and it reports.
        let o = no_panic(&mut run(dir), &case);
        assert!(
            o.status.success() && String::from_utf8_lossy(&o.stdout).contains("complete"),
            "{case}: {what}, then run again: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let o = no_panic(stps().arg("report").arg(dir), &case);
        assert!(o.status.success(), "{case}: {what}, then report");
    };
    match snapshot {
        0 | 1 => {
            let read = if action.is_multiple_of(2) {
                "report"
            } else {
                "plot"
            };
            no_panic(stps().arg(read).arg(&dir), &case);
            if no_panic(&mut run(&dir), &case).status.success() {
                whole(&dir, "resumed");
            }
        }
        _ => {
            let out = if action.is_multiple_of(2) {
                dir.clone()
            } else {
                dir.with_extension("merged")
            };
            let merge = |out: &Path| {
                let mut cmd = stps();
                cmd.arg("merge").arg(out).arg(&dir);
                cmd
            };
            let mut merged = no_panic(&mut merge(&out), &case).status.success();
            if !merged {
                // What merge asks for: run the shards again, then merge.
                let mut resumed = true;
                for i in 1..=2 {
                    let o = no_panic(run(&dir).args(["--shard", &format!("{i}/2")]), &case);
                    resumed &= o.status.success();
                }
                if resumed {
                    merged = no_panic(&mut merge(&out), &case).status.success();
                }
            }
            if merged {
                if out == dir {
                    whole(&out, "merged");
                } else {
                    // A merge into another folder copies the results of the runs, not
                    // their records.
                    let all: Vec<String> = folders::RUNS.iter().map(|r| r.to_string()).collect();
                    assert_same_outputs(&s.reference, &out, &all);
                    assert_eq!(manifest_facts(&out), manifest_facts(&s.reference), "{case}");
                }
            }
        }
    }
    for (p, bytes) in &finished {
        if damaged.contains(p) {
            continue;
        }
        let now = std::fs::read(dir.join(p)).ok();
        assert!(
            now.as_ref() == Some(bytes),
            "{case}: the finished run's file {} was lost or changed",
            p.display()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(dir.with_extension("merged"));
}

proptest! {
    // A fixed seed: CI sees the same cases every run (a new seed is a code change), and no
    // failure file is written into the source tree. Each case runs stps two to five times.
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x666f_6c64_6572),
        failure_persistence: None,
        max_shrink_iters: 16,
        ..ProptestConfig::default()
    })]

    #[test]
    fn damaged_folders_are_refused_or_made_whole(
        snapshot in 0..3usize,
        damages in proptest::collection::vec(damage(), 1..4),
        action in any::<u8>(),
    ) {
        check_case(snapshot, &damages, action);
    }
}
