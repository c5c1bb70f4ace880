//! Kinematics, collisions, odometry, controllers.

use igmn_sim::*;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

fn open_world() -> World {
    World::new("open", Pose::new(0.0, 0.0, 0.0))
}

#[test]
fn straight_drive_and_spot_turn_match_closed_form() {
    let w = open_world();
    let mut r = Robot::new(
        RobotParams::pioneer().without_odometry_noise(),
        Pose::new(1.0, 2.0, 0.5),
        0,
    );
    r.step(&w, &[], 0.4, 0.4, 2.0).unwrap();
    assert!((r.pose.x - (1.0 + 0.8 * 0.5f64.cos())).abs() < 1e-12);
    assert!((r.pose.y - (2.0 + 0.8 * 0.5f64.sin())).abs() < 1e-12);
    assert!((r.pose.theta - 0.5).abs() < 1e-12);
    // On the spot: ω = (vr − vl)/b, position unchanged.
    let mut r = Robot::new(RobotParams::pioneer(), Pose::new(0.0, 0.0, 0.0), 0);
    r.step(&w, &[], -0.165, 0.165, 1.0).unwrap();
    assert!(r.pose.pos().norm() < 1e-12);
    assert!((r.pose.theta - 1.0).abs() < 1e-12);
    // A constant arc: radius R = v/ω ends on the circle.
    let mut r = Robot::new(RobotParams::pioneer(), Pose::new(0.0, 0.0, 0.0), 0);
    let (vl, vr) = (0.3, 0.5);
    let (v, om): (f64, f64) = (0.4, 0.2 / 0.33);
    r.step(&w, &[], vl, vr, 1.5).unwrap();
    let rr = v / om;
    assert!((r.pose.x - rr * (om * 1.5).sin()).abs() < 1e-9);
    assert!((r.pose.y - rr * (1.0 - (om * 1.5).cos())).abs() < 1e-9);
    // Speeds are clamped to the Pioneer's maximum.
    let mut r = Robot::new(RobotParams::pioneer(), Pose::new(0.0, 0.0, 0.0), 0);
    let s = r.step(&w, &[], 9.0, 9.0, 1.0).unwrap();
    assert_eq!(s.wheels, (1.2, 1.2));
    assert!((r.pose.x - 1.2).abs() < 1e-12);
    assert!(r.step(&w, &[], f64::NAN, 0.0, 0.1).is_err());
}

#[test]
fn odometry_is_exact_without_noise_and_drifts_reproducibly_with_it() {
    let world = World::six_corridors();
    let control = WallFollower::new();
    let sonar = SonarArray::pioneer();
    let run = |params: RobotParams, seed: u64| {
        let mut r = Robot::new(params, world.start, seed);
        for _ in 0..600 {
            let s = sonar.scan(&world, &r.pose, &[], None);
            let (a, b) = control.command(&s);
            assert!(!r.step(&world, &[], a, b, 0.1).unwrap().collided);
        }
        r
    };
    let exact = run(RobotParams::pioneer().without_odometry_noise(), 1);
    // Pose and odometry integrate the same arcs through different expressions: after 600
    // steps and 25 m of travel their rounding differs by ~1e-9 m (measured 1.3e-9).
    assert!(
        exact.pose.pos().dist(exact.odom.pos()) < 1e-8,
        "{:?} vs {:?}",
        exact.pose,
        exact.odom
    );
    assert!((exact.pose.theta - exact.odom.theta).abs() < 1e-9);
    let a = run(RobotParams::pioneer(), 9);
    let b = run(RobotParams::pioneer(), 9);
    let c = run(RobotParams::pioneer(), 10);
    assert_eq!(a.odom, b.odom, "same seed, same drift");
    assert_ne!(a.odom, c.odom);
}

/// Systematic errors alone, on a straight run and a turn on the spot: the odometry's heading
/// is exactly what unequal wheels and a wrong wheel base predict (Borenstein & Feng).
#[test]
fn systematic_odometry_errors_are_the_modelled_ones() {
    let world = World::new("empty", Pose::default());
    let params = RobotParams::pioneer().systematic_odometry_only();
    for seed in 0..20 {
        let mut r = Robot::new(params, Pose::default(), seed);
        let e = r.odo_errors;
        assert!(e.left != 0.0 && e.right != 0.0 && e.base != 0.0);
        let b = params.wheel_base;
        for _ in 0..200 {
            r.step(&world, &[], 0.5, 0.5, 0.1).unwrap();
        }
        assert_eq!(r.pose.theta, 0.0, "the true robot goes straight");
        let want = 200.0 * 0.05 * (e.right - e.left) / (b * (1.0 + e.base));
        assert!(
            (r.odom.theta - want).abs() < 1e-9,
            "{} vs {want}",
            r.odom.theta
        );
        let mut q = Robot::new(params, Pose::default(), seed);
        for _ in 0..10 {
            q.step(&world, &[], -0.3, 0.3, 0.1).unwrap();
        }
        let truth = 10.0 * 0.6 * 0.1 / b;
        let odo = 10.0 * 0.1 * 0.3 * (2.0 + e.left + e.right) / (b * (1.0 + e.base));
        assert!((q.pose.theta - truth).abs() < 1e-9);
        assert!((q.odom.theta - odo).abs() < 1e-9);
    }
    // Perfect odometry has no systematic part either.
    let r = Robot::new(
        RobotParams::pioneer().without_odometry_noise(),
        Pose::default(),
        3,
    );
    assert_eq!(r.odo_errors, OdometryErrors::default());
}

