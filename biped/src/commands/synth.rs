//! `biped synth`: the options of the nonlinear H-infinity synthesis, the run of both sub-phase
//! designs ([`analysis::synthesis`]) and its report.

use std::path::PathBuf;
use std::time::Instant;

use crate::progress::Spinner;
use analysis::synthesis::{
    gain_size, gains_file, gait_design_points, phase_json, reference_state, GAIT_BOX_MARGIN, GAIT_RATE_FACTOR,
};
use clap::{Args, ValueEnum};
use controller::lpv::Phase;
use plant::dynamics::Model;
use plant::Params;
use serde_json::{json, Value};
use synth::biped::{phase_name, synthesize_phase, BipedSynthConfig, PhaseResult, PAPER_GAMMA};
use synth::hinf_lpv::Formulation;
use synth::solve::Backend;

/// Which designs to synthesise.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PhaseArg {
    /// Foot flat only (no gains file is written).
    Flat,
    /// Toe rotation only (no gains file is written).
    Toe,
    /// Both (the gains file needs both).
    Both,
}

/// SDP solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SolverArg {
    /// Clarabel 0.11 (in process).
    Clarabel,
    /// External CSDP.
    Csdp,
}

#[derive(Args, Debug)]
pub struct SynthArgs {
    /// Grid points per scheduling parameter (the paper: 3).
    #[arg(long, default_value_t = 3)]
    pub grid: usize,
    /// Grid points per parameter of the verification (with every rate vertex, eps = 0).
    #[arg(long, default_value_t = 9)]
    pub verify_grid: usize,
    /// Design gamma (default: the paper's 1.5 if gamma_min < 1.5, else 1.05 gamma_min).
    #[arg(long)]
    pub gamma: Option<f64>,
    /// Q = q I (weight of the tracking error in z). Default 1 (the paper's design); with --gait,
    /// the weight the search of docs/synthesis.md chose (analysis::synthesis::GAIT_Q_WEIGHT).
    #[arg(long)]
    pub q_weight: Option<f64>,
    /// R = r I (weight of the input in z).
    #[arg(long, default_value_t = 1.0)]
    pub r_weight: f64,
    /// Initial margin of the eq. 21 LMIs at the grid points in the design step (doubled until
    /// the fine-grid verification passes). Default `0.01 / max(1, q)`: `X` scales like `1 / q`,
    /// and a fixed 0.01 makes the design step infeasible (Clarabel `NumericalError`) for
    /// `--q-weight 100`.
    #[arg(long)]
    pub design_margin: Option<f64>,
    /// Use the naive formulation (the paper's 25x25 LMIs at every rate vertex) instead of the
    /// structured one.
    #[arg(long)]
    pub naive: bool,
    /// Which designs.
    #[arg(long, value_enum, default_value = "both")]
    pub phase: PhaseArg,
    /// The gains file to write (`none`: do not write). Default: out/hinf_gains.json, or with
    /// --gait out/gains/NAME.json. The shipped files are controller/resources/hinf_gains.json (the
    /// paper's design) and controller/resources/gains/NAME.json (docs/synthesis.md says how each
    /// was made).
    #[arg(long)]
    pub out: Option<String>,
    /// Design for this gait (`biped gait-design --list`): one reference state per sub-phase of
    /// its cycle before the knee strike, the scheduling box and rate bounds from the gait's own
    /// excursions (docs/synthesis.md), its controller's model copy on its slope. Without it: the
    /// paper's design (the lean-back gait's state half-way to its knee strike, the paper's box).
    #[arg(long)]
    pub gait: Option<String>,
    /// Also write every SDP solved in SDPA sparse format: FILE's stem + `.<phase>.<step>.dat-s`.
    #[arg(long, value_name = "FILE")]
    pub export_sdpa: Option<PathBuf>,
    /// SDP solver: clarabel (in process) or csdp (the external `csdp` binary, package
    /// coinor-csdp, fed an SDPA file).
    #[arg(long, value_enum, default_value = "clarabel")]
    pub solver: SolverArg,
    /// Clarabel's direct_solve_method: auto, qdldl or faer.
    #[arg(long, default_value = "auto")]
    pub solve_method: String,
    /// Disable Clarabel's chordal decomposition.
    #[arg(long)]
    pub no_chordal: bool,
    /// Clarabel's max_threads (0: its own choice, the machine's cores).
    #[arg(long, default_value_t = 0)]
    pub threads: u32,
    /// Clarabel's iterative_refinement_max_iter (0: no refinement of the KKT solves).
    #[arg(long, default_value_t = 10)]
    pub refine_max_iter: u32,
    /// Disable Clarabel's static regularisation.
    #[arg(long)]
    pub no_static_reg: bool,
    /// Clarabel's gap and feasibility tolerances.
    #[arg(long, default_value_t = 1e-8)]
    pub tol: f64,
    /// Print Clarabel's iteration log.
    #[arg(long)]
    pub verbose: bool,
    /// Benchmark: synthesise with both formulations (structured and naive), print the solve
    /// times and the gamma agreement; no gains file is written.
    #[arg(long)]
    pub compare: bool,
    /// Print the result as one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// No progress spinner (it is off anyway when stdout is not a terminal, and with --verbose).
    #[arg(long)]
    pub quiet: bool,
}

