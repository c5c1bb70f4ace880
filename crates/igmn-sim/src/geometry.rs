//! Plane geometry: vectors, segments, circles, exact ray casting and overlap tests.

use serde::{Deserialize, Serialize};

/// A point or vector in the plane (metres).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vec2 {
    /// x coordinate.
    pub x: f64,
    /// y coordinate.
    pub y: f64,
}

impl Vec2 {
    /// The vector (x, y).
    pub const fn new(x: f64, y: f64) -> Self {
        Vec2 { x, y }
    }
    /// Unit vector at angle `a` (radians, from +x, counter-clockwise).
    pub fn from_angle(a: f64) -> Self {
        Vec2::new(a.cos(), a.sin())
    }
    /// Sum.
    pub fn plus(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
    /// Difference.
    pub fn minus(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
    /// Scaled by `s`.
    pub fn scale(self, s: f64) -> Vec2 {
        Vec2::new(self.x * s, self.y * s)
    }
    /// Dot product.
    pub fn dot(self, o: Vec2) -> f64 {
        self.x * o.x + self.y * o.y
    }
    /// z of the cross product.
    pub fn cross(self, o: Vec2) -> f64 {
        self.x * o.y - self.y * o.x
    }
    /// Euclidean length.
    pub fn norm(self) -> f64 {
        // Not `hypot`: libm's is several times slower, and sqrt is correctly rounded
        // everywhere (world coordinates are far from overflow).
        (self.x * self.x + self.y * self.y).sqrt()
    }
    /// Rotated by `a` radians.
    pub fn rotate(self, a: f64) -> Vec2 {
        let (s, c) = a.sin_cos();
        Vec2::new(c * self.x - s * self.y, s * self.x + c * self.y)
    }
    /// Distance to `o`.
    pub fn dist(self, o: Vec2) -> f64 {
        self.minus(o).norm()
    }
}

impl std::ops::Add for Vec2 {
    type Output = Vec2;
    fn add(self, o: Vec2) -> Vec2 {
        self.plus(o)
    }
}

impl std::ops::Sub for Vec2 {
    type Output = Vec2;
    fn sub(self, o: Vec2) -> Vec2 {
        self.minus(o)
    }
}

impl std::ops::Mul<f64> for Vec2 {
    type Output = Vec2;
    fn mul(self, s: f64) -> Vec2 {
        self.scale(s)
    }
}

/// A wall: the segment from `a` to `b`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// One end.
    pub a: Vec2,
    /// The other end.
    pub b: Vec2,
}

impl Segment {
    /// The segment from (x1, y1) to (x2, y2).
    pub const fn new(x1: f64, y1: f64, x2: f64, y2: f64) -> Self {
        Segment {
            a: Vec2::new(x1, y1),
            b: Vec2::new(x2, y2),
        }
    }

    /// Closest point of the segment to `p`.
    pub fn closest(&self, p: Vec2) -> Vec2 {
        let d = self.b.minus(self.a);
        let l2 = d.dot(d);
        if l2 == 0.0 {
            return self.a;
        }
        let t = (p.minus(self.a).dot(d) / l2).clamp(0.0, 1.0);
        self.a.plus(d.scale(t))
    }

    /// Distance from `p` to the segment.
    pub fn dist(&self, p: Vec2) -> f64 {
        self.closest(p).dist(p)
    }

