//! The localisation behind `igmn map` on worlds of wall segments with known poses: a drifting
//! loop closes, perfect odometry comes back, a corridor's look-alike is refused, no-return
//! readings never become walls.

use igmn_mapping::slam::{ScanPoints, SlamConfig, localise};
use igmn_mapping::{CarmenLog, MapperConfig, Rigid, ate, log_geometry, max_range_of, slam_log};

type Seg = ((f64, f64), (f64, f64));

/// The range of the nearest wall along a ray, if within `max`.
fn cast(walls: &[Seg], o: (f64, f64), dir: f64, max: f64) -> Option<f64> {
    let (dx, dy) = (dir.cos(), dir.sin());
    let mut best: Option<f64> = None;
    for &((ax, ay), (bx, by)) in walls {
        let (ex, ey) = (bx - ax, by - ay);
        let den = dx * ey - dy * ex;
        if den.abs() < 1e-12 {
            continue;
        }
        let t = ((ax - o.0) * ey - (ay - o.1) * ex) / den;
        let u = ((ax - o.0) * dy - (ay - o.1) * dx) / den;
        if t > 1e-9 && (0.0..=1.0).contains(&u) && t <= max && best.is_none_or(|b| t < b) {
            best = Some(t);
        }
    }
    best
}

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<Seg> {
    vec![
        ((x0, y0), (x1, y0)),
        ((x1, y0), (x1, y1)),
        ((x1, y1), (x0, y1)),
        ((x0, y1), (x0, y0)),
    ]
}

/// A ring corridor (20 × 12 m outside, 14 × 6 m inside) with boxes along its walls, so that
/// no stretch looks like another.
fn ring() -> Vec<Seg> {
    let mut w = rect(0.0, 0.0, 20.0, 12.0);
    w.extend(rect(3.0, 3.0, 17.0, 9.0));
    for (x, y, s) in [
        (2.0, 0.0, 0.5),
        (7.3, 0.0, 0.8),
        (13.1, 0.0, 0.4),
        (19.4, 4.6, 0.6),
        (19.5, 8.8, 0.5),
        (15.2, 11.4, 0.6),
        (8.4, 11.5, 0.5),
        (0.0, 9.1, 0.7),
        (0.0, 4.2, 0.4),
        (5.5, 3.0, 0.6),
        (11.7, 8.5, 0.5),
        (16.6, 5.3, 0.4),
    ] {
        w.extend(rect(x, y, x + s, y + s));
    }
    w
}

/// The ring's centre line from (1.5, 1.5), anticlockwise, `laps` times, steps of 0.3 m.
fn ring_path(laps: f64) -> Vec<Rigid> {
    let corners: [(f64, f64); 4] = [(1.5, 1.5), (18.5, 1.5), (18.5, 10.5), (1.5, 10.5)];
    let mut out = Vec::new();
    let perimeter = 2.0 * (17.0 + 9.0);
    let n = (laps * perimeter / 0.3) as usize;
    for i in 0..n {
        let mut s = (i as f64 * 0.3) % perimeter;
        for k in 0..4 {
            let (a, b) = (corners[k], corners[(k + 1) % 4]);
            let len = (b.0 - a.0).hypot(b.1 - a.1);
            if s <= len || k == 3 {
                let f = (s / len).min(1.0);
                let th = (b.1 - a.1).atan2(b.0 - a.0);
                out.push(Rigid::of_pose(
                    a.0 + f * (b.0 - a.0),
                    a.1 + f * (b.1 - a.1),
                    th,
                ));
                break;
            }
            s -= len;
        }
    }
    out
}

const BEAMS: usize = 181;
const RANGE: f64 = 8.0;

/// The readings of a 180° laser at each pose (robot frame), and the raw ranges (no return as
/// `no_return`).
fn scan(walls: &[Seg], pose: &Rigid, no_return: f64) -> (Vec<(f64, f64)>, Vec<f64>) {
    let (mut pts, mut ranges) = (Vec::new(), Vec::new());
    for b in 0..BEAMS {
        let bearing = -std::f64::consts::FRAC_PI_2 + b as f64 * std::f64::consts::PI / 180.0;
        match cast(walls, (pose.tx, pose.ty), pose.theta + bearing, RANGE) {
            Some(r) => {
                pts.push((r * bearing.cos(), r * bearing.sin()));
                ranges.push(r);
            }
            None => ranges.push(no_return),
        }
    }
    (pts, ranges)
}

/// Odometry from the true poses: each increment's heading off by `bias` rad and its length
/// scaled by `scale`.
fn odometry(truth: &[Rigid], bias: f64, scale: f64) -> Vec<Rigid> {
    let mut out = vec![truth[0]];
    for w in truth.windows(2) {
        let mut inc = w[0].inverse().compose(&w[1]);
        inc.tx *= scale;
        inc.ty *= scale;
        inc.theta += bias;
        let p = out.last().unwrap().compose(&inc);
        out.push(p);
    }
    out
}

fn scans_of(walls: &[Seg], truth: &[Rigid], odo: &[Rigid]) -> Vec<ScanPoints> {
    truth
        .iter()
        .zip(odo)
        .map(|(t, o)| ScanPoints::new(*o, scan(walls, t, 81.83).0))
        .collect()
}

fn poses(v: &[Rigid]) -> Vec<(f64, f64, f64)> {
    v.iter().map(|p| p.pose()).collect()
}

