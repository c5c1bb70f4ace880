//! pendulum: the paper's pendulum swing-up (its Figure 6) — the IGMN agent and our
//! reimplementation of Doya's continuous actor-critic, t_up per episode over many seeds.

use std::path::Path;

use igmn_rl::DoyaConfig;
use igmn_rl::experiments::{
    IgmnPendulum, PendulumActions, Run, doya_run, doya_run_with, igmn_run, reference_run,
};
use plotters::prelude::*;
use rayon::prelude::*;

use super::plot::palette::{BLUE, GREY, LIGHT_GREY, ORANGE};
use super::plot::{draw_legend, init_fonts};

/// Sizes of the runs.
#[derive(Debug, Clone, Copy)]
pub struct Settings {
    /// Seeds of the main comparison.
    pub seeds: u64,
    /// Episodes per run.
    pub episodes: usize,
    /// Seeds of each variant.
    pub variant_seeds: u64,
    /// Seeds and episodes of the long runs (0 seeds: none).
    pub long_seeds: u64,
    /// Episodes of the long runs.
    pub long_episodes: usize,
}

impl Settings {
    /// Full (50 seeds, 100 episodes; variants 6 seeds; long runs 4 seeds × 300 episodes) or
    /// quick (4, 30; 2; no long runs).
    pub fn new(quick: bool) -> Self {
        if quick {
            Settings {
                seeds: 4,
                episodes: 30,
                variant_seeds: 2,
                long_seeds: 0,
                long_episodes: 0,
            }
        } else {
            Settings {
                seeds: 50,
                episodes: 100,
                variant_seeds: 6,
                long_seeds: 4,
                long_episodes: 300,
            }
        }
    }
}

/// A method's runs over the seeds.
pub struct Method {
    /// The runs, in seed order.
    pub runs: Vec<Run>,
}

impl Method {
    /// Mean t_up per episode over the runs.
    pub fn mean(&self) -> Vec<f64> {
        let n = self.runs.len().max(1) as f64;
        let eps = self.runs.first().map_or(0, |r| r.t_up.len());
        (0..eps)
            .map(|e| self.runs.iter().map(|r| r.t_up[e]).sum::<f64>() / n)
            .collect()
    }
    /// Half-width of the 95 % confidence interval of the mean per episode (Student's t over
    /// the seeds).
    pub fn ci95(&self) -> Vec<f64> {
        let eps = self.runs.first().map_or(0, |r| r.t_up.len());
        (0..eps)
            .map(|e| {
                let v: Vec<f64> = self.runs.iter().map(|r| r.t_up[e]).collect();
                super::stats::mean_ci(&v).1
            })
            .collect()
    }
    /// The first episode (1-based) whose mean t_up exceeds 10 s.
    pub fn episodes_to_10s(&self) -> Option<usize> {
        self.mean().iter().position(|&v| v > 10.0).map(|i| i + 1)
    }
    /// Mean of a per-run number.
    fn avg(&self, f: impl Fn(&Run) -> f64) -> f64 {
        self.runs.iter().map(f).sum::<f64>() / self.runs.len().max(1) as f64
    }
    /// Mean t_up over the first `k` episodes.
    pub fn head(&self, k: usize) -> f64 {
        let m = self.mean();
        let k = k.min(m.len()).max(1);
        m[..k].iter().sum::<f64>() / k as f64
    }
}

/// Everything the report shows.
pub struct Results {
    /// Sizes.
    pub settings: Settings,
    /// The headline IGMN agent (ours: [`IgmnPendulum::ours`]).
    pub igmn: Method,
    /// Doya's actor-critic.
    pub doya: Method,
    /// No learning: zero torque.
    pub zero: Method,
    /// No learning: uniformly random torque.
    pub random: Method,
    /// (name, runs) of the IGMN variants.
    pub variants: Vec<(String, Method)>,
    /// (name, runs) of the long runs.
    pub long: Vec<(String, Method)>,
}

