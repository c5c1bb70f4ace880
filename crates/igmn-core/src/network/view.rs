//! What learning and queries return: counters, outcomes, estimates, component views.

use serde::{Deserialize, Serialize};

use super::RegionRef;
use crate::component::Component;
use crate::config::{CheckedConfig, Engine};
use crate::error::Result;
use crate::gaussian::Gaussian;

/// Counters accumulated over the life of a network (persisted with it).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Vectors learned.
    pub learned: u64,
    /// Components created by novelty.
    pub created: u64,
    /// Components removed as spurious.
    pub removed: u64,
    /// Covariance updates skipped because the paper form would have made C indefinite.
    pub pd_violations: u64,
    /// Cholesky re-derivations of log|C| (fast engine).
    pub refreshes: u64,
    /// Precisions that had to be regularised back into positive definiteness (fast engine).
    pub repairs: u64,
    /// Largest change a re-derivation made to a maintained log|C| (the drift of the rank-one
    /// updates; infinite after a repair).
    pub max_log_det_drift: f64,
}

/// What one call of [`Igmn::learn`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Learned {
    /// Id of the component created for this vector, if it was novel.
    pub created: Option<u64>,
    /// Number of spurious components removed afterwards.
    pub removed: usize,
    /// Components whose covariance update was skipped to keep it positive definite (paper form).
    pub pd_violations: usize,
    /// The novelty statistic: ε (error-driven), or the smallest d² (likelihood, chi-square);
    /// infinite for the first vector.
    pub novelty: f64,
    /// The most likely component for z and its posterior p(j | z) (the "concept" of this
    /// step): over the components as scored for z, plus the one created for it if z was novel,
    /// before the update moves them; the id may belong to a component that the removal rule
    /// dropped at the end of the same step (possible only with v_min < 1).
    pub most_likely: (u64, f64),
}

/// A recall result: estimate of the target regions, its covariance, and p(j | given).
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// ẑ_B, the target regions' values concatenated in the order asked for.
    pub mean: Vec<f64>,
    /// Ĉ_B, row-major `n × n` (n = `mean.len()`).
    pub cov: Vec<f64>,
    /// Posterior of each component given the known regions (component order).
    pub posterior: Vec<f64>,
}

impl Estimate {
    /// Standard deviation of each estimated value, √diag(Ĉ_B).
    pub fn std_dev(&self) -> Vec<f64> {
        let n = self.mean.len();
        (0..n)
            .map(|i| self.cov[i * n + i].max(0.0).sqrt())
            .collect()
    }
}

/// A read-only view of one component, for drawing, describing and merging.
#[derive(Debug, Clone, Copy)]
pub struct ComponentView<'a> {
    pub(super) comp: &'a Component,
    pub(super) cfg: &'a CheckedConfig,
    pub(super) engine: Engine,
    pub(super) total_sp: f64,
}

impl ComponentView<'_> {
    /// Stable id (assigned at creation, never reused).
    pub fn id(&self) -> u64 {
        self.comp.id
    }
    /// Mean μ_j.
    pub fn mean(&self) -> &[f64] {
        &self.comp.mean
    }
    /// Covariance C_j, row-major D × D (computed from Λ_j in the fast engine).
    pub fn covariance(&self) -> Vec<f64> {
        self.comp.covariance(self.engine)
    }
    /// Precision Λ_j = C_j⁻¹, row-major D × D.
    pub fn precision(&self) -> Vec<f64> {
        self.comp.precision(self.engine)
    }
    /// log|C_j|.
    pub fn log_det(&self) -> f64 {
        self.comp.log_det
    }
    /// Accumulated posterior sp_j.
    pub fn sp(&self) -> f64 {
        self.comp.sp
    }
    /// Age v_j.
    pub fn age(&self) -> u64 {
        self.comp.age
    }
    /// `true` if the component was silenced after a loss of positive definiteness.
    pub fn is_silenced(&self) -> bool {
        self.comp.silenced
    }
    /// The component as a detached weighted Gaussian (mean, covariance, weight sp), for
    /// merging and distances across networks.
    pub fn gaussian(&self) -> Gaussian {
        Gaussian {
            mean: self.comp.mean.clone(),
            cov: self.covariance(),
            weight: self.comp.sp,
        }
    }
    /// Mean of one region, μ_j,r (e.g. μ_j,Q for the Q_max of reinforcement learning).
    pub fn region_mean<R: RegionRef>(&self, region: R) -> Result<&[f64]> {
        let span = self.cfg.span_of(region.resolve(self.cfg)?);
        Ok(&self.comp.mean[span])
    }
    /// Covariance of one region, the diagonal block C_j,rr (row-major D_r × D_r).
    pub fn region_covariance<R: RegionRef>(&self, region: R) -> Result<Vec<f64>> {
        let span = self.cfg.span_of(region.resolve(self.cfg)?);
        let d = self.comp.dim();
        let cov = self.covariance();
        let idx: Vec<usize> = span.collect();
        let mut out = vec![0.0; idx.len() * idx.len()];
        crate::linalg::gather(&cov, d, &idx, &idx, &mut out);
        Ok(out)
    }
    /// Squared Mahalanobis distance (z − μ_j)ᵀ Λ_j (z − μ_j) of a full vector.
    pub fn mahalanobis_sq(&self, z: &[f64]) -> Result<f64> {
        let d = self.comp.dim();
        crate::error::check_vector(z, d)?;
        let lam = self.precision();
        let e: Vec<f64> = z.iter().zip(&self.comp.mean).map(|(a, b)| a - b).collect();
        let mut u = vec![0.0; d];
        crate::linalg::sym_matvec(&lam, &e, &mut u);
        Ok(crate::linalg::dot(&e, &u))
    }
    /// Bhattacharyya distance to another component (of this or another network).
    pub fn bhattacharyya(&self, other: &ComponentView) -> Result<f64> {
        self.gaussian().bhattacharyya(&other.gaussian())
    }
    /// KL(self ‖ other) to another component (call both ways for the two directions).
    pub fn kl_divergence(&self, other: &ComponentView) -> Result<f64> {
        self.gaussian().kl_divergence(&other.gaussian())
    }
    /// Prior p(j) = sp_j / Σ sp.
    pub fn prior(&self) -> f64 {
        self.comp.sp / self.total_sp
    }
}
