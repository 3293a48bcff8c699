//! The nonlinear H-infinity synthesis run (crate `synth`, module `synth::biped`) of both
//! sub-phase designs: the reference state of `A(rho)`, the results as JSON, and the gains file
//! (`controller/resources/hinf_gains.json`, read by `controller::hinf::HinfSchedule`).
//!
//! The reference state of `A(rho)` is the walking gait's state half-way to the knee strike: the
//! gait is simulated in process (continuous loop, `controller::WalkingController` with its
//! defaults, plant `Params::walking_preset()`) from [`WALKING_GAIT_X0`]. Both designs use it
//! (the flat-foot `A(rho)` ignores `q1`).

use controller::hinf::{HinfGain, HinfGains, HinfSchedule, GAINS_VERSION};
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

/// The gains file of the two sub-phase designs (flat foot, toe rotation), as JSON text, checked
/// to parse back as a [`HinfSchedule`].
pub fn gains_file(flat: &PhaseResult, toe: &PhaseResult, generator: String) -> Result<String, String> {
    let gains = HinfGains { version: GAINS_VERSION, generator, flat: flat.design.clone(), toe: toe.design.clone() };
    let text = serde_json::to_string_pretty(&gains).map_err(|e| e.to_string())? + "\n";
    HinfSchedule::from_json(&text).map_err(|e| format!("the synthesised gains do not parse back: {e}"))?;
    Ok(text)
}
