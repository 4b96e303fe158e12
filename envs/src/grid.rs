//! Grid worlds with weak observations: the `grid-beacon` task.
//!
//! # The task
//!
//! An agent moves through a maze of one-cell-wide corridors (a character map, see below) from
//! a start cell `S` to a goal cell `G`. It never sees its position: its only sensor is a
//! **beacon** at the goal that reports the noisy, quantised *geodesic* distance to it (the
//! length of the shortest 4-connected path through free cells), optionally with a **bump
//! sensor**. At each decision it chooses one of four move directions
//! ([`ActionSpace::Discrete`] with `n = 4`: [`NORTH`] 0, [`EAST`] 1, [`SOUTH`] 2, [`WEST`] 3)
//! and, through the engine's duration policy, how many ticks to keep moving that way.
//!
//! * **Dynamics.** Each tick the agent tries to move one cell in the held direction
//!   (north = row - 1, east = column + 1, south = row + 1, west = column - 1). If the target
//!   cell is a wall or lies outside the map the agent stays put and the tick is a *bump*.
//! * **Observation.** `[r]`, or `[r, b]` with [`GridBeaconSpec::bump_sensor`]. The beacon
//!   reading is `r = max(0, q * round((d + noise_std * z) / q))`, `d` the geodesic distance of
//!   the agent's cell to the goal, `z ~ N(0, 1)` drawn afresh for every observation, `q` the
//!   sensor [`resolution`](GridBeaconSpec::resolution) and `round` to the nearest integer
//!   (halves away from zero). `b` is 1 if the tick that produced the observation was a bump,
//!   else 0 (0 after [`Environment::reset`]).
//! * **Reward** of a tick (`[c]` is 1 if `c` holds, else 0; `d` before and after the move):
//!
//!   ```text
//!   r = - tick_cost - decision_cost * [the tick starts a segment] - bump_cost * [bump]
//!       + progress_reward * (d_before - d_after) + goal_reward * [the goal is entered]
//!   ```
//!
//!   The progress term is potential-based: over an episode it sums to
//!   `progress_reward * (d_start - d_end)`, the same for every policy that reaches the goal, so
//!   it only gives partial credit to episodes that do not.
//! * **Termination.** The episode terminates on the tick the agent enters the goal cell, also
//!   in the middle of a segment (the rest of the segment is not run); then `terminated = true`
//!   and `truncated = false`, even on the last allowed tick.
//! * **Truncation.** Otherwise the episode is truncated (`truncated = true`,
//!   `terminated = false`) after [`max_ticks`](GridBeaconSpec::max_ticks) ticks.
//!
//! # Why the duration matters, and depends on the observation
//!
//! Every decision costs `decision_cost` (the sensing and re-planning that self-triggered
//! control saves), so long holds are cheap far from a corner; but holding past the end of a
//! corridor bumps the wall (`bump_cost` and a wasted tick), so near a corner the hold should
//! last exactly as long as the corridor. In the default map (below) the distance reading
//! identifies the corridor, hence both the right direction (south for `d >= 17`, east for
//! `6 <= d <= 16`, north for `d <= 5`) and the right hold (the cells left to the next corner:
//! `d - 16` south, `d - 5` east, anything in the last corridor, which ends at the goal). With
//! `tau_max = 6` and the default rewards, the rule "right direction, hold
//! `min(cells to the corner, 6)`" earns about 16 on average, while the best rule with the same
//! directions and one fixed duration (4) earns about 13 (see the crate's tests).
//!
//! # Map
//!
//! [`GridBeaconSpec::map`] is a list of equally long rows; `#` is a wall, `.` a free cell,
//! `S` the start and `G` the goal (exactly one of each, both free). Cells outside the map are
//! walls. The goal must be reachable from the start. The default, [`DEFAULT_MAP`], is a
//! zigzag of three corridors: 7 cells south, 11 east, 5 north (geodesic distance 23 from the
//! start):
//!
//! ```text
//! ##############
//! #S############
//! #.############
//! #.##########G#
//! #.##########.#
//! #.##########.#
//! #.##########.#
//! #.##########.#
//! #............#
//! ##############
//! ```
//!
//! # Choices
//!
//! * **Noise stream.** One standard-normal draw per observation (at reset and after every
//!   tick), drawn even when `noise_std = 0`, from a `StpsRng` (ChaCha12) seeded by the reset seed: the
//!   same seed and actions give the same episode.
//! * **State.** [`Environment::state`] is `[row, column]` of the agent (row 0 at the top);
//!   [`Environment::set_state`] moves the agent to such a cell (a free cell, connected to the
//!   goal, not the goal itself) without drawing noise or changing the tick count. The
//!   observation returned by the last `reset`/`step` is not recomputed.
//! * **Tick contexts are checked** as in the crane: a segment starts with
//!   `remaining == segment_duration >= 1` and only after `remaining == 1`, and continues with
//!   the same action and `remaining` counting down by one; anything else is an
//!   [`EnvError::Other`]. An action other than `Discrete(0..4)` is an [`EnvError::BadAction`].
//!
//! # Config
//!
//! ```toml
//! [env]
//! type = "grid-beacon"
//! # map = ["#####", "#S.G#", "#####"]    # default: DEFAULT_MAP
//! # noise_std = 0.3, resolution = 1.0, bump_sensor = false,
//! # goal_reward = 10.0, tick_cost = 0.1, decision_cost = 0.5, bump_cost = 1.0,
//! # progress_reward = 0.5, max_ticks = 80
//! ```

