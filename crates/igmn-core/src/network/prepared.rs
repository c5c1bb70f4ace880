//! Prepared recall (docs/algorithm.md §4.2): for a fixed split into given regions A and target
//! regions B, everything that does not depend on the query is computed once per component —
//! the Cholesky factor of the marginal precision of A and its log-determinant, the conditional
//! gain Λ_BB⁻¹Λ_BA and the conditional covariance — so that a query costs
//! O(K·(|A|²/2 + |A|·|B|)) instead of O(K·D³).

use rayon::prelude::*;

use super::{Estimate, Igmn, RegionRef, posterior_from_log};
use crate::component::LN_2PI;
use crate::error::{IgmnError, Result, check_vector};
use crate::linalg;

/// A recall prepared for one network state and one (given, target) split; see
/// [`Igmn::prepare_recall`]. Any change to the network (learning, editing) makes it refuse
/// with [`IgmnError::StalePlan`]: prepare it again.
#[derive(Debug, Clone)]
pub struct RecallPlan {
    generation: u64,
    /// Indices of the given values (A) and of the targets (B) in a full vector.
    a: Vec<usize>,
    b: Vec<usize>,
    k: usize,
    /// Per component, flattened: μ_A (na), μ_B (nb), Uᵀ with S = UᵀU the marginal precision
    /// of A (na × na, upper, row-major), the gain G = Λ_BB⁻¹Λ_BA of the marginal over A ∪ B
    /// (nb × na), the conditional covariance (nb × nb), and log p(j) − ½(na·ln 2π + log|C_AA|)
    /// (−∞ for a silenced component).
    mu_a: Vec<f64>,
    mu_b: Vec<f64>,
    u: Vec<f64>,
    gain: Vec<f64>,
    cond_cov: Vec<f64>,
    log_const: Vec<f64>,
}

