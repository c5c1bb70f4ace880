//! The mapping steps of `igmn map` on a CARMEN log, without the localisation: the IGMN map
//! (ε_max 0.01, local models of 10 scans) learned along the log's own corrected poses, and the
//! median and minimum time of a step (the local model's learning plus its merge) once the map
//! holds more than 500 components — for timing the learning alone, e.g. under
//! `valgrind --tool=callgrind`. `cargo run --release -p igmn-mapping --example map_steps --
//! datasets/carmen/seattle-corrected.log.gz [exact]` (`exact`: `Igmn::learn`, not
//! `learn_pruned`).
use igmn_mapping::{CarmenLog, MapperConfig, dead_reckoned_bounds, log_geometry, max_range_of};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: map_steps LOG [exact]")?;
    let exact = args.next().as_deref() == Some("exact");
    let log = CarmenLog::read(&path)?;
    let max = max_range_of(&log).map_or(f64::INFINITY, |r| r - 0.02);
    let geom = log_geometry(&log, std::f64::consts::PI, max)?;
    let mut cfg = MapperConfig::new(dead_reckoned_bounds(&log, &geom, 1.0)).eps_max(0.01);
    cfg.correct = false;
    cfg.prune = !exact;
    if std::env::var("PAR").is_ok() {
        cfg.network.parallelism = igmn_core::Parallelism::Parallel;
    }
    let mut mapper = igmn_mapping::Mapper::new(cfg)?;
    let (mut big, mut since) = (Vec::new(), 0.0);
    for s in &log.scans {
        let t = std::time::Instant::now();
        let stepped = mapper.add_scan(s.pose, &geom, &s.ranges)?.is_some();
        since += t.elapsed().as_secs_f64() * 1e3;
        if stepped {
            if mapper.global().len() > 500 {
                big.push(since);
            }
            since = 0.0;
        }
    }
    big.sort_by(f64::total_cmp);
    println!(
        "{} components; {} steps over 500: median {:.2} ms, min {:.2} ms",
        mapper.global().len(),
        big.len(),
        big.get(big.len() / 2).copied().unwrap_or(f64::NAN),
        big.first().copied().unwrap_or(f64::NAN),
    );
    Ok(())
}
