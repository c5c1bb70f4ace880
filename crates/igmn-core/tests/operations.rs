//! The operations mapping and reinforcement learning stand on — merge, absorb, transform,
//! distances, prepared recall, region views — each against a direct computation.

use igmn_core::{Absorb, Engine, Igmn, IgmnConfig, IgmnError, Novelty, Region};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

use crate::common::*;

fn two_region_net(engine: Engine) -> Igmn {
    let cfg = IgmnConfig::classic(vec![
        Region::uniform("pos", 2, -10.0, 10.0),
        Region::uniform("v", 1, 0.0, 1.0),
    ])
    .engine(engine);
    let mut net = Igmn::new(cfg).unwrap();
    net.insert_component(
        &[1.0, 2.0, 0.5],
        &[0.5, 0.1, 0.02, 0.1, 0.3, -0.01, 0.02, -0.01, 0.04],
        3.0,
        10,
    )
    .unwrap();
    net.insert_component(
        &[-2.0, 0.5, 0.2],
        &[0.2, -0.05, 0.0, -0.05, 0.6, 0.03, 0.0, 0.03, 0.05],
        5.0,
        7,
    )
    .unwrap();
    net
}

/// [n₁(C₁+μ₁μ₁ᵀ) + n₂(C₂+μ₂μ₂ᵀ)]/(n₁+n₂) − μμᵀ, as printed.
fn printed_merge(
    m1: &[f64],
    c1: &[f64],
    n1: f64,
    m2: &[f64],
    c2: &[f64],
    n2: f64,
) -> (Vec<f64>, Vec<f64>) {
    let d = m1.len();
    let n = n1 + n2;
    let mu: Vec<f64> = (0..d).map(|i| (n1 * m1[i] + n2 * m2[i]) / n).collect();
    let mut c = vec![0.0; d * d];
    for i in 0..d {
        for j in 0..d {
            c[i * d + j] =
                (n1 * (c1[i * d + j] + m1[i] * m1[j]) + n2 * (c2[i * d + j] + m2[i] * m2[j])) / n
                    - mu[i] * mu[j];
        }
    }
    (mu, c)
}

#[test]
fn merging_two_components_is_their_moment_matched_gaussian() {
    for engine in [Engine::Fast, Engine::Naive] {
        let mut net = two_region_net(engine);
        let (a, b) = {
            let mut it = net.components();
            (it.next().unwrap().gaussian(), it.next().unwrap().gaussian())
        };
        let id = net.merge_components(0, 1).unwrap();
        assert_eq!((id, net.len()), (0, 1));
        let c = net.component(0).unwrap();
        let (mu, cov) = printed_merge(&a.mean, &a.cov, 3.0, &b.mean, &b.cov, 5.0);
        assert!(close(c.mean(), &mu, 1e-12));
        assert!(close(&c.covariance(), &cov, 1e-10), "{engine:?}");
        assert_eq!((c.sp(), c.age()), (8.0, 10));
        assert!(Igmn::from_bytes(&net.to_bytes().unwrap()).is_ok());
    }
    let mut net = two_region_net(Engine::Fast);
    let before = net.clone();
    assert!(matches!(
        net.merge_components(0, 0),
        Err(IgmnError::InvalidParameter { .. })
    ));
    assert!(matches!(
        net.merge_components(0, 9),
        Err(IgmnError::UnknownComponent(9))
    ));
    assert_eq!(net, before);
}

#[test]
fn absorbing_inserts_or_merges_and_refuses_other_layouts() {
    let mut global = two_region_net(Engine::Fast);
    let local = two_region_net(Engine::Fast);
    let ids = global.absorb(&local, Absorb::Insert).unwrap();
    assert_eq!(ids, vec![2, 3]);
    assert_eq!(global.len(), 4);
    // Identical components are at distance 0: merged, sp doubles, ids kept.
    let mut g2 = two_region_net(Engine::Fast);
    let ids = g2.absorb(&local, Absorb::MergeWithin(0.1)).unwrap();
    assert_eq!(ids, vec![0, 1]);
    assert_eq!(g2.len(), 2);
    assert_eq!(g2.component(0).unwrap().sp(), 6.0);
    // Merging a Gaussian with itself changes neither mean nor covariance.
    let (a, b) = (g2.component(0).unwrap(), local.component(0).unwrap());
    assert!(close(&a.covariance(), &b.covariance(), 1e-12));
    let other = Igmn::new(IgmnConfig::classic(vec![Region::uniform("x", 3, 0.0, 1.0)])).unwrap();
    let before = g2.clone();
    assert!(matches!(
        g2.absorb(&other, Absorb::Insert),
        Err(IgmnError::Incompatible(_))
    ));
    assert!(matches!(
        g2.absorb(&local, Absorb::MergeWithin(f64::NAN)),
        Err(IgmnError::InvalidParameter { .. })
    ));
    assert_eq!(g2, before);
}

