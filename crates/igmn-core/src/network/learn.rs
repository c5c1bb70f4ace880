//! The learning step (paper §2): score every component, decide novelty, create or update,
//! remove the spurious.

use rayon::prelude::*;

use super::{Igmn, Learned, posterior_from_log, posterior_into};
use crate::component::{Component, LN_2PI, UpdateEffect};
use crate::config::{AfterCreate, Engine, Novelty};
use crate::error::{IgmnError, Result, check_vector};
use crate::linalg;

/// Reusable per-component buffers, so the fast engine learns without allocating.
#[derive(Debug, Clone, Default)]
pub(super) struct Scratch {
    e: Vec<f64>,
    u: Vec<f64>,
    q: Vec<f64>,
    log_dens: Vec<f64>,
    post: Vec<f64>,
    /// Per component and region k: Λ_kk⁻¹ u_k (error-driven novelty, several regions).
    y: Vec<f64>,
    /// Per component and region k: log p(z without region k | j).
    log_marg: Vec<f64>,
    zhat: Vec<f64>,
    tmp: Vec<f64>,
    tmp2: Vec<f64>,
}

impl Scratch {
    pub(super) fn reserve(&mut self, k: usize, d: usize, s: usize) {
        for (v, n) in [
            (&mut self.e, k * d),
            (&mut self.u, k * d),
            (&mut self.y, k * d),
            (&mut self.q, k),
            (&mut self.log_dens, k),
            (&mut self.post, k),
            (&mut self.log_marg, k * s),
            (&mut self.zhat, d),
            (&mut self.tmp, k),
            (&mut self.tmp2, k),
        ] {
            if v.len() < n {
                v.resize(n, 0.0);
            }
        }
    }
}

impl Igmn {
    /// Learns one full data vector z (ALGORITHM.md §2): create if novel, else update every
    /// component with its posterior; then remove spurious components.
    ///
    /// On error the network is unchanged.
    pub fn learn(&mut self, z: &[f64]) -> Result<Learned> {
        let d = self.dim();
        check_vector(z, d)?;
        let k = self.comps.len();
        if k == 0 {
            let id = self.push_new(z);
            let mut pd_violations = 0;
            if self.cfg.raw().after_create == AfterCreate::UpdateAll {
                // The new component, alone, is updated with its own vector (posterior 1).
                self.scratch.reserve(1, d, self.cfg.regions().len());
                let sc = &mut self.scratch;
                sc.e[..d].iter_mut().for_each(|v| *v = 0.0);
                sc.u[..d].iter_mut().for_each(|v| *v = 0.0);
                sc.q[0] = 0.0;
                sc.post[0] = 1.0;
                pd_violations = self.update_all();
            }
            let removed = self.remove_spurious();
            self.stats.learned += 1;
            return Ok(Learned {
                created: Some(id),
                removed,
                pd_violations,
                novelty: f64::INFINITY,
            });
        }
        let s = self.cfg.regions().len();
        let error_driven = matches!(self.cfg.raw().novelty, Novelty::ErrorDriven { .. });
        let per_region = error_driven
            && s > 1
            && self.cfg.raw().reconstruction == crate::config::Reconstruction::RecallOthers;
        self.scratch.reserve(k + 1, d, s);
        self.score_all(z, per_region)?;
        let any_finite = self.scratch.log_dens[..k].iter().any(|v| v.is_finite());
        if any_finite {
            posterior_into(
                &self.scratch.log_dens[..k],
                self.comps.iter().map(|c| c.sp),
                &mut self.scratch.post[..k],
                self.cfg.raw().raw_densities,
            );
        }
        let novelty = if any_finite {
            self.novelty_statistic(z, per_region)?
        } else {
            f64::INFINITY
        };
        let novel = !any_finite
            || match self.cfg.raw().novelty {
                Novelty::ErrorDriven { .. } => novelty > self.cfg.threshold(),
                // "no component has d² below the threshold".
                Novelty::Likelihood { .. } | Novelty::ChiSquare { .. } => {
                    novelty.is_nan() || novelty >= self.cfg.threshold()
                }
            };

        let mut created = None;
        let update = if novel {
            let id = self.push_new(z);
            created = Some(id);
            match self.cfg.raw().after_create {
                AfterCreate::Nothing => false,
                AfterCreate::UpdateAll => {
                    // The new component sits at z: e = 0, u = 0, d² = 0.
                    let sc = &mut self.scratch;
                    sc.e[k * d..(k + 1) * d].iter_mut().for_each(|v| *v = 0.0);
                    sc.u[k * d..(k + 1) * d].iter_mut().for_each(|v| *v = 0.0);
                    sc.q[k] = 0.0;
                    sc.log_dens[k] = -0.5 * (d as f64 * LN_2PI + self.comps[k].log_det);
                    posterior_into(
                        &self.scratch.log_dens[..k + 1],
                        self.comps.iter().map(|c| c.sp),
                        &mut self.scratch.post[..k + 1],
                        self.cfg.raw().raw_densities,
                    );
                    true
                }
            }
        } else {
            true
        };
        let pd_violations = if update { self.update_all() } else { 0 };
        let removed = self.remove_spurious();
        self.stats.learned += 1;
        Ok(Learned {
            created,
            removed,
            pd_violations,
            novelty,
        })
    }

