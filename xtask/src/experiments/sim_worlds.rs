//! sim-worlds: the four simulator worlds with one lap of the robot in each — the sonar wall
//! follower in worlds (a) and (b), the waypoint follower in the mapping loop (true and
//! odometry trajectories), and the robot pushing the ball on the soccer field.

use std::path::Path;

use igmn_sim::{Environment, LapSettings, ScriptedPlayer, Soccer, SoccerParams, World, record_lap};
use plotters::prelude::*;

use super::plot::palette::{BLUE, GREEN, ORANGE, PURPLE};
use super::plot::{draw_legend, init_fonts};

/// One world and what happened in it.
pub struct Lap {
    /// The world.
    pub world: World,
    /// True trajectory.
    pub path: Vec<(f64, f64)>,
    /// Dead-reckoning trajectory.
    pub odom: Vec<(f64, f64)>,
    /// Ball trajectory (soccer only).
    pub ball: Vec<(f64, f64)>,
    /// One-line summary.
    pub summary: String,
}

/// Runs the four laps (seeded).
pub fn run() -> Result<Vec<Lap>, String> {
    let e = |e: igmn_sim::SimError| e.to_string();
    let mut out = Vec::new();
    for (world, settings, what) in [
        (
            World::six_corridors(),
            LapSettings::wall_follower(),
            "wall follower",
        ),
        (
            World::two_rooms(),
            LapSettings::wall_follower(),
            "wall follower",
        ),
        (
            World::mapping_loop(),
            LapSettings::waypoints(),
            "waypoint follower",
        ),
    ] {
        let lap = record_lap(&world, &settings).map_err(e)?;
        let summary = format!("{}: {what}, {}", world.name, lap.summary());
        let path = lap
            .trace
            .rows
            .iter()
            .map(|r| (r.pose.x, r.pose.y))
            .collect();
        let odom = lap
            .trace
            .rows
            .iter()
            .map(|r| (r.odom.x, r.odom.y))
            .collect();
        out.push(Lap {
            world,
            path,
            odom,
            ball: Vec::new(),
            summary,
        });
    }
    // Soccer: the scripted player of igmn-sim (true state): behind the ball, then through it.
    let mut game = Soccer::new(SoccerParams::default());
    game.reset(7);
    let (mut path, mut ball) = (Vec::new(), Vec::new());
    let mut player = ScriptedPlayer::new();
    path.push((game.robot.pose.x, game.robot.pose.y));
    ball.push((game.ball.pos.x, game.ball.pos.y));
    loop {
        let (l, r) = player.command(&game);
        let s = game.step(&[l, r]).map_err(e)?;
        path.push((game.robot.pose.x, game.robot.pose.y));
        ball.push((game.ball.pos.x, game.ball.pos.y));
        if s.done {
            break;
        }
    }
    let summary = format!(
        "soccer field: scripted player on the true state at the task's {:.2} m/s wheel-speed limit, episode ended {:?} after {:.1} s (ball start {:.2} m from the robot)",
        game.robot.params.max_wheel_speed,
        game.outcome,
        game.time,
        (ball[0].0 - path[0].0).hypot(ball[0].1 - path[0].1)
    );
    out.push(Lap {
        world: game.world.clone(),
        path,
        odom: Vec::new(),
        ball,
        summary,
    });
    Ok(out)
}

