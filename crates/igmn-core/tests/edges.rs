//! The edges found by the core's second review: every model that learned saves and reloads bit
//! for bit, no configuration makes a model non-finite, and the small defects stay fixed. Each
//! test here failed on the code before its fix.

use igmn_core::{AfterCreate, Engine, Igmn, IgmnConfig, IgmnError, Novelty, Region, UpdateForm};

use crate::common::*;

/// Save → load returns the same model, and the loaded one learns on identically.
fn assert_round_trip(net: &Igmn, more: &[Vec<f64>]) {
    let bytes = net.to_bytes().expect("save");
    let mut loaded = Igmn::from_bytes(&bytes).expect("a model that learned must load");
    assert_eq!(&loaded, net);
    assert_eq!(loaded.to_bytes().unwrap(), bytes, "saved bytes are stable");
    let mut a = net.clone();
    for z in more {
        let ra = a.learn(z).map(|l| l.created);
        let rb = loaded.learn(z).map(|l| l.created);
        assert_eq!(ra, rb);
    }
    assert_eq!(a.to_bytes().unwrap(), loaded.to_bytes().unwrap());
}

fn exactly_symmetric(m: &[f64], d: usize) -> bool {
    (0..d).all(|i| (0..d).all(|j| m[i * d + j].to_bits() == m[j * d + i].to_bits()))
}

/// The rank-one step wrote (s·u_i)·u_j into (i, j) and (s·u_j)·u_i into (j, i): not the same
/// double, so precisions drifted out of symmetry (1e-9 … 5e-8) and the loader refused them.
/// Settings of the report: 10 overlapping clusters, β = 0.1, δ = 0.1, FIGMN's update-all,
/// exact form, v_min = 200.
#[test]
fn precisions_stay_exactly_symmetric_and_reload() {
    let s = random_stream(2024, 10, 6000, 10, false);
    let cfg = IgmnConfig::classic(s.regions.clone())
        .delta(0.1)
        .novelty(Novelty::ChiSquare { beta: 0.1 })
        .after_create(AfterCreate::UpdateAll)
        .update_form(UpdateForm::Exact)
        .v_min(200.0);
    let net = learn_all(cfg, &s.rows[..5000]);
    for c in net.components() {
        assert!(
            exactly_symmetric(&c.precision(), 10),
            "component {}",
            c.id()
        );
    }
    assert_round_trip(&net, &s.rows[5000..]);
}

/// 24 sonar-like columns, δ = 0.01 and a lax ε_max: the first defect's report.
#[test]
fn sonar_like_stream_with_lax_novelty_reloads() {
    let mut rng = Rng::new(5);
    let rows: Vec<Vec<f64>> = (0..1500)
        .map(|t| {
            let phase = t as f64 * 0.01;
            (0..24)
                .map(|i| {
                    (2.5 + 2.0 * (phase + i as f64 * 0.3).sin() + 0.05 * rng.normal())
                        .clamp(0.0, 5.0)
                })
                .collect()
        })
        .collect();
    for eps in [0.7, 1.0] {
        let cfg = IgmnConfig::classic(vec![Region::uniform("sonar", 24, 0.0, 5.0)])
            .novelty(Novelty::ErrorDriven { eps_max: eps });
        let net = learn_all(cfg, &rows[..1200]);
        for c in net.components() {
            assert!(exactly_symmetric(&c.precision(), 24));
        }
        assert_round_trip(&net, &rows[1200..]);
    }
}

/// δ = 1e-8 (D = 1): the Sherman–Morrison step cancels catastrophically when ω·d² is huge
/// (Λ' = Λ − s·u² with s·u² ≈ Λ); the precision drifted 3.6e-4 from the covariance the naive
/// engine keeps, unnoticed until the loader refused the file.
#[test]
fn huge_mahalanobis_updates_do_not_drift() {
    let rows: Vec<Vec<f64>> = (0..400)
        .map(|t| vec![((t * 37) % 101) as f64 / 100.0])
        .collect();
    let base = IgmnConfig::classic(vec![Region::uniform("x", 1, 0.0, 1.0)])
        .delta(1e-8)
        .novelty(Novelty::ErrorDriven { eps_max: 1.0 });
    let fast = learn_all(base.clone(), &rows[..300]);
    let naive = learn_all(base.engine(Engine::Naive), &rows[..300]);
    assert_eq!(fast.len(), naive.len());
    for (a, b) in fast.components().zip(naive.components()) {
        let (ca, cb) = (a.covariance()[0], b.covariance()[0]);
        assert!((ca - cb).abs() <= 1e-9 * cb.abs(), "{ca} vs {cb}");
        assert!((a.log_det() - b.log_det()).abs() <= 1e-9 * b.log_det().abs().max(1.0));
    }
    assert_round_trip(&fast, &rows[300..]);
}

/// `raw_densities` at D = 128, δ = 0.001: a density of e^766 was clamped to f64::MAX, times
/// sp > 1 gave ∞, ∞/∞ = NaN, and NaN went into every component.
#[test]
fn raw_densities_never_make_a_non_finite_model() {
    let d = 128;
    let cfg = IgmnConfig::classic(vec![Region::uniform("z", d, 0.0, 1.0)])
        .delta(0.001)
        .raw_densities(true)
        .novelty(Novelty::ErrorDriven { eps_max: 1.0 });
    let mut net = Igmn::new(cfg).unwrap();
    let mut rows = Vec::new();
    for t in 0..12 {
        rows.push(
            (0..d)
                .map(|i| 0.5 + 1e-4 * ((t * 7 + i) % 5) as f64)
                .collect::<Vec<_>>(),
        );
    }
    for z in &rows[..10] {
        net.learn(z).unwrap();
    }
    for c in net.components() {
        assert!(c.mean().iter().all(|v| v.is_finite()));
        assert!(c.precision().iter().all(|v| v.is_finite()));
        assert!(c.sp().is_finite() && c.log_det().is_finite());
    }
    assert_round_trip(&net, &rows[10..]);
}

