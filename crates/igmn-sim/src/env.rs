//! The interface reinforcement-learning agents use: reset with a seed, step with an action.

use crate::error::Result;

/// The result of one environment step.
#[derive(Debug, Clone, PartialEq)]
pub struct Step {
    /// Observation after the step.
    pub observation: Vec<f64>,
    /// Reward for the step.
    pub reward: f64,
    /// The episode ended with this step.
    pub done: bool,
}

/// An episodic environment with continuous observations and actions.
pub trait Environment {
    /// Length of an observation.
    fn observation_dim(&self) -> usize;
    /// Length of an action.
    fn action_dim(&self) -> usize;
    /// Inclusive bounds of each action component; actions are clamped to them.
    fn action_bounds(&self) -> Vec<(f64, f64)>;
    /// Starts a new episode whose randomness comes from `seed`; returns the first observation.
    fn reset(&mut self, seed: u64) -> Vec<f64>;
    /// Applies `action` for one time step. Errors on a wrong length, a non-finite value, or a
    /// step after the episode ended; the environment is then unchanged.
    fn step(&mut self, action: &[f64]) -> Result<Step>;
}

pub(crate) fn check_action(action: &[f64], dim: usize) -> Result<()> {
    if action.len() != dim {
        return Err(crate::error::SimError::Dimension {
            what: "action",
            expected: dim,
            got: action.len(),
        });
    }
    for &a in action {
        crate::error::finite("action", a)?;
    }
    Ok(())
}
