//! concepts: the paper's concept formation (its Figures 3 and 4) — world (a) six corridors and
//! world (b) two rooms, IGMN beside ARAVQ and k-means, with the counts the paper states.

use std::path::Path;

use igmn_concepts::experiments::{self as ex, Settings, WorldRun};
use igmn_sim::World;
use plotters::prelude::*;

use super::plot::init_fonts;

/// Everything the report and results.json show.
pub struct Results {
    /// World (a) and (b), headline settings, sensor seed 1.
    pub runs: Vec<WorldRun>,
    /// Concepts created by a second lap of (a).
    pub second_lap_created: u64,
    /// Fraction of (b)'s steps explained by concepts learned in (a).
    pub reuse: f64,
    /// (ε_max, concepts in a, concepts in b).
    pub eps_sweep: Vec<(f64, usize, usize)>,
    /// Counts over sensor seeds, (a) and (b).
    pub seeds_a: Vec<usize>,
    /// See `seeds_a`.
    pub seeds_b: Vec<usize>,
    /// (variant, alive a, created a, alive b, created b).
    pub variants: Vec<(String, usize, u64, usize, u64)>,
}

/// Runs everything (`quick`: 3 seeds instead of 10).
pub fn run(quick: bool) -> Result<Results, String> {
    let s = Settings {
        seeds: if quick { 3 } else { 10 },
        ..Settings::default()
    };
    let (a, b) = (World::six_corridors(), World::two_rooms());
    let runs = vec![ex::run_world(&a, &s, 1)?, ex::run_world(&b, &s, 1)?];
    let second_lap_created = ex::second_lap_created(&a, &s)?;
    let reuse = ex::reuse(&a, &b, &s)?;
    let mut eps_sweep = Vec::new();
    for eps in [0.05, 0.1, 0.2] {
        let cfg = || igmn_concepts::ConceptConfig::new(ex::regions()).eps_max(eps);
        eps_sweep.push((eps, ex::count(&a, cfg(), 1)?.0, ex::count(&b, cfg(), 1)?.0));
    }
    let base = igmn_concepts::ConceptConfig::new(ex::regions());
    let seeds_a = (1..=s.seeds)
        .map(|k| ex::count(&a, base.clone(), k).map(|c| c.0))
        .collect::<Result<_, _>>()?;
    let seeds_b = (1..=s.seeds)
        .map(|k| ex::count(&b, base.clone(), k).map(|c| c.0))
        .collect::<Result<_, _>>()?;
    let mut variants = Vec::new();
    for (name, cfg) in ex::variants(&s) {
        let (na, ca) = ex::count(&a, cfg.clone(), 1)?;
        let (nb, cb) = ex::count(&b, cfg, 1)?;
        variants.push((name.to_string(), na, ca, nb, cb));
    }
    for (name, sonar) in ex::sonar_variants() {
        let (na, ca) = ex::count_with(&a, base.clone(), 1, sonar.clone())?;
        let (nb, cb) = ex::count_with(&b, base.clone(), 1, sonar)?;
        variants.push((name.to_string(), na, ca, nb, cb));
    }
    Ok(Results {
        runs,
        second_lap_created,
        reuse,
        eps_sweep,
        seeds_a,
        seeds_b,
        variants,
    })
}

/// `concepts/results.json` (the keys of the concept issue).
pub fn results_json(r: &Results) -> serde_json::Value {
    let steps: usize = r.runs.iter().map(|w| w.igmn.len()).sum();
    let secs: f64 = r.runs.iter().map(|w| w.igmn_seconds).sum();
    serde_json::json!({
        "world_a": {
            "concepts": r.runs[0].concepts.len(),
            "created": r.runs[0].created,
            "second_lap_created": r.second_lap_created,
            "labels": r.runs[0].concepts.iter().map(|c| c.label.clone()).collect::<Vec<_>>(),
        },
        "world_b": {
            "concepts": r.runs[1].concepts.len(),
            "created": r.runs[1].created,
            "labels": r.runs[1].concepts.iter().map(|c| c.label.clone()).collect::<Vec<_>>(),
        },
        "reuse": { "b_steps_explained_by_a": r.reuse },
        "eps_sweep": r.eps_sweep.iter().map(|(e, a, b)| serde_json::json!({
            "eps_max": e, "concepts_a": a, "concepts_b": b })).collect::<Vec<_>>(),
        "seeds": { "concepts_a": r.seeds_a, "concepts_b": r.seeds_b },
        "aravq": { "concepts_a": r.runs[0].aravq_models, "concepts_b": r.runs[1].aravq_models },
        "variants": r.variants.iter().map(|(n, na, ca, nb, cb)| serde_json::json!({
            "name": n, "alive_a": na, "created_a": ca, "alive_b": nb, "created_b": cb })).collect::<Vec<_>>(),
        "us_per_vector": secs / steps.max(1) as f64 * 1e6,
    })
}

