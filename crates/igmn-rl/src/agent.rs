//! The IGMN agent: one network over the regions state, action and q (docs/rl.md).

use igmn_core::{Igmn, IgmnConfig, IgmnError, Novelty, Region, Removal};
use serde::{Deserialize, Serialize};

use crate::RlError;
use crate::rng::Rng;

/// How actions are chosen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Actions {
    /// Continuous actions by the paper's Q_max strategy (eq. 5): recall the action from the
    /// state and the largest Q mean of any component, and sample it from N(â, Ĉ_A).
    Continuous,
    /// Continuous actions by search (ours): the action of largest recalled Q̂(s, a) among
    /// candidates — an even grid of `levels` values per action dimension (bounds included) and
    /// `refine` rounds of halved steps around the best, one dimension at a time — with
    /// the given exploration (ε-greedy: a uniformly random action in the bounds; softmax: over
    /// the candidates).
    Search {
        /// Grid values per action dimension (at least 2).
        levels: usize,
        /// Refinement rounds around the best candidate (each halves the step, per dimension).
        refine: usize,
        /// Exploration.
        exploration: Exploration,
    },
    /// A finite set of actions (each a full action vector): argmax of the recalled Q (eq. 4)
    /// with the given exploration.
    Discrete {
        /// The actions.
        levels: Vec<Vec<f64>>,
        /// Exploration among them.
        exploration: Exploration,
    },
}

/// Which Q_max the continuous strategy recalls the action from (eq. 5).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum QMax {
    /// The paper's: the largest Q mean of any component, wherever it is in the state space.
    #[default]
    Global,
    /// Ours: the largest Q mean among the components the state itself selects (posterior
    /// p(j | s) at least 1 % of the largest), so that a hanging pendulum does not ask for the
    /// value only the upright one has.
    Local,
}

/// Exploration among discrete actions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Exploration {
    /// A uniformly random action with probability ε, the greedy one otherwise.
    EpsilonGreedy(f64),
    /// Action a with probability ∝ exp(Q(s, a) / τ).
    Softmax(f64),
}

/// The TD target of a transition (s, a, r, s').
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Target {
    /// q = r + γ·Q̂(s', a') with a' the action actually chosen next (default).
    Sarsa,
    /// q = r + γ·Q̂(s', a*) with a* the greedy action at s'.
    QLearning,
}

/// What follows a transition.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Next<'a> {
    /// A terminal state: q = r.
    Terminal,
    /// The next state and the action chosen there (SARSA uses it; Q-learning ignores it).
    Continue {
        /// s'.
        state: &'a [f64],
        /// a'.
        action: &'a [f64],
    },
}

/// Settings of an [`IgmnAgent`]; [`AgentConfig::new`] gives the paper's settings read literally
/// (δ = 0.01 with eq. 2 as printed, error-driven novelty with ε_max = 0.1 over every region),
/// SARSA, continuous actions, no removal.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgentConfig {
    /// Domain (min, max) of each state value (σ_ini and the novelty test need it).
    pub state: Vec<(f64, f64)>,
    /// Bounds of each action value; chosen actions are clamped to them.
    pub action: Vec<(f64, f64)>,
    /// Domain of the Q values (e.g. r_min/(1 − γ) … r_max/(1 − γ)).
    pub q: (f64, f64),
    /// The Q region's own δ (`None`: the network's): the Q values may need a finer initial
    /// spread than the state.
    pub q_delta: Option<f64>,
    /// One δ per state value, each replacing the network's for its value (empty, the
    /// default: the network's δ for all): a value that must be told apart more finely than
    /// the others (a bearing beside sonar ranges) gets a finer initial spread.
    #[serde(default)]
    pub state_deltas: Vec<f64>,
    /// The network's learning rule (δ, spread, novelty test and the regions whose error it
    /// measures, removal, floors …); its regions are replaced by `state`, `action` and `q`.
    pub network: IgmnConfig,
    /// Discount per step, in [0, 1].
    pub gamma: f64,
    /// TD target.
    pub target: Target,
    /// Action mode.
    pub actions: Actions,
    /// Which Q_max the continuous strategy uses (default: the paper's global one).
    pub q_max: QMax,
    /// A floor on the exploration's standard deviation per action value, added as σ²·I to Ĉ_A
    /// (action units; 0, the default, is the paper's pure Q_max strategy).
    pub min_exploration: f64,
    /// Seed of the exploration.
    pub seed: u64,
    /// Episodes over which the exploration (ε or the softmax temperature) halves (`None`: it
    /// stays as configured): an exploration that decays as the agent gains experience.
    pub exploration_halflife: Option<f64>,
    /// Steps of reward summed before bootstrapping (1: one-step TD, the default): the target of
    /// (s_t, a_t) is Σ_{k<n} γ^k r_{t+k} + γ^n Q̂(s_{t+n}, a_{t+n}), learned n steps late (each
    /// transition still learned once). Through the episode harness only ([`crate::Learner`]).
    pub n_step: usize,
    /// The search's preference for actions the model knows at the state (0, the default:
    /// none): its greedy choice maximises Q̂(s, a) + `support`·ln p(s, a), p the mixture's
    /// density of (s, a) ([`igmn_core::ScalarFamily::recall_with_density`]), so that an
    /// action whose Q̂ is extrapolated far from any component must look that much better to be
    /// chosen. The TD targets use Q̂ alone. [`Actions::Search`] only.
    #[serde(default)]
    pub support: f64,
    /// Hysteresis of the greedy choice (0, the default: none): the episode's previous action
    /// joins the search's candidates and is kept unless another candidate scores more than
    /// `persistence` above it, so that two actions whose Q̂ differ by less cannot alternate
    /// from one step to the next. Q̂ units. [`Actions::Search`] only.
    #[serde(default)]
    pub persistence: f64,
    /// The smallest ε the half-life decays an ε-greedy exploration to (0, the default: it
    /// decays towards 0): a random action keeps that probability however long the agent
    /// has learned.
    #[serde(default)]
    pub exploration_floor: f64,
}

