//! The `agvlab` binary: parse the command line, run, map errors to exit codes.

use clap::Parser;

fn main() {
    let cli = agvlab::cli::Cli::parse();
    // Panics (bugs) are caught at the run's boundary and reported in one line; the
    // backtrace goes to the run directory (`internal_error.txt`), not the terminal.
    agvlab::sim::closed_loop::guard::install_hook();
    let result = match agvlab::sim::closed_loop::guard::catch(|| agvlab::cli::run(&cli)) {
        Ok(r) => r,
        Err(caught) => {
            // Outside any run (e.g. while printing a table): no run directory to write.
            eprintln!(
                "agvlab: internal error (a bug in agvlab): {}",
                caught.message
            );
            if let Some(bt) = caught.backtrace {
                let path = std::env::temp_dir().join("agvlab-internal-error.txt");
                if std::fs::write(&path, bt).is_ok() {
                    eprintln!("agvlab: backtrace in {}", path.display());
                }
            }
            std::process::exit(4);
        }
    };
    match result {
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
