//! The reinforcement-learning agent of `igmn-rl` for Python: `igmn._igmn.Agent`, which the
//! pure-Python `igmn.rl` module builds from a Gymnasium environment's spaces.

use igmn_core::{Novelty, Removal};
use igmn_rl::{Actions, AgentConfig, Exploration, IgmnAgent, Learner, QMax, RlError, Step, Target};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use crate::{CorruptModelError, NumericalError, PyIgmn, bad, choice, rows, short};

/// Maps an agent error to the Python exception a user expects.
fn rl_err(e: RlError) -> PyErr {
    match e {
        RlError::Core(c) => crate::err(c),
        RlError::Persist(_) => CorruptModelError::new_err(
            "not an agent's bytes (from Agent.to_bytes), or damaged ones",
        ),
        RlError::Environment(m) => NumericalError::new_err(m),
        other => bad(other.to_string()),
    }
}

/// One vector of `n` finite values (any array-like), named `what` in errors.
fn vector(v: &Bound<'_, PyAny>, n: usize, what: &str) -> PyResult<Vec<f64>> {
    let (r, len, data, one) = rows(v, what)?;
    if !(one || r == 1) || len != n {
        return Err(bad(format!(
            "{what}: expected {n} values, shape ({n},); got {} row{} of {len}",
            r,
            if r == 1 { "" } else { "s" }
        )));
    }
    if let Some(x) = data.iter().find(|x| !x.is_finite()) {
        return Err(bad(format!("{what}: {x} is not finite")));
    }
    Ok(data)
}

/// A reinforcement-learning agent whose Q function, greedy policy and exploration come from
/// one IGMN over (state, action, q) — `igmn_rl::IgmnAgent`.
///
/// `Agent(state, action, q, gamma, *, actions="continuous", …)`: `state` and `action` are lists
/// of (min, max) per value (the state's domain; the action's bounds, to which actions are
/// clamped), `q` the (min, max) of the Q values. The options are `AgentConfig`'s, same names;
/// `igmn.rl.agent_for(env, …)` reads them from a Gymnasium environment.
#[pyclass(module = "igmn._igmn", name = "Agent")]
#[derive(Clone)]
pub struct PyAgent {
    agent: IgmnAgent,
    /// The state dimensions whose bounds came from a warm-up, not from the space (set by
    /// `igmn.rl.agent_for`; not saved).
    #[pyo3(get, set)]
    bounds_from_warmup: Vec<usize>,
}

impl PyAgent {
    fn cfg(&self) -> &AgentConfig {
        self.agent.config()
    }

    /// An action given back to `observe`: the right length, finite, inside the bounds (for
    /// discrete actions, one of the levels).
    fn check_action(&self, a: &[f64]) -> PyResult<()> {
        let cfg = self.cfg();
        for (v, (lo, hi)) in a.iter().zip(&cfg.action) {
            let tol = 1e-9 * (hi - lo).abs().max(1.0);
            if *v < lo - tol || *v > hi + tol {
                return Err(bad(format!(
                    "action: {} lies outside its bounds [{}, {}]",
                    short(*v),
                    short(*lo),
                    short(*hi)
                )));
            }
        }
        if let Actions::Discrete { levels, .. } = &cfg.actions
            && !levels.iter().any(|l| l.as_slice() == a)
        {
            return Err(bad(format!(
                "action: {a:?} is not one of the agent's discrete actions"
            )));
        }
        Ok(())
    }
}

