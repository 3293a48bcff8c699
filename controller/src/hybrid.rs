//! The hybrid controller of section 3.2: PD + gravity compensation near the limit cycle, the
//! nonlinear H-infinity tracking controller when the robot leaves the cycle's basin.
//!
//! **Supervisor (eq. 27).** `d = min_i |q - q_r(i)|` over the cycle's samples
//! ([`LimitCycleSamples::nearest`]). Before the knee strike (plant phase 1 or 2, and 5, double
//! support with the other knee free, read as 2: [`crate::phase`]):
//! * in PD mode, `d > C` switches to H-infinity: a reference ([`Plan`]) is planned from the
//!   current state to the cycle's knee-strike pose, lasting the time the cycle still needs from
//!   its nearest sample `i` before the knee strike (or from its time at the robot's phase) to
//!   the strike ([`HybridController::remaining`], at least [`HybridParams::min_duration`]). Three forms ([`ReferenceKind`]): the paper's literal one,
//!   a quintic per joint from the current state (start acceleration: sample `i`'s) to the
//!   knee-strike state; the cycle itself from sample `i` on plus a quintic that takes the
//!   departure error `(q - q_c, qd - qd_c, 0)` to zero at the knee strike; and, the default, the
//!   same blend indexed by the phase variable `theta2 = q1 + q2` (the stance leg's absolute
//!   angle, monotone over the step) instead of time: the quintic's variable is the cycle's time
//!   at the robot's phase, so the reference is the cycle's pose where the robot *is* in the
//!   step, not where the cycle would be at this time. All are 5th-order polynomials between the
//!   departure and the knee-strike pose; the blends follow the cycle's swing-foot path in
//!   between (the gait's swing clearance is about 1 mm, and a joint-space quintic across the
//!   whole swing ignores it), and the phase-indexed one keeps it when the unactuated toe angle
//!   `q1` runs ahead of or behind the cycle;
//! * in H-infinity mode the controller keeps tracking that reference until the knee strike (it
//!   does not switch back when `d` drops below `C`: the paper ends the H-infinity phase at the
//!   knee strike, "to guarantee a smooth and natural walking"); beyond the paper, with a hand-back
//!   distance [`HybridParams::c_out`] above 0 it hands back to PD as soon as `d < C_out`
//!   (hysteresis below `C`: docs/results.md, section 8).
//!
//! **Torque allocation** (beyond the paper, [`crate::allocation`], [`HybridParams::allocation`]):
//! the output torques of the laws in its scope (the H-infinity law, or every law but the start's)
//! go through a QP that keeps the contact forces of the set in force inside the friction cone and
//! the sole, and the torques within `tau_max`; off by default.
//!
//! After the knee strike (phase 3, and 4, double support with the other knee locked, read as 3)
//! the PD + gravity-compensation law acts. If `d > C` there, the
//! H-infinity controller takes over at the start of the next step (whatever `d` is then) and
//! runs to that step's knee strike. A new step is recognised by a change of the plant's `step`.
//!
//! **Start mode** ([`crate::start`], beyond the paper: section 4.2's start from rest). At the first
//! call, if [`HybridParams::start`] is enabled and the state is at rest in double support with the
//! other foot ahead ([`StartLaw::applies`]: the rear foot is the stance foot), the supervisor enters
//! [`Mode::Start`]: the start law's double-support torques ([`modes::START`]) until its schedule
//! releases the rear foot; at that communication point the hand-over ([`StartLaw::handover`]) makes
//! the plant swap the legs, and [`Mode::StartStep`] keeps the walking law (PD + gravity
//! compensation, reported as [`modes::PD_GRAVITY`]) for that first step: the H-infinity computed
//! torque, blind to the flat foot's centre of pressure, would rock the slow robot onto its heel
//! (docs/results.md, section 6). From the next step on, the supervisor above. A state where the
//! start law has no solution ends the start there (the supervisor as from a new step).
//!
//! **H-infinity law.** With the reference `r(t)`, `x~ = [qa' - qa'_d; qa - qa_d]` (eq. 23),
//! `u = -K(rho) x~` ([`crate::hinf`]) and the computed torque of eq. 25 (flat) or its
//! toe-rotation counterpart ([`crate::lpv::computed_torque`]) at the measured state. The model
//! is the controller's own copy ([`ControllerParams::model`]) on the slope
//! [`ControllerParams::phi`].
//!
//! **Pure form.** [`HybridController::update`] maps the supervisor state and the inputs at `t`
//! to the next supervisor state and the output; it changes nothing. An FMU evaluates it for its
//! outputs at `t` and commits the state in `fmi2DoStep` (same inputs, so the same decision).

use std::sync::Arc;

