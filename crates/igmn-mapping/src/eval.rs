//! Trajectory errors against a reference: the absolute error after aligning the first pose, and
//! the relative error between consecutive poses (the metric of Kümmerle et al. 2009).

use crate::rigid::{Rigid, wrap};

/// Summary of trajectory errors.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Errors {
    /// Mean translational error (m).
    pub mean_m: f64,
    /// Largest (ATE) or standard deviation (RPE) of the translational error (m).
    pub spread_m: f64,
    /// Mean rotational error (degrees).
    pub mean_deg: f64,
    /// Largest (ATE) or standard deviation (RPE) of the rotational error (degrees).
    pub spread_deg: f64,
}

fn as_rigid(p: &(f64, f64, f64)) -> Rigid {
    Rigid::of_pose(p.0, p.1, p.2)
}

/// Absolute trajectory error: both trajectories expressed from their first pose (the estimate
/// moved rigidly so that its first pose is the reference's), then per pose the distance and
/// the heading difference; mean and maximum. Only the common prefix counts.
pub fn ate(est: &[(f64, f64, f64)], reference: &[(f64, f64, f64)]) -> Errors {
    let n = est.len().min(reference.len());
    if n == 0 {
        return Errors::default();
    }
    let align = as_rigid(&reference[0]).compose(&as_rigid(&est[0]).inverse());
    let (mut sm, mut mm, mut sd, mut md) = (0.0, 0.0f64, 0.0, 0.0f64);
    for (e, r) in est[..n].iter().zip(&reference[..n]) {
        let q = align.compose(&as_rigid(e));
        let dm = (q.tx - r.0).hypot(q.ty - r.1);
        let dd = wrap(q.theta - r.2).abs().to_degrees();
        sm += dm;
        sd += dd;
        mm = mm.max(dm);
        md = md.max(dd);
    }
    Errors {
        mean_m: sm / n as f64,
        spread_m: mm,
        mean_deg: sd / n as f64,
        spread_deg: md,
    }
}

/// Absolute trajectory error after the least-squares rigid alignment of the positions (Horn's
/// method in 2-D, the alignment of `evo_ape --align`): per pose the distance and the heading
/// difference; mean and maximum. Insensitive to an error of the first heading, which the
/// first-pose alignment of [`ate`] carries to every later pose.
pub fn ate_fitted(est: &[(f64, f64, f64)], reference: &[(f64, f64, f64)]) -> Errors {
    let n = est.len().min(reference.len());
    if n == 0 {
        return Errors::default();
    }
    let k = n as f64;
    let (ex, ey) = (
        est[..n].iter().map(|p| p.0).sum::<f64>() / k,
        est[..n].iter().map(|p| p.1).sum::<f64>() / k,
    );
    let (rx, ry) = (
        reference[..n].iter().map(|p| p.0).sum::<f64>() / k,
        reference[..n].iter().map(|p| p.1).sum::<f64>() / k,
    );
    let (mut sc, mut ss) = (0.0, 0.0);
    for (e, r) in est[..n].iter().zip(&reference[..n]) {
        let (a, b, c, d) = (e.0 - ex, e.1 - ey, r.0 - rx, r.1 - ry);
        sc += a * c + b * d;
        ss += a * d - b * c;
    }
    let th = ss.atan2(sc);
    let (s, c) = th.sin_cos();
    let align = Rigid {
        theta: th,
        tx: rx - (c * ex - s * ey),
        ty: ry - (s * ex + c * ey),
    };
    let (mut sm, mut mm, mut sd, mut md) = (0.0, 0.0f64, 0.0, 0.0f64);
    for (e, r) in est[..n].iter().zip(&reference[..n]) {
        let q = align.compose(&as_rigid(e));
        let dm = (q.tx - r.0).hypot(q.ty - r.1);
        let dd = wrap(q.theta - r.2).abs().to_degrees();
        sm += dm;
        sd += dd;
        mm = mm.max(dm);
        md = md.max(dd);
    }
    Errors {
        mean_m: sm / k,
        spread_m: mm,
        mean_deg: sd / k,
        spread_deg: md,
    }
}

/// Relative pose error between consecutive poses: for each step the motion of the estimate
/// against the motion of the reference, inv(Δ_ref)·Δ_est; mean ± standard deviation of its
/// translation (m) and of its rotation (degrees).
pub fn rpe(est: &[(f64, f64, f64)], reference: &[(f64, f64, f64)]) -> Errors {
    let n = est.len().min(reference.len());
    if n < 2 {
        return Errors::default();
    }
    let pairs: Vec<(usize, usize)> = (0..n - 1).map(|i| (i, i + 1)).collect();
    motion_errors(est, reference, &pairs)
}

