//! The mapper: a local IGMN learns the recent readings in map coordinates; every N scans it is
//! aligned to the global IGMN, the pose is corrected by that alignment, and the two are merged
//! (docs/mapping.md).

use std::time::Instant;

use igmn_core::{Absorb, Igmn, IgmnConfig, IgmnError, Novelty, Region, Removal};

use crate::align::{AlignConfig, Blob, align, align_points};
use crate::rigid::Rigid;

/// Errors of the mapper; on an error the mapper is unchanged.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum MapError {
    /// The network refused a setting or a vector.
    #[error(transparent)]
    Core(#[from] IgmnError),
    /// A setting out of its domain.
    #[error("invalid setting: {0}")]
    Config(String),
    /// A scan that does not fit its geometry, or a non-finite pose or range.
    #[error("bad scan: {0}")]
    Scan(String),
}

/// Where the beams of a scan point, in the robot's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanGeometry {
    /// Bearing of each beam (rad, counter-clockwise from the robot's heading).
    pub bearings: Vec<f64>,
    /// Readings at or beyond this are "no return" (m).
    pub max_range: f64,
    /// Readings below this are ignored (m).
    pub min_range: f64,
    /// Sensor position in the robot's frame (m).
    pub offset: (f64, f64),
}

impl ScanGeometry {
    /// `n` beams evenly over `fov` radians centred on the heading (beam 0 to the right).
    pub fn fan(n: usize, fov: f64, max_range: f64) -> Self {
        let step = if n > 1 { fov / (n - 1) as f64 } else { 0.0 };
        ScanGeometry {
            bearings: (0..n).map(|i| -0.5 * fov + i as f64 * step).collect(),
            max_range,
            min_range: 0.0,
            offset: (0.0, 0.0),
        }
    }
}

/// Settings of a [`Mapper`]; [`MapperConfig::new`] gives the paper's read literally (δ = 0.01
/// with eq. 2 as printed, error-driven novelty with ε_max = 0.1, 10 scans per local model).
#[derive(Debug, Clone, PartialEq)]
pub struct MapperConfig {
    /// Domain of x and y (m) — σ_ini follows from it per axis.
    pub domain: [(f64, f64); 2],
    /// The learning rule of both networks (δ, spread, novelty test, variance floor …); its
    /// regions are replaced by the map's `xy` region, and removal is always off.
    pub network: IgmnConfig,
    /// Scans per local model (the paper: 10 laser scans, 100 sonar scans).
    pub scans_per_local: usize,
    /// Correct the pose by aligning each local model to the global map.
    pub correct: bool,
    /// The alignment's settings.
    pub align: AlignConfig,
    /// Bhattacharyya distance under which a local component merges into a global one.
    pub merge_distance: f64,
    /// What is aligned to the global map.
    pub matching: Matching,
    /// The order in which a scan's readings are learned: beam i·`stride` mod n for i = 0, 1, …
    /// (1: in beam order; a stride coprime to the beam count visits every beam once, so a wall
    /// is not fed to the network as a ramp).
    pub stride: usize,
    /// Learn the readings with [`Igmn::learn_pruned`]: a component whose likelihood of a
    /// reading is below 2⁻⁵³ of the largest is left as it is (a difference of rounding from
    /// [`Igmn::learn`], and most of a wide map's work saved). Off in [`MapperConfig::new`] (the
    /// paper's experiments), on in `igmn map`.
    pub prune: bool,
}

/// What the pose correction aligns to the global map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Matching {
    /// The local model's components (distribution to distribution).
    Components,
    /// The local model's raw points (point to distribution, NDT-style), with this reading
    /// noise (m) added to every global covariance. Default, with 0.05 m.
    Points(f64),
}

