//! The paper's pendulum swing-up (feature `experiments`): Doya's pendulum of igmn-sim, learned
//! by the IGMN agent and by Doya's actor-critic in the same harness (docs/rl.md).
//!
//! Choices the paper leaves open (it says its parameters are Doya's, who works in continuous
//! time):
//! - **γ and the decision interval.** The IGMN agent decides every 0.1 s (5 control steps of
//!   0.02 s, the torque held) with γ = 0.9 per decision: γ = e^(−0.1 s / τ) gives τ = 0.95 s,
//!   Doya's discount time constant τ = 1 s. Doya's learner acts every 0.02 s with τ = 1 s.
//! - **Reward.** The mean of cos θ over the decision's control steps (a reward rate, so Q lies in
//!   ±1/(1 − γ) = ±10); Doya's learner takes cos θ as its reward rate.
//! - **Over-rotation.** |θ| > 5π ends the episode as a terminal state with Doya's penalty, −1
//!   for 1 s: for the IGMN agent the terminal reward adds γ·Σ_{k<10} γ^k·(−1); for Doya's learner
//!   the terminal value is −τ(1 − e^(−1/τ)). The 20 s limit is a truncation, not a terminal state.
//! - **θ** is wrapped to [−π, π) in the state and for t_up (the time with |θ| < π/4).

use igmn_sim::{Environment as _, Pendulum, PendulumParams};
use std::time::Instant;

use crate::{
    Actions, AgentConfig, Doya, DoyaConfig, Environment, Exploration, IgmnAgent, RlError, Step,
    run_episode,
};

/// The pendulum as an [`Environment`]: actions held for `decision_steps` control steps.
#[derive(Debug, Clone)]
pub struct PendulumTask {
    /// The simulated pendulum.
    pub pendulum: Pendulum,
    /// Control steps per decision.
    pub decision_steps: usize,
    /// Added to the reward of an over-rotation (the discounted penalty of the learner).
    pub over_rotation_reward: f64,
    /// Observe (cos θ, sin θ, ω) instead of (θ, ω): the angle without its cut at ±π (where
    /// the hanging pendulum swings through).
    pub cos_sin: bool,
}

impl PendulumTask {
    /// Doya's pendulum with `decision_steps` control steps per decision.
    pub fn new(decision_steps: usize, over_rotation_reward: f64) -> Self {
        PendulumTask {
            pendulum: Pendulum::new(PendulumParams::default()),
            decision_steps: decision_steps.max(1),
            over_rotation_reward,
            cos_sin: false,
        }
    }

    fn features(&self, o: Vec<f64>) -> Vec<f64> {
        if self.cos_sin {
            vec![o[0].cos(), o[0].sin(), o[1]]
        } else {
            o
        }
    }
    /// t_up of the episode so far (s).
    pub fn t_up(&self) -> f64 {
        self.pendulum.t_up
    }
}

impl Environment for PendulumTask {
    fn observation_dim(&self) -> usize {
        if self.cos_sin { 3 } else { 2 }
    }
    fn action_dim(&self) -> usize {
        1
    }
    fn action_bounds(&self) -> Vec<(f64, f64)> {
        self.pendulum.action_bounds()
    }
    fn reset(&mut self, seed: u64) -> Vec<f64> {
        let o = self.pendulum.reset(seed);
        self.features(o)
    }
    fn step(&mut self, action: &[f64]) -> Result<Step, RlError> {
        let (mut sum, mut n, mut last) = (0.0, 0, None);
        for _ in 0..self.decision_steps {
            let s = self
                .pendulum
                .step(action)
                .map_err(|e| RlError::Environment(e.to_string()))?;
            sum += s.reward;
            n += 1;
            let done = s.done;
            last = Some(s);
            if done {
                break;
            }
        }
        let s = last.ok_or_else(|| RlError::Environment("no control step".into()))?;
        let p = &self.pendulum;
        let over = p.theta.abs() > p.params.over_rotation;
        Ok(Step {
            observation: self.features(s.observation),
            reward: sum / n as f64 + if over { self.over_rotation_reward } else { 0.0 },
            terminal: over,
            truncated: s.done && !over,
        })
    }
}

/// How the IGMN learner on the pendulum chooses its torque.
#[derive(Debug, Clone, PartialEq)]
pub enum PendulumActions {
    /// The paper's continuous Q_max strategy (eq. 5).
    Paper,
    /// Discrete torque levels (N·m), argmax Q̂ (eq. 4).
    Discrete(Vec<f64>),
    /// Continuous torques by search ([`Actions::Search`]): `levels` grid values, `refine`
    /// rounds.
    Search {
        /// Grid values over ±5 N·m.
        levels: usize,
        /// Refinement rounds.
        refine: usize,
    },
}

