//! The fast engine: precision Λ and log|C| kept, changed by rank one (docs/algorithm.md §3).

use std::cell::RefCell;

use super::{Component, Pending, UpdateCtx, UpdateEffect};
use crate::config::Kernel;
use crate::linalg;

/// Largest |c·q| for which the rank-one precision step is taken (2²⁰): beyond it the
/// cancellation along e would amplify Λ's rounding more than a million times.
const AMPLIFICATION_LIMIT: f64 = 1_048_576.0;

/// Condition estimate beyond which an update re-factorises instead of stepping by rank one
/// (10¹²: rank-one rounding then still moves log|C| by far less than the loader's 10⁻⁶).
pub(crate) const KAPPA_REFACTOR: f64 = 1e12;

/// Smallest relative Cholesky pivot a stored matrix keeps (10⁻¹⁰, a scaled condition number
/// of about 10¹⁰): below it a dimension is determined by the others to within the last six
/// of the sixteen digits, and double precision cannot keep Λ and log|C| consistent.
pub(crate) const PIVOT_FLOOR: f64 = 1e-10;

thread_local! {
    static REFRESH_SCRATCH: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

impl Component {
    /// Fast engine, for queries: fills `e = z − μ` and `u = Λe`, returns d² = eᵀΛe. A pending
    /// update is applied on the fly with the same arithmetic as [`Component::score_fast_mut`].
    #[inline]
    pub fn score_fast(&self, z: &[f64], e: &mut [f64], u: &mut [f64], kernel: Kernel) -> f64 {
        if self.pending.is_none()
            && kernel == Kernel::Scalar
            && let Some(q) = linalg::score_small(z, &self.mean, &self.mat, e, u)
        {
            return q;
        }
        for ((ei, zi), mi) in e.iter_mut().zip(z).zip(&self.mean) {
            *ei = zi - mi;
        }
        match (&self.pending, kernel) {
            (Some(p), _) => {
                let n = e.len();
                u[..n].iter_mut().for_each(|x| *x = 0.0);
                let mut row = vec![0.0; n];
                for (i, (r, &ej)) in self.mat.chunks_exact(n).zip(e.iter()).enumerate() {
                    let svi = p.sigma * self.pending_v[i];
                    for ((t, &x), &vj) in row.iter_mut().zip(r).zip(&self.pending_v) {
                        *t = (x - svi * vj) * p.scale;
                    }
                    for (o, &a) in u[..n].iter_mut().zip(&row) {
                        *o += a * ej;
                    }
                }
            }
            (None, Kernel::Scalar) => linalg::sym_matvec(&self.mat, e, u),
            (None, Kernel::Faer) => linalg::faer_kernels::sym_matvec(&self.mat, e, u),
        }
        linalg::dot(e, u)
    }

    /// Fast engine, while learning: like [`Component::score_fast`], but writes a pending update
    /// into Λ in the same pass over it (one read and one write of Λ per learned vector).
    #[inline(always)]
    pub fn score_fast_mut(
        &mut self,
        z: &[f64],
        e: &mut [f64],
        u: &mut [f64],
        kernel: Kernel,
    ) -> f64 {
        if kernel == Kernel::Scalar
            && let Some(p) = self.pending
            && let Some(q) = linalg::score_small_pending(
                z,
                &self.mean,
                &mut self.mat,
                (p.sigma, p.scale, &self.pending_v),
                e,
                u,
            )
        {
            self.pending = None;
            return q;
        }
        let Some(p) = self.pending.take() else {
            return self.score_fast(z, e, u, kernel);
        };
        for ((ei, zi), mi) in e.iter_mut().zip(z).zip(&self.mean) {
            *ei = zi - mi;
        }
        let n = e.len();
        linalg::rank_one_scaled_matvec(
            &mut self.mat,
            &self.pending_v,
            p.sigma,
            p.scale,
            e,
            &mut u[..n],
        );
        linalg::dot(e, u)
    }

    /// The rank-one step of the precision and of log|C| (Sherman–Morrison and the matrix
    /// determinant lemma, docs/algorithm.md §3) for `C' = a·C + b·e eᵀ`.
    pub(super) fn update_precision(
        &mut self,
        e: &[f64],
        u: &[f64],
        q: f64,
        a: f64,
        b: f64,
        ctx: &UpdateCtx,
    ) -> UpdateEffect {
        let d = self.dim();
        let c = b / a;
        let cq = c * q;
        let den = 1.0 + cq;
        let mut effect = UpdateEffect::default();
        if !(den > 0.0 && den.is_finite()) {
            // C + c·eeᵀ is not positive definite: only the paper form (c < 0) gets here.
            effect.pd_violation = true;
            return effect;
        }
        // The variance along e changes by the factor den, so the condition number by at most
        // max(den, 1/den).
        let grown = self.cond * den.max(1.0 / den);
        if cq.abs() > AMPLIFICATION_LIMIT || grown.is_nan() || grown > KAPPA_REFACTOR {
            // Either Λ' = (Λ − s·uuᵀ)/a would subtract s·q² ≈ q from q along e (the rounding
            // of Λ amplified |c|·q times there), or Λ may have become too ill-conditioned for
            // rank-one steps to keep log|C| and Λ consistent: take the O(D³) road.
            return self.update_by_refactorising(e, a, b, ctx);
        }
        self.cond = grown;
        let s = c / den;
        let scale = 1.0 / a;
        // v = √|s|·u and σ = sign(s): σ·v vᵀ = s·uuᵀ with an exactly symmetric product.
        let sigma = if s < 0.0 { -1.0 } else { 1.0 };
        let root = s.abs().sqrt();
        self.materialize();
        self.pending_v.clear();
        self.pending_v.extend(u.iter().map(|x| root * x));
        match ctx.kernel {
            // Deferred into the next scoring pass (see `pending`).
            Kernel::Scalar => self.pending = Some(Pending { sigma, scale }),
            Kernel::Faer => {
                linalg::faer_kernels::rank_one_scaled(&mut self.mat, &self.pending_v, sigma, scale)
            }
        }
        // log|C'| = D·ln a + log|C| + ln(1 + c·q). One logarithm when aᴰ·den is a normal
        // double (always for D < 1000, since a ≥ ½); two, in log space, when it is not.
        let prod = a.powi(d as i32) * den;
        self.log_det += if prod.is_normal() {
            prod.ln()
        } else {
            d as f64 * a.ln() + den.ln()
        };
        self.since_refresh += 1;
        effect.changed = true;
        // Cheap drift check: a PD matrix has a positive diagonal and a finite log-determinant.
        let diag = |i: usize| match &self.pending {
            None => self.mat[i * d + i],
            Some(p) => {
                (self.mat[i * d + i] - (p.sigma * self.pending_v[i]) * self.pending_v[i]) * p.scale
            }
        };
        let suspicious =
            !self.log_det.is_finite() || (0..d).any(|i| diag(i).is_nan() || diag(i) <= 0.0);
        if suspicious || self.since_refresh >= ctx.refresh_every {
            self.refresh_or_reset(ctx, &mut effect);
        }
        effect
    }

    /// The update through the covariance: C = Λ⁻¹, C' = a·C + b·eeᵀ (kept within the condition
    /// floor), Λ' = C'⁻¹, log|C'| from Λ' (O(D³)).
    fn update_by_refactorising(
        &mut self,
        e: &[f64],
        a: f64,
        b: f64,
        ctx: &UpdateCtx,
    ) -> UpdateEffect {
        self.materialize();
        let d = self.dim();
        let mut effect = UpdateEffect::default();
        let Some(mut cov) = linalg::spd_inverse(&self.mat, d) else {
            // Λ itself no longer factors: repair it, and skip this update's covariance part.
            self.refresh_or_reset(ctx, &mut effect);
            return effect;
        };
        for i in 0..d {
            for j in 0..d {
                cov[i * d + j] = a * cov[i * d + j] + b * (e[i] * e[j]);
            }
        }
        self.set_covariance(cov, ctx, &mut effect);
        effect
    }

    /// Λ ← C⁻¹ for a new covariance C (kept within the condition floor), log|C| from a fresh
    /// factorisation of Λ (O(D³)); on failure Λ is kept (or repaired) and a loss is reported.
    pub(super) fn set_covariance(
        &mut self,
        mut cov: Vec<f64>,
        ctx: &UpdateCtx,
        effect: &mut UpdateEffect,
    ) {
        let d = self.dim();
        // C' is positive definite in exact arithmetic (den > 0 was checked); rounding can
        // still leave it beyond what a double represents: floor its conditioning.
        let mut l = Vec::new();
        let Some(floored) = floor_and_factor(&mut cov, d, &mut l) else {
            effect.pd_violation = true;
            return;
        };
        let mut inv = vec![0.0; d * d];
        linalg::chol_inverse(&l, d, &mut inv);
        if !inv.iter().all(|v| v.is_finite()) {
            effect.pd_violation = true;
            return;
        }
        if self.set_precision(inv, ctx, effect) {
            effect.repaired |= floored;
        }
    }

    /// Λ ← a new precision, log|C| and the condition estimate from its factorisation (O(D³));
    /// on failure Λ is kept (or repaired) and a loss is reported, as in
    /// [`Component::set_covariance`].
    /// Returns whether Λ was taken.
    pub(super) fn set_precision(
        &mut self,
        lam: Vec<f64>,
        ctx: &UpdateCtx,
        effect: &mut UpdateEffect,
    ) -> bool {
        let old = std::mem::replace(&mut self.mat, lam);
        match self.factor_precision() {
            Some(fl) => {
                effect.repaired |= fl;
                effect.changed = true;
                effect.refreshed = Some(0.0);
                true
            }
            None => {
                self.mat = old;
                self.refresh_or_reset(ctx, effect);
                effect.pd_violation = true;
                false
            }
        }
    }

    /// Factorises Λ (flooring its conditioning if needed) and sets log|C|, `cond` and the
    /// refresh counter from it, exactly as the loader recomputes them. Returns whether the floor
    /// changed Λ, or `None` if Λ does not factor even then. Allocates nothing (the factor goes
    /// into a thread-local buffer).
    fn factor_precision(&mut self) -> Option<bool> {
        let d = self.dim();
        REFRESH_SCRATCH.with(|cell| {
            let mut l = cell.borrow_mut();
            let floored = floor_and_factor(&mut self.mat, d, &mut l)?;
            self.log_det = -linalg::chol_logdet(&l, d);
            self.cond = 1.0 / min_pivot_ratio(&l, &self.mat, d);
            self.since_refresh = 0;
            Some(floored)
        })
    }

    /// [`Component::refresh`], and when even a ridge cannot make Λ factor (it holds non-finite
    /// values), the last resort: Λ back to its initial diag(1/σ_ini²), counted as a repair.
    pub(super) fn refresh_or_reset(&mut self, ctx: &UpdateCtx, effect: &mut UpdateEffect) {
        match self.refresh() {
            Some((drift, repaired)) => {
                effect.refreshed = Some(drift);
                effect.repaired |= repaired;
            }
            None => {
                let d = self.dim();
                self.mat.iter_mut().for_each(|v| *v = 0.0);
                for (i, s) in ctx.sigma_ini.iter().enumerate() {
                    self.mat[i * d + i] = 1.0 / (s * s);
                }
                self.log_det = ctx.log_det_ini;
                self.pending = None;
                self.since_refresh = 0;
                self.cond = 1.0;
                effect.refreshed = Some(f64::INFINITY);
                effect.repaired = true;
            }
        }
    }

    /// Re-derives log|C| (and the condition estimate) from a Cholesky factorisation of Λ,
    /// flooring Λ's conditioning first when rounding has pushed it out of what a double
    /// represents. Returns (|change of log|C||, whether Λ had to be changed), or `None` when Λ
    /// cannot be made to factor (non-finite entries).
    pub fn refresh(&mut self) -> Option<(f64, bool)> {
        self.materialize();
        if self.mat.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let before = self.log_det;
        let floored = self.factor_precision()?;
        let drift = (self.log_det - before).abs();
        Some((
            if floored || !drift.is_finite() {
                f64::INFINITY
            } else {
                drift
            },
            floored,
        ))
    }
}

/// Smallest relative Cholesky pivot min_i L_ii² / A_ii ∈ (0, 1]: the share of dimension i's
/// variance (or precision) not explained by the dimensions before it. Its inverse is a lower
/// estimate of A's condition number after diagonal scaling.
fn min_pivot_ratio(l: &[f64], a: &[f64], d: usize) -> f64 {
    (0..d)
        .map(|i| l[i * d + i] * l[i * d + i] / a[i * d + i])
        .fold(1.0, f64::min)
}

/// Cholesky factor of the SPD matrix `m` into `l`, after raising its diagonal by a relative
/// ridge (m_ii ← m_ii·(1 + τ), τ from [`PIVOT_FLOOR`] up by 10× a try) while the factorisation
/// fails or a relative pivot falls below [`PIVOT_FLOOR`]. A relative ridge is invariant to the
/// units of each dimension. Returns whether `m` was changed; `None` for a matrix with a
/// non-positive or non-finite diagonal, or one no ridge up to 10¹⁰ makes factor.
pub(crate) fn floor_and_factor(m: &mut [f64], d: usize, l: &mut Vec<f64>) -> Option<bool> {
    if (0..d).any(|i| !(m[i * d + i] > 0.0 && m[i * d + i].is_finite())) {
        return None;
    }
    l.clear();
    l.extend_from_slice(m);
    if linalg::cholesky_in_place(l, d) && min_pivot_ratio(l, m, d) >= PIVOT_FLOOR {
        return Some(false);
    }
    let mut tau = PIVOT_FLOOR;
    for _ in 0..20 {
        for i in 0..d {
            m[i * d + i] *= 1.0 + tau;
        }
        l.copy_from_slice(m);
        if linalg::cholesky_in_place(l, d) && min_pivot_ratio(l, m, d) >= PIVOT_FLOOR {
            return Some(true);
        }
        tau *= 10.0;
    }
    None
}
