//! `cargo xtask reproduce [NAME…] [--quick] [--out DIR]`: runs experiments (xtask is built in
//! release by the alias) and writes, per experiment, `DIR/NAME/` (figures, `results.json`,
//! `report.md`), then `DIR/timings.json` and `DIR/REPORT.md`. DIR defaults to `docs/results/`
//! (the committed full run), or `out/reproduce-quick/` for `--quick`.
//!
//! Two runs write identical `results.json` files except for the wall-time keys (`wall_s*`,
//! `us_per_*`, `*_ms`; some are keys the experiment issues ask for), which `timings.json` also
//! collects per experiment.
//!
//! Each experiment module offers settings → run → results, and separate figure, results and
//! report code; this file registers them, times them and assembles the report. `REPORT.md` is
//! rebuilt from the `report.md` files present in `DIR`, so running one experiment refreshes its
//! section and keeps the others' last results.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use super::root;
use crate::experiments;

/// What an experiment hands back: its report section (Markdown, figures referenced relative
/// to its folder) and its numbers.
struct Output {
    report: String,
    results: serde_json::Value,
}

/// A registered experiment: name, description, durations measured here (2 cores; full and
/// quick, seconds), and the function that runs it and draws its figures into its folder.
struct Experiment {
    name: &'static str,
    about: &'static str,
    full_s: u32,
    quick_s: u32,
    run: fn(&Path, bool) -> Result<Output, String>,
}

fn core_sine(dir: &Path, _quick: bool) -> Result<Output, String> {
    let s = experiments::core_sine::Settings::default();
    let runs = experiments::core_sine::run(&s)?;
    let file = "core-sine.png";
    experiments::core_sine::figure(&runs, &dir.join(file))?;
    Ok(Output {
        report: experiments::core_sine::report(&runs, file),
        results: experiments::core_sine::results_json(&s, &runs),
    })
}

fn sim_worlds(dir: &Path, _quick: bool) -> Result<Output, String> {
    let laps = experiments::sim_worlds::run()?;
    let file = "sim-worlds.png";
    experiments::sim_worlds::figure(&laps, &dir.join(file))?;
    Ok(Output {
        report: experiments::sim_worlds::report(&laps, file),
        results: experiments::sim_worlds::results_json(&laps),
    })
}

fn concepts(dir: &Path, quick: bool) -> Result<Output, String> {
    let r = experiments::concepts::run(quick)?;
    let file = "concepts.png";
    experiments::concepts::figure(&r, &dir.join(file))?;
    Ok(Output {
        report: experiments::concepts::report(&r, file),
        results: experiments::concepts::results_json(&r),
    })
}

fn pendulum(dir: &Path, quick: bool) -> Result<Output, String> {
    let r = experiments::pendulum::run(quick)?;
    let file = "pendulum.png";
    experiments::pendulum::figure(&r, &dir.join(file))?;
    Ok(Output {
        report: experiments::pendulum::report(&r, file),
        results: experiments::pendulum::results_json(&r),
    })
}

fn soccer(dir: &Path, quick: bool) -> Result<Output, String> {
    let r = experiments::soccer::run(quick)?;
    let (f7, f8) = ("soccer-fig7.png", "soccer-fig8.png");
    experiments::soccer::figure7(&r, &dir.join(f7))?;
    experiments::soccer::figure8(&r, &dir.join(f8))?;
    Ok(Output {
        report: experiments::soccer::report(&r, f7, f8),
        results: experiments::soccer::results_json(&r),
    })
}

fn mapping(dir: &Path, quick: bool) -> Result<Output, String> {
    let r = experiments::mapping::run(&root(), quick)?;
    let (sim, intel, logs) = ("mapping-sim.png", "mapping-intel.png", "mapping-logs.png");
    experiments::mapping::figure_sim(&r, &dir.join(sim))?;
    experiments::mapping::figure_intel(&r, &dir.join(intel))?;
    experiments::mapping::figure_logs(&r, &dir.join(logs))?;
    Ok(Output {
        report: experiments::mapping::report(&r, sim, intel, logs),
        results: experiments::mapping::results_json(&r),
    })
}

fn readings(dir: &Path, quick: bool) -> Result<Output, String> {
    let r = experiments::readings::run(quick)?;
    let file = "readings.png";
    experiments::readings::figure(&r, &dir.join(file))?;
    Ok(Output {
        report: experiments::readings::report(&r, file),
        results: experiments::readings::results_json(&r),
    })
}