impl Igmn {
    /// Prepares the recall of `target` from `given` (regions in neither are marginalised out)
    /// for the network as it is now: O(K·D³) once, then each [`RecallPlan::recall`] costs
    /// O(K·(|A|²/2 + |A|·|B|)). Gives the same estimates as [`Igmn::recall`] up to rounding.
    pub fn prepare_recall<R: RegionRef, T: RegionRef>(
        &self,
        given: &[R],
        target: &[T],
    ) -> Result<RecallPlan> {
        let (a, b, o) = self.partition(given, target, true)?;
        if self.comps.is_empty() {
            return Err(IgmnError::EmptyModel);
        }
        let (na, nb, no) = (a.len(), b.len(), o.len());
        let d = self.dim();
        let k = self.comps.len();
        let engine = self.engine();
        let log_total = self.total_sp().ln();
        let one = |j: usize| -> Option<PlanPart> {
            let c = &self.comps[j];
            let lam = c.precision(engine);
            if lam.iter().any(|v| !v.is_finite()) {
                return None;
            }
            let nm = na + nb;
            let at = |i: usize| if i < na { a[i] } else { b[i - na] };
            // P: precision of the marginal over M = A ∪ B (A first), Λ_MM − Λ_MO Λ_OO⁻¹ Λ_OM.
            let mut p = vec![0.0; nm * nm];
            for r in 0..nm {
                for s in 0..nm {
                    p[r * nm + s] = lam[at(r) * d + at(s)];
                }
            }
            let mut log_det_mm = c.log_det;
            if no > 0 {
                let mut loo = vec![0.0; no * no];
                linalg::gather(&lam, d, &o, &o, &mut loo);
                if !linalg::cholesky_in_place(&mut loo, no) {
                    return None;
                }
                log_det_mm += linalg::chol_logdet(&loo, no);
                let mut col = vec![0.0; no];
                for s in 0..nm {
                    for (r, &oi) in o.iter().enumerate() {
                        col[r] = lam[oi * d + at(s)];
                    }
                    linalg::chol_solve(&loo, no, &mut col);
                    for r in 0..nm {
                        let row = &lam[at(r) * d..at(r) * d + d];
                        let sub: f64 = o.iter().zip(&col).map(|(&oi, x)| row[oi] * x).sum();
                        p[r * nm + s] -= sub;
                    }
                }
            }
            // P_BB = L Lᵀ; G = P_BB⁻¹ P_BA; conditional covariance P_BB⁻¹.
            let mut lbb = vec![0.0; nb * nb];
            for r in 0..nb {
                for s in 0..nb {
                    lbb[r * nb + s] = p[(na + r) * nm + na + s];
                }
            }
            if !linalg::cholesky_in_place(&mut lbb, nb) {
                return None;
            }
            let log_det_bb = linalg::chol_logdet(&lbb, nb);
            let mut gain = vec![0.0; nb * na];
            let mut col = vec![0.0; nb];
            for s in 0..na {
                for (r, x) in col.iter_mut().enumerate() {
                    *x = p[(na + r) * nm + s];
                }
                linalg::chol_solve(&lbb, nb, &mut col);
                for r in 0..nb {
                    gain[r * na + s] = col[r];
                }
            }
            let mut cond_cov = vec![0.0; nb * nb];
            linalg::chol_inverse(&lbb, nb, &mut cond_cov);
            // S = P_AA − P_AB G (the Schur complement: precision of the marginal of A).
            let mut smat = vec![0.0; na * na];
            for r in 0..na {
                for s in 0..na {
                    let pg: f64 = (0..nb).map(|t| p[r * nm + na + t] * gain[t * na + s]).sum();
                    smat[r * na + s] = p[r * nm + s] - pg;
                }
            }
            crate::gaussian::symmetrise(&mut smat, na);
            if !linalg::cholesky_in_place(&mut smat, na) {
                return None;
            }
            // Store Uᵀ = Lᵀ (upper, row-major), so q = |Lᵀ e|² reads rows.
            let mut u = vec![0.0; na * na];
            for r in 0..na {
                for s in r..na {
                    u[r * na + s] = smat[s * na + r];
                }
            }
            // log|C_AA| = log|C_MM| + log|P_BB| (C_AA⁻¹ is the Schur complement of P_BB in P).
            let log_det_aa = log_det_mm + log_det_bb;
            let log_const = if c.silenced {
                f64::NEG_INFINITY
            } else {
                c.sp.ln() - log_total - 0.5 * (na as f64 * LN_2PI + log_det_aa)
            };
            if log_const.is_nan() {
                return None;
            }
            Some(PlanPart {
                mu_a: a.iter().map(|&i| c.mean[i]).collect(),
                mu_b: b.iter().map(|&i| c.mean[i]).collect(),
                u,
                gain,
                cond_cov,
                log_const,
            })
        };
        let parts: Option<Vec<PlanPart>> = if self.parallel(k) {
            (0..k).into_par_iter().map(one).collect()
        } else {
            (0..k).map(one).collect()
        };
        let parts = parts.ok_or_else(|| {
            IgmnError::Numerical("a component's marginal is not positive definite".into())
        })?;
        let mut plan = RecallPlan {
            generation: self.generation,
            a,
            b,
            k,
            mu_a: Vec::with_capacity(k * na),
            mu_b: Vec::with_capacity(k * nb),
            u: Vec::with_capacity(k * na * na),
            gain: Vec::with_capacity(k * nb * na),
            cond_cov: Vec::with_capacity(k * nb * nb),
            log_const: Vec::with_capacity(k),
        };
        for p in parts {
            plan.mu_a.extend(p.mu_a);
            plan.mu_b.extend(p.mu_b);
            plan.u.extend(p.u);
            plan.gain.extend(p.gain);
            plan.cond_cov.extend(p.cond_cov);
            plan.log_const.push(p.log_const);
        }
        Ok(plan)
    }
}

struct PlanPart {
    mu_a: Vec<f64>,
    mu_b: Vec<f64>,
    u: Vec<f64>,
    gain: Vec<f64>,
    cond_cov: Vec<f64>,
    log_const: f64,
}

/// Per-query results before mixing: log weights and conditional means.
struct Parts {
    log_w: Vec<f64>,
    means: Vec<f64>,
}

impl RecallPlan {
    /// Number of given values a query takes (|A|).
    pub fn given_len(&self) -> usize {
        self.a.len()
    }
    /// Number of values a query estimates (|B|).
    pub fn target_len(&self) -> usize {
        self.b.len()
    }
    /// Bytes the plan holds (K·(|A|² + |A|·|B| + |B|² + |A| + |B| + 1) doubles).
    pub fn size_bytes(&self) -> usize {
        8 * (self.mu_a.len()
            + self.mu_b.len()
            + self.u.len()
            + self.gain.len()
            + self.cond_cov.len()
            + self.log_const.len())
    }

    fn check(&self, net: &Igmn, values: &[f64]) -> Result<()> {
        if net.generation != self.generation {
            return Err(IgmnError::StalePlan);
        }
        check_vector(values, self.a.len())
    }