#[test]
fn a_rigid_map_of_a_region_moves_means_and_rotates_covariances() {
    let th = 0.7f64;
    let r = [th.cos(), -th.sin(), th.sin(), th.cos()];
    let t = [3.0, -1.0];
    for engine in [Engine::Fast, Engine::Naive] {
        let mut net = two_region_net(engine);
        let before: Vec<_> = net.components().map(|c| c.gaussian()).collect();
        let ld: Vec<f64> = net.components().map(|c| c.log_det()).collect();
        net.transform_region("pos", &r, &t).unwrap();
        for ((c, g), l) in net.components().zip(&before).zip(&ld) {
            // T = blockdiag(R, 1).
            let tm = [r[0], r[1], 0.0, r[2], r[3], 0.0, 0.0, 0.0, 1.0];
            let want_mu: Vec<f64> = (0..3)
                .map(|i| {
                    (0..3).map(|j| tm[i * 3 + j] * g.mean[j]).sum::<f64>()
                        + if i < 2 { t[i] } else { 0.0 }
                })
                .collect();
            let tc = matmul(&tm, &g.cov, 3);
            let tt: Vec<f64> = (0..9).map(|k| tm[(k % 3) * 3 + k / 3]).collect();
            let want_cov = matmul(&tc, &tt, 3);
            assert!(close(c.mean(), &want_mu, 1e-12));
            assert!(close(&c.covariance(), &want_cov, 1e-10), "{engine:?}");
            assert!((c.log_det() - l).abs() < 1e-12, "a rotation keeps |C|");
            assert!(
                c.precision()
                    .iter()
                    .enumerate()
                    .all(|(k, v)| v.to_bits() == c.precision()[(k % 3) * 3 + k / 3].to_bits())
            );
        }
        assert!(Igmn::from_bytes(&net.to_bytes().unwrap()).is_ok());
    }
    // A scaling changes log|C| by 2 ln|det R|, without refactorising.
    let mut net = two_region_net(Engine::Fast);
    let ld0 = net.components().next().unwrap().log_det();
    net.transform_region("v", &[2.0], &[0.0]).unwrap();
    let c = net.components().next().unwrap();
    assert!((c.log_det() - ld0 - 2.0 * 2f64.ln()).abs() < 1e-12);
    assert!((c.log_det() - log_det(&c.covariance(), 3)).abs() < 1e-10);
    // Singular map, bad lengths, unknown region: errors, nothing changed.
    let before = net.clone();
    assert!(
        net.transform_region("pos", &[1.0, 2.0, 2.0, 4.0], &t)
            .is_err()
    );
    assert!(net.transform_region("pos", &[1.0], &t).is_err());
    assert!(net.transform_region("nope", &r, &t).is_err());
    assert!(net.transform_component(42, "pos", &r, &t).is_err());
    assert_eq!(net, before);
}