impl MapperConfig {
    /// The paper's settings over a domain.
    pub fn new(domain: [(f64, f64); 2]) -> Self {
        MapperConfig {
            domain,
            network: IgmnConfig::classic(Vec::new()),
            scans_per_local: 10,
            correct: true,
            align: AlignConfig::default(),
            merge_distance: 1.0,
            matching: Matching::Points(0.05),
            stride: 1,
            prune: false,
        }
    }
    /// The paper preset ([`IgmnConfig::paper`]: the one `xy` region's error, eq. 2 as printed)
    /// over a domain — for the paper's coarse map, the domain every reading can fall in (the
    /// path's bounds grown by the sensor's reach).
    pub fn paper(domain: [(f64, f64); 2]) -> Self {
        MapperConfig {
            network: IgmnConfig::paper(Vec::new()),
            ..MapperConfig::new(domain)
        }
    }
    /// Sets the error-driven novelty test's ε_max.
    pub fn eps_max(mut self, eps_max: f64) -> Self {
        self.network.novelty = Novelty::ErrorDriven { eps_max };
        self
    }
    fn igmn(&self) -> IgmnConfig {
        IgmnConfig {
            regions: vec![Region::new(
                "xy",
                vec![self.domain[0].0, self.domain[1].0],
                vec![self.domain[0].1, self.domain[1].1],
            )],
            removal: Removal::Off,
            ..self.network.clone()
        }
    }
}

/// What one mapping step (alignment and merge of a local model) did.
#[derive(Debug, Clone, PartialEq)]
pub struct MapStep {
    /// Scans mapped so far.
    pub scan: usize,
    /// Local components.
    pub local: usize,
    /// Of them, matched to global ones (0 when the correction is off: no alignment is run).
    pub matched: usize,
    /// The correction applied (identity if refused or off).
    pub correction: Rigid,
    /// Whether a correction was accepted.
    pub accepted: bool,
    /// Global components after the merge.
    pub global: usize,
    /// Seconds of the alignment and the merge.
    pub seconds: f64,
}

/// Feature-based mapping with a local and a global IGMN.
#[derive(Debug, Clone)]
pub struct Mapper {
    cfg: MapperConfig,
    local: Igmn,
    global: Igmn,
    /// Odometry frame → map frame.
    corr: Rigid,
    in_local: usize,
    scans: usize,
    trajectory: Vec<(f64, f64, f64)>,
    steps: Vec<MapStep>,
    learn_seconds: f64,
    /// The readings of the local model, in map coordinates.
    points: Vec<(f64, f64)>,
}

fn gcd(a: usize, b: usize) -> usize {
    if b == 0 { a } else { gcd(b, a % b) }
}

impl Mapper {
    /// A mapper with empty maps.
    pub fn new(cfg: MapperConfig) -> Result<Self, MapError> {
        if cfg.scans_per_local == 0 {
            return Err(MapError::Config(
                "scans per local model must be at least 1".into(),
            ));
        }
        if !(cfg.merge_distance >= 0.0 && cfg.merge_distance.is_finite()) {
            return Err(MapError::Config(
                "the merge distance must be finite and ≥ 0".into(),
            ));
        }
        let net = Igmn::new(cfg.igmn())?;
        Ok(Mapper {
            local: net.clone(),
            global: net,
            cfg,
            corr: Rigid::IDENTITY,
            in_local: 0,
            scans: 0,
            trajectory: Vec::new(),
            steps: Vec::new(),
            learn_seconds: 0.0,
            points: Vec::new(),
        })
    }

    /// The settings.
    pub fn config(&self) -> &MapperConfig {
        &self.cfg
    }
    /// The global map.
    pub fn global(&self) -> &Igmn {
        &self.global
    }
    /// The local model (the readings since the last merge).
    pub fn local(&self) -> &Igmn {
        &self.local
    }
    /// The corrected pose of every scan so far (x, y, θ), in order.
    pub fn trajectory(&self) -> &[(f64, f64, f64)] {
        &self.trajectory
    }
    /// Every mapping step so far.
    pub fn steps(&self) -> &[MapStep] {
        &self.steps
    }
    /// The current correction, odometry frame → map frame.
    pub fn correction(&self) -> Rigid {
        self.corr
    }
    /// Seconds spent learning readings into the local model.
    pub fn learn_seconds(&self) -> f64 {
        self.learn_seconds
    }

