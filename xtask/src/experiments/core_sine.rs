//! core-sine: igmn-core learns y = sin x from one pass of 2,000 samples and recalls y from x,
//! with the paper's defaults, for two orders of the same samples (a sweep along x, as a data
//! flow, and a shuffled order).

use std::path::Path;
use std::time::Instant;

use igmn_core::{Igmn, IgmnConfig, Region};
use plotters::prelude::*;

use super::plot::palette::{BLUE, ORANGE};
use super::plot::{draw_legend, ellipse, init_fonts};

/// Order in which the samples are presented.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Order {
    /// x increasing: a data flow.
    Sweep,
    /// A fixed permutation (i ↦ 7919·i mod n).
    Shuffled,
}

/// Settings (defaults: the paper's δ and ε_max).
#[derive(Debug, Clone)]
pub struct Settings {
    /// Samples learned.
    pub samples: usize,
    /// δ.
    pub delta: f64,
    /// ε_max.
    pub eps_max: f64,
    /// Points of the evaluation grid.
    pub grid: usize,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            samples: 2000,
            delta: 0.01,
            eps_max: 0.1,
            grid: 400,
        }
    }
}

/// What one run produced.
#[derive(Debug, Clone)]
pub struct Run {
    /// Sample order.
    pub order: Order,
    /// The removal rule: the library's rate rule (`false`) or the public code's absolute
    /// rule (`true`).
    pub absolute: bool,
    /// (x, y) learned.
    pub samples: Vec<(f64, f64)>,
    /// (x, recalled y, its standard deviation).
    pub recall: Vec<(f64, f64, f64)>,
    /// Component means and covariances.
    pub components: Vec<([f64; 2], [f64; 4])>,
    /// Root-mean-square error of the recall against sin x.
    pub rmse: f64,
    /// Components created over the run.
    pub created: u64,
    /// Components removed over the run.
    pub removed: u64,
    /// Wall time per learned sample (µs).
    pub us_per_sample: f64,
}

/// Runs both orders with the library's removal rule, then both with the public code's
/// absolute rule.
pub fn run(s: &Settings) -> Result<Vec<Run>, String> {
    [false, true]
        .into_iter()
        .flat_map(|absolute| [Order::Sweep, Order::Shuffled].map(|o| (o, absolute)))
        .map(|(order, absolute)| run_one(s, order, absolute).map_err(|e| e.to_string()))
        .collect()
}

fn run_one(s: &Settings, order: Order, absolute: bool) -> Result<Run, igmn_core::IgmnError> {
    let pi = std::f64::consts::PI;
    let cfg = IgmnConfig::classic(vec![
        Region::uniform("x", 1, -pi, pi),
        Region::uniform("y", 1, -1.0, 1.0),
    ])
    .delta(s.delta)
    .novelty(igmn_core::Novelty::ErrorDriven { eps_max: s.eps_max });
    let cfg = if absolute {
        cfg.removal(igmn_core::Removal::Absolute)
    } else {
        cfg
    };
    let mut net = Igmn::new(cfg)?;
    let n = s.samples;
    let samples: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let k = match order {
                Order::Sweep => i,
                Order::Shuffled => (i * 7919) % n,
            };
            let x = -pi + 2.0 * pi * k as f64 / n as f64;
            (x, x.sin())
        })
        .collect();
    let t = Instant::now();
    for &(x, y) in &samples {
        net.learn(&[x, y])?;
    }
    let us_per_sample = t.elapsed().as_secs_f64() * 1e6 / n as f64;
    let mut recall = Vec::with_capacity(s.grid);
    let mut sq = 0.0;
    for i in 0..s.grid {
        let x = -pi + 2.0 * pi * (i as f64 + 0.5) / s.grid as f64;
        let e = net.recall(&["x"], &[x], &["y"])?;
        sq += (e.mean[0] - x.sin()).powi(2);
        recall.push((x, e.mean[0], e.std_dev()[0]));
    }
    let components = net
        .components()
        .map(|c| {
            let m = c.mean();
            let cv = c.covariance();
            ([m[0], m[1]], [cv[0], cv[1], cv[2], cv[3]])
        })
        .collect();
    Ok(Run {
        order,
        absolute,
        samples,
        recall,
        components,
        rmse: (sq / s.grid as f64).sqrt(),
        created: net.stats().created,
        removed: net.stats().removed,
        us_per_sample,
    })
}

