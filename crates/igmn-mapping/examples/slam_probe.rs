//! The localisation on the four CARMEN logs and on Intel with good odometry (its reference
//! increments with a ±1 cm / ±0.003 rad wobble, as in `cargo xtask reproduce mapping`): the
//! first-pose and least-squares ATE and the consecutive-scan RPE, ours / odometry's, the five
//! logs on parallel threads. Run from the workspace root:
//! `cargo run --release -p igmn-mapping --example slam_probe`; `PASSES=n` sets
//! `SlamConfig::refine_passes` (docs/mapping.md, step 7).
use igmn_mapping::slam::{ScanPoints, SlamConfig, localise};
use igmn_mapping::{
    CarmenLog, ate, ate_fitted, log_geometry, log_scans, max_range_of, rpe, wobbled_odometry,
};

fn row(name: &str, cfg: &SlamConfig) -> Result<String, String> {
    let file = if name == "good" { "intel" } else { name };
    let log = CarmenLog::read(format!("datasets/carmen/{file}-corrected.log.gz"))
        .map_err(|e| format!("{file}: {e} (run from the workspace root)"))?;
    let max = max_range_of(&log).map_or(f64::INFINITY, |r| r - 0.02);
    let geom = log_geometry(&log, std::f64::consts::PI, max).map_err(|e| e.to_string())?;
    let (mut scans, idx) = log_scans(&log, &geom);
    let reference: Vec<(f64, f64, f64)> = idx.iter().map(|&i| log.scans[i].pose).collect();
    if name == "good" {
        let odo = wobbled_odometry(&reference);
        scans = scans
            .into_iter()
            .zip(&odo)
            .map(|(s, o)| ScanPoints::new(*o, s.points))
            .collect();
    }
    let t = std::time::Instant::now();
    let loc = localise(&scans, cfg);
    let wall = t.elapsed().as_secs_f64();
    let est: Vec<(f64, f64, f64)> = loc.poses.iter().map(|p| p.pose()).collect();
    let odo: Vec<(f64, f64, f64)> = scans.iter().map(|s| s.odom.pose()).collect();
    Ok(format!(
        "{name:11} ATE first pose {:.3} / {:.3} m, least squares {:.3} / {:.3} m; RPE {:.4} / {:.4} m; {} closures, {} refined; {wall:.1} s",
        ate(&est, &reference).mean_m,
        ate(&odo, &reference).mean_m,
        ate_fitted(&est, &reference).mean_m,
        ate_fitted(&odo, &reference).mean_m,
        rpe(&est, &reference).mean_m,
        rpe(&odo, &reference).mean_m,
        loc.loop_closures,
        loc.refined,
    ))
}

fn main() {
    let mut cfg = SlamConfig::default();
    if let Some(n) = std::env::var("PASSES").ok().and_then(|v| v.parse().ok()) {
        cfg.refine_passes = n;
    }
    let names = ["intel", "seattle", "belgioioso", "acapulco", "good"];
    std::thread::scope(|s| {
        let hs: Vec<_> = names
            .iter()
            .map(|&n| {
                let cfg = &cfg;
                s.spawn(move || row(n, cfg))
            })
            .collect();
        for h in hs {
            match h.join() {
                Ok(Ok(line)) => println!("{line}"),
                Ok(Err(e)) => eprintln!("{e}"),
                Err(_) => eprintln!("a log's thread panicked"),
            }
        }
    });
}
