//! mapping: the paper's feature-based mapping (its Figures 11–16) — one loop of the simulated
//! mapping world from laser and from sonar, and the Intel Research Lab log from its odometry.

use std::path::Path;

use igmn_mapping::experiments::{
    Run, Sensor, SimSettings, carmen, simulated, simulated_run, step_times,
};
use igmn_mapping::slam::{ScanPoints, SlamConfig, localise};
use igmn_mapping::{
    CarmenLog, Errors, Grid, MapperConfig, Rigid, SlamRun, ate, ate_fitted, log_geometry,
    log_scans, max_range_of, rpe, rpe_relations, slam_log, wobbled_odometry,
};
use igmn_sim::World;
use plotters::prelude::*;

use super::plot::palette::{BLUE, GREEN, LIGHT_GREY, ORANGE};
use super::plot::{draw_legend, ellipse, equal_aspect, init_fonts};

/// Everything the report shows.
pub struct Results {
    /// The paper's coarse maps under the paper preset, dead-reckoned: laser at ε_max 0.1 and
    /// 0.01, sonar at 0.01.
    pub coarse: Vec<(String, f64, Run)>,
    /// Simulated laser runs: (ε_max, run).
    pub laser: Vec<(f64, Run)>,
    /// Simulated sonar run (ε_max 0.01, 100 scans per local model).
    pub sonar: Run,
    /// Intel log runs: (ε_max, run).
    pub intel: Vec<(f64, Run)>,
    /// The simulated laser loop under other merge distances and beam orders.
    pub why: Vec<WhyRow>,
    /// `igmn map`'s pipeline on every CARMEN log (defaults), and on Intel with good odometry.
    pub logs: Vec<LogRow>,
}

/// The four CARMEN logs of `datasets/carmen/`.
pub const LOGS: [&str; 4] = ["intel", "seattle", "belgioioso", "acapulco"];

/// One log through `igmn map`'s pipeline (localisation with [`SlamConfig::default`], the IGMN
/// map at ε_max 0.01).
pub struct LogRow {
    /// The log's name (`intel-good-odometry`: Intel's reference poses plus small noise as its
    /// odometry).
    pub name: String,
    /// Mean ATE (m) after the least-squares alignment, localised and odometry.
    pub ate: (f64, f64),
    /// Mean ATE (m) with the first poses aligned, localised and odometry.
    pub ate_first: (f64, f64),
    /// Mean consecutive-scan RPE (m), localised and odometry.
    pub rpe: (f64, f64),
    /// Mean RPE of relations 2 m apart (m), localised and odometry.
    pub relations: (f64, f64),
    /// Loop closures accepted.
    pub loop_closures: usize,
    /// Seconds end to end (read, localise, map).
    pub wall_s: f64,
    /// The no-return value found in the log (m).
    pub no_return: Option<f64>,
    /// Median milliseconds of a mapping step (local learning of its scans + merge) once the
    /// map holds more than 500 components, and how many such steps.
    pub step_ms_500: Option<(f64, usize)>,
    /// The run (map, trajectory) when kept for the figure.
    pub run: Option<SlamRun>,
    /// The log's reference poses and readings (robot frame) for the figure.
    pub reference: Vec<(f64, f64, f64)>,
    /// The readings of each scan (robot frame), for the reference panel.
    pub points: Vec<Vec<(f64, f64)>>,
}

/// The log `datasets/carmen/NAME-corrected.log.gz`, its no-return value and the geometry of
/// its laser (180°, readings within 2 cm of the no-return value or beyond left out), as
/// `igmn map` reads it.
fn open_log(
    root: &Path,
    name: &str,
) -> Result<(CarmenLog, Option<f64>, igmn_mapping::ScanGeometry), String> {
    let log = CarmenLog::read(root.join(format!("datasets/carmen/{name}-corrected.log.gz")))
        .map_err(|x| x.to_string())?;
    let no_return = max_range_of(&log);
    let geom = log_geometry(
        &log,
        std::f64::consts::PI,
        no_return.map_or(f64::INFINITY, |r| r - 0.02),
    )
    .map_err(|x| x.to_string())?;
    Ok((log, no_return, geom))
}

fn log_row(root: &Path, name: &str) -> Result<LogRow, String> {
    let t = std::time::Instant::now();
    let (log, no_return, geom) = open_log(root, name)?;
    let run = slam_log(
        &log,
        &geom,
        &SlamConfig::default(),
        // As `igmn map`: the pruned learning.
        MapperConfig {
            prune: true,
            ..MapperConfig::new([(0.0, 1.0); 2]).eps_max(0.01)
        },
    )
    .map_err(|x| x.to_string())?;
    let wall_s = t.elapsed().as_secs_f64();
    let reference: Vec<(f64, f64, f64)> = run.mapped.iter().map(|&i| log.scans[i].pose).collect();
    let est: Vec<(f64, f64, f64)> = run.localised.poses.iter().map(|p| p.pose()).collect();
    let (scans, _) = log_scans(&log, &geom);
    let mut big: Vec<f64> = run
        .step_ms
        .iter()
        .filter(|(k, _)| *k > 500)
        .map(|x| x.1)
        .collect();
    big.sort_by(f64::total_cmp);
    let step_ms_500 = (!big.is_empty()).then(|| (big[big.len() / 2], big.len()));
    Ok(LogRow {
        step_ms_500,
        name: name.to_string(),
        ate: (
            ate_fitted(&est, &reference).mean_m,
            ate_fitted(&run.odometry, &reference).mean_m,
        ),
        ate_first: (
            ate(&est, &reference).mean_m,
            ate(&run.odometry, &reference).mean_m,
        ),
        rpe: (
            rpe(&est, &reference).mean_m,
            rpe(&run.odometry, &reference).mean_m,
        ),
        relations: (
            rpe_relations(&est, &reference, 2.0).mean_m,
            rpe_relations(&run.odometry, &reference, 2.0).mean_m,
        ),
        loop_closures: run.localised.loop_closures,
        wall_s,
        no_return,
        run: Some(run),
        reference,
        points: scans.into_iter().map(|s| s.points).collect(),
    })
}

