//! The soccer task's episode measures and its baselines (feature `experiments`).
#![cfg(feature = "experiments")]

use igmn_rl::Environment;
use igmn_rl::soccer::{RandomPolicy, SoccerTask, SonarChaser, soccer_episode};

#[test]
fn the_measures_follow_the_outcome_and_the_baselines_are_deterministic() {
    let mut task = SoccerTask::new(5);
    let bounds = task.action_bounds();
    let mut goals = 0;
    for seed in 0..6 {
        let mut chaser = SonarChaser::new(bounds[0].1);
        let e = soccer_episode(&mut task, &mut chaser, seed).unwrap();
        if e.goal {
            goals += 1;
            assert_eq!(e.final_distance_m, 0.0);
            assert!((e.time_to_goal_s - e.length_s).abs() < 1e-9);
            assert!(e.time_to_goal_s < 300.0);
            assert!(!e.out);
        } else {
            assert_eq!(e.time_to_goal_s, 300.0);
            assert!(e.final_distance_m > 0.0);
            // Without a goal an episode ends with an out or at t_max.
            assert_eq!(e.out, e.length_s < 300.0 - 1e-6, "{e:?}");
        }
        // Deterministic for a seed.
        let again = soccer_episode(&mut task, &mut SonarChaser::new(bounds[0].1), seed).unwrap();
        assert_eq!(e, again);
    }
    let mut random = RandomPolicy::new(bounds.clone(), 1);
    let r = soccer_episode(&mut task, &mut random, 0).unwrap();
    let mut random2 = RandomPolicy::new(bounds, 1);
    assert_eq!(r, soccer_episode(&mut task, &mut random2, 0).unwrap());
    eprintln!("sonar chaser: {goals} goals in 6 episodes");
}

/// The bearing chaser pushes straight as the sonar chaser does when the goal is ahead, slows
/// the wheel on the goal's side by gain·|bearing| (to a standstill at most) while the ball is
/// ahead, leaves the search and the turns to the ball to the sonar chaser, and without a
/// bearing is the sonar chaser.
#[test]
fn the_bearing_chaser_steers_the_push_towards_the_goal() {
    use igmn_rl::soccer::BearingChaser;
    let (v, far) = (0.3, 5.0);
    let sonar = |nearest: usize| {
        let mut s = vec![far; 8];
        s[nearest] = 1.0;
        s
    };
    let with = |s: Vec<f64>, b: f64| {
        let mut s = s;
        s.push(b);
        s
    };
    let b = BearingChaser::new(v, 1.0);
    let plain = SonarChaser::new(v);
    // The ball ahead (sonar 3, +10°).
    assert_eq!(b.command(&with(sonar(3), 0.0)), vec![v, v]);
    let left = b.command(&with(sonar(3), 0.25));
    assert!(
        (left[0] - 0.75 * v).abs() < 1e-12 && left[1] == v,
        "{left:?}"
    );
    let right = b.command(&with(sonar(4), -0.25));
    assert!(
        right[0] == v && (right[1] - 0.75 * v).abs() < 1e-12,
        "{right:?}"
    );
    assert_eq!(b.command(&with(sonar(3), 2.5)), vec![0.0, v]);
    // The ball to the side, or nothing near: the sonar chaser's turn and search.
    for s in [sonar(1), sonar(6), vec![far; 8]] {
        assert_eq!(b.command(&with(s.clone(), 1.0)), plain.command(&s));
        assert_eq!(b.command(&s), plain.command(&s));
    }
    assert_eq!(b.command(&sonar(3)), plain.command(&sonar(3)));
    assert_eq!(
        BearingChaser::new(v, 0.0).command(&with(sonar(3), 1.0)),
        vec![v, v]
    );
}

/// Every soccer preset: ours, our first agent, the paper's.
fn presets() -> [igmn_rl::soccer::IgmnSoccer; 3] {
    use igmn_rl::soccer::IgmnSoccer;
    [
        IgmnSoccer::ours(),
        IgmnSoccer::first_reading(),
        IgmnSoccer::paper(igmn_core::IgmnConfig::paper(Vec::new()), 10),
    ]
}

