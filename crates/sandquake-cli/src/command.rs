//! The `sandquake` command line: run TOML case files and write HDF5, check cases, benchmark the
//! step.

use crate::console::Console;
use crate::{bench, check, exit_code, run, BenchOptions, RunOptions};
use clap::{Parser, Subcommand};
use sandquake::case::{IntegratorName, PoreSolverName};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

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
        #[command(flatten)]
        stepping: Stepping,
        #[command(flatten)]
        settings: Settings,
        /// After the run, estimate its time-discretisation error: the first --estimate-window
        /// s again at dt and at dt/2 from the same start, compared (positions, block pressures,
        /// porosity); printed and written as HDF5 root attributes error_estimate_*.
        #[arg(long)]
        estimate_error: bool,
        /// Window of the error estimate, s (clipped to the run's length).
        #[arg(long, default_value_t = 0.002)]
        estimate_window: f64,
        /// After the run, also write its snapshots as ParaView files into this directory (as
        /// `sandquake export`).
        #[arg(long)]
        vtk: Option<PathBuf>,
        /// Write a checkpoint into the output every this much simulated time, s, and at the
        /// end (an interrupted run writes one in any case); `sandquake resume` goes on from it.
        #[arg(long)]
        checkpoint_interval: Option<f64>,
    },
    /// Go on with an interrupted (or finished) run from the latest checkpoint in its output
    /// file, in the same file: the same numbers as a run never stopped (docs/restart.md).
    Resume {
        /// The HDF5 output file of the run.
        output: PathBuf,
        /// Go on to this simulated time, s (default: where the run was to end).
        #[arg(long)]
        until: Option<f64>,
        #[command(flatten)]
        stepping: Stepping,
        /// A new checkpoint interval, s (default: the run's own).
        #[arg(long)]
        checkpoint_interval: Option<f64>,
    },
    /// Validate a case (or a packing file) and print its scene summary and time-step limits.
    Check {
        case: PathBuf,
        #[command(flatten)]
        settings: Settings,
    },
    /// Write an output file's snapshots as ParaView files: particles, contacts and pores as VTK
    /// unstructured grids per snapshot, and a PVD time series of each (docs/paraview.md).
    Export {
        /// The HDF5 output file of a run.
        output: PathBuf,
        /// The directory to write into (created if missing).
        #[arg(long)]
        vtk: PathBuf,
    },
    /// Error against run time of each accuracy knob (time step, integrator, pore solver, rebuild
    /// interval) against the finest second-order run; prints a table, writes a CSV.
    Convergence {
        case: PathBuf,
        /// Time steps, s (each must divide --sample-interval).
        #[arg(long, value_delimiter = ',', default_value = "1e-6,5e-7,2.5e-7,1.25e-7")]
        dt: Vec<f64>,
        /// Integrators (the names of `simulation.integrator`).
        #[arg(long, value_enum, value_delimiter = ',', default_value = "velocity_verlet,symplectic_euler,velocity_verlet_predicted")]
        integrators: Vec<IntegratorName>,
        /// Integrator of the reference run at the finest time step (default: the predicted
        /// velocity Verlet, second order with dashpots).
        #[arg(long, value_enum, default_value = "velocity_verlet_predicted")]
        reference_integrator: IntegratorName,
        /// Pore solvers (saturated cases; the names of `water.pore_solver`).
        #[arg(long, value_enum, value_delimiter = ',', default_value = "explicit,implicit")]
        pore_solvers: Vec<PoreSolverName>,
        /// Pore rebuild intervals (steps, saturated cases).
        #[arg(long, value_delimiter = ',', default_value = "250,1000,4000")]
        rebuild_intervals: Vec<u64>,
        /// Darcy-flow update intervals (steps, saturated cases with the explicit solver).
        #[arg(long, value_delimiter = ',', default_value = "10,100")]
        flow_intervals: Vec<u64>,
        /// Horizon of the position error, s.
        #[arg(long, default_value_t = 0.002)]
        horizon: f64,
        /// Simulated time of each run, s (default: the case's duration).
        #[arg(long)]
        until: Option<f64>,
        /// Interval of the compared histories, s.
        #[arg(long, default_value_t = 1e-4)]
        sample_interval: f64,
        /// CSV output.
        #[arg(short, long, default_value = "convergence.csv")]
        output: PathBuf,
    },
    /// Time the step on a generated shaking scene of N grains (dry, or --saturated): speed,
    /// set-up time, memory per particle, per-stage times (--timings).
    Bench {
        #[command(flatten)]
        options: BenchOptions,
        /// Print the result as one JSON object instead of a line.
        #[arg(long)]
        json: bool,
    },
}