use gpstps_core::env::{check_segment, OpenSegment};
use gpstps_core::StpsRng;
use gpstps_core::{Action, ActionSpace, EnvError, EnvSpec, Environment, Step, TickContext};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Index of the move north (row - 1).
pub const NORTH: usize = 0;
/// Index of the move east (column + 1).
pub const EAST: usize = 1;
/// Index of the move south (row + 1).
pub const SOUTH: usize = 2;
/// Index of the move west (column - 1).
pub const WEST: usize = 3;

/// The default map: corridors of 7 cells south, 11 east and 5 north from `S` to `G`.
pub const DEFAULT_MAP: [&str; 10] = [
    "##############",
    "#S############",
    "#.############",
    "#.##########G#",
    "#.##########.#",
    "#.##########.#",
    "#.##########.#",
    "#.##########.#",
    "#............#",
    "##############",
];

fn default_map() -> Vec<String> {
    DEFAULT_MAP.iter().map(|row| row.to_string()).collect()
}
fn default_noise_std() -> f64 {
    0.3
}
fn default_resolution() -> f64 {
    1.0
}
fn default_goal_reward() -> f64 {
    10.0
}
fn default_tick_cost() -> f64 {
    0.1
}
fn default_decision_cost() -> f64 {
    0.5
}
fn default_bump_cost() -> f64 {
    1.0
}
fn default_progress_reward() -> f64 {
    0.5
}
fn default_max_ticks() -> usize {
    80
}

/// Settings of the beacon grid world: the `[env]` table with `type = "grid-beacon"`.
///
/// See the [module docs](self) for the dynamics, observation, reward, termination and
/// truncation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridBeaconSpec {
    /// The maze, one string per row (`#` wall, `.` free, `S` start, `G` goal); default
    /// [`DEFAULT_MAP`].
    #[serde(default = "default_map")]
    pub map: Vec<String>,
    /// Standard deviation (in cells) of the beacon's Gaussian noise, added before
    /// quantisation (finite, `>= 0`; default 0.3).
    #[serde(default = "default_noise_std")]
    pub noise_std: f64,
    /// Quantisation step of the beacon reading, in cells (finite, `> 0`; default 1).
    #[serde(default = "default_resolution")]
    pub resolution: f64,
    /// Append a bump flag (1 if the last tick hit a wall) to the observation (default false).
    #[serde(default)]
    pub bump_sensor: bool,
    /// Reward for entering the goal (finite; default 10).
    #[serde(default = "default_goal_reward")]
    pub goal_reward: f64,
    /// Cost of every tick (finite, `>= 0`; default 0.1).
    #[serde(default = "default_tick_cost")]
    pub tick_cost: f64,
    /// Cost of every decision, charged on the first tick of each segment (finite, `>= 0`;
    /// default 0.5).
    #[serde(default = "default_decision_cost")]
    pub decision_cost: f64,
    /// Cost of a tick spent bumping into a wall (finite, `>= 0`; default 1).
    #[serde(default = "default_bump_cost")]
    pub bump_cost: f64,
    /// Reward per cell of geodesic distance gained (lost when moving away; finite; default 0.5).
    #[serde(default = "default_progress_reward")]
    pub progress_reward: f64,
    /// Ticks after which the episode is truncated (`>= 1`; default 80).
    #[serde(default = "default_max_ticks")]
    pub max_ticks: usize,
}

