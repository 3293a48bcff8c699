//! Contact events with several points: a point's lift-off, a touchdown (the impact onto the set the
//! impact rule selects), the knee strike in double support, and the legs' swap (the relabelling of
//! eq. 13-14, with or without an impact).
//!
//! The world position of the chain is kept by its pin: the stance toe at `toe_y` whenever it is on
//! the ground, else the stance heel at `heel_y`.

use crate::dynamics::Model;
use crate::impact;
use crate::kinematics::{self, BodyPoint};
use crate::multicontact::{self, angles, point_kin, ContactForces, ContactPoint, ContactSet, Selection};

use super::domain::{contact_forces, floating_state, mode_accel_of, Mode, ModeAccel};
use super::guards::needs_relabel;
use super::ode::Input;
use super::{Biped, EventKind, Failure, Knee, REST_TOL};

/// A free point within this height of the ground (m) and moving down strikes with the one whose
/// guard fired.
const STRIKE_TOL: f64 = 1e-9;

/// The name of a contact point, for logs.
pub(super) fn point_name(cp: ContactPoint) -> &'static str {
    match cp {
        ContactPoint::StanceHeel => "stance heel",
        ContactPoint::StanceToe => "stance toe",
        ContactPoint::OtherHeel => "other heel",
        ContactPoint::OtherToe => "other toe",
    }
}

/// The other point of the same foot.
fn partner(cp: ContactPoint) -> ContactPoint {
    match cp {
        ContactPoint::StanceHeel => ContactPoint::StanceToe,
        ContactPoint::StanceToe => ContactPoint::StanceHeel,
        ContactPoint::OtherHeel => ContactPoint::OtherToe,
        ContactPoint::OtherToe => ContactPoint::OtherHeel,
    }
}

/// The set without one point.
fn without(set: ContactSet, cp: ContactPoint) -> ContactSet {
    ContactSet(set.0 & !(1 << (cp as u8)))
}

impl Biped {
    /// World position and velocity of the stance toe (the base of `q`): at rest at `(toe_y, 0)`
    /// when it is on the ground, else placed by the stance heel pinned at `(heel_y, 0)`.
    pub fn base_world(&self) -> ([f64; 2], [f64; 2]) {
        let s = &self.state;
        if s.contact.contains(ContactPoint::StanceToe) || !s.contact.contains(ContactPoint::StanceHeel) {
            return ([s.toe_y, 0.0], [0.0, 0.0]);
        }
        let model = self.model();
        let (x, xd) = floating_state(&model, s.contact, &s.q, &s.qd);
        ([s.heel_y + x[0], x[1]], [xd[0], xd[1]])
    }

    /// Every contact force and centre of pressure at the current state for the given inputs.
    pub fn contact_forces(&self, tau: &[f64; 6], d: &[f64; 6]) -> ContactForces {
        let model = self.model();
        let s = &self.state;
        let a = mode_accel_of(&model, self.mode(), &s.q, &s.qd, tau, d);
        contact_forces(&model, self.mode(), &a)
    }

    /// Re-pins the chain for a new set: the stance toe's world position when it joins, the stance
    /// heel's when it becomes the only stance point.
    fn repin(&mut self, model: &Model, new_set: ContactSet) {
        let old = self.state.contact;
        let (base, _) = self.base_world();
        let heel_rel = kinematics::position(&model.params, &self.state.q, BodyPoint::StanceHeel);
        if !old.contains(ContactPoint::StanceToe) {
            // the toe was moving with the heel: its position now
            self.state.toe_y = base[0];
        }
        if !new_set.contains(ContactPoint::StanceToe) && new_set.contains(ContactPoint::StanceHeel) {
            self.state.heel_y = base[0] + heel_rel[0];
        }
    }

