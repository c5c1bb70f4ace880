//! Pendulum and soccer physics, and the environment interface.

use igmn_sim::*;

#[test]
fn pendulum_conserves_energy_without_friction_and_torque() {
    let params = PendulumParams {
        friction: 0.0,
        ..PendulumParams::default()
    };
    let mut p = Pendulum::new(params);
    p.reset_to(2.0, 0.5);
    let e0 = p.energy();
    let mut worst: f64 = 0.0;
    for _ in 0..1000 {
        p.advance(0.0);
        worst = worst.max((p.energy() - e0).abs());
    }
    assert!((p.time - 20.0).abs() < 1e-9);
    assert!(worst < 1e-6 * e0.abs().max(1.0), "energy drift {worst}");
}

#[test]
fn the_hanging_position_is_stable_and_upright_is_not() {
    let mut p = Pendulum::new(PendulumParams::default());
    p.reset_to(std::f64::consts::PI + 0.1, 0.0);
    for _ in 0..1000 {
        p.advance(0.0);
        assert!((p.theta - std::f64::consts::PI).abs() <= 0.1 + 1e-9);
    }
    p.reset_to(0.01, 0.0);
    for _ in 0..200 {
        p.advance(0.0);
    }
    assert!(p.theta.abs() > 1.0, "upright falls");
}

#[test]
fn over_rotation_ends_the_episode_and_steps_then_fail() {
    let mut p = Pendulum::new(PendulumParams::default());
    p.reset_to(0.0, 12.0);
    let mut done = false;
    let mut n = 0;
    while !done {
        let s = p.step(&[5.0]).unwrap();
        done = s.done;
        n += 1;
    }
    assert!(p.theta.abs() > 5.0 * std::f64::consts::PI);
    assert!(n < 1000, "ended early, after {n} steps");
    assert_eq!(p.step(&[0.0]), Err(SimError::EpisodeOver));
    // A full episode without over-rotation lasts 20 s = 1000 steps; t_up is measured.
    let obs = p.reset(42);
    assert!(obs[0].abs() <= std::f64::consts::PI && obs[1] == 0.0);
    let mut steps = 0;
    loop {
        let s = p.step(&[0.0]).unwrap();
        steps += 1;
        assert!((s.reward - p.theta.cos()).abs() < 1e-15);
        if s.done {
            break;
        }
    }
    assert_eq!(steps, 1000);
    assert!(p.t_up >= 0.0 && p.t_up <= 20.0);
    assert!(p.step(&[0.0, 1.0]).is_err());
    p.reset(1);
    assert!(matches!(
        p.step(&[0.0, 1.0]),
        Err(SimError::Dimension { .. })
    ));
    assert!(matches!(
        p.step(&[f64::NAN]),
        Err(SimError::NonFinite { .. })
    ));
}

#[test]
fn a_ball_pushed_into_the_goal_is_a_goal() {
    let mut g = Soccer::new(SoccerParams::default());
    g.reset_with_ball(Vec2::new(8.0, 0.0), 1);
    g.ball.vel = Vec2::new(2.0, 0.0);
    let mut last = None;
    for _ in 0..200 {
        let s = g.step(&[0.0, 0.0]).unwrap();
        if s.done {
            last = Some(s);
            break;
        }
    }
    let s = last.expect("episode ends");
    assert_eq!(g.outcome, Outcome::Goal);
    assert_eq!(s.reward, 10.0);
}

#[test]
fn the_robot_pushes_the_ball_into_the_goal() {
    let mut g = Soccer::new(SoccerParams::default());
    // Ball right in front of the robot, on the line to the goal; drive straight.
    g.reset_with_ball(Vec2::new(-5.6, 0.0), 1);
    let mut outcome = Outcome::Playing;
    for _ in 0..2000 {
        let s = g.step(&[0.8, 0.8]).unwrap();
        if s.done {
            outcome = g.outcome;
            break;
        }
    }
    assert_eq!(outcome, Outcome::Goal, "ball at {:?}", g.ball.pos);
}

#[test]
fn a_ball_leaving_the_field_ends_with_minus_ten() {
    let mut g = Soccer::new(SoccerParams::default());
    g.reset_with_ball(Vec2::new(0.0, 5.5), 1);
    g.ball.vel = Vec2::new(0.0, 3.0);
    let mut end = None;
    for _ in 0..100 {
        let s = g.step(&[0.0, 0.0]).unwrap();
        if s.done {
            end = Some(s);
            break;
        }
    }
    assert_eq!(end.unwrap().reward, -10.0);
    assert_eq!(g.outcome, Outcome::Out);
    assert_eq!(g.step(&[0.0, 0.0]), Err(SimError::EpisodeOver));
}

#[test]
fn ball_wall_bounce_conserves_momentum_up_to_restitution() {
    let e = 0.6;
    let v = Vec2::new(1.5, -2.0);
    let n = Vec2::new(0.0, 1.0);
    let out = bounce_helper(v, n, e);
    assert!((out.x - v.x).abs() < 1e-15, "tangential momentum kept");
    assert!(
        (out.y - (-e * v.y)).abs() < 1e-15,
        "normal momentum reversed × e"
    );
    // In the simulation: a ball thrown at the side wall comes back with e × its normal speed.
    let params = SoccerParams {
        rolling_decel: 0.0,
        ..SoccerParams::default()
    };
    let mut g = Soccer::new(params);
    g.reset_with_ball(Vec2::new(0.0, 6.5), 1);
    g.ball.vel = Vec2::new(0.4, 1.0);
    for _ in 0..400 {
        g.advance_ball(0.005, Vec2::default(), 0.0);
    }
    assert!((g.ball.vel.x - 0.4).abs() < 1e-12);
    assert!((g.ball.vel.y + e).abs() < 1e-12, "{:?}", g.ball.vel);
    let m = g.params.ball_mass;
    assert!((m * g.ball.vel.y.abs() - e * m * 1.0).abs() < 1e-12);
}