impl AgentConfig {
    /// The paper's settings for the given domains, discount γ and seed.
    pub fn new(state: Vec<(f64, f64)>, action: Vec<(f64, f64)>, q: (f64, f64), gamma: f64) -> Self {
        AgentConfig {
            state,
            action,
            q,
            q_delta: None,
            state_deltas: Vec::new(),
            network: IgmnConfig::classic(Vec::new()).removal(Removal::Off),
            gamma,
            target: Target::Sarsa,
            actions: Actions::Continuous,
            min_exploration: 0.0,
            support: 0.0,
            persistence: 0.0,
            exploration_floor: 0.0,
            q_max: QMax::Global,
            seed: 0,
            exploration_halflife: None,
            n_step: 1,
        }
    }
    /// The paper preset ([`IgmnConfig::paper`]) for these domains: the error-driven test
    /// measures the Q region only (the value the network approximates), eq. 2 as printed,
    /// continuous actions by the Q_max strategy, SARSA, no removal.
    pub fn paper(
        state: Vec<(f64, f64)>,
        action: Vec<(f64, f64)>,
        q: (f64, f64),
        gamma: f64,
    ) -> Self {
        let mut cfg = AgentConfig::new(state, action, q, gamma);
        cfg.network = IgmnConfig {
            regions: Vec::new(),
            ..IgmnConfig::paper(cfg.igmn().regions)
        };
        cfg
    }
    /// Sets the seed.
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
    /// Sets ε_max, keeping (or switching to) the error-driven test.
    pub fn eps_max(mut self, e: f64) -> Self {
        self.network.novelty = Novelty::ErrorDriven { eps_max: e };
        self
    }
    /// Sets δ.
    pub fn delta(mut self, d: f64) -> Self {
        self.network.delta = d;
        self
    }
    /// Sets the network's learning rule (its regions are ignored).
    pub fn network(mut self, n: IgmnConfig) -> Self {
        self.network = n;
        self
    }
    /// Sets the TD target.
    pub fn target(mut self, t: Target) -> Self {
        self.target = t;
        self
    }
    /// Sets the action mode.
    pub fn actions(mut self, a: Actions) -> Self {
        self.actions = a;
        self
    }
    /// Sets the floor of the exploration's standard deviation.
    pub fn min_exploration(mut self, sd: f64) -> Self {
        self.min_exploration = sd;
        self
    }
    /// Sets the Q_max of the continuous strategy.
    pub fn q_max(mut self, q: QMax) -> Self {
        self.q_max = q;
        self
    }
    /// Sets the network's variance floor.
    pub fn variance_floor(mut self, f: f64) -> Self {
        self.network.variance_floor = f;
        self
    }
    /// Replaces the novelty criterion by `n`.
    pub fn novelty(mut self, n: Novelty) -> Self {
        self.network.novelty = n;
        self
    }
    /// Sets the removal rule.
    pub fn removal(mut self, r: Removal) -> Self {
        self.network.removal = r;
        self
    }

    fn check(&self) -> Result<(), RlError> {
        let bad = |what: &str| Err(RlError::Config(what.to_string()));
        if self.state.is_empty() || self.action.is_empty() {
            return bad("the state and the action need at least one value each");
        }
        if !(0.0..=1.0).contains(&self.gamma) {
            return bad("γ must be in [0, 1]");
        }
        if self.n_step == 0 {
            return bad("n-step returns need at least one step");
        }
        if !self.state_deltas.is_empty() && self.state_deltas.len() != self.state.len() {
            return bad("the state's δ needs one value per state value (or none)");
        }
        if let Some(h) = self.exploration_halflife
            && !(h > 0.0 && h.is_finite())
        {
            return bad("the exploration's half-life must be positive and finite");
        }
        if let Actions::Search {
            levels,
            exploration,
            ..
        } = &self.actions
        {
            if *levels < 2 {
                return bad("a search needs at least two levels per action dimension");
            }
            check_exploration(exploration)?;
        }
        if !(self.min_exploration >= 0.0 && self.min_exploration.is_finite()) {
            return bad("the exploration floor must be finite and ≥ 0");
        }
        if !(self.support >= 0.0 && self.support.is_finite()) {
            return bad("the preference for known actions must be finite and ≥ 0");
        }
        if !(self.persistence >= 0.0 && self.persistence.is_finite()) {
            return bad("the persistence of the greedy choice must be finite and ≥ 0");
        }
        if !(0.0..=1.0).contains(&self.exploration_floor) {
            return bad("the exploration floor ε must lie in [0, 1]");
        }
        if let Actions::Discrete {
            levels,
            exploration,
        } = &self.actions
        {
            if levels.is_empty() {
                return bad("discrete actions need at least one level");
            }
            for l in levels {
                if l.len() != self.action.len() {
                    return Err(RlError::Dimension {
                        what: "action level",
                        expected: self.action.len(),
                        got: l.len(),
                    });
                }
                if l.iter().any(|v| !v.is_finite()) {
                    return bad("action levels must be finite");
                }
            }
            check_exploration(exploration)?;
        }
        Ok(())
    }