    /// A point leaves the ground with no velocity jump. The last point on the ground: the robot
    /// leaves it (a failure); the stance foot's last: the legs swap roles.
    pub(super) fn lift_off(&mut self, model: &Model, input: &mut Input<'_>, cp: ContactPoint) -> Result<(), Failure> {
        let set = without(self.state.contact, cp);
        if set.is_empty() {
            return self.fail(Failure::LiftOff, format!("the {} lost its normal force", point_name(cp)));
        }
        self.repin(model, set);
        self.state.contact = set;
        self.log(
            EventKind::LiftOff,
            format!(
                "the {} left the ground (normal force 0): contact {}/{}",
                point_name(cp),
                set.stance_code(),
                set.other_code()
            ),
        );
        if needs_relabel(set) {
            return self.swap_legs(model, input, None, false);
        }
        Ok(())
    }

    /// The point `cp` (and any other free point at the ground moving down) strikes the ground: the
    /// rigid impact onto the set chosen by [`multicontact::select_impact`].
    pub(super) fn touchdown(&mut self, model: &Model, input: &mut Input<'_>, cp: ContactPoint) -> Result<(), Failure> {
        let before = self.state.contact;
        let (x, xd) = floating_state(model, before, &self.state.q, &self.state.qd);
        let mut striking = ContactSet::of(&[cp]);
        let mut flat_landing = ContactSet::EMPTY;
        let landing = !before.contains(partner(cp));
        for other in ContactPoint::ALL {
            if !before.contains(other) && other != cp {
                let k = point_kin(&model.params, &x, &xd, other);
                if k.pos[1] <= STRIKE_TOL && k.vel[1] < 0.0 {
                    striking = striking.union(ContactSet::of(&[other]));
                } else if landing && other == partner(cp) && k.pos[1] <= model.params.landing_tol {
                    flat_landing = ContactSet::of(&[other]);
                }
            }
        }
        let knee = self.state.knee == Knee::Locked;
        // a flat landing first; if no set qualifies with the other point striking too (it would be
        // pulled), the foot lands on the point that touched
        let mut sel = multicontact::select_impact(model, &x, &xd, before, striking.union(flat_landing), knee);
        if sel.chosen.is_none() && !flat_landing.is_empty() {
            sel = multicontact::select_impact(model, &x, &xd, before, striking, knee);
        } else {
            striking = striking.union(flat_landing);
        }
        self.apply_selection(model, input, before, striking, &sel, "touchdown")
    }

    /// The knee strike outside the paper's single-support sets: the knee locks in an impact that
    /// keeps every point on the ground, as eq. 4 keeps the stance foot in the paper's sets (a pulling
    /// normal impulse there is logged, not checked: over a real impact's duration the weight
    /// outweighs it); a point that is then pulled lifts off at the mode entry.
    pub(super) fn knee_strike_multi(&mut self, model: &Model, _input: &mut Input<'_>) -> Result<(), Failure> {
        let before = self.state.contact;
        self.state.q[4] = 0.0;
        let qd5 = self.state.qd[4];
        let (x, xd) = floating_state(model, before, &self.state.q, &self.state.qd);
        let Some(r) = multicontact::impact(model, &x, &xd, before, true) else {
            return self.fail(Failure::ImpactInfeasible, "singular knee-strike impact".into());
        };
        let mut qd = angles(&r.xd);
        qd[4] = 0.0;
        if before.stance_code() == 3 {
            qd[0] = 0.0;
        }
        self.state.qd = qd;
        self.state.knee = Knee::Locked;
        self.h = 0.0;
        let min_n = before.points().iter().map(|&p| r.impulse.point[p as usize][1]).fold(f64::INFINITY, f64::min);
        self.log(
            EventKind::KneeStrike,
            format!(
                "knee strike (qd5- = {qd5:.4} rad/s, lock impulse {:.4e} N m s) in contact {}/{}, smallest normal impulse {min_n:.4e} N s (logged only), kinetic energy {:.4} -> {:.4} J",
                r.impulse.knee,
                before.stance_code(),
                before.other_code(),
                r.kinetic_before,
                r.kinetic_after
            ),
        );
        Ok(())
    }

