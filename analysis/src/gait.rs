//! The walking gait at 3 degrees (in-process limit cycle), the continuation towards the paper's
//! setting, the slope study and the zero-order-hold convergence study. The numbers are reported in
//! `docs/results.md`; the ignored tests of `master/tests/gait.rs` regenerate them.

use crate::inprocess::{simulate_inprocess, ControllerParams, InProcessMap, Law, WalkSummary, ZohMap};
use crate::poincare::{find_limit_cycle, Crossing, LimitCycle, NewtonOptions, ReturnMap, Section};
use plant::kinematics::BodyPoint;
use plant::{AdvanceToEvent, Biped, EventKind, Params, WALKING_GAIT_X0};
use serde::Serialize;

/// The notes' fixed point of the reference gait (`K0 = -35`, `KM = 50`, torso 1.75 rad).
pub const NOTES_FIXED_POINT: [f64; 12] =
    [3.138164, -1.436360, 0.106832, -3.669784, 0.0, 1.376437, 0.0, -0.955289, 0.998408, 0.127856, 0.0, -0.707675];

/// The paper's printed limit-cycle state at 3 degrees (section 4).
pub const PAPER_FIXED_POINT: [f64; 12] =
    [std::f64::consts::PI, -1.30, -0.55, -3.89, 0.0, 1.52, 0.0, -1.22, 2.09, 0.34, 0.34, -1.33];

/// Integrator tolerance of the limit-cycle searches (the map's numerical noise must stay well
/// below the Newton tolerance and the finite-difference step).
pub const MAP_TOL: f64 = 1e-11;

/// Newton options used for the gait searches.
pub fn gait_newton() -> NewtonOptions {
    NewtonOptions { fd_step: 3e-6, tol: 1e-10, ..Default::default() }
}

/// The in-process limit cycle at 3 degrees from `x0`.
pub fn find_gait(
    plant: &Params,
    ctrl: &ControllerParams,
    x0: [f64; 12],
    opts: &NewtonOptions,
) -> Result<LimitCycle, String> {
    let mut map = InProcessMap::new(plant.clone(), ctrl.clone(), MAP_TOL);
    find_limit_cycle(&mut map, x0, opts)
}

/// The in-process limit cycle at 3 degrees from the notes' fixed point.
pub fn find_gait_3deg() -> Result<LimitCycle, String> {
    find_gait(&Params::walking_preset(), &ControllerParams::default(), NOTES_FIXED_POINT, &gait_newton())
}

// ---- diagnostics of one step -----------------------------------------------------------------

/// Geometry of one step of the closed loop (sampled every `SAMPLE_DT`, plus the events).
#[derive(Clone, Debug, Serialize)]
pub struct StepGeometry {
    pub period: f64,
    pub t_foot_rotation: Option<f64>,
    pub t_knee_strike: Option<f64>,
    /// Lowest swing-foot point (heel or toe) above the ground at the knee strike, m.
    pub clearance_at_knee_strike: f64,
    /// Smallest height of the lowest swing-foot point between its first maximum after lift-off
    /// and the knee strike (mid-swing clearance), m.
    pub min_swing_clearance: f64,
    /// Smallest height of the lowest swing-foot point from 50 ms after the start to the knee strike, m.
    pub min_clearance_after_50ms: f64,
    /// Swing foot angle `theta6` at the collision, rad (0 = flat, < 0 toe first).
    pub theta6_at_collision: f64,
    /// Stance foot angle range `q1` over the step (pi = flat), rad.
    pub q1_min: f64,
    pub q1_max: f64,
    /// Failure message if the step did not end in a ground collision.
    pub failure: Option<String>,
}

/// Sampling interval of [`step_geometry`], s.
pub const SAMPLE_DT: f64 = 5e-4;

