//! `stps rollout`: replay actions in an environment from a given internal state.

use crate::inputs::env_spec;
use anyhow::{bail, Context, Result};
use gpstps_core::{Action, ActionSpace, Step, TickContext};
use std::path::Path;
use std::process::ExitCode;

/// Build `env`, reset it with `seed`, set its state to `init_state` (when given), apply the
/// actions of the JSON file `actions` one tick each until the episode ends, and print each
/// tick as a line of JSON. An observation or reward that is not a finite number is an error
/// naming the tick and the field (JSON has no such numbers).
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
    environment
        .try_reset(seed)
        .with_context(|| format!("resetting `{env}` with seed {seed}"))?;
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
        check_finite(&step).with_context(|| format!("`{env}` at tick {tick}"))?;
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

/// An error naming the first field of `step` that is not a finite number.
fn check_finite(step: &Step) -> Result<()> {
    if let Some((i, x)) = step
        .observation
        .iter()
        .enumerate()
        .find(|(_, x)| !x.is_finite())
    {
        bail!("`obs[{i}]` is {x}, not a finite number");
    }
    if !step.reward.is_finite() {
        bail!("`reward` is {}, not a finite number", step.reward);
    }
    Ok(())
}
