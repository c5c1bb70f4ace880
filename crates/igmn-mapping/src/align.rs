//! Matching a local map to the global one and the rigid correction that aligns them
//! (docs/mapping.md): nearest components by the Mahalanobis distance of their means under the sum
//! of their covariances, then a weighted Gauss–Newton fit of the rigid transform with each pair's
//! information matrix (R·C_l·Rᵀ + C_g)⁻¹, so that a pair of wall segments constrains the pose
//! across the wall and hardly along it.

use crate::rigid::Rigid;

/// A 2-D Gaussian of a map: mean, row-major covariance, weight (its evidence sp).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    /// Mean (m).
    pub mean: [f64; 2],
    /// Covariance, row-major (m²).
    pub cov: [f64; 4],
    /// Weight (evidence).
    pub weight: f64,
}

impl Blob {
    /// The blob moved by `t`.
    pub fn transformed(&self, t: &Rigid) -> Blob {
        let m = t.apply((self.mean[0], self.mean[1]));
        let r = t.rotation();
        // R C Rᵀ.
        let rc = mul(&r, &self.cov);
        let cov = mul(&rc, &[r[0], r[2], r[1], r[3]]);
        Blob {
            mean: [m.0, m.1],
            cov,
            weight: self.weight,
        }
    }
}

fn mul(a: &[f64; 4], b: &[f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] + a[1] * b[2],
        a[0] * b[1] + a[1] * b[3],
        a[2] * b[0] + a[3] * b[2],
        a[2] * b[1] + a[3] * b[3],
    ]
}

fn inv(a: &[f64; 4]) -> Option<[f64; 4]> {
    let det = a[0] * a[3] - a[1] * a[2];
    (det > 0.0 && det.is_finite()).then(|| [a[3] / det, -a[1] / det, -a[2] / det, a[0] / det])
}

fn add(a: &[f64; 4], b: &[f64; 4]) -> [f64; 4] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
}

fn quad(w: &[f64; 4], r: [f64; 2]) -> f64 {
    r[0] * (w[0] * r[0] + w[1] * r[1]) + r[1] * (w[2] * r[0] + w[3] * r[1])
}

/// Settings of the alignment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlignConfig {
    /// Largest squared Mahalanobis distance of a match.
    pub gate: f64,
    /// Matching rounds (re-matching after each fit).
    pub rounds: usize,
    /// Fewest matches for a correction.
    pub min_matches: usize,
    /// Largest translation of one correction (m).
    pub max_shift: f64,
    /// Largest rotation of one correction (rad).
    pub max_turn: f64,
}

impl Default for AlignConfig {
    fn default() -> Self {
        AlignConfig {
            gate: 9.0,
            rounds: 5,
            min_matches: 3,
            max_shift: 1.0,
            max_turn: 0.2,
        }
    }
}

/// The outcome of an alignment.
#[derive(Debug, Clone, PartialEq)]
pub struct Alignment {
    /// The correction (identity when refused).
    pub correction: Rigid,
    /// The global blob each local blob matched after the last round (`None`: unmatched).
    pub matches: Vec<Option<usize>>,
    /// Whether the correction was accepted (enough matches, within the limits).
    pub accepted: bool,
}

/// The global blob of smallest squared Mahalanobis distance to `l` (under the sum of the two
/// covariances) among `candidates` (ascending), if below the gate.
fn nearest(
    l: &Blob,
    global: &[Blob],
    candidates: impl Iterator<Item = usize>,
    gate: f64,
) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for j in candidates {
        let g = &global[j];
        let Some(w) = inv(&add(&l.cov, &g.cov)) else {
            continue;
        };
        let d2 = quad(&w, [l.mean[0] - g.mean[0], l.mean[1] - g.mean[1]]);
        if d2 < gate && best.is_none_or(|b| d2 < b.1) {
            best = Some((j, d2));
        }
    }
    best.map(|b| b.0)
}