/// Runs `f` for every seed in parallel, with a progress bar over the runs.
fn runs(seeds: u64, f: impl Fn(u64) -> Result<Run, String> + Sync) -> Result<Method, String> {
    let bar = super::progress::bar(seeds, "pendulum", "runs");
    let runs = (0..seeds)
        .into_par_iter()
        .map(|k| {
            let r = f(k);
            bar.inc(1);
            r
        })
        .collect::<Result<Vec<_>, _>>()?;
    bar.finish_and_clear();
    Ok(Method { runs })
}

/// Runs everything; the seeds run in parallel and each is independent, so the numbers do not
/// depend on the thread count.
pub fn run(quick: bool) -> Result<Results, String> {
    let s = Settings::new(quick);
    let e = |x: igmn_rl::RlError| x.to_string();
    let ours = IgmnPendulum::ours();
    let igmn = runs(s.seeds, |k| igmn_run(&ours, k, s.episodes).map_err(e))?;
    let doya = runs(s.seeds, |k| doya_run(k, s.episodes).map_err(e))?;
    let zero = runs(s.seeds, |k| reference_run(false, k, s.episodes).map_err(e))?;
    let random = runs(s.seeds, |k| reference_run(true, k, s.episodes).map_err(e))?;
    let paper = IgmnPendulum::paper();
    let mut literal = IgmnPendulum::paper();
    literal.network.error_regions.clear();
    let variants: Vec<(String, Variant)> = vec![
        (
            "the paper's agent: eq. 5 (Q_max), the paper preset (δ 0.01, the Q error)".into(),
            Variant::Igmn(Box::new(paper.clone())),
        ),
        (
            "the paper's agent, literal reading (every region's error)".into(),
            Variant::Igmn(Box::new(literal)),
        ),
        (
            "ours with one-step TD".into(),
            Variant::Igmn(Box::new(IgmnPendulum {
                n_step: 1,
                ..ours.clone()
            })),
        ),
        (
            "ours observing (θ, ω)".into(),
            Variant::Igmn(Box::new(IgmnPendulum {
                cos_sin: false,
                ..ours.clone()
            })),
        ),
        (
            "ours with discrete torques {−5, 0, 5} N·m".into(),
            Variant::Igmn(Box::new(IgmnPendulum {
                actions: PendulumActions::Discrete(vec![-5.0, 0.0, 5.0]),
                ..ours.clone()
            })),
        ),
        (
            "ours with the paper's δ = 0.01".into(),
            Variant::Igmn(Box::new(IgmnPendulum {
                network: ours.network.clone().delta(0.01),
                ..ours.clone()
            })),
        ),
        (
            "ours with the paper's ε_max = 0.1 (the headline before 2026-12-20)".into(),
            Variant::Igmn(Box::new(IgmnPendulum {
                network: ours
                    .network
                    .clone()
                    .novelty(igmn_core::Novelty::ErrorDriven { eps_max: 0.1 }),
                ..ours.clone()
            })),
        ),
        (
            "ours with a learning-rate floor of 0.01".into(),
            Variant::Igmn(Box::new(IgmnPendulum {
                network: ours.network.clone().recency(0.01),
                ..ours.clone()
            })),
        ),
        (
            "Doya, our first reading (ω ±5π/4, τ_n = 1 s)".into(),
            Variant::Doya(true),
        ),
    ];
    let variants = variants
        .into_iter()
        .map(|(name, v)| {
            runs(s.variant_seeds, |k| match &v {
                Variant::Igmn(p) => igmn_run(p, k, s.episodes).map_err(e),
                Variant::Doya(first) => {
                    let cfg = if *first {
                        DoyaConfig::pendulum_first_reading(5.0, k)
                    } else {
                        DoyaConfig::pendulum(5.0, k)
                    };
                    doya_run_with(cfg, s.episodes).map_err(e)
                }
            })
            .map(|m| (name, m))
        })
        .collect::<Result<_, _>>()?;
    let mut long = Vec::new();
    if s.long_seeds > 0 {
        let le = s.long_episodes;
        long.push((
            "IGMN, ours".to_string(),
            runs(s.long_seeds, |k| igmn_run(&ours, k, le).map_err(e))?,
        ));
        long.push((
            "IGMN, the paper's agent (eq. 5)".to_string(),
            runs(s.long_seeds, |k| igmn_run(&paper, k, le).map_err(e))?,
        ));
        long.push((
            "Doya's actor-critic".to_string(),
            runs(s.long_seeds, |k| doya_run(k, le).map_err(e))?,
        ));
    }
    Ok(Results {
        settings: s,
        igmn,
        doya,
        zero,
        random,
        variants,
        long,
    })
}

