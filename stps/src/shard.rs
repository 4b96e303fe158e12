//! Shards: disjoint slices of an experiment's (method, seed) runs, balanced by expected
//! cost, so that a sweep spreads over several processes or cluster nodes and merges back
//! into the results of one unsharded run.
//!
//! # Cost estimate
//!
//! Both the simulation and the policy fits grow with the number of decisions a run makes
//! (a sparse-GP fit is O(N M²) in the N decisions of its batch), and a run's decisions
//! per episode are its ticks per episode divided by its mean duration. Every method of a
//! config runs the same task for the same schedule, so the ticks cancel and a run's cost
//! is taken as `1 / E[tau]`: the mean duration that the method's untrained duration policy
//! chooses at the start of an episode (the state of one reset, its greedy action), clipped
//! to `1..=tau_max`. A fixed duration 1 thus costs six times a fixed duration 6, and a GP
//! duration policy with prior mean 3.5 costs about as much as a fixed 3.5. The estimate
//! ignores that learned durations drift and that one decision of a network policy costs
//! more to fit than one of a GP.
//!
//! # Assignment
//!
//! Longest processing time first: runs in decreasing cost (ties: config order of methods,
//! then seed), each to the shard with the least cost so far (ties: the lowest index).
//! The assignment depends only on the config and N, so every shard, and `stps merge`,
//! computes the same one.

use crate::config::ExperimentConfig;
use crate::error::ExperimentError;
use crate::rng::derive_seed;
use crate::run::RunId;

/// Defined by the results format (manifests record shards); `gpstps_core::shard::ShardSpec`
/// names it too.
pub use gpstps_format::ShardSpec;

/// The expected cost of one run of each method of `cfg` (see the module docs).
pub fn method_costs(cfg: &ExperimentConfig) -> Result<Vec<f64>, ExperimentError> {
    let task = cfg.task()?;
    let mut env = cfg.env.make().map_err(crate::config::env_config_error)?;
    let obs = env
        .try_reset(derive_seed(cfg.base_seed, &[u64::MAX]))
        .map_err(crate::config::env_config_error)?;
    cfg.methods
        .iter()
        .map(|m| {
            let agent = cfg.build_agent(m, &task)?;
            let policy_err = |source| ExperimentError::Policy {
                method: m.name.clone(),
                part: "action and duration",
                source,
            };
            let action = agent.action.mode(&obs).map_err(policy_err)?;
            let tau = agent.duration.mean(&obs, &action).map_err(policy_err)?;
            let tau = if tau.is_finite() {
                tau.clamp(1.0, f64::from(cfg.tau_max))
            } else {
                1.0
            };
            Ok(1.0 / tau)
        })
        .collect()
}

/// The shard (1-based) of each of `runs` (runs of `cfg`), for `count` shards.
pub fn assign(
    cfg: &ExperimentConfig,
    runs: &[RunId],
    count: usize,
) -> Result<Vec<usize>, ExperimentError> {
    let costs = method_costs(cfg)?;
    let cost = |id: &RunId| cfg.method_index(&id.method).map_or(1.0, |m| costs[m]);
    let mut order: Vec<usize> = (0..runs.len()).collect();
    order.sort_by(|&a, &b| {
        cost(&runs[b]).total_cmp(&cost(&runs[a])).then_with(|| {
            let key = |id: &RunId| (cfg.method_index(&id.method), id.seed);
            key(&runs[a]).cmp(&key(&runs[b]))
        })
    });
    // More shards than runs leave the extra ones empty: each run goes to a shard of its
    // own either way (every cost is positive), so only as many shards as runs are kept.
    let mut load = vec![0.0f64; count.min(runs.len()).max(1)];
    let mut shard_of = vec![0; runs.len()];
    for i in order {
        let lightest = (0..load.len())
            .min_by(|&a, &b| load[a].total_cmp(&load[b]).then(a.cmp(&b)))
            .unwrap_or(0);
        load[lightest] += cost(&runs[i]);
        shard_of[i] = lightest + 1;
    }
    Ok(shard_of)
}

/// The runs of `runs` that shard `spec` holds.
pub fn select(
    cfg: &ExperimentConfig,
    runs: &[RunId],
    spec: ShardSpec,
) -> Result<Vec<RunId>, ExperimentError> {
    let shard_of = assign(cfg, runs, spec.count)?;
    Ok(runs
        .iter()
        .zip(shard_of)
        .filter(|(_, s)| *s == spec.index)
        .map(|(id, _)| id.clone())
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_parse() {
        assert_eq!(
            "2/3".parse::<ShardSpec>(),
            Ok(ShardSpec { index: 2, count: 3 })
        );
        for bad in ["0/3", "4/3", "3", "a/b", "1/0", ""] {
            assert!(bad.parse::<ShardSpec>().is_err(), "{bad}");
        }
    }
}
