//! Localisation for `igmn map` and the mapping experiment (docs/mapping.md, "The trajectory"):
//! every scan is matched against the recent readings with the odometry increment as the prior;
//! scans are grouped into submaps (the paper's local models) anchored to a pose; consecutive
//! submaps are linked by their matched motion, a new submap is linked to an old one it matches
//! (a loop closure, searched within the pose uncertainty and verified by the fit), and the pose
//! graph of the submap anchors is solved by Levenberg–Marquardt. Every scan's pose is its
//! anchor's pose composed with its place in the submap.
//!
//! A scan is matched by point-to-line ICP from its odometry prior, the prior weighted by the
//! odometry's covariance; where ICP does not fit, a likelihood field of the readings —
//! exp(−d²/2σ²) with d the distance to the nearest reading, on a grid — is searched
//! exhaustively over a window around the prior and ICP starts from the best cell. Loop
//! closures search a coarser field over the pose uncertainty, then ICP; a final pass links
//! every pair of near submaps by ICP and drops the closures the others contradict. Last, every
//! scan is refined once by ICP against the readings of all the other scans at their solved
//! poses — the first scan included, which until then has only the odometry's pose (it anchors
//! the graph and is matched against nothing).

use crate::rigid::{Rigid, wrap};

/// Settings of the localisation; [`SlamConfig::default`] is what `igmn map` uses on every log.
#[derive(Debug, Clone, PartialEq)]
pub struct SlamConfig {
    /// Scans per submap.
    pub submap_scans: usize,
    /// Scans of recent readings a scan is matched against.
    pub local_scans: usize,
    /// Cell of the likelihood field (m).
    pub resolution: f64,
    /// σ of the likelihood field (m).
    pub sigma: f64,
    /// Half-width of a scan's search window around its prior (m, rad), used when ICP from the
    /// prior does not fit; it grows by `window_growth` of the odometry increment (m/m,
    /// rad/rad).
    pub window: (f64, f64),
    /// See `window`.
    pub window_growth: (f64, f64),
    /// Search steps of a scan's window (m, rad).
    pub steps: (f64, f64),
    /// Odometry's standard deviation per scan: a constant plus a fraction of the increment
    /// (m + m/m for x and y, rad + rad/rad for θ).
    pub odo_sigma: ((f64, f64), (f64, f64)),
    /// A scan's match is accepted when its fraction of fitting readings beats the prior's by
    /// this much (absolute).
    pub margin: f64,
    /// A match fits when this fraction of its readings lies within 0.1 m of a recent reading;
    /// below it the matcher searches the window.
    pub min_fit: f64,
    /// Readings kept per scan for matching (evenly spaced beams).
    pub match_points: usize,
    /// Loop closures: search submaps whose anchor lies within this distance of the new one's
    /// estimate (m), plus `loop_growth` of the path travelled since, at most `loop_max`.
    pub loop_radius: f64,
    /// See `loop_radius`.
    pub loop_growth: f64,
    /// See `loop_radius`.
    pub loop_max: f64,
    /// Half-width of a loop closure's search window in heading (rad).
    pub loop_angle: f64,
    /// The newest submaps not searched for a loop (they are linked anyway).
    pub loop_skip: usize,
    /// Old submaps tried per new submap (nearest first).
    pub loop_candidates: usize,
    /// A loop closure is accepted when this fraction of its points lies within 0.1 m of a
    /// reading of the old submaps after the fit…
    pub loop_min_score: f64,
    /// …and the walls pin its translation in every direction: the smaller over the larger
    /// eigenvalue of the fit's information at least this (a corridor's length is free).
    pub loop_min_pinned: f64,
    /// The tolerance of a loop's fit grows by this per metre from its anchor (m/m).
    pub loop_tolerance: f64,
    /// …and no pose a metre or more away scores above this fraction of the best (else the
    /// match is ambiguous).
    pub loop_max_rival: f64,
    /// …and, after the graph is solved with it, its own χ² stays below this.
    pub loop_max_chi2: f64,
    /// Standard deviations of a consecutive link (m, rad per scan of the submap).
    pub link_sigma: (f64, f64),
    /// Standard deviations of a loop link (m, rad).
    pub loop_sigma: (f64, f64),
    /// The final pass: every submap is fitted by ICP (no search) to each other submap whose
    /// anchor lies within this distance (m) at the solved poses, at most `dense_max` of them,
    /// the nearest first; the fits that pass the loop tests become links and the graph is
    /// solved again, `dense_passes` times. 0 passes: off.
    pub dense_radius: f64,
    /// See `dense_radius`.
    pub dense_max: usize,
    /// See `dense_radius`.
    pub dense_passes: usize,
    /// After each dense pass, closures whose χ² exceeds this are dropped (the worst first).
    pub link_max_chi2: f64,
    /// Odometry links: after the final pass, consecutive anchors are also linked by their
    /// odometry increment, weighted by how well odometry agrees with the solved graph (the
    /// robust spread of its residuals over all submaps), and the graph is solved again — an
    /// odometry as good as the matching pulls the trajectory towards it, a poor one hardly.
    pub odometry_links: bool,
    /// Scan refinement: once the graph is solved, every scan is fitted by ICP to the readings
    /// of all the other scans at their solved poses (a weak prior at its own pose), and moves
    /// there when the fit is at least as good and the move within `refine_gate` (m, rad);
    /// `refine_passes` times, all scans at once. 0 passes: off.
    pub refine_passes: usize,
    /// See `refine_passes`.
    pub refine_gate: (f64, f64),
}

impl Default for SlamConfig {
    fn default() -> Self {
        SlamConfig {
            submap_scans: 10,
            local_scans: 30,
            resolution: 0.1,
            sigma: 0.15,
            window: (0.3, 0.3),
            window_growth: (0.5, 0.6),
            steps: (0.1, 0.02),
            odo_sigma: ((0.1, 0.2), (0.02, 0.2)),
            margin: 0.0,
            min_fit: 0.85,
            match_points: 180,
            loop_radius: 1.5,
            loop_growth: 0.02,
            loop_max: 4.0,
            loop_angle: 0.3,
            loop_skip: 6,
            loop_candidates: 3,
            loop_min_score: 0.5,
            loop_max_rival: 0.85,
            loop_tolerance: 0.015,
            loop_min_pinned: 0.12,
            loop_max_chi2: 1000.0,
            link_sigma: (0.02, 0.005),
            loop_sigma: (0.05, 0.01),
            dense_radius: 8.0,
            dense_max: 12,
            dense_passes: 2,
            link_max_chi2: 30.0,
            odometry_links: true,
            refine_passes: 1,
            refine_gate: (0.3, 0.05),
        }
    }
}

impl SlamConfig {
    /// The information (1/σ²) of a loop link's x, y and θ.
    pub fn loop_info(&self) -> [f64; 3] {
        let t = 1.0 / self.loop_sigma.0.powi(2);
        [t, t, 1.0 / self.loop_sigma.1.powi(2)]
    }
}

