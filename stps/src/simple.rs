//! Simple parts with no learning: a uniformly random action policy, a uniformly
//! random duration policy, a learner that changes nothing, and a counter task
//! whose observation echoes what the engine told it. They serve as a random
//! baseline in configs and as test doubles for the engine.

use crate::env::{Action, ActionSpace, EnvSpec, Environment, Step, TickContext};
use crate::episode::Episode;
use crate::error::{EnvError, LearnError, PolicyError};
use crate::learner::{Agent, LearnReport, Learner, LearnerSpec};
use crate::policy::{
    DecisionData, DurationInput, DurationPolicy, DurationSpec, FitReport, Policy, PolicySpec,
    TaskInfo,
};
use crate::rng::StpsRng;
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// The settings of [`UniformAction`]: none (`type = "uniform_action"`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UniformActionSpec {}

crate::register!(Policy UniformActionSpec as "uniform_action": "a uniformly random discrete action (a random baseline)"; example = UniformActionSpec::default());

#[typetag::serde(name = "uniform_action")]
impl PolicySpec for UniformActionSpec {
    fn build(&self, task: &TaskInfo) -> Result<Box<dyn Policy>, PolicyError> {
        match task.action_space {
            ActionSpace::Discrete { n } if n > 0 => Ok(Box::new(UniformAction {
                actions: n,
                observation_dim: task.observation_dim,
            })),
            _ => Err(PolicyError::Incompatible(
                "uniform_action needs a discrete action space".into(),
            )),
        }
    }
}

/// Chooses one of the task's `n` discrete actions uniformly at random.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UniformAction {
    /// Number of actions of the task it was built for.
    actions: usize,
    /// Observation length of the task it was built for.
    observation_dim: usize,
}

impl UniformAction {
    /// The number of actions, after checking the observation's length.
    fn n(&self, obs: &[f64]) -> Result<usize, PolicyError> {
        crate::policy::check_input_len("the observation", self.observation_dim, obs.len())?;
        Ok(self.actions.max(1))
    }
}

#[typetag::serde(name = "uniform_action")]
impl Policy for UniformAction {
    fn sample(&self, obs: &[f64], rng: &mut StpsRng) -> Result<Action, PolicyError> {
        Ok(Action::Discrete(rng.random_range(0..self.n(obs)?)))
    }
    fn mode(&self, obs: &[f64]) -> Result<Action, PolicyError> {
        self.n(obs)?;
        Ok(Action::Discrete(0))
    }
    fn probabilities(&self, obs: &[f64]) -> Result<Option<Vec<f64>>, PolicyError> {
        let n = self.n(obs)?;
        Ok(Some(vec![1.0 / n as f64; n]))
    }
    fn fit(&mut self, _data: &DecisionData) -> Result<FitReport, PolicyError> {
        Ok(FitReport {
            note: "uniform_action does not learn".into(),
            ..FitReport::default()
        })
    }
}

/// The settings of [`UniformDuration`]: none (`type = "uniform_duration"`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UniformDurationSpec {}

crate::register!(Duration UniformDurationSpec as "uniform_duration": "a uniformly random duration in 1..tau_max"; example = UniformDurationSpec::default());

#[typetag::serde(name = "uniform_duration")]
impl DurationSpec for UniformDurationSpec {
    fn build(&self, task: &TaskInfo) -> Result<Box<dyn DurationPolicy>, PolicyError> {
        Ok(Box::new(UniformDuration {
            tau_max: crate::policy::task_tau_max(task)?,
            observation_dim: task.observation_dim,
        }))
    }
}

/// Chooses a duration uniformly in `1..=tau_max`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UniformDuration {
    /// tau_max of the task it was built for.
    tau_max: u32,
    /// Observation length of the task it was built for.
    observation_dim: usize,
}

impl UniformDuration {
    /// tau_max, after checking the observation's length.
    fn tau_max(&self, obs: &[f64]) -> Result<u32, PolicyError> {
        crate::policy::check_input_len("the observation", self.observation_dim, obs.len())?;
        Ok(self.tau_max.max(1))
    }
}