/// In the paper's order, the library's own checks first.
const EXPERIMENTS: &[Experiment] = &[
    Experiment {
        name: "core-sine",
        about: "igmn-core: learn y = sin x in one pass of 2,000 samples, recall y from x",
        full_s: 1,
        quick_s: 1,
        run: core_sine,
    },
    Experiment {
        name: "sim-worlds",
        about: "igmn-sim: the four worlds, with one lap of the robot in each",
        full_s: 1,
        quick_s: 1,
        run: sim_worlds,
    },
    Experiment {
        name: "readings",
        about: "one reading of the learning rule: a grid of readings on the cheap form of the paper's six counts",
        full_s: 315,
        quick_s: 30,
        run: readings,
    },
    Experiment {
        name: "concepts",
        about: "concept formation in worlds (a) and (b): IGMN, ARAVQ, k-means (paper Figs. 3-4)",
        full_s: 5,
        quick_s: 8,
        run: concepts,
    },
    Experiment {
        name: "pendulum",
        about: "pendulum swing-up: IGMN agent vs Doya's actor-critic, t_up per episode (paper Fig. 6)",
        full_s: 115,
        quick_s: 4,
        run: pendulum,
    },
    Experiment {
        name: "soccer",
        about: "robot soccer: lead the ball into the goal from 8 sonars and the goal's bearing, 30 seeds x 1000 episodes, and as many taught by the bearing chaser (paper Figs. 7-8)",
        full_s: 2400,
        quick_s: 7,
        run: soccer,
    },
    Experiment {
        name: "mapping",
        about: "feature-based mapping: simulated laser and sonar loops, the Intel lab log (paper Figs. 11-16), igmn map on four CARMEN logs",
        full_s: 70,
        quick_s: 45,
        run: mapping,
    },
];

fn duration(s: u32) -> String {
    if s < 90 {
        format!("~{s} s")
    } else {
        format!("~{} min", (s + 30) / 60)
    }
}

/// Prints the experiments with their durations here.
fn list() {
    println!("experiments (durations measured on this project's 2-core machine):");
    println!("  {:<11} {:>8} {:>8}  what", "name", "full", "--quick");
    for e in EXPERIMENTS {
        println!(
            "  {:<11} {:>8} {:>8}  {}",
            e.name,
            duration(e.full_s),
            duration(e.quick_s),
            e.about
        );
    }
    let (f, q): (u32, u32) = EXPERIMENTS
        .iter()
        .fold((0, 0), |(f, q), e| (f + e.full_s, q + e.quick_s));
    println!(
        "  {:<11} {:>8} {:>8}  (after the first build)",
        "all",
        duration(f),
        duration(q)
    );
}

fn write(path: &Path, text: &str) -> Result<(), String> {
    std::fs::write(path, text).map_err(|e| format!("writing {}: {e}", path.display()))
}

/// Rewrites every link to a bare figure file, `](file.png)`, to `](name/file.png)`.
fn relink(section: &str, name: &str) -> String {
    let mut out = String::with_capacity(section.len());
    let mut rest = section;
    while let Some(i) = rest.find("](") {
        out.push_str(&rest[..i + 2]);
        rest = &rest[i + 2..];
        let target = rest.split(')').next().unwrap_or("");
        if (target.ends_with(".png") || target.ends_with(".svg")) && !target.contains('/') {
            out.push_str(name);
            out.push('/');
        }
    }
    out.push_str(rest);
    out
}

