//! The categorical GP duration policy `gp_categorical_duration` (docs/method.md): the
//! durations `1..=tau_max` as `tau_max` classes, each with its own probability, by the
//! one-vs-rest probability regression of [`gp_categorical`](crate::categorical) on the
//! decisions' durations instead of their actions.
//!
//! `gp_duration` samples a Gaussian around a GP mean: a fit moves that mean by a weighted
//! average of the durations tried around it, so a duration far from the untrained policy's
//! middle is reached only in many small steps. Here every duration keeps its own
//! probability, `p_tau(s) = c_tau / sum_k c_k` with `c_tau = clip(f_tau(s), min_probability,
//! 1)` and `f_tau` a sparse GP regression of the indicator `[tau_i = tau]` with prior mean
//! `1 / tau_max`, so the return weights can raise a short or a long duration directly, at
//! the states where it paid. The untrained policy samples every duration with probability
//! `1 / tau_max`. The greedy duration is, as for every duration policy, the mean
//! `sum_tau tau p_tau(s)` rounded (and so the most probable duration once the probability
//! has gathered on one).
//! `input` is `state` or `state_action`, as for `gp_duration`. It costs `tau_max` GP fits
//! per iteration where `gp_duration` costs one.

use crate::categorical::{GpCategoricalPolicy, GpCategoricalSpec};
use crate::duration::duration_inputs;
use crate::model::GpSettings;
use gpstps_core::policy::{round_duration, task_tau_max};
use gpstps_core::{
    Action, ActionSpace, DecisionData, DurationInput, DurationPolicy, DurationSpec, FitReport,
    Policy, PolicyError, StpsRng, TaskInfo,
};
use serde::{Deserialize, Serialize};

/// The settings of [`GpCategoricalDurationPolicy`] (`type = "gp_categorical_duration"`).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpCategoricalDurationSpec {
    /// The GP settings every duration's model is built from: the `gp` table of a config.
    #[serde(default)]
    pub gp: GpSettings,
    /// Inputs: `state` or `state_action`.
    #[serde(default)]
    pub input: DurationInput,
    /// The clipped predictive means are at least this before renormalisation (in
    /// `[0, 1 / tau_max)`); a small positive value keeps every duration tried.
    #[serde(default)]
    pub min_probability: f64,
}

gpstps_core::register!(Duration GpCategoricalDurationSpec as "gp_categorical_duration": "the durations 1..tau_max as classes: one-vs-rest GP probability regression (as gp_categorical), greedy the most probable; input state or state_action"; example = GpCategoricalDurationSpec::default());

#[typetag::serde(name = "gp_categorical_duration")]
impl DurationSpec for GpCategoricalDurationSpec {
    fn build(&self, task: &TaskInfo) -> Result<Box<dyn DurationPolicy>, PolicyError> {
        let tau_max = task_tau_max(task)?;
        if tau_max < 2 {
            return Err(PolicyError::Incompatible(
                "gp_categorical_duration needs tau_max >= 2 (with 1 there is no choice)".into(),
            ));
        }
        // The durations are the classes of a categorical policy on the duration's inputs.
        let classes_task = TaskInfo {
            observation_dim: self.input.input_dim(task),
            action_space: ActionSpace::Discrete {
                n: tau_max as usize,
            },
            ..task.clone()
        };
        let classes = GpCategoricalSpec {
            gp: self.gp.clone(),
            min_probability: self.min_probability,
        }
        .build_policy(&classes_task)?;
        Ok(Box::new(GpCategoricalDurationPolicy {
            input: self.input,
            classes,
        }))
    }
}

/// Durations as `tau_max` classes of a one-vs-rest GP probability regression (see the
/// [module docs](self)).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpCategoricalDurationPolicy {
    /// What the durations are conditioned on.
    pub input: DurationInput,
    /// Class `k` is the duration `k + 1`.
    pub classes: GpCategoricalPolicy,
}

impl GpCategoricalDurationPolicy {
    /// The probability of each duration `1..=tau_max` at `obs` and `action`.
    pub fn duration_probabilities(
        &self,
        obs: &[f64],
        action: &Action,
    ) -> Result<Vec<f64>, PolicyError> {
        self.classes
            .class_probabilities(&self.input.input(obs, action))
    }

    /// The longest duration, `tau_max`: the number of classes.
    pub fn tau_max(&self) -> u32 {
        u32::try_from(self.classes.classes()).unwrap_or(u32::MAX)
    }

    fn duration(class: Action) -> Result<u32, PolicyError> {
        match class {
            Action::Discrete(k) => u32::try_from(k + 1).map_err(|_| PolicyError::Act {
                message: format!("duration class {k} is out of range"),
                source: None,
            }),
            other => Err(PolicyError::Act {
                message: format!("a duration class is discrete, got {other}"),
                source: None,
            }),
        }
    }
}

#[typetag::serde(name = "gp_categorical_duration")]
impl DurationPolicy for GpCategoricalDurationPolicy {
    fn input(&self) -> DurationInput {
        self.input
    }

    fn sample(&self, obs: &[f64], action: &Action, rng: &mut StpsRng) -> Result<u32, PolicyError> {
        Self::duration(self.classes.sample(&self.input.input(obs, action), rng)?)
    }

    fn mean(&self, obs: &[f64], action: &Action) -> Result<f64, PolicyError> {
        let p = self.duration_probabilities(obs, action)?;
        Ok(p.iter()
            .enumerate()
            .map(|(k, pk)| pk * (k + 1) as f64)
            .sum())
    }

