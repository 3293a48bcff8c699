//! The `biped` command line.

use crate::commands::{
    experiment::ExperimentArgs, gait_design::GaitDesignArgs, limit_cycle::LimitCycleArgs, simulate::SimulateArgs,
    sweep::SweepArgs, synth::SynthArgs,
};
use analysis::walking::{gait_start, walking_options, DEFAULT_STEP};
use clap::{Args, Parser, Subcommand};
use controller::gaits::Gait;
use cosim::{CoSim, CoSimOptions, Side, UnpackLimits};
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
    Experiment(ExperimentArgs),
    /// Design a gait with margins (flat foot, clearance, upright torso, stability) from a named gait.
    GaitDesign(GaitDesignArgs),
    /// Synthesise the nonlinear H-infinity gains (both sub-phases) and write the gains file.
    Synth(SynthArgs),
    /// Run a sweep spec (basin maps, slope ranges, Monte Carlo): a table and plots.
    Sweep(SweepArgs),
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
    /// The gait (`biped gait-design --list`): its plant and controller parameters are set before
    /// any `--set`, and its fixed point is the start of `simulate --start cycle` and of the
    /// `limit-cycle` search. The controller values go to the project's controller FMU only, not to
    /// a third party's (which gets a command's own controller values, such as `limit-cycle
    /// --slope`'s `phi`, where it has the variable, and a note on stderr where it has not).
    #[arg(long, default_value = controller::gaits::DEFAULT_GAIT)]
    pub gait: String,
    /// A plant start value NAME=VALUE (repeatable; after the walking preset K0 = -35, KM = 50
    /// and the gait's values).
    /// Setting any q0[i] or qd0[i] replaces the default gait initial state by the plant's own
    /// start values plus these (with `simulate --start rest`: the rest pose plus these).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    pub set: Vec<(String, f64)>,
    /// A controller start value NAME=VALUE (repeatable).
    #[arg(long = "set-controller", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    pub set_controller: Vec<(String, f64)>,
    /// Print every FMU log message (debug logging on) and the connections to stderr.
    #[arg(long)]
    pub verbose: bool,
    /// The most an FMU archive may unpack to, MiB (an entry that expands more than 100:1 is
    /// refused as a zip bomb whatever this is).
    #[arg(long, value_name = "MIB", default_value_t = cosim::DEFAULT_MAX_UNPACKED >> 20)]
    pub max_unpacked_mib: u64,
}

/// The importer's limits for `--max-unpacked-mib`.
pub fn unpack_limits(mib: u64) -> UnpackLimits {
    UnpackLimits { max_total: mib.saturating_mul(1 << 20) }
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

    /// The gait of `--gait`.
    pub fn gait(&self) -> Result<Gait, String> {
        controller::gaits::builtin(&self.gait).map_err(|e| format!("--gait: {e}"))
    }

    /// Builds the co-simulation with the walking preset, the gait's values, `extra` plant
    /// and controller start values and the user's, in this order.
    pub fn cosim(&self, extra_plant: &[(String, f64)], extra_controller: &[(String, f64)]) -> Result<CoSim, String> {
        self.check_plant()?;
        let gait = self.gait()?;
        let controller = self.controller_path()?;
        let start = gait_start(&gait, controller.as_deref())?;
        let mut plant_start = start.plant;
        plant_start.extend_from_slice(extra_plant);
        plant_start.extend(self.set.iter().cloned());
        // The gait's controller values are our controller's parameters; a third party's
        // controller FMU gets the command's values (`extra_controller`, e.g. the slope `phi`)
        // that it has a variable for, and the user's `--set-controller` values.
        let mut controller_start = start.controller;
        if let (Some(path), Some((id, names))) = (&controller, &start.identifier) {
            if start.ours {
                controller_start.extend_from_slice(extra_controller);
            } else {
                for (n, v) in extra_controller {
                    if names.contains(n) {
                        controller_start.push((n.clone(), *v));
                    } else {
                        eprintln!(
                            "note: the controller FMU {} ({id}) has no variable {n:?}: {n} = {v} is not set there",
                            path.display()
                        );
                    }
                }
            }
        }
        controller_start.extend(self.set_controller.iter().cloned());
        let defaults = walking_options();
        let opts = CoSimOptions {
            step: self.step,
            plant_start,
            controller_start,
            verbose: self.verbose,
            unpack: unpack_limits(self.max_unpacked_mib),
            ..defaults
        };
        let cosim = CoSim::new(&self.plant, controller.as_deref(), opts)?;
        if self.verbose {
            eprintln!("connections ({}):", cosim.connections().len());
            for c in cosim.connections() {
                let (a, b) = match c.from {
                    Side::Plant => ("plant", "controller"),
                    Side::Controller => ("controller", "plant"),
                };
                eprintln!("  {a}.{n} -> {b}.{n} ({t})", n = c.name, t = c.ty);
            }
        }
        Ok(cosim)
    }
}

/// Runs the command line; `Err` is printed by `main` with exit status 1.
pub fn run(cli: &Cli) -> Result<(), String> {
    match &cli.command {
        Command::Simulate(a) => crate::commands::simulate::run(a),
        Command::LimitCycle(a) => crate::commands::limit_cycle::run(a),
        Command::Experiment(a) => crate::commands::experiment::run(a),
        Command::GaitDesign(a) => crate::commands::gait_design::run(a),
        Command::Synth(a) => crate::commands::synth::run(a),
        Command::Sweep(a) => crate::commands::sweep::run(a),
    }
}