/// Runs the named experiments (all when `names` is empty; `list` lists them) into `out`
/// (default `docs/results/`, or `out/reproduce-quick/` with `quick`, so that a quick check
/// never replaces the committed full run). Every selected experiment runs even if an earlier one fails; the
/// command then fails naming the ones that did.
pub fn run(names: &[String], quick: bool, out: Option<PathBuf>) -> Result<(), String> {
    if names.iter().any(|n| n == "list") {
        list();
        return Ok(());
    }
    let selected: Vec<&Experiment> = if names.is_empty() {
        EXPERIMENTS.iter().collect()
    } else {
        names
            .iter()
            .map(|n| {
                EXPERIMENTS.iter().find(|e| e.name == n).ok_or_else(|| {
                    let known: Vec<_> = EXPERIMENTS.iter().map(|e| e.name).collect();
                    format!(
                        "unknown experiment `{n}` (known: {}, list)",
                        known.join(", ")
                    )
                })
            })
            .collect::<Result<_, _>>()?
    };
    // A quick run never replaces the committed full run in docs/results/.
    let dir = out.unwrap_or_else(|| {
        root().join(if quick {
            "out/reproduce-quick"
        } else {
            "docs/results"
        })
    });
    std::fs::create_dir_all(&dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
    let timings_path = dir.join("timings.json");
    let mut timings: serde_json::Map<String, serde_json::Value> =
        std::fs::read_to_string(&timings_path)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or_default();
    let mut failed = Vec::new();
    let mut summary = Vec::new();
    for e in &selected {
        eprintln!(
            "reproduce {}{}: {} (about {} here)",
            e.name,
            if quick { " --quick" } else { "" },
            e.about,
            duration(if quick { e.quick_s } else { e.full_s })
        );
        let sub = dir.join(e.name);
        std::fs::create_dir_all(&sub)
            .map_err(|err| format!("creating {}: {err}", sub.display()))?;
        let t0 = Instant::now();
        let mut measured = serde_json::Map::new();
        let outcome = (e.run)(&sub, quick).and_then(|o| {
            collect_timings(&o.results, "", &mut measured);
            let json = serde_json::to_string_pretty(&o.results).map_err(|err| err.to_string())?;
            write(&sub.join("results.json"), &format!("{json}\n"))?;
            let head = format!(
                "<!-- generated by `cargo xtask reproduce {}{}` -->\n",
                e.name,
                if quick { " --quick" } else { "" }
            );
            write(&sub.join("report.md"), &format!("{head}{}", o.report))
        });
        let secs = t0.elapsed().as_secs_f64();
        match outcome {
            Ok(()) => {
                // The machine's speed just after this experiment (its state changes within
                // a run: a slow spell can last minutes). Not counted in its wall time; a
                // failed calibration is recorded, and the other experiments still run.
                let after = speeds(calibrate(1), calibrate(2));
                timings.insert(
                    e.name.to_string(),
                    serde_json::json!({
                        "wall_s": (secs * 10.0).round() / 10.0,
                        "quick": quick,
                        "in_results_json": measured,
                        "calibration_after": after,
                    }),
                );
                summary.push(format!("  {:<11} ok      {secs:>7.1} s", e.name));
            }
            Err(err) => {
                eprintln!("reproduce {}: FAILED: {err}", e.name);
                summary.push(format!("  {:<11} FAILED  {secs:>7.1} s  {err}", e.name));
                failed.push(e.name);
            }
        }
    }
    // Each experiment's share of the run, and the machine's speed on a fixed workload.
    let total: f64 = timings
        .values()
        .filter_map(|e| e.get("wall_s").and_then(|w| w.as_f64()))
        .sum();
    for e in timings.values_mut() {
        if let Some(o) = e.as_object_mut()
            && let Some(w) = o.get("wall_s").and_then(|w| w.as_f64())
        {
            let share = if total > 0.0 { w / total } else { 0.0 };
            o.insert("share".into(), ((share * 1000.0).round() / 1000.0).into());
        }
    }
    timings.insert("calibration".into(), calibration());
    write(
        &timings_path,
        &format!(
            "{}\n",
            serde_json::to_string_pretty(&timings).map_err(|e| e.to_string())?
        ),
    )?;
    let report = assemble(&dir)?;
    let path = dir.join("REPORT.md");
    write(&path, &report)?;
    eprintln!("summary:");
    for line in &summary {
        eprintln!("{line}");
    }
    eprintln!(
        "wrote {} (figures and results.json per experiment beside it)",
        path.display()
    );
    if failed.is_empty() {
        Ok(())
    } else {
        Err(format!("failed experiments: {}", failed.join(", ")))
    }
}

/// The value at a `/`-separated path of a JSON document (`a/b`, `variants/0/c`; keys may
/// contain dots; a number indexes an array).
fn at<'a>(v: &'a serde_json::Value, path: &str) -> Option<&'a serde_json::Value> {
    path.split('/')
        .try_fold(v, |v, k| match (v, k.parse::<usize>()) {
            (serde_json::Value::Array(a), Ok(i)) => a.get(i),
            _ => v.get(k),
        })
}

/// How a number of ours stands against the paper's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Verdict {
    /// Within the row's stated tolerance of the paper's.
    Reproduced,
    /// Outside it.
    NotReproduced,
    /// Not like for like (other hardware, a calibrated quantity, a different agent).
    NotComparable,
}

impl Verdict {
    fn text(self) -> &'static str {
        match self {
            Verdict::Reproduced => "reproduced",
            Verdict::NotReproduced => "**not reproduced**",
            Verdict::NotComparable => "not comparable",
        }
    }
}

/// One row of the glance table.
struct Glance {
    exp: &'static str,
    /// The paper's section and figure.
    source: &'static str,
    what: String,
    paper: &'static str,
    ours: String,
    verdict: Verdict,
    /// The tolerance, or why it is not comparable.
    note: String,
}

/// `NAME/results.json` in `dir`, parsed (`None` when absent or unreadable).
fn read_results(dir: &Path, name: &str) -> Option<serde_json::Value> {
    let text = std::fs::read_to_string(dir.join(name).join("results.json")).ok()?;
    serde_json::from_str(&text).ok()
}