use plant::dynamics::Model;

use crate::allocation::{allocate, AllocationParams, AllocationScope, AllocationStatus};
use crate::cycle::{phase_of, phase_rate, CycleSample, LimitCycleSamples};
use crate::hinf::HinfSchedule;
use crate::lpv::{computed_torque, error_state, Phase};
use crate::reference::{AfterEnd, QuinticTrajectory, RefPoint};
use crate::start::{StartLaw, StartOrigin, StartParams};
use crate::{modes, ControllerParams, WalkingController};

/// The form of the H-infinity reference (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ReferenceKind {
    /// A quintic per joint from the departure state to the knee-strike state.
    Quintic,
    /// The cycle from its nearest sample on, plus a quintic taking the departure error to zero.
    CycleBlend,
    /// As `CycleBlend`, indexed by the phase variable [`crate::cycle::phase_of`] (the stance
    /// leg's absolute angle) instead of time: the cycle's pose at the robot's phase, the rates
    /// scaled by the ratio of the robot's phase rate to the cycle's (see [`Plan::eval`]). The
    /// default: in the toe-rotation phase `q1` is not actuated, and a time-indexed reference
    /// passes its deviation to the swing foot's height (docs/results.md, section 5).
    #[default]
    Phase,
}

impl ReferenceKind {
    /// The controller FMU's `reference` parameter: 1 quintic, 2 cycle blend.
    pub fn code(self) -> i32 {
        match self {
            ReferenceKind::Quintic => 1,
            ReferenceKind::CycleBlend => 2,
            ReferenceKind::Phase => 3,
        }
    }

    /// Inverse of [`ReferenceKind::code`].
    pub fn from_code(c: i32) -> Option<Self> {
        match c {
            1 => Some(ReferenceKind::Quintic),
            2 => Some(ReferenceKind::CycleBlend),
            3 => Some(ReferenceKind::Phase),
            _ => None,
        }
    }
}

/// A planned H-infinity reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    /// The quintic: the reference itself ([`ReferenceKind::Quintic`]) or the error added to the
    /// cycle (the other two), plant ordering (entry 0 = `q1`, for the record). Its variable is
    /// the time, or for [`ReferenceKind::Phase`] the cycle's time at the robot's phase.
    pub poly: QuinticTrajectory<6>,
    pub kind: ReferenceKind,
    /// Time of the departure, s.
    pub t_start: f64,
    /// The cycle's time at the departure (the nearest sample's, or the time at the robot's phase).
    pub tau0: f64,
    /// The departure state (the plan is a function of `t0` and these: see
    /// [`HybridController::plan`]).
    pub from_q: [f64; 6],
    /// See `from_q`.
    pub from_qd: [f64; 6],
}

impl Plan {
    /// Time of the departure, s.
    pub fn t0(&self) -> f64 {
        self.t_start
    }

    /// End of the quintic, in its own variable (time, or the cycle's time for
    /// [`ReferenceKind::Phase`]).
    pub fn t1(&self) -> f64 {
        self.poly.t1()
    }

    /// The reference at `t` for the robot at `(q, qd)` (only [`ReferenceKind::Phase`] looks at
    /// the state).
    ///
    /// For the phase-indexed form, with the robot's phase `s = phase_of(q)`, the cycle's time
    /// `tau = time_at_phase(s)` and `r = phase_rate(qd) / phase_rate(qd_c(tau))`:
    /// `q_d = q_c(tau) + p(tau)`, `qd_d = r (qd_c + p')`, `qdd_d = r^2 (qdd_c + p'')`: the cycle,
    /// time-scaled to the robot's progress (the term `(qd_c + p') dr/dt` of the exact
    /// acceleration is left to the feedback).
    pub fn eval(&self, t: f64, q: &[f64; 6], qd: &[f64; 6], cycle: &LimitCycleSamples) -> RefPoint<6> {
        let blend = |c: &CycleSample, p: &RefPoint<6>, r: f64| RefPoint {
            q: std::array::from_fn(|k| c.q[k] + p.q[k]),
            qd: std::array::from_fn(|k| r * (c.qd[k] + p.qd[k])),
            qdd: std::array::from_fn(|k| r * r * (c.qdd[k] + p.qdd[k])),
        };
        match self.kind {
            ReferenceKind::Quintic => self.poly.eval(t),
            ReferenceKind::CycleBlend => blend(&cycle.state_at(self.tau0 + (t - self.t0())), &self.poly.eval(t), 1.0),
            ReferenceKind::Phase => {
                let (tau, c, r) = phase_point(cycle, q, qd);
                blend(&c, &self.poly.eval(tau), r)
            }
        }
    }
}

