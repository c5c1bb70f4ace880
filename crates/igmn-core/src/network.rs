//! The network: learning (create / update / remove), posteriors, recall, inspection.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::component::{Component, LN_2PI, UpdateEffect};
use crate::config::{AfterCreate, CheckedConfig, Engine, IgmnConfig, Novelty, Parallelism};
use crate::error::{IgmnError, Result, check_vector};
use crate::linalg;

/// Counters accumulated over the life of a network (persisted with it).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Vectors learned.
    pub learned: u64,
    /// Components created by novelty.
    pub created: u64,
    /// Components removed as spurious.
    pub removed: u64,
    /// Covariance updates skipped because the paper form would have made C indefinite.
    pub pd_violations: u64,
    /// Cholesky re-derivations of log|C| (fast engine).
    pub refreshes: u64,
    /// Precisions that had to be regularised back into positive definiteness (fast engine).
    pub repairs: u64,
    /// Largest change a re-derivation made to a maintained log|C| (the drift of the rank-one
    /// updates; infinite after a repair).
    pub max_log_det_drift: f64,
}

/// What one call of [`Igmn::learn`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Learned {
    /// Id of the component created for this vector, if it was novel.
    pub created: Option<u64>,
    /// Number of spurious components removed afterwards.
    pub removed: usize,
    /// Components whose covariance update was skipped to keep it positive definite (paper form).
    pub pd_violations: usize,
    /// The novelty statistic: ε (error-driven), or the smallest d² (likelihood, chi-square);
    /// infinite for the first vector.
    pub novelty: f64,
}

/// A recall result: estimate of the target regions, its covariance, and p(j | given).
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// ẑ_B, the target regions' values concatenated in the order asked for.
    pub mean: Vec<f64>,
    /// Ĉ_B, row-major `n × n` (n = `mean.len()`).
    pub cov: Vec<f64>,
    /// Posterior of each component given the known regions (component order).
    pub posterior: Vec<f64>,
}

impl Estimate {
    /// Standard deviation of each estimated value, √diag(Ĉ_B).
    pub fn std_dev(&self) -> Vec<f64> {
        let n = self.mean.len();
        (0..n)
            .map(|i| self.cov[i * n + i].max(0.0).sqrt())
            .collect()
    }
}

/// A region reference: its index, or its name.
pub trait RegionRef {
    /// The region's index in `config`, or a typed error.
    fn resolve(&self, config: &CheckedConfig) -> Result<usize>;
}

impl RegionRef for usize {
    fn resolve(&self, config: &CheckedConfig) -> Result<usize> {
        if *self < config.regions().len() {
            Ok(*self)
        } else {
            Err(IgmnError::RegionIndex {
                index: *self,
                count: config.regions().len(),
            })
        }
    }
}

impl RegionRef for &str {
    fn resolve(&self, config: &CheckedConfig) -> Result<usize> {
        config
            .regions()
            .iter()
            .position(|r| r.name == *self)
            .ok_or_else(|| IgmnError::UnknownRegion((*self).to_string()))
    }
}

impl RegionRef for String {
    fn resolve(&self, config: &CheckedConfig) -> Result<usize> {
        self.as_str().resolve(config)
    }
}

/// A read-only view of one component, for drawing, describing and merging.
#[derive(Debug, Clone, Copy)]
pub struct ComponentView<'a> {
    comp: &'a Component,
    engine: Engine,
    total_sp: f64,
}

impl ComponentView<'_> {
    /// Stable id (assigned at creation, never reused).
    pub fn id(&self) -> u64 {
        self.comp.id
    }
    /// Mean μ_j.
    pub fn mean(&self) -> &[f64] {
        &self.comp.mean
    }
    /// Covariance C_j, row-major D × D (computed from Λ_j in the fast engine).
    pub fn covariance(&self) -> Vec<f64> {
        self.comp.covariance(self.engine)
    }
    /// Precision Λ_j = C_j⁻¹, row-major D × D.
    pub fn precision(&self) -> Vec<f64> {
        self.comp.precision(self.engine)
    }
    /// log|C_j|.
    pub fn log_det(&self) -> f64 {
        self.comp.log_det
    }
    /// Accumulated posterior sp_j.
    pub fn sp(&self) -> f64 {
        self.comp.sp
    }
    /// Age v_j.
    pub fn age(&self) -> u64 {
        self.comp.age
    }
    /// `true` if the component was silenced after a loss of positive definiteness.
    pub fn is_silenced(&self) -> bool {
        self.comp.silenced
    }
    /// Prior p(j) = sp_j / Σ sp.
    pub fn prior(&self) -> f64 {
        self.comp.sp / self.total_sp
    }
}