    /// `true` if the two segments intersect (touching counts).
    pub fn intersects(&self, o: &Segment) -> bool {
        let d1 = self.b.minus(self.a);
        let d2 = o.b.minus(o.a);
        let o1 = d1.cross(o.a.minus(self.a));
        let o2 = d1.cross(o.b.minus(self.a));
        let o3 = d2.cross(self.a.minus(o.a));
        let o4 = d2.cross(self.b.minus(o.a));
        if ((o1 > 0.0 && o2 < 0.0) || (o1 < 0.0 && o2 > 0.0))
            && ((o3 > 0.0 && o4 < 0.0) || (o3 < 0.0 && o4 > 0.0))
        {
            return true;
        }
        // A point touches a segment only if it is within 1e-12 of its line, |cross| / |d| <
        // 1e-12: the exact distance is computed only then (it is never smaller).
        let on = |cross: f64, d: Vec2, p: Vec2, s: &Segment| {
            cross.abs() <= 1e-12 * d.norm() && s.dist(p) < 1e-12
        };
        on(o1, d1, o.a, self)
            || on(o2, d1, o.b, self)
            || on(o3, d2, self.a, o)
            || on(o4, d2, self.b, o)
    }
}

/// A round obstacle (post, pillar, ball).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Circle {
    /// Centre.
    pub c: Vec2,
    /// Radius.
    pub r: f64,
}

/// A ray from `origin` along the unit vector `dir`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ray {
    /// Start point.
    pub origin: Vec2,
    /// Unit direction.
    pub dir: Vec2,
}

impl Ray {
    /// A ray from `origin` at angle `angle`.
    pub fn new(origin: Vec2, angle: f64) -> Self {
        Ray {
            origin,
            dir: Vec2::from_angle(angle),
        }
    }

    /// Distance along the ray to the segment, if it is hit (exact, parallel rays miss).
    pub fn hit_segment(&self, s: &Segment) -> Option<f64> {
        let e = s.b.minus(s.a);
        let den = self.dir.cross(e);
        if den == 0.0 {
            return None;
        }
        let w = s.a.minus(self.origin);
        let t = w.cross(e) / den;
        let u = w.cross(self.dir) / den;
        (t >= 0.0 && (0.0..=1.0).contains(&u)).then_some(t)
    }

    /// Distance along the ray to the circle's boundary, if it is hit (from outside: the near
    /// intersection; from inside: 0).
    pub fn hit_circle(&self, c: &Circle) -> Option<f64> {
        let m = self.origin.minus(c.c);
        let b = m.dot(self.dir);
        let cc = m.dot(m) - c.r * c.r;
        if cc <= 0.0 {
            return Some(0.0);
        }
        if b > 0.0 {
            return None;
        }
        let disc = b * b - cc;
        if disc < 0.0 {
            return None;
        }
        Some(-b - disc.sqrt())
    }
}

/// A planar sector: the points seen from `origin` at bearings between `lo` and `hi` (rad,
/// absolute, lo < hi, hi − lo < π). A sonar beam is one.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sector {
    /// Apex.
    pub origin: Vec2,
    /// Unit vector of the clockwise edge (bearing `lo`).
    pub right: Vec2,
    /// Unit vector of the counter-clockwise edge (bearing `hi`).
    pub left: Vec2,
    /// Unit vector of the bisector.
    pub mid: Vec2,
    /// cos of the half-angle.
    pub cos_half: f64,
}

impl Sector {
    /// The sector from `origin` between bearings `lo` and `hi` (hi − lo must lie in (0, π)).
    pub fn new(origin: Vec2, lo: f64, hi: f64) -> Self {
        Sector {
            origin,
            right: Vec2::from_angle(lo),
            left: Vec2::from_angle(hi),
            mid: Vec2::from_angle(0.5 * (lo + hi)),
            cos_half: (0.5 * (hi - lo)).cos(),
        }
    }

    /// `true` if the direction `v` (from the apex) lies inside the sector.
    pub fn contains_dir(&self, v: Vec2) -> bool {
        self.right.cross(v) >= 0.0 && v.cross(self.left) >= 0.0
    }

