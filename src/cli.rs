//! Command-line interface of `stps`.

use crate::inputs::{config_as_run, default_folder};
use crate::lifecycle::{run_in_folder, select_runs, RunEnd, RunRequest};
use crate::overrides::Override;
use crate::slurm::shell_quote;
use crate::workers::WorkloadCheck;
use crate::workers::{check_memory, check_workload, machine_memory, thread_pool, worker_threads};
use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use gpstps_core::config::{ExperimentConfig, Workload};
use gpstps_core::engine::EpisodeMode;
use gpstps_core::experiment::RunId;
use gpstps_core::registry::{self, Kind};
use gpstps_core::shard::ShardSpec;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

pub use crate::exit_codes::EXIT_INTERRUPTED;
pub use crate::inputs::{config_stem, env_spec, load_config};

/// Gaussian process self-triggered policy search.
#[derive(Debug, Parser)]
#[command(name = "stps", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Learn every method of a config over several seeds and write a results folder.
    /// Run again on the same folder, it resumes each unfinished run from its last
    /// checkpoint (a killed run loses at most one iteration per run).
    Run {
        /// The experiment config (TOML).
        config: PathBuf,
        #[command(flatten)]
        select: RunSelection,
        /// Results folder (default: results/<config file stem>/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run only the I-th of N disjoint slices of the (method, seed) runs, balanced by
        /// expected cost; `stps merge` joins the shards' folders.
        #[arg(long, value_name = "I/N")]
        shard: Option<ShardSpec>,
        /// Discard the runs already in the results folder and start again.
        #[arg(long)]
        restart: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Run a config at every point of a sweep file (axes of `--set` overrides: grid, zip,
    /// random), each point a results folder `OUT/<point>/` that resumes like `stps run`,
    /// then write the table of every point and method (`sweep.md`, `sweep.csv`).
    Sweep {
        /// The sweep file (TOML: `config`, `axes`, optional `seeds`, `methods`, `set`,
        /// `goal`, `base`).
        sweep: PathBuf,
        /// Sweep folder (default: results/<sweep file stem>/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Run only the I-th of N slices of every point's runs (into the same point
        /// folders); once every shard is done, `stps sweep` without `--shard` writes the
        /// table.
        #[arg(long, value_name = "I/N")]
        shard: Option<ShardSpec>,
        /// Discard the points' earlier runs and start again.
        #[arg(long)]
        restart: bool,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// A line for each point as it starts and each run as it ends, above the bar.
        #[arg(long)]
        verbose: bool,
        /// Run even when the runs would take longer than 24 hours.
        #[arg(long)]
        yes: bool,
        /// Check every point's config and list the points (name, overrides, runs), then
        /// stop without running anything.
        #[arg(long)]
        dry_run: bool,
    },
    /// Join shard folders (of `stps run --shard`) into one results folder, identical to
    /// the unsharded run's.
    Merge {
        /// The results folder to write (may be the shared folder the shards ran in).
        out: PathBuf,
        /// The shard folders (or one folder holding several shards).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
    },
    /// Write (and with --submit, submit) a Slurm job array that runs the shards of a
    /// config and a dependent job that merges them into the results folder.
    Slurm {
        /// The experiment config (TOML).
        config: PathBuf,
        /// Number of shards (array tasks).
        #[arg(long)]
        shards: usize,
        #[command(flatten)]
        select: RunSelection,
        /// Results folder (default: results/<config file stem>/); the scripts, logs and
        /// shard folders go in its `slurm/` sub-folder.
        #[arg(long)]
        out: Option<PathBuf>,
        /// An extra `#SBATCH` option for both jobs (repeat), e.g. `--sbatch-arg=--partition=long`.
        #[arg(long = "sbatch-arg", value_name = "ARG", allow_hyphen_values = true)]
        sbatch_args: Vec<String>,
        /// Submit the jobs with sbatch.
        #[arg(long)]
        submit: bool,
    },
    /// Evaluate a saved agent (`policies/<method>-seed<k>.json`); by default exactly as
    /// its run evaluated it, so that it reproduces the run's `eval.csv` row.
    Eval {
        /// The saved agent.
        policy: PathBuf,
        /// The task: an experiment config, a TOML `[env]` table, or an environment type
        /// with default settings (default: where the agent was learned).
        #[arg(long)]
        env: Option<String>,
        /// Episodes (default: the config's `eval_episodes`).
        #[arg(long)]
        episodes: Option<usize>,
        /// Seed index of the evaluation's episodes (default: the agent's run's).
        #[arg(long)]
        seed: Option<usize>,
        /// Greedy (the most probable action and the rounded mean duration) or sampled.
        #[arg(long, value_enum, default_value_t = Mode::Greedy)]
        mode: Mode,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Evaluate even when the episodes would take longer than 24 hours.
        #[arg(long)]
        yes: bool,
    },
    /// Run the paper's whole simulation study (both crane settings: GPSTPS, GPPS with fixed
    /// durations 1..6, NN-STPS with H = 10, 100, 300; 10 seeds) and write figures and a report.
    Reproduce {
        /// A reduced smoke-check version (3 seeds, 8 iterations, 50 evaluation episodes, 2
        /// training epochs per iteration for the NN baselines).
        #[arg(long)]
        quick: bool,
        /// Discard the study's earlier runs and start again (otherwise they resume).
        #[arg(long)]
        restart: bool,
        /// Results folder (default: results/paper-sim/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bars.
        #[arg(long)]
        quiet: bool,
    },
    /// The return-versus-decisions study of a config: every method as configured, and its
    /// self-triggered methods again under each decision cost (reward minus the cost at every
    /// decision), on one figure of task return against decisions per episode. Resumable
    /// like `stps run`.
    Tradeoff {
        /// The experiment config (TOML).
        config: PathBuf,
        /// Decision costs besides 0, comma-separated (e.g. `0.1,0.5,1`).
        #[arg(
            long,
            value_delimiter = ',',
            required = true,
            allow_hyphen_values = true
        )]
        costs: Vec<f64>,
        /// Study folder (default: results/<config file stem>-tradeoff/); one results folder
        /// per cost inside, and tradeoff.{csv,md,png,svg}.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Change a setting of the config (repeat for several), as `stps run --set`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<Override>,
        /// Number of seeds (overrides the config's `seeds`).
        #[arg(long)]
        seeds: Option<usize>,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Discard the study's earlier runs and start again.
        #[arg(long)]
        restart: bool,
        /// No progress bars.
        #[arg(long)]
        quiet: bool,
        /// Run even when the runs would take longer than 24 hours.
        #[arg(long)]
        yes: bool,
    },
    /// Redraw the figures of a results folder (or of each setting folder under it).
    Plot {
        /// A results folder, or a study folder holding one results folder per setting.
        dir: PathBuf,
    },
    /// Rewrite the report of a results folder (or one report for a study folder).
    Report {
        /// A results folder, or a study folder holding one results folder per setting.
        dir: PathBuf,
        /// Add the episodes until each method's training batch mean return first reached
        /// this (median over seeds, from curves.csv); one results folder only.
        #[arg(long, value_name = "RETURN", allow_negative_numbers = true)]
        threshold: Option<f64>,
    },
    /// Say what went wrong in a results folder's runs (fits stopped at max_iters or fallen
    /// back, hyperparameters at their bounds, return weights concentrated or even, policies
    /// collapsed to one strategy), each with the setting to change.
    Diagnose {
        /// A results folder.
        dir: PathBuf,
    },
    /// List every type a config can name (environments, action and duration policies,
    /// learners, kernels, return transforms) with a one-line description and its settings.
    List {
        /// Only this kind: envs, policies, durations, learners, kernels or transforms.
        kind: Option<String>,
    },
    /// List the environments a config can name (`stps list envs`).
    Envs,
    /// Replay actions in an environment from a given internal state and print one JSON
    /// object per tick: {"obs": [...], "reward": R, "terminated": B, "truncated": B}.
    Rollout {
        /// Environment type (see `stps envs`), built with its default settings, or a TOML
        /// file whose `[env]` table (or top level) describes it.
        env: String,
        /// The full internal state to start from, comma-separated.
        #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
        init_state: Option<Vec<f64>>,
        /// JSON array of actions, one per tick: numbers (a discrete index, or a 1-D
        /// continuous action) or arrays (vector actions).
        #[arg(long)]
        actions: PathBuf,
        /// Seed passed to reset (before the state is set).
        #[arg(long, default_value_t = 0)]
        seed: u64,
    },
    /// Evaluate a weighted sparse GP (SE-ARD) on data from a JSON file: bound, gradients, predictions.
    Gp {
        /// JSON with X, y, w, Z, kernel_variance, lengthscales, noise_variance, mean, jitter and optional Xtest.
        file: PathBuf,
    },
}