#[test]
fn a_drifting_loop_closes_and_comes_back_within_20_cm() {
    let walls = ring();
    let truth = ring_path(1.3);
    // About 1° of heading per metre and 3 % of length wrong: metres off after a lap.
    let odo = odometry(&truth, 0.005, 1.03);
    let out = localise(&scans_of(&walls, &truth, &odo), &SlamConfig::default());
    let (est, odo_err) = (
        ate(&poses(&out.poses), &poses(&truth)),
        ate(&poses(&odo), &poses(&truth)),
    );
    assert!(odo_err.mean_m > 1.0, "odometry ATE {:.3}", odo_err.mean_m);
    assert!(
        out.loop_closures >= 1,
        "{} loop closures",
        out.loop_closures
    );
    assert!(
        est.mean_m < 0.2,
        "ATE {:.3} m (odometry {:.3} m), {} loops",
        est.mean_m,
        odo_err.mean_m,
        out.loop_closures
    );
    // The drifting odometry disagrees with the solved graph: its links are weighted weakly.
    let (st, _) = out.odometry_sigma.expect("odometry links");
    assert!(st > 0.02, "odometry σ {st:.4} m per submap");
}

#[test]
fn perfect_odometry_comes_back_within_5_cm() {
    let walls = ring();
    let truth = ring_path(1.2);
    let out = localise(&scans_of(&walls, &truth, &truth), &SlamConfig::default());
    let e = ate(&poses(&out.poses), &poses(&truth));
    assert!(e.mean_m < 0.05 && e.spread_m < 0.15, "{e:?}");
    // Perfect odometry agrees with the graph to the matching's own error: strong links.
    let (st, sr) = out.odometry_sigma.expect("odometry links");
    assert!(
        st < 0.02 && sr < 0.01,
        "odometry σ {st:.4} m, {sr:.4} rad per submap"
    );
}

#[test]
fn a_featureless_corridor_keeps_the_odometry_and_refuses_look_alike_loops() {
    // Two walls 2 m apart and 100 m long, nothing else within the laser's 8 m: along the
    // corridor every pose looks like the next. The robot drives 24 m out and back with its
    // odometry 5 % long; a loop closure on the way back could only slide along the corridor.
    let walls = vec![((-50.0, -1.0), (50.0, -1.0)), ((-50.0, 1.0), (50.0, 1.0))];
    let mut truth = Vec::new();
    for i in 0..80 {
        truth.push(Rigid::of_pose(i as f64 * 0.3, 0.0, 0.0));
    }
    for i in 0..80 {
        truth.push(Rigid::of_pose(
            24.0 - i as f64 * 0.3,
            0.0,
            std::f64::consts::PI,
        ));
    }
    let odo = odometry(&truth, 0.0, 1.05);
    let out = localise(&scans_of(&walls, &truth, &odo), &SlamConfig::default());
    assert_eq!(
        out.loop_closures, 0,
        "a loop closed in a featureless corridor"
    );
    let (est, odo_err) = (
        ate(&poses(&out.poses), &poses(&truth)),
        ate(&poses(&odo), &poses(&truth)),
    );
    // The matcher keeps the lateral position and heading; along the corridor it follows the
    // odometry prior instead of sliding.
    assert!(
        est.mean_m <= odo_err.mean_m + 0.05,
        "ATE {:.3} m against the odometry's {:.3} m",
        est.mean_m,
        odo_err.mean_m
    );
    for p in &out.poses {
        assert!(p.ty.abs() < 0.1, "off the corridor's axis: {p:?}");
    }
}

#[test]
fn no_return_readings_never_make_a_component() {
    // A CARMEN log of the ring with no return written as 81.83 m (the Intel log's value).
    let walls = ring();
    let truth = ring_path(0.4);
    let mut text = String::new();
    for (i, p) in truth.iter().enumerate() {
        let (_, ranges) = scan(&walls, p, 81.83);
        let t = i as f64 * 0.2;
        text += &format!("ODOM {} {} {} 0 0 0 {t} host {t}\n", p.tx, p.ty, p.theta);
        let r: Vec<String> = ranges.iter().map(|r| format!("{r:.3}")).collect();
        text += &format!(
            "FLASER {BEAMS} {} {} {} {} {} {} {} {t} host {t}\n",
            r.join(" "),
            p.tx,
            p.ty,
            p.theta,
            p.tx,
            p.ty,
            p.theta
        );
    }
    let log = CarmenLog::parse(std::io::Cursor::new(text)).unwrap();
    let no_return = max_range_of(&log).expect("a no-return value");
    assert!((no_return - 81.83).abs() < 1e-9, "{no_return}");
    let geom = log_geometry(&log, std::f64::consts::PI, no_return - 0.02).unwrap();
    let run = slam_log(
        &log,
        &geom,
        &SlamConfig::default(),
        MapperConfig::new([(0.0, 1.0); 2]),
    )
    .unwrap();
    assert!(!run.mapper.global().is_empty());
    // Every component lies on a wall of the building (within 0.5 m of its box), none out at
    // 81.83 m.
    for c in run.mapper.global().components() {
        let m = c.mean();
        assert!(
            (-0.5..=20.5).contains(&m[0]) && (-0.5..=12.5).contains(&m[1]),
            "a component at ({:.1}, {:.1})",
            m[0],
            m[1]
        );
    }
}