/// Settings of the IGMN learner on the pendulum; [`IgmnPendulum::paper`] (the default) is the
/// paper's agent, [`IgmnPendulum::ours`] the agent that learns the swing-up.
#[derive(Debug, Clone, PartialEq)]
pub struct IgmnPendulum {
    /// The network's learning rule (δ, novelty …; regions are the agent's).
    pub network: igmn_core::IgmnConfig,
    /// γ per decision.
    pub gamma: f64,
    /// Control steps per decision.
    pub decision_steps: usize,
    /// The action mode.
    pub actions: PendulumActions,
    /// ε of the ε-greedy exploration of discrete and search actions.
    pub epsilon: f64,
    /// Episodes over which ε halves (`None`: constant).
    pub exploration_halflife: Option<f64>,
    /// Rewards summed before bootstrapping ([`AgentConfig::n_step`]).
    pub n_step: usize,
    /// TD target.
    pub target: crate::Target,
    /// Observe (cos θ, sin θ, ω) instead of (θ, ω).
    pub cos_sin: bool,
    /// Exploration floor of the paper's continuous actions (N·m; 0 = the paper's).
    pub min_exploration: f64,
    /// Q_max of the continuous strategy (the paper's global one by default).
    pub q_max: crate::QMax,
    /// Stop the run once more than this many units were added (`None`: never) — for settings
    /// that create without bound, so that measuring them costs bounded time.
    pub unit_cap: Option<u64>,
}

impl IgmnPendulum {
    /// The paper's agent: the paper preset (`IgmnConfig::paper`: δ = 0.01, the Q region's
    /// error with ε_max = 0.1), continuous actions by the Q_max strategy, SARSA, (θ, ω).
    pub fn paper() -> Self {
        IgmnPendulum {
            network: paper_network(),
            gamma: 0.9,
            decision_steps: 5,
            actions: PendulumActions::Paper,
            epsilon: 0.1,
            exploration_halflife: None,
            n_step: 1,
            target: crate::Target::Sarsa,
            cos_sin: false,
            min_exploration: 0.0,
            q_max: crate::QMax::Global,
            unit_cap: None,
        }
    }

    /// Ours (docs/rl.md): the same preset's rule (the Q region's error) with δ = 0.05 and
    /// ε_max = 0.05, continuous torques by search (a grid of 5 over ±5 N·m and two
    /// refinements), ε-greedy 0.3 halving every 30 episodes, 10-step returns (1 s), SARSA, and
    /// (cos θ, sin θ, ω).
    pub fn ours() -> Self {
        IgmnPendulum {
            network: paper_network()
                .delta(0.05)
                .novelty(igmn_core::Novelty::ErrorDriven { eps_max: 0.05 }),
            actions: PendulumActions::Search {
                levels: 5,
                refine: 2,
            },
            epsilon: 0.3,
            exploration_halflife: Some(30.0),
            n_step: 10,
            cos_sin: true,
            ..IgmnPendulum::paper()
        }
    }

    /// The settings in words (for reports).
    pub fn describe(&self) -> String {
        let actions = match &self.actions {
            PendulumActions::Paper => "eq. 5's Q_max strategy".to_string(),
            PendulumActions::Discrete(l) => format!("discrete torques {l:?} N·m"),
            PendulumActions::Search { levels, refine } => {
                format!("continuous torques by search (a grid of {levels}, {refine} refinements)")
            }
        };
        let explore = match self.exploration_halflife {
            Some(h) => format!("ε-greedy {} halving every {h} episodes", self.epsilon),
            None => format!("ε-greedy {}", self.epsilon),
        };
        let novelty = match self.network.novelty {
            igmn_core::Novelty::ErrorDriven { eps_max } => format!("ε_max {eps_max}"),
            other => format!("{other:?}"),
        };
        format!(
            "{actions}, {explore}, {}-step {} returns ({} s), δ {}, {novelty}, observing {}",
            self.n_step,
            match self.target {
                crate::Target::Sarsa => "SARSA",
                crate::Target::QLearning => "Q-learning",
            },
            self.n_step as f64 * self.decision_steps as f64 * 0.02,
            self.network.delta,
            if self.cos_sin {
                "(cos θ, sin θ, ω)"
            } else {
                "(θ, ω)"
            }
        )
    }
}

