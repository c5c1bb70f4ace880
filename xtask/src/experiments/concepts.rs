//! concepts: the paper's concept formation (its Figures 3 and 4) — world (a) six corridors and
//! world (b) two rooms, IGMN beside ARAVQ and k-means, with the counts the paper states.

use std::path::Path;

use igmn_concepts::experiments::{self as ex, Settings, WorldRun};
use igmn_sim::World;
use plotters::prelude::*;

use super::plot::{draw_legend, equal_aspect, init_fonts};

/// A factor and its (alive, created) counts in world (a) and (b).
pub type FactorRow = (ex::Factor, (usize, u64), (usize, u64));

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
    /// What triggered the creations of (a) and (b).
    pub attribution: Vec<ex::Attribution>,
    /// (factor, (alive, created) in a, (alive, created) in b).
    pub factors: Vec<FactorRow>,
    /// (ε_max, the front sonars closing from 5 m to 1 m in 100 steps).
    pub ramp: Vec<(f64, ex::Ramp)>,
    /// Components the same ramp creates with the variance floor (ε_max = 0.1).
    pub ramp_floor: u64,
    /// Components the same ramp creates with the paper preset (the headline).
    pub ramp_preset: u64,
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
        let cfg = || ex::config(&s).eps_max(eps);
        eps_sweep.push((eps, ex::count(&a, cfg(), 1)?.0, ex::count(&b, cfg(), 1)?.0));
    }
    let base = ex::config(&s);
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
    let attribution = vec![ex::attribute(&a, 1)?, ex::attribute(&b, 1)?];
    let mut factors = Vec::new();
    for f in ex::factors() {
        let ca = ex::count_factor(&a, &f, 1)?;
        let cb = ex::count_factor(&b, &f, 1)?;
        factors.push((f, ca, cb));
    }
    let ramp = [0.05, 0.1, 0.2, 0.3]
        .into_iter()
        .map(|e| ex::ramp(5.0, 1.0, 100, e).map(|n| (e, n)))
        .collect::<Result<_, _>>()?;
    let ramp_floor = ex::ramp_with(5.0, 1.0, 100, 0.1, 1.0)?.created;
    let ramp_preset = ex::ramp_config(5.0, 1.0, 100, ex::config(&s))?.created;
    Ok(Results {
        ramp_floor,
        ramp_preset,
        attribution,
        factors,
        ramp,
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
            "distinct_labels": distinct(&r.runs[0]),
        },
        "world_b": {
            "concepts": r.runs[1].concepts.len(),
            "created": r.runs[1].created,
            "labels": r.runs[1].concepts.iter().map(|c| c.label.clone()).collect::<Vec<_>>(),
            "distinct_labels": distinct(&r.runs[1]),
        },
        "reuse": { "b_steps_explained_by_a": r.reuse },
        "eps_sweep": r.eps_sweep.iter().map(|(e, a, b)| serde_json::json!({
            "eps_max": e, "concepts_a": a, "concepts_b": b })).collect::<Vec<_>>(),
        "seeds": { "concepts_a": r.seeds_a, "concepts_b": r.seeds_b },
        "aravq": { "concepts_a": r.runs[0].aravq_models, "concepts_b": r.runs[1].aravq_models },
        "variants": r.variants.iter().map(|(n, na, ca, nb, cb)| serde_json::json!({
            "name": n, "alive_a": na, "created_a": ca, "alive_b": nb, "created_b": cb })).collect::<Vec<_>>(),
        "us_per_vector": secs / steps.max(1) as f64 * 1e6,
        "nmi": {
            "world_a": agreement_json(&r.runs[0]),
            "world_b": agreement_json(&r.runs[1]),
        },
        "why": {
            "created_by_value": r.attribution.iter().map(|x| x.by_value.clone()).collect::<Vec<_>>(),
            "created_at_max_range": r.attribution.iter().map(|x| x.at_max_range).collect::<Vec<_>>(),
            "factors": r.factors.iter().map(|(f, a, b)| serde_json::json!({
                "name": f.name, "alive_a": a.0, "created_a": a.1, "alive_b": b.0, "created_b": b.1,
            })).collect::<Vec<_>>(),
            "ramp_created_with_variance_floor": r.ramp_floor,
            "ramp_created_with_the_preset": r.ramp_preset,
            "ramp_5_to_1_m_in_100_steps": r.ramp.iter().map(|(e, n)| serde_json::json!({
                "eps_max": e, "created": n.created, "ever_concept": n.ever_concept,
                "first_absorbed": n.absorbed, "sd_initial": n.sd_initial, "sd_shrunk": n.sd_shrunk,
                "posterior_first": n.posterior_first })).collect::<Vec<_>>(),
        },
    })
}

