//! The in-process closed loop: plant (`plant::Biped`) and control law in one process, without FMI.
//!
//! * **Continuous** ([`InProcessMap`], [`simulate_inprocess`]): the control law is evaluated
//!   inside the plant's integrator, at every right-hand-side evaluation, with the current `q`,
//!   `qd`. The phase input of the law is `Biped::phase()` of the current continuous segment: the
//!   plant is stepped with `advance_to_event`, and since the phase changes only at events, the
//!   phase captured before each call is the segment's phase.
//! * **Zero-order hold** ([`ZohMap`], [`simulate_zoh`]): the semantics of an FMU co-simulation with
//!   communication step `dt`: at each communication point `t_k` the law is evaluated once from
//!   `q(t_k)`, `qd(t_k)` and `phase(t_k)`, and the torque is held constant over `[t_k, t_k + dt]`,
//!   through any events inside the step (as the plant FMU's `doStep` does: it steps event by event
//!   with the same held input). The communication grid starts at the initial state (`t = 0`).

use crate::poincare::{Crossing, ReturnMap, Section};
use plant::dynamics::Model;
use plant::{Biped, EventKind, Params};

pub use controller_params::ControllerParams;

mod controller_params {
    use plant::Params;

    /// Parameters of the walking controller (mirror of `controller::params::ControllerParams`):
    /// PD of eq. 15 on the torso (through `tau3`) and the swing foot (through `tau6`), and the
    /// gravity compensation of eq. 16-18.
    #[derive(Clone, Debug, PartialEq)]
    pub struct ControllerParams {
        pub kp4: f64,
        pub kd4: f64,
        pub kp6: f64,
        pub kd6: f64,
        /// Desired absolute torso angle `q1+q2+q3`, rad.
        pub torso_setpoint: f64,
        /// Desired absolute swing-foot angle `q1+..+q6` (except q3), rad.
        pub theta6_setpoint: f64,
        /// Slope the robot walks on (rad) and the slope whose gait it reproduces (rad).
        pub phi: f64,
        pub phi0: f64,
        pub gravity_compensation: bool,
        /// The model used for the compensation (its `phi` is overridden by `phi` / `phi0`).
        pub model: Params,
    }

    impl Default for ControllerParams {
        fn default() -> Self {
            ControllerParams {
                kp4: 150.0,
                kd4: 100.0,
                kp6: 80.0,
                kd6: 10.0,
                torso_setpoint: 1.75,
                theta6_setpoint: 0.0,
                phi: 3.0_f64.to_radians(),
                phi0: 3.0_f64.to_radians(),
                gravity_compensation: true,
                model: Params::reference_gait(),
            }
        }
    }
}

/// The control law: the same math as `controller::WalkingController` (PD of eq. 15 plus the
/// gravity compensation `g(q; phi) - g(q; phi0)` on `q2..q6`, without `q5` in phase 3).
#[derive(Clone, Debug)]
pub struct Law {
    p: ControllerParams,
    m_phi: Option<(Model, Model)>,
}

impl Law {
    pub fn new(p: &ControllerParams) -> Self {
        let m_phi = if p.gravity_compensation && p.phi != p.phi0 {
            let a = Params { phi: p.phi, ..p.model.clone() };
            let b = Params { phi: p.phi0, ..p.model.clone() };
            Some((Model::new(&a), Model::new(&b)))
        } else {
            None
        };
        Law { p: p.clone(), m_phi }
    }

    /// Joint torques `[tau1..tau6]` (`tau1 = 0`: the toe is unactuated).
    #[inline]
    pub fn torques(&self, q: &[f64; 6], qd: &[f64; 6], phase: i32) -> [f64; 6] {
        let p = &self.p;
        let th3 = q[0] + q[1] + q[2];
        let th3d = qd[0] + qd[1] + qd[2];
        let th6 = q[0] + q[1] + q[3] + q[4] + q[5];
        let th6d = qd[0] + qd[1] + qd[3] + qd[4] + qd[5];
        let mut tau = [0.0; 6];
        tau[2] = p.kp4 * (p.torso_setpoint - th3) - p.kd4 * th3d;
        tau[5] = p.kp6 * (p.theta6_setpoint - th6) - p.kd6 * th6d;
        if let Some((ma, mb)) = &self.m_phi {
            let ga = ma.gravity_vector(q);
            let gb = mb.gravity_vector(q);
            // q2..q6; not q5 in phase 3 (knee locked: tau5 would only load the lock), never q1
            for i in 1..6 {
                if i == 4 && phase == 3 {
                    continue;
                }
                tau[i] += ga[i] - gb[i];
            }
        }
        tau
    }
}

/// Per-step record of a closed-loop run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct StepRecord {
    /// Absolute time of the ground collision ending the step, s.
    pub t_collision: f64,
    pub period: f64,
    pub step_length: f64,
    /// Foot-rotation and knee-strike times relative to the step's start, s.
    pub t_foot_rotation: Option<f64>,
    pub t_knee_strike: Option<f64>,
    /// State just after the collision.
    pub x: [f64; 12],
}

