//! Recorded laps: the robot driven round a world's route by a controller, every step traced.
//! This is the data flow of the concept-formation and mapping experiments.

use crate::controllers::{WallFollower, WaypointFollower};
use crate::error::Result;
use crate::noise::Noise;
use crate::robot::{Robot, RobotParams};
use crate::sensors::{Laser, SonarArray};
use crate::trace::{Trace, TraceRow};
use crate::world::{LapTracker, World};

/// Which controller drives the lap.
#[derive(Debug, Clone)]
pub enum Driver {
    /// The sonar right-wall follower.
    WallFollower(WallFollower),
    /// The waypoint follower on the world's route, steering on the true pose.
    Waypoints {
        /// Cruise speed (m/s).
        speed: f64,
    },
}

/// Settings of a recorded lap.
#[derive(Debug, Clone)]
pub struct LapSettings {
    /// The controller.
    pub driver: Driver,
    /// Control and sensing period (s).
    pub dt: f64,
    /// Give up after this many steps.
    pub max_steps: usize,
    /// Distance at which a route checkpoint counts as reached (m).
    pub checkpoint_radius: f64,
    /// Seed of the odometry noise.
    pub odometry_seed: u64,
    /// Seed of the sensor noise.
    pub sensor_seed: u64,
    /// Record laser scans too.
    pub laser: bool,
    /// The robot (its odometry errors among its parameters; `RobotParams::pioneer()`).
    pub robot: RobotParams,
    /// The sonar ring (`SonarArray::pioneer()`; `with_specular` for specular walls).
    pub sonar: SonarArray,
}

impl LapSettings {
    /// The wall follower at 10 Hz, sonar only.
    pub fn wall_follower() -> Self {
        LapSettings {
            driver: Driver::WallFollower(WallFollower::new()),
            dt: 0.1,
            max_steps: 6000,
            checkpoint_radius: 1.5,
            odometry_seed: 1,
            sensor_seed: 2,
            laser: false,
            robot: RobotParams::pioneer(),
            sonar: SonarArray::pioneer(),
        }
    }
    /// The waypoint follower at 0.5 m/s and 10 Hz, with laser scans.
    pub fn waypoints() -> Self {
        LapSettings {
            driver: Driver::Waypoints { speed: 0.5 },
            dt: 0.1,
            max_steps: 6000,
            checkpoint_radius: 1.0,
            odometry_seed: 3,
            sensor_seed: 4,
            laser: true,
            robot: RobotParams::pioneer(),
            sonar: SonarArray::pioneer(),
        }
    }
}

/// A recorded lap.
#[derive(Debug, Clone)]
pub struct LapRecord {
    /// Every step: time, true and odometry pose, wheel speeds, sonar, laser.
    pub trace: Trace,
    /// The lap was completed before `max_steps`.
    pub complete: bool,
    /// Steps on which the body touched an obstacle.
    pub collisions: usize,
}

impl LapRecord {
    /// One line: completed or not, duration, collisions, final odometry error.
    pub fn summary(&self) -> String {
        let (t, err) = self
            .trace
            .rows
            .last()
            .map_or((0.0, 0.0), |r| (r.t, r.pose.pos().dist(r.odom.pos())));
        format!(
            "lap {} in {t:.0} s, {} collisions, final odometry error {err:.2} m",
            if self.complete {
                "complete"
            } else {
                "NOT complete"
            },
            self.collisions
        )
    }
}

/// Drives one lap of `world` and records it. The sonar reading of each row is the one the
/// controller acted on; wheel speeds are those it then applied.
pub fn record_lap(world: &World, s: &LapSettings) -> Result<LapRecord> {
    let sonar = &s.sonar;
    let laser = Laser::sick_lms200();
    let mut robot = Robot::new(s.robot, world.start, s.odometry_seed);
    let mut noise = Noise::new(s.sensor_seed);
    let mut tracker = LapTracker::new(world, s.checkpoint_radius);
    enum Active {
        Wall(WallFollower),
        Way(WaypointFollower),
    }
    let mut active = match &s.driver {
        Driver::WallFollower(c) => Active::Wall(*c),
        Driver::Waypoints { speed } => {
            Active::Way(WaypointFollower::new(world.route.clone(), *speed))
        }
    };
    let mut trace = Trace::new(sonar.len(), if s.laser { laser.beams } else { 0 });
    let mut collisions = 0;
    for step in 0..s.max_steps {
        let readings = sonar.scan(world, &robot.pose, &[], Some(&mut noise));
        let scan = if s.laser {
            laser.scan(world, &robot.pose, &[], Some(&mut noise))
        } else {
            Vec::new()
        };
        let (l, r) = match &mut active {
            Active::Wall(c) => c.command(&readings),
            Active::Way(w) => w.command(&robot.pose),
        };
        let info = robot.step(world, &[], l, r, s.dt)?;
        collisions += info.collided as usize;
        trace.push(TraceRow {
            t: (step + 1) as f64 * s.dt,
            pose: robot.pose,
            odom: robot.odom,
            wheels: info.wheels,
            sonar: readings,
            laser: scan,
        })?;
        if tracker.update(robot.pose.pos()) {
            return Ok(LapRecord {
                trace,
                complete: true,
                collisions,
            });
        }
    }
    Ok(LapRecord {
        trace,
        complete: false,
        collisions,
    })
}