    fn igmn(&self) -> IgmnConfig {
        let region = |name: &str, r: &[(f64, f64)]| {
            Region::new(
                name,
                r.iter().map(|x| x.0).collect(),
                r.iter().map(|x| x.1).collect(),
            )
        };
        IgmnConfig {
            regions: vec![
                region("state", &self.state).with_deltas(self.state_deltas.clone()),
                region("action", &self.action),
                Region {
                    delta: self.q_delta,
                    ..region("q", &[self.q])
                },
            ],
            ..self.network.clone()
        }
    }
}

fn check_exploration(e: &Exploration) -> Result<(), RlError> {
    let bad = |what: &str| Err(RlError::Config(what.to_string()));
    match *e {
        Exploration::EpsilonGreedy(e) if !(0.0..=1.0).contains(&e) => {
            bad("ε of ε-greedy must be in [0, 1]")
        }
        Exploration::Softmax(t) if !(t > 0.0 && t.is_finite()) => {
            bad("the softmax temperature must be positive and finite")
        }
        _ => Ok(()),
    }
}

/// A greedy continuous action and its covariance Ĉ_A (row-major).
pub type Greedy = (Vec<f64>, Vec<f64>);

/// What one [`IgmnAgent::learn`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Learned {
    /// The TD target q learned with (s, a).
    pub target: f64,
    /// A component was created.
    pub created: bool,
}

/// A reinforcement-learning agent whose Q function, greedy policy and exploration all come
/// from one IGMN over (state, action, q).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct IgmnAgent {
    cfg: AgentConfig,
    #[serde(with = "net_bytes")]
    net: Igmn,
    rng: Rng,
    /// Q̂ of every discrete level at the state `act` last saw, while the network is unchanged:
    /// the SARSA or Q-learning target at that state reuses it instead of recalling again.
    #[serde(skip)]
    q_cache: Option<QCache>,
    /// Transitions (s, a, r) waiting for their n-step target ([`AgentConfig::n_step`]).
    pending: std::collections::VecDeque<(Vec<f64>, Vec<f64>, f64)>,
    /// Episodes started (the exploration's decay counts them).
    episodes: u64,
    /// The action `act` chose last in this episode ([`AgentConfig::persistence`]).
    #[serde(default)]
    previous: Option<Vec<f64>>,
}

/// See [`IgmnAgent`]'s `q_cache`.
#[derive(Debug, Clone)]
struct QCache {
    learned: u64,
    state: Vec<f64>,
    /// The candidate actions (the levels of a discrete agent) and their Q̂.
    actions: Vec<Vec<f64>>,
    q: Vec<f64>,
}

mod net_bytes {
    use igmn_core::Igmn;
    use serde::{Deserialize, Deserializer, Serializer};
    pub fn serialize<S: Serializer>(n: &Igmn, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_bytes(&n.to_bytes().map_err(serde::ser::Error::custom)?)
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Igmn, D::Error> {
        let b: Vec<u8> = Vec::deserialize(d)?;
        Igmn::from_bytes(&b).map_err(serde::de::Error::custom)
    }
}

impl IgmnAgent {
    /// An agent with an empty model.
    pub fn new(cfg: AgentConfig) -> Result<Self, RlError> {
        cfg.check()?;
        let net = Igmn::new(cfg.igmn())?;
        if let Actions::Discrete { levels, .. } = &cfg.actions {
            for l in levels {
                for (v, (lo, hi)) in l.iter().zip(&cfg.action) {
                    if v < lo || v > hi {
                        return Err(RlError::Config(format!(
                            "action level {v} outside its bounds [{lo}, {hi}]"
                        )));
                    }
                }
            }
        }
        let rng = Rng::new(cfg.seed);
        Ok(IgmnAgent {
            cfg,
            net,
            rng,
            q_cache: None,
            pending: Default::default(),
            episodes: 0,
            previous: None,
        })
    }

    /// The settings.
    pub fn config(&self) -> &AgentConfig {
        &self.cfg
    }

    /// The network behind the agent.
    pub fn network(&self) -> &Igmn {
        &self.net
    }

    /// Replaces the exploration of discrete or search actions (e.g. an ε that decays over
    /// episodes); ignored for the paper's continuous actions.
    pub fn set_exploration(&mut self, e: Exploration) {
        if let Actions::Discrete { exploration, .. } | Actions::Search { exploration, .. } =
            &mut self.cfg.actions
        {
            *exploration = e;
        }
    }

    /// Counts the start of an episode (the exploration's decay, [`AgentConfig::exploration_halflife`],
    /// follows the count). The episode harness calls it.
    pub fn start_episode(&mut self) {
        self.episodes += 1;
        self.previous = None;
    }

    /// Episodes started so far.
    pub fn episodes(&self) -> u64 {
        self.episodes
    }

