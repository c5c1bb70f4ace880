//! A weighted Gaussian detached from any network: the currency of merging, absorbing and
//! measuring distances between components (docs/algorithm.md §6).

use crate::error::{IgmnError, Result};
use crate::linalg;

/// A Gaussian N(mean, cov) with a weight n (a component's accumulated posterior sp).
#[derive(Debug, Clone, PartialEq)]
pub struct Gaussian {
    /// μ.
    pub mean: Vec<f64>,
    /// C, row-major D × D.
    pub cov: Vec<f64>,
    /// n: the evidence the Gaussian summarises (sp of a component).
    pub weight: f64,
}

/// A covariance factorised once, for the distances.
struct Factored {
    l: Vec<f64>,
    log_det: f64,
}

fn factor(cov: &[f64], d: usize, what: &str) -> Result<Factored> {
    let mut l = cov.to_vec();
    if cov.len() != d * d || !linalg::cholesky_in_place(&mut l, d) {
        return Err(IgmnError::NotPositiveDefinite { what: what.into() });
    }
    let log_det = linalg::chol_logdet(&l, d);
    Ok(Factored { l, log_det })
}

/// xᵀ A⁻¹ x from A's Cholesky factor.
fn quad(f: &Factored, x: &[f64]) -> f64 {
    let mut y = x.to_vec();
    linalg::chol_solve(&f.l, x.len(), &mut y);
    linalg::dot(x, &y)
}

impl Gaussian {
    /// Dimension D.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    fn check_pair(&self, other: &Gaussian) -> Result<usize> {
        let d = self.dim();
        if other.dim() != d || self.cov.len() != d * d || other.cov.len() != d * d {
            return Err(IgmnError::DimensionMismatch {
                expected: d,
                got: other.dim(),
            });
        }
        Ok(d)
    }

    /// The moment-matched merge with weights n = `weight`:
    /// μ = (n₁μ₁ + n₂μ₂)/(n₁+n₂), C = [n₁(C₁+μ₁μ₁ᵀ) + n₂(C₂+μ₂μ₂ᵀ)]/(n₁+n₂) − μμᵀ, n = n₁+n₂.
    /// Computed in the equivalent centred form C = (n₁C₁ + n₂C₂)/n + (n₁n₂/n²)·ΔΔᵀ, Δ = μ₁ − μ₂,
    /// which does not cancel.
    pub fn merge(&self, other: &Gaussian) -> Result<Gaussian> {
        let d = self.check_pair(other)?;
        let (n1, n2) = (self.weight, other.weight);
        let n = n1 + n2;
        if !(n1 > 0.0 && n2 > 0.0 && n.is_finite()) {
            return Err(IgmnError::InvalidParameter {
                name: "weight",
                value: if n1 > 0.0 { n2 } else { n1 },
                reason: "merged Gaussians need positive, finite weights",
            });
        }
        let (w1, w2) = (n1 / n, n2 / n);
        let delta: Vec<f64> = self
            .mean
            .iter()
            .zip(&other.mean)
            .map(|(a, b)| a - b)
            .collect();
        let mean = self
            .mean
            .iter()
            .zip(&other.mean)
            .map(|(a, b)| w1 * a + w2 * b)
            .collect();
        let w12 = w1 * w2;
        let mut cov = vec![0.0; d * d];
        for i in 0..d {
            for j in 0..d {
                cov[i * d + j] = w1 * self.cov[i * d + j]
                    + w2 * other.cov[i * d + j]
                    + w12 * (delta[i] * delta[j]);
            }
        }
        symmetrise(&mut cov, d);
        Ok(Gaussian {
            mean,
            cov,
            weight: n,
        })
    }

    /// Squared Mahalanobis distance (x − μ)ᵀ C⁻¹ (x − μ) of a point.
    pub fn mahalanobis_sq(&self, x: &[f64]) -> Result<f64> {
        let d = self.dim();
        crate::error::check_vector(x, d)?;
        let f = factor(&self.cov, d, "the covariance")?;
        let e: Vec<f64> = x.iter().zip(&self.mean).map(|(a, b)| a - b).collect();
        Ok(quad(&f, &e))
    }

    /// Bhattacharyya distance ⅛ΔᵀC̄⁻¹Δ + ½ ln(|C̄| / √(|C₁||C₂|)), C̄ = (C₁ + C₂)/2, Δ = μ₁ − μ₂.
    pub fn bhattacharyya(&self, other: &Gaussian) -> Result<f64> {
        let d = self.check_pair(other)?;
        let avg: Vec<f64> = self
            .cov
            .iter()
            .zip(&other.cov)
            .map(|(a, b)| 0.5 * (a + b))
            .collect();
        let f = factor(&avg, d, "the mean covariance")?;
        let f1 = factor(&self.cov, d, "the first covariance")?;
        let f2 = factor(&other.cov, d, "the second covariance")?;
        let delta: Vec<f64> = self
            .mean
            .iter()
            .zip(&other.mean)
            .map(|(a, b)| a - b)
            .collect();
        Ok(0.125 * quad(&f, &delta) + 0.5 * (f.log_det - 0.5 * (f1.log_det + f2.log_det)))
    }

    /// Kullback–Leibler divergence KL(self ‖ other) =
    /// ½[tr(C₂⁻¹C₁) + (μ₂−μ₁)ᵀC₂⁻¹(μ₂−μ₁) − D + ln(|C₂|/|C₁|)] (not symmetric: call both ways).
    pub fn kl_divergence(&self, other: &Gaussian) -> Result<f64> {
        let d = self.check_pair(other)?;
        let f1 = factor(&self.cov, d, "the first covariance")?;
        let f2 = factor(&other.cov, d, "the second covariance")?;
        // tr(C₂⁻¹C₁) = Σ_j (C₂⁻¹ c₁ⱼ)_j over the columns c₁ⱼ of C₁.
        let mut trace = 0.0;
        let mut col = vec![0.0; d];
        for j in 0..d {
            for (i, c) in col.iter_mut().enumerate() {
                *c = self.cov[i * d + j];
            }
            linalg::chol_solve(&f2.l, d, &mut col);
            trace += col[j];
        }
        let delta: Vec<f64> = other
            .mean
            .iter()
            .zip(&self.mean)
            .map(|(a, b)| a - b)
            .collect();
        Ok(0.5 * (trace + quad(&f2, &delta) - d as f64 + f2.log_det - f1.log_det))
    }

    /// Runnalls' upper bound on the KL divergence a moment-matched merge costs the mixture:
    /// B = ½[(n₁+n₂)·ln|C₁₂| − n₁·ln|C₁| − n₂·ln|C₂|], C₁₂ the merged covariance (≥ 0; the
    /// greedy compaction merges the cheapest pair first).
    pub fn merge_cost(&self, other: &Gaussian) -> Result<f64> {
        let d = self.check_pair(other)?;
        let m = self.merge(other)?;
        let f = factor(&m.cov, d, "the merged covariance")?;
        let f1 = factor(&self.cov, d, "the first covariance")?;
        let f2 = factor(&other.cov, d, "the second covariance")?;
        Ok(0.5 * (m.weight * f.log_det - self.weight * f1.log_det - other.weight * f2.log_det))
    }
}