/// The glance table's rows, read from the results.json files present in `dir`.
fn glance_rows(dir: &Path) -> Vec<Glance> {
    let read = |name: &str| read_results(dir, name);
    let f = |v: &serde_json::Value, path: &str| at(v, path).and_then(|x| x.as_f64());
    // Reproduced when the value is present and passes the row's test.
    let verdict = |x: Option<f64>, pass: &dyn Fn(f64) -> bool| match x {
        Some(x) if pass(x) => Verdict::Reproduced,
        _ => Verdict::NotReproduced,
    };
    let within2 =
        |x: Option<f64>, paper: f64| verdict(x, &|x| x >= paper / 2.0 && x <= paper * 2.0);
    let show = |x: Option<f64>, digits: usize, unit: &str| {
        x.map_or("—".to_string(), |x| format!("{x:.digits$}{unit}"))
    };
    let mut rows = Vec::new();
    if let Some(v) = read("concepts") {
        for (key, paper, pn, fig) in [
            ("world_a", "4", 4.0, "Concepts, Fig. 3"),
            ("world_b", "7", 7.0, "Concepts, Fig. 4"),
        ] {
            let x = f(&v, &format!("{key}/concepts"));
            rows.push(Glance {
                exp: "concepts",
                source: fig,
                what: format!("concepts, world ({})", &key[6..]),
                paper,
                ours: show(x, 0, ""),
                verdict: within2(x, pn),
                note: "components alive after one lap; within a factor 2".into(),
            });
        }
    }
    if let Some(v) = read("pendulum") {
        // The paper's agent is variants[0]; the headline agent is ours.
        let paper_agent = at(&v, "variants/0");
        let units = paper_agent
            .and_then(|a| a.get("units_mean"))
            .and_then(|x| x.as_f64());
        rows.push(Glance {
            exp: "pendulum",
            source: "RL, pendulum, text",
            what: "units added (mean per run), the paper's agent (eq. 5)".into(),
            paper: "109.41",
            ours: show(units, 1, ""),
            verdict: within2(units, 109.41),
            note: format!(
                "within a factor 2; {} seeds",
                paper_agent
                    .and_then(|a| a.get("seeds"))
                    .and_then(|x| x.as_u64())
                    .unwrap_or(0)
            ),
        });
        let last = paper_agent
            .and_then(|a| a.get("t_up_last10"))
            .and_then(|x| x.as_f64());
        rows.push(Glance {
            exp: "pendulum",
            source: "RL, pendulum, Fig. 6a",
            what: format!(
                "the paper's agent swings up and holds: t_up, last 10 of {} episodes",
                f(&v, "episodes").unwrap_or(0.0)
            ),
            paper: "rises to ≈ 10 s and more",
            ours: show(last, 2, " s"),
            verdict: verdict(last, &|x| x >= 5.0),
            note: "reproduced if ≥ 5 s (half the paper's level)".into(),
        });
        let ahead = at(&v, "first20/igmn_ahead_intervals_apart").and_then(|x| x.as_bool());
        let (im, dm) = (f(&v, "first20/igmn_mean"), f(&v, "first20/doya_mean"));
        let variant = at(&v, "igmn/variant")
            .and_then(|x| x.as_str())
            .unwrap_or("ours")
            .to_string();
        rows.push(Glance {
            exp: "pendulum",
            source: "RL, pendulum, Fig. 6",
            what: "IGMN ahead of Doya's actor-critic over the first 20 episodes".into(),
            paper: "yes",
            ours: format!(
                "{} (t_up {} vs {})",
                match ahead {
                    Some(true) => "yes",
                    Some(false) => "no",
                    None => "—",
                },
                show(im, 2, " s"),
                show(dm, 2, " s")
            ),
            verdict: Verdict::NotComparable,
            note: format!(
                "with our agent ({variant}), not the paper's eq. 5 agent, which does not learn; \
                 95 % intervals apart"
            ),
        });
    }
    if let Some(v) = read("soccer") {
        let k = f(&v, "last100/episodes").unwrap_or(100.0);
        let d = f(&v, "last100/final_distance_m");
        rows.push(Glance {
            exp: "soccer",
            source: "RL, soccer, Fig. 7a",
            what: format!("ball–goal distance, last {k:.0} episodes"),
            paper: "≈ 0.6 m (after episode 750)",
            ours: show(d, 2, " m"),
            verdict: within2(d, 0.6),
            note: "within a factor 2".into(),
        });
        let t = f(&v, "last100/time_to_goal_s");
        rows.push(Glance {
            exp: "soccer",
            source: "RL, soccer, Fig. 7b",
            what: format!("time to goal, last {k:.0} episodes"),
            paper: "≈ 65 s (after episode 600)",
            ours: show(t, 1, " s"),
            verdict: within2(t, 65.0),
            note: "within a factor 2; t_max = 300 s on failure".into(),
        });
        let g = f(&v, "last100/goal_fraction");
        rows.push(Glance {
            exp: "soccer",
            source: "RL, soccer, text",
            what: format!("goals, last {k:.0} episodes (fraction)"),
            paper: "\"great part of the episodes\"",
            ours: show(g, 3, ""),
            verdict: verdict(g, &|x| x >= 0.5),
            note: "reproduced if ≥ 0.5".into(),
        });
        for (key, what, paper) in [
            (
                "landmarks/distance_below_half_of_first50_episode",
                "distance strongly reduced from episode",
                "100",
            ),
            (
                "landmarks/time_below_200s_episode",
                "time below 200 s from episode",
                "80–200",
            ),
        ] {
            let e = f(&v, key);
            rows.push(Glance {
                exp: "soccer",
                source: "RL, soccer, Fig. 7",
                what: what.into(),
                paper,
                ours: show(e, 0, ""),
                verdict: verdict(e, &|x| x <= 400.0),
                note: "reproduced if by episode 400; — : never".into(),
            });
        }
        let units = at(&v, "variants/0/units_mean").and_then(|x| x.as_f64());
        rows.push(Glance {
            exp: "soccer",
            source: "RL, soccer, text",
            what: "units added (mean per run), the paper's agent (eq. 5)".into(),
            paper: "138.32 (1000 episodes)",
            ours: format!(
                "{} in {} episodes",
                show(units, 1, ""),
                show(
                    at(&v, "variants/0/episodes").and_then(|x| x.as_f64()),
                    0,
                    ""
                )
            ),
            verdict: within2(units, 138.32),
            note: "within a factor 2 (already past it in fewer episodes)".into(),
        });
        rows.push(Glance {
            exp: "soccer",
            source: "RL, soccer, Fig. 7b",
            what: "minimum episode time".into(),
            paper: "60 s",
            ours: show(f(&v, "minimum_episode_time_s"), 1, " s"),
            verdict: Verdict::NotComparable,
            note: "we set the wheel-speed limit so that a scripted player on the true state \
                   needs about 60 s: a calibration, not a result"
                .into(),
        });
        rows.push(Glance {
            exp: "soccer",
            source: "RL, soccer, text",
            what: "wall time per 1000-episode run".into(),
            paper: "≈ 9,000 s",
            ours: show(f(&v, "wall_s_per_run"), 0, " s"),
            verdict: Verdict::NotComparable,
            note: "other hardware; the paper's ODE physics against our kinematic 2-D field".into(),
        });
    }
    if let Some(v) = read("mapping") {
        for (key, what, paper, pn, fig) in [
            (
                "sim_laser/components",
                "components, simulated laser, ε_max 0.1",
                "9",
                9.0,
                "Mapping, Fig. 11",
            ),
            (
                "sim_laser_fine/components",
                "components, simulated laser, ε_max 0.01",
                "76",
                76.0,
                "Mapping, Fig. 13",
            ),
        ] {
            let x = f(&v, key);
            rows.push(Glance {
                exp: "mapping",
                source: fig,
                what: what.into(),
                paper,
                ours: show(x, 0, ""),
                verdict: within2(x, pn),
                note: "within a factor 2; our simulated corridors, not the paper's building".into(),
            });
        }
        let intel = at(&v, "logs").and_then(|l| l.as_array()).and_then(|l| {
            l.iter()
                .find(|x| x.get("name").and_then(|n| n.as_str()) == Some("intel"))
        });
        if let Some(ms) = intel
            .and_then(|l| l.get("step_ms_over_500_components"))
            .and_then(|x| x.as_f64())
        {
            rows.push(Glance {
                exp: "mapping",
                source: "Mapping, text",
                what: "a mapping step with > 500 components (median)".into(),
                paper: "< 30 ms",
                ours: format!("{ms:.1} ms"),
                verdict: Verdict::NotComparable,
                note: "other hardware; Intel log, local learning of 10 scans + merge".into(),
            });
        }
    }
    rows
}