    /// The exploration in effect now: the configured one, decayed by the half-life.
    fn exploration_now(&self, e: Exploration) -> Exploration {
        let Some(h) = self.cfg.exploration_halflife else {
            return e;
        };
        let f = 0.5f64.powf(self.episodes.saturating_sub(1) as f64 / h);
        match e {
            Exploration::EpsilonGreedy(eps) => {
                Exploration::EpsilonGreedy((eps * f).max(self.cfg.exploration_floor.min(eps)))
            }
            // A temperature that halves, kept positive.
            Exploration::Softmax(t) => Exploration::Softmax((t * f).max(f64::MIN_POSITIVE)),
        }
    }

    /// Q̂ of candidate actions at `s` (0 for an empty model): one scalar family over the
    /// state (O(K·D²) once), then O(K·|A|²) per candidate.
    fn q_of(&self, s: &[f64], actions: &[Vec<f64>]) -> Result<Vec<f64>, RlError> {
        if self.net.is_empty() {
            return Ok(vec![0.0; actions.len()]);
        }
        let family = self.family(s)?;
        self.q_with(&family, actions)
    }

    /// The scalar family of Q̂ at state `s` (a non-empty model).
    fn family(&self, s: &[f64]) -> Result<igmn_core::ScalarFamily, RlError> {
        Ok(self.net.scalar_family(&["state"], s, &["action"], "q")?)
    }

    /// Q̂ of candidate actions through a family built at their state.
    fn q_with(
        &self,
        family: &igmn_core::ScalarFamily,
        actions: &[Vec<f64>],
    ) -> Result<Vec<f64>, RlError> {
        actions
            .iter()
            .map(|a| Ok(family.recall(&self.net, a)?))
            .collect()
    }

    /// Q̂ of candidate actions and the search's score of each: Q̂ itself (a copy), or with
    /// [`AgentConfig::support`] Q̂ + support·ln p(s, a).
    fn scored_with(
        &self,
        family: &igmn_core::ScalarFamily,
        actions: &[Vec<f64>],
    ) -> Result<(Vec<f64>, Vec<f64>), RlError> {
        let lambda = self.cfg.support;
        if lambda == 0.0 {
            let q = self.q_with(family, actions)?;
            return Ok((q.clone(), q));
        }
        let mut q = Vec::with_capacity(actions.len());
        let mut score = Vec::with_capacity(actions.len());
        for a in actions {
            let (v, log_p) = family.recall_with_density(&self.net, a)?;
            q.push(v);
            score.push(v + lambda * log_p);
        }
        Ok((q, score))
    }

    /// The search of [`Actions::Search`]: every candidate evaluated, in order (the grid, then
    /// the refinements), with its Q̂ and its score (see [`IgmnAgent::scored_with`]). The best is
    /// the first of largest score; the refinements start from it.
    fn search(&self, s: &[f64], levels: usize, refine: usize) -> Result<Search, RlError> {
        let bounds = &self.cfg.action;
        let na = bounds.len();
        let mut cands: Vec<Vec<f64>> = vec![Vec::new()];
        for (lo, hi) in bounds {
            let vals: Vec<f64> = (0..levels)
                .map(|i| lo + (hi - lo) * i as f64 / (levels - 1) as f64)
                .collect();
            cands = cands
                .into_iter()
                .flat_map(|c| {
                    vals.iter().map(move |v| {
                        let mut c = c.clone();
                        c.push(*v);
                        c
                    })
                })
                .collect();
        }
        if self.net.is_empty() {
            let q = vec![0.0; cands.len()];
            return Ok((cands, q.clone(), q, None));
        }
        // One family for every candidate of this decision.
        let family = self.family(s)?;
        let (mut q, mut score) = self.scored_with(&family, &cands)?;
        let steps: Vec<f64> = bounds
            .iter()
            .map(|(lo, hi)| (hi - lo) / (levels - 1) as f64)
            .collect();
        for round in 1..=refine {
            let h = 0.5f64.powi(round as i32);
            for i in 0..na {
                let best = cands[argmax(&score)].clone();
                let mut more = Vec::with_capacity(2);
                for sign in [-1.0, 1.0] {
                    let mut c = best.clone();
                    c[i] = (c[i] + sign * h * steps[i]).clamp(bounds[i].0, bounds[i].1);
                    if c != best {
                        more.push(c);
                    }
                }
                let (qm, sm) = self.scored_with(&family, &more)?;
                cands.extend(more);
                q.extend(qm);
                score.extend(sm);
            }
        }
        Ok((cands, q, score, Some(family)))
    }

    /// Components added so far (the paper's "units added during learning").
    pub fn units_added(&self) -> u64 {
        self.net.stats().created
    }

    fn check(&self, what: &'static str, v: &[f64], n: usize) -> Result<(), RlError> {
        if v.len() != n {
            return Err(RlError::Dimension {
                what,
                expected: n,
                got: v.len(),
            });
        }
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(RlError::NonFinite { what, value: *x });
        }
        Ok(())
    }

    fn clamp(&self, a: &mut [f64]) {
        for (v, (lo, hi)) in a.iter_mut().zip(&self.cfg.action) {
            *v = v.clamp(*lo, *hi);
        }
    }

    /// Q̂(s, a): the q region recalled from the state and the action (0 for an empty model).
    pub fn q(&self, s: &[f64], a: &[f64]) -> Result<f64, RlError> {
        self.check("state", s, self.cfg.state.len())?;
        self.check("action", a, self.cfg.action.len())?;
        if self.net.is_empty() {
            return Ok(0.0);
        }
        // One query: the direct recall is O(K·D²) with nothing marginalised, cheaper than
        // preparing a plan for it.
        Ok(self
            .net
            .recall_mean(&["state", "action"], &[s, a].concat(), &["q"])?[0])
    }

