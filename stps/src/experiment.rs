//! The experiment loop (the "executor" of gpstps): learn every method on every seed,
//! evaluate the final policies and tabulate them (on the grid of a 1-D task, else on a
//! [slice](mod@crate::slice) through two inputs).
//!
//! Each (method, seed) run is independent ([`crate::config`] says why), so runs are spread
//! over rayon's threads and are bit-identical whatever the thread count. With a
//! [`RunStore`] the loop checkpoints every run after every iteration and records each
//! finished run, so that a killed process, run again on the same folder, continues each
//! run from its last checkpoint and skips finished ones: the results equal those of an
//! uninterrupted run. A stop flag (Ctrl-C) ends every run at its next checkpoint.
//!
//! A run file that cannot be used (damaged, edited, of an older format, or a checkpoint
//! that disagrees with its records, see [`RunStore::checkpoint_disagreement`]) is reported
//! to the observer and its run runs again. An error of the store itself (a full disk, a
//! file of a newer format) is not a failure of the run: it stops every run at its next
//! checkpoint and is the loop's error, the first one met.

use crate::engine::{run_batch, run_batch_chunks, BatchSpec, EpisodeMode};
use crate::env::EnvSpec;
use crate::learner::{Agent, LearnReport};
use crate::policy::TaskInfo;
use crate::rng::purpose;
use crate::stats::mean_std;
use crate::store::{Checkpoint, RunStore, Stored, RUN_FILE_FORMAT};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

pub use crate::config::{ExperimentConfig, MethodConfig, PolicyGrid};
pub use crate::error::ExperimentError;
pub use crate::run::{
    CurvePoint, Evaluation, ExperimentResults, FitFallback, FitTally, PolicyRow, RunFailure, RunId,
    RunResult, RunStatus,
};

/// Something that watches a run: progress bars, logs.
pub trait Observer: Send + Sync {
    /// Called after each iteration of each run (from worker threads).
    fn iteration(&self, method: &str, seed: usize, point: &CurvePoint, report: &LearnReport) {
        let _ = (method, seed, point, report);
    }
    /// Called when a run continues from a checkpoint of `iterations_done` iterations (or
    /// was found finished: then `iterations_done` is all of them).
    fn resumed(&self, method: &str, seed: usize, iterations_done: usize) {
        let _ = (method, seed, iterations_done);
    }
    /// Called when a run ends.
    fn run_finished(&self, method: &str, seed: usize) {
        let _ = (method, seed);
    }
    /// Something the user should know that does not stop the run (a checkpoint that could
    /// not be read, so its run starts again).
    fn warning(&self, message: &str) {
        let _ = message;
    }
}

/// An observer that does nothing.
pub struct NoObserver;
impl Observer for NoObserver {}

/// Observers called in turn.
pub struct Observers(pub Vec<Arc<dyn Observer>>);

impl Observer for Observers {
    fn iteration(&self, method: &str, seed: usize, point: &CurvePoint, report: &LearnReport) {
        for o in &self.0 {
            o.iteration(method, seed, point, report);
        }
    }
    fn resumed(&self, method: &str, seed: usize, iterations_done: usize) {
        for o in &self.0 {
            o.resumed(method, seed, iterations_done);
        }
    }
    fn run_finished(&self, method: &str, seed: usize) {
        for o in &self.0 {
            o.run_finished(method, seed);
        }
    }
    fn warning(&self, message: &str) {
        for o in &self.0 {
            o.warning(message);
        }
    }
}

/// Runs (some of) an experiment's (method, seed) runs; see the module docs.
pub struct Executor<'a> {
    cfg: &'a ExperimentConfig,
    store: Option<RunStore>,
    observer: Arc<dyn Observer>,
    stop: Option<Arc<AtomicBool>>,
}

enum Outcome {
    Done(Box<RunResult>),
    Failed(RunFailure),
    Interrupted,
    /// Stopped by an error of the store ([`Halt`]).
    Halted,
}

/// The first error of the store met by any run, which stops them all.
#[derive(Default)]
struct Halt {
    halted: AtomicBool,
    first: Mutex<Option<ExperimentError>>,
}

impl Halt {
    /// Keep `e` unless an earlier error is kept, and stop every run.
    fn record(&self, e: ExperimentError) {
        let mut first = self.first.lock().unwrap_or_else(|p| p.into_inner());
        if first.is_none() {
            *first = Some(e);
        }
        self.halted.store(true, Ordering::SeqCst);
    }

    fn is_halted(&self) -> bool {
        self.halted.load(Ordering::SeqCst)
    }

