//! `agvlab sweep` and `agvlab sweep merge`.

use super::*;

/// `agvlab sweep`.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// `merge DIR... --out DIR`.
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// The sweep: a file, or a name in worlds/sweeps/ (smoke, monte_carlo, …).
    pub file: Option<PathBuf>,
    /// Worker threads (default: every core).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run the cases with index % N == i (0 <= i < N): one slice of a cluster job array
    /// (Slurm: `--shard $SLURM_ARRAY_TASK_ID/N`; Kubernetes indexed jobs:
    /// `--shard $JOB_COMPLETION_INDEX/N`).
    #[arg(long, value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// Output directory (default `out/sweeps/<name>`, plus `-shard-i-of-N`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Which cases keep their series.csv.
    #[arg(long, value_enum, default_value_t = crate::sweep::SeriesPolicy::Failed)]
    pub series: crate::sweep::SeriesPolicy,
    /// Save the broken cases' rerun recordings into this directory, named by case
    /// (case-INDEX-CONTROLLER-WORLD.rrd: the cases worth looking at).
    #[arg(long, value_name = "DIR")]
    pub rerun_save: Option<PathBuf>,
}

/// `agvlab sweep merge`.
#[derive(Debug, Subcommand)]
pub enum SweepAction {
    /// Combine the output directories of a sweep's shards.
    Merge {
        /// Shard output directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Where the merged cases.csv and summary go.
        #[arg(long)]
        out: PathBuf,
    },
}

/// `agvlab sweep`.
///
/// # Errors
/// [`CliError`].
pub fn run_sweep(args: &SweepArgs) -> Result<String, CliError> {
    use std::io::IsTerminal as _;
    let (report, out_dir) = match (&args.action, &args.file) {
        (Some(SweepAction::Merge { dirs, out }), _) => {
            (crate::sweep::merge(dirs, out)?, out.clone())
        }
        (None, Some(file)) => {
            let file = &files::resolve(files::params::FileKind::Sweep, file)
                .map_err(|e| crate::sweep::SweepError::Spec(Box::new(e)))?;
            let sweep = crate::sweep::Sweep::load(file)?;
            let out = args.out.clone().unwrap_or_else(|| {
                let base = PathBuf::from("out").join("sweeps");
                match args.shard {
                    Some((i, n)) => {
                        base.join(format!("{}-shard-{i}-of-{n}", sweep.spec.sweep.name))
                    }
                    None => base.join(&sweep.spec.sweep.name),
                }
            });
            let jobs = args.jobs.unwrap_or_else(|| {
                std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
            });
            if jobs == 0 {
                return Err(CliError::Input {
                    what: "option",
                    value: "--jobs 0".to_owned(),
                    why: "at least one worker",
                });
            }
            let opts = crate::sweep::SweepOptions {
                jobs,
                shard: args.shard,
                out: out.clone(),
                series: args.series,
                progress: std::io::stderr().is_terminal(),
                rerun_save: args.rerun_save.clone(),
            };
            (crate::sweep::run(&sweep, &opts)?, out)
        }
        (None, None) => {
            return Err(CliError::Input {
                what: "arguments",
                value: "sweep".to_owned(),
                why: "give a sweep file, or `merge DIR... --out DIR`",
            });
        }
    };
    let panics = report
        .records
        .iter()
        .filter(|r| r.outcome == "internal_error")
        .count();
    let text = format!(
        "{}\n{} cases finished ({} run now, {} missing) in {:.1} s; outputs in {}\n",
        report.summary,
        report.records.len(),
        report.ran_now,
        report.missing,
        report.wall_s,
        out_dir.display()
    );
    if panics > 0 {
        return Err(CliError::SweepPanics {
            report: text,
            panics,
        });
    }
    Ok(text)
}
