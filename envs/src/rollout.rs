//! Policy-free rollouts: run an environment under a plain decision rule.
//!
//! These drive an [`Environment`] with the same gating as the engine (docs/engine.md): a decision
//! at the first tick and after every tick with `remaining == 1`, the action held and
//! `remaining` counted down in between, the duration clipped to `[1, tau_max]`. They need no
//! GP policies, so the crane's reference figures (docs/tasks.md) can be computed and tested
//! inside this crate.

use crate::crane::{GRASP, SCATTER};
use gpstps_core::{Action, EnvError, Environment, TickContext};

/// Result of one rule-driven episode.
#[derive(Clone, Debug, PartialEq)]
pub struct Rollout {
    /// Sum of the rewards of all ticks.
    pub episode_return: f64,
    /// Ticks stepped.
    pub ticks: usize,
    /// Decisions made (segments started).
    pub decisions: usize,
    /// The environment reported a terminal state.
    pub terminated: bool,
    /// The environment, or the `max_ticks` safety cap, cut the episode.
    pub truncated: bool,
    /// The observation after the last tick.
    pub final_observation: Vec<f64>,
}

/// Run one episode of `env` (reset with `seed`) where `rule(observation)` gives the action
/// and duration at each decision. Durations are clipped to `[1, tau_max]`; `max_ticks` is a
/// safety cap on top of the environment's own truncation.
pub fn run_rule<F>(
    env: &mut dyn Environment,
    seed: u64,
    tau_max: u32,
    max_ticks: usize,
    mut rule: F,
) -> Result<Rollout, EnvError>
where
    F: FnMut(&[f64]) -> (Action, u32),
{
    let mut observation = env.reset(seed);
    let mut out = Rollout {
        episode_return: 0.0,
        ticks: 0,
        decisions: 0,
        terminated: false,
        truncated: false,
        final_observation: Vec::new(),
    };
    let mut held: Option<Action> = None;
    let mut remaining: u32 = 0;
    let mut duration: u32 = 0;
    for tick in 0..max_ticks {
        let starts_segment = remaining <= 1 || held.is_none();
        if starts_segment {
            let (action, tau) = rule(&observation);
            duration = tau.clamp(1, tau_max.max(1));
            remaining = duration;
            held = Some(action);
            out.decisions += 1;
        } else {
            remaining -= 1;
        }
        let Some(action) = held.as_ref() else {
            break;
        };
        let ctx = TickContext {
            tick,
            starts_segment,
            remaining,
            segment_duration: duration,
        };
        let step = env.step(action, &ctx)?;
        observation = step.observation;
        out.episode_return += step.reward;
        out.ticks = tick + 1;
        out.terminated = step.terminated;
        out.truncated = step.truncated;
        if step.terminated || step.truncated {
            break;
        }
        if tick + 1 == max_ticks {
            out.truncated = true;
        }
    }
    out.final_observation = observation;
    Ok(out)
}

/// The threshold rule of the crane's reference figures (docs/tasks.md): grasp for
/// `grasp_duration` ticks if `s < threshold`,
/// else scatter for `ceil(s)` ticks (clipped to `[1, tau_max]` by [`run_rule`]).
pub fn threshold_rule(grasp_duration: u32, threshold: f64) -> impl Fn(&[f64]) -> (Action, u32) {
    move |obs: &[f64]| {
        let s = obs.first().copied().unwrap_or(0.0);
        if s < threshold {
            (Action::Discrete(GRASP), grasp_duration)
        } else {
            // `s` is finite and small here (the engine checks observations); the cast saturates.
            (Action::Discrete(SCATTER), s.ceil().max(0.0) as u32)
        }
    }
}

/// The fixed-duration rule of the crane's reference figures (docs/tasks.md): one duration `d`
/// for both actions; grasp if
/// `s < threshold`, else scatter.
pub fn fixed_duration_rule(duration: u32, threshold: f64) -> impl Fn(&[f64]) -> (Action, u32) {
    move |obs: &[f64]| {
        let s = obs.first().copied().unwrap_or(0.0);
        let action = if s < threshold { GRASP } else { SCATTER };
        (Action::Discrete(action), duration)
    }
}

/// Mean return of `rule` over the episodes seeded `seeds` (common random numbers when the
/// same seeds are reused across rules).
pub fn mean_return<F>(
    env: &mut dyn Environment,
    seeds: std::ops::Range<u64>,
    tau_max: u32,
    max_ticks: usize,
    rule: F,
) -> Result<f64, EnvError>
where
    F: Fn(&[f64]) -> (Action, u32),
{
    let n = seeds.end.saturating_sub(seeds.start);
    if n == 0 {
        return Err(EnvError::Other(
            "mean_return needs at least one seed".into(),
        ));
    }
    let mut total = 0.0;
    for seed in seeds {
        total += run_rule(env, seed, tau_max, max_ticks, &rule)?.episode_return;
    }
    Ok(total / n as f64)
}
