//! `stps slurm`: a sweep on a Slurm cluster as a job array of shards and a dependent job
//! that merges them. Each array task is one `stps run --shard I/N` into its own folder;
//! a task that is preempted and requeued resumes from its checkpoints.

use anyhow::{bail, Context, Result};
use gpstps_core::config::ExperimentConfig;
use gpstps_core::store::write_atomic;
use std::path::{Path, PathBuf};
use std::process::Command;

/// What `stps slurm` is asked to write (and submit).
pub struct SlurmRequest<'a> {
    /// The config as run (`--seeds` applied, its name set).
    pub cfg: &'a ExperimentConfig,
    /// The results folder the merge job writes.
    pub out: PathBuf,
    /// Number of shards (array tasks).
    pub shards: usize,
    /// `--method` of every shard.
    pub methods: Vec<String>,
    /// Threads per shard (also its `--cpus-per-task`); `None`: 1.
    pub threads: Option<usize>,
    /// Extra `#SBATCH` lines for both jobs, e.g. `--partition=long`.
    pub sbatch_args: Vec<String>,
    /// The `stps` program the jobs run.
    pub stps: PathBuf,
    /// `--yes` for every shard (runs longer than the time limit go ahead).
    pub yes: bool,
}

/// The files `stps slurm` writes.
#[derive(Debug)]
pub struct SlurmScripts {
    /// `OUT/slurm/`.
    pub dir: PathBuf,
    /// The job-array script.
    pub run: PathBuf,
    /// The merge script.
    pub merge: PathBuf,
}

/// `s` quoted for a POSIX shell, as one word that expands to nothing else.
pub fn shell_quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

fn absolute(p: &Path) -> Result<PathBuf> {
    if p.is_absolute() {
        Ok(p.to_path_buf())
    } else {
        Ok(std::env::current_dir()
            .context("the current folder")?
            .join(p))
    }
}

/// The folder of shard `i` (1-based) under the results folder `out`.
pub fn shard_dir(out: &Path, i: usize) -> PathBuf {
    out.join("slurm").join(format!("shard-{i}"))
}

/// Why `arg` cannot be an extra `#SBATCH` line: it must be one long option, `--name` or
/// `--name=value`, with a name of lowercase letters, digits and `-` and a value without
/// spaces or control characters. A newline would end the comment line that sbatch reads
/// and start a shell line of the script.
pub fn check_sbatch_arg(arg: &str) -> Result<()> {
    let shown = arg.escape_debug();
    let (name, value) = match arg.strip_prefix("--") {
        Some(rest) => match rest.split_once('=') {
            Some((name, value)) => (name, Some(value)),
            None => (rest, None),
        },
        None => bail!(
            "--sbatch-arg `{shown}`: not an sbatch option; give one long option, `--name` or \
             `--name=value` (e.g. `--sbatch-arg=--partition=long`)"
        ),
    };
    let good_name = name.starts_with(|c: char| c.is_ascii_lowercase())
        && name
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-');
    if !good_name {
        bail!(
            "--sbatch-arg `{shown}`: `{}` is not an sbatch option name (lowercase letters, \
             digits and `-`); give one option, `--name` or `--name=value`",
            name.escape_debug()
        );
    }
    if let Some(value) = value {
        if value.is_empty() {
            bail!("--sbatch-arg `{shown}`: the value after `=` is empty");
        }
        if value.chars().any(|c| c.is_control() || c.is_whitespace()) {
            bail!(
                "--sbatch-arg `{shown}`: the value holds a space or a control character (a \
                 newline would start a shell line in the scripts); give one option per \
                 --sbatch-arg"
            );
        }
    }
    Ok(())
}

/// A path the scripts name on an `#SBATCH` line, where no quoting keeps a newline (or
/// any control character) from ending the line.
fn check_script_path(what: &str, path: &Path) -> Result<()> {
    let text = path.display().to_string();
    if text.chars().any(char::is_control) {
        bail!(
            "{what} `{}` holds a control character (a newline, a tab, ...), which a Slurm \
             script cannot hold on its #SBATCH lines",
            text.escape_debug()
        );
    }
    Ok(())
}

