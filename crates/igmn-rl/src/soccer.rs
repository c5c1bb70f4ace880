//! The robot-soccer task of the paper on igmn-sim's soccer world (feature `experiments`): the
//! task as an [`Environment`], the paper's two per-episode measures, and two baselines that see
//! the eight sonars (the paper's learner sees the same; ours also the goal's bearing,
//! [`GoalBearing`]).
//!
//! Choices (the experiment's report states them too): the robot starts at (−6, 0) facing the
//! goal at x = +9; the ball is placed at rest 1–4 m ahead within ±40°, re-drawn until the sonars
//! see it (igmn-sim); wheel speeds within ±0.3 m/s; d_bg is measured from the ball's centre to
//! the centre of the goal mouth; the reward is igmn-sim's reading of eq. 7 (a rate, paid r·Δt per
//! control step; ±10 for the terminal second of a goal or an out; no reward on the timeout).
//! A decision holds its wheel speeds for `decision_steps` control steps of 0.05 s.

use std::time::Instant;

use igmn_core::{IgmnConfig, Novelty};
use igmn_sim::{Environment as _, Outcome, ScriptedPlayer, Soccer, SoccerParams};

use crate::experiments::episode_seed;
use crate::rng::Rng;
use crate::{
    Actions, AgentConfig, Environment, Exploration, IgmnAgent, Learner, RlError, Step, Target,
};

/// The soccer task as an [`Environment`]: observation the 8 sonar readings (plus the goal's
/// bearing when [`SoccerTask::goal_bearing`] is set), action the two wheel speeds; a goal or an
/// out is terminal, the t_max timeout a truncation.
#[derive(Debug, Clone)]
pub struct SoccerTask {
    /// The simulated game.
    pub game: Soccer,
    /// Control steps (of 0.05 s) per decision.
    pub decision_steps: usize,
    /// When `Some`, every reset clears it and every decision appends (robot x, robot y, ball x,
    /// ball y) in metres (the first row is the start).
    pub trace: Option<Vec<[f64; 4]>>,
    /// Potential-based shaping (a stated deviation from eq. 7; 0: off): each decision's reward
    /// gains F = γΦ(s′) − Φ(s) with Φ = −κ·(a·d_rb + b·d_bg), κ this many seconds and a, b the
    /// weights of eq. 7; Φ = 0 at the end of an episode. Ng, Harada & Russell (1999): it keeps
    /// the optimal policy of the unshaped task.
    pub shaping: f64,
    /// A second potential-based shaping term on the robot–ball distance alone (a stated
    /// deviation from eq. 7; 0: off): Φ gains −`ball_shaping`·d_rb, reward units per metre.
    pub ball_shaping: f64,
    /// The discount per decision the shaping uses (the learner's γ).
    pub shaping_gamma: f64,
    /// When `Some`, the observation gains a ninth value after the sonars: the bearing of the
    /// goal's centre from the robot's heading (rad, in (−π, π], positive to the left), as
    /// [`GoalBearing`] says where it comes from. A stated deviation: the paper's agent sees the
    /// sonars only.
    pub goal_bearing: Option<GoalBearing>,
    /// When set, the observation gains one more value after the goal's bearing (if any): the
    /// bearing of the ball's centre from the robot's heading (rad, in (−π, π]), from the true
    /// poses — what a camera that sees the ball gives, noise-free here. A stated deviation: the
    /// paper's agent finds the ball with its sonars, which see nothing behind ±90°.
    pub ball_bearing: bool,
    phi: f64,
}

impl SoccerTask {
    /// The paper's task with `decision_steps` control steps per decision.
    pub fn new(decision_steps: usize) -> Self {
        SoccerTask {
            game: Soccer::new(SoccerParams::default()),
            decision_steps: decision_steps.max(1),
            trace: None,
            shaping: 0.0,
            ball_shaping: 0.0,
            shaping_gamma: 1.0,
            goal_bearing: None,
            ball_bearing: false,
            phi: 0.0,
        }
    }

