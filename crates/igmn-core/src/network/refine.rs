//! Refinement by batch EM (docs/algorithm.md §7): iterations started from the learned model,
//! over data streamed in chunks, parallel over chunks and bit-identical whatever the thread
//! count (each chunk is accumulated sequentially and the chunks are merged in order).

use rayon::prelude::*;

use super::{Igmn, log_sum_exp, posterior_from_log};
use crate::component::{Component, LN_2PI};
use crate::error::{IgmnError, Result, check_vector};

/// Rows per chunk of [`Igmn::em_accumulate`]'s parallel split: fixed, so the sums do not
/// depend on the number of threads.
pub const EM_CHUNK: usize = 1024;

/// The sufficient statistics of one E-step over some rows: per component Σw, Σw·e and
/// Σw·e eᵀ with e = z − μ_j (centred on the component's current mean, so the M-step does not
/// cancel), and the data's log-likelihood under the model.
#[derive(Debug, Clone, PartialEq)]
pub struct EmAccumulator {
    generation: u64,
    k: usize,
    d: usize,
    w: Vec<f64>,
    s1: Vec<f64>,
    s2: Vec<f64>,
    log_lik: f64,
    rows: u64,
}

impl EmAccumulator {
    fn new(generation: u64, k: usize, d: usize) -> Self {
        EmAccumulator {
            generation,
            k,
            d,
            w: vec![0.0; k],
            s1: vec![0.0; k * d],
            s2: vec![0.0; k * d * d],
            log_lik: 0.0,
            rows: 0,
        }
    }

    /// Adds the statistics of other rows (of the same network state).
    pub fn merge(&mut self, o: &EmAccumulator) -> Result<()> {
        if (o.generation, o.k, o.d) != (self.generation, self.k, self.d) {
            return Err(IgmnError::StalePlan);
        }
        for (a, b) in self.w.iter_mut().zip(&o.w) {
            *a += b;
        }
        for (a, b) in self.s1.iter_mut().zip(&o.s1) {
            *a += b;
        }
        for (a, b) in self.s2.iter_mut().zip(&o.s2) {
            *a += b;
        }
        self.log_lik += o.log_lik;
        self.rows += o.rows;
        Ok(())
    }

    /// Rows accumulated.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Mean log-likelihood of the accumulated rows under the model before the step.
    pub fn mean_log_likelihood(&self) -> f64 {
        self.log_lik / self.rows.max(1) as f64
    }
}

impl Igmn {
    /// The E-step over `rows` (row-major, D values each): the posterior of every component for
    /// every row, accumulated. Parallel over fixed chunks of [`EM_CHUNK`] rows, merged in order.
    pub fn em_accumulate(&self, rows: &[f64]) -> Result<EmAccumulator> {
        let d = self.dim();
        if !rows.len().is_multiple_of(d) {
            return Err(IgmnError::DimensionMismatch {
                expected: d,
                got: rows.len() % d,
            });
        }
        if self.comps.is_empty() {
            return Err(IgmnError::EmptyModel);
        }
        let parts: Vec<Result<EmAccumulator>> = rows
            .par_chunks(EM_CHUNK * d)
            .map(|chunk| self.em_chunk(chunk))
            .collect();
        let mut acc = EmAccumulator::new(self.generation, self.comps.len(), d);
        for p in parts {
            acc.merge(&p?)?;
        }
        Ok(acc)
    }