    fn take(self) -> Option<ExperimentError> {
        self.first.into_inner().unwrap_or_else(|p| p.into_inner())
    }
}

/// Whether `e` is an error of the results folder (reading or writing its files) rather than
/// of the run: it stops the loop instead of failing the run.
fn is_store_error(e: &ExperimentError) -> bool {
    matches!(
        e,
        ExperimentError::Io { .. } | ExperimentError::Format { .. }
    )
}

impl<'a> Executor<'a> {
    /// An executor for `cfg` that keeps nothing on disk and watches nothing.
    pub fn new(cfg: &'a ExperimentConfig) -> Self {
        Executor {
            cfg,
            store: None,
            observer: Arc::new(NoObserver),
            stop: None,
        }
    }

    /// Checkpoint runs in `store`, and resume them from it.
    pub fn with_store(mut self, store: RunStore) -> Self {
        self.store = Some(store);
        self
    }

    /// Report progress to `observer`.
    pub fn with_observer(mut self, observer: Arc<dyn Observer>) -> Self {
        self.observer = observer;
        self
    }

    /// Stop every run at its next checkpoint once `flag` is set.
    pub fn with_stop_flag(mut self, flag: Arc<AtomicBool>) -> Self {
        self.stop = Some(flag);
        self
    }

    /// Run `runs` (each a method of the config and a seed below `seeds`). Runs finished
    /// in the store are loaded, not re-run; a failed run does not stop the others.
    pub fn run(&self, runs: &[RunId]) -> Result<ExperimentResults, ExperimentError> {
        let cfg = self.cfg;
        cfg.validate()?;
        for id in runs {
            if cfg.method_index(&id.method).is_none() || id.seed >= cfg.seeds {
                return Err(crate::error::ConfigError::whole(format!(
                    "the run {id} is not a run of this config"
                ))
                .into());
            }
        }
        let task = cfg.task()?;
        let tables = Tables {
            grid: cfg.grid(),
            observation_range: cfg.env.make().ok().and_then(|e| e.observation_range()),
        };
        let halt = Halt::default();
        let outcomes: Vec<Outcome> = runs
            .par_iter()
            .map(|id| {
                let outcome = self.run_or_resume(&task, &tables, id, &halt);
                if !matches!(outcome, Outcome::Interrupted | Outcome::Halted) {
                    self.observer.run_finished(&id.method, id.seed);
                }
                outcome
            })
            .collect();
        if let Some(e) = halt.take() {
            return Err(e);
        }
        let mut results = ExperimentResults::default();
        for m in &cfg.methods {
            if runs.iter().any(|r| r.method == m.name) {
                results.methods.push(m.name.clone());
            }
        }
        let mut indexed: Vec<(usize, &RunId, Outcome)> = runs
            .iter()
            .zip(outcomes)
            .map(|(id, o)| (cfg.method_index(&id.method).unwrap_or(usize::MAX), id, o))
            .collect();
        indexed.sort_by_key(|(m, id, _)| (*m, id.seed));
        for (_, id, outcome) in indexed {
            match outcome {
                Outcome::Done(r) => results.runs.push(*r),
                Outcome::Failed(f) => results.failures.push(f),
                Outcome::Interrupted | Outcome::Halted => results.interrupted.push(id.clone()),
            }
        }
        Ok(results)
    }

    fn stopped(&self, halt: &Halt) -> bool {
        halt.is_halted() || self.stop.as_ref().is_some_and(|f| f.load(Ordering::SeqCst))
    }

