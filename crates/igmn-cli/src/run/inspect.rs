//! `igmn inspect`: a model's settings and components, as text or JSON.
use std::io::Write;

use igmn_core::Igmn;
use serde::Serialize;

use super::{fmt_num, load_model, write_err};
use crate::error::Result;

/// `igmn inspect --json` (schema in docs/cli.md; `schema` is its version).
#[derive(Serialize)]
struct Inspect<'a> {
    schema: u32,
    file: &'a str,
    dim: usize,
    config: ConfigOut,
    stats: igmn_core::Stats,
    /// The model's notes (`igmn.ignore`: the columns `learn --ignore` named, one per line).
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    notes: std::collections::BTreeMap<String, String>,
    /// With `--summary`: totals over all components (`components` then lists the largest).
    #[serde(skip_serializing_if = "Option::is_none")]
    summary: Option<Summary>,
    components: Vec<ComponentOut>,
}

#[derive(Serialize)]
struct RegionOut {
    name: String,
    columns: Vec<String>,
    min: Vec<f64>,
    max: Vec<f64>,
    /// Each column's own δ (`learn --column-delta`), when the region has them.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    deltas: Vec<f64>,
}

/// The configuration in the spellings of `igmn learn`'s flags.
#[derive(Serialize)]
struct ConfigOut {
    regions: Vec<RegionOut>,
    delta: f64,
    novelty: String,
    novelty_parameter: f64,
    novelty_threshold: f64,
    reconstruction: &'static str,
    removal: &'static str,
    #[serde(skip_serializing_if = "Option::is_none")]
    rho: Option<f64>,
    v_min: f64,
    sp_min: f64,
    update: &'static str,
    after_create: &'static str,
    pd_loss: &'static str,
    posterior: &'static str,
    raw_densities: bool,
    engine: &'static str,
    parallelism: &'static str,
    refresh_every: u32,
    variance_floor: f64,
    spread: &'static str,
    error_regions: Vec<String>,
    recency: f64,
    sigma_ini: Vec<f64>,
}

#[derive(Serialize)]
struct RegionPart {
    name: String,
    mean: Vec<f64>,
    /// Row-major D_r × D_r block of the covariance.
    covariance: Vec<f64>,
}

#[derive(Serialize)]
struct ComponentOut {
    id: u64,
    prior: f64,
    sp: f64,
    age: u64,
    silenced: bool,
    mean: Vec<f64>,
    /// Row-major D × D.
    covariance: Vec<f64>,
    regions: Vec<RegionPart>,
}

fn config_out(net: &Igmn) -> ConfigOut {
    use igmn_core::{
        AfterCreate, Engine, Novelty, Parallelism, PdLoss, PosteriorForm, Reconstruction, Removal,
        UpdateForm,
    };
    let cfg = net.config();
    let raw = cfg.raw();
    let (novelty, param) = match raw.novelty {
        Novelty::ErrorDriven { eps_max } => ("eps-max", eps_max),
        Novelty::Likelihood { tau } => ("tau", tau),
        Novelty::ChiSquare { beta } => ("beta", beta),
    };
    ConfigOut {
        regions: cfg
            .regions()
            .iter()
            .map(|r| RegionOut {
                name: r.name.clone(),
                columns: r.labels.clone(),
                min: r.min.clone(),
                max: r.max.clone(),
                deltas: r.deltas.clone(),
            })
            .collect(),
        delta: raw.delta,
        novelty: novelty.into(),
        novelty_parameter: param,
        novelty_threshold: cfg.threshold(),
        reconstruction: match raw.reconstruction {
            Reconstruction::PosteriorMean => "posterior-mean",
            Reconstruction::RecallOthers => "recall-others",
        },
        removal: match raw.removal {
            Removal::Rate { .. } => "rate",
            Removal::Absolute => "absolute",
            Removal::Off => "off",
        },
        rho: match raw.removal {
            Removal::Rate { rho } => Some(rho),
            _ => None,
        },
        v_min: cfg.v_min(),
        sp_min: cfg.sp_min(),
        update: match raw.update_form {
            UpdateForm::Exact => "exact",
            UpdateForm::Paper => "paper",
        },
        after_create: match raw.after_create {
            AfterCreate::Nothing => "nothing",
            AfterCreate::UpdateAll => "update-all",
        },
        pd_loss: match raw.pd_loss {
            PdLoss::KeepPrevious => "keep-previous",
            PdLoss::Silence => "silence",
        },
        posterior: match raw.posterior {
            PosteriorForm::Joint => "joint",
            PosteriorForm::RegionProduct => "region-product",
        },
        raw_densities: raw.raw_densities,
        variance_floor: raw.variance_floor,
        spread: match raw.spread {
            igmn_core::Spread::Range => "range",
            igmn_core::Spread::Variance => "variance",
            igmn_core::Spread::DataStd(_) => "data-std",
        },
        error_regions: raw.error_regions.clone(),
        recency: raw.recency,
        engine: match raw.engine {
            Engine::Fast => "fast",
            Engine::Naive => "naive",
        },
        parallelism: match raw.parallelism {
            Parallelism::Auto => "auto",
            Parallelism::Sequential => "sequential",
            Parallelism::Parallel => "parallel",
        },
        refresh_every: raw.refresh_every,
        sigma_ini: cfg.sigma_ini().to_vec(),
    }
}