impl Default for GridBeaconSpec {
    /// The default map and constants.
    fn default() -> Self {
        Self {
            map: default_map(),
            noise_std: default_noise_std(),
            resolution: default_resolution(),
            bump_sensor: false,
            goal_reward: default_goal_reward(),
            tick_cost: default_tick_cost(),
            decision_cost: default_decision_cost(),
            bump_cost: default_bump_cost(),
            progress_reward: default_progress_reward(),
            max_ticks: default_max_ticks(),
        }
    }
}

fn bad(field: &str, message: String) -> EnvError {
    EnvError::BadConfig {
        field: field.to_string(),
        message,
    }
}

fn finite(field: &str, value: f64) -> Result<(), EnvError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(bad(field, format!("is {value}; must be finite")))
    }
}

fn non_negative(field: &str, value: f64) -> Result<(), EnvError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(bad(field, format!("is {value}; must be finite and >= 0")))
    }
}

impl GridBeaconSpec {
    /// Check the settings and build the environment itself (what [`EnvSpec::make`] boxes).
    pub fn build(&self) -> Result<GridBeacon, EnvError> {
        let rows = self.map.len();
        if rows == 0 {
            return Err(bad("map", "has no rows".into()));
        }
        let cols = self.map[0].chars().count();
        if cols == 0 {
            return Err(bad("map", "row 0 is empty".into()));
        }
        let mut free = Vec::with_capacity(rows * cols);
        let mut start = None;
        let mut goal = None;
        for (r, row) in self.map.iter().enumerate() {
            if row.chars().count() != cols {
                return Err(bad(
                    "map",
                    format!(
                        "row {r} has {} cells, row 0 has {cols}; rows must be equally long",
                        row.chars().count()
                    ),
                ));
            }
            for (c, ch) in row.chars().enumerate() {
                match ch {
                    '#' => free.push(false),
                    '.' => free.push(true),
                    'S' | 'G' => {
                        let slot = if ch == 'S' { &mut start } else { &mut goal };
                        if slot.is_some() {
                            return Err(bad("map", format!("has more than one `{ch}`")));
                        }
                        *slot = Some((r, c));
                        free.push(true);
                    }
                    other => {
                        return Err(bad(
                            "map",
                            format!(
                                "row {r}, column {c}: unknown cell `{other}` \
                                 (use `#`, `.`, `S`, `G`)"
                            ),
                        ))
                    }
                }
            }
        }
        let start = start.ok_or_else(|| bad("map", "has no start `S`".into()))?;
        let goal = goal.ok_or_else(|| bad("map", "has no goal `G`".into()))?;
        let distance = geodesic_distances(&free, rows, cols, goal);
        if distance[start.0 * cols + start.1].is_none() {
            return Err(bad(
                "map",
                "the goal cannot be reached from the start".into(),
            ));
        }
        non_negative("noise_std", self.noise_std)?;
        if !(self.resolution.is_finite() && self.resolution > 0.0) {
            return Err(bad(
                "resolution",
                format!("is {}; must be finite and > 0", self.resolution),
            ));
        }
        finite("goal_reward", self.goal_reward)?;
        non_negative("tick_cost", self.tick_cost)?;
        non_negative("decision_cost", self.decision_cost)?;
        non_negative("bump_cost", self.bump_cost)?;
        finite("progress_reward", self.progress_reward)?;
        if self.max_ticks == 0 {
            return Err(bad("max_ticks", "must be at least 1".into()));
        }
        Ok(GridBeacon {
            spec: self.clone(),
            rows,
            cols,
            free,
            distance,
            start,
            goal,
            rng: StpsRng::seed_from_u64(0),
            position: start,
            ticks: 0,
            segment: None,
            bumped: false,
            done: false,
        })
    }
}

