//! The Pioneer 3-DX: differential drive, exact arc integration, collisions, odometry.

use serde::{Deserialize, Serialize};

use crate::error::{Result, finite};
use crate::geometry::{Circle, Rect, Vec2, wrap_angle};
use crate::noise::Noise;
use crate::world::World;

/// A planar pose: position (m) and heading (rad, from +x, counter-clockwise).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// Heading θ (rad).
    pub theta: f64,
}

impl Pose {
    /// The pose (x, y, θ).
    pub const fn new(x: f64, y: f64, theta: f64) -> Self {
        Pose { x, y, theta }
    }
    /// Position.
    pub fn pos(&self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }
    /// A point given in the robot's frame (x forward, y left), in world coordinates.
    pub fn transform(&self, local: Vec2) -> Vec2 {
        local.rotate(self.theta).plus(self.pos())
    }
    /// The pose after moving `d` metres along an arc that turns by `dtheta` (exact).
    pub fn arc(&self, d: f64, dtheta: f64) -> Pose {
        let (x, y) = if dtheta.abs() < 1e-12 {
            (self.x + d * self.theta.cos(), self.y + d * self.theta.sin())
        } else {
            let r = d / dtheta;
            (
                self.x + r * ((self.theta + dtheta).sin() - self.theta.sin()),
                self.y - r * ((self.theta + dtheta).cos() - self.theta.cos()),
            )
        };
        Pose::new(x, y, wrap_angle(self.theta + dtheta))
    }
}

/// Physical parameters of the robot and of its odometry noise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobotParams {
    /// Body length (m), along the heading.
    pub length: f64,
    /// Body width (m).
    pub width: f64,
    /// Distance between the wheels (m).
    pub wheel_base: f64,
    /// Largest wheel speed (m/s).
    pub max_wheel_speed: f64,
    /// Odometry: standard deviation of the relative error of each step's distance.
    pub odo_dist_sigma: f64,
    /// Odometry: standard deviation of the relative error of each step's turn.
    pub odo_turn_sigma: f64,
    /// Odometry: heading random walk, standard deviation in rad per √m travelled (a step of
    /// d metres adds σ·√d·N(0, 1), so the variance grows with the distance, whatever the step).
    pub odo_drift_sigma: f64,
    /// Odometry, systematic: standard deviation of each wheel's effective-diameter error
    /// (relative), drawn once per robot from its seed. Unequal wheels make dead reckoning curve
    /// on a straight path (Borenstein & Feng's E_d).
    #[serde(default)]
    pub odo_wheel_sigma: f64,
    /// Odometry, systematic: standard deviation of the relative error of the wheel base the
    /// odometry assumes, drawn once per robot. It scales every odometric turn (Borenstein &
    /// Feng's E_b).
    #[serde(default)]
    pub odo_base_sigma: f64,
}

/// The systematic odometry errors of one robot (relative): the effective radii of the left and
/// right wheels are (1 + left) and (1 + right) times what the odometry assumes, and the
/// odometry's wheel base is (1 + base) times the true one.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct OdometryErrors {
    /// Left wheel.
    pub left: f64,
    /// Right wheel.
    pub right: f64,
    /// Wheel base.
    pub base: f64,
}

impl RobotParams {
    /// A Pioneer 3-DX: 44.5 × 39.3 cm, wheel base 33 cm, 1.2 m/s; odometry as before
    /// calibration: per-step slip (2 % of distance, 5 % of turn, 0.01 rad/√m of heading walk)
    /// and systematic errors of 0.05 % per wheel radius and 1 % on the wheel base (standard
    /// deviations, drawn per robot). These are the orders of magnitude of Borenstein & Feng's
    /// UMBmark analysis of uncalibrated differential-drive vehicles (a wheel-diameter ratio E_d
    /// off by tenths of a percent, a wheel base E_b off by about a percent); they were not
    /// measured on a Pioneer here. `docs/bench/sim.md` gives the drift they produce over the
    /// mapping loop and on UMBmark's 4 m square.
    pub fn pioneer() -> Self {
        RobotParams {
            length: 0.445,
            width: 0.393,
            wheel_base: 0.33,
            max_wheel_speed: 1.2,
            odo_dist_sigma: 0.02,
            odo_turn_sigma: 0.05,
            odo_drift_sigma: 0.01,
            odo_wheel_sigma: 0.0005,
            odo_base_sigma: 0.01,
        }
    }
    /// The same robot with perfect odometry (no random and no systematic error).
    pub fn without_odometry_noise(mut self) -> Self {
        self.odo_dist_sigma = 0.0;
        self.odo_turn_sigma = 0.0;
        self.odo_drift_sigma = 0.0;
        self.odo_wheel_sigma = 0.0;
        self.odo_base_sigma = 0.0;
        self
    }