    fn run_or_resume(&self, task: &TaskInfo, tables: &Tables, id: &RunId, halt: &Halt) -> Outcome {
        let cfg = self.cfg;
        let fail = |e: ExperimentError, iterations_done: usize| {
            if is_store_error(&e) {
                halt.record(e);
                return Outcome::Halted;
            }
            let failure = RunFailure {
                method: id.method.clone(),
                seed: id.seed,
                error: error_chain(&e),
                iterations_done,
            };
            if let Some(store) = &self.store {
                // The failure is reported either way; a store that cannot record it
                // will fail again on the next write.
                let _ = store.save_failure(&failure);
            }
            Outcome::Failed(failure)
        };
        let mut state = match self.start_state(task, id) {
            Ok(Start::Finished(r)) => {
                self.observer.resumed(&id.method, id.seed, cfg.iterations);
                return Outcome::Done(r);
            }
            Ok(Start::From(state)) => state,
            Err(e) => return fail(e, 0),
        };
        if state.iterations_done > 0 {
            self.observer
                .resumed(&id.method, id.seed, state.iterations_done);
        }
        let run_seed = cfg.run_seed(id.seed);
        while state.iterations_done < cfg.iterations {
            if self.stopped(halt) {
                return Outcome::Interrupted;
            }
            let iteration = state.iterations_done;
            if let Err(e) = self.iterate(&mut state, run_seed, iteration) {
                return fail(e, state.iterations_done);
            }
        }
        if self.stopped(halt) {
            return Outcome::Interrupted;
        }
        let finish = || -> Result<RunResult, ExperimentError> {
            let engine_failed = |source| ExperimentError::Engine {
                method: id.method.clone(),
                seed: id.seed,
                iteration: cfg.iterations,
                source,
            };
            let spec = |mode| EvalSpec::of_run(cfg, id.seed, mode);
            let eval_stochastic = evaluate(
                cfg.env.as_ref(),
                &state.agent,
                &spec(EpisodeMode::Stochastic),
            )
            .map_err(engine_failed)?;
            crate::failpoint::hit("evaluation");
            // The states the greedy policy decided at, where the policy slice is held.
            let mut visited: Vec<Vec<f64>> = Vec::new();
            let mut episodes_seen = 0usize;
            let eval_greedy = evaluate_visiting(
                cfg.env.as_ref(),
                &state.agent,
                &spec(EpisodeMode::Greedy),
                |e| {
                    if episodes_seen < crate::slice::SLICE_EPISODES {
                        visited.extend(e.decisions.iter().map(|d| d.observation.clone()));
                    }
                    episodes_seen += 1;
                },
            )
            .map_err(engine_failed)?;
            let tabulation_failed = |source| ExperimentError::Policy {
                method: id.method.clone(),
                part: "action and duration",
                source,
            };
            let policy = match &tables.grid {
                Some(g) => tabulate(&state.agent, g).map_err(tabulation_failed)?,
                None => Vec::new(),
            };
            let policy_slice = crate::slice::tabulate_slice(
                &state.agent,
                task.observation_dim,
                &visited,
                tables.observation_range.as_ref(),
                crate::slice::SLICE_POINTS,
            )
            .map_err(tabulation_failed)?;
            let result = RunResult {
                method: id.method.clone(),
                seed: id.seed,
                curve: state.curve.clone(),
                eval_stochastic,
                eval_greedy,
                policy,
                policy_slice,
                agent: state.agent.clone(),
                last_report: state.last_report.clone(),
                fits: state.fits.clone(),
                fallbacks: state.fallbacks.clone(),
            };
            if let Some(store) = &self.store {
                store.save_result(&result)?;
            }
            Ok(result)
        };
        match finish() {
            Ok(r) => Outcome::Done(Box::new(r)),
            Err(e) => fail(e, state.iterations_done),
        }
    }

    /// A run's starting point: finished, a checkpoint, or fresh policies. A result or a
    /// checkpoint that cannot be used is reported and removed, and the run starts again.
    fn start_state(&self, task: &TaskInfo, id: &RunId) -> Result<Start, ExperimentError> {
        let cfg = self.cfg;
        let method = &cfg.methods[cfg.method_index(&id.method).unwrap_or(0)];
        let task = &TaskInfo {
            seed: cfg.run_seed(id.seed),
            ..task.clone()
        };
        if let Some(store) = &self.store {
            match store.read_result(id)? {
                Stored::Read(r) => return Ok(Start::Finished(Box::new(r))),
                Stored::Damaged(why) => {
                    self.observer
                        .warning(&format!("{id}: {why}; the run runs again"));
                    store.discard_result(id)?;
                }
                Stored::Missing => {}
            }
            store.remove_temporaries(id)?;
            if let Some(state) = self.resume(store, method, task, id)? {
                return Ok(Start::From(state));
            }
        }
        Ok(Start::From(Box::new(RunState {
            id: id.clone(),
            agent: cfg.build_agent(method, task)?,
            learner: cfg.build_learner(method, task)?,
            iterations_done: 0,
            curve: Vec::new(),
            last_report: None,
            fits: FitTally::default(),
            fallbacks: Vec::new(),
        })))
    }

