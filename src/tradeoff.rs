//! `stps tradeoff`: the return-versus-decisions study of a config.
//!
//! The config is run as it is (every method, decision cost 0) into `OUT/cost-0/`, and its
//! self-triggered methods (every method whose duration policy is not a fixed duration)
//! again under each positive decision cost `c` (the config's environment wrapped in
//! `decision_cost`) into `OUT/cost-<c>/`. Each folder is an ordinary results folder, so an
//! interrupted study resumes where it stopped. When `OUT/cost-0/` holds nothing yet and the
//! folder `stps run CONFIG` writes (`results/<name>`) holds a complete run of exactly this
//! config, that folder is the cost-0 point instead of a second run of the same config. Then
//! `OUT/tradeoff.{csv,md,png,svg}` put every method at every cost on one axis of task return
//! against decisions per episode (docs/tasks.md, "Decisions as a cost").

use crate::lifecycle::{run_in_folder, RunEnd, RunRequest};
use crate::workers::{check_workload, worker_threads, WorkloadCheck};
use anyhow::{bail, Context, Result};
use gpstps_analysis::tradeoff::{tradeoff_points, write_tradeoff, CostFolder};
use gpstps_core::config::{first_difference, Workload};
use gpstps_core::experiment::{ExperimentConfig, RunStatus};
use gpstps_core::manifest::Selection;
use gpstps_core::results::{read_folder_config, read_manifest, CONFIG_FILE, MANIFEST_FILE};
use std::path::{Path, PathBuf};

/// What `stps tradeoff` is asked to do.
pub struct TradeoffRequest<'a> {
    /// The config as run (`--seeds` applied, its name set).
    pub cfg: &'a ExperimentConfig,
    /// Decision costs besides 0 (each finite and > 0; see [`check_costs`]).
    pub costs: Vec<f64>,
    /// The study folder.
    pub dir: PathBuf,
    /// Worker threads.
    pub threads: Option<usize>,
    /// No progress bars.
    pub quiet: bool,
    /// Discard earlier runs.
    pub restart: bool,
    /// `--yes`: run even when the study would take longer than the time limit.
    pub yes: bool,
}

/// How a study ended.
pub enum TradeoffEnd {
    /// Every folder is complete; the files written.
    Finished(Vec<PathBuf>),
    /// Stopped by Ctrl-C in the folder named.
    Interrupted(PathBuf),
}

/// A cost's folder name: `cost-0.5`, `cost-2`.
pub fn cost_folder(dir: &Path, cost: f64) -> PathBuf {
    dir.join(cost_folder_name(cost))
}

fn cost_folder_name(cost: f64) -> String {
    format!("cost-{cost}")
}

/// The longest file name the common file systems allow (ext4, XFS, Btrfs, APFS, NTFS):
/// 255 bytes.
pub const MAX_FILE_NAME: usize = 255;

/// `x` as Rust writes it, or in exponent form when that is long (1e-300 is 300 digits).
fn short_number(x: f64) -> String {
    let plain = x.to_string();
    if plain.len() > 24 {
        format!("{x:e}")
    } else {
        plain
    }
}

/// Check `--costs` before anything runs: each finite and positive (cost 0, the config as
/// it is, is always run), and naming a folder that can exist (`cost-<c>`, written in
/// full decimal: 1e300 takes 301 digits).
pub fn check_costs(costs: &[f64]) -> Result<()> {
    let always = "cost 0, the config as it is, is always run";
    for &c in costs {
        if c.is_nan() {
            bail!("--costs: NaN is not a number ({always})");
        }
        if c.is_infinite() {
            bail!("--costs: {c} is not finite; give finite positive costs ({always})");
        }
        if c <= 0.0 {
            bail!(
                "--costs: {} is not a positive number ({always})",
                short_number(c)
            );
        }
        let name = cost_folder_name(c);
        if name.len() > MAX_FILE_NAME {
            bail!(
                "--costs: {c:e} would be the folder `{}...` of {} bytes, longer than the {} \
                 bytes a file name may have (the cost is written in full decimal); give a cost \
                 with fewer digits",
                &name[..20],
                name.len(),
                MAX_FILE_NAME
            );
        }
    }
    Ok(())
}