/// Reusable per-component buffers, so the fast engine learns without allocating.
#[derive(Debug, Clone, Default)]
struct Scratch {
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
    fn reserve(&mut self, k: usize, d: usize, s: usize) {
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

/// An Incremental Gaussian Mixture Network.
///
/// Learning and recall interleave freely; the model is usable after one vector.
#[derive(Debug, Clone)]
pub struct Igmn {
    pub(crate) cfg: CheckedConfig,
    pub(crate) comps: Vec<Component>,
    pub(crate) next_id: u64,
    pub(crate) stats: Stats,
    scratch: Scratch,
}

impl PartialEq for Igmn {
    fn eq(&self, other: &Self) -> bool {
        self.cfg == other.cfg
            && self.comps == other.comps
            && self.next_id == other.next_id
            && self.stats == other.stats
    }
}

impl Igmn {
    /// An empty network, after validating `config`.
    pub fn new(config: IgmnConfig) -> Result<Self> {
        Ok(Self::from_checked(config.check()?))
    }

    /// An empty network from an already checked configuration.
    pub fn from_checked(cfg: CheckedConfig) -> Self {
        Igmn {
            cfg,
            comps: Vec::new(),
            next_id: 0,
            stats: Stats::default(),
            scratch: Scratch::default(),
        }
    }

    pub(crate) fn from_parts(
        cfg: CheckedConfig,
        comps: Vec<Component>,
        next_id: u64,
        stats: Stats,
    ) -> Self {
        Igmn {
            cfg,
            comps,
            next_id,
            stats,
            scratch: Scratch::default(),
        }
    }

    /// The validated configuration.
    pub fn config(&self) -> &CheckedConfig {
        &self.cfg
    }
    /// Total dimension D.
    pub fn dim(&self) -> usize {
        self.cfg.dim()
    }
    /// Number of components K.
    pub fn len(&self) -> usize {
        self.comps.len()
    }
    /// `true` before the first vector is learned.
    pub fn is_empty(&self) -> bool {
        self.comps.is_empty()
    }
    /// Life-time counters.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }
    /// Index of the region called `name`.
    pub fn region_index(&self, name: &str) -> Result<usize> {
        name.resolve(&self.cfg)
    }

    fn engine(&self) -> Engine {
        self.cfg.raw().engine
    }

    fn parallel(&self, k: usize) -> bool {
        let d = self.dim();
        match self.cfg.raw().parallelism {
            Parallelism::Auto => k * d * d >= crate::config::PARALLEL_MIN_WORK,
            Parallelism::Sequential => false,
            Parallelism::Parallel => true,
        }
    }

    fn total_sp(&self) -> f64 {
        self.comps.iter().map(|c| c.sp).sum()
    }

    /// Views of all components, in their current order.
    pub fn components(&self) -> impl ExactSizeIterator<Item = ComponentView<'_>> + '_ {
        let total_sp = self.total_sp();
        let engine = self.engine();
        self.comps.iter().map(move |comp| ComponentView {
            comp,
            engine,
            total_sp,
        })
    }

    /// View of the component with id `id`.
    pub fn component(&self, id: u64) -> Result<ComponentView<'_>> {
        let total_sp = self.total_sp();
        self.comps
            .iter()
            .find(|c| c.id == id)
            .map(|comp| ComponentView {
                comp,
                engine: self.engine(),
                total_sp,
            })
            .ok_or(IgmnError::UnknownComponent(id))
    }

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

    /// log p(j) + log p(z|j) for every component.
    fn log_joint_full(&self, z: &[f64]) -> Result<Vec<f64>> {
        let d = self.dim();
        check_vector(z, d)?;
        if self.comps.is_empty() {
            return Err(IgmnError::EmptyModel);
        }
        let log_total = self.total_sp().ln();
        let engine = self.engine();
        let kernel = self.cfg.raw().kernel;
        let one = |c: &Component| -> Option<f64> {
            if c.silenced {
                return Some(f64::NEG_INFINITY);
            }
            let (mut e, mut u) = (vec![0.0; d], vec![0.0; d]);
            let (q, log_det) = match engine {
                Engine::Fast => (c.score_fast(z, &mut e, &mut u, kernel), c.log_det),
                Engine::Naive => c.score_naive(z, &mut e, &mut u)?,
            };
            let v = -0.5 * (d as f64 * LN_2PI + log_det + q) + c.sp.ln() - log_total;
            (!v.is_nan()).then_some(v)
        };
        let out: Option<Vec<f64>> = if self.parallel(self.comps.len()) {
            self.comps.par_iter().map(one).collect()
        } else {
            self.comps.iter().map(one).collect()
        };
        out.ok_or_else(|| IgmnError::Numerical("likelihood is not a number".into()))
    }

    /// Posterior p(j | z) of every component for a full vector z (eq. 3), in component order.
    pub fn posterior(&self, z: &[f64]) -> Result<Vec<f64>> {
        let lj = self.log_joint_full(z)?;
        let mut p = vec![0.0; lj.len()];
        posterior_from_log(&lj, &mut p);
        Ok(p)
    }

    /// Log-likelihood log p(z) = log Σ_j p(j) p(z|j) of a full vector.
    pub fn log_likelihood(&self, z: &[f64]) -> Result<f64> {
        Ok(log_sum_exp(&self.log_joint_full(z)?))
    }

    /// The most likely component ("concept") for z: its id and posterior.
    pub fn most_likely(&self, z: &[f64]) -> Result<(u64, f64)> {
        let p = self.posterior(z)?;
        let (j, &pj) = p
            .iter()
            .enumerate()
            .fold((0, &f64::NEG_INFINITY), |best, cur| {
                if cur.1 > best.1 { cur } else { best }
            });
        Ok((self.comps[j].id, pj))
    }

    /// Posterior p(j | a) given only some regions: the marginal over the given regions with the
    /// prior p(j).
    pub fn posterior_given<R: RegionRef>(&self, given: &[R], values: &[f64]) -> Result<Vec<f64>> {
        let (a, _, o) = self.partition(given, &[] as &[usize], false)?;
        check_vector(values, a.len())?;
        if self.comps.is_empty() {
            return Err(IgmnError::EmptyModel);
        }
        Ok(self.mixture_recall(&a, &[], &o, values, false)?.posterior)
    }

    /// Log-likelihood of the given regions' values under the marginal mixture.
    pub fn log_likelihood_given<R: RegionRef>(&self, given: &[R], values: &[f64]) -> Result<f64> {
        let (a, _, o) = self.partition(given, &[] as &[usize], false)?;
        check_vector(values, a.len())?;
        if self.comps.is_empty() {
            return Err(IgmnError::EmptyModel);
        }
        let lj = self.log_joint_conditional(&a, &[], &o, values, false)?.0;
        Ok(log_sum_exp(&lj))
    }

    /// Recall (ALGORITHM.md §4): estimates the `target` regions from the values of the `given`
    /// regions (concatenated in the order listed). Regions in neither list are marginalised out.
    pub fn recall<R: RegionRef, T: RegionRef>(
        &self,
        given: &[R],
        values: &[f64],
        target: &[T],
    ) -> Result<Estimate> {
        let (a, b, o) = self.partition(given, target, true)?;
        check_vector(values, a.len())?;
        if self.comps.is_empty() {
            return Err(IgmnError::EmptyModel);
        }
        self.mixture_recall(&a, &b, &o, values, true)
    }

    /// Recall without the covariance: only ẑ_B (cheaper when the spread is not needed, e.g.
    /// for value estimates in reinforcement learning).
    pub fn recall_mean<R: RegionRef, T: RegionRef>(
        &self,
        given: &[R],
        values: &[f64],
        target: &[T],
    ) -> Result<Vec<f64>> {
        let (a, b, o) = self.partition(given, target, true)?;
        check_vector(values, a.len())?;
        if self.comps.is_empty() {
            return Err(IgmnError::EmptyModel);
        }
        Ok(self.mixture_recall(&a, &b, &o, values, false)?.mean)
    }

    /// Resolves region lists into index sets (given A, target B, the rest O).
    fn partition<R: RegionRef, T: RegionRef>(
        &self,
        given: &[R],
        target: &[T],
        need_target: bool,
    ) -> Result<(Vec<usize>, Vec<usize>, Vec<usize>)> {
        let mut seen = vec![false; self.cfg.regions().len()];
        let mut take = |r: usize| -> Result<Vec<usize>> {
            if std::mem::replace(&mut seen[r], true) {
                return Err(IgmnError::RegionOverlap(self.cfg.regions()[r].name.clone()));
            }
            Ok(self.cfg.span(r).collect())
        };
        let mut a = Vec::new();
        for g in given {
            a.extend(take(g.resolve(&self.cfg)?)?);
        }
        let mut b = Vec::new();
        for t in target {
            b.extend(take(t.resolve(&self.cfg)?)?);
        }
        if need_target && b.is_empty() {
            return Err(IgmnError::NoTarget);
        }
        let o = (0..self.cfg.regions().len())
            .filter(|&r| !seen[r])
            .flat_map(|r| self.cfg.span(r))
            .collect();
        Ok((a, b, o))
    }

    #[allow(clippy::type_complexity)]
    fn log_joint_conditional(
        &self,
        a: &[usize],
        b: &[usize],
        o: &[usize],
        a_vals: &[f64],
        want_cov: bool,
    ) -> Result<(Vec<f64>, Vec<crate::component::Conditional>)> {
        let engine = self.engine();
        let one = |c: &Component| c.conditional(engine, a, b, o, a_vals, want_cov);
        let conds: Option<Vec<_>> = if self.parallel(self.comps.len()) {
            self.comps.par_iter().map(one).collect()
        } else {
            self.comps.iter().map(one).collect()
        };
        let conds = conds.ok_or_else(|| {
            IgmnError::Numerical("a component's marginal is not positive definite".into())
        })?;
        let log_total = self.total_sp().ln();
        let lj: Vec<f64> = conds
            .iter()
            .zip(&self.comps)
            .map(|(cd, c)| cd.log_marginal + c.sp.ln() - log_total)
            .collect();
        if lj.iter().any(|v| v.is_nan()) {
            return Err(IgmnError::Numerical(
                "marginal likelihood is not a number".into(),
            ));
        }
        Ok((lj, conds))
    }

    fn mixture_recall(
        &self,
        a: &[usize],
        b: &[usize],
        o: &[usize],
        a_vals: &[f64],
        want_cov: bool,
    ) -> Result<Estimate> {
        let (lj, conds) = self.log_joint_conditional(a, b, o, a_vals, want_cov)?;
        let mut post = vec![0.0; lj.len()];
        posterior_from_log(&lj, &mut post);
        let nb = b.len();
        let mut mean = vec![0.0; nb];
        for (cd, &p) in conds.iter().zip(&post) {
            for (m, x) in mean.iter_mut().zip(&cd.mean) {
                *m += p * x;
            }
        }
        let mut cov = Vec::new();
        if want_cov {
            cov = vec![0.0; nb * nb];
            for (cd, &p) in conds.iter().zip(&post) {
                for i in 0..nb {
                    let di = cd.mean[i] - mean[i];
                    for j in 0..nb {
                        let dj = cd.mean[j] - mean[j];
                        cov[i * nb + j] += p * (cd.cov[i * nb + j] + di * dj);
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

    /// Inserts a component with the given mean, covariance (row-major D × D, SPD), sp and age;
    /// returns its id. For mapping (moving components between models) and merging.
    pub fn insert_component(
        &mut self,
        mean: &[f64],
        cov: &[f64],
        sp: f64,
        age: u64,
    ) -> Result<u64> {
        let d = self.dim();
        check_vector(mean, d)?;
        check_vector(cov, d * d)?;
        if !(sp > 0.0 && sp.is_finite()) {
            return Err(IgmnError::InvalidParameter {
                name: "sp",
                value: sp,
                reason: "a component's sp must be positive and finite",
            });
        }
        if age == 0 {
            return Err(IgmnError::InvalidParameter {
                name: "age",
                value: 0.0,
                reason: "a component's age is at least 1",
            });
        }
        let not_pd = || IgmnError::NotPositiveDefinite {
            what: "an inserted component's covariance".into(),
        };
        if !linalg::is_spd(cov, d) {
            return Err(not_pd());
        }
        let mut l = cov.to_vec();
        linalg::cholesky_in_place(&mut l, d);
        let log_det = linalg::chol_logdet(&l, d);
        let mat = match self.engine() {
            Engine::Naive => cov.to_vec(),
            Engine::Fast => {
                let mut inv = vec![0.0; d * d];
                linalg::chol_inverse(&l, d, &mut inv);
                if !linalg::is_spd(&inv, d) {
                    return Err(not_pd());
                }
                inv
            }
        };
        let id = self.next_id;
        self.next_id += 1;
        self.comps.push(Component {
            id,
            mean: mean.to_vec(),
            mat,
            log_det,
            sp,
            age,
            since_refresh: 0,
            silenced: false,
            pending: None,
            pending_u: Vec::new(),
        });
        Ok(id)
    }

    /// Removes the component with id `id`.
    pub fn remove_component(&mut self, id: u64) -> Result<()> {
        let pos = self
            .comps
            .iter()
            .position(|c| c.id == id)
            .ok_or(IgmnError::UnknownComponent(id))?;
        self.comps.remove(pos);
        Ok(())
    }

    /// Removes every component (the configuration and the id counter stay).
    pub fn clear(&mut self) {
        self.comps.clear();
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

/// log Σ exp(v) (−∞ for an empty or all −∞ input).
pub(crate) fn log_sum_exp(v: &[f64]) -> f64 {
    let m = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + v.iter().map(|x| (x - m).exp()).sum::<f64>().ln()
}

/// Normalised posterior from log joint values. If all are −∞ (nothing explains the input at all)
/// the posterior is uniform.
pub(crate) fn posterior_from_log(log_joint: &[f64], out: &mut [f64]) {
    // Weights of 1 leave every product exact, so this is the log-sum-exp normalisation itself.
    posterior_into(log_joint, std::iter::repeat(1.0), out, false);
}

/// Posterior from log densities and priors ∝ sp: p_j ∝ sp_j · exp(log p(z|j) − max), which
/// needs one exponential per component and no logarithm.
fn posterior_into(
    log_dens: &[f64],
    sp: impl Iterator<Item = f64>,
    out: &mut [f64],
    raw_densities: bool,
) {
    if raw_densities {
        // As the public implementations: density in linear space (NaN → 0, ∞ → MAX), plus the
        // smallest normal double so that the sum is never zero.
        let mut s = 0.0;
        for ((p, l), w) in out.iter_mut().zip(log_dens).zip(sp) {
            let like = l.exp();
            let like = if like.is_nan() {
                0.0
            } else {
                like.min(f64::MAX)
            };
            *p = w * (like + f64::MIN_POSITIVE);
            s += *p;
        }
        for p in out.iter_mut() {
            *p /= s;
        }
        return;
    }
    let m = log_dens.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if m == f64::NEG_INFINITY {
        let u = 1.0 / out.len() as f64;
        out.iter_mut().for_each(|p| *p = u);
        return;
    }
    let mut s = 0.0;
    for ((p, l), w) in out.iter_mut().zip(log_dens).zip(sp) {
        *p = w * (l - m).exp();
        s += *p;
    }
    for p in out.iter_mut() {
        *p /= s;
    }
}