/// a^D underflowed for D ≥ 1023 at ω = ½: log|C| became −∞ and a Cholesky refresh had to
/// repair what the closed form gives exactly.
#[test]
fn log_det_update_is_in_log_space() {
    let d = 1100;
    let cfg = IgmnConfig::classic(vec![Region::uniform("z", d, 0.0, 1.0)])
        .delta(0.1)
        .novelty(Novelty::ErrorDriven { eps_max: 1.0 })
        .removal(igmn_core::Removal::Off);
    let mut net = Igmn::new(cfg).unwrap();
    let z0 = vec![0.5; d];
    let mut z1 = z0.clone();
    z1[0] += 0.01;
    net.learn(&z0).unwrap();
    net.learn(&z1).unwrap();
    assert_eq!(net.stats().refreshes, 0, "no repair needed");
    let c = net.components().next().unwrap();
    // ω = ½: log|C'| = D·ln ½ + log|C| + ln(1 + ½·d²), d² = (0.01/0.1)² = 0.01.
    let want = d as f64 * (0.5f64).ln() + d as f64 * (0.01f64).ln() + (1.0f64 + 0.5 * 0.01).ln();
    assert!(
        (c.log_det() - want).abs() < 1e-9 * want.abs(),
        "{} vs {want}",
        c.log_det()
    );
}

/// sp ≈ 1e-17 made ω round to 1 and the exact form report a "PD violation" (0/0).
#[test]
fn sp_below_one_is_refused() {
    let cfg = IgmnConfig::classic(vec![Region::uniform("x", 1, 0.0, 1.0)]);
    let mut net = Igmn::new(cfg).unwrap();
    for sp in [1e-17, 0.5, 0.999] {
        assert!(matches!(
            net.insert_component(&[0.5], &[0.01], sp, 1),
            Err(IgmnError::InvalidParameter { name: "sp", .. })
        ));
    }
    assert!(net.is_empty());
    net.insert_component(&[0.5], &[0.01], 1.375, 1).unwrap();
    // A file whose component has sp < 1 is corrupt.
    let mut bytes = net.to_bytes().unwrap();
    let sp1 = 1.375f64.to_le_bytes();
    let pos = bytes
        .windows(8)
        .rposition(|w| w == sp1)
        .expect("sp is stored as a plain f64");
    bytes[pos..pos + 8].copy_from_slice(&0.25f64.to_le_bytes());
    fix_checksum(&mut bytes);
    match Igmn::from_bytes(&bytes) {
        Err(IgmnError::CorruptModel(m)) => assert!(m.contains("sp"), "{m}"),
        other => panic!("{other:?}"),
    }
}

fn fix_checksum(bytes: &mut [u8]) {
    let n = bytes.len();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in &bytes[20..n - 8] {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    bytes[n - 8..].copy_from_slice(&h.to_le_bytes());
}

/// `CheckedConfig::span` panicked on an index past the last region.
#[test]
fn span_of_a_missing_region_is_an_error() {
    let cfg = IgmnConfig::classic(vec![Region::uniform("x", 2, 0.0, 1.0)])
        .check()
        .unwrap();
    assert_eq!(cfg.span(0), Ok(0..2));
    assert!(matches!(
        cfg.span(1),
        Err(IgmnError::RegionIndex { index: 1, count: 1 })
    ));
}

/// `chi2_quantile` returned NaN for p outside (0, 1) in release builds.
#[test]
fn chi2_quantile_rejects_bad_arguments() {
    for (p, k) in [
        (1.5, 2.0),
        (-0.1, 2.0),
        (f64::NAN, 2.0),
        (0.5, 0.0),
        (0.5, f64::NAN),
    ] {
        assert!(
            matches!(
                igmn_core::chi2_quantile(p, k),
                Err(IgmnError::InvalidParameter { .. })
            ),
            "p = {p}, k = {k}"
        );
    }
    let q = igmn_core::chi2_quantile(0.9, 2.0).unwrap();
    assert!((q - 4.605_170_185_988_092).abs() < 1e-9);
}

/// A conditional with nothing given and nothing asked (the prior over the components, the log
/// likelihood of no values) panicked in the fast engine once the marginal's rows were gathered
/// by chunks of the (empty) marginal's width; the naive engine and the code before gave the
/// prior and log 1.
#[test]
fn nothing_given_gives_the_prior_in_both_engines() {
    for engine in [Engine::Fast, Engine::Naive] {
        let cfg = IgmnConfig::classic(vec![
            Region::uniform("x", 1, 0.0, 1.0),
            Region::uniform("y", 1, 0.0, 1.0),
        ])
        .engine(engine);
        let mut net = Igmn::new(cfg).unwrap();
        for i in 0..50 {
            let x = i as f64 / 50.0;
            net.learn(&[x, (x * 6.0).sin() * 0.5 + 0.5]).unwrap();
        }
        let none: [&str; 0] = [];
        let prior = net.posterior_given(&none, &[]).unwrap();
        assert_eq!(prior.len(), net.len());
        assert!((prior.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        let ll = net.log_likelihood_given(&none, &[]).unwrap();
        assert!(
            ll.abs() < 1e-12,
            "{engine:?}: log likelihood of nothing {ll}"
        );
    }
}