    /// Applies the chosen impact of a selection (or fails if none qualified), then relabels if the
    /// stance foot was released.
    fn apply_selection(
        &mut self,
        model: &Model,
        input: &mut Input<'_>,
        before: ContactSet,
        striking: ContactSet,
        sel: &Selection,
        what: &str,
    ) -> Result<(), Failure> {
        let chosen = self.prefer_pushing(model, input, sel);
        let Some(c) = chosen else {
            let detail: Vec<String> = sel
                .candidates
                .iter()
                .map(|c| {
                    format!(
                        "{}/{}: min normal impulse {:.3e} N s, min release velocity {:.3e} m/s",
                        c.set.stance_code(),
                        c.set.other_code(),
                        c.min_normal_impulse,
                        c.min_release_velocity
                    )
                })
                .collect();
            return self
                .fail(Failure::ImpactInfeasible, format!("{what}: no contact set qualifies ({})", detail.join("; ")));
        };
        let r = c.result.as_ref().expect("a qualifying candidate has an impact");
        // a point struck within the flat-landing tolerance but off the ground stays free (at rest
        // normal to the ground: it lands later)
        let (x, _) = floating_state(model, before, &self.state.q, &self.state.qd);
        let mut after = c.set;
        let mut off = Vec::new();
        for p in c.set.points() {
            let z = point_kin(&model.params, &x, &r.xd, p).pos[1];
            if z > STRIKE_TOL {
                after = without(after, p);
                off.push(format!("{} {:.3e} m", point_name(p), z));
            }
        }
        if after.is_empty() {
            return self.fail(Failure::ImpactInfeasible, format!("{what}: no struck point is on the ground"));
        }
        if needs_relabel(after) && self.state.knee != Knee::Locked {
            return self.fail(
                Failure::Scuff,
                format!(
                    "{what}: the stance foot would leave the ground at the impact with the other knee at q5 = {:.4} rad",
                    self.state.q[4]
                ),
            );
        }
        // both points of the new stance foot struck: its sole is at rest (exactly, after the swap)
        let flat_struck = c.set.other_code() == 3;
        let mut qd = angles(&r.xd);
        let mode = Mode { set: after, knee: self.state.knee };
        for (i, v) in qd.iter_mut().enumerate() {
            if mode.held(i) {
                *v = 0.0;
            }
        }
        if after.contains(ContactPoint::StanceHeel) && after.stance_code() == 3 {
            self.state.q[0] = std::f64::consts::PI;
        }
        let struck: Vec<&str> = striking.points().into_iter().map(point_name).collect();
        let msg = format!(
            "{what}{}{}: contact {}/{} -> {}/{}, impulses (stance {:.3}/{:.3}, other {:.3}/{:.3}) N s (tangential/normal), kinetic energy {:.4} -> {:.4} J ({} candidate(s) qualified)",
            if struck.is_empty() { "" } else { " of the " },
            struck.join(" and "),
            before.stance_code(),
            before.other_code(),
            after.stance_code(),
            after.other_code(),
            r.impulse.foot[0][0],
            r.impulse.foot[0][1],
            r.impulse.foot[1][0],
            r.impulse.foot[1][1],
            r.kinetic_before,
            r.kinetic_after,
            sel.qualifying
        ) + &if off.is_empty() { String::new() } else { format!("; struck within landing_tol, left off the ground: {}", off.join(", ")) };
        self.repin(model, after);
        self.state.qd = qd;
        self.state.contact = after;
        self.h = 0.0;
        if needs_relabel(after) {
            return self.swap_legs(model, input, Some(msg), flat_struck);
        }
        self.log(EventKind::Touchdown, msg);
        Ok(())
    }

