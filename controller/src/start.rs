//! The start from rest (section 4.2): the hybrid supervisor's start mode, a law of double support
//! that moves the weight onto the front foot and lifts the rear one. **Beyond the paper**, whose
//! single-support model has no double support and whose laws cannot start (docs/results.md,
//! sections 5.1 and 6).
//!
//! **Labels.** The law needs the *rear* foot as the stance foot (the base of `q`) and the front foot
//! as the other foot, the other knee straight and locked (the plant's phase 4): the section 4.2
//! pose relabelled by eq. 13-14 ([`plant::impact::relabel`]; the same physical state). The rear
//! foot then leaves the ground as the stance foot, and the plant swaps the legs at its lift-off
//! (`LegSwap`): the front foot becomes the stance foot (flat) and the rear leg swings with its
//! knee free, as after a ground collision. With the paper's labels (the front foot as the stance
//! foot) the rear leg would leave the ground with its knee locked, and the model's bilateral knee
//! lock keeps it straight until the next collision.
//!
//! **The design** in the contact set [`START_SET`] (the rear foot on its toe, the front foot flat,
//! the front knee locked: a four-bar linkage with one degree of freedom plus the torso). At a state
//! `(q, qd)` the accelerations and contact forces of that set are affine in the torques
//! ([`plant::multicontact::dynamics`], assembled from six evaluations on the controller's model
//! copy, as [`plant::multicontact::static_torques`] does at rest). Four torques (`tau2`, `tau3`,
//! `tau4`, `tau6`) meet four linear conditions exactly:
//!
//! 1. the rear toe's normal force `N_r = N_r*(t)`, a schedule: from its value at rest (`n0`, the
//!    latched state with no acceleration) up to `push` times the weight over `rise` s (the centre of
//!    pressure of the whole robot moves back to the rear toe, so the centre of mass accelerates
//!    forward: the rear heel rises and the four-bar carries the hip forward), held `hold` s, then down
//!    to `-0.05` of the weight over `unload` s (the weight goes onto the front foot), each ramp a
//!    quintic smoothstep (zero rate and curvature at its ends);
//! 2. the torso's absolute angle `q1 + q2 + q3` tracks a smoothstep from its latched value to that
//!    value plus `torso` over the schedule's duration, with the gains `kp`, `kd` (computed torque);
//! 3. the front foot's centre of pressure at `cop` (m from its heel), written linearly
//!    (`(l - c) n_toe - c n_heel = 0`, as the statics do);
//! 4. the squeeze of the feet along the ground (which moves no normal force) puts both feet at the
//!    same friction ratio `|F_t| / N`, the least that the total force allows.
//!
//! The knee torque `tau5` only loads the lock; it is set so that the lock pushes the knee toward
//! flexion by `knee_bias` N m, which frees the knee at the swap (the plant's start-of-step rule).
//! The rear heel leaves the ground by itself in the first milliseconds (its force, zero at rest
//! with this design, turns to a pull). The four-bar angle `q1` is not prescribed: it follows from
//! the schedule of forces.
//!
//! **Hand-over** ([`StartLaw::handover`]). At the first communication point where the schedule
//! `N_r*(t)` is below `release` times the weight, the law outputs the torques of the walking law
//! (PD + gravity compensation) for the *relabelled* state, changed by the least amount (Euclidean)
//! that makes them pull the rear toe by `pull` N in the current labels: the plant's lift-off guard
//! is violated at the entry of the next interval, the legs swap at that communication point, and
//! the torque held over the interval is the one meant for the new labels (a swap inside an interval
//! would hold the double-support torques, in the wrong labels, until the next point: measured, the
//! front foot then rocks onto its heel and the walk scuffs). The supervisor keeps the walking law
//! for that first step ([`crate::hybrid`]).
//!
//! What is checked: the contact forces of the design are returned ([`StartOutput::forces`]); the
//! experiment (`analysis::experiment::zero_velocity`) and its tests check the plant's own forces
//! during the start (positive normal forces, friction cone).

use nalgebra::{Matrix4, Vector4};
use plant::dynamics::Model;
use plant::multicontact::{dynamics, floating, ContactForces, ContactPoint, ContactSet, Dynamics};
use plant::params::{ParamError, Params};

use crate::params::ControllerParams;

