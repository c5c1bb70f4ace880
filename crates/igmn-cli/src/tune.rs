//! `igmn tune`: learn a sample of a stream under a small grid of settings, score each one
//! prequentially (every row's log-likelihood before it is learned) and on a held-out tail, and
//! recommend the best.

use std::io::IsTerminal;

use igmn_core::{Igmn, IgmnConfig, Novelty, Region, Removal};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use crate::error::{CliError, Result};
use crate::table::Table;

/// One setting of the grid and how it did.
#[derive(Debug, Clone)]
pub struct Trial {
    /// δ.
    pub delta: f64,
    /// Novelty criterion.
    pub novelty: Novelty,
    /// Removal rule.
    pub removal: Removal,
    /// Components at the end (or when stopped).
    pub k: usize,
    /// Mean log-likelihood of each training row before it was learned (rows 2…).
    pub prequential: f64,
    /// Mean log-likelihood of the held-out rows.
    pub held_out: f64,
    /// Training rows per second (learning and the prequential score).
    pub rows_per_s: f64,
    /// Stopped because K passed the limit.
    pub stopped: bool,
    /// Components created while learning the training rows.
    pub created: u64,
    /// Training rows learned.
    pub rows: u64,
}

impl Trial {
    /// The `igmn learn` flags of this setting.
    pub fn flags(&self) -> String {
        let nov = match self.novelty {
            Novelty::ErrorDriven { eps_max } => format!("--eps-max {eps_max}"),
            Novelty::Likelihood { tau } => format!("--tau {tau}"),
            Novelty::ChiSquare { beta } => format!("--beta {beta}"),
        };
        let rem = match self.removal {
            Removal::Rate { rho } => format!("--removal rate --rho {rho}"),
            Removal::Absolute => "--removal absolute".into(),
            Removal::Off => "--removal off".into(),
        };
        format!("--delta {} {nov} {rem}", self.delta)
    }
}

/// The δ of the first grid; [`tune`] extends it past an edge the best setting lies on.
pub const DELTAS: [f64; 3] = [0.01, 0.05, 0.2];

/// The largest and the smallest δ an extension goes to.
const DELTA_MAX: f64 = 1.0;
const DELTA_MIN: f64 = 0.001;

/// The grid: [`DELTAS`] × novelty × removal.
pub fn grid() -> Vec<(f64, Novelty, Removal)> {
    grid_of(&DELTAS)
}

/// The settings of a set of δ: each × novelty × removal.
pub fn grid_of(deltas: &[f64]) -> Vec<(f64, Novelty, Removal)> {
    let mut g = Vec::new();
    for &delta in deltas {
        for novelty in [
            Novelty::ErrorDriven { eps_max: 0.1 },
            Novelty::ChiSquare { beta: 0.1 },
            Novelty::ChiSquare { beta: 0.01 },
        ] {
            for removal in [Removal::Rate { rho: 0.01 }, Removal::Absolute, Removal::Off] {
                g.push((delta, novelty, removal));
            }
        }
    }
    g
}