/// Okabe–Ito colours (colour-blind safe), cycled.
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(230, 159, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(213, 94, 0),
    RGBColor(240, 228, 66),
    RGBColor(0, 0, 0),
];

/// 2 × 3 panels: each world, coloured by IGMN's concept, ARAVQ's model vector, k-means' label.
pub fn figure(r: &Results, path: &Path) -> Result<(), String> {
    init_fonts()?;
    let root = BitMapBackend::new(path, (1800, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let rows = root.split_evenly((2, 3));
    let worlds = [World::six_corridors(), World::two_rooms()];
    for (wi, (run, world)) in r.runs.iter().zip(&worlds).enumerate() {
        for m in 0..3 {
            let area = &rows[wi * 3 + m];
            let (name, seq): (&str, Vec<usize>) = match m {
                0 => {
                    let ids: Vec<u64> = run.concepts.iter().map(|c| c.id).collect();
                    (
                        "IGMN",
                        run.igmn
                            .iter()
                            .map(|c| ids.iter().position(|i| i == c).unwrap_or(usize::MAX))
                            .collect(),
                    )
                }
                1 => ("ARAVQ", run.aravq.clone()),
                _ => ("k-means", run.kmeans.clone()),
            };
            let (x0, x1, y0, y1) = world.walls.iter().flat_map(|s| [s.a, s.b]).fold(
                (f64::MAX, f64::MIN, f64::MAX, f64::MIN),
                |(a, b, c, d), p| (a.min(p.x), b.max(p.x), c.min(p.y), d.max(p.y)),
            );
            let (pw, ph) = area.dim_in_pixel();
            let (plot_w, plot_h) = (pw as f64 - 80.0, ph as f64 - 95.0);
            let band = 0.45 * (y1 - y0);
            let mpp = ((x1 - x0 + 1.0) / plot_w).max((y1 - y0 + 1.0 + band) / plot_h);
            let cx = 0.5 * (x0 + x1);
            let ylo = y0 - 0.5;
            let mut chart = ChartBuilder::on(area)
                .caption(format!("{} — {name}", run.world), ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(50)
                .build_cartesian_2d(
                    cx - 0.5 * plot_w * mpp..cx + 0.5 * plot_w * mpp,
                    ylo..ylo + plot_h * mpp,
                )
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .disable_mesh()
                .x_desc("x (m)")
                .y_desc("y (m)")
                .label_style(("sans-serif", 12))
                .draw()
                .map_err(|e| e.to_string())?;
            for s in &world.walls {
                chart
                    .draw_series(LineSeries::new(
                        [(s.a.x, s.a.y), (s.b.x, s.b.y)],
                        BLACK.stroke_width(2),
                    ))
                    .map_err(|e| e.to_string())?;
            }
            let n_classes = seq
                .iter()
                .filter(|&&c| c != usize::MAX)
                .max()
                .map_or(0, |m| m + 1);
            // The legend names the 10 most frequent classes; with more, the rest are drawn
            // unnamed and the last entry says how many.
            let mut freq: Vec<(usize, usize)> = (0..n_classes)
                .map(|k| (k, seq.iter().filter(|&&c| c == k).count()))
                .collect();
            freq.sort_by_key(|f| std::cmp::Reverse(f.1));
            let named: Vec<usize> = freq.iter().take(10).map(|f| f.0).collect();
            for k in 0..n_classes {
                let col = PALETTE[k % PALETTE.len()];
                let pts: Vec<(f64, f64)> = run
                    .positions
                    .iter()
                    .zip(&seq)
                    .filter(|(_, c)| **c == k)
                    .map(|(p, _)| *p)
                    .collect();
                let label = if m == 0 {
                    run.concepts
                        .get(k)
                        .map_or(format!("{k}"), |c| format!("{}: {}", c.id, c.label))
                } else {
                    format!("{name} {k}")
                };
                let series = chart
                    .draw_series(pts.iter().map(|p| Circle::new(*p, 2, col.filled())))
                    .map_err(|e| e.to_string())?;
                if named.contains(&k) {
                    series
                        .label(label)
                        .legend(move |(x, y)| Circle::new((x + 6, y), 4, col.filled()));
                }
            }
            if n_classes > named.len() {
                chart
                    .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                    .map_err(|e| e.to_string())?
                    .label(format!(
                        "… {} more (colours repeat)",
                        n_classes - named.len()
                    ))
                    .legend(|(x, y)| Circle::new((x + 6, y), 1, WHITE.filled()));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.9))
                .border_style(BLACK)
                .label_font(("sans-serif", 11))
                .position(SeriesLabelPosition::UpperMiddle)
                .draw()
                .map_err(|e| e.to_string())?;
        }
    }
    root.present().map_err(|e| e.to_string())
}

/// Report section.
pub fn report(r: &Results, figure: &str) -> String {
    let a = &r.runs[0];
    let b = &r.runs[1];
    let mut s = String::from(
        "The Pioneer's right-wall follower laps world (a), six corridors, and world (b), two \
         rooms joined by a corridor (igmn-sim); each 0.1 s step gives the flow z = (8 sonar \
         ranges, 0.1–5 m; 2 wheel speeds, ±0.5 m/s). IGMN with the paper's settings (δ = 0.01, \
         ε_max = 0.1, no removal, joint posterior); the concept of a step is the most likely \
         component of its learning step. ARAVQ (n = 10, α = 0.02, δ and ε 0.3 and 0.2 of the \
         mean range) and k-means (k = IGMN's count, 5 seeded restarts) on the same flow.\n\n",
    );
    s.push_str("| number | paper | ours | note |\n|---|---:|---:|---|\n");
    s.push_str(&format!(
        "| concepts, world (a) | 4 | {} | alive at the end; {} created |\n",
        a.concepts.len(),
        a.created
    ));
    s.push_str(&format!(
        "| concepts, world (b) | 7 | {} | alive at the end; {} created |\n",
        b.concepts.len(),
        b.created
    ));
    s.push_str(&format!(
        "| concepts created by a second lap of (a) | — | {} | our stability check |\n",
        r.second_lap_created
    ));
    s.push_str(&format!(
        "| (b)'s steps explained by concepts of (a) | \"reused\" | {:.1} % | one model continued from (a) into (b) |\n",
        100.0 * r.reuse
    ));
    s.push_str(&format!(
        "| ARAVQ model vectors, (a) / (b) | — | {} / {} | the paper ran no comparison |\n",
        a.aravq_models, b.aravq_models
    ));
    let range = |v: &[usize]| {
        format!(
            "{}–{}",
            v.iter().min().unwrap_or(&0),
            v.iter().max().unwrap_or(&0)
        )
    };
    s.push_str(&format!(
        "| concepts over {} sensor seeds, (a) / (b) | 4 / 7 | {} / {} | min–max |\n\n",
        r.seeds_a.len(),
        range(&r.seeds_a),
        range(&r.seeds_b)
    ));
    s.push_str("ε_max sweep (concepts alive, (a) / (b)): ");
    s.push_str(
        &r.eps_sweep
            .iter()
            .map(|(e, x, y)| format!("{e}: {x} / {y}"))
            .collect::<Vec<_>>()
            .join("; "),
    );
    s.push_str(".\n\nVariants (alive / created, (a); (b)):\n\n");
    for (n, na, ca, nb, cb) in &r.variants {
        s.push_str(&format!("- {n}: {na} / {ca}; {nb} / {cb}\n"));
    }
    let tally = |w: &WorldRun| {
        let mut m: Vec<(String, usize)> = Vec::new();
        for c in &w.concepts {
            match m.iter_mut().find(|(l, _)| *l == c.label) {
                Some(e) => e.1 += 1,
                None => m.push((c.label.clone(), 1)),
            }
        }
        m.sort_by_key(|e| std::cmp::Reverse(e.1));
        m.iter()
            .map(|(l, n)| format!("{l} ×{n}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    s.push_str("\nOur automatic labels (concepts per label) beside the paper's names — world (a), paper: corridor, wall at right, corridor/obstacle front, curve at left; ours: ");
    s.push_str(&tally(a));
    s.push_str(". World (b), paper: wall at right, corridor, wall at right/obstacle front, curve at left, bifurcation/obstacle front, bifurcation/curve at right, wall at left/curve at right; ours: ");
    s.push_str(&tally(b));
    s.push_str(&format!(
        ".\n\n**Far from the paper.** With the paper's δ and ε_max our IGMN keeps tens to hundreds \
         of concepts where the paper reports 4 and 7: the sonar readings drift continuously \
         along a corridor, and with σ_ini = δ·range (5 cm for a sonar) the posterior-mean \
         reconstruction misses by more than ε_max·range (0.5 m) whenever the robot has moved \
         on, and each missed echo (a 5 m spike, 1 % of readings) is novel by ten times \
         ε_max·range (the variant without missed echoes above measures how much of the count \
         that is). Why the paper's runs stayed at 4 and 7 is not yet established. Not yet here \
         either (the concept issue is open): the normalised mutual information between the \
         methods and against a reference labelling of the places.\n\n\
         ![concepts]({figure})\n"
    ));
    s
}
