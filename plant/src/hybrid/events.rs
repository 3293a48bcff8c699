//! Applying events: the dispatch by the guard list's triggers, failures, events due at a mode
//! entry, and the impacts of the paper's single-support sets (foot rotation, heel strike, knee
//! strike), kept as they were. Contacts with several points (lift-off, touchdown, the legs' swap)
//! are in `contacts`.

use std::f64::consts::PI;

use crate::contact::reaction_force;
use crate::dynamics::{Constraints, Model};
use crate::impact;
use crate::kinematics::BodyPoint;
use crate::multicontact::{ContactPoint, ContactSet};

use super::domain::ModeAccel;
use super::guards::{active_mask, entry_thresholds, zero_band, Guard, Trigger, ENTRY_PRIORITY, GUARD_COUNT};
use super::ode::{join, Input};
use super::{Biped, Event, EventKind, Failure, Knee, FLAT_EPS};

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
        bands: &[f64; GUARD_COUNT],
    ) -> Result<([f64; GUARD_COUNT], ModeAccel), Failure> {
        let thresholds = entry_thresholds(bands);
        // a heel on the ground (toe phase, q1 = pi, not lifting) that the free dynamics would push
        // into the ground is an active heel contact
        if self.state.contact == ContactSet::STANCE_TOE
            && (self.state.q[0] - PI).abs() <= FLAT_EPS
            && self.state.qd[0] >= 0.0
        {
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
            if self.state.qd[0] > 0.0 || held.lambda_foot < -zero_band(model, Guard::LiftStanceHeel) {
                self.state.last_event_time = self.state.t;
                self.heel_contact(model, input)?;
            }
        }
        for _ in 0..16 {
            let y = join(&self.state.q, &self.state.qd);
            let (gv, acc) = self.guard_values_and_accel(model, input, self.state.t, &y);
            let mask = active_mask(self.mode());
            // a heel held at a heel strike without motion (see `heel_contact`) does not lift at
            // this instant's entry: its pending guard decides from the motion
            let held = self.state.t == self.heel_held_at && self.state.contact == ContactSet::STANCE_FLAT;
            let violated = |g: Guard| {
                mask & (1 << g as u16) != 0
                    && gv[g as usize] < -thresholds[g as usize]
                    && !(held && g == Guard::LiftStanceHeel)
            };
            let mut hit = ENTRY_PRIORITY.iter().copied().find(|&g| violated(g));
            if let Some(g) = hit {
                if matches!(g.spec().trigger, Trigger::LiftOff(_)) {
                    // several points pulled: the most pulled one leaves first (relative to its band)
                    hit = ENTRY_PRIORITY
                        .iter()
                        .copied()
                        .filter(|&h| matches!(h.spec().trigger, Trigger::LiftOff(_)) && violated(h))
                        .min_by(|&a, &b| {
                            let ra = gv[a as usize] / bands[a as usize];
                            let rb = gv[b as usize] / bands[b as usize];
                            ra.total_cmp(&rb)
                        });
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

    /// Applies the event of guard `g` at the current state (what its entry in the guard list
    /// triggers; in the paper's single-support sets the foot rotation, the heel strike and the knee
    /// strike keep their handlers).
    pub(super) fn apply_event(&mut self, model: &Model, input: &mut Input<'_>, g: Guard) -> Result<(), Failure> {
        self.state.last_event_time = self.state.t;
        let set = self.state.contact;
        let single = self.mode().single_support().is_some();
        match g.spec().trigger {
            Trigger::Failure(Failure::Slip) => {
                let (tau, d) = self.inputs_now(input);
                let f = self.contact_forces(&tau, &d);
                let foot = if g == Guard::SlipOther { 1 } else { 0 };
                let [t, n] = f.foot[foot];
                let which = if foot == 0 { "stance" } else { "other" };
                self.fail(
                    Failure::Slip,
                    format!("{which} foot: |F_t| = {:.3} N > mu F_n = {:.3} N", t.abs(), model.params.mu * n),
                )
            }
            Trigger::Failure(f) => {
                let what = match g {
                    Guard::Hip => format!(
                        "hip height {:.4} m below fall_height {}",
                        self.point_position(BodyPoint::Hip)[1],
                        model.params.fall_height
                    ),
                    Guard::TorsoTop => "torso top reached the ground".into(),
                    _ => "other knee reached the ground".into(),
                };
                self.fail(f, what)
            }
            Trigger::LiftOff(ContactPoint::StanceHeel) if set == ContactSet::STANCE_FLAT => {
                self.state.contact = ContactSet::STANCE_TOE;
                self.zeno_hold = false;
                self.note_foot_event();
                self.log(
                    EventKind::FootRotation,
                    "FRI passed the toe: stance foot starts rotating about the toe".into(),
                );
                Ok(())
            }
            Trigger::LiftOff(p) => self.lift_off(model, input, p),
            Trigger::Touchdown(ContactPoint::StanceHeel) if set == ContactSet::STANCE_TOE => {
                self.heel_contact(model, input)
            }
            Trigger::Touchdown(p) => self.touchdown(model, input, p),
            Trigger::KneeStrike if single => self.knee_strike(model, input),
            Trigger::KneeStrike => self.knee_strike_multi(model, input),
        }
    }

    /// Records a foot event (rotation or heel strike) for the Zeno guard: the foot events of the
    /// last millisecond.
    pub(super) fn note_foot_event(&mut self) {
        let t = self.state.t;
        self.foot_events.retain(|&te| t - te < 1e-3);
        self.foot_events.push(t);
    }

    /// Heel strike: the stance heel reaches the ground (inelastic impact); then the foot stays flat
    /// or, if the FRI is ahead of the toe, keeps rotating (`qd1 = 0`), unless the heel did not move
    /// since the rotation began (then flat, its lift-off decided by the motion); a held-flat foot
    /// once the foot events of the last millisecond pile up (Zeno guard).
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
        let eps = zero_band(model, Guard::LiftStanceHeel);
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
            // the toe's force is negative: it leaves the ground at the entry of the flat mode
            self.state.contact = ContactSet::STANCE_FLAT;
            self.log(EventKind::HeelContact, format!("{msg}; FRI behind the heel: the toe lifts"));
            return Ok(());
        }
        if lam > eps && !self.zeno_hold && qd1 == 0.0 {
            // the heel strikes where the toe rotation began, with no motion in between: the FRI is
            // ahead of the toe, but the motion brought the heel straight back (a rotation too short
            // and small to resolve). Rotating again would repeat this at the same time: the foot is
            // flat, and its heel's lift-off guard enters pending, so that the motion decides
            self.state.contact = ContactSet::STANCE_FLAT;
            self.heel_held_at = self.state.t;
            self.log(
                EventKind::HeelContact,
                format!("{msg}; FRI ahead of the toe, but the heel came straight back: foot flat, the motion decides its lift-off"),
            );
        } else if lam > eps && !self.zeno_hold {
            self.state.contact = ContactSet::STANCE_TOE;
            self.log(
                EventKind::HeelContact,
                format!("{msg}; FRI ahead of the toe: stays in toe rotation with qd1 = 0"),
            );
        } else {
            self.state.contact = ContactSet::STANCE_FLAT;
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
        let flat = s.contact == ContactSet::STANCE_FLAT;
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
                self.state.contact = ContactSet::STANCE_TOE;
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
}

/// The foot length `l1` (heel to toe), m: the flat-foot FRI must lie in `[-l1, 0]`.
fn foot_length(model: &Model) -> f64 {
    model.params.l[0]
}
