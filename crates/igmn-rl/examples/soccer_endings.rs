//! How the headline soccer agent's episodes end: trains `IgmnSoccer::ours()` on seeds
//! `FIRST..FIRST+COUNT` for `EPISODES` episodes each (as `soccer_sweep` does), traces the last
//! 50 episodes of each run and sorts them into goals, outs over the goal line beside the
//! mouth, outs over a side line or the own line, and timeouts; for the timeouts, how much of
//! the episode the robot spent at the ball, how far the ball moved in its last 100 s, and where
//! it lay at the end; whether the robot saw the ball (the noise-free sonars), and how often it
//! dithered (came back within 5 cm of where it stood two decisions before while the ball lay
//! still). `TRACES=DIR` writes each traced episode as `DIR/SEED-EPISODE-ENDING.csv` (robot x, y,
//! ball x, y per decision, and whether the sonars saw the ball).
//! `cargo run --release -p igmn-rl --features experiments --example soccer_endings -- 1000 1000 16`

use igmn_rl::experiments::{episode_seed, on_two_threads};
use igmn_rl::soccer::{IgmnSoccer, SoccerTask};
use igmn_rl::{Environment, RlError, Step, run_episode};

/// The task, counting the decisions after which the noise-free sonars see the ball.
struct Watched<'a> {
    task: &'a mut SoccerTask,
    seen: Vec<bool>,
}

impl Environment for Watched<'_> {
    fn observation_dim(&self) -> usize {
        self.task.observation_dim()
    }
    fn action_dim(&self) -> usize {
        self.task.action_dim()
    }
    fn action_bounds(&self) -> Vec<(f64, f64)> {
        self.task.action_bounds()
    }
    fn reset(&mut self, seed: u64) -> Vec<f64> {
        self.seen.clear();
        self.task.reset(seed)
    }
    fn step(&mut self, action: &[f64]) -> Result<Step, RlError> {
        let s = self.task.step(action)?;
        self.seen.push(self.task.game.ball_in_view());
        Ok(s)
    }
}

/// The distance between (ax, ay) and (bx, by).
fn dist(ax: f64, ay: f64, bx: f64, by: f64) -> f64 {
    ((ax - bx).powi(2) + (ay - by).powi(2)).sqrt()
}

