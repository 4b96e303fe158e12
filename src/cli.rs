//! Command-line interface of `stps`.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use gpstps_core::experiment::{run_experiment, ExperimentConfig, ExperimentResults, Observer};
use gpstps_core::results::{write_results, CheckpointObserver, Observers};
use gpstps_core::{experiment::CurvePoint, LearnReport};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;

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
    Run {
        /// The experiment config (TOML).
        config: PathBuf,
        /// Number of seeds (overrides the config's `seeds`).
        #[arg(long)]
        seeds: Option<usize>,
        /// Run only this method of the config (repeat for several). Each (method, seed)
        /// run is independent, so its results are the same as in a run of every method.
        #[arg(long = "method", value_name = "NAME")]
        methods: Vec<String>,
        /// Results folder (default: results/<config file stem>/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: all cores). Results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Run the paper's whole simulation study (both crane settings: GPSTPS, GPPS with fixed
    /// durations 1..6, NN-STPS with H = 10, 100, 300; 10 seeds) and write figures and a report.
    Reproduce {
        /// A reduced smoke-check version (3 seeds, 8 iterations, 50 evaluation episodes).
        #[arg(long)]
        quick: bool,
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
    /// Redraw the figures of a results folder (or of each setting folder under it).
    Plot {
        /// A results folder, or a study folder holding one results folder per setting.
        dir: PathBuf,
    },
    /// Rewrite the report of a results folder (or one report for a study folder).
    Report {
        /// A results folder, or a study folder holding one results folder per setting.
        dir: PathBuf,
    },
    /// List the environments a config can name (`[env] type = ...`), one line each.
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

/// Parse the arguments and run.
pub fn main() -> Result<ExitCode> {
    let cli = Cli::parse();
    match cli.command {
        Command::Run {
            config,
            seeds,
            methods,
            out,
            threads,
            quiet,
        } => run_command(&config, seeds, &methods, out, threads, quiet),
        Command::Reproduce {
            quick,
            out,
            threads,
            quiet,
        } => {
            let out = out.unwrap_or_else(|| Path::new("results").join("paper-sim"));
            crate::reproduce::reproduce(&out, quick, threads, quiet)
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
        Command::Report { dir } => {
            let folders = results_folders(&dir)?;
            let opts = gpstps_analysis::FigureOptions::default();
            let path = if folders.len() == 1 && folders[0] == dir {
                gpstps_analysis::report_dir(&dir, &opts)
            } else {
                let names: Vec<String> = folders.iter().map(|f| config_stem(f)).collect();
                let settings: Vec<(&str, &Path)> = names
                    .iter()
                    .map(|n| n.as_str())
                    .zip(folders.iter().map(|f| f.as_path()))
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
        } => rollout(&env, init_state.as_deref(), &actions, seed),
        Command::Envs => {
            for (name, line) in registered_envs() {
                println!("{name:<28} {line}");
            }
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

/// The environment types registered with `typetag`, with a one-line description
/// (built from the type's default settings, when it has them; for the weak-observation
/// wrappers, which have none, what they do and the settings they need, from
/// [`gpstps_envs::wrappers::WRAPPERS`]).
///
/// typetag keeps its registry private; the list is read from the error it gives
/// for an unknown type, which names every registered one, so it never goes stale.
pub fn registered_envs() -> Vec<(String, String)> {
    let probe = serde_json::from_str::<Box<dyn gpstps_core::EnvSpec>>(r#"{"type": "\u0000"}"#);
    let message = probe.err().map(|e| e.to_string()).unwrap_or_default();
    let names: Vec<String> = message
        .split("expected one of ")
        .nth(1)
        .map(|list| {
            list.split(", ")
                .filter_map(|n| n.trim().strip_prefix('`').and_then(|n| n.split('`').next()))
                .map(str::to_string)
                .collect()
        })
        .unwrap_or_default();
    names
        .into_iter()
        .map(|name| {
            let json = serde_json::json!({ "type": name });
            let line = serde_json::from_value::<Box<dyn gpstps_core::EnvSpec>>(json)
                .map(|spec| spec.describe())
                .unwrap_or_else(
                    |e| match gpstps_envs::wrappers::wrapper_description(&name) {
                        Some(line) => line.to_string(),
                        None => format!("(needs settings: {e})"),
                    },
                );
            (name, line)
        })
        .collect()
}

/// Build an environment spec from a type name (default settings) or a TOML file.
pub fn env_spec(env: &str) -> Result<Box<dyn gpstps_core::EnvSpec>> {
    let path = Path::new(env);
    if path.extension().is_some_and(|e| e == "toml") {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let value: toml::Value =
            toml::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
        let table = value.get("env").cloned().unwrap_or(value);
        return table
            .try_into()
            .map_err(|e: toml::de::Error| anyhow::anyhow!("{}: {e}", path.display()));
    }
    serde_json::from_value(serde_json::json!({ "type": env }))
        .with_context(|| format!("environment `{env}` (see `stps envs`)"))
}

fn rollout(env: &str, init_state: Option<&[f64]>, actions: &Path, seed: u64) -> Result<ExitCode> {
    use gpstps_core::{Action, ActionSpace, TickContext};
    let spec = env_spec(env)?;
    let mut environment = spec.make().with_context(|| format!("building `{env}`"))?;
    let text = std::fs::read_to_string(actions)
        .with_context(|| format!("reading {}", actions.display()))?;
    let list: Vec<serde_json::Value> = serde_json::from_str(&text)
        .with_context(|| format!("{}: expected a JSON array of actions", actions.display()))?;
    let space = environment.action_space();
    let parse = |i: usize, v: &serde_json::Value| -> Result<Action> {
        let bad = || {
            anyhow::anyhow!(
                "{}: action {i} ({v}) does not fit the action space {space:?}",
                actions.display()
            )
        };
        match (&space, v) {
            (ActionSpace::Discrete { n }, serde_json::Value::Number(x)) => {
                let k = x.as_u64().filter(|k| (*k as usize) < *n).ok_or_else(bad)?;
                Ok(Action::Discrete(k as usize))
            }
            (ActionSpace::Continuous { .. }, serde_json::Value::Number(x)) => {
                Ok(Action::Continuous(vec![x.as_f64().ok_or_else(bad)?]))
            }
            (ActionSpace::Continuous { low, .. }, serde_json::Value::Array(xs))
                if xs.len() == low.len() =>
            {
                Ok(Action::Continuous(
                    xs.iter()
                        .map(|x| x.as_f64().ok_or_else(bad))
                        .collect::<Result<_>>()?,
                ))
            }
            _ => Err(bad()),
        }
    };
    let parsed: Vec<Action> = list
        .iter()
        .enumerate()
        .map(|(i, v)| parse(i, v))
        .collect::<Result<_>>()?;
    environment.reset(seed);
    if let Some(state) = init_state {
        environment
            .set_state(state)
            .with_context(|| format!("setting the state of `{env}`"))?;
    }
    // Each action is its own one-tick segment, as a plain (not self-triggered) rollout.
    for (tick, action) in parsed.iter().enumerate() {
        let ctx = TickContext {
            tick,
            starts_segment: true,
            remaining: 1,
            segment_duration: 1,
        };
        let step = environment
            .step(action, &ctx)
            .with_context(|| format!("tick {tick}"))?;
        println!(
            "{}",
            serde_json::json!({
                "obs": step.observation,
                "reward": step.reward,
                "terminated": step.terminated,
                "truncated": step.truncated,
            })
        );
        if step.terminated || step.truncated {
            break;
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Read and check a config file.
pub fn load_config(path: &Path) -> Result<ExperimentConfig> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    ExperimentConfig::from_toml(&text).with_context(|| format!("in {}", path.display()))
}

/// The config file's stem, used as the default experiment name and results folder.
pub fn config_stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "experiment".into())
}

/// Start a rayon pool with `threads` workers (all cores when `None`).
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        if t == 0 {
            bail!("--threads must be at least 1");
        }
        builder = builder.num_threads(t);
    }
    builder.build().context("starting worker threads")
}

fn run_command(
    config: &Path,
    seeds: Option<usize>,
    methods: &[String],
    out: Option<PathBuf>,
    threads: Option<usize>,
    quiet: bool,
) -> Result<ExitCode> {
    let mut cfg = load_config(config)?;
    if let Some(s) = seeds {
        if s == 0 {
            bail!("--seeds must be at least 1");
        }
        cfg.seeds = s;
    }
    if !methods.is_empty() {
        let known: Vec<String> = cfg.methods.iter().map(|m| m.name.clone()).collect();
        if let Some(missing) = methods.iter().find(|m| !known.contains(m)) {
            bail!(
                "--method {missing}: the config has no such method (it has: {})",
                known.join(", ")
            );
        }
        cfg.methods.retain(|m| methods.contains(&m.name));
    }
    let stem = config_stem(config);
    let name = cfg.name.clone().unwrap_or_else(|| stem.clone());
    let dir = out.unwrap_or_else(|| Path::new("results").join(&stem));
    let results = run_with_progress(&cfg, &dir, threads, quiet)?;
    let summary = write_results(&dir, &name, &results)?;
    if !quiet {
        print!("{}", gpstps_core::results::summary_markdown(&summary));
        println!("\nresults written to {}", dir.display());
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

/// A progress bar over every iteration of every run.
pub struct ProgressObserver {
    bar: ProgressBar,
}

impl ProgressObserver {
    /// A bar of `total` iterations with a label.
    pub fn new(total: u64, label: &str, quiet: bool) -> Self {
        let bar = if quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(total)
        };
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} iterations {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_prefix(label.to_string());
        ProgressObserver { bar }
    }

    /// Finish the bar.
    pub fn finish(&self) {
        self.bar.finish();
    }
}

impl Observer for ProgressObserver {
    fn iteration(&self, method: &str, seed: usize, point: &CurvePoint, _report: &LearnReport) {
        self.bar.inc(1);
        self.bar.set_message(format!(
            "{method} seed {seed}: return {:.3}",
            point.mean_return
        ));
    }
}

/// Run an experiment with a progress bar and per-iteration checkpoints under `dir`.
pub fn run_with_progress(
    cfg: &ExperimentConfig,
    dir: &Path,
    threads: Option<usize>,
    quiet: bool,
) -> Result<ExperimentResults> {
    let total = (cfg.methods.len() * cfg.seeds * cfg.iterations) as u64;
    let label = cfg.name.clone().unwrap_or_default();
    let progress = Arc::new(ProgressObserver::new(total, &label, quiet));
    let checkpoints = Arc::new(CheckpointObserver::new(dir));
    let observers: Arc<dyn Observer> =
        Arc::new(Observers(vec![progress.clone(), checkpoints.clone()]));
    let pool = thread_pool(threads)?;
    let results = pool.install(|| run_experiment(cfg, observers))?;
    progress.finish();
    for e in checkpoints.errors() {
        eprintln!("warning: checkpoint not written: {e}");
    }
    Ok(results)
}