fn agreement_json(w: &WorldRun) -> serde_json::Value {
    let g = w.agreement();
    serde_json::json!({
        "igmn_aravq": g.igmn_aravq,
        "igmn_places": g.igmn_places,
        "aravq_places": g.aravq_places,
        "kmeans_places": g.kmeans_places,
        "igmn_shifted_places": g.igmn_shifted_places,
    })
}

use super::plot::palette::CATEGORICAL as PALETTE;

/// 2 × 3 panels: each world, coloured by the automatic label of IGMN's concept, ARAVQ's model
/// vector, k-means' class; an arrow at the start.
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
            let (xr, yr) =
                equal_aspect(area.dim_in_pixel(), (x0, x1, y0, y1), 0.5, 0.45 * (y1 - y0));
            let mut chart = ChartBuilder::on(area)
                .caption(format!("{} — {name}", run.world), ("sans-serif", 18))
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
            for s in &world.walls {
                chart
                    .draw_series(LineSeries::new(
                        [(s.a.x, s.a.y), (s.b.x, s.b.y)],
                        BLACK.stroke_width(2),
                    ))
                    .map_err(|e| e.to_string())?;
            }
            // IGMN: one colour per automatic label (the paper's symbols stand for its named
            // concepts); ARAVQ and k-means: one per class.
            let label_names: Vec<(String, usize)> = if m == 0 {
                label_counts(run)
            } else {
                Vec::new()
            };
            let seq: Vec<usize> = if m == 0 {
                seq.iter()
                    .map(|&k| {
                        run.concepts
                            .get(k)
                            .and_then(|c| label_names.iter().position(|(n, _)| *n == c.label))
                            .unwrap_or(usize::MAX)
                    })
                    .collect()
            } else {
                seq
            };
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
                    label_names.get(k).map_or(format!("{k}"), |(n, c)| {
                        if *c == 1 {
                            n.clone()
                        } else {
                            format!("{n} ({c} components)")
                        }
                    })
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
            // The start, as the paper's black arrow: the first position and the direction to
            // the first one 0.5 m away.
            if let Some(&p0) = run.positions.first() {
                let ahead = run
                    .positions
                    .iter()
                    .find(|p| (p.0 - p0.0).hypot(p.1 - p0.1) >= 0.5)
                    .copied()
                    .unwrap_or((p0.0 + 1.0, p0.1));
                let (dx, dy) = (ahead.0 - p0.0, ahead.1 - p0.1);
                let len = dx.hypot(dy).max(1e-9);
                let (ux, uy) = (dx / len, dy / len);
                let l = 1.6;
                let tip = (p0.0 + l * ux, p0.1 + l * uy);
                let head = 0.5;
                let left = (
                    tip.0 - head * (ux - 0.5 * uy),
                    tip.1 - head * (uy + 0.5 * ux),
                );
                let right = (
                    tip.0 - head * (ux + 0.5 * uy),
                    tip.1 - head * (uy - 0.5 * ux),
                );
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![p0, tip],
                        BLACK.stroke_width(3),
                    )))
                    .map_err(|e| e.to_string())?
                    .label("start and direction")
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 14, y)], BLACK.stroke_width(3))
                    });
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        vec![tip, left, right],
                        BLACK.filled(),
                    )))
                    .map_err(|e| e.to_string())?;
            }
            draw_legend(&mut chart, SeriesLabelPosition::UpperMiddle, 11, 0.9)?;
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
         ranges, 0.1–5 m; 2 wheel speeds, ±0.5 m/s). IGMN with the paper preset (the readings \
         issue's choice, docs/readings.md: δ = 0.01 with eq. 2 as printed, the error-driven test \
         with ε_max = 0.1 on the wheel speeds — the flow's output region — against the posterior \
         mean, no removal, joint posterior); the concept of a step is the most likely \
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
        let mut m = label_counts(w);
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
    s.push_str(".\n\n");
    s.push_str(&why(r));
    s.push_str(&agreement(r));
    s.push_str(&format!(
        "![concepts]({figure})\n\nThe IGMN panels colour each step by the automatic label of its \
         concept — {} labels in world (a), {} in world (b), against the paper's 4 and 7 symbols \
         — the others by class; the arrow is the start and direction, as in the \
         paper's Figures 3 and 4.\n",
        distinct(a),
        distinct(b)
    ));
    s
}