    /// Distance from the apex to the nearest point of the segment inside the sector, if any
    /// (exact: the part of the segment inside the sector is one interval of it, and the distance
    /// along a line is convex, so the nearest point is the foot of the perpendicular clamped to
    /// that interval).
    pub fn nearest_on_segment(&self, s: &Segment) -> Option<f64> {
        let a = s.a.minus(self.origin);
        let e = s.b.minus(s.a);
        // Inside ⇔ cross(right, a + t·e) ≥ 0 and cross(a + t·e, left) ≥ 0, both linear in t.
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (c, d) in [
            (self.right.cross(a), self.right.cross(e)),
            (a.cross(self.left), e.cross(self.left)),
        ] {
            // c + t·d ≥ 0.
            if d == 0.0 {
                if c < 0.0 {
                    return None;
                }
            } else if d > 0.0 {
                t0 = t0.max(-c / d);
            } else {
                t1 = t1.min(-c / d);
            }
        }
        if t0 > t1 {
            return None;
        }
        let ee = e.dot(e);
        let t = if ee > 0.0 {
            (-a.dot(e) / ee).clamp(t0, t1)
        } else {
            t0
        };
        Some(a.plus(e.scale(t)).norm())
    }

    /// Distance from the apex to the nearest point of the disk inside the sector, if any: the
    /// disk's nearest point when its centre's bearing is inside, else the nearer entry point of
    /// the two edges (the intersection of two convex sets is nearest on its boundary).
    pub fn nearest_on_circle(&self, c: &Circle) -> Option<f64> {
        let m = c.c.minus(self.origin);
        let dist = m.norm();
        if dist <= c.r {
            return Some(0.0);
        }
        if self.contains_dir(m) {
            return Some(dist - c.r);
        }
        let edge = |dir: Vec2| {
            Ray {
                origin: self.origin,
                dir,
            }
            .hit_circle(c)
        };
        match (edge(self.right), edge(self.left)) {
            (Some(x), Some(y)) => Some(x.min(y)),
            (x, y) => x.or(y),
        }
    }
}

/// An oriented rectangle (the robot's body).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// Centre.
    pub centre: Vec2,
    /// Heading of the length axis.
    pub heading: f64,
    /// Half length (along the heading).
    pub half_len: f64,
    /// Half width.
    pub half_wid: f64,
}

impl Rect {
    /// Corners, counter-clockwise from front-left.
    pub fn corners(&self) -> [Vec2; 4] {
        let f = Vec2::from_angle(self.heading);
        let l = Vec2::new(-f.y, f.x);
        let (a, b) = (f.scale(self.half_len), l.scale(self.half_wid));
        [
            self.centre.plus(a).plus(b),
            self.centre.minus(a).plus(b),
            self.centre.minus(a).minus(b),
            self.centre.plus(a).minus(b),
        ]
    }

    /// Edges as segments.
    pub fn edges(&self) -> [Segment; 4] {
        let c = self.corners();
        [0, 1, 2, 3].map(|i| Segment {
            a: c[i],
            b: c[(i + 1) % 4],
        })
    }

    /// `p` in the rectangle's own frame (x forward, y left).
    pub fn to_local(&self, p: Vec2) -> Vec2 {
        p.minus(self.centre).rotate(-self.heading)
    }

    /// `true` if `p` lies inside (or on) the rectangle.
    pub fn contains(&self, p: Vec2) -> bool {
        let q = self.to_local(p);
        q.x.abs() <= self.half_len && q.y.abs() <= self.half_wid
    }

    /// Closest point of the rectangle (solid) to `p`.
    pub fn closest(&self, p: Vec2) -> Vec2 {
        let q = self.to_local(p);
        let c = Vec2::new(
            q.x.clamp(-self.half_len, self.half_len),
            q.y.clamp(-self.half_wid, self.half_wid),
        );
        c.rotate(self.heading).plus(self.centre)
    }

    /// Distance from the centre to a corner: nothing farther from the centre touches it.
    pub fn circumradius(&self) -> f64 {
        (self.half_len * self.half_len + self.half_wid * self.half_wid).sqrt()
    }

    /// `true` if something at `dist` from the centre, with `margin` of its own (a radius or a
    /// clearance), cannot touch the rectangle: the cheap test before an exact one, with a
    /// slack far above rounding so that it never decides a case the exact test would not.
    pub fn out_of_reach(&self, dist: f64, margin: f64) -> bool {
        let reach = self.circumradius() + margin.max(0.0);
        dist > reach + 1e-9 * (1.0 + reach)
    }