#[typetag::serde(name = "uniform_duration")]
impl DurationPolicy for UniformDuration {
    fn input(&self) -> DurationInput {
        DurationInput::State
    }
    fn sample(&self, obs: &[f64], _action: &Action, rng: &mut StpsRng) -> Result<u32, PolicyError> {
        Ok(rng.random_range(1..=self.tau_max(obs)?))
    }
    fn mean(&self, obs: &[f64], _action: &Action) -> Result<f64, PolicyError> {
        Ok((1.0 + self.tau_max(obs)? as f64) / 2.0)
    }
    fn std(&self, obs: &[f64], _action: &Action) -> Result<f64, PolicyError> {
        let n = self.tau_max(obs)? as f64;
        Ok(((n * n - 1.0) / 12.0).sqrt())
    }
    fn mode(&self, obs: &[f64], action: &Action) -> Result<u32, PolicyError> {
        Ok(crate::policy::round_duration(
            self.mean(obs, action)?,
            self.tau_max(obs)?,
        ))
    }
    fn fit(&mut self, _data: &DecisionData) -> Result<FitReport, PolicyError> {
        Ok(FitReport {
            note: "uniform_duration does not learn".into(),
            ..FitReport::default()
        })
    }
}

/// A learner that leaves the policies as they are (`type = "none"`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoLearning {}

crate::register!(Learner NoLearning as "none": "changes nothing (for baselines that do not learn)"; example = NoLearning::default());

#[typetag::serde(name = "none")]
impl LearnerSpec for NoLearning {
    fn build(&self, _task: &TaskInfo) -> Result<Box<dyn Learner>, LearnError> {
        Ok(Box::new(NoLearning {}))
    }
}

impl Learner for NoLearning {
    fn update(
        &mut self,
        _agent: &mut Agent,
        _batch: &[Episode],
        _iteration: usize,
    ) -> Result<LearnReport, LearnError> {
        Ok(LearnReport::default())
    }
}

/// A task for testing engines: the observation is
/// `[tick, starts_segment, remaining, segment_duration, action]` of the tick
/// just run, the reward is 1 a tick (or `nan_at` gives NaN; `fail_reset` fails every
/// [`Environment::try_reset`]), and the episode
/// terminates after `terminate_after` ticks or is truncated after `truncate_after`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CounterTask {
    /// Ticks after which the episode terminates (0: never).
    #[serde(default)]
    pub terminate_after: usize,
    /// Ticks after which the episode is truncated (0: never).
    #[serde(default)]
    pub truncate_after: usize,
    /// Tick whose reward is NaN (to test error handling), if any.
    #[serde(default)]
    pub nan_at: Option<usize>,
    /// Every [`Environment::try_reset`] fails (to test error handling; the infallible
    /// `reset` does not).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub fail_reset: bool,
    /// Number of discrete actions.
    #[serde(default = "two")]
    pub actions: usize,
}

fn two() -> usize {
    2
}

/// The environment of [`CounterTask`].
#[derive(Clone, Debug)]
pub struct CounterEnv {
    task: CounterTask,
    ticks: usize,
}

impl Environment for CounterEnv {
    fn observation_dim(&self) -> usize {
        5
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete {
            n: self.task.actions,
        }
    }
    fn reset(&mut self, _seed: u64) -> Vec<f64> {
        self.ticks = 0;
        vec![0.0; 5]
    }
    fn try_reset(&mut self, seed: u64) -> Result<Vec<f64>, EnvError> {
        if self.task.fail_reset {
            return Err(EnvError::Other(format!(
                "counter: reset({seed}) fails (fail_reset = true)"
            )));
        }
        Ok(self.reset(seed))
    }
    fn step(&mut self, action: &Action, ctx: &TickContext) -> Result<Step, EnvError> {
        let a = action.index().ok_or_else(|| EnvError::BadAction {
            action: action.to_string(),
            message: "counter needs a discrete action".into(),
        })?;
        self.ticks += 1;
        let t = &self.task;
        Ok(Step {
            observation: vec![
                ctx.tick as f64,
                if ctx.starts_segment { 1.0 } else { 0.0 },
                ctx.remaining as f64,
                ctx.segment_duration as f64,
                a as f64,
            ],
            reward: if t.nan_at == Some(ctx.tick) {
                f64::NAN
            } else {
                1.0
            },
            terminated: t.terminate_after > 0 && self.ticks >= t.terminate_after,
            truncated: t.truncate_after > 0 && self.ticks >= t.truncate_after,
        })
    }
}

