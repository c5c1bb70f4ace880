//! The network: its state, construction, inspection and component editing.
//!
//! One file per concern: `learn` holds the learning step (score, novelty, create, update,
//! remove), `query` the read-only queries (posterior, likelihood, recall), `view` the types that
//! queries and learning return, `edit` the operations on components.

mod compact;
mod edit;
mod family;
mod learn;
mod novelty;
mod prepared;
mod query;
pub use query::FAR_OUTSIDE_RANGES;
mod refine;
mod view;

pub use compact::{CompactTo, Compacted};
pub use edit::Absorb;
pub use family::ScalarFamily;
pub use prepared::RecallPlan;
pub use refine::{EM_CHUNK, EmAccumulator};
pub use view::{ComponentView, Estimate, Learned, Stats};

use crate::component::Component;
use crate::config::{CheckedConfig, Engine, IgmnConfig, Parallelism};
use crate::error::{IgmnError, Result};
use learn::Scratch;

/// A region reference: its index, or its name.
pub trait RegionRef {
    /// The region's index in `config`, or a typed error.
    fn resolve(&self, config: &CheckedConfig) -> Result<usize>;
}

impl RegionRef for usize {
    fn resolve(&self, config: &CheckedConfig) -> Result<usize> {
        if *self < config.regions().len() {
            Ok(*self)
        } else {
            Err(IgmnError::RegionIndex {
                index: *self,
                count: config.regions().len(),
            })
        }
    }
}

impl RegionRef for &str {
    fn resolve(&self, config: &CheckedConfig) -> Result<usize> {
        config
            .regions()
            .iter()
            .position(|r| r.name == *self)
            .ok_or_else(|| IgmnError::UnknownRegion((*self).to_string()))
    }
}

impl RegionRef for String {
    fn resolve(&self, config: &CheckedConfig) -> Result<usize> {
        self.as_str().resolve(config)
    }
}

/// An Incremental Gaussian Mixture Network.
///
/// Learning and recall interleave freely; the model is usable after one vector.
#[derive(Debug, Clone)]
pub struct Igmn {
    pub(crate) cfg: CheckedConfig,
    pub(crate) comps: Vec<Component>,
    pub(crate) next_id: u64,
    pub(crate) stats: Stats,
    scratch: Scratch,
    /// Identifies the model's current state, unique across all networks of the process (a
    /// clone shares it until either changes).
    pub(crate) generation: u64,
    /// Free-form notes saved with the model (see [`Igmn::set_note`]).
    pub(crate) notes: std::collections::BTreeMap<String, String>,
}

/// A number never handed out before in this process.
fn fresh_generation() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

impl PartialEq for Igmn {
    fn eq(&self, other: &Self) -> bool {
        self.cfg == other.cfg
            && self.comps == other.comps
            && self.next_id == other.next_id
            && self.stats == other.stats
            && self.notes == other.notes
    }
}

impl Igmn {
    /// An empty network, after validating `config`.
    pub fn new(config: IgmnConfig) -> Result<Self> {
        Ok(Self::from_checked(config.check()?))
    }

    /// An empty network from an already checked configuration.
    pub fn from_checked(cfg: CheckedConfig) -> Self {
        Igmn {
            cfg,
            comps: Vec::new(),
            next_id: 0,
            stats: Stats::default(),
            scratch: Scratch::default(),
            generation: fresh_generation(),
            notes: Default::default(),
        }
    }

    pub(crate) fn from_parts(
        cfg: CheckedConfig,
        comps: Vec<Component>,
        next_id: u64,
        stats: Stats,
    ) -> Self {
        Igmn {
            cfg,
            comps,
            next_id,
            stats,
            scratch: Scratch::default(),
            generation: fresh_generation(),
            notes: Default::default(),
        }
    }

    /// Marks a change of the model: plans prepared before it ([`RecallPlan`]) refuse to run.
    pub(crate) fn touch(&mut self) {
        self.generation = fresh_generation();
    }

