//! The robot-soccer task: a ball on the field of [`World::soccer_field`], pushed by the robot.

use serde::{Deserialize, Serialize};

use crate::env::{Environment, Step, check_action};
use crate::error::{Result, SimError};
use crate::geometry::{Circle, Rect, Segment, Vec2};
use crate::noise::Noise;
use crate::robot::{Robot, RobotParams};
use crate::sensors::SonarArray;
use crate::world::World;

/// Parameters of the task; defaults are the paper's where it gives them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SoccerParams {
    /// Control step (s).
    pub dt: f64,
    /// Episode limit t_max (s).
    pub max_time: f64,
    /// Ball radius (m): 70 cm circumference.
    pub ball_radius: f64,
    /// Ball mass (kg).
    pub ball_mass: f64,
    /// Rolling-friction deceleration (m/s²).
    pub rolling_decel: f64,
    /// Restitution of ball–wall and ball–post impacts.
    pub wall_restitution: f64,
    /// Restitution of ball–robot impacts (low, so the robot can lead the ball).
    pub robot_restitution: f64,
    /// Field length L (m), along x.
    pub field_length: f64,
    /// Field width (m), along y.
    pub field_width: f64,
    /// Half the goal width (m).
    pub goal_half_width: f64,
    /// Ball sub-steps per control step.
    pub substeps: usize,
    /// The robot's wheel-speed limit in this task (m/s), applied at every reset. Chosen so
    /// that the fastest episode — a scripted player on the true state, [`ScriptedPlayer`] —
    /// takes about the paper's 60 s on average over ball placements (docs/bench/sim.md gives
    /// the measured figure). A Pioneer 3-DX can go 1.2 m/s; at that speed a goal takes ~13 s.
    pub max_wheel_speed: f64,
    /// How long "r(t) = ±10 for a second" lasts (s): the terminal step of a goal or an out
    /// pays ±10 × this (see [`Soccer::step`]).
    pub terminal_seconds: f64,
}

impl Default for SoccerParams {
    fn default() -> Self {
        SoccerParams {
            dt: 0.05,
            max_time: 300.0,
            ball_radius: 0.70 / (2.0 * std::f64::consts::PI),
            ball_mass: 0.45,
            rolling_decel: 0.3,
            wall_restitution: 0.6,
            robot_restitution: 0.2,
            field_length: 18.0,
            field_width: 12.0,
            goal_half_width: 1.0,
            substeps: 10,
            max_wheel_speed: SOCCER_WHEEL_SPEED,
            terminal_seconds: 1.0,
        }
    }
}

/// The default wheel-speed limit of the soccer task (m/s): see [`SoccerParams::max_wheel_speed`].
pub const SOCCER_WHEEL_SPEED: f64 = 0.3;

/// The ball: position and velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Ball {
    /// Centre (m).
    pub pos: Vec2,
    /// Velocity (m/s).
    pub vel: Vec2,
}

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Outcome {
    /// Still playing.
    Playing,
    /// The ball entered the goal at x = +L/2 (+10).
    Goal,
    /// The ball left the field (−10).
    Out,
    /// t_max reached.
    Timeout,
}

/// Reflects `vel` off a surface with unit normal `n` (pointing towards the ball) when the ball
/// moves into it: the normal component is reversed and scaled by `e`, the tangential one kept.
pub fn bounce(vel: Vec2, n: Vec2, e: f64) -> Vec2 {
    let vn = vel.dot(n);
    if vn >= 0.0 {
        return vel;
    }
    vel.minus(n.scale((1.0 + e) * vn))
}

/// The task: robot, ball, sonars, reward of the paper's equation 7.
///
/// The robot (9 kg) is kinematic: it is driven by its wheel speeds and pushes the ball (450 g)
/// as an infinitely heavy body would; the ball bounces off it with a low restitution, so a robot
/// driving into the ball keeps it ahead ("leads" it). Everything is 2-D: the goal's height and
/// the ball's spin are not modelled.
#[derive(Debug, Clone)]
pub struct Soccer {
    /// Parameters.
    pub params: SoccerParams,
    /// The field.
    pub world: World,
    /// The robot.
    pub robot: Robot,
    /// The ball.
    pub ball: Ball,
    /// The sonar ring (it sees walls, posts and the ball).
    pub sonar: SonarArray,
    /// Time since the episode started (s).
    pub time: f64,
    /// How the episode stands.
    pub outcome: Outcome,
    noise: Noise,
}