    /// The paper's greedy continuous action and its covariance: the action region recalled from
    /// (s, Q_max), Q_max the largest Q mean of any component (eq. 5). `None` for an empty model.
    pub fn greedy_continuous(&self, s: &[f64]) -> Result<Option<Greedy>, RlError> {
        self.check("state", s, self.cfg.state.len())?;
        if self.net.is_empty() {
            return Ok(None);
        }
        let qi = self.cfg.state.len() + self.cfg.action.len();
        let q_max = match self.cfg.q_max {
            QMax::Global => self
                .net
                .components()
                .map(|c| c.mean()[qi])
                .fold(f64::NEG_INFINITY, f64::max),
            QMax::Local => {
                let p = self.net.posterior_given(&["state"], s)?;
                let top = p.iter().copied().fold(0.0, f64::max);
                self.net
                    .components()
                    .zip(&p)
                    .filter(|(_, pj)| **pj >= 0.01 * top)
                    .map(|(c, _)| c.mean()[qi])
                    .fold(f64::NEG_INFINITY, f64::max)
            }
        };
        let mut row = s.to_vec();
        row.push(q_max);
        let est = self.net.recall(&["state", "q"], &row, &["action"])?;
        let mut a = est.mean;
        self.clamp(&mut a);
        Ok(Some((a, est.cov)))
    }

    /// The greedy action (no exploration): â for continuous actions (the centre of the bounds
    /// for an empty model), the level of largest Q̂ for discrete ones (the first on ties).
    pub fn greedy(&self, s: &[f64]) -> Result<Vec<f64>, RlError> {
        match &self.cfg.actions {
            Actions::Continuous => Ok(match self.greedy_continuous(s)? {
                Some((a, _)) => a,
                None => self.cfg.action.iter().map(|(l, h)| 0.5 * (l + h)).collect(),
            }),
            Actions::Discrete { levels, .. } => {
                self.check("state", s, self.cfg.state.len())?;
                let q = self.q_of(s, levels)?;
                Ok(levels[argmax(&q)].clone())
            }
            Actions::Search { levels, refine, .. } => {
                self.check("state", s, self.cfg.state.len())?;
                let (c, _, score, _) = self.search(s, *levels, *refine)?;
                Ok(c[argmax(&score)].clone())
            }
        }
    }

    /// The action to take in `s`, with exploration: continuous, a ~ N(â, Ĉ_A) clamped to the
    /// bounds (uniform while the model is empty); discrete, ε-greedy or softmax over Q̂.
    pub fn act(&mut self, s: &[f64]) -> Result<Vec<f64>, RlError> {
        self.check("state", s, self.cfg.state.len())?;
        match self.cfg.actions.clone() {
            Actions::Continuous => {
                let Some((mean, cov)) = self.greedy_continuous(s)? else {
                    let bounds = self.cfg.action.clone();
                    return Ok(bounds.iter().map(|(l, h)| self.rng.range(*l, *h)).collect());
                };
                let n = mean.len();
                let mut cov = cov;
                for i in 0..n {
                    cov[i * n + i] += self.cfg.min_exploration.powi(2);
                }
                let l = cholesky(&cov, n);
                let e: Vec<f64> = (0..n).map(|_| self.rng.normal()).collect();
                let mut a = mean;
                for i in 0..n {
                    for (j, ej) in e.iter().enumerate().take(i + 1) {
                        a[i] += l[i * n + j] * ej;
                    }
                }
                self.clamp(&mut a);
                Ok(a)
            }
            Actions::Search {
                levels,
                refine,
                exploration,
            } => {
                let (mut cands, mut q, mut score, family) = self.search(s, levels, refine)?;
                // The previous action, kept unless a candidate beats it by the margin.
                let mut kept = None;
                if let (true, Some(f), Some(prev)) =
                    (self.cfg.persistence > 0.0, &family, self.previous.as_ref())
                {
                    let (qp, sp) = self.scored_with(f, std::slice::from_ref(prev))?;
                    let best = score.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    if sp[0] + self.cfg.persistence >= best {
                        kept = Some(cands.len());
                    }
                    cands.push(prev.clone());
                    q.extend(qp);
                    score.extend(sp);
                }
                let pick = match self.exploration_now(exploration) {
                    Exploration::EpsilonGreedy(eps) if self.rng.uniform() < eps => None,
                    Exploration::EpsilonGreedy(_) => Some(kept.unwrap_or_else(|| argmax(&score))),
                    Exploration::Softmax(tau) => Some(self.softmax_pick(&score, tau)),
                };
                let a: Vec<f64> = match pick {
                    Some(k) => cands[k].clone(),
                    None => {
                        let bounds = self.cfg.action.clone();
                        let a: Vec<f64> =
                            bounds.iter().map(|(l, h)| self.rng.range(*l, *h)).collect();
                        // Its Q̂ from the same family, for the SARSA target that follows
                        // (Q-learning's target is the largest over the search alone).
                        if let (Some(f), Target::Sarsa) = (&family, self.cfg.target) {
                            q.push(f.recall(&self.net, &a)?);
                            cands.push(a.clone());
                        }
                        a
                    }
                };
                self.q_cache = Some(QCache {
                    learned: self.net.stats().learned,
                    state: s.to_vec(),
                    actions: cands,
                    q,
                });
                if self.cfg.persistence > 0.0 {
                    self.previous = Some(a.clone());
                }
                Ok(a)
            }
            Actions::Discrete {
                levels,
                exploration,
            } => {
                let q = self.q_of(s, &levels)?;
                self.q_cache = Some(QCache {
                    learned: self.net.stats().learned,
                    state: s.to_vec(),
                    actions: levels.clone(),
                    q: q.clone(),
                });
                let k = match self.exploration_now(exploration) {
                    Exploration::EpsilonGreedy(eps) => {
                        if self.rng.uniform() < eps {
                            ((self.rng.uniform() * levels.len() as f64) as usize)
                                .min(levels.len() - 1)
                        } else {
                            argmax(&q)
                        }
                    }
                    Exploration::Softmax(tau) => self.softmax_pick(&q, tau),
                };
                Ok(levels[k].clone())
            }
        }
    }