    fn std(&self, obs: &[f64], action: &Action) -> Result<f64, PolicyError> {
        let p = self.duration_probabilities(obs, action)?;
        let mean: f64 = p
            .iter()
            .enumerate()
            .map(|(k, pk)| pk * (k + 1) as f64)
            .sum();
        let variance: f64 = p
            .iter()
            .enumerate()
            .map(|(k, pk)| pk * ((k + 1) as f64 - mean).powi(2))
            .sum();
        Ok(variance.max(0.0).sqrt())
    }

    fn mode(&self, obs: &[f64], action: &Action) -> Result<u32, PolicyError> {
        Ok(round_duration(self.mean(obs, action)?, self.tau_max()))
    }

    fn fit(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError> {
        let n = self.classes.classes();
        let classes = data
            .durations
            .iter()
            .map(|&tau| {
                let k = tau as usize;
                if (1..=n).contains(&k) {
                    Ok(Action::Discrete(k - 1))
                } else {
                    Err(PolicyError::fit(format!(
                        "gp_categorical_duration over 1..={n} got duration {tau}"
                    )))
                }
            })
            .collect::<Result<Vec<_>, _>>()?;
        let by_class = DecisionData {
            observations: duration_inputs(self.input, data)?,
            actions: classes,
            durations: data.durations.clone(),
            weights: data.weights.clone(),
            duration_draws: Vec::new(),
        };
        self.classes.fit(&by_class)
    }

    fn input_lengthscales(&self, observation_dim: usize) -> Option<Vec<f64>> {
        // The state comes first in either input (DurationInput::input).
        let all = self.classes.input_lengthscales()?;
        all.get(..observation_dim).map(<[f64]>::to_vec)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gpstps_core::check::{check_duration_policy, PolicyCheckOptions};
    use ndarray::Array2;
    use rand::SeedableRng;

    fn task(tau_max: u32) -> TaskInfo {
        TaskInfo {
            observation_dim: 1,
            action_space: ActionSpace::Discrete { n: 2 },
            tau_max,
            seed: 0,
        }
    }

    #[test]
    fn it_passes_the_duration_policy_checker() {
        for input in [DurationInput::State, DurationInput::StateAction] {
            let spec = GpCategoricalDurationSpec {
                input,
                ..GpCategoricalDurationSpec::default()
            };
            let report = check_duration_policy(&spec, &task(5), &PolicyCheckOptions::default());
            assert!(report.is_ok(), "{input:?}: {report}");
        }
    }

    #[test]
    fn the_untrained_policy_is_uniform_and_a_fit_follows_the_weighted_durations() {
        let spec = GpCategoricalDurationSpec::default();
        let mut policy = spec.build(&task(4)).unwrap();
        let a = Action::Discrete(0);
        // Uniform over 1..=4: mean 2.5, variance (16 - 1) / 12.
        assert!((policy.mean(&[0.3], &a).unwrap() - 2.5).abs() < 1e-12);
        assert!((policy.std(&[0.3], &a).unwrap() - (15.0f64 / 12.0).sqrt()).abs() < 1e-12);
        assert_eq!(policy.mode(&[0.3], &a).unwrap(), 3, "2.5 rounded");
        // Every duration tried at every state, the weight on duration 1 below 0 and on
        // duration 4 above it.
        let rows = 80;
        let x: Vec<f64> = (0..rows)
            .map(|i| -1.0 + 2.0 * i as f64 / rows as f64)
            .collect();
        let durations: Vec<u32> = (0..rows).map(|i| (i % 4) as u32 + 1).collect();
        let weights: Vec<f64> = (0..rows)
            .map(|i| {
                let (left, tau) = (x[i] < 0.0, durations[i]);
                match (left, tau) {
                    (true, 1) | (false, 4) => 5.0,
                    _ => 0.2,
                }
            })
            .collect();
        let data = DecisionData {
            observations: Array2::from_shape_vec((rows, 1), x).unwrap(),
            actions: vec![a.clone(); rows],
            durations,
            weights,
            duration_draws: Vec::new(),
        };
        policy.fit(&data).unwrap();
        assert_eq!(policy.mode(&[-0.6], &a).unwrap(), 1);
        assert_eq!(policy.mode(&[0.6], &a).unwrap(), 4);
        assert!(policy.mean(&[-0.6], &a).unwrap() < 2.0);
        assert!(policy.mean(&[0.6], &a).unwrap() > 3.0);
        let mut rng = StpsRng::seed_from_u64(3);
        let draws: Vec<u32> = (0..400)
            .map(|_| policy.sample(&[0.6], &a, &mut rng).unwrap())
            .collect();
        assert!(draws.iter().all(|tau| (1..=4).contains(tau)));
        let fours = draws.iter().filter(|&&tau| tau == 4).count();
        assert!(fours > 200, "{fours} of 400 draws at the favoured duration");
    }

    #[test]
    fn a_duration_out_of_range_and_a_single_duration_are_refused() {
        let spec = GpCategoricalDurationSpec::default();
        let err = spec.build(&task(1)).expect_err("refused").to_string();
        assert!(err.contains("tau_max >= 2"), "{err}");
        let mut policy = spec.build(&task(3)).unwrap();
        let data = DecisionData {
            observations: Array2::zeros((1, 1)),
            actions: vec![Action::Discrete(0)],
            durations: vec![4],
            weights: vec![1.0],
            duration_draws: Vec::new(),
        };
        let err = policy.fit(&data).expect_err("refused").to_string();
        assert!(err.contains("duration 4"), "{err}");
    }
}