/// Runs one continuous in-process step from `x` and measures the swing clearance.
pub fn step_geometry(plant: &Params, ctrl: &ControllerParams, x: &[f64; 12], tol: f64) -> StepGeometry {
    let law = Law::new(ctrl.clone());
    let (mut q, mut qd) = ([0.0; 6], [0.0; 6]);
    q.copy_from_slice(&x[..6]);
    qd.copy_from_slice(&x[6..]);
    let mut g = StepGeometry {
        period: f64::NAN,
        t_foot_rotation: None,
        t_knee_strike: None,
        clearance_at_knee_strike: f64::NAN,
        min_swing_clearance: f64::INFINITY,
        min_clearance_after_50ms: f64::INFINITY,
        theta6_at_collision: f64::NAN,
        q1_min: x[0],
        q1_max: x[0],
        failure: None,
    };
    let mut b = match Biped::new(plant.clone(), q, qd, tol) {
        Ok(b) => b,
        Err(e) => {
            g.failure = Some(format!("{}: {}", e.name, e.message));
            return g;
        }
    };
    let low = |b: &Biped| b.point_position(BodyPoint::SwingHeel)[1].min(b.point_position(BodyPoint::SwingToe)[1]);
    let mut prev = low(&b);
    let mut rising = false;
    let mut past_max = false;
    let mut t_next = SAMPLE_DT;
    loop {
        let phase = b.phase();
        let mut input = |_t: f64, q: &[f64; 6], qd: &[f64; 6]| (law.torques(q, qd, phase), [0.0; 6]);
        match b.advance_to_event(t_next, &mut input) {
            Ok(AdvanceToEvent::Event(EventKind::GroundCollision | EventKind::LegSwap)) => {
                g.period = b.state.t;
                // after the relabelling the old swing foot is the stance foot: th6- = q1+ - pi
                g.theta6_at_collision = b.state.q[0] - std::f64::consts::PI;
                break;
            }
            Ok(AdvanceToEvent::Event(EventKind::FootRotation)) => {
                if g.t_foot_rotation.is_none() {
                    g.t_foot_rotation = Some(b.state.t)
                }
            }
            Ok(AdvanceToEvent::Event(EventKind::KneeStrike)) => {
                g.t_knee_strike = Some(b.state.t);
                g.clearance_at_knee_strike = low(&b);
                g.min_swing_clearance = g.min_swing_clearance.min(low(&b));
            }
            Ok(AdvanceToEvent::Event(_)) => {}
            Ok(AdvanceToEvent::Stuck { t, .. }) => {
                g.failure = Some(format!("integration stopped at {t}"));
                break;
            }
            Ok(AdvanceToEvent::Reached) => {
                t_next += SAMPLE_DT;
                if b.state.t > crate::inprocess::MAX_STEP_TIME {
                    g.failure = Some("no ground collision".into());
                    break;
                }
            }
            Err(f) => {
                g.failure = Some(format!("{} at t = {:.6} s", f.describe(), b.state.t));
                break;
            }
        }
        g.q1_min = g.q1_min.min(b.state.q[0]);
        g.q1_max = g.q1_max.max(b.state.q[0]);
        let h = low(&b);
        if g.t_knee_strike.is_none() {
            if h > prev + 1e-9 {
                rising = true;
            } else if rising && h < prev {
                past_max = true;
            }
            if past_max {
                g.min_swing_clearance = g.min_swing_clearance.min(h);
            }
            if b.state.t >= 0.05 {
                g.min_clearance_after_50ms = g.min_clearance_after_50ms.min(h);
            }
        }
        prev = h;
    }
    g
}

// ---- continuation ---------------------------------------------------------------------------

/// The three parameters moved by the continuation.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct GaitParams {
    pub k0: f64,
    pub km: f64,
    /// Torso set point, rad.
    pub torso: f64,
}

impl GaitParams {
    pub const NOTES: GaitParams = GaitParams { k0: -35.0, km: 50.0, torso: 1.75 };
    pub const PAPER: GaitParams = GaitParams { k0: -10.0, km: 30.0, torso: 80.0 * std::f64::consts::PI / 180.0 };

    pub fn lerp(a: &GaitParams, b: &GaitParams, s: f64) -> GaitParams {
        GaitParams {
            k0: a.k0 + s * (b.k0 - a.k0),
            km: a.km + s * (b.km - a.km),
            torso: a.torso + s * (b.torso - a.torso),
        }
    }

    pub fn plant(&self) -> Params {
        self.plant_on(&Params::default())
    }

    pub fn controller(&self) -> ControllerParams {
        self.controller_on(&ControllerParams::default())
    }