/// The paper preset for the agent's regions (state, action, q): the error of q.
fn paper_network() -> igmn_core::IgmnConfig {
    igmn_core::IgmnConfig {
        regions: Vec::new(),
        ..igmn_core::IgmnConfig::classic(Vec::new())
            .removal(igmn_core::Removal::Off)
            .error_regions(["q"])
    }
}

impl Default for IgmnPendulum {
    fn default() -> Self {
        IgmnPendulum::paper()
    }
}

/// Calls `f` for every seed on two threads (the first half of the seeds on one, the rest on
/// the other) and returns the results in the seeds' order — for the sweep examples, which
/// compare settings over blocks of seeds on this project's two cores.
pub fn on_two_threads<T: Send>(seeds: &[u64], f: impl Fn(u64) -> T + Sync) -> Vec<T> {
    let half = seeds.len().div_ceil(2).max(1);
    std::thread::scope(|sc| {
        let jobs: Vec<_> = seeds
            .chunks(half)
            .map(|c| {
                let f = &f;
                sc.spawn(move || c.iter().map(|&k| f(k)).collect::<Vec<T>>())
            })
            .collect();
        jobs.into_iter()
            .flat_map(|j| j.join().expect("a sweep thread panicked"))
            .collect()
    })
}

/// One learning run: t_up per episode and what the learner grew.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// t_up per episode (s).
    pub t_up: Vec<f64>,
    /// Components added during learning (IGMN; 0 for Doya's learner).
    pub units_added: u64,
    /// Components alive at the end (IGMN; the basis size for Doya's learner).
    pub units_alive: usize,
    /// Wall-clock seconds of the run.
    pub wall_s: f64,
    /// The run stopped early at the unit cap (its `t_up` has fewer episodes).
    pub capped: bool,
}

/// A learner that refuses to go on once its agent has added more than `cap` units.
pub(crate) struct Capped<'a> {
    pub agent: &'a mut IgmnAgent,
    pub cap: Option<u64>,
}

/// The error [`Capped`] stops a run with.
pub(crate) const CAPPED: &str = "unit cap reached";

impl crate::Learner for Capped<'_> {
    fn start(&mut self, obs: &[f64]) -> Result<Vec<f64>, RlError> {
        self.agent.start(obs)
    }
    fn observe(
        &mut self,
        obs: &[f64],
        action: &[f64],
        step: &Step,
    ) -> Result<Option<Vec<f64>>, RlError> {
        check_cap(self.agent, self.cap)?;
        self.agent.observe(obs, action, step)
    }
}

/// The error [`Capped`] stops a run with once `agent` added more than `cap` units.
pub(crate) fn check_cap(agent: &IgmnAgent, cap: Option<u64>) -> Result<(), RlError> {
    if cap.is_some_and(|c| agent.units_added() > c) {
        return Err(RlError::Environment(CAPPED.into()));
    }
    Ok(())
}

/// Whether an episode's error is the unit cap.
pub(crate) fn is_capped(e: &RlError) -> bool {
    matches!(e, RlError::Environment(m) if m == CAPPED)
}

/// The seed of episode `ep` of run `seed` (the initial angle comes from it).
pub fn episode_seed(seed: u64, ep: usize) -> u64 {
    seed.wrapping_mul(1_000_003).wrapping_add(ep as u64)
}

/// t_up of each of `episodes` episodes of `learner` (episode `ep` starts from
/// [`episode_seed`]`(seed, ep)`).
fn t_up_curve<L: crate::Learner>(
    env: &mut PendulumTask,
    learner: &mut L,
    seed: u64,
    episodes: usize,
) -> Result<Vec<f64>, RlError> {
    (0..episodes)
        .map(|ep| {
            run_episode(env, learner, episode_seed(seed, ep), usize::MAX, |_| {})?;
            Ok(env.t_up())
        })
        .collect()
}