/// `cfg` with its environment wrapped in `decision_cost` at `cost` and only its
/// self-triggered methods.
pub fn priced_config(cfg: &ExperimentConfig, cost: f64) -> Result<ExperimentConfig> {
    let mut value = cfg.to_toml_value()?;
    let table = value
        .as_table_mut()
        .context("the canonical config is not a TOML table")?;
    let env = table.remove("env").context("the config has no [env]")?;
    let mut priced = toml::Table::new();
    priced.insert("type".into(), "decision_cost".into());
    priced.insert("cost".into(), toml::Value::Float(cost));
    priced.insert("inner".into(), env);
    table.insert("env".into(), toml::Value::Table(priced));
    // The fixed durations are measured at cost 0 only.
    table.remove("fixed_durations");
    let fixed: Vec<&str> = cfg
        .methods
        .iter()
        .filter(|m| m.duration.fixed_duration().is_some())
        .map(|m| m.name.as_str())
        .collect();
    if let Some(toml::Value::Array(methods)) = table.get_mut("methods") {
        methods.retain(|m| {
            m.get("name")
                .and_then(|n| n.as_str())
                .is_some_and(|n| !fixed.contains(&n))
        });
        if methods.is_empty() {
            bail!(
                "the config has no self-triggered method (every method's duration policy is a \
                 fixed duration)"
            );
        }
    }
    if let Some(name) = table.get_mut("name") {
        *name = format!("{}-cost-{cost}", name.as_str().unwrap_or("experiment")).into();
    }
    let text = toml::to_string(&value).context("writing the priced config")?;
    ExperimentConfig::from_toml(&text)
        .with_context(|| format!("the config with decision cost {cost}"))
}

/// Run (or resume) the study and write its table and figure.
pub fn run_tradeoff(req: &TradeoffRequest) -> Result<TradeoffEnd> {
    check_costs(&req.costs)?;
    let mut costs = vec![0.0];
    for &c in &req.costs {
        if !costs.contains(&c) {
            costs.push(c);
        }
    }
    let configs: Vec<Option<ExperimentConfig>> = costs
        .iter()
        .map(|&cost| {
            (cost != 0.0)
                .then(|| priced_config(req.cfg, cost))
                .transpose()
        })
        .collect::<Result<_>>()?;
    let workload = configs
        .iter()
        .map(|c| c.as_ref().unwrap_or(req.cfg))
        .map(|c| c.workload(c.run_count()))
        .fold(Workload::default(), Workload::then);
    check_workload(
        &workload,
        &WorkloadCheck {
            what: format!(
                "the study of {} at {} costs, {} runs",
                req.cfg.name.as_deref().unwrap_or("the config"),
                costs.len(),
                workload.runs
            ),
            memory_of: "one cost's results, held until they are written, with a learning-curve \
                        point per iteration and the returns of both evaluations, and one \
                        training batch of episodes_per_iteration episodes",
            counts: "--seeds, the config's iterations, episodes_per_iteration or \
                     eval_episodes, or --costs",
            threads: worker_threads(req.threads)?,
            yes: req.yes,
        },
    )?;
    let mut folders = Vec::new();
    for (&cost, priced) in costs.iter().zip(&configs) {
        let cfg = priced.as_ref().unwrap_or(req.cfg);
        let dir = cost_folder(&req.dir, cost);
        if cost == 0.0 && !req.restart && !dir.join(CONFIG_FILE).exists() {
            if let Some(done) = complete_run_folder(cfg)? {
                if !req.quiet {
                    eprintln!(
                        "decision cost 0: {} (a complete run of this config, reused)",
                        done.display()
                    );
                }
                folders.push(CostFolder { cost, dir: done });
                continue;
            }
        }
        if !req.quiet {
            eprintln!("decision cost {cost}: {}", dir.display());
        }
        let run = RunRequest {
            cfg,
            dir: dir.clone(),
            methods: Vec::new(),
            shard: None,
            threads: req.threads,
            quiet: req.quiet,
            restart: req.restart,
            write_results: true,
            command: None,
            progress: None,
        };
        match run_in_folder(&run)? {
            RunEnd::Interrupted(_) => return Ok(TradeoffEnd::Interrupted(dir)),
            RunEnd::Finished { .. } | RunEnd::AlreadyComplete => {}
        }
        folders.push(CostFolder { cost, dir });
    }
    let points = tradeoff_points(&folders)?;
    let title = req.cfg.name.clone().unwrap_or_else(|| "experiment".into());
    Ok(TradeoffEnd::Finished(write_tradeoff(
        &req.dir, &title, &points,
    )?))
}

/// The folder `stps run CONFIG` writes for `cfg` (`results/<name>`: the config file's stem
/// unless the config names itself, relative to the working folder as both commands' default
/// folders are), if it holds a complete run of every method of exactly this config: its
/// config equal to `cfg`, its manifest complete and every run done.
pub fn complete_run_folder(cfg: &ExperimentConfig) -> Result<Option<PathBuf>> {
    let Some(name) = cfg.name.as_deref() else {
        return Ok(None);
    };
    let dir = Path::new("results").join(name);
    let Some(there) = read_folder_config(&dir)? else {
        return Ok(None);
    };
    if first_difference(&there, &cfg.to_toml_value()?).is_some() {
        return Ok(None);
    }
    let Some(manifest) = read_manifest(&dir.join(MANIFEST_FILE))? else {
        return Ok(None);
    };
    let complete = manifest.complete
        && manifest.selection == Selection::default()
        && manifest.runs.len() == cfg.runs().len()
        && manifest.runs.iter().all(|r| r.status == RunStatus::Done);
    Ok(complete.then_some(dir))
}