/// The contact set the start law is designed in: the rear (stance) foot on its toe, the front
/// (other) foot flat.
pub const START_SET: ContactSet = ContactSet(0b1110);

/// Rear toe normal force at the end of the unload ramp, fraction of the weight (a pull: the toe lifts
/// before the ramp ends).
pub const UNLOAD_END: f64 = -0.05;

/// Largest rate (rad/s) of a state that counts as at rest for the start mode.
pub const REST_TOL: f64 = 1e-6;

/// Settings of the start law (FMU parameters `start_*`, `Kp_start`, `Kd_start`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartParams {
    /// The supervisor starts in the start mode from rest in double support (`start`).
    pub enabled: bool,
    /// Rear toe normal force during the push, fraction of the weight (`start_push`).
    pub push: f64,
    /// Ramp-up time of the push, s (`start_rise`).
    pub rise: f64,
    /// Time the push is held, s (`start_hold`).
    pub hold: f64,
    /// Ramp-down time of the rear toe's force, s (`start_unload`).
    pub unload: f64,
    /// Front foot's centre of pressure, m from its heel (`start_cop`).
    pub cop: f64,
    /// Change of the torso's absolute angle over the start, rad (`start_torso`).
    pub torso: f64,
    /// Torso tracking gains, 1/s^2 and 1/s (`Kp_start`, `Kd_start`).
    pub kp: f64,
    pub kd: f64,
    /// Lock force pushing the front knee toward flexion, N m (`start_knee_bias`).
    pub knee_bias: f64,
    /// Hand over when the schedule's rear toe force is below this fraction of the weight
    /// (`start_release`).
    pub release: f64,
    /// Pull on the rear toe of the hand-over torques, fraction of the weight (`start_pull`).
    pub pull: f64,
}

impl Default for StartParams {
    fn default() -> Self {
        StartParams {
            enabled: true,
            push: 0.9,
            rise: 0.2,
            hold: 0.2,
            unload: 0.06,
            cop: 0.03,
            torso: 0.0,
            kp: 100.0,
            kd: 20.0,
            knee_bias: 2.0,
            release: 0.025,
            pull: 0.0125,
        }
    }
}

/// The start law's Real parameters as FMU variables, in the variable table's order: `(name, unit,
/// description)`; [`StartParams::values`] and [`StartParams::value_mut`] read and write them by index.
pub const PARAMETERS: [(&str, &str, &str); 11] = [
    ("start_push", "1", "Start mode (law 2): the rear toe's normal force during the push, as a fraction of the weight (0 to 1): the centre of pressure moves back to the rear toe and the centre of mass accelerates forward"),
    ("start_rise", "s", "Start mode (law 2): time over which the rear toe's normal force rises from its value at rest to start_push times the weight (quintic smoothstep)"),
    ("start_hold", "s", "Start mode (law 2): time the push is held"),
    ("start_unload", "s", "Start mode (law 2): time over which the rear toe's normal force goes from start_push to -0.05 times the weight (the weight onto the front foot; the hand-over comes first, at start_release)"),
    ("start_cop", "m", "Start mode (law 2): the front foot's centre of pressure during the start, from its heel (0 to the foot's length)"),
    ("start_torso", "rad", "Start mode (law 2): change of the torso's absolute angle over the start (quintic smoothstep over start_rise + start_hold + start_unload; -1 to 1)"),
    ("Kp_start", "1/s2", "Start mode (law 2): proportional gain of the torso's tracking (computed torque: acceleration per rad of error)"),
    ("Kd_start", "1/s", "Start mode (law 2): derivative gain of the torso's tracking"),
    ("start_knee_bias", "N.m", "Start mode (law 2): the front knee's torque is chosen so that its lock pushes it toward flexion by this much, so that the knee comes free at the legs' swap"),
    ("start_release", "1", "Start mode (law 2): hand over at the first communication point where the scheduled rear toe force is below this fraction of the weight (0 to 1)"),
    ("start_pull", "1", "Start mode (law 2): the hand-over torques (the walking law's for the relabelled state, changed least) pull the rear toe by this fraction of the weight, so that the legs swap at that communication point (0 to 1)"),
];

impl StartParams {
    /// The values of [`PARAMETERS`], in order.
    pub fn values(&self) -> [f64; 11] {
        [
            self.push,
            self.rise,
            self.hold,
            self.unload,
            self.cop,
            self.torso,
            self.kp,
            self.kd,
            self.knee_bias,
            self.release,
            self.pull,
        ]
    }

