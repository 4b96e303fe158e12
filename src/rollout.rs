//! `stps rollout`: replay actions in an environment from a given internal state.

use crate::inputs::env_spec;
use anyhow::{Context, Result};
use gpstps_core::{Action, ActionSpace, TickContext};
use std::path::Path;
use std::process::ExitCode;

/// Build `env`, reset it with `seed`, set its state to `init_state` (when given), apply the
/// actions of the JSON file `actions` one tick each until the episode ends, and print each
/// tick as a line of JSON.
pub fn rollout(
    env: &str,
    init_state: Option<&[f64]>,
    actions: &Path,
    seed: u64,
) -> Result<ExitCode> {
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