impl Soccer {
    /// A task on the standard field (call `reset` to start).
    pub fn new(params: SoccerParams) -> Self {
        let world = World::soccer_field();
        // The task's wheel-speed limit from the start: the action bounds are read before the
        // first reset (a learner's action domain, a baseline's speed).
        let mut robot_params = RobotParams::pioneer();
        robot_params.max_wheel_speed = params.max_wheel_speed;
        let robot = Robot::new(robot_params, world.start, 0);
        Soccer {
            params,
            robot,
            world,
            ball: Ball::default(),
            sonar: SonarArray::pioneer(),
            time: 0.0,
            outcome: Outcome::Playing,
            noise: Noise::new(0),
        }
    }

    /// The ball as an obstacle for rays.
    pub fn ball_circle(&self) -> Circle {
        Circle {
            c: self.ball.pos,
            r: self.params.ball_radius,
        }
    }

    /// Centre of the target goal.
    pub fn goal_centre(&self) -> Vec2 {
        Vec2::new(0.5 * self.params.field_length, 0.0)
    }

    /// Distance robot–ball and ball–goal.
    pub fn distances(&self) -> (f64, f64) {
        (
            self.robot.pose.pos().dist(self.ball.pos),
            self.ball.pos.dist(self.goal_centre()),
        )
    }

    /// Advances the ball by `h` seconds: rolling friction, then impacts with walls, posts and
    /// the robot body (moving with linear velocity `rv` and angular velocity `rw`).
    pub fn advance_ball(&mut self, h: f64, rv: Vec2, rw: f64) {
        let body = self.robot.body();
        self.advance_ball_by(h, rv, rw, &body);
    }

    /// [`Soccer::advance_ball`] against the robot's `body` (computed once per control step:
    /// the robot does not move during the ball's sub-steps).
    fn advance_ball_by(&mut self, h: f64, rv: Vec2, rw: f64, body: &Rect) {
        let p = self.params;
        let r = p.ball_radius;
        let speed = self.ball.vel.norm();
        if speed > 0.0 {
            let s2 = (speed - p.rolling_decel * h).max(0.0);
            self.ball.vel = self.ball.vel.scale(s2 / speed);
        }
        self.ball.pos = self.ball.pos.plus(self.ball.vel.scale(h));
        for s in &self.world.walls {
            collide_segment(&mut self.ball, s, r, p.wall_restitution);
        }
        for c in &self.world.circles {
            let d = self.ball.pos.minus(c.c);
            let dist = d.norm();
            if dist < r + c.r && dist > 0.0 {
                let n = d.scale(1.0 / dist);
                self.ball.pos = c.c.plus(n.scale(r + c.r));
                self.ball.vel = bounce(self.ball.vel, n, p.wall_restitution);
            }
        }
        // A ball farther from the body's centre than its corners plus the radius cannot touch
        // it: skip the exact test (two rotations) then.
        if body.out_of_reach(self.ball.pos.dist(body.centre), r) {
            return;
        }
        let q = body.closest(self.ball.pos);
        let d = self.ball.pos.minus(q);
        let dist = d.norm();
        if dist < r {
            let n = if dist > 1e-12 {
                d.scale(1.0 / dist)
            } else {
                self.ball
                    .pos
                    .minus(body.centre)
                    .scale(1.0 / self.ball.pos.dist(body.centre).max(1e-12))
            };
            self.ball.pos = q.plus(n.scale(r));
            // Velocity of the body at the contact point.
            let arm = q.minus(body.centre);
            let vc = rv.plus(Vec2::new(-rw * arm.y, rw * arm.x));
            let rel = bounce(self.ball.vel.minus(vc), n, p.robot_restitution);
            self.ball.vel = rel.plus(vc);
        }
    }

    fn judge(&mut self) {
        let p = self.params;
        let (hx, hy) = (0.5 * p.field_length, 0.5 * p.field_width);
        let b = self.ball.pos;
        if b.x > hx && b.y.abs() < p.goal_half_width {
            self.outcome = Outcome::Goal;
        } else if b.x.abs() > hx || b.y.abs() > hy {
            self.outcome = Outcome::Out;
        } else if self.time >= p.max_time - 1e-9 {
            self.outcome = Outcome::Timeout;
        }
    }

