//! Applying events: failures, foot rotation, heel, knee and ground impacts, events due at entry.
//!
//! The ground impact relabels the legs (a new step); a mode entry first applies the events whose
//! guards are already violated there.

use std::f64::consts::PI;

use crate::contact::reaction_force;
use crate::dynamics::{Accel, Constraints, Model};
use crate::impact;
use crate::kinematics::{self, abs_angles, BodyPoint};

use super::guards::{is_geometric, zero_band, Guard, ENTRY_PRIORITY, GUARD_COUNT};
use super::ode::{join, Input};
use super::{Biped, Event, EventKind, Failure, FootContact, Knee, FLAT_EPS, INIT_GEO_TOL};

impl Biped {
    /// Logs an event at the current time.
    pub(super) fn log(&mut self, kind: EventKind, message: String) {
        self.events.push(Event { t: self.state.t, kind, message });
    }

    /// Ends the walk with failure `f` at the current time (logged with `detail`): `Err(f)`.
    pub(super) fn fail(&mut self, f: Failure, detail: String) -> Result<(), Failure> {
        self.state.failure = Some(f);
        self.state.last_event_time = self.state.t;
        self.log(EventKind::Failure(f), format!("{}: {}", f.describe(), detail));
        Err(f)
    }

    /// Handles guards that are already violated at a mode entry (immediate events). Returns the
    /// guard values at the settled state.
    pub(super) fn settle(
        &mut self,
        model: &Model,
        input: &mut Input<'_>,
    ) -> Result<([f64; GUARD_COUNT], Accel), Failure> {
        // a heel on the ground (toe phase, q1 = pi, not lifting) that the free dynamics would push
        // into the ground is an active heel contact
        if self.state.foot == FootContact::Toe && (self.state.q[0] - PI).abs() <= FLAT_EPS && self.state.qd[0] >= 0.0 {
            let (tau, d) = self.inputs_now(input);
            let held = model.accel(
                &self.state.q,
                &self.state.qd,
                &tau,
                &d,
                Constraints { foot: true, knee: self.state.knee == Knee::Locked },
            );
            // clearly pressed (the holding moment is below the zero band); inside the band the
            // pending heel-contact guard decides from the motion
            if self.state.qd[0] > 0.0 || held.lambda_foot < -zero_band(model, Guard::FootRotation) {
                self.state.last_event_time = self.state.t;
                self.heel_contact(model, input)?;
            }
        }
        for _ in 0..16 {
            let y = join(&self.state.q, &self.state.qd);
            let (gv, acc) = self.guard_values_and_accel(model, input, self.state.t, &y);
            let mut hit = None;
            for &g in ENTRY_PRIORITY.iter() {
                let thr = if is_geometric(g) { INIT_GEO_TOL } else { zero_band(model, g) };
                if self.guard_active(g) && gv[g as usize] < -thr {
                    hit = Some(g);
                    break;
                }
            }
            match hit {
                None => return Ok((gv, acc)),
                Some(g) => self.apply_event(model, input, g)?,
            }
        }
        let y = join(&self.state.q, &self.state.qd);
        Ok(self.guard_values_and_accel(model, input, self.state.t, &y))
    }

    /// The inputs at the current state.
    pub(super) fn inputs_now(&self, input: &mut Input<'_>) -> ([f64; 6], [f64; 6]) {
        let (tau, d) = input(self.state.t, &self.state.q, &self.state.qd);
        (tau, d)
    }

