//! The hybrid controller of section 3.2: PD + gravity compensation near the limit cycle, the
//! nonlinear H-infinity tracking controller when the robot leaves the cycle's basin.
//!
//! **Supervisor (eq. 27).** `d = min_i |q - q_r(i)|` over the cycle's samples
//! ([`LimitCycleSamples::nearest`]). Before the knee strike (plant phase 1 or 2):
//! * in PD mode, `d > C` switches to H-infinity: a reference ([`Plan`]) is planned from the
//!   current state to the cycle's knee-strike pose, lasting the time the cycle still needs from
//!   its nearest sample `i` (before the knee strike) to the strike (at least
//!   [`HybridParams::min_duration`]). Two forms ([`ReferenceKind`]): the paper's literal one, a
//!   quintic per joint from the current state (start acceleration: sample `i`'s) to the
//!   knee-strike state; and the default, the cycle itself from sample `i` on plus a quintic that
//!   takes the departure error `(q - q_c, qd - qd_c, 0)` to zero at the knee strike. Both are
//!   5th-order polynomials between the departure and the knee-strike pose; the second follows
//!   the cycle's swing-foot path in between (the gait's swing clearance is about 1 mm, and a
//!   joint-space quintic across the whole swing ignores it);
//! * in H-infinity mode the controller keeps tracking that reference until the knee strike (it
//!   does not switch back when `d` drops below `C`: the paper ends the H-infinity phase at the
//!   knee strike, "to guarantee a smooth and natural walking").
//!
//! After the knee strike (phase 3) the PD + gravity-compensation law acts. If `d > C` there, the
//! H-infinity controller takes over at the start of the next step (whatever `d` is then) and
//! runs to that step's knee strike. A new step is recognised by a change of the plant's `step`.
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

use crate::cycle::LimitCycleSamples;
use crate::hinf::HinfSchedule;
use crate::lpv::{computed_torque, error_state, Phase};
use crate::reference::{AfterEnd, QuinticTrajectory, RefPoint};
use crate::{modes, ControllerParams, WalkingController};

/// The form of the H-infinity reference (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ReferenceKind {
    /// A quintic per joint from the departure state to the knee-strike state.
    Quintic,
    /// The cycle from its nearest sample on, plus a quintic taking the departure error to zero.
    #[default]
    CycleBlend,
}

impl ReferenceKind {
    /// The controller FMU's `reference` parameter: 1 quintic, 2 cycle blend.
    pub fn code(self) -> i32 {
        match self {
            ReferenceKind::Quintic => 1,
            ReferenceKind::CycleBlend => 2,
        }
    }

    /// Inverse of [`ReferenceKind::code`].
    pub fn from_code(c: i32) -> Option<Self> {
        match c {
            1 => Some(ReferenceKind::Quintic),
            2 => Some(ReferenceKind::CycleBlend),
            _ => None,
        }
    }
}

/// A planned H-infinity reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plan {
    /// The quintic: the reference itself ([`ReferenceKind::Quintic`]) or the error added to the
    /// cycle ([`ReferenceKind::CycleBlend`]), plant ordering (entry 0 = `q1`, for the record).
    pub poly: QuinticTrajectory<6>,
    pub kind: ReferenceKind,
    /// The cycle's time at the departure (the nearest sample's).
    pub tau0: f64,
    /// The departure state (the plan is a function of `t0` and these: see
    /// [`HybridController::plan`]).
    pub from_q: [f64; 6],
    /// See `from_q`.
    pub from_qd: [f64; 6],
}

impl Plan {
    /// Start and end time.
    pub fn t0(&self) -> f64 {
        self.poly.t0()
    }

    /// See [`Plan::t0`].
    pub fn t1(&self) -> f64 {
        self.poly.t1()
    }

    /// The reference at `t`.
    pub fn eval(&self, t: f64, cycle: &LimitCycleSamples) -> RefPoint<6> {
        let p = self.poly.eval(t);
        match self.kind {
            ReferenceKind::Quintic => p,
            ReferenceKind::CycleBlend => {
                let c = cycle.state_at(self.tau0 + (t - self.t0()));
                RefPoint { q: std::array::from_fn(|k| c.q[k] + p.q[k]), qd: std::array::from_fn(|k| c.qd[k] + p.qd[k]), qdd: std::array::from_fn(|k| c.qdd[k] + p.qdd[k]) }
            }
        }
    }
}

/// Settings of the supervisor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HybridParams {
    /// Basin size `C` of eq. 27, rad (paper 0.15).
    pub c: f64,
    /// The form of the reference.
    pub reference: ReferenceKind,
    /// Shortest duration of a planned reference, s (when the nearest sample is at or just before
    /// the cycle's knee strike).
    pub min_duration: f64,
}

impl Default for HybridParams {
    fn default() -> Self {
        HybridParams { c: 0.15, reference: ReferenceKind::default(), min_duration: 0.05 }
    }
}

/// Which law acts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Mode {
    /// PD (eq. 15) + gravity compensation (eq. 18).
    Pd,
    /// H-infinity tracking of the planned reference.
    Hinf(Plan),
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
}