    fn em_chunk(&self, rows: &[f64]) -> Result<EmAccumulator> {
        let d = self.dim();
        let k = self.comps.len();
        let engine = self.engine();
        let mut acc = EmAccumulator::new(self.generation, k, d);
        let log_total = self.total_sp().ln();
        // Precisions and log-determinants, once per chunk.
        let lam: Vec<Vec<f64>> = self.comps.iter().map(|c| c.precision(engine)).collect();
        let mut lj = vec![0.0; k];
        let mut post = vec![0.0; k];
        let mut es = vec![0.0; k * d];
        let mut u = vec![0.0; d];
        for (t, z) in rows.chunks_exact(d).enumerate() {
            check_vector(z, d).map_err(|e| match e {
                IgmnError::NonFinite { index, value } => IgmnError::NonFinite {
                    index: t * d + index,
                    value,
                },
                other => other,
            })?;
            for (j, c) in self.comps.iter().enumerate() {
                let e = &mut es[j * d..(j + 1) * d];
                for ((ei, zi), mi) in e.iter_mut().zip(z).zip(&c.mean) {
                    *ei = zi - mi;
                }
                if c.silenced {
                    lj[j] = f64::NEG_INFINITY;
                    continue;
                }
                crate::linalg::sym_matvec(&lam[j], e, &mut u);
                let q = crate::linalg::dot(e, &u);
                lj[j] = -0.5 * (d as f64 * LN_2PI + c.log_det + q) + c.sp.ln() - log_total;
            }
            let ll = log_sum_exp(&lj);
            if !ll.is_finite() {
                return Err(IgmnError::Numerical(format!(
                    "row {t} of a chunk has no finite likelihood under the model"
                )));
            }
            acc.log_lik += ll;
            posterior_from_log(&lj, &mut post);
            for (j, &w) in post.iter().enumerate() {
                if w == 0.0 {
                    continue;
                }
                acc.w[j] += w;
                let e = &es[j * d..(j + 1) * d];
                let s1 = &mut acc.s1[j * d..(j + 1) * d];
                let s2 = &mut acc.s2[j * d * d..(j + 1) * d * d];
                for a in 0..d {
                    let we = w * e[a];
                    s1[a] += we;
                    for b in 0..=a {
                        s2[a * d + b] += we * e[b];
                    }
                }
            }
            acc.rows += 1;
        }
        Ok(acc)
    }

    /// The M-step: every component takes the posterior-weighted mean and covariance of the
    /// accumulated rows, and sp = Σw (its evidence in this pass); the age grows by the rows
    /// seen. A component with less than one row's worth of evidence (Σw < 1) is removed —
    /// unless that would empty the network. Covariances get a ridge of 10⁻⁶ σ_ini² so that a
    /// component fitted to nearly collinear rows stays positive definite.
    pub fn em_apply(&mut self, acc: &EmAccumulator) -> Result<()> {
        let d = self.dim();
        let k = self.comps.len();
        if acc.generation != self.generation || acc.k != k || acc.d != d {
            return Err(IgmnError::StalePlan);
        }
        if acc.rows == 0 {
            return Err(IgmnError::InvalidParameter {
                name: "rows",
                value: 0.0,
                reason: "an EM step needs at least one row",
            });
        }
        let keep_all = acc.w.iter().all(|&w| w < 1.0);
        let engine = self.engine();
        let sigma = self.cfg.sigma_ini().to_vec();
        let mut next: Vec<Component> = Vec::with_capacity(k);
        for (j, c) in self.comps.iter().enumerate() {
            let w = acc.w[j];
            if w < 1.0 && !keep_all {
                continue;
            }
            if w <= 0.0 {
                next.push(c.clone());
                continue;
            }
            let s1 = &acc.s1[j * d..(j + 1) * d];
            let s2 = &acc.s2[j * d * d..(j + 1) * d * d];
            let delta: Vec<f64> = s1.iter().map(|x| x / w).collect();
            let mean: Vec<f64> = c.mean.iter().zip(&delta).map(|(m, x)| m + x).collect();
            let mut cov = vec![0.0; d * d];
            for a in 0..d {
                for b in 0..=a {
                    let v = s2[a * d + b] / w - delta[a] * delta[b];
                    cov[a * d + b] = v;
                    cov[b * d + a] = v;
                }
                cov[a * d + a] += 1e-6 * sigma[a] * sigma[a];
            }
            let age = c.age.saturating_add(acc.rows);
            let comp = Component::from_gaussian(c.id, &mean, &cov, w.max(1.0), age, engine)
                .or_else(|_| {
                    // Degenerate (fewer effective rows than dimensions): a stronger ridge.
                    for a in 0..d {
                        cov[a * d + a] += 1e-2 * sigma[a] * sigma[a];
                    }
                    Component::from_gaussian(c.id, &mean, &cov, w.max(1.0), age, engine)
                })?;
            let mut comp = comp;
            comp.born = c.born;
            next.push(comp);
        }
        self.comps = next;
        self.touch();
        Ok(())
    }

    /// `iters` EM iterations over rows held in memory (row-major); returns the mean
    /// log-likelihood of the rows before each iteration.
    pub fn refine(&mut self, rows: &[f64], iters: usize) -> Result<Vec<f64>> {
        let mut out = Vec::with_capacity(iters);
        let mut work = self.clone();
        for _ in 0..iters {
            let acc = work.em_accumulate(rows)?;
            out.push(acc.mean_log_likelihood());
            work.em_apply(&acc)?;
        }
        *self = work;
        Ok(out)
    }
}
