//! One Gaussian component and the per-component numerics of both engines.
//!
//! The fast engine keeps the precision Λ = C⁻¹ and log|C| and changes them by rank one
//! (ALGORITHM.md §3); the naive engine keeps C and factorises it with faer at every use.

use std::cell::RefCell;

use faer::linalg::solvers::{DenseSolveCore, Solve};
use faer::{Mat, MatRef, Side};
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
    /// Rank-one updates since the last Cholesky re-derivation (fast engine).
    pub since_refresh: u32,
    /// Silenced after a loss of positive definiteness ([`crate::PdLoss::Silence`]).
    #[serde(default)]
    pub silenced: bool,
    /// A rank-one update of Λ not yet written (fast engine, scalar kernel): the true precision
    /// is (mat − s·u uᵀ)·scale. It is folded into the next scoring pass, so each learned vector
    /// reads and writes Λ once instead of reading it twice and writing it once.
    #[serde(skip)]
    pub pending: Option<Pending>,
    /// The vector u of the pending update (kept allocated between updates).
    #[serde(skip)]
    pub pending_u: Vec<f64>,
}

/// A deferred rank-one update `Λ ← (Λ − s·u uᵀ)·scale`, u in `Component::pending_u`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Pending {
    pub s: f64,
    pub scale: f64,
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
            && self.since_refresh == o.since_refresh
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

