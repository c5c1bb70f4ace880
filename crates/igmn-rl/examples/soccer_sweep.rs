//! A setting of the headline soccer agent on seeds other than the experiment's (0–29), for
//! choosing settings without looking at the seeds the report uses (docs/rl.md):
//! `cargo run --release -p igmn-rl --features experiments --example soccer_sweep -- EPISODES
//! FIRST_SEED SEEDS` prints, over the seeds (two threads), the mean ball–goal distance and goal
//! fraction (and the fraction of outs) of the first and last 50 episodes and the units added. Settings other than the
//! headline's come from the environment: `KAPPA` (the shaping's κ in seconds; `still` for
//! `IgmnSoccer::still_kappa` at the `GAMMA` given; without `KAPPA` κ stays the headline's
//! 9.74 s whatever `GAMMA` is), `Q_LO`/`Q_HI`, `DELTA`, `Q_DELTA`, `BETA`,
//! `HALFLIFE`, `EPSILON`, `N_STEP`, `GAMMA` (per second), `RECENCY` (the learning-rate
//! floor), `TARGET=q` (Q-learning targets), `BALL` (the robot–ball shaping term per metre,
//! `IgmnSoccer::ball_shaping`), `LEVELS` with `REFINE` (the search's grid per wheel and its
//! refinement rounds), `TAUGHT` (episodes the sonar chaser plays first while the agent learns,
//! `IgmnSoccer::taught_episodes`), `BEARING=0` (the agent sees the sonars only, not the goal's
//! bearing, `IgmnSoccer::goal_bearing`; `BEARING=odometry`: the bearing from dead reckoning),
//! `BEARING_DELTA` (the bearing's own δ, `IgmnSoccer::bearing_delta`), `SONAR_DELTAS` (eight
//! comma-separated δ, one per sonar, `IgmnSoccer::sonar_deltas`), `SUPPORT` (the search's
//! preference for known actions, `IgmnSoccer::support`).
//! With `PER_SEED` set it prints each seed's last 50 episodes
//! and its goals per 100 episodes too; with `CHASER` set it runs the sonar chaser on the
//! placements of the last 50 episodes instead. `PLACEMENTS=p` gives every run the ball
//! placements of run p (each exploring with its own seed), `EXPLORE=x` every run the
//! exploration seed x (each with its own placements): which of the two makes a run learn.

use igmn_core::Novelty;
use igmn_rl::experiments::on_two_threads;
use igmn_rl::soccer::{Baseline, IgmnSoccer, SoccerEpisode, baseline_run, soccer_run};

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
    if let (Some(l), Some(r)) = (num("LEVELS"), num("REFINE")) {
        s.actions = igmn_rl::soccer::SoccerActions::Search {
            levels: l as usize,
            refine: r as usize,
        };
    }
    if let Some(v) = num("RECENCY") {
        s.network = s.network.clone().recency(v);
    }
    if env("TARGET").as_deref() == Some("q") {
        s.target = igmn_rl::Target::QLearning;
    }
    if let Some(v) = num("TAUGHT") {
        s.taught_episodes = v as usize;
    }
    if let Some(v) = num("BALL") {
        s.ball_shaping = v;
    }
    if let Some(v) = num("BEARING_DELTA") {
        s.bearing_delta = Some(v);
    }
    if let Some(v) = num("EPS_FLOOR") {
        s.exploration_floor = v;
    }
    if let Some(v) = num("PERSIST") {
        s.persistence = v;
    }
    if let Some(v) = num("BALL_BEARING") {
        s.ball_bearing = Some(v);
    }
    if let Some(v) = num("SUPPORT") {
        s.support = v;
    }
    if let Some(v) = env("SONAR_DELTAS") {
        s.sonar_deltas = v.split(',').map(|x| x.parse().expect("numeric")).collect();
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
    match env("BEARING").as_deref() {
        Some("0") => s.goal_bearing = None,
        Some("odometry") => s.goal_bearing = Some(igmn_rl::soccer::GoalBearing::DeadReckoned),
        _ => {}
    }
    if let Some(v) = num("N_STEP") {
        s.n_step = v as usize;
    }
    let seeds: Vec<u64> = (first as u64..(first + count) as u64).collect();
    if env("CHASER").is_some() {
        // The sonar chaser on the same placements as the last 50 episodes.
        let w = 50.min(episodes);
        let eps = on_two_threads(&seeds, |k| {
            baseline_run(
                match num("CHASER").filter(|g| *g > 0.0) {
                    Some(gain) => Baseline::ScriptedBearing(gain),
                    None => Baseline::Scripted,
                },
                s.decision_steps,
                k,
                episodes - w..episodes,
            )
            .expect("a run")
        });
        let m = Measures::of(eps.iter().flatten());
        println!(
            "sonar chaser, seeds {first}–{}, episodes {}–{}: {:.2} m, {:.1} % goals",
            first + count - 1,
            episodes - w,
            episodes - 1,
            m.distance,
            m.percent(m.goals)
        );
        return;
    }
    // `PLACEMENTS=p`: every run places the balls as run p does and explores with its own seed;
    // `EXPLORE=x`: every run explores with seed x and places the balls as its own seed does.
    let (placements, explore) = (num("PLACEMENTS"), num("EXPLORE"));
    let runs = on_two_threads(&seeds, |k| {
        let mut s = s.clone();
        let mut run_seed = k;
        if let Some(p) = placements {
            s.exploration_seed = Some(k);
            run_seed = p as u64;
        }
        if let Some(x) = explore {
            s.exploration_seed = Some(x as u64);
        }
        soccer_run(&s, run_seed, episodes, &|| {}).expect("a run")
    });
    let w = 50.min(episodes);
    let over = |a: usize, b: usize| {
        let m = Measures::of(runs.iter().flat_map(|r| &r.episodes[a..b]));
        (m.distance, m.percent(m.goals), m.percent(m.outs))
    };
    if env("PER_SEED").is_some() {
        for (k, r) in seeds.iter().zip(&runs) {
            let m = Measures::of(&r.episodes[episodes - w..]);
            // Goals per block of 100 episodes: when a run starts to score.
            let blocks: Vec<String> = r
                .episodes
                .chunks(100)
                .map(|c| c.iter().filter(|e| e.goal).count().to_string())
                .collect();
            println!(
                "seed {k}: last {w} {:.2} m, {} goals, {} units; goals per 100: {}",
                m.distance,
                m.goals,
                r.units_added,
                blocks.join(" ")
            );
        }
    }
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

/// The mean ball–goal distance, the goals and the outs of a set of episodes.
struct Measures {
    distance: f64,
    goals: usize,
    outs: usize,
    n: usize,
}

impl Measures {
    fn of<'a>(episodes: impl IntoIterator<Item = &'a SoccerEpisode>) -> Self {
        let mut m = Measures {
            distance: 0.0,
            goals: 0,
            outs: 0,
            n: 0,
        };
        for e in episodes {
            m.distance += e.final_distance_m;
            m.goals += e.goal as usize;
            m.outs += e.out as usize;
            m.n += 1;
        }
        m.distance /= m.n as f64;
        m
    }
    fn percent(&self, count: usize) -> f64 {
        100.0 * count as f64 / self.n as f64
    }
}