/// Draws the four worlds in a 2 × 2 grid.
pub fn figure(laps: &[Lap], path: &Path) -> Result<(), String> {
    init_fonts()?;
    let root = BitMapBackend::new(path, (1400, 1000)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let panels = root.split_evenly((2, 2));
    for (area, lap) in panels.iter().zip(laps) {
        let w = &lap.world;
        let pts = w.walls.iter().flat_map(|s| [s.a, s.b]);
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for p in pts {
            x0 = x0.min(p.x);
            x1 = x1.max(p.x);
            y0 = y0.min(p.y);
            y1 = y1.max(p.y);
        }
        // Equal x/y scale: fit the world (plus a band above it for the legend) into the plot
        // area at one metres-per-pixel, centring the spare room.
        let pad = 0.5;
        let band = 0.2 * (y1 - y0).max(x1 - x0) / 2.0;
        let (pw, ph) = area.dim_in_pixel();
        let (plot_w, plot_h) = (pw as f64 - 60.0 - 20.0, ph as f64 - 45.0 - 30.0 - 20.0);
        let (dx, dy) = (x1 - x0 + 2.0 * pad, y1 - y0 + 2.0 * pad + band);
        let mpp = (dx / plot_w).max(dy / plot_h);
        let (cx, ex) = (0.5 * (x0 + x1), 0.5 * plot_w * mpp);
        let ylo = y0 - pad;
        let yhi = ylo + plot_h * mpp;
        let mut chart = ChartBuilder::on(area)
            .caption(&w.name, ("sans-serif", 20))
            .margin(10)
            .x_label_area_size(45)
            .y_label_area_size(60)
            .build_cartesian_2d(cx - ex..cx + ex, ylo..yhi)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .draw()
            .map_err(|e| e.to_string())?;
        for s in &w.walls {
            chart
                .draw_series(LineSeries::new(
                    [(s.a.x, s.a.y), (s.b.x, s.b.y)],
                    BLACK.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?;
        }
        for c in &w.circles {
            chart
                .draw_series(std::iter::once(Circle::new(
                    (c.c.x, c.c.y),
                    3,
                    BLACK.filled(),
                )))
                .map_err(|e| e.to_string())?;
        }
        if !lap.odom.is_empty() {
            chart
                .draw_series(LineSeries::new(
                    lap.odom.iter().copied(),
                    ORANGE.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?
                .label("odometry")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], ORANGE.stroke_width(2))
                });
        }
        chart
            .draw_series(LineSeries::new(
                lap.path.iter().copied(),
                BLUE.stroke_width(2),
            ))
            .map_err(|e| e.to_string())?
            .label("true path")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLUE.stroke_width(2)));
        if !lap.ball.is_empty() {
            chart
                .draw_series(LineSeries::new(
                    lap.ball.iter().copied(),
                    PURPLE.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?
                .label("ball")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], PURPLE.stroke_width(2))
                });
        }
        if !w.route.is_empty() {
            chart
                .draw_series(
                    w.route
                        .iter()
                        .map(|r| Cross::new((r.x, r.y), 5, GREEN.stroke_width(2))),
                )
                .map_err(|e| e.to_string())?
                .label("lap checkpoints")
                .legend(|(x, y)| Cross::new((x + 9, y), 4, GREEN.stroke_width(2)));
        }
        draw_legend(&mut chart, SeriesLabelPosition::UpperMiddle, 12, 0.85)?;
    }
    root.present().map_err(|e| e.to_string())
}

/// `sim-worlds/results.json`: per world, its name, the lap's summary and its path length.
pub fn results_json(laps: &[Lap]) -> serde_json::Value {
    let length = |p: &[(f64, f64)]| {
        p.windows(2)
            .map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1))
            .sum::<f64>()
    };
    serde_json::json!({
        "worlds": laps.iter().map(|l| serde_json::json!({
            "world": l.world.name,
            "summary": l.summary,
            "path_m": length(&l.path),
            "steps": l.path.len(),
        })).collect::<Vec<_>>(),
    })
}

/// Report section.
pub fn report(laps: &[Lap], figure: &str) -> String {
    let mut s = String::from(
        "The simulator's four worlds (built by `igmn_sim::World`), with the robot's run in each; \
         green crosses are the route checkpoints that define one lap.\n\n",
    );
    for l in laps {
        s.push_str(&format!("- {}\n", l.summary));
    }
    s.push_str(&format!("\n![sim-worlds]({figure})\n"));
    s
}
