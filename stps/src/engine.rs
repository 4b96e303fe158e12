//! The self-triggered episode engine.
//!
//! Gating (docs/engine.md): o_t = 1 iff tau_{t-1} = 1, and o_1 = 1. At a decision the
//! action policy samples a_t ~ pi_a(a | s_t) and the duration policy
//! tau_t ~ pi_tau(tau | s_t) (or pi_tau(tau | s_t, a_t)) in [1, tau_max] (the policies
//! round and clip; a duration outside that range is an error that names the tick, not
//! silently clipped here). Between decisions the action is held and tau counts down by one
//! a tick; the observation is not shown to the policies. The environment is
//! stepped once per tick and told where in its segment the tick lies.

use crate::env::{EnvSpec, Environment, TickContext};
use crate::episode::{Decision, Episode, Tick};
use crate::error::EngineError;
use crate::learner::Agent;
use crate::rng::{derive_seed, purpose, stream_rng, StpsRng};
use rand::Rng;
use rayon::prelude::*;

/// How policies choose at decisions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EpisodeMode {
    /// Sample actions and durations (exploration, learning).
    Stochastic,
    /// The action mode and the rounded mean duration (greedy evaluation).
    Greedy,
}

/// Run one episode of `env` under `agent`.
///
/// `episode` is the index used in error messages; `max_ticks` is a safety cap
/// on top of the environment's own truncation (the episode is marked truncated
/// when it is reached). The environment is reset with a seed drawn from `rng`.
pub fn run_episode(
    env: &mut dyn Environment,
    agent: &Agent,
    tau_max: u32,
    max_ticks: usize,
    mode: EpisodeMode,
    rng: &mut StpsRng,
    episode: usize,
) -> Result<Episode, EngineError> {
    let reset_seed = own_reset_seed(rng);
    run_episode_from(
        env, agent, tau_max, max_ticks, mode, reset_seed, rng, episode,
    )
}

/// The reset seed an episode draws from its own stream (the first draw).
fn own_reset_seed(rng: &mut StpsRng) -> u64 {
    derive_seed(rng.next_u64(), &[purpose::ENV])
}

/// [`run_episode`] with the environment reset from `reset_seed` instead of a
/// seed drawn from `rng`; `rng` then drives only the policies. Episodes with
/// the same `reset_seed` share their start (and, for stochastic tasks, the
/// environment's noise stream), whatever the policies do.
#[allow(clippy::too_many_arguments)]
pub fn run_episode_from(
    env: &mut dyn Environment,
    agent: &Agent,
    tau_max: u32,
    max_ticks: usize,
    mode: EpisodeMode,
    reset_seed: u64,
    rng: &mut StpsRng,
    episode: usize,
) -> Result<Episode, EngineError> {
    if tau_max == 0 {
        return Err(EngineError::Config("tau_max must be at least 1".into()));
    }
    let observation_dim = env.observation_dim();
    let mut observation = env
        .try_reset(reset_seed)
        .map_err(|source| EngineError::Env {
            episode,
            tick: 0,
            source,
        })?;
    check_observation(&observation, observation_dim, episode, 0)?;
    let mut ticks = Vec::new();
    let mut decisions = Vec::new();
    let mut episode_return = 0.0;
    let mut terminated = false;
    let mut truncated = false;
    let mut held = None;
    let mut remaining: u32 = 0;
    let mut segment_duration: u32 = 0;
    let duration_offset = match mode {
        EpisodeMode::Stochastic => {
            agent
                .duration
                .episode_offset(rng)
                .map_err(|source| EngineError::PolicyFailed {
                    episode,
                    tick: 0,
                    part: "duration",
                    source,
                })?
        }
        EpisodeMode::Greedy => 0.0,
    };
    for tick in 0..max_ticks {
        let decision = remaining <= 1 || held.is_none();
        if decision {
            let failed = |part: &'static str| {
                move |source| EngineError::PolicyFailed {
                    episode,
                    tick,
                    part,
                    source,
                }
            };
            let action = match mode {
                EpisodeMode::Stochastic => agent.action.sample(&observation, rng),
                EpisodeMode::Greedy => agent.action.mode(&observation),
            }
            .map_err(failed("action"))?;
            let (duration, duration_draw) = match mode {
                EpisodeMode::Stochastic => {
                    agent
                        .duration
                        .sample_draw(&observation, &action, duration_offset, rng)
                }
                EpisodeMode::Greedy => agent
                    .duration
                    .mode(&observation, &action)
                    .map(|d| (d, None)),
            }
            .map_err(failed("duration"))?;
            if !(1..=tau_max).contains(&duration) {
                return Err(EngineError::Policy {
                    episode,
                    tick,
                    message: format!("duration policy returned {duration}, outside 1..={tau_max}"),
                });
            }
            decisions.push(Decision {
                tick,
                observation: observation.clone(),
                action: action.clone(),
                duration,
                duration_draw,
            });
            held = Some(action);
            remaining = duration;
            segment_duration = duration;
        } else {
            remaining -= 1;
        }
        let action = held
            .as_ref()
            .expect("an action is held after the first decision");
        let ctx = TickContext {
            tick,
            starts_segment: decision,
            remaining,
            segment_duration,
        };
        let step = env.step(action, &ctx).map_err(|source| EngineError::Env {
            episode,
            tick,
            source,
        })?;
        if !step.reward.is_finite() {
            return Err(EngineError::NonFiniteReward {
                episode,
                tick,
                reward: step.reward,
            });
        }
        check_observation(&step.observation, observation_dim, episode, tick)?;
        ticks.push(Tick {
            observation: std::mem::replace(&mut observation, step.observation),
            action: action.clone(),
            remaining,
            decision,
            reward: step.reward,
        });
        episode_return += step.reward;
        terminated = step.terminated;
        truncated = step.truncated;
        if terminated || truncated {
            break;
        }
        if tick + 1 == max_ticks {
            truncated = true;
        }
    }
    Ok(Episode {
        ticks,
        decisions,
        episode_return,
        terminated,
        truncated,
        final_observation: observation,
        reset_seed,
    })
}