    /// The parameter `i` of [`PARAMETERS`] (`i < 11`, else the last).
    pub fn value_mut(&mut self, i: usize) -> &mut f64 {
        match i {
            0 => &mut self.push,
            1 => &mut self.rise,
            2 => &mut self.hold,
            3 => &mut self.unload,
            4 => &mut self.cop,
            5 => &mut self.torso,
            6 => &mut self.kp,
            7 => &mut self.kd,
            8 => &mut self.knee_bias,
            9 => &mut self.release,
            _ => &mut self.pull,
        }
    }

    /// The settings with these values of [`PARAMETERS`] (and `enabled`).
    pub fn from_values(enabled: bool, v: [f64; 11]) -> Self {
        let mut p = StartParams { enabled, ..StartParams::default() };
        for (i, x) in v.into_iter().enumerate() {
            *p.value_mut(i) = x;
        }
        p
    }

    /// Every value finite and in range; the error names the FMU variable.
    pub fn validate(&self, foot: f64) -> Result<(), ParamError> {
        let checks: [(&str, f64, f64, f64); 11] = [
            ("start_push", self.push, 0.0, 1.0),
            ("start_rise", self.rise, 1e-3, 10.0),
            ("start_hold", self.hold, 0.0, 10.0),
            ("start_unload", self.unload, 1e-3, 10.0),
            ("start_cop", self.cop, 0.0, foot),
            ("start_torso", self.torso, -1.0, 1.0),
            ("Kp_start", self.kp, 0.0, f64::MAX),
            ("Kd_start", self.kd, 0.0, f64::MAX),
            ("start_knee_bias", self.knee_bias, 0.0, f64::MAX),
            ("start_release", self.release, 0.0, 1.0),
            ("start_pull", self.pull, 0.0, 1.0),
        ];
        for (name, v, lo, hi) in checks {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err(ParamError::new(name, &format!("must be finite and in [{lo}, {hi}] (got {v})")));
            }
        }
        Ok(())
    }

    /// Duration of the schedule (`rise + hold + unload`), s.
    pub fn duration(&self) -> f64 {
        self.rise + self.hold + self.unload
    }
}

/// What the start latched at its first call.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartOrigin {
    /// Time of the first call, s.
    pub t0: f64,
    /// The torso's absolute angle then, rad.
    pub theta3: f64,
    /// The rear toe's normal force at rest then, N.
    pub n0: f64,
}

/// The output of one evaluation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartOutput {
    /// Joint torques, `tau[0] = 0`.
    pub tau: [f64; 6],
    /// The contact forces the design gives in [`START_SET`] at the state.
    pub forces: ContactForces,
}

/// Quintic smoothstep on `[0, 1]` and its first two derivatives.
fn smooth(s: f64) -> (f64, f64, f64) {
    if s <= 0.0 {
        return (0.0, 0.0, 0.0);
    }
    if s >= 1.0 {
        return (1.0, 0.0, 0.0);
    }
    (
        s * s * s * (10.0 - 15.0 * s + 6.0 * s * s),
        30.0 * s * s * (1.0 - s) * (1.0 - s),
        60.0 * s * (1.0 - s) * (1.0 - 2.0 * s),
    )
}

/// The four conditions' left-hand sides at a dynamics result (see the module docs).
fn conditions(d: &Dynamics, rear_normal_row: bool, l: f64, c: f64) -> Vector4<f64> {
    let n = |cp: ContactPoint| d.forces.point[cp as usize][1];
    Vector4::new(
        if rear_normal_row { n(ContactPoint::StanceToe) } else { d.qdd[0] },
        d.qdd[0] + d.qdd[1] + d.qdd[2],
        (l - c) * n(ContactPoint::OtherToe) - c * n(ContactPoint::OtherHeel),
        d.forces.point[ContactPoint::StanceToe as usize][0],
    )
}

/// The start law on the controller's model copy.
#[derive(Clone, Debug)]
pub struct StartLaw {
    pub params: StartParams,
    model: Model,
}

impl PartialEq for StartLaw {
    fn eq(&self, o: &Self) -> bool {
        self.params == o.params && self.model.params == o.model.params
    }
}