/// The learning run the experiment uses, short enough for CI (debug build). Its agent does not
/// score within a CI budget (docs/rl.md, "Robot soccer"), so this checks weaker, honest
/// signals: a run is bit-identical for a seed, the tamed novelty test adds far fewer units
/// than decisions (the paper's settings add one every ~3; the headline agent, seeing the
/// goal's bearing with its own δ, one every 18 in these first three episodes of seed 3, when it creates
/// most), and every episode's measures are consistent.
#[test]
fn a_short_soccer_run_is_deterministic_and_adds_few_units() {
    use igmn_rl::soccer::{IgmnSoccer, soccer_run};
    let s = IgmnSoccer::ours();
    let a = soccer_run(&s, 3, 3, &|| {}).unwrap();
    let b = soccer_run(&s, 3, 3, &|| {}).unwrap();
    assert_eq!(a.episodes, b.episodes);
    assert_eq!(a.units_added, b.units_added);
    assert_eq!(a.last_trace, b.last_trace);
    assert!(a.decisions > 0);
    eprintln!("{} units in {} decisions", a.units_added, a.decisions);
    assert!(
        a.units_added * 10 < a.decisions,
        "{} units in {} decisions",
        a.units_added,
        a.decisions
    );
    for e in &a.episodes {
        assert!(e.length_s > 0.0 && e.length_s <= 300.0 + 1e-9);
        assert_eq!(e.goal, e.final_distance_m == 0.0);
    }
    // The trace starts at the robot's start pose and has a row per decision.
    assert_eq!(a.last_trace[0][..2], [-6.0, 0.0]);
    let last = a.episodes.last().unwrap();
    assert_eq!(
        a.last_trace.len(),
        1 + (last.length_s / 0.5 - 1e-6).ceil() as usize
    );
}

/// The headline shaping's potential is the return of a world that stays as it is (κ = T/(1 −
/// γ) = 0.5 / (1 − 0.9^0.5) = 9.74 s): a decision in which nothing moves earns exactly what
/// eq. 7 charges for it back, one that brings the robot nearer the ball earns more than zero;
/// without the shaping the same still decision pays eq. 7's −(a·d_rb + b·d_bg)·0.5 s.
#[test]
fn standing_still_is_worth_nothing_under_the_headline_shaping() {
    use igmn_rl::soccer::IgmnSoccer;
    let s = IgmnSoccer::ours();
    assert!((s.still_kappa() - 0.5 / (1.0 - 0.9f64.powf(0.5))).abs() < 1e-12);
    assert_eq!(s.shaping, s.still_kappa());
    for seed in 0..4 {
        let mut task = s.task();
        task.reset(seed);
        let (drb, dbg) = task.game.distances();
        let still = task.step(&[0.0, 0.0]).unwrap();
        assert!(still.reward.abs() < 1e-9, "still: {}", still.reward);
        let ahead = task.step(&[0.3, 0.3]).unwrap();
        assert!(ahead.reward > 0.0, "towards the ball: {}", ahead.reward);
        let mut plain = SoccerTask::new(10);
        plain.reset(seed);
        let r = plain.step(&[0.0, 0.0]).unwrap().reward;
        let l = 18.0;
        assert!(
            (r + (drb / (4.0 * l) + 2.0 * dbg / l) * 0.5).abs() < 1e-9,
            "{r}"
        );
    }
}

