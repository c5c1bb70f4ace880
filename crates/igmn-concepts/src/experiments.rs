//! The paper's concept-formation runs (feature `experiments`): the Pioneer's wall follower
//! laps world (a), six corridors, and world (b), two rooms and a corridor, in igmn-sim; the flow
//! is the 8 sonar ranges (0.1–5 m) and the 2 wheel speeds (±0.5 m/s) of each 0.1 s step,
//! learned by IGMN with the paper's settings, and by ARAVQ and k-means for comparison.
//!
//! Choices the paper leaves open: a step every 0.1 s; sonar range 0.1–5 m; wheel speeds in m/s
//! with the domain ±0.5 m/s; the right wall is followed (counter-clockwise laps); the concept
//! of a step is read from that step's learning posterior (after scoring, a concept created for
//! the step included); counts are the components alive at the end, created counts are given too.
//! The headline learns with the paper preset (`ConceptConfig::paper`, the readings issue's
//! choice: the error-driven test on the wheel speeds); the attribution, factors and ramp
//! explain why the literal reading (every region's error) creates hundreds.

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
    /// The reference place of each step ([`place`]; `None` for a world without one).
    pub places: Vec<Option<&'static str>>,
}

impl WorldRun {
    /// The normalised mutual information ([`crate::nmi`]) of the pairs the report shows:
    /// IGMN–ARAVQ, and IGMN, ARAVQ, k-means each against the reference places, plus IGMN's
    /// sequence shifted by half a lap against the places (the chance level of a labelling with
    /// IGMN's run lengths and concept sizes).
    pub fn agreement(&self) -> Agreement {
        let n = self.igmn.len();
        let shifted: Vec<u64> = (0..n).map(|t| self.igmn[(t + n / 2) % n.max(1)]).collect();
        Agreement {
            igmn_aravq: crate::nmi(&self.igmn, &self.aravq),
            igmn_places: crate::nmi(&self.igmn, &self.places),
            aravq_places: crate::nmi(&self.aravq, &self.places),
            kmeans_places: crate::nmi(&self.kmeans, &self.places),
            igmn_shifted_places: crate::nmi(&shifted, &self.places),
        }
    }
}

/// Normalised mutual information between labellings of one lap (see [`WorldRun::agreement`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Agreement {
    /// IGMN's concepts against ARAVQ's model vectors.
    pub igmn_aravq: f64,
    /// IGMN against the reference places.
    pub igmn_places: f64,
    /// ARAVQ against the reference places.
    pub aravq_places: f64,
    /// k-means against the reference places.
    pub kmeans_places: f64,
    /// IGMN shifted by half a lap against the places: the chance level.
    pub igmn_shifted_places: f64,
}

/// The reference place of a true position in world (a) or (b), from the world's geometry alone
/// (`None` for other worlds). World (a): "corner" where two outer corridors (2 m wide) meet,
/// "junction" where an inner corridor meets an outer one, "corridor" elsewhere. World (b):
/// "corridor" between the rooms (10 ≤ x ≤ 13), "doorway" within 1.5 m of the corridor's mouth,
/// "corner" within 2 m of two walls of a room, "wall" elsewhere (the robot follows one).
pub fn place(world: &World, (x, y): (f64, f64)) -> Option<&'static str> {
    match world.name.as_str() {
        "six corridors" => {
            let ns = !(2.0..=12.0).contains(&y);
            let ew = !(2.0..=22.0).contains(&x);
            Some(if ns && ew {
                "corner"
            } else if (ns && (11.0..=13.0).contains(&x)) || (ew && (6.0..=8.0).contains(&y)) {
                "junction"
            } else {
                "corridor"
            })
        }
        "two rooms" => {
            let near = |v: f64, lo: f64, hi: f64| v - lo < 2.0 || hi - v < 2.0;
            Some(if (10.0..=13.0).contains(&x) {
                "corridor"
            } else if (2.5..=4.5).contains(&y)
                && ((8.5..10.0).contains(&x) || (13.0..14.5).contains(&x))
            {
                "doorway"
            } else if (x < 10.0 && near(x, 0.0, 10.0) && near(y, 0.0, 8.0))
                || (x > 13.0 && near(x, 13.0, 19.0) && near(y, 1.0, 6.0))
            {
                "corner"
            } else {
                "wall"
            })
        }
        _ => None,
    }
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