    fn parts(&self, values: &[f64], want_means: bool) -> Result<Parts> {
        let (na, nb, k) = (self.a.len(), self.b.len(), self.k);
        let mut log_w = vec![f64::NEG_INFINITY; k];
        let mut means = if want_means {
            vec![0.0; k * nb]
        } else {
            Vec::new()
        };
        let mut e = vec![0.0; na];
        for j in 0..k {
            if self.log_const[j] == f64::NEG_INFINITY {
                if want_means {
                    means[j * nb..(j + 1) * nb].copy_from_slice(&self.mu_b[j * nb..(j + 1) * nb]);
                }
                continue;
            }
            for ((x, v), m) in e
                .iter_mut()
                .zip(values)
                .zip(&self.mu_a[j * na..(j + 1) * na])
            {
                *x = v - m;
            }
            let u = &self.u[j * na * na..(j + 1) * na * na];
            let mut q = 0.0;
            for r in 0..na {
                let t = linalg::dot(&u[r * na + r..(r + 1) * na], &e[r..]);
                q += t * t;
            }
            log_w[j] = self.log_const[j] - 0.5 * q;
            if want_means {
                let g = &self.gain[j * nb * na..(j + 1) * nb * na];
                for r in 0..nb {
                    means[j * nb + r] =
                        self.mu_b[j * nb + r] - linalg::dot(&g[r * na..(r + 1) * na], &e);
                }
            }
        }
        if log_w.iter().any(|v| v.is_nan()) {
            return Err(IgmnError::Numerical(
                "marginal likelihood is not a number".into(),
            ));
        }
        Ok(Parts { log_w, means })
    }

    /// Recalls the targets from the given values (concatenated in the order of the plan's
    /// given regions): the same [`Estimate`] as [`Igmn::recall`], up to rounding.
    pub fn recall(&self, net: &Igmn, values: &[f64]) -> Result<Estimate> {
        self.estimate(net, values, true)
    }

    /// [`RecallPlan::recall`] without the covariance.
    pub fn recall_mean(&self, net: &Igmn, values: &[f64]) -> Result<Vec<f64>> {
        Ok(self.estimate(net, values, false)?.mean)
    }

    /// Posterior p(j | given values) of every component.
    pub fn posterior(&self, net: &Igmn, values: &[f64]) -> Result<Vec<f64>> {
        self.check(net, values)?;
        let parts = self.parts(values, false)?;
        let mut post = vec![0.0; self.k];
        posterior_from_log(&parts.log_w, &mut post);
        Ok(post)
    }

    /// Log-likelihood of the given values under the marginal mixture.
    pub fn log_likelihood(&self, net: &Igmn, values: &[f64]) -> Result<f64> {
        self.check(net, values)?;
        Ok(super::log_sum_exp(&self.parts(values, false)?.log_w))
    }

    /// Recalls every row of `rows` (row-major, |A| values each), in parallel over rows;
    /// each row's estimate is computed exactly as by [`RecallPlan::recall`].
    pub fn recall_many(&self, net: &Igmn, rows: &[f64]) -> Result<Vec<Estimate>> {
        let na = self.a.len().max(1);
        if !rows.len().is_multiple_of(na) || self.a.is_empty() && !rows.is_empty() {
            return Err(IgmnError::DimensionMismatch {
                expected: self.a.len(),
                got: rows.len() % na,
            });
        }
        rows.par_chunks(na).map(|r| self.recall(net, r)).collect()
    }

    fn estimate(&self, net: &Igmn, values: &[f64], want_cov: bool) -> Result<Estimate> {
        self.check(net, values)?;
        let nb = self.b.len();
        let parts = self.parts(values, true)?;
        let mut post = vec![0.0; self.k];
        posterior_from_log(&parts.log_w, &mut post);
        let mut mean = vec![0.0; nb];
        for (j, &p) in post.iter().enumerate() {
            for (m, x) in mean.iter_mut().zip(&parts.means[j * nb..(j + 1) * nb]) {
                *m += p * x;
            }
        }
        let mut cov = Vec::new();
        if want_cov {
            cov = vec![0.0; nb * nb];
            for (j, &p) in post.iter().enumerate() {
                if p == 0.0 {
                    continue;
                }
                let mj = &parts.means[j * nb..(j + 1) * nb];
                let cc = &self.cond_cov[j * nb * nb..(j + 1) * nb * nb];
                for r in 0..nb {
                    let dr = mj[r] - mean[r];
                    for s in 0..nb {
                        cov[r * nb + s] += p * (cc[r * nb + s] + dr * (mj[s] - mean[s]));
                    }
                }
            }
        }
        Ok(Estimate {
            mean,
            cov,
            posterior: post,
        })
    }
}
