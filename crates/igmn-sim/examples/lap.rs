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
        println!("{}: {}", world.name, lap.summary());
    }
    Ok(())
}