    fn push_new(&mut self, z: &[f64]) -> u64 {
        let id = self.next_id;
        self.next_id += 1;
        self.comps.push(Component::create(
            id,
            z,
            self.cfg.sigma_ini(),
            self.cfg.log_det_ini(),
            self.engine(),
        ));
        self.stats.created += 1;
        id
    }

    /// Fills e, u, q and log p(z|j) for every component (and the per-region terms when needed).
    fn score_all(&mut self, z: &[f64], per_region: bool) -> Result<()> {
        let d = self.dim();
        let k = self.comps.len();
        let engine = self.engine();
        let kernel = self.cfg.raw().kernel;
        let s = self.cfg.regions().len();
        let par = self.parallel(k);
        let cfg = &self.cfg;
        let sc = &mut self.scratch;
        let score_one = |c: &mut Component,
                         e: &mut [f64],
                         u: &mut [f64],
                         q: &mut f64,
                         ld: &mut f64,
                         y: &mut [f64],
                         lm: &mut [f64]|
         -> bool {
            let (qq, log_det) = match engine {
                Engine::Fast => (c.score_fast_mut(z, e, u, kernel), c.log_det),
                Engine::Naive => match c.score_naive(z, e, u) {
                    Some(v) => v,
                    None => return false,
                },
            };
            *q = qq;
            if c.silenced {
                // Zero likelihood, but its distance still counts for novelty (as in FIGMN).
                *ld = f64::NEG_INFINITY;
                lm.iter_mut().for_each(|v| *v = f64::NEG_INFINITY);
                return !qq.is_nan();
            }
            *ld = -0.5 * (d as f64 * LN_2PI + log_det + qq);
            if per_region && engine == Engine::Fast {
                // Recall of region r from the others reuses u = Λe: with y = Λ_rr⁻¹ u_r,
                // ẑ_r = z_r − y and d²(others) = d² − u_r·y (ALGORITHM.md §4 rearranged).
                for (r, lm_r) in lm.iter_mut().enumerate().take(s) {
                    let span = cfg.span(r);
                    let dr = span.len();
                    let ok = REGION_SCRATCH.with(|cell| {
                        let mut l = cell.borrow_mut();
                        l.resize(dr * dr, 0.0);
                        for (a, i) in span.clone().enumerate() {
                            for (b, j) in span.clone().enumerate() {
                                l[a * dr + b] = c.mat[i * d + j];
                            }
                        }
                        if !linalg::cholesky_in_place(&mut l, dr) {
                            return false;
                        }
                        let yr = &mut y[span.clone()];
                        yr.copy_from_slice(&u[span.clone()]);
                        linalg::chol_solve(&l, dr, yr);
                        let q_rest = qq - linalg::dot(&u[span.clone()], yr);
                        let log_det_rest = log_det + linalg::chol_logdet(&l, dr);
                        *lm_r = -0.5 * ((d - dr) as f64 * LN_2PI + log_det_rest + q_rest);
                        true
                    });
                    if !ok {
                        return false;
                    }
                }
            }
            qq.is_finite() || qq == f64::INFINITY
        };
        let ok = if par {
            self.comps
                .par_iter_mut()
                .zip(sc.e[..k * d].par_chunks_mut(d))
                .zip(sc.u[..k * d].par_chunks_mut(d))
                .zip(sc.q[..k].par_iter_mut())
                .zip(sc.log_dens[..k].par_iter_mut())
                .zip(sc.y[..k * d].par_chunks_mut(d))
                .zip(sc.log_marg[..k * s].par_chunks_mut(s))
                .map(|((((((c, e), u), q), ld), y), lm)| score_one(c, e, u, q, ld, y, lm))
                .reduce(|| true, |a, b| a && b)
        } else {
            let mut ok = true;
            for (j, c) in self.comps.iter_mut().enumerate() {
                ok &= score_one(
                    c,
                    &mut sc.e[j * d..(j + 1) * d],
                    &mut sc.u[j * d..(j + 1) * d],
                    &mut sc.q[j],
                    &mut sc.log_dens[j],
                    &mut sc.y[j * d..(j + 1) * d],
                    &mut sc.log_marg[j * s..(j + 1) * s],
                );
            }
            ok
        };
        if !ok || sc.q[..k].iter().any(|q| q.is_nan()) {
            return Err(IgmnError::Numerical(
                "a component's Mahalanobis distance is not a number for this input".into(),
            ));
        }
        Ok(())
    }

