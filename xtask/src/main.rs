//! Project automation for igmn-rs.
//!
//! - `cargo xtask reproduce [NAME…] [--quick] [--out DIR]` runs the paper's experiments (in
//!   release) and writes their figures, `results.json` files and `REPORT.md` under
//!   `docs/results/` (or DIR); `cargo xtask reproduce list` names them with their durations.
//! - `cargo xtask bench [NAME…] [--quick]` runs benchmarks and writes `docs/bench/NAME.md`.
//!
//! xtask itself only orchestrates: every experiment and benchmark is built and run with
//! `cargo … --release`, so results are optimised even though xtask is a debug build.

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
        /// Where results go (default: docs/results/ of the workspace).
        #[arg(long, value_name = "DIR")]
        out: Option<std::path::PathBuf>,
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
    };
    if let Err(e) = result {
        eprintln!("xtask: {e}");
        std::process::exit(1);
    }
}