    /// Adds one scan taken at the dead-reckoning pose `odom` (x, y, θ). Every
    /// `scans_per_local` scans the local model is aligned and merged; that step is returned.
    pub fn add_scan(
        &mut self,
        odom: (f64, f64, f64),
        geom: &ScanGeometry,
        ranges: &[f64],
    ) -> Result<Option<MapStep>, MapError> {
        if ranges.len() != geom.bearings.len() {
            return Err(MapError::Scan(format!(
                "{} ranges for {} beams",
                ranges.len(),
                geom.bearings.len()
            )));
        }
        if !(odom.0.is_finite() && odom.1.is_finite() && odom.2.is_finite()) {
            return Err(MapError::Scan("non-finite pose".into()));
        }
        if let Some(r) = ranges.iter().find(|r| r.is_nan()) {
            return Err(MapError::Scan(format!("range {r}")));
        }
        let pose = self.corr.compose(&Rigid::of_pose(odom.0, odom.1, odom.2));
        let sensor = pose.compose(&Rigid::of_pose(geom.offset.0, geom.offset.1, 0.0));
        let t0 = Instant::now();
        // Learned on a copy, so that a refused point leaves the mapper unchanged.
        let mut local = self.local.clone();
        let mut pts = Vec::new();
        let n = ranges.len();
        let mut stride = self.cfg.stride.max(1) % n.max(1);
        while n > 1 && gcd(stride, n) != 1 {
            stride += 1;
        }
        for i in 0..n {
            let k = if n > 1 { (i * stride.max(1)) % n } else { i };
            let (b, r) = (&geom.bearings[k], ranges[k]);
            if r < geom.min_range || r >= geom.max_range || !r.is_finite() {
                continue;
            }
            let p = sensor.apply((r * b.cos(), r * b.sin()));
            if self.cfg.prune {
                local.learn_pruned(&[p.0, p.1])?;
            } else {
                local.learn(&[p.0, p.1])?;
            }
            pts.push(p);
        }
        self.local = local;
        self.points.extend(pts);
        self.learn_seconds += t0.elapsed().as_secs_f64();
        self.trajectory.push(pose.pose());
        self.scans += 1;
        self.in_local += 1;
        if self.in_local >= self.cfg.scans_per_local {
            return self.merge_local().map(Some);
        }
        Ok(None)
    }

    /// Aligns and merges what the local model holds now (call at the end of a log).
    pub fn flush(&mut self) -> Result<Option<MapStep>, MapError> {
        if self.local.is_empty() {
            self.in_local = 0;
            return Ok(None);
        }
        self.merge_local().map(Some)
    }

    fn blobs(net: &Igmn) -> Vec<Blob> {
        net.components()
            .map(|c| {
                let m = c.mean();
                let cv = c.covariance();
                Blob {
                    mean: [m[0], m[1]],
                    cov: [cv[0], cv[1], cv[2], cv[3]],
                    weight: c.sp(),
                }
            })
            .collect()
    }

    fn merge_local(&mut self) -> Result<MapStep, MapError> {
        let t0 = Instant::now();
        let mut local = self.local.clone();
        let n_local = local.len();
        let mut global = self.global.clone();
        let mut correction = Rigid::IDENTITY;
        let mut matched = 0;
        let mut accepted = false;
        // Without correction the alignment would only count matches: skipped (the step's
        // `matched` is then 0).
        if self.cfg.correct && !global.is_empty() {
            let g = Self::blobs(&global);
            let a = match self.cfg.matching {
                Matching::Components => align(&Self::blobs(&local), &g, &self.cfg.align),
                Matching::Points(noise) => align_points(&self.points, &g, noise, &self.cfg.align),
            };
            matched = a.matches.iter().flatten().count();
            if a.accepted {
                correction = a.correction;
                accepted = true;
                let r = correction.rotation();
                local.transform_region("xy", &r, &[correction.tx, correction.ty])?;
            }
        }
        let how = if global.is_empty() {
            Absorb::Insert
        } else {
            Absorb::MergeWithin(self.cfg.merge_distance)
        };
        global.absorb(&local, how)?;
        local.clear();
        self.local = local;
        self.points.clear();
        self.global = global;
        if accepted {
            // The correction carries into later dead reckoning, and the poses of the scans of
            // this local model move with it.
            self.corr = correction.compose(&self.corr);
            let n = self.in_local.min(self.trajectory.len());
            let start = self.trajectory.len() - n;
            for p in &mut self.trajectory[start..] {
                *p = correction.compose(&Rigid::of_pose(p.0, p.1, p.2)).pose();
            }
        }
        let step = MapStep {
            scan: self.scans,
            local: n_local,
            matched,
            correction,
            accepted,
            global: self.global.len(),
            seconds: t0.elapsed().as_secs_f64(),
        };
        self.in_local = 0;
        self.steps.push(step.clone());
        Ok(step)
    }
}
