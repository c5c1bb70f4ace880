//! The paper's concept-formation runs (feature `experiments`): the Pioneer's wall follower
//! laps world (a), six corridors, and world (b), two rooms and a corridor, in igmn-sim; the flow
//! is the 8 sonar ranges (0.1–5 m) and the 2 wheel speeds (±0.5 m/s) of each 0.1 s step,
//! learned by IGMN with the paper's settings, and by ARAVQ and k-means for comparison.
//!
//! Choices the paper leaves open: a step every 0.1 s; sonar range 0.1–5 m; wheel speeds in m/s
//! with the domain ±0.5 m/s; the right wall is followed (counter-clockwise laps); the concept
//! of a step is read from that step's learning posterior (after scoring, a concept created for
//! the step included); counts are the components alive at the end, created counts are given too.

use igmn_sim::{LapSettings, SonarArray, World, record_lap};
use std::time::Instant;

use crate::{Aravq, AravqConfig, ConceptConfig, ConceptFormer, kmeans};
use igmn_core::{PosteriorForm, Region, Removal};

/// One world's run.
#[derive(Debug, Clone)]
pub struct WorldRun {
    /// World name.
    pub world: String,
    /// True (x, y) at each step.
    pub positions: Vec<(f64, f64)>,
    /// IGMN concept id per step.
    pub igmn: Vec<u64>,
    /// ARAVQ winner per step (`usize::MAX` before the first model vector).
    pub aravq: Vec<usize>,
    /// k-means label per step (k = IGMN's count).
    pub kmeans: Vec<usize>,
    /// IGMN concepts alive at the end, described.
    pub concepts: Vec<crate::Concept>,
    /// IGMN components created.
    pub created: u64,
    /// ARAVQ model vectors.
    pub aravq_models: usize,
    /// Seconds of IGMN learning for the whole flow.
    pub igmn_seconds: f64,
}

/// Settings of the runs (the paper's as defaults).
#[derive(Debug, Clone, Copy)]
pub struct Settings {
    /// δ.
    pub delta: f64,
    /// ε_max.
    pub eps_max: f64,
    /// Sensor-noise seeds for the count statistics.
    pub seeds: u64,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            delta: 0.01,
            eps_max: 0.1,
            seeds: 10,
        }
    }
}

/// The regions of the flow.
pub fn regions() -> Vec<Region> {
    vec![
        Region::uniform("sonar", 8, 0.1, 5.0),
        Region::uniform("wheels", 2, -0.5, 0.5),
    ]
}

/// One step of a flow: the vector z and the true position (x, y).
pub type FlowStep = (Vec<f64>, (f64, f64));

/// The flow of one wall-follower lap: (z, position) per step.
pub fn flow(world: &World, sensor_seed: u64) -> Result<Vec<FlowStep>, String> {
    flow_with(world, sensor_seed, SonarArray::pioneer())
}

/// [`flow`] with another sonar model (e.g. no missed echoes, specular walls).
pub fn flow_with(
    world: &World,
    sensor_seed: u64,
    sonar: SonarArray,
) -> Result<Vec<FlowStep>, String> {
    let mut s = LapSettings::wall_follower();
    s.sensor_seed = sensor_seed;
    s.sonar = sonar;
    let lap = record_lap(world, &s).map_err(|e| e.to_string())?;
    if !lap.complete {
        return Err(format!(
            "{}: the wall follower did not complete the lap",
            world.name
        ));
    }
    Ok(lap
        .trace
        .rows
        .iter()
        .map(|r| {
            let mut z = r.sonar.clone();
            z.push(r.wheels.0);
            z.push(r.wheels.1);
            (z, (r.pose.x, r.pose.y))
        })
        .collect())
}

fn config(s: &Settings) -> ConceptConfig {
    ConceptConfig::new(regions())
        .delta(s.delta)
        .eps_max(s.eps_max)
}