/// Draws both orders (the library's removal rule) side by side: samples, sin x, recall ± 2σ,
/// component ellipses (2σ).
pub fn figure(runs: &[Run], path: &Path) -> Result<(), String> {
    init_fonts()?;
    let runs: Vec<&Run> = runs.iter().filter(|r| !r.absolute).collect();
    let root = BitMapBackend::new(path, (1400, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let panels = root.split_evenly((1, runs.len()));
    let pi = std::f64::consts::PI;
    for (area, r) in panels.iter().zip(runs.iter().copied()) {
        let title = format!(
            "{:?} order: {} components; RMSE of the recall against sin x {:.3}",
            r.order,
            r.components.len(),
            r.rmse
        );
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(44)
            .build_cartesian_2d(-pi..pi, -1.6..2.4)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .x_desc("x (rad)")
            .y_desc("y")
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| e.to_string())?;
        // The recalled ± 2σ band first, so samples, curves and ellipses stay visible on it.
        let mut band: Vec<(f64, f64)> =
            r.recall.iter().map(|&(x, m, s)| (x, m + 2.0 * s)).collect();
        band.extend(r.recall.iter().rev().map(|&(x, m, s)| (x, m - 2.0 * s)));
        chart
            .draw_series(std::iter::once(Polygon::new(band, BLUE.mix(0.18).filled())))
            .map_err(|e| e.to_string())?
            .label("recalled y ± 2σ")
            .legend(|(x, y)| {
                Rectangle::new([(x, y - 5), (x + 18, y + 5)], BLUE.mix(0.18).filled())
            });
        chart
            .draw_series(LineSeries::new(
                (0..=200).map(|i| {
                    let x = -pi + 2.0 * pi * i as f64 / 200.0;
                    (x, x.sin())
                }),
                BLACK.stroke_width(1),
            ))
            .map_err(|e| e.to_string())?
            .label("sin x")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK));
        chart
            .draw_series(LineSeries::new(
                r.recall.iter().map(|&(x, m, _)| (x, m)),
                BLUE.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label("recalled y")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLUE.stroke_width(2)));
        // Ellipses over the curves.
        for (i, (m, c)) in r.components.iter().enumerate() {
            let s = chart
                .draw_series(std::iter::once(PathElement::new(
                    ellipse(*m, *c, 2.0),
                    ORANGE.stroke_width(2),
                )))
                .map_err(|e| e.to_string())?;
            if i == 0 {
                s.label("component (2σ ellipse)").legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], ORANGE.stroke_width(2))
                });
            }
        }
        // The samples on top, so that they stay visible over the curves and the ellipses.
        chart
            .draw_series(
                r.samples
                    .iter()
                    .step_by(8)
                    .map(|&(x, y)| Circle::new((x, y), 2, BLACK.mix(0.55).filled())),
            )
            .map_err(|e| e.to_string())?
            .label("training samples (every 8th)")
            .legend(|(x, y)| Circle::new((x + 9, y), 2, BLACK.mix(0.55).filled()));
        // The y range leaves a band above the curve for the legend.
        draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, 14, 0.9)?;
    }
    root.present().map_err(|e| e.to_string())
}

/// `core-sine/results.json`: the settings and, per order, what the table of the report shows.
pub fn results_json(s: &Settings, runs: &[Run]) -> serde_json::Value {
    serde_json::json!({
        "samples": s.samples,
        "delta": s.delta,
        "eps_max": s.eps_max,
        "grid": s.grid,
        "runs": runs.iter().map(|r| serde_json::json!({
            "order": format!("{:?}", r.order),
            "removal": if r.absolute { "absolute (the public code's)" } else { "rate (the library's)" },
            "components": r.components.len(),
            "created": r.created,
            "removed": r.removed,
            "recall_rmse": r.rmse,
            "us_per_sample": r.us_per_sample,
        })).collect::<Vec<_>>(),
    })
}

/// Report section for the runs.
pub fn report(runs: &[Run], figure: &str) -> String {
    let rule = |r: &Run| {
        if r.absolute {
            "absolute (public code)"
        } else {
            "rate (library)"
        }
    };
    let mut s = String::from(
        "One pass over 2,000 samples of y = sin x, δ = 0.01, ε_max = 0.1 (the paper's values), \
         error-driven novelty with the posterior-mean reconstruction; recall of y from x on a \
         grid of 400 points. Each order runs with the library's removal rule (a component that \
         holds less than 1 % of the evidence of the vectors since its creation is removed, after \
         2D of them) and with the public code's absolute rule (sp < D + 1 after 2D updates).\n\n\
         | order | removal | components | created | removed | recall RMSE | µs / sample |\n\
         |---|---|---:|---:|---:|---:|---:|\n",
    );
    for r in runs {
        s.push_str(&format!(
            "| {:?} | {} | {} | {} | {} | {:.4} | {:.2} |\n",
            r.order,
            rule(r),
            r.components.len(),
            r.created,
            r.removed,
            r.rmse,
            r.us_per_sample
        ));
    }
    s.push_str(&format!(
        "\n![core-sine]({figure})\n\nThe figure shows the library's rule; `created` minus \
         `removed` is what is left.\n"
    ));
    let find = |o: Order, a: bool| runs.iter().find(|r| r.order == o && r.absolute == a);
    for o in [Order::Sweep, Order::Shuffled] {
        if let (Some(rate), Some(abs)) = (find(o, false), find(o, true)) {
            s.push_str(&format!(
                "\n{o:?} order: the absolute rule removes {} of the {} components it creates and \
                 keeps {} (RMSE {:.4}); the rate rule removes {} of {} and keeps {} (RMSE {:.4}).",
                abs.removed,
                abs.created,
                abs.components.len(),
                abs.rmse,
                rate.removed,
                rate.created,
                rate.components.len(),
                rate.rmse
            ));
        }
    }
    s.push('\n');
    if let (Some(a), Some(b)) = (find(Order::Sweep, false), find(Order::Shuffled, false)) {
        let (better, worse) = if a.rmse <= b.rmse { (a, b) } else { (b, a) };
        s.push_str(&format!(
            "\nWith the library's rule the {:?} order recalls better (RMSE {:.4} against {:.4}).\n",
            better.order, better.rmse, worse.rmse
        ));
    }
    s
}