/// Below this ratio of the robot's phase rate to the cycle's, the phase-indexed reference plans
/// its departure rates as if the robot moved at this ratio (a robot at rest in phase would give
/// unbounded phase derivatives).
pub const MIN_PHASE_RATE_RATIO: f64 = 0.25;

/// The cycle's time at the robot's phase, the cycle's state there, and the ratio of the robot's
/// phase rate to the cycle's.
fn phase_point(cycle: &LimitCycleSamples, q: &[f64; 6], qd: &[f64; 6]) -> (f64, CycleSample, f64) {
    let tau = cycle.time_at_phase(phase_of(q));
    let c = cycle.state_at(tau);
    (tau, c, phase_rate(qd) / phase_rate(&c.qd))
}

/// Settings of the supervisor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HybridParams {
    /// Basin size `C` of eq. 27, rad (paper 0.15): H-infinity when the distance exceeds it.
    pub c: f64,
    /// Hand-back distance, rad (`C_out`): an H-infinity phase hands back to PD + gravity
    /// compensation as soon as the distance falls below it (hysteresis below `C`). 0, the paper's
    /// rule, never hands back before the knee strike.
    pub c_out: f64,
    /// The form of the reference.
    pub reference: ReferenceKind,
    /// Shortest duration of a planned reference, s (when the robot leaves the basin at or just
    /// before the cycle's knee strike: [`HybridController::remaining`]).
    pub min_duration: f64,
    /// The start mode from rest ([`crate::start`]).
    pub start: StartParams,
    /// Steps after the start's first step that still run the walking law (`start_settle`, 0 the
    /// default): the start's transient settles under it before eq. 27's distance is read (on
    /// `upright` the distance stays above a `C` of 0.1 for two steps after the start, where PD
    /// alone reaches the cycle from the third).
    pub settle_steps: i32,
    /// The torque allocation ([`crate::allocation`]): which laws' torques are moved to the
    /// nearest the ground can take, and its limits.
    pub allocation: AllocationParams,
}

impl Default for HybridParams {
    fn default() -> Self {
        HybridParams {
            c: 0.15,
            c_out: 0.0,
            reference: ReferenceKind::default(),
            min_duration: 0.05,
            start: StartParams::default(),
            settle_steps: 0,
            allocation: AllocationParams { apply: AllocationScope::Off, ..AllocationParams::default() },
        }
    }
}

/// Which law acts.
// The plan is held inline, not boxed: the supervisor state stays `Copy` and switching to
// H-infinity allocates nothing in the control step (the FMU constructs `Mode::Hinf(plan)`).
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// PD (eq. 15) + gravity compensation (eq. 18).
    Pd,
    /// H-infinity tracking of the planned reference.
    Hinf(Plan),
    /// The start from rest in double support ([`crate::start`]), latched at its first call.
    Start(StartOrigin),
    /// The first step after the start's hand-over (the plant's `step` then is `first`): the walking
    /// law (PD + gravity compensation) until the next step.
    StartStep { first: i32 },
}

/// The supervisor's discrete state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupervisorState {
    pub mode: Mode,
    /// The plant's `step` at the last update (`None` before the first).
    pub step: Option<i32>,
    /// The robot left the basin after the knee strike: H-infinity at the next step.
    pub pending: bool,
    /// H-infinity phases started so far.
    pub switches: u32,
}

impl Default for SupervisorState {
    fn default() -> Self {
        SupervisorState { mode: Mode::Pd, step: None, pending: false, switches: 0 }
    }
}

/// The controller's output at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HybridOutput {
    /// Joint torques (`tau[0] = 0`).
    pub tau: [f64; 6],
    /// [`modes::PD_GRAVITY`] or [`modes::H_INFINITY`].
    pub mode: i32,
    /// Eq. 27's distance to the cycle, rad.
    pub distance: f64,
    /// Index of the nearest cycle sample.
    pub nearest: usize,
    /// The scheduling parameters were outside the synthesis box (clamped).
    pub rho_clamped: bool,
    /// What the torque allocation did (`None`: it did not act on this output).
    pub allocation: Option<AllocationStatus>,
}

/// The hybrid controller.
#[derive(Clone, Debug)]
pub struct HybridController {
    pub walking: WalkingController,
    pub settings: HybridParams,
    pub gains: Arc<HinfSchedule>,
    pub cycle: Arc<LimitCycleSamples>,
    /// The start law ([`crate::start`]) with [`HybridParams::start`].
    pub start: StartLaw,
    model: Model,
}

impl PartialEq for HybridController {
    fn eq(&self, o: &Self) -> bool {
        self.walking == o.walking && self.settings == o.settings && self.gains == o.gains && self.cycle == o.cycle
    }
}

