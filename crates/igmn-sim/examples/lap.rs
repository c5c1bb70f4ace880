//! Records one lap of worlds (a) and (b) with the wall follower and of the mapping loop with the
//! waypoint follower, and reports it.
//!
//! `cargo run --release -p igmn-sim --example lap`

use igmn_sim::{LapSettings, World, record_lap};

fn main() -> Result<(), igmn_sim::SimError> {
    for (world, settings) in [
        (World::six_corridors(), LapSettings::wall_follower()),
        (World::two_rooms(), LapSettings::wall_follower()),
        (World::mapping_loop(), LapSettings::waypoints()),
    ] {
        let lap = record_lap(&world, &settings)?;
        let last = lap.trace.rows.last().expect("at least one step");
        println!(
            "{}: lap {} after {:.0} s, {} collisions, odometry error {:.2} m",
            world.name,
            if lap.complete {
                "complete"
            } else {
                "NOT complete"
            },
            last.t,
            lap.collisions,
            last.pose.pos().dist(last.odom.pos())
        );
    }
    Ok(())
}