    /// Applies the event of guard `g` at the current state.
    pub(super) fn apply_event(&mut self, model: &Model, input: &mut Input<'_>, g: Guard) -> Result<(), Failure> {
        let t = self.state.t;
        self.state.last_event_time = t;
        let p = model.params.clone();
        match g {
            Guard::Hip => {
                let z = self.point_position(BodyPoint::Hip)[1];
                self.fail(Failure::Fall, format!("hip height {z:.4} m below fall_height {}", p.fall_height))
            }
            Guard::TorsoTop => self.fail(Failure::Fall, "torso top reached the ground".into()),
            Guard::SwingKnee => self.fail(Failure::Fall, "swing knee reached the ground".into()),
            Guard::LiftOff => self.fail(Failure::LiftOff, "normal force reached 0".into()),
            Guard::Slip => {
                let (tau, d) = self.inputs_now(input);
                let r = self.ground_reaction(&tau, &d);
                self.fail(Failure::Slip, format!("|F_t| = {:.3} N > mu F_n = {:.3} N", r.f_t.abs(), p.mu * r.f_n))
            }
            Guard::HeelRotation => self.fail(Failure::HeelRotation, "FRI behind the heel".into()),
            Guard::FootRotation => {
                self.state.foot = FootContact::Toe;
                self.zeno_hold = false;
                self.note_foot_event();
                self.log(
                    EventKind::FootRotation,
                    "FRI passed the toe: stance foot starts rotating about the toe".into(),
                );
                Ok(())
            }
            Guard::HeelContact => self.heel_contact(model, input),
            Guard::KneeStrike => self.knee_strike(model, input),
            Guard::SwingHeel | Guard::SwingToe => {
                let which = if g == Guard::SwingHeel { "heel" } else { "toe" };
                if self.state.knee == Knee::Free {
                    return self.fail(Failure::Scuff, format!("swing {which} touched the ground with the knee free"));
                }
                let toe = kinematics::position(&p, &self.state.q, BodyPoint::SwingToe);
                if toe[0] <= 0.0 {
                    return self.fail(
                        Failure::Scuff,
                        format!("swing {which} touched the ground behind the stance toe (y = {:.4} m)", toe[0]),
                    );
                }
                let th6 = abs_angles(&self.state.q)[5];
                if impact::wrap_pi(th6) > 0.0 {
                    return self.fail(
                        Failure::HeelFirstContact,
                        format!("swing foot angle theta6 = {:.4} rad > 0", impact::wrap_pi(th6)),
                    );
                }
                self.ground_collision(model, input)
            }
        }
    }

    /// Records a foot event (rotation or heel strike) for the Zeno guard: the foot events of the
    /// last millisecond.
    fn note_foot_event(&mut self) {
        let t = self.state.t;
        self.foot_events.retain(|&te| t - te < 1e-3);
        self.foot_events.push(t);
    }

    /// Heel strike: the stance heel reaches the ground (inelastic impact); then the foot stays flat
    /// or, if the FRI is ahead of the toe, keeps rotating (`qd1 = 0`); a held-flat foot once the
    /// foot events of the last millisecond pile up (Zeno guard).
    fn heel_contact(&mut self, model: &Model, input: &mut Input<'_>) -> Result<(), Failure> {
        let s = &mut self.state;
        s.q[0] = PI;
        let qd1 = s.qd[0];
        let pr = match impact::heel_strike(model, &s.q, &s.qd, s.knee == Knee::Locked) {
            Some(p) => p,
            None => return self.fail(Failure::ImpactInfeasible, "singular heel-strike impact".into()),
        };
        self.state.qd = pr.qd;
        self.state.qd[0] = 0.0;
        self.note_foot_event();
        let (tau, d) = self.inputs_now(input);
        let a = model.accel(
            &self.state.q,
            &self.state.qd,
            &tau,
            &d,
            Constraints { foot: true, knee: self.state.knee == Knee::Locked },
        );
        let f = reaction_force(model, &a);
        let lam = a.lambda_foot;
        let eps = zero_band(model, Guard::FootRotation);
        let zeno = self.foot_events.len() > 50;
        if zeno && !self.zeno_hold {
            self.zeno_hold = true;
        }
        let msg = format!(
            "heel strike (qd1- = {qd1:.4e} rad/s, heel moment impulse {:.4e} N m s, stance normal impulse {:.4e} N s), FRI {:.4} m",
            pr.impulse[0],
            pr.ground[1],
            lam / f[1]
        );
        if lam < -foot_length(model) * f[1] - eps {
            self.log(EventKind::HeelContact, msg);
            return self.fail(Failure::HeelRotation, "FRI behind the heel right after heel strike".into());
        }
        if lam > eps && !self.zeno_hold {
            self.state.foot = FootContact::Toe;
            self.log(
                EventKind::HeelContact,
                format!("{msg}; FRI ahead of the toe: stays in toe rotation with qd1 = 0"),
            );
        } else {
            self.state.foot = FootContact::Flat;
            let z = if self.zeno_hold { " (Zeno guard: held flat)" } else { "" };
            self.log(EventKind::HeelContact, format!("{msg}; foot flat{z}"));
        }
        Ok(())
    }