/// Breadth-first geodesic distances to `goal` over the free cells (`None`: unreachable).
fn geodesic_distances(
    free: &[bool],
    rows: usize,
    cols: usize,
    goal: (usize, usize),
) -> Vec<Option<u32>> {
    let mut dist = vec![None; rows * cols];
    let mut queue = VecDeque::new();
    dist[goal.0 * cols + goal.1] = Some(0);
    queue.push_back(goal);
    while let Some((r, c)) = queue.pop_front() {
        let d = dist[r * cols + c].expect("queued cells have a distance");
        for dir in [NORTH, EAST, SOUTH, WEST] {
            if let Some((nr, nc)) = neighbour(rows, cols, (r, c), dir) {
                let i = nr * cols + nc;
                if free[i] && dist[i].is_none() {
                    dist[i] = Some(d + 1);
                    queue.push_back((nr, nc));
                }
            }
        }
    }
    dist
}

/// The cell one move in `dir` from `(r, c)`, if it lies inside the map.
fn neighbour(
    rows: usize,
    cols: usize,
    (r, c): (usize, usize),
    dir: usize,
) -> Option<(usize, usize)> {
    match dir {
        NORTH => r.checked_sub(1).map(|r| (r, c)),
        EAST => (c + 1 < cols).then_some((r, c + 1)),
        SOUTH => (r + 1 < rows).then_some((r + 1, c)),
        WEST => c.checked_sub(1).map(|c| (r, c)),
        _ => None,
    }
}

gpstps_core::register!(Env GridBeaconSpec as "grid-beacon": "a maze observed only through a noisy, quantised beacon distance to the goal; four move directions"; example = GridBeaconSpec::default());

#[typetag::serde(name = "grid-beacon")]
impl EnvSpec for GridBeaconSpec {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        Ok(Box::new(self.build()?))
    }

    fn describe(&self) -> String {
        let map = if self.map == default_map() {
            "default map".to_string()
        } else {
            format!(
                "{}x{} map",
                self.map.len(),
                self.map.first().map_or(0, |r| r.chars().count())
            )
        };
        format!(
            "beacon grid world, {map}, beacon noise std {} resolution {}{}, goal {}, \
             tick cost {}, decision cost {}, bump cost {}, progress {}, {} ticks max",
            self.noise_std,
            self.resolution,
            if self.bump_sensor {
                ", bump sensor"
            } else {
                ""
            },
            self.goal_reward,
            self.tick_cost,
            self.decision_cost,
            self.bump_cost,
            self.progress_reward,
            self.max_ticks
        )
    }
}

/// The open segment (the core's checked form carries all the grid needs).
type Segment = OpenSegment;

/// The beacon grid world, built by [`GridBeaconSpec`]. See the [module docs](self).
#[derive(Debug)]
pub struct GridBeacon {
    spec: GridBeaconSpec,
    rows: usize,
    cols: usize,
    free: Vec<bool>,
    distance: Vec<Option<u32>>,
    start: (usize, usize),
    goal: (usize, usize),
    rng: StpsRng,
    position: (usize, usize),
    ticks: usize,
    segment: Option<Segment>,
    bumped: bool,
    done: bool,
}

impl GridBeacon {
    /// The agent's cell `(row, column)`.
    pub fn position(&self) -> (usize, usize) {
        self.position
    }

    /// The goal cell `(row, column)`.
    pub fn goal(&self) -> (usize, usize) {
        self.goal
    }

    /// The start cell `(row, column)`.
    pub fn start(&self) -> (usize, usize) {
        self.start
    }

    /// The true geodesic distance of the agent's cell to the goal.
    pub fn distance(&self) -> u32 {
        self.distance_of(self.position)
            .expect("the agent stays on cells connected to the goal")
    }

    /// The geodesic distance of cell `(row, column)` to the goal (`None`: a wall, outside the
    /// map, or not connected to the goal).
    pub fn distance_of(&self, (r, c): (usize, usize)) -> Option<u32> {
        if r < self.rows && c < self.cols {
            self.distance[r * self.cols + c]
        } else {
            None
        }
    }

    /// Ticks stepped in the episode so far.
    pub fn ticks(&self) -> usize {
        self.ticks
    }

