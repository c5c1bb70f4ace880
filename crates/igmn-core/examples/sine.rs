//! Learns y = sin(x) from one pass over 2,000 noise-free samples, then recalls y from x.
//!
//! `cargo run --release -p igmn-core --example sine`

use igmn_core::{Igmn, IgmnConfig, Region};

fn main() -> Result<(), igmn_core::IgmnError> {
    let pi = std::f64::consts::PI;
    let config = IgmnConfig::new(vec![
        Region::uniform("x", 1, -pi, pi),
        Region::uniform("y", 1, -1.0, 1.0),
    ]);
    let mut net = Igmn::new(config)?;
    // A deterministic shuffle of a uniform grid: x = -π + 2π·((i·7919) mod n)/n.
    let n = 2000;
    let start = std::time::Instant::now();
    for i in 0..n {
        let x = -pi + 2.0 * pi * ((i * 7919) % n) as f64 / n as f64;
        net.learn(&[x, x.sin()])?;
    }
    let learn_time = start.elapsed();
    let mut sq = 0.0;
    let m = 1000;
    println!("{:>8} {:>9} {:>9} {:>9}", "x", "sin x", "recalled", "std");
    for i in 0..m {
        let x = -pi + 2.0 * pi * (i as f64 + 0.5) / m as f64;
        let est = net.recall(&["x"], &[x], &["y"])?;
        sq += (est.mean[0] - x.sin()).powi(2);
        if i % 100 == 50 {
            println!(
                "{x:8.3} {:9.4} {:9.4} {:9.4}",
                x.sin(),
                est.mean[0],
                est.std_dev()[0]
            );
        }
    }
    let rmse = (sq / m as f64).sqrt();
    println!(
        "\n{} components after {n} samples ({:.1} µs per sample); recall RMSE {rmse:.4} \
         (range of sin is 2)",
        net.len(),
        learn_time.as_secs_f64() * 1e6 / n as f64
    );
    Ok(())
}
