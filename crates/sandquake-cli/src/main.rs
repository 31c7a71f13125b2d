//! `sandquake`: run TOML case files and write HDF5, check cases, benchmark the step.

use clap::{Parser, Subcommand};
use sandquake_cli::{bench, check, exit_code, run, RunOptions};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

#[derive(Parser)]
#[command(name = "sandquake", version, about = "2D DEM of saturated sand under seismic shaking")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a case file and write its HDF5 output.
    Run {
        case: PathBuf,
        /// Output file (default: the case name with .h5, in the current directory).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Stop at this simulated time, s (default: the case's duration).
        #[arg(long)]
        until: Option<f64>,
        /// Worker threads (0: all cores). Results do not depend on it.
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// No progress bar.
        #[arg(short, long)]
        quiet: bool,
        /// Print the wall time of each stage of the step at the end.
        #[arg(long)]
        timings: bool,
    },
    /// Validate a case and print its scene summary and time-step limits.
    Check { case: PathBuf },
    /// Time the step on a generated dry shaking scene of N grains.
    Bench {
        #[arg(long, default_value_t = 20000)]
        particles: usize,
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Untimed settling steps before the timed ones.
        #[arg(long, default_value_t = 10000)]
        settle_steps: u64,
        /// Shake it saturated, with the paper's undrained pore water.
        #[arg(long)]
        saturated: bool,
        /// Saturated: steps between Darcy-flow updates of the water.
        #[arg(long, default_value_t = 1)]
        flow_interval: u64,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run { case, output, until, threads, quiet, timings } => {
            let stop = Arc::new(AtomicBool::new(false));
            {
                let stop = stop.clone();
                let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
            }
            run(&case, &RunOptions { output, until, threads, quiet, timings }, stop).map(|_| ())
        }
        Command::Check { case } => check(&case).map(|text| print!("{text}")),
        Command::Bench { particles, steps, threads, settle_steps, saturated, flow_interval } => {
            bench(particles, steps, threads, settle_steps, saturated, flow_interval).map(|l| println!("{l}"))
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(exit_code(&e))
        }
    }
}