/// Over one lap of the mapping loop the heading error of the dead reckoning is the systematic
/// part computed from the wheel speeds and the robot's drawn errors, plus a random part within
/// four of its standard deviations; and it is far from negligible (the pose correction of
/// mapping has something to correct).
#[test]
fn odometry_drift_over_the_mapping_loop_is_in_the_modelled_range() {
    let world = World::mapping_loop();
    let mut heading_errors = Vec::new();
    for seed in 0..6 {
        let mut set = LapSettings::waypoints();
        set.laser = false;
        set.odometry_seed = seed;
        let lap = record_lap(&world, &set).unwrap();
        assert!(lap.complete && lap.collisions == 0);
        let p = set.robot;
        let e = Robot::new(p, world.start, seed).odo_errors;
        let (mut sys, mut var) = (0.0, 0.0);
        for row in &lap.trace.rows {
            let (vl, vr) = row.wheels;
            let dt = set.dt;
            let (ml, mr) = (vl * dt * (1.0 + e.left), vr * dt * (1.0 + e.right));
            let odo_turn = (mr - ml) / (p.wheel_base * (1.0 + e.base));
            sys += odo_turn - (vr - vl) * dt / p.wheel_base;
            let d = 0.5 * (vl + vr) * dt;
            var += (p.odo_turn_sigma * odo_turn).powi(2) + p.odo_drift_sigma.powi(2) * d.abs();
        }
        let last = lap.trace.rows.last().unwrap();
        let err = geometry_wrap(last.odom.theta - last.pose.theta);
        assert!(
            (err - sys).abs() < 4.0 * var.sqrt(),
            "seed {seed}: heading error {err:.4} rad, systematic {sys:.4}, random σ {:.4}",
            var.sqrt()
        );
        heading_errors.push(err.abs());
    }
    let mean = heading_errors.iter().sum::<f64>() / heading_errors.len() as f64;
    assert!(
        mean > 1f64.to_radians(),
        "mean heading error {:.2}°",
        mean.to_degrees()
    );
}

fn geometry_wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    a - t * ((a + 0.5 * t) / t).floor()
}

proptest! {
    #![proptest_config(Config { cases: 64, rng_seed: RngSeed::Fixed(11), failure_persistence: None, ..Config::default() })]

    /// Whatever the wheel commands, the body never ends a step overlapping a wall.
    #[test]
    fn the_robot_never_ends_inside_a_wall(cmds in prop::collection::vec((-2.0f64..2.0, -2.0f64..2.0, 0.01f64..1.5), 1..60), which in 0usize..3) {
        let world = [World::six_corridors(), World::two_rooms(), World::mapping_loop()][which].clone();
        let mut r = Robot::new(RobotParams::pioneer(), world.start, 0);
        for (l, rt, dt) in cmds {
            r.step(&world, &[], l, rt, dt).unwrap();
            prop_assert!(!world.collides(&r.body(), &[]));
        }
    }
}

#[test]
fn the_wall_follower_completes_a_lap_of_worlds_a_and_b_without_collision() {
    for world in [World::six_corridors(), World::two_rooms()] {
        let lap = record_lap(&world, &LapSettings::wall_follower()).unwrap();
        assert!(lap.complete, "{}: lap not completed", world.name);
        assert_eq!(lap.collisions, 0, "{}", world.name);
        assert!(
            lap.trace
                .rows
                .iter()
                .all(|r| r.sonar.len() == 8 && r.laser.is_empty())
        );
    }
}

#[test]
fn the_waypoint_follower_drives_the_mapping_loop() {
    let world = World::mapping_loop();
    let lap = record_lap(&world, &LapSettings::waypoints()).unwrap();
    assert!(lap.complete && lap.collisions == 0);
    assert!(lap.trace.rows.iter().all(|r| r.laser.len() == 181));
    // The recorded odometry drifts from the true pose, as the mapping experiment needs.
    let last = lap.trace.rows.last().unwrap();
    assert!(last.pose.pos().dist(last.odom.pos()) > 0.01);
}

#[test]
fn driving_into_a_wall_stops_the_body_at_the_wall() {
    let mut w = World::new("wall", Pose::new(0.0, 0.0, 0.0));
    w.wall(2.0, -5.0, 2.0, 5.0);
    let mut r = Robot::new(
        RobotParams::pioneer().without_odometry_noise(),
        Pose::new(0.0, 0.0, 0.0),
        0,
    );
    let mut hit = false;
    for _ in 0..50 {
        hit |= r.step(&w, &[], 1.0, 1.0, 0.1).unwrap().collided;
    }
    assert!(hit);
    let front = r.pose.x + 0.5 * r.params.length;
    assert!(front <= 2.0 && front > 2.0 - 0.03, "front at {front}");
    // The wheels kept turning: odometry believes it drove on (slip against the wall).
    assert!(r.odom.x > 4.0);
}
