//! The `biped` command line.

use crate::defaults::{walking_plant_start, DEFAULT_STEP};
use plant::WALKING_GAIT_X0;
use crate::record::Recording;
use crate::system::{CoSim, CoSimMap, CoSimOptions};
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// The biped co-simulation master (FMI 2.0 co-simulation).
#[derive(Parser, Debug)]
#[command(name = "biped", version, about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Co-simulate the plant FMU with the controller FMU (Gauss-Seidel, fixed step).
    Simulate(SimulateArgs),
    /// Search the limit cycle (fixed point of the return map) on a slope.
    LimitCycle(LimitCycleArgs),
    /// The paper's experiments with the hybrid controller (in-process, zero-order hold).
    Experiment(crate::experiment_cmd::ExperimentArgs),
    /// Synthesise the nonlinear H-infinity gains (both sub-phases) and write the gains file.
    Synth(crate::synth_cmd::SynthArgs),
}

/// The FMUs and the stepping.
#[derive(Args, Debug, Clone)]
pub struct FmuArgs {
    /// The plant FMU.
    #[arg(long, default_value = "target/fmu/biped_plant.fmu")]
    pub plant: PathBuf,
    /// The controller FMU, or `none` for the plant alone (zero torques).
    #[arg(long, default_value = "target/fmu/biped_controller.fmu")]
    pub controller: String,
    /// Communication step (s).
    #[arg(long, default_value_t = DEFAULT_STEP)]
    pub step: f64,
    /// A plant start value NAME=VALUE (repeatable; after the walking preset K0 = -35, KM = 50).
    /// Setting any q0[i] or qd0[i] replaces the default gait initial state by the plant's own
    /// start values plus these.
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    pub set: Vec<(String, f64)>,
    /// A controller start value NAME=VALUE (repeatable).
    #[arg(long = "set-controller", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    pub set_controller: Vec<(String, f64)>,
    /// Print every FMU log message (debug logging on) and the connections to stderr.
    #[arg(long)]
    pub verbose: bool,
}

#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub fmu: FmuArgs,
    /// Stop time (s).
    #[arg(long, default_value_t = 10.0)]
    pub stop: f64,
    /// Write every plant and controller output per communication step to this CSV file.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Write joints.svg, phase_planes.svg and stick.svg into this directory.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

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

/// Parses `NAME=VALUE` (VALUE a number, or true/false).
pub fn parse_assignment(s: &str) -> Result<(String, f64), String> {
    let (n, v) = s.split_once('=').ok_or_else(|| format!("expected NAME=VALUE, got {s:?}"))?;
    let n = n.trim();
    if n.is_empty() {
        return Err(format!("empty name in {s:?}"));
    }
    let v = v.trim();
    let x = match v {
        "true" => 1.0,
        "false" => 0.0,
        _ => v.parse::<f64>().map_err(|e| format!("{n}: {v:?} is not a number ({e})"))?,
    };
    Ok((n.to_string(), x))
}

impl FmuArgs {
    /// The controller path, `None` for `none`. A missing default controller FMU is an error with a hint.
    pub fn controller_path(&self) -> Result<Option<PathBuf>, String> {
        if self.controller == "none" {
            return Ok(None);
        }
        let p = PathBuf::from(&self.controller);
        if !p.exists() {
            return Err(format!(
                "controller FMU {} not found (build it with `cargo xtask fmu`, or pass --controller none for the plant alone)",
                p.display()
            ));
        }
        Ok(Some(p))
    }

    fn check_plant(&self) -> Result<(), String> {
        if !self.plant.exists() {
            return Err(format!("plant FMU {} not found (build it with `cargo xtask fmu`)", self.plant.display()));
        }
        Ok(())
    }

    /// Whether the user gave the initial state (any `q0[i]`/`qd0[i]`).
    pub fn sets_initial_state(&self) -> bool {
        self.set.iter().any(|(n, _)| n.starts_with("q0[") || n.starts_with("qd0["))
    }

    /// Builds the co-simulation with the walking preset plus `extra` plant
    /// and controller start values and the user's.
    fn cosim(&self, extra_plant: &[(String, f64)], extra_controller: &[(String, f64)]) -> Result<CoSim, String> {
        self.check_plant()?;
        let controller = self.controller_path()?;
        let mut plant_start = walking_plant_start();
        plant_start.extend_from_slice(extra_plant);
        plant_start.extend(self.set.iter().cloned());
        let mut controller_start = if controller.is_some() { extra_controller.to_vec() } else { Vec::new() };
        controller_start.extend(self.set_controller.iter().cloned());
        let opts = CoSimOptions { step: self.step, plant_start, controller_start, verbose: self.verbose };
        let cosim = CoSim::new(&self.plant, controller.as_deref(), opts)?;
        if self.verbose {
            eprintln!("connections ({}):", cosim.connections().len());
            for c in cosim.connections() {
                let (a, b) = match c.from {
                    crate::system::Side::Plant => ("plant", "controller"),
                    crate::system::Side::Controller => ("controller", "plant"),
                };
                eprintln!("  {a}.{n} -> {b}.{n} ({t})", n = c.name, t = c.ty);
            }
        }
        Ok(cosim)
    }
}

fn plant_params(cosim: &CoSim) -> Result<plant::Params, String> {
    let mut p = plant::Params::default();
    for i in 0..6 {
        p.l[i] = cosim.plant_real(&format!("l[{}]", i + 1))?;
        p.c[i] = cosim.plant_real(&format!("c[{}]", i + 1))?;
    }
    Ok(p)
}