/// Each automatic label among a world's concepts with how many concepts carry it, in order of
/// first appearance.
fn label_counts(run: &WorldRun) -> Vec<(String, usize)> {
    let mut m: Vec<(String, usize)> = Vec::new();
    for c in &run.concepts {
        match m.iter_mut().find(|(l, _)| *l == c.label) {
            Some(e) => e.1 += 1,
            None => m.push((c.label.clone(), 1)),
        }
    }
    m
}

/// Distinct automatic labels among a world's concepts.
fn distinct(run: &WorldRun) -> usize {
    label_counts(run).len()
}

/// The measured explanation of the counts.
fn why(r: &Results) -> String {
    let mut s = String::from(
        "### Why the literal reading's counts are far above 4 and 7 (measured)\n\nThe literal \
         reading tests the error of every region (sonars included) against the posterior mean; \
         the rows below trace what it costs. The headline's preset tests the wheel speeds only.\n\n",
    );
    if let Some((e, rp)) = r.ramp.iter().find(|(e, _)| *e == 0.1) {
        s.push_str(&format!(
            "**The mechanism, on a clean ramp.** A synthetic flow in which only the two front \
             sonars change, closing from 5 m to 1 m in 100 steps (a wall approached at a corner; \
             no noise, wheels constant), creates {} components with ε_max = {e}; a component that \
             only lagged behind the ramp would need about 4 m / (2 · ε_max · range) ≈ {:.0}. The \
             trace shows why. The exact estimator shrinks a component's variance along every value \
             that stays constant (by 1 − ω per vector): when the second component is created, the \
             first has absorbed {:.0} vectors and its standard deviation in a constant sonar is \
             {:.1} cm against σ_ini = {:.1} cm for a new component. That sharper, older component \
             keeps the posterior ({:.6}) of the next vector, although a new component sits a few \
             centimetres from it; the posterior-mean reconstruction is then the old mean, about \
             half a metre away, the error exceeds ε_max, and a component is created at nearly every \
             step — only {} of the {} components are ever the concept of a step. Over ε_max: {}. \
             The paper preset, which tests the wheel speeds (constant on this ramp), creates {}.\n\n",
            rp.created,
            4.0 / (2.0 * e * 4.9),
            rp.absorbed,
            100.0 * rp.sd_shrunk,
            100.0 * rp.sd_initial,
            rp.posterior_first,
            rp.ever_concept,
            rp.created,
            r.ramp
                .iter()
                .map(|(e, x)| format!("{e} → {} created", x.created))
                .collect::<Vec<_>>()
                .join(", "),
            r.ramp_preset,
        ));
    }
    let names = [
        "sonar +90°",
        "sonar +50°",
        "sonar +30°",
        "sonar +10°",
        "sonar −10°",
        "sonar −30°",
        "sonar −50°",
        "sonar −90°",
        "left wheel",
        "right wheel",
    ];
    for (w, at) in ["(a)", "(b)"].iter().zip(&r.attribution) {
        let counted: usize = at.by_value.iter().sum();
        let mut order: Vec<usize> = (0..at.by_value.len()).collect();
        order.sort_by_key(|&i| std::cmp::Reverse(at.by_value[i]));
        s.push_str(&format!(
            "**What triggers the creations in world {w}.** Of its {} creations ({} after the first \
             vector), the worst-reconstructed value was {}; {} were at a step with a sonar at its \
             5 m maximum (a missed echo, or nothing in range).\n\n",
            at.created,
            counted,
            order
                .iter()
                .take(4)
                .map(|&i| format!("{} in {}", names.get(i).unwrap_or(&"?"), at.by_value[i]))
                .collect::<Vec<_>>()
                .join(", "),
            at.at_max_range
        ));
    }
    s.push_str(
        "**One change at a time** (concepts alive / created, one lap each, sensor seed 1; the \
         paper leaves these choices open):\n\n| change | (a) | (b) |\n|---|---:|---:|\n",
    );
    for (f, a, b) in &r.factors {
        s.push_str(&format!(
            "| {} | {} / {} | {} / {} |\n",
            f.name, a.0, a.1, b.0, b.1
        ));
    }
    // The open choices alone: every row but the headline, the ε_max rows and the combination.
    let mut open: Vec<&FactorRow> = r
        .factors
        .iter()
        .skip(1)
        .filter(|(f, _, _)| f.eps_max == 0.1)
        .collect();
    open.sort_by_key(|(_, a, b)| a.0 + b.0);
    let together = r.factors.last();
    if let (Some(best), Some(worst)) = (open.first(), open.last()) {
        s.push_str(&format!(
            "\nOf the open choices alone, \"{}\" lowers the counts most ({} / {}) and \"{}\" \
             least ({} / {}). The last row combines choices with a larger ε_max than the paper's: \
             {} / {}. The paper's ARCOS flow (its sampling, its sonar model, the robot's speed at \
             corners) is not published, so how its runs stayed at 4 and 7 cannot be checked; what \
             the ramp shows is that with the exact estimator and the posterior-mean error test \
             every ramp of a sonar reading costs components, and a lap of corridors is full of \
             ramps. A remedy beyond the paper, a floor on every component's variance so that an old \
             component cannot out-sharpen a new one (`variance_floor`), takes the ramp from {} to \
             {} components and the laps to the counts of its row among the variants above: it \
             removes the collapse, not the ramps.\n\n",
            best.0.name,
            best.1.0,
            best.2.0,
            worst.0.name,
            worst.1.0,
            worst.2.0,
            together.map_or(0, |t| t.1.0),
            together.map_or(0, |t| t.2.0),
            r.ramp.iter().find(|(e, _)| *e == 0.1).map_or(0, |x| x.1.created),
            r.ramp_floor,
        ));
    }
    s
}