/// Learns one flow with IGMN, ARAVQ and k-means.
pub fn run_world(world: &World, s: &Settings, seed: u64) -> Result<WorldRun, String> {
    let f = flow(world, seed)?;
    let mut former = ConceptFormer::new(config(s)).map_err(|e| e.to_string())?;
    let t = Instant::now();
    let mut igmn = Vec::with_capacity(f.len());
    for (z, p) in &f {
        igmn.push(
            former
                .observe(z, Some(*p))
                .map_err(|e| e.to_string())?
                .concept,
        );
    }
    let igmn_seconds = t.elapsed().as_secs_f64();
    let ranges: Vec<(f64, f64)> = regions()
        .iter()
        .flat_map(|r| {
            r.min
                .iter()
                .copied()
                .zip(r.max.iter().copied())
                .collect::<Vec<_>>()
        })
        .collect();
    let mut q = Aravq::new(AravqConfig::new(&ranges));
    let aravq = f
        .iter()
        .map(|(z, _)| q.observe(z).winner.unwrap_or(usize::MAX))
        .collect();
    let rows: Vec<Vec<f64>> = f.iter().map(|(z, _)| z.clone()).collect();
    let k = former.concepts().len().max(1);
    let km = kmeans(&rows, k, 5, 100, seed);
    Ok(WorldRun {
        world: world.name.clone(),
        positions: f.iter().map(|(_, p)| *p).collect(),
        igmn,
        aravq,
        kmeans: km.labels,
        concepts: former.concepts(),
        created: former.network().stats().created,
        aravq_models: q.models.len(),
        igmn_seconds,
    })
}

/// Concepts alive after one lap under other settings (a variant of the headline run).
pub fn count(world: &World, cfg: ConceptConfig, seed: u64) -> Result<(usize, u64), String> {
    let mut f = ConceptFormer::new(cfg).map_err(|e| e.to_string())?;
    for (z, p) in flow(world, seed)? {
        f.observe(&z, Some(p)).map_err(|e| e.to_string())?;
    }
    Ok((f.concepts().len(), f.network().stats().created))
}

/// [`count`] on a flow of another sonar model.
pub fn count_with(
    world: &World,
    cfg: ConceptConfig,
    seed: u64,
    sonar: SonarArray,
) -> Result<(usize, u64), String> {
    let mut f = ConceptFormer::new(cfg).map_err(|e| e.to_string())?;
    for (z, p) in flow_with(world, seed, sonar)? {
        f.observe(&z, Some(p)).map_err(|e| e.to_string())?;
    }
    Ok((f.concepts().len(), f.network().stats().created))
}

/// The sonar variants of the report: (name, sonar model).
pub fn sonar_variants() -> Vec<(&'static str, SonarArray)> {
    let mut no_miss = SonarArray::pioneer();
    no_miss.miss_prob = 0.0;
    vec![
        ("sonar without missed echoes", no_miss),
        (
            "specular walls (30°)",
            SonarArray::pioneer().with_specular(30f64.to_radians()),
        ),
    ]
}

/// Concepts created by a second lap of `world` (another sensor seed), continuing the first.
pub fn second_lap_created(world: &World, s: &Settings) -> Result<u64, String> {
    let mut f = ConceptFormer::new(config(s)).map_err(|e| e.to_string())?;
    for (z, p) in flow(world, 1)? {
        f.observe(&z, Some(p)).map_err(|e| e.to_string())?;
    }
    let before = f.network().stats().created;
    for (z, p) in flow(world, 2)? {
        f.observe(&z, Some(p)).map_err(|e| e.to_string())?;
    }
    Ok(f.network().stats().created - before)
}

/// The paper's reuse claim: one model learns world (a), then continues into world (b); the
/// fraction of (b)'s steps whose concept was learned in (a).
pub fn reuse(a: &World, b: &World, s: &Settings) -> Result<f64, String> {
    let mut f = ConceptFormer::new(config(s)).map_err(|e| e.to_string())?;
    for (z, p) in flow(a, 1)? {
        f.observe(&z, Some(p)).map_err(|e| e.to_string())?;
    }
    let from_a: Vec<u64> = f.concepts().iter().map(|c| c.id).collect();
    let fb = flow(b, 1)?;
    let mut hits = 0usize;
    for (z, p) in &fb {
        let c = f.observe(z, Some(*p)).map_err(|e| e.to_string())?.concept;
        hits += from_a.contains(&c) as usize;
    }
    Ok(hits as f64 / fb.len().max(1) as f64)
}

/// The variants the report lists beside the headline: (name, config).
pub fn variants(s: &Settings) -> Vec<(&'static str, ConceptConfig)> {
    vec![
        ("paper settings (no removal, joint posterior)", config(s)),
        (
            "with removal (rate ρ = 0.01)",
            config(s).removal(Removal::Rate { rho: 0.01 }),
        ),
        (
            "with removal (absolute, public code)",
            config(s).removal(Removal::Absolute),
        ),
        (
            "product-of-regions posterior (eq. 3)",
            config(s).posterior(PosteriorForm::RegionProduct),
        ),
    ]
}
