//! `stps sweep SWEEP.toml`: one base config run at many points, each point the base with
//! some settings changed (`--set` overrides), each point an ordinary results folder, and one
//! table of every point.
//!
//! A sweep file names the base config (relative to the sweep file), overrides for every
//! point (`set`), and axes; the points are every combination of the axes' points, the first
//! axis varying slowest:
//!
//! ```toml
//! config = "../crane-setting2.toml"
//! seeds = 10                      # optional, as --seeds
//! methods = ["gpstps"]            # optional, as --method
//! set = ["eval_episodes=100"]     # optional, applied to every point first
//! goal = 1.44                     # optional: count the seeds whose greedy return reaches it
//! base = { "methods.gpstps.learner.transform.epsilon" = 0.8 }   # the point others are tested against
//!
//! [[axes]]
//! type = "grid"                   # every combination of the values (last key fastest)
//! values = { "methods.gpstps.learner.transform.epsilon" = [0.6, 0.8, 1.0] }
//!
//! [[axes]]
//! type = "zip"                    # the values in step: point k takes the k-th of each
//! values = { iterations = [40, 20], episodes_per_iteration = [25, 50] }
//!
//! [[axes]]
//! type = "random"                 # `draws` points, each value drawn from the seeded stream
//! draws = 8
//! seed = 0
//! values = { "methods.gpstps.duration.gp.noise_floor" = { uniform = [0.1, 0.5] }, "methods.gpstps.learner.replay_batches" = [0, 1, 2] }
//! ```
//!
//! The keys of an axis are taken in the order of their names. A random axis draws each
//! value from a list (`[...]`, one element with equal probability), `uniform = [lo, hi]`,
//! `log_uniform = [lo, hi]` or `integers = [lo, hi]` (both ends included), in key order,
//! draw by draw, from a ChaCha12 stream of its `seed`.

use crate::inputs::config_as_run;
use crate::lifecycle::{check_methods, run_in_folder, RunEnd, RunRequest};
use crate::overrides::{inline_value, Override};
use crate::progress::ProgressObserver;
use crate::slurm::shell_quote;
use crate::workers::{check_workload, worker_threads, WorkloadCheck};
use anyhow::{bail, Context, Result};
use gpstps_analysis::sweep::{write_sweep_table, SweepPoint, SweepTable};
use gpstps_core::config::{ExperimentConfig, Workload};
use gpstps_core::shard::ShardSpec;
use gpstps_core::StpsRng;
use rand::{RngExt, SeedableRng};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A sweep file (see the module documentation).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// The base config, relative to the sweep file's folder.
    pub config: PathBuf,
    /// Seeds of every point (default: the config's).
    #[serde(default)]
    pub seeds: Option<usize>,
    /// Run only these methods of the config (default: every method).
    #[serde(default)]
    pub methods: Vec<String>,
    /// Overrides applied to every point before its own, as `--set` takes them.
    #[serde(default)]
    pub set: Vec<String>,
    /// A greedy return: the table counts the seeds that reach it.
    #[serde(default)]
    pub goal: Option<f64>,
    /// The swept values of the point every other point is tested against (default: the
    /// first point).
    #[serde(default)]
    pub base: Option<toml::Table>,
    /// Swept keys whose points the table pools into one row (e.g. `base_seed`: the seeds
    /// of every base seed together).
    #[serde(default)]
    pub pool: Vec<String>,
    /// The axes.
    pub axes: Vec<Axis>,
}

/// One axis of a sweep.
#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Axis {
    /// Every combination of the values of its keys.
    Grid {
        /// Per key, its values.
        values: toml::Table,
    },
    /// The values of its keys in step (all lists of one length).
    Zip {
        /// Per key, its values.
        values: toml::Table,
    },
    /// `draws` points, each key's value drawn from a list or a range.
    Random {
        /// Points drawn.
        draws: usize,
        /// Seed of the draws' stream.
        seed: u64,
        /// Per key, a list or `{ uniform | log_uniform | integers = [lo, hi] }`.
        values: toml::Table,
    },
}

/// The most points a sweep may have (each is a results folder).
pub const MAX_POINTS: usize = 100_000;