/// The nearest global blob of each local one, within the gate.
pub fn match_blobs(local: &[Blob], global: &[Blob], gate: f64) -> Vec<Option<usize>> {
    local
        .iter()
        .map(|l| nearest(l, global, 0..global.len(), gate))
        .collect()
}

/// An index of blobs by the cells of a uniform grid their gate boxes cover: a point can only
/// be within the gate of a blob whose box (mean ± √(gate·C_ii) per axis) holds it, so looking
/// only at the blobs of the point's cell gives the same matches as scanning all of them.
struct Index {
    cell: f64,
    cells: crate::cellhash::CellMap<(i64, i64), Vec<usize>>,
    /// Blobs whose box spans too many cells to file: checked for every point.
    big: Vec<usize>,
}

impl Index {
    fn new(blobs: &[Blob], gate: f64) -> Index {
        // The cell: the median box half-width, at least 0.25 m.
        let mut half: Vec<f64> = blobs
            .iter()
            .map(|b| (gate * b.cov[0].max(b.cov[3])).sqrt())
            .filter(|h| h.is_finite())
            .collect();
        half.sort_by(f64::total_cmp);
        let cell = half.get(half.len() / 2).copied().unwrap_or(1.0).max(0.25);
        let mut cells: crate::cellhash::CellMap<(i64, i64), Vec<usize>> = Default::default();
        let mut big = Vec::new();
        for (j, b) in blobs.iter().enumerate() {
            let (hx, hy) = ((gate * b.cov[0]).sqrt(), (gate * b.cov[3]).sqrt());
            if !(hx.is_finite() && hy.is_finite()) {
                big.push(j);
                continue;
            }
            let lo = ((b.mean[0] - hx) / cell).floor() as i64;
            let hi = ((b.mean[0] + hx) / cell).floor() as i64;
            let lo_y = ((b.mean[1] - hy) / cell).floor() as i64;
            let hi_y = ((b.mean[1] + hy) / cell).floor() as i64;
            if (hi - lo + 1).saturating_mul(hi_y - lo_y + 1) > 400 {
                big.push(j);
                continue;
            }
            for cx in lo..=hi {
                for cy in lo_y..=hi_y {
                    cells.entry((cx, cy)).or_default().push(j);
                }
            }
        }
        Index { cell, cells, big }
    }

    /// The candidates of a point, in ascending blob order.
    fn candidates(&self, p: [f64; 2], out: &mut Vec<usize>) {
        out.clear();
        let key = (
            (p[0] / self.cell).floor() as i64,
            (p[1] / self.cell).floor() as i64,
        );
        if let Some(v) = self.cells.get(&key) {
            out.extend_from_slice(v);
        }
        out.extend_from_slice(&self.big);
        out.sort_unstable();
    }
}

/// [`match_blobs`] for points (zero covariance) through an [`Index`]: the same matches.
fn match_points(points: &[Blob], global: &[Blob], index: &Index, gate: f64) -> Vec<Option<usize>> {
    let mut cand = Vec::new();
    points
        .iter()
        .map(|l| {
            index.candidates(l.mean, &mut cand);
            nearest(l, global, cand.iter().copied(), gate)
        })
        .collect()
}

