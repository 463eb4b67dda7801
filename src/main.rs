//! The `agvlab` binary: parse the command line, run, map errors to exit codes.

use clap::Parser;

fn main() {
    let cli = agvlab::cli::Cli::parse();
    match agvlab::cli::run(&cli) {
        Ok(out) => print!("{out}"),
        Err(agvlab::cli::CliError::NoSolution { json }) => {
            println!("{json}");
            std::process::exit(1);
        }
        Err(err) => {
            eprintln!("agvlab: error: {err}");
            std::process::exit(err.exit_code());
        }
    }
}
