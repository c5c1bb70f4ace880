//! Novelty (docs/algorithm.md §2): the statistic of each criterion and the decision.

use super::{Igmn, posterior_from_log};
use crate::config::{Engine, Novelty, PosteriorForm};
use crate::error::Result;

impl Igmn {
    /// ε for the error-driven criterion, or min_j d²_j for the likelihood and χ² criteria.
    pub(super) fn novelty_statistic(&mut self, z: &[f64], per_region: bool) -> Result<f64> {
        let k = self.comps.len();
        let d = self.dim();
        match self.cfg.raw().novelty {
            Novelty::Likelihood { .. } | Novelty::ChiSquare { .. } => {
                let product = self.cfg.raw().posterior == PosteriorForm::RegionProduct
                    && self.cfg.regions().len() > 1;
                let q = if product {
                    &self.scratch.qn[..k]
                } else {
                    &self.scratch.q[..k]
                };
                // NaN-propagating minimum: a NaN distance makes the vector novel.
                Ok(q.iter().copied().fold(f64::INFINITY, |a, b| {
                    if a.is_nan() || b.is_nan() {
                        f64::NAN
                    } else {
                        a.min(b)
                    }
                }))
            }
            Novelty::ErrorDriven { .. } => {
                let range = self.cfg.range();
                let dims = self.cfg.error_dims();
                if !per_region {
                    // ẑ is the posterior-weighted mean Σ_j p(j|z) μ_j.
                    let zhat = &mut self.scratch.zhat[..d];
                    crate::linalg::weighted_sum(
                        self.comps
                            .iter()
                            .zip(&self.scratch.post[..k])
                            .map(|(c, &p)| (c.mean.as_slice(), p)),
                        zhat,
                    );
                    return Ok(match dims {
                        None => max_scaled_error(zhat, z, range),
                        // Only the chosen regions' error counts.
                        Some(dims) => dims
                            .iter()
                            .map(|&i| (zhat[i] - z[i]).abs() / range[i])
                            .fold(0.0, nan_max),
                    });
                }
                let log_total = self.total_sp().ln();
                let s = self.cfg.regions().len();
                let mut eps = 0.0f64;
                for r in 0..s {
                    let span = self.cfg.span_of(r);
                    if dims.is_some_and(|dims| !dims.contains(&span.start)) {
                        continue;
                    }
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
                                worst = nan_max(worst, dev.abs() / range[span.start + t]);
                            }
                            eps = nan_max(eps, worst);
                            continue;
                        }
                        Engine::Naive => {
                            let b: Vec<usize> = span.clone().collect();
                            let a: Vec<usize> = (0..d).filter(|i| !span.contains(i)).collect();
                            let a_vals: Vec<f64> = a.iter().map(|&i| z[i]).collect();
                            self.mixture_recall(&a, &b, &[], &a_vals, false)?.mean
                        }
                    };
                    eps = nan_max(eps, max_scaled_error(&zhat, &z[span.clone()], &range[span]));
                }
                Ok(eps)
            }
        }
    }
}

/// max_i |ẑ_i − z_i| / range_i, NaN if any term is (f64::max would drop it).
fn max_scaled_error(zhat: &[f64], z: &[f64], range: &[f64]) -> f64 {
    zhat.iter()
        .zip(z)
        .zip(range)
        .map(|((a, b), r)| (a - b).abs() / r)
        .fold(0.0, nan_max)
}

/// The larger of two values, NaN if either is.
fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.max(b)
    }
}