/// One traced episode's ending and what the trace shows.
struct Ending {
    kind: &'static str,
    contact: f64,
    ball_moved_last100: f64,
    robot_moved_last100: f64,
    ball_end: [f64; 2],
    behind: bool,
    seen: f64,
    seen_last100: f64,
    dither_last100: f64,
    near_line: bool,
}

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("integer arguments"))
        .collect();
    let [episodes, first, count] = args[..] else {
        eprintln!("usage: soccer_endings EPISODES FIRST_SEED SEEDS");
        std::process::exit(2);
    };
    let s = IgmnSoccer::ours();
    let seeds: Vec<u64> = (first as u64..(first + count) as u64).collect();
    let runs = on_two_threads(&seeds, |seed| {
        let mut task = s.task();
        let mut agent = s.agent(&task, seed).expect("an agent");
        let mut ends = Vec::new();
        for ep in 0..episodes {
            let traced = ep + 50 >= episodes;
            task.trace = traced.then(Vec::new);
            let mut w = Watched {
                task: &mut task,
                seen: Vec::new(),
            };
            run_episode(
                &mut w,
                &mut agent,
                episode_seed(seed, ep),
                usize::MAX,
                |_| {},
            )
            .expect("ep");
            let seen = std::mem::take(&mut w.seen);
            if !traced {
                continue;
            }
            let g = &task.game;
            let (goal, out) = (
                g.outcome == igmn_sim::soccer::Outcome::Goal,
                g.outcome == igmn_sim::soccer::Outcome::Out,
            );
            let frac = |v: &[bool]| v.iter().filter(|&&b| b).count() as f64 / v.len().max(1) as f64;
            let line = 0.5 * g.params.field_length;
            let t = task.trace.take().expect("traced");
            let last = t[t.len() - 1];
            let kind = if goal {
                "goal"
            } else if out {
                if last[2] > line - 0.1 {
                    "out over the goal line"
                } else {
                    "out over a side or own line"
                }
            } else {
                "timeout"
            };
            if let Ok(dir) = std::env::var("TRACES") {
                let rows: Vec<String> = t
                    .iter()
                    .zip(std::iter::once(&true).chain(&seen))
                    .map(|(p, v)| format!("{},{},{},{},{}", p[0], p[1], p[2], p[3], u8::from(*v)))
                    .collect();
                let tag = if out { "out" } else { kind };
                let name = format!("{dir}/{seed}-{ep}-{tag}.csv");
                std::fs::write(name, rows.join("\n")).expect("a trace file");
            }
            // Decisions of 0.5 s: the last 100 s are the last 200 rows.
            let from = t.len().saturating_sub(200);
            let moved = |i: usize, j: usize| {
                t[from..]
                    .windows(2)
                    .map(|w| dist(w[1][i], w[1][j], w[0][i], w[0][j]))
                    .sum::<f64>()
            };
            ends.push(Ending {
                kind,
                contact: t
                    .iter()
                    .filter(|p| dist(p[0], p[1], p[2], p[3]) < 0.5)
                    .count() as f64
                    / t.len() as f64,
                ball_moved_last100: moved(2, 3),
                robot_moved_last100: moved(0, 1),
                ball_end: [last[2], last[3]],
                behind: last[0] > last[2],
                seen: frac(&seen),
                seen_last100: frac(&seen[seen.len().saturating_sub(200)..]),
                dither_last100: frac(
                    &t[from..]
                        .windows(3)
                        .map(|w| {
                            let back = dist(w[2][0], w[2][1], w[0][0], w[0][1]);
                            let still = w[2][2] == w[0][2] && w[2][3] == w[0][3];
                            back < 0.05 && still
                        })
                        .collect::<Vec<_>>(),
                ),
                near_line: last[2] > line - 1.5,
            });
        }
        ends
    });
    let all: Vec<&Ending> = runs.iter().flatten().collect();
    let n = all.len() as f64;
    for kind in [
        "goal",
        "out over the goal line",
        "out over a side or own line",
        "timeout",
    ] {
        let of: Vec<&&Ending> = all.iter().filter(|e| e.kind == kind).collect();
        let k = of.len() as f64;
        let mean = |f: &dyn Fn(&Ending) -> f64| of.iter().map(|e| f(e)).sum::<f64>() / k.max(1.0);
        println!(
            "{kind:<28} {:5.1} % | at the ball {:4.0} % of the episode | last 100 s: ball moved {:5.1} m, robot {:5.1} m | ball ends at x {:+5.1}, |y| {:4.1}; robot nearer the goal than the ball {:4.0} % | ball in view {:4.0} % of decisions, {:4.0} % of the last 100 s | dithering {:4.0} % of the last 100 s | ball within 1.5 m of the goal line {:4.0} %",
            100.0 * k / n,
            100.0 * mean(&|e| e.contact),
            mean(&|e| e.ball_moved_last100),
            mean(&|e| e.robot_moved_last100),
            mean(&|e| e.ball_end[0]),
            mean(&|e| e.ball_end[1].abs()),
            100.0 * mean(&|e| f64::from(u8::from(e.behind))),
            100.0 * mean(&|e| e.seen),
            100.0 * mean(&|e| e.seen_last100),
            100.0 * mean(&|e| e.dither_last100),
            100.0 * mean(&|e| f64::from(u8::from(e.near_line))),
        );
    }
    // Timeouts in which the ball still moved (the robot at it) against those where it lay.
    let timeouts: Vec<&&Ending> = all.iter().filter(|e| e.kind == "timeout").collect();
    let still_moving = timeouts
        .iter()
        .filter(|e| e.ball_moved_last100 > 1.0)
        .count();
    println!(
        "timeouts: {} of {}; the ball moved more than 1 m in the last 100 s in {still_moving}",
        timeouts.len(),
        all.len()
    );
}