/// The rigid transform that best aligns the matched local blobs to their global partners
/// (weighted Gauss–Newton, 10 iterations at most), starting from the identity.
pub fn fit(local: &[Blob], global: &[Blob], matches: &[Option<usize>]) -> Option<Rigid> {
    let mut t = Rigid::IDENTITY;
    for _ in 0..10 {
        let (s, c) = t.theta.sin_cos();
        let mut h = [0.0f64; 9];
        let mut g = [0.0f64; 3];
        let mut any = false;
        for (l, m) in local.iter().zip(matches) {
            let Some(j) = m else { continue };
            let gb = &global[*j];
            let lt = l.transformed(&t);
            let Some(w) = inv(&add(&lt.cov, &gb.cov)) else {
                continue;
            };
            let w = w.map(|v| v * l.weight.min(gb.weight));
            let r = [lt.mean[0] - gb.mean[0], lt.mean[1] - gb.mean[1]];
            // ∂r/∂θ = R'(θ)·μ_l.
            let dth = [
                -s * l.mean[0] - c * l.mean[1],
                c * l.mean[0] - s * l.mean[1],
            ];
            // J = [dth | I] (2 × 3).
            let j = [[dth[0], 1.0, 0.0], [dth[1], 0.0, 1.0]];
            for a in 0..3 {
                let wja = [
                    w[0] * j[0][a] + w[1] * j[1][a],
                    w[2] * j[0][a] + w[3] * j[1][a],
                ];
                g[a] += wja[0] * r[0] + wja[1] * r[1];
                for b in 0..3 {
                    h[a * 3 + b] += wja[0] * j[0][b] + wja[1] * j[1][b];
                }
            }
            any = true;
        }
        if !any {
            return None;
        }
        let step = solve3(&h, &g)?;
        t = Rigid {
            theta: t.theta - step[0],
            tx: t.tx - step[1],
            ty: t.ty - step[2],
        };
        if step.iter().all(|v| v.abs() < 1e-9) {
            break;
        }
    }
    Some(t)
}

fn solve3(h: &[f64; 9], g: &[f64; 3]) -> Option<[f64; 3]> {
    let det = h[0] * (h[4] * h[8] - h[5] * h[7]) - h[1] * (h[3] * h[8] - h[5] * h[6])
        + h[2] * (h[3] * h[7] - h[4] * h[6]);
    if det.abs() <= 1e-300 || !det.is_finite() {
        return None;
    }
    let col = |k: usize| {
        let mut m = *h;
        m[k] = g[0];
        m[3 + k] = g[1];
        m[6 + k] = g[2];
        m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6])
            + m[2] * (m[3] * m[7] - m[4] * m[6])
    };
    Some([col(0) / det, col(1) / det, col(2) / det])
}

/// Matches and fits in rounds (ICP with distributions); refuses a correction with too few
/// matches or beyond the limits.
pub fn align(local: &[Blob], global: &[Blob], cfg: &AlignConfig) -> Alignment {
    rounds(local, global, cfg, |moved| {
        match_blobs(moved, global, cfg.gate)
    })
}

/// Aligns raw points (the readings of a local model) to the global map, NDT-style: each point
/// is paired with the global blob of smallest squared Mahalanobis distance under the blob's
/// covariance plus `noise²·I` (within the gate), and the rigid transform minimising
/// Σ rᵀ (C_g + noise²·I)⁻¹ r, r = R p + t − μ_g, is fitted by Gauss–Newton; in rounds, re-pairing
/// after each fit. Refused like [`align`] (with `min_matches` points).
pub fn align_points(
    points: &[(f64, f64)],
    global: &[Blob],
    noise: f64,
    cfg: &AlignConfig,
) -> Alignment {
    let n2 = noise * noise;
    let blobs: Vec<Blob> = global
        .iter()
        .map(|g| Blob {
            mean: g.mean,
            cov: [g.cov[0] + n2, g.cov[1], g.cov[2], g.cov[3] + n2],
            weight: 1.0,
        })
        .collect();
    let pts: Vec<Blob> = points
        .iter()
        .map(|p| Blob {
            mean: [p.0, p.1],
            cov: [0.0; 4],
            weight: 1.0,
        })
        .collect();
    let index = Index::new(&blobs, cfg.gate);
    rounds(&pts, &blobs, cfg, |moved| {
        match_points(moved, &blobs, &index, cfg.gate)
    })
}