/// Summary of a multi-step closed-loop run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct WalkSummary {
    /// Ground collisions completed.
    pub steps: usize,
    /// The failure that stopped the walk (`None`: all requested steps done).
    pub failure: Option<String>,
    pub t_end: f64,
    /// Distance walked along the slope, m.
    pub distance: f64,
    pub records: Vec<StepRecord>,
}

fn x_of(b: &Biped) -> [f64; 12] {
    let mut x = [0.0; 12];
    x[..6].copy_from_slice(&b.state.q);
    x[6..].copy_from_slice(&b.state.qd);
    x
}

fn split(x: &[f64; 12]) -> ([f64; 6], [f64; 6]) {
    let mut q = [0.0; 6];
    let mut qd = [0.0; 6];
    q.copy_from_slice(&x[..6]);
    qd.copy_from_slice(&x[6..]);
    (q, qd)
}

/// Tracks the events of one step.
#[derive(Default)]
struct StepEvents {
    t0: f64,
    foot: Option<f64>,
    knee: Option<f64>,
}

impl StepEvents {
    fn note(&mut self, kind: EventKind, t: f64) {
        match kind {
            EventKind::FootRotation if self.foot.is_none() => self.foot = Some(t - self.t0),
            EventKind::KneeStrike if self.knee.is_none() => self.knee = Some(t - self.t0),
            _ => {}
        }
    }
}

/// Integrator tolerance for multi-step walks (`plant::hybrid::DEFAULT_TOL`).
pub const WALK_TOL: f64 = plant::hybrid::DEFAULT_TOL;

/// Step horizon: a step longer than this is reported as a failure (the robot stands still).
pub const MAX_STEP_TIME: f64 = 5.0;

/// Advances the continuous closed loop until the next ground collision.
fn step_continuous(b: &mut Biped, law: &Law) -> Result<StepRecord, String> {
    let mut ev = StepEvents { t0: b.state.t, ..Default::default() };
    let toe0 = b.state.toe_y;
    let t_max = b.state.t + MAX_STEP_TIME;
    loop {
        let phase = b.phase();
        let mut input = |_t: f64, q: &[f64; 6], qd: &[f64; 6]| (law.torques(q, qd, phase), [0.0; 6]);
        match b.advance_to_event(t_max, &mut input) {
            Ok(Some(EventKind::GroundCollision)) => {
                return Ok(StepRecord {
                    t_collision: b.state.t,
                    period: b.state.t - ev.t0,
                    step_length: b.state.toe_y - toe0,
                    t_foot_rotation: ev.foot,
                    t_knee_strike: ev.knee,
                    x: x_of(b),
                });
            }
            Ok(Some(k)) => ev.note(k, b.state.t),
            Ok(None) => {
                return Err(if b.state.t < t_max {
                    format!("integration stopped at t = {} s", b.state.t)
                } else {
                    format!("no ground collision within {MAX_STEP_TIME} s")
                })
            }
            Err(f) => return Err(format!("{} at t = {:.6} s (step time {:.6} s)", f.describe(), b.state.t, b.state.t - ev.t0)),
        }
    }
}

/// Advances the zero-order-hold loop (communication step `dt`, grid `t_k = k dt`) until a
/// communication step that contains a ground collision has been started; returns the collision's
/// record (the state right after it). `hold` carries the torque held over the current step.
fn step_zoh(b: &mut Biped, law: &Law, dt: f64, k: &mut u64, hold: &mut Option<(f64, [f64; 6])>) -> Result<StepRecord, String> {
    let mut ev = StepEvents { t0: b.state.t, ..Default::default() };
    let toe0 = b.state.toe_y;
    let t_max = b.state.t + MAX_STEP_TIME;
    loop {
        // communication point
        let (t_end, tau) = match hold {
            Some((t_end, tau)) if b.state.t < *t_end => (*t_end, *tau),
            _ => {
                let tau = law.torques(&b.state.q, &b.state.qd, b.phase());
                *k += 1;
                let t_end = *k as f64 * dt;
                *hold = Some((t_end, tau));
                (t_end, tau)
            }
        };
        if b.state.t > t_max {
            return Err(format!("no ground collision within {MAX_STEP_TIME} s"));
        }
        let mut input = |_t: f64, _q: &[f64; 6], _qd: &[f64; 6]| (tau, [0.0; 6]);
        match b.advance_to_event(t_end, &mut input) {
            Ok(Some(EventKind::GroundCollision)) => {
                return Ok(StepRecord {
                    t_collision: b.state.t,
                    period: b.state.t - ev.t0,
                    step_length: b.state.toe_y - toe0,
                    t_foot_rotation: ev.foot,
                    t_knee_strike: ev.knee,
                    x: x_of(b),
                });
            }
            Ok(Some(kind)) => ev.note(kind, b.state.t),
            Ok(None) => {
                if b.state.t < t_end {
                    return Err(format!("integration stopped at t = {} s", b.state.t));
                }
            }
            Err(f) => return Err(format!("{} at t = {:.6} s (step time {:.6} s)", f.describe(), b.state.t, b.state.t - ev.t0)),
        }
    }
}