/// A likelihood field over a grid: exp(−d²/2σ²), d the distance to the nearest point (within
/// 3σ; 0 beyond).
#[derive(Debug, Clone)]
pub struct Field {
    origin: (f64, f64),
    res: f64,
    w: usize,
    h: usize,
    v: Vec<f32>,
}

impl Field {
    /// The field of `points` (world frame).
    pub fn new(points: &[(f64, f64)], res: f64, sigma: f64) -> Field {
        let r = 3.0 * sigma;
        let (mut lo, mut hi) = ((f64::MAX, f64::MAX), (f64::MIN, f64::MIN));
        for p in points {
            lo = (lo.0.min(p.0), lo.1.min(p.1));
            hi = (hi.0.max(p.0), hi.1.max(p.1));
        }
        if points.is_empty() {
            lo = (0.0, 0.0);
            hi = (0.0, 0.0);
        }
        let origin = (lo.0 - r - res, lo.1 - r - res);
        let w = (((hi.0 - lo.0) + 2.0 * r) / res).ceil() as usize + 3;
        let h = (((hi.1 - lo.1) + 2.0 * r) / res).ceil() as usize + 3;
        let mut v = vec![0.0f32; w * h];
        let k = (r / res).ceil() as isize;
        let inv = 1.0 / (2.0 * sigma * sigma);
        // The kernel of a point at a cell's centre (the point is snapped to its cell: the
        // field is for a search followed by ICP, half a cell is within its reach).
        let side = (2 * k + 1) as usize;
        let kernel: Vec<f32> = (0..side * side)
            .map(|c| {
                let (dx, dy) = ((c % side) as f64 - k as f64, (c / side) as f64 - k as f64);
                (-(dx * dx + dy * dy) * res * res * inv).exp() as f32
            })
            .collect();
        // One point per cell is stamped (the others of the cell would add nothing).
        let mut seen = vec![false; w * h];
        for p in points {
            let cx = ((p.0 - origin.0) / res) as isize;
            let cy = ((p.1 - origin.1) / res) as isize;
            let c = cy as usize * w + cx as usize;
            if seen[c] {
                continue;
            }
            seen[c] = true;
            for dy in -k..=k {
                let y = cy + dy;
                if y < 0 || y >= h as isize {
                    continue;
                }
                let row = &kernel[((dy + k) as usize) * side..((dy + k) as usize + 1) * side];
                for dx in -k..=k {
                    let x = cx + dx;
                    if x < 0 || x >= w as isize {
                        continue;
                    }
                    let val = row[(dx + k) as usize];
                    let cell = &mut v[y as usize * w + x as usize];
                    if val > *cell {
                        *cell = val;
                    }
                }
            }
        }
        Field {
            origin,
            res,
            w,
            h,
            v,
        }
    }

    fn at(&self, x: isize, y: isize) -> f64 {
        if x < 0 || y < 0 || x >= self.w as isize || y >= self.h as isize {
            0.0
        } else {
            self.v[y as usize * self.w + x as usize] as f64
        }
    }

    /// The field at a point, nearest cell.
    pub fn nearest(&self, p: (f64, f64)) -> f64 {
        let x = ((p.0 - self.origin.0) / self.res).floor() as isize;
        let y = ((p.1 - self.origin.1) / self.res).floor() as isize;
        self.at(x, y)
    }

    /// Mean field value of `points` (robot frame) placed at `pose`.
    pub fn score(&self, pose: &Rigid, points: &[(f64, f64)]) -> f64 {
        if points.is_empty() {
            return 0.0;
        }
        points
            .iter()
            .map(|&p| self.nearest(pose.apply(p)))
            .sum::<f64>()
            / points.len() as f64
    }
}

/// Reference points with their normals and a hash grid for nearest-neighbour queries: the
/// point-to-line ICP that refines a correlative match.
#[derive(Debug, Clone)]
pub struct Cloud {
    pts: Vec<(f64, f64)>,
    normals: Vec<Option<(f64, f64)>>,
    cell: f64,
    grid: crate::cellhash::CellMap<(i64, i64), Vec<u32>>,
    /// The scan each point came from ([`Cloud::of_scans`]; empty for other clouds), so that a
    /// scan can be matched against the others without its own readings.
    owners: Vec<u32>,
}

impl Cloud {
    /// The cloud of `points` (world frame) with their `normals` (world frame).
    pub fn oriented(points: Vec<(f64, f64)>, normals: Vec<Option<(f64, f64)>>, cell: f64) -> Cloud {
        let mut grid: crate::cellhash::CellMap<(i64, i64), Vec<u32>> = Default::default();
        for (i, p) in points.iter().enumerate() {
            let key = ((p.0 / cell).floor() as i64, (p.1 / cell).floor() as i64);
            grid.entry(key).or_default().push(i as u32);
        }
        Cloud {
            pts: points,
            normals,
            cell,
            grid,
            owners: Vec::new(),
        }
    }

    /// The cloud of `scans` placed at `poses` (normals turned with them).
    pub fn of_scans<'a>(
        scans: impl IntoIterator<Item = (&'a ScanPoints, Rigid)>,
        cell: f64,
    ) -> Cloud {
        let (mut pts, mut normals, mut owners) = (Vec::new(), Vec::new(), Vec::new());
        for (k, (s, pose)) in scans.into_iter().enumerate() {
            let r = pose.rotation();
            for (p, n) in s.points.iter().zip(&s.normals) {
                pts.push(pose.apply(*p));
                normals.push(n.map(|n| (r[0] * n.0 + r[1] * n.1, r[2] * n.0 + r[3] * n.1)));
                owners.push(k as u32);
            }
        }
        let mut c = Cloud::oriented(pts, normals, cell);
        c.owners = owners;
        c
    }

    /// The cloud of `points` (world frame); normals from the neighbours within `radius`.
    pub fn new(points: &[(f64, f64)], cell: f64, radius: f64) -> Cloud {
        let mut c = Cloud::oriented(points.to_vec(), Vec::new(), cell);
        c.normals = points
            .iter()
            .map(|&p| {
                let nb: Vec<(f64, f64)> = c.within(p, radius).iter().map(|&j| c.pts[j]).collect();
                line_normal(&nb)
            })
            .collect();
        c
    }

    /// All points of the cloud.
    pub fn points(&self) -> &[(f64, f64)] {
        &self.pts
    }

    /// Fraction of `points` (robot frame) placed at `pose` that lie within `inlier` of a
    /// reference point, the tolerance growing by `per_m` per metre of range (the beams and the
    /// reference thin out with range).
    pub fn inliers(&self, pose: &Rigid, points: &[(f64, f64)], inlier: f64, per_m: f64) -> f64 {
        self.inliers_without(pose, points, inlier, per_m, None)
    }

