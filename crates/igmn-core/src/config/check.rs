//! Validation: [`IgmnConfig::check`] and the [`CheckedConfig`] it builds.

use super::{IgmnConfig, Novelty, Region, Removal, Spread};
use crate::error::{IgmnError, Result};
use crate::special::chi2_quantile;

impl IgmnConfig {
    /// Validates every setting and derives the constants learning needs.
    pub fn check(&self) -> Result<CheckedConfig> {
        if self.regions.is_empty() {
            return Err(IgmnError::NoRegions);
        }
        let mut offsets: Vec<usize> = Vec::with_capacity(self.regions.len() + 1);
        let mut sigma_ini = Vec::new();
        let mut range = Vec::new();
        let mut off = 0;
        for (k, r) in self.regions.iter().enumerate() {
            if self.regions[..k].iter().any(|q| q.name == r.name) {
                return Err(IgmnError::DuplicateRegion(r.name.clone()));
            }
            if r.min.len() != r.max.len() {
                return Err(IgmnError::RangeLength {
                    region: r.name.clone(),
                    mins: r.min.len(),
                    maxs: r.max.len(),
                });
            }
            if !r.labels.is_empty() && r.labels.len() != r.min.len() {
                return Err(IgmnError::LabelCount {
                    region: r.name.clone(),
                    dim: r.min.len(),
                    labels: r.labels.len(),
                });
            }
            if r.min.is_empty() {
                return Err(IgmnError::EmptyRegion {
                    region: r.name.clone(),
                });
            }
            for (i, (&lo, &hi)) in r.min.iter().zip(&r.max).enumerate() {
                let w = hi - lo;
                if !(lo.is_finite() && hi.is_finite() && w > 0.0 && w.is_finite()) {
                    return Err(IgmnError::DegenerateRange {
                        region: r.name.clone(),
                        index: i,
                        min: lo,
                        max: hi,
                    });
                }
                range.push(w);
            }
            offsets.push(off);
            off += r.dim();
        }
        offsets.push(off);
        let dim = off;
        positive("delta", self.delta, "δ must be positive and finite")?;
        if let Spread::DataStd(std) = &self.spread {
            if std.len() != dim {
                return Err(IgmnError::DimensionMismatch {
                    expected: dim,
                    got: std.len(),
                });
            }
            if let Some(&bad) = std.iter().find(|s| !(**s > 0.0 && s.is_finite())) {
                return Err(IgmnError::InvalidParameter {
                    name: "spread",
                    value: bad,
                    reason: "the data's standard deviation must be positive and finite in every dimension",
                });
            }
        }
        for (k, r) in self.regions.iter().enumerate() {
            let delta = match r.delta {
                Some(d) => {
                    positive(
                        "region delta",
                        d,
                        "a region's δ must be positive and finite",
                    )?;
                    d
                }
                None => self.delta,
            };
            if !r.deltas.is_empty() && r.deltas.len() != r.dim() {
                return Err(IgmnError::DimensionMismatch {
                    expected: r.dim(),
                    got: r.deltas.len(),
                });
            }
            for &d in &r.deltas {
                positive(
                    "region delta",
                    d,
                    "a dimension's δ must be positive and finite",
                )?;
            }
            let start = offsets[k];
            for (i, &width) in range.iter().enumerate().skip(start).take(r.dim()) {
                let delta = r.deltas.get(i - start).copied().unwrap_or(delta);
                let s = initial_spread(&self.spread, delta, width, i);
                if !(s > 0.0 && (s * s).is_finite() && s * s > 0.0) {
                    return Err(IgmnError::InvalidParameter {
                        name: "delta",
                        value: delta,
                        reason: "δ with this domain must give a representable, positive variance",
                    });
                }
                sigma_ini.push(s);
            }
        }
        let mut error_dims = Vec::new();
        for name in &self.error_regions {
            let Some(k) = self.regions.iter().position(|r| &r.name == name) else {
                return Err(IgmnError::UnknownRegion(name.clone()));
            };
            if error_dims.contains(&offsets[k]) {
                return Err(IgmnError::DuplicateRegion(name.clone()));
            }
            error_dims.extend(offsets[k]..offsets[k] + self.regions[k].dim());
        }
        error_dims.sort_unstable();
        if !(0.0..=0.5).contains(&self.recency) {
            return Err(IgmnError::InvalidParameter {
                name: "recency",
                value: self.recency,
                reason: "the learning-rate floor is a fraction of the posterior in [0, ½]",
            });
        }
        let threshold = match self.novelty {
            Novelty::ErrorDriven { eps_max } => {
                if !(eps_max > 0.0 && eps_max <= 1.0) {
                    return Err(IgmnError::InvalidParameter {
                        name: "eps_max",
                        value: eps_max,
                        reason: "ε_max must lie in (0, 1]",
                    });
                }
                eps_max
            }
            Novelty::Likelihood { tau } => {
                if !(tau > 0.0 && tau < 1.0) {
                    return Err(IgmnError::InvalidParameter {
                        name: "tau",
                        value: tau,
                        reason: "τ must lie in (0, 1)",
                    });
                }
                -2.0 * tau.ln()
            }
            Novelty::ChiSquare { beta } => {
                if !(beta > 0.0 && beta < 1.0) {
                    return Err(IgmnError::InvalidParameter {
                        name: "beta",
                        value: beta,
                        reason: "β must lie in (0, 1)",
                    });
                }
                chi2_quantile(1.0 - beta, dim as f64)?
            }
        };
        let v_min = self.v_min.unwrap_or(2.0 * dim as f64);
        let sp_min = self.sp_min.unwrap_or(dim as f64 + 1.0);
        nonneg("v_min", v_min)?;
        nonneg("sp_min", sp_min)?;
        if let Removal::Rate { rho } = self.removal
            && !(rho > 0.0 && rho < 1.0)
        {
            return Err(IgmnError::InvalidParameter {
                name: "rho",
                value: rho,
                reason: "the removal rate ρ must lie in (0, 1)",
            });
        }
        if self.refresh_every == 0 {
            return Err(IgmnError::InvalidParameter {
                name: "refresh_every",
                value: 0.0,
                reason: "the refresh period must be at least 1",
            });
        }
        if !(0.0..=1.0).contains(&self.variance_floor) {
            return Err(IgmnError::InvalidParameter {
                name: "variance_floor",
                value: self.variance_floor,
                reason: "the variance floor is a fraction of σ_ini² in [0, 1]",
            });
        }
        let floor = if self.variance_floor > 0.0 {
            sigma_ini
                .iter()
                .map(|s| self.variance_floor * s * s)
                .collect()
        } else {
            Vec::new()
        };
        let log_det_ini = sigma_ini.iter().map(|s| 2.0 * s.ln()).sum();
        Ok(CheckedConfig {
            floor,
            raw: self.clone(),
            dim,
            offsets,
            sigma_ini,
            range,
            threshold,
            v_min,
            sp_min,
            log_det_ini,
            error_dims,
        })
    }
}