impl StartLaw {
    /// The law for the controller's parameters (its model copy on the slope `phi`).
    pub fn new(ctrl: &ControllerParams, params: StartParams) -> Self {
        StartLaw { params, model: Model::new(&Params { phi: ctrl.phi, ..ctrl.model.clone() }) }
    }

    /// The weight's component normal to the slope, N.
    pub fn weight(&self) -> f64 {
        self.model.mtot * self.model.params.g0 * self.model.params.phi.cos()
    }

    /// Whether the start mode applies at `(q, qd)`: at rest (every rate within [`REST_TOL`]), in
    /// double support (`phase` 4 or 5), with the other foot ahead of the stance foot (its heel at
    /// `y > 0` from the stance toe).
    pub fn applies(&self, q: &[f64; 6], qd: &[f64; 6], phase: i32) -> bool {
        let (x, xd) = floating(q, qd);
        let heel = plant::multicontact::point_kin(&self.model.params, &x, &xd, ContactPoint::OtherHeel);
        (phase == crate::phase::DOUBLE_KNEE_LOCKED || phase == crate::phase::DOUBLE_KNEE_FREE)
            && qd.iter().all(|v| v.abs() <= REST_TOL)
            && heel.pos[0] > 0.0
    }

    /// The designed rear toe normal force at `t`, N.
    pub fn rear_normal(&self, o: &StartOrigin, t: f64) -> f64 {
        let p = &self.params;
        let w = self.weight();
        let s = t - o.t0;
        let up = smooth(s / p.rise).0;
        let down = smooth((s - p.rise - p.hold) / p.unload).0;
        o.n0 + (p.push * w - o.n0) * up + (UNLOAD_END - p.push) * w * down
    }

    /// The torso's designed absolute angle, rate and acceleration at `t`.
    pub fn torso_reference(&self, o: &StartOrigin, t: f64) -> (f64, f64, f64) {
        let dur = self.params.duration();
        let (s, sd, sdd) = smooth((t - o.t0) / dur);
        let a = self.params.torso;
        (o.theta3 + a * s, a * sd / dur, a * sdd / (dur * dur))
    }

    /// Solves the four conditions at `(q, qd)` with the first one `rear` (`Some(N)`: the rear toe's
    /// normal force; `None`: no acceleration of `q1`) and the torso acceleration `a3`.
    fn solve(&self, q: &[f64; 6], qd: &[f64; 6], rear: Option<f64>, a3: f64) -> Option<StartOutput> {
        let p = &self.params;
        let (x, xd) = floating(q, qd);
        let eval = |tau: &[f64; 6]| dynamics(&self.model, START_SET, &x, &xd, tau, &[0.0; 6], true);
        let l = self.model.params.l[5];
        let row = |d: &Dynamics| conditions(d, rear.is_some(), l, p.cop);
        let base = eval(&[0.0; 6])?;
        let v0 = row(&base);
        let cols = [1usize, 2, 3, 5];
        let mut a = Matrix4::zeros();
        for (j, &k) in cols.iter().enumerate() {
            let mut e = [0.0; 6];
            e[k] = 1.0;
            a.set_column(j, &(row(&eval(&e)?) - v0));
        }
        let lu = a.lu();
        let solve = |ft_rear: f64| -> Option<[f64; 6]> {
            let u = lu.solve(&(Vector4::new(rear.unwrap_or(0.0), a3, 0.0, ft_rear) - v0))?;
            let mut tau = [0.0; 6];
            for (j, &k) in cols.iter().enumerate() {
                tau[k] = u[j];
            }
            tau.iter().all(|v| v.is_finite()).then_some(tau)
        };
        // the squeeze moves only the tangential forces: solve once, then share the total
        let d0 = eval(&solve(0.0)?)?;
        let (ft, n) = (d0.forces.foot[0][0] + d0.forces.foot[1][0], d0.forces.foot[0][1] + d0.forces.foot[1][1]);
        let nr = d0.forces.point[ContactPoint::StanceToe as usize][1];
        let mut tau = solve(if n != 0.0 { ft * nr / n } else { 0.0 })?;
        // the knee torque only loads the lock
        let d = eval(&tau)?;
        let mut e5 = tau;
        e5[4] += 1.0;
        let dk = eval(&e5)?.forces.knee - d.forces.knee;
        if dk.abs() < 1e-12 {
            return None;
        }
        tau[4] = (p.knee_bias - d.forces.knee) / dk;
        let d = eval(&tau)?;
        Some(StartOutput { tau, forces: d.forces })
    }

