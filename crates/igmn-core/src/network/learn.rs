//! The learning step (paper §2): score every component, decide novelty, create or update,
//! remove the spurious.

use rayon::prelude::*;

use super::novelty::is_novel;
use super::{Igmn, Learned, PRUNE, UNDERFLOW, posterior_into};
use crate::component::{Component, LN_2PI, UpdateCtx, UpdateEffect};
use crate::config::{AfterCreate, Engine, Novelty, PosteriorForm, Removal};
use crate::error::{IgmnError, Result, check_vector};
use crate::linalg;

/// Reusable per-component buffers, so the fast engine learns without allocating.
#[derive(Debug, Clone, Default)]
pub(super) struct Scratch {
    pub(super) e: Vec<f64>,
    pub(super) u: Vec<f64>,
    pub(super) q: Vec<f64>,
    /// Novelty distances Σ_r d²_r of the region-product posterior.
    pub(super) qn: Vec<f64>,
    pub(super) log_dens: Vec<f64>,
    pub(super) post: Vec<f64>,
    /// Per component and region k: Λ_kk⁻¹ u_k (error-driven novelty, several regions).
    pub(super) y: Vec<f64>,
    /// Per component and region k: log p(z without region k | j).
    pub(super) log_marg: Vec<f64>,
    pub(super) zhat: Vec<f64>,
    pub(super) tmp: Vec<f64>,
    pub(super) tmp2: Vec<f64>,
}