/// Settings given beside the case file.
#[derive(clap::Args)]
struct Settings {
    /// Set a case key as if the file said so (KEY=VALUE, the value as TOML: `--set
    /// motion.amplitude=3.0 --set water.permeability_open=3e4`); repeatable, later wins. An
    /// error at the key names the setting.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
}

impl Settings {
    fn overrides(&self) -> sandquake::Result<Vec<sandquake::case::Override>> {
        self.set.iter().map(|s| sandquake::case::Override::parse(s)).collect()
    }
}

/// How `run` and `resume` step: threads, progress, timings.
#[derive(clap::Args)]
struct Stepping {
    /// Worker threads (0: all cores). Results do not depend on it.
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// No progress bar and no notes of the preparation (warnings and the summary stay).
    #[arg(short, long)]
    quiet: bool,
    /// Print the wall time of each stage of the step at the end.
    #[arg(long)]
    timings: bool,
}

/// The interrupt flag of `run` and `resume`: set by SIGINT, SIGTERM or SIGHUP (one handler per process,
/// installed on the first run), cleared at the start of each run. The run looks at it between
/// output intervals; a second signal before it has (during the settling, say) ends the process
/// with exit code 130, at once or, while the output is being written, as soon as that write
/// is done.
fn stop_flag() -> Arc<AtomicBool> {
    static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    let stop = STOP.get_or_init(|| {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let _ = ctrlc::set_handler(move || {
            if flag.swap(true, Ordering::SeqCst) {
                // never in the middle of an HDF5 write: the file would be torn
                sandquake_io::close_after_writes(|| std::process::exit(130));
            }
        });
        stop
    });
    stop.store(false, Ordering::SeqCst);
    stop.clone()
}

/// `sandquake export`: the ParaView files of an output file.
fn export_vtk(h5: &std::path::Path, dir: &std::path::Path) -> sandquake::Result<()> {
    for pvd in sandquake_io::vtk::export(h5, dir)? {
        eprintln!("wrote {}", pvd.display());
    }
    Ok(())
}

/// The `sandquake` command on `args` (the first is the program's name); returns its exit code.
/// The binary's `main` and the Python package's console script both call it.
pub fn main_with_args<I, T>(args: I) -> u8
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            let _ = e.print();
            return e.exit_code() as u8;
        }
    };
    let result = match cli.command {
        Command::Run {
            case,
            output,
            until,
            stepping: Stepping { threads, quiet, timings },
            settings,
            estimate_error,
            estimate_window,
            vtk,
            checkpoint_interval,
        } => settings.overrides().and_then(|overrides| {
            let opts =
                RunOptions { output, until, threads, overrides, timings, estimate_error: estimate_error.then_some(estimate_window), checkpoint_interval };
            match (run(&case, &opts, stop_flag(), &mut Console::new(quiet)), vtk) {
                (Ok(r), Some(dir)) => export_vtk(&r.output, &dir),
                (r, _) => r.map(|_| ()),
            }
        }),
        Command::Resume { output, until, stepping: Stepping { threads, quiet, timings }, checkpoint_interval } => {
            crate::resume(&output, &crate::ResumeOptions { until, threads, timings, checkpoint_interval }, stop_flag(), &mut Console::new(quiet)).map(|_| ())
        }
        Command::Export { output, vtk } => export_vtk(&output, &vtk),
        Command::Check { case, settings } => settings.overrides().and_then(|o| check(&case, &o)).map(|text| print!("{text}")),
        Command::Convergence {
            case,
            dt,
            integrators,
            reference_integrator,
            pore_solvers,
            rebuild_intervals,
            flow_intervals,
            horizon,
            until,
            sample_interval,
            output,
        } => (|| -> sandquake::Result<()> {
            let knobs = crate::convergence::Knobs {
                dts: dt,
                integrators,
                pore_solvers,
                rebuild_intervals,
                flow_intervals,
                horizon,
                until,
                sample_interval,
                reference_integrator,
            };
            let (rows, table) = crate::convergence::convergence(&case, &knobs)?;
            print!("{table}");
            std::fs::write(&output, crate::convergence::to_csv(&rows))
                .map_err(|e| sandquake::Error::Output { path: output.display().to_string(), message: format!("cannot write: {e}") })?;
            eprintln!("wrote {}", output.display());
            Ok(())
        })(),
        Command::Bench { options, json } => bench(&options).map(|r| println!("{}", if json { r.json() } else { r.line() })),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("error: {e}");
            exit_code(&e)
        }
    }
}