/// `igmn tune DATA`: reads up to `max_rows` rows (all columns, one region each, ranges from the
/// sample), holds out the last `holdout` fraction, runs the grid in parallel, prints the table
/// best first and the recommended flags. A setting whose model passes `max_k` components is
/// stopped (it is too slow to be a good choice, and its row says so).
pub fn tune(
    data: &str,
    max_rows: usize,
    holdout: f64,
    max_k: usize,
    ignore: &[String],
    classes: &[String],
    quiet: bool,
) -> Result<()> {
    if !(holdout > 0.0 && holdout < 1.0) {
        return Err(CliError::Usage("--holdout must lie in (0, 1)".into()));
    }
    let mut table = Table::open(data)?;
    let ignored = crate::run::ignored_columns(ignore, table.header(), table.name())?;
    let class_cols = crate::run::class_columns(classes, &ignored, &table)?;
    let numeric: Vec<usize> = (0..table.header().len())
        .filter(|c| !ignored.contains(c) && !class_cols.contains(c))
        .collect();
    // Each class column as `igmn learn --classes` learns it: one region of 0/1 indicators.
    let class_regions = if class_cols.is_empty() {
        Vec::new()
    } else {
        crate::run::one_hot_classes(&mut table, &[data.to_string()], &class_cols)?
    };
    let mut cols = numeric.clone();
    cols.extend(class_regions.iter().flat_map(|r| r.1.iter().copied()));
    let names: Vec<String> = numeric.iter().map(|&c| table.header()[c].clone()).collect();
    let d = cols.len();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut z = vec![0.0; d];
    while rows.len() < max_rows && table.next_row(&cols, &mut z)? {
        rows.push(z.clone());
    }
    if rows.len() < 10 {
        return Err(CliError::Empty {
            file: data.into(),
            msg: format!("{} rows: tune needs at least 10", rows.len()),
        });
    }
    let mut regions = Vec::with_capacity(names.len() + class_regions.len());
    for (i, name) in names.iter().enumerate() {
        let lo = rows.iter().map(|r| r[i]).fold(f64::INFINITY, f64::min);
        let hi = rows.iter().map(|r| r[i]).fold(f64::NEG_INFINITY, f64::max);
        if hi <= lo {
            return Err(CliError::Spec(format!(
                "{data}: column `{name}` is constant ({lo}) in the sample: its range is empty"
            )));
        }
        regions.push(Region::new(name.clone(), vec![lo], vec![hi]).with_labels(vec![name.clone()]));
    }
    for (name, cols, found) in &class_regions {
        let k = cols.len();
        let labels = found
            .iter()
            .map(|c| crate::table::class_column(name, c))
            .collect();
        regions.push(Region::new(name.clone(), vec![0.0; k], vec![1.0; k]).with_labels(labels));
    }
    let cut = ((rows.len() as f64) * (1.0 - holdout)).round() as usize;
    let (train, test) = rows.split_at(cut.clamp(1, rows.len() - 1));
    let run_grid = |g: Vec<(f64, Novelty, Removal)>| -> Result<Vec<Trial>> {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b =
                ProgressBar::with_draw_target(Some(g.len() as u64), ProgressDrawTarget::stderr());
            if let Ok(s) = ProgressStyle::with_template("{bar:40} {pos}/{len} settings, ETA {eta}")
            {
                b.set_style(s);
            }
            b
        });
        let out = g
            .par_iter()
            .map(|&(delta, novelty, removal)| {
                let t = run_one(&regions, delta, novelty, removal, train, test, max_k);
                if let Some(b) = &bar {
                    b.inc(1);
                }
                t.map(|(t, _)| t)
            })
            .collect::<Result<Vec<_>>>();
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        out
    };
    // Settings that `igmn learn` would warn about (they churn, by its rule) come after those it
    // would not: the recommendation is never one that learn then calls a poor fit, unless
    // every setting churns.
    let order = |trials: &mut Vec<Trial>| {
        let churns = |t: &Trial| crate::run::churns(t.created, t.k, t.rows).is_some();
        trials.sort_by(|a, b| {
            a.stopped
                .cmp(&b.stopped)
                .then(churns(a).cmp(&churns(b)))
                .then(b.held_out.total_cmp(&a.held_out))
                .then(a.delta.total_cmp(&b.delta))
        })
    };
    let mut deltas = DELTAS.to_vec();
    let mut trials = run_grid(grid())?;
    order(&mut trials);
    // The best δ on an edge of the grid says the grid is too narrow: extend it that way (×2
    // up to 1, ÷2.5 down to 0.001) until the best lies inside, so the recommendation is never
    // "the largest value tried".
    let mut extended = Vec::new();
    loop {
        let best = trials[0].delta;
        let top = deltas.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let bottom = deltas.iter().copied().fold(f64::INFINITY, f64::min);
        let next = if trials[0].held_out.is_finite() && best >= top && top < DELTA_MAX {
            (top * 2.0).min(DELTA_MAX)
        } else if trials[0].held_out.is_finite() && best <= bottom && bottom > DELTA_MIN {
            (bottom / 2.5).max(DELTA_MIN)
        } else {
            break;
        };
        deltas.push(next);
        extended.push(next);
        trials.extend(run_grid(grid_of(&[next]))?);
        order(&mut trials);
    }
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    let pipe = |e: std::io::Error| {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            CliError::BrokenPipe
        } else {
            CliError::io("<stdout>", e)
        }
    };
    writeln!(
        out,
        "delta,novelty,removal,k,prequential_log_lik,held_out_log_lik,rows_per_s,stopped,churns"
    )
    .map_err(pipe)?;
    for t in &trials {
        writeln!(
            out,
            "{},{},{},{},{},{},{:.0},{},{}",
            t.delta,
            match t.novelty {
                Novelty::ErrorDriven { eps_max } => format!("eps_max={eps_max}"),
                Novelty::Likelihood { tau } => format!("tau={tau}"),
                Novelty::ChiSquare { beta } => format!("beta={beta}"),
            },
            match t.removal {
                Removal::Rate { rho } => format!("rate(rho={rho})"),
                Removal::Absolute => "absolute".into(),
                Removal::Off => "off".into(),
            },
            t.k,
            t.prequential,
            t.held_out,
            t.rows_per_s,
            t.stopped,
            crate::run::churns(t.created, t.k, t.rows).is_some()
        )
        .map_err(pipe)?;
    }
    out.flush().map_err(pipe)?;
    if !quiet {
        let best = &trials[0];
        if !extended.is_empty() {
            eprintln!(
                "the best δ lay on an edge of the grid {DELTAS:?}, so δ = {} {} tried too",
                extended
                    .iter()
                    .map(|d| d.to_string())
                    .collect::<Vec<_>>()
                    .join(", "),
                if extended.len() == 1 { "was" } else { "were" }
            );
        }
        // A command that runs as printed: a file (ranges from data need two passes), and
        // --no-header when this run had it.
        let file = if data == "-" { "DATA_FILE" } else { data };
        let nh = if crate::table::no_header() {
            " --no-header"
        } else {
            ""
        };
        let mut ig = if ignore.is_empty() {
            String::new()
        } else {
            format!(" --ignore {}", ignore.join(","))
        };
        if !classes.is_empty() {
            ig.push_str(&format!(" --classes {}", classes.join(",")));
        }
        eprintln!(
            "{} training rows, {} held out; best held-out mean log-likelihood {:.4} with K = {}:\n  igmn learn {file} --model MODEL --range-from-data{nh}{ig} {}",
            train.len(),
            test.len(),
            best.held_out,
            best.k,
            best.flags()
        );
        if train.len() < 1000 {
            eprintln!(
                "  (from only {} training rows: read more with --rows)",
                train.len()
            );
        }
        if let Some(why) =
            crate::run::churns(best.created, best.k, best.rows).filter(|_| !best.stopped)
        {
            eprintln!(
                "  every setting churns on the sample, this one too ({why}): `igmn learn` will \
                 say so; the stream may need a --regions split or --variance-floor"
            );
        }
        // One batch-EM pass over the training rows from the best model: worth recommending
        // when it raises the held-out score.
        if best.held_out.is_finite() {
            let (_, net) = run_one(
                &regions,
                best.delta,
                best.novelty,
                best.removal,
                train,
                test,
                max_k,
            )?;
            let mut net = net;
            let flat: Vec<f64> = train.iter().flatten().copied().collect();
            let acc = net.em_accumulate(&flat)?;
            net.em_apply(&acc)?;
            let refined = mean_log_likelihood(&net, test)?;
            if refined.is_finite() && refined > best.held_out + 0.01 {
                eprintln!(
                    "  then one refinement raised the held-out mean log-likelihood from {:.4} to \
                     {refined:.4}: igmn refine --model MODEL {file}{nh} --iters 1",
                    best.held_out
                );
            } else {
                eprintln!(
                    "  (one refinement, igmn refine, moved the held-out mean log-likelihood from \
                     {:.4} to {refined:.4}: not worth it here)",
                    best.held_out
                );
            }
        }
    }
    Ok(())
}