/// A number with six decimals, or in exponent form when it is very large or small (never
/// hundreds of digits).
fn fixed(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-4..1e9).contains(&a) || !a.is_finite() {
        format!("{v:.6}")
    } else {
        format!("{v:.6e}")
    }
}

/// How many components `--summary` lists (the largest priors).
const SUMMARY_COMPONENTS: usize = 10;

/// What `--summary` says of all components instead of listing them.
#[derive(Serialize)]
struct Summary {
    components: usize,
    silenced: usize,
    prior_max: f64,
    prior_median: f64,
    prior_min: f64,
    sp_total: f64,
    age_max: u64,
    /// How many components are listed (the largest priors first).
    listed: usize,
}

/// `igmn inspect`; `summary`: totals and the largest components only (for large models).
pub fn inspect(model: &str, json: bool, summary: bool) -> Result<()> {
    let net = load_model(model)?;
    let cfg = net.config();
    let d = net.dim();
    let spans: Vec<(String, std::ops::Range<usize>)> = (0..cfg.regions().len())
        .map(|r| {
            (
                cfg.regions()[r].name.clone(),
                cfg.span(r).expect("a region index"),
            )
        })
        .collect();
    let components: Vec<ComponentOut> = net
        .components()
        .map(|c| {
            let cov = c.covariance();
            ComponentOut {
                id: c.id(),
                prior: c.prior(),
                sp: c.sp(),
                age: c.age(),
                silenced: c.is_silenced(),
                mean: c.mean().to_vec(),
                regions: spans
                    .iter()
                    .map(|(name, sp)| RegionPart {
                        name: name.clone(),
                        mean: c.mean()[sp.clone()].to_vec(),
                        covariance: sp
                            .clone()
                            .flat_map(|i| sp.clone().map(move |j| (i, j)))
                            .map(|(i, j)| cov[i * d + j])
                            .collect(),
                    })
                    .collect(),
                covariance: cov,
            }
        })
        .collect();
    let mut components = components;
    let summary = summary.then(|| {
        let mut priors: Vec<f64> = components.iter().map(|c| c.prior).collect();
        priors.sort_by(|a, b| a.total_cmp(b));
        let out = Summary {
            components: components.len(),
            silenced: components.iter().filter(|c| c.silenced).count(),
            prior_max: priors.last().copied().unwrap_or(f64::NAN),
            prior_median: priors.get(priors.len() / 2).copied().unwrap_or(f64::NAN),
            prior_min: priors.first().copied().unwrap_or(f64::NAN),
            sp_total: components.iter().map(|c| c.sp).sum(),
            age_max: components.iter().map(|c| c.age).max().unwrap_or(0),
            listed: components.len().min(SUMMARY_COMPONENTS),
        };
        components.sort_by(|a, b| b.prior.total_cmp(&a.prior).then(a.id.cmp(&b.id)));
        components.truncate(SUMMARY_COMPONENTS);
        out
    });
    let doc = Inspect {
        schema: 1,
        file: model,
        dim: d,
        config: config_out(&net),
        stats: net.stats().clone(),
        notes: net.notes().clone(),
        summary,
        components,
    };
    let mut out = std::io::stdout().lock();
    if json {
        serde_json::to_writer_pretty(&mut out, &doc).map_err(write_err)?;
        writeln!(out).map_err(write_err)?;
        return Ok(());
    }
    let mut text = String::new();
    use std::fmt::Write as _;
    let c = &doc.config;
    let _ = writeln!(text, "model {model}: D = {d}, {} components", net.len());
    let _ = writeln!(text, "regions:");
    for r in &c.regions {
        let dom: Vec<String> = r
            .min
            .iter()
            .zip(&r.max)
            .map(|(a, b)| format!("[{}, {}]", fmt_num(*a), fmt_num(*b)))
            .collect();
        let own = if r.deltas.is_empty() {
            String::new()
        } else {
            let d: Vec<String> = r.deltas.iter().map(|v| fmt_num(*v)).collect();
            format!("  δ {}", d.join(" "))
        };
        let _ = writeln!(
            text,
            "  {:<12} columns [{}]  domain {}{own}",
            r.name,
            r.columns.join(", "),
            dom.join(" ")
        );
    }
    let _ = writeln!(
        text,
        "config: --delta {} --{} {} --reconstruction {} --removal {}{} --v-min {} --sp-min {} \
         --update {} --after-create {} --pd-loss {} --engine {} --parallelism {} --refresh-every {} \
         --variance-floor {} --spread {}{} --recency {}{}",
        c.delta,
        c.novelty,
        c.novelty_parameter,
        c.reconstruction,
        c.removal,
        c.rho.map_or(String::new(), |r| format!(" --rho {r}")),
        c.v_min,
        c.sp_min,
        c.update,
        c.after_create,
        c.pd_loss,
        c.engine,
        c.parallelism,
        c.refresh_every,
        c.variance_floor,
        c.spread,
        if c.error_regions.is_empty() {
            String::new()
        } else {
            format!(" --error-regions {}", c.error_regions.join(","))
        },
        c.recency,
        if c.raw_densities {
            " --raw-densities"
        } else {
            ""
        }
    );
    let st = &doc.stats;
    let _ = writeln!(
        text,
        "stats: learned {}, created {}, removed {}, pd violations {}",
        st.learned, st.created, st.removed, st.pd_violations
    );
    for (k, v) in &doc.notes {
        let _ = writeln!(text, "note {k}: {}", v.replace('\n', ", "));
    }
    match &doc.summary {
        Some(sm) => {
            let _ = writeln!(
                text,
                "summary: {} components ({} silenced); prior max {} median {} min {}; sp total \
                 {}; oldest age {}",
                sm.components,
                sm.silenced,
                fixed(sm.prior_max),
                fixed(sm.prior_median),
                fixed(sm.prior_min),
                fixed(sm.sp_total),
                sm.age_max
            );
            let _ = writeln!(
                text,
                "components (the {} largest priors of {}):",
                sm.listed, sm.components
            );
        }
        None => {
            let _ = writeln!(text, "components:");
        }
    }
    for comp in &doc.components {
        let sd: Vec<f64> = (0..d)
            .map(|i| comp.covariance[i * d + i].max(0.0).sqrt())
            .collect();
        let _ = writeln!(
            text,
            "  #{:<5} prior {:.4}  sp {:.2}  age {}{}",
            comp.id,
            comp.prior,
            comp.sp,
            comp.age,
            if comp.silenced { "  (silenced)" } else { "" }
        );
        let _ = writeln!(
            text,
            "         mean [{}]",
            comp.mean
                .iter()
                .map(|&v| fixed(v))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let _ = writeln!(
            text,
            "         std  [{}]",
            sd.iter().map(|&v| fixed(v)).collect::<Vec<_>>().join(", ")
        );
        if d > 1 {
            let _ = writeln!(text, "         correlations:");
            for i in 0..d {
                let row: Vec<String> = (0..d)
                    .map(|j| {
                        let r = comp.covariance[i * d + j] / (sd[i] * sd[j]).max(f64::MIN_POSITIVE);
                        format!("{r:+.3}")
                    })
                    .collect();
                let _ = writeln!(text, "           {}", row.join(" "));
            }
        }
    }
    out.write_all(text.as_bytes()).map_err(write_err)?;
    Ok(())
}