    /// The bearing of the goal's centre from the robot's heading (rad, in (−π, π]), from the
    /// pose `source` names.
    pub fn bearing(&self, source: GoalBearing) -> f64 {
        let p = match source {
            GoalBearing::Seen => self.game.robot.pose,
            GoalBearing::DeadReckoned => self.game.robot.odom,
        };
        bearing_from(p, self.game.goal_centre())
    }

    /// The bearing of the ball's centre from the robot's true heading (rad, in (−π, π]).
    pub fn ball_bearing_now(&self) -> f64 {
        bearing_from(self.game.robot.pose, self.game.ball.pos)
    }

    /// The sonars, then the goal's bearing when [`SoccerTask::goal_bearing`] is set, then the
    /// ball's when [`SoccerTask::ball_bearing`] is.
    fn observation(&self, mut sonars: Vec<f64>) -> Vec<f64> {
        if let Some(source) = self.goal_bearing {
            sonars.push(self.bearing(source));
        }
        if self.ball_bearing {
            sonars.push(self.ball_bearing_now());
        }
        sonars
    }

    /// Whether either shaping term is on.
    fn shaped(&self) -> bool {
        self.shaping != 0.0 || self.ball_shaping != 0.0
    }

    /// Φ of the current state (0 when shaping is off).
    fn potential(&self) -> f64 {
        if !self.shaped() {
            return 0.0;
        }
        let (drb, dbg) = self.game.distances();
        let l = self.game.params.field_length;
        -self.shaping * (drb / (4.0 * l) + 2.0 * dbg / l) - self.ball_shaping * drb
    }

    fn record(&mut self) {
        if let Some(t) = &mut self.trace {
            let (r, b) = (self.game.robot.pose, self.game.ball.pos);
            t.push([r.x, r.y, b.x, b.y]);
        }
    }
}

impl Environment for SoccerTask {
    fn observation_dim(&self) -> usize {
        self.game.observation_dim()
            + usize::from(self.goal_bearing.is_some())
            + usize::from(self.ball_bearing)
    }
    fn action_dim(&self) -> usize {
        2
    }
    fn action_bounds(&self) -> Vec<(f64, f64)> {
        self.game.action_bounds()
    }
    fn reset(&mut self, seed: u64) -> Vec<f64> {
        let obs = self.game.reset(seed);
        if let Some(t) = &mut self.trace {
            t.clear();
        }
        self.record();
        self.phi = self.potential();
        self.observation(obs)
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
        self.record();
        let outcome = self.game.outcome;
        if self.shaped() {
            // Φ = 0 at a terminal state (a goal or an out); a timeout is not terminal.
            let next = if matches!(outcome, Outcome::Goal | Outcome::Out) {
                0.0
            } else {
                self.potential()
            };
            reward += self.shaping_gamma * next - self.phi;
            self.phi = next;
        }
        let sonars = self.game.observe();
        Ok(Step {
            observation: self.observation(sonars),
            reward,
            terminal: matches!(outcome, Outcome::Goal | Outcome::Out),
            truncated: outcome == Outcome::Timeout,
        })
    }
}

/// The bearing of `target` from the pose's heading (rad), wrapped into (−π, π] — not
/// igmn_sim's `wrap_angle`, whose [−π, π) would read a target straight behind as −π.
fn bearing_from(p: igmn_sim::Pose, target: igmn_sim::Vec2) -> f64 {
    let b = (target.y - p.y).atan2(target.x - p.x) - p.theta;
    let w = b - std::f64::consts::TAU * (b / std::f64::consts::TAU).round();
    if w <= -std::f64::consts::PI {
        w + std::f64::consts::TAU
    } else {
        w
    }
}

