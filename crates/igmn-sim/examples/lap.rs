//! Drives the wall follower round worlds (a) and (b) and reports the lap.
//!
//! `cargo run --release -p igmn-sim --example lap`

use igmn_sim::{LapTracker, Noise, Robot, RobotParams, SonarArray, WallFollower, World};

fn main() -> Result<(), igmn_sim::SimError> {
    for world in [World::six_corridors(), World::two_rooms()] {
        let sonar = SonarArray::pioneer();
        let mut robot = Robot::new(RobotParams::pioneer(), world.start, 1);
        let mut noise = Noise::new(2);
        let control = WallFollower::new();
        let mut lap = LapTracker::new(&world, 1.5);
        let (mut collisions, mut steps) = (0, 0);
        let dt = 0.1;
        while steps < 20_000 && !lap.done() {
            let s = sonar.scan(&world, &robot.pose, &[], Some(&mut noise));
            let (l, r) = control.command(&s);
            collisions += robot.step(&world, &[], l, r, dt)?.collided as usize;
            // Leave the start area before the final checkpoint (the start) can count.
            lap.update(robot.pose.pos());
            steps += 1;
            if steps % 200 == 0 && std::env::var("VERBOSE").is_ok() {
                println!(
                    "  t {:6.1} pose ({:6.2}, {:6.2}, {:5.2}) reached {}",
                    steps as f64 * dt,
                    robot.pose.x,
                    robot.pose.y,
                    robot.pose.theta,
                    lap.reached()
                );
            }
        }
        println!(
            "{}: lap {} after {:.0} s, checkpoints {} , collisions {collisions}, odometry error {:.2} m",
            world.name,
            if lap.done() {
                "complete"
            } else {
                "NOT complete"
            },
            steps as f64 * dt,
            lap.reached(),
            robot.pose.pos().dist(robot.odom.pos())
        );
    }
    Ok(())
}