/// A variant's learner.
enum Variant {
    Igmn(Box<IgmnPendulum>),
    /// Doya's actor-critic; `true`: our first reading of its settings.
    Doya(bool),
}

fn method_json(m: &Method) -> serde_json::Value {
    let k = 10.min(m.mean().len()).max(1);
    let n = m.mean().len();
    let first = super::stats::mean_ci(&run_means(m, 0, k));
    let last = super::stats::mean_ci(&run_means(m, n.saturating_sub(k), k));
    serde_json::json!({
        "t_up_mean": m.mean(),
        "t_up_ci95": m.ci95(),
        "episodes_to_10s": m.episodes_to_10s(),
        "t_up_first10": first.0,
        "t_up_first10_ci95": first.1,
        "t_up_last10": last.0,
        "t_up_last10_ci95": last.1,
        "units_mean": m.avg(|r| r.units_added as f64),
        "units_alive_mean": m.avg(|r| r.units_alive as f64),
        "wall_s_per_run": m.avg(|r| r.wall_s),
        "seeds": m.runs.len(),
    })
}

/// The first `k` episodes of two methods: each mean with its 95 % interval over the seeds
/// (Student's t), and whether the intervals are apart with the first above.
fn early(a: &Method, b: &Method, k: usize) -> ((f64, f64), (f64, f64), bool) {
    let ia = super::stats::mean_ci(&run_means(a, 0, k));
    let ib = super::stats::mean_ci(&run_means(b, 0, k));
    (ia, ib, ia.0 - ia.1 > ib.0 + ib.1)
}

/// `pendulum/results.json` (the keys of the RL issues).
pub fn results_json(r: &Results) -> serde_json::Value {
    let mut doya = method_json(&r.doya);
    if let Some(o) = doya.as_object_mut() {
        o.remove("units_mean");
        o.remove("units_alive_mean");
    }
    let mut igmn = method_json(&r.igmn);
    if let Some(o) = igmn.as_object_mut() {
        o.insert(
            "variant".into(),
            format!("ours: {}", IgmnPendulum::ours().describe()).into(),
        );
    }
    let k = 20.min(r.settings.episodes);
    let (ia, ib, apart) = early(&r.igmn, &r.doya, k);
    let (diff, diff_h) =
        super::stats::diff_ci(&run_means(&r.igmn, 0, k), &run_means(&r.doya, 0, k));
    let named = |list: &[(String, Method)]| {
        list.iter()
            .map(|(n, m)| {
                let mut v = method_json(m);
                if let Some(o) = v.as_object_mut() {
                    o.insert("name".into(), n.clone().into());
                }
                v
            })
            .collect::<Vec<_>>()
    };
    serde_json::json!({
        "seeds": r.settings.seeds,
        "episodes": r.settings.episodes,
        "igmn": igmn,
        "doya": doya,
        "references": {
            "zero_torque": method_json(&r.zero),
            "random_torque": method_json(&r.random),
        },
        "first20": {
            "episodes": k,
            "igmn_mean": ia.0, "igmn_ci95": ia.1,
            "doya_mean": ib.0, "doya_ci95": ib.1,
            "igmn_ahead_intervals_apart": apart,
            "difference": diff, "difference_ci95": diff_h,
        },
        "long_runs": named(&r.long).into_iter().zip(&r.long).map(|(mut v, (_, m))| {
            // The report's first / last 30 episodes, with their intervals over the seeds.
            let l = m.mean().len();
            let (f, fh) = super::stats::mean_ci(&run_means(m, 0, 30));
            let (t, th) = super::stats::mean_ci(&run_means(m, l.saturating_sub(30), 30));
            if let Some(o) = v.as_object_mut() {
                o.insert("t_up_first30".into(), f.into());
                o.insert("t_up_first30_ci95".into(), fh.into());
                o.insert("t_up_last30".into(), t.into());
                o.insert("t_up_last30_ci95".into(), th.into());
            }
            v
        }).collect::<Vec<_>>(),
        "variants": named(&r.variants),
    })
}