    /// The same robot with only the systematic odometry errors (no per-step randomness).
    pub fn systematic_odometry_only(mut self) -> Self {
        self.odo_dist_sigma = 0.0;
        self.odo_turn_sigma = 0.0;
        self.odo_drift_sigma = 0.0;
        self
    }
}

/// What one [`Robot::step`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// The body touched an obstacle and stopped short of the commanded motion.
    pub collided: bool,
    /// Wheel speeds applied after clamping (left, right).
    pub wheels: (f64, f64),
}

/// The simulated robot: true pose, dead-reckoning pose, last wheel speeds.
#[derive(Debug, Clone)]
pub struct Robot {
    /// Parameters.
    pub params: RobotParams,
    /// True pose.
    pub pose: Pose,
    /// Dead-reckoning (odometry) pose.
    pub odom: Pose,
    /// Last applied wheel speeds (left, right), m/s.
    pub wheels: (f64, f64),
    /// This robot's systematic odometry errors (drawn from its seed).
    pub odo_errors: OdometryErrors,
    noise: Noise,
}

/// Largest translation (m) and rotation (rad) of one collision sub-step: far below the body's
/// size, so the body cannot jump over a wall between two checks.
const SUB_STEP_DIST: f64 = 0.02;
const SUB_STEP_TURN: f64 = 0.02;

impl Robot {
    /// A robot at `pose` (odometry starts there too), with odometry noise seeded by `seed`:
    /// the systematic errors are drawn first, from their own stream, then the per-step noise.
    pub fn new(params: RobotParams, pose: Pose, seed: u64) -> Self {
        let mut sys = Noise::new(seed ^ 0x0D0_E77A_u64);
        let odo_errors = OdometryErrors {
            left: params.odo_wheel_sigma * sys.normal(),
            right: params.odo_wheel_sigma * sys.normal(),
            base: params.odo_base_sigma * sys.normal(),
        };
        Robot {
            params,
            pose,
            odom: pose,
            wheels: (0.0, 0.0),
            odo_errors,
            noise: Noise::new(seed),
        }
    }

    /// The body rectangle at `pose`.
    pub fn body_at(&self, pose: Pose) -> Rect {
        Rect {
            centre: pose.pos(),
            heading: pose.theta,
            half_len: 0.5 * self.params.length,
            half_wid: 0.5 * self.params.width,
        }
    }

    /// The body rectangle now.
    pub fn body(&self) -> Rect {
        self.body_at(self.pose)
    }

    /// Drives for `dt` seconds with wheel speeds (left, right), clamped to the maximum. The
    /// body never enters an obstacle of `world` or `extra`: it stops at the last free sub-step.
    /// The odometry integrates the wheel motion with its noise whether or not the body moved
    /// (wheels slip against a wall, as on a real robot).
    pub fn step(
        &mut self,
        world: &World,
        extra: &[Circle],
        left: f64,
        right: f64,
        dt: f64,
    ) -> Result<StepInfo> {
        finite("left wheel speed", left)?;
        finite("right wheel speed", right)?;
        finite("time step", dt)?;
        let m = self.params.max_wheel_speed;
        let (vl, vr) = (left.clamp(-m, m), right.clamp(-m, m));
        let v = finite("wheel speed limit", 0.5 * (vl + vr))?;
        let w = finite(
            "turn rate (wheel speeds / wheel base)",
            (vr - vl) / self.params.wheel_base,
        )?;
        self.wheels = (vl, vr);
        let (d, dth) = (v * dt, w * dt);
        let n = ((d.abs() / SUB_STEP_DIST)
            .max(dth.abs() / SUB_STEP_TURN)
            .ceil() as usize)
            .max(1);
        let mut collided = false;
        for _ in 0..n {
            let next = self.pose.arc(d / n as f64, dth / n as f64);
            if world.collides(&self.body_at(next), extra) {
                collided = true;
                break;
            }
            self.pose = next;
        }
        // Odometry: the wheels' motion as the encoders measure it (each wheel's effective
        // radius off by its systematic error, the turn divided by the odometry's wheel base),
        // then multiplicative slip and a heading drift.
        let p = &self.params;
        let er = &self.odo_errors;
        let (ml, mr) = (vl * dt * (1.0 + er.left), vr * dt * (1.0 + er.right));
        let (mut dd, mut dt2) = (
            0.5 * (ml + mr),
            (mr - ml) / (p.wheel_base * (1.0 + er.base)),
        );
        if p.odo_dist_sigma > 0.0 || p.odo_turn_sigma > 0.0 || p.odo_drift_sigma > 0.0 {
            dd *= 1.0 + p.odo_dist_sigma * self.noise.normal();
            dt2 = dt2 * (1.0 + p.odo_turn_sigma * self.noise.normal())
                + p.odo_drift_sigma * d.abs().sqrt() * self.noise.normal();
        }
        self.odom = self.odom.arc(dd, dt2);
        Ok(StepInfo {
            collided,
            wheels: (vl, vr),
        })
    }
}