impl HybridController {
    /// The controller for `params` (its model copy on the slope `params.phi`).
    pub fn new(
        params: ControllerParams,
        settings: HybridParams,
        gains: Arc<HinfSchedule>,
        cycle: Arc<LimitCycleSamples>,
    ) -> Self {
        let mut mp = params.model.clone();
        mp.phi = params.phi;
        let start = StartLaw::new(&params, settings.start);
        HybridController {
            model: Model::new(&mp),
            walking: WalkingController::new(params),
            settings,
            gains,
            cycle,
            start,
        }
    }

    /// The time the cycle still needs to its knee strike from where a reference planned at `q`
    /// starts: from the nearest sample before the strike, or (phase-indexed) from the cycle's
    /// time at the robot's phase.
    pub fn remaining(&self, q: &[f64; 6]) -> f64 {
        let c = &self.cycle;
        match self.settings.reference {
            ReferenceKind::Phase => (c.knee_strike.t - c.time_at_phase(phase_of(q))).max(0.0),
            _ => c.remaining_to_knee_strike(c.nearest_before_knee_strike(q).0),
        }
    }

    /// The reference from the state `(q, qd)` at `t` to the cycle's knee-strike pose.
    pub fn plan(&self, t: f64, q: &[f64; 6], qd: &[f64; 6]) -> Plan {
        let c = &self.cycle;
        let ks = &c.knee_strike;
        let kind = self.settings.reference;
        // The error `(e, e')` at the departure, taken to zero at the knee strike.
        let to_zero = |t0: f64, duration: f64, e0: &[f64; 6], ed0: &[f64; 6]| {
            QuinticTrajectory::new(
                t0,
                t0 + duration,
                e0,
                ed0,
                &[0.0; 6],
                &[0.0; 6],
                &[0.0; 6],
                &[0.0; 6],
                AfterEnd::Hold,
            )
        };
        let (poly, tau0) = if kind == ReferenceKind::Phase {
            let (tau0, c0, r) = phase_point(c, q, qd);
            let r = r.signum() * r.abs().max(MIN_PHASE_RATE_RATIO);
            let duration = self.remaining(q).max(self.settings.min_duration);
            let e0: [f64; 6] = std::array::from_fn(|k| q[k] - c0.q[k]);
            let ed0: [f64; 6] = std::array::from_fn(|k| qd[k] / r - c0.qd[k]);
            (to_zero(tau0, duration, &e0, &ed0), tau0)
        } else {
            let (i, _) = c.nearest_before_knee_strike(q);
            let duration = self.remaining(q).max(self.settings.min_duration);
            let si = &c.samples[i];
            let poly = if kind == ReferenceKind::Quintic {
                QuinticTrajectory::new(
                    t,
                    t + duration,
                    q,
                    qd,
                    &si.qdd,
                    &ks.q,
                    &ks.qd,
                    &ks.qdd,
                    AfterEnd::ContinueVelocity,
                )
            } else {
                let e0: [f64; 6] = std::array::from_fn(|k| q[k] - si.q[k]);
                let ed0: [f64; 6] = std::array::from_fn(|k| qd[k] - si.qd[k]);
                to_zero(t, duration, &e0, &ed0)
            };
            (poly, si.t)
        };
        Plan { poly: poly.expect("duration >= min_duration > 0"), kind, t_start: t, tau0, from_q: *q, from_qd: *qd }
    }

    /// The next supervisor state and the output for the inputs at `t` (see the module docs).
    pub fn update(
        &self,
        s: &SupervisorState,
        t: f64,
        q: &[f64; 6],
        qd: &[f64; 6],
        phase: i32,
        step: i32,
    ) -> (SupervisorState, HybridOutput) {
        let (nearest, distance) = self.cycle.nearest(q);
        if let Some(r) = self.start_update(s, t, q, qd, phase, step, nearest, distance) {
            return r;
        }
        // after the start's first step: the supervisor as from a new step
        let s = &match s.mode {
            Mode::Start(_) | Mode::StartStep { .. } => SupervisorState { mode: Mode::Pd, ..*s },
            _ => *s,
        };
        let left = distance > self.settings.c;
        let new_step = s.step != Some(step);
        let mut next = SupervisorState { step: Some(step), ..*s };
        match Phase::from_plant(phase) {
            Some(_) => {
                let keep = matches!(s.mode, Mode::Hinf(_)) && !new_step && distance >= self.settings.c_out;
                if !keep {
                    if left || (new_step && s.pending) {
                        next.mode = Mode::Hinf(self.plan(t, q, qd));
                        next.switches += 1;
                        next.pending = false;
                    } else {
                        next.mode = Mode::Pd;
                        if new_step {
                            next.pending = false;
                        }
                    }
                }
            }
            None => {
                next.mode = Mode::Pd;
                if left {
                    next.pending = true;
                }
            }
        }
        let pd = |rho_clamped| HybridOutput {
            tau: self.walking.torques(q, qd, phase),
            mode: modes::PD_GRAVITY,
            distance,
            nearest,
            rho_clamped,
            allocation: None,
        };
        let out = match (&next.mode, Phase::from_plant(phase)) {
            (Mode::Hinf(plan), Some(ph)) => match self.hinf_torques(plan, ph, t, q, qd) {
                Some((tau, rho_clamped)) => {
                    HybridOutput { tau, mode: modes::H_INFINITY, distance, nearest, rho_clamped, allocation: None }
                }
                None => pd(true),
            },
            _ => pd(false),
        };
        (next, self.allocated(out, phase, q, qd))
    }

