//! `biped simulate`: the plant FMU with a controller FMU (or alone) for a fixed time, from the walking
//! cycle or from rest, with its summary, a CSV of every output and plots.

use crate::cli::FmuArgs;
use analysis::plot::{plant_geometry, write_plots};
use analysis::simulate::simulate;
use analysis::walking::rest_plant_start;
use clap::{Args, ValueEnum};
use cosim::{write_csv, Recording, Side};
use std::path::PathBuf;

/// Where the plant starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Start {
    /// The gait's fixed point just after an exchange of the feet (`--gait`; the default's is
    /// `plant::WALKING_GAIT_X0`); any
    /// `--set q0[i]=...` or `qd0[i]=...` replaces it by the plant's own start values plus those.
    Cycle,
    /// Section 4.2's zero-velocity pose, both feet flat on the ground (`q = [pi, -1.3, -0.6,
    /// -2(pi - 1.3), 0, pi - 1.3]`, `qd = 0`: `analysis::experiment::ZERO_VELOCITY_X0`); `--set q0[i]`,
    /// `qd0[i]` change single values of it. To stand, run the hold law: `--set-controller law=3`.
    Rest,
    /// The same physical state with the rear foot as the stance foot (relabelled by eq. 13-14:
    /// `analysis::experiment::zero_velocity_rear_stance`), the labels of the hybrid controller's
    /// start mode: `--set-controller law=2` starts walking from it (docs/results.md, section 6).
    RestRear,
}

#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    pub fmu: FmuArgs,
    /// The initial state: `cycle` (the walking gait's fixed point), `rest` (section 4.2's
    /// zero-velocity pose on both flat feet; with `--set-controller law=3` the hold law stands there)
    /// or `rest-rear` (the same with the rear foot as the stance foot; with `--set-controller law=2`
    /// the hybrid controller's start mode walks from it).
    #[arg(long, value_enum, default_value_t = Start::Cycle)]
    pub start: Start,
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

/// `biped simulate`.
pub fn run(a: &SimulateArgs) -> Result<(), String> {
    if !(a.stop.is_finite() && a.stop >= 0.0) {
        return Err(format!("--stop must be finite and >= 0, not {}", a.stop));
    }
    let gait = a.fmu.gait()?;
    let (start, x0) = match a.start {
        Start::Cycle => (Vec::new(), (!a.fmu.sets_initial_state()).then_some(gait.fixed_point)),
        // as start values, so that the user's --set q0[i] come after them
        Start::Rest => (rest_plant_start(), None),
        Start::RestRear => {
            let x = analysis::experiment::zero_velocity_rear_stance();
            (analysis::walking::initial_state_names().into_iter().zip(x).collect(), None)
        }
    };
    let mut cosim = a.fmu.cosim(&start, &[])?;
    cosim.initialize(x0.as_ref().map(|x| x.as_slice()))?;
    let record = a.out.is_some() || a.plot.is_some();
    let mut rec = record.then(|| Recording::new(cosim.output_names()));
    let summary = simulate(&mut cosim, a.stop, rec.as_mut())?;
    if let (Some(path), Some(rec)) = (&a.out, &rec) {
        write_csv(path, rec)?;
    }
    let mut plots = Vec::new();
    if let (Some(dir), Some(rec)) = (&a.plot, &rec) {
        plots = write_plots(dir, rec, &plant_geometry(&cosim)?)?;
    }
    if a.json {
        let s = serde_json::to_string(&summary).map_err(|e| e.to_string())?;
        println!("{s}");
    } else {
        let controller = if cosim.has_controller() { a.fmu.controller.as_str() } else { "none" };
        println!("plant {}, controller {controller}, step {} s", a.fmu.plant.display(), summary.communication_step);
        let np = summary.connections.iter().filter(|c| c.from == Side::Plant).count();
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
        println!(
            "{} communication steps in {:.3} s wall: {:.0}x real time",
            summary.communication_steps, summary.wall_time_s, summary.real_time_factor
        );
        if let Some(p) = &a.out {
            println!("wrote {}", p.display());
        }
        for p in &plots {
            println!("wrote {}", p.display());
        }
    }
    Ok(())
}