/// The novelty decision: is a vector with this statistic *not* explained? A NaN statistic is
/// never "explained" (for every criterion the comparison is written so that NaN is novel).
pub(crate) fn is_novel(criterion: Novelty, statistic: f64, threshold: f64) -> bool {
    match criterion {
        // "the approximation error is larger than ε_max".
        Novelty::ErrorDriven { .. } => statistic.is_nan() || statistic > threshold,
        // "no component has d² below the threshold".
        Novelty::Likelihood { .. } | Novelty::ChiSquare { .. } => {
            statistic.is_nan() || statistic >= threshold
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_nan_statistic_is_novel_for_every_criterion() {
        for c in [
            Novelty::ErrorDriven { eps_max: 0.1 },
            Novelty::Likelihood { tau: 0.1 },
            Novelty::ChiSquare { beta: 0.1 },
        ] {
            assert!(is_novel(c, f64::NAN, 0.5), "{c:?}");
            assert!(!is_novel(c, 0.25, 0.5));
            assert!(is_novel(c, 0.75, 0.5));
        }
        assert!(max_scaled_error(&[f64::NAN, 0.0], &[0.0, 0.0], &[1.0, 1.0]).is_nan());
    }

    use crate::{Igmn, IgmnConfig, Region};

    #[test]
    fn the_error_of_chosen_regions_ignores_the_others() {
        let regions = vec![
            Region::uniform("s", 1, 0.0, 10.0),
            Region::uniform("q", 1, 0.0, 1.0),
        ];
        let all = IgmnConfig::classic(regions).removal(crate::Removal::Off);
        let q_only = all.clone().error_regions(["q"]);
        for (cfg, far_state_creates) in [(all, true), (q_only, false)] {
            let mut net = Igmn::new(cfg).unwrap();
            net.learn(&[1.0, 0.5]).unwrap();
            // The state is 0.8 of its range away, q is where the component is: only an error
            // test that reads the state creates.
            let out = net.learn(&[9.0, 0.5]).unwrap();
            assert_eq!(out.created.is_some(), far_state_creates);
            // q off by 0.4 of its range: every reading creates.
            let mut fresh = Igmn::new(net.config().raw().clone()).unwrap();
            fresh.learn(&[1.0, 0.5]).unwrap();
            let out = fresh.learn(&[1.0, 0.9]).unwrap();
            assert!(out.created.is_some());
            assert!((out.novelty - 0.4).abs() < 1e-12);
        }
    }

    #[test]
    fn the_chi_square_bound_at_a_known_distance() {
        // σ_ini = 0.1 in both dimensions: a vector r away has d² = 100 r²; χ²₂⁻¹(0.9) = 4.605.
        let cfg = IgmnConfig::classic(vec![Region::uniform("x", 2, 0.0, 1.0)])
            .delta(0.1)
            .removal(crate::Removal::Off)
            .novelty(Novelty::ChiSquare { beta: 0.1 });
        for (r, novel) in [(0.2, false), (0.22, true)] {
            let mut net = Igmn::new(cfg.clone()).unwrap();
            net.learn(&[0.5, 0.5]).unwrap();
            let out = net.learn(&[0.5 + r, 0.5]).unwrap();
            assert!(
                (out.novelty - 100.0 * r * r).abs() < 1e-9,
                "{}",
                out.novelty
            );
            assert_eq!(out.created.is_some(), novel, "r = {r}");
        }
    }

    #[test]
    fn the_learning_rate_floor_follows_a_moving_target() {
        // One component (with σ kept ≥ 1 by the variance floor, the χ² bound at β = 1e-9
        // never creates here) fed 200 vectors at 0, then 200 at 1: its mean is the running
        // average without the learning-rate floor, and forgets the first half with it
        // (ω ≥ 0.05 per vector: 0.95²⁰⁰ of the old mean is left).
        let base = IgmnConfig::classic(vec![Region::uniform("x", 1, 0.0, 1.0)])
            .delta(1.0)
            .variance_floor(1.0)
            .removal(crate::Removal::Off)
            .novelty(Novelty::ChiSquare { beta: 1e-9 });
        let mean_after = |cfg: IgmnConfig| {
            let mut net = Igmn::new(cfg).unwrap();
            for t in 0..400 {
                net.learn(&[if t < 200 { 0.0 } else { 1.0 }]).unwrap();
            }
            assert_eq!(net.len(), 1);
            net.components().next().unwrap().mean()[0]
        };
        assert!((mean_after(base.clone()) - 0.5).abs() < 1e-9);
        assert!(mean_after(base.recency(0.05)) > 1.0 - 1e-4);
    }
}
