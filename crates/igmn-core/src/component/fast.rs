//! The fast engine: precision Λ and log|C| kept, changed by rank one (docs/algorithm.md §3).

use std::cell::RefCell;

use super::{Component, Pending, UpdateEffect};
use crate::config::Kernel;
use crate::linalg;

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
                    let sui = p.s * self.pending_u[i];
                    for ((t, &x), &uj) in row.iter_mut().zip(r).zip(&self.pending_u) {
                        *t = (x - sui * uj) * p.scale;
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
            &self.pending_u,
            p.s,
            p.scale,
            e,
            &mut u[..n],
        );
        linalg::dot(e, u)
    }

    pub(super) fn update_precision(
        &mut self,
        u: &[f64],
        q: f64,
        a: f64,
        b: f64,
        kernel: Kernel,
        refresh_every: u32,
    ) -> UpdateEffect {
        let d = self.dim();
        let c = b / a;
        let den = 1.0 + c * q;
        let mut effect = UpdateEffect::default();
        if !(den > 0.0 && den.is_finite()) {
            // C + c·eeᵀ is not positive definite: only the paper form (c < 0) gets here.
            effect.pd_violation = true;
            return effect;
        }
        let s = c / den;
        let scale = 1.0 / a;
        match kernel {
            Kernel::Scalar => {
                // Deferred into the next scoring pass (see `pending`).
                self.materialize();
                self.pending_u.clear();
                self.pending_u.extend_from_slice(u);
                self.pending = Some(Pending { s, scale });
            }
            Kernel::Faer => {
                self.materialize();
                linalg::faer_kernels::rank_one_scaled(&mut self.mat, u, s, scale)
            }
        }
        // One logarithm instead of two: a ≥ ½ (ω ≤ ½), so aᴰ cannot underflow for any D a
        // covariance matrix fits in memory for.
        self.log_det += (a.powi(d as i32) * den).ln();
        self.since_refresh += 1;
        effect.changed = true;
        // Cheap drift check: a PD matrix has a positive diagonal and a finite log-determinant.
        let diag = |i: usize| match &self.pending {
            None => self.mat[i * d + i],
            Some(p) => {
                (self.mat[i * d + i] - p.s * self.pending_u[i] * self.pending_u[i]) * p.scale
            }
        };
        let suspicious =
            !self.log_det.is_finite() || (0..d).any(|i| diag(i).is_nan() || diag(i) <= 0.0);
        if suspicious || self.since_refresh >= refresh_every {
            let (drift, repaired) = self.refresh();
            effect.refreshed = Some(drift);
            effect.repaired = repaired;
        }
        effect
    }

    /// Re-derives log|C| from a Cholesky factorisation of Λ; regularises Λ if that fails.
    /// Returns (|change of log|C||, whether Λ had to be repaired).
    pub fn refresh(&mut self) -> (f64, bool) {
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
                return (drift, false);
            }
            // Rounding has pushed Λ out of the PD cone: add a growing ridge until it factors.
            let mean_diag = (0..d).map(|i| self.mat[i * d + i].abs()).sum::<f64>() / d as f64;
            let mut ridge = 1e-12 * mean_diag.max(f64::MIN_POSITIVE);
            loop {
                for i in 0..d {
                    self.mat[i * d + i] += ridge;
                }
                l.clear();
                l.extend_from_slice(&self.mat);
                if linalg::cholesky_in_place(&mut l, d) {
                    self.log_det = -linalg::chol_logdet(&l, d);
                    return (f64::INFINITY, true);
                }
                ridge *= 10.0;
            }
        })
    }
}
