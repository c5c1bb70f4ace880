//! soccer: the paper's robot-soccer task (its Figures 7 and 8) — the IGMN agent leading a ball
//! into the goal from eight sonars and the goal's bearing, 30 seeds × 1000 episodes, beside a
//! random and two scripted baselines: the sonar chaser (the sonars only) and the bearing chaser
//! (the sonars and the goal's bearing, what our agent sees).

use std::path::Path;
use std::time::Instant;

use igmn_rl::soccer::{
    BEARING_CHASER_GAIN, Baseline, IgmnSoccer, SoccerEpisode, SoccerRun, baseline_run,
    minimum_times, soccer_run,
};
use igmn_sim::World;
use plotters::prelude::*;
use rayon::prelude::*;

use super::plot::palette::{BLUE, GREEN, GREY, ORANGE, PURPLE};
use super::plot::{draw_legend, equal_aspect, init_fonts};
use super::progress;

/// Sizes of the runs.
#[derive(Debug, Clone, Copy)]
pub struct Settings {
    /// Learning runs (seeds 0..seeds).
    pub seeds: u64,
    /// Episodes per run.
    pub episodes: usize,
    /// Episodes of each baseline per seed (the last ones of the learner's placements).
    pub baseline_episodes: usize,
    /// Ball placements over which the minimum episode time is measured.
    pub placements: usize,
    /// Seeds and episodes of each variant of the agent.
    pub variant_seeds: u64,
    /// See `variant_seeds`.
    pub variant_episodes: usize,
    /// Episodes the bearing chaser plays at the start of each run of the taught agent (which
    /// runs as many seeds and episodes as the headline).
    pub taught_episodes: usize,
}

impl Settings {
    /// Full (the paper's 30 seeds × 1000 episodes; baselines on each seed's last 100
    /// placements) or quick (4 seeds × 25 episodes; baselines on 25).
    pub fn new(quick: bool) -> Self {
        if quick {
            Settings {
                seeds: 4,
                episodes: 25,
                baseline_episodes: 25,
                placements: 50,
                variant_seeds: 2,
                variant_episodes: 10,
                taught_episodes: 4,
            }
        } else {
            Settings {
                seeds: 30,
                episodes: 1000,
                baseline_episodes: 100,
                placements: 300,
                variant_seeds: 4,
                variant_episodes: 200,
                taught_episodes: 150,
            }
        }
    }
}

/// Everything the report shows.
pub struct Results {
    /// Sizes.
    pub settings: Settings,
    /// The agent's settings.
    pub agent: IgmnSoccer,
    /// The learning runs, in seed order.
    pub runs: Vec<SoccerRun>,
    /// The taught agent (the headline taught by the bearing chaser for its first
    /// `settings.taught_episodes` episodes): its runs, in seed order, and its wall seconds.
    pub taught: (IgmnSoccer, Vec<SoccerRun>, f64),
    /// The random policy's episodes (all seeds).
    pub random: Vec<SoccerEpisode>,
    /// The sonar chaser's episodes (all seeds).
    pub scripted: Vec<SoccerEpisode>,
    /// The bearing chaser's episodes (all seeds).
    pub scripted_bearing: Vec<SoccerEpisode>,
    /// The scripted true-state player's times to goal (the placements it scored).
    pub min_scripted: Vec<f64>,
    /// Straight-line lower bounds of the episode time, per placement.
    pub min_bound: Vec<f64>,
    /// Placements the true-state player was tried on.
    pub placements: usize,
    /// Wall-clock seconds of the learning runs (all seeds, in parallel).
    pub wall_s_total: f64,
    /// (name, settings, runs) of the variants of the agent.
    pub variants: Vec<(String, IgmnSoccer, Vec<SoccerRun>)>,
}

fn mean(v: impl IntoIterator<Item = f64>) -> f64 {
    let (s, n) = v
        .into_iter()
        .fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 { f64::NAN } else { s / n as f64 }
}