    /// `out` with its torques through the allocation ([`crate::allocation`]) if its law is in the
    /// allocation's scope.
    fn allocated(&self, out: HybridOutput, phase: i32, q: &[f64; 6], qd: &[f64; 6]) -> HybridOutput {
        let a = &self.settings.allocation;
        let applies = match a.apply {
            AllocationScope::Off => false,
            AllocationScope::HInfinity => out.mode == modes::H_INFINITY,
            AllocationScope::All => out.mode == modes::H_INFINITY || out.mode == modes::PD_GRAVITY,
        };
        if !applies {
            return out;
        }
        let r = allocate(&self.model, a, phase, q, qd, &out.tau);
        HybridOutput { tau: r.tau, allocation: Some(r.status), ..out }
    }

    /// The start mode ([`crate::start`]): `Some` while it acts (from rest in double support at the
    /// first call, to the end of the first step after its hand-over), else `None`. A start whose
    /// design has no solution at a state gives up: the supervisor's law from then on.
    #[allow(clippy::too_many_arguments)]
    fn start_update(
        &self,
        s: &SupervisorState,
        t: f64,
        q: &[f64; 6],
        qd: &[f64; 6],
        phase: i32,
        step: i32,
        nearest: usize,
        distance: f64,
    ) -> Option<(SupervisorState, HybridOutput)> {
        let out = |tau, mode| HybridOutput { tau, mode, distance, nearest, rho_clamped: false, allocation: None };
        let origin = match s.mode {
            Mode::Pd if s.step.is_none() && self.settings.start.enabled && self.start.applies(q, qd, phase) => {
                self.start.latch(t, q)?
            }
            Mode::Start(o) => o,
            Mode::StartStep { first } if step <= first + self.settings.settle_steps => {
                let next = SupervisorState { step: Some(step), ..*s };
                return Some((next, out(self.walking.torques(q, qd, phase), modes::PD_GRAVITY)));
            }
            _ => return None,
        };
        if self.start.released(&origin, t) {
            // the walking law for the relabelled state, made to pull the rear toe now
            let (qn, qdn) = plant::impact::relabel(q, qd);
            let tau = self.start.handover(q, qd, &self.walking.torques(&qn, &qdn, crate::phase::FLAT))?;
            let next = SupervisorState { mode: Mode::StartStep { first: step + 1 }, step: Some(step + 1), ..*s };
            return Some((next, out(tau, modes::START)));
        }
        let o = self.start.torques(&origin, t, q, qd)?;
        Some((SupervisorState { mode: Mode::Start(origin), step: Some(step), ..*s }, out(o.tau, modes::START)))
    }