/// `Q = q I`'s `q`: `--q-weight`, or its default for the design asked for.
fn q_weight(a: &SynthArgs) -> f64 {
    a.q_weight.unwrap_or(if a.gait.is_some() { analysis::synthesis::GAIT_Q_WEIGHT } else { 1.0 })
}

fn config(a: &SynthArgs, phase: Phase, q: [f64; 6], qd: [f64; 6]) -> BipedSynthConfig {
    let mut c = BipedSynthConfig::paper(phase, q, qd);
    c.grid = [a.grid; 3];
    c.verify_grid = [a.verify_grid; 3];
    c.gamma = a.gamma;
    c.q_weight *= q_weight(a);
    c.r_weight *= a.r_weight;
    c.design_margin = a.design_margin.unwrap_or(if a.gait.is_some() && a.q_weight.is_none() {
        analysis::synthesis::GAIT_DESIGN_MARGIN
    } else {
        1e-2 / q_weight(a).max(1.0)
    });
    c.formulation = if a.naive { Formulation::Naive } else { Formulation::Structured };
    c.solve.tol = a.tol;
    c.solve.backend = match a.solver {
        SolverArg::Clarabel => Backend::Clarabel,
        SolverArg::Csdp => Backend::Csdp,
    };
    c.solve.verbose = a.verbose;
    c.solve.direct_solve_method = a.solve_method.clone();
    c.solve.chordal_decomposition = !a.no_chordal;
    c.solve.static_regularization = !a.no_static_reg;
    c.solve.max_threads = a.threads;
    c.solve.refine_max_iter = a.refine_max_iter;
    c
}

/// `biped synth --compare`.
fn compare(
    a: &SynthArgs,
    model: &Model,
    phases: &[Phase],
    q: [f64; 6],
    qd: [f64; 6],
    spinner: &Spinner,
) -> Result<(), String> {
    let mut out = serde_json::Map::new();
    for &p in phases {
        let mut per = serde_json::Map::new();
        let mut gammas = Vec::new();
        for (name, f) in [("structured", Formulation::Structured), ("naive", Formulation::Naive)] {
            spinner.say(&format!("H-infinity synthesis: the {} design, {name} formulation", phase_name(p)));
            let mut c = config(a, p, q, qd);
            c.formulation = f;
            let r = synthesize_phase(model, &c, None)?;
            if !a.json {
                println!(
                    "{} {name}: gamma_min {:.7}, t {:.6}, margin {:.2e}; gamma_min step {} LMIs {:?} {:.2} s ({} it, {}), design step {:.2} s ({} it, {}, {} attempt(s))",
                    r.design.phase,
                    r.design.gamma_min,
                    r.x_lower_bound,
                    r.design.verified_worst_eigenvalue,
                    r.min_gamma.lmis,
                    r.min_gamma.cone_sizes,
                    r.min_gamma.solve_seconds,
                    r.min_gamma.iterations,
                    r.min_gamma.status,
                    r.fixed_gamma.solve_seconds,
                    r.fixed_gamma.iterations,
                    r.fixed_gamma.status,
                    r.design_attempts
                );
            }
            gammas.push(r.design.gamma_min);
            per.insert(name.into(), phase_json(&r));
        }
        let diff = (gammas[0] - gammas[1]).abs();
        if !a.json {
            println!("{}: |gamma_min structured - naive| = {diff:.2e}", phase_name(p));
        }
        per.insert("gamma_min_difference".into(), diff.into());
        out.insert(phase_name(p).into(), Value::Object(per));
    }
    if a.json {
        println!("{}", Value::Object(out));
    }
    Ok(())
}

