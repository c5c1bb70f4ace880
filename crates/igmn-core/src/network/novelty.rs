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
                    let span = self.cfg.span_of(r);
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
}