/// Intel with good odometry: the reference increments with a small deterministic wobble
/// (±1 cm, ±0.003 rad per scan) as the odometry — the "no harm" check.
fn good_odometry_row(root: &Path) -> Result<LogRow, String> {
    let t = std::time::Instant::now();
    let (log, no_return, geom) = open_log(root, "intel")?;
    let (scans, idx) = log_scans(&log, &geom);
    let reference: Vec<(f64, f64, f64)> = idx.iter().map(|&i| log.scans[i].pose).collect();
    let odo = wobbled_odometry(&reference);
    let scans: Vec<ScanPoints> = scans
        .into_iter()
        .zip(&odo)
        .map(|(s, o)| ScanPoints::new(*o, s.points))
        .collect();
    let loc = localise(&scans, &SlamConfig::default());
    let wall_s = t.elapsed().as_secs_f64();
    let est: Vec<(f64, f64, f64)> = loc.poses.iter().map(|p| p.pose()).collect();
    let odo: Vec<(f64, f64, f64)> = odo.iter().map(|p| p.pose()).collect();
    Ok(LogRow {
        name: "intel-good-odometry".to_string(),
        ate: (
            ate_fitted(&est, &reference).mean_m,
            ate_fitted(&odo, &reference).mean_m,
        ),
        ate_first: (ate(&est, &reference).mean_m, ate(&odo, &reference).mean_m),
        rpe: (rpe(&est, &reference).mean_m, rpe(&odo, &reference).mean_m),
        relations: (
            rpe_relations(&est, &reference, 2.0).mean_m,
            rpe_relations(&odo, &reference, 2.0).mean_m,
        ),
        loop_closures: loc.loop_closures,
        wall_s,
        no_return,
        step_ms_500: None,
        run: None,
        reference,
        points: Vec::new(),
    })
}

/// One row of the table of what sets the component count.
pub struct WhyRow {
    /// ε_max.
    pub eps: f64,
    /// Bhattacharyya distance of the merge.
    pub merge: f64,
    /// Beam order stride (1: in order).
    pub stride: usize,
    /// Global components at the end.
    pub global: usize,
    /// Mean components of a local model (10 scans).
    pub per_local: f64,
    /// ATE with the correction (m).
    pub ate: f64,
}

/// Runs everything (the runs are deterministic; `quick` maps the Intel log at ε_max 0.01 only).
pub fn run(root: &Path, quick: bool) -> Result<Results, String> {
    let e = |x: igmn_mapping::MapError| x.to_string();
    let mut coarse = Vec::new();
    for (sensor, name, eps) in [
        (Sensor::Laser, "laser", 0.1),
        (Sensor::Laser, "laser", 0.01),
        (Sensor::Sonar, "sonar", 0.01),
    ] {
        let run = simulated_run(&SimSettings::paper(sensor, eps)).map_err(e)?;
        coarse.push((name.to_string(), eps, run));
    }
    let laser = vec![
        (0.1, simulated(Sensor::Laser, 0.1, 10, 1).map_err(e)?),
        (0.01, simulated(Sensor::Laser, 0.01, 10, 1).map_err(e)?),
    ];
    let sonar = simulated(Sensor::Sonar, 0.01, 100, 1).map_err(e)?;
    let log = CarmenLog::read(root.join("datasets/carmen/intel-corrected.log.gz"))
        .map_err(|x| x.to_string())?;
    let mut intel = Vec::new();
    let eps: &[f64] = if quick { &[0.01] } else { &[0.1, 0.01] };
    for &eps in eps {
        intel.push((eps, carmen(&log, eps).map_err(e)?));
    }
    let mut why = Vec::new();
    let eps_why: &[f64] = if quick { &[0.1] } else { &[0.1, 0.01] };
    for &eps in eps_why {
        for (merge, stride) in [(1.0, 1), (2.0, 1), (4.0, 1), (8.0, 1), (1.0, 37)] {
            let mut set = SimSettings::new(Sensor::Laser, eps);
            (set.merge_distance, set.stride) = (merge, stride);
            let run = simulated_run(&set).map_err(e)?;
            let steps = run.corrected.steps();
            why.push(WhyRow {
                eps,
                merge,
                stride,
                global: run.corrected.global().len(),
                per_local: steps.iter().map(|s| s.local as f64).sum::<f64>()
                    / steps.len().max(1) as f64,
                ate: run.ate.0.mean_m,
            });
        }
    }
    let mut logs = Vec::new();
    for name in LOGS {
        logs.push(log_row(root, name)?);
    }
    logs.push(good_odometry_row(root)?);
    Ok(Results {
        coarse,
        laser,
        sonar,
        intel,
        why,
        logs,
    })
}

