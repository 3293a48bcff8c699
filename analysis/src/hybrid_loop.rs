//! The in-process zero-order-hold loop for controllers with a discrete state (the hybrid
//! supervisor of section 3.2), with an external disturbance, and the limit-cycle samples the
//! supervisor needs.
//!
//! Semantics are those of the FMU co-simulation (and of [`crate::inprocess::simulate_zoh`]): at
//! each communication point `t_k = k dt` the law sees `q(t_k)`, `qd(t_k)`, the plant's phase
//! and step count, and its torque is held over `[t_k, t_k + dt]` through any events. The
//! disturbance `d(t)` (the plant's `d` input, paper eq. 28) is evaluated continuously inside the
//! integrator.

use std::sync::Arc;

use controller::cycle::{CycleSample, LimitCycleSamples, CYCLE_VERSION};
use controller::hybrid::{HybridController, SupervisorState};
use controller::{modes, ControllerParams, WalkingController};
use plant::{AdvanceToEvent, Biped, EventKind, Params, StuckReason};
use serde::Serialize;

use crate::error::StepError;
use crate::inprocess::{new_biped, step_continuous, StepEvents, StepRecord, MAX_STEP_TIME};

/// One evaluation of a law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Control {
    pub tau: [f64; 6],
    /// [`modes::PD_GRAVITY`] or [`modes::H_INFINITY`].
    pub mode: i32,
    /// Eq. 27's distance to the cycle (rad).
    pub distance: f64,
    /// The torque allocation ([`controller::allocation`]) acted on `tau`.
    pub allocated: bool,
}

/// A control law with a discrete state, evaluated at communication points.
pub trait ZohLaw {
    /// The torque for the inputs at `t` (and the law's state advanced past `t`).
    fn control(&mut self, t: f64, q: &[f64; 6], qd: &[f64; 6], phase: i32, step: i32) -> Control;
}

/// PD + gravity compensation alone, with eq. 27's distance to `cycle` measured (not used) for the
/// record; without a cycle the distance is NaN (and costs nothing: a search over the samples at
/// every communication point is most of a sweep's run).
pub struct PdOnly {
    pub law: WalkingController,
    pub cycle: Option<Arc<LimitCycleSamples>>,
}

impl ZohLaw for PdOnly {
    fn control(&mut self, _t: f64, q: &[f64; 6], qd: &[f64; 6], phase: i32, _step: i32) -> Control {
        let distance = self.cycle.as_ref().map_or(f64::NAN, |c| c.nearest(q).1);
        Control { tau: self.law.torques(q, qd, phase), mode: modes::PD_GRAVITY, distance, allocated: false }
    }
}

/// The hybrid controller with its supervisor state.
pub struct Hybrid {
    pub law: HybridController,
    pub state: SupervisorState,
}

impl ZohLaw for Hybrid {
    fn control(&mut self, t: f64, q: &[f64; 6], qd: &[f64; 6], phase: i32, step: i32) -> Control {
        let (next, out) = self.law.update(&self.state, t, q, qd, phase, step);
        self.state = next;
        Control { tau: out.tau, mode: out.mode, distance: out.distance, allocated: out.allocation.is_some() }
    }
}

/// The state at one communication point.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct LoopSample {
    pub t: f64,
    pub q: [f64; 6],
    pub qd: [f64; 6],
    pub tau: [f64; 6],
    pub d: [f64; 6],
    pub mode: i32,
    pub distance: f64,
    pub phase: i32,
    pub step: i32,
    /// The plant's contact set (bits: stance heel, stance toe, other heel, other toe).
    pub contact: u8,
    /// The plant's ground forces per foot (stance, other) for the torque held from this point,
    /// `(tangential, normal)`, N.
    pub grf: [[f64; 2]; 2],
}

/// What a run did.
#[derive(Clone, Debug)]
pub struct LoopRun {
    /// One record per step: per plant step (a ground collision, or a leg swap out of double
    /// support) in which the swing foot was off the ground. A leg swap with the other foot on the
    /// ground all along, as the start mode's lift-off from rest, moved no foot: it is not a step (not
    /// one of the paper's `x_n`, taken after a collision) and gets no record, but it is counted in
    /// [`LoopRun::swaps_without_step`].
    pub records: Vec<StepRecord>,
    /// Plant steps that were not steps of the walk (see [`LoopRun::records`]), with their times, s.
    pub swaps_without_step: Vec<f64>,
    /// Why the run stopped early (a fall, a scuff, ...), if it did.
    pub failure: Option<String>,
    /// How it stopped early, by kind (`None`: it did not).
    pub stop: Option<StepError>,
    pub t_end: f64,
    /// Every communication point (if recorded).
    pub samples: Vec<LoopSample>,
    /// Time spent in H-infinity mode, s.
    pub hinf_time: f64,
    /// Start times of the H-infinity phases.
    pub hinf_starts: Vec<f64>,
    /// First communication point with `distance > c` (if `c` was given).
    pub left_basin_at: Option<f64>,
    /// The limits while the torque allocation acts ([`controller::allocation`]; `None`: it never did).
    pub limits: Option<AllocationPeaks>,
}

