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

/// The grid: δ × novelty × removal.
pub fn grid() -> Vec<(f64, Novelty, Removal)> {
    let mut g = Vec::new();
    for delta in [0.01, 0.05, 0.2] {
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
    quiet: bool,
) -> Result<()> {
    if !(holdout > 0.0 && holdout < 1.0) {
        return Err(CliError::Usage("--holdout must lie in (0, 1)".into()));
    }
    let mut table = Table::open(data)?;
    let ignored = crate::run::ignored_columns(ignore, table.header(), table.name())?;
    let cols: Vec<usize> = (0..table.header().len())
        .filter(|c| !ignored.contains(c))
        .collect();
    let names: Vec<String> = cols.iter().map(|&c| table.header()[c].clone()).collect();
    let d = names.len();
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
    let mut regions = Vec::with_capacity(d);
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
    let cut = ((rows.len() as f64) * (1.0 - holdout)).round() as usize;
    let (train, test) = rows.split_at(cut.clamp(1, rows.len() - 1));
    let g = grid();
    let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
        let b = ProgressBar::with_draw_target(Some(g.len() as u64), ProgressDrawTarget::stderr());
        if let Ok(s) = ProgressStyle::with_template("{bar:40} {pos}/{len} settings, ETA {eta}") {
            b.set_style(s);
        }
        b
    });
    let mut trials: Vec<Trial> = g
        .par_iter()
        .map(|&(delta, novelty, removal)| {
            let t = run_one(&regions, delta, novelty, removal, train, test, max_k);
            if let Some(b) = &bar {
                b.inc(1);
            }
            t
        })
        .collect::<Result<_>>()?;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    trials.sort_by(|a, b| {
        a.stopped
            .cmp(&b.stopped)
            .then(b.held_out.total_cmp(&a.held_out))
    });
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
        "delta,novelty,removal,k,prequential_log_lik,held_out_log_lik,rows_per_s,stopped"
    )
    .map_err(pipe)?;
    for t in &trials {
        writeln!(
            out,
            "{},{},{},{},{},{},{:.0},{}",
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
            t.stopped
        )
        .map_err(pipe)?;
    }
    out.flush().map_err(pipe)?;
    if !quiet {
        let best = &trials[0];
        // A command that runs as printed: a file (ranges from data need two passes), and
        // --no-header when this run had it.
        let file = if data == "-" { "DATA_FILE" } else { data };
        let nh = if crate::table::no_header() {
            " --no-header"
        } else {
            ""
        };
        let ig = if ignore.is_empty() {
            String::new()
        } else {
            format!(" --ignore {}", ignore.join(","))
        };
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
    }
    Ok(())
}

fn run_one(
    regions: &[Region],
    delta: f64,
    novelty: Novelty,
    removal: Removal,
    train: &[Vec<f64>],
    test: &[Vec<f64>],
    max_k: usize,
) -> Result<Trial> {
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
        let mut s = 0.0;
        for z in test {
            s += net.log_likelihood(z)?;
        }
        s / test.len() as f64
    };
    Ok(Trial {
        delta,
        novelty,
        removal,
        k: net.len(),
        prequential: sum / n.max(1) as f64,
        held_out,
        rows_per_s: (n + 1) as f64 / secs,
        stopped,
    })
}