impl Results {
    /// Mean over the runs of a per-episode measure, per episode.
    pub fn curve(&self, f: impl Fn(&SoccerEpisode) -> f64) -> Vec<f64> {
        curve_of(&self.runs, self.settings.episodes, f)
    }
    /// [`Results::curve`] of the taught agent.
    pub fn taught_curve(&self, f: impl Fn(&SoccerEpisode) -> f64) -> Vec<f64> {
        curve_of(&self.taught.1, self.settings.episodes, f)
    }
    /// Episodes counted as "the last 100" (fewer in a quick run).
    pub fn last_k(&self) -> usize {
        self.settings.episodes.min(100)
    }
    /// Mean of a measure over every run's last 100 episodes.
    pub fn last100(&self, f: impl Fn(&SoccerEpisode) -> f64) -> f64 {
        last_k_of(&self.runs, self.last_k(), f)
    }
    /// [`Results::last100`] of the taught agent.
    pub fn taught_last100(&self, f: impl Fn(&SoccerEpisode) -> f64) -> f64 {
        last_k_of(&self.taught.1, self.last_k(), f)
    }
    /// The first episode (1-based) where the mean distance falls below half its first-50 mean.
    pub fn distance_landmark(&self) -> Option<usize> {
        let c = self.curve(|e| e.final_distance_m);
        let first = mean(c.iter().take(50).copied());
        c.iter().position(|&d| d < 0.5 * first).map(|i| i + 1)
    }
    /// The first episode (1-based) where the mean time to goal falls below 200 s.
    pub fn time_landmark(&self) -> Option<usize> {
        self.curve(|e| e.time_to_goal_s)
            .iter()
            .position(|&t| t < 200.0)
            .map(|i| i + 1)
    }
    /// The measured minimum episode time: the mean over placements of the true-state scripted
    /// player's time to goal.
    pub fn minimum_time(&self) -> f64 {
        mean(self.min_scripted.iter().copied())
    }
    /// Mean units added per run.
    pub fn units_mean(&self) -> f64 {
        mean(self.runs.iter().map(|r| r.units_added as f64))
    }
    /// Mean wall seconds per run.
    pub fn wall_per_run(&self) -> f64 {
        mean(self.runs.iter().map(|r| r.wall_s))
    }
    /// Mean wall microseconds per decision (one recall of Q̂ for every action, one learning
    /// step and the decision's 10 control steps of simulation).
    pub fn us_per_decision(&self) -> f64 {
        let d: u64 = self.runs.iter().map(|r| r.decisions).sum();
        self.runs.iter().map(|r| r.wall_s).sum::<f64>() * 1e6 / d.max(1) as f64
    }
}

/// Per episode (the first `n`), the mean of a measure over the runs.
fn curve_of(runs: &[SoccerRun], n: usize, f: impl Fn(&SoccerEpisode) -> f64) -> Vec<f64> {
    (0..n)
        .map(|e| mean(runs.iter().map(|r| f(&r.episodes[e]))))
        .collect()
}

/// Mean of a measure over the first `k` episodes of every run.
fn first_k_of(runs: &[SoccerRun], k: usize, f: impl Fn(&SoccerEpisode) -> f64) -> f64 {
    mean(
        runs.iter()
            .flat_map(|r| r.episodes[..k.min(r.episodes.len())].iter().map(&f)),
    )
}

/// Mean of a measure over the last `k` episodes of every run.
fn last_k_of(runs: &[SoccerRun], k: usize, f: impl Fn(&SoccerEpisode) -> f64) -> f64 {
    mean(runs.iter().flat_map(|r| {
        r.episodes[r.episodes.len().saturating_sub(k)..]
            .iter()
            .map(&f)
    }))
}

fn baseline(which: Baseline, s: &Settings, steps: usize) -> Result<Vec<SoccerEpisode>, String> {
    let from = s.episodes.saturating_sub(s.baseline_episodes);
    let per_seed: Vec<Vec<SoccerEpisode>> = (0..s.seeds)
        .into_par_iter()
        .map(|seed| baseline_run(which, steps, seed, from..s.episodes).map_err(|e| e.to_string()))
        .collect::<Result<_, _>>()?;
    Ok(per_seed.into_iter().flatten().collect())
}

/// Runs everything; seeds run in parallel and each is independent, so the numbers do not
/// depend on the thread count.
pub fn run(quick: bool) -> Result<Results, String> {
    let s = Settings::new(quick);
    let agent = IgmnSoccer::default();
    let taught_agent = IgmnSoccer {
        taught_episodes: s.taught_episodes,
        ..agent.clone()
    };
    let bar = progress::bar(2 * s.seeds * s.episodes as u64, "soccer", "episodes");
    let t0 = Instant::now();
    let runs: Vec<SoccerRun> = (0..s.seeds)
        .into_par_iter()
        .map(|seed| soccer_run(&agent, seed, s.episodes, &|| bar.inc(1)).map_err(|e| e.to_string()))
        .collect::<Result<_, _>>()?;
    let wall_s_total = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let taught_runs: Vec<SoccerRun> = (0..s.seeds)
        .into_par_iter()
        .map(|seed| {
            soccer_run(&taught_agent, seed, s.episodes, &|| bar.inc(1)).map_err(|e| e.to_string())
        })
        .collect::<Result<_, _>>()?;
    let taught = (taught_agent, taught_runs, t1.elapsed().as_secs_f64());
    bar.finish_and_clear();
    let random = baseline(Baseline::Random, &s, agent.decision_steps)?;
    let scripted = baseline(Baseline::Scripted, &s, agent.decision_steps)?;
    let scripted_bearing = baseline(
        Baseline::ScriptedBearing(BEARING_CHASER_GAIN),
        &s,
        agent.decision_steps,
    )?;
    let (min_scripted, min_bound) = minimum_times(7_777, s.placements);
    let preset = igmn_core::IgmnConfig {
        regions: Vec::new(),
        ..igmn_core::IgmnConfig::paper(vec![
            igmn_core::Region::uniform("state", 1, 0.0, 1.0),
            igmn_core::Region::uniform("q", 1, 0.0, 1.0),
        ])
    };
    let mut variants = Vec::new();
    for (name, v) in [
        (
            "the paper's agent: eq. 5 (Q_max), the paper preset, a decision every 0.5 s",
            IgmnSoccer::paper(preset, 10),
        ),
        (
            "our first agent: five discrete pairs, χ² β 0.01, δ 0.2, one-step SARSA, eq. 7 alone",
            IgmnSoccer::first_reading(),
        ),
        (
            "ours seeing the sonars only (the paper's state, no goal bearing)",
            IgmnSoccer {
                goal_bearing: None,
                ..agent.clone()
            },
        ),
        (
            "ours without the shaping (eq. 7 alone)",
            IgmnSoccer {
                shaping: 0.0,
                ..agent.clone()
            },
        ),
        (
            "ours with κ = 60 s (the shaping before 2026-12-20's standing-still potential; with the bearing)",
            IgmnSoccer {
                shaping: 60.0,
                ..agent.clone()
            },
        ),
    ] {
        let mut v = v;
        // The paper's agent can create without bound: its runs stop at 2,000 units.
        v.unit_cap = Some(2000);
        let runs: Vec<SoccerRun> = (0..s.variant_seeds)
            .into_par_iter()
            .map(|seed| soccer_run(&v, seed, s.variant_episodes, &|| {}).map_err(|e| e.to_string()))
            .collect::<Result<_, _>>()?;
        variants.push((name.to_string(), v, runs));
    }
    Ok(Results {
        variants,
        settings: s,
        agent,
        runs,
        taught,
        random,
        scripted,
        scripted_bearing,
        min_scripted,
        min_bound,
        placements: s.placements,
        wall_s_total,
    })
}