    /// Index drawn with probability ∝ exp(q / τ).
    fn softmax_pick(&mut self, q: &[f64], tau: f64) -> usize {
        let m = q.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let w: Vec<f64> = q.iter().map(|v| ((v - m) / tau).exp()).collect();
        let mut u = self.rng.uniform() * w.iter().sum::<f64>();
        for (i, wi) in w.iter().enumerate() {
            if u < *wi {
                return i;
            }
            u -= wi;
        }
        w.len() - 1
    }

    /// The TD target of (s, a, r, next) under the configured rule.
    pub fn td_target(&self, r: f64, next: Next<'_>) -> Result<f64, RlError> {
        if !r.is_finite() {
            return Err(RlError::NonFinite {
                what: "reward",
                value: r,
            });
        }
        let Next::Continue { state, action } = next else {
            return Ok(r);
        };
        let cached = self.q_cache.as_ref().filter(|c| {
            c.learned == self.net.stats().learned
                && c.state.len() == state.len()
                && c.state
                    .iter()
                    .zip(state)
                    .all(|(a, b)| a.to_bits() == b.to_bits())
        });
        if let Some(c) = cached {
            let q_next = match self.cfg.target {
                Target::Sarsa => c
                    .actions
                    .iter()
                    .position(|l| l.as_slice() == action)
                    .map(|k| c.q[k]),
                Target::QLearning => Some(c.q.iter().copied().fold(f64::NEG_INFINITY, f64::max)),
            };
            if let Some(q_next) = q_next {
                return Ok(r + self.cfg.gamma * q_next);
            }
        }
        let q_next = match self.cfg.target {
            Target::Sarsa => self.q(state, action)?,
            Target::QLearning => match &self.cfg.actions {
                Actions::Continuous | Actions::Search { .. } => {
                    let a = self.greedy(state)?;
                    self.q(state, &a)?
                }
                Actions::Discrete { levels, .. } => {
                    self.check("state", state, self.cfg.state.len())?;
                    self.q_of(state, levels)?
                        .into_iter()
                        .fold(f64::NEG_INFINITY, f64::max)
                }
            },
        };
        Ok(r + self.cfg.gamma * q_next)
    }

    /// Learns the transition (s, a, r, next): z = (s, a, q) with q the TD target. On error the
    /// agent is unchanged.
    pub fn learn(
        &mut self,
        s: &[f64],
        a: &[f64],
        r: f64,
        next: Next<'_>,
    ) -> Result<Learned, RlError> {
        self.check("state", s, self.cfg.state.len())?;
        self.check("action", a, self.cfg.action.len())?;
        let q = self.td_target(r, next)?;
        let mut z = Vec::with_capacity(s.len() + a.len() + 1);
        z.extend_from_slice(s);
        z.extend_from_slice(a);
        z.push(q);
        let out = self.net.learn(&z)?;
        Ok(Learned {
            target: q,
            created: out.created.is_some(),
        })
    }

    /// One transition of an episode under n-step returns ([`AgentConfig::n_step`]): queued, and
    /// the oldest queued transition learned once n rewards are known; a terminal `next`
    /// learns every queued transition with the rewards to the end, and `flush` (a truncated
    /// episode) learns them bootstrapped from `next`. With n = 1 and no flush this is
    /// [`IgmnAgent::learn`]. On error the agent is unchanged.
    pub fn learn_step(
        &mut self,
        s: &[f64],
        a: &[f64],
        r: f64,
        next: Next<'_>,
        flush: bool,
    ) -> Result<usize, RlError> {
        self.check("state", s, self.cfg.state.len())?;
        self.check("action", a, self.cfg.action.len())?;
        if !r.is_finite() {
            return Err(RlError::NonFinite {
                what: "reward",
                value: r,
            });
        }
        let n = self.cfg.n_step;
        let g = self.cfg.gamma;
        // γ·Q̂(next) (0 at a terminal): the bootstrap of every target learned now.
        let boot = self.td_target(0.0, next)?;
        let terminal = matches!(next, Next::Terminal);
        let mut queue = self.pending.clone();
        queue.push_back((s.to_vec(), a.to_vec(), r));
        let mut learn: Vec<(Vec<f64>, Vec<f64>, f64)> = Vec::new();
        let target_of = |q: &std::collections::VecDeque<(Vec<f64>, Vec<f64>, f64)>, i: usize| {
            let mut t = 0.0;
            let mut w = 1.0;
            for (_, _, rk) in q.iter().skip(i) {
                t += w * rk;
                w *= g;
            }
            // w = γ^(len − i); boot already carries one γ.
            t + if terminal { 0.0 } else { w / g * boot }
        };
        if terminal || flush {
            for i in 0..queue.len() {
                let (qs, qa, _) = &queue[i];
                learn.push((qs.clone(), qa.clone(), target_of(&queue, i)));
            }
            queue.clear();
        } else if queue.len() >= n {
            let t = target_of(&queue, 0);
            let (qs, qa, _) = queue.pop_front().expect("a full queue");
            learn.push((qs, qa, t));
        }
        if let Some(&(_, _, t)) = learn.iter().find(|(_, _, t)| !t.is_finite()) {
            return Err(RlError::NonFinite {
                what: "n-step target",
                value: t,
            });
        }
        // Every input was checked above; a vector the network still refuses (a numerical
        // failure) leaves the queue as it was and the vectors before it learned.
        let mut created = 0;
        for (qs, qa, t) in learn {
            let mut z = qs;
            z.extend_from_slice(&qa);
            z.push(t);
            created += self.net.learn(&z)?.created.is_some() as usize;
        }
        self.pending = queue;
        Ok(created)
    }