/// The headline settings: the paper preset ([`ConceptConfig::paper`]: the error of the wheel
/// speeds, the flow's output) with the settings' δ and ε_max.
pub fn config(s: &Settings) -> ConceptConfig {
    ConceptConfig::paper(regions())
        .delta(s.delta)
        .eps_max(s.eps_max)
}

/// The literal reading the project used before the readings issue: the error of every
/// region ([`ConceptConfig::new`]), with the settings' δ and ε_max.
pub fn literal_config(s: &Settings) -> ConceptConfig {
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
        places: f.iter().map(|(_, p)| place(world, *p)).collect(),
    })
}

/// How a lap becomes a flow: the sensor model and the sampling interval (choices the paper
/// leaves open; it used ARCOS, whose flow it does not describe).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FlowChoices {
    /// Sonars miss an echo with the Pioneer model's 1 % (read as the maximum range), or never.
    pub missed_echoes: bool,
    /// Keep one step in `every` of the 0.1 s control steps (1: every step; 5: every 0.5 s).
    pub every: usize,
}

impl Default for FlowChoices {
    /// Every 0.1 s step, with missed echoes (the headline run before the readings issue).
    fn default() -> Self {
        FlowChoices {
            missed_echoes: true,
            every: 1,
        }
    }
}

/// The flow of one wall-follower lap under `choices`.
pub fn flow_choices(
    world: &World,
    sensor_seed: u64,
    choices: FlowChoices,
) -> Result<Vec<FlowStep>, String> {
    let mut sonar = SonarArray::pioneer();
    if !choices.missed_echoes {
        sonar.miss_prob = 0.0;
    }
    Ok(flow_with(world, sensor_seed, sonar)?
        .into_iter()
        .step_by(choices.every.max(1))
        .collect())
}

/// What one lap (or two) of one world gave under a learning rule: the counts and the
/// agreement of the concepts with the places.
#[derive(Debug, Clone, PartialEq)]
pub struct LapCount {
    /// Concepts alive after the first lap.
    pub alive: usize,
    /// Concepts created in the first lap.
    pub created: u64,
    /// Concepts created by a second lap (sensor seed + 1) continuing the first, if asked.
    pub second_lap_created: Option<u64>,
    /// NMI of the first lap's concepts with the reference places.
    pub nmi_places: f64,
    /// NMI of the same sequence shifted by half a lap (the chance level).
    pub nmi_chance: f64,
}

