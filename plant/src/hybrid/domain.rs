//! The continuous modes (contact set x knee) and their dynamics in the paper's coordinates.
//!
//! The state integrated is always `y = [q; qd]`. Every domain has a stance point on the ground
//! (a domain without one is relabelled at once), and that point is the chain's pin: the stance toe
//! (the paper's base, at rest) whenever it is on the ground, else the stance heel (the foot standing
//! on its heel; the toe then moves with `q`). So the base of the floating-base coordinates
//! `x = (y, z, q)` of [`crate::multicontact`] is a function of `q`, `qd` and the pin.
//!
//! * The paper's single-support sets ([`ContactSet::STANCE_FLAT`], [`ContactSet::STANCE_TOE`])
//!   keep today's minimal-coordinate dynamics ([`Model::accel`], the cached terms, the same bits).
//! * Every other set goes through [`multicontact::minimal::dynamics`] (the same results as the
//!   floating-base reference [`multicontact::dynamics`], in the six angles with the pin at rest;
//!   the integrator's right-hand side [`multi_derivative`] evaluates it in place):
//!   double support closes the chain through the other foot's points, held at acceleration level;
//!   the flat stance foot holds `q1` exactly and the locked knee `q5`, as in single support.

use crate::dynamics::{Accel, Constraints, Model};
use crate::kinematics::abs_angles;
use crate::kinematics::{coeffs, point_pos, point_vel, BodyPoint, Trig};
use crate::multicontact::{self, ContactForces, ContactPoint, ContactSet, Dynamics, NX};

use super::Knee;

/// A continuous mode: the points on the ground and the other (swing) knee.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Mode {
    /// The points on the ground.
    pub set: ContactSet,
    /// The other knee.
    pub knee: Knee,
}

impl Mode {
    /// The joint constraints of the paper's single-support sets (`None` for the other sets).
    pub fn single_support(self) -> Option<Constraints> {
        let knee = self.knee == Knee::Locked;
        match self.set {
            ContactSet::STANCE_FLAT => Some(Constraints { foot: true, knee }),
            ContactSet::STANCE_TOE => Some(Constraints { foot: false, knee }),
            _ => None,
        }
    }

    /// Whether coordinate `i` is held (`q1` by a flat stance foot, `q5` by the locked knee).
    pub fn held(self, i: usize) -> bool {
        (i == 0 && self.set.stance_code() == 3) || (i == 4 && self.knee == Knee::Locked)
    }

    /// The plant's `phase` code: 1 stance foot flat, 2 stance foot rotating (on its toe or heel),
    /// 3 single support with the knee locked, 4 double support with the other knee locked, 5 double
    /// support with the other knee free.
    pub fn phase(self) -> i32 {
        match (self.set.is_double_support(), self.knee) {
            (true, Knee::Locked) => 4,
            (true, Knee::Free) => 5,
            (false, Knee::Locked) => 3,
            (false, Knee::Free) if self.set.stance_code() == 3 => 1,
            (false, Knee::Free) => 2,
        }
    }
}

/// The accelerations of a mode at one state, with what the guards need.
#[derive(Clone, Debug)]
pub enum ModeAccel {
    /// The paper's single-support dynamics.
    Single(Accel),
    /// The multi-contact dynamics (`None`: singular or not finite).
    Multi(Option<Dynamics>),
}

impl ModeAccel {
    /// `true` if the accelerations are defined and finite.
    pub fn ok(&self) -> bool {
        match self {
            ModeAccel::Single(a) => a.ok,
            ModeAccel::Multi(d) => d.as_ref().is_some_and(|d| d.qdd.iter().all(|v| v.is_finite())),
        }
    }

    /// The angle accelerations (NaN if not defined).
    pub fn qdd(&self) -> [f64; 6] {
        match self {
            ModeAccel::Single(a) => a.qdd,
            ModeAccel::Multi(Some(d)) => d.qdd,
            ModeAccel::Multi(None) => [f64::NAN; 6],
        }
    }
}

/// The right-hand side from a mode's accelerations (`qd`, `qdd`; zero for the held coordinates,
/// NaN if the accelerations are undefined).
#[inline]
pub fn derivative(a: &ModeAccel, qd: &[f64; 6], mode: Mode, dy: &mut [f64; 12]) {
    derivative_of(a.ok(), &a.qdd(), qd, mode, dy)
}