/// The ticks of one segment run by [`run_segment`].
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// The ticks run, in order: the duration's, or fewer when the episode ended first.
    pub ticks: Vec<Tick>,
    /// The observation after the last tick.
    pub observation: Vec<f64>,
    /// Sum of the ticks' rewards.
    pub reward: f64,
    /// The environment reached a terminal state.
    pub terminated: bool,
    /// The environment's limit, or `max_ticks`, cut the episode.
    pub truncated: bool,
}

/// Run one segment of an episode whose decisions come from outside the engine (an agent in
/// another language, through a self-triggered view of the task): hold `action` for
/// `duration` ticks from tick `first_tick`, telling the environment where in the segment each
/// tick lies exactly as [`run_episode_from`] does, and stop early when the episode terminates
/// or is truncated (by the environment, or by reaching `max_ticks` ticks in all).
///
/// `observation` is the one the decision was made at (what [`Environment::reset`] or the
/// previous segment returned). An episode driven segment by segment with the decisions of an
/// engine episode has that episode's ticks, return and flags. A duration outside
/// `1..=tau_max`, a start at or beyond `max_ticks`, and what the environment returns are
/// checked as the engine checks them; `episode` names the episode in errors.
#[allow(clippy::too_many_arguments)]
pub fn run_segment(
    env: &mut dyn Environment,
    observation: Vec<f64>,
    action: &crate::env::Action,
    duration: u32,
    tau_max: u32,
    first_tick: usize,
    max_ticks: usize,
    episode: usize,
) -> Result<Segment, EngineError> {
    if !(1..=tau_max).contains(&duration) {
        return Err(EngineError::Policy {
            episode,
            tick: first_tick,
            message: format!("duration {duration} is outside 1..={tau_max}"),
        });
    }
    if first_tick >= max_ticks {
        return Err(EngineError::Config(format!(
            "episode {episode}: a segment cannot start at tick {first_tick}, the episode's \
             limit is {max_ticks} ticks"
        )));
    }
    let observation_dim = env.observation_dim();
    let mut segment = Segment {
        ticks: Vec::new(),
        observation,
        reward: 0.0,
        terminated: false,
        truncated: false,
    };
    for (k, tick) in (first_tick..max_ticks).take(duration as usize).enumerate() {
        let remaining = duration - k as u32;
        let ctx = TickContext {
            tick,
            starts_segment: k == 0,
            remaining,
            segment_duration: duration,
        };
        let step = env.step(action, &ctx).map_err(|source| EngineError::Env {
            episode,
            tick,
            source,
        })?;
        if !step.reward.is_finite() {
            return Err(EngineError::NonFiniteReward {
                episode,
                tick,
                reward: step.reward,
            });
        }
        check_observation(&step.observation, observation_dim, episode, tick)?;
        segment.ticks.push(Tick {
            observation: std::mem::replace(&mut segment.observation, step.observation),
            action: action.clone(),
            remaining,
            decision: k == 0,
            reward: step.reward,
        });
        segment.reward += step.reward;
        segment.terminated = step.terminated;
        segment.truncated = step.truncated;
        if step.terminated || step.truncated {
            break;
        }
        if tick + 1 == max_ticks {
            segment.truncated = true;
        }
    }
    Ok(segment)
}