/// Episodes of the shortest run (a capped run has fewer).
fn v_len(runs: &[SoccerRun]) -> usize {
    runs.iter().map(|r| r.episodes.len()).min().unwrap_or(0)
}

fn summary(e: &[SoccerEpisode]) -> serde_json::Value {
    serde_json::json!({
        "final_distance_m": mean(e.iter().map(|x| x.final_distance_m)),
        "time_to_goal_s": mean(e.iter().map(|x| x.time_to_goal_s)),
        "goal_fraction": mean(e.iter().map(|x| x.goal as u8 as f64)),
        "out_fraction": mean(e.iter().map(|x| x.out as u8 as f64)),
        "episodes": e.len(),
    })
}

/// `soccer/results.json` (the keys of the soccer issue, and a few more).
pub fn results_json(r: &Results) -> serde_json::Value {
    let fig8 = shown_run(r).map(|(run, e)| {
        serde_json::json!({
            "run": run,
            "episode": r.settings.episodes,
            "goal": e.goal,
            "time_to_goal_s": e.time_to_goal_s,
            "length_s": e.length_s,
            "final_distance_m": e.final_distance_m,
            "why": "the fastest goal among the runs' last episodes, else the ball nearest the goal",
        })
    });
    // The summary's keys, as the other baselines', and the gain.
    let mut scripted_bearing = summary(&r.scripted_bearing);
    scripted_bearing["gain_per_rad"] = serde_json::json!(BEARING_CHASER_GAIN);
    let taught_window = |f: fn(&SoccerEpisode) -> f64, first: bool| {
        let pick = if first { first_k_of } else { last_k_of };
        pick(&r.taught.1, r.last_k(), f)
    };
    let window = |first: bool| {
        serde_json::json!({
            "episodes": r.last_k(),
            "final_distance_m": taught_window(|e| e.final_distance_m, first),
            "time_to_goal_s": taught_window(|e| e.time_to_goal_s, first),
            "goal_fraction": taught_window(|e| e.goal as u8 as f64, first),
            "out_fraction": taught_window(|e| e.out as u8 as f64, first),
        })
    };
    let taught = serde_json::json!({
        "what": "the headline agent, its first taught_episodes episodes played by the bearing chaser (with a random action at probability epsilon) and learned as its own",
        "taught_episodes": r.taught.0.taught_episodes,
        "teacher_gain_per_rad": BEARING_CHASER_GAIN,
        "seeds": r.taught.1.len(),
        "episodes": r.settings.episodes,
        "first100": window(true),
        "last100": window(false),
        "units_mean": mean(r.taught.1.iter().map(|x| x.units_added as f64)),
        "wall_s_total": r.taught.2,
        "goal_fraction_per_episode": r.taught_curve(|e| e.goal as u8 as f64),
        "final_distance_m_per_episode": r.taught_curve(|e| e.final_distance_m),
    });
    serde_json::json!({
        "seeds": r.settings.seeds,
        "episodes": r.settings.episodes,
        "figure8_episode": fig8,
        "final_distance_m": r.curve(|e| e.final_distance_m),
        "time_to_goal_s": r.curve(|e| e.time_to_goal_s),
        "goal_fraction": r.curve(|e| e.goal as u8 as f64),
        "last100": {
            "episodes": r.last_k(),
            "final_distance_m": r.last100(|e| e.final_distance_m),
            "time_to_goal_s": r.last100(|e| e.time_to_goal_s),
            "goal_fraction": r.last100(|e| e.goal as u8 as f64),
            "out_fraction": r.last100(|e| e.out as u8 as f64),
        },
        "landmarks": {
            "distance_below_half_of_first50_episode": r.distance_landmark(),
            "time_below_200s_episode": r.time_landmark(),
        },
        "minimum_episode_time_s": r.minimum_time(),
        "minimum_episode_time_bound_s": mean(r.min_bound.iter().copied()),
        "minimum_episode_time_scored_placements": r.min_scripted.len(),
        "minimum_episode_time_placements": r.placements,
        "units_mean": r.units_mean(),
        "units_alive_mean": mean(r.runs.iter().map(|x| x.units_alive as f64)),
        "wall_s_per_run": r.wall_per_run(),
        "wall_s_total": r.wall_s_total,
        "us_per_decision": r.us_per_decision(),
        "baselines": {
            "random": summary(&r.random),
            "scripted": summary(&r.scripted),
            "scripted_bearing": scripted_bearing,
        },
        "taught": taught,
        "agent": {
            "decision_s": r.agent.decision_s(),
            "gamma": r.agent.gamma(),
            "delta": r.agent.network.delta,
            "novelty": format!("{:?}", r.agent.network.novelty),
            "epsilon": r.agent.epsilon,
            "exploration_halflife_episodes": r.agent.exploration_halflife,
            "n_step": r.agent.n_step,
            "shaping_kappa_s": r.agent.shaping,
            "goal_bearing": format!("{:?}", r.agent.goal_bearing),
            "bearing_delta": r.agent.bearing_delta,
            "actions": format!("{:?}", r.agent.actions),
            "q_domain": [r.agent.q.0, r.agent.q.1],
        },
        "variants": r.variants.iter().map(|(n, _, runs)| {
            let k = 50.min(v_len(runs));
            let last: Vec<&SoccerEpisode> = runs.iter().flat_map(|x| x.episodes[x.episodes.len().saturating_sub(k)..].iter()).collect();
            serde_json::json!({
                "name": n,
                "seeds": runs.len(),
                "episodes": v_len(runs),
                "capped_runs": runs.iter().filter(|x| x.capped).count(),
                "last50_final_distance_m": mean(last.iter().map(|e| e.final_distance_m)),
                "last50_goal_fraction": mean(last.iter().map(|e| e.goal as u8 as f64)),
                "units_mean": mean(runs.iter().map(|x| x.units_added as f64)),
                "us_per_decision": runs.iter().map(|x| x.wall_s).sum::<f64>() * 1e6 / runs.iter().map(|x| x.decisions).sum::<u64>().max(1) as f64,
            })
        }).collect::<Vec<_>>(),
    })
}