/// [`derivative`] of [`mode_accel_of`] for a mode other than the paper's two single-support
/// ones, the same values: the multi-contact dynamics evaluated in place
/// ([`multicontact::minimal::dynamics_into`]; the integrator's right-hand side).
#[inline]
pub fn multi_derivative(
    model: &Model,
    mode: Mode,
    q: &[f64; 6],
    qd: &[f64; 6],
    tau: &[f64; 6],
    d: &[f64; 6],
    dy: &mut [f64; 12],
) {
    let mut a = Dynamics::default();
    let ok = multicontact::minimal::dynamics_into(model, mode.set, q, qd, tau, d, mode.knee == Knee::Locked, &mut a)
        && a.qdd.iter().all(|v| v.is_finite());
    derivative_of(ok, &a.qdd, qd, mode, dy)
}

/// The right-hand side `(qd, qdd)` if `ok`, else `(qd, NaN)`; zero for the held coordinates.
#[inline(always)]
fn derivative_of(ok: bool, qdd: &[f64; 6], qd: &[f64; 6], mode: Mode, dy: &mut [f64; 12]) {
    for i in 0..6 {
        dy[i] = qd[i];
        dy[6 + i] = if ok { qdd[i] } else { f64::NAN };
        if mode.held(i) {
            dy[i] = 0.0;
            dy[6 + i] = 0.0;
        }
    }
}

/// Position and velocity of the stance heel relative to the stance toe.
fn stance_heel_rel(model: &Model, t: &Trig, qd: &[f64; 6]) -> ([f64; 2], [f64; 2]) {
    let a = coeffs(&model.params, BodyPoint::StanceHeel);
    (point_pos(&a, t), point_vel(&a, t, &abs_angles(qd)))
}

/// The floating-base state of `(q, qd)` in `set`, the base (stance toe) relative to the pin: at rest
/// at the origin when the stance toe is on the ground; else placed and moving so that the stance
/// heel is at height 0 and at rest.
pub fn floating_state(model: &Model, set: ContactSet, q: &[f64; 6], qd: &[f64; 6]) -> ([f64; NX], [f64; NX]) {
    let (mut x, mut xd) = multicontact::floating(q, qd);
    if !set.contains(ContactPoint::StanceToe) && set.contains(ContactPoint::StanceHeel) {
        let (p, v) = stance_heel_rel(model, &Trig::from_q(q), qd);
        x[0] = -p[0];
        x[1] = -p[1];
        xd[0] = -v[0];
        xd[1] = -v[1];
    }
    (x, xd)
}

/// The accelerations of `mode` at `(q, qd)` for the inputs, without a kept stage.
/// The sets other than the paper's two go through the fast path [`multicontact::minimal::dynamics`]
/// (the reference [`multicontact::dynamics`] within 1e-11, which it calls at singular poses).
pub fn mode_accel_of(
    model: &Model,
    mode: Mode,
    q: &[f64; 6],
    qd: &[f64; 6],
    tau: &[f64; 6],
    d: &[f64; 6],
) -> ModeAccel {
    match mode.single_support() {
        Some(cons) => ModeAccel::Single(model.accel(q, qd, tau, d, cons)),
        None => {
            ModeAccel::Multi(multicontact::minimal::dynamics(model, mode.set, q, qd, tau, d, mode.knee == Knee::Locked))
        }
    }
}

/// The contact forces of a mode's accelerations (single support: from the minimal-coordinate
/// multipliers, the flat foot's split between heel and toe by its moment about the toe).
pub fn contact_forces(model: &Model, mode: Mode, a: &ModeAccel) -> ContactForces {
    match a {
        ModeAccel::Multi(Some(d)) => d.forces,
        ModeAccel::Multi(None) => ContactForces::default(),
        ModeAccel::Single(acc) => {
            let f = crate::contact::reaction_force(model, acc);
            let l = model.params.l[0];
            let mut out = ContactForces::default();
            let (h, t) = (ContactPoint::StanceHeel as usize, ContactPoint::StanceToe as usize);
            if mode.set.stance_code() == 3 {
                // moment about the toe -lambda = l n_heel
                let n_heel = -acc.lambda_foot / l;
                let n_toe = f[1] - n_heel;
                let (sh, st) = if f[1] != 0.0 { (n_heel / f[1], n_toe / f[1]) } else { (0.5, 0.5) };
                out.point[h] = [f[0] * sh, n_heel];
                out.point[t] = [f[0] * st, n_toe];
                // the FRI from the toe is lambda1 / N: the same value as the `fri` output
                out.cop[0] = if f[1] != 0.0 { l + acc.lambda_foot / f[1] } else { f64::NAN };
            } else {
                out.point[t] = [f[0], f[1]];
                out.cop[0] = l;
            }
            out.foot[0] = [f[0], f[1]];
            out.knee = acc.lambda_knee;
            out
        }
    }
}