/// The hybrid controller.
#[derive(Clone, Debug)]
pub struct HybridController {
    pub walking: WalkingController,
    pub settings: HybridParams,
    pub gains: Arc<HinfSchedule>,
    pub cycle: Arc<LimitCycleSamples>,
    model: Model,
}

impl PartialEq for HybridController {
    fn eq(&self, o: &Self) -> bool {
        self.walking == o.walking && self.settings == o.settings && self.gains == o.gains && self.cycle == o.cycle
    }
}

impl HybridController {
    /// The controller for `params` (its model copy on the slope `params.phi`).
    pub fn new(params: ControllerParams, settings: HybridParams, gains: Arc<HinfSchedule>, cycle: Arc<LimitCycleSamples>) -> Self {
        let mut mp = params.model.clone();
        mp.phi = params.phi;
        HybridController { model: Model::new(&mp), walking: WalkingController::new(params), settings, gains, cycle }
    }

    /// The reference from the state `(q, qd)` at `t` to the cycle's knee-strike pose.
    pub fn plan(&self, t: f64, q: &[f64; 6], qd: &[f64; 6]) -> Plan {
        let c = &self.cycle;
        let (i, _) = c.nearest_before_knee_strike(q);
        let duration = c.remaining_to_knee_strike(i).max(self.settings.min_duration);
        let (ks, si) = (&c.knee_strike, &c.samples[i]);
        let kind = self.settings.reference;
        let poly = match kind {
            ReferenceKind::Quintic => QuinticTrajectory::new(t, t + duration, q, qd, &si.qdd, &ks.q, &ks.qd, &ks.qdd, AfterEnd::ContinueVelocity),
            ReferenceKind::CycleBlend => {
                let e0: [f64; 6] = std::array::from_fn(|k| q[k] - si.q[k]);
                let ed0: [f64; 6] = std::array::from_fn(|k| qd[k] - si.qd[k]);
                QuinticTrajectory::new(t, t + duration, &e0, &ed0, &[0.0; 6], &[0.0; 6], &[0.0; 6], &[0.0; 6], AfterEnd::Hold)
            }
        }
        .expect("duration >= min_duration > 0");
        Plan { poly, kind, tau0: si.t, from_q: *q, from_qd: *qd }
    }

    /// The next supervisor state and the output for the inputs at `t` (see the module docs).
    pub fn update(&self, s: &SupervisorState, t: f64, q: &[f64; 6], qd: &[f64; 6], phase: i32, step: i32) -> (SupervisorState, HybridOutput) {
        let (nearest, distance) = self.cycle.nearest(q);
        let left = distance > self.settings.c;
        let new_step = s.step != Some(step);
        let mut next = SupervisorState { step: Some(step), ..*s };
        match Phase::from_plant(phase) {
            Some(_) => {
                let keep = matches!(s.mode, Mode::Hinf(_)) && !new_step;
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
        let pd = |rho_clamped| HybridOutput { tau: self.walking.torques(q, qd, phase), mode: modes::PD_GRAVITY, distance, nearest, rho_clamped };
        let out = match (&next.mode, Phase::from_plant(phase)) {
            (Mode::Hinf(plan), Some(ph)) => match self.hinf_torques(plan, ph, t, q, qd) {
                Some((tau, rho_clamped)) => HybridOutput { tau, mode: modes::H_INFINITY, distance, nearest, rho_clamped },
                None => pd(true),
            },
            _ => pd(false),
        };
        (next, out)
    }

    /// The H-infinity torques tracking `reference` at `t` (`None` if the gain cannot be
    /// evaluated, which a design accepted by [`crate::hinf::HinfGain::new`] excludes).
    pub fn hinf_torques(&self, plan: &Plan, phase: Phase, t: f64, q: &[f64; 6], qd: &[f64; 6]) -> Option<([f64; 6], bool)> {
        let r = plan.eval(t, &self.cycle);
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
        HybridController::new(ControllerParams::default(), HybridParams::default(), Arc::new(schedule(0.05)), Arc::new(synthetic()))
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
        let h = controller();
        let mut q = [0.3; 6];
        q[2] += 0.2; // d = 0.2 > C
        let qd = [0.5; 6];
        let (s, out) = h.update(&SupervisorState::default(), 2.0, &q, &qd, 2, 0);
        assert_eq!(out.mode, modes::H_INFINITY);
        assert_eq!(s.switches, 1);
        let Mode::Hinf(r) = s.mode else { panic!("not H-infinity") };
        let ev = |t| r.eval(t, &h.cycle);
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
            let p = r.eval(0.05, &h.cycle);
            let x = error_state(&q, &qd, &p.q, &p.qd);
            let (u, _) = h.gains.for_phase(phase).input(&x).unwrap();
            let want = (crate::lpv::a_matrix(&model, phase, &q, &qd) * x + crate::lpv::b_matrix() * u).fixed_rows::<5>(0).into_owned();
            let got = active(&acc.qdd) - active(&p.qdd);
            assert!((want - got).amax() < 1e-8, "{phase:?}: {want} vs {got}");
        }
    }
}