    /// `true` if the rectangle overlaps the segment (with a clearance margin).
    pub fn overlaps_segment(&self, s: &Segment, margin: f64) -> bool {
        // A segment farther from the centre than the corners (plus the margin) cannot touch.
        if self.out_of_reach(s.dist(self.centre), margin) {
            return false;
        }
        if self.contains(s.a) || self.contains(s.b) {
            return true;
        }
        if self.edges().iter().any(|e| e.intersects(s)) {
            return true;
        }
        margin > 0.0 && self.corners().iter().any(|&c| s.dist(c) < margin)
    }

    /// `true` if the rectangle overlaps the circle.
    pub fn overlaps_circle(&self, c: &Circle) -> bool {
        if self.out_of_reach(self.centre.dist(c.c), c.r) {
            return false;
        }
        self.closest(c.c).dist(c.c) < c.r
    }
}

/// Wraps an angle to [−π, π).
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut x = (a + std::f64::consts::PI) % two_pi;
    if x < 0.0 {
        x += two_pi;
    }
    x - std::f64::consts::PI
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ray_hits_wall_ahead_and_at_an_angle() {
        let wall = Segment::new(2.0, -1.0, 2.0, 1.0);
        let r = Ray::new(Vec2::new(0.0, 0.0), 0.0);
        assert!((r.hit_segment(&wall).unwrap() - 2.0).abs() < 1e-12);
        let a = 0.3f64;
        let r = Ray::new(Vec2::new(0.0, 0.0), a);
        assert!((r.hit_segment(&wall).unwrap() - 2.0 / a.cos()).abs() < 1e-12);
        let away = Ray::new(Vec2::new(0.0, 0.0), std::f64::consts::PI);
        assert_eq!(away.hit_segment(&wall), None);
    }

    #[test]
    fn ray_hits_circle() {
        let c = Circle {
            c: Vec2::new(3.0, 0.0),
            r: 0.5,
        };
        let r = Ray::new(Vec2::new(0.0, 0.0), 0.0);
        assert!((r.hit_circle(&c).unwrap() - 2.5).abs() < 1e-12);
        let miss = Ray::new(Vec2::new(0.0, 0.0), 0.5);
        assert_eq!(miss.hit_circle(&c), None);
    }

    #[test]
    fn rectangle_overlaps() {
        let r = Rect {
            centre: Vec2::new(0.0, 0.0),
            heading: 0.3,
            half_len: 1.0,
            half_wid: 0.5,
        };
        assert!(r.overlaps_segment(&Segment::new(-5.0, 0.0, 5.0, 0.0), 0.0));
        assert!(!r.overlaps_segment(&Segment::new(-5.0, 3.0, 5.0, 3.0), 0.0));
        assert!(r.overlaps_circle(&Circle {
            c: Vec2::new(1.2, 0.3),
            r: 0.5
        }));
        // Near a corner (the farthest points from the centre, where the quick distance test
        // decides): a short segment across the corner's tip overlaps, one just past it does
        // not, and the margin reaches it.
        let c = r.corners()[0];
        let out = c.minus(r.centre).scale(1.0 / c.dist(r.centre));
        let tangent = Vec2::new(-out.y, out.x).scale(0.1);
        let across = |d: f64| {
            let p = c.plus(out.scale(d));
            Segment {
                a: p.minus(tangent),
                b: p.plus(tangent),
            }
        };
        assert!(r.overlaps_segment(&across(-1e-6), 0.0));
        assert!(!r.overlaps_segment(&across(1e-6), 0.0));
        assert!(r.overlaps_segment(&across(0.01), 0.02));
        assert!((wrap_angle(3.0 * std::f64::consts::PI) + std::f64::consts::PI).abs() < 1e-12);
    }
}