/// A Slurm job name from the experiment's name: letters, digits, `-`, `_` and `.`; every
/// other character is written `-`.
fn job_name(name: &str) -> String {
    let name: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                c
            } else {
                '-'
            }
        })
        .collect();
    format!("stps-{name}")
}

/// Checks what a script is made of (shards, threads, every `#SBATCH` argument, the output
/// folder and the stps program, so that nothing but the generated lines reaches the scripts'
/// shell) and makes `OUT/slurm/logs`; gives the absolute `OUT` and `OUT/slurm`.
fn prepare_script_folder(
    shards: usize,
    threads: Option<usize>,
    sbatch_args: &[String],
    out: &Path,
    stps: &Path,
) -> Result<(PathBuf, PathBuf)> {
    if shards == 0 {
        bail!("--shards must be at least 1");
    }
    if threads == Some(0) {
        bail!("--threads must be at least 1");
    }
    for arg in sbatch_args {
        check_sbatch_arg(arg)?;
    }
    let out = absolute(out)?;
    check_script_path("--out", &out)?;
    check_script_path("the stps program", stps)?;
    let dir = out.join("slurm");
    std::fs::create_dir_all(dir.join("logs"))
        .with_context(|| format!("creating {}", dir.join("logs").display()))?;
    Ok((out, dir))
}

/// Write `OUT/slurm/config.toml`, `run.sbatch` (the array) and `merge.sbatch`. Every
/// `#SBATCH` argument and path is checked first: nothing but the generated lines reaches
/// the scripts' shell.
pub fn write_scripts(req: &SlurmRequest) -> Result<SlurmScripts> {
    let (out, dir) = prepare_script_folder(
        req.shards,
        req.threads,
        &req.sbatch_args,
        &req.out,
        &req.stps,
    )?;
    let config = dir.join("config.toml");
    write_atomic(&config, req.cfg.to_toml()?.as_bytes())?;
    let stps = shell_quote(&req.stps.display().to_string());
    let name = req.cfg.name.clone().unwrap_or_else(|| "experiment".into());
    let job = job_name(&name);
    let threads = req.threads.unwrap_or(1);
    let extra: String = req
        .sbatch_args
        .iter()
        .map(|a| format!("#SBATCH {a}\n"))
        .collect();
    let methods: String = req
        .methods
        .iter()
        .map(|m| format!(" --method {}", shell_quote(m)))
        .collect();
    let n = req.shards;
    let logs = shell_quote(&dir.join("logs").display().to_string());
    let run = array_script(
        &ScriptHeader {
            what: &format!("shard ${{SLURM_ARRAY_TASK_ID}} of {n} of the sweep"),
            job: &job,
            threads,
            logs: &logs,
            extra: &extra,
        },
        n,
        &format!(
            "{stps} run {config}{methods} --shard \"$i/{n}\" --out {shards}/shard-\"$i\" --threads {threads}{yes} --quiet",
            yes = if req.yes { " --yes" } else { "" },
            config = shell_quote(&config.display().to_string()),
            shards = shell_quote(&dir.display().to_string()),
        ),
    );
    let shard_dirs: Vec<String> = (1..=n)
        .map(|i| shell_quote(&shard_dir(&out, i).display().to_string()))
        .collect();
    let merge = merge_script(
        &ScriptHeader {
            what: &format!("merges the {n} shards into the results folder"),
            job: &job,
            threads: 1,
            logs: &logs,
            extra: &extra,
        },
        &format!(
            "{stps} merge {out} {shards}",
            out = shell_quote(&out.display().to_string()),
            shards = shard_dirs.join(" "),
        ),
    );
    write_script_pair(dir, &run, &merge)
}

