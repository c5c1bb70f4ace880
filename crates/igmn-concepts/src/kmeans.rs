//! Batch k-means (Lloyd's iterations from k-means++ starts, several seeded restarts): the
//! second baseline, with k set to the number of IGMN concepts.

/// A k-means solution.
#[derive(Debug, Clone, PartialEq)]
pub struct KMeans {
    /// The centres.
    pub centres: Vec<Vec<f64>>,
    /// The nearest centre of each input row.
    pub labels: Vec<usize>,
    /// Sum of squared distances to the nearest centre.
    pub inertia: f64,
}

/// SplitMix64: a seeded, portable generator for the starts.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn d2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// k-means of `rows` with `k` centres, `restarts` k-means++ starts from `seed`, at most
/// `max_iter` Lloyd iterations each; the lowest inertia wins. `k` is clamped to the number of
/// rows; no rows give no centres.
pub fn kmeans(rows: &[Vec<f64>], k: usize, restarts: usize, max_iter: usize, seed: u64) -> KMeans {
    let k = k.min(rows.len());
    if k == 0 {
        return KMeans {
            centres: Vec::new(),
            labels: Vec::new(),
            inertia: 0.0,
        };
    }
    let mut best: Option<KMeans> = None;
    for r in 0..restarts.max(1) {
        let mut rng = Rng(seed.wrapping_add(r as u64 * 0x1000_0001));
        let mut centres =
            vec![rows[(rng.uniform() * rows.len() as f64) as usize % rows.len()].clone()];
        while centres.len() < k {
            let w: Vec<f64> = rows
                .iter()
                .map(|z| {
                    centres
                        .iter()
                        .map(|c| d2(z, c))
                        .fold(f64::INFINITY, f64::min)
                })
                .collect();
            let tot: f64 = w.iter().sum();
            let mut x = rng.uniform() * tot;
            let mut pick = rows.len() - 1;
            for (i, v) in w.iter().enumerate() {
                if x < *v {
                    pick = i;
                    break;
                }
                x -= v;
            }
            centres.push(rows[pick].clone());
        }
        let mut labels = vec![0; rows.len()];
        for _ in 0..max_iter.max(1) {
            let mut changed = false;
            for (l, z) in labels.iter_mut().zip(rows) {
                let (j, _) = centres
                    .iter()
                    .enumerate()
                    .map(|(j, c)| (j, d2(z, c)))
                    .fold((0, f64::INFINITY), |b, x| if x.1 < b.1 { x } else { b });
                changed |= *l != j;
                *l = j;
            }
            let d = rows[0].len();
            let mut sums = vec![vec![0.0; d]; k];
            let mut counts = vec![0usize; k];
            for (z, &l) in rows.iter().zip(&labels) {
                counts[l] += 1;
                for (s, v) in sums[l].iter_mut().zip(z) {
                    *s += v;
                }
            }
            for j in 0..k {
                if counts[j] > 0 {
                    centres[j] = sums[j].iter().map(|s| s / counts[j] as f64).collect();
                }
            }
            if !changed {
                break;
            }
        }
        let inertia = rows
            .iter()
            .zip(&labels)
            .map(|(z, &l)| d2(z, &centres[l]))
            .sum();
        if best.as_ref().is_none_or(|b| inertia < b.inertia) {
            best = Some(KMeans {
                centres,
                labels,
                inertia,
            });
        }
    }
    best.expect("at least one restart")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_separated_clusters_and_is_seeded() {
        let rows: Vec<Vec<f64>> = (0..300)
            .map(|i| {
                let c = (i % 3) as f64 * 10.0;
                vec![c + (i as f64 * 0.37).sin(), c + (i as f64 * 0.73).cos()]
            })
            .collect();
        let a = kmeans(&rows, 3, 4, 100, 7);
        let b = kmeans(&rows, 3, 4, 100, 7);
        assert_eq!(a, b);
        // One label per cluster.
        for c in 0..3 {
            let ls: Vec<usize> = (0..300)
                .filter(|i| i % 3 == c)
                .map(|i| a.labels[i])
                .collect();
            assert!(ls.iter().all(|&l| l == ls[0]));
        }
        assert!(kmeans(&[], 3, 1, 10, 0).centres.is_empty());
    }
}