/// For each pair (i, j) the error of the estimate's motion i → j against the reference's,
/// inv(Δ_ref)·Δ_est; mean ± standard deviation of its translation (m) and rotation (degrees).
fn motion_errors(
    est: &[(f64, f64, f64)],
    reference: &[(f64, f64, f64)],
    pairs: &[(usize, usize)],
) -> Errors {
    if pairs.is_empty() {
        return Errors::default();
    }
    let (mut m, mut d) = (
        Vec::with_capacity(pairs.len()),
        Vec::with_capacity(pairs.len()),
    );
    for &(i, j) in pairs {
        let de = as_rigid(&est[i]).inverse().compose(&as_rigid(&est[j]));
        let dr = as_rigid(&reference[i])
            .inverse()
            .compose(&as_rigid(&reference[j]));
        let err = dr.inverse().compose(&de);
        m.push(err.tx.hypot(err.ty));
        d.push(wrap(err.theta).abs().to_degrees());
    }
    let stats = |v: &[f64]| {
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64;
        (mean, var.sqrt())
    };
    let (mm, sm) = stats(&m);
    let (md, sd) = stats(&d);
    Errors {
        mean_m: mm,
        spread_m: sm,
        mean_deg: md,
        spread_deg: sd,
    }
}

/// Relation-based relative error (Kümmerle et al. 2009): for every scan i, the relation to
/// the first later scan j at least `distance` metres further along the reference path; the
/// error of the estimate's motion i → j against the reference's, as in [`rpe`]. With fewer
/// than two poses or no such pair, zero.
pub fn rpe_relations(
    est: &[(f64, f64, f64)],
    reference: &[(f64, f64, f64)],
    distance: f64,
) -> Errors {
    let n = est.len().min(reference.len());
    let mut path = vec![0.0; n];
    for i in 1..n {
        path[i] = path[i - 1]
            + (reference[i].0 - reference[i - 1].0).hypot(reference[i].1 - reference[i - 1].1);
    }
    let mut pairs = Vec::new();
    let mut j = 0;
    for i in 0..n {
        j = j.max(i + 1);
        while j < n && path[j] - path[i] < distance {
            j += 1;
        }
        if j >= n {
            break;
        }
        pairs.push((i, j));
    }
    motion_errors(est, reference, &pairs)
}

/// A good odometry made from a reference trajectory, for the "no harm" check: the reference's
/// increments with a small deterministic wobble (±1 cm in x and y, ±0.003 rad per step, as
/// sines of the step index), chained from the reference's first pose.
pub fn wobbled_odometry(reference: &[(f64, f64, f64)]) -> Vec<Rigid> {
    let r: Vec<Rigid> = reference
        .iter()
        .map(|p| Rigid::of_pose(p.0, p.1, p.2))
        .collect();
    let Some(&first) = r.first() else {
        return Vec::new();
    };
    let mut odo = vec![first];
    for (k, w) in r.windows(2).enumerate() {
        let mut inc = w[0].inverse().compose(&w[1]);
        let k = k as f64;
        inc.tx += 0.01 * (1.7 * k).sin();
        inc.ty += 0.01 * (2.3 * k + 1.0).sin();
        inc.theta += 0.003 * (3.1 * k + 2.0).sin();
        let p = odo[odo.len() - 1].compose(&inc);
        odo.push(p);
    }
    odo
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_rigidly_moved_copy_has_no_error_and_a_drift_does() {
        let reference: Vec<(f64, f64, f64)> = (0..20)
            .map(|i| (i as f64 * 0.5, (i as f64 * 0.3).sin(), i as f64 * 0.05))
            .collect();
        let shift = Rigid::of_pose(3.0, -2.0, 0.7);
        let moved: Vec<_> = reference
            .iter()
            .map(|p| shift.compose(&as_rigid(p)).pose())
            .collect();
        let a = ate(&moved, &reference);
        assert!(a.mean_m < 1e-9 && a.spread_deg < 1e-6, "{a:?}");
        assert!(rpe(&moved, &reference).mean_m < 1e-9);
        // A constant heading drift per step: RPE sees it at every step.
        let drift: Vec<_> = reference
            .iter()
            .enumerate()
            .map(|(i, p)| (p.0, p.1, p.2 + 0.01 * i as f64))
            .collect();
        let r = rpe(&drift, &reference);
        assert!((r.mean_deg - 0.01f64.to_degrees()).abs() < 1e-9, "{r:?}");
        assert!(ate(&drift, &reference).spread_deg > 10.0);
        // The fitted alignment removes any rigid motion, also one that is not the first
        // pose's: a copy turned about its middle.
        let turn = Rigid::of_pose(1.0, 2.0, -0.4);
        let turned: Vec<_> = reference
            .iter()
            .map(|p| turn.compose(&as_rigid(p)).pose())
            .collect();
        assert!(ate_fitted(&turned, &reference).mean_m < 1e-9);
        assert!(ate_fitted(&drift, &reference).mean_deg > 1.0);
        // Relations 2 m apart see the drift of the steps between them.
        let rel = rpe_relations(&drift, &reference, 2.0);
        assert!(rel.mean_deg > 2.0 * r.mean_deg, "{rel:?} vs {r:?}");
        assert!(rpe_relations(&moved, &reference, 2.0).mean_m < 1e-9);
    }
}
