//! What the soccer agent has learned: trains the experiment's agent (`IgmnSoccer::ours`, seed 0)
//! for `episodes` episodes, then (1) recalls Q̂ on the 3 × 3 wheel-speed grid at the states a
//! scripted sonar chaser meets in three other placements — how much Q̂ differs between actions,
//! how far it is from a plane in (left, right) and which action is greedy — and (2) plays eight
//! more placements greedily (ε = 0) and measures the robot's path length, its net displacement
//! and how near it came to the ball.
//! `cargo run --release -p igmn-rl --features experiments --example soccer_greedy -- 300`
//! (`-- 300 0` without the shaping).

use igmn_rl::experiments::episode_seed;
use igmn_rl::soccer::{IgmnSoccer, SonarChaser, soccer_episode};
use igmn_rl::{Environment, Exploration, Learner, RlError};

fn main() -> Result<(), RlError> {
    let mut args = std::env::args().skip(1);
    let episodes: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(300);
    let mut s = IgmnSoccer::ours();
    if let Some(k) = args.next().and_then(|a| a.parse().ok()) {
        s.shaping = k;
    }
    let mut task = s.task();
    let mut agent = s.agent(&task, 0)?;
    let mut last = Vec::new();
    for ep in 0..episodes {
        let e = soccer_episode(&mut task, &mut agent, episode_seed(0, ep))?;
        last.push(e.final_distance_m);
    }
    let tail = &last[last.len().saturating_sub(50)..];
    println!(
        "{episodes} episodes (shaping κ {} s): {} units, ball–goal distance over the last {} {:.2} m",
        s.shaping,
        agent.network().len(),
        tail.len(),
        tail.iter().sum::<f64>() / tail.len().max(1) as f64
    );

    // (1) Q̂ over the wheel-speed grid at the chaser's states.
    let mut plain = IgmnSoccer::ours().task();
    let v = plain.action_bounds()[0].1;
    let mut states = Vec::new();
    for ep in 0..3 {
        let mut chaser = SonarChaser::new(v);
        let mut obs = plain.reset(episode_seed(99, ep));
        let mut a = chaser.start(&obs)?;
        for _ in 0..200 {
            states.push(obs.clone());
            let step = plain.step(&a)?;
            obs = step.observation.clone();
            match chaser.observe(&obs, &a, &step)? {
                Some(next) => a = next,
                None => break,
            }
        }
    }
    let lv = [-v, 0.0, v];
    let grid: Vec<[f64; 2]> = lv
        .iter()
        .flat_map(|&l| lv.iter().map(move |&r| [l, r]))
        .collect();
    let (mut spread, mut off_plane) = (Vec::new(), Vec::new());
    let mut greedy = [0usize; 9];
    for st in &states {
        let q: Vec<f64> = grid
            .iter()
            .map(|a| agent.q(st, a))
            .collect::<Result<_, _>>()?;
        let (lo, hi) = q
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        spread.push(hi - lo);
        // The least-squares plane q ≈ c + α·left + β·right over the symmetric grid.
        let c = q.iter().sum::<f64>() / 9.0;
        let alpha = grid.iter().zip(&q).map(|(a, q)| a[0] * q).sum::<f64>() / (6.0 * v * v);
        let beta = grid.iter().zip(&q).map(|(a, q)| a[1] * q).sum::<f64>() / (6.0 * v * v);
        let worst = grid
            .iter()
            .zip(&q)
            .map(|(a, q)| (q - (c + alpha * a[0] + beta * a[1])).abs())
            .fold(0.0, f64::max);
        off_plane.push(worst);
        greedy[q
            .iter()
            .enumerate()
            .fold(0, |b, (i, &x)| if x > q[b] { i } else { b })] += 1;
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "Q̂ at {} states of a sonar chaser: median spread over the 9 actions {:.3}, median largest \
         distance from the best plane in (left, right) {:.4}",
        states.len(),
        median(&mut spread),
        median(&mut off_plane)
    );
    let names = |i: usize| format!("({:+.1}, {:+.1})", grid[i][0], grid[i][1]);
    let mut ranked: Vec<usize> = (0..9).collect();
    ranked.sort_by_key(|&i| std::cmp::Reverse(greedy[i]));
    let top: Vec<String> = ranked
        .iter()
        .take(4)
        .map(|&i| format!("{} {}", names(i), greedy[i]))
        .collect();
    println!(
        "greedy action (left, right m/s), states: {}",
        top.join(", ")
    );

    // (2) Greedy play.
    agent.set_exploration(Exploration::EpsilonGreedy(0.0));
    task.trace = Some(Vec::new());
    let dist = |p: [f64; 2], q: [f64; 2]| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
    for ep in 0..8 {
        let e = soccer_episode(&mut task, &mut agent, episode_seed(7, ep))?;
        let t = task.trace.as_ref().expect("traced");
        let path: f64 = t
            .windows(2)
            .map(|w| dist([w[0][0], w[0][1]], [w[1][0], w[1][1]]))
            .sum();
        let (first, end) = (t[0], t[t.len() - 1]);
        let nearest = t
            .iter()
            .map(|r| dist([r[0], r[1]], [r[2], r[3]]))
            .fold(f64::MAX, f64::min);
        println!(
            "greedy placement {ep}: robot path {path:5.1} m, {:4.1} m from its start at the end; \
             nearest the ball {nearest:.2} m; ball–goal {:.2} m{}",
            dist([first[0], first[1]], [end[0], end[1]]),
            e.final_distance_m,
            if e.goal { " (goal)" } else { "" }
        );
    }
    Ok(())
}