impl Scratch {
    pub(super) fn reserve(&mut self, k: usize, d: usize, s: usize) {
        for (v, n) in [
            (&mut self.e, k * d),
            (&mut self.u, k * d),
            (&mut self.y, k * d),
            (&mut self.q, k),
            (&mut self.qn, k),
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
    /// Learns one full data vector z (docs/algorithm.md §2): create if novel, else update every
    /// component with its posterior; then remove spurious components.
    ///
    /// Everything that can fail (a distance or posterior that is not a number) is computed
    /// before the first change, so on error the network is unchanged.
    pub fn learn(&mut self, z: &[f64]) -> Result<Learned> {
        self.learn_cut(z, UNDERFLOW)
    }

    /// [`Igmn::learn`], except that a component whose likelihood of z is below 2⁻⁵³ of the
    /// largest gets a posterior of exactly 0 — it is aged but not updated, and its exponential
    /// is not computed. Its learning rate ω = p/sp would have been below 2⁻⁵³ (p/sp =
    /// e^(log-ratio)/Σ sp·e^(log-ratio) and the densest component's sp is at least 1), so the
    /// network differs from [`Igmn::learn`]'s by rounding (not bit for bit: the means and
    /// counts of those components keep their last bits). At small D, where a component's
    /// score costs less than its exponential and its update, this is most of the work of a
    /// wide map's far components; `igmn map` learns its maps this way. (The log-space
    /// posterior only: with `raw_densities`, as [`Igmn::learn`].)
    pub fn learn_pruned(&mut self, z: &[f64]) -> Result<Learned> {
        self.learn_cut(z, PRUNE)
    }

    fn learn_cut(&mut self, z: &[f64], cut: f64) -> Result<Learned> {
        let d = self.dim();
        check_vector(z, d)?;
        let k = self.comps.len();
        let s = self.cfg.regions().len();
        let raw = self.cfg.raw();
        let (after_create, raw_densities) = (raw.after_create, raw.raw_densities);
        let per_region = matches!(raw.novelty, Novelty::ErrorDriven { .. })
            && s > 1
            && raw.reconstruction == crate::config::Reconstruction::RecallOthers;
        self.scratch.reserve(k + 1, d, s);
        let mut novelty = f64::INFINITY;
        let mut any_finite = false;
        if k > 0 {
            self.score_all(z, per_region)?;
            if self.cfg.raw().posterior == PosteriorForm::RegionProduct && s > 1 {
                self.region_product_scores(z)?;
            }
            any_finite = self.scratch.log_dens[..k].iter().any(|v| v.is_finite());
            if any_finite {
                let sc = &mut self.scratch;
                let ok = posterior_into(
                    &sc.log_dens[..k],
                    self.comps.iter().map(|c| c.sp),
                    &mut sc.post[..k],
                    raw_densities,
                    cut,
                );
                check_posterior(ok)?;
                novelty = self.novelty_statistic(z, per_region)?;
            }
        }
        let novel = !any_finite || is_novel(self.cfg.raw().novelty, novelty, self.cfg.threshold());
        // The posterior of the step, over the components plus the one created for z (it sits
        // at z: e = 0, u = 0, d² = 0): the update's weights under `UpdateAll`, and in every case
        // where the most likely component is read.
        let update = !novel || after_create == AfterCreate::UpdateAll;
        let n_post = if novel { k + 1 } else { k };
        if novel {
            let sc = &mut self.scratch;
            sc.e[k * d..(k + 1) * d].iter_mut().for_each(|v| *v = 0.0);
            sc.u[k * d..(k + 1) * d].iter_mut().for_each(|v| *v = 0.0);
            sc.q[k] = 0.0;
            sc.log_dens[k] = -0.5 * (d as f64 * LN_2PI + self.cfg.log_det_ini());
            let out = if update { &mut sc.post } else { &mut sc.tmp };
            let ok = posterior_into(
                &sc.log_dens[..k + 1],
                self.comps.iter().map(|c| c.sp).chain(std::iter::once(1.0)),
                &mut out[..k + 1],
                raw_densities,
                cut,
            );
            check_posterior(ok)?;
        }
        let post = if novel && !update {
            &self.scratch.tmp[..n_post]
        } else {
            &self.scratch.post[..n_post]
        };
        let (best, best_p) = argmax(post);
        let best_id = if best == k {
            self.next_id
        } else {
            self.comps[best].id
        };

        // From here on the network changes, and nothing fails.
        let created = novel.then(|| self.push_new(z));
        let pd_violations = if update { self.update_all() } else { 0 };
        let removed = self.remove_spurious();
        self.stats.learned += 1;
        self.touch();
        Ok(Learned {
            created,
            removed,
            pd_violations,
            novelty,
            most_likely: (best_id, best_p),
        })
    }

    fn push_new(&mut self, z: &[f64]) -> u64 {
        let id = self.next_id;
        self.next_id += 1;
        let mut c = Component::create(
            id,
            z,
            self.cfg.sigma_ini(),
            self.cfg.log_det_ini(),
            self.engine(),
        );
        c.born = self.stats.learned;
        self.comps.push(c);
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
                // No stale reconstruction offsets from an earlier vector either: a silenced
                // component contributes nothing (its weight is 0 unless every weight is).
                y.iter_mut().for_each(|v| *v = 0.0);
                return !qq.is_nan();
            }
            *ld = -0.5 * (d as f64 * LN_2PI + log_det + qq);
            if per_region && engine == Engine::Fast {
                // Recall of region r from the others reuses u = Λe: with y = Λ_rr⁻¹ u_r,
                // ẑ_r = z_r − y and d²(others) = d² − u_r·y (docs/algorithm.md §2).
                for (r, lm_r) in lm.iter_mut().enumerate().take(s) {
                    let span = cfg.span_of(r);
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
            // The same zip as the parallel branch: no index arithmetic or bounds check per
            // component (at D = 2 they were a fifth of a map's learning).
            let mut ok = true;
            for (((((c, e), u), q), ld), (y, lm)) in self
                .comps
                .iter_mut()
                .zip(sc.e[..k * d].chunks_exact_mut(d))
                .zip(sc.u[..k * d].chunks_exact_mut(d))
                .zip(sc.q[..k].iter_mut())
                .zip(sc.log_dens[..k].iter_mut())
                .zip(
                    sc.y[..k * d]
                        .chunks_exact_mut(d)
                        .zip(sc.log_marg[..k * s].chunks_exact_mut(s)),
                )
            {
                ok &= score_one(c, e, u, q, ld, y, lm);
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

    /// Replaces log p(z|j) by the paper's product of region marginals (eq. 3) and fills the
    /// novelty distances `qn` with Σ_r d²_r ([`crate::PosteriorForm::RegionProduct`]). The
    /// joint e, u and d² that the update needs stay as they are.
    fn region_product_scores(&mut self, z: &[f64]) -> Result<()> {
        let k = self.comps.len();
        let engine = self.engine();
        let spans: Vec<_> = (0..self.cfg.regions().len())
            .map(|r| self.cfg.span_of(r))
            .collect();
        let par = self.parallel(k);
        let one = |c: &Component| -> Option<(f64, f64)> {
            let (ld, q) = c.region_product(engine, z, &spans)?;
            Some((if c.silenced { f64::NEG_INFINITY } else { ld }, q))
        };
        let scores: Option<Vec<(f64, f64)>> = if par {
            self.comps.par_iter().map(one).collect()
        } else {
            self.comps.iter().map(one).collect()
        };
        let scores = scores.ok_or_else(|| {
            IgmnError::Numerical("a region block of a component is not positive definite".into())
        })?;
        let sc = &mut self.scratch;
        for (j, (ld, q)) in scores.into_iter().enumerate() {
            if ld.is_nan() || q.is_nan() {
                return Err(IgmnError::Numerical(
                    "a component's region density is not a number for this input".into(),
                ));
            }
            sc.log_dens[j] = ld;
            sc.qn[j] = q;
        }
        Ok(())
    }

    /// Updates every component with the posteriors in scratch; returns the PD violations.
    fn update_all(&mut self) -> usize {
        let d = self.dim();
        let k = self.comps.len();
        let raw = self.cfg.raw();
        let ctx = UpdateCtx {
            form: raw.update_form,
            engine: raw.engine,
            kernel: raw.kernel,
            refresh_every: raw.refresh_every,
            pd_loss: raw.pd_loss,
            sigma_ini: self.cfg.sigma_ini(),
            log_det_ini: self.cfg.log_det_ini(),
            floor: self.cfg.variance_floor(),
            recency: raw.recency,
        };
        let par = self.parallel(k);
        let sc = &mut self.scratch;
        let one = |c: &mut Component, e: &[f64], u: &[f64], q: f64, w: f64| -> Tally {
            Tally::from(c.update(e, u, q, w, &ctx))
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
            for ((((c, e), u), &q), &w) in self
                .comps
                .iter_mut()
                .zip(sc.e[..k * d].chunks_exact(d))
                .zip(sc.u[..k * d].chunks_exact(d))
                .zip(&sc.q[..k])
                .zip(&sc.post[..k])
            {
                t = t.merge(one(c, e, u, q, w));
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
        match self.cfg.raw().removal {
            Removal::Off => return 0,
            Removal::Absolute => self
                .comps
                .retain(|c| !((c.age as f64) > v_min && c.sp < sp_min)),
            Removal::Rate { rho } => {
                // Vectors seen since the component's creation, this one included.
                let now = self.stats.learned + 1;
                self.comps.retain(|c| {
                    let seen = now.saturating_sub(c.born) as f64;
                    !(seen > v_min && c.sp < rho * seen)
                })
            }
        }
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

/// A posterior that can weight an update (finite, non-negative, summing to one: what
/// [`posterior_into`] returns), or the error.
fn check_posterior(is_distribution: bool) -> Result<()> {
    if is_distribution {
        Ok(())
    } else {
        Err(IgmnError::Numerical(
            "the posterior of this vector is not a probability distribution".into(),
        ))
    }
}

/// Index and value of the largest entry (the first on ties).
pub(crate) fn argmax(p: &[f64]) -> (usize, f64) {
    p.iter()
        .enumerate()
        .fold((0, f64::NEG_INFINITY), |best, (j, &v)| {
            if v > best.1 { (j, v) } else { best }
        })
}

#[cfg(test)]
mod tests {
    use crate::{Igmn, IgmnConfig, Novelty, Region, Removal};

    /// Readings along two walls 4 m apart, 40 m long (a wide 2-D map, as in `igmn map`).
    fn walls(i: usize) -> [f64; 2] {
        let t = (i as f64 * 0.618_034).fract();
        [40.0 * t, if i.is_multiple_of(2) { 0.0 } else { 4.0 }]
    }

    fn network() -> Igmn {
        Igmn::new(
            IgmnConfig::classic(vec![Region::uniform("xy", 2, -1.0, 41.0)])
                .delta(0.01)
                .novelty(Novelty::ErrorDriven { eps_max: 0.01 })
                .removal(Removal::Off),
        )
        .unwrap()
    }

    #[test]
    fn pruned_learning_leaves_unlikely_components_alone_and_differs_by_rounding() {
        let (mut exact, mut pruned) = (network(), network());
        for i in 0..600 {
            exact.learn(&walls(i)).unwrap();
            pruned.learn_pruned(&walls(i)).unwrap();
        }
        // The same components, the same parameters up to rounding.
        assert_eq!(exact.len(), pruned.len());
        assert!(exact.len() > 20, "{} components", exact.len());
        for (a, b) in exact.components().zip(pruned.components()) {
            assert_eq!(a.age(), b.age());
            for (x, y) in a.mean().iter().zip(b.mean()) {
                assert!((x - y).abs() <= 1e-12 * x.abs().max(1.0), "{x} vs {y}");
            }
            assert!((a.sp() - b.sp()).abs() <= 1e-12 * a.sp());
        }
        // A reading on the lower wall. The upper wall's components, 4 m away (about ten of
        // their σ), have likelihoods below 2⁻⁵³ of the largest but far above exp's underflow:
        // `learn` weighs them by a tiny posterior, `learn_pruned` by exactly 0 — aged, every
        // bit of the mean and count kept.
        let z = [20.0, 0.0];
        let before: Vec<(Vec<f64>, f64, u64)> = pruned
            .components()
            .map(|c| (c.mean().to_vec(), c.sp(), c.age()))
            .collect();
        let k = pruned.len();
        let (le, lp) = (exact.learn(&z).unwrap(), pruned.learn_pruned(&z).unwrap());
        assert!(le.created.is_none() && lp.created.is_none());
        let mut pruned_away = 0;
        for (j, (c, (m, sp, age))) in pruned.components().zip(&before).enumerate() {
            assert_eq!(c.age(), age + 1);
            if m[1] > 2.0 && exact.scratch.post[j] > 0.0 {
                assert_eq!(pruned.scratch.post[j], 0.0);
                assert!(c.mean() == m.as_slice() && c.sp() == *sp, "{m:?} moved");
                pruned_away += 1;
            }
        }
        assert_eq!(pruned.len(), k);
        assert!(
            pruned_away > 5,
            "{pruned_away} upper-wall components pruned"
        );
    }
}
