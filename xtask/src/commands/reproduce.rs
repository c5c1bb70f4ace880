//! `cargo xtask reproduce [NAME…] [--quick]`: runs experiments (xtask is built in release by the
//! alias) and writes their figures and `REPORT.md` to `out/reproduce/`.
//!
//! Each experiment module offers settings → run → results, and separate figure and report code;
//! this file only registers them and assembles the report.

use std::fmt::Write as _;
use std::path::Path;

use super::root;
use crate::experiments;

/// A registered experiment: name, description, and the function that runs it, draws its figures
/// into the given folder and returns its report section.
struct Experiment {
    name: &'static str,
    about: &'static str,
    run: fn(&Path, bool) -> Result<String, String>,
}

fn core_sine(dir: &Path, _quick: bool) -> Result<String, String> {
    let s = experiments::core_sine::Settings::default();
    let runs = experiments::core_sine::run(&s)?;
    let file = "core-sine.png";
    experiments::core_sine::figure(&runs, &dir.join(file))?;
    Ok(experiments::core_sine::report(&runs, file))
}

fn sim_worlds(dir: &Path, _quick: bool) -> Result<String, String> {
    let laps = experiments::sim_worlds::run()?;
    let file = "sim-worlds.png";
    experiments::sim_worlds::figure(&laps, &dir.join(file))?;
    Ok(experiments::sim_worlds::report(&laps, file))
}

fn concepts(dir: &Path, quick: bool) -> Result<String, String> {
    let r = experiments::concepts::run(quick)?;
    let file = "concepts.png";
    experiments::concepts::figure(&r, &dir.join(file))?;
    let sub = dir.join("concepts");
    std::fs::create_dir_all(&sub).map_err(|e| e.to_string())?;
    let json = serde_json::to_string_pretty(&experiments::concepts::results_json(&r))
        .map_err(|e| e.to_string())?;
    std::fs::write(sub.join("results.json"), json).map_err(|e| e.to_string())?;
    Ok(experiments::concepts::report(&r, file))
}

fn pendulum(dir: &Path, quick: bool) -> Result<String, String> {
    let r = experiments::pendulum::run(quick)?;
    let file = "pendulum.png";
    experiments::pendulum::figure(&r, &dir.join(file))?;
    let sub = dir.join("pendulum");
    std::fs::create_dir_all(&sub).map_err(|e| e.to_string())?;
    let json = serde_json::to_string_pretty(&experiments::pendulum::results_json(&r))
        .map_err(|e| e.to_string())?;
    std::fs::write(sub.join("results.json"), json).map_err(|e| e.to_string())?;
    Ok(experiments::pendulum::report(&r, file))
}

fn mapping(dir: &Path, quick: bool) -> Result<String, String> {
    let r = experiments::mapping::run(&root(), quick)?;
    let (sim, intel) = ("mapping-sim.png", "mapping-intel.png");
    experiments::mapping::figure_sim(&r, &dir.join(sim))?;
    experiments::mapping::figure_intel(&r, &dir.join(intel))?;
    let sub = dir.join("mapping");
    std::fs::create_dir_all(&sub).map_err(|e| e.to_string())?;
    let json = serde_json::to_string_pretty(&experiments::mapping::results_json(&r))
        .map_err(|e| e.to_string())?;
    std::fs::write(sub.join("results.json"), json).map_err(|e| e.to_string())?;
    Ok(experiments::mapping::report(&r, sim, intel))
}

fn soccer(dir: &Path, quick: bool) -> Result<String, String> {
    let r = experiments::soccer::run(quick)?;
    let (f7, f8) = ("soccer-fig7.png", "soccer-fig8.png");
    experiments::soccer::figure7(&r, &dir.join(f7))?;
    experiments::soccer::figure8(&r, &dir.join(f8))?;
    let sub = dir.join("soccer");
    std::fs::create_dir_all(&sub).map_err(|e| e.to_string())?;
    let json = serde_json::to_string_pretty(&experiments::soccer::results_json(&r))
        .map_err(|e| e.to_string())?;
    std::fs::write(sub.join("results.json"), json).map_err(|e| e.to_string())?;
    Ok(experiments::soccer::report(&r, f7, f8))
}

const EXPERIMENTS: &[Experiment] = &[
    Experiment {
        name: "core-sine",
        about: "igmn-core: learn y = sin x in one pass of 2,000 samples, recall y from x",
        run: core_sine,
    },
    Experiment {
        name: "concepts",
        about: "concept formation in worlds (a) and (b): IGMN, ARAVQ, k-means (paper Figs. 3-4)",
        run: concepts,
    },
    Experiment {
        name: "mapping",
        about: "feature-based mapping: simulated laser and sonar loops, the Intel lab log (paper Figs. 11-16)",
        run: mapping,
    },
    Experiment {
        name: "pendulum",
        about: "pendulum swing-up: IGMN agent vs Doya's actor-critic, t_up per episode (paper Fig. 6)",
        run: pendulum,
    },
    Experiment {
        name: "soccer",
        about: "robot soccer: lead the ball into the goal from 8 sonars, 30 seeds x 1000 episodes (paper Figs. 7-8)",
        run: soccer,
    },
    Experiment {
        name: "sim-worlds",
        about: "igmn-sim: the four worlds, with one lap of the robot in each",
        run: sim_worlds,
    },
];

/// Runs the named experiments (all when `names` is empty; `list` lists them).
pub fn run(names: &[String], quick: bool) -> Result<(), String> {
    if names.iter().any(|n| n == "list") {
        println!("known experiments:");
        for e in EXPERIMENTS {
            println!("  {:<12} {}", e.name, e.about);
        }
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
                    format!("unknown experiment `{n}` (known: {})", known.join(", "))
                })
            })
            .collect::<Result<_, _>>()?
    };
    let dir = root().join("out/reproduce");
    std::fs::create_dir_all(&dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
    let mut report = String::from("# igmn-rs — reproduction report\n\n");
    let _ = writeln!(
        report,
        "Generated by `cargo xtask reproduce{}`; every number and figure comes from this run.\n",
        if quick { " --quick" } else { "" }
    );
    for e in selected {
        eprintln!("reproduce {}: {}", e.name, e.about);
        let section = (e.run)(&dir, quick).map_err(|err| format!("{}: {err}", e.name))?;
        let _ = writeln!(report, "## {}\n\n{}\n", e.name, section);
        println!("## {}\n\n{section}", e.name);
    }
    let path = dir.join("REPORT.md");
    std::fs::write(&path, report).map_err(|e| format!("writing {}: {e}", path.display()))?;
    eprintln!("wrote {}", path.display());
    Ok(())
}
