//! A setting of the headline pendulum agent on a block of seeds other than the experiment's
//! (0–49), for choosing settings without looking at the seeds the report uses (docs/rl.md):
//! `cargo run --release -p igmn-rl --features experiments --example pendulum_sweep --
//! HALFLIFE DELTA N_STEP FIRST_SEED SEEDS` prints the mean t_up of the first 10 / 20 and last
//! 10 / 20 of 100 episodes over the seeds (two threads). Other settings come from the
//! environment: `EPS_MAX` (the Q error's ε_max), `RECENCY`, `EPSILON`, `LEVELS` with `REFINE`.

use igmn_rl::experiments::{IgmnPendulum, igmn_run, on_two_threads};

fn main() {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("numeric arguments"))
        .collect();
    let [halflife, delta, n_step, first, count] = args[..] else {
        eprintln!("usage: pendulum_sweep HALFLIFE DELTA N_STEP FIRST_SEED SEEDS");
        std::process::exit(2);
    };
    let mut s = IgmnPendulum::ours();
    s.exploration_halflife = Some(halflife);
    s.network = s.network.clone().delta(delta);
    s.n_step = n_step as usize;
    let env = |k: &str| {
        std::env::var(k)
            .ok()
            .map(|v| v.parse::<f64>().expect("numeric"))
    };
    if let Some(e) = env("EPS_MAX") {
        s.network = s
            .network
            .clone()
            .novelty(igmn_core::Novelty::ErrorDriven { eps_max: e });
    }
    if let Some(r) = env("RECENCY") {
        s.network = s.network.clone().recency(r);
    }
    if let Some(e) = env("EPSILON") {
        s.epsilon = e;
    }
    if let (Some(l), Some(r)) = (env("LEVELS"), env("REFINE")) {
        s.actions = igmn_rl::experiments::PendulumActions::Search {
            levels: l as usize,
            refine: r as usize,
        };
    }
    let seeds: Vec<u64> = (first as u64..(first + count) as u64).collect();
    let runs = on_two_threads(&seeds, |k| igmn_run(&s, k, 100).expect("a run").t_up);
    let m = |a: usize, b: usize| {
        runs.iter()
            .map(|r| r[a..b].iter().sum::<f64>() / (b - a) as f64)
            .sum::<f64>()
            / runs.len() as f64
    };
    println!(
        "half-life {halflife}, δ {delta}, {n_step}-step, seeds {first}–{}: t_up first 10 {:.2}, \
         first 20 {:.2}, last 10 {:.2}, last 20 {:.2} s",
        first + count - 1.0,
        m(0, 10),
        m(0, 20),
        m(90, 100),
        m(80, 100)
    );
}