/// One lap of `world` learned by a former with the network settings `network` on the flow of
/// `choices` (sensor seed `seed`), optionally followed by a second lap.
pub fn lap_count(
    world: &World,
    network: &igmn_core::IgmnConfig,
    choices: FlowChoices,
    seed: u64,
    second_lap: bool,
) -> Result<LapCount, String> {
    let f = flow_choices(world, seed, choices)?;
    let mut former = ConceptFormer::new(ConceptConfig::with_network(regions(), network.clone()))
        .map_err(|e| e.to_string())?;
    let mut labels = Vec::with_capacity(f.len());
    for (z, p) in &f {
        labels.push(
            former
                .observe(z, Some(*p))
                .map_err(|e| e.to_string())?
                .concept,
        );
    }
    let places: Vec<_> = f.iter().map(|(_, p)| place(world, *p)).collect();
    let n = labels.len();
    let shifted: Vec<u64> = (0..n).map(|t| labels[(t + n / 2) % n.max(1)]).collect();
    let alive = former.concepts().len();
    let created = former.network().stats().created;
    let second_lap_created = if second_lap {
        for (z, p) in flow_choices(world, seed + 1, choices)? {
            former.observe(&z, Some(p)).map_err(|e| e.to_string())?;
        }
        Some(former.network().stats().created - created)
    } else {
        None
    };
    Ok(LapCount {
        alive,
        created,
        second_lap_created,
        nmi_places: crate::nmi(&labels, &places),
        nmi_chance: crate::nmi(&shifted, &places),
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
        (
            "the paper preset (headline: the wheel speeds' error)",
            config(s),
        ),
        (
            "the literal reading (every region's error; before the readings issue)",
            literal_config(s),
        ),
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
        (
            "variance floor σ_ini² in every direction (ours)",
            config(s).variance_floor(1.0),
        ),
    ]
}

/// What triggered the creations of one lap with the headline settings.
#[derive(Debug, Clone, PartialEq)]
pub struct Attribution {
    /// Components created.
    pub created: u64,
    /// Per value of z (8 sonars left to right, then the 2 wheels): the creations whose largest
    /// scaled reconstruction error `|ẑ_i − z_i| / range_i` was in it (the first vector, which
    /// creates the first component with nothing to reconstruct it, is not counted).
    pub by_value: Vec<usize>,
    /// Creations at a step with a sonar at its maximum range (a missed echo or nothing in range).
    pub at_max_range: usize,
}

/// Runs one lap with the literal reading and records, for each creation, the value that was
/// reconstructed worst (ẑ is the posterior-weighted mean of the component means, the
/// reconstruction of the error-driven test).
pub fn attribute(world: &World, seed: u64) -> Result<Attribution, String> {
    let regs = regions();
    let range: Vec<f64> = regs
        .iter()
        .flat_map(|r| {
            r.min
                .iter()
                .zip(&r.max)
                .map(|(a, b)| b - a)
                .collect::<Vec<_>>()
        })
        .collect();
    let mut f =
        ConceptFormer::new(literal_config(&Settings::default())).map_err(|e| e.to_string())?;
    let mut by_value = vec![0usize; range.len()];
    let mut at_max_range = 0;
    for (z, p) in flow(world, seed)? {
        let worst = if f.network().is_empty() {
            None
        } else {
            let post = f.posteriors(&z).map_err(|e| e.to_string())?;
            let mut zhat = vec![0.0; z.len()];
            for (c, (_, pj)) in f.network().components().zip(&post) {
                for (a, m) in zhat.iter_mut().zip(c.mean()) {
                    *a += pj * m;
                }
            }
            (0..z.len())
                .map(|i| (i, (zhat[i] - z[i]).abs() / range[i]))
                .max_by(|x, y| x.1.total_cmp(&y.1))
        };
        let step = f.observe(&z, Some(p)).map_err(|e| e.to_string())?;
        if step.created.is_some()
            && let Some((i, _)) = worst
        {
            by_value[i] += 1;
            at_max_range += z[..8].iter().any(|&s| s >= regs[0].max[0]) as usize;
        }
    }
    Ok(Attribution {
        created: f.network().stats().created,
        by_value,
        at_max_range,
    })
}

/// One change from the headline settings, for the table of what drives the count.
#[derive(Debug, Clone, PartialEq)]
pub struct Factor {
    /// What was changed.
    pub name: &'static str,
    /// Keep one step in `every` (1: every 0.1 s step).
    pub every: usize,
    /// Missed echoes on (the Pioneer model's 1 %).
    pub missed_echoes: bool,
    /// Sonar domain maximum (m); readings beyond are clipped to it.
    pub sonar_max: f64,
    /// Wheel-speed domain ±this (m/s).
    pub wheel_max: f64,
    /// δ.
    pub delta: f64,
    /// ε_max.
    pub eps_max: f64,
}

/// The factors the report measures, each alone and then together.
pub fn factors() -> Vec<Factor> {
    let base = Factor {
        name: "literal reading (the paper's settings)",
        every: 1,
        missed_echoes: true,
        sonar_max: 5.0,
        wheel_max: 0.5,
        delta: 0.01,
        eps_max: 0.1,
    };
    vec![
        base.clone(),
        Factor {
            name: "a step every 0.5 s",
            every: 5,
            ..base.clone()
        },
        Factor {
            name: "a step every 1 s",
            every: 10,
            ..base.clone()
        },
        Factor {
            name: "no missed echoes",
            missed_echoes: false,
            ..base.clone()
        },
        Factor {
            name: "sonar domain 0.1–3 m",
            sonar_max: 3.0,
            ..base.clone()
        },
        Factor {
            name: "wheel domain ±1 m/s",
            wheel_max: 1.0,
            ..base.clone()
        },
        Factor {
            name: "σ_ini² = δ·(variance of the range), i.e. δ → √(δ/12)",
            delta: (0.01f64 / 12.0).sqrt(),
            ..base.clone()
        },
        Factor {
            name: "ε_max = 0.3",
            eps_max: 0.3,
            ..base.clone()
        },
        Factor {
            name: "ε_max = 0.5",
            eps_max: 0.5,
            ..base.clone()
        },
        Factor {
            name: "no missed echoes, a step every 1 s, ε_max = 0.3",
            every: 10,
            missed_echoes: false,
            eps_max: 0.3,
            ..base
        },
    ]
}

/// (alive, created) after one lap of `world` under a [`Factor`].
pub fn count_factor(world: &World, fac: &Factor, seed: u64) -> Result<(usize, u64), String> {
    let regs = vec![
        Region::uniform("sonar", 8, 0.1, fac.sonar_max),
        Region::uniform("wheels", 2, -fac.wheel_max, fac.wheel_max),
    ];
    let cfg = ConceptConfig::new(regs)
        .delta(fac.delta)
        .eps_max(fac.eps_max);
    let mut sonar = SonarArray::pioneer();
    if !fac.missed_echoes {
        sonar.miss_prob = 0.0;
    }
    let mut f = ConceptFormer::new(cfg).map_err(|e| e.to_string())?;
    for (z, p) in flow_with(world, seed, sonar)?
        .into_iter()
        .step_by(fac.every.max(1))
    {
        let z: Vec<f64> = z
            .iter()
            .enumerate()
            .map(|(i, &v)| if i < 8 { v.min(fac.sonar_max) } else { v })
            .collect();
        f.observe(&z, Some(p)).map_err(|e| e.to_string())?;
    }
    Ok((f.concepts().len(), f.network().stats().created))
}

/// A synthetic flow in which one front sonar pair closes at a constant rate while everything
/// else stays constant, learned with the headline settings — what a front wall approaching at a
/// corner costs by itself, and the trace of why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ramp {
    /// Components created.
    pub created: u64,
    /// Vectors the first component had absorbed when the second was created.
    pub absorbed: f64,
    /// σ_ini of a sonar value (m).
    pub sd_initial: f64,
    /// The first component's standard deviation in a constant sonar value at that time (m).
    pub sd_shrunk: f64,
    /// The first component's posterior for the vector after the second was created.
    pub posterior_first: f64,
    /// Components that were the concept of some step.
    pub ever_concept: usize,
}

