//! One harness for every learner: the [`Learner`] interface and the episode loop.

use crate::RlError;
use crate::agent::{IgmnAgent, Next};
use crate::env::{Environment, Step};

/// A learner the episode loop can drive (the IGMN agent, Doya's actor-critic, or yours).
pub trait Learner {
    /// Starts an episode at observation `obs`; returns the first action.
    fn start(&mut self, obs: &[f64]) -> Result<Vec<f64>, RlError>;
    /// Learns from the step just taken from `obs` with `action`; returns the next action, or
    /// `None` when the episode is over.
    fn observe(
        &mut self,
        obs: &[f64],
        action: &[f64],
        step: &Step,
    ) -> Result<Option<Vec<f64>>, RlError>;
}

impl Learner for IgmnAgent {
    fn start(&mut self, obs: &[f64]) -> Result<Vec<f64>, RlError> {
        self.start_episode();
        self.act(obs)
    }
    /// SARSA order: the next action is chosen with the model before this transition is
    /// learned, and its Q̂ is the bootstrap of the target.
    fn observe(
        &mut self,
        obs: &[f64],
        action: &[f64],
        step: &Step,
    ) -> Result<Option<Vec<f64>>, RlError> {
        self.observe_then(obs, action, step, |agent, next_obs| agent.act(next_obs))
    }
}

impl IgmnAgent {
    /// [`Learner::observe`] with the next action from `choose` (given the agent and the next
    /// observation; called only when the episode goes on): the agent's own choice, or a
    /// teacher's whose transitions the agent learns as its own.
    pub(crate) fn observe_then(
        &mut self,
        obs: &[f64],
        action: &[f64],
        step: &Step,
        choose: impl FnOnce(&mut Self, &[f64]) -> Result<Vec<f64>, RlError>,
    ) -> Result<Option<Vec<f64>>, RlError> {
        if self.config().n_step > 1 {
            if step.terminal {
                self.learn_step(obs, action, step.reward, Next::Terminal, true)?;
                return Ok(None);
            }
            let next = choose(self, &step.observation)?;
            self.learn_step(
                obs,
                action,
                step.reward,
                Next::Continue {
                    state: &step.observation,
                    action: &next,
                },
                step.truncated,
            )?;
            return Ok((!step.truncated).then_some(next));
        }
        if step.terminal {
            self.learn(obs, action, step.reward, Next::Terminal)?;
            return Ok(None);
        }
        let next = choose(self, &step.observation)?;
        self.learn(
            obs,
            action,
            step.reward,
            Next::Continue {
                state: &step.observation,
                action: &next,
            },
        )?;
        Ok((!step.truncated).then_some(next))
    }
}

/// What one episode gave.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Episode {
    /// Sum of the rewards.
    pub ret: f64,
    /// Steps taken.
    pub steps: usize,
}

/// Runs one episode of `learner` in `env` (reset with `seed`), at most `max_steps` steps;
/// `on_step` sees every step (for custom metrics such as the pendulum's t_up).
pub fn run_episode<E: Environment + ?Sized, L: Learner + ?Sized>(
    env: &mut E,
    learner: &mut L,
    seed: u64,
    max_steps: usize,
    mut on_step: impl FnMut(&Step),
) -> Result<Episode, RlError> {
    let mut obs = env.reset(seed);
    let mut action = learner.start(&obs)?;
    let mut ep = Episode { ret: 0.0, steps: 0 };
    while ep.steps < max_steps {
        let st = env.step(&action)?;
        ep.ret += st.reward;
        ep.steps += 1;
        on_step(&st);
        let next = learner.observe(&obs, &action, &st)?;
        match next {
            Some(a) if !(st.terminal || st.truncated) => action = a,
            _ => break,
        }
        obs = st.observation;
    }
    Ok(ep)
}