fn by_eps(v: &[(f64, Run)], eps: f64) -> Option<&Run> {
    v.iter().find(|(e, _)| *e == eps).map(|(_, r)| r)
}

fn ate_json(r: &Run) -> serde_json::Value {
    serde_json::json!({ "corrected": r.ate.0.mean_m, "uncorrected": r.ate.1.mean_m })
}

/// A trajectory's errors as the report's table of trajectory errors gives them.
fn errors_json(ate: &Errors, rpe: &Errors) -> serde_json::Value {
    serde_json::json!({
        "ate_mean_m": ate.mean_m, "ate_max_m": ate.spread_m,
        "ate_mean_deg": ate.mean_deg, "ate_max_deg": ate.spread_deg,
        "rpe_mean_m": rpe.mean_m, "rpe_sd_m": rpe.spread_m,
        "rpe_mean_deg": rpe.mean_deg, "rpe_sd_deg": rpe.spread_deg,
    })
}

/// The rest of what the report's table gives for a run: the largest ATE, the per-scan RPE and
/// the corrections accepted.
fn details_json(r: &Run) -> serde_json::Value {
    serde_json::json!({
        "errors": { "corrected": errors_json(&r.ate.0, &r.rpe.0), "uncorrected": errors_json(&r.ate.1, &r.rpe.1) },
        "ate_max_m": { "corrected": r.ate.0.spread_m, "uncorrected": r.ate.1.spread_m },
        "rpe_m": { "corrected": r.rpe.0.mean_m, "uncorrected": r.rpe.1.mean_m },
        "corrections_accepted": r.corrected.steps().iter().filter(|x| x.accepted).count(),
        "mapping_steps": r.corrected.steps().len(),
    })
}

/// `mapping/results.json` (the keys of the mapping issue).
pub fn results_json(r: &Results) -> serde_json::Value {
    let laser01 = by_eps(&r.laser, 0.01).expect("run");
    let intel01 = by_eps(&r.intel, 0.01).expect("run");
    let comps = |v: &[(f64, Run)]| {
        serde_json::Value::Object(
            v.iter()
                .map(|(e, run)| (format!("{e}"), run.corrected.global().len().into()))
                .collect(),
        )
    };
    let g = intel01.corrected.global();
    let file = g.to_bytes().map(|b| b.len()).unwrap_or(0);
    let coarse = |name: &str, eps: f64| {
        r.coarse
            .iter()
            .find(|(n, e, _)| n == name && *e == eps)
            .map(|(_, _, run)| run.corrected.global().len())
    };
    serde_json::json!({
        "sim_laser": {
            "components": coarse("laser", 0.1),
            "components_literal": comps(&r.laser),
            "ate_m": ate_json(laser01),
            "ate_m_by_eps": r.laser.iter().map(|(e, x)| (format!("{e}"), ate_json(x))).collect::<serde_json::Map<_, _>>(),
            "details_by_eps": r.laser.iter().map(|(e, x)| (format!("{e}"), details_json(x))).collect::<serde_json::Map<_, _>>(),
            "settings": "components: the paper preset, eps_max 0.1, domain the walls grown by the laser's 80 m reach, dead-reckoned; components_literal and ate_m: the literal reading (domain grown by 1 m) with the per-local-model pose correction, ate_m at eps_max 0.01; 10 scans per local model; one loop, odometry seed 1",
        },
        "sim_laser_fine": {
            "components": coarse("laser", 0.01),
            "settings": "the paper preset, eps_max 0.01, domain the walls grown by 80 m, dead-reckoned",
        },
        "sim_sonar": {
            "components": coarse("sonar", 0.01),
            "components_literal": r.sonar.corrected.global().len(),
            "ate_m": ate_json(&r.sonar),
            "details": details_json(&r.sonar),
            "settings": "eps_max 0.01; 100 scans per local model",
        },
        "intel": {
            "components": g.len(),
            "ate_m": ate_json(intel01),
            "rpe_m": { "corrected": intel01.rpe.0.mean_m, "uncorrected": intel01.rpe.1.mean_m },
            "ate_m_by_eps": r.intel.iter().map(|(e, x)| (format!("{e}"), ate_json(x))).collect::<serde_json::Map<_, _>>(),
            "details_by_eps": r.intel.iter().map(|(e, x)| (format!("{e}"), details_json(x))).collect::<serde_json::Map<_, _>>(),
            "settings": "eps_max 0.01; 10 scans per local model; dead reckoning = last ODOM before each FLASER",
        },
        "why": r.why.iter().map(|w| serde_json::json!({
            "eps_max": w.eps, "merge_distance": w.merge, "beam_stride": w.stride,
            "local_components_mean": w.per_local, "global_components": w.global, "ate_corrected_m": w.ate,
        })).collect::<Vec<_>>(),
        "logs": r.logs.iter().map(|l| serde_json::json!({
            "name": l.name,
            "ate_m": { "corrected": l.ate_first.0, "odometry": l.ate_first.1 },
            "ate_fitted_m": { "corrected": l.ate.0, "odometry": l.ate.1 },
            "rpe_m": { "corrected": l.rpe.0, "odometry": l.rpe.1 },
            "loop_closures": l.loop_closures,
            "wall_s": l.wall_s,
            "step_ms_over_500_components": l.step_ms_500.map(|x| x.0),
            "steps_over_500_components": l.step_ms_500.map(|x| x.1),
            "no_return_m": l.no_return,
            "rpe_relations_2m_m": { "corrected": l.relations.0, "odometry": l.relations.1 },
            "components": l.run.as_ref().map(|x| x.mapper.global().len()),
        })).collect::<Vec<_>>(),
        "match_merge_ms": step_times(intel01.corrected.steps()).into_iter()
            .map(|(k, ms)| serde_json::json!({ "components": k, "ms": ms })).collect::<Vec<_>>(),
        "bytes_per_component": {
            "memory": g.component_bytes() as f64 / g.len().max(1) as f64,
            "file": file as f64 / g.len().max(1) as f64,
            "parameters": 8 * 8,
        },
    })
}