/// Runs a ramp of the two front sonars from `from` to `to` metres over `steps` steps with
/// `eps_max` (see [`Ramp`]).
pub fn ramp(from: f64, to: f64, steps: usize, eps_max: f64) -> Result<Ramp, String> {
    ramp_with(from, to, steps, eps_max, 0.0)
}

/// [`ramp`] with a variance floor (a fraction of σ_ini²).
pub fn ramp_with(
    from: f64,
    to: f64,
    steps: usize,
    eps_max: f64,
    floor: f64,
) -> Result<Ramp, String> {
    let cfg = ConceptConfig::new(regions())
        .eps_max(eps_max)
        .variance_floor(floor);
    ramp_config(from, to, steps, cfg)
}

/// [`ramp`] learned by a former with the settings `cfg` (its regions must be the flow's).
pub fn ramp_config(from: f64, to: f64, steps: usize, cfg: ConceptConfig) -> Result<Ramp, String> {
    let mut f = ConceptFormer::new(cfg).map_err(|e| e.to_string())?;
    let mut out = Ramp {
        created: 0,
        absorbed: 0.0,
        sd_initial: f.network().config().sigma_ini()[0],
        sd_shrunk: f64::NAN,
        posterior_first: f64::NAN,
        ever_concept: 0,
    };
    let mut concepts = std::collections::BTreeSet::new();
    let mut watch_next = false;
    for t in 0..steps {
        let s = from + (to - from) * t as f64 / (steps.max(2) - 1) as f64;
        let z = [1.0, 1.5, 2.5, s, s, 2.5, 1.5, 1.0, 0.4, 0.4];
        if watch_next {
            let post = f.posteriors(&z).map_err(|e| e.to_string())?;
            out.posterior_first = post[0].1;
            watch_next = false;
        }
        let first = f
            .network()
            .components()
            .next()
            .map(|c| (c.sp(), c.covariance()[0].sqrt()));
        let step = f.observe(&z, None).map_err(|e| e.to_string())?;
        concepts.insert(step.concept);
        if step.created == Some(1)
            && let Some((sp, sd)) = first
        {
            out.absorbed = sp;
            out.sd_shrunk = sd;
            watch_next = true;
        }
    }
    out.created = f.network().stats().created;
    out.ever_concept = concepts.len();
    Ok(out)
}
