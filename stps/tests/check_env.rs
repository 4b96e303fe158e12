//! The public environment checker on a small task written against the public API: the task
//! as written passes every check, and each seeded defect is found by the check that names it.

use gpstps_core::check::{
    check_env, EnvCheckOptions, EnvCheckReport, ObservationLimit, StartKind, ENV_CHECKS,
};
use gpstps_core::env::{check_segment, OpenSegment};
use gpstps_core::{
    Action, ActionSpace, EnvError, EnvSpec, Environment, Step, StpsRng, TickContext,
};
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

/// One thing wrong with the walk.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum Defect {
    /// `reset` draws the start from a generator made once in `make`, not from its seed.
    IgnoresSeed,
    /// Steps return an observation one entry longer than `observation_dim`.
    WrongLength,
    /// Episodes neither terminate nor truncate.
    NeverEnds,
    /// An action outside the space panics (an unchecked index).
    PanicsOnBadAction,
    /// `state()` leaves out the velocity, so restoring it changes the episode.
    LossyState,
    /// A step after the end of an episode is accepted.
    StepsAfterEnd,
}

/// A damped one-dimensional walk: push left or right; terminated beyond |x| = 3, truncated
/// after 100 ticks. Starts at random; tracks segments as the crane does.
#[derive(Debug, Serialize, Deserialize)]
struct WalkSpec {
    defect: Option<Defect>,
}

struct Walk {
    defect: Option<Defect>,
    x: f64,
    v: f64,
    ticks: usize,
    ended: bool,
    open: Option<OpenSegment>,
    /// Used only by the `IgnoresSeed` defect.
    made_once: StpsRng,
}

impl Walk {
    fn obs(&self) -> Vec<f64> {
        vec![self.x, self.v]
    }
}

impl Environment for Walk {
    fn observation_dim(&self) -> usize {
        2
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete { n: 2 }
    }
    fn reset(&mut self, seed: u64) -> Vec<f64> {
        let mut rng = StpsRng::seed_from_u64(seed);
        let rng = if self.defect == Some(Defect::IgnoresSeed) {
            &mut self.made_once
        } else {
            &mut rng
        };
        self.x = rng.random_range(-1.0..1.0);
        self.v = 0.0;
        self.ticks = 0;
        self.ended = false;
        self.open = None;
        self.obs()
    }
    fn step(&mut self, action: &Action, ctx: &TickContext) -> Result<Step, EnvError> {
        let push = if self.defect == Some(Defect::PanicsOnBadAction) {
            [-0.1, 0.1][action.index().expect("a discrete action")]
        } else {
            match action {
                Action::Discrete(0) => -0.1,
                Action::Discrete(1) => 0.1,
                other => {
                    return Err(EnvError::BadAction {
                        action: other.to_string(),
                        message: "the walk takes 0 (left) or 1 (right)".into(),
                    })
                }
            }
        };
        if self.ended && self.defect != Some(Defect::StepsAfterEnd) {
            return Err(EnvError::Other("the episode has ended".into()));
        }
        let segment = check_segment(self.open, ctx.tick, usize::from(push > 0.0), ctx)?;
        self.open = (segment.remaining > 1).then_some(segment);
        self.v = 0.9 * self.v + push;
        self.x += self.v;
        self.ticks += 1;
        let (terminated, truncated) = if self.defect == Some(Defect::NeverEnds) {
            (false, false)
        } else {
            (self.x.abs() > 3.0, self.ticks >= 100)
        };
        self.ended = terminated || truncated;
        let mut observation = self.obs();
        if self.defect == Some(Defect::WrongLength) {
            observation.push(0.0);
        }
        Ok(Step {
            observation,
            reward: -self.x.abs(),
            terminated,
            truncated,
        })
    }
    fn set_state(&mut self, state: &[f64]) -> Result<(), EnvError> {
        match state {
            [x, v] if x.is_finite() && v.is_finite() => {
                (self.x, self.v) = (*x, *v);
                Ok(())
            }
            _ => Err(EnvError::Other(format!(
                "the walk's state is [x, v], got {state:?}"
            ))),
        }
    }
    fn state(&self) -> Option<Vec<f64>> {
        Some(if self.defect == Some(Defect::LossyState) {
            vec![self.x, 0.0]
        } else {
            vec![self.x, self.v]
        })
    }
    fn observation_range(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        // |v| <= 0.1 / (1 - 0.9); x ends at most one step beyond 3.
        Some((vec![-4.0, -1.0], vec![4.0, 1.0]))
    }
    fn action_names(&self) -> Vec<String> {
        vec!["left".into(), "right".into()]
    }
}

