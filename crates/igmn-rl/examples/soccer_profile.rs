//! Where a soccer decision's time goes: `perf record` or `valgrind --tool=callgrind` over this
//! program (the experiment's agent, `episodes` episodes of seed 0) attributes the instructions.
//! `cargo run --release -p igmn-rl --features experiments --example soccer_profile -- 10`;
//! `-- 10 paper` runs the paper's agent (eq. 5) instead, with the rule of the readings grid's
//! slowest soccer row (σ² = δ·range², χ² β 0.1, variance floor 1, 0.5 s decisions); `-- 10
//! preset` the paper's agent with the paper preset (0.5 s decisions). It prints a fingerprint
//! of the run's measures, the same before and after a change that should alter no result.

use igmn_core::{IgmnConfig, Novelty, Removal, Spread};
use igmn_rl::soccer::{IgmnSoccer, soccer_run};

fn main() {
    let mut args = std::env::args().skip(1);
    let episodes = args.next().and_then(|a| a.parse().ok()).unwrap_or(10);
    let agent = match args.next().as_deref() {
        Some("paper") => IgmnSoccer::paper(
            IgmnConfig::classic(Vec::new())
                .removal(Removal::Off)
                .spread(Spread::Variance)
                .variance_floor(1.0)
                .novelty(Novelty::ChiSquare { beta: 0.1 }),
            10,
        ),
        Some("preset") => IgmnSoccer::paper(IgmnConfig::paper(Vec::new()), 10),
        _ => IgmnSoccer::default(),
    };
    let run = soccer_run(&agent, 0, episodes, &|| {}).expect("a run");
    // A fingerprint of everything the run measured but its wall time, to check that a
    // refactor changed no result (FNV-1a over the Debug text of the episodes and the trace).
    let text = format!("{:?} {:?}", run.episodes, run.last_trace);
    let fingerprint = text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    });
    println!(
        "{} episodes, {} decisions, {} units, {:.0} µs per decision, results {fingerprint:016x}",
        episodes,
        run.decisions,
        run.units_added,
        run.wall_s * 1e6 / run.decisions as f64
    );
}
