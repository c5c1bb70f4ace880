//! Controllers: a sonar-driven right-wall follower and a waypoint follower.

use serde::{Deserialize, Serialize};

use crate::geometry::{Vec2, wrap_angle};
use crate::robot::Pose;

/// A reactive right-hand wall follower on the eight Pioneer sonars (left to right: ±90°, ±50°,
/// ±30°, ±10°). It keeps the right wall at `distance`, turns left when something is ahead, and
/// turns right round the end of a wall it loses. Returns wheel speeds (left, right).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WallFollower {
    /// Cruise speed (m/s).
    pub speed: f64,
    /// Wanted distance to the right wall (m).
    pub distance: f64,
    /// Distance ahead at which the robot turns left (m).
    pub front_stop: f64,
    /// Right-side range beyond which the wall counts as lost (m).
    pub lost: f64,
    /// Gain on the distance error (rad/s per m).
    pub k_dist: f64,
    /// Gain on the wall-angle estimate (rad/s per m).
    pub k_angle: f64,
    /// Wheel base of the robot (m).
    pub wheel_base: f64,
    /// Bearing (rad, from the heading, positive) at which the −50° sonar's cone meets a wall
    /// parallel to the robot: the cone edge nearest the perpendicular, 50° + the cone's
    /// half-angle (65° for the ±15° Pioneer cones). The wall's distance is estimated as
    /// reading × sin(this).
    pub diag_bearing: f64,
}

impl WallFollower {
    /// Settings for 2 m corridors and rooms, Pioneer wheel base.
    pub fn new() -> Self {
        WallFollower {
            speed: 0.4,
            distance: 1.0,
            front_stop: 1.1,
            lost: 1.8,
            k_dist: 1.2,
            k_angle: 1.5,
            wheel_base: 0.33,
            diag_bearing: 65f64.to_radians(),
        }
    }

    /// Wheel speeds for one sonar scan (8 readings, left to right).
    pub fn command(&self, s: &[f64]) -> (f64, f64) {
        let front = s[3].min(s[4]);
        let front_right = s[5];
        let right = s[7];
        let diag = s[6];
        let sin_diag = self.diag_bearing.sin();
        let (v, w) = if front < self.front_stop || front_right < 0.75 * self.front_stop {
            // Something ahead: slow down and turn left on the spot-ish.
            (0.1 * self.speed, 1.0)
        } else if right > self.lost && diag * sin_diag > self.lost {
            // The wall ended on the right: curve round its end.
            (self.speed, -self.speed / (self.distance + 0.2))
        } else {
            let r = right.min(diag * sin_diag);
            let w = self.k_dist * (self.distance - r) + self.k_angle * (right - diag * sin_diag);
            (self.speed, w.clamp(-1.0, 1.0))
        };
        let h = 0.5 * self.wheel_base * w;
        (v - h, v + h)
    }
}

impl Default for WallFollower {
    fn default() -> Self {
        WallFollower::new()
    }
}

/// Pure-pursuit waypoint follower over a closed route.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaypointFollower {
    /// Waypoints in order.
    pub waypoints: Vec<Vec2>,
    /// Index of the waypoint being driven to.
    pub next: usize,
    /// Cruise speed (m/s).
    pub speed: f64,
    /// Distance at which a waypoint counts as reached (m).
    pub reach: f64,
    /// Wheel base (m).
    pub wheel_base: f64,
    /// Laps completed.
    pub laps: usize,
}

impl WaypointFollower {
    /// Follows `waypoints` (then back to the first) at `speed`.
    pub fn new(waypoints: Vec<Vec2>, speed: f64) -> Self {
        WaypointFollower {
            waypoints,
            next: 0,
            speed,
            reach: 0.6,
            wheel_base: 0.33,
            laps: 0,
        }
    }

    /// Wheel speeds (left, right) from the pose the controller believes in.
    pub fn command(&mut self, pose: &Pose) -> (f64, f64) {
        if self.waypoints.is_empty() {
            return (0.0, 0.0);
        }
        if pose.pos().dist(self.waypoints[self.next]) < self.reach {
            self.next += 1;
            if self.next == self.waypoints.len() {
                self.next = 0;
                self.laps += 1;
            }
        }
        let t = self.waypoints[self.next].minus(pose.pos());
        let err = wrap_angle(t.y.atan2(t.x) - pose.theta);
        let w = (2.0 * err).clamp(-1.2, 1.2);
        // Slow down for sharp turns so the robot pivots inside corridors.
        let v = self.speed * (1.0 - (err.abs() / 1.2).min(1.0)).max(0.05);
        let h = 0.5 * self.wheel_base * w;
        (v - h, v + h)
    }
}