    /// The H-infinity torques tracking `reference` at `t` (`None` if the gain cannot be
    /// evaluated, which a design accepted by [`crate::hinf::HinfGain::new`] excludes).
    pub fn hinf_torques(
        &self,
        plan: &Plan,
        phase: Phase,
        t: f64,
        q: &[f64; 6],
        qd: &[f64; 6],
    ) -> Option<([f64; 6], bool)> {
        let r = plan.eval(t, q, qd, &self.cycle);
        let x = error_state(q, qd, &r.q, &r.qd);
        let (u, clamped) = self.gains.for_phase(phase).input(&x)?;
        Some((computed_torque(&self.model, phase, q, qd, &r.qd, &r.qdd, &u), clamped))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cycle::tests::synthetic;
    use crate::hinf::tests::schedule;
    use crate::lpv::active;
    use plant::hybrid::{mode_accel, FootContact, Knee};

    fn controller() -> HybridController {
        HybridController::new(
            ControllerParams::default(),
            HybridParams::default(),
            Arc::new(schedule(0.05)),
            Arc::new(synthetic()),
        )
    }

    #[test]
    fn on_the_cycle_the_pd_law_acts() {
        let h = controller();
        let (q, qd) = ([0.3; 6], [0.1; 6]);
        let (s, out) = h.update(&SupervisorState::default(), 0.0, &q, &qd, 2, 0);
        assert_eq!(s.mode, Mode::Pd);
        assert_eq!(out.mode, modes::PD_GRAVITY);
        assert_eq!(out.tau, h.walking.torques(&q, &qd, 2));
        assert!(out.distance < 1e-12);
        assert_eq!(out.nearest, 30);
    }

    #[test]
    fn leaving_the_basin_plans_a_reference_to_the_knee_strike() {
        // The time-indexed blend (the phase-indexed one: the next test).
        let mut h = controller();
        h.settings.reference = ReferenceKind::CycleBlend;
        let mut q = [0.3; 6];
        q[2] += 0.2; // d = 0.2 > C
        let qd = [0.5; 6];
        let (s, out) = h.update(&SupervisorState::default(), 2.0, &q, &qd, 2, 0);
        assert_eq!(out.mode, modes::H_INFINITY);
        assert_eq!(s.switches, 1);
        let Mode::Hinf(r) = s.mode else { panic!("not H-infinity") };
        let ev = |t| r.eval(t, &q, &qd, &h.cycle);
        // Nearest sample before the strike is t = 0.3 or 0.34 (q2 moved): duration 0.9 - t_i.
        let (i, _) = h.cycle.nearest_before_knee_strike(&q);
        assert!((r.t1() - r.t0() - (0.9 - h.cycle.samples[i].t)).abs() < 1e-12);
        assert_eq!(r.t0(), 2.0);
        let start = ev(2.0);
        let end = ev(r.t1());
        for k in 0..6 {
            assert!((start.q[k] - q[k]).abs() < 1e-12 && (start.qd[k] - qd[k]).abs() < 1e-12);
            assert!((end.q[k] - h.cycle.knee_strike.q[k]).abs() < 1e-9);
        }
        // It keeps tracking even when back near the cycle, until the knee strike.
        let (s2, out2) = h.update(&s, 2.1, &[0.4; 6], &qd, 2, 0);
        assert_eq!(s2.mode, s.mode);
        assert_eq!(out2.mode, modes::H_INFINITY);
        let (s3, out3) = h.update(&s2, 2.2, &[0.4; 6], &qd, 3, 0);
        assert_eq!((s3.mode, out3.mode, s3.pending), (Mode::Pd, modes::PD_GRAVITY, false));
    }

    #[test]
    fn the_phase_reference_starts_at_the_state_and_ends_at_the_knee_strike_pose() {
        // The synthetic cycle's phase q1 + q2 = 2t, its rate 2; the knee strike at t = 0.9.
        let mut h = controller();
        h.settings.reference = ReferenceKind::Phase;
        let q = [0.3, 0.3, 0.5, 0.1, 0.2, 0.3];
        let qd = [0.6, 0.4, 0.7, 1.2, 0.9, 1.1]; // phase rate 1: half the cycle's
        let plan = h.plan(2.0, &q, &qd);
        assert_eq!((plan.t0(), plan.tau0), (2.0, 0.3));
        assert!((h.remaining(&q) - 0.6).abs() < 1e-12 && (plan.t1() - 0.9).abs() < 1e-12);
        // At the departure state, whatever the time: the state itself.
        for t in [2.0, 2.5] {
            let r = plan.eval(t, &q, &qd, &h.cycle);
            for k in 0..6 {
                assert!((r.q[k] - q[k]).abs() < 1e-12 && (r.qd[k] - qd[k]).abs() < 1e-12, "{t} {k}: {r:?}");
            }
        }
        // At the knee strike's phase: the knee-strike pose, rates scaled by the phase rate (3/2).
        let at_ks = [0.9, 0.9, 0.0, 0.0, 0.0, 0.0];
        let r = plan.eval(2.1, &at_ks, &[1.5, 1.5, 0.0, 0.0, 0.0, 0.0], &h.cycle);
        for k in 0..6 {
            assert!((r.q[k] - h.cycle.knee_strike.q[k]).abs() < 1e-12 && (r.qd[k] - 1.5).abs() < 1e-12, "{r:?}");
        }
        // A robot at rest in phase: departure rates planned at the minimum ratio, finite.
        let p = h.plan(0.0, &q, &[0.0; 6]);
        assert!(p.eval(0.0, &q, &[0.0; 6], &h.cycle).qd.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn with_a_hand_back_distance_the_h_infinity_phase_ends_when_back_near_the_cycle() {
        let mut h = controller();
        h.settings.c_out = 0.05;
        let mut q = [0.3; 6];
        q[2] += 0.2; // d = 0.2 > C
        let (s, out) = h.update(&SupervisorState::default(), 2.0, &q, &[0.5; 6], 2, 0);
        assert_eq!(out.mode, modes::H_INFINITY);
        // still off the cycle by more than C_out: H-infinity goes on
        q[2] = 0.3 + 0.08;
        let (s, out) = h.update(&s, 2.01, &q, &[0.5; 6], 2, 0);
        assert!(matches!(s.mode, Mode::Hinf(_)) && out.mode == modes::H_INFINITY);
        // within C_out: PD at once, in the same step; and not back to H-infinity below C
        let (s, out) = h.update(&s, 2.02, &[0.3; 6], &[0.5; 6], 2, 0);
        assert_eq!((s.mode, out.mode), (Mode::Pd, modes::PD_GRAVITY));
        q[2] = 0.3 + 0.08;
        let (s, out) = h.update(&s, 2.03, &q, &[0.5; 6], 2, 0);
        assert_eq!((s.mode, out.mode, s.switches), (Mode::Pd, modes::PD_GRAVITY, 1));
    }

    #[test]
    fn the_allocation_acts_on_the_laws_of_its_scope_only() {
        let mut h = controller();
        let mut q = [0.3; 6];
        q[2] += 0.2;
        let (_, off) = h.update(&SupervisorState::default(), 2.0, &q, &[0.5; 6], 2, 0);
        assert_eq!((off.mode, off.allocation), (modes::H_INFINITY, None));
        h.settings.allocation.apply = AllocationScope::HInfinity;
        let (_, hinf) = h.update(&SupervisorState::default(), 2.0, &q, &[0.5; 6], 2, 0);
        assert!(hinf.allocation.is_some() && hinf.tau.iter().all(|t| t.abs() <= h.settings.allocation.tau_max));
        let (_, pd) = h.update(&SupervisorState::default(), 2.0, &[0.3; 6], &[0.1; 6], 2, 0);
        assert_eq!((pd.mode, pd.allocation), (modes::PD_GRAVITY, None));
        h.settings.allocation.apply = AllocationScope::All;
        let (_, pd) = h.update(&SupervisorState::default(), 2.0, &[0.3; 6], &[0.1; 6], 2, 0);
        assert_eq!(pd.mode, modes::PD_GRAVITY);
        assert!(pd.allocation.is_some());
    }

    #[test]
    fn leaving_after_the_knee_strike_switches_at_the_next_step() {
        let h = controller();
        let far = [2.0; 6];
        let (s, out) = h.update(&SupervisorState::default(), 0.0, &far, &[0.0; 6], 3, 4);
        assert_eq!((s.mode, out.mode, s.pending), (Mode::Pd, modes::PD_GRAVITY, true));
        // Same step, still after the strike: PD.
        let (s, _) = h.update(&s, 0.01, &far, &[0.0; 6], 3, 4);
        assert!(s.pending);
        // Next step, back on the cycle: H-infinity all the same.
        let (s, out) = h.update(&s, 0.02, &[0.1; 6], &[0.0; 6], 2, 5);
        assert_eq!(out.mode, modes::H_INFINITY);
        assert!(!s.pending);
        // The step after: on the cycle, PD again.
        let (s, out) = h.update(&s, 0.03, &[0.1; 6], &[1.0; 6], 2, 6);
        assert_eq!((s.mode, out.mode), (Mode::Pd, modes::PD_GRAVITY));
    }

    #[test]
    fn double_support_phases_read_as_their_single_support_equivalents() {
        // 4 (double support, the other knee locked) as 3, 5 (the other knee free) as 2, whatever the
        // supervisor's state, on and off the cycle, in the same step and a new one
        let h = controller();
        let (near, far) = ([0.3; 6], [2.0; 6]);
        let (s_hinf, _) = h.update(&SupervisorState::default(), 0.0, &far, &[0.0; 6], 2, 0);
        let (s_pending, _) = h.update(&SupervisorState::default(), 0.0, &far, &[0.0; 6], 3, 0);
        assert!(matches!(s_hinf.mode, Mode::Hinf(_)) && s_pending.pending);
        for s in [SupervisorState::default(), s_hinf, s_pending] {
            for q in [near, far] {
                for step in [0, 1] {
                    for (double, single) in [(4, 3), (5, 2)] {
                        let a = h.update(&s, 0.1, &q, &[0.1; 6], double, step);
                        let b = h.update(&s, 0.1, &q, &[0.1; 6], single, step);
                        assert_eq!(a.0, b.0, "{double}");
                        assert_eq!(a.1.tau, b.1.tau, "{double}");
                        assert_eq!((a.1.mode, a.1.distance), (b.1.mode, b.1.distance));
                    }
                }
            }
        }
        // an H-infinity phase started in 5 ends in 4
        let (s, out) = h.update(&SupervisorState::default(), 0.0, &far, &[0.0; 6], 5, 0);
        assert_eq!(out.mode, modes::H_INFINITY);
        let (s, out) = h.update(&s, 0.1, &far, &[0.0; 6], 4, 0);
        assert_eq!((s.mode, out.mode), (Mode::Pd, modes::PD_GRAVITY));
    }

    #[test]
    fn from_rest_in_double_support_the_start_mode_acts_then_the_walking_law_for_one_step() {
        let h = controller();
        let paper =
            [std::f64::consts::PI, -1.3, -0.6, -2.0 * (std::f64::consts::PI - 1.3), 0.0, std::f64::consts::PI - 1.3];
        let (q, _) = plant::impact::relabel(&paper, &[0.0; 6]);
        let rest = [0.0; 6];
        let (s, out) = h.update(&SupervisorState::default(), 0.0, &q, &rest, 4, 0);
        assert_eq!(out.mode, modes::START);
        let Mode::Start(o) = s.mode else { panic!("{:?}", s.mode) };
        assert_eq!(o.t0, 0.0);
        assert_eq!(out.tau, h.start.torques(&o, 0.0, &q, &rest).unwrap().tau);
        // the paper's labels (the other foot behind): no start, the supervisor as before
        let (s2, out2) = h.update(&SupervisorState::default(), 0.0, &paper, &rest, 4, 0);
        assert!(matches!(s2.mode, Mode::Pd) && out2.mode == modes::PD_GRAVITY);
        // disabled: no start
        let mut off = controller();
        off.settings.start.enabled = false;
        assert!(matches!(off.update(&SupervisorState::default(), 0.0, &q, &rest, 4, 0).0.mode, Mode::Pd));
        // at the release: the hand-over, then the walking law until the step after
        let t1 = h.settings.start.duration();
        let qd = [-0.5, 0.4, 0.0, -0.2, 0.0, 0.1];
        let (s, out) = h.update(&s, t1, &q, &qd, 4, 0);
        assert_eq!((s.mode, s.step, out.mode), (Mode::StartStep { first: 1 }, Some(1), modes::START));
        let (qn, qdn) = plant::impact::relabel(&q, &qd);
        let (s, out) = h.update(&s, t1 + 0.001, &qn, &qdn, 1, 1);
        assert_eq!((s.mode, out.mode), (Mode::StartStep { first: 1 }, modes::PD_GRAVITY));
        assert_eq!(out.tau, h.walking.torques(&qn, &qdn, 1));
        // the next step: the supervisor of eq. 27 (far from the cycle: H-infinity)
        let (s, out) = h.update(&s, t1 + 0.5, &[2.0; 6], &[0.0; 6], 1, 2);
        assert!(matches!(s.mode, Mode::Hinf(_)) && out.mode == modes::H_INFINITY, "{s:?}");
    }

    #[test]
    fn hinf_torques_give_the_error_dynamics_of_eq_24_on_the_plant() {
        // With the computed torque the plant's tracking error obeys eq. 24: x~' = A x~ + B2 u.
        let h = controller();
        let params = ControllerParams::default();
        let mut mp = params.model.clone();
        mp.phi = params.phi;
        let model = Model::new(&mp);
        let q = [3.1, -1.4, 0.15, -3.6, -0.3, 1.3];
        let qd = [-0.9, 1.0, 0.1, -0.5, 0.2, -0.7];
        let r = h.plan(0.0, &[3.1, -1.3, 0.2, -3.7, -0.2, 1.4], &[-0.8, 0.9, 0.0, -0.4, 0.3, -0.6]);
        for (phase, foot) in [(Phase::Toe, FootContact::Toe), (Phase::Flat, FootContact::Flat)] {
            let (q, qd) = crate::lpv::phase_state(phase, &q, &qd);
            let (tau, _) = h.hinf_torques(&r, phase, 0.05, &q, &qd).unwrap();
            let acc = mode_accel(&model, foot, Knee::Free, &q, &qd, &tau, &[0.0; 6]);
            let p = r.eval(0.05, &q, &qd, &h.cycle);
            let x = error_state(&q, &qd, &p.q, &p.qd);
            let (u, _) = h.gains.for_phase(phase).input(&x).unwrap();
            let want = (crate::lpv::a_matrix(&model, phase, &q, &qd) * x + crate::lpv::b_matrix() * u)
                .fixed_rows::<5>(0)
                .into_owned();
            let got = active(&acc.qdd) - active(&p.qdd);
            assert!((want - got).amax() < 1e-8, "{phase:?}: {want} vs {got}");
        }
    }
}
