//! Project automation for igmn-rs.
//!
//! - `cargo xtask reproduce [NAME…] [--quick] [--out DIR]` runs the paper's experiments (in
//!   release) and writes their figures, `results.json` files and `REPORT.md` under
//!   `docs/results/` (`out/reproduce-quick/` with `--quick`, or DIR); `cargo xtask reproduce list` names them with their durations.
//! - `cargo xtask test [--no-python]` runs every cargo test, then the Python package's tests.
//! - `cargo xtask bench [NAME…] [--quick]` runs benchmarks and writes `docs/bench/NAME.md`.
//!
//! The experiments run inside xtask, which the `cargo xtask` alias builds in release
//! (`.cargo/config.toml`); benchmarks and tests are run through `cargo`.

mod commands;
mod experiments;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "xtask", about = "igmn-rs project tasks", version)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run experiments of the paper and write figures + report (all known ones by default).
    Reproduce {
        /// Experiments to run; `list` prints what is known.
        names: Vec<String>,
        /// Shorter runs (fewer seeds and episodes) for a quick check.
        #[arg(long)]
        quick: bool,
        /// Where results go (default: docs/results/, or out/reproduce-quick/ with --quick).
        #[arg(long, value_name = "DIR")]
        out: Option<std::path::PathBuf>,
    },
    /// Run every test: the workspace's cargo tests, then the Python package's pytest suite
    /// (built with maturin into target/py-venv).
    Test {
        /// Only the cargo tests.
        #[arg(long)]
        no_python: bool,
    },
    /// Run benchmarks and write docs/bench/NAME.md (all known ones by default).
    Bench {
        /// Benchmarks to run.
        names: Vec<String>,
        /// Shorter timing budget.
        #[arg(long)]
        quick: bool,
    },
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Reproduce { names, quick, out } => commands::reproduce::run(&names, quick, out),
        Command::Bench { names, quick } => commands::bench::run(&names, quick),
        Command::Test { no_python } => commands::test::run(!no_python),
    };
    if let Err(e) = result {
        eprintln!("xtask: {e}");
        std::process::exit(1);
    }
}