thread_local! {
    static REFRESH_SCRATCH: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
    static COND_SCRATCH: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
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
            since_refresh: 0,
            silenced: false,
            pending: None,
            pending_u: Vec::new(),
        }
    }

    /// The matrix with any pending update applied (borrowed when nothing is pending).
    pub fn true_mat(&self) -> std::borrow::Cow<'_, [f64]> {
        match &self.pending {
            None => std::borrow::Cow::Borrowed(&self.mat),
            Some(p) => {
                let mut m = self.mat.clone();
                linalg::rank_one_scaled(&mut m, &self.pending_u, p.s, p.scale);
                std::borrow::Cow::Owned(m)
            }
        }
    }

    /// Writes any pending update into the matrix.
    pub fn materialize(&mut self) {
        if let Some(p) = self.pending.take() {
            linalg::rank_one_scaled(&mut self.mat, &self.pending_u, p.s, p.scale);
        }
    }

    /// Dimension D.
    #[inline]
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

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

    /// Naive engine: factorises C, fills `e = z − μ` and `u = C⁻¹e`; returns (d², log|C|), or
    /// `None` if C is not numerically positive definite.
    pub fn score_naive(&self, z: &[f64], e: &mut [f64], u: &mut [f64]) -> Option<(f64, f64)> {
        let d = self.dim();
        for ((ei, zi), mi) in e.iter_mut().zip(z).zip(&self.mean) {
            *ei = zi - mi;
        }
        let llt = faer_llt(&self.mat, d)?;
        let mut rhs = Mat::from_fn(d, 1, |i, _| e[i]);
        llt.solve_in_place(rhs.as_mut());
        for (i, ui) in u.iter_mut().enumerate() {
            *ui = rhs[(i, 0)];
        }
        Some((linalg::dot(e, u), faer_logdet(&llt, d)))
    }

    /// Updates the component with data vector z given `e = z − μ` (old mean), `u` = Λe (fast) and
    /// `q` = d², and posterior `w` (ALGORITHM.md §2–3).
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        e: &[f64],
        u: &[f64],
        q: f64,
        w: f64,
        form: UpdateForm,
        engine: Engine,
        kernel: Kernel,
        refresh_every: u32,
        pd_loss: PdLoss,
    ) -> UpdateEffect {
        self.age += 1;
        self.sp += w;
        if w == 0.0 {
            // ω = 0: mean and covariance are unchanged exactly; skip the O(D²) work.
            return UpdateEffect::default();
        }
        let omega = w / self.sp;
        for (m, ei) in self.mean.iter_mut().zip(e) {
            *m += omega * ei;
        }
        let (a, b) = update_coefficients(form, omega);
        // A negligible update: with ω·(1 + d²) below 2⁻⁶⁰ every element of the covariance change
        // (|ω e eᵀ| ≤ ω·d²·C in the PSD order, and 1 − ω rounds to 1) is far below half an ulp,
        // so skipping it changes nothing but rounding. Far components of a high-dimensional
        // mixture get posteriors like 1e-200; this keeps their cost at O(D) instead of O(D²).
        if omega * (1.0 + q) < NEGLIGIBLE {
            return UpdateEffect::default();
        }
        let effect = match engine {
            Engine::Fast => self.update_precision(u, q, a, b, kernel, refresh_every),
            Engine::Naive => self.update_covariance(e, a, b),
        };
        if pd_loss == PdLoss::Silence {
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

    fn update_precision(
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

    fn update_covariance(&mut self, e: &[f64], a: f64, b: f64) -> UpdateEffect {
        let d = self.dim();
        let mut next = self.mat.clone();
        for i in 0..d {
            for j in 0..d {
                next[i * d + j] = a * self.mat[i * d + j] + b * e[i] * e[j];
            }
        }
        match faer_llt(&next, d) {
            Some(llt) => {
                self.log_det = faer_logdet(&llt, d);
                self.mat = next;
                UpdateEffect {
                    changed: true,
                    ..UpdateEffect::default()
                }
            }
            None => UpdateEffect {
                pd_violation: true,
                ..UpdateEffect::default()
            },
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

    /// The precision Λ_j (computed from C in the naive engine).
    pub fn precision(&self, engine: Engine) -> Vec<f64> {
        match engine {
            Engine::Fast => self.true_mat().into_owned(),
            Engine::Naive => linalg::spd_inverse(&self.mat, self.dim())
                .unwrap_or_else(|| vec![f64::NAN; self.mat.len()]),
        }
    }

    /// Conditional of the target indices `b` given values `a_vals` at indices `a`, with the
    /// indices `o` marginalised out (ALGORITHM.md §4). `a`, `b`, `o` partition 0..D.
    pub fn conditional(
        &self,
        engine: Engine,
        a: &[usize],
        b: &[usize],
        o: &[usize],
        a_vals: &[f64],
        want_cov: bool,
    ) -> Option<Conditional> {
        if self.silenced {
            // Zero likelihood: weight 0 in any mixture.
            return Some(Conditional {
                log_marginal: f64::NEG_INFINITY,
                mean: b.iter().map(|&i| self.mean[i]).collect(),
                cov: if want_cov {
                    vec![0.0; b.len() * b.len()]
                } else {
                    Vec::new()
                },
            });
        }
        match engine {
            Engine::Fast => self.conditional_fast(a, b, o, a_vals, want_cov),
            Engine::Naive => self.conditional_naive(a, b, a_vals, want_cov),
        }
    }

    fn conditional_fast(
        &self,
        a: &[usize],
        b: &[usize],
        o: &[usize],
        a_vals: &[f64],
        want_cov: bool,
    ) -> Option<Conditional> {
        COND_SCRATCH.with(|cell| {
            let mut buf = cell.borrow_mut();
            self.conditional_fast_in(a, b, o, a_vals, want_cov, &mut buf)
        })
    }

    /// The fast conditional with all temporaries in `buf` (only the outputs are allocated).
    fn conditional_fast_in(
        &self,
        a: &[usize],
        b: &[usize],
        o: &[usize],
        a_vals: &[f64],
        want_cov: bool,
        buf: &mut Vec<f64>,
    ) -> Option<Conditional> {
        let d = self.dim();
        let lam = self.true_mat();
        let (na, nb, no) = (a.len(), b.len(), o.len());
        let nm = na + nb;
        let need = nm * nm + no * no + no + na + nb * nb + 3 * nb;
        if buf.len() < need {
            buf.resize(need, 0.0);
        }
        let (p, rest) = buf.split_at_mut(nm * nm);
        let (loo, rest) = rest.split_at_mut(no * no);
        let (col, rest) = rest.split_at_mut(no);
        let (e_a, rest) = rest.split_at_mut(na);
        let (pbb, rest) = rest.split_at_mut(nb * nb);
        let (t, rest) = rest.split_at_mut(nb);
        let (y, rest) = rest.split_at_mut(nb);
        let scratch = &mut rest[..nb];
        // P = precision of the marginal over M = A ∪ B (A first), the Schur complement of Λ_OO.
        let m_at = |k: usize| if k < na { a[k] } else { b[k - na] };
        for r in 0..nm {
            let mr = m_at(r);
            for c in 0..nm {
                p[r * nm + c] = lam[mr * d + m_at(c)];
            }
        }
        let mut log_det_mm = self.log_det;
        if no > 0 {
            linalg::gather(&lam, d, o, o, loo);
            if !linalg::cholesky_in_place(loo, no) {
                return None;
            }
            log_det_mm += linalg::chol_logdet(loo, no);
            // P −= Λ_MO Λ_OO⁻¹ Λ_OM, one column of Λ_OM at a time.
            for cj in 0..nm {
                let mj = m_at(cj);
                for (r, &oi) in o.iter().enumerate() {
                    col[r] = lam[oi * d + mj];
                }
                linalg::chol_solve(loo, no, col);
                for ri in 0..nm {
                    let mi = m_at(ri);
                    let mut s = 0.0;
                    for (r, &oi) in o.iter().enumerate() {
                        s += lam[mi * d + oi] * col[r];
                    }
                    p[ri * nm + cj] -= s;
                }
            }
        }
        for ((e, &i), v) in e_a.iter_mut().zip(a).zip(a_vals) {
            *e = v - self.mean[i];
        }
        // Blocks of P: A is 0..na, B is na..nm.
        for r in 0..nb {
            for c in 0..nb {
                pbb[r * nb + c] = p[(na + r) * nm + na + c];
            }
            t[r] = linalg::dot(&p[(na + r) * nm..(na + r) * nm + na], e_a);
        }
        y.copy_from_slice(t);
        let mut log_det_pbb = 0.0;
        if nb > 0 {
            if !linalg::cholesky_in_place(pbb, nb) {
                return None;
            }
            log_det_pbb = linalg::chol_logdet(pbb, nb);
            linalg::chol_solve(pbb, nb, y);
        }
        let mean: Vec<f64> = b
            .iter()
            .zip(y.iter())
            .map(|(&i, yi)| self.mean[i] - yi)
            .collect();
        let log_marginal = if na > 0 {
            let mut q_a = 0.0;
            for r in 0..na {
                q_a += e_a[r] * linalg::dot(&p[r * nm..r * nm + na], e_a);
            }
            q_a -= linalg::dot(t, y);
            let log_det_aa = log_det_mm + log_det_pbb;
            -0.5 * (na as f64 * LN_2PI + log_det_aa + q_a)
        } else {
            0.0
        };
        let cov = if want_cov && nb > 0 {
            let mut out = vec![0.0; nb * nb];
            linalg::chol_inverse_with(pbb, nb, &mut out, scratch);
            out
        } else {
            Vec::new()
        };
        Some(Conditional {
            log_marginal,
            mean,
            cov,
        })
    }

    fn conditional_naive(
        &self,
        a: &[usize],
        b: &[usize],
        a_vals: &[f64],
        want_cov: bool,
    ) -> Option<Conditional> {
        let d = self.dim();
        let c = MatRef::from_column_major_slice(&self.mat, d, d);
        let (na, nb) = (a.len(), b.len());
        let caa = Mat::from_fn(na, na, |i, j| c[(a[i], a[j])]);
        let cba = Mat::from_fn(nb, na, |i, j| c[(b[i], a[j])]);
        let e_a = Mat::from_fn(na, 1, |i, _| a_vals[i] - self.mean[a[i]]);
        let (log_marginal, w, x) = if na > 0 {
            let llt = caa.llt(Side::Lower).ok()?;
            let mut w = e_a.clone();
            llt.solve_in_place(w.as_mut());
            let q: f64 = (0..na).map(|i| e_a[(i, 0)] * w[(i, 0)]).sum();
            let lm = -0.5 * (na as f64 * LN_2PI + faer_logdet(&llt, na) + q);
            // X = C_AA⁻¹ C_AB for the conditional covariance.
            let mut x = cba.transpose().to_owned();
            if want_cov {
                llt.solve_in_place(x.as_mut());
            }
            (lm, w, x)
        } else {
            (0.0, Mat::zeros(0, 1), Mat::zeros(0, nb))
        };
        let mean: Vec<f64> = (0..nb)
            .map(|i| self.mean[b[i]] + (0..na).map(|k| cba[(i, k)] * w[(k, 0)]).sum::<f64>())
            .collect();
        let cov = if want_cov {
            let mut out = vec![0.0; nb * nb];
            for i in 0..nb {
                for j in 0..nb {
                    let s: f64 = (0..na).map(|k| cba[(i, k)] * x[(k, j)]).sum();
                    out[i * nb + j] = c[(b[i], b[j])] - s;
                }
            }
            for i in 0..nb {
                for j in i + 1..nb {
                    let v = 0.5 * (out[i * nb + j] + out[j * nb + i]);
                    out[i * nb + j] = v;
                    out[j * nb + i] = v;
                }
            }
            out
        } else {
            Vec::new()
        };
        Some(Conditional {
            log_marginal,
            mean,
            cov,
        })
    }
}

/// Per-component result of a conditional query.
#[derive(Debug, Clone)]
pub(crate) struct Conditional {
    /// log p(a | j) (0 when nothing is given).
    pub log_marginal: f64,
    /// E[b | a, j].
    pub mean: Vec<f64>,
    /// Cov[b | a, j] (row-major), empty unless asked for.
    pub cov: Vec<f64>,
}

fn faer_llt(m: &[f64], n: usize) -> Option<faer::linalg::solvers::Llt<f64>> {
    if m.iter().any(|v| !v.is_finite()) {
        return None;
    }
    MatRef::from_column_major_slice(m, n, n)
        .llt(Side::Lower)
        .ok()
}

fn faer_logdet(llt: &faer::linalg::solvers::Llt<f64>, n: usize) -> f64 {
    let l = llt.L();
    2.0 * (0..n).map(|i| l[(i, i)].ln()).sum::<f64>()
}

/// Inverse via faer (used by the naive engine's inspection helpers and tests).
#[allow(dead_code)]
pub(crate) fn faer_inverse(m: &[f64], n: usize) -> Option<Vec<f64>> {
    let llt = faer_llt(m, n)?;
    let inv = llt.inverse();
    Some((0..n * n).map(|k| inv[(k / n, k % n)]).collect())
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
            f.update(
                &e,
                &u,
                q,
                w,
                UpdateForm::Exact,
                Engine::Fast,
                Kernel::Scalar,
                1000,
                PdLoss::KeepPrevious,
            );
            n.update(
                &e2,
                &u2,
                q2,
                w,
                UpdateForm::Exact,
                Engine::Naive,
                Kernel::Scalar,
                1000,
                PdLoss::KeepPrevious,
            );
        }
        let cf = f.covariance(Engine::Fast);
        for (x, y) in cf.iter().zip(&n.mat) {
            assert!((x - y).abs() < 1e-10, "{x} vs {y}");
        }
    }
}