    /// Places the robot at the start and the ball at `ball` (at rest), and starts an episode.
    pub fn reset_with_ball(&mut self, ball: Vec2, seed: u64) -> Vec<f64> {
        let mut params = RobotParams::pioneer();
        params.max_wheel_speed = self.params.max_wheel_speed;
        self.robot = Robot::new(params, self.world.start, seed);
        self.ball = Ball {
            pos: ball,
            vel: Vec2::default(),
        };
        self.time = 0.0;
        self.outcome = Outcome::Playing;
        self.noise = Noise::new(seed ^ 0x0050_CCE2);
        self.observe()
    }

    /// The sonar readings now (with the task's noise, which advances). [`Environment::step`]
    /// returns them after every control step; a caller that acts less often can
    /// [`Soccer::advance`] several steps and read the sonars once.
    pub fn observe(&mut self) -> Vec<f64> {
        let ball = [self.ball_circle()];
        self.sonar
            .scan(&self.world, &self.robot.pose, &ball, Some(&mut self.noise))
    }

    /// The reward rate r(t) of the paper's equation 7 for the current state (per second):
    /// a·(−d_rb) + b·(−d_bg) with a = 1/(4L), b = 2/L while playing; +10 on a goal, −10 when the
    /// ball is out. Equation 7 as printed says "if d_bg > 0" for the goal case and d_bo for d_bg:
    /// we read it as goal ⇔ the ball crossed the goal line between the posts, d_bg the distance
    /// from the ball's centre to the centre of the goal mouth, d_rb robot centre to ball centre.
    pub fn reward(&self) -> f64 {
        match self.outcome {
            Outcome::Goal => 10.0,
            Outcome::Out => -10.0,
            _ => {
                let l = self.params.field_length;
                let (drb, dbg) = self.distances();
                (1.0 / (4.0 * l)) * -drb + (2.0 / l) * -dbg
            }
        }
    }

    /// The reward of one control step: r(t) is a rate, so a step pays r·Δt while playing (and
    /// on a timeout, which the paper leaves reward-free: no bonus); the goal's "10 for a second"
    /// and the out's "−10 for a second" pay ±10 × `terminal_seconds` on the step that ends the
    /// episode. The return of an episode is thus ∫ r(t) dt.
    pub fn step_reward(&self) -> f64 {
        match self.outcome {
            Outcome::Goal | Outcome::Out => self.reward() * self.params.terminal_seconds,
            _ => self.reward() * self.params.dt,
        }
    }

    /// `true` if the noise-free sonars see the ball now: some reading is shorter with the ball
    /// than without it.
    pub fn ball_in_view(&self) -> bool {
        let with = self
            .sonar
            .scan(&self.world, &self.robot.pose, &[self.ball_circle()], None);
        let without = self.sonar.scan(&self.world, &self.robot.pose, &[], None);
        with.iter().zip(&without).any(|(a, b)| a + 1e-6 < *b)
    }
}

/// `true` if the two balls are equal bit for bit (a NaN equals itself; 0 and −0 differ).
fn same_bits(a: &Ball, b: &Ball) -> bool {
    let bits = |x: &Ball| [x.pos.x, x.pos.y, x.vel.x, x.vel.y].map(f64::to_bits);
    bits(a) == bits(b)
}

fn collide_segment(ball: &mut Ball, s: &Segment, r: f64, e: f64) {
    let q = s.closest(ball.pos);
    let d = ball.pos.minus(q);
    let dist = d.norm();
    if dist < r && dist > 0.0 {
        let n = d.scale(1.0 / dist);
        ball.pos = q.plus(n.scale(r));
        ball.vel = bounce(ball.vel, n, e);
    }
}

impl Environment for Soccer {
    fn observation_dim(&self) -> usize {
        self.sonar.len()
    }
    fn action_dim(&self) -> usize {
        2
    }
    fn action_bounds(&self) -> Vec<(f64, f64)> {
        let m = self.robot.params.max_wheel_speed;
        vec![(-m, m), (-m, m)]
    }
    /// Robot at (−6, 0) facing +x; ball at rest, uniform over 1–4 m ahead and ±40° of bearing,
    /// re-placed until the noise-free sonars see it (bounded: after 1,000 misses the ball goes
    /// 2 m straight ahead, which the ±10° sonars always see).
    fn reset(&mut self, seed: u64) -> Vec<f64> {
        let mut n = Noise::new(seed);
        let start = self.world.start;
        let ahead = start.pos().plus(Vec2::from_angle(start.theta).scale(2.0));
        let mut ball = ahead;
        for _ in 0..1000 {
            let d = n.range(1.0, 4.0);
            let a = n.range(-40f64.to_radians(), 40f64.to_radians());
            let p = start.pos().plus(Vec2::from_angle(start.theta + a).scale(d));
            if p.y.abs() >= 0.5 * self.params.field_width - 0.5 {
                continue;
            }
            self.reset_with_ball(p, seed);
            if self.ball_in_view() {
                ball = p;
                break;
            }
        }
        self.reset_with_ball(ball, seed)
    }
    /// Action (left, right wheel speed). Observation: the eight sonar readings.
    fn step(&mut self, action: &[f64]) -> Result<Step> {
        let reward = self.advance(action)?;
        Ok(Step {
            observation: self.observe(),
            reward,
            done: self.outcome != Outcome::Playing,
        })
    }
}