    /// The agent (settings, network, exploration state) as bytes.
    pub fn to_bytes(&self) -> Result<Vec<u8>, RlError> {
        bincode::serde::encode_to_vec(self, bincode::config::standard())
            .map_err(|e| RlError::Persist(e.to_string()))
    }

    /// An agent from [`IgmnAgent::to_bytes`]; it continues exactly where the saved one was.
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, RlError> {
        let (a, used): (IgmnAgent, usize) =
            bincode::serde::decode_from_slice(bytes, bincode::config::standard())
                .map_err(|e| RlError::Persist(e.to_string()))?;
        if used != bytes.len() {
            return Err(RlError::Persist(format!(
                "{} bytes after the agent",
                bytes.len() - used
            )));
        }
        a.cfg.check()?;
        Ok(a)
    }
}

/// A search's candidates, their Q̂, their scores (Q̂, plus the preference for known actions
/// when [`AgentConfig::support`] is set), and the family they were recalled through (`None`
/// for an empty model).
type Search = (
    Vec<Vec<f64>>,
    Vec<f64>,
    Vec<f64>,
    Option<igmn_core::ScalarFamily>,
);

/// Index of the largest value (the first on ties; NaN never wins).
fn argmax(v: &[f64]) -> usize {
    let mut best = 0;
    for (i, x) in v.iter().enumerate() {
        if *x > v[best] || v[best].is_nan() {
            best = i;
        }
    }
    best
}

/// Lower Cholesky factor of a small symmetric matrix; a non-positive pivot gets a zero column
/// (the direction has no spread).
fn cholesky(c: &[f64], n: usize) -> Vec<f64> {
    let mut l = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i * n + k] * l[j * n + k]).sum();
            if i == j {
                let d = c[i * n + i] - s;
                l[i * n + i] = if d > 0.0 { d.sqrt() } else { 0.0 };
            } else if l[j * n + j] > 0.0 {
                l[i * n + j] = (c[i * n + j] - s) / l[j * n + j];
            }
        }
    }
    l
}

