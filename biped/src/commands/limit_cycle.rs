//! `biped limit-cycle`: the fixed point of the return map through the FMUs (damped Newton), its
//! period and eigenvalues, and optionally the cycle's samples for the hybrid controller.

use crate::cli::FmuArgs;
use analysis::design::metrics::measure_cosim_step;
use analysis::gait::cycle_samples_at;
use analysis::plot::plant_geometry;
use analysis::poincare::{find_limit_cycle, NewtonOptions};
use analysis::CoSimMap;
use clap::Args;
use controller::gaits::Gait;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct LimitCycleArgs {
    #[command(flatten)]
    pub fmu: FmuArgs,
    /// Ground slope (degrees): sets the plant's and the controller's `phi`.
    #[arg(long, allow_hyphen_values = true)]
    pub slope: f64,
    /// Print the result as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// Newton convergence tolerance (max |P(x) - x|).
    #[arg(long, default_value_t = 1e-10)]
    pub tol: f64,
    /// Maximum Newton iterations.
    #[arg(long, default_value_t = 30)]
    pub max_iter: usize,
    /// Also write one step of the cycle, sampled, to this file (JSON, the hybrid controller's
    /// `limit_cycle.json`). The samples come from the in-process loop of the project's plant and
    /// PD law (re-converged from the fixed point found), so this flag refuses `--set` and
    /// `--set-controller`.
    #[arg(long, value_name = "FILE")]
    pub samples: Option<PathBuf>,
    /// Sample interval of `--samples`, s.
    #[arg(long, default_value_t = 0.005)]
    pub sample_interval: f64,
}

/// `biped limit-cycle`.
pub fn run(a: &LimitCycleArgs) -> Result<(), String> {
    if a.fmu.controller == "none" {
        return Err("limit-cycle needs a controller FMU".into());
    }
    let phi = a.slope.to_radians();
    if a.samples.is_some() && !(a.fmu.set.is_empty() && a.fmu.set_controller.is_empty()) {
        return Err(
            "--samples uses the project's in-process model and law: it cannot follow --set or --set-controller".into(),
        );
    }
    if !(a.sample_interval.is_finite() && a.sample_interval > 0.0) {
        return Err(format!("--sample-interval must be > 0, not {}", a.sample_interval));
    }
    let gait = a.fmu.gait()?;
    let cosim = a.fmu.cosim(&[("phi".into(), phi)], &[("phi".into(), phi)])?;
    let mut map = CoSimMap::new(cosim)?;
    let opts = NewtonOptions { tol: a.tol, max_iter: a.max_iter, verbose: a.fmu.verbose, ..Default::default() };
    let clock = std::time::Instant::now();
    let lc = find_limit_cycle(&mut map, gait.fixed_point, &opts)?;
    let wall = clock.elapsed().as_secs_f64();
    // the gait's measures, on one more step through the FMUs from the fixed point
    let geometry = plant_geometry(&map.cosim)?;
    let m = measure_cosim_step(&mut map.cosim, &geometry, &lc.fixed_point)?;
    if let Some(path) = &a.samples {
        write_cycle_samples(path, &gait, phi, &lc.fixed_point, a.sample_interval)?;
        if !a.json {
            println!("wrote {}", path.display());
        }
    }
    if a.json {
        let mut v = serde_json::to_value(&lc).map_err(|e| e.to_string())?;
        if let Some(o) = v.as_object_mut() {
            o.insert("slope_deg".into(), a.slope.into());
            o.insert("communication_step".into(), a.fmu.step.into());
            o.insert("wall_time_s".into(), wall.into());
            o.insert("gait".into(), gait.name.clone().into());
            o.insert("flat_foot_fraction".into(), m.flat_foot_fraction.into());
            o.insert("min_clearance".into(), m.min_clearance.into());
            o.insert("torso_mean_deg".into(), m.torso_mean_deg.into());
            o.insert("paper_event_order".into(), m.paper_event_order.into());
            o.insert("peak_torque".into(), serde_json::json!(m.peak_torque));
            o.insert("peak_friction".into(), m.peak_friction.into());
        }
        println!("{v}");
    } else {
        println!(
            "limit cycle on a {}° slope ({} Newton iterations, residual {:.3e}, {wall:.1} s)",
            a.slope, lc.iterations, lc.residual
        );
        println!("fixed point: {:?}", lc.fixed_point);
        println!("period {:.6} s, step length {:.6} m", lc.period, lc.step_length);
        println!("foot rotation at {:?} s, knee strike at {:?} s", lc.t_foot_rotation, lc.t_knee_strike);
        println!(
            "gait {}: stance foot flat {:.1} % of the step, swing clearance {:.1} mm (from 10 % of the step to the knee strike), mean torso {:.1} deg, the paper's event order: {}",
            gait.name,
            100.0 * m.flat_foot_fraction,
            1e3 * m.min_clearance,
            m.torso_mean_deg,
            m.paper_event_order
        );
        println!(
            "max |eigenvalue| {:.6} ({})",
            lc.max_abs_eigenvalue,
            if lc.max_abs_eigenvalue < 1.0 { "stable" } else { "unstable" }
        );
        for (re, im) in &lc.eigenvalues {
            println!("  {re:+.6} {im:+.6}i");
        }
    }
    Ok(())
}

/// The in-process cycle of `gait` at slope `phi` near `x0`, sampled every `dt`, written as JSON.
fn write_cycle_samples(path: &std::path::Path, gait: &Gait, phi: f64, x0: &[f64; 12], dt: f64) -> Result<(), String> {
    let samples = cycle_samples_at(gait, phi, x0, dt).map_err(|e| format!("--samples: {e}"))?;
    let text = serde_json::to_string_pretty(&samples).map_err(|e| e.to_string())?;
    std::fs::write(path, text + "\n").map_err(|e| format!("{}: {e}", path.display()))
}