#[test]
fn distances_match_direct_formulas() {
    let net = two_region_net(Engine::Fast);
    let (a, b) = {
        let mut it = net.components();
        (it.next().unwrap(), it.next().unwrap())
    };
    let d = 3;
    let z = [0.0, 1.0, 0.3];
    let e: Vec<f64> = z.iter().zip(a.mean()).map(|(x, m)| x - m).collect();
    let inv = inverse(&a.covariance(), d);
    let want: f64 = (0..d)
        .map(|i| (0..d).map(|j| e[i] * inv[i * d + j] * e[j]).sum::<f64>())
        .sum();
    assert!((a.mahalanobis_sq(&z).unwrap() - want).abs() < 1e-10);
    let (ca, cb) = (a.covariance(), b.covariance());
    let inv_b = inverse(&cb, d);
    let dm: Vec<f64> = b.mean().iter().zip(a.mean()).map(|(x, y)| x - y).collect();
    let tr: f64 = (0..d)
        .map(|i| {
            (0..d)
                .map(|j| inv_b[i * d + j] * ca[j * d + i])
                .sum::<f64>()
        })
        .sum();
    let q: f64 = (0..d)
        .map(|i| {
            (0..d)
                .map(|j| dm[i] * inv_b[i * d + j] * dm[j])
                .sum::<f64>()
        })
        .sum();
    let kl = 0.5 * (tr + q - d as f64 + log_det(&cb, d) - log_det(&ca, d));
    assert!((a.kl_divergence(&b).unwrap() - kl).abs() < 1e-10);
    assert!(b.kl_divergence(&a).unwrap() > 0.0);
    let avg: Vec<f64> = ca.iter().zip(&cb).map(|(x, y)| 0.5 * (x + y)).collect();
    let inv_avg = inverse(&avg, d);
    let qb: f64 = (0..d)
        .map(|i| {
            (0..d)
                .map(|j| dm[i] * inv_avg[i * d + j] * dm[j])
                .sum::<f64>()
        })
        .sum();
    let db = qb / 8.0 + 0.5 * (log_det(&avg, d) - 0.5 * (log_det(&ca, d) + log_det(&cb, d)));
    assert!((a.bhattacharyya(&b).unwrap() - db).abs() < 1e-10);
    // Region views: the block of the covariance and the slice of the mean.
    assert_eq!(a.region_mean("v").unwrap(), &[0.5]);
    assert!((a.region_covariance("v").unwrap()[0] - 0.04).abs() < 1e-12);
    let pc = a.region_covariance("pos").unwrap();
    assert!(close(&pc, &[0.5, 0.1, 0.1, 0.3], 1e-12));
    assert!(a.region_mean("w").is_err());
}

#[test]
fn a_prepared_plan_refuses_once_the_network_changed() {
    let mut net = two_region_net(Engine::Fast);
    let plan = net.prepare_recall(&["pos"], &["v"]).unwrap();
    assert_eq!((plan.given_len(), plan.target_len()), (2, 1));
    let est = plan.recall(&net, &[0.0, 1.0]).unwrap();
    assert_eq!(est.mean.len(), 1);
    let clone = net.clone();
    assert!(
        plan.recall(&clone, &[0.0, 1.0]).is_ok(),
        "an unchanged clone is the same state"
    );
    net.learn(&[0.5, 1.5, 0.4]).unwrap();
    assert_eq!(plan.recall(&net, &[0.0, 1.0]), Err(IgmnError::StalePlan));
    assert!(plan.recall(&clone, &[0.0]).is_err());
    assert!(matches!(
        plan.recall(&clone, &[0.0, f64::NAN]),
        Err(IgmnError::NonFinite { .. })
    ));
    let mut c2 = clone.clone();
    c2.remove_component(0).unwrap();
    assert_eq!(plan.recall(&c2, &[0.0, 1.0]), Err(IgmnError::StalePlan));
}

/// The plan expands the quadratic form around the mean of the components: data far from the
/// origin (a robot 10 km from its map origin, centimetre covariances) keep their accuracy.
#[test]
fn prepared_recall_is_accurate_far_from_the_origin() {
    let s = random_stream(23, 5, 600, 4, false);
    let off = 1e4;
    let regions: Vec<Region> = vec![
        Region::new(
            "a",
            s.regions
                .iter()
                .flat_map(|r| r.min.clone())
                .take(3)
                .map(|v| v + off)
                .collect(),
            s.regions
                .iter()
                .flat_map(|r| r.max.clone())
                .take(3)
                .map(|v| v + off)
                .collect(),
        ),
        Region::new(
            "b",
            s.regions
                .iter()
                .flat_map(|r| r.min.clone())
                .skip(3)
                .collect(),
            s.regions
                .iter()
                .flat_map(|r| r.max.clone())
                .skip(3)
                .collect(),
        ),
    ];
    let rows: Vec<Vec<f64>> = s
        .rows
        .iter()
        .map(|z| {
            z.iter()
                .enumerate()
                .map(|(i, v)| if i < 3 { v + off } else { *v })
                .collect()
        })
        .collect();
    let net = learn_all(
        IgmnConfig::classic(regions)
            .delta(0.05)
            .novelty(Novelty::ChiSquare { beta: 0.1 }),
        &rows,
    );
    let plan = net.prepare_recall(&["a"], &["b"]).unwrap();
    for z in rows.iter().step_by(37) {
        let want = net.recall(&["a"], &z[..3], &["b"]).unwrap();
        let got = plan.recall(&net, &z[..3]).unwrap();
        assert!(
            close(&want.mean, &got.mean, 1e-9),
            "{:?} vs {:?}",
            want.mean,
            got.mean
        );
        assert!(close(&want.posterior, &got.posterior, 1e-8));
    }
}

