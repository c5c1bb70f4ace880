//! One Gaussian component and the per-component numerics of both engines.
//!
//! The fast engine (`fast.rs`) keeps the precision Λ = C⁻¹ and log|C| and changes them by rank
//! one (docs/algorithm.md §3); the naive engine (`naive.rs`) keeps C and factorises it with faer
//! at every use; `conditional.rs` holds the per-component conditionals of recall (§4).

mod conditional;
pub(crate) mod fast;
mod naive;

pub(crate) use conditional::Conditional;

use serde::{Deserialize, Serialize};

use crate::config::{Engine, Kernel, PdLoss, UpdateForm};
use crate::linalg;

/// Threshold of ω·(1 + d²) under which a covariance update is skipped as negligible.
pub(crate) const NEGLIGIBLE: f64 = 8.673_617_379_884_035e-19; // 2⁻⁶⁰

/// ln(2π).
pub(crate) const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// A component: mean, matrix (Λ in the fast engine, C in the naive one), log|C|, sp and age.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct Component {
    /// Stable identity, assigned at creation and never reused.
    pub id: u64,
    /// μ_j.
    pub mean: Vec<f64>,
    /// Row-major D × D: precision Λ_j (fast) or covariance C_j (naive).
    pub mat: Vec<f64>,
    /// log|C_j|.
    pub log_det: f64,
    /// Accumulated posterior sp_j.
    pub sp: f64,
    /// Age v_j: number of updates since creation, plus one.
    pub age: u64,
    /// The network's count of learned vectors when the component was created (or the
    /// estimate for an inserted one): the rate rule measures its share of the evidence over
    /// the vectors since then, updates or not.
    pub born: u64,
    /// Rank-one updates since the last Cholesky re-derivation (fast engine).
    pub since_refresh: u32,
    /// Fast engine: an upper estimate of the scaled condition number of Λ — measured
    /// (1 / the smallest relative Cholesky pivot) at the last factorisation, times the growth
    /// max(den, 1/den) of every rank-one step since. Past [`fast::KAPPA_REFACTOR`] the next
    /// update goes through a fresh factorisation.
    pub cond: f64,
    /// Silenced after a loss of positive definiteness ([`crate::PdLoss::Silence`]).
    #[serde(default)]
    pub silenced: bool,
    /// A rank-one update of Λ not yet written (fast engine, scalar kernel): the true precision
    /// is (mat − σ·v vᵀ)·scale. It is folded into the next scoring pass, so each learned vector
    /// reads and writes Λ once instead of reading it twice and writing it once.
    #[serde(skip)]
    pub pending: Option<Pending>,
    /// The vector v = √|s|·u of the pending update (kept allocated between updates).
    #[serde(skip)]
    pub pending_v: Vec<f64>,
}

/// A deferred rank-one update `Λ ← (Λ − σ·v vᵀ)·scale` (σ = ±1), v in `Component::pending_v`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pending {
    /// +1 for a downdate of Λ (exact form), −1 for an update (paper form with b < 0).
    pub sigma: f64,
    /// 1/a.
    pub scale: f64,
}

/// The settings one component update needs, gathered once per learned vector.
#[derive(Debug, Clone, Copy)]
pub(crate) struct UpdateCtx<'a> {
    pub form: UpdateForm,
    pub engine: Engine,
    pub kernel: Kernel,
    pub refresh_every: u32,
    pub pd_loss: PdLoss,
    /// σ_ini per dimension: the covariance a component is reset to in the last-resort repair.
    pub sigma_ini: &'a [f64],
    /// log|diag(σ_ini²)|.
    pub log_det_ini: f64,
    /// The variance floor per dimension, if on.
    pub floor: Option<&'a [f64]>,
    /// The learning-rate floor as a fraction of the posterior (0: off).
    pub recency: f64,
}

impl PartialEq for Component {
    /// Equal state: the same parameters and the same true precision, whether or not part of it
    /// is still pending.
    fn eq(&self, o: &Self) -> bool {
        self.id == o.id
            && self.mean == o.mean
            && self.log_det == o.log_det
            && self.sp == o.sp
            && self.age == o.age
            && self.born == o.born
            && self.since_refresh == o.since_refresh
            && self.cond.to_bits() == o.cond.to_bits()
            && self.silenced == o.silenced
            && *self.true_mat() == *o.true_mat()
    }
}