/// Averages the two triangles (exact symmetry for what the network stores).
pub(crate) fn symmetrise(m: &mut [f64], d: usize) {
    for i in 0..d {
        for j in i + 1..d {
            let v = 0.5 * (m[i * d + j] + m[j * d + i]);
            m[i * d + j] = v;
            m[j * d + i] = v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g(mean: Vec<f64>, cov: Vec<f64>, weight: f64) -> Gaussian {
        Gaussian { mean, cov, weight }
    }

    #[test]
    fn merge_is_the_moment_matched_gaussian() {
        let a = g(vec![0.0, 1.0], vec![1.0, 0.2, 0.2, 0.5], 3.0);
        let b = g(vec![2.0, -1.0], vec![0.4, -0.1, -0.1, 0.9], 1.0);
        let m = a.merge(&b).unwrap();
        // The printed form: [n₁(C₁+μ₁μ₁ᵀ) + n₂(C₂+μ₂μ₂ᵀ)]/n − μμᵀ.
        let n = 4.0;
        let mu = [(3.0 * 0.0 + 2.0) / n, (3.0 * 1.0 - 1.0) / n];
        assert!((m.mean[0] - mu[0]).abs() < 1e-15 && (m.mean[1] - mu[1]).abs() < 1e-15);
        for i in 0..2 {
            for j in 0..2 {
                let s1 = a.cov[i * 2 + j] + a.mean[i] * a.mean[j];
                let s2 = b.cov[i * 2 + j] + b.mean[i] * b.mean[j];
                let want = (3.0 * s1 + s2) / n - mu[i] * mu[j];
                assert!((m.cov[i * 2 + j] - want).abs() < 1e-14, "({i},{j})");
            }
        }
        assert_eq!(m.weight, 4.0);
    }

    #[test]
    fn distances_match_closed_forms_in_one_dimension() {
        let a = g(vec![1.0], vec![4.0], 1.0);
        let b = g(vec![3.0], vec![1.0], 1.0);
        assert!((a.mahalanobis_sq(&[5.0]).unwrap() - 4.0).abs() < 1e-15);
        // KL(N(1,4) ‖ N(3,1)) = ½(4 + 4 − 1 + ln(1/4)).
        let kl = 0.5 * (4.0 + 4.0 - 1.0 + (0.25f64).ln());
        assert!((a.kl_divergence(&b).unwrap() - kl).abs() < 1e-14);
        let kl_back = 0.5 * (0.25 + 4.0 / 4.0 - 1.0 + (4.0f64).ln());
        assert!((b.kl_divergence(&a).unwrap() - kl_back).abs() < 1e-14);
        // Bhattacharyya: ⅛·4/2.5 + ½ ln(2.5/√4).
        let db = 0.125 * 4.0 / 2.5 + 0.5 * (2.5f64 / 2.0).ln();
        assert!((a.bhattacharyya(&b).unwrap() - db).abs() < 1e-14);
        assert!(a.kl_divergence(&a).unwrap().abs() < 1e-15);
        assert!(a.bhattacharyya(&a).unwrap().abs() < 1e-15);
        assert!(a.merge_cost(&a).unwrap().abs() < 1e-12);
        assert!(a.merge_cost(&b).unwrap() > 0.0);
    }

    #[test]
    fn bad_pairs_are_typed_errors() {
        let a = g(vec![1.0], vec![4.0], 1.0);
        let b = g(vec![1.0, 2.0], vec![1.0, 0.0, 0.0, 1.0], 1.0);
        assert!(matches!(
            a.merge(&b),
            Err(IgmnError::DimensionMismatch { .. })
        ));
        let neg = g(vec![0.0], vec![-1.0], 1.0);
        assert!(matches!(
            a.kl_divergence(&neg),
            Err(IgmnError::NotPositiveDefinite { .. })
        ));
        assert!(matches!(
            a.mahalanobis_sq(&[f64::NAN]),
            Err(IgmnError::NonFinite { .. })
        ));
        let zero = g(vec![0.0], vec![1.0], 0.0);
        assert!(matches!(
            a.merge(&zero),
            Err(IgmnError::InvalidParameter { .. })
        ));
    }
}