crate::register!(Env CounterTask as "counter": "echoes the engine's tick context (for tests)");

#[typetag::serde(name = "counter")]
impl EnvSpec for CounterTask {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        if self.actions == 0 {
            return Err(EnvError::BadConfig {
                field: "actions".into(),
                message: "must be at least 1".into(),
            });
        }
        Ok(Box::new(CounterEnv {
            task: self.clone(),
            ticks: 0,
        }))
    }
    fn describe(&self) -> String {
        "counter: echoes the engine's tick context (for tests)".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::{run_batch, run_episode, BatchSpec, EpisodeMode};
    use crate::error::EngineError;
    use crate::rng::stream_rng;

    fn agent() -> Agent {
        let task = TaskInfo {
            observation_dim: 5,
            action_space: ActionSpace::Discrete { n: 3 },
            tau_max: 6,
            seed: 0,
        };
        Agent {
            action: UniformActionSpec::default().build(&task).unwrap(),
            duration: UniformDurationSpec::default().build(&task).unwrap(),
        }
    }

    fn counter(terminate_after: usize, truncate_after: usize) -> CounterTask {
        CounterTask {
            terminate_after,
            truncate_after,
            nan_at: None,
            fail_reset: false,
            actions: 3,
        }
    }

    #[test]
    fn gating_decides_only_when_the_duration_runs_out() {
        let agent = agent();
        for seed in 0..20 {
            let mut env = counter(0, 200).make().unwrap();
            let mut rng = stream_rng(seed, &[0]);
            let ep = run_episode(
                env.as_mut(),
                &agent,
                6,
                1000,
                EpisodeMode::Stochastic,
                &mut rng,
                0,
            )
            .unwrap();
            assert_eq!(ep.len(), 200);
            assert!(ep.ticks[0].decision, "o_1 = 1");
            let mut decisions = 0;
            for t in 0..ep.len() {
                let tick = &ep.ticks[t];
                if t > 0 {
                    let prev = &ep.ticks[t - 1];
                    // o_t = 1 iff tau_{t-1} = 1.
                    assert_eq!(tick.decision, prev.remaining == 1, "tick {t}");
                    if !tick.decision {
                        assert_eq!(
                            tick.remaining,
                            prev.remaining - 1,
                            "tau counts down at tick {t}"
                        );
                        assert_eq!(tick.action, prev.action, "action held at tick {t}");
                    }
                }
                assert!((1..=6).contains(&tick.remaining));
                // The environment saw the same context (echoed in the next observation).
                let echoed = if t + 1 < ep.len() {
                    &ep.ticks[t + 1].observation
                } else {
                    &ep.final_observation
                };
                assert_eq!(echoed[0], t as f64);
                assert_eq!(echoed[1], if tick.decision { 1.0 } else { 0.0 });
                assert_eq!(echoed[2], tick.remaining as f64);
                assert_eq!(echoed[4], tick.action.index().unwrap() as f64);
                if tick.decision {
                    let d = &ep.decisions[decisions];
                    assert_eq!(d.tick, t);
                    assert_eq!(d.duration, tick.remaining);
                    assert_eq!(echoed[3], d.duration as f64);
                    assert_eq!(d.observation, tick.observation);
                    decisions += 1;
                }
            }
            assert_eq!(decisions, ep.decisions.len());
            assert!(ep.decisions.len() > 200 / 6);
        }
    }

    #[test]
    fn terminated_and_truncated_are_kept_apart() {
        let agent = agent();
        let mut rng = stream_rng(1, &[0]);
        let run = |task: CounterTask, max_ticks: usize, rng: &mut StpsRng| {
            let mut env = task.make().unwrap();
            run_episode(
                env.as_mut(),
                &agent,
                6,
                max_ticks,
                EpisodeMode::Stochastic,
                rng,
                0,
            )
            .unwrap()
        };
        let e = run(counter(7, 0), 100, &mut rng);
        assert!(e.terminated && !e.truncated);
        assert_eq!(e.len(), 7);
        assert_eq!(e.episode_return, 7.0);
        let e = run(counter(0, 9), 100, &mut rng);
        assert!(!e.terminated && e.truncated);
        assert_eq!(e.len(), 9);
        let e = run(counter(5, 5), 100, &mut rng);
        assert!(e.terminated && e.truncated, "both can hold");
        // The engine's own cap truncates.
        let e = run(counter(0, 0), 12, &mut rng);
        assert!(!e.terminated && e.truncated);
        assert_eq!(e.len(), 12);
    }

    #[test]
    fn same_seed_same_batch_on_one_and_two_threads() {
        let agent = agent();
        let spec = counter(0, 50);
        let batch = BatchSpec {
            seed: 42,
            iteration: 3,
            purpose: 1,
            episodes: 16,
            tau_max: 6,
            max_ticks: 1000,
            mode: EpisodeMode::Stochastic,
            episodes_per_start: 1,
        };
        let on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| run_batch(&spec, &agent, &batch).unwrap())
        };
        let one = on(1);
        let two = on(2);
        assert_eq!(one, two);
        // Episodes differ from each other (streams are not shared).
        assert_ne!(one[0].decisions, one[1].decisions);
    }

    #[test]
    fn episodes_per_start_groups_reset_seeds_and_keeps_policy_streams() {
        let agent = agent();
        let spec = counter(0, 20);
        let batch = |episodes_per_start| BatchSpec {
            seed: 9,
            iteration: 1,
            purpose: 1,
            episodes: 7,
            tau_max: 6,
            max_ticks: 1000,
            mode: EpisodeMode::Stochastic,
            episodes_per_start,
        };
        let own = run_batch(&spec, &agent, &batch(1)).unwrap();
        let grouped = run_batch(&spec, &agent, &batch(3)).unwrap();
        let seeds: Vec<u64> = grouped.iter().map(|e| e.reset_seed).collect();
        assert!(seeds[0] == seeds[1] && seeds[1] == seeds[2]);
        assert!(seeds[3] == seeds[4] && seeds[4] == seeds[5]);
        assert!(seeds[2] != seeds[3] && seeds[5] != seeds[6]);
        let own_seeds: Vec<u64> = own.iter().map(|e| e.reset_seed).collect();
        let distinct: std::collections::BTreeSet<u64> = own_seeds.iter().copied().collect();
        assert_eq!(distinct.len(), 7, "own starts are all different");
        // The policies' draws do not depend on the grouping (the counter's
        // observations do not depend on the reset seed).
        for (a, b) in own.iter().zip(&grouped) {
            assert_eq!(a.decisions, b.decisions);
        }
        assert_ne!(grouped[0].decisions, grouped[1].decisions);
    }

    #[test]
    fn nan_reward_names_the_episode() {
        let agent = agent();
        let spec = CounterTask {
            nan_at: Some(3),
            fail_reset: false,
            ..counter(0, 10)
        };
        let batch = BatchSpec {
            seed: 0,
            iteration: 0,
            purpose: 1,
            episodes: 4,
            tau_max: 6,
            max_ticks: 100,
            mode: EpisodeMode::Greedy,
            episodes_per_start: 1,
        };
        let err = run_batch(&spec, &agent, &batch).unwrap_err();
        assert!(
            matches!(err, EngineError::NonFiniteReward { tick: 3, .. }),
            "{err}"
        );
        assert!(err.to_string().contains("episode 0"), "{err}");
    }

    #[test]
    fn greedy_mode_uses_the_modes() {
        let agent = agent();
        let mut env = counter(0, 30).make().unwrap();
        let mut rng = stream_rng(5, &[0]);
        let ep = run_episode(
            env.as_mut(),
            &agent,
            6,
            100,
            EpisodeMode::Greedy,
            &mut rng,
            0,
        )
        .unwrap();
        // mode of uniform_duration on 1..=6 is round(3.5) = 4; mode action is 0.
        assert!(ep
            .decisions
            .iter()
            .all(|d| d.duration == 4 && d.action == Action::Discrete(0)));
        assert_eq!(ep.decisions.len(), 30usize.div_ceil(4));
    }
}