/// The five-line outcome and the glance table (empty when no results are present).
fn glance(dir: &Path) -> String {
    let rows = glance_rows(dir);
    if rows.is_empty() {
        return String::new();
    }
    let list = |v: Verdict| -> Vec<String> {
        rows.iter()
            .filter(|r| r.verdict == v)
            .map(|r| format!("{} ({})", r.what, r.exp))
            .collect()
    };
    let (yes, no, nc) = (
        list(Verdict::Reproduced),
        list(Verdict::NotReproduced),
        list(Verdict::NotComparable),
    );
    let mut out = String::from("## Outcome\n\n");
    out.push_str(&format!(
        "- **Reproduced** ({} of {} comparable numbers): {}.\n",
        yes.len(),
        yes.len() + no.len(),
        if yes.is_empty() {
            "none".to_string()
        } else {
            yes.join("; ")
        }
    ));
    out.push_str(&format!(
        "- **Not reproduced** ({}): {}.\n",
        no.len(),
        if no.is_empty() {
            "none".to_string()
        } else {
            no.join("; ")
        }
    ));
    out.push_str(&format!(
        "- **Not comparable** ({}): {} — why in the table.\n",
        nc.len(),
        if nc.is_empty() {
            "none".to_string()
        } else {
            nc.join("; ")
        }
    ));
    out.push_str(&beyond(dir));
    out.push_str(&run_line(dir));
    out.push_str(
        "\n## The paper's numbers at a glance\n\nRead from the `results.json` files below; each \
         section explains its differences. A verdict compares like with like within the stated \
         tolerance; rows that are not like for like say why.\n\n\
         | experiment | paper's section, figure | number | paper | ours | verdict | tolerance or why |\n\
         |---|---|---|---:|---:|---|---|\n",
    );
    for r in &rows {
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} |\n",
            r.exp,
            r.source,
            r.what,
            r.paper,
            r.ours,
            r.verdict.text(),
            r.note
        ));
    }
    out.push('\n');
    out
}