fn bounce_helper(v: Vec2, n: Vec2, e: f64) -> Vec2 {
    igmn_sim::soccer::bounce(v, n, e)
}

#[test]
fn soccer_reward_is_equation_seven_and_reset_puts_the_ball_in_view() {
    let mut g = Soccer::new(SoccerParams::default());
    for seed in 0..20 {
        let obs = g.reset(seed);
        assert_eq!(obs.len(), 8);
        let (drb, dbg) = g.distances();
        assert!((1.0..=4.0 + 1e-9).contains(&drb));
        let l = 18.0;
        let rate = -drb / (4.0 * l) - 2.0 * dbg / l;
        assert!((g.reward() - rate).abs() < 1e-12);
        // A step pays the rate times Δt.
        assert!((g.step_reward() - rate * 0.05).abs() < 1e-12);
        let rel = g.ball.pos.minus(g.robot.pose.pos());
        assert!(rel.y.atan2(rel.x).abs() <= 40f64.to_radians() + 1e-9);
    }
    // The sonars really see the ball after every reset (the first pass checked only the
    // bearing, and its sonars missed the ball in 127 of 2,000 resets).
    for seed in 0..2000 {
        g.reset(seed);
        assert!(
            g.ball_in_view(),
            "seed {seed}: ball at {:?} unseen",
            g.ball.pos
        );
    }
    assert_eq!(g.action_dim(), 2);
    assert!(matches!(g.step(&[1.0]), Err(SimError::Dimension { .. })));
}

#[test]
fn soccer_times_out_after_t_max() {
    let params = SoccerParams {
        max_time: 1.0,
        ..SoccerParams::default()
    };
    let mut g = Soccer::new(params);
    g.reset(3);
    let mut n = 0;
    loop {
        n += 1;
        if g.step(&[0.0, 0.0]).unwrap().done {
            break;
        }
    }
    assert_eq!(n, 20);
    assert_eq!(g.outcome, Outcome::Timeout);
    // The paper's timeout carries no reward of its own: the last step pays r·Δt only.
    let (drb, dbg) = g.distances();
    let rate = -drb / (4.0 * 18.0) - 2.0 * dbg / 18.0;
    assert!((g.step_reward() - rate * 0.05).abs() < 1e-12);
}

/// The action bounds are the task's wheel-speed limit from the start: a learner or a baseline
/// reads them before the first reset (until 2026-12-19 they were the Pioneer's 1.2 m/s there,
/// and the robot clamped every command to 0.3 m/s once an episode began).
#[test]
fn the_action_bounds_are_the_tasks_limit_before_and_after_a_reset() {
    for limit in [SOCCER_WHEEL_SPEED, 0.5] {
        let mut g = Soccer::new(SoccerParams {
            max_wheel_speed: limit,
            ..SoccerParams::default()
        });
        assert_eq!(g.action_bounds(), vec![(-limit, limit); 2]);
        g.reset(1);
        assert_eq!(g.action_bounds(), vec![(-limit, limit); 2]);
        // A command at the bound drives at the bound: nothing beyond it is clamped away.
        let x0 = g.robot.pose.x;
        g.step(&[limit, limit]).unwrap();
        assert!((g.robot.pose.x - x0 - limit * g.params.dt).abs() < 1e-9);
    }
}

/// The wheel-speed limit of the task makes the fastest episode about the paper's 60 s: the
/// scripted player on the true state, over 30 ball placements.
#[test]
fn the_fastest_episode_takes_about_a_minute() {
    let mut g = Soccer::new(SoccerParams::default());
    let times: Vec<f64> = (0..30)
        .filter_map(|s| ScriptedPlayer::time_to_goal(&mut g, s))
        .collect();
    assert!(
        times.len() >= 29,
        "the scripted player scores: {}/30",
        times.len()
    );
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    assert!(
        (45.0..80.0).contains(&mean),
        "mean time to goal {mean:.1} s"
    );
    // At a real Pioneer's 1.2 m/s the same player needs about a quarter of that.
    let mut fast = Soccer::new(SoccerParams {
        max_wheel_speed: 1.2,
        ..SoccerParams::default()
    });
    let t = ScriptedPlayer::time_to_goal(&mut fast, 0).unwrap();
    assert!(t < 25.0, "{t}");
}

#[test]
fn bad_parameters_are_errors_not_hangs_or_nans() {
    // A field too narrow for the ball's sampling box: reset still returns.
    let params = SoccerParams {
        field_width: 0.8,
        ..SoccerParams::default()
    };
    let mut g = Soccer::new(params);
    assert_eq!(g.reset(1).len(), 8);
    // A robot without a wheel base cannot turn: an error, not a NaN pose.
    let mut p = RobotParams::pioneer();
    p.wheel_base = 0.0;
    let w = World::new("open", Pose::new(0.0, 0.0, 0.0));
    let mut r = Robot::new(p, Pose::new(0.0, 0.0, 0.0), 0);
    assert!(matches!(
        r.step(&w, &[], 0.1, 0.3, 0.1),
        Err(SimError::NonFinite { .. })
    ));
    assert_eq!(r.pose, Pose::new(0.0, 0.0, 0.0));
    assert_eq!(r.wheels, (0.0, 0.0), "a failed step changes nothing");
}