/// `biped simulate`.
pub fn simulate(a: &SimulateArgs) -> Result<(), String> {
    if !(a.stop.is_finite() && a.stop >= 0.0) {
        return Err(format!("--stop must be finite and >= 0, not {}", a.stop));
    }
    let mut cosim = a.fmu.cosim(&[], &[])?;
    let x0 = (!a.fmu.sets_initial_state()).then_some(&WALKING_GAIT_X0);
    cosim.initialize(x0)?;
    let record = a.out.is_some() || a.plot.is_some();
    let mut rec = record.then(|| Recording::new(cosim.output_names()));
    let summary = crate::simulate::simulate(&mut cosim, a.stop, rec.as_mut())?;
    if let (Some(path), Some(rec)) = (&a.out, &rec) {
        crate::csv::write_csv(path, rec)?;
    }
    let mut plots = Vec::new();
    if let (Some(dir), Some(rec)) = (&a.plot, &rec) {
        plots = crate::plot::write_plots(dir, rec, &plant_params(&cosim)?)?;
    }
    if a.json {
        let s = serde_json::to_string(&summary).map_err(|e| e.to_string())?;
        println!("{s}");
    } else {
        let controller = if cosim.has_controller() { a.fmu.controller.as_str() } else { "none" };
        println!("plant {}, controller {controller}, step {} s", a.fmu.plant.display(), summary.communication_step);
        let np = summary.connections.iter().filter(|c| c.from == crate::system::Side::Plant).count();
        println!("connections: {np} plant -> controller, {} controller -> plant", summary.connections.len() - np);
        match &summary.failure_reason {
            Some(r) => println!("FELL at t = {:.6} s (failure {}): {r}", summary.t_end, summary.failure),
            None => println!("ran to t = {} s without failure", summary.t_end),
        }
        println!("steps: {}", summary.steps);
        if let Some(p) = summary.period_mean {
            println!("mean step period: {p:.6} s");
        }
        if let Some(l) = summary.step_length_mean {
            println!("mean step length: {l:.6} m");
        }
        println!("mean speed (hip): {:.6} m/s", summary.mean_speed);
        println!("{} communication steps in {:.3} s wall: {:.0}x real time", summary.communication_steps, summary.wall_time_s, summary.real_time_factor);
        if let Some(p) = &a.out {
            println!("wrote {}", p.display());
        }
        for p in &plots {
            println!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// `biped limit-cycle`.
pub fn limit_cycle(a: &LimitCycleArgs) -> Result<(), String> {
    if a.fmu.controller == "none" {
        return Err("limit-cycle needs a controller FMU".into());
    }
    let phi = a.slope.to_radians();
    if a.samples.is_some() && !(a.fmu.set.is_empty() && a.fmu.set_controller.is_empty()) {
        return Err("--samples uses the project's in-process model and law: it cannot follow --set or --set-controller".into());
    }
    if !(a.sample_interval.is_finite() && a.sample_interval > 0.0) {
        return Err(format!("--sample-interval must be > 0, not {}", a.sample_interval));
    }
    let cosim = a.fmu.cosim(&[("phi".into(), phi)], &[("phi".into(), phi)])?;
    let mut map = CoSimMap::new(cosim)?;
    let opts = crate::poincare::NewtonOptions { tol: a.tol, max_iter: a.max_iter, verbose: a.fmu.verbose, ..Default::default() };
    let clock = std::time::Instant::now();
    let lc = crate::poincare::find_limit_cycle(&mut map, WALKING_GAIT_X0, &opts)?;
    let wall = clock.elapsed().as_secs_f64();
    if let Some(path) = &a.samples {
        write_cycle_samples(path, phi, &lc.fixed_point, a.sample_interval)?;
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
        }
        println!("{v}");
    } else {
        println!("limit cycle on a {}° slope ({} Newton iterations, residual {:.3e}, {wall:.1} s)", a.slope, lc.iterations, lc.residual);
        println!("fixed point: {:?}", lc.fixed_point);
        println!("period {:.6} s, step length {:.6} m", lc.period, lc.step_length);
        println!("foot rotation at {:?} s, knee strike at {:?} s", lc.t_foot_rotation, lc.t_knee_strike);
        println!("max |eigenvalue| {:.6} ({})", lc.max_abs_eigenvalue, if lc.max_abs_eigenvalue < 1.0 { "stable" } else { "unstable" });
        for (re, im) in &lc.eigenvalues {
            println!("  {re:+.6} {im:+.6}i");
        }
    }
    Ok(())
}

/// The in-process cycle at slope `phi` near `x0`, sampled every `dt`, written as JSON.
fn write_cycle_samples(path: &std::path::Path, phi: f64, x0: &[f64; 12], dt: f64) -> Result<(), String> {
    use crate::gait::{find_gait, gait_newton, MAP_TOL};
    let mut plant = Params::walking_preset();
    plant.phi = phi;
    let mut ctrl = ControllerParams::default();
    ctrl.phi = phi;
    let lc = find_gait(&plant, &ctrl, *x0, &gait_newton()).map_err(|e| format!("--samples: the in-process cycle: {e}"))?;
    let samples = crate::hybrid_loop::cycle_samples(&plant, &ctrl, &lc.fixed_point, dt, MAP_TOL)?;
    let text = serde_json::to_string_pretty(&samples).map_err(|e| e.to_string())?;
    std::fs::write(path, text + "\n").map_err(|e| format!("{}: {e}", path.display()))
}

/// Runs the command line; `Err` is printed by `main` with exit status 1.
pub fn run(cli: &Cli) -> Result<(), String> {
    match &cli.command {
        Command::Simulate(a) => simulate(a),
        Command::LimitCycle(a) => limit_cycle(a),
        Command::Experiment(a) => crate::experiment_cmd::run(a),
        Command::Synth(a) => crate::synth_cmd::synth(a),
    }
}