    /// What the start latches at `t` and the rest state `q`.
    pub fn latch(&self, t: f64, q: &[f64; 6]) -> Option<StartOrigin> {
        let out = self.solve(q, &[0.0; 6], None, 0.0)?;
        let n0 = out.forces.point[ContactPoint::StanceToe as usize][1];
        Some(StartOrigin { t0: t, theta3: q[0] + q[1] + q[2], n0 })
    }

    /// Whether the schedule is over at `t`: the hand-over point ([`StartParams::release`]).
    pub fn released(&self, o: &StartOrigin, t: f64) -> bool {
        t - o.t0 > self.params.rise && self.rear_normal(o, t) < self.params.release * self.weight()
    }

    /// The design's torques at `t` and `(q, qd)` (see the module docs); `None` if the conditions
    /// have no solution (a singular pose).
    pub fn torques(&self, o: &StartOrigin, t: f64, q: &[f64; 6], qd: &[f64; 6]) -> Option<StartOutput> {
        let p = &self.params;
        let (r, rd, rdd) = self.torso_reference(o, t);
        let a3 = rdd + p.kp * (r - (q[0] + q[1] + q[2])) + p.kd * (rd - (qd[0] + qd[1] + qd[2]));
        self.solve(q, qd, Some(self.rear_normal(o, t)), a3)
    }

