//! `biped gait-design`: the search for a gait with margins (`analysis::design`) from a named gait, written as a named gait file.

use crate::progress::Spinner;
use analysis::design::{design_gait, load_gait, SearchOptions, Targets};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct GaitDesignArgs {
    /// The gait to start from: a name (`biped gait-design --list`) or a gait file (`.json`).
    #[arg(long, default_value = "upright-continuous")]
    pub from: String,
    /// The name of the designed gait.
    #[arg(long, default_value = "upright")]
    pub name: String,
    /// Where to write it (default `controller/resources/gaits/NAME.json`, compiled into the
    /// controller: rebuild to use it by name).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// One-paragraph description stored in the file.
    #[arg(long, default_value = "")]
    pub description: String,
    /// Levenberg-Marquardt iterations (0: only the start's periodic gait, re-converged).
    #[arg(long, default_value_t = 100)]
    pub max_iter: usize,
    /// Margin beyond each target, in units of its scale (docs/results.md).
    #[arg(long, default_value_t = 0.5)]
    pub margin: f64,
    /// Measure the targets on the continuous loop (the torques evaluated at every right-hand side)
    /// instead of the FMUs' loop (the torques held over each 1 ms communication step).
    #[arg(long)]
    pub continuous: bool,
    /// List the compiled-in gaits and exit.
    #[arg(long)]
    pub list: bool,
    /// Print the result as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Print each iteration to stderr.
    #[arg(long)]
    pub verbose: bool,
    /// No progress spinner (it is off anyway when stdout is not a terminal, and with --verbose).
    #[arg(long)]
    pub quiet: bool,
}

/// `biped gait-design`.
pub fn run(a: &GaitDesignArgs) -> Result<(), String> {
    if a.list {
        for n in controller::gaits::names() {
            let g = controller::gaits::builtin(n).map_err(|e| e.0)?;
            println!("{n}: {}", g.description);
        }
        return Ok(());
    }
    if !(a.margin.is_finite() && a.margin >= 0.0) {
        return Err(format!("--margin must be >= 0, not {}", a.margin));
    }
    let base = load_gait(&a.from)?;
    let mut targets = Targets { margin: a.margin, ..Targets::default() };
    if a.continuous {
        targets.hold = None;
    }
    let opts = SearchOptions { max_iter: a.max_iter, verbose: a.verbose, ..SearchOptions::default() };
    let mut command = format!("biped gait-design --from {} --name {}", a.from, a.name);
    if a.max_iter != 100 {
        command += &format!(" --max-iter {}", a.max_iter);
    }
    if a.margin != 0.5 {
        command += &format!(" --margin {}", a.margin);
    }
    if a.continuous {
        command += " --continuous";
    }
    let description = if a.description.is_empty() {
        format!("Designed by `{command}` (docs/results.md, the gait design).")
    } else {
        a.description.clone()
    };
    let spinner = Spinner::start(
        &format!("gait design from {} (Levenberg-Marquardt, at most {} iterations)", a.from, a.max_iter),
        a.quiet || a.verbose,
    );
    let (gait, r) = design_gait(&base, &a.name, &description, &targets, &opts, &command)?;
    drop(spinner);
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from(format!("controller/resources/gaits/{}.json", a.name)));
    let text = serde_json::to_string_pretty(&gait).map_err(|e| e.to_string())?;
    std::fs::write(&out, text + "\n").map_err(|e| format!("{}: {e}", out.display()))?;
    let m = &r.best.metrics;
    if a.json {
        let v = serde_json::json!({
            "gait": gait.name,
            "out": out,
            "feasible": r.feasible,
            "binding": r.binding,
            "iterations": r.iterations,
            "evaluations": r.evaluations,
            "wall_time_s": r.wall_time_s,
            "period": r.best.cycle.period,
            "step_length": r.best.cycle.step_length,
            "max_abs_eigenvalue": r.best.cycle.max_abs_eigenvalue,
            "flat_foot_fraction": m.flat_foot_fraction,
            "min_clearance": m.min_clearance,
            "torso_mean_deg": m.torso_mean_deg,
            "peak_torque": m.peak_torque,
            "peak_friction": m.peak_friction,
            "paper_event_order": m.paper_event_order,
            "fixed_point": gait.fixed_point,
        });
        println!("{v}");
    } else {
        println!(
            "gait {} -> {} ({} iterations, {} designs evaluated, {:.1} s)",
            gait.name,
            out.display(),
            r.iterations,
            r.evaluations,
            r.wall_time_s
        );
        println!(
            "period {:.4} s, step {:.4} m, max |eigenvalue| {:.3}, flat {:.1} %, clearance {:.1} mm, torso {:.1} deg, peak torque {:.0} N m, paper's event order: {}",
            r.best.cycle.period,
            r.best.cycle.step_length,
            r.best.cycle.max_abs_eigenvalue,
            100.0 * m.flat_foot_fraction,
            1e3 * m.min_clearance,
            m.torso_mean_deg,
            m.peak_torque.iter().fold(0.0f64, |x, y| x.max(*y)),
            m.paper_event_order
        );
        if r.feasible {
            println!("every target met");
        } else {
            println!("targets not met (with the margin): {}", r.binding.join(", "));
        }
    }
    Ok(())
}
