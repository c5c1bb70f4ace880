//! The invariant of the core's second pass, over extreme settings: **whatever `learn` accepted,
//! `save` writes and `load` reads back bit for bit**, the reloaded model learns on exactly as
//! the original does, and no model ever holds a non-finite number. D from 1 to 200, δ from 1e-9
//! to 1, every novelty criterion (ε_max up to 1), both update forms, raw densities on and off,
//! both posteriors, every initial spread, a region's own δ, the error of one region only, the
//! variance and learning-rate floors, per-dimension scales from 1e-6 to 1e6, duplicates and
//! outliers.

use igmn_core::{
    AfterCreate, Igmn, IgmnConfig, Novelty, PosteriorForm, Reconstruction, Region, Spread,
    UpdateForm,
};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

use crate::common::*;

fn finite(net: &Igmn) -> bool {
    net.components().all(|c| {
        c.mean().iter().all(|v| v.is_finite())
            && c.precision().iter().all(|v| v.is_finite())
            && c.log_det().is_finite()
            && c.sp().is_finite()
    })
}

proptest! {
    #![proptest_config(Config {
        cases: 40,
        rng_seed: RngSeed::Fixed(7_001),
        failure_persistence: None,
        ..Config::default()
    })]

    #[test]
    fn whatever_learn_accepted_reloads_bit_for_bit(
        seed in any::<u64>(),
        d in prop_oneof![1usize..=12, 13usize..=64, 65usize..=200],
        log_delta in -9.0f64..0.0,
        crit in 0u8..3,
        eps_max in prop_oneof![0.01f64..0.3, 0.3f64..=1.0],
        paper in any::<bool>(),
        raw in any::<bool>(),
        product in any::<bool>(),
        recall_others in any::<bool>(),
        update_all in any::<bool>(),
        removal in 0u8..3,
        log_scale in -6.0f64..6.0,
        spread in 0.0f64..6.0,
        k in 1usize..6,
        floor in prop_oneof![Just(0.0f64), 0.01f64..=1.0],
        spread_kind in 0u8..3,
        region_delta in prop_oneof![Just(None), (-6.0f64..0.0).prop_map(Some)],
        error_first in any::<bool>(),
        recency in prop_oneof![Just(0.0f64), 0.0f64..=0.5],
        dim_deltas in any::<bool>(),
    ) {
        // Work per vector grows as K·D² with K up to about 2D; keep a case near 10⁸ flops.
        // Without removal K can reach n, so also keep n²·D² near 10⁹.
        let n = (100_000_000 / (d * d * d).max(1)).min(30_000 / d).clamp(8, 3000);
        let mut s = random_stream(seed, d, n + n / 4, k, seed % 3 == 0);
        let mut rng = crate::common::Rng::new(seed ^ 0x9e37);
        // Per-dimension scales, log-uniform in [10^(log_scale − spread/2), 10^(log_scale + spread/2)].
        let scales: Vec<f64> = (0..d)
            .map(|_| 10f64.powf((log_scale + spread * (rng.uniform() - 0.5)).clamp(-6.0, 6.0)))
            .collect();
        let mut regions = Vec::new();
        let mut off = 0;
        for r in &s.regions {
            let sc = &scales[off..off + r.dim()];
            regions.push(Region::new(
                r.name.clone(),
                r.min.iter().zip(sc).map(|(v, s)| v * s).collect(),
                r.max.iter().zip(sc).map(|(v, s)| v * s).collect(),
            ));
            off += r.dim();
        }
        for (t, row) in s.rows.iter_mut().enumerate() {
            for (v, sc) in row.iter_mut().zip(&scales) {
                *v *= sc;
            }
            if t % 97 == 13 {
                // An outlier far outside the ranges.
                row.iter_mut().for_each(|v| *v *= 100.0);
            }
        }
        for t in (5..s.rows.len()).step_by(31) {
            // Exact duplicates: d² = 0 for the component they created.
            s.rows[t] = s.rows[t - 1].clone();
        }
        let novelty = match crit {
            0 => Novelty::ErrorDriven { eps_max },
            1 => Novelty::Likelihood { tau: eps_max.min(0.99) },
            _ => Novelty::ChiSquare { beta: eps_max.min(0.99) },
        };
        if let Some(ld) = region_delta {
            regions[0].delta = Some(10f64.powf(ld));
        }
        if dim_deltas {
            // A δ of its own for every dimension of the first region, log-uniform in 10⁻⁶…1.
            regions[0].deltas = (0..regions[0].dim()).map(|_| 10f64.powf(-6.0 * rng.uniform())).collect();
        }
        let spread = match spread_kind {
            0 => Spread::Range,
            1 => Spread::Variance,
            // The data's spread: the scale of each dimension (what a first pass would measure).
            _ => Spread::DataStd(scales.clone()),
        };
        let first = regions[0].name.clone();
        let cfg = IgmnConfig::classic(regions)
            .delta(10f64.powf(log_delta))
            .spread(spread)
            .error_regions(if error_first { vec![first] } else { Vec::new() })
            .recency(recency)
            .novelty(novelty)
            .update_form(if paper { UpdateForm::Paper } else { UpdateForm::Exact })
            .raw_densities(raw)
            .posterior(if product && d <= 24 { PosteriorForm::RegionProduct } else { PosteriorForm::Joint })
            .reconstruction(if recall_others { Reconstruction::RecallOthers } else { Reconstruction::PosteriorMean })
            .after_create(if update_all { AfterCreate::UpdateAll } else { AfterCreate::Nothing })
            .removal(match removal {
                0 => igmn_core::Removal::Absolute,
                1 => igmn_core::Removal::Off,
                _ => igmn_core::Removal::Rate { rho: 0.01 },
            })
            // The floor costs O(D³) per updated component: keep it to the small dimensions.
            .variance_floor(if d <= 24 { floor } else { 0.0 });
        let Ok(mut net) = Igmn::new(cfg) else {
            // δ·range not representable as a variance: refused up front, nothing to test.
            return Ok(());
        };
        for z in &s.rows[..n] {
            let before = net.clone();
            if net.learn(z).is_err() {
                prop_assert_eq!(&net, &before, "a failed learn changed the model");
            }
        }
        prop_assert!(finite(&net), "non-finite model");
        let bytes = net.to_bytes().unwrap();
        let loaded = Igmn::from_bytes(&bytes);
        prop_assert!(loaded.is_ok(), "refused to load: {:?}", loaded.err());
        let mut loaded = loaded.unwrap();
        prop_assert_eq!(&loaded, &net);
        prop_assert_eq!(loaded.to_bytes().unwrap(), bytes.clone());
        for z in &s.rows[n..] {
            let a = net.learn(z).map(|l| (l.created, l.most_likely));
            let b = loaded.learn(z).map(|l| (l.created, l.most_likely));
            prop_assert_eq!(a, b);
        }
        prop_assert!(finite(&net));
        let bytes = net.to_bytes().unwrap();
        prop_assert_eq!(loaded.to_bytes().unwrap(), bytes.clone());
        prop_assert!(Igmn::from_bytes(&bytes).is_ok(), "refused after continuing");
    }
}