/// One point of a sweep: its name (its folder's) and its overrides.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// `p00`, `p01`, ... (as many digits as the last index needs, at least 2).
    pub name: String,
    /// The swept settings of the point, in axis order.
    pub overrides: Vec<Override>,
}

/// What `stps sweep` is asked to do.
pub struct SweepRequest<'a> {
    /// The sweep file.
    pub sweep: &'a Path,
    /// The sweep folder (default: `results/<sweep file stem>`).
    pub out: Option<PathBuf>,
    /// `--threads`.
    pub threads: Option<usize>,
    /// `--shard`: the I-th of N slices of every point's runs.
    pub shard: Option<ShardSpec>,
    /// `--restart`.
    pub restart: bool,
    /// No progress bar.
    pub quiet: bool,
    /// A line per point and per finished run (`--verbose`).
    pub verbose: bool,
    /// `--yes`.
    pub yes: bool,
}

/// How a sweep ended.
#[derive(Debug)]
pub enum SweepEnd {
    /// Every point finished (and, unsharded, the table was written: these files).
    Finished {
        /// Files written.
        files: Vec<PathBuf>,
        /// Whether some run failed.
        failures: bool,
    },
    /// Stopped by Ctrl-C at this point.
    Interrupted(String),
}

fn axis_error(index: usize, key: Option<&str>, message: impl std::fmt::Display) -> anyhow::Error {
    match key {
        Some(k) => anyhow::anyhow!("field `axes[{index}].values.{k}`: {message}"),
        None => anyhow::anyhow!("field `axes[{index}]`: {message}"),
    }
}

fn check_key(index: usize, key: &str) -> Result<()> {
    format!("{key}=0")
        .parse::<Override>()
        .map(drop)
        .map_err(|e| axis_error(index, Some(key), e.message))
}

fn list<'a>(index: usize, key: &str, value: &'a toml::Value) -> Result<&'a Vec<toml::Value>> {
    match value {
        toml::Value::Array(items) if !items.is_empty() => Ok(items),
        toml::Value::Array(_) => Err(axis_error(index, Some(key), "needs at least one value")),
        _ => Err(axis_error(
            index,
            Some(key),
            "expected a list of values, e.g. `[0.5, 0.8]`",
        )),
    }
}

/// A value of a random axis.
enum Draw<'a> {
    Choice(&'a [toml::Value]),
    Uniform(f64, f64),
    LogUniform(f64, f64),
    Integers(i64, i64),
}

fn draw_spec<'a>(index: usize, key: &str, value: &'a toml::Value) -> Result<Draw<'a>> {
    if let toml::Value::Array(_) = value {
        return Ok(Draw::Choice(list(index, key, value)?));
    }
    let bad = |m: &str| axis_error(index, Some(key), m);
    let Some(table) = value.as_table().filter(|t| t.len() == 1) else {
        return Err(bad(
            "expected a list, or one of `{ uniform = [lo, hi] }`, `{ log_uniform = [lo, hi] }`, \
             `{ integers = [lo, hi] }`",
        ));
    };
    let (kind, range) = table.iter().next().ok_or_else(|| bad("empty table"))?;
    let ends = range.as_array().filter(|a| a.len() == 2);
    let floats = || -> Result<(f64, f64)> {
        let e = ends.ok_or_else(|| bad("expected `[lo, hi]`"))?;
        let f = |v: &toml::Value| {
            v.as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .filter(|f| f.is_finite())
        };
        match (f(&e[0]), f(&e[1])) {
            (Some(lo), Some(hi)) if lo <= hi => Ok((lo, hi)),
            _ => Err(bad("expected finite numbers `[lo, hi]` with lo <= hi")),
        }
    };
    match kind.as_str() {
        "uniform" => floats().map(|(lo, hi)| Draw::Uniform(lo, hi)),
        "log_uniform" => match floats()? {
            (lo, hi) if lo > 0.0 => Ok(Draw::LogUniform(lo, hi)),
            _ => Err(bad("log_uniform needs 0 < lo <= hi")),
        },
        "integers" => {
            let e = ends.ok_or_else(|| bad("expected `[lo, hi]`"))?;
            match (e[0].as_integer(), e[1].as_integer()) {
                (Some(lo), Some(hi)) if lo <= hi => Ok(Draw::Integers(lo, hi)),
                _ => Err(bad("expected integers `[lo, hi]` with lo <= hi")),
            }
        }
        other => Err(bad(&format!(
            "unknown range `{other}`: expected uniform, log_uniform or integers"
        ))),
    }
}

