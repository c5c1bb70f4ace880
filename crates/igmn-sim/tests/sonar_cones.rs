//! The sonar's analytic cones (second pass): no blind spots, exact against dense sampling, and
//! the optional specular walls.

use igmn_sim::*;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

fn ball_at(dist: f64, bearing_deg: f64) -> Circle {
    Circle {
        c: Vec2::from_angle(bearing_deg.to_radians()).scale(dist),
        r: SoccerParams::default().ball_radius,
    }
}

/// The five-ray cones of the first pass left a ±2.5° blind spot straight ahead: with the ball
/// 3 m dead ahead all eight sonars read 5.0 m, exactly as with no ball.
#[test]
fn the_ball_dead_ahead_is_seen() {
    let w = World::new("empty", Pose::new(0.0, 0.0, 0.0));
    let sonar = SonarArray::pioneer();
    let s = sonar.scan(&w, &Pose::default(), &[ball_at(3.0, 0.0)], None);
    let near = s.iter().copied().fold(f64::INFINITY, f64::min);
    // The ±10° sonars sit 0.18 m out; the ball's surface is 3 − r from the centre.
    assert!(near < 3.0 && near > 3.0 - 0.18 - 0.12, "{s:?}");
}

/// Nothing the size of the ball within 5 m, at any bearing from −60° to +60°, goes unseen with
/// noise off: some sonar reads it, and no sonar reads it farther than it is.
#[test]
fn no_ball_in_front_goes_unseen() {
    let w = World::new("empty", Pose::new(0.0, 0.0, 0.0));
    let sonar = SonarArray::pioneer();
    let mut worst: f64 = 0.0;
    for b in -60..=60 {
        for k in 0..=45 {
            let dist = 0.5 + 0.1 * k as f64;
            let ball = ball_at(dist, b as f64);
            let s = sonar.scan(&w, &Pose::default(), &[ball], None);
            let near = s.iter().copied().fold(f64::INFINITY, f64::min);
            assert!(
                near < sonar.max_range,
                "ball at {dist} m, {b}°: unseen {s:?}"
            );
            // Any echo is the ball's; the nearest is no farther than the ball's surface from the
            // farthest transducer.
            assert!(near <= dist - ball.r + sonar.mount_radius + 1e-9);
            worst = worst.max(near - (dist - ball.r));
        }
    }
    assert!(worst < sonar.mount_radius);
}

/// With the cones as wide as the Pioneer's beams, neighbouring sonars overlap.
#[test]
fn neighbouring_cones_overlap() {
    let s = SonarArray::pioneer();
    for pair in s.angles.windows(2) {
        let gap = (pair[0] - pair[1]).abs();
        if gap < 25f64.to_radians() {
            assert!(
                2.0 * s.cone_half_angle > gap,
                "cones {pair:?} do not overlap"
            );
        }
    }
}

/// Specular walls: seen head-on they echo; met only at grazing incidence they do not, and the
/// reading is the next echo behind (here the far wall) or the maximum range.
#[test]
fn specular_walls_echo_only_near_the_normal() {
    let diffuse = SonarArray::pioneer();
    let specular = SonarArray::pioneer().with_specular(30f64.to_radians());
    // A wall 2 m ahead, square to the robot: every model reads it on the ±10° sonars.
    let mut w = World::new("wall", Pose::default());
    w.wall(2.0, -3.0, 2.0, 3.0);
    let a = diffuse.scan(&w, &Pose::default(), &[], None);
    let b = specular.scan(&w, &Pose::default(), &[], None);
    assert_eq!(a[3], b[3]);
    // The same wall turned by 70°: the ±10° sonars meet it at 55°–85° of incidence.
    let mut g = World::new("grazing", Pose::default());
    let d = Vec2::from_angle(20f64.to_radians());
    g.wall(2.0 - 3.0 * d.x, -3.0 * d.y, 2.0 + 3.0 * d.x, 3.0 * d.y);
    let a = diffuse.scan(&g, &Pose::default(), &[], None);
    let b = specular.scan(&g, &Pose::default(), &[], None);
    assert!(a[4] < 3.0, "diffuse echo: {a:?}");
    assert_eq!(b[4], specular.max_range, "specular: no echo {b:?}");
    // With a far wall behind it, the specular reading is the long echo from there.
    g.wall(4.5, -3.0, 4.5, 3.0);
    let b = specular.scan(&g, &Pose::default(), &[], None);
    assert!(b[4] > 4.0 && b[4] < specular.max_range, "{b:?}");
    // A ball is curved: it always echoes.
    let e = World::new("empty", Pose::default());
    let s = specular.scan(&e, &Pose::default(), &[ball_at(2.0, 0.0)], None);
    assert!(s[3] < 2.0);
}

proptest! {
    #![proptest_config(Config { cases: 200, rng_seed: RngSeed::Fixed(808), failure_persistence: None, ..Config::default() })]

    /// The analytic reading is the limit of dense ray sampling of the cone: never above the
    /// nearest of 2,001 rays, and within the distance those rays can miss by.
    #[test]
    fn analytic_cones_match_dense_sampling(x in -3.5f64..3.5, y in -2.0f64..2.0, th in -3.0f64..3.0, which in 0usize..3) {
        let world = [World::six_corridors(), World::two_rooms(), World::mapping_loop()][which].clone();
        let start = world.start;
        let pose = Pose::new(start.x + x, start.y + y, th);
        let sonar = SonarArray::pioneer();
        let extra = [Circle { c: pose.pos().plus(Vec2::from_angle(th + 0.3).scale(1.5)), r: 0.11 }];
        let s = sonar.scan(&world, &pose, &extra, None);
        let n = 2001;
        for (i, &a) in sonar.angles.iter().enumerate() {
            let origin = pose.transform(Vec2::from_angle(a).scale(sonar.mount_radius));
            let h = sonar.cone_half_angle;
            let dense = (0..n)
                .map(|k| {
                    let off = h * (2.0 * k as f64 / (n - 1) as f64 - 1.0);
                    world.cast(&Ray::new(origin, pose.theta + a + off), sonar.max_range, &extra)
                })
                .fold(f64::INFINITY, f64::min)
                .clamp(sonar.min_range, sonar.max_range);
            // Rays 0.015° apart miss a nearest point by at most r·(1 − cos) + the gap.
            prop_assert!(s[i] <= dense + 1e-9, "sonar {}: analytic {} above dense {}", i, s[i], dense);
            prop_assert!(s[i] >= dense - 2e-3 * dense.max(1.0), "sonar {}: analytic {} far below dense {}", i, s[i], dense);
        }
    }
}
