//! `biped sweep SPEC`: the runs of a sweep spec (`docs/sweeps.md`) on N threads, the table and plots written to a folder, a summary on stdout.

use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use sweep::Sweep;

use crate::cli::unpack_limits;
use crate::progress::Bar;

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// The spec (TOML; docs/sweeps.md and examples/sweeps/).
    pub spec: PathBuf,
    /// Threads (default: the machine's cores). The table does not depend on it.
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Where to write table.csv and the plots (default out/sweeps/<the spec's file stem>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Check the spec, print the number of runs and exit.
    #[arg(long)]
    pub check: bool,
    /// The most an FMU archive may unpack to, MiB (an entry that expands more than 100:1 is
    /// refused as a zip bomb whatever this is).
    #[arg(long, value_name = "MIB", default_value_t = cosim::DEFAULT_MAX_UNPACKED >> 20)]
    pub max_unpacked_mib: u64,
}

/// `biped sweep`.
pub fn run(a: &SweepArgs) -> Result<(), String> {
    let text = std::fs::read_to_string(&a.spec).map_err(|e| format!("{}: {e}", a.spec.display()))?;
    let sweep =
        Sweep::parse(&text, unpack_limits(a.max_unpacked_mib)).map_err(|e| format!("{}: {e}", a.spec.display()))?;
    let runs = sweep.runs();
    if a.check {
        println!("{}: {runs} runs", a.spec.display());
        return Ok(());
    }
    let threads = match a.threads {
        Some(0) => return Err("--threads must be >= 1".into()),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let out = a.out.clone().unwrap_or_else(|| {
        PathBuf::from("out/sweeps")
            .join(a.spec.file_stem().map_or("sweep".into(), |s| s.to_string_lossy().into_owned()))
    });
    let bar = Bar::new(runs, a.quiet);
    let clock = Instant::now();
    let rows = sweep.execute(threads, &|done| bar.set(done));
    let wall = clock.elapsed().as_secs_f64();
    bar.finish();
    let summary = sweep.write(&out, &rows, wall, threads)?;
    if a.json {
        println!("{}", serde_json::to_string(&summary).map_err(|e| e.to_string())?);
    } else {
        println!(
            "{} runs in {wall:.2} s on {threads} threads ({:.1} runs/s): {} converged, {} walking, {} fell, {} errors",
            summary.runs, summary.runs_per_second, summary.converged, summary.walking, summary.fell, summary.error
        );
        println!("wrote {}", summary.table);
        for p in &summary.plots {
            println!("wrote {p}");
        }
    }
    Ok(())
}
