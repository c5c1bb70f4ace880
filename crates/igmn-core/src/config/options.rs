//! The options of a configuration: regions and the enumerations that choose how learning reads
//! the paper (docs/algorithm.md names the sentence of the paper each one reads).

use serde::{Deserialize, Serialize};

/// A cortical region (sensory/motor modality): a name, and the approximate domain
/// `[min_i, max_i]` of each of its dimensions (paper eq. 2 uses it for σ_ini).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Region {
    /// Unique name, used to address the region in recall and posterior queries.
    pub name: String,
    /// Approximate minimum of each dimension.
    pub min: Vec<f64>,
    /// Approximate maximum of each dimension.
    pub max: Vec<f64>,
    /// Optional names of the dimensions (e.g. CSV column names): empty, or one per dimension.
    #[serde(default)]
    pub labels: Vec<String>,
    /// This region's own δ, replacing the network's for its dimensions (`None`: the network's).
    /// A value region learned alongside wide sensor domains (the Q of reinforcement learning)
    /// may need a finer initial spread than the sensors.
    #[serde(default)]
    pub delta: Option<f64>,
    /// One δ per dimension, each replacing the region's δ (and the network's) for its own
    /// dimension; empty (the default) gives every dimension the region's δ. A value that must
    /// be told apart more finely than the others of its region (a bearing beside sonar ranges)
    /// gets a finer initial spread.
    #[serde(default)]
    pub deltas: Vec<f64>,
}

impl Region {
    /// A region with an explicit domain per dimension.
    pub fn new(name: impl Into<String>, min: Vec<f64>, max: Vec<f64>) -> Self {
        Region {
            name: name.into(),
            min,
            max,
            labels: Vec::new(),
            delta: None,
            deltas: Vec::new(),
        }
    }

    /// The same region with names for its dimensions.
    pub fn with_labels(mut self, labels: Vec<String>) -> Self {
        self.labels = labels;
        self
    }

    /// The same region with its own δ (see [`Region::delta`]).
    pub fn with_delta(mut self, delta: f64) -> Self {
        self.delta = Some(delta);
        self
    }

    /// The same region with one δ per dimension (see [`Region::deltas`]).
    pub fn with_deltas(mut self, deltas: Vec<f64>) -> Self {
        self.deltas = deltas;
        self
    }

    /// A region of `dim` dimensions sharing one domain `[min, max]`.
    pub fn uniform(name: impl Into<String>, dim: usize, min: f64, max: f64) -> Self {
        Region::new(name, vec![min; dim], vec![max; dim])
    }

    /// Number of dimensions.
    pub fn dim(&self) -> usize {
        self.min.len()
    }
}

/// When a data vector is "not explained" and a new component is created (docs/algorithm.md §2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Novelty {
    /// The paper's error-driven criterion: create when the largest normalised reconstruction
    /// error `max_i |ẑ_i − z_i| / (max_i − min_i)` exceeds `eps_max`. With several regions each
    /// region is recalled from all the others; with one region ẑ is the posterior mean.
    ErrorDriven {
        /// ε_max in (0, 1].
        eps_max: f64,
    },
    /// Create when no component has `exp(−½ d²) ≥ tau`.
    Likelihood {
        /// τ in (0, 1).
        tau: f64,
    },
    /// The FIGMN criterion: create when no component has `d² < χ²_D⁻¹(1 − beta)`.
    ChiSquare {
        /// β in (0, 1).
        beta: f64,
    },
}

/// The rule that removes spurious components (not in the paper: docs/algorithm.md §2.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Removal {
    /// A component that has seen more than v_min vectors since its creation and whose share
    /// of their evidence is below ρ, sp < ρ·(vectors since its creation), is removed: it scales with the stream, so every cluster with more than a fraction ρ of the
    /// vectors keeps its component however many clusters share the stream. Default (ρ = 0.01:
    /// measured on the benchmark streams, docs/bench/quality.md).
    Rate {
        /// ρ ∈ (0, 1): the smallest prior a mature component may keep.
        rho: f64,
    },
    /// The public code's rule: age > v_min and sp < sp_min (v_min = 2D, sp_min = D + 1). A
    /// component survives only if it gathers D + 1 of evidence within 2D + 1 vectors: on
    /// shuffled streams with more than a couple of clusters that is impossible, and the model
    /// keeps only the last ~2D vectors (docs/bench/quality.md). Kept as a fidelity mode.
    Absolute,
    /// Never remove (the paper).
    Off,
}