/// The outcome's line on what we do beyond the paper, from the results present.
fn beyond(dir: &Path) -> String {
    let read = |name: &str| read_results(dir, name);
    let mut parts = Vec::new();
    if let Some(v) = read("pendulum")
        && let (Some(i), Some(d)) = (
            at(&v, "igmn/t_up_last10").and_then(|x| x.as_f64()),
            at(&v, "doya/t_up_last10").and_then(|x| x.as_f64()),
        )
    {
        parts.push(format!(
            "our IGMN agent learns the swing-up (t_up {i:.1} s over the last 10 of {} \
             episodes; Doya's actor-critic {d:.1} s)",
            at(&v, "episodes").and_then(|x| x.as_u64()).unwrap_or(0)
        ));
    }
    if let Some(v) = read("mapping")
        && let Some(logs) = at(&v, "logs").and_then(|l| l.as_array())
    {
        let real: Vec<&serde_json::Value> = logs
            .iter()
            .filter(|l| {
                !l.get("name")
                    .and_then(|n| n.as_str())
                    .unwrap_or("")
                    .contains("good")
            })
            .collect();
        let better = real
            .iter()
            .filter(|l| {
                match (
                    at(l, "ate_m/corrected").and_then(|x| x.as_f64()),
                    at(l, "ate_m/odometry").and_then(|x| x.as_f64()),
                ) {
                    (Some(c), Some(o)) => c < o,
                    _ => false,
                }
            })
            .count();
        let worst = real
            .iter()
            .filter_map(|l| at(l, "ate_m/corrected").and_then(|x| x.as_f64()))
            .fold(f64::NAN, f64::max);
        parts.push(format!(
            "`igmn map` localises {} real CARMEN logs with loop closure (first-pose ATE below \
             odometry's on {better}; worst {worst:.2} m)",
            real.len()
        ));
    }
    if parts.is_empty() {
        String::new()
    } else {
        format!("- **Beyond the paper**: {}.\n", parts.join("; "))
    }
}

/// A fixed workload, timed after each experiment and at the end of the run: this machine's
/// speed varies by up to 1.7× from one day to the next on unchanged code, so two runs' wall
/// times compare only relative to it. Learning the same 20,000 vectors (D = 11, 200 clusters,
/// a deterministic stream) into a new network, µs per vector, the best of 5 — on one thread,
/// and on both threads at once (each its own copy; the slower thread's time), since the
/// experiments run on two threads and a slow second core shows only there.
fn calibration() -> serde_json::Value {
    let one = calibrate(1);
    let units = one.as_ref().map_or(0, |&(_, units)| units);
    let mut c = speeds(one, calibrate(2));
    c["what"] = format!(
        "learning 20000 fixed vectors of D = 11 (200 clusters) into a new network (δ 0.03, χ² β 0.1; \
         {units} components at the end), best of 5: on one thread, and on two threads at once \
         (one copy each, the slower's time)"
    )
    .into();
    c
}

