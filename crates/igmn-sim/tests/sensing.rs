//! Ray casting, sonar symmetry, laser, worlds as files, traces as CSV.

use igmn_sim::*;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

fn symmetric_room() -> World {
    // A room symmetric about y = 0, with a pillar on the axis and two symmetric boxes.
    let mut w = World::new("symmetric", Pose::new(0.0, 0.0, 0.0));
    w.rect(-5.0, -3.0, 5.0, 3.0);
    w.circle(3.0, 0.0, 0.3);
    w.rect(-2.0, 1.5, -1.0, 2.0);
    w.rect(-2.0, -2.0, -1.0, -1.5);
    w
}

#[test]
fn a_beam_that_hits_nothing_reads_max_range() {
    let mut w = World::new("open", Pose::new(0.0, 0.0, 0.0));
    w.wall(10.0, -1.0, 10.0, 1.0);
    let laser = Laser::sick_lms200();
    let scan = laser.scan(&w, &Pose::new(0.0, 0.0, 0.0), &[], None);
    assert_eq!(scan.len(), 181);
    assert!(
        (scan[90] - (10.0 - 0.15)).abs() < 1e-12,
        "straight ahead: {}",
        scan[90]
    );
    assert_eq!(scan[0], 80.0, "nothing to the right");
    assert_eq!(scan[180], 80.0);
    let sonar = SonarArray::pioneer();
    let s = sonar.scan(&w, &Pose::new(0.0, 0.0, std::f64::consts::PI), &[], None);
    assert!(s.iter().all(|&r| r == sonar.max_range));
}

#[test]
fn sonar_reads_a_wall_ahead_and_noise_is_seeded() {
    let mut w = World::new("wall", Pose::new(0.0, 0.0, 0.0));
    w.wall(2.0, -3.0, 2.0, 3.0);
    let sonar = SonarArray::pioneer();
    let pose = Pose::new(0.0, 0.0, 0.0);
    let exact = sonar.scan(&w, &pose, &[], None);
    // ±10° sonars, 0.18 m out on the ring: their ±15° cones contain the perpendicular to the
    // wall, so the nearest echo is the foot of the perpendicular.
    let want = 2.0 - 0.18 * 10f64.to_radians().cos();
    assert!((exact[3] - want).abs() < 1e-9, "{} vs {want}", exact[3]);
    assert_eq!(exact[3], exact[4]);
    let a = sonar.scan(&w, &pose, &[], Some(&mut Noise::new(3)));
    let b = sonar.scan(&w, &pose, &[], Some(&mut Noise::new(3)));
    assert_eq!(a, b);
    assert_ne!(a, exact);
    assert!(
        a.iter()
            .all(|&r| (sonar.min_range..=sonar.max_range).contains(&r))
    );
}

proptest! {
    #![proptest_config(Config { cases: 200, rng_seed: RngSeed::Fixed(3), failure_persistence: None, ..Config::default() })]

    /// Mirroring the pose about the world's axis of symmetry mirrors the scan.
    #[test]
    fn symmetric_worlds_give_symmetric_sonar(x in -4.0f64..4.0, y in -2.5f64..2.5, th in -3.1f64..3.1) {
        let w = symmetric_room();
        let sonar = SonarArray::pioneer();
        let a = sonar.scan(&w, &Pose::new(x, y, th), &[], None);
        let b = sonar.scan(&w, &Pose::new(x, -y, -th), &[], None);
        for i in 0..8 {
            prop_assert!((a[i] - b[7 - i]).abs() < 1e-9, "sonar {}: {} vs {}", i, a[i], b[7 - i]);
        }
        let laser = Laser::sick_lms200();
        let la = laser.scan(&w, &Pose::new(x, y, th), &[], None);
        let lb = laser.scan(&w, &Pose::new(x, -y, -th), &[], None);
        for i in 0..181 {
            prop_assert!((la[i] - lb[180 - i]).abs() < 1e-9);
        }
    }
}

#[test]
fn worlds_load_from_files_and_bad_ones_are_errors() {
    let dir = std::env::temp_dir().join(format!("igmn-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("w.json");
    let w = World::two_rooms();
    w.save(&p).unwrap();
    assert_eq!(World::load(&p).unwrap(), w);
    std::fs::write(&p, "{ not json").unwrap();
    assert!(matches!(World::load(&p), Err(SimError::InvalidWorld(_))));
    let mut bad = World::two_rooms();
    bad.circles.push(Circle {
        c: Vec2::new(1.0, 1.0),
        r: -1.0,
    });
    bad.save(&p).unwrap();
    assert!(matches!(World::load(&p), Err(SimError::InvalidWorld(_))));
    assert!(matches!(
        World::load(dir.join("missing.json")),
        Err(SimError::Io { .. })
    ));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn traces_round_trip_through_csv_and_malformed_ones_are_errors() {
    let world = World::mapping_loop();
    let sonar = SonarArray::pioneer();
    let laser = Laser::sick_lms200();
    let mut robot = Robot::new(RobotParams::pioneer(), world.start, 5);
    let mut noise = Noise::new(6);
    let mut trace = Trace::new(8, 181);
    for k in 0..20 {
        robot.step(&world, &[], 0.5, 0.45, 0.1).unwrap();
        trace
            .push(TraceRow {
                t: 0.1 * (k + 1) as f64,
                pose: robot.pose,
                odom: robot.odom,
                wheels: robot.wheels,
                sonar: sonar.scan(&world, &robot.pose, &[], Some(&mut noise)),
                laser: laser.scan(&world, &robot.pose, &[], Some(&mut noise)),
            })
            .unwrap();
    }
    let mut buf = Vec::new();
    trace.write_csv(&mut buf).unwrap();
    let back = Trace::read_csv(&buf[..]).unwrap();
    assert_eq!(back, trace, "bit-exact round trip");
    let text = String::from_utf8(buf).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines[3] = "1,2,3";
    let err = Trace::read_csv(lines.join("\n").as_bytes()).unwrap_err();
    assert!(matches!(err, SimError::Trace { line: 4, .. }), "{err}");
    let err = Trace::read_csv("t,x\n".as_bytes()).unwrap_err();
    assert!(matches!(err, SimError::Trace { line: 1, .. }));
    let bad_cell = text.replacen("0.1,", "abc,", 1);
    assert!(matches!(
        Trace::read_csv(bad_cell.as_bytes()),
        Err(SimError::Trace { line: 2, .. })
    ));
    assert!(
        trace
            .push(TraceRow {
                t: 0.0,
                pose: robot.pose,
                odom: robot.odom,
                wheels: (0.0, 0.0),
                sonar: vec![],
                laser: vec![]
            })
            .is_err()
    );
}

#[test]
fn shipped_world_files_equal_the_builders() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../datasets/worlds");
    for (file, w) in [
        ("six_corridors.json", World::six_corridors()),
        ("two_rooms.json", World::two_rooms()),
        ("mapping_loop.json", World::mapping_loop()),
        ("soccer_field.json", World::soccer_field()),
    ] {
        let loaded = World::load(format!("{dir}/{file}")).unwrap();
        assert_eq!(
            loaded, w,
            "{file} is stale: run `cargo run -p igmn-sim --example export_worlds`"
        );
    }
}
