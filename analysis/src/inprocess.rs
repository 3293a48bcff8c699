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

use crate::error::StepError;
use crate::poincare::{Crossing, ReturnMap, Section};
use plant::{AdvanceToEvent, Biped, EventKind, Params};

pub use controller::ControllerParams;

/// The control law of both loops: the controller crate's [`controller::WalkingController`]
/// (PD of eq. 15 plus the gravity compensation of eq. 18), the same law the controller FMU exports.
pub type Law = controller::WalkingController;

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
pub(crate) struct StepEvents {
    pub(crate) t0: f64,
    toe0: f64,
    foot: Option<f64>,
    knee: Option<f64>,
}

impl StepEvents {
    pub(crate) fn start(b: &Biped) -> Self {
        StepEvents { t0: b.state.t, toe0: b.state.toe_y, foot: None, knee: None }
    }

    /// The record of the step that `b`'s ground collision just ended.
    pub(crate) fn record(&self, b: &Biped) -> StepRecord {
        StepRecord {
            t_collision: b.state.t,
            period: b.state.t - self.t0,
            step_length: b.state.toe_y - self.toe0,
            t_foot_rotation: self.foot,
            t_knee_strike: self.knee,
            x: x_of(b),
        }
    }

    /// A failure of the step `b` is in.
    pub(crate) fn failure(&self, b: &Biped, f: plant::Failure) -> StepError {
        StepError::Failed { failure: f, t: b.state.t, step_time: b.state.t - self.t0 }
    }

    pub(crate) fn note(&mut self, kind: EventKind, t: f64) {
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
pub(crate) fn step_continuous(b: &mut Biped, law: &Law) -> Result<StepRecord, StepError> {
    let mut ev = StepEvents::start(b);
    let t_max = b.state.t + MAX_STEP_TIME;
    loop {
        let phase = b.phase();
        let mut input = |_t: f64, q: &[f64; 6], qd: &[f64; 6]| (law.torques(q, qd, phase), [0.0; 6]);
        match b.advance_to_event(t_max, &mut input) {
            Ok(AdvanceToEvent::Event(EventKind::GroundCollision | EventKind::LegSwap)) => {
                return Ok(ev.record(b));
            }
            Ok(AdvanceToEvent::Event(k)) => ev.note(k, b.state.t),
            Ok(AdvanceToEvent::Stuck { t, reason }) => return Err(StepError::Stuck { t, reason }),
            Ok(AdvanceToEvent::Reached) => return Err(StepError::NoCollision { within: MAX_STEP_TIME }),
            Err(f) => return Err(ev.failure(b, f)),
        }
    }
}

/// Advances the zero-order-hold loop (communication step `dt`, grid `t_k = k dt`) until a
/// communication step that contains a ground collision has been started; returns the collision's
/// record (the state right after it). `hold` carries the torque held over the current step.
fn step_zoh(
    b: &mut Biped,
    law: &Law,
    dt: f64,
    k: &mut u64,
    hold: &mut Option<(f64, [f64; 6])>,
) -> Result<StepRecord, StepError> {
    let mut ev = StepEvents::start(b);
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
            return Err(StepError::NoCollision { within: MAX_STEP_TIME });
        }
        let mut input = |_t: f64, _q: &[f64; 6], _qd: &[f64; 6]| (tau, [0.0; 6]);
        match b.advance_to_event(t_end, &mut input) {
            Ok(AdvanceToEvent::Event(EventKind::GroundCollision | EventKind::LegSwap)) => {
                return Ok(ev.record(b));
            }
            Ok(AdvanceToEvent::Event(kind)) => ev.note(kind, b.state.t),
            Ok(AdvanceToEvent::Stuck { t, reason }) => return Err(StepError::Stuck { t, reason }),
            Ok(AdvanceToEvent::Reached) => {}
            Err(f) => return Err(ev.failure(b, f)),
        }
    }
}

pub(crate) fn new_biped(plant: &Params, x: &[f64; 12], tol: f64) -> Result<Biped, StepError> {
    let (q, qd) = split(x);
    let mut b = Biped::new(plant.clone(), q, qd, tol)
        .map_err(|e| StepError::Invalid(format!("initial state rejected: {}: {}", e.name, e.message)))?;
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
    Crossing {
        x: r.x,
        period: r.period,
        step_length: r.step_length,
        t_foot_rotation: r.t_foot_rotation,
        t_knee_strike: r.t_knee_strike,
    }
}

impl ReturnMap for InProcessMap {
    fn map(&mut self, x: &[f64; 12]) -> Result<Crossing, StepError> {
        let law = Law::new(self.ctrl.clone());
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
    fn map(&mut self, x: &[f64; 12]) -> Result<Crossing, StepError> {
        let law = Law::new(self.ctrl.clone());
        let mut b = new_biped(&self.plant, x, self.tol)?;
        let mut k = 0;
        let mut hold = None;
        step_zoh(&mut b, &law, self.dt, &mut k, &mut hold).map(crossing)
    }
    fn section(&self) -> Section {
        Section::from_params(&self.plant)
    }
}

fn walk(
    plant: &Params,
    x0: &[f64; 12],
    tol: f64,
    n_steps: usize,
    mut step: impl FnMut(&mut Biped) -> Result<StepRecord, StepError>,
) -> Result<WalkSummary, String> {
    let mut b = new_biped(plant, x0, tol)?;
    let mut records = Vec::with_capacity(n_steps);
    let mut failure = None;
    while records.len() < n_steps {
        match step(&mut b) {
            Ok(r) => records.push(r),
            Err(e) => {
                failure = Some(e.to_string());
                break;
            }
        }
        b.drain_events();
    }
    Ok(WalkSummary { steps: records.len(), failure, t_end: b.state.t, distance: b.state.toe_y, records })
}

/// Walks up to `n_steps` steps with the continuous in-process loop from `x0`.
pub fn simulate_inprocess(
    plant: &Params,
    ctrl: &ControllerParams,
    x0: &[f64; 12],
    n_steps: usize,
    tol: f64,
) -> Result<WalkSummary, String> {
    let law = Law::new(ctrl.clone());
    walk(plant, x0, tol, n_steps, |b| step_continuous(b, &law))
}

/// Walks up to `n_steps` steps with the zero-order-hold loop (communication step `dt`) from `x0`.
/// The grid `t_k = k dt` runs on through the collisions (as in a co-simulation): the torque held
/// across a collision was computed before it.
pub fn simulate_zoh(
    plant: &Params,
    ctrl: &ControllerParams,
    x0: &[f64; 12],
    n_steps: usize,
    tol: f64,
    dt: f64,
) -> Result<WalkSummary, String> {
    let law = Law::new(ctrl.clone());
    let mut k = 0;
    let mut hold = None;
    walk(plant, x0, tol, n_steps, |b| step_zoh(b, &law, dt, &mut k, &mut hold))
}