fn draw(rng: &mut StpsRng, spec: &Draw) -> toml::Value {
    match *spec {
        Draw::Choice(items) => items[rng.random_range(0..items.len() as u64) as usize].clone(),
        Draw::Uniform(lo, hi) => toml::Value::Float(lo + rng.random::<f64>() * (hi - lo)),
        Draw::LogUniform(lo, hi) => {
            let (a, b) = (lo.ln(), hi.ln());
            toml::Value::Float((a + rng.random::<f64>() * (b - a)).exp().clamp(lo, hi))
        }
        Draw::Integers(lo, hi) => toml::Value::Integer(rng.random_range(lo..=hi)),
    }
}

/// The points of one axis, each a list of overrides.
fn axis_points(index: usize, axis: &Axis) -> Result<Vec<Vec<Override>>> {
    let values = match axis {
        Axis::Grid { values } | Axis::Zip { values } | Axis::Random { values, .. } => values,
    };
    if values.is_empty() {
        return Err(axis_error(index, None, "`values` names no key"));
    }
    for key in values.keys() {
        check_key(index, key)?;
    }
    match axis {
        Axis::Grid { values } => {
            let mut points = vec![Vec::new()];
            for (key, v) in values {
                let items = list(index, key, v)?;
                if points.len().saturating_mul(items.len()) > MAX_POINTS {
                    return Err(axis_error(
                        index,
                        None,
                        format!("the grid makes more than {MAX_POINTS} points"),
                    ));
                }
                points = points
                    .into_iter()
                    .flat_map(|p: Vec<Override>| {
                        items.iter().map(move |item| {
                            let mut q = p.clone();
                            q.push(Override::new(key, item.clone()));
                            q
                        })
                    })
                    .collect();
            }
            Ok(points)
        }
        Axis::Zip { values } => {
            let lists: Vec<(&String, &Vec<toml::Value>)> = values
                .iter()
                .map(|(k, v)| list(index, k, v).map(|l| (k, l)))
                .collect::<Result<_>>()?;
            let n = lists[0].1.len();
            if let Some((k, l)) = lists.iter().find(|(_, l)| l.len() != n) {
                return Err(axis_error(
                    index,
                    Some(k),
                    format!(
                        "has {} values, `{}` has {n}: a zip axis takes its lists in step",
                        l.len(),
                        lists[0].0
                    ),
                ));
            }
            Ok((0..n)
                .map(|i| {
                    lists
                        .iter()
                        .map(|(k, l)| Override::new(k, l[i].clone()))
                        .collect()
                })
                .collect())
        }
        Axis::Random {
            draws,
            seed,
            values,
        } => {
            if *draws == 0 || *draws > MAX_POINTS {
                return Err(anyhow::anyhow!(
                    "field `axes[{index}].draws`: must be between 1 and {MAX_POINTS}"
                ));
            }
            let specs: Vec<(&String, Draw)> = values
                .iter()
                .map(|(k, v)| draw_spec(index, k, v).map(|d| (k, d)))
                .collect::<Result<_>>()?;
            let mut rng = StpsRng::seed_from_u64(*seed);
            Ok((0..*draws)
                .map(|_| {
                    specs
                        .iter()
                        .map(|(k, spec)| Override::new(k, draw(&mut rng, spec)))
                        .collect()
                })
                .collect())
        }
    }
}