/// The agreement table.
fn agreement(r: &Results) -> String {
    let mut s = String::from(
        "### Agreement between methods and with the places\n\nNormalised mutual information \
         (I / mean of the two entropies; 1 = each determines the other, 0 = independent) over \
         the steps of the lap. The places come from the true pose and the world's geometry \
         alone: world (a) corridor / corner (two outer corridors meet) / junction (an inner \
         corridor meets an outer one); world (b) wall / corner (within 2 m of two walls of a \
         room) / doorway (within 1.5 m of the corridor's mouth) / corridor. *Chance* is IGMN's \
         own sequence shifted by half a lap (same concepts, same run lengths, wrong places); \
         NMI grows with the number of classes, so compare each method with its chance level, \
         not the methods with each other.\n\n\
         | world | IGMN–ARAVQ | IGMN–places | chance | ARAVQ–places | k-means–places |\n\
         |---|---:|---:|---:|---:|---:|\n",
    );
    for (w, run) in ["(a)", "(b)"].iter().zip(&r.runs) {
        let g = run.agreement();
        s.push_str(&format!(
            "| {w} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |\n",
            g.igmn_aravq, g.igmn_places, g.igmn_shifted_places, g.aravq_places, g.kmeans_places
        ));
    }
    s.push('\n');
    s
}
