//! Worlds: wall segments and round obstacles, a start pose and a route that defines one lap.
//! Worlds are data (serde/JSON), so users can write their own; the builders make the paper's.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Result, SimError};
use crate::geometry::{Circle, Ray, Rect, Segment, Vec2};
use crate::robot::Pose;

/// A 2-D world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct World {
    /// Name, for reports.
    pub name: String,
    /// Walls (boxes are stored as their four sides).
    pub walls: Vec<Segment>,
    /// Round obstacles (posts, pillars).
    pub circles: Vec<Circle>,
    /// Where the robot starts.
    pub start: Pose,
    /// Checkpoints of one lap, in order; a lap visits them all and returns to the start.
    pub route: Vec<Vec2>,
}

/// Tracks progress along a world's route: checkpoints in order, then back to the start.
#[derive(Debug, Clone, PartialEq)]
pub struct LapTracker {
    targets: Vec<Vec2>,
    next: usize,
    radius: f64,
}

impl LapTracker {
    /// Checkpoints of `world` then its start, each reached within `radius` metres.
    pub fn new(world: &World, radius: f64) -> Self {
        let mut targets = world.route.clone();
        targets.push(world.start.pos());
        LapTracker {
            targets,
            next: 0,
            radius,
        }
    }
    /// Records the robot at `p`; returns `true` once the lap is complete.
    pub fn update(&mut self, p: Vec2) -> bool {
        if self.next < self.targets.len() && p.dist(self.targets[self.next]) < self.radius {
            self.next += 1;
        }
        self.done()
    }
    /// `true` when every checkpoint and the start have been reached in order.
    pub fn done(&self) -> bool {
        self.next == self.targets.len()
    }
    /// Checkpoints reached so far.
    pub fn reached(&self) -> usize {
        self.next
    }
}

impl World {
    /// An empty world.
    pub fn new(name: impl Into<String>, start: Pose) -> Self {
        World {
            name: name.into(),
            walls: Vec::new(),
            circles: Vec::new(),
            start,
            route: Vec::new(),
        }
    }

    /// Adds a wall from (x1, y1) to (x2, y2).
    pub fn wall(&mut self, x1: f64, y1: f64, x2: f64, y2: f64) -> &mut Self {
        self.walls.push(Segment::new(x1, y1, x2, y2));
        self
    }

    /// Adds a closed or open polyline of walls.
    pub fn polyline(&mut self, pts: &[(f64, f64)], closed: bool) -> &mut Self {
        for w in pts.windows(2) {
            self.wall(w[0].0, w[0].1, w[1].0, w[1].1);
        }
        if closed && pts.len() > 2 {
            let (a, b) = (pts[pts.len() - 1], pts[0]);
            self.wall(a.0, a.1, b.0, b.1);
        }
        self
    }

    /// Adds an axis-aligned box with corners (x1, y1), (x2, y2).
    pub fn rect(&mut self, x1: f64, y1: f64, x2: f64, y2: f64) -> &mut Self {
        self.polyline(&[(x1, y1), (x2, y1), (x2, y2), (x1, y2)], true)
    }

    /// Adds a round obstacle.
    pub fn circle(&mut self, x: f64, y: f64, r: f64) -> &mut Self {
        self.circles.push(Circle {
            c: Vec2::new(x, y),
            r,
        });
        self
    }

    /// Range along `ray` to the nearest wall, circle or `extra` circle, or `max_range`.
    pub fn cast(&self, ray: &Ray, max_range: f64, extra: &[Circle]) -> f64 {
        let mut best = max_range;
        for s in &self.walls {
            if let Some(t) = ray.hit_segment(s)
                && t < best
            {
                best = t;
            }
        }
        for c in self.circles.iter().chain(extra) {
            if let Some(t) = ray.hit_circle(c)
                && t < best
            {
                best = t;
            }
        }
        best
    }