/// One calibration record, the same shape after each experiment and at the run's end:
/// `us_per_vector` and `two_threads_us_per_vector` (µs, or null when that timing failed), and
/// `error` (what failed) only when one did.
fn speeds(
    one: Result<(f64, usize), String>,
    two: Result<(f64, usize), String>,
) -> serde_json::Value {
    let mut errors = Vec::new();
    let mut us = |r: Result<(f64, usize), String>| match r {
        Ok((us, _)) => serde_json::json!(us),
        Err(err) => {
            errors.push(err);
            serde_json::Value::Null
        }
    };
    let mut c = serde_json::json!({
        "us_per_vector": us(one),
        "two_threads_us_per_vector": us(two),
    });
    if !errors.is_empty() {
        c["error"] = format!("calibration failed: {}", errors.join("; ")).into();
    }
    c
}

/// The calibration workload on `threads` threads at once: (µs per vector of the slowest
/// thread, best of 5; components at the end).
fn calibrate(threads: usize) -> Result<(f64, usize), String> {
    use igmn_core::{Igmn, IgmnConfig, Novelty, Parallelism, Region};
    const N: usize = 20_000;
    let one = || -> Result<(f64, usize), String> {
        let cfg = IgmnConfig::classic(vec![Region::uniform("x", 11, 0.0, 1.0)])
            .delta(0.03)
            .novelty(Novelty::ChiSquare { beta: 0.1 })
            .parallelism(Parallelism::Sequential);
        let mut net = Igmn::new(cfg).map_err(|e| e.to_string())?;
        let t0 = Instant::now();
        // 200 fixed centres, each vector one of them plus a spread of 0.03 (xorshift draws).
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut draw = move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let centres: Vec<f64> = (0..200 * 11).map(|_| 0.1 + 0.8 * draw()).collect();
        for _ in 0..N {
            let c = (draw() * 200.0) as usize;
            let z: Vec<f64> = (0..11)
                .map(|k| centres[c * 11 + k] + 0.03 * (draw() - 0.5))
                .collect();
            net.learn(&z).map_err(|e| e.to_string())?;
        }
        Ok((t0.elapsed().as_secs_f64() * 1e6 / N as f64, net.len()))
    };
    let mut best = f64::INFINITY;
    let mut units = 0;
    for _ in 0..5 {
        let runs: Vec<Result<(f64, usize), String>> = std::thread::scope(|sc| {
            let handles: Vec<_> = (0..threads).map(|_| sc.spawn(one)).collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join()
                        .unwrap_or_else(|_| Err("a calibration thread panicked".into()))
                })
                .collect()
        });
        let mut slowest = 0.0f64;
        for r in runs {
            let (t, u) = r?;
            slowest = slowest.max(t);
            units = u;
        }
        best = best.min(slowest);
    }
    Ok(((best * 100.0).round() / 100.0, units))
}

/// The outcome's line on the run itself: full or quick, and its wall time.
fn run_line(dir: &Path) -> String {
    let Some(t) = std::fs::read_to_string(dir.join("timings.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
    else {
        return String::new();
    };
    let Some(m) = t.as_object() else {
        return String::new();
    };
    let quick = m
        .values()
        .any(|e| e.get("quick").and_then(|q| q.as_bool()) == Some(true));
    let total: f64 = m
        .values()
        .filter_map(|e| e.get("wall_s").and_then(|w| w.as_f64()))
        .sum();
    let two = t
        .pointer("/calibration/two_threads_us_per_vector")
        .and_then(|c| c.as_f64())
        .map(|c| format!(", {c:.2} on both threads at once"))
        .unwrap_or_default();
    let calibration = t
        .pointer("/calibration/us_per_vector")
        .and_then(|c| c.as_f64())
        .map(|c| {
            format!(
                "; the machine's speed at its end: {c:.2} µs per vector on the fixed calibration \
                 workload on one thread{two} (`timings.json`, which also times it after each \
                 experiment; wall times of two runs compare only relative to it)"
            )
        })
        .unwrap_or_default();
    format!(
        "- **This run**: {} of `cargo xtask reproduce`, {:.0} min of experiments on this \
         2-core machine (each one's share in `timings.json`){calibration}.\n",
        if quick {
            "a `--quick` run (fewer seeds, episodes and laps: not the reproduction's numbers)"
        } else {
            "one full run"
        },
        total / 60.0
    )
}

/// `true` for a results.json key that holds a wall time (these alone differ between two runs).
fn is_timing(key: &str) -> bool {
    key.starts_with("wall_s") || key.starts_with("us_per_") || key.ends_with("_ms")
}

/// Copies every wall-time value of `v` into `out`, keyed by its JSON path (`a.b[2].c`).
fn collect_timings(
    v: &serde_json::Value,
    path: &str,
    out: &mut serde_json::Map<String, serde_json::Value>,
) {
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                if is_timing(k) {
                    out.insert(p, x.clone());
                } else {
                    collect_timings(x, &p, out);
                }
            }
        }
        serde_json::Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                collect_timings(x, &format!("{path}[{i}]"), out);
            }
        }
        _ => {}
    }
}