/// What `learn` reports as most likely is what `most_likely` said before it (no creation),
/// or the component it created when that one wins.
#[test]
fn learned_reports_the_most_likely_component() {
    let s = random_stream(17, 4, 400, 3, false);
    let mut net = Igmn::new(IgmnConfig::classic(s.regions.clone()).delta(0.1)).unwrap();
    for z in &s.rows {
        let before = if net.is_empty() {
            None
        } else {
            Some(net.most_likely(z).unwrap())
        };
        let out = net.learn(z).unwrap();
        match (out.created, before) {
            (None, Some((id, p))) => {
                assert_eq!(out.most_likely.0, id);
                assert!((out.most_likely.1 - p).abs() < 1e-9);
            }
            (Some(new), _) => {
                let (id, p) = out.most_likely;
                assert!(p > 0.0 && p <= 1.0);
                assert!(id == new || net.component(id).is_ok());
            }
            (None, None) => unreachable!(),
        }
    }
}

proptest! {
    #![proptest_config(Config { cases: 48, rng_seed: RngSeed::Fixed(31_415), failure_persistence: None, ..Config::default() })]

    /// Prepared recall equals `recall` (and `recall_mean`, `posterior_given`,
    /// `log_likelihood_given`) for any given / target / marginalised split, in both engines;
    /// `recall_many` equals row by row.
    #[test]
    fn prepared_recall_equals_recall(seed in any::<u64>(), d in 3usize..=9, n in 30usize..200, k in 1usize..5, naive in any::<bool>(), pick in any::<u64>()) {
        let mut s = random_stream(seed, d, n, k, false);
        // Three regions at least, so that some can be marginalised.
        let all_min: Vec<f64> = s.regions.iter().flat_map(|r| r.min.clone()).collect();
        let all_max: Vec<f64> = s.regions.iter().flat_map(|r| r.max.clone()).collect();
        let cuts = [0, 1, 1 + (d - 1) / 2, d];
        s.regions = (0..3).map(|r| Region::new(format!("r{r}"), all_min[cuts[r]..cuts[r + 1]].to_vec(), all_max[cuts[r]..cuts[r + 1]].to_vec())).collect();
        let cfg = IgmnConfig::classic(s.regions.clone()).delta(0.12).novelty(Novelty::ChiSquare { beta: 0.1 })
            .engine(if naive { Engine::Naive } else { Engine::Fast });
        let net = learn_all(cfg, &s.rows);
        // A split: one target, one or two given, the rest marginalised.
        let t = (pick % 3) as usize;
        let rest: Vec<usize> = (0..3).filter(|&r| r != t).collect();
        let given: Vec<usize> = if pick % 2 == 0 { rest.clone() } else { vec![rest[(pick / 7 % 2) as usize]] };
        let plan = net.prepare_recall(&given, &[t]).unwrap();
        let z = &s.rows[n / 2];
        let vals: Vec<f64> = given.iter().flat_map(|&g| z[cuts[g]..cuts[g + 1]].to_vec()).collect();
        let want = net.recall(&given, &vals, &[t]).unwrap();
        let got = plan.recall(&net, &vals).unwrap();
        prop_assert!(close(&want.posterior, &got.posterior, 1e-8), "{:?} vs {:?}", want.posterior, got.posterior);
        prop_assert!(close(&want.mean, &got.mean, 1e-8), "{:?} vs {:?}", want.mean, got.mean);
        let scale = want.cov.iter().fold(1e-300f64, |m, v| m.max(v.abs()));
        prop_assert!(want.cov.iter().zip(&got.cov).all(|(a, b)| (a - b).abs() <= 1e-7 * scale));
        prop_assert!(close(&plan.recall_mean(&net, &vals).unwrap(), &got.mean, 1e-15));
        let pg = net.posterior_given(&given, &vals).unwrap();
        prop_assert!(close(&plan.posterior(&net, &vals).unwrap(), &pg, 1e-8));
        let ll = net.log_likelihood_given(&given, &vals).unwrap();
        prop_assert!((plan.log_likelihood(&net, &vals).unwrap() - ll).abs() < 1e-8 * ll.abs().max(1.0));
        let rows: Vec<f64> = s.rows[..10].iter().flat_map(|z| given.iter().flat_map(|&g| z[cuts[g]..cuts[g + 1]].to_vec()).collect::<Vec<_>>()).collect();
        let many = plan.recall_many(&net, &rows).unwrap();
        for (i, e) in many.iter().enumerate() {
            prop_assert_eq!(e, &plan.recall(&net, &rows[i * vals.len()..(i + 1) * vals.len()]).unwrap());
        }
    }
}