    /// `true` if the rectangle overlaps any obstacle.
    pub fn collides(&self, body: &Rect, extra: &[Circle]) -> bool {
        self.walls.iter().any(|s| body.overlaps_segment(s, 0.0))
            || self
                .circles
                .iter()
                .chain(extra)
                .any(|c| body.overlaps_circle(c))
    }

    /// Checks every coordinate is finite and every radius positive.
    pub fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(SimError::InvalidWorld(format!("{}: {m}", self.name)));
        let fin = |v: Vec2| v.x.is_finite() && v.y.is_finite();
        if let Some(i) = self.walls.iter().position(|s| !fin(s.a) || !fin(s.b)) {
            return bad(format!("wall {i} has a non-finite end"));
        }
        if let Some(i) = self
            .circles
            .iter()
            .position(|c| !(fin(c.c) && c.r > 0.0 && c.r.is_finite()))
        {
            return bad(format!("circle {i} has a bad centre or radius"));
        }
        if !fin(self.start.pos()) || !self.start.theta.is_finite() {
            return bad("start pose is not finite".into());
        }
        if self.route.iter().any(|&p| !fin(p)) {
            return bad("a route point is not finite".into());
        }
        Ok(())
    }

    /// Reads a world from a JSON file, validated.
    pub fn load(path: impl AsRef<Path>) -> Result<World> {
        let path = path.as_ref();
        let io = |e: String| SimError::Io {
            path: path.display().to_string(),
            msg: e,
        };
        let text = std::fs::read_to_string(path).map_err(|e| io(e.to_string()))?;
        let w: World =
            serde_json::from_str(&text).map_err(|e| SimError::InvalidWorld(e.to_string()))?;
        w.validate()?;
        Ok(w)
    }

    /// Writes the world as JSON.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let text = serde_json::to_string_pretty(self).expect("worlds serialise");
        std::fs::write(path, text).map_err(|e| SimError::Io {
            path: path.display().to_string(),
            msg: e.to_string(),
        })
    }

    /// World (a) of the concept-formation experiment: six corridors, 2 m wide — four outer
    /// ones (a ring around a 24 × 14 m building) around two inner ones (a cross between four
    /// blocks). The robot starts in the south corridor heading east; the lap runs once around
    /// the outer corridors, counter-clockwise (outer wall on the robot's right).
    pub fn six_corridors() -> World {
        let mut w = World::new("six corridors", Pose::new(4.0, 1.0, 0.0));
        w.rect(0.0, 0.0, 24.0, 14.0);
        w.rect(2.0, 2.0, 11.0, 6.0);
        w.rect(13.0, 2.0, 22.0, 6.0);
        w.rect(2.0, 8.0, 11.0, 12.0);
        w.rect(13.0, 8.0, 22.0, 12.0);
        w.route = vec![
            Vec2::new(12.0, 1.0),
            Vec2::new(23.0, 7.0),
            Vec2::new(12.0, 13.0),
            Vec2::new(1.0, 7.0),
        ];
        w
    }

    /// World (b): two rooms of different size (10 × 8 m and 6 × 5 m) joined by a short
    /// corridor (3 m long, 2 m wide). The lap follows the right-hand wall through both rooms.
    pub fn two_rooms() -> World {
        let mut w = World::new("two rooms", Pose::new(3.0, 1.0, 0.0));
        w.polyline(
            &[
                (0.0, 0.0),
                (10.0, 0.0),
                (10.0, 2.5),
                (13.0, 2.5),
                (13.0, 1.0),
                (19.0, 1.0),
                (19.0, 6.0),
                (13.0, 6.0),
                (13.0, 4.5),
                (10.0, 4.5),
                (10.0, 8.0),
                (0.0, 8.0),
            ],
            true,
        );
        w.route = vec![
            Vec2::new(9.0, 1.0),
            Vec2::new(11.5, 3.5),
            Vec2::new(16.0, 2.0),
            Vec2::new(16.0, 5.0),
            Vec2::new(11.5, 3.5),
            Vec2::new(5.0, 7.0),
        ];
        w
    }

    /// World (c) of the mapping experiment: two 2.3 × 30 m corridors joined by two 2.3 × 10 m
    /// corridors (a 30 × 10 m ring), with door recesses, wall saliences and a few boxes
    /// (printers). The route runs once round the corridors' centre line, counter-clockwise.
    pub fn mapping_loop() -> World {
        let (lx, ly, c) = (30.0, 10.0, 2.3);
        let mut w = World::new("mapping loop", Pose::new(3.0, c / 2.0, 0.0));
        // Outer wall with door recesses (1 m wide, 0.25 m deep) on the long sides.
        let south_doors = [6.0, 14.0, 22.0];
        let north_doors = [9.0, 19.0];
        let recess = |w: &mut World, y: f64, dy: f64, xs: &[f64], from: f64, to: f64| {
            let mut x = from;
            for &d in xs {
                w.wall(x, y, d, y);
                w.polyline(
                    &[(d, y), (d, y + dy), (d + 1.0, y + dy), (d + 1.0, y)],
                    false,
                );
                x = d + 1.0;
            }
            w.wall(x, y, to, y);
        };
        recess(&mut w, 0.0, -0.25, &south_doors, 0.0, lx);
        recess(&mut w, ly, 0.25, &north_doors, 0.0, lx);
        w.wall(0.0, 0.0, 0.0, ly);
        w.wall(lx, 0.0, lx, ly);
        // Inner block, with two doors on its long sides too.
        let (ix1, iy1, ix2, iy2) = (c, c, lx - c, ly - c);
        recess(&mut w, iy1, 0.25, &[11.0], ix1, ix2);
        recess(&mut w, iy2, -0.25, &[17.0], ix1, ix2);
        w.wall(ix1, iy1, ix1, iy2);
        w.wall(ix2, iy1, ix2, iy2);
        // Saliences (pillars 0.3 × 0.2 m) on the walls, and two printers.
        w.rect(10.0, 0.0, 10.3, 0.2);
        w.rect(25.0, ly - 0.2, 25.3, ly);
        w.rect(lx - 0.2, 4.0, lx, 4.3);
        w.rect(16.0, iy1 - 0.2, 16.3, iy1);
        w.rect(27.0, 0.0, 27.6, 0.5);
        w.rect(4.0, ly - 0.5, 4.6, ly);
        let h = c / 2.0;
        w.route = vec![
            Vec2::new(lx - h, h),
            Vec2::new(lx - h, ly - h),
            Vec2::new(h, ly - h),
            Vec2::new(h, h),
        ];
        w
    }

    /// World (d): the robot-soccer field, 18 × 12 m centred on the origin, walls 1 m outside the
    /// field, goals 2 m wide on both short sides with posts of 12.5 cm diameter and a net 0.6 m
    /// deep. The robot starts at (−6, 0) facing the goal at x = +9.
    pub fn soccer_field() -> World {
        let mut w = World::new("soccer field", Pose::new(-6.0, 0.0, 0.0));
        w.rect(-10.0, -7.0, 10.0, 7.0);
        for s in [-1.0, 1.0] {
            let x = 9.0 * s;
            let back = 9.6 * s;
            w.polyline(&[(x, -1.0), (back, -1.0), (back, 1.0), (x, 1.0)], false);
            w.circle(x, -1.0, 0.0625);
            w.circle(x, 1.0, 0.0625);
        }
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builders_are_valid_and_starts_are_free() {
        for w in [
            World::six_corridors(),
            World::two_rooms(),
            World::mapping_loop(),
            World::soccer_field(),
        ] {
            w.validate().unwrap();
            let r = crate::robot::Robot::new(crate::robot::RobotParams::pioneer(), w.start, 0);
            assert!(!w.collides(&r.body(), &[]), "{}", w.name);
        }
    }

    #[test]
    fn json_round_trip() {
        let w = World::mapping_loop();
        let text = serde_json::to_string(&w).unwrap();
        let back: World = serde_json::from_str(&text).unwrap();
        assert_eq!(w, back);
    }
}