    /// `tau_new` moved by the least change onto the torques that, applied at `(q, qd)` in
    /// [`START_SET`], pull the rear toe by at least [`StartParams::pull`] times the weight (so
    /// that it lifts at once and the legs swap).
    pub fn handover(&self, q: &[f64; 6], qd: &[f64; 6], tau_new: &[f64; 6]) -> Option<[f64; 6]> {
        let (x, xd) = floating(q, qd);
        let nr = |tau: &[f64; 6]| {
            dynamics(&self.model, START_SET, &x, &xd, tau, &[0.0; 6], true)
                .map(|d| d.forces.point[ContactPoint::StanceToe as usize][1])
        };
        let mut tau = *tau_new;
        tau[0] = 0.0;
        let n0 = nr(&tau)?;
        let mut g = [0.0; 6];
        for k in 1..6 {
            let mut e = tau;
            e[k] += 1.0;
            g[k] = nr(&e)? - n0;
        }
        let gg: f64 = g.iter().map(|v| v * v).sum();
        let excess = (n0 + self.params.pull * self.weight()).max(0.0);
        if gg < 1e-24 {
            return (excess == 0.0).then_some(tau);
        }
        Some(std::array::from_fn(|k| tau[k] - excess * g[k] / gg))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// The section 4.2 pose with the rear foot as the stance foot (the start's labels).
    fn rest() -> [f64; 6] {
        let q = [PI, -1.3, -0.6, -2.0 * (PI - 1.3), 0.0, PI - 1.3];
        plant::impact::relabel(&q, &[0.0; 6]).0
    }

    fn law() -> StartLaw {
        StartLaw::new(&ControllerParams::default(), StartParams::default())
    }

    fn forces(l: &StartLaw, q: &[f64; 6], qd: &[f64; 6], tau: &[f64; 6]) -> Dynamics {
        let (x, xd) = floating(q, qd);
        dynamics(&l.model, START_SET, &x, &xd, tau, &[0.0; 6], true).unwrap()
    }

    #[test]
    fn it_applies_at_rest_with_the_rear_foot_as_the_stance_foot_only() {
        let l = law();
        let q = rest();
        assert!(l.applies(&q, &[0.0; 6], crate::phase::DOUBLE_KNEE_LOCKED));
        // the paper's labels: the other foot is behind
        assert!(!l.applies(&[PI, -1.3, -0.6, -2.0 * (PI - 1.3), 0.0, PI - 1.3], &[0.0; 6], 4));
        // moving, or in single support
        assert!(!l.applies(&q, &[0.0, 0.0, 1e-3, 0.0, 0.0, 0.0], 4));
        assert!(!l.applies(&q, &[0.0; 6], crate::phase::FLAT));
    }

    #[test]
    fn the_design_meets_its_four_conditions_and_the_knee_bias() {
        let l = law();
        let p = l.params;
        let q = rest();
        let o = l.latch(0.25, &q).unwrap();
        let w = l.weight();
        // at rest, part of the weight on each foot
        assert!(o.n0 > 0.2 * w && o.n0 < 0.8 * w, "{o:?}");
        // mid-push, on a moving state: the conditions hold on the model
        let qd = [-0.4, 0.3, 0.1, -0.2, 0.0, 0.05];
        for t in [0.25, 0.3, 0.5, 0.7] {
            let out = l.torques(&o, t, &q, &qd).unwrap();
            let d = forces(&l, &q, &qd, &out.tau);
            let f = &d.forces;
            assert_eq!(out.tau[0], 0.0);
            let nr = f.point[ContactPoint::StanceToe as usize];
            assert!((nr[1] - l.rear_normal(&o, t)).abs() < 1e-7, "{t}: {nr:?}");
            assert!((f.cop[1] - p.cop).abs() < 1e-9, "{t}: {f:?}");
            // the same friction ratio at both feet
            assert!((nr[0] / nr[1] - f.foot[1][0] / f.foot[1][1]).abs() < 1e-9, "{t}: {f:?}");
            assert!((f.knee - p.knee_bias).abs() < 1e-7, "{t}: {f:?}");
            let (r, rd, rdd) = l.torso_reference(&o, t);
            let th3 = q[0] + q[1] + q[2];
            let th3d = qd[0] + qd[1] + qd[2];
            let a3 = rdd + p.kp * (r - th3) + p.kd * (rd - th3d);
            assert!((d.qdd[0] + d.qdd[1] + d.qdd[2] - a3).abs() < 1e-7, "{t}");
        }
    }

    #[test]
    fn the_schedule_rises_holds_and_unloads() {
        let l = law();
        let p = l.params;
        let o = StartOrigin { t0: 1.0, theta3: 1.2, n0: 200.0 };
        let w = l.weight();
        assert!((l.rear_normal(&o, 1.0) - 200.0).abs() < 1e-12);
        assert!((l.rear_normal(&o, 1.0 + p.rise) - p.push * w).abs() < 1e-9);
        assert!((l.rear_normal(&o, 1.0 + p.rise + p.hold) - p.push * w).abs() < 1e-9);
        assert!((l.rear_normal(&o, 1.0 + p.duration()) - UNLOAD_END * w).abs() < 1e-9);
        assert!(!l.released(&o, 1.0 + p.rise + p.hold));
        assert!(l.released(&o, 1.0 + p.duration()));
        assert_eq!(l.torso_reference(&o, 1.0), (1.2, 0.0, 0.0));
    }

    #[test]
    fn the_handover_pulls_the_rear_toe_with_the_least_change() {
        let l = law();
        let q = rest();
        let qd = [-0.5, 0.4, 0.0, -0.2, 0.0, 0.1];
        let want = [0.0, 5.0, 20.0, -10.0, 3.0, 1.0];
        let tau = l.handover(&q, &qd, &want).unwrap();
        let nr = |t: &[f64; 6]| forces(&l, &q, &qd, t).forces.point[ContactPoint::StanceToe as usize][1];
        assert!(nr(&want) > 0.0, "{}", nr(&want));
        assert!((nr(&tau) + l.params.pull * l.weight()).abs() < 1e-6, "{}", nr(&tau));
        // the change is along the gradient of the force (the least Euclidean change)
        let dt: Vec<f64> = (0..6).map(|k| tau[k] - want[k]).collect();
        for k in 1..6 {
            let mut e = tau;
            e[k] += 1.0;
            let g = nr(&e) - nr(&tau);
            let mut e1 = tau;
            e1[1] += 1.0;
            let g1 = nr(&e1) - nr(&tau);
            assert!((dt[k] * g1 - dt[1] * g).abs() < 1e-6 * (1.0 + dt[1].abs()), "{k}");
        }
    }

    #[test]
    fn parameters_round_trip_and_are_checked() {
        let p = StartParams::default();
        assert_eq!(StartParams::from_values(true, p.values()), p);
        for (i, (name, _, _)) in PARAMETERS.iter().enumerate() {
            let mut q = p;
            *q.value_mut(i) = f64::NAN;
            assert_eq!(q.validate(0.1).unwrap_err().name, *name);
        }
        assert!(p.validate(0.1).is_ok());
        assert_eq!(StartParams { cop: 0.2, ..p }.validate(0.1).unwrap_err().name, "start_cop");
    }
}