fn check_observation(
    obs: &[f64],
    observation_dim: usize,
    episode: usize,
    tick: usize,
) -> Result<(), EngineError> {
    if obs.len() != observation_dim {
        return Err(EngineError::ObservationLength {
            episode,
            tick,
            expected: observation_dim,
            found: obs.len(),
        });
    }
    if obs.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(EngineError::NonFiniteObservation {
            episode,
            tick,
            obs: obs.to_vec(),
        })
    }
}

/// What a batch of episodes needs besides the agent.
#[derive(Clone, Copy, Debug)]
pub struct BatchSpec {
    /// Base seed of the run.
    pub seed: u64,
    /// Iteration (or any other coordinate that separates batches).
    pub iteration: u64,
    /// Stream purpose (see [`crate::rng::purpose`]).
    pub purpose: u64,
    /// Number of episodes.
    pub episodes: usize,
    /// Longest duration.
    pub tau_max: u32,
    /// Safety cap on ticks per episode.
    pub max_ticks: usize,
    /// Sampled or greedy decisions.
    pub mode: EpisodeMode,
    /// Consecutive episodes that share a start: episodes `i` with the same
    /// `i / episodes_per_start` are reset from the same seed. 1 (or 0): every
    /// episode has its own start.
    pub episodes_per_start: usize,
}

/// Episodes of a batch run together (in parallel) before the next ones start, so that
/// memory grows with the episodes run rather than being claimed for the whole count at once.
pub const BATCH_CHUNK: usize = 1024;

/// Run a batch of episodes in parallel (rayon).
///
/// Episode `i` uses its own stream derived from `(seed, iteration, i, purpose)`
/// and its own environment built from `spec`, so the batch is identical
/// whatever the thread count. Episodes are returned in index order, and so is an error:
/// when several episodes fail, the error is the lowest-numbered one's. With
/// `episodes_per_start = G > 1`, the reset seed of episode `i` is derived from
/// `(seed, iteration, i / G, purpose)` instead, so each group of `G` shares a start.
pub fn run_batch(
    spec: &dyn EnvSpec,
    agent: &Agent,
    batch: &BatchSpec,
) -> Result<Vec<Episode>, EngineError> {
    let mut episodes = Vec::new();
    run_batch_chunks(spec, agent, batch, |chunk| episodes.extend(chunk))?;
    Ok(episodes)
}

/// [`run_batch`], handing the episodes to `take` in index order, [`BATCH_CHUNK`] at a
/// time, instead of keeping them all: the same episodes, and the same first error (after
/// which no later chunk runs).
pub fn run_batch_chunks(
    spec: &dyn EnvSpec,
    agent: &Agent,
    batch: &BatchSpec,
    mut take: impl FnMut(Vec<Episode>),
) -> Result<(), EngineError> {
    let mut start = 0;
    while start < batch.episodes {
        let end = start + BATCH_CHUNK.min(batch.episodes - start);
        let chunk = (start..end)
            .into_par_iter()
            .map(|i| batch_episode(spec, agent, batch, i))
            // Every outcome first, then the first error in index order: a parallel collect
            // into a Result would return whichever failing episode finished first.
            .collect::<Vec<_>>()
            .into_iter()
            .collect::<Result<Vec<_>, _>>()?;
        take(chunk);
        start = end;
    }
    Ok(())
}

/// Episode `i` of a batch, from its own stream.
fn batch_episode(
    spec: &dyn EnvSpec,
    agent: &Agent,
    batch: &BatchSpec,
    i: usize,
) -> Result<Episode, EngineError> {
    let mut env = spec.make().map_err(|source| EngineError::Env {
        episode: i,
        tick: 0,
        source,
    })?;
    let mut rng = stream_rng(batch.seed, &[batch.iteration, i as u64, batch.purpose]);
    // Drawn in both cases so that the policies' stream is the same.
    let own_start = own_reset_seed(&mut rng);
    let reset_seed = if batch.episodes_per_start > 1 {
        let group = (i / batch.episodes_per_start) as u64;
        derive_seed(
            batch.seed,
            &[batch.iteration, group, batch.purpose, purpose::ENV],
        )
    } else {
        own_start
    };
    run_episode_from(
        env.as_mut(),
        agent,
        batch.tau_max,
        batch.max_ticks,
        batch.mode,
        reset_seed,
        &mut rng,
        i,
    )
}
