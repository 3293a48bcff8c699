//! `biped sweep SPEC`: the runs of a sweep spec (`docs/sweeps.md`) on N threads, the table and plots written to a folder, a summary on stdout.

use std::ops::Range;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use sweep::spec::Spec;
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
    /// Only the runs START..END (0-based, END excluded): their rows of the table, with the same
    /// header and formatting (a chunk; python/biped_sweep runs chunks on dask workers).
    #[arg(long, value_name = "START..END", value_parser = parse_runs)]
    pub runs: Option<Range<usize>>,
    /// Write the table only, no plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Run nothing: read TABLE (written by this spec, or assembled from its chunks in run
    /// order), write its plots to --out (default TABLE's folder) and print the summary
    /// (wall_time_s 0).
    #[arg(long, value_name = "TABLE", conflicts_with_all = ["runs", "no_plots", "check"])]
    pub plots_from: Option<PathBuf>,
    /// Unpack each FMU once into DIR/<SHA-256 of the archive>/ and load it from there (shared by
    /// every sweep that uses DIR) rather than into a temporary folder per thread.
    #[arg(long, value_name = "DIR")]
    pub fmu_cache: Option<PathBuf>,
    /// Load the plant FMU from PATH instead of the spec's plant_fmu (a copy of the same archive).
    #[arg(long, value_name = "PATH")]
    pub plant_fmu: Option<PathBuf>,
    /// Load the controller FMU from PATH instead of the spec's controller_fmu.
    #[arg(long, value_name = "PATH")]
    pub controller_fmu: Option<PathBuf>,
    /// The most an FMU archive may unpack to, MiB (an entry that expands more than 100:1 is
    /// refused as a zip bomb whatever this is).
    #[arg(long, value_name = "MIB", default_value_t = cosim::DEFAULT_MAX_UNPACKED >> 20)]
    pub max_unpacked_mib: u64,
}

/// `START..END` of `--runs`.
fn parse_runs(s: &str) -> Result<Range<usize>, String> {
    let (a, b) = s.split_once("..").ok_or("expected START..END, e.g. 0..100")?;
    let num = |t: &str| t.trim().parse::<usize>().map_err(|e| format!("{t:?}: {e}"));
    Ok(num(a)?..num(b)?)
}

/// `biped sweep`.
pub fn run(a: &SweepArgs) -> Result<(), String> {
    let named = |e: String| format!("{}: {e}", a.spec.display());
    let text = std::fs::read_to_string(&a.spec).map_err(|e| named(e.to_string()))?;
    let mut spec = Spec::parse(&text).map_err(|e| named(e.to_string()))?;
    spec.replace_fmus(a.plant_fmu.clone(), a.controller_fmu.clone()).map_err(named)?;
    let mut sweep = Sweep::new(spec, unpack_limits(a.max_unpacked_mib)).map_err(|e| named(e.to_string()))?;
    if let Some(dir) = &a.fmu_cache {
        sweep.use_fmu_cache(dir);
    }
    let runs = sweep.runs();
    if a.check {
        if a.json {
            println!("{}", serde_json::json!({ "spec": a.spec.display().to_string(), "runs": runs }));
        } else {
            println!("{}: {runs} runs", a.spec.display());
        }
        return Ok(());
    }
    if let Some(table) = &a.plots_from {
        let rows = sweep.read_table(table)?;
        let dir = a.out.clone().unwrap_or_else(|| table.parent().map_or(PathBuf::from("."), PathBuf::from));
        let summary = sweep.write_plots(&dir, &rows, table, 0.0, 0)?;
        return print_summary(a, &summary);
    }
    let range = a.runs.clone().unwrap_or(0..runs);
    sweep.check_runs(&range)?;
    let threads = match a.threads {
        Some(0) => return Err("--threads must be >= 1".into()),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let out = a.out.clone().unwrap_or_else(|| {
        PathBuf::from("out/sweeps")
            .join(a.spec.file_stem().map_or("sweep".into(), |s| s.to_string_lossy().into_owned()))
    });
    let bar = Bar::new(range.len(), a.quiet);
    let clock = Instant::now();
    let rows = sweep.execute_runs(range, threads, &|done| bar.set(done));
    let wall = clock.elapsed().as_secs_f64();
    bar.finish();
    let summary = if a.no_plots {
        let table = sweep.write_table(&out, &rows)?;
        sweep::table::Summary::of(&rows, wall, threads, &table, None, &[])
    } else {
        sweep.write(&out, &rows, wall, threads)?
    };
    print_summary(a, &summary)
}

fn print_summary(a: &SweepArgs, summary: &sweep::table::Summary) -> Result<(), String> {
    if a.json {
        println!("{}", serde_json::to_string(summary).map_err(|e| e.to_string())?);
    } else {
        println!(
            "{} runs in {:.2} s on {} threads ({:.1} runs/s): {} converged, {} walking, {} fell, {} errors",
            summary.runs,
            summary.wall_time_s,
            summary.threads,
            summary.runs_per_second,
            summary.converged,
            summary.walking,
            summary.fell,
            summary.error
        );
        println!("wrote {}", summary.table);
        if let Some(p) = &summary.parquet {
            println!("wrote {p}");
        }
        for p in &summary.plots {
            println!("wrote {p}");
        }
    }
    Ok(())
}
