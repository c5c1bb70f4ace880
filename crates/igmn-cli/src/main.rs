//! `igmn`: learn an IGMN from a CSV stream, recall, cluster, score and inspect.

use clap::{ArgGroup, CommandFactory, FromArgMatches, Parser, Subcommand, ValueEnum};
use igmn_cli::run::{self, LearnArgs, Ranges};
use igmn_core::{
    AfterCreate, Engine, IgmnConfig, Kernel, Novelty, Parallelism, PdLoss, PosteriorForm,
    Reconstruction, UpdateForm,
};

fn defaults() -> IgmnConfig {
    IgmnConfig::new(Vec::new())
}

/// β of the library's default novelty test (χ²).
fn default_beta() -> f64 {
    match defaults().novelty {
        Novelty::ChiSquare { beta } => beta,
        _ => 0.1,
    }
}

/// The `--removal` value of the library's default removal rule.
fn default_removal_arg() -> RemovalArg {
    match defaults().removal {
        igmn_core::Removal::Rate { .. } => RemovalArg::Rate,
        igmn_core::Removal::Absolute => RemovalArg::Absolute,
        igmn_core::Removal::Off => RemovalArg::Off,
    }
}

#[derive(Parser)]
#[command(
    name = "igmn",
    version,
    about = "Incremental Gaussian Mixture Network on CSV streams"
)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
    /// The CSV files have no header row: every line is data, columns are named 0, 1, … (a
    /// model learned so must be used with --no-header too).
    #[arg(long, global = true)]
    no_header: bool,
    /// A command that changes a model (learn, cluster --learn, compact, refine) holds its
    /// write lock (MODEL.lock beside it) for the whole run; if another process holds it, wait
    /// up to this many seconds instead of failing at once.
    #[arg(long, global = true, value_name = "SECONDS")]
    wait: Option<f64>,
}

