use gpstps::prelude::*;

/// The settings of the task: what a config's `[env]` table holds besides `type`.
#[derive(Debug, Serialize, Deserialize)]
#[serde(crate = "gpstps::serde", deny_unknown_fields)]
pub struct WalkSpec {
    pub goal: f64,
}

pub struct Walk {
    goal: f64,
    position: f64,
    ended: bool,
}

impl Environment for Walk {
    fn observation_dim(&self) -> usize {
        1
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete { n: 2 }
    }
    fn action_names(&self) -> Vec<String> {
        vec!["back".into(), "forward".into()]
    }
    fn reset(&mut self, _seed: u64) -> Vec<f64> {
        self.position = 0.0;
        self.ended = false;
        vec![0.0]
    }
    fn step(&mut self, action: &Action, ctx: &TickContext) -> Result<Step, EnvError> {
        // ctx.starts_segment, ctx.remaining and ctx.segment_duration describe the segment
        if self.ended {
            return Err(EnvError::Other("the episode has ended: reset first".into()));
        }
        self.position += match action.index() {
            Some(0) => -1.0,
            Some(1) => 1.0,
            _ => {
                return Err(EnvError::BadAction {
                    action: action.to_string(),
                    message: "walk has actions 0 (back) and 1 (forward)".into(),
                })
            }
        };
        let (terminated, truncated) = (self.position >= self.goal, ctx.tick >= 99);
        self.ended = terminated || truncated;
        Ok(Step {
            observation: vec![self.position],
            reward: -1.0,
            terminated,
            truncated,
        })
    }
}

#[typetag::serde(name = "walk")]
impl EnvSpec for WalkSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        if !(self.goal.is_finite() && self.goal > 0.0) {
            return Err(EnvError::BadConfig {
                field: "goal".into(),
                message: "must be a positive number".into(),
            });
        }
        Ok(Box::new(Walk {
            goal: self.goal,
            position: 0.0,
            ended: false,
        }))
    }
    fn describe(&self) -> String {
        format!("walk to {}", self.goal)
    }
}
gpstps::register!(Env WalkSpec as "walk": "walk forward to the goal");

fn main() -> std::process::ExitCode {
    gpstps::run_cli() // `cargo run -- run my.toml` with `[env] type = "walk"`, `list`, ...
}