    /// `base` with this spring.
    pub fn plant_on(&self, base: &Params) -> Params {
        Params { k0: self.k0, km: self.km, ..base.clone() }
    }

    /// `base` with this torso set point (its model copy's spring follows the plant's).
    pub fn controller_on(&self, base: &ControllerParams) -> ControllerParams {
        let model = Params { k0: self.k0, km: self.km, ..base.model.clone() };
        ControllerParams { torso_setpoint: self.torso, model, ..base.clone() }
    }
}

/// One accepted continuation point.
#[derive(Clone, Debug, Serialize)]
pub struct ContinuationPoint {
    /// Path parameter (0 = start, 1 = target).
    pub s: f64,
    pub params: GaitParams,
    pub torso_deg: f64,
    pub fixed_point: [f64; 12],
    pub period: f64,
    pub step_length: f64,
    pub t_knee_strike: Option<f64>,
    pub max_abs_eigenvalue: f64,
    pub geometry: StepGeometry,
}

/// A continuation leg from `from` to `to` along the straight line in (K0, KM, torso).
#[derive(Clone, Debug, Serialize)]
pub struct Continuation {
    pub from: GaitParams,
    pub to: GaitParams,
    pub points: Vec<ContinuationPoint>,
    /// Why the leg stopped before the target (`None`: reached it).
    pub stopped: Option<String>,
    /// The parameter where max |eig| first crosses 1 (linear interpolation between points).
    pub stability_lost_at: Option<(f64, GaitParams)>,
}

impl Continuation {
    /// The last stable point (max |eig| < 1) with a positive swing clearance.
    pub fn last_stable(&self) -> Option<&ContinuationPoint> {
        self.points.iter().rev().find(|p| {
            p.max_abs_eigenvalue < 1.0 && p.geometry.failure.is_none() && p.geometry.min_swing_clearance > 0.0
        })
    }
}

/// Natural-parameter continuation with a secant predictor and an adaptive step: from the fixed
/// point `x0` at `from` towards `to`. The step in `s` starts at `ds`, doubles (up to `ds`) after
/// success, and is halved after a Newton failure, down to `ds_min`.
pub fn continuation(from: GaitParams, to: GaitParams, x0: [f64; 12], ds: f64, ds_min: f64) -> Continuation {
    continuation_on(&Params::default(), &ControllerParams::default(), from, to, x0, ds, ds_min)
}

/// [`continuation`] of a gait with other parameters (a named gait's, e.g. with its swing-leg
/// loops): (K0, KM, torso) move on `plant` and `controller`, everything else stays.
pub fn continuation_on(
    plant: &Params,
    controller: &ControllerParams,
    from: GaitParams,
    to: GaitParams,
    x0: [f64; 12],
    ds: f64,
    ds_min: f64,
) -> Continuation {
    let opts = NewtonOptions { accuracy_check: false, max_iter: 15, ..gait_newton() };
    let mut out = Continuation { from, to, points: Vec::new(), stopped: None, stability_lost_at: None };
    let sec = Section::from_params(plant);
    let push = |out: &mut Continuation, s: f64, lc: &LimitCycle| {
        let gp = GaitParams::lerp(&from, &to, s);
        let geometry = step_geometry(&gp.plant_on(plant), &gp.controller_on(controller), &lc.fixed_point, MAP_TOL);
        if let Some(last) = out.points.last() {
            if out.stability_lost_at.is_none() && last.max_abs_eigenvalue < 1.0 && lc.max_abs_eigenvalue >= 1.0 {
                let f = (1.0 - last.max_abs_eigenvalue) / (lc.max_abs_eigenvalue - last.max_abs_eigenvalue);
                let sc = last.s + f * (s - last.s);
                out.stability_lost_at = Some((sc, GaitParams::lerp(&from, &to, sc)));
            }
        }
        out.points.push(ContinuationPoint {
            s,
            params: gp,
            torso_deg: gp.torso.to_degrees(),
            fixed_point: lc.fixed_point,
            period: lc.period,
            step_length: lc.step_length,
            t_knee_strike: lc.t_knee_strike,
            max_abs_eigenvalue: lc.max_abs_eigenvalue,
            geometry,
        });
    };
    let gp0 = from;
    let lc0 = match find_gait(&gp0.plant_on(plant), &gp0.controller_on(controller), x0, &opts) {
        Ok(l) => l,
        Err(e) => {
            out.stopped = Some(format!("no fixed point at the start: {e}"));
            return out;
        }
    };
    push(&mut out, 0.0, &lc0);
    let mut h = ds;
    let mut s = 0.0;
    while s < 1.0 {
        let st = (s + h).min(1.0);
        // secant predictor on the reduced coordinates
        let n = out.points.len();
        let xa = sec.reduce(&out.points[n - 1].fixed_point);
        let mut xp = xa;
        if n >= 2 {
            let xb = sec.reduce(&out.points[n - 2].fixed_point);
            let r = (st - out.points[n - 1].s) / (out.points[n - 1].s - out.points[n - 2].s);
            for k in 0..xp.len() {
                xp[k] += r * (xa[k] - xb[k]);
            }
        }
        let gp = GaitParams::lerp(&from, &to, st);
        let guess = match sec.rebuild(&xp) {
            Ok(x) => x,
            Err(_) => out.points[n - 1].fixed_point,
        };
        match find_gait(&gp.plant_on(plant), &gp.controller_on(controller), guess, &opts) {
            Ok(lc) => {
                push(&mut out, st, &lc);
                s = st;
                h = (2.0 * h).min(ds);
            }
            Err(e) => {
                h *= 0.5;
                if h < ds_min {
                    out.stopped = Some(format!("at s = {st:.4} ({gp:?}, torso {:.3} deg): {e}", gp.torso.to_degrees()));
                    break;
                }
            }
        }
    }
    out
}

