//! Where a soccer decision's time goes: `valgrind --tool=callgrind` over this program (the
//! experiment's agent, `episodes` episodes of seed 0) attributes the instructions.
//! `cargo run --release -p igmn-rl --features experiments --example soccer_profile -- 10`.

use igmn_rl::soccer::{IgmnSoccer, soccer_run};

fn main() {
    let episodes = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(10);
    let run = soccer_run(&IgmnSoccer::default(), 0, episodes, &|| {}).expect("a run");
    println!(
        "{} episodes, {} decisions, {} units, {:.0} µs per decision",
        episodes,
        run.decisions,
        run.units_added,
        run.wall_s * 1e6 / run.decisions as f64
    );
}
