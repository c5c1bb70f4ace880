//! Concept formation on synthetic flows with known regimes.

use igmn_concepts::{ConceptConfig, ConceptFormer};
use igmn_core::Region;

/// A flow alternating between three well-separated regimes of a 10-value "sonar + wheels"
/// vector, each regime with a little deterministic jitter, 60 steps per visit.
fn flow() -> Vec<(usize, Vec<f64>)> {
    let regimes = [
        [1.0, 1.3, 2.0, 5.0, 5.0, 2.0, 1.3, 1.0, 0.4, 0.4],
        [5.0, 5.0, 5.0, 5.0, 5.0, 2.0, 1.3, 1.0, 0.4, 0.4],
        [1.0, 1.3, 2.0, 1.0, 1.0, 2.0, 1.3, 1.0, -0.1, 0.1],
    ];
    let order = [0, 1, 0, 2, 1, 2, 0];
    let mut out = Vec::new();
    for (v, &r) in order.iter().enumerate() {
        for t in 0..60 {
            let k = (v * 60 + t) as f64;
            let z: Vec<f64> = regimes[r]
                .iter()
                .enumerate()
                .map(|(i, x)| x + 0.01 * ((k * 0.7 + i as f64).sin()))
                .collect();
            out.push((r, z));
        }
    }
    out
}

fn config() -> ConceptConfig {
    ConceptConfig::new(vec![
        Region::uniform("sonar", 8, 0.1, 5.0),
        Region::uniform("wheels", 2, -0.5, 0.5),
    ])
}

#[test]
fn one_concept_per_regime_switching_with_the_regime() {
    let mut f = ConceptFormer::new(config()).unwrap();
    let mut concept_of = std::collections::BTreeMap::new();
    for (step, (r, z)) in flow().into_iter().enumerate() {
        let s = f.observe(&z, Some((step as f64, 0.0))).unwrap();
        let c = *concept_of.entry(r).or_insert(s.concept);
        assert_eq!(
            s.concept, c,
            "step {step}: regime {r} read as concept {}",
            s.concept
        );
    }
    assert_eq!(f.concepts().len(), 3);
    let labels: Vec<String> = f.concepts().iter().map(|c| c.label.clone()).collect();
    // Regime 2 turns on the spot with the right wheel faster: counter-clockwise, to the left.
    assert_eq!(
        labels,
        vec!["corridor", "bifurcation", "curve at left/obstacle front"]
    );
    let total: u64 = f.concepts().iter().map(|c| c.active).sum();
    assert_eq!(total, f.steps());
    assert!(f.concepts().iter().all(|c| c.mean_position.is_some()));
}

#[test]
fn deterministic_and_a_second_pass_adds_nothing() {
    let run = || {
        let mut f = ConceptFormer::new(config()).unwrap();
        let seq: Vec<u64> = flow()
            .iter()
            .map(|(_, z)| f.observe(z, None).unwrap().concept)
            .collect();
        (f, seq)
    };
    let (mut f, a) = run();
    let (_, b) = run();
    assert_eq!(a, b);
    let before = f.concepts().len();
    for (_, z) in flow() {
        assert_eq!(f.observe(&z, None).unwrap().created, None);
    }
    assert_eq!(f.concepts().len(), before);
    // Bad input changes nothing.
    let steps = f.steps();
    assert!(f.observe(&[1.0; 3], None).is_err());
    assert!(f.observe(&[1.0; 10], Some((f64::NAN, 0.0))).is_err());
    assert_eq!(f.steps(), steps);
}
