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
    /// Where to write it (default `out/gaits/NAME.json`; the shipped gaits are
    /// `controller/resources/gaits/NAME.json`, compiled into the controller: name one of those
    /// with --out and rebuild to use it by name).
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
    /// Other slopes (degrees, comma-separated) the gait must walk with the gravity compensation
    /// set to each: on each a periodic gait within the stability and torque bounds, a friction
    /// ratio within 0.7 and a clearance of 5 mm (`analysis::design::search::SLOPE_RESIDUALS`).
    #[arg(long, value_delimiter = ',', value_name = "DEG")]
    pub slopes: Vec<f64>,
    /// A controller value of the start gait NAME=VALUE, set before the search (repeatable; a
    /// controller parameter a gait may carry, `biped gait-design --list`'s gaits' names).
    #[arg(long = "set-controller", value_name = "NAME=VALUE")]
    pub set_controller: Vec<String>,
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
    let mut base = load_gait(&a.from)?;
    for kv in &a.set_controller {
        let (n, v) = kv.split_once('=').ok_or_else(|| format!("--set-controller {kv}: expected NAME=VALUE"))?;
        let v: f64 = v.trim().parse().map_err(|e| format!("--set-controller {kv}: {e}"))?;
        let mut c = base.controller_params().map_err(|e| e.0)?;
        controller::gaits::set_controller(&mut c, n.trim(), v).map_err(|e| format!("--set-controller {kv}: {e}"))?;
        base.controller.retain(|(m, _)| m != n.trim());
        base.controller.push((n.trim().to_string(), v));
    }
    if let Some(s) = a.slopes.iter().find(|s| !(s.is_finite() && s.abs() < 45.0)) {
        return Err(format!("--slopes: {s} is not a slope in degrees within +-45"));
    }
    let mut targets =
        Targets { margin: a.margin, slopes: a.slopes.iter().map(|d| d.to_radians()).collect(), ..Targets::default() };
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
    if !a.slopes.is_empty() {
        command += &format!(" --slopes {}", a.slopes.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(","));
    }
    for kv in &a.set_controller {
        command += &format!(" --set-controller {kv}");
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
    let out = a.out.clone().unwrap_or_else(|| PathBuf::from(format!("out/gaits/{}.json", a.name)));
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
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
            "slopes": gait.design["slopes"],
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
