//! `sandquake`: run TOML case files and write HDF5, check cases, benchmark the step (the
//! commands are [`sandquake_cli::command`]'s).

use std::process::ExitCode;

fn main() -> ExitCode {
    ExitCode::from(sandquake_cli::command::main_with_args(std::env::args_os()))
}