/// What one component update did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct UpdateEffect {
    /// The covariance update would have lost positive definiteness (paper form) and was skipped.
    pub pd_violation: bool,
    /// A Cholesky re-derivation ran; the absolute change it made to log|C|.
    pub refreshed: Option<f64>,
    /// The precision had to be regularised to stay positive definite.
    pub repaired: bool,
    /// The covariance was changed (not skipped as negligible, not lost).
    pub changed: bool,
}

/// Coefficients (a, b) of `C' = a·C + b·e eᵀ` for a learning rate ω.
#[inline]
pub(crate) fn update_coefficients(form: UpdateForm, omega: f64) -> (f64, f64) {
    let a = 1.0 - omega;
    let b = match form {
        UpdateForm::Exact => omega * (1.0 - omega),
        // ω e*e*ᵀ − ΔμΔμᵀ with e* = (1−ω)e and Δμ = ωe.
        UpdateForm::Paper => omega * (1.0 - omega) * (1.0 - omega) - omega * omega,
    };
    (a, b)
}

impl Component {
    /// A new component at `z` with covariance diag(σ_ini²) (eq. 2), sp = 1, v = 1.
    pub fn create(id: u64, z: &[f64], sigma_ini: &[f64], log_det_ini: f64, engine: Engine) -> Self {
        let d = z.len();
        let mut mat = vec![0.0; d * d];
        for (i, s) in sigma_ini.iter().enumerate() {
            mat[i * d + i] = match engine {
                Engine::Fast => 1.0 / (s * s),
                Engine::Naive => s * s,
            };
        }
        Component {
            id,
            mean: z.to_vec(),
            mat,
            log_det: log_det_ini,
            sp: 1.0,
            age: 1,
            born: 0,
            since_refresh: 0,
            cond: 1.0,
            silenced: false,
            pending: None,
            pending_v: Vec::new(),
        }
    }

    /// A component from an explicit Gaussian (insertion, merging, absorbing): the covariance
    /// must be symmetric to 1e-9 relative (it is then symmetrised exactly) and positive
    /// definite; sp ≥ 1 and age ≥ 1. The fast engine stores its inverse, with log|C| and the
    /// condition estimate derived from Λ exactly as the loader derives them.
    pub fn from_gaussian(
        id: u64,
        mean: &[f64],
        cov: &[f64],
        sp: f64,
        age: u64,
        engine: Engine,
    ) -> crate::error::Result<Self> {
        use crate::error::{IgmnError, check_vector};
        let d = mean.len();
        check_vector(mean, d)?;
        check_vector(cov, d * d)?;
        if !(sp >= 1.0 && sp.is_finite()) {
            return Err(IgmnError::InvalidParameter {
                name: "sp",
                value: sp,
                reason: "a component's sp must be finite and at least 1 (a created component \
                         starts at 1, which keeps every learning rate ω at most ½)",
            });
        }
        if age == 0 {
            return Err(IgmnError::InvalidParameter {
                name: "age",
                value: 0.0,
                reason: "a component's age is at least 1",
            });
        }
        let not_pd = |why: &str| IgmnError::NotPositiveDefinite {
            what: format!("a component's covariance ({why})"),
        };
        for i in 0..d {
            for j in i + 1..d {
                let (a, b) = (cov[i * d + j], cov[j * d + i]);
                if (a - b).abs() > 1e-9 * a.abs().max(b.abs()) {
                    return Err(not_pd("not symmetric"));
                }
            }
        }
        let mut c = cov.to_vec();
        crate::gaussian::symmetrise(&mut c, d);
        let mut l = c.clone();
        if !linalg::cholesky_in_place(&mut l, d) {
            return Err(not_pd("its Cholesky factorisation fails"));
        }
        let mut comp = Component {
            id,
            mean: mean.to_vec(),
            mat: c,
            log_det: linalg::chol_logdet(&l, d),
            sp,
            age,
            born: 0,
            since_refresh: 0,
            cond: 1.0,
            silenced: false,
            pending: None,
            pending_v: Vec::new(),
        };
        if engine == Engine::Fast {
            linalg::chol_inverse(&l, d, &mut comp.mat);
            if comp.refresh().is_none() || !comp.log_det.is_finite() {
                return Err(not_pd("its inverse does not factor"));
            }
        }
        Ok(comp)
    }

