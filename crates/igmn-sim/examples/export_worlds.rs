//! Writes the paper's four worlds as JSON into `datasets/worlds/`, as starting points for users'
//! own worlds (`World::load`). A test checks the shipped files still equal the builders.
//!
//! `cargo run -p igmn-sim --example export_worlds`

use igmn_sim::World;

fn main() -> Result<(), igmn_sim::SimError> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../datasets/worlds");
    for (file, w) in [
        ("six_corridors.json", World::six_corridors()),
        ("two_rooms.json", World::two_rooms()),
        ("mapping_loop.json", World::mapping_loop()),
        ("soccer_field.json", World::soccer_field()),
    ] {
        let path = format!("{dir}/{file}");
        w.save(&path)?;
        println!("wrote {path}");
    }
    Ok(())
}