impl Soccer {
    /// One control step of the physics and the judge without reading the sonars: returns the
    /// step's reward ([`Soccer::step_reward`]); the episode is over when `outcome` is no longer
    /// `Playing`.
    pub fn advance(&mut self, action: &[f64]) -> Result<f64> {
        if self.outcome != Outcome::Playing {
            return Err(SimError::EpisodeOver);
        }
        check_action(action, 2)?;
        let p = self.params;
        let before = self.robot.pose;
        self.robot
            .step(&self.world, &[], action[0], action[1], p.dt)?;
        let after = self.robot.pose;
        let rv = after.pos().minus(before.pos()).scale(1.0 / p.dt);
        let rw = crate::geometry::wrap_angle(after.theta - before.theta) / p.dt;
        let n = p.substeps.max(1);
        let body = self.robot.body();
        for _ in 0..n {
            let was = self.ball;
            self.advance_ball_by(p.dt / n as f64, rv, rw, &body);
            // A sub-step that left the ball exactly as it was (at rest, touching nothing) is
            // the step every later one would repeat with the same inputs: nothing more moves.
            if same_bits(&was, &self.ball) {
                break;
            }
        }
        self.time += p.dt;
        self.judge();
        Ok(self.step_reward())
    }
}

/// A scripted player on the true state (robot pose, ball, goal): get behind the ball on the
/// goal–ball line, turn to the goal, then drive through the ball towards the goal; back to the
/// first phase when the ball leaves the cone ahead. It gives the task's near-minimal episode
/// time and draws the sim-worlds figure; it does not see through the sonars as a learner must.
#[derive(Debug, Clone, Copy, Default)]
pub struct ScriptedPlayer {
    pushing: bool,
}

impl ScriptedPlayer {
    /// A player in its first phase.
    pub fn new() -> Self {
        ScriptedPlayer { pushing: false }
    }

    /// Wheel speeds (left, right) for the game's current state, at the robot's speed limit.
    pub fn command(&mut self, game: &Soccer) -> (f64, f64) {
        let p = game.robot.pose;
        let vmax = game.robot.params.max_wheel_speed;
        let goal = game.goal_centre();
        let dir = goal
            .minus(game.ball.pos)
            .scale(1.0 / game.ball.pos.dist(goal).max(1e-9));
        let behind = game.ball.pos.minus(dir.scale(0.7));
        let bearing = |q: Vec2| {
            let t = q.minus(p.pos());
            crate::geometry::wrap_angle(t.y.atan2(t.x) - p.theta)
        };
        if self.pushing && bearing(game.ball.pos).abs() > 0.5 {
            self.pushing = false;
        }
        if !self.pushing && p.pos().dist(behind) < 0.3 && bearing(goal).abs() < 0.35 {
            self.pushing = true;
        }
        let target = if self.pushing {
            goal
        } else if p.pos().dist(behind) < 0.3 {
            p.pos().plus(dir)
        } else {
            behind
        };
        let err = bearing(target);
        let b = game.robot.params.wheel_base;
        let w = (2.5 * err).clamp(-2.0, 2.0);
        let v = vmax * (1.0 - (err.abs() / 1.2).min(1.0));
        let h = (0.5 * b * w).clamp(-vmax, vmax);
        // Keep both wheels within the limit without changing the turn.
        let v = v.min(vmax - h.abs());
        (v - h, v + h)
    }

    /// Plays one episode of `game` from `reset(seed)`; returns the time until the ball hit
    /// the goal, or `None` when the episode ended otherwise.
    pub fn time_to_goal(game: &mut Soccer, seed: u64) -> Option<f64> {
        game.reset(seed);
        let mut player = ScriptedPlayer::new();
        loop {
            let (l, r) = player.command(game);
            let s = game.step(&[l, r]).ok()?;
            if s.done {
                return (game.outcome == Outcome::Goal).then_some(game.time);
            }
        }
    }
}