/// Runs the IGMN agent for `episodes` episodes with exploration seed `seed`.
pub fn igmn_run(s: &IgmnPendulum, seed: u64, episodes: usize) -> Result<Run, RlError> {
    let t0 = Instant::now();
    let pi = std::f64::consts::PI;
    let penalty = -(1.0 - s.gamma.powi(10)) / (1.0 - s.gamma);
    let mut env = PendulumTask::new(s.decision_steps, s.gamma * penalty);
    env.cos_sin = s.cos_sin;
    let q = 1.0 / (1.0 - s.gamma).max(1e-3);
    let state = if s.cos_sin {
        vec![(-1.0, 1.0), (-1.0, 1.0), (-2.0 * pi, 2.0 * pi)]
    } else {
        vec![(-pi, pi), (-2.0 * pi, 2.0 * pi)]
    };
    let mut cfg = AgentConfig::new(state, vec![(-5.0, 5.0)], (-q, q), s.gamma)
        .network(s.network.clone())
        .min_exploration(s.min_exploration)
        .q_max(s.q_max)
        .target(s.target)
        .seed(seed);
    cfg.n_step = s.n_step;
    cfg.exploration_halflife = s.exploration_halflife;
    let exploration = Exploration::EpsilonGreedy(s.epsilon);
    match &s.actions {
        PendulumActions::Paper => {}
        PendulumActions::Discrete(levels) => {
            cfg = cfg.actions(Actions::Discrete {
                levels: levels.iter().map(|l| vec![*l]).collect(),
                exploration,
            });
        }
        PendulumActions::Search { levels, refine } => {
            cfg = cfg.actions(Actions::Search {
                levels: *levels,
                refine: *refine,
                exploration,
            });
        }
    }
    let mut agent = IgmnAgent::new(cfg)?;
    let mut t_up = Vec::with_capacity(episodes);
    let mut capped = false;
    for ep in 0..episodes {
        let mut learner = Capped {
            agent: &mut agent,
            cap: s.unit_cap,
        };
        match run_episode(
            &mut env,
            &mut learner,
            episode_seed(seed, ep),
            usize::MAX,
            |_| {},
        ) {
            Ok(_) => t_up.push(env.t_up()),
            Err(e) if is_capped(&e) => {
                capped = true;
                break;
            }
            Err(e) => return Err(e),
        }
    }
    Ok(Run {
        t_up,
        units_added: agent.units_added(),
        units_alive: agent.network().len(),
        wall_s: t0.elapsed().as_secs_f64(),
        capped,
    })
}

/// Runs Doya's actor-critic (its pendulum settings) for `episodes` episodes.
pub fn doya_run(seed: u64, episodes: usize) -> Result<Run, RlError> {
    doya_run_with(DoyaConfig::pendulum(5.0, seed), episodes)
}

/// No learner, for reference: the torque is always 0, or uniformly random in ±5 N·m (a new
/// draw every 0.1 s), on the same episodes as the learners (t_up per episode).
pub fn reference_run(random: bool, seed: u64, episodes: usize) -> Result<Run, RlError> {
    let t0 = Instant::now();
    let mut env = PendulumTask::new(5, 0.0);
    let mut rng = crate::Rng::new(seed ^ 0x7E57);
    let mut t_up = Vec::with_capacity(episodes);
    for ep in 0..episodes {
        env.reset(episode_seed(seed, ep));
        loop {
            let u = if random { rng.range(-5.0, 5.0) } else { 0.0 };
            let st = env.step(&[u])?;
            if st.terminal || st.truncated {
                break;
            }
        }
        t_up.push(env.t_up());
    }
    Ok(Run {
        t_up,
        units_added: 0,
        units_alive: 0,
        wall_s: t0.elapsed().as_secs_f64(),
        capped: false,
    })
}

/// Runs Doya's actor-critic with the given settings (the terminal value is set to Doya's
/// over-rotation penalty, −1 for 1 s discounted with τ).
pub fn doya_run_with(mut cfg: DoyaConfig, episodes: usize) -> Result<Run, RlError> {
    let t0 = Instant::now();
    let seed = cfg.seed;
    cfg.terminal_value = -cfg.tau * (1.0 - (-1.0 / cfg.tau).exp());
    let mut learner = Doya::new(cfg)?;
    let mut env = PendulumTask::new(1, 0.0);
    let t_up = t_up_curve(&mut env, &mut learner, seed, episodes)?;
    Ok(Run {
        t_up,
        units_added: 0,
        units_alive: learner.basis_len(),
        wall_s: t0.elapsed().as_secs_f64(),
        capped: false,
    })
}

#[cfg(test)]
mod tests {
    use super::on_two_threads;

    #[test]
    fn two_threads_keep_the_seeds_order() {
        for n in [0u64, 1, 2, 5] {
            let seeds: Vec<u64> = (10..10 + n).collect();
            let got = on_two_threads(&seeds, |k| k * k);
            assert_eq!(got, seeds.iter().map(|k| k * k).collect::<Vec<_>>());
        }
    }
}