    /// The candidate to enter: the chosen one (the largest qualifying set) if its normal forces
    /// push at the entry for the current inputs, else the largest qualifying set whose forces do
    /// (a touchdown at almost no speed has almost no impulses, so every candidate qualifies and the
    /// forces decide); the chosen one if none pushes (its pulled points then lift at the entry).
    fn prefer_pushing<'a>(
        &self,
        model: &Model,
        input: &mut Input<'_>,
        sel: &'a Selection,
    ) -> Option<&'a multicontact::Candidate> {
        let chosen = sel.chosen()?;
        let (tau, d) = self.inputs_now(input);
        let band = 1e-9 * model.mtot * model.params.g0;
        // the forces push, and no point left free at the ground (at rest normal to it) accelerates
        // into it: the contact conditions of the set at the entry
        let pushes = |c: &multicontact::Candidate| {
            let Some(r) = &c.result else { return false };
            let q = &self.state.q;
            let qd = angles(&r.xd);
            let mode = Mode { set: c.set, knee: self.state.knee };
            let a = mode_accel_of(model, mode, q, &qd, &tau, &d);
            let f = contact_forces(model, mode, &a);
            if !c.set.points().iter().all(|&p| f.point[p as usize][1] >= -band) {
                return false;
            }
            let (x, xd) = floating_state(model, c.set, q, &qd);
            let xdd = match &a {
                ModeAccel::Multi(Some(dy)) => dy.xdd,
                _ => {
                    let qdd = a.qdd();
                    std::array::from_fn(|i| if i < 2 { 0.0 } else { qdd[i - 2] })
                }
            };
            ContactPoint::ALL.iter().filter(|&&p| !c.set.contains(p)).all(|&p| {
                let k = point_kin(&model.params, &x, &xd, p);
                let at_rest = k.pos[1] <= STRIKE_TOL && k.vel[1] <= REST_TOL;
                let acc = (0..multicontact::NX).map(|j| k.jac[1][j] * xdd[j]).sum::<f64>() + k.jdot_xd[1];
                !at_rest || acc >= -REST_TOL
            })
        };
        if pushes(chosen) {
            return Some(chosen);
        }
        let mut best: Option<&multicontact::Candidate> = None;
        for c in sel.candidates.iter().filter(|c| c.qualifies && !c.set.is_empty()) {
            if best.map_or(true, |b| c.set.len() > b.set.len()) && pushes(c) {
                best = Some(c);
            }
        }
        Some(best.unwrap_or(chosen))
    }

    /// The legs swap roles (eq. 13-14): the other foot becomes the stance foot, a new step. With
    /// `impact` (the impact's account) it is the paper's ground collision, else a lift-off in
    /// double support. The other knee must be locked (the stance leg is rigid). `sole_at_rest`: both
    /// points of the new stance foot were struck, its angular velocity is zero.
    fn swap_legs(
        &mut self,
        model: &Model,
        input: &mut Input<'_>,
        impact: Option<String>,
        sole_at_rest: bool,
    ) -> Result<(), Failure> {
        let set = self.state.contact;
        if self.state.knee != Knee::Locked {
            return self.fail(
                Failure::Scuff,
                format!(
                    "the stance foot left the ground in double support with the other knee at q5 = {:.4} rad",
                    self.state.q[4]
                ),
            );
        }
        let p = &model.params;
        let (base, _) = self.base_world();
        let toe = kinematics::position(p, &self.state.q, BodyPoint::SwingToe);
        let heel = kinematics::position(p, &self.state.q, BodyPoint::SwingHeel);
        let e_before = self.energy();
        let (nq, nqd) = impact::relabel(&self.state.q, &self.state.qd);
        self.state.q = nq;
        self.state.qd = nqd;
        let new_set = ContactSet::from_codes(set.other_code(), 0);
        self.state.contact = new_set;
        self.state.toe_y = base[0] + toe[0];
        self.state.heel_y = base[0] + heel[0];
        if new_set.stance_code() == 3 {
            self.state.q[0] = std::f64::consts::PI;
        }
        if new_set.stance_code() == 3 || sole_at_rest {
            self.state.qd[0] = 0.0;
        }
        self.state.step += 1;
        self.state.knee = Knee::Free;
        self.h = 0.0;
        self.foot_events.clear();
        self.zeno_hold = false;
        let (tau, d) = self.inputs_now(input);
        self.state.knee = self.derive_knee(model, &tau, &d);
        let msg = format!(
            "step {}: legs swapped, step length {:.4} m, energy {:.4} -> {:.4} J, new contact {}/{}, knee {:?}",
            self.state.step,
            toe[0],
            e_before,
            self.energy(),
            new_set.stance_code(),
            new_set.other_code(),
            self.state.knee
        );
        match impact {
            Some(m) => self.log(EventKind::GroundCollision, format!("{m}; {msg}")),
            None => self.log(EventKind::LegSwap, msg),
        }
        Ok(())
    }
}