proptest! {
    #![proptest_config(Config { cases: 24, rng_seed: RngSeed::Fixed(4_402), failure_persistence: None, ..Config::default() })]

    /// A scalar family gives what the direct recall gives for every candidate, in both engines,
    /// whichever regions are fixed and varying, and refuses once the network changed.
    #[test]
    fn a_scalar_family_equals_the_direct_recall(seed in any::<u64>(), d in 3usize..=9, n in 30usize..200, k in 1usize..5, naive in any::<bool>(), pick in any::<u64>()) {
        let s = random_stream(seed, d, n, k, false);
        let all_min: Vec<f64> = s.regions.iter().flat_map(|r| r.min.clone()).collect();
        let all_max: Vec<f64> = s.regions.iter().flat_map(|r| r.max.clone()).collect();
        // Regions: r0 (the first d − 2 values), r1 (one), q (the last): fixed/varying by pick.
        let cuts = [0, d - 2, d - 1, d];
        let regions: Vec<Region> = (0..3).map(|r| Region::new(["r0", "r1", "q"][r], all_min[cuts[r]..cuts[r + 1]].to_vec(), all_max[cuts[r]..cuts[r + 1]].to_vec())).collect();
        let cfg = IgmnConfig::classic(regions).delta(0.12).novelty(Novelty::ChiSquare { beta: 0.1 })
            .engine(if naive { Engine::Naive } else { Engine::Fast });
        let mut net = learn_all(cfg, &s.rows);
        let (fixed, varying) = if pick % 2 == 0 { (0usize, 1usize) } else { (1, 0) };
        let z = &s.rows[n / 2];
        let fv = z[cuts[fixed]..cuts[fixed + 1]].to_vec();
        let family = net.scalar_family(&[fixed], &fv, &[varying], "q").unwrap();
        for row in s.rows.iter().step_by(7).take(6) {
            let vv = row[cuts[varying]..cuts[varying + 1]].to_vec();
            let mut given = vec![0.0; d - 1];
            given[cuts[fixed]..cuts[fixed + 1]].copy_from_slice(&fv);
            given[cuts[varying]..cuts[varying + 1]].copy_from_slice(&vv);
            let want = net.recall_mean(&["r0", "r1"], &given, &["q"]).unwrap()[0];
            let got = family.recall(&net, &vv).unwrap();
            prop_assert!((want - got).abs() <= 1e-8 * want.abs().max(1.0), "{want} vs {got}");
            // The candidate's density: the mixture's marginal over everything but q.
            let (again, log_p) = family.recall_with_density(&net, &vv).unwrap();
            prop_assert_eq!(again.to_bits(), got.to_bits());
            let want_p = net.log_likelihood_given(&["r0", "r1"], &given).unwrap();
            prop_assert!((want_p - log_p).abs() <= 1e-8 * want_p.abs().max(1.0), "{want_p} vs {log_p}");
        }
        net.learn(z).unwrap();
        prop_assert_eq!(family.recall(&net, &z[cuts[varying]..cuts[varying + 1]]), Err(IgmnError::StalePlan));
    }
}

