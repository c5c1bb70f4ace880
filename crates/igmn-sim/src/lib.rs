//! # igmn-sim — a deterministic 2-D simulator for the IGMN experiments
//!
//! The paper's experiments ran on a Pioneer 3-DX in the ARCOS simulator, an ODE robot-soccer
//! world and a SICK laser. This crate replaces them with a small, exact, seeded simulator:
//! worlds of wall segments and circles ([`World`], with builders for the paper's four worlds),
//! a differential-drive robot with collisions and drifting odometry ([`Robot`]), sonar and laser
//! ray casting ([`SonarArray`], [`Laser`]), a wall follower and a waypoint follower, the pendulum
//! swing-up ([`Pendulum`]) and the soccer task ([`Soccer`]) behind one RL interface
//! ([`Environment`]), and CSV recording of runs ([`Trace`]). It knows nothing of igmn-core.
//!
//! ```
//! use igmn_sim::{Robot, RobotParams, SonarArray, WallFollower, World};
//!
//! let world = World::six_corridors();
//! let sonar = SonarArray::pioneer();
//! let mut robot = Robot::new(RobotParams::pioneer(), world.start, 7);
//! let control = WallFollower::new();
//! for _ in 0..100 {
//!     let s = sonar.scan(&world, &robot.pose, &[], None);
//!     let (left, right) = control.command(&s);
//!     let step = robot.step(&world, &[], left, right, 0.1)?;
//!     assert!(!step.collided);
//! }
//! assert!(robot.pose.x > 6.0); // it drove east along the south corridor
//! # Ok::<(), igmn_sim::SimError>(())
//! ```

pub mod controllers;
pub mod env;
pub mod error;
pub mod geometry;
pub mod laps;
pub mod noise;
pub mod pendulum;
pub mod robot;
pub mod sensors;
pub mod soccer;
pub mod trace;
pub mod world;

pub use controllers::{WallFollower, WaypointFollower};
pub use env::{Environment, Step};
pub use error::{Result, SimError};
pub use geometry::{Circle, Ray, Rect, Sector, Segment, Vec2};
pub use laps::{Driver, LapRecord, LapSettings, record_lap};
pub use noise::Noise;
pub use pendulum::{Pendulum, PendulumParams};
pub use robot::{OdometryErrors, Pose, Robot, RobotParams, StepInfo};
pub use sensors::{Laser, SonarArray};
pub use soccer::{Ball, Outcome, SOCCER_WHEEL_SPEED, ScriptedPlayer, Soccer, SoccerParams};
pub use trace::{Trace, TraceRow};
pub use world::{LapTracker, World};