/// Which covariance update to apply (docs/algorithm.md §2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum UpdateForm {
    /// Exact weighted maximum-likelihood running covariance `(1−ω)C + ω(1−ω)eeᵀ` (default).
    Exact,
    /// The form printed in the paper's line of work, `(1−ω)C + ωe*e*ᵀ − ΔμΔμᵀ`. It can make C
    /// indefinite; when an update would, that component keeps its previous covariance and the
    /// event is counted in [`crate::Stats::pd_violations`] and in the [`crate::Learned`] outcome.
    Paper,
}

/// The numerical engine behind the API.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Engine {
    /// Keeps precision Λ and log|C|, updated by rank one (O(D²) per component). Default.
    Fast,
    /// Reference: keeps covariances and factorises them at every use (O(D³) per component).
    Naive,
}

/// Kernels of the fast engine's per-sample loops. Kept for the benchmark's comparison of the
/// hand-written loops with faer's calls; not part of the stable API.
#[doc(hidden)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Kernel {
    /// Hand-written scalar loops (portable, bit-identical across machines). Default.
    Scalar,
    /// faer's matrix–vector and outer-product calls (for comparison in the benchmark).
    Faer,
}

/// Whether learning and queries spread the per-component work over rayon's pool.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Parallelism {
    /// Parallel when K·D² ≥ 2¹⁸, where rayon starts to pay on two cores. Default.
    Auto,
    /// Always sequential.
    Sequential,
    /// Always parallel (results are bit-identical to sequential either way).
    Parallel,
}

/// K·D² from which [`Parallelism::Auto`] goes parallel (see `docs/bench/core.md`).
pub(crate) const PARALLEL_MIN_WORK: usize = 1 << 18;

/// Which density the learning posterior p(j | z) is computed from (docs/algorithm.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PosteriorForm {
    /// The joint Gaussian of each component over all regions (the authors' later work and the
    /// public code). Default.
    Joint,
    /// The paper's eq. 3: the product of the region marginals, p(z_1|j)·…·p(z_S|j)·p(j), each
    /// region's Gaussian taken from the diagonal block of C_j; the cross-region correlations
    /// are kept (and used by updates and recall) but do not enter the posterior. Costs one
    /// O(D³) inversion per component and vector. With one region it equals `Joint`.
    RegionProduct,
}

/// What happens to the existing components right after a creation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum AfterCreate {
    /// Nothing: creating the component is how the vector is learned (the paper's IGMN). Default.
    Nothing,
    /// Every component, the new one included, is updated with z using the posterior over the
    /// enlarged mixture — what the public FIGMN implementations do.
    UpdateAll,
}

/// Which estimate ẑ the error-driven criterion compares with z.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Reconstruction {
    /// The top-down expectation Σ_j p(j|z) μ_j for every region, with the posterior of the full
    /// z (the paper's cortical regions receive exactly this from the association region). Default:
    /// on data flows it creates far fewer components than `RecallOthers` (docs/ARCHITECTURE.md).
    PosteriorMean,
    /// Each region recalled from all the others (docs/algorithm.md §2); with one region this is the
    /// posterior mean too.
    RecallOthers,
}

/// What the paper update form does to a component whose covariance it would make indefinite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PdLoss {
    /// Keep its last positive-definite covariance (the mean is still updated). Default.
    KeepPrevious,
    /// Silence it: from then on it has zero likelihood, so it takes no part in posteriors or
    /// recall and is left to the removal rule, unless a later update succeeds (possible only when
    /// every density underflows under `raw_densities`); its Mahalanobis distance still counts for
    /// the likelihood and χ² novelty criteria. This imitates the public C++ FIGMN, whose density
    /// of a matrix with negative determinant evaluates to NaN → 0.
    Silence,
}

/// How the initial spread σ_ini of a new component follows from δ and each dimension's domain.
/// The paper's text says the covariances start at "a fraction δ of the overall variance" and
/// then prints eq. 2, σ_ini = δ·(max − min); the two differ by a square root (docs/algorithm.md
/// §2, "Creation").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Spread {
    /// σ_ini = δ·(max − min): eq. 2 as printed. Default.
    Range,
    /// σ_ini² = δ·(max − min)², i.e. σ_ini = √δ·(max − min): the text's "a fraction δ of the
    /// overall variance", the overall variance taken as the squared domain width.
    Variance,
    /// σ_ini = δ·s_i, with s_i the data's standard deviation in dimension i (one per dimension,
    /// positive; e.g. from a first pass or a sample): what public IGMN code does.
    DataStd(Vec<f64>),
}