#[test]
fn a_scalar_family_refuses_a_split_that_is_not_one() {
    let net = learn_all(
        IgmnConfig::classic(vec![
            Region::uniform("s", 2, 0.0, 1.0),
            Region::uniform("a", 1, 0.0, 1.0),
            Region::uniform("q", 1, 0.0, 1.0),
        ]),
        &[vec![0.1, 0.2, 0.3, 0.4], vec![0.5, 0.6, 0.7, 0.8]],
    );
    // A two-value target, a region in no list, a target among the given, a wrong length.
    assert!(net.scalar_family(&["a"], &[0.1], &["q"], "s").is_err());
    assert!(
        net.scalar_family(&["s"], &[0.1, 0.2], &[] as &[&str], "q")
            .is_err()
    );
    assert!(matches!(
        net.scalar_family(&["s", "q"], &[0.1, 0.2, 0.3], &["a"], "q"),
        Err(IgmnError::RegionOverlap(_)) | Err(IgmnError::InvalidParameter { .. })
    ));
    assert!(matches!(
        net.scalar_family(&["s"], &[0.1], &["a"], "q"),
        Err(IgmnError::DimensionMismatch { .. })
    ));
    let f = net.scalar_family(&["s"], &[0.1, 0.2], &["a"], "q").unwrap();
    assert!(matches!(
        f.recall(&net, &[0.1, 0.2]),
        Err(IgmnError::DimensionMismatch { .. })
    ));
    assert!(f.recall(&net, &[0.3]).unwrap().is_finite());
}

/// The smallest eigenvalue of F^(−½)·C·F^(−½) for a 2 × 2 block (i, j) of C, F = diag(f).
fn scaled_min_eig(c: &[f64], d: usize, i: usize, j: usize, f: &[f64]) -> f64 {
    let a = c[i * d + i] / f[i];
    let b = c[i * d + j] / (f[i] * f[j]).sqrt();
    let e = c[j * d + j] / f[j];
    0.5 * (a + e) - (0.25 * (a - e).powi(2) + b * b).sqrt()
}

#[test]
fn the_variance_floor_holds_in_every_direction_and_the_engines_agree() {
    // Two perfectly correlated values ramping and one constant: without a floor the component
    // collapses along (1, −1, 0) and along the constant; with it, no direction is narrower.
    let rows: Vec<Vec<f64>> = (0..300)
        .map(|t| {
            let s = (t % 100) as f64 / 100.0;
            vec![s, s, 0.5]
        })
        .collect();
    let cfg = |engine| {
        IgmnConfig::classic(vec![Region::uniform("x", 3, 0.0, 1.0)])
            .delta(0.05)
            .removal(igmn_core::Removal::Off)
            .variance_floor(1.0)
            .engine(engine)
    };
    let mut nets = Vec::new();
    for engine in [Engine::Fast, Engine::Naive] {
        let mut net = Igmn::new(cfg(engine)).unwrap();
        for z in &rows {
            net.learn(z).unwrap();
        }
        let f = vec![0.05f64.powi(2); 3];
        for c in net.components() {
            let cov = c.covariance();
            for (i, j) in [(0, 1), (0, 2), (1, 2)] {
                let m = scaled_min_eig(&cov, 3, i, j, &f);
                assert!(
                    m >= 1.0 - 1e-9,
                    "{engine:?}: component {} block ({i},{j}): {m}",
                    c.id()
                );
            }
        }
        nets.push(net);
    }
    assert_eq!(nets[0].len(), nets[1].len());
    for (a, b) in nets[0].components().zip(nets[1].components()) {
        for (x, y) in a.mean().iter().zip(b.mean()) {
            assert!((x - y).abs() < 1e-9);
        }
    }
    // Without the floor the same flow collapses the constant value far below σ_ini².
    let mut bare = Igmn::new(cfg(Engine::Fast).variance_floor(0.0)).unwrap();
    for z in &rows {
        bare.learn(z).unwrap();
    }
    let thin = bare
        .components()
        .map(|c| c.covariance()[8])
        .fold(f64::INFINITY, f64::min);
    assert!(thin < 0.1 * 0.05f64.powi(2), "{thin}");
    assert!(Igmn::new(cfg(Engine::Fast).variance_floor(1.5)).is_err());
    assert!(Igmn::new(cfg(Engine::Fast).variance_floor(f64::NAN)).is_err());
}