#[derive(Subcommand)]
enum Cmd {
    /// Learn rows of a CSV file (or `-` for stdin) in one pass; continues MODEL if it exists.
    #[command(group(ArgGroup::new("criterion").args(["eps_max", "tau", "beta"])))]
    #[command(group(ArgGroup::new("domain").args(["range_from_data", "ranges"])))]
    Learn {
        /// CSV files with a header row naming the columns (several: the same header, learned
        /// in order — or with --jobs in parallel and merged); `-` reads standard input.
        #[arg(required = true, num_args = 1..)]
        data: Vec<String>,
        /// Files learned at once, each into a new model with the same settings, the models
        /// merged at the end by a tree in file order (absorb, then Runnalls merges down to the
        /// larger K) and into MODEL when it exists; 1 learns the files in order into one
        /// model, as if they were one.
        #[arg(long, default_value_t = 1)]
        jobs: usize,
        /// Model file to create or continue (written atomically at the end).
        #[arg(long)]
        model: String,
        /// Regions as NAME:COLS[,NAME:COLS…]; COLS joins column names, indices `i` or ranges
        /// `i-j` with `+`, e.g. "x:0-1,y:2" [default: one region per column]
        #[arg(long)]
        regions: Option<String>,
        /// Columns not to learn (names or indices, comma-separated), e.g. a label column.
        /// Every other column of the file must belong to the model: a column neither in the
        /// model nor ignored is an error, not silently dropped.
        #[arg(long, value_delimiter = ',')]
        ignore: Vec<String>,
        /// Class columns (text labels, comma-separated): each is learned as a region of
        /// indicator columns `NAME=class`, one per class found in a first pass over DATA (a
        /// file), with domain [0, 1]; `igmn classify` then predicts the class of new rows.
        #[arg(long, value_delimiter = ',')]
        classes: Vec<String>,
        /// Fraction δ of each domain for the initial standard deviation (paper eq. 2). It should
        /// roughly match the spread within a cluster as a fraction of the range: too small and
        /// nearly every row creates a component (δ = 0.01 on blobs of a tenth of the range
        /// gives K ≈ rows); `igmn tune` finds it. The default and the χ² test below were
        /// chosen by held-out log-likelihood over many streams (docs/bench/defaults.md); the
        /// paper's δ = 0.01 and ε_max = 0.1: --preset paper.
        #[arg(long, allow_negative_numbers = true, default_value_t = defaults().delta)]
        delta: f64,
        /// Columns with a δ of their own, as COL=δ (comma-separated; column names or
        /// indices), e.g. "bearing=0.05": each replaces --delta for its column, for a value
        /// that must be told apart more finely (or more coarsely) than the others. Saved with
        /// the model.
        #[arg(long, value_delimiter = ',', allow_negative_numbers = true)]
        column_delta: Vec<String>,
        /// Error-driven novelty (the paper's) instead of χ²: a row whose reconstruction is off
        /// by more than ε_max of a column's range (in any column) creates a component. Smaller
        /// ε_max: more components, each explaining rows more tightly [with --preset paper: 0.1].
        #[arg(long, allow_negative_numbers = true)]
        eps_max: Option<f64>,
        /// Likelihood novelty instead of χ²: a row creates a component when no component gives
        /// it exp(−d²/2) ≥ τ (d the Mahalanobis distance). Larger τ: more components.
        #[arg(long, allow_negative_numbers = true)]
        tau: Option<f64>,
        /// Chi-square novelty (FIGMN's; the default test): a row creates a component when it
        /// lies outside the 1 − β probability region of every component (d² ≥ χ²_D⁻¹(1 − β)).
        /// Larger β: more components.
        #[arg(long, allow_negative_numbers = true, default_value_t = default_beta())]
        beta: f64,
        /// Reconstruction used by the error-driven criterion.
        #[arg(long, value_enum, default_value_t = ReconArg::from(defaults().reconstruction))]
        reconstruction: ReconArg,
        /// Removal of spurious components (not in the paper): `rate` removes a component
        /// that has seen more than v_min rows since its creation and explains less than a share ρ of
        /// them (sp < ρ·rows since); `absolute`
        /// is the public FIGMN code's rule (sp < sp_min after v_min), which on shuffled
        /// multi-cluster streams forgets all but the last ~2D rows; `off` never removes.
        /// Removal forgets rarely visited parts of a stream (it cost held-out likelihood on
        /// every stream of docs/bench/defaults.md, hence off by default); `rate` bounds the
        /// model of an endless, drifting stream.
        #[arg(long, value_enum, default_value_t = default_removal_arg())]
        removal: RemovalArg,
        /// ρ of `--removal rate`: the smallest share of the evidence a mature component keeps.
        #[arg(long, allow_negative_numbers = true, default_value_t = 0.01)]
        rho: f64,
        /// Minimum age (rows seen since its creation) before a component may be removed
        /// [default: 2·D]. Larger: young components get longer to gather evidence.
        #[arg(long, allow_negative_numbers = true)]
        v_min: Option<f64>,
        /// `--removal absolute`: the evidence (accumulated posterior, about the number of rows
        /// it explained) an old component must have [default: D + 1]. Larger: fewer
        /// components survive.
        #[arg(long, allow_negative_numbers = true)]
        sp_min: Option<f64>,
        /// Covariance update form.
        #[arg(long, value_enum, default_value_t = UpdateArg::from(defaults().update_form))]
        update: UpdateArg,
        /// Density behind the learning posterior: the joint Gaussian, or the paper's eq. 3
        /// product of the region marginals.
        #[arg(long, value_enum, default_value_t = PostArg::from(defaults().posterior))]
        posterior: PostArg,
        /// Whether the other components are also updated right after a creation.
        #[arg(long, value_enum, default_value_t = AfterArg::from(defaults().after_create))]
        after_create: AfterArg,
        /// What the paper form does to a component it would make indefinite.
        #[arg(long, value_enum, default_value_t = PdArg::from(defaults().pd_loss))]
        pd_loss: PdArg,
        /// Compute learning posteriors from linear-space densities, as the public FIGMN code
        /// does (fidelity comparisons only).
        #[arg(long)]
        raw_densities: bool,
        /// Numerical engine.
        #[arg(long, value_enum, default_value_t = EngineArg::from(defaults().engine))]
        engine: EngineArg,
        /// Kernels of the fast engine (a benchmark comparison, hidden from --help).
        #[arg(long, hide = true, value_enum, default_value_t = KernelArg::from(defaults().kernel))]
        kernel: KernelArg,
        /// Spread the per-component work over threads (results are identical either way).
        #[arg(long, value_enum, default_value_t = ParArg::from(defaults().parallelism))]
        parallelism: ParArg,
        /// Re-derive log-determinants from a Cholesky factorisation every N updates (fast engine).
        #[arg(long, default_value_t = defaults().refresh_every)]
        refresh_every: u32,
        /// Keep every component at least this wide in every direction, as a fraction of its
        /// initial variance (0 = off, the paper's; 1 = never narrower than at creation). Helps
        /// streams with constant or lock-step columns, where components otherwise sharpen
        /// until newer ones never win a row. Costs O(D³) per update.
        #[arg(long, allow_negative_numbers = true, default_value_t = defaults().variance_floor)]
        variance_floor: f64,
        /// Start from a named preset; explicit options still apply on top. `paper`: the one
        /// reading of the paper's learning rule that reproduces its experiments
        /// (docs/readings.md) — δ = 0.01, the error-driven test with ε_max = 0.1 measured on the
        /// last region only (the region the paper's networks approximate) unless
        /// --error-regions names others, and removal off.
        #[arg(long, value_enum)]
        preset: Option<PresetArg>,
        /// How the initial spread follows from δ: `range`, σ = δ·range (eq. 2 as printed), or
        /// `variance`, σ² = δ·range² (the paper's "fraction δ of the overall variance").
        #[arg(long, value_enum, default_value_t = SpreadArg::Range)]
        spread: SpreadArg,
        /// Regions whose reconstruction error the error-driven test measures
        /// (comma-separated names) [default: every region].
        #[arg(long, value_delimiter = ',')]
        error_regions: Vec<String>,
        /// Floor of the learning rate, a fraction of the posterior in [0, 0.5] (0 = off, the
        /// paper's): components keep following a stream whose values drift.
        #[arg(long, allow_negative_numbers = true, default_value_t = defaults().recency)]
        recency: f64,
        /// Take each column's domain from a first pass over DATA (not possible on stdin).
        #[arg(long)]
        range_from_data: bool,
        /// Domains from a CSV file: two rows (min, max), with or without a header.
        #[arg(long)]
        ranges: Option<String>,
        /// Start a new model even if MODEL exists.
        #[arg(long)]
        new: bool,
        /// With --new: replace MODEL even when it is not a model file (without it, a file that
        /// is not a model — a CSV given as --model by mistake — is never overwritten).
        #[arg(long, requires = "new")]
        force: bool,
        /// No progress bar and no summary.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Estimate the --predict regions from the --given ones, row by row (CSV on stdout).
    Recall {
        /// Model file.
        #[arg(long)]
        model: String,
        /// Regions whose values are read from DATA (comma-separated or repeated) [default:
        /// every region of the model that is not predicted and whose columns DATA has].
        #[arg(long, value_delimiter = ',')]
        given: Vec<String>,
        /// Regions to estimate (comma-separated or repeated).
        #[arg(long, value_delimiter = ',', required = true)]
        predict: Vec<String>,
        /// CSV with the given regions' columns; `-` reads standard input.
        data: String,
        /// Print only the new columns (by default every input column comes first).
        #[arg(long)]
        only: bool,
        /// Write the CSV to this file instead of standard output (replaced only when the
        /// command succeeds).
        #[arg(long, short)]
        output: Option<String>,
    },
    /// The class of each row (CSV on stdout: the input columns, then NAME and p(NAME=class)
    /// per class), recalled from a model learned with `learn --classes NAME` given every other
    /// region DATA has.
    Classify {
        /// Model file (with a class region).
        #[arg(long)]
        model: String,
        /// CSV with the model's input columns; `-` reads standard input.
        data: String,
        /// The class region to predict, when the model has several.
        #[arg(long)]
        class: Option<String>,
        /// Print only the new columns (by default every input column comes first).
        #[arg(long)]
        only: bool,
        /// Write the CSV to this file instead of standard output (replaced only when the
        /// command succeeds).
        #[arg(long, short)]
        output: Option<String>,
    },
    /// The most likely component of each row and its posterior (CSV on stdout).
    Cluster {
        /// Model file.
        #[arg(long)]
        model: String,
        /// CSV with the model's columns; `-` reads standard input.
        data: String,
        /// Learn each row before clustering it, and save the model at the end; a model that
        /// does not exist yet is started (one region per column, with --ranges or
        /// --range-from-data, the library's default settings).
        #[arg(long)]
        learn: bool,
        /// With --learn on a new model: the domain of each column from a first pass.
        #[arg(long, requires = "learn", conflicts_with = "ranges")]
        range_from_data: bool,
        /// With --learn on a new model: a ranges file (two rows: minimum, maximum).
        #[arg(long, requires = "learn")]
        ranges: Option<String>,
        /// With --learn on a new model: columns not to learn (names or indices,
        /// comma-separated), e.g. a label column.
        #[arg(long, requires = "learn", value_delimiter = ',')]
        ignore: Vec<String>,
        /// Print only the new columns (by default every input column comes first).
        #[arg(long)]
        only: bool,
        /// Write the CSV to this file instead of standard output (replaced only when the
        /// command succeeds).
        #[arg(long, short)]
        output: Option<String>,

        /// No progress bar and no summary.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Log-likelihood of each row under the model (CSV on stdout: the input columns, then
    /// log_likelihood; with --summary one CSV line of totals instead).
    Score {
        /// Model file.
        #[arg(long)]
        model: String,
        /// CSV with the model's columns; `-` reads standard input.
        data: String,
        /// Print only the row count, mean and minimum log-likelihood (CSV).
        #[arg(long)]
        summary: bool,
        /// Print only the new column (by default every input column comes first).
        #[arg(long)]
        only: bool,
        /// Write the CSV to this file instead of standard output (replaced only when the
        /// command succeeds).
        #[arg(long, short)]
        output: Option<String>,
        /// No summary on stderr.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Incremental concept formation (the paper's robot experiment) over a CSV flow: one
    /// pass, the most likely component of each row as its concept. Prints the input columns,
    /// then concept, label and posterior per row; the concept table on stderr. Labels name
    /// the situation ("corridor", "wall at right", …) when the regions are 8 sonar ranges and 2
    /// wheel speeds, and are `concept N` otherwise.
    #[command(group(ArgGroup::new("domain").args(["range_from_data", "ranges"]).required(true)))]
    Concepts {
        /// CSV with a header row; `-` reads standard input.
        data: String,
        /// Regions, as for `learn` (e.g. "sonar:0-7,wheels:8-9") [default: one per column].
        #[arg(long)]
        regions: Option<String>,
        /// Columns not to learn (e.g. a label), comma-separated.
        #[arg(long, value_delimiter = ',')]
        ignore: Vec<String>,
        /// The domain of each column from a first pass over the file.
        #[arg(long)]
        range_from_data: bool,
        /// A ranges file (two rows: minimum, maximum).
        #[arg(long)]
        ranges: Option<String>,
        /// δ (the paper: 0.01).
        #[arg(long, default_value_t = 0.01)]
        delta: f64,
        /// ε_max (the paper: 0.1).
        #[arg(long, default_value_t = 0.1)]
        eps_max: f64,
        /// Columns holding the position (x, y) at each row, to say where each concept is active
        /// (they are not learned): `--position x,y`.
        #[arg(long, value_delimiter = ',')]
        position: Vec<String>,
        /// No concept table on stderr.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Find settings for a stream: learn a sample under a grid of δ (0.01, 0.05, 0.2),
    /// novelty criteria (ε_max 0.1, β 0.1, β 0.01) and removal rules (rate, absolute, off),
    /// in parallel; score each by the log-likelihood of every row before it is learned and of
    /// a held-out tail; print the table (CSV, best first) and the recommended flags. When the
    /// best δ is the grid's largest (smallest), δ is extended that way (×2 up to 1, ÷2.5 down
    /// to 0.001) until it is not; one `igmn refine` pass from the best model is measured and
    /// recommended when it helps. δ should roughly match the spread within clusters: too small
    /// and nearly every row makes a component.
    Tune {
        /// CSV with a header row; every column is used.
        data: String,
        /// Rows read from the start of the file.
        #[arg(long, default_value_t = 50_000)]
        rows: usize,
        /// Fraction held out at the end of the sample.
        #[arg(long, default_value_t = 0.2)]
        holdout: f64,
        /// Stop a setting whose model passes this many components.
        #[arg(long, default_value_t = 300)]
        max_k: usize,
        /// Columns not to use (e.g. a label), comma-separated.
        #[arg(long, value_delimiter = ',')]
        ignore: Vec<String>,
        /// Text columns learned as classes, as `igmn learn --classes` learns them (one region
        /// of 0/1 indicators per column, its classes found in a first pass), comma-separated.
        #[arg(long, value_delimiter = ',')]
        classes: Vec<String>,
        /// No progress bar, no recommendation on stderr.
        #[arg(long)]
        quiet: bool,
    },
    /// Shrink a model without data: drop components with sp below --min-sp, then merge the
    /// pair with the smallest Runnalls cost (an upper bound on the KL divergence the merge
    /// costs) until --target-k components are left or the cheapest merge costs more than
    /// --max-cost. Rewrites MODEL.
    #[command(group(ArgGroup::new("stop").args(["target_k", "max_cost"]).required(true)))]
    Compact {
        /// Model file (rewritten atomically).
        #[arg(long)]
        model: String,
        /// Merge down to this many components.
        #[arg(long)]
        target_k: Option<usize>,
        /// Merge while the cheapest merge costs at most this.
        #[arg(long, allow_negative_numbers = true)]
        max_cost: Option<f64>,
        /// Drop components with less accumulated evidence first.
        #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
        min_sp: f64,
        /// No summary on stderr.
        #[arg(long)]
        quiet: bool,
    },
    /// Batch EM iterations started from MODEL over the rows of DATA (read once per iteration,
    /// in chunks, parallel and bit-identical whatever the thread count). Rewrites MODEL.
    Refine {
        /// Model file (rewritten atomically).
        #[arg(long)]
        model: String,
        /// CSV with the model's columns (a file: it is read once per iteration).
        data: String,
        /// Number of EM iterations.
        #[arg(long, default_value_t = 1)]
        iters: usize,
        /// No progress lines on stderr.
        #[arg(long)]
        quiet: bool,
    },
    /// Localisation and a feature-based map of a CARMEN log (plain or gzipped): every scan
    /// matched to the recent ones with the odometry (the last ODOM before each FLASER line) as
    /// prior, submaps, loop closures and a pose graph; then a local IGMN every N scans merged
    /// into the global map along the localised trajectory (docs/mapping.md). Writes
    /// DIR/map.pgm + map.yaml (ROS map_server), map.png, trajectory.csv and trajectory.tum
    /// (the pose of each scan; TUM for evo_ape / evo_rpe) and components.csv.
    Map {
        /// The CARMEN log.
        log: String,
        /// Output folder (created if missing).
        #[arg(long)]
        out: String,
        /// Scans per local model (the paper: 10 laser scans).
        #[arg(long, default_value_t = 10)]
        scans_per_local: usize,
        /// δ (of the dead-reckoned points' extent).
        #[arg(long, default_value_t = 0.01)]
        delta: f64,
        /// ε_max of the error-driven novelty test (the paper: 0.1 and 0.01; 0.01 resolves
        /// rooms and doors).
        #[arg(long, default_value_t = 0.01)]
        eps_max: f64,
        /// Likelihood novelty instead (as for `learn`).
        #[arg(long)]
        tau: Option<f64>,
        /// Chi-square novelty instead (as for `learn`).
        #[arg(long)]
        beta: Option<f64>,
        /// Grid cell of the occupancy image (m).
        #[arg(long, default_value_t = 0.05)]
        resolution: f64,
        /// The laser's field of view (degrees), its beams spread evenly over it.
        #[arg(long, default_value_t = 180.0)]
        fov: f64,
        /// Readings at or beyond this are "no return" (m); default: the value the log writes
        /// for no return, found in its readings.
        #[arg(long)]
        max_range: Option<f64>,
        /// Map from dead reckoning alone (no localisation).
        #[arg(long)]
        no_correct: bool,
        /// Print the trajectory errors against the poses of the FLASER lines (a corrected log's
        /// reference), for the corrected and the odometry trajectories: ATE, consecutive-scan
        /// RPE and the RPE of relations 2 m apart (Kümmerle et al. 2009).
        #[arg(long)]
        evaluate: bool,
        /// No progress bar.
        #[arg(long, short)]
        quiet: bool,
    },
    /// Regions, configuration and every component of a model.
    Inspect {
        /// Model file.
        #[arg(long)]
        model: String,
        /// Machine-readable JSON.
        #[arg(long)]
        json: bool,
        /// Totals over all components and only the 10 with the largest priors (for models
        /// too large to list).
        #[arg(long)]
        summary: bool,
    },
}

macro_rules! mirror {
    ($arg:ident, $lib:ident { $($a:ident => $l:ident),* $(,)? }) => {
        #[derive(Clone, Copy, ValueEnum)]
        enum $arg { $($a),* }
        impl From<$lib> for $arg {
            fn from(v: $lib) -> Self { match v { $($lib::$l => $arg::$a),* } }
        }
        impl From<$arg> for $lib {
            fn from(v: $arg) -> Self { match v { $($arg::$a => $lib::$l),* } }
        }
    };
}

/// `--preset` values.
#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
enum PresetArg {
    /// The paper preset (`IgmnConfig::paper`).
    Paper,
}

/// `--spread` values.
#[derive(Clone, Copy, ValueEnum)]
enum SpreadArg {
    Range,
    Variance,
}

/// `--removal` values.
#[derive(Clone, Copy, ValueEnum)]
enum RemovalArg {
    Rate,
    Absolute,
    Off,
}

mirror!(UpdateArg, UpdateForm { Exact => Exact, Paper => Paper });
mirror!(PostArg, PosteriorForm { Joint => Joint, RegionProduct => RegionProduct });
mirror!(AfterArg, AfterCreate { Nothing => Nothing, UpdateAll => UpdateAll });
mirror!(EngineArg, Engine { Fast => Fast, Naive => Naive });
mirror!(KernelArg, Kernel { Scalar => Scalar, Faer => Faer });
mirror!(ParArg, Parallelism { Auto => Auto, Sequential => Sequential, Parallel => Parallel });
mirror!(PdArg, PdLoss { KeepPrevious => KeepPrevious, Silence => Silence });
mirror!(ReconArg, Reconstruction { PosteriorMean => PosteriorMean, RecallOthers => RecallOthers });

/// Configuration options of `learn` (their clap ids), to detect which the user gave.
const CONFIG_OPTIONS: &[&str] = &[
    "delta",
    "eps_max",
    "tau",
    "beta",
    "reconstruction",
    "removal",
    "rho",
    "v_min",
    "sp_min",
    "update",
    "posterior",
    "after_create",
    "pd_loss",
    "raw_densities",
    "engine",
    "kernel",
    "parallelism",
    "refresh_every",
    "variance_floor",
    "preset",
    "spread",
    "error_regions",
    "recency",
    "column_delta",
];

fn main() {
    let matches = Cli::command().get_matches();
    let cli = match Cli::from_arg_matches(&matches) {
        Ok(c) => c,
        Err(e) => e.exit(),
    };
    igmn_cli::table::set_no_header(cli.no_header);
    // Writers hold the model's lock from before they load it until after they save it.
    let writes = match &cli.command {
        Cmd::Learn { model, .. } | Cmd::Compact { model, .. } | Cmd::Refine { model, .. } => {
            Some(model.clone())
        }
        Cmd::Cluster {
            model, learn: true, ..
        } => Some(model.clone()),
        _ => None,
    };
    // A lock file this run creates beside a model that does not exist at the end (the command
    // failed before writing it) is removed again; one that was there before is left.
    let lock_file = writes.as_ref().map(|m| format!("{m}.lock"));
    let lock_was_there = lock_file
        .as_ref()
        .is_some_and(|l| std::path::Path::new(l).exists());
    let replacing = matches!(
        &cli.command,
        Cmd::Learn {
            new: true,
            force: true,
            ..
        }
    );
    let lock = match (writes.clone(), cli.wait) {
        (_, Some(w)) if !(w.is_finite() && w >= 0.0) => {
            eprintln!("igmn: error: --wait must be a number of seconds ≥ 0, not {w}");
            std::process::exit(2);
        }
        // A directory, a missing folder, or a file that is not a model (a CSV given as
        // --model): the command itself refuses it, and no lock file goes beside it.
        (Some(model), _)
            if std::path::Path::new(&model).is_dir()
                || std::path::Path::new(&model)
                    .parent()
                    .is_some_and(|p| !p.as_os_str().is_empty() && !p.is_dir())
                || (std::path::Path::new(&model).exists()
                    && !igmn_core::Igmn::is_model_file(&model)
                    && !replacing) =>
        {
            None
        }
        (Some(model), wait) => match igmn_core::ModelLock::acquire(
            &model,
            wait.map(std::time::Duration::from_secs_f64),
        ) {
            Ok(l) => Some(l),
            Err(e) => {
                eprintln!("igmn: error: {e}");
                std::process::exit(1);
            }
        },
        (None, _) => None,
    };
    let result = match cli.command {
        Cmd::Learn {
            data,
            jobs,
            model,
            regions,
            ignore,
            classes,
            delta,
            column_delta,
            eps_max,
            tau,
            beta,
            reconstruction,
            removal,
            rho,
            v_min,
            sp_min,
            update,
            posterior,
            after_create,
            pd_loss,
            raw_densities,
            engine,
            kernel,
            parallelism,
            refresh_every,
            variance_floor,
            preset,
            spread,
            error_regions,
            recency,
            range_from_data,
            ranges,
            new,
            force,
            quiet,
        } => {
            let sub = matches.subcommand_matches("learn").expect("learn matches");
            let explicit: Vec<&'static str> = CONFIG_OPTIONS
                .iter()
                .copied()
                .filter(|id| sub.value_source(id) == Some(clap::parser::ValueSource::CommandLine))
                .collect();
            let paper = preset == Some(PresetArg::Paper);
            let given = |id: &str| explicit.contains(&id);
            let novelty = match (eps_max, tau) {
                (Some(eps_max), _) => Novelty::ErrorDriven { eps_max },
                (_, Some(tau)) => Novelty::Likelihood { tau },
                // The paper preset's test is the error-driven one, unless β is given.
                _ if paper && !given("beta") => Novelty::ErrorDriven { eps_max: 0.1 },
                _ => Novelty::ChiSquare { beta },
            };
            let delta = if paper && !given("delta") {
                igmn_core::IgmnConfig::paper(Vec::new()).delta
            } else {
                delta
            };
            let mut config = defaults()
                .delta(delta)
                .novelty(novelty)
                .reconstruction(reconstruction.into())
                .update_form(update.into())
                .posterior(posterior.into())
                .after_create(after_create.into())
                .pd_loss(pd_loss.into())
                .raw_densities(raw_densities)
                .engine(engine.into())
                .kernel(kernel.into())
                .parallelism(parallelism.into())
                .refresh_every(refresh_every)
                .variance_floor(variance_floor)
                .spread(match spread {
                    SpreadArg::Range => igmn_core::Spread::Range,
                    SpreadArg::Variance => igmn_core::Spread::Variance,
                })
                .error_regions(error_regions)
                .recency(recency);
            config.v_min = v_min;
            config.sp_min = sp_min;
            let rho_ignored = given("rho") && !matches!(removal, RemovalArg::Rate);
            config.removal = match removal {
                // The paper has no removal: the preset turns it off unless asked for.
                _ if paper && !explicit.contains(&"removal") => igmn_core::Removal::Off,
                RemovalArg::Rate => igmn_core::Removal::Rate { rho },
                RemovalArg::Absolute => igmn_core::Removal::Absolute,
                RemovalArg::Off => igmn_core::Removal::Off,
            };
            if rho_ignored {
                Err(igmn_cli::CliError::Usage(format!(
                    "--rho is the ρ of --removal rate; with --removal {} it would be ignored (add \
                     --removal rate)",
                    if matches!(removal, RemovalArg::Off) {
                        "off (the default)"
                    } else {
                        "absolute"
                    }
                )))
            } else if jobs == 0 {
                Err(igmn_cli::CliError::Usage(
                    "--jobs must be at least 1".into(),
                ))
            } else if data.len() > 1 && data.iter().any(|d| d == "-") {
                Err(igmn_cli::CliError::Usage(
                    "standard input (`-`) can only be the one data file".into(),
                ))
            } else {
                let mut files = data.into_iter();
                let data = files.next().expect("clap requires one file");
                run::learn(LearnArgs {
                    data,
                    more: files.collect(),
                    jobs,
                    model,
                    regions,
                    column_delta,
                    ignore,
                    classes,
                    ranges: match (range_from_data, ranges) {
                        (true, _) => Some(Ranges::FromData),
                        (_, Some(f)) => Some(Ranges::File(f)),
                        _ => None,
                    },
                    config,
                    explicit,
                    paper_preset: paper,
                    new,
                    force,
                    quiet,
                })
            }
        }
        Cmd::Recall {
            model,
            given,
            predict,
            data,
            only,
            output,
        } => run::recall(&model, &data, &given, &predict, only, output.as_deref()),
        Cmd::Cluster {
            model,
            data,
            learn,
            range_from_data,
            ranges,
            ignore,
            only,
            output,
            quiet,
        } => {
            let start = match (range_from_data, ranges) {
                (true, _) => Some(Ranges::FromData),
                (_, Some(f)) => Some(Ranges::File(f)),
                _ => None,
            };
            run::cluster(&run::ClusterArgs {
                model,
                data,
                learn,
                start,
                ignore,
                only,
                output,
                quiet,
            })
        }
        Cmd::Classify {
            model,
            data,
            class,
            only,
            output,
        } => run::classify(&model, &data, class.as_deref(), only, output.as_deref()),
        Cmd::Score {
            model,
            data,
            summary,
            only,
            output,
            quiet,
        } => run::score(&model, &data, summary, only, quiet, output.as_deref()),
        Cmd::Compact {
            model,
            target_k,
            max_cost,
            min_sp,
            quiet,
        } => run::compact(&model, target_k, max_cost, min_sp, quiet),
        Cmd::Refine {
            model,
            data,
            iters,
            quiet,
        } => run::refine(&model, &data, iters, quiet),
        Cmd::Concepts {
            data,
            regions,
            ignore,
            range_from_data,
            ranges,
            delta,
            eps_max,
            position,
            quiet,
        } if position.is_empty() || position.len() == 2 => run::concepts(
            &data,
            regions,
            &ignore,
            if range_from_data {
                Ranges::FromData
            } else {
                Ranges::File(ranges.unwrap_or_default())
            },
            delta,
            eps_max,
            (position.len() == 2).then(|| (position[0].clone(), position[1].clone())),
            quiet,
        ),
        Cmd::Concepts { .. } => Err(igmn_cli::CliError::Usage(
            "--position takes two columns: --position X,Y".into(),
        )),
        Cmd::Tune {
            data,
            rows,
            holdout,
            max_k,
            ignore,
            classes,
            quiet,
        } => igmn_cli::tune::tune(&data, rows, holdout, max_k, &ignore, &classes, quiet),
        Cmd::Inspect {
            model,
            json,
            summary,
        } => run::inspect(&model, json, summary),
        Cmd::Map {
            log,
            out,
            scans_per_local,
            delta,
            eps_max,
            tau,
            beta,
            resolution,
            fov,
            max_range,
            no_correct,
            evaluate,
            quiet,
        } => igmn_cli::map::map(&igmn_cli::map::MapArgs {
            log,
            out,
            scans_per_local,
            delta,
            novelty: match (tau, beta) {
                (Some(tau), _) => Novelty::Likelihood { tau },
                (_, Some(beta)) => Novelty::ChiSquare { beta },
                _ => Novelty::ErrorDriven { eps_max },
            },
            resolution,
            fov_deg: fov,
            max_range,
            no_correct,
            evaluate,
            quiet,
        })
        .map(|s| print!("{s}")),
    };
    let locked = lock.is_some();
    drop(lock);
    if locked
        && !lock_was_there
        && let (Some(model), Some(l)) = (&writes, &lock_file)
        && !std::path::Path::new(model).exists()
    {
        let _ = std::fs::remove_file(l);
    }
    if let Err(e) = result {
        if matches!(e, igmn_cli::CliError::BrokenPipe) {
            // The reader of our output went away (`igmn … | head`): not an error.
            return;
        }
        eprintln!("igmn: error: {e}");
        std::process::exit(1);
    }
}