fn new_biped(plant: &Params, x: &[f64; 12], tol: f64) -> Result<Biped, String> {
    let (q, qd) = split(x);
    let mut b = Biped::new(plant.clone(), q, qd, tol).map_err(|e| format!("initial state rejected: {}: {}", e.name, e.message))?;
    b.drain_events();
    Ok(b)
}

/// The continuous in-process return map.
#[derive(Clone, Debug)]
pub struct InProcessMap {
    pub plant: Params,
    pub ctrl: ControllerParams,
    /// Integrator tolerance.
    pub tol: f64,
}

impl InProcessMap {
    pub fn new(plant: Params, ctrl: ControllerParams, tol: f64) -> Self {
        InProcessMap { plant, ctrl, tol }
    }
}

fn crossing(r: StepRecord) -> Crossing {
    Crossing { x: r.x, period: r.period, step_length: r.step_length, t_foot_rotation: r.t_foot_rotation, t_knee_strike: r.t_knee_strike }
}

impl ReturnMap for InProcessMap {
    fn map(&mut self, x: &[f64; 12]) -> Result<Crossing, String> {
        let law = Law::new(&self.ctrl);
        let mut b = new_biped(&self.plant, x, self.tol)?;
        step_continuous(&mut b, &law).map(crossing)
    }
    fn section(&self) -> Section {
        Section::from_params(&self.plant)
    }
}

/// The zero-order-hold return map (communication step `dt`; the grid restarts at the section point).
#[derive(Clone, Debug)]
pub struct ZohMap {
    pub plant: Params,
    pub ctrl: ControllerParams,
    pub tol: f64,
    /// Communication step, s.
    pub dt: f64,
}

impl ReturnMap for ZohMap {
    fn map(&mut self, x: &[f64; 12]) -> Result<Crossing, String> {
        let law = Law::new(&self.ctrl);
        let mut b = new_biped(&self.plant, x, self.tol)?;
        let mut k = 0;
        let mut hold = None;
        step_zoh(&mut b, &law, self.dt, &mut k, &mut hold).map(crossing)
    }
    fn section(&self) -> Section {
        Section::from_params(&self.plant)
    }
}

fn walk(plant: &Params, x0: &[f64; 12], tol: f64, n_steps: usize, mut step: impl FnMut(&mut Biped) -> Result<StepRecord, String>) -> Result<WalkSummary, String> {
    let mut b = new_biped(plant, x0, tol)?;
    let mut records = Vec::with_capacity(n_steps);
    let mut failure = None;
    while records.len() < n_steps {
        match step(&mut b) {
            Ok(r) => records.push(r),
            Err(e) => {
                failure = Some(e);
                break;
            }
        }
        b.drain_events();
    }
    Ok(WalkSummary { steps: records.len(), failure, t_end: b.state.t, distance: b.state.toe_y, records })
}

/// Walks up to `n_steps` steps with the continuous in-process loop from `x0`.
pub fn simulate_inprocess(plant: &Params, ctrl: &ControllerParams, x0: &[f64; 12], n_steps: usize, tol: f64) -> Result<WalkSummary, String> {
    let law = Law::new(ctrl);
    walk(plant, x0, tol, n_steps, |b| step_continuous(b, &law))
}

/// Walks up to `n_steps` steps with the zero-order-hold loop (communication step `dt`) from `x0`.
/// The grid `t_k = k dt` runs on through the collisions (as in a co-simulation): the torque held
/// across a collision was computed before it.
pub fn simulate_zoh(plant: &Params, ctrl: &ControllerParams, x0: &[f64; 12], n_steps: usize, tol: f64, dt: f64) -> Result<WalkSummary, String> {
    let law = Law::new(ctrl);
    let mut k = 0;
    let mut hold = None;
    walk(plant, x0, tol, n_steps, |b| step_zoh(b, &law, dt, &mut k, &mut hold))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_compensation_when_slopes_agree() {
        let c = ControllerParams::default();
        let law = Law::new(&c);
        let q = [3.1, -1.4, 0.1, -3.6, -0.2, 1.3];
        let qd = [0.1, -0.9, 1.0, 0.1, -0.2, -0.7];
        let t = law.torques(&q, &qd, 2);
        let th3 = q[0] + q[1] + q[2];
        let th3d = qd[0] + qd[1] + qd[2];
        assert!((t[2] - (150.0 * (1.75 - th3) - 100.0 * th3d)).abs() < 1e-12);
        assert_eq!([t[0], t[1], t[3], t[4]], [0.0; 4]);
        let comp = Law::new(&ControllerParams { phi: 0.0, ..c });
        let t2 = comp.torques(&q, &qd, 2);
        assert!(t2[1] != 0.0 && t2[0] == 0.0);
    }
}
