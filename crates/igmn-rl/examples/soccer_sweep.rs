//! A setting of the headline soccer agent on seeds other than the experiment's (0–29), for
//! choosing settings without looking at the seeds the report uses (docs/rl.md):
//! `cargo run --release -p igmn-rl --features experiments --example soccer_sweep -- EPISODES
//! FIRST_SEED SEEDS` prints, over the seeds (two threads), the mean ball–goal distance and goal
//! fraction (and the fraction of outs) of the first and last 50 episodes and the units added. Settings other than the
//! headline's come from the environment: `KAPPA` (the shaping's κ in seconds; `still` for
//! `IgmnSoccer::still_kappa` at the `GAMMA` given; without `KAPPA` κ stays the headline's
//! 9.74 s whatever `GAMMA` is), `Q_LO`/`Q_HI`, `DELTA`, `Q_DELTA`, `BETA`,
//! `HALFLIFE`, `EPSILON`, `N_STEP`, `GAMMA` (per second).

use igmn_core::Novelty;
use igmn_rl::experiments::on_two_threads;
use igmn_rl::soccer::{IgmnSoccer, soccer_run};

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("integer arguments"))
        .collect();
    let [episodes, first, count] = args[..] else {
        eprintln!("usage: soccer_sweep EPISODES FIRST_SEED SEEDS");
        std::process::exit(2);
    };
    let env = |k: &str| std::env::var(k).ok();
    let num = |k: &str| env(k).map(|v| v.parse::<f64>().expect("numeric"));
    let mut s = IgmnSoccer::ours();
    if let Some(v) = num("GAMMA") {
        s.gamma_per_s = v;
    }
    match env("KAPPA").as_deref() {
        Some("still") => s.shaping = s.still_kappa(),
        Some(k) => s.shaping = k.parse().expect("numeric"),
        None => {}
    }
    if let Some(v) = num("Q_LO") {
        s.q.0 = v;
    }
    if let Some(v) = num("Q_HI") {
        s.q.1 = v;
    }
    if let Some(v) = num("DELTA") {
        s.network = s.network.clone().delta(v);
    }
    if let Some(v) = num("Q_DELTA") {
        s.q_delta = Some(v);
    }
    if let Some(v) = num("BETA") {
        s.network = s.network.clone().novelty(Novelty::ChiSquare { beta: v });
    }
    if let Some(v) = num("HALFLIFE") {
        s.exploration_halflife = Some(v);
    }
    if let Some(v) = num("EPSILON") {
        s.epsilon = v;
    }
    if let Some(v) = num("N_STEP") {
        s.n_step = v as usize;
    }
    let seeds: Vec<u64> = (first as u64..(first + count) as u64).collect();
    let runs = on_two_threads(&seeds, |k| {
        soccer_run(&s, k, episodes, &|| {}).expect("a run")
    });
    let w = 50.min(episodes);
    let over = |a: usize, b: usize| {
        let (mut d, mut g, mut o, mut n) = (0.0, 0.0, 0.0, 0.0);
        for r in &runs {
            for e in &r.episodes[a..b] {
                d += e.final_distance_m;
                g += e.goal as u8 as f64;
                // An episode that ended before t_max without a goal ended with an out.
                o += (!e.goal && e.length_s < 300.0 - 1e-6) as u8 as f64;
                n += 1.0;
            }
        }
        (d / n, 100.0 * g / n, 100.0 * o / n)
    };
    let (d0, g0, o0) = over(0, w);
    let (d1, g1, o1) = over(episodes - w, episodes);
    let units = runs.iter().map(|r| r.units_added as f64).sum::<f64>() / runs.len() as f64;
    println!(
        "κ {:.2} s, q {:?}, δ {}, {episodes} episodes, seeds {first}–{}: first {w} {d0:.2} m \
         {g0:.1} % goals {o0:.1} % outs, last {w} {d1:.2} m {g1:.1} % goals {o1:.1} % outs, \
         {units:.1} units",
        s.shaping,
        s.q,
        s.network.delta,
        first + count - 1
    );
}