/// Which runs of a config, on how many threads (`stps run` and `stps slurm`).
#[derive(Debug, clap::Args)]
struct RunSelection {
    /// Change a setting of the config (repeat for several): a dotted path, methods by name,
    /// a TOML value, e.g. `--set methods.gpstps.learner.transform.epsilon=0.5`,
    /// `--set iterations=20`, `--set env.setting=2`. The results folder's config.toml holds
    /// the config as changed.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<Override>,
    /// Number of seeds (overrides the config's `seeds`).
    #[arg(long)]
    seeds: Option<usize>,
    /// Run only this method of the config (repeat for several). Each (method, seed)
    /// run is independent, so its results are the same as in a run of every method.
    #[arg(long = "method", value_name = "NAME")]
    methods: Vec<String>,
    /// Worker threads (default: all cores; for `stps slurm`, 1 per shard). Results do
    /// not depend on it; more than 4 per core are cut to 4 per core.
    #[arg(long)]
    threads: Option<usize>,
    /// Run even when the runs would take longer than 24 hours (at the fastest episode
    /// measured); runs that need more memory than the machine has are refused whatever.
    #[arg(long)]
    yes: bool,
}

/// How `stps eval` decides.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
enum Mode {
    /// The most probable action and the rounded mean duration.
    Greedy,
    /// Sampled actions and durations.
    Stochastic,
}