fn smooth(v: &[f64], w: usize) -> Vec<f64> {
    (0..v.len())
        .map(|i| {
            let lo = i.saturating_sub(w - 1);
            mean(v[lo..=i].iter().copied())
        })
        .collect()
}

/// Figure 7: (a) ball–goal distance at the end of each episode, (b) time to goal, (c) the
/// fraction of runs that scored; mean over the runs per episode (thin), its moving average
/// (thick) and the 95 % interval of the mean over the runs (band, Student's t, clipped to the
/// measure's range), with the baselines as horizontal lines and the paper's late values drawn
/// over the episodes they are stated for.
pub fn figure7(r: &Results, path: &Path) -> Result<(), String> {
    init_fonts()?;
    let root = BitMapBackend::new(path, (2100, 640)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let panels = root.split_evenly((1, 3));
    let n = r.settings.episodes;
    let w = (n / 20).clamp(1, 25);
    let t_max = 300.0;
    type Measure = fn(&SoccerEpisode) -> f64;
    // (title, y axis, measure, y top, measure's range, the paper's value and from which
    // episode, unit)
    type Spec = (
        &'static str,
        &'static str,
        Measure,
        f64,
        (f64, f64),
        Option<(f64, usize, &'static str)>,
        &'static str,
    );
    let specs: [Spec; 3] = [
        (
            "(a) ball–goal distance at the end of the episode",
            "distance (m), 0 on a goal",
            |e| e.final_distance_m,
            20.0,
            (0.0, f64::INFINITY),
            Some((0.6, 750, "paper: ≈ 0.6 m after episode 750")),
            "m",
        ),
        (
            "(b) time until the ball hits the goal",
            "time (s), t_max = 300 s on failure",
            |e| e.time_to_goal_s,
            // Room above t_max for the legend.
            480.0,
            (0.0, t_max),
            Some((65.0, 600, "paper: ≈ 65 s after episode 600")),
            "s",
        ),
        (
            "(c) goals: fraction of the runs that scored",
            "fraction of runs (paper: \"a great part\", no number)",
            |e| if e.goal { 1.0 } else { 0.0 },
            1.0,
            (0.0, 1.0),
            None,
            "",
        ),
    ];
    for (area, (title, ydesc, f, top, range, paper, unit)) in panels.iter().zip(specs) {
        let m = r.curve(f);
        let ci: Vec<f64> = (0..n)
            .map(|e| {
                let v: Vec<f64> = r.runs.iter().map(|run| f(&run.episodes[e])).collect();
                super::stats::mean_ci(&v).1
            })
            .collect();
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("{title} — {} runs", r.runs.len()),
                ("sans-serif", 17),
            )
            .margin(14)
            .x_label_area_size(42)
            .y_label_area_size(56)
            .build_cartesian_2d(1f64..n.max(2) as f64, 0f64..top)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .light_line_style(WHITE)
            .x_label_formatter(&|x| format!("{x:.0}"))
            .x_desc("episode")
            .y_desc(ydesc)
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(|e| e.to_string())?;
        let clip = |v: f64| v.clamp(range.0, range.1.min(top));
        let mut band: Vec<(f64, f64)> = m
            .iter()
            .zip(&ci)
            .enumerate()
            .map(|(e, (v, h))| ((e + 1) as f64, clip(v + h)))
            .collect();
        band.extend(
            m.iter()
                .zip(&ci)
                .enumerate()
                .rev()
                .map(|(e, (v, h))| ((e + 1) as f64, clip(v - h))),
        );
        chart
            .draw_series(std::iter::once(Polygon::new(band, BLUE.mix(0.15).filled())))
            .map_err(|e| e.to_string())?
            .label("IGMN: 95 % interval of the mean over runs")
            .legend(|(x, y)| {
                Rectangle::new([(x, y - 5), (x + 18, y + 5)], BLUE.mix(0.15).filled())
            });
        if w > 1 {
            chart
                .draw_series(LineSeries::new(
                    m.iter().enumerate().map(|(e, v)| ((e + 1) as f64, *v)),
                    BLUE.mix(0.45).stroke_width(1),
                ))
                .map_err(|e| e.to_string())?
                .label("IGMN: mean per episode")
                .legend(|(x, y)| {
                    PathElement::new([(x, y), (x + 18, y)], BLUE.mix(0.45).stroke_width(1))
                });
        }
        let thick = if w > 1 {
            format!("IGMN: moving average of {w} episodes")
        } else {
            "IGMN: mean per episode".to_string()
        };
        chart
            .draw_series(LineSeries::new(
                smooth(&m, w)
                    .into_iter()
                    .enumerate()
                    .map(|(e, v)| ((e + 1) as f64, v)),
                BLUE.stroke_width(3),
            ))
            .map_err(|e| e.to_string())?
            .label(thick)
            .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], BLUE.stroke_width(3)));
        // The taught agent, the same smoothing, thinner.
        let taught = r.taught_curve(f);
        chart
            .draw_series(LineSeries::new(
                smooth(&taught, w)
                    .into_iter()
                    .enumerate()
                    .map(|(e, v)| ((e + 1) as f64, v)),
                BLACK.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label(format!(
                "IGMN taught by the bearing chaser in its first {} episodes (same average)",
                r.taught.0.taught_episodes
            ))
            .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], BLACK.stroke_width(2)));
        let hline = |v: f64| vec![(1.0, v), (n.max(2) as f64, v)];
        for (eps, name, col) in [
            (&r.random, "random policy", ORANGE),
            (&r.scripted, "scripted sonar chaser", GREEN),
            (
                &r.scripted_bearing,
                "scripted chaser with the goal's bearing",
                super::plot::palette::CATEGORICAL[4],
            ),
        ] {
            let v = mean(eps.iter().map(f));
            let shown = if unit.is_empty() {
                format!("{v:.3}")
            } else {
                format!("{v:.1} {unit}")
            };
            chart
                .draw_series(DashedLineSeries::new(hline(v), 10, 6, col.stroke_width(2)))
                .map_err(|e| e.to_string())?
                .label(format!("{name} (mean of {} episodes): {shown}", eps.len()))
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], col.stroke_width(2)));
        }
        if let Some((v, from, label)) = paper {
            // Only over the episodes the paper states it for (none in a short run).
            if n > from {
                chart
                    .draw_series(DashedLineSeries::new(
                        vec![(from as f64, v), (n as f64, v)],
                        4,
                        4,
                        PURPLE.stroke_width(3),
                    ))
                    .map_err(|e| e.to_string())?
                    .label(label)
                    .legend(|(x, y)| {
                        PathElement::new([(x, y), (x + 18, y)], PURPLE.stroke_width(3))
                    });
            }
        }
        if title.starts_with("(b)") {
            let t = r.minimum_time();
            chart
                .draw_series(DashedLineSeries::new(hline(t), 2, 6, GREY.stroke_width(1)))
                .map_err(|e| e.to_string())?
                .label(format!(
                    "ours, not a result: a scripted player on the true state needs {t:.0} s (the wheel limit is set so)"
                ))
                .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], GREY.stroke_width(1)));
        }
        // The y range leaves a free band above the data for the legend.
        draw_legend(&mut chart, SeriesLabelPosition::UpperLeft, 13, 0.9)?;
    }
    root.present().map_err(|e| e.to_string())
}