/// What the plant did while the torque allocation acted: over those communication points, the
/// largest friction ratio `|F_t| / F_n` of a foot on the ground (the plant's forces for the torque
/// held from the point) and the largest joint torque.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AllocationPeaks {
    pub friction_ratio: f64,
    /// N m.
    pub torque: f64,
}

impl AllocationPeaks {
    /// The peaks with one more communication point: its friction ratio (NaN: no foot on the
    /// ground) and torques.
    pub fn with(self, ratio: f64, tau: &[f64; 6]) -> Self {
        AllocationPeaks {
            friction_ratio: if ratio.is_nan() { self.friction_ratio } else { self.friction_ratio.max(ratio) },
            torque: tau.iter().fold(self.torque, |m, t| m.max(t.abs())),
        }
    }
}

/// Runs the loop from `x0` until `n_steps` ground collisions, `t_stop`, or a failure.
/// `c` (eq. 27's threshold) only serves [`LoopRun::left_basin_at`].
#[allow(clippy::too_many_arguments)]
pub fn run_zoh(
    plant: &Params,
    law: &mut dyn ZohLaw,
    x0: &[f64; 12],
    n_steps: usize,
    t_stop: f64,
    dt: f64,
    tol: f64,
    disturbance: &dyn Fn(f64) -> [f64; 6],
    record: bool,
    c: f64,
) -> Result<LoopRun, String> {
    let mut b = new_biped(plant, x0, tol)?;
    let mut run = LoopRun {
        records: Vec::new(),
        swaps_without_step: Vec::new(),
        failure: None,
        stop: None,
        t_end: 0.0,
        samples: Vec::new(),
        hinf_time: 0.0,
        hinf_starts: Vec::new(),
        left_basin_at: None,
        limits: None,
    };
    let mut ev = StepEvents::start(&b);
    let mut step = 0i32;
    let mut plant_step = b.state.step;
    let swing_up = |b: &Biped| b.state.contact.other_code() == 0;
    let mut swung = swing_up(&b);
    let mut k = 0u64;
    let mut last_mode = modes::PD_GRAVITY;
    'outer: while run.records.len() < n_steps && b.state.t < t_stop - 0.5 * dt {
        let t = k as f64 * dt;
        let phase = b.phase();
        let (q, qd) = (b.state.q, b.state.qd);
        let ctl = law.control(t, &q, &qd, phase, step);
        if ctl.mode == modes::H_INFINITY {
            run.hinf_time += dt;
            if last_mode != modes::H_INFINITY {
                run.hinf_starts.push(t);
            }
        }
        last_mode = ctl.mode;
        if run.left_basin_at.is_none() && ctl.distance > c {
            run.left_basin_at = Some(t);
        }
        // the plant's forces for the torque held from this point, where they are wanted
        let forces = (ctl.allocated || record).then(|| b.contact_forces(&ctl.tau, &disturbance(t)));
        if let (true, Some(f)) = (ctl.allocated, &forces) {
            let ratio = controller::allocation::friction_ratio(b.state.contact, f);
            run.limits = Some(run.limits.unwrap_or_default().with(ratio, &ctl.tau));
        }
        if let (true, Some(f)) = (record, forces) {
            run.samples.push(LoopSample {
                contact: b.state.contact.0,
                grf: f.foot,
                t,
                q,
                qd,
                tau: ctl.tau,
                d: disturbance(t),
                mode: ctl.mode,
                distance: ctl.distance,
                phase,
                step,
            });
        }
        k += 1;
        let t_next = k as f64 * dt;
        let mut input = |t: f64, _q: &[f64; 6], _qd: &[f64; 6]| (ctl.tau, disturbance(t));
        // events at one time, bounded as the plant FMU bounds them
        let mut same_time = (f64::NAN, 0u32);
        loop {
            let r = b.advance_to_event(t_next, &mut input);
            // a new step: by the plant's own count, since an event returned first (a lift-off at a
            // mode entry) may bring the legs' swap with it at the same instant
            let new_step = matches!(r, Ok(AdvanceToEvent::Event(_))) && b.state.step != plant_step;
            // (a swap makes the rear foot the swing foot, in the air: the step before it is judged
            // on the contacts before it)
            if !new_step {
                swung |= swing_up(&b);
            }
            if let Ok(AdvanceToEvent::Event(_)) = r {
                let te = b.state.t;
                same_time = if te == same_time.0 { (te, same_time.1 + 1) } else { (te, 0) };
                if same_time.1 > plant::hybrid::MAX_EVENTS_AT_ONE_TIME {
                    run.stop = Some(StepError::Stuck { t: te, reason: StuckReason::NoProgress });
                    break 'outer;
                }
            }
            match r {
                Ok(AdvanceToEvent::Event(_)) if new_step => {
                    plant_step = b.state.step;
                    if swung {
                        run.records.push(ev.record(&b));
                    } else {
                        run.swaps_without_step.push(b.state.t);
                    }
                    ev = StepEvents::start(&b);
                    swung = swing_up(&b);
                    step += 1;
                    b.drain_events();
                }
                Ok(AdvanceToEvent::Event(kind)) => ev.note(kind, b.state.t),
                Ok(AdvanceToEvent::Stuck { t, reason }) => {
                    run.stop = Some(StepError::Stuck { t, reason });
                    break 'outer;
                }
                Ok(AdvanceToEvent::Reached) => break,
                Err(f) => {
                    run.stop = Some(ev.failure(&b, f));
                    break 'outer;
                }
            }
        }
        if b.state.t - ev.t0 > MAX_STEP_TIME {
            run.stop = Some(StepError::NoCollision { within: MAX_STEP_TIME });
            break;
        }
    }
    run.failure = run.stop.as_ref().map(StepError::to_string);
    run.t_end = b.state.t;
    Ok(run)
}

