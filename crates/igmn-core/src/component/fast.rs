//! The fast engine: precision Λ and log|C| kept, changed by rank one (docs/algorithm.md §3).

use std::cell::RefCell;

use super::{Component, Pending, UpdateCtx, UpdateEffect};
use crate::config::Kernel;
use crate::linalg;

/// Largest |c·q| for which the rank-one precision step is taken (2²⁰): beyond it the
/// cancellation along e would amplify Λ's rounding more than a million times.
const AMPLIFICATION_LIMIT: f64 = 1_048_576.0;

thread_local! {
    static REFRESH_SCRATCH: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

impl Component {
    /// Fast engine, for queries: fills `e = z − μ` and `u = Λe`, returns d² = eᵀΛe. A pending
    /// update is applied on the fly with the same arithmetic as [`Component::score_fast_mut`].
    #[inline]
    pub fn score_fast(&self, z: &[f64], e: &mut [f64], u: &mut [f64], kernel: Kernel) -> f64 {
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
    #[inline]
    pub fn score_fast_mut(
        &mut self,
        z: &[f64],
        e: &mut [f64],
        u: &mut [f64],
        kernel: Kernel,
    ) -> f64 {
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
        if cq.abs() > AMPLIFICATION_LIMIT {
            // Λ' = (Λ − s·uuᵀ)/a subtracts s·q² ≈ q from q along e: the rounding of Λ is
            // amplified |c|·q times there. Beyond 2²⁰ that would cost more than six of the
            // sixteen digits, so take the O(D³) road: C' = a·C + b·eeᵀ adds instead of
            // cancelling, then Λ' = C'⁻¹ and log|C'| from its Cholesky factor.
            return self.update_by_refactorising(e, a, b, ctx);
        }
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

    /// The update through the covariance: C = Λ⁻¹, C' = a·C + b·eeᵀ, Λ' = C'⁻¹ (O(D³)).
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
            // Λ itself no longer factors: repair it first, then take the ordinary road.
            self.refresh_or_reset(ctx, &mut effect);
            return effect;
        };
        for i in 0..d {
            for j in 0..d {
                cov[i * d + j] = a * cov[i * d + j] + b * (e[i] * e[j]);
            }
        }
        let mut l = cov;
        if !linalg::cholesky_in_place(&mut l, d) {
            effect.pd_violation = true;
            return effect;
        }
        let log_det = linalg::chol_logdet(&l, d);
        let mut inv = vec![0.0; d * d];
        linalg::chol_inverse(&l, d, &mut inv);
        if !inv.iter().all(|v| v.is_finite()) || !log_det.is_finite() {
            effect.pd_violation = true;
            return effect;
        }
        self.mat = inv;
        self.log_det = log_det;
        self.since_refresh = 0;
        effect.changed = true;
        effect.refreshed = Some(0.0);
        effect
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
                effect.refreshed = Some(f64::INFINITY);
                effect.repaired = true;
            }
        }
    }

    /// Re-derives log|C| from a Cholesky factorisation of Λ; regularises Λ with a growing ridge
    /// if that fails. Returns (|change of log|C||, whether Λ had to be repaired), or `None` when
    /// no ridge up to 10⁴⁸ × the mean diagonal makes Λ factor (non-finite entries).
    pub fn refresh(&mut self) -> Option<(f64, bool)> {
        self.materialize();
        let d = self.dim();
        self.since_refresh = 0;
        REFRESH_SCRATCH.with(|cell| {
            let mut l = cell.borrow_mut();
            l.clear();
            l.extend_from_slice(&self.mat);
            if linalg::cholesky_in_place(&mut l, d) {
                let fresh = -linalg::chol_logdet(&l, d);
                let drift = (fresh - self.log_det).abs();
                let drift = if drift.is_finite() {
                    drift
                } else {
                    f64::INFINITY
                };
                self.log_det = fresh;
                return Some((drift, false));
            }
            // Rounding has pushed Λ out of the PD cone: add a growing ridge until it factors.
            let mean_diag = (0..d).map(|i| self.mat[i * d + i].abs()).sum::<f64>() / d as f64;
            if !mean_diag.is_finite() || self.mat.iter().any(|v| !v.is_finite()) {
                return None;
            }
            let mut ridge = 1e-12 * mean_diag.max(f64::MIN_POSITIVE);
            for _ in 0..60 {
                for i in 0..d {
                    self.mat[i * d + i] += ridge;
                }
                l.clear();
                l.extend_from_slice(&self.mat);
                if linalg::cholesky_in_place(&mut l, d) {
                    self.log_det = -linalg::chol_logdet(&l, d);
                    return Some((f64::INFINITY, true));
                }
                ridge *= 10.0;
            }
            None
        })
    }
}