    /// Sets a note: a key–value pair saved with the model and read back by [`Igmn::load`],
    /// which learning never reads — for the tools that make models to remember their own
    /// settings (`igmn learn` keeps its `--ignore` columns under `igmn.ignore`).
    ///
    /// ```
    /// use igmn_core::{Igmn, IgmnConfig, Region};
    ///
    /// let mut net = Igmn::new(IgmnConfig::new(vec![Region::uniform("x", 1, 0.0, 1.0)]))?;
    /// net.set_note("source", "sensor log 7");
    /// let back = Igmn::from_bytes(&net.to_bytes()?)?;
    /// assert_eq!(back.note("source"), Some("sensor log 7"));
    /// # Ok::<(), igmn_core::IgmnError>(())
    /// ```
    pub fn set_note(&mut self, key: impl Into<String>, value: impl Into<String>) {
        self.notes.insert(key.into(), value.into());
    }

    /// The note saved under `key`, if any.
    pub fn note(&self, key: &str) -> Option<&str> {
        self.notes.get(key).map(String::as_str)
    }

    /// Every note, by key.
    pub fn notes(&self) -> &std::collections::BTreeMap<String, String> {
        &self.notes
    }

    /// Removes the note under `key`, returning it.
    pub fn remove_note(&mut self, key: &str) -> Option<String> {
        self.notes.remove(key)
    }

    /// The validated configuration.
    pub fn config(&self) -> &CheckedConfig {
        &self.cfg
    }
    /// Total dimension D.
    pub fn dim(&self) -> usize {
        self.cfg.dim()
    }
    /// Number of components K.
    pub fn len(&self) -> usize {
        self.comps.len()
    }
    /// Bytes of memory the components take (their structs and the heap buffers they own;
    /// the network's own scratch space is not counted).
    pub fn component_bytes(&self) -> usize {
        self.comps
            .iter()
            .map(|c| {
                std::mem::size_of_val(c)
                    + 8 * (c.mean.capacity() + c.mat.capacity() + c.pending_v.capacity())
            })
            .sum()
    }
    /// `true` before the first vector is learned.
    pub fn is_empty(&self) -> bool {
        self.comps.is_empty()
    }
    /// Life-time counters.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }
    /// Index of the region called `name`.
    pub fn region_index(&self, name: &str) -> Result<usize> {
        name.resolve(&self.cfg)
    }

    pub(crate) fn engine(&self) -> Engine {
        self.cfg.raw().engine
    }

    pub(crate) fn parallel(&self, k: usize) -> bool {
        let d = self.dim();
        match self.cfg.raw().parallelism {
            Parallelism::Auto => k * d * d >= crate::config::PARALLEL_MIN_WORK,
            Parallelism::Sequential => false,
            Parallelism::Parallel => true,
        }
    }

    pub(crate) fn total_sp(&self) -> f64 {
        self.comps.iter().map(|c| c.sp).sum()
    }

    /// Views of all components, in their current order.
    pub fn components(&self) -> impl ExactSizeIterator<Item = ComponentView<'_>> + '_ {
        let total_sp = self.total_sp();
        let engine = self.engine();
        let cfg = &self.cfg;
        self.comps.iter().map(move |comp| ComponentView {
            comp,
            cfg,
            engine,
            total_sp,
        })
    }

    /// View of the component with id `id`.
    pub fn component(&self, id: u64) -> Result<ComponentView<'_>> {
        let total_sp = self.total_sp();
        self.comps
            .iter()
            .find(|c| c.id == id)
            .map(|comp| ComponentView {
                comp,
                cfg: &self.cfg,
                engine: self.engine(),
                total_sp,
            })
            .ok_or(IgmnError::UnknownComponent(id))
    }
}

/// log Σ exp(v) (−∞ for an empty or all −∞ input).
pub(crate) fn log_sum_exp(v: &[f64]) -> f64 {
    let m = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + v.iter().map(|x| (x - m).exp()).sum::<f64>().ln()
}

