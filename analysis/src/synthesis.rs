//! The nonlinear H-infinity synthesis run (crate `synth`, module `synth::biped`) of both
//! sub-phase designs: the reference state of `A(rho)`, the results as JSON, and the gains file
//! (`controller/resources/hinf_gains.json`, the paper's design, and
//! `controller/resources/gains/<gait>.json`, read by `controller::hinf::HinfSchedule`).
//!
//! **Per gait** ([`gait_design_points`]): one reference state per sub-phase the gait has before
//! its knee strike (the stance foot flat, on its toe), each the cycle's state half-way through
//! that sub-phase, with the scheduling box the gait's own excursion of `(q2, q3, q4)` about it
//! over the sub-phase widened by a margin, and the rate bounds the sub-phase's largest rates
//! scaled by a factor (`docs/synthesis.md`).
//!
//! The reference state of `A(rho)` is the walking gait's state half-way to the knee strike: the
//! gait is simulated in process (continuous loop, `controller::WalkingController` with its
//! defaults, plant `Params::walking_preset()`) from [`WALKING_GAIT_X0`]. Both designs use it
//! (the flat-foot `A(rho)` ignores `q1`).

use controller::gaits::Gait;
use controller::hinf::{design_params, HinfGain, HinfGains, HinfSchedule, GAINS_VERSION};
use controller::lpv::Phase;
use controller::ControllerParams;
use plant::{AdvanceToEvent, Biped, Params, WALKING_GAIT_X0};
use serde_json::{json, Value};
use synth::biped::{PhaseResult, StepStats};

use crate::error::StepError;
use crate::inprocess::{simulate_inprocess, Law, WALK_TOL};

/// The gait's state `(q, qd)` half-way to the knee strike, the plant phase there, and the
/// time.
pub fn reference_state() -> Result<([f64; 6], [f64; 6], i32, f64), String> {
    let plant = Params::walking_preset();
    let ctrl = ControllerParams::default();
    let walk = simulate_inprocess(&plant, &ctrl, &WALKING_GAIT_X0, 1, WALK_TOL)?;
    let t_knee = walk
        .records
        .first()
        .and_then(|r| r.t_knee_strike)
        .ok_or_else(|| format!("the default gait did not reach a knee strike ({:?})", walk.failure))?;
    let t_mid = 0.5 * t_knee;
    let (mut q, mut qd) = ([0.0; 6], [0.0; 6]);
    q.copy_from_slice(&WALKING_GAIT_X0[..6]);
    qd.copy_from_slice(&WALKING_GAIT_X0[6..]);
    let law = Law::new(ctrl);
    let mut b = Biped::new(plant, q, qd, WALK_TOL).map_err(|e| format!("{}: {}", e.name, e.message))?;
    b.drain_events();
    while b.state.t < t_mid {
        let phase = b.phase();
        let mut input = |_t: f64, q: &[f64; 6], qd: &[f64; 6]| (law.torques(q, qd, phase), [0.0; 6]);
        match b.advance_to_event(t_mid, &mut input) {
            Ok(AdvanceToEvent::Event(plant::EventKind::GroundCollision | plant::EventKind::LegSwap)) => {
                return Err("ground collision before half the knee-strike time".into())
            }
            Ok(AdvanceToEvent::Event(_) | AdvanceToEvent::Reached) => {}
            Ok(AdvanceToEvent::Stuck { t, reason }) => return Err(StepError::Stuck { t, reason }.to_string()),
            Err(f) => return Err(format!("{} at t = {:.6} s", f.describe(), b.state.t)),
        }
    }
    Ok((b.state.q, b.state.qd, b.phase(), b.state.t))
}

/// One SDP step's statistics as JSON.
pub fn stats_json(s: &StepStats) -> Value {
    json!({
        "lmis": s.lmis,
        "cone_sizes": s.cone_sizes.iter().map(|(n, k)| json!({"size": n, "count": k})).collect::<Vec<_>>(),
        "variables": s.n_vars,
        "build_seconds": s.build_seconds,
        "solve_seconds": s.solve_seconds,
        "clarabel_seconds": s.clarabel_seconds,
        "iterations": s.iterations,
        "status": s.status,
    })
}

/// Largest |K| entry of the gain at rho = 0 and the worst over the box probe points.
pub fn gain_size(r: &PhaseResult) -> Option<f64> {
    let g = HinfGain::new(r.design.clone()).ok()?;
    let b = r.design.rho_box;
    let mut worst: f64 = 0.0;
    for c in 0..27 {
        let pick = |i: usize, k: usize| [b[i][0], 0.5 * (b[i][0] + b[i][1]), b[i][1]][k];
        let rho = [pick(0, c % 3), pick(1, (c / 3) % 3), pick(2, c / 9)];
        worst = worst.max(g.gain(&rho)?.k.amax());
    }
    Some(worst)
}

/// One sub-phase design's result as JSON (the `phases` entries of `biped synth --json`).
pub fn phase_json(r: &PhaseResult) -> Value {
    let d = &r.design;
    json!({
        "phase": d.phase,
        "gamma_min": d.gamma_min,
        "gamma": d.gamma,
        "x_lower_bound": r.x_lower_bound,
        "max_abs_gain": gain_size(r),
        "verified_worst_eigenvalue": d.verified_worst_eigenvalue,
        "verification": {"worst": r.verification.worst, "checked": r.verification.n_checked, "grid_points": r.verification.n_points, "grid": d.verification_grid},
        "grid_points": d.grid.iter().product::<usize>(),
        "lmis": r.min_gamma.lmis + r.fixed_gamma.lmis,
        "solve_seconds": r.min_gamma.solve_seconds + r.fixed_gamma.solve_seconds,
        "design_margin": r.design_margin,
        "design_attempts": r.design_attempts,
        "steps": {"gamma_min": stats_json(&r.min_gamma), "design": stats_json(&r.fixed_gamma)},
        "reference_q": d.reference_q,
        "reference_qd": d.reference_qd,
        "sdpa_files": r.sdpa_files,
    })
}