/// Parse the arguments and run.
pub fn main() -> Result<ExitCode> {
    main_from(std::env::args_os())
}

/// Parse `args` (the first is the program's name) and run, as [`main`] does with the
/// process's arguments: the Python package's `python -m gpstps` runs `stps` in its own
/// process this way. A bad argument, `--help` and `--version` print and exit the process,
/// as `stps` does.
pub fn main_from<I, T>(args: I) -> Result<ExitCode>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    dispatch(Cli::parse_from(args))
}

/// [`main_from`] for a host that must not exit: a bad argument is an error (clap's message,
/// `--help`'s text included) instead of an exit.
pub fn try_main_from<I, T>(args: I) -> Result<ExitCode>
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    dispatch(Cli::try_parse_from(args)?)
}

/// Run the command `cli` names.
fn dispatch(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Run {
            config,
            select,
            out,
            shard,
            restart,
            quiet,
        } => run_command(&config, &select, out, shard, restart, quiet),
        Command::Sweep {
            sweep,
            out,
            threads,
            shard,
            restart,
            quiet,
            verbose,
            yes,
            dry_run,
        } => {
            if dry_run {
                print!(
                    "{}",
                    crate::sweep::plan_listing(&crate::sweep::plan(&sweep)?)
                );
                return Ok(ExitCode::SUCCESS);
            }
            let req = crate::sweep::SweepRequest {
                sweep: &sweep,
                out,
                threads,
                shard,
                restart,
                quiet,
                verbose,
                yes,
            };
            match crate::sweep::run_sweep(&req)? {
                crate::sweep::SweepEnd::Interrupted(point) => {
                    eprintln!(
                        "interrupted at point {point}: its runs are checkpointed; resume \
                         with:\n  {}",
                        crate::sweep::resume_command(&req)
                    );
                    Ok(ExitCode::from(EXIT_INTERRUPTED))
                }
                crate::sweep::SweepEnd::Finished { files, failures } => {
                    if let Some(md) = files.first() {
                        if !quiet {
                            print!("{}", std::fs::read_to_string(md)?);
                        }
                    } else if let Some(s) = shard {
                        println!(
                            "shard {s} of every point done; once every shard is, `{}` \
                             (without --shard) writes the table",
                            crate::sweep::resume_command(&crate::sweep::SweepRequest {
                                shard: None,
                                ..req
                            })
                        );
                    }
                    for f in &files {
                        println!("wrote {}", f.display());
                    }
                    Ok(if failures {
                        ExitCode::FAILURE
                    } else {
                        ExitCode::SUCCESS
                    })
                }
            }
        }
        Command::Merge { out, dirs } => {
            let summary = crate::lifecycle::merge(&out, &dirs)?;
            print!("{}", gpstps_core::results::summary_markdown(&summary));
            println!("\nmerged {} folders into {}", dirs.len(), out.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Slurm {
            config,
            shards,
            select,
            out,
            sbatch_args,
            submit,
        } => slurm_command(&config, shards, &select, out, sbatch_args, submit),
        Command::Eval {
            policy,
            env,
            episodes,
            seed,
            mode,
            json,
            threads,
            yes,
        } => {
            let req = crate::evaluate::EvalRequest {
                policy: &policy,
                env: env.as_deref(),
                episodes,
                seed,
                mode: match mode {
                    Mode::Greedy => EpisodeMode::Greedy,
                    Mode::Stochastic => EpisodeMode::Stochastic,
                },
                yes,
            };
            let pool = thread_pool(threads)?;
            let report = pool.install(|| crate::evaluate::eval_saved(&req))?;
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                println!(
                    "{} (learned by {} seed {}), {} on {}, {} episodes of evaluation seed {}",
                    policy.display(),
                    report.method,
                    report.agent_seed,
                    report.mode,
                    report.env,
                    report.episodes,
                    report.seed
                );
                println!("mean_return    {}", report.mean_return);
                println!("std_return     {}", report.std_return);
                println!("mean_decisions {}", report.mean_decisions);
                println!("std_decisions  {}", report.std_decisions);
                println!("mean_ticks     {}", report.mean_ticks);
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Tradeoff {
            config,
            costs,
            out,
            sets,
            seeds,
            threads,
            restart,
            quiet,
            yes,
        } => {
            let cfg = config_as_run(&config, &sets, seeds)?;
            let dir = match out {
                Some(dir) => dir,
                None => default_folder(&config, "-tradeoff")?,
            };
            let req = crate::tradeoff::TradeoffRequest {
                cfg: &cfg,
                costs,
                dir: dir.clone(),
                threads,
                quiet,
                restart,
                yes,
            };
            match crate::tradeoff::run_tradeoff(&req)? {
                crate::tradeoff::TradeoffEnd::Finished(files) => {
                    let table = std::fs::read_to_string(dir.join("tradeoff.md"))?;
                    print!("{table}");
                    for f in files {
                        println!("wrote {}", f.display());
                    }
                    Ok(ExitCode::SUCCESS)
                }
                crate::tradeoff::TradeoffEnd::Interrupted(folder) => {
                    let mut again = format!("stps tradeoff {}", quoted(&config));
                    let costs: Vec<String> = req.costs.iter().map(|c| c.to_string()).collect();
                    again.push_str(&format!(" --costs {}", costs.join(",")));
                    again.push_str(&set_arguments(&sets));
                    if let Some(s) = seeds {
                        again.push_str(&format!(" --seeds {s}"));
                    }
                    if yes {
                        again.push_str(" --yes");
                    }
                    again.push_str(&format!(" --out {}", quoted(&dir)));
                    eprintln!(
                        "interrupted in {}: the runs are checkpointed; resume with:\n  {again}",
                        folder.display()
                    );
                    Ok(ExitCode::from(EXIT_INTERRUPTED))
                }
            }
        }
        Command::Reproduce {
            quick,
            restart,
            out,
            threads,
            quiet,
        } => {
            let out = out.unwrap_or_else(|| Path::new("results").join("paper-sim"));
            crate::reproduce::reproduce(&out, quick, restart, threads, quiet)
        }
        Command::Plot { dir } => {
            for d in results_folders(&dir)? {
                let files =
                    gpstps_analysis::plot_dir(&d, &gpstps_analysis::FigureOptions::default())
                        .with_context(|| format!("plotting {}", d.display()))?;
                for f in files {
                    println!("{}", f.display());
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Diagnose { dir } => {
            let findings = crate::diagnosis::diagnose(&dir)?;
            print!("{}", crate::diagnosis::findings_text(&dir, &findings));
            Ok(ExitCode::SUCCESS)
        }
        Command::Report { dir, threshold } => {
            let folders = results_folders(&dir)?;
            if let Some(t) = threshold {
                if !t.is_finite() {
                    bail!("--threshold must be a finite return, got {t}");
                }
            }
            let single = folders.len() == 1 && folders[0] == dir;
            if threshold.is_some() && !single {
                bail!(
                    "--threshold needs one results folder; {} holds {} (report each alone)",
                    dir.display(),
                    folders.len()
                );
            }
            let named: Vec<(String, PathBuf)> = folders
                .iter()
                .map(|f| (config_stem(f), f.clone()))
                .collect();
            let opts = gpstps_analysis::FigureOptions {
                threshold,
                appendix: Some(crate::diagnosis::findings_section(&named)),
                ..gpstps_analysis::FigureOptions::default()
            };
            let path = if single {
                gpstps_analysis::report_dir(&dir, &opts)
            } else {
                let settings: Vec<(&str, &Path)> = named
                    .iter()
                    .map(|(n, f)| (n.as_str(), f.as_path()))
                    .collect();
                gpstps_analysis::report_study(&dir, &settings, &opts)
            }
            .with_context(|| format!("writing the report of {}", dir.display()))?;
            println!("{}", path.display());
            Ok(ExitCode::SUCCESS)
        }
        Command::Rollout {
            env,
            init_state,
            actions,
            seed,
        } => crate::rollout::rollout(&env, init_state.as_deref(), &actions, seed),
        Command::List { kind } => {
            let kind = match kind.as_deref() {
                None => None,
                Some(k) => Some(Kind::from_plural(k).with_context(|| {
                    let all: Vec<&str> = Kind::ALL.iter().map(|k| k.plural()).collect();
                    format!("`{k}`: list one of {}", all.join(", "))
                })?),
            };
            print!("{}", listing(kind));
            Ok(ExitCode::SUCCESS)
        }
        Command::Envs => {
            print!("{}", listing(Some(Kind::Env)));
            Ok(ExitCode::SUCCESS)
        }
        Command::Gp { file } => {
            let text = std::fs::read_to_string(&file)
                .with_context(|| format!("reading {}", file.display()))?;
            let value = gpstps_policies::inspect::evaluate_json(&text)
                .with_context(|| format!("evaluating {}", file.display()))?;
            println!("{}", serde_json::to_string_pretty(&value)?);
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// The results folders under `dir`: `dir` itself when it holds `curves.csv`, else
/// each sub-folder that does (a study such as `results/paper-sim/`), in name order.
pub fn results_folders(dir: &Path) -> Result<Vec<PathBuf>> {
    if dir.join("curves.csv").exists() {
        return Ok(vec![dir.to_path_buf()]);
    }
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("reading {}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("curves.csv").exists())
        .collect();
    found.sort();
    if found.is_empty() {
        bail!(
            "{} is not a results folder (no curves.csv in it or in a sub-folder)",
            dir.display()
        );
    }
    Ok(found)
}

/// The registered types (of `kind`, or all), one per line with its description, and for
/// types whose every setting has a default, those settings as a line of TOML.
pub fn listing(kind: Option<Kind>) -> String {
    let mut out = String::new();
    for k in Kind::ALL
        .into_iter()
        .filter(|k| kind.is_none_or(|w| w == *k))
    {
        let regs = registry::registered(Some(k));
        out.push_str(&format!("{} ({} types):\n", k.plural(), regs.len()));
        for r in regs {
            out.push_str(&format!("  {:<26} {}\n", r.name, r.description));
            if let Some(settings) = r
                .example
                .and_then(|f| f())
                .and_then(|v| inline_settings(&v))
            {
                out.push_str(&format!("  {:<26}   defaults: {settings}\n", ""));
            }
        }
    }
    out
}

/// A table's settings as one line: `a = 1, b = { c = 2 }`.
fn inline_settings(value: &toml::Value) -> Option<String> {
    let table = value.as_table()?;
    if table.is_empty() {
        return None;
    }
    Some(
        table
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect::<Vec<_>>()
            .join(", "),
    )
}

fn run_command(
    config: &Path,
    select: &RunSelection,
    out: Option<PathBuf>,
    shard: Option<ShardSpec>,
    restart: bool,
    quiet: bool,
) -> Result<ExitCode> {
    let cfg = config_as_run(config, &select.sets, select.seeds)?;
    let dir = match out {
        Some(dir) => dir,
        None => default_folder(config, "")?,
    };
    check_runs(config, &cfg, select, shard)?;
    let req = RunRequest {
        cfg: &cfg,
        dir: dir.clone(),
        methods: select.methods.clone(),
        shard,
        threads: select.threads,
        quiet,
        restart,
        write_results: shard.is_none(),
        command: None,
        progress: None,
    };
    match run_in_folder(&req)? {
        RunEnd::AlreadyComplete => {
            println!(
                "{}: complete, nothing to do (--restart runs it again)",
                dir.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        RunEnd::Interrupted(runs) => {
            let mut again = format!("stps run {}", quoted(config));
            again.push_str(&set_arguments(&select.sets));
            if let Some(s) = select.seeds {
                again.push_str(&format!(" --seeds {s}"));
            }
            for m in &select.methods {
                again.push_str(&format!(" --method {}", shell_quote(m)));
            }
            if let Some(s) = shard {
                again.push_str(&format!(" --shard {s}"));
            }
            if select.yes {
                again.push_str(" --yes");
            }
            again.push_str(&format!(" --out {}", quoted(&dir)));
            eprintln!(
                "interrupted: {} runs are checkpointed and unfinished; resume with:\n  {again}",
                runs.len()
            );
            Ok(ExitCode::from(EXIT_INTERRUPTED))
        }
        RunEnd::Finished {
            results,
            summary,
            findings,
        } => {
            if !quiet {
                if let Some(summary) = &summary {
                    print!("{}", gpstps_core::results::summary_markdown(summary));
                    println!("\nresults written to {}", dir.display());
                    if let Some(findings) = findings {
                        print_findings_hint(&dir, findings);
                    }
                } else if let Some(s) = shard {
                    println!(
                        "shard {s}: {} runs done in {}; `stps merge OUT {} ...` joins the shards",
                        results.runs.len(),
                        dir.display(),
                        dir.display()
                    );
                }
            }
            if results.failures.is_empty() {
                Ok(ExitCode::SUCCESS)
            } else {
                for f in &results.failures {
                    eprintln!("run failed: {} seed {}: {}", f.method, f.seed, f.error);
                }
                Ok(ExitCode::FAILURE)
            }
        }
    }
}

fn slurm_command(
    config: &Path,
    shards: usize,
    select: &RunSelection,
    out: Option<PathBuf>,
    sbatch_args: Vec<String>,
    submit: bool,
) -> Result<ExitCode> {
    if crate::sweep::is_sweep_file(config) {
        return slurm_sweep_command(config, shards, select, out, sbatch_args, submit);
    }
    let cfg = config_as_run(config, &select.sets, select.seeds)?;
    let out = match out {
        Some(dir) => dir,
        None => default_folder(config, "")?,
    };
    if shards == 0 {
        bail!("--shards must be at least 1");
    }
    let threads = select.threads.unwrap_or(1);
    if threads == 0 {
        bail!("--threads must be at least 1");
    }
    let runs = listed_runs(config, &cfg, &select.methods, Some(shards))?;
    // The largest shard's time on its node (its memory is checked there, when it starts).
    let shard_of = gpstps_core::shard::assign(&cfg, &runs, shards)?;
    let largest = (1..=shards)
        .map(|i| shard_of.iter().filter(|&&s| s == i).count())
        .max()
        .unwrap_or(0);
    drop((runs, shard_of));
    crate::workers::check_time(
        &cfg.workload(largest as u128),
        &WorkloadCheck {
            what: format!(
                "{}, {} in the largest shard",
                config.display(),
                runs_phrase(largest as u128)
            ),
            ..runs_check(config, largest as u128, threads, select.yes)
        },
    )?;
    let stps = std::env::current_exe().context("finding the stps program")?;
    let scripts = crate::slurm::write_scripts(&crate::slurm::SlurmRequest {
        cfg: &cfg,
        out: out.clone(),
        shards,
        methods: select.methods.clone(),
        threads: select.threads,
        sbatch_args,
        stps,
        yes: select.yes,
    })?;
    announce_scripts(&scripts, shards, submit)
}

/// `stps slurm SWEEP.toml`: an array of `stps sweep --shard` and the job that writes the
/// table; every point is checked first, as `stps sweep` does.
fn slurm_sweep_command(
    sweep: &Path,
    shards: usize,
    select: &RunSelection,
    out: Option<PathBuf>,
    sbatch_args: Vec<String>,
    submit: bool,
) -> Result<ExitCode> {
    if !select.sets.is_empty() || select.seeds.is_some() || !select.methods.is_empty() {
        bail!(
            "{} is a sweep file: it names its own overrides, seeds and methods (`set`, \
             `seeds`, `methods`); --set, --seeds and --method are for a config",
            sweep.display()
        );
    }
    if shards == 0 {
        bail!("--shards must be at least 1");
    }
    let plan = crate::sweep::plan(sweep)?;
    crate::sweep::check_shard_count(&plan, shards)?;
    let threads = select.threads.unwrap_or(1);
    if threads == 0 {
        bail!("--threads must be at least 1");
    }
    // One shard's time on its node, every point's share in turn (its memory is checked
    // there, when it starts).
    let (workload, _) = crate::sweep::sweep_share(&plan, Some(shards));
    crate::workers::check_time(
        &workload,
        &crate::sweep::sweep_check(
            format!(
                "{}, {} points, {} in each shard",
                sweep.display(),
                plan.points.len(),
                runs_phrase(workload.runs)
            ),
            threads,
            select.yes,
        ),
    )?;
    let out = match out {
        Some(dir) => dir,
        None => default_folder(sweep, "")?,
    };
    let stps = std::env::current_exe().context("finding the stps program")?;
    let scripts = crate::slurm::write_sweep_scripts(&crate::slurm::SweepSlurmRequest {
        sweep,
        config: &plan.config,
        out,
        shards,
        threads: select.threads,
        sbatch_args,
        stps,
        yes: select.yes,
        name: config_stem(sweep),
    })?;
    announce_scripts(&scripts, shards, submit)
}

/// Print the scripts written, and submit them or print the command that does.
fn announce_scripts(
    scripts: &crate::slurm::SlurmScripts,
    shards: usize,
    submit: bool,
) -> Result<ExitCode> {
    println!("wrote {}", scripts.run.display());
    println!("wrote {}", scripts.merge.display());
    if submit {
        let (array, merge) = crate::slurm::submit(scripts)?;
        println!("submitted the array job {array} ({shards} shards) and the merge job {merge}");
        println!(
            "follow with `squeue -j {array},{merge}`; logs in {}",
            scripts.dir.join("logs").display()
        );
    } else {
        println!("submit with: {}", crate::slurm::submit_command(scripts));
    }
    Ok(ExitCode::SUCCESS)
}

/// After a run's results: what `stps diagnose` found (`findings`), one line each, with the
/// command that gives the settings to change.
fn print_findings_hint(dir: &Path, findings: Result<Vec<crate::diagnosis::Finding>>) {
    match findings {
        Ok(findings) if findings.is_empty() => {}
        Ok(findings) => {
            println!(
                "\n`stps diagnose {}` finds {} thing{} to look at (and the setting for each):",
                quoted(dir),
                findings.len(),
                if findings.len() == 1 { "" } else { "s" }
            );
            for f in &findings {
                println!("- {} {}: {}", f.method, f.part, f.what);
            }
        }
        Err(e) => eprintln!(
            "warning: stps diagnose could not read {}: {e:#}",
            dir.display()
        ),
    }
}

/// ` --set 'KEY=VALUE'` for each override, quoted for a shell.
fn set_arguments(sets: &[Override]) -> String {
    sets.iter()
        .map(|o| format!(" --set {}", shell_quote(&o.argument())))
        .collect()
}

/// `path` quoted for a shell, for the command lines `stps` prints to paste.
fn quoted(path: &Path) -> String {
    shell_quote(&path.display().to_string())
}

/// "1 run", "20 runs".
fn runs_phrase(n: u128) -> String {
    if n == 1 {
        "1 run".into()
    } else {
        format!("{n} runs")
    }
}

/// How `runs` runs of a config are checked before they start (see [`check_workload`]).
fn runs_check(config: &Path, runs: u128, threads: usize, yes: bool) -> WorkloadCheck {
    WorkloadCheck {
        what: format!("{}, {}", config.display(), runs_phrase(runs)),
        memory_of: "the runs' results, held until they are written, with a learning-curve \
                    point per iteration and the returns of both evaluations, and one training \
                    batch of episodes_per_iteration episodes",
        counts: "seeds, iterations, episodes_per_iteration or eval_episodes",
        threads,
        yes,
    }
}

/// The runs `methods` selects (every run when empty), counted without listing them.
fn selected_count(cfg: &ExperimentConfig, methods: &[String]) -> u128 {
    let chosen = cfg
        .methods
        .iter()
        .filter(|m| methods.is_empty() || methods.contains(&m.name))
        .count();
    (chosen as u128).saturating_mul(cfg.seeds as u128)
}

/// More shards than runs would leave a shard with nothing to run (and `stps merge`
/// waiting for its folder).
fn check_shard_count(shards: usize, runs: u128) -> Result<()> {
    if shards as u128 > runs {
        bail!(
            "{shards} shards for {}: each shard needs a run of its own, so there can be at \
             most {runs}",
            runs_phrase(runs)
        );
    }
    Ok(())
}

/// The runs `methods` selects, listed once the list (and, for `shards`, the index and the
/// order of every run by which they are dealt) is known to fit in memory.
fn listed_runs(
    config: &Path,
    cfg: &ExperimentConfig,
    methods: &[String],
    shards: Option<usize>,
) -> Result<Vec<RunId>> {
    crate::lifecycle::check_methods(cfg, methods)?;
    let selected = selected_count(cfg, methods);
    if let Some(n) = shards {
        check_shard_count(n, selected)?;
    }
    check_memory(
        &run_list(cfg, shards.is_some()),
        &WorkloadCheck {
            what: format!("{}, {}", config.display(), runs_phrase(cfg.run_count())),
            memory_of: "a list of every (method, seed) run",
            counts: "seeds",
            threads: 1,
            yes: false,
        },
        machine_memory(),
    )?;
    select_runs(cfg, methods)
}

/// What listing every run of `cfg` holds (with a shard index and an order for each run
/// when they are dealt to shards).
fn run_list(cfg: &ExperimentConfig, sharded: bool) -> Workload {
    let each = size_of::<RunId>() + if sharded { 2 * size_of::<usize>() } else { 0 };
    Workload {
        runs: cfg.run_count(),
        memory: cfg.run_count().saturating_mul(each as u128),
        ..Workload::default()
    }
}

/// Refuse the runs of `stps run` before anything is written when they cannot finish on
/// this machine, or would take longer than the limit without `--yes` (see
/// [`check_workload`]).
fn check_runs(
    config: &Path,
    cfg: &ExperimentConfig,
    select: &RunSelection,
    shard: Option<ShardSpec>,
) -> Result<()> {
    let threads = worker_threads(select.threads)?;
    let (runs, listed) = match shard {
        None => (selected_count(cfg, &select.methods), run_list(cfg, false)),
        Some(s) => {
            let all = listed_runs(config, cfg, &select.methods, Some(s.count))?;
            let mine = gpstps_core::shard::select(cfg, &all, s)?;
            (mine.len() as u128, run_list(cfg, true))
        }
    };
    let mut workload = cfg.workload(runs);
    workload.memory = workload.memory.saturating_add(listed.memory);
    check_workload(&workload, &runs_check(config, runs, threads, select.yes))
}