/// The robot–ball term adds −λ·d_rb to the potential: a still decision then earns
/// (1 − γ)·λ·d_rb on top of the headline's 0; with the term off it earns 0 as before.
#[test]
fn the_robot_ball_term_pays_its_discounted_potential_on_a_still_decision() {
    use igmn_rl::soccer::IgmnSoccer;
    let s = IgmnSoccer {
        ball_shaping: 0.5,
        ..IgmnSoccer::ours()
    };
    let g = s.gamma();
    for seed in 0..4 {
        let mut task = s.task();
        task.reset(seed);
        let (drb, _) = task.game.distances();
        let still = task.step(&[0.0, 0.0]).unwrap();
        let want = (1.0 - g) * 0.5 * drb;
        assert!(
            (still.reward - want).abs() < 1e-9,
            "{} against {want}",
            still.reward
        );
    }
    // Off, the term changes nothing.
    let mut off = IgmnSoccer::ours().task();
    off.reset(0);
    assert!(off.step(&[0.0, 0.0]).unwrap().reward.abs() < 1e-9);
}

/// `IgmnSoccer::target` reaches the agent: a short run with Q-learning targets differs from
/// the SARSA run on the same seed, and every preset keeps SARSA.
#[test]
fn the_soccer_target_setting_reaches_the_agent() {
    use igmn_rl::Target;
    use igmn_rl::soccer::{IgmnSoccer, soccer_run};
    for s in presets() {
        assert_eq!(s.target, Target::Sarsa);
    }
    let sarsa = IgmnSoccer::ours();
    let q = IgmnSoccer {
        target: Target::QLearning,
        ..IgmnSoccer::ours()
    };
    let a = soccer_run(&sarsa, 3, 3, &|| {}).unwrap();
    let b = soccer_run(&q, 3, 3, &|| {}).unwrap();
    assert_ne!(
        a.episodes.iter().map(|e| e.ret).collect::<Vec<_>>(),
        b.episodes.iter().map(|e| e.ret).collect::<Vec<_>>()
    );
}

#[test]
fn each_sonars_own_delta_reaches_the_agent_and_is_checked() {
    use igmn_rl::RlError;
    use igmn_rl::soccer::IgmnSoccer;
    for s in presets() {
        assert!(s.sonar_deltas.is_empty() && s.support == 0.0);
    }
    let mut s = IgmnSoccer::ours();
    s.sonar_deltas = vec![0.2, 0.2, 0.1, 0.1, 0.1, 0.1, 0.2, 0.2];
    let task = s.task();
    let agent = s.agent(&task, 0).unwrap();
    // σ_ini = δ·range: sonars over 0.1–5 m (4.9 m), the bearing over 2π at its own 0.05.
    let sigma = agent.network().config().sigma_ini();
    for (i, d) in s.sonar_deltas.iter().enumerate() {
        assert!(
            (sigma[i] - d * 4.9).abs() < 1e-12,
            "sonar {i}: {}",
            sigma[i]
        );
    }
    assert!((sigma[8] - 0.05 * std::f64::consts::TAU).abs() < 1e-12);
    s.sonar_deltas = vec![0.1; 3];
    assert!(matches!(
        s.agent(&task, 0),
        Err(RlError::Dimension {
            expected: 8,
            got: 3,
            ..
        })
    ));
}