/// Where a per-gait design is made: one sub-phase's reference state (plant order), its time on
/// the cycle, and the scheduling box and rate bounds about it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaitDesignPoint {
    pub phase: Phase,
    pub q: [f64; 6],
    pub qd: [f64; 6],
    /// Time of the reference state since the step's start, s.
    pub t: f64,
    /// `rho = (q2~, q3~, q4~)` box, rad.
    pub rho_box: [[f64; 2]; 3],
    /// `|rho'|` bounds, rad/s.
    pub rho_rate: [f64; 3],
    /// Cycle samples in the sub-phase.
    pub samples: usize,
}

/// `Q = q I`'s `q` of a per-gait design (`biped synth --gait`): the weight the search against the
/// Monte Carlo sweep chose (docs/synthesis.md, "Weights per gait").
pub const GAIT_Q_WEIGHT: f64 = 1e3;

/// The initial design margin of a per-gait design (`biped synth --gait`; the paper's is
/// `0.01 / q`): with `q = 10^3`, `10^-5` leaves the toe design violated between the grid points
/// after four doublings (worst -5.3e-4 on the 9^3 grid), `10^-3` makes the flat design infeasible;
/// `3 10^-4` verifies both at the first attempt.
pub const GAIT_DESIGN_MARGIN: f64 = 3e-4;

/// The box margin of a per-gait design, rad: the paper's basin size `C` (the tracking errors an
/// H-infinity phase starts from).
pub const GAIT_BOX_MARGIN: f64 = 0.15;
/// The rate bounds of a per-gait design: this times the sub-phase's largest rates.
pub const GAIT_RATE_FACTOR: f64 = 1.5;

/// The design points of `gait` (see the module docs): for each sub-phase of its cycle before the
/// knee strike with at least 3 samples, in the order flat, toe. `margin` widens the box (rad),
/// `rate_factor` scales the rates.
pub fn gait_design_points(gait: &Gait, margin: f64, rate_factor: f64) -> Result<Vec<GaitDesignPoint>, String> {
    let cycle =
        crate::gait::cycle_samples_at(gait, gait.slope, &gait.fixed_point, crate::experiment::CYCLE_SAMPLE_INTERVAL)?;
    let mut out = Vec::new();
    for phase in [Phase::Flat, Phase::Toe] {
        let in_phase: Vec<_> = cycle
            .samples
            .iter()
            .filter(|s| s.t < cycle.knee_strike.t && Phase::from_plant(s.phase) == Some(phase))
            .collect();
        if in_phase.len() < 3 {
            continue;
        }
        let (t0, t1) = (in_phase[0].t, in_phase[in_phase.len() - 1].t);
        let mid = *in_phase
            .iter()
            .min_by(|a, b| (a.t - 0.5 * (t0 + t1)).abs().total_cmp(&(b.t - 0.5 * (t0 + t1)).abs()))
            .expect("non-empty");
        let mut rho_box = [[0.0; 2]; 3];
        let mut rho_rate = [0.0; 3];
        for k in 0..3 {
            let j = k + 1;
            let (lo, hi) = in_phase.iter().fold((0.0f64, 0.0f64), |(lo, hi), s| {
                let e = s.q[j] - mid.q[j];
                (lo.min(e), hi.max(e))
            });
            rho_box[k] = [lo - margin, hi + margin];
            rho_rate[k] = rate_factor * in_phase.iter().fold(0.0f64, |m, s| m.max(s.qd[j].abs()));
        }
        let (q, qd) = controller::lpv::phase_state(phase, &mid.q, &mid.qd);
        out.push(GaitDesignPoint { phase, q, qd, t: mid.t, rho_box, rho_rate, samples: in_phase.len() });
    }
    if out.is_empty() {
        return Err(format!("the gait {}'s cycle has no sub-phase before its knee strike", gait.name));
    }
    Ok(out)
}

/// The gains file of the two sub-phase designs (flat foot, toe rotation), as JSON text, checked
/// to parse back as a [`HinfSchedule`]. With `gait`, the file names it and records the
/// parameters the design depends on ([`design_params`]).
pub fn gains_file(
    flat: &PhaseResult,
    toe: &PhaseResult,
    generator: String,
    gait: Option<&Gait>,
) -> Result<String, String> {
    let made_with = match gait {
        Some(g) => design_params(&g.controller_params().map_err(|e| e.0)?),
        None => Vec::new(),
    };
    let gains = HinfGains {
        version: GAINS_VERSION,
        generator,
        flat: flat.design.clone(),
        toe: toe.design.clone(),
        gait: gait.map(|g| g.name.clone()),
        made_with,
    };
    let text = serde_json::to_string_pretty(&gains).map_err(|e| e.to_string())? + "\n";
    HinfSchedule::from_json(&text).map_err(|e| format!("the synthesised gains do not parse back: {e}"))?;
    Ok(text)
}