/// Three panels: both methods on the same axes, then each alone; mean and 95 % band.
pub fn figure(r: &Results, path: &Path) -> Result<(), String> {
    init_fonts()?;
    let height = if r.long.is_empty() { 560 } else { 1120 };
    let root = BitMapBackend::new(path, (1800, height)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (upper, lower) = if r.long.is_empty() {
        (root.clone(), None)
    } else {
        let (u, l) = root.split_vertically(560);
        (u, Some(l))
    };
    let panels = upper.split_evenly((1, 3));
    let n = r.settings.episodes;
    // The task's range: t_up is at most the 20 s episode.
    let top = 20.5;
    let igmn_name = format!("IGMN (ours, {} seeds)", r.igmn.runs.len());
    let doya_name = format!(
        "Doya's actor-critic (our reimplementation, {} seeds)",
        r.doya.runs.len()
    );
    let sets: [Vec<(&Method, RGBColor, &str)>; 3] = [
        vec![(&r.igmn, BLUE, &igmn_name), (&r.doya, ORANGE, &doya_name)],
        vec![(&r.igmn, BLUE, &igmn_name)],
        vec![(&r.doya, ORANGE, &doya_name)],
    ];
    let titles = ["both", "IGMN", "Doya's actor-critic"];
    for ((area, set), title) in panels.iter().zip(&sets).zip(titles) {
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("pendulum swing-up — {title}: t_up per episode, mean ± 95 % CI"),
                ("sans-serif", 16),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(1f64..n as f64, 0f64..top)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .x_label_formatter(&|x| format!("{x:.0}"))
            .x_desc("episode")
            .y_desc("t_up (s): time with |θ| < π/4 in a 20 s episode")
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(|e| e.to_string())?;
        for (m, col, name) in set {
            let (mean, ci) = (m.mean(), m.ci95());
            let mut band: Vec<(f64, f64)> = mean
                .iter()
                .zip(&ci)
                .enumerate()
                .map(|(e, (v, c))| ((e + 1) as f64, v + c))
                .collect();
            band.extend(
                mean.iter()
                    .zip(&ci)
                    .enumerate()
                    .rev()
                    .map(|(e, (v, c))| ((e + 1) as f64, (v - c).max(0.0))),
            );
            chart
                .draw_series(std::iter::once(Polygon::new(band, col.mix(0.2).filled())))
                .map_err(|e| e.to_string())?;
            let col = *col;
            chart
                .draw_series(LineSeries::new(
                    mean.iter().enumerate().map(|(e, v)| ((e + 1) as f64, *v)),
                    col.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?
                .label(name.to_string())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], col.stroke_width(2)));
        }
        for (m, col, name) in [
            (&r.zero, GREY, "no learning: zero torque"),
            (&r.random, LIGHT_GREY, "no learning: random torque"),
        ] {
            chart
                .draw_series(LineSeries::new(
                    m.mean()
                        .iter()
                        .enumerate()
                        .map(|(e, v)| ((e + 1) as f64, *v)),
                    col.stroke_width(1),
                ))
                .map_err(|e| e.to_string())?
                .label(name)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], col.stroke_width(1)));
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, 12, 0.9)?;
    }
    if let Some(area) = lower {
        long_panel(r, &area)?;
    }
    root.present().map_err(|e| e.to_string())
}