    /// The beacon reading for geodesic distance `d` and standard-normal draw `z`:
    /// `max(0, q * round((d + noise_std * z) / q))`.
    pub fn reading(&self, d: u32, z: f64) -> f64 {
        let q = self.spec.resolution;
        (q * ((f64::from(d) + self.spec.noise_std * z) / q).round()).max(0.0)
    }

    fn observe(&mut self) -> Vec<f64> {
        let z: f64 = StandardNormal.sample(&mut self.rng);
        let r = self.reading(self.distance(), z);
        if self.spec.bump_sensor {
            vec![r, if self.bumped { 1.0 } else { 0.0 }]
        } else {
            vec![r]
        }
    }

    /// Open or continue the segment for this tick, checking the context.
    fn enter_segment(&self, action: usize, ctx: &TickContext) -> Result<Segment, EnvError> {
        check_segment(self.segment, self.ticks, action, ctx)
    }
}

impl Environment for GridBeacon {
    fn action_names(&self) -> Vec<String> {
        ["north", "east", "south", "west"]
            .map(String::from)
            .to_vec()
    }

    fn observation_dim(&self) -> usize {
        if self.spec.bump_sensor {
            2
        } else {
            1
        }
    }

    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete { n: 4 }
    }

    fn reset(&mut self, seed: u64) -> Vec<f64> {
        self.rng = StpsRng::seed_from_u64(seed);
        self.position = self.start;
        self.ticks = 0;
        self.segment = None;
        self.bumped = false;
        self.done = false;
        self.observe()
    }

    fn step(&mut self, action: &Action, ctx: &TickContext) -> Result<Step, EnvError> {
        if self.done {
            return Err(EnvError::Other(
                "step called after the episode ended; call reset first".into(),
            ));
        }
        let dir =
            crate::checks::discrete_action(action, 4, "Discrete(0..4): north, east, south, west")?;
        let segment = self.enter_segment(dir, ctx)?;
        self.ticks += 1;
        let before = self.distance();
        let target = neighbour(self.rows, self.cols, self.position, dir)
            .filter(|&(r, c)| self.free[r * self.cols + c]);
        self.bumped = target.is_none();
        if let Some(cell) = target {
            self.position = cell;
        }
        let after = self.distance();
        let spec = &self.spec;
        let mut reward =
            -spec.tick_cost + spec.progress_reward * (f64::from(before) - f64::from(after));
        if ctx.starts_segment {
            reward -= spec.decision_cost;
        }
        if self.bumped {
            reward -= spec.bump_cost;
        }
        let terminated = self.position == self.goal;
        if terminated {
            reward += spec.goal_reward;
        }
        let truncated = !terminated && self.ticks >= spec.max_ticks;
        self.segment = (ctx.remaining > 1).then_some(segment);
        self.done = terminated || truncated;
        Ok(Step {
            observation: self.observe(),
            reward,
            terminated,
            truncated,
        })
    }

    fn set_state(&mut self, state: &[f64]) -> Result<(), EnvError> {
        let cell = match state {
            [r, c]
                if r.fract() == 0.0
                    && c.fract() == 0.0
                    && *r >= 0.0
                    && *c >= 0.0
                    && *r < self.rows as f64
                    && *c < self.cols as f64 =>
            {
                (*r as usize, *c as usize)
            }
            _ => {
                return Err(EnvError::Other(format!(
                    "grid state must be [row, column] with integer row < {} and column < {}; \
                     got {state:?}",
                    self.rows, self.cols
                )))
            }
        };
        if cell == self.goal {
            return Err(EnvError::Other(format!(
                "cannot place the agent on the goal {cell:?}"
            )));
        }
        if self.distance_of(cell).is_none() {
            return Err(EnvError::Other(format!(
                "cell {cell:?} is a wall or not connected to the goal"
            )));
        }
        self.position = cell;
        Ok(())
    }

    fn state(&self) -> Option<Vec<f64>> {
        Some(vec![self.position.0 as f64, self.position.1 as f64])
    }

    fn observation_range(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        let d_max = self.distance.iter().flatten().copied().max().unwrap_or(0);
        let hi = f64::from(d_max);
        if self.spec.bump_sensor {
            Some((vec![0.0, 0.0], vec![hi, 1.0]))
        } else {
            Some((vec![0.0], vec![hi]))
        }
    }
}