    /// The matrix with any pending update applied (borrowed when nothing is pending).
    pub fn true_mat(&self) -> std::borrow::Cow<'_, [f64]> {
        match &self.pending {
            None => std::borrow::Cow::Borrowed(&self.mat),
            Some(p) => {
                let mut m = self.mat.clone();
                linalg::rank_one_scaled(&mut m, &self.pending_v, p.sigma, p.scale);
                std::borrow::Cow::Owned(m)
            }
        }
    }

    /// Writes any pending update into the matrix.
    pub fn materialize(&mut self) {
        if let Some(p) = self.pending.take() {
            linalg::rank_one_scaled(&mut self.mat, &self.pending_v, p.sigma, p.scale);
        }
    }

    /// Dimension D.
    #[inline]
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Updates the component with data vector z given `e = z − μ` (old mean), `u` = Λe (fast) and
    /// `q` = d², and posterior `w` (docs/algorithm.md §2–3).
    #[inline]
    pub fn update(
        &mut self,
        e: &[f64],
        u: &[f64],
        q: f64,
        w: f64,
        ctx: &UpdateCtx,
    ) -> UpdateEffect {
        self.age += 1;
        self.sp += w;
        if w == 0.0 {
            // ω = 0: mean and covariance are unchanged exactly; skip the O(D²) work. Inlined
            // into the caller's loop: most of a wide map's components, per reading.
            return UpdateEffect::default();
        }
        self.update_weighted(e, u, q, w, ctx)
    }

    /// The part of [`Component::update`] for a positive posterior (age and sp already counted).
    fn update_weighted(
        &mut self,
        e: &[f64],
        u: &[f64],
        q: f64,
        w: f64,
        ctx: &UpdateCtx,
    ) -> UpdateEffect {
        // The learning-rate floor (off at 0): ω ≥ recency·w.
        let omega = (w / self.sp).max(ctx.recency * w);
        for (m, ei) in self.mean.iter_mut().zip(e) {
            *m += omega * ei;
        }
        let (a, b) = update_coefficients(ctx.form, omega);
        // A negligible update: with ω·(1 + d²) below 2⁻⁶⁰ every element of the covariance change
        // (|ω e eᵀ| ≤ ω·d²·C in the PSD order, and 1 − ω rounds to 1) is far below half an ulp,
        // so skipping it changes nothing but rounding. Far components of a high-dimensional
        // mixture get posteriors like 1e-200; this keeps their cost at O(D) instead of O(D²).
        if omega * (1.0 + q) < NEGLIGIBLE {
            return UpdateEffect::default();
        }
        let mut effect = match ctx.engine {
            Engine::Fast => self.update_precision(e, u, q, a, b, ctx),
            Engine::Naive => self.update_covariance(e, a, b),
        };
        if effect.changed
            && let Some(floor) = ctx.floor
        {
            self.apply_floor(floor, ctx, &mut effect);
        }
        if ctx.pd_loss == PdLoss::Silence {
            // Silenced on a loss; a later successful update (it can only get weight when every
            // density underflows to the floor of `raw_densities`) brings it back, as a matrix
            // whose determinant turns positive again does in the C++ code.
            if effect.pd_violation {
                self.silenced = true;
            } else if effect.changed {
                self.silenced = false;
            }
        }
        effect
    }

    /// Lifts every direction of the covariance narrower than the floor to it (C ⪰ diag(floor),
    /// docs/algorithm.md §2.2): through the covariance and a fresh factorisation in the fast
    /// engine, in place in the naive one.
    fn apply_floor(&mut self, floor: &[f64], ctx: &UpdateCtx, effect: &mut UpdateEffect) {
        let d = self.dim();
        match ctx.engine {
            Engine::Naive => {
                let mut next = self.mat.clone();
                if linalg::floor_covariance(&mut next, d, floor)
                    && let Some(llt) = naive::faer_llt(&next, d)
                {
                    self.log_det = naive::faer_logdet(&llt, d);
                    self.mat = next;
                }
            }
            Engine::Fast => {
                self.materialize();
                let mut lam = self.mat.clone();
                if linalg::floor_precision(&mut lam, d, floor) {
                    self.set_precision(lam, ctx, effect);
                }
            }
        }
    }

    /// The covariance C_j (computed from Λ in the fast engine).
    pub fn covariance(&self, engine: Engine) -> Vec<f64> {
        match engine {
            Engine::Naive => self.mat.clone(),
            Engine::Fast => linalg::spd_inverse(&self.true_mat(), self.dim())
                .unwrap_or_else(|| vec![f64::NAN; self.mat.len()]),
        }
    }

    /// The precision Λ_j, borrowed in the fast engine when nothing is pending (computed from C
    /// in the naive engine).
    pub fn precision_view(&self, engine: Engine) -> std::borrow::Cow<'_, [f64]> {
        match engine {
            Engine::Fast => self.true_mat(),
            Engine::Naive => std::borrow::Cow::Owned(self.precision(engine)),
        }
    }

    /// The precision Λ_j (computed from C in the naive engine).
    pub fn precision(&self, engine: Engine) -> Vec<f64> {
        match engine {
            Engine::Fast => self.true_mat().into_owned(),
            Engine::Naive => linalg::spd_inverse(&self.mat, self.dim())
                .unwrap_or_else(|| vec![f64::NAN; self.mat.len()]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_coefficients_reproduce_the_counterexample() {
        // D = 1, C = 1, ω = ½, e² = 5 gives C' = ½ + 5·½·(1 − 3/2 + 1/4) = −0.125.
        let (a, b) = update_coefficients(UpdateForm::Paper, 0.5);
        assert!((a * 1.0 + b * 5.0 + 0.125).abs() < 1e-15);
        let (a, b) = update_coefficients(UpdateForm::Exact, 0.5);
        assert!((a * 1.0 + b * 5.0 - 1.75).abs() < 1e-15);
    }

    #[test]
    fn fast_and_naive_updates_agree() {
        let sig = [0.5, 0.2, 1.0];
        let ld: f64 = sig.iter().map(|s: &f64| 2.0 * s.ln()).sum();
        let z0 = [0.1, 0.2, 0.3];
        let mut f = Component::create(0, &z0, &sig, ld, Engine::Fast);
        let mut n = Component::create(0, &z0, &sig, ld, Engine::Naive);
        let zs = [
            [0.3, 0.1, 0.0],
            [0.0, 0.4, 0.9],
            [0.2, 0.2, 0.2],
            [1.0, -1.0, 0.5],
        ];
        let (mut e, mut u, mut e2, mut u2) = ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3]);
        for (k, z) in zs.iter().enumerate() {
            let q = f.score_fast(z, &mut e, &mut u, Kernel::Scalar);
            let (q2, ld2) = n.score_naive(z, &mut e2, &mut u2).unwrap();
            assert!((q - q2).abs() < 1e-9 * q.abs().max(1.0));
            assert!((f.log_det - ld2).abs() < 1e-9);
            let w = 0.3 + 0.1 * k as f64;
            let ctx = |engine| UpdateCtx {
                form: UpdateForm::Exact,
                engine,
                kernel: Kernel::Scalar,
                refresh_every: 1000,
                pd_loss: PdLoss::KeepPrevious,
                sigma_ini: &sig,
                log_det_ini: ld,
                floor: None,
                recency: 0.0,
            };
            f.update(&e, &u, q, w, &ctx(Engine::Fast));
            n.update(&e2, &u2, q2, w, &ctx(Engine::Naive));
        }
        let cf = f.covariance(Engine::Fast);
        for (x, y) in cf.iter().zip(&n.mat) {
            assert!((x - y).abs() < 1e-10, "{x} vs {y}");
        }
    }
}