/// Normalised posterior from log joint values. If all are −∞ (nothing explains the input at all)
/// the posterior is uniform.
pub(crate) fn posterior_from_log(log_joint: &[f64], out: &mut [f64]) {
    // Weights of 1 leave every product exact, so this is the log-sum-exp normalisation itself.
    posterior_into(log_joint, std::iter::repeat(1.0), out, false, UNDERFLOW);
}

/// An exponent below which `exp` is exactly +0.
pub(crate) const UNDERFLOW: f64 = -746.0;

/// ln 2⁻⁵³: below it a likelihood ratio is less than one unit in the last place of 1
/// ([`Igmn::learn_pruned`]).
pub(crate) const PRUNE: f64 = -36.7368005696771;

/// Posterior from log densities and priors ∝ sp: p_j ∝ sp_j · exp(log p(z|j) − max), which
/// needs one exponential per component and no logarithm. Returns whether it is a probability
/// distribution (finite, non-negative, summing to one): in log space, whether the sum of the
/// unnormalised terms is finite and positive with no negative prior — a NaN or infinite
/// density makes it NaN — checked in the same pass.
pub(crate) fn posterior_into(
    log_dens: &[f64],
    sp: impl Iterator<Item = f64> + Clone,
    out: &mut [f64],
    raw_densities: bool,
    cut: f64,
) -> bool {
    if raw_densities {
        // As the public implementations: density in linear space (NaN → 0), plus the smallest
        // normal double so that the sum is never zero.
        let raw = |shift: f64, floor: f64, out: &mut [f64]| -> f64 {
            let mut s = 0.0;
            for ((p, l), w) in out.iter_mut().zip(log_dens).zip(sp.clone()) {
                let x = l - shift;
                let like = if x < UNDERFLOW { 0.0 } else { x.exp() };
                let like = if like.is_nan() { 0.0 } else { like };
                *p = w * (like + floor);
                s += *p;
            }
            s
        };
        let mut s = raw(0.0, f64::MIN_POSITIVE, out);
        if !(s.is_finite() && s > 0.0) {
            // A density past f64::MAX (high D, small δ: e^766 at D = 128, δ = 0.001) would
            // make ∞/∞ = NaN. Scale every density by e^−max instead: the same ratios in exact
            // arithmetic, the floor (then below e^−max·2⁻¹⁰²² = 0) included.
            let m = log_dens.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            s = raw(m, 0.0, out);
        }
        for p in out.iter_mut() {
            *p /= s;
        }
        return is_distribution(out);
    }
    let m = log_dens.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        let u = 1.0 / out.len() as f64;
        out.iter_mut().for_each(|p| *p = u);
        return is_distribution(out);
    }
    let mut s = 0.0;
    let mut negative = false;
    for ((p, l), w) in out.iter_mut().zip(log_dens).zip(sp) {
        let x = l - m;
        // Below −746 (`UNDERFLOW`), exp rounds to +0 (the smallest subnormal is e^−744.4): the
        // same bits without the call, whose underflow path is slow (most components of a map
        // are that far from a reading). A higher `cut` (`PRUNE`) zeroes more.
        *p = if x < cut { 0.0 } else { w * x.exp() };
        negative |= w < 0.0 || w.is_nan();
        s += *p;
    }
    for p in out.iter_mut() {
        *p /= s;
    }
    s.is_finite() && s > 0.0 && !negative
}

/// Whether `p` is finite, non-negative and sums to one (within 10⁻⁶).
pub(crate) fn is_distribution(p: &[f64]) -> bool {
    let sum: f64 = p.iter().sum();
    p.iter().all(|v| v.is_finite() && *v >= 0.0) && (sum - 1.0).abs() < 1e-6
}

#[cfg(test)]
mod underflow_tests {
    use super::UNDERFLOW;

    #[test]
    fn exp_is_plus_zero_below_the_cut_and_not_far_above_it() {
        for x in [
            UNDERFLOW,
            UNDERFLOW - 1e-9,
            -800.0,
            -1e300,
            f64::NEG_INFINITY,
        ] {
            assert_eq!(x.exp().to_bits(), 0, "exp({x})");
        }
        assert!((UNDERFLOW + 2.0).exp() > 0.0);
    }
}