    /// [`Cloud::inliers`] without the readings of scan `skip` (its place in
    /// [`Cloud::of_scans`]).
    fn inliers_without(
        &self,
        pose: &Rigid,
        points: &[(f64, f64)],
        inlier: f64,
        per_m: f64,
        skip: Option<u32>,
    ) -> f64 {
        let hits = points
            .iter()
            .filter(|&&p| {
                let tol = inlier + per_m * p.0.hypot(p.1);
                self.nearest_without(pose.apply(p), tol, skip).is_some()
            })
            .count();
        hits as f64 / points.len().max(1) as f64
    }

    fn within(&self, p: (f64, f64), r: f64) -> Vec<usize> {
        let (cx, cy) = (
            (p.0 / self.cell).floor() as i64,
            (p.1 / self.cell).floor() as i64,
        );
        let k = (r / self.cell).ceil() as i64;
        let mut out = Vec::new();
        for dx in -k..=k {
            for dy in -k..=k {
                if let Some(v) = self.grid.get(&(cx + dx, cy + dy)) {
                    for &j in v {
                        let q = self.pts[j as usize];
                        if (q.0 - p.0).powi(2) + (q.1 - p.1).powi(2) <= r * r {
                            out.push(j as usize);
                        }
                    }
                }
            }
        }
        out
    }

    fn nearest_without(&self, p: (f64, f64), r: f64, skip: Option<u32>) -> Option<(usize, f64)> {
        let (cx, cy) = (
            (p.0 / self.cell).floor() as i64,
            (p.1 / self.cell).floor() as i64,
        );
        let k = (r / self.cell).ceil() as i64;
        let mut best: Option<(usize, f64)> = None;
        for dx in -k..=k {
            for dy in -k..=k {
                if let Some(v) = self.grid.get(&(cx + dx, cy + dy)) {
                    for &j in v {
                        if skip.is_some_and(|o| self.owners.get(j as usize) == Some(&o)) {
                            continue;
                        }
                        let q = self.pts[j as usize];
                        let d2 = (q.0 - p.0).powi(2) + (q.1 - p.1).powi(2);
                        if d2 <= r * r && best.is_none_or(|b| d2 < b.1) {
                            best = Some((j as usize, d2));
                        }
                    }
                }
            }
        }
        best
    }

    /// Point-to-line ICP from `start`: each point's nearest reference within `max_d` (with a
    /// normal) pulls along that normal (σ 5 cm, Huber weight beyond half the gate); `prior`, a
    /// pose with the information (1/σ²) of x, y and θ, pulls towards itself, so directions the
    /// walls leave free (a corridor's length) stay where the prior puts them. A few
    /// Gauss–Newton steps with the gate shrinking. Returns (pose, fraction of points within
    /// `inlier` of a reference point, how well the walls pin the translation: the smaller over
    /// the larger eigenvalue of its information, near 0 in a corridor).
    pub fn icp(
        &self,
        points: &[(f64, f64)],
        start: Rigid,
        max_d: f64,
        inlier: f64,
        prior: Option<(&Rigid, [f64; 3])>,
    ) -> (Rigid, f64, f64) {
        self.icp_without(points, start, max_d, inlier, prior, None)
    }

    /// [`Cloud::icp`] without the readings of scan `skip` (its place in [`Cloud::of_scans`]).
    fn icp_without(
        &self,
        points: &[(f64, f64)],
        start: Rigid,
        max_d: f64,
        inlier: f64,
        prior: Option<(&Rigid, [f64; 3])>,
        skip: Option<u32>,
    ) -> (Rigid, f64, f64) {
        const POINT_INFO: f64 = 1.0 / (0.05 * 0.05);
        let mut t = start;
        let mut gate = max_d;
        let mut pinned = 0.0;
        for _ in 0..15 {
            let mut h = [0.0f64; 9];
            let mut g = [0.0f64; 3];
            let mut used = 0;
            let (sn, cs) = t.theta.sin_cos();
            for &p in points {
                let q = t.apply(p);
                let Some((j, _)) = self.nearest_without(q, gate, skip) else {
                    continue;
                };
                let Some(n) = self.normals[j] else { continue };
                let r = (q.0 - self.pts[j].0) * n.0 + (q.1 - self.pts[j].1) * n.1;
                // d(Tp)/dθ = (−s·x − c·y, c·x − s·y).
                let dq = (-sn * p.0 - cs * p.1, cs * p.0 - sn * p.1);
                let jac = [n.0, n.1, n.0 * dq.0 + n.1 * dq.1];
                let w = POINT_INFO
                    * if r.abs() < 0.5 * gate {
                        1.0
                    } else {
                        0.5 * gate / r.abs()
                    };
                for a in 0..3 {
                    g[a] -= w * jac[a] * r;
                    for b in 0..3 {
                        h[a * 3 + b] += w * jac[a] * jac[b];
                    }
                }
                used += 1;
            }
            if used < 10 {
                break;
            }
            let (a, b, c) = (h[0], h[1], h[4]);
            let disc = ((0.5 * (a - c)).powi(2) + b * b).sqrt();
            let (l1, l2) = (0.5 * (a + c) + disc, 0.5 * (a + c) - disc);
            pinned = if l1 > 0.0 { (l2 / l1).max(0.0) } else { 0.0 };
            if let Some((p, info)) = prior {
                let e = [t.tx - p.tx, t.ty - p.ty, wrap(t.theta - p.theta)];
                for a in 0..3 {
                    h[a * 4] += info[a];
                    g[a] -= info[a] * e[a];
                }
            }
            for a in 0..3 {
                h[a * 4] += 1e-9 + 1e-6 * h[a * 4];
            }
            let Some(step) = solve3(&h, &g) else { break };
            t = Rigid {
                tx: t.tx + step[0],
                ty: t.ty + step[1],
                theta: wrap(t.theta + step[2]),
            };
            gate = (gate * 0.7).max(2.0 * inlier);
            if step[0].abs() + step[1].abs() < 1e-5 && step[2].abs() < 1e-6 {
                break;
            }
        }
        (
            t,
            self.inliers_without(&t, points, inlier, 0.0, skip),
            pinned,
        )
    }
}