fn bounds(walls: &[(f64, f64, f64, f64)], pts: &[(f64, f64)]) -> (f64, f64, f64, f64) {
    let it = walls
        .iter()
        .flat_map(|w| [(w.0, w.1), (w.2, w.3)])
        .chain(pts.iter().copied());
    it.fold(
        (f64::MAX, f64::MIN, f64::MAX, f64::MIN),
        |(a, b, c, d), p| (a.min(p.0), b.max(p.0), c.min(p.1), d.max(p.1)),
    )
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

type Chart<'a, 'b> = ChartContext<
    'a,
    BitMapBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Draws a panel at equal x/y scale, metres on both axes, with room for a legend band above,
/// and hands the chart to `f`.
fn with_panel(
    area: &Area<'_>,
    title: &str,
    (x0, x1, y0, y1): (f64, f64, f64, f64),
    band: f64,
    legend: bool,
    f: impl FnOnce(&mut Chart<'_, '_>) -> Result<(), String>,
) -> Result<(), String> {
    let (xr, yr) = equal_aspect(area.dim_in_pixel(), (x0, x1, y0, y1), 1.0, band);
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 16))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(xr, yr)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(|e| e.to_string())?;
    f(&mut chart)?;
    if legend {
        draw_legend(&mut chart, SeriesLabelPosition::UpperMiddle, 12, 0.9)?;
    }
    Ok(())
}

/// The simulated runs, one row each (laser ε_max 0.1, laser 0.01, sonar 0.01: the paper's
/// Figures 11–12, 13–14, 15–16): component ellipses (Mahalanobis 2) over the true walls, and
/// the occupancy the components define.
pub fn figure_sim(r: &Results, path: &Path) -> Result<(), String> {
    init_fonts()?;
    let world = World::mapping_loop();
    let walls: Vec<(f64, f64, f64, f64)> = world
        .walls
        .iter()
        .map(|w| (w.a.x, w.a.y, w.b.x, w.b.y))
        .collect();
    let rows = r.coarse.len().max(1);
    let root = BitMapBackend::new(path, (1800, 520 * rows as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let areas = root.split_evenly((rows, 2));
    let b = bounds(&walls, &[]);
    for (i, (name, e, run)) in r.coarse.iter().enumerate() {
        let figs = match (name.as_str(), *e == 0.1) {
            ("laser", true) => "the paper's Figs. 11 and 12",
            ("laser", false) => "the paper's Figs. 13 and 14",
            _ => "the paper's Figs. 15 and 16",
        };
        let title = format!(
            "{name}, ε_max = {e}, paper preset: {} components ({figs})",
            run.corrected.global().len()
        );
        with_panel(&areas[2 * i], &title, b, 4.0, true, |chart| {
            for (k, w) in walls.iter().enumerate() {
                let s = chart
                    .draw_series(LineSeries::new(
                        [(w.0, w.1), (w.2, w.3)],
                        LIGHT_GREY.stroke_width(1),
                    ))
                    .map_err(|e| e.to_string())?;
                if k == 0 {
                    s.label("true walls").legend(|(x, y)| {
                        PathElement::new([(x, y), (x + 18, y)], LIGHT_GREY.stroke_width(2))
                    });
                }
            }
            let mut first = true;
            for c in run.corrected.global().components() {
                let (m, cv) = (c.mean(), c.covariance());
                let pts = ellipse([m[0], m[1]], [cv[0], cv[1], cv[2], cv[3]], 2.0);
                let s = chart
                    .draw_series(LineSeries::new(pts, BLUE.stroke_width(1)))
                    .map_err(|e| e.to_string())?;
                if first {
                    s.label("components (Mahalanobis distance 2)")
                        .legend(|(x, y)| {
                            PathElement::new([(x, y), (x + 18, y)], BLUE.stroke_width(2))
                        });
                    first = false;
                }
            }
            Ok(())
        })?;
        occupancy_panel(
            &areas[2 * i + 1],
            &format!("occupancy, {name} ε_max = {e}"),
            run,
            b,
            &walls,
        )?;
    }
    root.present().map_err(|e| e.to_string())
}

/// The occupancy of a run's map (grey: black is p → 1), the true walls if any, and a scale.
fn occupancy_panel(
    area: &Area<'_>,
    title: &str,
    run: &Run,
    b: (f64, f64, f64, f64),
    walls: &[(f64, f64, f64, f64)],
) -> Result<(), String> {
    let res = 0.1;
    let grid = Grid::from_map(
        run.corrected.global(),
        (b.0 - 1.0, b.1 + 1.0),
        (b.2 - 1.0, b.3 + 1.0),
        res,
    )
    .map_err(|e| e.to_string())?;
    let grey = |p: f64| {
        let v = ((1.0 - p.clamp(0.0, 1.0)) * 255.0) as u8;
        RGBColor(v, v, v)
    };
    with_panel(area, title, b, 4.0, true, |chart| {
        chart
            .draw_series((0..grid.height).flat_map(|r| {
                let g = &grid;
                (0..g.width).filter_map(move |c| {
                    let p = g.p[r * g.width + c];
                    (p > 0.02).then(|| {
                        let x = g.origin.0 + c as f64 * g.resolution;
                        let y = g.origin.1 + r as f64 * g.resolution;
                        Rectangle::new(
                            [(x, y), (x + g.resolution, y + g.resolution)],
                            grey(p).filled(),
                        )
                    })
                })
            }))
            .map_err(|e| e.to_string())?;
        for (k, w) in walls.iter().enumerate() {
            let s = chart
                .draw_series(LineSeries::new(
                    [(w.0, w.1), (w.2, w.3)],
                    ORANGE.mix(0.6).stroke_width(1),
                ))
                .map_err(|e| e.to_string())?;
            if k == 0 {
                s.label("true walls").legend(|(x, y)| {
                    PathElement::new([(x, y), (x + 18, y)], ORANGE.stroke_width(2))
                });
            }
        }
        // The scale, as legend entries (cells below p = 0.02 are left white).
        for step in [0.1, 0.25, 0.5, 0.75, 1.0] {
            let col = grey(step);
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(|e| e.to_string())?
                .label(format!("occupancy p = {step:.2}"))
                .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 18, y + 6)], col.filled()));
        }
        Ok(())
    })
}