/// The long runs: mean over their seeds of t_up and its 95 % interval (Student's t), both
/// smoothed over 10 episodes.
fn long_panel(
    r: &Results,
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
) -> Result<(), String> {
    let n = r.settings.long_episodes;
    let smooth = |v: Vec<f64>| -> Vec<f64> {
        (0..v.len())
            .map(|i| {
                let lo = i.saturating_sub(9);
                v[lo..=i].iter().sum::<f64>() / (i - lo + 1) as f64
            })
            .collect()
    };
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!("long runs ({n} episodes): t_up per episode, mean over seeds ± 95 % CI, moving average of 10 episodes"),
            ("sans-serif", 16),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(1f64..n as f64, 0f64..20.5)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .light_line_style(WHITE)
        .x_label_formatter(&|x| format!("{x:.0}"))
        .x_desc("episode")
        .y_desc("t_up (s)")
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(|e| e.to_string())?;
    let colours = [BLUE, RGBColor(0, 158, 115), ORANGE];
    for ((name, m), col) in r.long.iter().zip(colours) {
        let (mean, ci) = (smooth(m.mean()), smooth(m.ci95()));
        let mut band: Vec<(f64, f64)> = mean
            .iter()
            .zip(&ci)
            .enumerate()
            .map(|(e, (v, c))| ((e + 1) as f64, (v + c).min(20.0)))
            .collect();
        band.extend(
            mean.iter()
                .zip(&ci)
                .enumerate()
                .rev()
                .map(|(e, (v, c))| ((e + 1) as f64, (v - c).max(0.0))),
        );
        chart
            .draw_series(std::iter::once(Polygon::new(band, col.mix(0.15).filled())))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(LineSeries::new(
                mean.iter().enumerate().map(|(e, v)| ((e + 1) as f64, *v)),
                col.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(format!("{name} ({} seeds)", m.runs.len()))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], col.stroke_width(2)));
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, 12, 0.9)?;
    Ok(())
}