impl From<IgmnError> for RlError {
    fn from(e: IgmnError) -> Self {
        RlError::Core(e)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_values_own_delta_sets_its_initial_spread() {
        let cfg = AgentConfig::new(
            vec![(0.0, 2.0), (-1.0, 1.0)],
            vec![(-1.0, 1.0)],
            (0.0, 4.0),
            0.9,
        )
        .delta(0.1);
        let mut fine = cfg.clone();
        fine.state_deltas = vec![0.1, 0.01];
        // σ_ini = δ·range: state 0.1·2 and 0.01·2, action 0.1·2, Q 0.1·4.
        let agent = IgmnAgent::new(fine).unwrap();
        let sigma = agent.network().config().sigma_ini().to_vec();
        assert_eq!(sigma, [0.2, 0.02, 0.2, 0.4]);
        let mut bad = cfg;
        bad.state_deltas = vec![0.1];
        assert!(matches!(IgmnAgent::new(bad), Err(RlError::Config(_))));
    }

    /// A greedy searching agent (3 levels, `refine` rounds) over one state and one action in
    /// [0, 1] × [−1, 1], Q over `q`, with the network's δ and a strict χ² test.
    fn greedy_search(delta: f64, q: (f64, f64), refine: usize) -> AgentConfig {
        AgentConfig::new(vec![(0.0, 1.0)], vec![(-1.0, 1.0)], q, 0.9)
            .network(
                IgmnConfig::classic(Vec::new())
                    .removal(Removal::Off)
                    .delta(delta)
                    .novelty(Novelty::ChiSquare { beta: 1e-6 }),
            )
            .actions(Actions::Search {
                levels: 3,
                refine,
                exploration: Exploration::EpsilonGreedy(0.0),
            })
    }

    #[test]
    fn a_preference_for_known_actions_keeps_the_search_near_the_data() {
        // Actions only in [0.2, 0.4], with Q = 1 + a: one linear model, whose extrapolation
        // puts the largest Q̂ at the bound a = 1, where nothing was seen.
        let cfg = greedy_search(0.2, (-2.0, 2.0), 2);
        let learned = |support: f64| {
            let mut c = cfg.clone();
            c.support = support;
            let mut agent = IgmnAgent::new(c).unwrap();
            for i in 0..200 {
                let s = (i % 10) as f64 / 10.0;
                let a = 0.2 + 0.2 * ((i * 7) % 11) as f64 / 10.0;
                agent.learn(&[s], &[a], 1.0 + a, Next::Terminal).unwrap();
            }
            agent
        };
        let plain = learned(0.0).greedy(&[0.5]).unwrap()[0];
        assert_eq!(plain, 1.0, "Q̂ alone: the extrapolated bound");
        // With a preference of 0.1 per nat: the grid (−1, 0, 1) then ±0.5, ±0.25 settle on
        // 0.25, inside the data (the score's maximum lies at 0.3 + σ²/0.1 ≈ 0.33 for the
        // actions' σ ≈ 0.06).
        let known = learned(0.1).greedy(&[0.5]).unwrap()[0];
        assert!((0.2..=0.4).contains(&known), "{known}");
        let mut bad = cfg;
        bad.support = -1.0;
        assert!(matches!(IgmnAgent::new(bad), Err(RlError::Config(_))));
    }

    #[test]
    fn persistence_keeps_the_previous_action_until_another_is_better_by_the_margin() {
        // Q = 1 + a at states near 0 and 1 − a near 1: the greedy action is +1 at one, −1 at
        // the other.
        let cfg = greedy_search(0.05, (-2.0, 3.0), 0);
        let learned = |persistence: f64| {
            let mut c = cfg.clone();
            c.persistence = persistence;
            let mut agent = IgmnAgent::new(c).unwrap();
            for i in 0..400 {
                let near_one = i % 2 == 1;
                let s = if near_one { 0.95 } else { 0.05 } + 0.01 * (i % 5) as f64;
                let a = -1.0 + 2.0 * ((i * 7) % 11) as f64 / 10.0;
                let q = if near_one { 1.0 - a } else { 1.0 + a };
                agent.learn(&[s], &[a], q, Next::Terminal).unwrap();
            }
            agent
        };
        let mut plain = learned(0.0);
        assert_eq!(plain.act(&[0.07]).unwrap(), [1.0]);
        assert_eq!(plain.act(&[0.97]).unwrap(), [-1.0]);
        // At 0.97 the previous +1 is worth 0 and −1 is worth 2: a margin below that gap
        // changes nothing.
        let mut small = learned(1.0);
        assert_eq!(small.act(&[0.07]).unwrap(), [1.0]);
        assert_eq!(small.act(&[0.97]).unwrap(), [-1.0]);
        // A margin above it keeps the first action, until a new episode forgets it.
        let mut sticky = learned(10.0);
        assert_eq!(sticky.act(&[0.07]).unwrap(), [1.0]);
        assert_eq!(sticky.act(&[0.97]).unwrap(), [1.0]);
        sticky.start_episode();
        assert_eq!(sticky.act(&[0.97]).unwrap(), [-1.0]);
        let mut bad = cfg;
        bad.persistence = f64::NAN;
        assert!(matches!(IgmnAgent::new(bad), Err(RlError::Config(_))));
    }

    #[test]
    fn the_exploration_decays_to_its_floor_and_never_above_the_configured_epsilon() {
        let mut cfg = AgentConfig::new(vec![(0.0, 1.0)], vec![(-1.0, 1.0)], (0.0, 1.0), 0.9);
        cfg.exploration_halflife = Some(1.0);
        let eps_after = |cfg: &AgentConfig, eps: f64, episodes: u64| {
            let mut agent = IgmnAgent::new(cfg.clone()).unwrap();
            for _ in 0..episodes {
                agent.start_episode();
            }
            match agent.exploration_now(Exploration::EpsilonGreedy(eps)) {
                Exploration::EpsilonGreedy(e) => e,
                Exploration::Softmax(_) => unreachable!(),
            }
        };
        // Without a floor: 0.3 halved nine times after ten episodes.
        assert_eq!(eps_after(&cfg, 0.3, 10), 0.3 / 512.0);
        cfg.exploration_floor = 0.05;
        assert_eq!(eps_after(&cfg, 0.3, 2), 0.15);
        assert_eq!(eps_after(&cfg, 0.3, 10), 0.05);
        // A greedy agent (ε 0) stays greedy, and ε below the floor is kept.
        assert_eq!(eps_after(&cfg, 0.0, 10), 0.0);
        assert_eq!(eps_after(&cfg, 0.01, 10), 0.01);
        cfg.exploration_floor = 1.5;
        assert!(matches!(IgmnAgent::new(cfg), Err(RlError::Config(_))));
    }

    #[test]
    fn cholesky_reproduces_the_matrix_and_argmax_ignores_nan() {
        let c = [4.0, 2.0, 2.0, 3.0];
        let l = cholesky(&c, 2);
        let back = [
            l[0] * l[0],
            l[0] * l[2],
            l[2] * l[0],
            l[2] * l[2] + l[3] * l[3],
        ];
        for (a, b) in back.iter().zip(&c) {
            assert!((a - b).abs() < 1e-12);
        }
        assert_eq!(argmax(&[f64::NAN, 1.0, 3.0, 3.0]), 2);
    }
}