    /// ε for the error-driven criterion, or min_j d²_j for the likelihood and χ² criteria.
    fn novelty_statistic(&mut self, z: &[f64], per_region: bool) -> Result<f64> {
        let k = self.comps.len();
        let d = self.dim();
        match self.cfg.raw().novelty {
            Novelty::Likelihood { .. } | Novelty::ChiSquare { .. } => Ok(self.scratch.q[..k]
                .iter()
                .copied()
                .fold(f64::INFINITY, f64::min)),
            Novelty::ErrorDriven { .. } => {
                let range = self.cfg.range();
                if !per_region {
                    // One region: ẑ is the posterior-weighted mean Σ_j p(j|z) μ_j.
                    let zhat = &mut self.scratch.zhat[..d];
                    zhat.iter_mut().for_each(|v| *v = 0.0);
                    for (c, &p) in self.comps.iter().zip(&self.scratch.post[..k]) {
                        for (zh, m) in zhat.iter_mut().zip(&c.mean) {
                            *zh += p * m;
                        }
                    }
                    return Ok(max_scaled_error(zhat, z, range));
                }
                let log_total = self.total_sp().ln();
                let s = self.cfg.regions().len();
                let mut eps = 0.0f64;
                for r in 0..s {
                    let span = self.cfg.span(r);
                    let zhat = match self.engine() {
                        Engine::Fast => {
                            let sc = &mut self.scratch;
                            for j in 0..k {
                                sc.tmp[j] =
                                    sc.log_marg[j * s + r] + self.comps[j].sp.ln() - log_total;
                            }
                            posterior_from_log(&sc.tmp[..k], &mut sc.tmp2[..k]);
                            // ẑ_r − z_r = −Σ_j p_j y_jr.
                            let mut worst = 0.0f64;
                            for (t, i) in span.clone().enumerate() {
                                let mut dev = 0.0;
                                for j in 0..k {
                                    dev += sc.tmp2[j] * sc.y[j * d + i];
                                }
                                worst = worst.max(dev.abs() / range[span.start + t]);
                            }
                            eps = eps.max(worst);
                            continue;
                        }
                        Engine::Naive => {
                            let b: Vec<usize> = span.clone().collect();
                            let a: Vec<usize> = (0..d).filter(|i| !span.contains(i)).collect();
                            let a_vals: Vec<f64> = a.iter().map(|&i| z[i]).collect();
                            self.mixture_recall(&a, &b, &[], &a_vals, false)?.mean
                        }
                    };
                    eps = eps.max(max_scaled_error(&zhat, &z[span.clone()], &range[span]));
                }
                Ok(eps)
            }
        }
    }

