//! `biped experiment zero-velocity|disturbance|basin`: the paper's experiments with the hybrid
//! controller ([`analysis::experiment`]), as JSON and plots.

use analysis::experiment::{self, basin_directions, recording, Comparison, Eq28, Setup, BASIN_AMPLITUDES};
use analysis::hybrid_loop::LoopRun;
use analysis::plot::write_plots;
use clap::{Args, ValueEnum};
use controller::hybrid::ReferenceKind;
use std::path::{Path, PathBuf};

/// Which experiment.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Which {
    /// Section 4.2: start from the standing state with zero velocities.
    ZeroVelocity,
    /// Section 4.3: the disturbance torques of eq. 28 from the limit cycle.
    Disturbance,
    /// Perturbations of the fixed point: the fraction that converges with each controller.
    Basin,
}

#[derive(Args, Debug)]
pub struct ExperimentArgs {
    /// The experiment.
    #[arg(value_enum)]
    pub which: Which,
    /// Print the result as one JSON object `{"hybrid": {...}, "pd_only": {...}, "gait": NAME}` on stdout.
    #[arg(long)]
    pub json: bool,
    /// Write the plots of both runs into DIR/hybrid and DIR/pd_only.
    #[arg(long, value_name = "DIR")]
    pub plot: Option<PathBuf>,
    /// H-infinity gains (JSON from `biped synth`); default: the gait's own design if the controller FMU carries one (resources/gains/), else the paper's (resources/hinf_gains.json).
    #[arg(long, value_name = "FILE")]
    pub gains: Option<PathBuf>,
    /// Limit-cycle samples (JSON from `biped limit-cycle --samples`); default: the built-in
    /// resource `limit_cycle.json` if made with the gait's controller parameters, else the gait's
    /// cycle found in process.
    #[arg(long, value_name = "FILE")]
    pub cycle: Option<PathBuf>,
    /// The gait (`biped gait-design --list`): its plant and controller parameters, and its cycle.
    #[arg(long, default_value = controller::gaits::DEFAULT_GAIT)]
    pub gait: String,
    /// Steps walked per run.
    #[arg(long, default_value_t = 10)]
    pub steps: usize,
    /// Communication step (s).
    #[arg(long, default_value_t = analysis::walking::DEFAULT_STEP)]
    pub step: f64,
    /// Basin size C of eq. 27 (rad). Default: the gait's own (its gait file's hybrid settings,
    /// 0.1 for upright), else the paper's 0.15.
    #[arg(long)]
    pub c: Option<f64>,
    /// Width sigma of eq. 28's Gaussian envelope (s; not given in the paper).
    #[arg(long, default_value_t = 0.05)]
    pub sigma: f64,
    /// Factor on eq. 28's amplitudes.
    #[arg(long, default_value_t = 1.0)]
    pub scale: f64,
    /// Peak time t_f of eq. 28 (s).
    #[arg(long, default_value_t = 0.1)]
    pub t_f: f64,
    /// Form of the H-infinity reference: `quintic` (a quintic per joint to the knee-strike
    /// state), `cycle-blend` (the cycle plus a quintic taking the departure error to zero) or
    /// `phase` (the cycle blend indexed by the stance leg's absolute angle instead of time).
    /// Default: the gait's own (cycle-blend for upright), else phase.
    #[arg(long, value_enum)]
    pub reference: Option<RefArg>,
}

/// `--reference`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum RefArg {
    Quintic,
    CycleBlend,
    Phase,
}

fn read(path: &Option<PathBuf>, builtin: &'static str) -> Result<String, String> {
    match path {
        Some(p) => std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display())),
        None => Ok(builtin.to_string()),
    }
}

fn plots(dir: &Path, runs: &Comparison<LoopRun>, s: &Setup) -> Result<Vec<PathBuf>, String> {
    let mut out = write_plots(&dir.join("hybrid"), &recording(&runs.hybrid), &s.plant)?;
    out.extend(write_plots(&dir.join("pd_only"), &recording(&runs.pd_only), &s.plant)?);
    Ok(out)
}

/// `biped experiment`.
pub fn run(a: &ExperimentArgs) -> Result<(), String> {
    let gait = controller::gaits::builtin(&a.gait).map_err(|e| format!("--gait: {e}"))?;
    let cycle = match &a.cycle {
        Some(_) => Some(read(&a.cycle, "")?),
        None => experiment::builtin_cycle_for(&gait)?.map(str::to_string),
    };
    if !(a.step.is_finite() && a.step > 0.0) {
        return Err(format!("--step must be > 0, not {}", a.step));
    }
    let mut s =
        Setup::for_gait(&read(&a.gains, experiment::builtin_gains_for(&gait))?, &gait, cycle.as_deref(), a.step)?;
    let positive = |x: f64| x.is_finite() && x > 0.0;
    if !(a.c.is_none_or(positive) && positive(a.sigma) && a.scale.is_finite() && a.t_f.is_finite()) {
        return Err("--c and --sigma must be > 0, --scale and --t-f finite".into());
    }
    if a.steps == 0 {
        return Err("--steps must be >= 1".into());
    }
    s.n_steps = a.steps;
    if let Some(c) = a.c {
        s.hybrid.c = c;
    }
    if let Some(r) = a.reference {
        s.hybrid.reference = match r {
            RefArg::Quintic => ReferenceKind::Quintic,
            RefArg::CycleBlend => ReferenceKind::CycleBlend,
            RefArg::Phase => ReferenceKind::Phase,
        };
    }
    let (value, runs) = match a.which {
        Which::ZeroVelocity => {
            let (o, runs) = experiment::zero_velocity(&s)?;
            (serde_json::to_value(&o).map_err(|e| e.to_string())?, Some(runs))
        }
        Which::Disturbance => {
            let d = Eq28 { t_f: a.t_f, sigma: a.sigma, scale: a.scale };
            let (o, runs) = experiment::disturbance(&s, &d)?;
            let mut v = serde_json::to_value(&o).map_err(|e| e.to_string())?;
            for k in ["hybrid", "pd_only"] {
                let side = v[k].as_object_mut().expect("object");
                side.insert("recovered".into(), side["converged"].clone());
                side.insert("steps_to_recover".into(), side["steps_to_converge"].clone());
            }
            v["disturbance"] = serde_json::to_value(d).map_err(|e| e.to_string())?;
            (v, Some(runs))
        }
        Which::Basin => {
            let b = experiment::basin(&s, &BASIN_AMPLITUDES, &basin_directions())?;
            let v = serde_json::json!({
                "hybrid": {"fraction_converged": b.fraction_hybrid},
                "pd_only": {"fraction_converged": b.fraction_pd_only},
                "points": b.points,
            });
            (v, None)
        }
    };
    let mut value = value;
    value["gait"] = serde_json::Value::from(gait.name.as_str());
    let written = match (&a.plot, &runs) {
        (Some(dir), Some(r)) => plots(dir, r, &s)?,
        (Some(_), None) => return Err("--plot is not available for the basin study".into()),
        _ => Vec::new(),
    };
    if a.json {
        println!("{value}");
    } else {
        println!("{}", serde_json::to_string_pretty(&value).map_err(|e| e.to_string())?);
        for p in written {
            println!("wrote {}", p.display());
        }
    }
    Ok(())
}
