//! Range sensors: the Pioneer's eight front sonars and a SICK LMS-200-like laser.

use serde::{Deserialize, Serialize};

use crate::geometry::{Circle, Ray, Sector, Segment, Vec2, wrap_angle};
use crate::noise::Noise;
use crate::robot::Pose;
use crate::world::World;

/// The front sonar ring of a Pioneer 3-DX.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SonarArray {
    /// Bearing of each sonar (rad, 0 = ahead, positive to the left), left to right.
    pub angles: Vec<f64>,
    /// Distance of the transducers from the body centre (m).
    pub mount_radius: f64,
    /// Half-angle of each beam (rad): a reading is the nearest obstacle point inside the cone.
    pub cone_half_angle: f64,
    /// Specular reflection: `Some(limit)` makes a wall that the beam meets only at incidence
    /// angles beyond `limit` (rad, from the wall's normal) return no echo — the sound is
    /// reflected away, as from the smooth walls of real buildings — so the reading is the next
    /// echo (a long, multipath-like reading) or `max_range`. Circles (the ball, posts) are
    /// curved and always return an echo. `None` (default): every surface echoes.
    #[serde(default)]
    pub specular_limit: Option<f64>,
    /// Shortest reading (m).
    pub min_range: f64,
    /// Longest reading; also what a missed echo reads (m).
    pub max_range: f64,
    /// Noise: standard deviation = `noise_abs + noise_rel · range` (m).
    pub noise_abs: f64,
    /// Relative part of the noise.
    pub noise_rel: f64,
    /// Probability of a missed echo (reads `max_range`).
    pub miss_prob: f64,
}

impl SonarArray {
    /// Pioneer 3-DX front ring: sonars at ±90°, ±50°, ±30°, ±10° (left to right), 0.1–5 m,
    /// cones of ±15°, 1 cm + 1 % noise, 1 % missed echoes, no specular reflection.
    ///
    /// The cone: the Polaroid 600-series electrostatic transducers of the Pioneer ring have a
    /// main lobe of roughly ±7.5–12° at −6 dB, and detect strong or near reflectors over about
    /// ±15° (the 30° cone usual in the sonar-mapping literature). ±15° makes neighbouring
    /// cones 20° apart overlap by 10°, so the ring sees without gaps from −65° to +65°: the
    /// ball anywhere in ±60° within 5 m is seen (tested). (The figures are the literature's
    /// usual ones; no datasheet could be consulted here.)
    pub fn pioneer() -> Self {
        SonarArray {
            angles: [90.0f64, 50.0, 30.0, 10.0, -10.0, -30.0, -50.0, -90.0]
                .iter()
                .map(|d| d.to_radians())
                .collect(),
            mount_radius: 0.18,
            cone_half_angle: 15f64.to_radians(),
            specular_limit: None,
            min_range: 0.1,
            max_range: 5.0,
            noise_abs: 0.01,
            noise_rel: 0.01,
            miss_prob: 0.01,
        }
    }

    /// Number of sonars.
    pub fn len(&self) -> usize {
        self.angles.len()
    }

    /// `true` without sonars.
    pub fn is_empty(&self) -> bool {
        self.angles.is_empty()
    }

    /// The same ring with specular walls beyond `limit` (rad) of incidence.
    pub fn with_specular(mut self, limit: f64) -> Self {
        self.specular_limit = Some(limit);
        self
    }

