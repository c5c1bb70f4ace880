//! `igmn map LOG --out DIR`: localisation and a feature-based map of any CARMEN log
//! (docs/mapping.md).

use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::Path;

use igmn_mapping::slam::SlamConfig;
use igmn_mapping::{
    CarmenLog, Grid, MapperConfig, ate, ate_fitted, dead_reckoned_bounds, log_geometry, map_log,
    max_range_of, rpe, rpe_relations, slam_log, tum,
};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use crate::error::{CliError, Result};

/// The distance between the scans of a relation in `--evaluate`'s relation RPE (m).
pub const RELATION_M: f64 = 2.0;

/// Settings of `igmn map`.
#[derive(Debug, Clone)]
pub struct MapArgs {
    /// The log.
    pub log: String,
    /// Output folder.
    pub out: String,
    /// Scans per local model.
    pub scans_per_local: usize,
    /// δ.
    pub delta: f64,
    /// The novelty test.
    pub novelty: igmn_core::Novelty,
    /// Grid cell (m).
    pub resolution: f64,
    /// Field of view of the laser (degrees).
    pub fov_deg: f64,
    /// Readings at or beyond this are no return (m); `None`: found in the log.
    pub max_range: Option<f64>,
    /// No localisation: map from dead reckoning.
    pub no_correct: bool,
    /// Compare with the reference poses of the FLASER lines.
    pub evaluate: bool,
    /// No progress bar.
    pub quiet: bool,
}

fn io(path: &Path, e: impl std::fmt::Display) -> CliError {
    CliError::Io {
        path: path.display().to_string(),
        msg: e.to_string(),
    }
}