/// `biped synth`.
pub fn run(a: &SynthArgs) -> Result<(), String> {
    if a.grid < 2 || a.verify_grid < 2 {
        return Err("--grid and --verify-grid must be >= 2".into());
    }
    if !(q_weight(a) > 0.0 && q_weight(a).is_finite() && a.r_weight > 0.0 && a.r_weight.is_finite()) {
        return Err("--q-weight and --r-weight must be finite and > 0".into());
    }
    let clock = Instant::now();
    let (q, qd, ref_phase, t_ref) = reference_state()?;
    // the design model and, per gait, its design points
    let gait = a.gait.as_deref().map(controller::gaits::builtin).transpose().map_err(|e| e.0)?;
    let (model, points) = match &gait {
        Some(g) => {
            let ctrl = g.controller_params().map_err(|e| e.0)?;
            let model = Model::new(&Params { phi: ctrl.phi, ..ctrl.model.clone() });
            (model, gait_design_points(g, GAIT_BOX_MARGIN, GAIT_RATE_FACTOR)?)
        }
        None => (Model::new(&Params::walking_preset()), Vec::new()),
    };
    // a sub-phase the gait does not have is designed at the other's point (as the paper's flat
    // design is made at its toe-rotation state)
    let point_for = |p: Phase| points.iter().find(|d| d.phase == p).or(points.first());
    let config_for = |p: Phase| match point_for(p) {
        Some(d) => {
            let mut c = config(a, p, d.q, d.qd);
            c.rho_box = d.rho_box;
            c.rho_rate = d.rho_rate;
            c
        }
        None => config(a, p, q, qd),
    };
    let phases: &[Phase] = match a.phase {
        PhaseArg::Flat => &[Phase::Flat],
        PhaseArg::Toe => &[Phase::Toe],
        PhaseArg::Both => &[Phase::Flat, Phase::Toe],
    };
    let spinner = Spinner::start("H-infinity synthesis", a.quiet || a.verbose);
    if a.compare {
        if gait.is_some() {
            return Err("--compare benchmarks the paper's design: leave out --gait".into());
        }
        return compare(a, &model, phases, q, qd, &spinner);
    }
    let mut results = Vec::new();
    for &p in phases {
        spinner.say(&format!(
            "H-infinity synthesis: the {} design (gamma_min, then the design at fixed gamma)",
            phase_name(p)
        ));
        let r = synthesize_phase(&model, &config_for(p), a.export_sdpa.as_deref())?;
        if !a.json {
            let d = &r.design;
            println!(
                "{}: gamma_min {:.6}, design gamma {:.4} (X >= {:.3e} I), verified worst margin {:.3e} on {}^3 ({}), max |K| {:.3}",
                d.phase,
                d.gamma_min,
                d.gamma,
                r.x_lower_bound,
                d.verified_worst_eigenvalue,
                d.verification_grid[0],
                r.verification.worst,
                gain_size(&r).unwrap_or(f64::NAN)
            );
            for (name, s) in [("gamma_min", &r.min_gamma), ("design", &r.fixed_gamma)] {
                println!(
                    "  {name}: {} LMIs {:?} (size, count), {} variables, build {:.2} s, solve {:.2} s ({} iterations, {})",
                    s.lmis, s.cone_sizes, s.n_vars, s.build_seconds, s.solve_seconds, s.iterations, s.status
                );
            }
        }
        results.push(r);
    }
    let mut written = None;
    let out = match (&a.out, &gait) {
        (Some(o), _) => o.clone(),
        (None, Some(g)) => format!("out/gains/{}.json", g.name),
        (None, None) => "out/hinf_gains.json".into(),
    };
    if out != "none" && results.len() == 2 {
        let reference = match &gait {
            Some(g) => format!(
                "gait {}: {}",
                g.name,
                points
                    .iter()
                    .map(|d| format!(
                        "{} at t = {:.6} s, box {:?}, rates {:?}",
                        phase_name(d.phase),
                        d.t,
                        d.rho_box,
                        d.rho_rate
                    ))
                    .collect::<Vec<_>>()
                    .join("; ")
            ),
            None => format!("gait at t = {t_ref:.6} s, plant phase {ref_phase}"),
        };
        let generator = format!(
            "biped synth{} --grid {} --verify-grid {} --q-weight {} --r-weight {} --design-margin {}{}{} (biped {}, synth crate, {:?}, {} formulation; reference: {reference})",
            gait.as_ref().map(|g| format!(" --gait {}", g.name)).unwrap_or_default(),
            a.grid,
            a.verify_grid,
            q_weight(a),
            a.r_weight,
            config(a, Phase::Flat, q, qd).design_margin,
            a.gamma.map(|g| format!(" --gamma {g}")).unwrap_or_default(),
            if a.naive { " --naive" } else { "" },
            env!("CARGO_PKG_VERSION"),
            a.solver,
            if a.naive { "naive" } else { "structured" },
        );
        let text = gains_file(&results[0], &results[1], generator, gait.as_ref())?;
        if let Some(dir) = std::path::Path::new(&out).parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        std::fs::write(&out, &text).map_err(|e| format!("{out}: {e}"))?;
        written = Some(out.clone());
    }
    let fold = |f: &dyn Fn(&PhaseResult) -> f64, max: bool| {
        results.iter().map(f).fold(if max { f64::NEG_INFINITY } else { f64::INFINITY }, |x, y| {
            if max {
                x.max(y)
            } else {
                x.min(y)
            }
        })
    };
    let solve_seconds: f64 = results.iter().map(|r| r.min_gamma.solve_seconds + r.fixed_gamma.solve_seconds).sum();
    if a.json {
        let v = json!({
            "gamma": fold(&|r| r.design.gamma, true),
            "gamma_min": fold(&|r| r.design.gamma_min, true),
            "paper_gamma": PAPER_GAMMA,
            "verified_worst_eigenvalue": fold(&|r| r.design.verified_worst_eigenvalue, false),
            "solve_seconds": solve_seconds,
            "grid_points": a.grid.pow(3),
            "lmis": results.iter().map(|r| r.min_gamma.lmis + r.fixed_gamma.lmis).sum::<usize>(),
            "formulation": if a.naive { "naive" } else { "structured" },
            "solver": format!("{:?}", a.solver),
            "reference": {"t": t_ref, "plant_phase": ref_phase, "q": q, "qd": qd},
            "phases": results.iter().map(|r| (r.design.phase.clone(), phase_json(r))).collect::<serde_json::Map<_, _>>(),
            "out": written,
            "wall_seconds": clock.elapsed().as_secs_f64(),
        });
        println!("{v}");
    } else {
        if points.is_empty() {
            println!("reference state: gait at t = {t_ref:.6} s (plant phase {ref_phase}), q = {q:?}, qd = {qd:?}");
        }
        for d in &points {
            println!(
                "{} design point: the cycle at t = {:.6} s ({} samples in the sub-phase), q = {:?}, qd = {:?}, box {:?}, rates {:?}",
                phase_name(d.phase), d.t, d.samples, d.q, d.qd, d.rho_box, d.rho_rate
            );
        }
        println!(
            "total solve {solve_seconds:.2} s, wall {:.2} s; paper's gamma {PAPER_GAMMA}",
            clock.elapsed().as_secs_f64()
        );
        match written {
            Some(p) => println!("wrote {p}"),
            None => println!("gains file not written (needs --phase both and --out not none)"),
        }
    }
    Ok(())
}