#[pymethods]
impl PyAgent {
    #[new]
    #[pyo3(signature = (state, action, q, gamma, *, actions="continuous", levels=None, refine=2, epsilon=None, temperature=None, target=None, q_max=None, min_exploration=0.0, seed=0, exploration_halflife=None, n_step=1, q_delta=None, state_deltas=None, support=0.0, preset=None, delta=None, eps_max=None, tau=None, beta=None, removal=None, rho=None, variance_floor=None, recency=None, error_regions=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        state: Vec<(f64, f64)>,
        action: Vec<(f64, f64)>,
        q: (f64, f64),
        gamma: f64,
        actions: &str,
        levels: Option<&Bound<'_, PyAny>>,
        refine: usize,
        epsilon: Option<f64>,
        temperature: Option<f64>,
        target: Option<&str>,
        q_max: Option<&str>,
        min_exploration: f64,
        seed: u64,
        exploration_halflife: Option<f64>,
        n_step: usize,
        q_delta: Option<f64>,
        state_deltas: Option<Vec<f64>>,
        support: f64,
        preset: Option<&str>,
        delta: Option<f64>,
        eps_max: Option<f64>,
        tau: Option<f64>,
        beta: Option<f64>,
        removal: Option<&str>,
        rho: Option<f64>,
        variance_floor: Option<f64>,
        recency: Option<f64>,
        error_regions: Option<Vec<String>>,
    ) -> PyResult<Self> {
        for (what, bounds) in [("state", &state), ("action", &action)] {
            if let Some((lo, hi)) = bounds
                .iter()
                .find(|(lo, hi)| !(lo.is_finite() && hi.is_finite() && lo < hi))
            {
                return Err(bad(format!(
                    "{what}: bounds ({lo}, {hi}) are not a finite range with min < max (an \
                     unbounded space needs bounds from a warm-up: igmn.rl.agent_for does it)"
                )));
            }
        }
        if !(q.0.is_finite() && q.1.is_finite() && q.0 < q.1) {
            return Err(bad(format!(
                "q: ({}, {}) is not a finite range with min < max",
                q.0, q.1
            )));
        }
        let mut cfg = match preset {
            None => AgentConfig::new(state, action, q, gamma),
            Some("paper") => AgentConfig::paper(state, action, q, gamma),
            Some(other) => {
                return Err(bad(format!(
                    "preset must be \"paper\" or None, not {other:?}"
                )));
            }
        };
        if [eps_max.is_some(), tau.is_some(), beta.is_some()]
            .iter()
            .filter(|b| **b)
            .count()
            > 1
        {
            return Err(bad(
                "give at most one of eps_max, tau and beta (the novelty criterion)",
            ));
        }
        if let Some(e) = eps_max {
            cfg.network.novelty = Novelty::ErrorDriven { eps_max: e };
        }
        if let Some(t) = tau {
            cfg.network.novelty = Novelty::Likelihood { tau: t };
        }
        if let Some(b) = beta {
            cfg.network.novelty = Novelty::ChiSquare { beta: b };
        }
        if let Some(d) = delta {
            cfg.network.delta = d;
        }
        if let Some(r) = removal {
            cfg.network.removal = match r {
                "rate" => Removal::Rate {
                    rho: rho.unwrap_or(0.01),
                },
                "absolute" => Removal::Absolute,
                "off" => Removal::Off,
                other => {
                    return Err(bad(format!(
                        "removal must be one of rate, absolute, off, not {other:?}"
                    )));
                }
            };
        } else if rho.is_some() {
            return Err(bad(
                "rho is the ρ of removal=\"rate\"; give removal=\"rate\" too",
            ));
        }
        if let Some(f) = variance_floor {
            cfg.network.variance_floor = f;
        }
        if let Some(r) = recency {
            cfg.network.recency = r;
        }
        if let Some(e) = error_regions {
            cfg.network.error_regions = e;
        }
        cfg.q_delta = q_delta;
        cfg.state_deltas = state_deltas.unwrap_or_default();
        cfg.support = support;
        cfg.gamma = gamma;
        cfg.target = choice(
            target,
            Target::Sarsa,
            &[("sarsa", Target::Sarsa), ("q-learning", Target::QLearning)],
            "target",
        )?;
        cfg.q_max = choice(
            q_max,
            QMax::Global,
            &[("global", QMax::Global), ("local", QMax::Local)],
            "q_max",
        )?;
        cfg.min_exploration = min_exploration;
        cfg.seed = seed;
        cfg.exploration_halflife = exploration_halflife;
        cfg.n_step = n_step;
        let exploration = match (epsilon, temperature) {
            (Some(_), Some(_)) => {
                return Err(bad(
                    "give epsilon (ε-greedy) or temperature (softmax), not both",
                ));
            }
            (_, Some(t)) => Exploration::Softmax(t),
            (e, None) => Exploration::EpsilonGreedy(e.unwrap_or(0.1)),
        };
        cfg.actions = match actions {
            "continuous" => {
                if levels.is_some() || epsilon.is_some() || temperature.is_some() {
                    return Err(bad(
                        "actions=\"continuous\" (the paper's Q_max strategy) takes no levels, \
                         epsilon or temperature: it explores by the recalled covariance",
                    ));
                }
                Actions::Continuous
            }
            "search" => Actions::Search {
                levels: match levels {
                    None => 5,
                    Some(l) => l.extract::<usize>().map_err(|_| {
                        bad("actions=\"search\": levels is the number of grid values per action dimension (an int ≥ 2)")
                    })?,
                },
                refine,
                exploration,
            },
            "discrete" => {
                let Some(l) = levels else {
                    return Err(bad(
                        "actions=\"discrete\" needs levels: the list of actions (each a list of \
                         values, one per action dimension)",
                    ));
                };
                let levels: Vec<Vec<f64>> = match l.extract::<Vec<Vec<f64>>>() {
                    Ok(v) => v,
                    Err(_) => l
                        .extract::<Vec<f64>>()
                        .map(|v| v.into_iter().map(|x| vec![x]).collect())
                        .map_err(|_| {
                            bad("levels must be a list of actions (lists of numbers), or of numbers for a one-value action")
                        })?,
                };
                Actions::Discrete {
                    levels,
                    exploration,
                }
            }
            other => {
                return Err(bad(format!(
                    "actions must be one of continuous, search, discrete, not {other:?}"
                )));
            }
        };
        Ok(PyAgent {
            agent: IgmnAgent::new(cfg).map_err(rl_err)?,
            bounds_from_warmup: Vec::new(),
        })
    }

    /// Starts an episode at observation `obs` and returns its first action (with exploration).
    fn start<'py>(
        &mut self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let s = vector(obs, self.cfg().state.len(), "observation")?;
        let agent = &mut self.agent;
        let a = py.allow_threads(|| agent.start(&s)).map_err(rl_err)?;
        Ok(PyArray1::from_vec(py, a))
    }

    /// The action to take at `obs`, with exploration (no learning; `start` and `observe` call
    /// it in an episode).
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let s = vector(obs, self.cfg().state.len(), "observation")?;
        let agent = &mut self.agent;
        let a = py.allow_threads(|| agent.act(&s)).map_err(rl_err)?;
        Ok(PyArray1::from_vec(py, a))
    }

    /// The greedy action at `obs` (no exploration).
    fn greedy<'py>(
        &self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let s = vector(obs, self.cfg().state.len(), "observation")?;
        let a = py.allow_threads(|| self.agent.greedy(&s)).map_err(rl_err)?;
        Ok(PyArray1::from_vec(py, a))
    }

    /// Q̂(obs, action).
    fn q(&self, obs: &Bound<'_, PyAny>, action: &Bound<'_, PyAny>) -> PyResult<f64> {
        let s = vector(obs, self.cfg().state.len(), "observation")?;
        let a = vector(action, self.cfg().action.len(), "action")?;
        self.agent.q(&s, &a).map_err(rl_err)
    }

    /// Learns the step just taken — from `obs` with `action`, giving `reward` and `next_obs`
    /// — and returns the action to take at `next_obs` (chosen before learning, SARSA order),
    /// or None when the episode is over (`terminated` or `truncated`). Every input is checked
    /// first: a wrong shape, a non-finite value or an action outside the bounds (for discrete
    /// actions, not one of the levels) is a ValueError and the agent is unchanged.
    #[pyo3(signature = (obs, action, reward, next_obs, terminated, truncated))]
    #[allow(clippy::too_many_arguments)]
    fn observe<'py>(
        &mut self,
        py: Python<'py>,
        obs: &Bound<'py, PyAny>,
        action: &Bound<'py, PyAny>,
        reward: f64,
        next_obs: &Bound<'py, PyAny>,
        terminated: bool,
        truncated: bool,
    ) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        let n = self.cfg().state.len();
        let s = vector(obs, n, "observation")?;
        let a = vector(action, self.cfg().action.len(), "action")?;
        let s2 = vector(next_obs, n, "next observation")?;
        if !reward.is_finite() {
            return Err(bad(format!("reward: {reward} is not finite")));
        }
        self.check_action(&a)?;
        let step = Step {
            observation: s2,
            reward,
            terminal: terminated,
            truncated,
        };
        let agent = &mut self.agent;
        let next = py
            .allow_threads(|| agent.observe(&s, &a, &step))
            .map_err(rl_err)?;
        Ok(next
            .filter(|_| !(terminated || truncated))
            .map(|a| PyArray1::from_vec(py, a)))
    }

    /// Components the agent's network added so far (the paper's "units").
    #[getter]
    fn units_added(&self) -> u64 {
        self.agent.units_added()
    }

    /// Episodes started.
    #[getter]
    fn episodes(&self) -> u64 {
        self.agent.episodes()
    }

    /// Dimensions of the state and of the action.
    #[getter]
    fn dims(&self) -> (usize, usize) {
        (self.cfg().state.len(), self.cfg().action.len())
    }

    /// The action bounds, as (min, max) per value.
    #[getter]
    fn action_bounds(&self) -> Vec<(f64, f64)> {
        self.cfg().action.clone()
    }

    /// The state bounds, as (min, max) per value.
    #[getter]
    fn state_bounds(&self) -> Vec<(f64, f64)> {
        self.cfg().state.clone()
    }

    /// A copy of the agent's network over (state, action, q), as an `igmn.Igmn`.
    #[getter]
    fn network(&self) -> PyIgmn {
        PyIgmn::wrap(self.agent.network().clone())
    }

    /// The agent (settings, network, exploration state) as bytes; `from_bytes` continues it
    /// exactly where it was.
    fn to_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        Ok(PyBytes::new(py, &self.agent.to_bytes().map_err(rl_err)?))
    }

    /// An agent from `to_bytes`' bytes.
    #[staticmethod]
    fn from_bytes(data: &[u8]) -> PyResult<Self> {
        Ok(PyAgent {
            agent: IgmnAgent::from_bytes(data).map_err(rl_err)?,
            bounds_from_warmup: Vec::new(),
        })
    }

    /// Writes the agent to `path` (atomically: a temporary file beside it, then a rename).
    fn save(&self, path: std::path::PathBuf) -> PyResult<()> {
        let bytes = self.agent.to_bytes().map_err(rl_err)?;
        let name = path
            .file_name()
            .ok_or_else(|| bad(format!("{}: not a file path", path.display())))?;
        let tmp = path.with_file_name(format!(
            ".{}.tmp-{}",
            name.to_string_lossy(),
            std::process::id()
        ));
        std::fs::write(&tmp, &bytes)
            .and_then(|_| std::fs::rename(&tmp, &path))
            .map_err(|e| {
                let _ = std::fs::remove_file(&tmp);
                pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", path.display()))
            })
    }

    /// Reads an agent written by `save`.
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Self> {
        let bytes = std::fs::read(&path).map_err(|e| {
            pyo3::exceptions::PyOSError::new_err(format!("{}: {e}", path.display()))
        })?;
        IgmnAgent::from_bytes(&bytes)
            .map(|agent| PyAgent {
                agent,
                bounds_from_warmup: Vec::new(),
            })
            .map_err(|_| {
                CorruptModelError::new_err(format!(
                    "{}: not an agent written by Agent.save (or a damaged one)",
                    path.display()
                ))
            })
    }

    fn __reduce__<'py>(
        slf: &Bound<'py, Self>,
    ) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>,))> {
        let py = slf.py();
        let bytes = slf.borrow().to_bytes(py)?;
        let from = py.get_type::<PyAgent>().getattr("from_bytes")?;
        Ok((from, (bytes,)))
    }

    fn __copy__(&self) -> Self {
        self.clone()
    }

    fn __deepcopy__(&self, _memo: &Bound<'_, PyAny>) -> Self {
        self.clone()
    }

    fn __repr__(&self) -> String {
        let mode = match &self.cfg().actions {
            Actions::Continuous => "continuous".to_string(),
            Actions::Search { levels, refine, .. } => format!("search({levels}, refine {refine})"),
            Actions::Discrete { levels, .. } => format!("discrete({})", levels.len()),
        };
        format!(
            "Agent(state {}, action {}, {mode}, {} units, {} episodes)",
            self.cfg().state.len(),
            self.cfg().action.len(),
            self.agent.units_added(),
            self.agent.episodes()
        )
    }
}