// ---- slope study ----------------------------------------------------------------------------

/// One slope of the slope study.
#[derive(Clone, Debug, Serialize)]
pub struct SlopeResult {
    pub phi_deg: f64,
    pub compensation: bool,
    pub steps: usize,
    pub failure: Option<String>,
    /// Period and step length of the last step walked.
    pub last_period: Option<f64>,
    pub last_step_length: Option<f64>,
    /// Max change of the section state over the last step (convergence to a gait).
    pub last_step_change: Option<f64>,
}

/// Walks `n_steps` in-process on slope `phi_deg` from [`WALKING_GAIT_X0`] (the same slope-frame state),
/// with the compensation (controller `phi` = plant slope, `phi0` = 3 deg) or without
/// (`phi = phi0 = 3 deg`: zero compensation).
pub fn slope_walk(phi_deg: f64, compensation: bool, n_steps: usize) -> SlopeResult {
    slope_walk_of(
        &Params::walking_preset(),
        &ControllerParams::default(),
        &WALKING_GAIT_X0,
        phi_deg,
        compensation,
        n_steps,
    )
}

/// [`slope_walk`] for any gait: the plant `plant` on slope `phi_deg`, the controller `ctrl` with its
/// `phi` set to the plant's slope (`compensation`) or left at its design slope `phi0` (none), from
/// the slope-frame state `x0` (the gait's fixed point at its design slope).
pub fn slope_walk_of(
    plant: &Params,
    ctrl: &ControllerParams,
    x0: &[f64; 12],
    phi_deg: f64,
    compensation: bool,
    n_steps: usize,
) -> SlopeResult {
    let phi = phi_deg.to_radians();
    let plant = Params { phi, ..plant.clone() };
    let ctrl = ControllerParams { phi: if compensation { phi } else { ctrl.phi0 }, ..ctrl.clone() };
    let w: Result<WalkSummary, String> = simulate_inprocess(&plant, &ctrl, x0, n_steps, crate::inprocess::WALK_TOL);
    match w {
        Ok(w) => {
            let n = w.records.len();
            let change = if n >= 2 {
                Some((0..12).map(|i| (w.records[n - 1].x[i] - w.records[n - 2].x[i]).abs()).fold(0.0, f64::max))
            } else {
                None
            };
            SlopeResult {
                phi_deg,
                compensation,
                steps: w.steps,
                failure: w.failure,
                last_period: w.records.last().map(|r| r.period),
                last_step_length: w.records.last().map(|r| r.step_length),
                last_step_change: change,
            }
        }
        Err(e) => SlopeResult {
            phi_deg,
            compensation,
            steps: 0,
            failure: Some(e),
            last_period: None,
            last_step_length: None,
            last_step_change: None,
        },
    }
}