/// An exhaustive search of the poses on a grid around `prior` (half-widths `window`, steps
/// `steps`) for the best mean field value of `points` (robot frame), also returning the best
/// score among poses more than `apart` (m) or `apart / 4` (rad) from the best one: a rival
/// nearly as good means the match is ambiguous (a corridor like another). Returns (pose,
/// score, rival's score).
pub fn search_with_rival(
    field: &Field,
    points: &[(f64, f64)],
    prior: &Rigid,
    window: (f64, f64),
    steps: (f64, f64),
    apart: f64,
) -> (Rigid, f64, f64) {
    let nt = (window.1 / steps.1).round() as i64;
    let nxy = (window.0 / steps.0).round() as i64;
    let mut all = Vec::new();
    let mut rotated = vec![(0.0, 0.0); points.len()];
    for it in -nt..=nt {
        let th = prior.theta + it as f64 * steps.1;
        let (s, c) = th.sin_cos();
        for (r, p) in rotated.iter_mut().zip(points) {
            *r = (c * p.0 - s * p.1, s * p.0 + c * p.1);
        }
        for ix in -nxy..=nxy {
            for iy in -nxy..=nxy {
                let (tx, ty) = (
                    prior.tx + ix as f64 * steps.0,
                    prior.ty + iy as f64 * steps.0,
                );
                let sc = rotated
                    .iter()
                    .map(|r| field.nearest((r.0 + tx, r.1 + ty)))
                    .sum::<f64>()
                    / points.len().max(1) as f64;
                all.push((Rigid { theta: th, tx, ty }, sc));
            }
        }
    }
    let Some(&(best, sc)) = all.iter().max_by(|a, b| a.1.total_cmp(&b.1)) else {
        return (*prior, 0.0, 0.0);
    };
    let rival = all
        .iter()
        .filter(|(t, _)| {
            (t.tx - best.tx).hypot(t.ty - best.ty) > apart
                || wrap(t.theta - best.theta).abs() > apart / 4.0
        })
        .map(|x| x.1)
        .fold(0.0, f64::max);
    (best, sc, rival)
}

/// Solves a symmetric 3 × 3 system (Cramer's rule); `None` if singular.
fn solve3(h: &[f64; 9], g: &[f64; 3]) -> Option<[f64; 3]> {
    let det = |m: &[f64; 9]| {
        m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6])
            + m[2] * (m[3] * m[7] - m[4] * m[6])
    };
    let d = det(h);
    if d.abs() <= 1e-300 || !d.is_finite() {
        return None;
    }
    let mut out = [0.0; 3];
    for (c, o) in out.iter_mut().enumerate() {
        let mut m = *h;
        for r in 0..3 {
            m[r * 3 + c] = g[r];
        }
        *o = det(&m) / d;
    }
    Some(out)
}

/// One edge of the pose graph: the measured pose of node `to` in the frame of node `from`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Link {
    /// From node.
    pub from: usize,
    /// To node.
    pub to: usize,
    /// Measured relative pose.
    pub rel: Rigid,
    /// Information (1/σ²) of x, y, θ.
    pub info: [f64; 3],
    /// A loop closure (not a consecutive link).
    pub closure: bool,
}