    /// The run's state from its checkpoint, if it has one that can be resumed. One that
    /// cannot (damaged, disagreeing with the config or the run's records, or whose learner
    /// state the learner refuses) is reported and removed: the run starts again, with the
    /// same results, its streams being derived.
    fn resume(
        &self,
        store: &RunStore,
        method: &MethodConfig,
        task: &TaskInfo,
        id: &RunId,
    ) -> Result<Option<Box<RunState>>, ExperimentError> {
        let cfg = self.cfg;
        let why = match store.read_checkpoint(id)? {
            Stored::Missing => return Ok(None),
            Stored::Damaged(why) => why,
            Stored::Read(cp) => match store.checkpoint_disagreement(
                id,
                &cp,
                cfg.iterations,
                cfg.episodes_per_iteration,
            )? {
                Some(why) => why,
                None => {
                    let mut learner = cfg.build_learner(method, task)?;
                    match learner.restore(cp.learner_state) {
                        Ok(()) => {
                            return Ok(Some(Box::new(RunState {
                                id: id.clone(),
                                agent: cp.agent,
                                learner,
                                iterations_done: cp.iterations_done,
                                curve: cp.curve,
                                last_report: cp.last_report,
                                fits: cp.fits,
                                fallbacks: cp.fallbacks,
                            })))
                        }
                        Err(e) => format!("the learner refuses its state ({})", error_chain(&e)),
                    }
                }
            },
        };
        self.observer.warning(&format!(
            "{id}: its checkpoint cannot be resumed: {why}; the run starts again"
        ));
        store.discard_checkpoint(id)?;
        Ok(None)
    }

    /// One iteration: sample a batch, update, record, checkpoint.
    fn iterate(
        &self,
        state: &mut RunState,
        run_seed: u64,
        iteration: usize,
    ) -> Result<(), ExperimentError> {
        let cfg = self.cfg;
        let id = state.id.clone();
        let spec = BatchSpec {
            seed: run_seed,
            iteration: iteration as u64,
            purpose: purpose::TRAIN,
            episodes: cfg.episodes_per_iteration,
            tau_max: cfg.tau_max,
            max_ticks: cfg.max_ticks,
            mode: EpisodeMode::Stochastic,
            episodes_per_start: cfg.episodes_per_start,
        };
        let batch = run_batch(cfg.env.as_ref(), &state.agent, &spec).map_err(|source| {
            ExperimentError::Engine {
                method: id.method.clone(),
                seed: id.seed,
                iteration,
                source,
            }
        })?;
        crate::failpoint::hit("iteration");
        let point = CurvePoint::of(
            iteration,
            (iteration + 1).saturating_mul(cfg.episodes_per_iteration),
            &batch,
        );
        let report = state
            .learner
            .update(&mut state.agent, &batch, iteration)
            .map_err(|source| ExperimentError::Learn {
                method: id.method.clone(),
                seed: id.seed,
                iteration,
                source,
            })?;
        state.fits.add(&report);
        state
            .fallbacks
            .extend(FitFallback::of_report(iteration, &report));
        state.curve.push(point.clone());
        state.last_report = Some(report.clone());
        state.iterations_done = iteration + 1;
        if let Some(store) = &self.store {
            // The record first: a checkpoint then always has the records it agrees with.
            store.save_iteration(&id, &point, &report)?;
            let learner_state = state
                .learner
                .state()
                .map_err(|source| ExperimentError::Learn {
                    method: id.method.clone(),
                    seed: id.seed,
                    iteration,
                    source,
                })?;
            store.save_checkpoint(&Checkpoint {
                format: RUN_FILE_FORMAT,
                method: id.method.clone(),
                seed: id.seed,
                iterations_done: state.iterations_done,
                agent: state.agent.clone(),
                learner_state,
                curve: state.curve.clone(),
                last_report: state.last_report.clone(),
                fits: state.fits.clone(),
                fallbacks: state.fallbacks.clone(),
            })?;
        }
        self.observer
            .iteration(&id.method, id.seed, &point, &report);
        Ok(())
    }
}

/// What the end of a run tabulates its policies on: the 1-D grid of `policy.csv`, or for
/// observations of several inputs a slice through two of them within the task's range.
struct Tables {
    grid: Option<Vec<f64>>,
    observation_range: Option<(Vec<f64>, Vec<f64>)>,
}

enum Start {
    Finished(Box<RunResult>),
    From(Box<RunState>),
}

/// What a run carries from one iteration to the next.
struct RunState {
    id: RunId,
    agent: Agent,
    learner: Box<dyn crate::learner::Learner>,
    iterations_done: usize,
    curve: Vec<CurvePoint>,
    last_report: Option<LearnReport>,
    fits: FitTally,
    fallbacks: Vec<FitFallback>,
}

/// An error with its causes, as one line (`outer: cause: cause`).
pub fn error_chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut s = e.to_string();
    let mut source = e.source();
    while let Some(cause) = source {
        let text = cause.to_string();
        if !s.contains(&text) {
            s.push_str(": ");
            s.push_str(&text);
        }
        source = cause.source();
    }
    s
}