#[typetag::serde(name = "check-test-walk")]
impl EnvSpec for WalkSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        Ok(Box::new(Walk {
            defect: self.defect,
            x: 0.0,
            v: 0.0,
            ticks: 0,
            ended: false,
            open: None,
            made_once: StpsRng::seed_from_u64(0),
        }))
    }
    fn describe(&self) -> String {
        "a damped walk (checker test)".into()
    }
}

/// What the walk promises: a random start, both dimensions bounded, a Markov state.
fn options() -> EnvCheckOptions {
    EnvCheckOptions {
        start: StartKind::Random,
        limits: Some(vec![ObservationLimit::Bound; 2]),
        markov: true,
        ..EnvCheckOptions::default()
    }
}

fn check(defect: Option<Defect>) -> EnvCheckReport {
    let report = check_env(&WalkSpec { defect }, &options());
    eprintln!("{report}");
    report
}

fn failed(report: &EnvCheckReport) -> Vec<&str> {
    report.failures().iter().map(|c| c.name.as_str()).collect()
}

#[test]
fn the_walk_as_written_passes_every_check() {
    let report = check(None);
    assert!(report.is_ok(), "{report}");
    let names: Vec<&str> = report.checks.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ENV_CHECKS, "every check is made, in order");
    assert!(
        report.to_string().contains("all 21 checks passed"),
        "{report}"
    );
    assert!(report
        .get("state transfer")
        .unwrap()
        .detail
        .contains("transferred"));
    assert!(report
        .get("segment protocol")
        .unwrap()
        .detail
        .contains("tracked"));
}

#[test]
fn a_reset_that_ignores_its_seed_is_found() {
    let report = check(Some(Defect::IgnoresSeed));
    let f = failed(&report);
    assert!(f.contains(&"reset determinism"), "{report}");
    let detail = &report.get("reset determinism").unwrap().detail;
    assert!(detail.contains("differs"), "{detail}");
}

#[test]
fn an_observation_of_the_wrong_length_is_found() {
    let report = check(Some(Defect::WrongLength));
    assert_eq!(failed(&report), ["observation length"], "{report}");
    let detail = &report.get("observation length").unwrap().detail;
    assert!(
        detail.contains("3 entries, observation_dim is 2"),
        "{detail}"
    );
}

#[test]
fn an_episode_that_never_ends_is_found() {
    let report = check(Some(Defect::NeverEnds));
    assert!(failed(&report).contains(&"episodes end"), "{report}");
}

#[test]
fn a_panic_on_a_bad_action_is_reported_not_raised() {
    let report = check(Some(Defect::PanicsOnBadAction));
    assert_eq!(failed(&report), ["bad actions"], "{report}");
    assert!(
        report
            .get("bad actions")
            .unwrap()
            .detail
            .contains("panicked"),
        "{report}"
    );
}

#[test]
fn a_lossy_state_is_found() {
    let report = check(Some(Defect::LossyState));
    assert!(failed(&report).contains(&"state round trip"), "{report}");
}

#[test]
fn a_step_after_the_end_is_found() {
    let report = check(Some(Defect::StepsAfterEnd));
    assert_eq!(failed(&report), ["step after the end"], "{report}");
}