    /// Knee strike: the swing knee reaches full extension and locks (inelastic impact); with a
    /// flat foot, an impulse that would pull the heel down lifts it instead.
    pub(super) fn knee_strike(&mut self, model: &Model, _input: &mut Input<'_>) -> Result<(), Failure> {
        let s = &mut self.state;
        s.q[4] = 0.0;
        let qd5 = s.qd[4];
        let flat = s.foot == FootContact::Flat;
        let mut pr = match impact::knee_strike(model, &s.q, &s.qd, flat) {
            Some(p) => p,
            None => return self.fail(Failure::ImpactInfeasible, "singular knee-strike impact".into()),
        };
        let mut note = String::new();
        if flat {
            let l1 = model.params.l[0];
            if pr.impulse[0] > 0.0 {
                // the impulse would have to pull the heel down: the heel lifts instead
                pr = match impact::knee_strike(model, &self.state.q, &self.state.qd, false) {
                    Some(p) => p,
                    None => return self.fail(Failure::ImpactInfeasible, "singular knee-strike impact".into()),
                };
                self.state.foot = FootContact::Toe;
                note = "; the impulse lifts the heel: toe rotation".into();
            } else if pr.impulse[0] < -l1 * pr.ground[1] {
                note = "; impulse moment behind the heel (logged only)".into();
            }
        }
        self.state.qd = pr.qd;
        self.state.qd[4] = 0.0;
        self.state.knee = Knee::Locked;
        self.log(
            EventKind::KneeStrike,
            format!("knee strike (qd5- = {qd5:.4} rad/s, lock impulse {:.4e} N m s, stance normal impulse {:.4e} N s){note}", pr.impulse[4], pr.ground[1]),
        );
        Ok(())
    }

    /// Ground collision of the swing foot: feasibility checks, the impact, the relabelling of the
    /// legs (a new step), and the new stance foot's and knee's modes.
    fn ground_collision(&mut self, model: &Model, input: &mut Input<'_>) -> Result<(), Failure> {
        let p = &model.params;
        let (q, qd) = (self.state.q, self.state.qd);
        let col = match impact::ground_collision(model, &q, &qd) {
            Some(c) => c,
            None => return self.fail(Failure::ImpactInfeasible, "singular ground-collision impact".into()),
        };
        let w = model.mtot * p.g0;
        if col.impulse[1] < -1e-12 * w {
            return self.fail(Failure::ImpactInfeasible, format!("negative normal impulse {:.4e} N s", col.impulse[1]));
        }
        if col.old_toe_vz < -1e-9 {
            return self.fail(
                Failure::ImpactInfeasible,
                format!("old stance toe pushed into the ground (vz = {:.3e} m/s)", col.old_toe_vz),
            );
        }
        let heel_z = kinematics::position(p, &q, BodyPoint::StanceHeel)[1];
        if heel_z < 1e-9 && col.old_heel_vz < -1e-9 {
            return self.fail(
                Failure::ImpactInfeasible,
                format!("old stance heel pushed into the ground (vz = {:.3e} m/s)", col.old_heel_vz),
            );
        }
        let toe = kinematics::position(p, &q, BodyPoint::SwingToe);
        let e_before = model.energy(&q, &qd);
        let qdp = [col.xd[2], col.xd[3], col.xd[4], col.xd[5], col.xd[6], col.xd[7]];
        let (nq, mut nqd) = impact::relabel(&q, &qdp);
        // the swing foot's angular velocity is constrained to zero by the impact: make it exact
        nqd[0] = 0.0;
        self.state.q = nq;
        self.state.qd = nqd;
        self.state.toe_y += toe[0];
        self.state.step += 1;
        self.state.knee = Knee::Free;
        self.state.foot = FootContact::Toe;
        self.h = 0.0;
        self.foot_events.clear();
        self.zeno_hold = false;
        let (tau, d) = self.inputs_now(input);
        if (self.state.q[0] - PI).abs() <= FLAT_EPS {
            self.state.foot = self.derive_foot(model, &tau, &d);
        }
        self.state.knee = self.derive_knee(model, &tau, &d);
        let e_after = model.energy(&self.state.q, &self.state.qd);
        let msg = format!(
            "step {} ground collision: step length {:.4} m, impulse (F_t {:.3}, F_n {:.3}) N s, heel/toe normal {:.3}/{:.3} N s, \
             kinetic energy {:.4} -> {:.4} J, energy {:.4} -> {:.4} J (relabelled), new foot {:?}, knee {:?}",
            self.state.step, toe[0], col.impulse[0], col.impulse[1], col.heel_normal, col.toe_normal, col.kinetic_before, col.kinetic_after,
            e_before, e_after, self.state.foot, self.state.knee
        );
        self.log(EventKind::GroundCollision, msg);
        Ok(())
    }
}

/// The foot length `l1` (heel to toe), m: the flat-foot FRI must lie in `[-l1, 0]`.
fn foot_length(model: &Model) -> f64 {
    model.params.l[0]
}