/// `IgmnSoccer::taught_episodes`: the first episodes are the sonar chaser's (with ε = 0, the
/// same endings as the chaser's baseline on the same placements; the baseline task has no
/// shaping, so the returns differ), the agent learns from them, and then it plays itself (the
/// third episode's ending is not the chaser's on that placement); every preset has none. With
/// ε > 0 a taught run is still bit-identical for a seed.
#[test]
fn taught_episodes_are_the_chasers_and_the_agent_learns_from_them() {
    use igmn_rl::soccer::{BEARING_CHASER_GAIN, Baseline, IgmnSoccer, baseline_run, soccer_run};
    for s in presets() {
        assert_eq!(s.taught_episodes, 0);
    }
    let s = IgmnSoccer {
        taught_episodes: 2,
        epsilon: 0.0,
        ..IgmnSoccer::ours()
    };
    let run = soccer_run(&s, 3, 3, &|| {}).unwrap();
    // The headline agent sees the goal's bearing, so its teacher is the bearing chaser.
    let chaser = baseline_run(
        Baseline::ScriptedBearing(BEARING_CHASER_GAIN),
        s.decision_steps,
        3,
        0..3,
    )
    .unwrap();
    assert_eq!(run.episodes.len(), 3);
    let ending =
        |e: &igmn_rl::soccer::SoccerEpisode| (e.final_distance_m, e.goal, e.out, e.length_s);
    for (a, b) in run.episodes[..2].iter().zip(&chaser[..2]) {
        assert_eq!(ending(a), ending(b));
    }
    assert_ne!(ending(&run.episodes[2]), ending(&chaser[2]));
    assert!(run.units_added > 0);
    let noisy = IgmnSoccer {
        taught_episodes: 2,
        ..IgmnSoccer::ours()
    };
    let (a, b) = (
        soccer_run(&noisy, 3, 2, &|| {}).unwrap(),
        soccer_run(&noisy, 3, 2, &|| {}).unwrap(),
    );
    assert_eq!(a.episodes, b.episodes);
    assert_ne!(
        a.episodes.iter().map(ending).collect::<Vec<_>>(),
        chaser[..2].iter().map(ending).collect::<Vec<_>>()
    );
}

/// `IgmnSoccer::exploration_seed` separates the agent's exploration from the ball placements:
/// the run's own seed given explicitly is the default run bit for bit; another seed places the
/// ball in the same spot (the trace's first row) but explores differently; every preset leaves
/// it unset.
#[test]
fn the_exploration_seed_changes_the_exploration_not_the_placements() {
    use igmn_rl::soccer::{IgmnSoccer, soccer_run};
    for s in presets() {
        assert_eq!(s.exploration_seed, None);
    }
    let with = |x: Option<u64>| {
        let s = IgmnSoccer {
            exploration_seed: x,
            ..IgmnSoccer::ours()
        };
        soccer_run(&s, 3, 1, &|| {}).unwrap()
    };
    let (own, same, other) = (with(None), with(Some(3)), with(Some(5)));
    // Everything but the wall time.
    assert_eq!(own.episodes, same.episodes);
    assert_eq!(
        (own.units_added, own.decisions, &own.last_trace),
        (same.units_added, same.decisions, &same.last_trace)
    );
    assert_eq!(own.last_trace[0], other.last_trace[0]);
    assert_ne!(own.last_trace, other.last_trace);
}

