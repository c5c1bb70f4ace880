//! The pendulum swing-up with limited torque (Doya 2000), as in the paper's RL experiment.

use serde::{Deserialize, Serialize};

use crate::env::{Environment, Step, check_action};
use crate::error::{Result, SimError};
use crate::geometry::wrap_angle;
use crate::noise::Noise;

/// Physical and episode parameters; defaults are the paper's (Doya's).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PendulumParams {
    /// Mass m (kg).
    pub mass: f64,
    /// Length l (m).
    pub length: f64,
    /// Gravity g (m/s²).
    pub gravity: f64,
    /// Friction μ (N·m·s).
    pub friction: f64,
    /// Control step Δt (s).
    pub dt: f64,
    /// Torque limit |u| ≤ u_max (N·m).
    pub max_torque: f64,
    /// Episode length (s).
    pub episode_time: f64,
    /// Episode ends early when |θ| exceeds this (rad; θ is not wrapped).
    pub over_rotation: f64,
    /// RK4 sub-steps per control step.
    pub substeps: usize,
}

impl Default for PendulumParams {
    fn default() -> Self {
        PendulumParams {
            mass: 1.0,
            length: 1.0,
            gravity: 9.81,
            friction: 0.01,
            dt: 0.02,
            max_torque: 5.0,
            episode_time: 20.0,
            over_rotation: 5.0 * std::f64::consts::PI,
            substeps: 4,
        }
    }
}

/// The pendulum: θ = 0 is upright, θ̇ = ω, m l² ω̇ = −μ ω + m g l sin θ + u.
#[derive(Debug, Clone)]
pub struct Pendulum {
    /// Parameters.
    pub params: PendulumParams,
    /// Angle θ (rad, unwrapped; 0 upright).
    pub theta: f64,
    /// Angular velocity ω (rad/s).
    pub omega: f64,
    /// Time since the episode started (s).
    pub time: f64,
    /// Time so far with the (wrapped) angle inside ±π/4: Doya's t_up.
    pub t_up: f64,
    done: bool,
}

impl Pendulum {
    /// A pendulum hanging down at rest (call `reset` to start an episode).
    pub fn new(params: PendulumParams) -> Self {
        Pendulum {
            params,
            theta: std::f64::consts::PI,
            omega: 0.0,
            time: 0.0,
            t_up: 0.0,
            done: false,
        }
    }

    /// Starts an episode from a given state.
    pub fn reset_to(&mut self, theta: f64, omega: f64) {
        self.theta = theta;
        self.omega = omega;
        self.time = 0.0;
        self.t_up = 0.0;
        self.done = false;
    }

    fn accel(&self, theta: f64, omega: f64, u: f64) -> f64 {
        let p = &self.params;
        (-p.friction * omega + p.mass * p.gravity * p.length * theta.sin() + u)
            / (p.mass * p.length * p.length)
    }

    /// Integrates one control step with torque `u` (clamped), RK4 with sub-steps.
    pub fn advance(&mut self, u: f64) {
        let u = u.clamp(-self.params.max_torque, self.params.max_torque);
        let n = self.params.substeps.max(1);
        let h = self.params.dt / n as f64;
        for _ in 0..n {
            let (t, w) = (self.theta, self.omega);
            let (k1t, k1w) = (w, self.accel(t, w, u));
            let (k2t, k2w) = (
                w + 0.5 * h * k1w,
                self.accel(t + 0.5 * h * k1t, w + 0.5 * h * k1w, u),
            );
            let (k3t, k3w) = (
                w + 0.5 * h * k2w,
                self.accel(t + 0.5 * h * k2t, w + 0.5 * h * k2w, u),
            );
            let (k4t, k4w) = (w + h * k3w, self.accel(t + h * k3t, w + h * k3w, u));
            self.theta += h / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t);
            self.omega += h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w);
        }
        self.time += self.params.dt;
        if wrap_angle(self.theta).abs() < std::f64::consts::FRAC_PI_4 {
            self.t_up += self.params.dt;
        }
    }

    /// Total energy ½ m l² ω² + m g l cos θ (conserved without friction and torque).
    pub fn energy(&self) -> f64 {
        let p = &self.params;
        0.5 * p.mass * p.length * p.length * self.omega * self.omega
            + p.mass * p.gravity * p.length * self.theta.cos()
    }

    /// `true` after over-rotation or when the episode time is up.
    pub fn is_done(&self) -> bool {
        self.done
    }

    fn observation(&self) -> Vec<f64> {
        vec![wrap_angle(self.theta), self.omega]
    }
}

impl Environment for Pendulum {
    fn observation_dim(&self) -> usize {
        2
    }
    fn action_dim(&self) -> usize {
        1
    }
    fn action_bounds(&self) -> Vec<(f64, f64)> {
        vec![(-self.params.max_torque, self.params.max_torque)]
    }
    /// θ(0) ~ U[−π, π], ω(0) = 0. Observation (θ wrapped to [−π, π), ω).
    fn reset(&mut self, seed: u64) -> Vec<f64> {
        let mut n = Noise::new(seed);
        let pi = std::f64::consts::PI;
        self.reset_to(n.range(-pi, pi), 0.0);
        self.observation()
    }
    /// Reward cos θ after the step; done when |θ| > 5π or the 20 s are over.
    fn step(&mut self, action: &[f64]) -> Result<Step> {
        if self.done {
            return Err(SimError::EpisodeOver);
        }
        check_action(action, 1)?;
        self.advance(action[0]);
        let over = self.theta.abs() > self.params.over_rotation;
        self.done = over || self.time >= self.params.episode_time - 1e-9;
        Ok(Step {
            observation: self.observation(),
            reward: self.theta.cos(),
            done: self.done,
        })
    }
}