/// σ_ini of dimension `i` with domain width `width` under `spread` and the region's δ.
fn initial_spread(spread: &Spread, delta: f64, width: f64, i: usize) -> f64 {
    match spread {
        Spread::Range => delta * width,
        Spread::Variance => delta.sqrt() * width,
        Spread::DataStd(std) => delta * std[i],
    }
}

fn positive(name: &'static str, v: f64, reason: &'static str) -> Result<()> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(IgmnError::InvalidParameter {
            name,
            value: v,
            reason,
        })
    }
}

fn nonneg(name: &'static str, v: f64) -> Result<()> {
    if v >= 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(IgmnError::InvalidParameter {
            name,
            value: v,
            reason: "must be finite and ≥ 0",
        })
    }
}

/// A validated configuration with its derived constants. Built only by [`IgmnConfig::check`].
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedConfig {
    raw: IgmnConfig,
    dim: usize,
    offsets: Vec<usize>,
    sigma_ini: Vec<f64>,
    range: Vec<f64>,
    threshold: f64,
    v_min: f64,
    sp_min: f64,
    log_det_ini: f64,
    /// The variance floor per dimension (empty when off).
    floor: Vec<f64>,
    /// The dimensions the error-driven criterion measures, ascending (empty: all).
    error_dims: Vec<usize>,
}

impl CheckedConfig {
    /// The configuration as the user gave it.
    pub fn raw(&self) -> &IgmnConfig {
        &self.raw
    }
    /// Total dimension D = Σ D_k.
    pub fn dim(&self) -> usize {
        self.dim
    }
    /// The regions.
    pub fn regions(&self) -> &[Region] {
        &self.raw.regions
    }
    /// Index range of region `k` inside a full vector, or [`IgmnError::RegionIndex`].
    pub fn span(&self, k: usize) -> Result<std::ops::Range<usize>> {
        if k < self.raw.regions.len() {
            Ok(self.span_of(k))
        } else {
            Err(IgmnError::RegionIndex {
                index: k,
                count: self.raw.regions.len(),
            })
        }
    }

