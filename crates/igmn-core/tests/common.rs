//! Shared helpers: a tiny deterministic RNG, random streams, and direct (naive) linear algebra
//! used as an independent reference.

use igmn_core::{Igmn, IgmnConfig, Region};

/// SplitMix64: deterministic, dependency-free.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed ^ 0x9E37_79B9_7F4A_7C15)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }
}

/// A random stream: `n` vectors of dimension `d` from a mixture of `k` elongated clusters inside
/// random per-dimension ranges, plus the regions (1–3) splitting the dimensions.
pub struct Stream {
    pub regions: Vec<Region>,
    pub rows: Vec<Vec<f64>>,
}

pub fn random_stream(seed: u64, d: usize, n: usize, k: usize, sorted_by_cluster: bool) -> Stream {
    let mut rng = Rng::new(seed);
    let lo: Vec<f64> = (0..d).map(|_| rng.range(-10.0, 5.0)).collect();
    let hi: Vec<f64> = lo.iter().map(|l| l + rng.range(0.5, 20.0)).collect();
    let centres: Vec<Vec<f64>> = (0..k)
        .map(|_| (0..d).map(|i| rng.range(lo[i], hi[i])).collect())
        .collect();
    // Per cluster a random lower-triangular factor, scaled to a fraction of the range.
    let factors: Vec<Vec<f64>> = (0..k)
        .map(|_| {
            let mut l = vec![0.0; d * d];
            for i in 0..d {
                for j in 0..=i {
                    let s = 0.05 * (hi[i] - lo[i]);
                    l[i * d + j] = if i == j {
                        s * rng.range(0.3, 1.0)
                    } else {
                        s * rng.range(-0.5, 0.5)
                    };
                }
            }
            l
        })
        .collect();
    let mut rows = Vec::with_capacity(n);
    for t in 0..n {
        let c = if sorted_by_cluster {
            t * k / n
        } else {
            rng.below(k)
        };
        let g: Vec<f64> = (0..d).map(|_| rng.normal()).collect();
        let row: Vec<f64> = (0..d)
            .map(|i| centres[c][i] + (0..=i).map(|j| factors[c][i * d + j] * g[j]).sum::<f64>())
            .collect();
        rows.push(row);
    }
    // Split the dimensions into one to three regions at random cut points.
    let s = (1 + rng.below(3)).min(d);
    let mut cuts: Vec<usize> = Vec::new();
    while cuts.len() + 1 < s {
        let c = 1 + rng.below(d - 1);
        if !cuts.contains(&c) {
            cuts.push(c);
        }
    }
    cuts.sort_unstable();
    cuts.push(d);
    let mut regions = Vec::new();
    let mut start = 0;
    for (r, &end) in cuts.iter().enumerate() {
        regions.push(Region::new(
            format!("r{r}"),
            lo[start..end].to_vec(),
            hi[start..end].to_vec(),
        ));
        start = end;
    }
    Stream { regions, rows }
}

pub fn learn_all(config: IgmnConfig, rows: &[Vec<f64>]) -> Igmn {
    let mut net = Igmn::new(config).expect("valid config");
    for r in rows {
        net.learn(r).expect("learn");
    }
    net
}

/// Gauss–Jordan inverse with partial pivoting (independent of the crate's kernels).
pub fn inverse(m: &[f64], n: usize) -> Vec<f64> {
    let mut a = m.to_vec();
    let mut inv = vec![0.0; n * n];
    for i in 0..n {
        inv[i * n + i] = 1.0;
    }
    for c in 0..n {
        let p = (c..n)
            .max_by(|&x, &y| a[x * n + c].abs().total_cmp(&a[y * n + c].abs()))
            .unwrap();
        for j in 0..n {
            a.swap(c * n + j, p * n + j);
            inv.swap(c * n + j, p * n + j);
        }
        let piv = a[c * n + c];
        for j in 0..n {
            a[c * n + j] /= piv;
            inv[c * n + j] /= piv;
        }
        for r in 0..n {
            if r != c {
                let f = a[r * n + c];
                for j in 0..n {
                    a[r * n + j] -= f * a[c * n + j];
                    inv[r * n + j] -= f * inv[c * n + j];
                }
            }
        }
    }
    inv
}

/// log-determinant by Gaussian elimination.
pub fn log_det(m: &[f64], n: usize) -> f64 {
    let mut a = m.to_vec();
    let mut s = 0.0;
    for c in 0..n {
        let p = (c..n)
            .max_by(|&x, &y| a[x * n + c].abs().total_cmp(&a[y * n + c].abs()))
            .unwrap();
        for j in 0..n {
            a.swap(c * n + j, p * n + j);
        }
        let piv = a[c * n + c];
        s += piv.abs().ln();
        for r in c + 1..n {
            let f = a[r * n + c] / piv;
            for j in c..n {
                a[r * n + j] -= f * a[c * n + j];
            }
        }
    }
    s
}

pub fn matmul(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    let mut out = vec![0.0; n * n];
    for i in 0..n {
        for k in 0..n {
            for j in 0..n {
                out[i * n + j] += a[i * n + k] * b[k * n + j];
            }
        }
    }
    out
}

/// Cholesky succeeds (the matrix is numerically positive definite) and it is exactly symmetric.
pub fn is_spd(m: &[f64], n: usize) -> bool {
    for i in 0..n {
        for j in 0..n {
            if m[i * n + j] != m[j * n + i]
                && (m[i * n + j] - m[j * n + i]).abs() > 1e-12 * m[i * n + i].abs()
            {
                return false;
            }
        }
    }
    let mut l = m.to_vec();
    for j in 0..n {
        let mut d = l[j * n + j];
        for k in 0..j {
            d -= l[j * n + k] * l[j * n + k];
        }
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        l[j * n + j] = d;
        for i in j + 1..n {
            let mut s = l[i * n + j];
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            l[i * n + j] = s / d;
        }
    }
    true
}

/// |a − b| ≤ tol · max(1, |a|, |b|) element-wise.
pub fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (x - y).abs() <= tol * x.abs().max(y.abs()).max(1.0))
}