/// Report section.
pub fn report(r: &Results, figure: &str) -> String {
    use super::stats::{diff_ci, mean_ci};
    let s = r.settings;
    let fmt_ep = |e: Option<usize>| e.map_or("never".to_string(), |v| format!("episode {v}"));
    let k = 10.min(s.episodes).max(1);
    let ci = |(m, h): (f64, f64)| format!("{m:.2} s ± {h:.2}");
    let head = |m: &Method| ci(mean_ci(&run_means(m, 0, k)));
    let tail = |m: &Method| ci(mean_ci(&run_means(m, s.episodes - k, k)));
    let mut out = String::new();
    if s.seeds < 50 {
        out.push_str(&format!(
            "**Quick run**: {} seeds × {} episodes (the full run: 50 × 100); its intervals are wide.\n\n",
            s.seeds, s.episodes
        ));
    }
    out.push_str(&format!(
        "Doya's pendulum (m = l = 1, g = 9.81, μ = 0.01, |u| ≤ 5 N·m, Δt = 0.02 s, 20 s episodes \
         from θ(0) ~ U[−π, π], ω(0) = 0, ended early when |θ| > 5π), {} seeds × {} episodes per \
         method; every method meets the same initial angles. **IGMN (ours, the headline)**: the \
         paper preset's rule (the Q region's error) with {} — the search takes the \
         largest recalled Q̂ among the grid's torques and refines around the best — a decision \
         every 0.1 s with γ = 0.9, reward the mean cos θ of the decision. **The paper's agent** (eq. 5, the Q_max \
         strategy, with the paper preset and δ = 0.01) is the first variant below. **Doya's \
         actor-critic** is our reimplementation (docs/rl.md: 15 × 15 NGnet over θ and \
         ω ∈ ±2π, τ = 1 s, κ = 0.1 s, η_V = 1, η_A = 5, σ₀ = 0.5, noise filtered with \
         τ_n = 0.1 s); the paper's Figure 6b is Doya's own published curve, not this one. \
         Intervals: 95 % over the seeds, Student's t.\n\n\
         | number | paper | ours |\n|---|---:|---:|\n",
        s.seeds,
        s.episodes,
        IgmnPendulum::ours().describe()
    ));
    out.push_str(&format!(
        "| IGMN units added (mean over seeds) | 109.41 (the paper's agent) | ours {:.1}; the paper's agent: see the variants |\n",
        r.igmn.avg(|x| x.units_added as f64),
    ));
    out.push_str(&format!(
        "| IGMN mean t_up, first / last {k} episodes | rises fast (Fig. 6a) | {} / {} |\n",
        head(&r.igmn),
        tail(&r.igmn)
    ));
    out.push_str(&format!(
        "| Doya mean t_up, first / last {k} episodes | slower than IGMN early (Fig. 6b) | {} / {} |\n",
        head(&r.doya),
        tail(&r.doya)
    ));
    out.push_str(&format!(
        "| no learning, zero / random torque, mean t_up | — | {:.2} s / {:.2} s |\n",
        r.zero.head(s.episodes),
        r.random.head(s.episodes)
    ));
    out.push_str(&format!(
        "| first episode with mean t_up > 10 s, IGMN / Doya | — | {} / {} |\n",
        fmt_ep(r.igmn.episodes_to_10s()),
        fmt_ep(r.doya.episodes_to_10s())
    ));
    out.push_str(&format!(
        "| wall time per run, IGMN / Doya | — | {:.1} s / {:.2} s |\n\n",
        r.igmn.avg(|x| x.wall_s),
        r.doya.avg(|x| x.wall_s)
    ));
    let k20 = 20.min(s.episodes);
    let (ia, ib, apart) = early(&r.igmn, &r.doya, k20);
    let (d, h) = diff_ci(&run_means(&r.igmn, 0, k20), &run_means(&r.doya, 0, k20));
    out.push_str(&format!(
        "**The paper's claim, IGMN ahead of Doya early.** Over the first {k20} episodes IGMN \
         averages {:.2} s ± {:.2} and Doya {:.2} s ± {:.2}: the intervals are {}; the difference \
         is {d:+.2} s ± {h:.2} (Welch). The paper's agent is not the one that is ahead: see its \
         variant.\n\n",
        ia.0,
        ia.1,
        ib.0,
        ib.1,
        if apart {
            "apart, IGMN above"
        } else {
            "not apart"
        },
    ));
    out.push_str(&format!(
        "Variants ({} seeds each; mean t_up first / last {k} episodes with 95 % intervals, units \
         added):\n\n| variant | first {k} | last {k} | units |\n|---|---:|---:|---:|\n",
        s.variant_seeds
    ));
    for (n, m) in &r.variants {
        let units = m.avg(|x| x.units_added as f64);
        out.push_str(&format!(
            "| {n} | {} | {} | {} |\n",
            head(m),
            tail(m),
            if units > 0.0 {
                format!("{units:.0}")
            } else {
                "a fixed basis".into()
            }
        ));
    }
    if r.long.is_empty() {
        out.push_str("\nLong runs: in the full run only (`cargo xtask reproduce pendulum`).\n");
    } else {
        out.push_str(&format!(
            "\nLong runs ({} seeds × {} episodes; mean t_up of the first / last 30 episodes with \
             95 % intervals over the seeds, units added):\n\n",
            s.long_seeds, s.long_episodes
        ));
        for (n, m) in &r.long {
            let units = m.avg(|x| x.units_added as f64);
            let l = m.mean().len();
            out.push_str(&format!(
                "- {n}: {} / {}, {}, {:.1} s per run\n",
                ci(mean_ci(&run_means(m, 0, 30))),
                ci(mean_ci(&run_means(m, l.saturating_sub(30), 30))),
                if units > 0.0 {
                    format!("{units:.0} units added")
                } else {
                    "a fixed basis".to_string()
                },
                m.avg(|x| x.wall_s)
            ));
        }
    }
    out.push_str(&format!("\n![pendulum]({figure})\n"));
    out
}

/// Each run's mean t_up over episodes `from .. from + k`.
fn run_means(m: &Method, from: usize, k: usize) -> Vec<f64> {
    m.runs
        .iter()
        .map(|r| {
            let w = &r.t_up[from.min(r.t_up.len())..(from + k).min(r.t_up.len())];
            w.iter().sum::<f64>() / w.len().max(1) as f64
        })
        .collect()
}