    /// [`CheckedConfig::span`] for an index known to be valid.
    pub(crate) fn span_of(&self, k: usize) -> std::ops::Range<usize> {
        self.offsets[k]..self.offsets[k + 1]
    }
    /// σ_ini per dimension (eq. 2).
    pub fn sigma_ini(&self) -> &[f64] {
        &self.sigma_ini
    }
    /// Domain width per dimension.
    pub fn range(&self) -> &[f64] {
        &self.range
    }
    /// The novelty threshold: ε_max, `−2 ln τ`, or the χ² quantile, by criterion.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }
    /// Effective v_min.
    pub fn v_min(&self) -> f64 {
        self.v_min
    }
    /// Effective sp_min.
    pub fn sp_min(&self) -> f64 {
        self.sp_min
    }
    /// log|C_ini|.
    pub fn log_det_ini(&self) -> f64 {
        self.log_det_ini
    }
    /// The dimensions whose error the error-driven criterion measures, ascending (`None`: all).
    pub fn error_dims(&self) -> Option<&[usize]> {
        (!self.error_dims.is_empty()).then_some(&self.error_dims[..])
    }
    /// The variance floor per dimension, `None` when off.
    pub fn variance_floor(&self) -> Option<&[f64]> {
        (!self.floor.is_empty()).then_some(&self.floor[..])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> IgmnConfig {
        IgmnConfig::classic(vec![Region::uniform("x", 2, 0.0, 1.0)])
    }

    #[test]
    fn defaults_are_the_papers() {
        let c = base().check().unwrap();
        assert_eq!(c.raw().delta, 0.01);
        assert_eq!(c.threshold(), 0.1);
        assert_eq!(c.v_min(), 4.0);
        assert_eq!(c.sp_min(), 3.0);
        assert_eq!(c.sigma_ini(), &[0.01, 0.01]);
    }

    #[test]
    fn rejects_bad_values() {
        assert_eq!(
            IgmnConfig::classic(vec![]).check(),
            Err(IgmnError::NoRegions)
        );
        assert!(matches!(
            base().delta(0.0).check(),
            Err(IgmnError::InvalidParameter { name: "delta", .. })
        ));
        assert!(matches!(
            base().delta(f64::NAN).check(),
            Err(IgmnError::InvalidParameter { .. })
        ));
        assert!(matches!(
            base()
                .novelty(Novelty::ErrorDriven { eps_max: 1.5 })
                .check(),
            Err(IgmnError::InvalidParameter {
                name: "eps_max",
                ..
            })
        ));
        assert!(matches!(
            base().novelty(Novelty::Likelihood { tau: 1.0 }).check(),
            Err(IgmnError::InvalidParameter { name: "tau", .. })
        ));
        assert!(matches!(
            base().novelty(Novelty::ChiSquare { beta: 0.0 }).check(),
            Err(IgmnError::InvalidParameter { name: "beta", .. })
        ));
        assert!(matches!(
            base().sp_min(-1.0).check(),
            Err(IgmnError::InvalidParameter { name: "sp_min", .. })
        ));
        assert!(matches!(
            base().v_min(f64::INFINITY).check(),
            Err(IgmnError::InvalidParameter { name: "v_min", .. })
        ));
        assert!(matches!(
            base().refresh_every(0).check(),
            Err(IgmnError::InvalidParameter { .. })
        ));
        let r = IgmnConfig::classic(vec![Region::new("x", vec![1.0], vec![1.0])]);
        assert!(matches!(r.check(), Err(IgmnError::DegenerateRange { .. })));
        let r = IgmnConfig::classic(vec![Region::new("x", vec![0.0], vec![f64::INFINITY])]);
        assert!(matches!(r.check(), Err(IgmnError::DegenerateRange { .. })));
        let r = IgmnConfig::classic(vec![Region::new("x", vec![0.0, 1.0], vec![1.0])]);
        assert!(matches!(r.check(), Err(IgmnError::RangeLength { .. })));
        let r = IgmnConfig::classic(vec![Region::new("x", vec![], vec![])]);
        assert!(matches!(r.check(), Err(IgmnError::EmptyRegion { .. })));
        let r = IgmnConfig::classic(vec![
            Region::uniform("x", 1, 0.0, 1.0),
            Region::uniform("x", 1, 0.0, 1.0),
        ]);
        assert!(matches!(r.check(), Err(IgmnError::DuplicateRegion(_))));
    }

    #[test]
    fn chi_square_threshold_is_the_quantile() {
        let c = base()
            .novelty(Novelty::ChiSquare { beta: 0.1 })
            .check()
            .unwrap();
        assert!((c.threshold() - 4.605_170_185_988_092).abs() < 1e-9);
    }

    #[test]
    fn initial_spread_under_each_reading() {
        let regions = vec![
            Region::uniform("x", 1, 0.0, 2.0),
            Region::uniform("y", 1, 0.0, 4.0).with_delta(0.5),
        ];
        let base = IgmnConfig::classic(regions).delta(0.01);
        // Eq. 2 as printed: σ = δ·range, with y's own δ.
        let c = base.clone().check().unwrap();
        assert_eq!(c.sigma_ini(), &[0.02, 2.0]);
        // The text: σ² = δ·range².
        let c = base.clone().spread(Spread::Variance).check().unwrap();
        assert!((c.sigma_ini()[0] - 0.2).abs() < 1e-15);
        assert!((c.sigma_ini()[1] - 0.5f64.sqrt() * 4.0).abs() < 1e-15);
        // The data's spread: σ = δ·std.
        let c = base
            .clone()
            .spread(Spread::DataStd(vec![0.5, 3.0]))
            .check()
            .unwrap();
        assert_eq!(c.sigma_ini(), &[0.005, 1.5]);
        assert!((c.log_det_ini() - 2.0 * (0.005f64.ln() + 1.5f64.ln())).abs() < 1e-12);
        assert!(matches!(
            base.clone().spread(Spread::DataStd(vec![1.0])).check(),
            Err(IgmnError::DimensionMismatch { .. })
        ));
        assert!(matches!(
            base.clone().spread(Spread::DataStd(vec![1.0, 0.0])).check(),
            Err(IgmnError::InvalidParameter { name: "spread", .. })
        ));
    }

    #[test]
    fn a_dimensions_own_delta_replaces_the_regions_and_the_networks() {
        let regions = vec![
            Region::uniform("s", 3, 0.0, 2.0).with_deltas(vec![0.1, 0.01, 0.1]),
            Region::uniform("y", 1, 0.0, 4.0).with_delta(0.5),
        ];
        let base = IgmnConfig::classic(regions).delta(0.1);
        // σ = δ_i·range: 0.1·2, 0.01·2, 0.1·2, then y's region δ 0.5·4.
        let c = base.clone().check().unwrap();
        assert_eq!(c.sigma_ini(), &[0.2, 0.02, 0.2, 2.0]);
        // A dimension's δ also wins over its region's δ.
        let mut r = base.clone();
        r.regions[0].delta = Some(0.4);
        assert_eq!(r.check().unwrap().sigma_ini(), &[0.2, 0.02, 0.2, 2.0]);
        let mut bad = base.clone();
        bad.regions[0].deltas = vec![0.1, 0.1];
        assert_eq!(
            bad.check(),
            Err(IgmnError::DimensionMismatch {
                expected: 3,
                got: 2
            })
        );
        let mut bad = base;
        bad.regions[0].deltas = vec![0.1, f64::NAN, 0.1];
        assert!(matches!(
            bad.check(),
            Err(IgmnError::InvalidParameter {
                name: "region delta",
                ..
            })
        ));
    }

    #[test]
    fn error_regions_and_the_rate_floor_are_validated() {
        let regions = vec![
            Region::uniform("s", 2, 0.0, 1.0),
            Region::uniform("q", 1, -1.0, 1.0),
        ];
        let base = IgmnConfig::classic(regions);
        let c = base.clone().error_regions(["q"]).check().unwrap();
        assert_eq!(c.error_dims(), Some(&[2usize][..]));
        assert_eq!(base.clone().check().unwrap().error_dims(), None);
        assert_eq!(
            base.clone().error_regions(["nope"]).check(),
            Err(IgmnError::UnknownRegion("nope".into()))
        );
        assert!(matches!(
            base.clone().error_regions(["q", "q"]).check(),
            Err(IgmnError::DuplicateRegion(_))
        ));
        assert!(matches!(
            base.clone().recency(0.6).check(),
            Err(IgmnError::InvalidParameter {
                name: "recency",
                ..
            })
        ));
        let mut bad = base;
        bad.regions[0].delta = Some(-1.0);
        assert!(matches!(
            bad.check(),
            Err(IgmnError::InvalidParameter {
                name: "region delta",
                ..
            })
        ));
    }
}