/// The run whose last episode Figure 8 shows: the fastest goal among the runs' last
/// episodes, else the last episode that left the ball nearest the goal. Returns (seed, episode).
pub fn shown_run(r: &Results) -> Option<(usize, SoccerEpisode)> {
    r.runs
        .iter()
        .enumerate()
        .filter_map(|(i, run)| run.episodes.last().map(|e| (i, *e)))
        .min_by(|a, b| {
            (a.1.time_to_goal_s, a.1.final_distance_m)
                .partial_cmp(&(b.1.time_to_goal_s, b.1.final_distance_m))
                .unwrap_or(std::cmp::Ordering::Equal)
        })
}

/// Figure 8: one trajectory of robot and ball on the field (equal x/y scale, metres).
pub fn figure8(r: &Results, path: &Path) -> Result<(), String> {
    init_fonts()?;
    let px = (1200u32, 900u32);
    let root = BitMapBackend::new(path, px).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let Some((seed, ep)) = shown_run(r) else {
        return Err("no run to draw".into());
    };
    let trace = &r.runs[seed].last_trace;
    let world = World::soccer_field();
    let (xr, yr) = equal_aspect(px, (-10.0, 10.0, -7.0, 7.0), 0.3, 2.2);
    let outcome = if ep.goal {
        format!("goal after {:.1} s", ep.time_to_goal_s)
    } else {
        format!(
            "no goal: {:.0} s, ball {:.2} m from the goal at the end",
            ep.length_s, ep.final_distance_m
        )
    };
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "episode {} of run {seed}, the best of the {} runs' last episodes (fastest goal, else ball nearest the goal) — {outcome}",
                r.settings.episodes,
                r.runs.len()
            ),
            ("sans-serif", 15),
        )
        .margin(14)
        .x_label_area_size(42)
        .y_label_area_size(50)
        .build_cartesian_2d(xr, yr)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(|e| e.to_string())?;
    // Field lines (the 18 × 12 m field; the walls stand 1 m outside it).
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![
                (-9.0, -6.0),
                (9.0, -6.0),
                (9.0, 6.0),
                (-9.0, 6.0),
                (-9.0, -6.0),
            ],
            GREEN.mix(0.6).stroke_width(1),
        )))
        .map_err(|e| e.to_string())?
        .label("field (18 × 12 m)")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], GREEN.mix(0.6).stroke_width(1)));
    chart
        .draw_series(
            world.walls.iter().map(|s| {
                PathElement::new(vec![(s.a.x, s.a.y), (s.b.x, s.b.y)], BLACK.stroke_width(2))
            }),
        )
        .map_err(|e| e.to_string())?
        .label("walls, goals")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], BLACK.stroke_width(2)));
    chart
        .draw_series(
            world
                .circles
                .iter()
                .map(|c| Circle::new((c.c.x, c.c.y), 3, BLACK.filled())),
        )
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(LineSeries::new(
            trace.iter().map(|p| (p[0], p[1])),
            BLUE.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?
        .label("robot centre")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], BLUE.stroke_width(2)));
    chart
        .draw_series(LineSeries::new(
            trace.iter().map(|p| (p[2], p[3])),
            ORANGE.stroke_width(2),
        ))
        .map_err(|e| e.to_string())?
        .label("ball centre")
        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], ORANGE.stroke_width(2)));
    if let (Some(first), Some(last)) = (trace.first(), trace.last()) {
        chart
            .draw_series([
                Circle::new((first[0], first[1]), 6, BLUE.filled()),
                Circle::new((first[2], first[3]), 6, ORANGE.filled()),
            ])
            .map_err(|e| e.to_string())?
            .label("start")
            .legend(|(x, y)| Circle::new((x + 9, y), 5, GREY.filled()));
        chart
            .draw_series([
                Cross::new((last[0], last[1]), 7, BLUE.stroke_width(2)),
                Cross::new((last[2], last[3]), 7, ORANGE.stroke_width(2)),
            ])
            .map_err(|e| e.to_string())?
            .label("end")
            .legend(|(x, y)| Cross::new((x + 9, y), 5, GREY.stroke_width(2)));
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperMiddle, 13, 1.0)?;
    root.present().map_err(|e| e.to_string())
}