/// What `stps slurm SWEEP.toml` is asked to write (and submit).
pub struct SweepSlurmRequest<'a> {
    /// The sweep file.
    pub sweep: &'a Path,
    /// The base config it names.
    pub config: &'a Path,
    /// The sweep folder the jobs write (`--out`).
    pub out: PathBuf,
    /// Number of shards (array tasks); each runs its slice of every point.
    pub shards: usize,
    /// Threads per shard (also its `--cpus-per-task`); `None`: 1.
    pub threads: Option<usize>,
    /// Extra `#SBATCH` lines for both jobs.
    pub sbatch_args: Vec<String>,
    /// The `stps` program the jobs run.
    pub stps: PathBuf,
    /// `--yes` for every job.
    pub yes: bool,
    /// A name for the jobs.
    pub name: String,
}

/// Write the scripts of a sweep: `OUT/slurm/base/<its file name>` (the base config as it is
/// now) and
/// `OUT/slurm/sweep.toml` (the sweep file naming it), so that the jobs run what was
/// checked whatever happens to the files later; `run.sbatch`, an array of `stps sweep
/// --shard I/N` into the sweep folder itself (every shard writes its own runs and manifest
/// in each point's folder); and `merge.sbatch`, the unsharded `stps sweep` that loads the
/// shards' runs, writes every point's results files and the table.
pub fn write_sweep_scripts(req: &SweepSlurmRequest) -> Result<SlurmScripts> {
    let (out, dir) = prepare_script_folder(
        req.shards,
        req.threads,
        &req.sbatch_args,
        &req.out,
        &req.stps,
    )?;
    let base =
        std::fs::read(req.config).with_context(|| format!("reading {}", req.config.display()))?;
    // Under its own file name, which names the points' experiment when the config names
    // none (as in the unsharded sweep), in a folder of its own so that it meets no script.
    let base_name = req
        .config
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "base.toml".into());
    std::fs::create_dir_all(dir.join("base"))
        .with_context(|| format!("creating {}", dir.join("base").display()))?;
    write_atomic(&dir.join("base").join(&base_name), &base)?;
    let text = std::fs::read_to_string(req.sweep)
        .with_context(|| format!("reading {}", req.sweep.display()))?;
    let mut sweep: toml::Table = text
        .parse()
        .with_context(|| format!("parsing {}", req.sweep.display()))?;
    sweep.insert(
        "config".into(),
        toml::Value::String(format!("base/{base_name}")),
    );
    let sweep_path = dir.join("sweep.toml");
    write_atomic(
        &sweep_path,
        toml::to_string(&sweep)
            .context("writing the sweep file")?
            .as_bytes(),
    )?;
    let stps = shell_quote(&req.stps.display().to_string());
    let job = job_name(&req.name);
    let threads = req.threads.unwrap_or(1);
    let extra: String = req
        .sbatch_args
        .iter()
        .map(|a| format!("#SBATCH {a}\n"))
        .collect();
    let n = req.shards;
    let logs = shell_quote(&dir.join("logs").display().to_string());
    let yes = if req.yes { " --yes" } else { "" };
    let sweep_arg = shell_quote(&sweep_path.display().to_string());
    let out_arg = shell_quote(&out.display().to_string());
    let run_what = format!("shard ${{SLURM_ARRAY_TASK_ID}} of {n} of every point of the sweep");
    let merge_what =
        format!("every point's results files from the {n} shards' runs, and the table");
    let header = ScriptHeader {
        what: &run_what,
        job: &job,
        threads,
        logs: &logs,
        extra: &extra,
    };
    let run = array_script(
        &header,
        n,
        &format!(
            "{stps} sweep {sweep_arg} --shard \"$i/{n}\" --out {out_arg} --threads {threads}{yes} --quiet"
        ),
    );
    let merge = merge_script(
        &ScriptHeader {
            what: &merge_what,
            ..header
        },
        &format!("{stps} sweep {sweep_arg} --out {out_arg} --threads {threads}{yes} --quiet"),
    );
    write_script_pair(dir, &run, &merge)
}