    /// Updates every component with the posteriors in scratch; returns the PD violations.
    fn update_all(&mut self) -> usize {
        let d = self.dim();
        let k = self.comps.len();
        let raw = self.cfg.raw();
        let (form, engine, kernel, every, pd_loss) = (
            raw.update_form,
            raw.engine,
            raw.kernel,
            raw.refresh_every,
            raw.pd_loss,
        );
        let par = self.parallel(k);
        let sc = &mut self.scratch;
        let one = |c: &mut Component, e: &[f64], u: &[f64], q: f64, w: f64| -> Tally {
            Tally::from(c.update(e, u, q, w, form, engine, kernel, every, pd_loss))
        };
        let tally = if par {
            self.comps
                .par_iter_mut()
                .zip(sc.e[..k * d].par_chunks(d))
                .zip(sc.u[..k * d].par_chunks(d))
                .zip(sc.q[..k].par_iter())
                .zip(sc.post[..k].par_iter())
                .map(|((((c, e), u), &q), &w)| one(c, e, u, q, w))
                .reduce(Tally::default, Tally::merge)
        } else {
            let mut t = Tally::default();
            for (j, c) in self.comps.iter_mut().enumerate() {
                let r = one(
                    c,
                    &sc.e[j * d..(j + 1) * d],
                    &sc.u[j * d..(j + 1) * d],
                    sc.q[j],
                    sc.post[j],
                );
                t = t.merge(r);
            }
            t
        };
        self.stats.pd_violations += tally.pd as u64;
        self.stats.refreshes += tally.refreshes;
        self.stats.repairs += tally.repairs;
        self.stats.max_log_det_drift = self.stats.max_log_det_drift.max(tally.drift);
        tally.pd
    }

    fn remove_spurious(&mut self) -> usize {
        let (v_min, sp_min) = (self.cfg.v_min(), self.cfg.sp_min());
        let before = self.comps.len();
        self.comps
            .retain(|c| !((c.age as f64) > v_min && c.sp < sp_min));
        let removed = before - self.comps.len();
        self.stats.removed += removed as u64;
        removed
    }
}

thread_local! {
    static REGION_SCRATCH: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// Outcome counters of a batch of component updates; merged in any order with the same result.
#[derive(Debug, Clone, Copy, Default)]
struct Tally {
    pd: usize,
    refreshes: u64,
    repairs: u64,
    drift: f64,
}

impl Tally {
    fn from(e: UpdateEffect) -> Self {
        Tally {
            pd: e.pd_violation as usize,
            refreshes: e.refreshed.is_some() as u64,
            repairs: e.repaired as u64,
            drift: e.refreshed.unwrap_or(0.0),
        }
    }
    fn merge(self, o: Self) -> Self {
        Tally {
            pd: self.pd + o.pd,
            refreshes: self.refreshes + o.refreshes,
            repairs: self.repairs + o.repairs,
            drift: self.drift.max(o.drift),
        }
    }
}

fn max_scaled_error(zhat: &[f64], z: &[f64], range: &[f64]) -> f64 {
    zhat.iter()
        .zip(z)
        .zip(range)
        .map(|((a, b), r)| (a - b).abs() / r)
        .fold(0.0, f64::max)
}