/// The rounds shared by [`align`] and [`align_points`]: pair the moved local blobs with `pair`,
/// fit, compose, re-pair, until the pairs stop changing; then accept or refuse.
fn rounds(
    local: &[Blob],
    global: &[Blob],
    cfg: &AlignConfig,
    pair: impl Fn(&[Blob]) -> Vec<Option<usize>>,
) -> Alignment {
    let mut total = Rigid::IDENTITY;
    let mut moved = local.to_vec();
    let mut matches = pair(&moved);
    for _ in 0..cfg.rounds.max(1) {
        if matches.iter().flatten().count() < cfg.min_matches {
            break;
        }
        let Some(step) = fit(&moved, global, &matches) else {
            break;
        };
        total = step.compose(&total);
        moved = local.iter().map(|b| b.transformed(&total)).collect();
        let next = pair(&moved);
        let same = next == matches;
        matches = next;
        if same {
            break;
        }
    }
    let n = matches.iter().flatten().count();
    let ok = n >= cfg.min_matches
        && total.tx.hypot(total.ty) <= cfg.max_shift
        && total.theta.abs() <= cfg.max_turn;
    Alignment {
        correction: if ok { total } else { Rigid::IDENTITY },
        matches,
        accepted: ok,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_index_gives_the_same_matches_as_the_full_scan() {
        let mut seed = 1u64;
        let mut u = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let global: Vec<Blob> = (0..300)
            .map(|_| {
                let (a, l, w) = (u() * 3.0, 0.01 + u() * 2.0, 1e-4 + u() * 0.01);
                let (c, s) = (a.cos(), a.sin());
                Blob {
                    mean: [u() * 40.0, u() * 40.0],
                    cov: [
                        c * c * l + s * s * w,
                        c * s * (l - w),
                        c * s * (l - w),
                        s * s * l + c * c * w,
                    ],
                    weight: 1.0,
                }
            })
            .collect();
        let points: Vec<Blob> = (0..2000)
            .map(|_| Blob {
                mean: [u() * 40.0, u() * 40.0],
                cov: [0.0; 4],
                weight: 1.0,
            })
            .collect();
        let index = Index::new(&global, 9.0);
        let fast = match_points(&points, &global, &index, 9.0);
        assert_eq!(fast, match_blobs(&points, &global, 9.0));
        assert!(fast.iter().flatten().count() > 50);
    }

    fn blob(x: f64, y: f64, sxx: f64, syy: f64) -> Blob {
        Blob {
            mean: [x, y],
            cov: [sxx, 0.0, 0.0, syy],
            weight: 10.0,
        }
    }

    #[test]
    fn recovers_a_known_offset_of_walls_and_corners() {
        // Two walls (long thin blobs along x and along y) and a few corners.
        let global = vec![
            blob(0.0, 0.0, 1.0, 0.001),
            blob(3.0, 0.0, 1.0, 0.001),
            blob(5.0, 2.0, 0.001, 1.0),
            blob(5.0, 5.0, 0.001, 1.0),
            blob(1.0, 4.0, 0.01, 0.01),
        ];
        let truth = Rigid {
            theta: 0.03,
            tx: 0.12,
            ty: -0.08,
        };
        // The local map is the global one seen through the inverse error.
        let local: Vec<Blob> = global
            .iter()
            .map(|b| b.transformed(&truth.inverse()))
            .collect();
        let a = align(&local, &global, &AlignConfig::default());
        assert!(a.accepted);
        let c = a.correction;
        assert!((c.theta - truth.theta).abs() < 1e-6, "{c:?}");
        assert!(
            (c.tx - truth.tx).abs() < 1e-6 && (c.ty - truth.ty).abs() < 1e-6,
            "{c:?}"
        );
        // Too few matches: refused.
        let big = Rigid {
            theta: 0.0,
            tx: 0.0,
            ty: 0.0,
        };
        let far = align(&local[..2], &global, &AlignConfig::default());
        assert!(!far.accepted);
        assert_eq!(far.correction, big);
    }
}