/// REPORT.md from the per-experiment `report.md` files found in `dir`, in registry order.
fn assemble(dir: &Path) -> Result<String, String> {
    let mut report = String::from(
        "# igmn-rs — reproduction report\n\n\
         Every number and figure below comes from a run of `cargo xtask reproduce` on this \
         project's 2-core machine; each section names the command that produced it. The numbers \
         are in `NAME/results.json`, the wall times in `timings.json`. Where we differ from the \
         paper, the section says so and why.\n\n",
    );
    report.push_str(&glance(dir));
    for e in EXPERIMENTS {
        let Ok(section) = std::fs::read_to_string(dir.join(e.name).join("report.md")) else {
            continue;
        };
        let quick = section.starts_with(&format!(
            "<!-- generated by `cargo xtask reproduce {} --quick` -->",
            e.name
        ));
        let banner = if quick {
            "**A `--quick` run**: fewer seeds, episodes and laps than the full run; its numbers \
             are not the reproduction's.\n\n"
        } else {
            ""
        };
        let _ = writeln!(
            report,
            "## {}\n\n{banner}{}\n",
            e.name,
            relink(&section, e.name)
        );
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::{Verdict, at, collect_timings, glance, glance_rows, relink, speeds};

    #[test]
    fn verdicts_follow_the_tolerance_and_paths_index_arrays() {
        let dir = std::env::temp_dir().join(format!("igmn-glance-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("concepts")).unwrap();
        std::fs::write(
            dir.join("concepts/results.json"),
            r#"{"world_a": {"concepts": 7}, "world_b": {"concepts": 40}}"#,
        )
        .unwrap();
        std::fs::write(
            dir.join("timings.json"),
            r#"{"concepts": {"wall_s": 120.0, "quick": true}}"#,
        )
        .unwrap();
        let rows = glance_rows(&dir);
        let v: Vec<Verdict> = rows.iter().map(|r| r.verdict).collect();
        // 7 is within a factor 2 of 4; 40 is not within a factor 2 of 7.
        assert_eq!(v, [Verdict::Reproduced, Verdict::NotReproduced]);
        let text = glance(&dir);
        assert!(text.contains("**Reproduced** (1 of 2"), "{text}");
        assert!(text.contains("a `--quick` run"), "{text}");
        std::fs::remove_dir_all(&dir).unwrap();
        let j = serde_json::json!({ "variants": [{ "units_mean": 3.5 }] });
        assert_eq!(
            at(&j, "variants/0/units_mean").and_then(|x| x.as_f64()),
            Some(3.5)
        );
        assert!(at(&j, "variants/1/units_mean").is_none());
    }

    #[test]
    fn timings_are_collected_by_key_name_at_any_depth() {
        let v = serde_json::json!({
            "seeds": 3,
            "wall_s_total": 1.5,
            "runs": [{ "us_per_decision": 9.0, "units": 4 }],
            "mapping": { "match_merge_ms": [1.0, 2.0], "ate": 0.1 },
        });
        let mut out = serde_json::Map::new();
        collect_timings(&v, "", &mut out);
        let keys: Vec<&str> = out.keys().map(|k| k.as_str()).collect();
        assert_eq!(
            keys,
            [
                "mapping.match_merge_ms",
                "runs[0].us_per_decision",
                "wall_s_total"
            ]
        );
    }

    #[test]
    fn relink_moves_bare_figures_into_the_experiment_folder_only() {
        let s = "![a](fig.png) see [docs](../docs/rl.md) and ![b](x/y.png)";
        assert_eq!(
            relink(s, "soccer"),
            "![a](soccer/fig.png) see [docs](../docs/rl.md) and ![b](x/y.png)"
        );
    }

    #[test]
    fn a_calibration_record_has_one_shape_whether_or_not_a_timing_failed() {
        let ok = speeds(Ok((5.5, 200)), Ok((6.5, 200)));
        assert_eq!(
            ok,
            serde_json::json!({ "us_per_vector": 5.5, "two_threads_us_per_vector": 6.5 })
        );
        let failed = speeds(Ok((5.5, 200)), Err("a thread panicked".into()));
        assert_eq!(failed["us_per_vector"], 5.5);
        assert!(failed["two_threads_us_per_vector"].is_null());
        assert_eq!(failed["error"], "calibration failed: a thread panicked");
    }
}
