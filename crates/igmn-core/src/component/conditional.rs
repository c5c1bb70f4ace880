//! Per-component conditionals for recall (docs/algorithm.md §4).

use std::cell::RefCell;

use super::{Component, LN_2PI};
use crate::config::Engine;
use crate::linalg;

thread_local! {
    static COND_SCRATCH: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

impl Component {
    /// The paper's eq. 3 density: Σ_r log N(z_r; μ_r, C_rr) over the regions' index ranges,
    /// each Gaussian the diagonal block of C. Returns (log density, Σ_r d²_r), or `None` if a
    /// block is not numerically positive definite. O(D³) (one inversion in the fast engine).
    pub fn region_product(
        &self,
        engine: Engine,
        z: &[f64],
        spans: &[std::ops::Range<usize>],
    ) -> Option<(f64, f64)> {
        let d = self.dim();
        let cov = match engine {
            Engine::Fast => std::borrow::Cow::Owned(linalg::spd_inverse(&self.true_mat(), d)?),
            Engine::Naive => std::borrow::Cow::Borrowed(&self.mat[..]),
        };
        let (mut log_dens, mut q) = (0.0, 0.0);
        for span in spans {
            let dr = span.len();
            let idx: Vec<usize> = span.clone().collect();
            let mut l = vec![0.0; dr * dr];
            linalg::gather(&cov, d, &idx, &idx, &mut l);
            if !linalg::cholesky_in_place(&mut l, dr) {
                return None;
            }
            let e: Vec<f64> = span.clone().map(|i| z[i] - self.mean[i]).collect();
            let mut y = e.clone();
            linalg::chol_solve(&l, dr, &mut y);
            let qr = linalg::dot(&e, &y);
            q += qr;
            log_dens += -0.5 * (dr as f64 * LN_2PI + linalg::chol_logdet(&l, dr) + qr);
        }
        Some((log_dens, q))
    }

    /// Conditional of the target indices `b` given values `a_vals` at indices `a`, with the
    /// indices `o` marginalised out (docs/algorithm.md §4). `a`, `b`, `o` partition 0..D.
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
        // Λ's entries as `true_mat` would give them (a pending rank-one update applied with
        // the same arithmetic, entry by entry), without copying the D × D matrix.
        let (mat, pend) = (&self.mat, self.pending.map(|p| (p.sigma, p.scale)));
        let pv = &self.pending_v;
        let lam = |i: usize, j: usize| match pend {
            None => mat[i * d + j],
            Some((sigma, scale)) => (mat[i * d + j] - sigma * pv[i] * pv[j]) * scale,
        };
        let (na, nb, no) = (a.len(), b.len(), o.len());
        let nm = na + nb;
        let need = nm * nm + no * no + no + na + 2 * nb * nb + 2 * nb;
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
        let scratch = &mut rest[..nb * nb];
        // P = precision of the marginal over M = A ∪ B (A first), the Schur complement of Λ_OO.
        let m_at = |k: usize| if k < na { a[k] } else { b[k - na] };
        let gather = |row: &[f64], p_row: &mut [f64]| {
            let (pa, pb) = p_row.split_at_mut(na);
            for (x, &j) in pa.iter_mut().zip(a) {
                *x = row[j];
            }
            for (x, &j) in pb.iter_mut().zip(b) {
                *x = row[j];
            }
        };
        for r in 0..nm {
            let p_row = &mut p[r * nm..(r + 1) * nm];
            let mr = m_at(r);
            match pend {
                // Row mr of Λ, read straight (the usual case: nothing pending).
                None => gather(&mat[mr * d..(mr + 1) * d], p_row),
                Some(_) => {
                    for (c, x) in p_row.iter_mut().enumerate() {
                        *x = lam(mr, m_at(c));
                    }
                }
            }
        }
        let mut log_det_mm = self.log_det;
        if no > 0 {
            for (r, &oi) in o.iter().enumerate() {
                for (c, &oj) in o.iter().enumerate() {
                    loo[r * no + c] = lam(oi, oj);
                }
            }
            if !linalg::cholesky_in_place(loo, no) {
                return None;
            }
            log_det_mm += linalg::chol_logdet(loo, no);
            // P −= Λ_MO Λ_OO⁻¹ Λ_OM, one column of Λ_OM at a time.
            for cj in 0..nm {
                let mj = m_at(cj);
                for (r, &oi) in o.iter().enumerate() {
                    col[r] = lam(oi, mj);
                }
                linalg::chol_solve(loo, no, col);
                for ri in 0..nm {
                    let mi = m_at(ri);
                    let mut s = 0.0;
                    for (r, &oi) in o.iter().enumerate() {
                        s += lam(mi, oi) * col[r];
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