/// The Intel log: the occupancy of the map and the three trajectories.
pub fn figure_intel(r: &Results, path: &Path) -> Result<(), String> {
    init_fonts()?;
    let run = by_eps(&r.intel, 0.01).ok_or("no run")?;
    let root = BitMapBackend::new(path, (1800, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let areas = root.split_evenly((1, 2));
    let pts: Vec<(f64, f64)> = run
        .reference
        .iter()
        .chain(run.corrected.trajectory())
        .chain(run.uncorrected.trajectory())
        .map(|p| (p.0, p.1))
        .collect();
    let mut comps: Vec<(f64, f64)> = Vec::new();
    for c in run.corrected.global().components() {
        comps.push((c.mean()[0], c.mean()[1]));
    }
    let b = bounds(&[], &[pts.clone(), comps].concat());
    occupancy_panel(
        &areas[0],
        &format!(
            "Intel Research Lab: occupancy of the corrected map (ε_max = 0.01, {} components)",
            run.corrected.global().len()
        ),
        run,
        b,
        &[],
    )?;
    with_panel(
        &areas[1],
        "trajectories (first poses aligned)",
        b,
        8.0,
        true,
        |chart| {
            let align = |t: &[(f64, f64, f64)]| -> Vec<(f64, f64)> {
                let r0 = run.reference[0];
                let a = igmn_mapping::Rigid::of_pose(r0.0, r0.1, r0.2)
                    .compose(&igmn_mapping::Rigid::of_pose(t[0].0, t[0].1, t[0].2).inverse());
                t.iter()
                    .map(|p| {
                        let q = a.apply((p.0, p.1));
                        (q.0, q.1)
                    })
                    .collect()
            };
            for (name, t, col) in [
                (
                    "reference (the log's corrected poses)",
                    run.reference.clone(),
                    BLACK,
                ),
                ("odometry", run.uncorrected.trajectory().to_vec(), ORANGE),
                (
                    "IGMN map, corrected",
                    run.corrected.trajectory().to_vec(),
                    GREEN,
                ),
            ] {
                let line = align(&t);
                chart
                    .draw_series(LineSeries::new(line, col.stroke_width(2)))
                    .map_err(|e| e.to_string())?
                    .label(name)
                    .legend(move |(x, y)| {
                        PathElement::new([(x, y), (x + 18, y)], col.stroke_width(2))
                    });
            }
            Ok(())
        },
    )?;
    root.present().map_err(|e| e.to_string())
}

/// Every log: our IGMN map (occupancy, along the localised trajectory) beside the reference
/// (the log's readings placed at its corrected poses, the picture `NAME-corrected.png` draws).
pub fn figure_logs(r: &Results, path: &Path) -> Result<(), String> {
    init_fonts()?;
    let rows: Vec<&LogRow> = r.logs.iter().filter(|l| l.run.is_some()).collect();
    let root = BitMapBackend::new(path, (1800, 850 * rows.len().max(1) as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let areas = root.split_evenly((rows.len().max(1), 2));
    for (k, l) in rows.iter().enumerate() {
        let run = l.run.as_ref().expect("kept");
        // Both panels in the reference frame: our trajectory aligned at its first pose.
        let r0 = l.reference[0];
        let e0 = run.localised.poses[0];
        let align = Rigid::of_pose(r0.0, r0.1, r0.2).compose(&e0.inverse());
        let mut refpts = Vec::new();
        for (p, pts) in l.reference.iter().zip(&l.points) {
            let pose = Rigid::of_pose(p.0, p.1, p.2);
            refpts.extend(pts.iter().step_by(2).map(|&q| pose.apply(q)));
        }
        let b = bounds(&[], &refpts);
        let title = format!(
            "{}: {} components; ATE first pose {:.2} m (odometry {:.2}), least sq. {:.2} m (odometry {:.2}); {} loops",
            l.name,
            run.mapper.global().len(),
            l.ate_first.0,
            l.ate_first.1,
            l.ate.0,
            l.ate.1,
            l.loop_closures
        );
        let traj: Vec<(f64, f64)> = run
            .localised
            .poses
            .iter()
            .map(|p| align.apply((p.tx, p.ty)))
            .collect();
        with_panel(&areas[2 * k], &title, b, 4.0, true, |chart| {
            // The map is in our frame: each cell is drawn at its aligned place.
            let (lo, hi) = map_bounds(run);
            let g = Grid::from_map(run.mapper.global(), (lo.0, hi.0), (lo.1, hi.1), 0.2)
                .map_err(|e| e.to_string())?;
            chart
                .draw_series((0..g.height).flat_map(|row| {
                    let g = &g;
                    (0..g.width).filter_map(move |c| {
                        let p = g.p[row * g.width + c];
                        (p > 0.1).then(|| {
                            let v = ((1.0 - p.min(1.0)) * 255.0) as u8;
                            let q = align.apply((
                                g.origin.0 + (c as f64 + 0.5) * g.resolution,
                                g.origin.1 + (row as f64 + 0.5) * g.resolution,
                            ));
                            let h = 0.5 * g.resolution;
                            Rectangle::new(
                                [(q.0 - h, q.1 - h), (q.0 + h, q.1 + h)],
                                RGBColor(v, v, v).filled(),
                            )
                        })
                    })
                }))
                .map_err(|e| e.to_string())?;
            chart
                .draw_series(LineSeries::new(traj.clone(), GREEN.stroke_width(1)))
                .map_err(|e| e.to_string())?
                .label("our trajectory (first pose aligned)")
                .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], GREEN.stroke_width(2)));
            // The scale, as legend entries (cells below p = 0.1 are left white).
            for step in [0.1, 0.25, 0.5, 0.75, 1.0] {
                let v = ((1.0 - step) * 255.0) as u8;
                let col = RGBColor(v, v, v);
                chart
                    .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                    .map_err(|e| e.to_string())?
                    .label(format!("occupancy p = {step:.2}"))
                    .legend(move |(x, y)| {
                        Rectangle::new([(x, y - 6), (x + 18, y + 6)], col.filled())
                    });
            }
            Ok(())
        })?;
        with_panel(
            &areas[2 * k + 1],
            &format!(
                "{}: reference (the log's readings at its corrected poses)",
                l.name
            ),
            b,
            4.0,
            false,
            |chart| {
                chart
                    .draw_series(refpts.iter().map(|&p| Pixel::new(p, RGBColor(40, 40, 40))))
                    .map_err(|e| e.to_string())?;
                Ok(())
            },
        )?;
    }
    root.present().map_err(|e| e.to_string())
}

/// The box of a run's components (means ± 3σ).
fn map_bounds(run: &SlamRun) -> ((f64, f64), (f64, f64)) {
    let (mut lo, mut hi) = (
        (f64::INFINITY, f64::INFINITY),
        (f64::NEG_INFINITY, f64::NEG_INFINITY),
    );
    for c in run.mapper.global().components() {
        let (mu, cv) = (c.mean(), c.covariance());
        let (sx, sy) = (3.0 * cv[0].sqrt(), 3.0 * cv[3].sqrt());
        lo = (lo.0.min(mu[0] - sx), lo.1.min(mu[1] - sy));
        hi = (hi.0.max(mu[0] + sx), hi.1.max(mu[1] + sy));
    }
    (lo, hi)
}

/// Which logs meet the targets (ATE ≤ 0.30 m and below odometry's, consecutive RPE ≤
/// odometry's; the good-odometry log: ATE ≤ max(0.15 m, 1.5 × odometry's)).
fn logs_verdict(r: &Results) -> String {
    let verdict = |pick: &dyn Fn(&LogRow) -> (f64, f64)| {
        let (mut pass, mut fail) = (Vec::new(), Vec::new());
        for l in &r.logs {
            let (ours, odo) = pick(l);
            let ok = if l.run.is_none() {
                ours <= (1.5 * odo).max(0.15)
            } else {
                ours <= 0.30 && ours < odo && l.rpe.0 <= l.rpe.1
            };
            if ok {
                pass.push(l.name.clone());
            } else {
                fail.push(format!("{} ({ours:.2} m)", l.name));
            }
        }
        match (pass.is_empty(), fail.is_empty()) {
            (_, true) => format!("met by every log ({})", pass.join(", ")),
            (true, false) => format!("met by none (not by {})", fail.join(", ")),
            (false, false) => format!("met by {}; not met by {}", pass.join(", "), fail.join(", ")),
        }
    };
    format!(
        "The targets (ATE ≤ 0.30 m and below odometry's, consecutive RPE ≤ odometry's; on the \
         good-odometry log ATE ≤ max(0.15 m, 1.5 × odometry's)) — with the least-squares ATE: {}. \
         With the first-pose ATE: {}.",
        verdict(&|l: &LogRow| l.ate),
        verdict(&|l: &LogRow| l.ate_first)
    )
}

/// The table of the logs (Markdown).
pub fn logs_table(r: &Results) -> String {
    let mut s = String::from(
        "| log | no return (found) | ATE ours (least-squares aligned) | odometry | ATE ours (first pose aligned) | odometry | RPE ours | RPE odometry | 2 m relations ours | odometry | loop closures | wall (s) | mapping step, > 500 components (median) |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for l in &r.logs {
        s.push_str(&format!(
            "| {} | {} | {:.3} m | {:.3} m | {:.3} m | {:.3} m | {:.3} m | {:.3} m | {:.3} m | {:.3} m | {} | {:.1} | {} |\n",
            l.name,
            l.no_return.map_or("—".into(), |v| format!("{v} m")),
            l.ate.0,
            l.ate.1,
            l.ate_first.0,
            l.ate_first.1,
            l.rpe.0,
            l.rpe.1,
            l.relations.0,
            l.relations.1,
            l.loop_closures,
            l.wall_s,
            l.step_ms_500
                .map_or("—".into(), |(ms, n)| format!("{ms:.1} ms ({n} steps)"))
        ));
    }
    s
}

/// Report section.
pub fn report(r: &Results, sim_fig: &str, intel_fig: &str, logs_fig: &str) -> String {
    let mut s = format!(
        "**`igmn map` on the four CARMEN logs** (defaults, no per-log setting: per-scan ICP from \
         the odometry prior, a correlative search where ICP does not fit, submaps of 10 scans, \
         loop closures verified by fit, ambiguity and the walls' constraint, the pose graph by \
         Levenberg–Marquardt, then odometry links between consecutive submaps weighted by how \
         well odometry agrees with the solved graph, solved once more, and every scan refined \
         once by ICP against the readings of all the others at their solved poses — the first \
         scan included, which anchors the graph and until then has only the odometry's pose; \
         the IGMN map at ε_max 0.01 learned along the final trajectory). \
         ATE: mean position error after the least-squares rigid alignment of the positions \
         (Horn; `evo_ape --align`), beside it the same with the first poses aligned (the \
         figure the logs' own description quotes for odometry, which carries any error of the \
         first heading to the whole run); RPE: mean error of the motion \
         between consecutive scans; relations: the same between scans 2 m apart along the \
         reference path (Kümmerle et al. 2009). One run each on this machine (2 cores); \
         `intel-good-odometry` feeds Intel's reference increments with a ±1 cm / ±0.003 rad \
         wobble as its odometry (the no-harm check: ATE must stay ≤ max(0.15 m, 1.5 × the \
         odometry's)).\n\n{}\n{}\n\n![our maps beside the reference]({logs_fig})\n\n",
        logs_table(r),
        logs_verdict(r)
    );
    s.push_str(
        "**The paper's maps, with the paper preset** (the readings issue's choice, \
         docs/readings.md: eq. 2 as printed with δ = 0.01 over the domain every reading can fall \
         in — the loop's walls grown by the sensor's reach, 80 m for the laser and 5 m for the \
         sonars — and the error-driven test on the map's one region), along the dead-reckoned \
         loop:\n\n| run | paper | components |\n|---|---:|---:|\n",
    );
    for (name, e, run) in &r.coarse {
        let paper = match (name.as_str(), *e) {
            ("laser", 0.1) => "9",
            ("laser", _) => "76",
            _ => "no count (the paper used the real Pioneer's sonars)",
        };
        s.push_str(&format!(
            "| simulated {name}, ε_max = {e} | {paper} | {} |\n",
            run.corrected.global().len()
        ));
    }
    s.push_str(
        "\n**The pose correction per local model** (the literal reading: the domain grown by 1 m, \
         every region's error):\n\n",
    );
    s.push_str(
        "One loop of the simulated mapping world (two 2.3 × 30 m corridors joined by two \
         2.3 × 10 m ones, doors, saliences, boxes), waypoint follower at 0.5 m/s with drifting \
         odometry (odometry seed 1), SICK laser (181 beams, 180°, 80 m, 1 cm noise) every \
         100 ms, 10 scans per local model; the 8 sonars with 100 scans per local model. \
         δ = 0.01 of the world's bounding box + 1 m. The Intel Research Lab log (910 scans) \
         from its raw odometry, the last ODOM before each FLASER. Pose correction: each local \
         model's readings aligned to the global map (docs/mapping.md). ATE: mean distance to \
         the reference after aligning the first pose; RPE: mean translational error of the \
         motion between consecutive scans.\n\n\
         | run | paper | components | ATE corrected / odometry | RPE corrected / odometry | corrections accepted |\n\
         |---|---|---:|---:|---:|---:|\n",
    );
    let row = |s: &mut String, name: &str, paper: &str, run: &Run| {
        s.push_str(&format!(
            "| {name} | {paper} | {} | {:.3} / {:.3} m | {:.4} / {:.4} m | {} of {} |\n",
            run.corrected.global().len(),
            run.ate.0.mean_m,
            run.ate.1.mean_m,
            run.rpe.0.mean_m,
            run.rpe.1.mean_m,
            run.corrected.steps().iter().filter(|x| x.accepted).count(),
            run.corrected.steps().len()
        ));
    };
    for (e, run) in &r.laser {
        let paper = if *e == 0.1 {
            "9 components"
        } else {
            "76 components"
        };
        row(&mut s, &format!("simulated laser, ε_max = {e}"), paper, run);
    }
    row(
        &mut s,
        "simulated sonar, ε_max = 0.01",
        "no count (the paper used the real Pioneer's sonars)",
        &r.sonar,
    );
    for (e, run) in &r.intel {
        row(
            &mut s,
            &format!("Intel lab log, ε_max = {e}"),
            "— (published 2-D laser SLAM: RPE of a few cm, Kümmerle et al. 2009)",
            run,
        );
    }
    // Every trajectory error the mapping issue names, for every run.
    s.push_str(
        "\nTrajectory errors in full — ATE after aligning the first pose (mean / max, metres and \
         degrees), RPE between consecutive scans (mean ± standard deviation):\n\n\
         | run | trajectory | ATE m (mean / max) | ATE ° (mean / max) | RPE m | RPE ° |\n\
         |---|---|---:|---:|---:|---:|\n",
    );
    let mut all_runs: Vec<(String, &Run)> = r
        .laser
        .iter()
        .map(|(e, x)| (format!("simulated laser, ε_max = {e}"), x))
        .collect();
    all_runs.push(("simulated sonar, ε_max = 0.01".into(), &r.sonar));
    for (e, x) in &r.intel {
        all_runs.push((format!("Intel lab log, ε_max = {e}"), x));
    }
    for (name, run) in &all_runs {
        for (which, a, p) in [
            ("corrected", &run.ate.0, &run.rpe.0),
            ("odometry", &run.ate.1, &run.rpe.1),
        ] {
            s.push_str(&format!(
                "| {name} | {which} | {:.3} / {:.3} | {:.2} / {:.2} | {:.4} ± {:.4} | {:.3} ± {:.3} |\n",
                a.mean_m, a.spread_m, a.mean_deg, a.spread_deg, p.mean_m, p.spread_m, p.mean_deg,
                p.spread_deg
            ));
        }
    }
    if let Some(run) = by_eps(&r.intel, 0.01) {
        let t = step_times(run.corrected.steps());
        let big: Vec<&(usize, f64)> = t.iter().filter(|(k, _)| *k > 500).collect();
        let worst = big.iter().map(|x| x.1).fold(0.0, f64::max);
        let med = {
            let mut v: Vec<f64> = big.iter().map(|x| x.1).collect();
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(0.0)
        };
        s.push_str(&format!(
            "\nMatch + merge (alignment of the local model's readings and absorption into the global \
             map) on the Intel log once the global map has more than 500 components: median \
             {med:.1} ms, worst {worst:.1} ms over {} steps (paper: under 30 ms with more than 500 \
             units, for a whole mapping step). `docs/bench/mapping.md` measures its growth up to \
             2,000 components.\n",
            big.len()
        ));
    }
    // Which runs the correction helped, from the numbers of this run.
    let all: Vec<(String, &Run)> = r
        .laser
        .iter()
        .map(|(e, x)| (format!("the simulated laser loop at ε_max = {e}"), x))
        .chain(std::iter::once((
            "the simulated sonar loop".to_string(),
            &r.sonar,
        )))
        .chain(
            r.intel
                .iter()
                .map(|(e, x)| (format!("the Intel log at ε_max = {e}"), x)),
        )
        .collect();
    let (helped, hurt): (Vec<_>, Vec<_>) = all
        .iter()
        .partition(|(_, x)| x.ate.0.mean_m < x.ate.1.mean_m);
    let names = |v: &[&(String, &Run)]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.iter().map(|x| x.0.clone()).collect::<Vec<_>>().join(", ")
        }
    };
    let rpe_worse = all
        .iter()
        .filter(|(_, x)| x.rpe.0.mean_m > x.rpe.1.mean_m)
        .count();
    s.push_str(
        "\n**What sets the component count** (simulated laser loop; the merge absorbs a local \
         component into the nearest global one within the given Bhattacharyya distance, 1 by \
         default; stride 37 learns each scan's beams in the order 37·i mod 181 instead of \
         beam order):\n\n| ε_max | merge distance | beam order | components of a local model \
         (mean) | global components | ATE corrected |\n|---:|---:|---|---:|---:|---:|\n",
    );
    for w in &r.why {
        s.push_str(&format!(
            "| {} | {} | {} | {:.1} | {} | {:.3} m |\n",
            w.eps,
            w.merge,
            if w.stride == 1 {
                "in order".to_string()
            } else {
                format!("stride {}", w.stride)
            },
            w.per_local,
            w.global,
            w.ate
        ));
    }
    if let Some(w) = r
        .why
        .iter()
        .find(|w| w.eps == 0.1 && w.merge == 1.0 && w.stride == 1)
    {
        s.push_str(&format!(
            "\nAt ε_max = 0.1 one local model of 10 scans already holds {:.1} components on \
             average, more than the paper's whole map of 9: the error-driven test creates them \
             within the local model, before any merge. The global count then follows the merge \
             rule, which the paper does not give; the beam order hardly matters.\n",
            w.per_local
        ));
    }
    s.push_str(&format!(
        "\nThe pose correction lowers the absolute error of: {}; it raises it for: {}. \
         It raises the relative error in {rpe_worse} of {} runs: a correction moves a whole local \
         model at once, so consecutive scans across a correction jump, and nothing closes the \
         loop (this is the paper's correction; `igmn map` above localises per scan and closes loops). In the figure, besides the wall-aligned components, components span corridors and \
         sit in free space, and the coarse map's long chords pull alignments astray.\n\n\
         ![mapping, simulated]({sim_fig})\n\n![mapping, Intel lab]({intel_fig})\n",
        names(&helped),
        names(&hurt),
        all.len()
    ));
    s
}