/// What the head of a generated script says and asks of Slurm.
#[derive(Clone, Copy)]
struct ScriptHeader<'a> {
    /// The comment after "Generated by `stps slurm`: ".
    what: &'a str,
    /// The array's job name (the merge job's is this with `-merge`).
    job: &'a str,
    /// CPUs per task.
    threads: usize,
    /// The logs folder, shell-quoted.
    logs: &'a str,
    /// The user's `#SBATCH` lines.
    extra: &'a str,
}

/// A job array of `n` requeueable tasks, each running `exec COMMAND` with `$i` its index.
fn array_script(h: &ScriptHeader, n: usize, command: &str) -> String {
    let ScriptHeader {
        what,
        job,
        threads,
        logs,
        extra,
    } = h;
    format!(
        "#!/bin/bash\n\
         # Generated by `stps slurm`: {what}.\n\
         # A task that is preempted and requeued resumes from its checkpoints.\n\
         #SBATCH --job-name={job}\n\
         #SBATCH --array=1-{n}\n\
         #SBATCH --cpus-per-task={threads}\n\
         #SBATCH --requeue\n\
         #SBATCH --open-mode=append\n\
         #SBATCH --output={logs}/shard-%a.out\n\
         {extra}\
         set -euo pipefail\n\
         i=\"${{SLURM_ARRAY_TASK_ID:?run this script with sbatch}}\"\n\
         exec {command}\n"
    )
}

/// The merge job that runs `exec COMMAND` once the array is done.
fn merge_script(h: &ScriptHeader, command: &str) -> String {
    let ScriptHeader {
        what,
        job,
        threads,
        logs,
        extra,
    } = h;
    format!(
        "#!/bin/bash\n\
         # Generated by `stps slurm`: {what}.\n\
         #SBATCH --job-name={job}-merge\n\
         #SBATCH --cpus-per-task={threads}\n\
         #SBATCH --output={logs}/merge.out\n\
         {extra}\
         set -euo pipefail\n\
         exec {command}\n"
    )
}

/// Write `DIR/run.sbatch` and `DIR/merge.sbatch`.
fn write_script_pair(dir: PathBuf, run: &str, merge: &str) -> Result<SlurmScripts> {
    let run_path = dir.join("run.sbatch");
    let merge_path = dir.join("merge.sbatch");
    write_atomic(&run_path, run.as_bytes())?;
    write_atomic(&merge_path, merge.as_bytes())?;
    Ok(SlurmScripts {
        dir,
        run: run_path,
        merge: merge_path,
    })
}

/// The command line that submits the scripts as [`submit`] does, quoted so that pasting
/// it runs nothing but `sbatch`.
pub fn submit_command(scripts: &SlurmScripts) -> String {
    format!(
        "jid=$(sbatch --parsable {}) && sbatch --dependency=afterok:\"$jid\" {}",
        shell_quote(&scripts.run.display().to_string()),
        shell_quote(&scripts.merge.display().to_string())
    )
}

/// Submit the array, then the merge job to start after every task of it succeeded.
/// Returns the two job ids.
pub fn submit(scripts: &SlurmScripts) -> Result<(String, String)> {
    let sbatch = |args: &[&str]| -> Result<String> {
        let output = Command::new("sbatch")
            .args(args)
            .output()
            .context("running sbatch (is Slurm installed and on PATH?)")?;
        if !output.status.success() {
            bail!(
                "sbatch {} failed: {}",
                args.join(" "),
                String::from_utf8_lossy(&output.stderr).trim()
            );
        }
        let text = String::from_utf8_lossy(&output.stdout);
        // `--parsable` prints `<id>` or `<id>;<cluster>`.
        let id = text.trim().split(';').next().unwrap_or("").to_string();
        if id.is_empty() {
            bail!("sbatch printed no job id");
        }
        Ok(id)
    };
    let array = sbatch(&["--parsable", &scripts.run.display().to_string()])?;
    let merge = sbatch(&[
        "--parsable",
        &format!("--dependency=afterok:{array}"),
        &scripts.merge.display().to_string(),
    ])?;
    Ok((array, merge))
}