/// One step of the limit cycle sampled every `dt` from its fixed point `x0` with the continuous
/// in-process loop of the PD + gravity-compensation law, and the state just before its knee
/// strike (located by the integrator's event search).
pub fn cycle_samples(
    plant: &Params,
    ctrl: &ControllerParams,
    x0: &[f64; 12],
    dt: f64,
    tol: f64,
) -> Result<LimitCycleSamples, String> {
    let law = WalkingController::new(ctrl.clone());
    // First pass: the step's events.
    let mut b = new_biped(plant, x0, tol)?;
    let record = step_continuous(&mut b, &law).map_err(|e| format!("{e}: not a limit cycle"))?;
    let t_ks = record.t_knee_strike.ok_or("the step has no knee strike")?;
    let err = (0..12).map(|i| (record.x[i] - x0[i]).abs()).fold(0.0, f64::max);
    if err > 1e-6 {
        return Err(format!("x0 is not a fixed point of the in-process loop (|P(x0) - x0| = {err:.2e})"));
    }
    // Second pass: samples, then the state just before the knee strike.
    let mut b = new_biped(plant, x0, tol)?;
    let sample = |b: &Biped| {
        let tau = law.torques(&b.state.q, &b.state.qd, b.phase());
        CycleSample {
            t: b.state.t,
            q: b.state.q,
            qd: b.state.qd,
            qdd: b.accelerations(&tau, &[0.0; 6]),
            phase: b.phase(),
        }
    };
    let mut samples = Vec::new();
    let advance_to = |b: &mut Biped, t_end: f64| -> Result<(), String> {
        while b.state.t < t_end {
            let phase = b.phase();
            let mut input = |_t: f64, q: &[f64; 6], qd: &[f64; 6]| (law.torques(q, qd, phase), [0.0; 6]);
            match b.advance_to_event(t_end, &mut input) {
                Ok(AdvanceToEvent::Event(EventKind::GroundCollision | EventKind::LegSwap)) => {
                    return Err("collision before the end of the samples".into())
                }
                Ok(AdvanceToEvent::Event(_) | AdvanceToEvent::Reached) => {}
                Ok(AdvanceToEvent::Stuck { t, reason }) => return Err(StepError::Stuck { t, reason }.to_string()),
                Err(f) => return Err(f.describe().into()),
            }
        }
        Ok(())
    };
    let n = (record.period / dt).ceil() as usize;
    let mut knee_strike = None;
    for i in 0..n {
        let t = i as f64 * dt;
        if knee_strike.is_none() && t >= t_ks {
            let mut pre = new_biped(plant, x0, tol)?;
            advance_to(&mut pre, t_ks - 1e-9)?;
            knee_strike = Some(CycleSample { t: t_ks, ..sample(&pre) });
        }
        if t >= record.period - 1e-9 {
            break;
        }
        advance_to(&mut b, t)?;
        samples.push(sample(&b));
    }
    let knee_strike = knee_strike.ok_or("the knee strike is after the last sample")?;
    let c = LimitCycleSamples {
        version: CYCLE_VERSION,
        generator: format!("biped {} (in-process loop, sample interval {dt} s, tol {tol})", env!("CARGO_PKG_VERSION")),
        slope: plant.phi,
        fixed_point: x0.to_vec(),
        period: record.period,
        step_length: record.step_length,
        knee_strike,
        samples,
        controller: controller::cycle::made_with(ctrl),
    };
    c.validate().map_err(|e| e.to_string())?;
    Ok(c)
}