// ---- zero-order hold convergence ------------------------------------------------------------

/// One communication step of the ZOH study: one step from [`WALKING_GAIT_X0`] and the ZOH fixed point.
#[derive(Clone, Debug, Serialize)]
pub struct ZohResult {
    pub dt: f64,
    /// One step from `WALKING_GAIT_X0`: the ZOH loop's crossing.
    pub period: f64,
    pub t_knee_strike: Option<f64>,
    pub t_foot_rotation: Option<f64>,
    pub step_length: f64,
    /// Differences to the continuous loop's crossing from the same state.
    pub d_period: f64,
    pub d_knee_strike: f64,
    pub d_state: f64,
    /// The ZOH map's own fixed point (Newton), if found: distance to `WALKING_GAIT_X0` and max |eig|.
    pub fixed_point_distance: Option<f64>,
    pub max_abs_eigenvalue: Option<f64>,
    pub fixed_point_error: Option<String>,
}

/// The in-process ZOH loop against the continuous loop, for each communication step in `dts`.
pub fn zoh_study(dts: &[f64]) -> Result<(Crossing, Vec<ZohResult>), String> {
    zoh_study_of(&Params::walking_preset(), &ControllerParams::default(), &WALKING_GAIT_X0, dts)
}

/// [`zoh_study`] for any loop: one step from `x0` (the continuous loop's fixed point) with the
/// continuous loop and with the hold of each `dt`, and each hold loop's fixed point from `x0`.
pub fn zoh_study_of(
    plant: &Params,
    ctrl: &ControllerParams,
    x0: &[f64; 12],
    dts: &[f64],
) -> Result<(Crossing, Vec<ZohResult>), String> {
    let mut cont = InProcessMap::new(plant.clone(), ctrl.clone(), MAP_TOL);
    let c = cont.map(x0)?;
    let mut out = Vec::new();
    for &dt in dts {
        let mut m = ZohMap { plant: plant.clone(), ctrl: ctrl.clone(), tol: MAP_TOL, dt };
        let z = m.map(x0)?;
        let d_state = (0..12).map(|i| (z.x[i] - c.x[i]).abs()).fold(0.0, f64::max);
        let (fpd, me, fe) = match find_limit_cycle(
            &mut m,
            *x0,
            &NewtonOptions { accuracy_check: false, fd_step: 1e-6, tol: 1e-9, ..Default::default() },
        ) {
            Ok(lc) => (
                Some((0..12).map(|i| (lc.fixed_point[i] - x0[i]).abs()).fold(0.0, f64::max)),
                Some(lc.max_abs_eigenvalue),
                None,
            ),
            Err(e) => (None, None, Some(e)),
        };
        out.push(ZohResult {
            dt,
            period: z.period,
            t_knee_strike: z.t_knee_strike,
            t_foot_rotation: z.t_foot_rotation,
            step_length: z.step_length,
            d_period: z.period - c.period,
            d_knee_strike: z.t_knee_strike.unwrap_or(f64::NAN) - c.t_knee_strike.unwrap_or(f64::NAN),
            d_state,
            fixed_point_distance: fpd,
            max_abs_eigenvalue: me,
            fixed_point_error: fe,
        });
    }
    Ok((c, out))
}

/// One step of the in-process cycle of `gait` at slope `phi` (rad; the plant's and the
/// controller's `phi`, the gait's `phi0`), found by Newton from `x0`, sampled every `dt` (the
/// hybrid controller's `limit_cycle.json`).
pub fn cycle_samples_at(
    gait: &controller::gaits::Gait,
    phi: f64,
    x0: &[f64; 12],
    dt: f64,
) -> Result<controller::cycle::LimitCycleSamples, String> {
    let plant = Params { phi, ..gait.plant_params().map_err(|e| e.0)? };
    let ctrl = ControllerParams { phi, ..gait.controller_params().map_err(|e| e.0)? };
    let lc = find_gait(&plant, &ctrl, *x0, &gait_newton()).map_err(|e| format!("the in-process cycle: {e}"))?;
    crate::hybrid_loop::cycle_samples(&plant, &ctrl, &lc.fixed_point, dt, MAP_TOL)
}