/// A single target value with nothing marginalised (an RL agent's Q from state and action)
/// takes the plan's factorisation-free path: it must agree with the direct recall, in both
/// engines, with the target between given values so the index order is not the trivial one.
#[test]
fn prepared_recall_of_one_value_from_all_others_matches_recall() {
    let s = random_stream(31, 6, 500, 4, false);
    let (lo, hi): (Vec<f64>, Vec<f64>) = s
        .regions
        .iter()
        .flat_map(|r| r.min.iter().copied().zip(r.max.iter().copied()))
        .unzip();
    let regions = vec![
        Region::new("s", lo[..3].to_vec(), hi[..3].to_vec()),
        Region::new("q", lo[3..4].to_vec(), hi[3..4].to_vec()),
        Region::new("a", lo[4..].to_vec(), hi[4..].to_vec()),
    ];
    for engine in [Engine::Fast, Engine::Naive] {
        let net = learn_all(
            IgmnConfig::classic(regions.clone())
                .delta(0.05)
                .engine(engine)
                .novelty(Novelty::ChiSquare { beta: 0.1 }),
            &s.rows,
        );
        assert!(net.len() > 1);
        let plan = net.prepare_recall(&["s", "a"], &["q"]).unwrap();
        for z in s.rows.iter().step_by(29) {
            let given: Vec<f64> = z[..3].iter().chain(&z[4..]).copied().collect();
            let want = net.recall(&["s", "a"], &given, &["q"]).unwrap();
            let got = plan.recall(&net, &given).unwrap();
            assert!(
                close(&want.mean, &got.mean, 1e-9),
                "{:?} vs {:?}",
                want.mean,
                got.mean
            );
            assert!(close(&want.posterior, &got.posterior, 1e-8));
            assert!((want.cov[0] - got.cov[0]).abs() <= 1e-9 * want.cov[0].abs().max(1e-12));
        }
    }
}

proptest! {
    #![proptest_config(Config { cases: 24, rng_seed: RngSeed::Fixed(4_411), failure_persistence: None, ..Config::default() })]

    /// Absorbing with a merge distance merges each incoming component into the nearest one
    /// within it — the choice a search over every Bhattacharyya distance makes (absorb skips
    /// pairs by a lower bound of the distance) — and inserts it otherwise.
    #[test]
    fn absorb_merges_into_the_nearest_within_the_distance(seed in any::<u64>(), d in 1usize..=4, t in 0.0f64..3.0) {
        let s = random_stream(seed, d, 240, 4, true);
        let cfg = IgmnConfig::classic(s.regions.clone()).delta(0.05).novelty(Novelty::ChiSquare { beta: 0.1 });
        let base = learn_all(cfg.clone(), &s.rows[..120]);
        let other = learn_all(cfg, &s.rows[120..]);
        let mut here: Vec<igmn_core::Gaussian> = base.components().map(|c| c.gaussian()).collect();
        for v in other.components() {
            let g = v.gaussian();
            let mut best: Option<(usize, f64)> = None;
            for (j, h) in here.iter().enumerate() {
                let dist = g.bhattacharyya(h).unwrap();
                if dist <= t && best.is_none_or(|(_, b)| dist < b) {
                    best = Some((j, dist));
                }
            }
            match best {
                Some((j, _)) => here[j] = here[j].merge(&g).unwrap(),
                None => here.push(g),
            }
        }
        let mut net = base.clone();
        net.absorb(&other, Absorb::MergeWithin(t)).unwrap();
        prop_assert_eq!(net.len(), here.len());
        for (c, h) in net.components().zip(&here) {
            prop_assert!(close(c.mean(), &h.mean, 1e-9), "{:?} vs {:?}", c.mean(), h.mean);
            prop_assert!((c.sp() - h.weight).abs() <= 1e-9 * h.weight.max(1.0));
        }
    }
}