/// Every point of the sweep: the product of its axes, the first slowest.
pub fn points(sweep: &SweepFile) -> Result<Vec<Point>> {
    if sweep.axes.is_empty() {
        bail!("field `axes`: a sweep needs at least one axis");
    }
    let mut all: Vec<Vec<Override>> = vec![Vec::new()];
    for (i, axis) in sweep.axes.iter().enumerate() {
        let these = axis_points(i, axis)?;
        let count = all.len().checked_mul(these.len());
        if count.is_none_or(|c| c > MAX_POINTS) {
            bail!("the axes make more than {MAX_POINTS} points");
        }
        all = all
            .into_iter()
            .flat_map(|p| {
                these.iter().map(move |q| {
                    let mut r = p.clone();
                    r.extend(q.iter().cloned());
                    r
                })
            })
            .collect();
    }
    let digits = (all.len().saturating_sub(1)).to_string().len().max(2);
    Ok(all
        .into_iter()
        .enumerate()
        .map(|(i, overrides)| Point {
            name: format!("p{i:0digits$}"),
            overrides,
        })
        .collect())
}

/// The index of the base point: the one whose swept values include every value of `base`
/// (or the first of several that differ only in the `pool` keys, which share a row).
fn base_index(points: &[Point], base: Option<&toml::Table>, pool: &[String]) -> Result<usize> {
    let Some(base) = base else { return Ok(0) };
    let matches: Vec<usize> = points
        .iter()
        .enumerate()
        .filter(|(_, p)| {
            base.iter().all(|(k, v)| {
                p.overrides
                    .iter()
                    .rev()
                    .find(|o| o.key == *k)
                    .is_some_and(|o| same_value(&o.value, v))
            })
        })
        .map(|(i, _)| i)
        .collect();
    let unpooled = |i: usize| -> Vec<String> {
        points[i]
            .overrides
            .iter()
            .filter(|o| !pool.contains(&o.key))
            .map(Override::argument)
            .collect()
    };
    if let Some(&first) = matches.first() {
        if matches.iter().all(|&i| unpooled(i) == unpooled(first)) {
            return Ok(first);
        }
    }
    match matches.as_slice() {
        [] => bail!("field `base`: no point has these values"),
        many => bail!(
            "field `base`: {} points have these values ({}); name more of the swept keys",
            many.len(),
            many.iter()
                .map(|&i| points[i].name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// Equal values, an integer equal to the same float.
fn same_value(a: &toml::Value, b: &toml::Value) -> bool {
    match (a, b) {
        (toml::Value::Integer(i), toml::Value::Float(f))
        | (toml::Value::Float(f), toml::Value::Integer(i)) => *i as f64 == *f,
        _ => a == b,
    }
}

/// Read a sweep file.
pub fn read_sweep(path: &Path) -> Result<SweepFile> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    toml::from_str(&text).with_context(|| format!("in {}", path.display()))
}

/// The base config's path: the sweep file's `config`, relative to the sweep file.
fn base_config(path: &Path, sweep: &SweepFile) -> PathBuf {
    match path.parent() {
        Some(dir) if sweep.config.is_relative() => dir.join(&sweep.config),
        _ => sweep.config.clone(),
    }
}

/// A sweep, read and checked: every point's config, ready to run.
pub struct PlannedSweep {
    /// The base config's path.
    pub config: PathBuf,
    /// The sweep file.
    pub file: SweepFile,
    /// The overrides of every point.
    pub common: Vec<Override>,
    /// The points.
    pub points: Vec<Point>,
    /// Each point's config as run.
    pub configs: Vec<ExperimentConfig>,
    /// The base point.
    pub base: usize,
}

/// Read a sweep and build every point's config; every point that cannot be run is
/// reported (all of them, each with its overrides) before anything runs.
pub fn plan(path: &Path) -> Result<PlannedSweep> {
    let file = read_sweep(path)?;
    let config = base_config(path, &file);
    let common: Vec<Override> = file
        .set
        .iter()
        .enumerate()
        .map(|(i, s)| {
            s.parse::<Override>()
                .map_err(|e| anyhow::anyhow!("in {}: field `set[{i}]`: {e}", path.display()))
        })
        .collect::<Result<_>>()?;
    let points = points(&file).with_context(|| format!("in {}", path.display()))?;
    for (i, key) in file.pool.iter().enumerate() {
        if !points
            .iter()
            .any(|p| p.overrides.iter().any(|o| o.key == *key))
        {
            bail!(
                "in {}: field `pool[{i}]`: `{key}` is not a swept key",
                path.display()
            );
        }
    }
    let base = base_index(&points, file.base.as_ref(), &file.pool)
        .with_context(|| format!("in {}", path.display()))?;
    if file.seeds == Some(0) {
        bail!("in {}: field `seeds`: must be at least 1", path.display());
    }
    let mut configs = Vec::new();
    let mut errors = Vec::new();
    for p in &points {
        let overrides: Vec<Override> = common.iter().chain(&p.overrides).cloned().collect();
        match config_as_run(&config, &overrides, file.seeds)
            .and_then(|cfg| check_methods(&cfg, &file.methods).map(|()| cfg))
        {
            Ok(cfg) => configs.push(cfg),
            Err(e) => errors.push(format!("point {} ({}): {e:#}", p.name, point_text(p))),
        }
    }
    if !errors.is_empty() {
        bail!(
            "{} of the {} points of {} cannot run (nothing was run):\n  {}",
            errors.len(),
            points.len(),
            path.display(),
            errors.join("\n  ")
        );
    }
    Ok(PlannedSweep {
        config,
        file,
        common,
        points,
        configs,
        base,
    })
}

/// A point's overrides as `--set` arguments.
fn point_text(p: &Point) -> String {
    p.overrides
        .iter()
        .map(|o| format!("--set {}", o.argument()))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Whether `path` is a sweep file (a TOML file with `axes`) rather than a config.
pub fn is_sweep_file(path: &Path) -> bool {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| t.parse::<toml::Table>().ok())
        .is_some_and(|t| t.contains_key("axes"))
}

/// Every point has at least `shards` runs (a shard needs a run of every point).
pub fn check_shard_count(plan: &PlannedSweep, shards: usize) -> Result<()> {
    for (p, cfg) in plan.points.iter().zip(&plan.configs) {
        let runs = plan.selected_runs(cfg);
        if shards as u128 > runs {
            bail!(
                "{shards} shards: point {} has {runs} runs, fewer than the shards (each shard \
                 needs a run of every point)",
                p.name
            );
        }
    }
    Ok(())
}

/// The points of a checked sweep, one line each (name, runs, overrides), then the total.
pub fn plan_listing(plan: &PlannedSweep) -> String {
    let mut out = format!("base config {}\n", plan.config.display());
    let mut total = 0u128;
    for (i, (p, cfg)) in plan.points.iter().zip(&plan.configs).enumerate() {
        let runs = plan.selected_runs(cfg);
        total = total.saturating_add(runs);
        let base = if i == plan.base { " (base)" } else { "" };
        out.push_str(&format!(
            "{}{base}: {runs} runs: {}\n",
            p.name,
            point_text(p)
        ));
    }
    out.push_str(&format!(
        "{} points, {total} runs; every point's config is valid\n",
        plan.points.len()
    ));
    out
}

/// The default sweep folder: `results/<sweep file stem>`.
fn default_out(sweep: &Path) -> Result<PathBuf> {
    crate::inputs::default_folder(sweep, "")
}

impl PlannedSweep {
    /// The `stps run` command line that makes point `i`'s folder `dir`.
    fn run_command(&self, i: usize, dir: &Path, shard: Option<ShardSpec>) -> Vec<String> {
        let program = std::env::args().next().unwrap_or_else(|| "stps".into());
        let mut c = vec![program, "run".into(), self.config.display().to_string()];
        for o in self.common.iter().chain(&self.points[i].overrides) {
            c.push("--set".into());
            c.push(o.argument());
        }
        if let Some(s) = self.file.seeds {
            c.extend(["--seeds".into(), s.to_string()]);
        }
        for m in &self.file.methods {
            c.extend(["--method".into(), m.clone()]);
        }
        if let Some(s) = shard {
            c.extend(["--shard".into(), s.to_string()]);
        }
        c.extend(["--out".into(), dir.display().to_string()]);
        c
    }

    fn selected_runs(&self, cfg: &ExperimentConfig) -> u128 {
        let chosen = cfg
            .methods
            .iter()
            .filter(|m| self.file.methods.is_empty() || self.file.methods.contains(&m.name))
            .count();
        (chosen as u128).saturating_mul(cfg.seeds as u128)
    }
}

/// One process's share of a sweep (every point's runs, or with `shards` one shard's share
/// of each point's) as a workload, and each point's share of runs and their iterations.
pub fn sweep_share(plan: &PlannedSweep, shards: Option<usize>) -> (Workload, Vec<(u64, u64)>) {
    let mut workload = Workload::default();
    let mut shares = Vec::with_capacity(plan.configs.len());
    for cfg in &plan.configs {
        let runs = plan.selected_runs(cfg);
        let share = match shards {
            Some(n) => runs.div_ceil(n as u128),
            None => runs,
        };
        workload = workload.then(cfg.workload(share));
        let share = u64::try_from(share).unwrap_or(u64::MAX);
        shares.push((share, share.saturating_mul(cfg.iterations as u64)));
    }
    (workload, shares)
}

/// How a sweep's workload is checked ([`check_workload`]): `what` names it.
pub fn sweep_check(what: String, threads: usize, yes: bool) -> WorkloadCheck {
    WorkloadCheck {
        what,
        memory_of: "one point's runs' results, held until they are written, and one \
                    training batch",
        counts: "seeds, iterations, episodes_per_iteration, eval_episodes or the points",
        threads,
        yes,
    }
}

/// Run (or resume) every point of a sweep, then write its table.
pub fn run_sweep(req: &SweepRequest) -> Result<SweepEnd> {
    let plan = plan(req.sweep)?;
    let out = match &req.out {
        Some(d) => d.clone(),
        None => default_out(req.sweep)?,
    };
    // Everything is checked before the first point runs.
    if let Some(s) = req.shard {
        check_shard_count(&plan, s.count).with_context(|| format!("--shard {s}"))?;
    }
    let threads = worker_threads(req.threads)?;
    let (workload, shares) = sweep_share(&plan, req.shard.map(|s| s.count));
    check_workload(
        &workload,
        &sweep_check(
            format!(
                "{}, {} points, {} runs",
                req.sweep.display(),
                plan.points.len(),
                workload.runs
            ),
            threads,
            req.yes,
        ),
    )?;
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let mut failures = false;
    let (runs, iterations) = shares.iter().fold((0u64, 0u64), |(r, n), (pr, pn)| {
        (r.saturating_add(*pr), n.saturating_add(*pn))
    });
    let bar = Arc::new(ProgressObserver::for_sweep(
        iterations,
        plan.points.len(),
        runs,
        &crate::inputs::config_stem(req.sweep),
        req.quiet,
        req.verbose,
    ));
    for (i, (p, cfg)) in plan.points.iter().zip(&plan.configs).enumerate() {
        let dir = out.join(&p.name);
        bar.start_point(i, &p.name);
        if req.verbose && !req.quiet {
            let settings = if p.overrides.is_empty() {
                "the base config".to_string()
            } else {
                point_text(p)
            };
            bar.suspend(|| {
                eprintln!(
                    "point {} ({} of {}): {settings}",
                    p.name,
                    i + 1,
                    plan.points.len()
                )
            });
        }
        let run = RunRequest {
            cfg,
            dir: dir.clone(),
            methods: plan.file.methods.clone(),
            shard: req.shard,
            threads: req.threads,
            quiet: req.quiet,
            restart: req.restart,
            write_results: req.shard.is_none(),
            command: Some(plan.run_command(i, &dir, req.shard)),
            progress: Some(bar.clone()),
        };
        match run_in_folder(&run).with_context(|| format!("point {}", p.name))? {
            RunEnd::Interrupted(_) => return Ok(SweepEnd::Interrupted(p.name.clone())),
            RunEnd::AlreadyComplete => bar.point_complete(shares[i].0, cfg.iterations as u64),
            RunEnd::Finished { results, .. } => {
                for f in &results.failures {
                    failures = true;
                    bar.suspend(|| {
                        eprintln!(
                            "run failed: point {} {} seed {}: {}",
                            p.name, f.method, f.seed, f.error
                        )
                    });
                }
            }
        }
    }
    bar.finish();
    if req.shard.is_some() {
        return Ok(SweepEnd::Finished {
            files: Vec::new(),
            failures,
        });
    }
    let (points, base) = table_rows(&plan, &out);
    let table = SweepTable {
        points,
        base,
        goal: plan.file.goal,
        title: format!("Sweep: {}", crate::inputs::config_stem(req.sweep)),
        pooled: plan.file.pool.clone(),
        ..SweepTable::default()
    };
    let files = write_sweep_table(&out, &table)
        .with_context(|| format!("writing the table of {}", out.display()))?;
    Ok(SweepEnd::Finished { files, failures })
}

/// The table's rows: one per point, or with `pool`, one per group of points that differ only
/// in the pooled keys (in order of their first point); and the row of the base point.
fn table_rows(plan: &PlannedSweep, out: &Path) -> (Vec<SweepPoint>, usize) {
    let pooled = |o: &Override| plan.file.pool.contains(&o.key);
    let mut rows: Vec<(Vec<String>, SweepPoint)> = Vec::new();
    let mut base = 0;
    for (i, p) in plan.points.iter().enumerate() {
        let settings: Vec<(String, String)> = p
            .overrides
            .iter()
            .filter(|o| !pooled(o))
            .map(|o| (o.key.clone(), inline_value(&o.value)))
            .collect();
        let key: Vec<String> = settings.iter().map(|(k, v)| format!("{k}={v}")).collect();
        let row = match rows.iter().position(|(k, _)| *k == key) {
            Some(r) => {
                let point = &mut rows[r].1;
                point.name.push('+');
                point.name.push_str(&p.name);
                point.dirs.push(out.join(&p.name));
                r
            }
            None => {
                rows.push((
                    key,
                    SweepPoint {
                        name: p.name.clone(),
                        dirs: vec![out.join(&p.name)],
                        settings,
                    },
                ));
                rows.len() - 1
            }
        };
        if i == plan.base {
            base = row;
        }
    }
    (rows.into_iter().map(|(_, p)| p).collect(), base)
}

/// The command that resumes an interrupted sweep.
pub fn resume_command(req: &SweepRequest) -> String {
    let mut c = format!(
        "stps sweep {}",
        shell_quote(&req.sweep.display().to_string())
    );
    if let Some(out) = &req.out {
        c.push_str(&format!(
            " --out {}",
            shell_quote(&out.display().to_string())
        ));
    }
    if let Some(s) = req.shard {
        c.push_str(&format!(" --shard {s}"));
    }
    if req.yes {
        c.push_str(" --yes");
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sweep(text: &str) -> Result<Vec<Point>> {
        points(&toml::from_str::<SweepFile>(text)?)
    }

    fn args(p: &Point) -> Vec<String> {
        p.overrides.iter().map(Override::argument).collect()
    }

    #[test]
    fn grid_zip_and_random_axes() {
        let ps = sweep(
            r#"
config = "x.toml"
[[axes]]
type = "grid"
values = { b = [1, 2], a = ["x", "y", "z"] }
[[axes]]
type = "zip"
values = { c = [0.5, 0.25], d = [true, false] }
"#,
        )
        .unwrap();
        // 3 x 2 grid (keys in name order, the last fastest), then the zip of 2: 12 points.
        assert_eq!(ps.len(), 12);
        assert_eq!(ps[0].name, "p00");
        assert_eq!(ps[11].name, "p11");
        assert_eq!(args(&ps[0]), ["a=\"x\"", "b=1", "c=0.5", "d=true"]);
        assert_eq!(args(&ps[1]), ["a=\"x\"", "b=1", "c=0.25", "d=false"]);
        assert_eq!(args(&ps[2]), ["a=\"x\"", "b=2", "c=0.5", "d=true"]);
        assert_eq!(args(&ps[11]), ["a=\"z\"", "b=2", "c=0.25", "d=false"]);

        let text = r#"
config = "x.toml"
[[axes]]
type = "random"
draws = 200
seed = 4
values = { u = { uniform = [1, 3] }, l = { log_uniform = [0.01, 1.0] }, i = { integers = [-2, 2] }, c = ["p", "q"] }
"#;
        let ps = sweep(text).unwrap();
        assert_eq!(ps.len(), 200);
        assert_eq!(ps[0].name, "p000");
        // Seeded: the same points again.
        assert_eq!(ps, sweep(text).unwrap());
        let column = |key: &str| -> Vec<toml::Value> {
            ps.iter()
                .map(|p| {
                    p.overrides
                        .iter()
                        .find(|o| o.key == key)
                        .unwrap()
                        .value
                        .clone()
                })
                .collect()
        };
        let u: Vec<f64> = column("u").iter().map(|v| v.as_float().unwrap()).collect();
        assert!(u.iter().all(|x| (1.0..3.0).contains(x)));
        let l: Vec<f64> = column("l").iter().map(|v| v.as_float().unwrap()).collect();
        assert!(l.iter().all(|x| (0.01..=1.0).contains(x)));
        // Log-uniform: about half the draws below the geometric midpoint 0.1.
        let low = l.iter().filter(|&&x| x < 0.1).count();
        assert!((70..130).contains(&low), "{low}");
        let i: Vec<i64> = column("i")
            .iter()
            .map(|v| v.as_integer().unwrap())
            .collect();
        for k in -2..=2 {
            assert!(i.contains(&k), "{k} never drawn");
        }
        assert!(i.iter().all(|k| (-2..=2).contains(k)));
        let c = column("c");
        assert!(c.contains(&toml::Value::String("p".into())));
        assert!(c.contains(&toml::Value::String("q".into())));
    }

    #[test]
    fn bad_axes_are_named() {
        let err = |text: &str| format!("{:#}", sweep(text).unwrap_err());
        let e = err("config = \"x\"\n[[axes]]\ntype = \"zip\"\nvalues = { a = [1, 2], b = [1] }\n");
        assert!(
            e.contains("field `axes[0].values.b`: has 1 values, `a` has 2"),
            "{e}"
        );
        let e = err("config = \"x\"\n[[axes]]\ntype = \"grid\"\nvalues = { a = [] }\n");
        assert!(
            e.contains("`axes[0].values.a`: needs at least one value"),
            "{e}"
        );
        let e = err("config = \"x\"\n[[axes]]\ntype = \"grid\"\nvalues = { \"a..b\" = [1] }\n");
        assert!(
            e.contains("`axes[0].values.a..b`") && e.contains("not a dotted path"),
            "{e}"
        );
        let e = err("config = \"x\"\n[[axes]]\ntype = \"random\"\ndraws = 2\nseed = 0\nvalues = { a = { normal = [0, 1] } }\n");
        assert!(e.contains("unknown range `normal`"), "{e}");
        let e = err("config = \"x\"\n[[axes]]\ntype = \"random\"\ndraws = 2\nseed = 0\nvalues = { a = { uniform = [2, 1] } }\n");
        assert!(e.contains("lo <= hi"), "{e}");
        let e = err("config = \"x\"\n[[axes]]\ntype = \"grid\"\nvalue = { a = [1] }\n");
        assert!(e.contains("value"), "{e}");
        let e = err("config = \"x\"\naxes = []\n");
        assert!(e.contains("at least one axis"), "{e}");
    }

    #[test]
    fn the_base_point_is_found_by_its_values() {
        let file: SweepFile = toml::from_str(
            "config = \"x\"\nbase = { a = 2 }\n[[axes]]\ntype = \"grid\"\nvalues = { a = [1.0, 2.0], b = [3, 4] }\n",
        )
        .unwrap();
        let ps = points(&file).unwrap();
        let e = base_index(&ps, file.base.as_ref(), &[])
            .unwrap_err()
            .to_string();
        assert!(e.contains("2 points have these values (p02, p03)"), "{e}");
        let mut base = toml::Table::new();
        base.insert("a".into(), toml::Value::Integer(2));
        base.insert("b".into(), toml::Value::Integer(3));
        assert_eq!(base_index(&ps, Some(&base), &[]).unwrap(), 2);
        // Points that differ only in a pooled key share a row: the first is the base.
        let pool = ["b".to_string()];
        assert_eq!(base_index(&ps, file.base.as_ref(), &pool).unwrap(), 2);
        base.insert("b".into(), toml::Value::Integer(5));
        assert!(base_index(&ps, Some(&base), &[]).is_err());
        assert_eq!(base_index(&ps, None, &[]).unwrap(), 0);
    }
}