/// Solves the pose graph by Levenberg–Marquardt (node 0 fixed), dense normal equations
/// through faer's Cholesky: returns the optimised poses.
pub fn optimise(nodes: &[Rigid], links: &[Link], iterations: usize) -> Vec<Rigid> {
    use faer::Side;
    use faer::linalg::solvers::Solve;
    let n = nodes.len();
    if n < 2 {
        return nodes.to_vec();
    }
    let mut x: Vec<Rigid> = nodes.to_vec();
    let cost = |x: &[Rigid]| graph_cost(x, links);
    let mut lambda = 1e-4;
    let mut c = cost(&x);
    let m = 3 * (n - 1);
    for _ in 0..iterations {
        let mut h = faer::Mat::<f64>::zeros(m, m);
        let mut g = faer::Mat::<f64>::zeros(m, 1);
        for l in links {
            let (a, b) = (&x[l.from], &x[l.to]);
            let e = residual(a, b, &l.rel);
            let (ja, jb) = jacobians(a, b, &l.rel);
            let blocks = [(l.from, &ja), (l.to, &jb)];
            for &(i, ji) in &blocks {
                if i == 0 {
                    continue;
                }
                let oi = 3 * (i - 1);
                for r in 0..3 {
                    for (k, &inf) in l.info.iter().enumerate() {
                        g[(oi + r, 0)] -= ji[k][r] * inf * e[k];
                    }
                }
                for &(j, jj) in &blocks {
                    if j == 0 {
                        continue;
                    }
                    let oj = 3 * (j - 1);
                    for r in 0..3 {
                        for s in 0..3 {
                            let v: f64 = (0..3).map(|k| ji[k][r] * l.info[k] * jj[k][s]).sum();
                            h[(oi + r, oj + s)] += v;
                        }
                    }
                }
            }
        }
        let mut improved = false;
        for _ in 0..8 {
            let mut hl = h.clone();
            for d in 0..m {
                hl[(d, d)] += lambda * (1.0 + h[(d, d)]);
            }
            let Ok(llt) = hl.llt(Side::Lower) else {
                lambda *= 10.0;
                continue;
            };
            let dx = llt.solve(&g);
            let mut cand = x.clone();
            for i in 1..n {
                let o = 3 * (i - 1);
                cand[i] = Rigid {
                    tx: x[i].tx + dx[(o, 0)],
                    ty: x[i].ty + dx[(o + 1, 0)],
                    theta: wrap(x[i].theta + dx[(o + 2, 0)]),
                };
            }
            let cc = cost(&cand);
            if cc < c {
                x = cand;
                c = cc;
                lambda = (lambda / 10.0).max(1e-9);
                improved = true;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    x
}

/// The cost of a pose graph: Σ over links of the residual's squares weighted by the
/// information (a χ²).
pub fn graph_cost(nodes: &[Rigid], links: &[Link]) -> f64 {
    links
        .iter()
        .map(|l| {
            let e = residual(&nodes[l.from], &nodes[l.to], &l.rel);
            l.info[0] * e[0] * e[0] + l.info[1] * e[1] * e[1] + l.info[2] * e[2] * e[2]
        })
        .sum()
}

/// The residual of a link: the measured relative pose against the estimate's, in the frame of
/// `a` (x, y, θ).
fn residual(a: &Rigid, b: &Rigid, rel: &Rigid) -> [f64; 3] {
    let est = a.inverse().compose(b);
    [
        est.tx - rel.tx,
        est.ty - rel.ty,
        wrap(est.theta - rel.theta),
    ]
}

/// Jacobians of [`residual`] with respect to the poses (x, y, θ) of `a` and of `b`; rows are
/// the residual's components.
fn jacobians(a: &Rigid, b: &Rigid, _rel: &Rigid) -> ([[f64; 3]; 3], [[f64; 3]; 3]) {
    let (s, c) = a.theta.sin_cos();
    let (dx, dy) = (b.tx - a.tx, b.ty - a.ty);
    // est.t = Rᵀ(a)·(t_b − t_a); est.θ = θ_b − θ_a.
    let ja = [
        [-c, -s, -s * dx + c * dy],
        [s, -c, -c * dx - s * dy],
        [0.0, 0.0, -1.0],
    ];
    let jb = [[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]];
    (ja, jb)
}

/// A scan: its odometry pose, its readings in the robot frame (no-returns already removed)
/// and the normal of each reading's wall where its neighbours along the scan form a line.
#[derive(Debug, Clone)]
pub struct ScanPoints {
    /// Dead-reckoning pose.
    pub odom: Rigid,
    /// Readings (robot frame, sensor offset applied), in beam order.
    pub points: Vec<(f64, f64)>,
    normals: Vec<Option<(f64, f64)>>,
}

impl ScanPoints {
    /// A scan of `points` (robot frame, beam order) taken at `odom`.
    pub fn new(odom: Rigid, points: Vec<(f64, f64)>) -> ScanPoints {
        let normals = scan_normals(&points, 0.3);
        ScanPoints {
            odom,
            points,
            normals,
        }
    }

    /// The normals of the readings (robot frame; `None` where the neighbours are no line).
    pub fn normals(&self) -> &[Option<(f64, f64)>] {
        &self.normals
    }
}

/// The normal of each point from its neighbours along the scan (up to three beams each side,
/// within `radius`): the direction of least spread, if the spread is line-like.
fn scan_normals(points: &[(f64, f64)], radius: f64) -> Vec<Option<(f64, f64)>> {
    let n = points.len();
    (0..n)
        .map(|i| {
            let p = points[i];
            let nb: Vec<(f64, f64)> = points[i.saturating_sub(3)..(i + 4).min(n)]
                .iter()
                .copied()
                .filter(|q| (q.0 - p.0).powi(2) + (q.1 - p.1).powi(2) <= radius * radius)
                .collect();
            line_normal(&nb)
        })
        .collect()
}

/// The normal of a set of points if they lie along a line (smaller spread ≤ 0.2 × larger).
fn line_normal(nb: &[(f64, f64)]) -> Option<(f64, f64)> {
    if nb.len() < 3 {
        return None;
    }
    let k = nb.len() as f64;
    let mx = nb.iter().map(|q| q.0).sum::<f64>() / k;
    let my = nb.iter().map(|q| q.1).sum::<f64>() / k;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for q in nb {
        let (dx, dy) = (q.0 - mx, q.1 - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    let tr = sxx + syy;
    let det = sxx * syy - sxy * sxy;
    let disc = (0.25 * tr * tr - det).max(0.0).sqrt();
    let (l1, l2) = (0.5 * tr + disc, 0.5 * tr - disc);
    if l1 <= 0.0 || l2 > 0.2 * l1 {
        return None;
    }
    // (sxy, l2 − sxx) is an eigenvector of l2.
    let (a, b) = if sxy.abs() > 1e-12 {
        (sxy, l2 - sxx)
    } else if sxx < syy {
        (1.0, 0.0)
    } else {
        (0.0, 1.0)
    };
    let h = a.hypot(b);
    Some((a / h, b / h))
}

/// What the localisation gave.
#[derive(Debug, Clone)]
pub struct Localised {
    /// The pose of every scan (after the refinement, `SlamConfig::refine_passes`).
    pub poses: Vec<Rigid>,
    /// Scans whose match was accepted / fell back to the odometry prior.
    pub accepted: usize,
    /// See `accepted`.
    pub rejected: usize,
    /// Loop closures added.
    pub loop_closures: usize,
    /// Candidate loop closures refused by the fit.
    pub loops_refused: usize,
    /// Links the final dense pass added (between near submaps, by ICP).
    pub dense_links: usize,
    /// Closures dropped afterwards because the others contradict them.
    pub closures_dropped: usize,
    /// The odometry's σ per submap (m, rad) its links were weighted by, estimated from its
    /// residuals against the solved graph (`None`: no odometry links).
    pub odometry_sigma: Option<(f64, f64)>,
    /// Scans the last refinement pass moved (`SlamConfig::refine_passes`).
    pub refined: usize,
    /// The submap of every scan and each submap's anchor pose as the pose graph solved it
    /// (before the refinement: a refined scan's pose need not be its anchor composed with its
    /// place in the submap).
    pub submap_of: Vec<usize>,
    /// See `submap_of`.
    pub anchors: Vec<Rigid>,
    /// The links of the pose graph.
    pub links: Vec<Link>,
    /// Seconds per scan of the matching (median).
    pub median_scan_ms: f64,
}

fn evenly(points: &[(f64, f64)], k: usize) -> Vec<(f64, f64)> {
    if points.len() <= k || k == 0 {
        return points.to_vec();
    }
    (0..k).map(|i| points[i * points.len() / k]).collect()
}

/// Localises a sequence of scans (see the module's documentation).
pub fn localise(scans: &[ScanPoints], cfg: &SlamConfig) -> Localised {
    let n = scans.len();
    let mut poses: Vec<Rigid> = Vec::with_capacity(n);
    let (mut accepted, mut rejected) = (0, 0);
    let mut times = Vec::with_capacity(n);
    // Submaps: anchor (current estimate), the scans' poses in the anchor frame.
    let mut anchors: Vec<Rigid> = Vec::new();
    let mut rel: Vec<Rigid> = Vec::with_capacity(n);
    let mut submap_of: Vec<usize> = Vec::with_capacity(n);
    let mut links: Vec<Link> = Vec::new();
    let (mut loop_closures, mut loops_refused) = (0, 0);
    let mut path = vec![0.0f64];
    for i in 0..n {
        let t0 = std::time::Instant::now();
        let pose = if i == 0 {
            scans[0].odom
        } else {
            let inc = scans[i - 1].odom.inverse().compose(&scans[i].odom);
            let prior = poses[i - 1].compose(&inc);
            let from = i.saturating_sub(cfg.local_scans);
            let cloud = Cloud::of_scans(
                scans[from..i].iter().zip(poses[from..i].iter().copied()),
                0.25,
            );
            let mine = evenly(&scans[i].points, cfg.match_points);
            let (dt, dr) = (inc.tx.hypot(inc.ty), inc.theta.abs());
            let st = cfg.odo_sigma.0.0 + cfg.odo_sigma.0.1 * dt;
            let sr = cfg.odo_sigma.1.0 + cfg.odo_sigma.1.1 * dr;
            let info = [1.0 / (st * st), 1.0 / (st * st), 1.0 / (sr * sr)];
            let at_prior = cloud.inliers(&prior, &mine, 0.1, 0.0);
            let (mut m, mut fit, _) = cloud.icp(&mine, prior, 0.5, 0.1, Some((&prior, info)));
            let window = (
                cfg.window.0 + cfg.window_growth.0 * dt,
                cfg.window.1 + cfg.window_growth.1 * dr,
            );
            if fit < cfg.min_fit {
                // ICP from the prior found no fit: search the window on the likelihood field.
                // Within 25 m of the prior only (far readings would stretch the grid and add
                // little to a search of a few decimetres).
                let reach = 25.0f64;
                let near: Vec<(f64, f64)> = cloud
                    .points()
                    .iter()
                    .copied()
                    .filter(|q| (q.0 - prior.tx).hypot(q.1 - prior.ty) <= reach + window.0)
                    .collect();
                let close: Vec<(f64, f64)> = mine
                    .iter()
                    .copied()
                    .filter(|q| q.0.hypot(q.1) <= reach)
                    .collect();
                let field = Field::new(&near, cfg.resolution, cfg.sigma);
                let (coarse, _, _) =
                    search_with_rival(&field, &close, &prior, window, cfg.steps, f64::INFINITY);
                let (m2, fit2, _) = cloud.icp(&mine, coarse, 0.3, 0.1, Some((&prior, info)));
                if fit2 > fit {
                    (m, fit) = (m2, fit2);
                }
            }
            let d = (m.tx - prior.tx).hypot(m.ty - prior.ty);
            let da = wrap(m.theta - prior.theta).abs();
            // The gate: within the window of the odometry prior, and a fit better than the
            // prior's.
            if fit >= at_prior + cfg.margin
                && fit > 0.0
                && d <= window.0 * 1.5
                && da <= window.1 * 1.5
            {
                accepted += 1;
                m
            } else {
                rejected += 1;
                prior
            }
        };
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        if i > 0 {
            let step = (pose.tx - poses[i - 1].tx).hypot(pose.ty - poses[i - 1].ty);
            path.push(path[i - 1] + step);
        }
        poses.push(pose);
        // A new submap every `submap_scans`.
        if i % cfg.submap_scans.max(1) == 0 {
            let k = anchors.len();
            anchors.push(pose);
            if k > 0 {
                let prev = anchors[k - 1];
                let scans_in = cfg.submap_scans as f64;
                links.push(Link {
                    from: k - 1,
                    to: k,
                    rel: prev.inverse().compose(&pose),
                    info: [
                        1.0 / (cfg.link_sigma.0.powi(2) * scans_in),
                        1.0 / (cfg.link_sigma.0.powi(2) * scans_in),
                        1.0 / (cfg.link_sigma.1.powi(2) * scans_in),
                    ],
                    closure: false,
                });
                // The submap just completed (k − 1) looks for a loop.
                let found = close_loop(k - 1, &anchors, &rel, &submap_of, scans, &path, cfg);
                for link in found.candidates {
                    let before = graph_cost(&anchors, &links);
                    links.push(link);
                    let opt = optimise(&anchors, &links, 20);
                    // What the closure costs the graph: a loop that agrees with the chain of
                    // matches adds little; an alias (a corridor like another) bends it.
                    let chi2 = graph_cost(&opt, &links) - before;
                    if chi2 > cfg.loop_max_chi2 {
                        links.pop();
                        loops_refused += 1;
                        continue;
                    }
                    loop_closures += 1;
                    anchors = opt;
                    for (j, p) in poses.iter_mut().enumerate().take(i) {
                        *p = anchors[submap_of[j]].compose(&rel[j]);
                    }
                    // The newest anchor was the pose of this scan.
                    poses[i] = anchors[anchors.len() - 1];
                    break;
                }
                loops_refused += found.refused;
            }
        }
        let k = anchors.len() - 1;
        submap_of.push(k);
        rel.push(anchors[k].inverse().compose(&poses[i]));
    }
    let (mut dropped, mut dense_links) = (0usize, 0usize);
    for _ in 0..cfg.dense_passes {
        let added = densify(&anchors, &rel, &submap_of, scans, &links, cfg);
        if added.is_empty() {
            break;
        }
        dense_links += added.len();
        links.extend(added);
        anchors = optimise(&anchors, &links, 30);
        // A closure the others contradict (its χ² far above its 3 degrees of freedom) is an
        // alias that slipped through: drop the worst and solve again, while there is one.
        for _ in 0..10 {
            let worst = links
                .iter()
                .enumerate()
                .filter(|(_, l)| l.closure)
                .map(|(j, l)| {
                    let e = residual(&anchors[l.from], &anchors[l.to], &l.rel);
                    (j, (0..3).map(|c| l.info[c] * e[c] * e[c]).sum::<f64>())
                })
                .max_by(|a, b| a.1.total_cmp(&b.1));
            match worst {
                Some((j, chi2)) if chi2 > cfg.link_max_chi2 => {
                    links.remove(j);
                    dropped += 1;
                    anchors = optimise(&anchors, &links, 30);
                }
                _ => break,
            }
        }
    }
    let mut odometry_sigma = None;
    if cfg.odometry_links && anchors.len() > 2 {
        // The scan of each anchor (the first of its submap).
        let mut first = vec![usize::MAX; anchors.len()];
        for (j, &s) in submap_of.iter().enumerate() {
            first[s] = first[s].min(j);
        }
        let odo: Vec<Rigid> = (1..anchors.len())
            .map(|k| {
                scans[first[k - 1]]
                    .odom
                    .inverse()
                    .compose(&scans[first[k]].odom)
            })
            .collect();
        let (mut rt, mut rr): (Vec<f64>, Vec<f64>) = odo
            .iter()
            .enumerate()
            .map(|(k, o)| {
                let e = residual(&anchors[k], &anchors[k + 1], o);
                (e[0] * e[0] + e[1] * e[1], e[2] * e[2])
            })
            .unzip();
        rt.sort_by(f64::total_cmp);
        rr.sort_by(f64::total_cmp);
        // Medians of χ²₂ (2 ln 2) and of χ²₁ (0.455): σ per axis; floors of 1 mm, 0.1 mrad.
        let st = (rt[rt.len() / 2] / (2.0 * std::f64::consts::LN_2))
            .sqrt()
            .max(1e-3);
        let sr = (rr[rr.len() / 2] / 0.455).sqrt().max(1e-4);
        if st.is_finite() && sr.is_finite() {
            odometry_sigma = Some((st, sr));
            for (k, o) in odo.into_iter().enumerate() {
                links.push(Link {
                    from: k,
                    to: k + 1,
                    rel: o,
                    info: [1.0 / (st * st), 1.0 / (st * st), 1.0 / (sr * sr)],
                    closure: false,
                });
            }
            anchors = optimise(&anchors, &links, 30);
        }
    }
    for (j, p) in poses.iter_mut().enumerate() {
        *p = anchors[submap_of[j]].compose(&rel[j]);
    }
    let mut refined = 0;
    for _ in 0..cfg.refine_passes {
        refined = refine_scans(scans, &mut poses, cfg);
    }
    times.sort_by(|a, b| a.total_cmp(b));
    Localised {
        poses,
        accepted,
        rejected,
        loop_closures,
        loops_refused,
        dense_links,
        closures_dropped: dropped,
        odometry_sigma,
        refined,
        submap_of,
        anchors,
        links,
        median_scan_ms: times.get(times.len() / 2).copied().unwrap_or(0.0),
    }
}

/// One refinement pass (`SlamConfig::refine_passes`): every scan fitted by ICP (gate 0.2 m) to
/// the readings of all the others at their current poses, with the odometry's constant σ
/// (`SlamConfig::odo_sigma`) as a prior at its own pose, and all moved at once (each fit reads
/// the poses before the pass, so the result does not depend on the order or the threads);
/// returns how many moved.
fn refine_scans(scans: &[ScanPoints], poses: &mut [Rigid], cfg: &SlamConfig) -> usize {
    use rayon::prelude::*;
    let cloud = Cloud::of_scans(scans.iter().zip(poses.iter().copied()), 0.25);
    let (st, sr) = (cfg.odo_sigma.0.0, cfg.odo_sigma.1.0);
    let info = [1.0 / (st * st), 1.0 / (st * st), 1.0 / (sr * sr)];
    let moved: Vec<Option<Rigid>> = scans
        .par_iter()
        .zip(poses.par_iter())
        .enumerate()
        .map(|(i, (s, &at))| {
            let mine = evenly(&s.points, cfg.match_points);
            let skip = Some(i as u32);
            let before = cloud.inliers_without(&at, &mine, 0.1, 0.0, skip);
            let (m, fit, _) = cloud.icp_without(&mine, at, 0.2, 0.1, Some((&at, info)), skip);
            let d = (m.tx - at.tx).hypot(m.ty - at.ty);
            let da = wrap(m.theta - at.theta).abs();
            (fit >= before && fit > 0.0 && d <= cfg.refine_gate.0 && da <= cfg.refine_gate.1)
                .then_some(m)
        })
        .collect();
    let mut n = 0;
    for (p, m) in poses.iter_mut().zip(moved) {
        if let Some(m) = m {
            *p = m;
            n += 1;
        }
    }
    n
}

/// The readings of the scans `members` of one submap in its anchor frame (`match_points / 2`
/// per scan, evenly spaced beams).
fn submap_points(
    members: impl IntoIterator<Item = usize>,
    scans: &[ScanPoints],
    rel: &[Rigid],
    cfg: &SlamConfig,
) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for j in members {
        out.extend(
            evenly(&scans[j].points, cfg.match_points / 2)
                .iter()
                .map(|&q| rel[j].apply(q)),
        );
    }
    out
}

/// The links of the final pass (see [`SlamConfig::dense_radius`]): ICP of each submap's points
/// against the readings of each near submap (with its neighbours), from the solved relative
/// pose, kept if it fits, the walls pin it, and the pair is not linked yet.
fn densify(
    anchors: &[Rigid],
    rel: &[Rigid],
    submap_of: &[usize],
    scans: &[ScanPoints],
    links: &[Link],
    cfg: &SlamConfig,
) -> Vec<Link> {
    let k = anchors.len();
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); k];
    for (j, &s) in submap_of.iter().enumerate() {
        members[s].push(j);
    }
    let linked: std::collections::HashSet<(usize, usize)> = links
        .iter()
        .map(|l| (l.from.min(l.to), l.from.max(l.to)))
        .collect();
    let mut out = Vec::new();
    // The cloud of each old submap with its neighbours, in its anchor's frame.
    let mut clouds: std::collections::HashMap<usize, Cloud> = Default::default();
    for a in 0..k {
        // The submap's points in its anchor frame (300 of them).
        let mine = evenly(
            &submap_points(members[a].iter().copied(), scans, rel, cfg),
            300,
        );
        let mut near: Vec<(usize, f64)> = (0..a.saturating_sub(1))
            .filter(|&b| !linked.contains(&(b, a)))
            .map(|b| {
                let d = (anchors[b].tx - anchors[a].tx).hypot(anchors[b].ty - anchors[a].ty);
                (b, d)
            })
            .filter(|&(_, d)| d <= cfg.dense_radius)
            .collect();
        near.sort_by(|x, y| x.1.total_cmp(&y.1));
        for &(b, _) in near.iter().take(cfg.dense_max) {
            let inv = anchors[b].inverse();
            let cloud = clouds.entry(b).or_insert_with(|| {
                Cloud::of_scans(
                    (b.saturating_sub(1)..=(b + 1).min(k - 1))
                        .flat_map(|t| members[t].iter().copied())
                        .map(|j| {
                            (
                                &scans[j],
                                inv.compose(&anchors[submap_of[j]].compose(&rel[j])),
                            )
                        }),
                    0.25,
                )
            });
            let start = inv.compose(&anchors[a]);
            let (m, _, pinned) = cloud.icp(&mine, start, 0.3, 0.1, None);
            let fit = cloud.inliers(&m, &mine, 0.1, cfg.loop_tolerance);
            let moved = (m.tx - start.tx).hypot(m.ty - start.ty);
            if fit >= cfg.loop_min_score.max(0.7)
                && pinned >= cfg.loop_min_pinned
                && moved <= 0.3
                && wrap(m.theta - start.theta).abs() <= 0.05
            {
                out.push(Link {
                    from: b,
                    to: a,
                    rel: m,
                    info: cfg.loop_info(),
                    closure: true,
                });
            }
        }
    }
    out
}

/// What a loop search found: the closures that fitted (best first) and how many candidates
/// were refused by the fit.
struct LoopSearch {
    candidates: Vec<Link>,
    refused: usize,
}

/// Searches the old submaps near submap `k` for a loop.
#[allow(clippy::too_many_arguments)]
fn close_loop(
    k: usize,
    anchors: &[Rigid],
    rel: &[Rigid],
    submap_of: &[usize],
    scans: &[ScanPoints],
    path: &[f64],
    cfg: &SlamConfig,
) -> LoopSearch {
    let mut out = LoopSearch {
        candidates: Vec::new(),
        refused: 0,
    };
    if k < cfg.loop_skip + 1 {
        return out;
    }
    let members = |s: usize| (0..submap_of.len()).filter(move |&j| submap_of[j] == s);
    let first_of = |s: usize| members(s).next();
    let here = anchors[k];
    let Some(first_k) = first_of(k) else {
        return out;
    };
    let mut near: Vec<(usize, f64, f64)> = Vec::new();
    for (s, anchor) in anchors.iter().enumerate().take(k - cfg.loop_skip) {
        let Some(fs) = first_of(s) else { continue };
        let travelled = path[first_k] - path[fs];
        let radius = (cfg.loop_radius + cfg.loop_growth * travelled).min(cfg.loop_max);
        let d = (anchor.tx - here.tx).hypot(anchor.ty - here.ty);
        if d <= radius {
            near.push((s, d, radius));
        }
    }
    near.sort_by(|a, b| a.1.total_cmp(&b.1));
    // Candidates a submap apart at least (neighbours would repeat the same search).
    let mut chosen: Vec<(usize, f64)> = Vec::new();
    for (s, _, radius) in near {
        if chosen.len() >= cfg.loop_candidates {
            break;
        }
        if chosen.iter().all(|(c, _)| c.abs_diff(s) > 2) {
            chosen.push((s, radius));
        }
    }
    // The new submap's points in its own anchor frame.
    let mine = submap_points(members(k), scans, rel, cfg);
    let sparse = evenly(&mine, 150);
    for (s, win) in chosen {
        // The old submap and its neighbours, in the old anchor's frame.
        let inv = anchors[s].inverse();
        let last = (s + 1).min(k - cfg.loop_skip);
        let cloud = Cloud::of_scans(
            (s.saturating_sub(1)..=last)
                .flat_map(|t| members(t))
                .map(|j| {
                    (
                        &scans[j],
                        inv.compose(&anchors[submap_of[j]].compose(&rel[j])),
                    )
                }),
            0.25,
        );
        let prior = inv.compose(&here);
        // 0.25 m / 0.03 rad over the whole window on a wide field (where the rival is looked
        // for), then ICP from the best.
        let wide = Field::new(cloud.points(), 0.25, 0.3);
        let (coarse, best, rival) = search_with_rival(
            &wide,
            &sparse,
            &prior,
            (win, cfg.loop_angle),
            (0.25, 0.03),
            1.0,
        );
        let (m, _, pinned) = cloud.icp(&mine, coarse, 0.5, 0.1, None);
        let fit = cloud.inliers(&m, &mine, 0.1, cfg.loop_tolerance);
        if fit < cfg.loop_min_score
            || rival > cfg.loop_max_rival * best
            || pinned < cfg.loop_min_pinned
        {
            out.refused += 1;
            continue;
        }
        out.candidates.push(Link {
            from: s,
            to: k,
            rel: m,
            info: cfg.loop_info(),
            closure: true,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pose_graph_of_a_square_closes() {
        // Four nodes around a 1 m square, the odometry links biased in heading, a loop link
        // from the last to the first: the solution is the square.
        let truth = [
            Rigid::of_pose(0.0, 0.0, 0.0),
            Rigid::of_pose(1.0, 0.0, std::f64::consts::FRAC_PI_2),
            Rigid::of_pose(1.0, 1.0, std::f64::consts::PI),
            Rigid::of_pose(0.0, 1.0, -std::f64::consts::FRAC_PI_2),
        ];
        let mut links = Vec::new();
        for i in 0..3 {
            let mut r = truth[i].inverse().compose(&truth[i + 1]);
            r.theta += 0.05;
            links.push(Link {
                from: i,
                to: i + 1,
                rel: r,
                info: [100.0, 100.0, 100.0],
                closure: false,
            });
        }
        links.push(Link {
            from: 3,
            to: 0,
            rel: truth[3].inverse().compose(&truth[0]),
            info: [1e4, 1e4, 1e4],
            closure: true,
        });
        let mut start = vec![truth[0]];
        for l in &links[..3] {
            let p = start.last().unwrap().compose(&l.rel);
            start.push(p);
        }
        let out = optimise(&start, &links, 50);
        let before = (start[3].tx - truth[3].tx).hypot(start[3].ty - truth[3].ty);
        let after = (out[3].tx - truth[3].tx).hypot(out[3].ty - truth[3].ty);
        assert!(after < 0.5 * before, "{before} → {after}");
    }

    /// Readings of a 10 × 6 m room (walls at x = 0, 10 and y = 0, 6) seen from `pose`, every
    /// 2°, in the robot frame.
    fn room_scan(pose: Rigid) -> Vec<(f64, f64)> {
        (0..180)
            .filter_map(|k| {
                let b = (k as f64 * 2.0).to_radians();
                let (dx, dy) = ((pose.theta + b).cos(), (pose.theta + b).sin());
                let t = [
                    (dx < 0.0).then(|| -pose.tx / dx),
                    (dx > 0.0).then(|| (10.0 - pose.tx) / dx),
                    (dy < 0.0).then(|| -pose.ty / dy),
                    (dy > 0.0).then(|| (6.0 - pose.ty) / dy),
                ]
                .into_iter()
                .flatten()
                .fold(f64::INFINITY, f64::min);
                (t < 8.0).then(|| (t * b.cos(), t * b.sin()))
            })
            .collect()
    }

    #[test]
    fn refinement_puts_a_misplaced_scan_back_on_the_others_walls() {
        let truth: Vec<Rigid> = (0..6)
            .map(|k| Rigid::of_pose(2.0 + 1.2 * k as f64, 2.5 + 0.2 * k as f64, 0.1 * k as f64))
            .collect();
        let scans: Vec<ScanPoints> = truth
            .iter()
            .map(|&p| ScanPoints::new(p, room_scan(p)))
            .collect();
        let mut poses = truth.clone();
        let off = Rigid::of_pose(0.08, -0.05, 0.02);
        poses[2] = truth[2].compose(&off);
        let cfg = SlamConfig::default();
        let moved = refine_scans(&scans, &mut poses, &cfg);
        // Scan 2 is matched against the others' readings, not its own (which would hold it
        // where it is); the others, already on their walls, stay within 5 mm (scan 2's readings
        // among their references pull them by a few millimetres).
        let p = poses[2];
        assert!(
            (p.tx - truth[2].tx).hypot(p.ty - truth[2].ty) < 0.01
                && wrap(p.theta - truth[2].theta).abs() < 0.003,
            "{p:?} against {:?}",
            truth[2]
        );
        for (k, (p, t)) in poses
            .iter()
            .zip(&truth)
            .enumerate()
            .filter(|(k, _)| *k != 2)
        {
            assert!((p.tx - t.tx).hypot(p.ty - t.ty) < 5e-3, "scan {k}: {p:?}");
        }
        assert!(moved >= 1);
    }

    #[test]
    fn the_matcher_recovers_a_shifted_scan() {
        // An L of readings, shifted by (0.12, −0.08) and turned by 0.05 rad.
        let mut pts = Vec::new();
        for i in 0..100 {
            pts.push((i as f64 * 0.05, 2.0));
            pts.push((5.0, 2.0 - i as f64 * 0.05));
        }
        let field = Field::new(&pts, 0.05, 0.1);
        let truth = Rigid::of_pose(0.12, -0.08, 0.05);
        let local: Vec<(f64, f64)> = pts.iter().map(|&p| truth.inverse().apply(p)).collect();
        // The search finds the cell, ICP the pose.
        let (coarse, sc, _) = search_with_rival(
            &field,
            &local,
            &Rigid::IDENTITY,
            (0.3, 0.15),
            (0.05, 0.01),
            1.0,
        );
        assert!(sc > 0.9, "score {sc}");
        let cloud = Cloud::new(&pts, 0.25, 0.25);
        let (m, fit, pinned) = cloud.icp(&local, coarse, 0.3, 0.05, None);
        assert!(fit > 0.95 && pinned > 0.1, "fit {fit}, pinned {pinned}");
        assert!(
            (m.tx - 0.12).abs() < 0.01 && (m.ty + 0.08).abs() < 0.01,
            "{m:?}"
        );
        assert!((m.theta - 0.05).abs() < 0.005, "{m:?}");
    }
}