/// Mean log-likelihood of rows.
fn mean_log_likelihood(net: &Igmn, rows: &[Vec<f64>]) -> Result<f64> {
    let mut s = 0.0;
    for z in rows {
        s += net.log_likelihood(z)?;
    }
    Ok(s / rows.len() as f64)
}

fn run_one(
    regions: &[Region],
    delta: f64,
    novelty: Novelty,
    removal: Removal,
    train: &[Vec<f64>],
    test: &[Vec<f64>],
    max_k: usize,
) -> Result<(Trial, Igmn)> {
    let cfg = IgmnConfig::new(regions.to_vec())
        .delta(delta)
        .novelty(novelty)
        .removal(removal)
        .parallelism(igmn_core::Parallelism::Sequential);
    let mut net = Igmn::new(cfg)?;
    let start = std::time::Instant::now();
    let (mut sum, mut n) = (0.0, 0u64);
    let mut stopped = false;
    for z in train {
        if !net.is_empty() {
            sum += net.log_likelihood(z)?;
            n += 1;
        }
        net.learn(z)?;
        if net.len() > max_k {
            stopped = true;
            break;
        }
    }
    let secs = start.elapsed().as_secs_f64().max(1e-9);
    // A stopped setting, or one whose removal rule emptied the model, scores −∞.
    let held_out = if stopped || net.is_empty() {
        f64::NEG_INFINITY
    } else {
        mean_log_likelihood(&net, test)?
    };
    let trial = Trial {
        delta,
        novelty,
        removal,
        k: net.len(),
        prequential: sum / n.max(1) as f64,
        held_out,
        rows_per_s: (n + 1) as f64 / secs,
        stopped,
        created: net.stats().created,
        rows: n + 1,
    };
    Ok((trial, net))
}