/// Report section.
pub fn report(r: &Results, fig7: &str, fig8: &str) -> String {
    let s = r.settings;
    let a = &r.agent;
    let k = r.last_k();
    let fmt_ep = |e: Option<usize>| e.map_or("never".to_string(), |v| format!("episode {v}"));
    let mut out = format!(
        "The soccer task on igmn-sim's field (18 × 12 m, walls 1 m outside, goal 2 m wide at \
         x = +9 m), Δt = 0.05 s, t_max = 300 s. The robot starts at (−6, 0) facing the goal; the \
         ball is placed at rest 1–4 m ahead within ±40°, re-drawn until the sonars see it; wheel \
         speeds within ±0.3 m/s (so that a scripted player on the true state needs about the \
         paper's 60 s). Reward: eq. 7 read as a rate a·(−d_rb) + b·(−d_bg) (a = 1/(4L), \
         b = 2/L, d_bg from the ball's centre to the centre of the goal mouth) paid r·Δt per \
         control step, ±10 on the terminal step of a goal or an out (\"for a second\"), nothing \
         extra on the timeout. Regions: the paper's sonars (8) and wheel speeds (2), plus the \
         Q value the RL method needs{}. {} seeds × {} episodes.\n\n\
         **The headline agent is ours** (the pendulum's agent, docs/rl.md): wheel speeds by \
         search ({} over ±0.3 m/s), ε-greedy {} halving every {} episodes, {}-step SARSA \
         returns, a decision every {:.2} s with γ = {} per second ({:.3} per decision), \
         potential-based shaping with κ = {:.2} s, the potential of standing still (a stated \
         deviation from eq. 7: it keeps eq. 7's optimal policy; a decision in which nothing \
         moves then earns 0){}, δ = {}{} with the χ² novelty test ({}) — the paper preset's Q error over \
         the 8 sonars adds thousands of units within 20 episodes. The paper's agent is the \
         first variant below.\n\n\
         | number | paper | ours | note |\n|---|---:|---:|---|\n",
        if a.goal_bearing.is_some() {
            "; our agent's state also holds the goal's bearing from the robot's heading"
        } else {
            ""
        },
        s.seeds,
        s.episodes,
        match &a.actions {
            igmn_rl::soccer::SoccerActions::Search { levels, refine } =>
                format!("a grid of {levels} per wheel, {refine} refinements"),
            other => format!("{other:?}"),
        },
        a.epsilon,
        a.exploration_halflife
            .map_or("— (never)".to_string(), |h| format!("{h}")),
        a.n_step,
        a.decision_s(),
        a.gamma_per_s,
        a.gamma(),
        a.shaping,
        match a.goal_bearing {
            Some(igmn_rl::soccer::GoalBearing::Seen) => {
                ", and the goal's bearing from the robot's heading beside the sonars (from the \
                 robot's true pose: what a camera that sees the goal gives, noise-free here; a \
                 stated deviation: the paper's agent and the sonar chaser see the sonars only)"
            }
            Some(igmn_rl::soccer::GoalBearing::DeadReckoned) => {
                ", and the goal's bearing from the robot's heading beside the sonars (from dead \
                 reckoning with the simulated Pioneer's odometry errors; a stated deviation: the \
                 paper's agent and the sonar chaser see the sonars only)"
            }
            None => "",
        },
        a.network.delta,
        match (a.bearing_delta, a.goal_bearing) {
            (Some(d), Some(_)) => format!(
                " (the bearing's own δ {d}: σ_ini {:.2} rad, against {:.2} at δ {})",
                d * std::f64::consts::TAU,
                a.network.delta * std::f64::consts::TAU,
                a.network.delta
            ),
            _ => String::new(),
        },
        match a.network.novelty {
            igmn_core::Novelty::ChiSquare { beta } => format!("β = {beta}"),
            other => format!("{other:?}"),
        },
    );
    let rows = [
        (
            format!("ball–goal distance, last {k} episodes"),
            "≈ 0.6 m (after episode 750)".to_string(),
            format!("{:.2} m", r.last100(|e| e.final_distance_m)),
            String::new(),
        ),
        (
            format!("time to goal, last {k} episodes"),
            "≈ 65 s (after episode 600)".to_string(),
            format!("{:.1} s", r.last100(|e| e.time_to_goal_s)),
            "t_max on failure".to_string(),
        ),
        (
            format!("goals, last {k} episodes"),
            "\"great part of the episodes\"".to_string(),
            format!("{:.1} %", 100.0 * r.last100(|e| e.goal as u8 as f64)),
            String::new(),
        ),
        (
            "distance strongly reduced from".to_string(),
            "episode 100".to_string(),
            fmt_ep(r.distance_landmark()),
            "first episode whose mean is below half the first-50 mean".to_string(),
        ),
        (
            "time falls from t_max".to_string(),
            "episode 80, strongly until 200".to_string(),
            fmt_ep(r.time_landmark()),
            "first episode whose mean is below 200 s".to_string(),
        ),
        (
            "minimum episode time (ours: a scripted player's mean)".to_string(),
            "60 s (the minimum)".to_string(),
            format!(
                "{:.1} s (bound {:.1} s)",
                r.minimum_time(),
                mean(r.min_bound.iter().copied())
            ),
            format!(
                "scripted player on the true state, mean over the {} of {} placements it scored; \
                 straight-line bound at 0.3 m/s",
                r.min_scripted.len(),
                r.placements
            ),
        ),
        (
            "units added (mean per run)".to_string(),
            "138.32".to_string(),
            format!(
                "{:.1} (alive at the end: {:.1})",
                r.units_mean(),
                mean(r.runs.iter().map(|x| x.units_alive as f64))
            ),
            "different δ and novelty test".to_string(),
        ),
        (
            "wall time per 1000-episode run".to_string(),
            "≈ 9,000 s".to_string(),
            format!(
                "{:.0} s per {}-episode run; {:.0} s for all {} runs on 2 cores",
                r.wall_per_run(),
                s.episodes,
                r.wall_s_total,
                s.seeds
            ),
            format!(
                "{:.0} µs per decision (Q̂ of every action, one learning step, 10 control steps)",
                r.us_per_decision()
            ),
        ),
    ];
    for (n, p, o, note) in rows {
        out.push_str(&format!("| {n} | {p} | {o} | {note} |\n"));
    }
    out.push_str(&format!(
        "\nBaselines on the same placements (the last {} of each seed's episodes):\n\n\
         | policy | ball–goal distance | time to goal | goals | outs |\n|---|---:|---:|---:|---:|\n",
        s.baseline_episodes
    ));
    let taught_row = (
        r.taught_last100(|e| e.final_distance_m),
        r.taught_last100(|e| e.time_to_goal_s),
        r.taught_last100(|e| e.goal as u8 as f64),
        r.taught_last100(|e| e.out as u8 as f64),
    );
    for (name, e) in [
        (format!("IGMN agent (last {k})"), None),
        ("random wheel speeds".to_string(), Some(&r.random)),
        ("scripted sonar chaser".to_string(), Some(&r.scripted)),
        (
            format!("scripted chaser with the goal's bearing (gain {BEARING_CHASER_GAIN} per rad)"),
            Some(&r.scripted_bearing),
        ),
    ] {
        let (d, t, g, o) = match e {
            None => (
                r.last100(|e| e.final_distance_m),
                r.last100(|e| e.time_to_goal_s),
                r.last100(|e| e.goal as u8 as f64),
                r.last100(|e| e.out as u8 as f64),
            ),
            Some(v) => (
                mean(v.iter().map(|x| x.final_distance_m)),
                mean(v.iter().map(|x| x.time_to_goal_s)),
                mean(v.iter().map(|x| x.goal as u8 as f64)),
                mean(v.iter().map(|x| x.out as u8 as f64)),
            ),
        };
        out.push_str(&format!(
            "| {name} | {d:.2} m | {t:.1} s | {:.1} % | {:.1} % |\n",
            100.0 * g,
            100.0 * o
        ));
    }
    out.push_str(&format!(
        "| IGMN agent taught by the bearing chaser in its first {} episodes (last {k}) | {:.2} m | \
         {:.1} s | {:.1} % | {:.1} % |\n",
        r.taught.0.taught_episodes,
        taught_row.0,
        taught_row.1,
        100.0 * taught_row.2,
        100.0 * taught_row.3
    ));
    out.push_str(&format!(
        "\nVariants ({} seeds × {} episodes each; the last 50 episodes of each seed):\n\n\
         | variant | ball–goal distance | goals | units | µs per decision |\n|---|---:|---:|---:|---:|\n",
        s.variant_seeds, s.variant_episodes
    ));
    for (n, _, runs) in &r.variants {
        let kk = 50.min(v_len(runs));
        let last: Vec<&SoccerEpisode> = runs
            .iter()
            .flat_map(|x| x.episodes[x.episodes.len().saturating_sub(kk)..].iter())
            .collect();
        let capped = runs.iter().filter(|x| x.capped).count();
        out.push_str(&format!(
            "| {n}{} | {:.2} m | {:.1} % | {:.0} | {:.0} |\n",
            if capped > 0 {
                format!(" ({capped} runs stopped at 2,000 units)")
            } else {
                String::new()
            },
            mean(last.iter().map(|e| e.final_distance_m)),
            100.0 * mean(last.iter().map(|e| e.goal as u8 as f64)),
            mean(runs.iter().map(|x| x.units_added as f64)),
            runs.iter().map(|x| x.wall_s).sum::<f64>() * 1e6
                / runs.iter().map(|x| x.decisions).sum::<u64>().max(1) as f64,
        ));
    }
    let c = r.curve(|e| e.final_distance_m);
    // Two windows that do not overlap: the first and last k, or halves of a short run.
    let kw = if s.episodes >= 2 * k {
        k
    } else {
        (s.episodes / 2).max(1)
    };
    let first = mean(c.iter().take(kw).copied());
    let late = mean(c.iter().skip(c.len().saturating_sub(kw)).copied());
    let (chaser_d, chaser_g) = (
        mean(r.scripted.iter().map(|x| x.final_distance_m)),
        mean(r.scripted.iter().map(|x| x.goal as u8 as f64)),
    );
    let (bearing_d, bearing_g) = (
        mean(r.scripted_bearing.iter().map(|x| x.final_distance_m)),
        mean(r.scripted_bearing.iter().map(|x| x.goal as u8 as f64)),
    );
    let (d, g) = (
        r.last100(|e| e.final_distance_m),
        r.last100(|e| e.goal as u8 as f64),
    );
    // The last-k distance only when it is not the window just quoted.
    let d_last = if kw == k {
        String::new()
    } else {
        format!(" ({d:.2} m)")
    };
    out.push_str(&format!(
        "\n**Measured, against the paper and the chaser.** The mean ball–goal distance goes from \
         {first:.2} m over the first {kw} episodes to {late:.2} m over the last {kw}, with {:.1} % \
         goals over the last {k}{d_last}, against the paper's stated ≈ 0.6 m and the sonar chaser's {chaser_d:.2} m \
         and {:.1} %: the agent is {} the chaser on distance and {} it on goals. The chaser \
         that also reads the goal's bearing, as our agent does, reaches {bearing_d:.2} m and \
         {:.1} % goals: what the bearing is worth to a hand-written rule, and how far the \
         agent is from using it. Taught by that chaser in its first {} episodes (played by the \
         chaser with a random action at probability ε, learned as the agent's own; a stated \
         deviation, a teacher), the same agent ends at {:.2} m and {:.1} % goals over its last \
         {k} episodes: {} the sonar chaser on distance and {} it on goals. docs/rl.md \
         (\"Robot soccer\") gives what we tried.\n\n\
         ![soccer, Figure 7]({fig7})\n\n![soccer, Figure 8]({fig8})\n",
        100.0 * g,
        100.0 * chaser_g,
        if d < chaser_d { "ahead of" } else { "behind" },
        if g > chaser_g { "ahead of" } else { "behind" },
        100.0 * bearing_g,
        r.taught.0.taught_episodes,
        taught_row.0,
        100.0 * taught_row.2,
        if taught_row.0 < chaser_d { "ahead of" } else { "behind" },
        if taught_row.2 > chaser_g { "ahead of" } else { "behind" },
    ));
    out
}