/// Where the goal's bearing of [`SoccerTask::goal_bearing`] comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GoalBearing {
    /// The robot's true pose: what a camera that sees the goal (a landmark of known place, as
    /// in robot soccer) gives, noise-free here.
    Seen,
    /// The robot's odometric pose: dead reckoning from the known start, with the Pioneer's
    /// odometry errors of igmn-sim (per-step slip, heading walk, unequal wheels, and wheels that
    /// keep turning against a wall or the ball).
    DeadReckoned,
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
    /// The episode ended with the ball out of the field.
    pub out: bool,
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
        out: g.outcome == Outcome::Out,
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
    /// A new draw; the observation is ignored.
    fn command(&mut self, _obs: &[f64]) -> Vec<f64> {
        let b = self.bounds.clone();
        b.iter().map(|(l, h)| self.rng.range(*l, *h)).collect()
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
    /// The front sonar (0 = +50° … 5 = −50°) with the shortest reading, and that reading.
    fn nearest_front(sonar: &[f64]) -> Option<(usize, f64)> {
        // Sonars 1..=6 are +50° … −50°.
        sonar
            .get(1..7)
            .unwrap_or(&[])
            .iter()
            .copied()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// The wheel speeds (left, right) for a sonar scan.
    pub fn command(&self, sonar: &[f64]) -> Vec<f64> {
        let v = self.max_speed;
        let Some((k, r)) = Self::nearest_front(sonar) else {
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

/// [`Learner`] for a policy whose `command(obs)` gives the action for an observation: it
/// learns nothing and acts on every observation until the episode ends.
macro_rules! policy_learner {
    ($($t:ty),*) => {$(
        impl Learner for $t {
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
    )*};
}

policy_learner!(RandomPolicy, SonarChaser, BearingChaser);

/// The gain of the bearing chaser the experiment reports (1/rad: a goal 1 rad to the side stops
/// the inner wheel). Chosen from 0.5, 0.7, 0.85, 1, 1.2, 1.5, 2 and 4 on seeds 1000–1015, not
/// the experiment's (docs/rl.md).
pub const BEARING_CHASER_GAIN: f64 = 1.0;

/// The sonar chaser that also reads the goal's bearing, the ninth value of a task with
/// [`SoccerTask::goal_bearing`] (what our agent sees): it searches and turns towards the ball as
/// [`SonarChaser`] does, and while the ball is ahead (±10°) it steers the push towards the goal:
/// the wheel on the goal's side slows by `gain`·|bearing|·speed (at most to a standstill), so a
/// goal to the left curves the push left. A baseline for what the bearing alone is worth; with
/// `gain` 0 it is the sonar chaser.
#[derive(Debug, Clone, Copy)]
pub struct BearingChaser {
    /// The chaser it steers.
    pub chaser: SonarChaser,
    /// Slowing of the inner wheel per radian of the goal's bearing (1/rad).
    pub gain: f64,
}

impl BearingChaser {
    /// The bearing chaser for the task's wheel-speed limit, with `gain`.
    pub fn new(max_speed: f64, gain: f64) -> Self {
        BearingChaser {
            chaser: SonarChaser::new(max_speed),
            gain,
        }
    }
    /// The wheel speeds (left, right) for the 8 sonars followed by the goal's bearing (rad);
    /// without the bearing, the sonar chaser's.
    pub fn command(&self, obs: &[f64]) -> Vec<f64> {
        let c = &self.chaser;
        let (Some(&bearing), Some((k, r))) = (obs.get(8), SonarChaser::nearest_front(obs)) else {
            return c.command(obs);
        };
        if r > c.near || !matches!(k, 2 | 3) {
            return c.command(obs);
        }
        let v = c.max_speed;
        let slow = (self.gain * bearing.abs()).min(1.0);
        if bearing > 0.0 {
            vec![v * (1.0 - slow), v]
        } else {
            vec![v, v * (1.0 - slow)]
        }
    }
}

/// How the soccer agent chooses its wheel speeds.
#[derive(Debug, Clone, PartialEq)]
pub enum SoccerActions {
    /// The paper's continuous Q_max strategy (eq. 5).
    Paper,
    /// Discrete wheel-speed pairs as fractions of the limit (left, right), argmax Q̂ (eq. 4).
    Discrete(Vec<[f64; 2]>),
    /// Continuous wheel speeds by search ([`Actions::Search`]).
    Search {
        /// Grid values per wheel over ± the limit.
        levels: usize,
        /// Refinement rounds.
        refine: usize,
    },
}

/// The IGMN agent's settings on the soccer task: [`IgmnSoccer::ours`] (the default) learns,
/// [`IgmnSoccer::paper`] is the paper's agent, [`IgmnSoccer::first_reading`] the discrete
/// χ² agent of our first soccer run (docs/rl.md, "Robot soccer").
#[derive(Debug, Clone, PartialEq)]
pub struct IgmnSoccer {
    /// Control steps of 0.05 s per decision.
    pub decision_steps: usize,
    /// Discount per second (per decision: γ^(decision length in s)).
    pub gamma_per_s: f64,
    /// The network's learning rule (δ, novelty …; regions are the agent's).
    pub network: IgmnConfig,
    /// The action mode.
    pub actions: SoccerActions,
    /// ε of the ε-greedy choice (discrete and search actions).
    pub epsilon: f64,
    /// Episodes over which ε halves (`None`: constant).
    pub exploration_halflife: Option<f64>,
    /// Rewards summed before bootstrapping ([`AgentConfig::n_step`]).
    pub n_step: usize,
    /// The TD target (SARSA for every preset).
    pub target: Target,
    /// Potential-based shaping κ in seconds ([`SoccerTask::shaping`]; 0: eq. 7 alone).
    pub shaping: f64,
    /// The robot–ball shaping term per metre ([`SoccerTask::ball_shaping`]; 0: none).
    pub ball_shaping: f64,
    /// Domain of the Q values.
    pub q: (f64, f64),
    /// The Q region's own δ ([`AgentConfig::q_delta`]; `None`: the network's).
    pub q_delta: Option<f64>,
    /// Domain of each sonar reading (m).
    pub sonar: (f64, f64),
    /// Stop a run once more than this many units were added (`None`: never).
    pub unit_cap: Option<u64>,
    /// The run's first this many episodes are played by the chaser ([`BearingChaser`] with
    /// [`BEARING_CHASER_GAIN`] when the agent sees the goal's bearing, else the sonar chaser),
    /// with a uniformly random action instead at probability `epsilon` (constant), and the
    /// agent learns from them as from its own (a stated deviation: a teacher; 0 in every
    /// preset). They count in the exploration's half-life like the agent's own episodes.
    pub taught_episodes: usize,
    /// The seed of the agent's exploration (`None`, every preset: the run's seed, which also
    /// places the balls); a probe sets it to tell the two apart.
    pub exploration_seed: Option<u64>,
    /// The agent also sees the goal's bearing ([`SoccerTask::goal_bearing`], domain ±π; a
    /// stated deviation: seen in [`IgmnSoccer::ours`], off in the paper's agent and our first).
    pub goal_bearing: Option<GoalBearing>,
    /// The goal bearing's own δ (`None`: the network's): σ_ini of the bearing is δ·2π, so the
    /// network's δ of 0.2 gives 1.26 rad, wider than the steering the goal needs.
    pub bearing_delta: Option<f64>,
    /// Each sonar's own δ, in the sensors' order (+90° … −90°; empty, every preset: the
    /// network's δ for all eight).
    pub sonar_deltas: Vec<f64>,
    /// The search's preference for actions the model knows ([`AgentConfig::support`]; 0,
    /// every preset: none).
    pub support: f64,
    /// When `Some(δ)`, the agent also sees the ball's bearing ([`SoccerTask::ball_bearing`],
    /// domain ±π) with that δ of its own (a stated deviation; `None` in every preset).
    pub ball_bearing: Option<f64>,
    /// The greedy choice's hysteresis ([`AgentConfig::persistence`], Q̂ units; 0, every
    /// preset: none).
    pub persistence: f64,
    /// The smallest ε the exploration decays to ([`AgentConfig::exploration_floor`]; 0, every
    /// preset).
    pub exploration_floor: f64,
}

impl Default for IgmnSoccer {
    fn default() -> Self {
        IgmnSoccer::ours()
    }
}

impl IgmnSoccer {
    /// Ours (docs/rl.md): the agent of the pendulum — continuous wheel speeds by search (a grid
    /// of 3 per wheel and two refinements), ε-greedy 0.3 halving every 100
    /// episodes, 10-step SARSA returns — deciding every 0.5 s with γ = 0.9 per second, with
    /// potential-based shaping whose potential is the value of standing still
    /// ([`IgmnSoccer::still_kappa`]: κ = 9.74 s), seeing the goal's bearing beside the sonars
    /// ([`GoalBearing::Seen`]) with a δ of its own of 0.05 (σ_ini 0.31 rad, against 1.26 at
    /// the network's δ; since 2026-12-24, docs/rl.md). Its network uses the χ² test (β =
    /// 0.0001 since the bearing's δ, which with β = 0.001 made half again as many units;
    /// 0.01 until the bearing) with δ = 0.2: with the preset's Q error over the 8 sonars it
    /// added 3,187 units in 20 episodes (measured), and a decision then costs 13 ms.
    pub fn ours() -> Self {
        let mut s = IgmnSoccer {
            decision_steps: 10,
            gamma_per_s: 0.9,
            network: IgmnConfig::classic(Vec::new())
                .removal(igmn_core::Removal::Off)
                .delta(0.2)
                .novelty(Novelty::ChiSquare { beta: 0.0001 }),
            actions: SoccerActions::Search {
                levels: 3,
                refine: 2,
            },
            epsilon: 0.3,
            exploration_halflife: Some(100.0),
            n_step: 10,
            target: Target::Sarsa,
            shaping: 0.0,
            ball_shaping: 0.0,
            q: (-15.0, 10.0),
            q_delta: None,
            sonar: (0.1, 5.0),
            unit_cap: None,
            taught_episodes: 0,
            exploration_seed: None,
            goal_bearing: Some(GoalBearing::Seen),
            bearing_delta: Some(0.05),
            sonar_deltas: Vec::new(),
            support: 0.0,
            ball_bearing: None,
            persistence: 0.0,
            exploration_floor: 0.0,
        };
        s.shaping = s.still_kappa();
        s
    }

    /// The shaping's κ for which Φ = −κ·(a·d_rb + b·d_bg) is the return of a world that
    /// stays as it is: κ = T / (1 − γ), T the decision's length and γ the discount per
    /// decision. A decision in which nothing moves pays −c·T (c = a·d_rb + b·d_bg) and gains
    /// F = (γ − 1)·Φ = c·T back, so its shaped reward is 0: Q̂ learns what an action changes,
    /// not the distances the sonars cannot see (docs/rl.md).
    pub fn still_kappa(&self) -> f64 {
        self.decision_s() / (1.0 - self.gamma())
    }

    /// A decision's length in seconds (the simulator's Δt times `decision_steps`).
    pub fn decision_s(&self) -> f64 {
        SoccerParams::default().dt * self.decision_steps as f64
    }

    /// The paper's agent: continuous wheel speeds by the Q_max strategy (eq. 5), a decision
    /// every `decision_steps` control steps of 0.05 s, γ = 0.9 per second, one-step SARSA, eq. 7
    /// alone, with the learning rule `network` (the paper: δ = 0.01, ε_max = 0.1).
    pub fn paper(network: IgmnConfig, decision_steps: usize) -> Self {
        IgmnSoccer {
            decision_steps: decision_steps.max(1),
            network,
            actions: SoccerActions::Paper,
            epsilon: 0.1,
            exploration_halflife: None,
            n_step: 1,
            shaping: 0.0,
            goal_bearing: None,
            bearing_delta: None,
            ..IgmnSoccer::ours()
        }
    }

    /// Our first soccer agent (before the RL issue): five discrete wheel-speed pairs by
    /// ε-greedy 0.1 argmax Q̂, δ = 0.2 and the χ² test (β = 0.01), γ = 0.9 per 0.5 s decision,
    /// one-step SARSA, eq. 7 alone.
    pub fn first_reading() -> Self {
        IgmnSoccer {
            decision_steps: 10,
            gamma_per_s: 0.81,
            network: IgmnConfig::classic(Vec::new())
                .removal(igmn_core::Removal::Off)
                .delta(0.2)
                .novelty(Novelty::ChiSquare { beta: 0.01 }),
            actions: SoccerActions::Discrete(vec![
                [1.0, 1.0],
                [0.5, 1.0],
                [1.0, 0.5],
                [-0.5, 0.5],
                [0.5, -0.5],
            ]),
            epsilon: 0.1,
            exploration_halflife: None,
            n_step: 1,
            shaping: 0.0,
            goal_bearing: None,
            bearing_delta: None,
            ..IgmnSoccer::ours()
        }
    }

    /// Discount per decision.
    pub fn gamma(&self) -> f64 {
        self.gamma_per_s.powf(self.decision_s())
    }

    /// The task these settings learn (its decision length and shaping).
    pub fn task(&self) -> SoccerTask {
        let mut t = SoccerTask::new(self.decision_steps);
        t.shaping = self.shaping;
        t.ball_shaping = self.ball_shaping;
        t.shaping_gamma = self.gamma();
        t.goal_bearing = self.goal_bearing;
        t.ball_bearing = self.ball_bearing.is_some();
        t
    }

    /// The agent for `task`, exploring with `seed`.
    pub fn agent(&self, task: &SoccerTask, seed: u64) -> Result<IgmnAgent, RlError> {
        let bounds = task.action_bounds();
        let v = bounds[0].1;
        let mut domains = vec![self.sonar; task.game.observation_dim()];
        if task.goal_bearing.is_some() {
            domains.push((-std::f64::consts::PI, std::f64::consts::PI));
        }
        if task.ball_bearing {
            domains.push((-std::f64::consts::PI, std::f64::consts::PI));
        }
        let mut cfg = AgentConfig::new(domains, bounds, self.q, self.gamma())
            .target(self.target)
            .network(self.network.clone())
            .seed(seed);
        cfg.n_step = self.n_step;
        cfg.q_delta = self.q_delta;
        cfg.support = self.support;
        cfg.persistence = self.persistence;
        cfg.exploration_floor = self.exploration_floor;
        let sonars = task.game.observation_dim();
        if !self.sonar_deltas.is_empty() && self.sonar_deltas.len() != sonars {
            return Err(RlError::Dimension {
                what: "sonar deltas",
                expected: sonars,
                got: self.sonar_deltas.len(),
            });
        }
        let bearing = self.bearing_delta.filter(|_| task.goal_bearing.is_some());
        let ball = self.ball_bearing.filter(|_| task.ball_bearing);
        if bearing.is_some() || ball.is_some() || !self.sonar_deltas.is_empty() {
            let mut deltas = vec![self.network.delta; cfg.state.len()];
            for (d, s) in deltas.iter_mut().zip(&self.sonar_deltas) {
                *d = *s;
            }
            // The goal's bearing follows the sonars, the ball's comes last.
            if let Some(d) = bearing {
                deltas[sonars] = d;
            }
            if let Some(d) = ball {
                *deltas.last_mut().expect("the ball bearing's domain") = d;
            }
            cfg.state_deltas = deltas;
        }
        cfg.exploration_halflife = self.exploration_halflife;
        let exploration = Exploration::EpsilonGreedy(self.epsilon);
        match &self.actions {
            SoccerActions::Paper => {}
            SoccerActions::Discrete(levels) => {
                cfg = cfg.actions(Actions::Discrete {
                    levels: levels.iter().map(|l| vec![l[0] * v, l[1] * v]).collect(),
                    exploration,
                });
            }
            SoccerActions::Search { levels, refine } => {
                cfg = cfg.actions(Actions::Search {
                    levels: *levels,
                    refine: *refine,
                    exploration,
                });
            }
        }
        IgmnAgent::new(cfg)
    }
}

/// One learning run on the soccer task.
#[derive(Debug, Clone, PartialEq)]
pub struct SoccerRun {
    /// The measures of every episode, in order.
    pub episodes: Vec<SoccerEpisode>,
    /// Units added during the run.
    pub units_added: u64,
    /// Units alive at the end.
    pub units_alive: usize,
    /// The last episode's trajectory (see [`SoccerTask::trace`]).
    pub last_trace: Vec<[f64; 4]>,
    /// Decisions taken over the run.
    pub decisions: u64,
    /// Wall-clock seconds of the run.
    pub wall_s: f64,
    /// The run stopped at the unit cap (`episodes` holds the episodes completed before).
    pub capped: bool,
}

/// Runs the IGMN agent for `episodes` episodes; episode `ep` places the ball from
/// [`episode_seed`]`(seed, ep)`, the agent explores with `seed`. `on_episode` is called after
/// each episode (for a progress bar).
pub fn soccer_run(
    s: &IgmnSoccer,
    seed: u64,
    episodes: usize,
    on_episode: &(dyn Fn() + Sync),
) -> Result<SoccerRun, RlError> {
    let t0 = Instant::now();
    let mut task = s.task();
    let mut agent = s.agent(&task, s.exploration_seed.unwrap_or(seed))?;
    let mut out = Vec::with_capacity(episodes);
    let mut decisions = 0;
    let mut capped = false;
    let mut teach_rng = Rng::new(seed ^ 0x7EAC_4E12);
    for ep in 0..episodes {
        if ep + 1 == episodes {
            task.trace = Some(Vec::new());
        }
        let played = if ep < s.taught_episodes {
            let bounds = task.action_bounds();
            let mut learner = Taught {
                agent: &mut agent,
                cap: s.unit_cap,
                // Without the goal's bearing a ninth value would be the ball's: gain 0 is
                // the sonar chaser whatever it reads there.
                teacher: BearingChaser::new(
                    bounds[0].1,
                    if s.goal_bearing.is_some() {
                        BEARING_CHASER_GAIN
                    } else {
                        0.0
                    },
                ),
                bounds,
                epsilon: s.epsilon,
                rng: &mut teach_rng,
            };
            soccer_episode(&mut task, &mut learner, episode_seed(seed, ep))
        } else {
            let mut learner = crate::experiments::Capped {
                agent: &mut agent,
                cap: s.unit_cap,
            };
            soccer_episode(&mut task, &mut learner, episode_seed(seed, ep))
        };
        let e = match played {
            Ok(e) => e,
            Err(e) if crate::experiments::is_capped(&e) => {
                capped = true;
                break;
            }
            Err(e) => return Err(e),
        };
        // Episode times are sums of 0.05 s steps: round off their error before counting.
        decisions +=
            (e.length_s / (task.game.params.dt * s.decision_steps as f64) - 1e-6).ceil() as u64;
        out.push(e);
        on_episode();
    }
    Ok(SoccerRun {
        episodes: out,
        units_added: agent.units_added(),
        units_alive: agent.network().len(),
        last_trace: task.trace.take().unwrap_or_default(),
        decisions,
        wall_s: t0.elapsed().as_secs_f64(),
        capped,
    })
}

/// A learner whose actions come from a teacher (the chaser — [`BearingChaser`], which is the
/// sonar chaser on a task without the bearing — or a uniformly random action at probability
/// `epsilon`) while `agent` learns every transition as its own (SARSA
/// bootstrapped on the teacher's next action, n-step as the agent is configured).
struct Taught<'a> {
    agent: &'a mut IgmnAgent,
    cap: Option<u64>,
    teacher: BearingChaser,
    bounds: Vec<(f64, f64)>,
    epsilon: f64,
    rng: &'a mut Rng,
}

impl Learner for Taught<'_> {
    fn start(&mut self, obs: &[f64]) -> Result<Vec<f64>, RlError> {
        self.agent.start_episode();
        Ok(teach(
            &self.teacher,
            &self.bounds,
            self.epsilon,
            self.rng,
            obs,
        ))
    }
    fn observe(
        &mut self,
        obs: &[f64],
        action: &[f64],
        step: &Step,
    ) -> Result<Option<Vec<f64>>, RlError> {
        crate::experiments::check_cap(self.agent, self.cap)?;
        let Taught {
            agent,
            teacher,
            bounds,
            epsilon,
            rng,
            ..
        } = self;
        agent.observe_then(obs, action, step, |_, next_obs| {
            Ok(teach(teacher, bounds, *epsilon, rng, next_obs))
        })
    }
}

/// The teacher's action at `obs`: uniformly random in `bounds` at probability `epsilon`, the
/// chaser's otherwise.
fn teach(
    teacher: &BearingChaser,
    bounds: &[(f64, f64)],
    epsilon: f64,
    rng: &mut Rng,
    obs: &[f64],
) -> Vec<f64> {
    if rng.uniform() < epsilon {
        bounds.iter().map(|(l, h)| rng.range(*l, *h)).collect()
    } else {
        teacher.command(obs)
    }
}

/// Which baseline to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Baseline {
    /// [`RandomPolicy`].
    Random,
    /// [`SonarChaser`].
    Scripted,
    /// [`BearingChaser`] with this gain (1/rad), on the task with the seen goal bearing.
    ScriptedBearing(f64),
}

/// The baseline's measures on the episodes `episode_seed(seed, ep)` for `ep` in `episodes`
/// (the same ball placements the learner meets there), a decision every `decision_steps`.
pub fn baseline_run(
    which: Baseline,
    decision_steps: usize,
    seed: u64,
    episodes: std::ops::Range<usize>,
) -> Result<Vec<SoccerEpisode>, RlError> {
    let mut task = SoccerTask::new(decision_steps);
    if matches!(which, Baseline::ScriptedBearing(_)) {
        task.goal_bearing = Some(GoalBearing::Seen);
    }
    let bounds = task.action_bounds();
    episodes
        .map(|ep| {
            let es = episode_seed(seed, ep);
            match which {
                Baseline::Random => {
                    let mut p = RandomPolicy::new(bounds.clone(), es ^ 0x5EED);
                    soccer_episode(&mut task, &mut p, es)
                }
                Baseline::Scripted => {
                    soccer_episode(&mut task, &mut SonarChaser::new(bounds[0].1), es)
                }
                Baseline::ScriptedBearing(gain) => {
                    soccer_episode(&mut task, &mut BearingChaser::new(bounds[0].1, gain), es)
                }
            }
        })
        .collect()
}

/// The task's minimum episode time for our world, measured: for each placement
/// `episode_seed(seed, ep)`, the time to goal of igmn-sim's [`ScriptedPlayer`] (on the true
/// state, at the wheel-speed limit; near-minimal for that placement), and the straight-line
/// bound (robot to ball, then ball to goal, at the limit). Returns (scripted times of the
/// placements it scored, bounds of all placements).
pub fn minimum_times(seed: u64, placements: usize) -> (Vec<f64>, Vec<f64>) {
    let mut game = Soccer::new(SoccerParams::default());
    let mut scripted = Vec::new();
    let mut bounds = Vec::new();
    for ep in 0..placements {
        let es = episode_seed(seed, ep);
        igmn_sim::Environment::reset(&mut game, es);
        let (drb, dbg) = game.distances();
        let r = game.params.ball_radius;
        let v = game.params.max_wheel_speed;
        bounds.push(((drb - r).max(0.0) + (dbg - game.params.goal_half_width).max(0.0)) / v);
        if let Some(t) = ScriptedPlayer::time_to_goal(&mut game, es) {
            scripted.push(t);
        }
    }
    (scripted, bounds)
}