/// Run every method on every seed, in memory (nothing is written). Runs are spread over
/// rayon's threads; a failed run is recorded in [`ExperimentResults::failures`] and does
/// not stop the others.
pub fn run_experiment(
    cfg: &ExperimentConfig,
    observer: Arc<dyn Observer>,
) -> Result<ExperimentResults, ExperimentError> {
    Executor::new(cfg).with_observer(observer).run(&cfg.runs())
}

/// The episodes of a final evaluation: how many, from which streams.
#[derive(Clone, Copy, Debug)]
pub struct EvalSpec {
    /// The run's seed ([`ExperimentConfig::run_seed`]).
    pub run_seed: u64,
    /// Sampled or greedy decisions.
    pub mode: EpisodeMode,
    /// Number of episodes.
    pub episodes: usize,
    /// Longest duration.
    pub tau_max: u32,
    /// Safety cap on ticks per episode.
    pub max_ticks: usize,
}

impl EvalSpec {
    /// The evaluation a run of `cfg` on seed index `seed` makes in `mode`.
    pub fn of_run(cfg: &ExperimentConfig, seed: usize, mode: EpisodeMode) -> Self {
        EvalSpec {
            run_seed: cfg.run_seed(seed),
            mode,
            episodes: cfg.eval_episodes,
            tau_max: cfg.tau_max,
            max_ticks: cfg.max_ticks,
        }
    }
}

/// Evaluate `agent` on fresh episodes of `env`: those of a run's final evaluation when
/// `spec` is [`EvalSpec::of_run`] (so `stps eval` reproduces a run's `eval.csv` row).
/// Episodes are kept only until their return, decisions and ticks are read, so memory
/// grows by those three numbers an episode ([`crate::config::Workload::evaluation`]).
pub fn evaluate(
    env: &dyn EnvSpec,
    agent: &Agent,
    spec: &EvalSpec,
) -> Result<Evaluation, crate::error::EngineError> {
    evaluate_visiting(env, agent, spec, |_| {})
}

/// [`evaluate`], handing each episode to `visit`, in episode order, before it is dropped.
pub fn evaluate_visiting(
    env: &dyn EnvSpec,
    agent: &Agent,
    spec: &EvalSpec,
    mut visit: impl FnMut(&crate::episode::Episode),
) -> Result<Evaluation, crate::error::EngineError> {
    let purpose = match spec.mode {
        EpisodeMode::Stochastic => purpose::EVAL_STOCHASTIC,
        EpisodeMode::Greedy => purpose::EVAL_GREEDY,
    };
    let batch = BatchSpec {
        seed: spec.run_seed,
        iteration: u64::MAX,
        purpose,
        episodes: spec.episodes,
        tau_max: spec.tau_max,
        max_ticks: spec.max_ticks,
        mode: spec.mode,
        episodes_per_start: 1,
    };
    let mut returns = Vec::new();
    let mut decisions = Vec::new();
    let mut ticks = Vec::new();
    run_batch_chunks(env, agent, &batch, |chunk| {
        for e in chunk {
            visit(&e);
            returns.push(e.episode_return);
            decisions.push(e.decisions.len());
            ticks.push(e.len() as f64);
        }
    })?;
    // The statistics of `Evaluation::of`, computed in the same order from the same numbers.
    let (_, std_return) = mean_std(&returns);
    let as_f64: Vec<f64> = decisions.iter().map(|&d| d as f64).collect();
    let (mean_decisions, std_decisions) = mean_std(&as_f64);
    let mean_return = if returns.is_empty() {
        0.0
    } else {
        returns.iter().sum::<f64>() / returns.len() as f64
    };
    Ok(Evaluation {
        mean_return,
        std_return,
        episodes: returns.len(),
        mean_decisions,
        std_decisions,
        mean_ticks: mean_std(&ticks).0,
        returns,
        decisions,
    })
}

/// The agent's policies on a grid of 1-D states.
pub fn tabulate(
    agent: &Agent,
    states: &[f64],
) -> Result<Vec<PolicyRow>, crate::error::PolicyError> {
    states
        .iter()
        .map(|&s| {
            let obs = [s];
            let action = agent.action.mode(&obs)?;
            Ok(PolicyRow {
                state: s,
                p_action1: agent
                    .action
                    .probabilities(&obs)?
                    .and_then(|p| p.get(1).copied()),
                duration_mean: agent.duration.mean(&obs, &action)?,
                duration_std: agent.duration.std(&obs, &action)?,
            })
        })
        .collect()
}