    /// One scan from `pose`: each beam reads the distance to the nearest obstacle point inside
    /// its cone, computed exactly (sector–segment and sector–disk geometry, no ray sampling).
    /// With `noise`, readings get Gaussian noise and occasional missed echoes; without, they
    /// are exact.
    pub fn scan(
        &self,
        world: &World,
        pose: &Pose,
        extra: &[Circle],
        noise: Option<&mut Noise>,
    ) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.len());
        self.scan_into(world, pose, extra, noise, &mut out);
        out
    }

    /// [`SonarArray::scan`] into a reused buffer.
    pub fn scan_into(
        &self,
        world: &World,
        pose: &Pose,
        extra: &[Circle],
        mut noise: Option<&mut Noise>,
        out: &mut Vec<f64>,
    ) {
        out.clear();
        for &a in &self.angles {
            let origin = pose.transform(Vec2::from_angle(a).scale(self.mount_radius));
            let bearing = pose.theta + a;
            let best = self.beam(world, extra, origin, bearing);
            let mut r = best;
            if let Some(n) = noise.as_deref_mut() {
                if n.uniform() < self.miss_prob {
                    r = self.max_range;
                } else if r < self.max_range {
                    r += (self.noise_abs + self.noise_rel * r) * n.normal();
                }
            }
            out.push(r.clamp(self.min_range, self.max_range));
        }
    }

    /// The exact echo distance of one beam from `origin` along `bearing` (before noise).
    fn beam(&self, world: &World, extra: &[Circle], origin: Vec2, bearing: f64) -> f64 {
        let h = self.cone_half_angle;
        let cone = Sector::new(origin, bearing - h, bearing + h);
        let mut best = self.max_range;
        for w in &world.walls {
            let d = match self.specular_limit {
                None => cone.nearest_on_segment(w),
                Some(limit) => specular_part(origin, bearing, h, limit, w)
                    .and_then(|sub| sub.nearest_on_segment(w)),
            };
            if let Some(d) = d
                && d < best
            {
                best = d;
            }
        }
        for c in world.circles.iter().chain(extra) {
            if let Some(d) = cone.nearest_on_circle(c)
                && d < best
            {
                best = d;
            }
        }
        best
    }
}

/// The part of a cone (bearing ± h from `origin`) from which the wall `w` returns an echo:
/// the bearings within `limit` of the wall's normal (the one facing `origin`), or `None` when
/// the two do not overlap.
fn specular_part(origin: Vec2, bearing: f64, h: f64, limit: f64, w: &Segment) -> Option<Sector> {
    let e = w.b.minus(w.a);
    let len = e.norm();
    if len == 0.0 {
        return Some(Sector::new(origin, bearing - h, bearing + h));
    }
    // Unit normal pointing from the origin towards the wall's line.
    let mut n = Vec2::new(-e.y / len, e.x / len);
    if n.dot(w.a.minus(origin)) < 0.0 {
        n = n.scale(-1.0);
    }
    let psi = wrap_angle(n.y.atan2(n.x) - bearing);
    let lo = (-h).max(psi - limit);
    let hi = h.min(psi + limit);
    (hi > lo).then(|| Sector::new(origin, bearing + lo, bearing + hi))
}

/// A SICK LMS-200-like scanning laser.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Laser {
    /// Number of beams, spread evenly over `fov`.
    pub beams: usize,
    /// Field of view (rad), centred ahead.
    pub fov: f64,
    /// Longest range; "no return" reads this (m).
    pub max_range: f64,
    /// Standard deviation of the range noise (m).
    pub noise: f64,
    /// Mount position ahead of the body centre (m).
    pub mount_x: f64,
}

impl Laser {
    /// 181 beams over 180°, 80 m, 1 cm noise, mounted 15 cm ahead of the centre.
    pub fn sick_lms200() -> Self {
        Laser {
            beams: 181,
            fov: std::f64::consts::PI,
            max_range: 80.0,
            noise: 0.01,
            mount_x: 0.15,
        }
    }

    /// Bearing of beam `i` relative to the heading (rad): from −fov/2 (right) to +fov/2.
    pub fn bearing(&self, i: usize) -> f64 {
        if self.beams == 1 {
            return 0.0;
        }
        -0.5 * self.fov + self.fov * i as f64 / (self.beams - 1) as f64
    }

    /// The sensor's position for a robot at `pose`.
    pub fn origin(&self, pose: &Pose) -> Vec2 {
        pose.transform(Vec2::new(self.mount_x, 0.0))
    }

    /// One scan from `pose`, right to left.
    pub fn scan(
        &self,
        world: &World,
        pose: &Pose,
        extra: &[Circle],
        mut noise: Option<&mut Noise>,
    ) -> Vec<f64> {
        let origin = self.origin(pose);
        (0..self.beams)
            .map(|i| {
                let ray = Ray::new(origin, pose.theta + self.bearing(i));
                let r = world.cast(&ray, self.max_range, extra);
                let r = match noise.as_deref_mut() {
                    Some(n) if r < self.max_range => r + self.noise * n.normal(),
                    _ => r,
                };
                r.clamp(0.0, self.max_range)
            })
            .collect()
    }
}