/// Runs `igmn map`; returns the summary printed on stdout.
pub fn map(a: &MapArgs) -> Result<String> {
    let log = CarmenLog::read(&a.log).map_err(|e| CliError::Usage(e.to_string()))?;
    if let Some(r) = a.max_range
        && !(r.is_finite() && r > 0.0)
    {
        return Err(CliError::Usage(format!(
            "--max-range must be a positive number of metres, not {r}"
        )));
    }
    // No-return readings: given, or the log's spike at its maximum (readings within 2 cm of
    // it are left out), or none.
    let (max_range, assumed) = match a.max_range {
        Some(r) => (r, format!("readings at or beyond {r} m are no return (--max-range)")),
        None => match max_range_of(&log) {
            Some(r) => (
                r - 0.02,
                format!(
                    "readings at or beyond {:.2} m are no return (the log's no-return value, {r} m, found in its readings; --max-range to override)",
                    r - 0.02
                ),
            ),
            None => (
                f64::INFINITY,
                "no no-return value found in the log: every reading is a wall (--max-range to set one)".to_string(),
            ),
        },
    };
    let geom = log_geometry(&log, a.fov_deg.to_radians(), max_range)
        .map_err(|e| CliError::Usage(format!("{}: {e}", a.log)))?;
    let domain = dead_reckoned_bounds(&log, &geom, 1.0);
    let mut cfg = MapperConfig::new(domain);
    cfg.network.delta = a.delta;
    cfg.network.novelty = a.novelty;
    cfg.scans_per_local = a.scans_per_local;
    cfg.correct = false;
    cfg.prune = true;
    let out = Path::new(&a.out);
    std::fs::create_dir_all(out).map_err(|e| io(out, e))?;
    let bar = (!a.quiet && std::io::stderr().is_terminal() && a.no_correct).then(|| {
        let b = ProgressBar::with_draw_target(
            Some(log.scans.len() as u64),
            ProgressDrawTarget::stderr(),
        );
        if let Ok(s) = ProgressStyle::with_template("{bar:40} {pos}/{len} scans, ETA {eta}") {
            b.set_style(s);
        }
        b
    });
    let t = std::time::Instant::now();
    // The trajectory (one pose per mapped scan), the dead reckoning, and the map.
    // Each mapping step's milliseconds, and what they cover.
    let (m, mapped, trajectory, odometry, slam, (step_ms, step_what)) = if a.no_correct {
        let run = map_log(&log, cfg, &geom, |_| {
            if let Some(b) = &bar {
                b.inc(1);
            }
        })
        .map_err(|e| CliError::Usage(format!("{}: {e}", a.log)))?;
        let traj = run.mapper.trajectory().to_vec();
        let ms = run.mapper.steps().iter().map(|s| s.seconds * 1e3).collect();
        let steps = (ms, "merge");
        (run.mapper, run.mapped, traj.clone(), traj, None, steps)
    } else {
        let run = slam_log(&log, &geom, &SlamConfig::default(), cfg)
            .map_err(|e| CliError::Usage(format!("{}: {e}", a.log)))?;
        let traj = run.localised.poses.iter().map(|p| p.pose()).collect();
        (
            run.mapper,
            run.mapped,
            traj,
            run.odometry,
            Some(run.localised),
            (
                run.step_ms.iter().map(|x| x.1).collect(),
                "local learning + merge",
            ),
        )
    };
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let secs = t.elapsed().as_secs_f64();
    // The grid over the map's components (their means ± 3σ) within the domain.
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for c in m.global().components() {
        let (mu, cv) = (c.mean(), c.covariance());
        for k in 0..2 {
            let s = 3.0 * cv[k * 3].sqrt();
            lo[k] = lo[k].min(mu[k] - s);
            hi[k] = hi[k].max(mu[k] + s);
        }
    }
    if !lo[0].is_finite() {
        return Err(CliError::Usage(format!("{}: no readings to map", a.log)));
    }
    let grid = Grid::from_map(m.global(), (lo[0], hi[0]), (lo[1], hi[1]), a.resolution)
        .map_err(|e| CliError::Usage(e.to_string()))?;
    grid.write_ros(out, "map")
        .map_err(|e| CliError::Usage(e.to_string()))?;
    grid.write_png(out.join("map.png"))
        .map_err(|e| CliError::Usage(e.to_string()))?;
    // trajectory.csv: one row per FLASER line in log order (scans before the first ODOM have
    // no dead reckoning and are left out, and counted in the summary).
    let mut traj = String::from("timestamp,x,y,theta\n");
    for (k, &i) in mapped.iter().enumerate() {
        let p = trajectory[k];
        let _ = writeln!(traj, "{},{},{},{}", log.scans[i].timestamp, p.0, p.1, p.2);
    }
    let tp = out.join("trajectory.csv");
    std::fs::write(&tp, traj).map_err(|e| io(&tp, e))?;
    let stamps: Vec<f64> = mapped.iter().map(|&i| log.scans[i].timestamp).collect();
    let tp = out.join("trajectory.tum");
    std::fs::write(&tp, tum(&stamps, &trajectory)).map_err(|e| io(&tp, e))?;
    let mut comps = String::from("mean_x,mean_y,cov_xx,cov_xy,cov_yy,sp\n");
    for c in m.global().components() {
        let (mu, cv) = (c.mean(), c.covariance());
        let _ = writeln!(
            comps,
            "{},{},{},{},{},{}",
            mu[0],
            mu[1],
            cv[0],
            cv[1],
            cv[3],
            c.sp()
        );
    }
    let cp = out.join("components.csv");
    std::fs::write(&cp, comps).map_err(|e| io(&cp, e))?;
    let mut ms: Vec<f64> = step_ms;
    ms.sort_by(f64::total_cmp);
    let median = ms.get(ms.len() / 2).copied().unwrap_or(0.0);
    let max = ms.last().copied().unwrap_or(0.0);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "scans: {} mapped of {} ({} before the first ODOM); odometry messages: {}; skipped lines: {}",
        mapped.len(),
        log.scans.len(),
        log.scans.len() - mapped.len(),
        log.odometry.len(),
        log.skipped
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = writeln!(s, "{assumed}");
    if let Some(l) = &slam {
        let _ = writeln!(
            s,
            "localisation: {} scans matched, {} kept the odometry increment (the gate refused the match); {} submaps, {} loop closures ({} candidates refused), {} links between near submaps, {} closures dropped as contradicted; {}; {} scans moved by the final refinement against all the others; matching median {:.2} ms per scan",
            l.accepted,
            l.rejected,
            l.anchors.len(),
            l.loop_closures,
            l.loops_refused,
            l.dense_links,
            l.closures_dropped,
            match l.odometry_sigma {
                Some((t, r)) => format!(
                    "odometry links weighted by its agreement with the graph (σ {:.3} m, {:.2}° per submap)",
                    t,
                    r.to_degrees()
                ),
                None => "no odometry links".to_string(),
            },
            l.refined,
            l.median_scan_ms
        );
    } else {
        let _ = writeln!(
            s,
            "localisation: off (--no-correct): the map follows dead reckoning"
        );
    }
    let _ = writeln!(
        s,
        "components: {}; mapping steps: {}; {step_what}: median {median:.2} ms, max {max:.2} ms; total {secs:.1} s",
        m.global().len(),
        m.steps().len(),
    );
    let _ = writeln!(
        s,
        "wrote {}/map.pgm, map.yaml, map.png ({} × {} cells of {} m), trajectory.csv, trajectory.tum, components.csv",
        out.display(),
        grid.width,
        grid.height,
        a.resolution
    );
    if a.evaluate {
        let reference: Vec<(f64, f64, f64)> = mapped.iter().map(|&i| log.scans[i].pose).collect();
        for (name, t) in [("corrected", &trajectory), ("odometry", &odometry)] {
            let (e, r) = (ate_fitted(t, &reference), rpe(t, &reference));
            let first = ate(t, &reference);
            let rel = rpe_relations(t, &reference, RELATION_M);
            let _ = writeln!(
                s,
                "{name}: ATE {:.3} m mean, {:.3} m max, {:.2}° mean (least-squares aligned; {:.3} m mean with the first poses aligned); RPE {:.3} ± {:.3} m, {:.2} ± {:.2}° per scan; {RELATION_M} m relations {:.3} ± {:.3} m, {:.2} ± {:.2}°",
                e.mean_m,
                e.spread_m,
                e.mean_deg,
                first.mean_m,
                r.mean_m,
                r.spread_m,
                r.mean_deg,
                r.spread_deg,
                rel.mean_m,
                rel.spread_m,
                rel.mean_deg,
                rel.spread_deg
            );
        }
    }
    Ok(s)
}
