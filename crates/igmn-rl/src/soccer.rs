//! The robot-soccer task of the paper on igmn-sim's soccer world (feature `experiments`): the
//! task as an [`Environment`], the paper's two per-episode measures, and two baselines that see
//! what a learner sees (the eight sonars).
//!
//! Choices (the experiment's report states them too): the robot starts at (−6, 0) facing the
//! goal at x = +9; the ball is placed at rest 1–4 m ahead within ±40°, re-drawn until the sonars
//! see it (igmn-sim); wheel speeds within ±0.3 m/s; d_bg is measured from the ball's centre to
//! the centre of the goal mouth; the reward is igmn-sim's reading of eq. 7 (a rate, paid r·Δt per
//! control step; ±10 for the terminal second of a goal or an out; no reward on the timeout).
//! A decision holds its wheel speeds for `decision_steps` control steps of 0.05 s.

use igmn_sim::{Environment as _, Outcome, Soccer, SoccerParams};

use crate::rng::Rng;
use crate::{Environment, Learner, RlError, Step};

/// The soccer task as an [`Environment`]: observation the 8 sonar readings, action the two
/// wheel speeds; a goal or an out is terminal, the t_max timeout a truncation.
#[derive(Debug, Clone)]
pub struct SoccerTask {
    /// The simulated game.
    pub game: Soccer,
    /// Control steps (of 0.05 s) per decision.
    pub decision_steps: usize,
}

impl SoccerTask {
    /// The paper's task with `decision_steps` control steps per decision.
    pub fn new(decision_steps: usize) -> Self {
        SoccerTask {
            game: Soccer::new(SoccerParams::default()),
            decision_steps: decision_steps.max(1),
        }
    }
}

impl Environment for SoccerTask {
    fn observation_dim(&self) -> usize {
        self.game.observation_dim()
    }
    fn action_dim(&self) -> usize {
        2
    }
    fn action_bounds(&self) -> Vec<(f64, f64)> {
        self.game.action_bounds()
    }
    fn reset(&mut self, seed: u64) -> Vec<f64> {
        self.game.reset(seed)
    }
    fn step(&mut self, action: &[f64]) -> Result<Step, RlError> {
        // The sonars are read once per decision, after its last control step.
        let mut reward = 0.0;
        for _ in 0..self.decision_steps {
            reward += self
                .game
                .advance(action)
                .map_err(|e| RlError::Environment(e.to_string()))?;
            if self.game.outcome != Outcome::Playing {
                break;
            }
        }
        let outcome = self.game.outcome;
        Ok(Step {
            observation: self.game.observe(),
            reward,
            terminal: matches!(outcome, Outcome::Goal | Outcome::Out),
            truncated: outcome == Outcome::Timeout,
        })
    }
}

/// The paper's measures of one episode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SoccerEpisode {
    /// Ball–goal distance at the end (m; 0 on a goal).
    pub final_distance_m: f64,
    /// Time until the ball hit the goal (s); t_max when it did not.
    pub time_to_goal_s: f64,
    /// The episode ended with a goal.
    pub goal: bool,
    /// The sum of the rewards.
    pub ret: f64,
    /// The episode's length (s).
    pub length_s: f64,
}

/// Runs one episode of `learner` (reset with `seed`) and measures it.
pub fn soccer_episode<L: Learner + ?Sized>(
    task: &mut SoccerTask,
    learner: &mut L,
    seed: u64,
) -> Result<SoccerEpisode, RlError> {
    let ep = crate::run_episode(task, learner, seed, usize::MAX, |_| {})?;
    let g = &task.game;
    let goal = g.outcome == Outcome::Goal;
    Ok(SoccerEpisode {
        final_distance_m: if goal { 0.0 } else { g.distances().1 },
        time_to_goal_s: if goal { g.time } else { g.params.max_time },
        goal,
        ret: ep.ret,
        length_s: g.time,
    })
}

/// A baseline that drives with uniformly random wheel speeds, a new draw each decision.
#[derive(Debug, Clone)]
pub struct RandomPolicy {
    rng: Rng,
    bounds: Vec<(f64, f64)>,
}

impl RandomPolicy {
    /// A random policy over `bounds`, seeded.
    pub fn new(bounds: Vec<(f64, f64)>, seed: u64) -> Self {
        RandomPolicy {
            rng: Rng::new(seed),
            bounds,
        }
    }
    fn draw(&mut self) -> Vec<f64> {
        let b = self.bounds.clone();
        b.iter().map(|(l, h)| self.rng.range(*l, *h)).collect()
    }
}

impl Learner for RandomPolicy {
    fn start(&mut self, _obs: &[f64]) -> Result<Vec<f64>, RlError> {
        Ok(self.draw())
    }
    fn observe(
        &mut self,
        _obs: &[f64],
        _action: &[f64],
        step: &Step,
    ) -> Result<Option<Vec<f64>>, RlError> {
        Ok((!(step.terminal || step.truncated)).then(|| self.draw()))
    }
}

/// A hand-written baseline that sees only the sonars (left to right at +90°, +50°, +30°,
/// +10°, −10°, −30°, −50°, −90°): it turns towards the front sonar (±50° and inside) with the
/// shortest reading — the ball, while it is the nearest thing ahead — and drives at full speed
/// when that sonar is within ±10°, so it pushes the ball ahead of it; with nothing within
/// `near` metres ahead it turns on the spot to search.
#[derive(Debug, Clone, Copy)]
pub struct SonarChaser {
    /// Wheel-speed limit (m/s).
    pub max_speed: f64,
    /// Readings beyond this (m) do not count as the ball.
    pub near: f64,
}

impl SonarChaser {
    /// The chaser for the task's wheel-speed limit.
    pub fn new(max_speed: f64) -> Self {
        SonarChaser {
            max_speed,
            near: 4.5,
        }
    }
    /// The wheel speeds (left, right) for a sonar scan.
    pub fn command(&self, sonar: &[f64]) -> Vec<f64> {
        let v = self.max_speed;
        // Sonars 1..=6 are +50° … −50°.
        let front = sonar.get(1..7).unwrap_or(&[]);
        let Some((k, r)) = front
            .iter()
            .copied()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
        else {
            return vec![0.0, 0.0];
        };
        if r > self.near {
            return vec![-0.5 * v, 0.5 * v];
        }
        match k {
            // +50°, +30°: turn left.
            0 | 1 => vec![-0.3 * v, 0.6 * v],
            // +10°, −10°: ahead.
            2 | 3 => vec![v, v],
            // −30°, −50°: turn right.
            _ => vec![0.6 * v, -0.3 * v],
        }
    }
}

impl Learner for SonarChaser {
    fn start(&mut self, obs: &[f64]) -> Result<Vec<f64>, RlError> {
        Ok(self.command(obs))
    }
    fn observe(
        &mut self,
        _obs: &[f64],
        _action: &[f64],
        step: &Step,
    ) -> Result<Option<Vec<f64>>, RlError> {
        Ok((!(step.terminal || step.truncated)).then(|| self.command(&step.observation)))
    }
}