#[test]
fn the_goal_bearing_follows_the_robots_pose_and_reaches_the_agent() {
    use igmn_rl::soccer::{GoalBearing, IgmnSoccer};
    use std::f64::consts::{FRAC_PI_2, PI};
    let mut task = SoccerTask::new(10);
    let plain = task.observation_dim();
    task.goal_bearing = Some(GoalBearing::DeadReckoned);
    assert_eq!(task.observation_dim(), plain + 1);
    let obs = task.reset(4);
    assert_eq!(obs.len(), plain + 1);
    // The robot starts on the goal's axis facing it.
    assert!(obs[plain].abs() < 1e-12, "{}", obs[plain]);
    // Facing +y (by its odometry), the goal is on its right; facing away, behind it (+π, not
    // −π).
    task.game.robot.odom.theta = FRAC_PI_2;
    assert!((task.bearing(GoalBearing::DeadReckoned) + FRAC_PI_2).abs() < 1e-12);
    task.game.robot.odom.theta = PI;
    assert!((task.bearing(GoalBearing::DeadReckoned) - PI).abs() < 1e-12);
    // Above the goal's axis, facing it along x: the goal is to the right, atan(y / dx).
    task.game.robot.odom = igmn_sim::Pose {
        x: 5.0,
        y: 4.0,
        theta: 0.0,
    };
    let odo = -(4.0f64 / 4.0).atan();
    assert!((task.bearing(GoalBearing::DeadReckoned) - odo).abs() < 1e-12);
    // Dead reckoning reads the odometry, a seen goal the true pose: facing +x at (5, −4), the
    // goal (9, 0) lies 45° to the robot's left.
    task.game.robot.pose = igmn_sim::Pose {
        x: 5.0,
        y: -4.0,
        theta: 0.0,
    };
    assert!((task.bearing(GoalBearing::DeadReckoned) - odo).abs() < 1e-12);
    assert!((task.bearing(GoalBearing::Seen) - 0.25 * PI).abs() < 1e-12);
    // The step's observation carries it too, and the agent's state region has its value.
    let step = task.step(&[0.0, 0.0]).unwrap();
    assert_eq!(step.observation.len(), plain + 1);
    let b = task.bearing(GoalBearing::DeadReckoned);
    assert!((step.observation[plain] - b).abs() < 1e-12);
    // The headline sees it; the paper's agent and our first see the sonars only.
    let [s, first, paper] = presets();
    assert_eq!(s.goal_bearing, Some(GoalBearing::Seen));
    assert_eq!((first.goal_bearing, paper.goal_bearing), (None, None));
    assert_eq!(
        (first.task().goal_bearing, paper.task().goal_bearing),
        (None, None)
    );
    let t = s.task();
    assert_eq!(t.goal_bearing, Some(GoalBearing::Seen));
    let agent = s.agent(&t, 0).unwrap();
    assert_eq!(agent.network().dim(), plain + 1 + 2 + 1);
    // The state region's last value is the bearing, over ±π; the sonars keep their domain.
    let state = &agent.network().config().regions()[0];
    assert_eq!(state.min.len(), plain + 1);
    assert_eq!((state.min[plain], state.max[plain]), (-PI, PI));
    assert_eq!((state.min[0], state.max[0]), s.sonar);
    let sonars_only = IgmnSoccer {
        goal_bearing: None,
        ..s
    };
    assert_eq!(
        sonars_only
            .agent(&sonars_only.task(), 0)
            .unwrap()
            .network()
            .dim(),
        plain + 2 + 1
    );
}

#[test]
fn the_ball_bearing_follows_the_poses_and_reaches_the_agent_with_its_delta() {
    use igmn_rl::soccer::IgmnSoccer;
    use std::f64::consts::{PI, TAU};
    for s in presets() {
        assert!(s.ball_bearing.is_none() && s.persistence == 0.0);
        assert!(!s.task().ball_bearing);
    }
    let mut s = IgmnSoccer::ours();
    s.ball_bearing = Some(0.1);
    let mut task = s.task();
    let plain = SoccerTask::new(10).observation_dim();
    assert_eq!(task.observation_dim(), plain + 2);
    let obs = task.reset(4);
    // After the goal's bearing: the ball's, from the robot at (−6, 0) facing +x.
    let (r, b) = (task.game.robot.pose, task.game.ball.pos);
    let want = (b.y - r.y).atan2(b.x - r.x) - r.theta;
    assert_eq!(obs.len(), plain + 2);
    assert!(
        (obs[plain + 1] - want).abs() < 1e-12,
        "{} {want}",
        obs[plain + 1]
    );
    // A ball straight behind the robot reads +π, one to its right negative.
    task.game.ball.pos = igmn_sim::Vec2::new(r.x - 2.0, r.y);
    assert!((task.ball_bearing_now() - PI).abs() < 1e-12);
    task.game.ball.pos = igmn_sim::Vec2::new(r.x + 1.0, r.y - 1.0);
    assert!((task.ball_bearing_now() + 0.25 * PI).abs() < 1e-12);
    // The agent's state region: sonars, the goal's bearing at its δ 0.05, the ball's at 0.1.
    let agent = s.agent(&task, 0).unwrap();
    let sigma = agent.network().config().sigma_ini();
    assert_eq!(agent.network().dim(), plain + 2 + 2 + 1);
    assert!((sigma[plain] - 0.05 * TAU).abs() < 1e-12);
    assert!((sigma[plain + 1] - 0.1 * TAU).abs() < 1e-12);
    assert!((sigma[0] - 0.2 * 4.9).abs() < 1e-12);
}
