//! The guards as data: one list of named guards, each with what it watches, when it is active and
//! what its zero triggers; their values (safe side > 0) and zero bands.
//!
//! The event location (`advance`), the events (`events`, `contacts`), the FMU's logs and a Model
//! Exchange interface read the same list, [`GUARDS`]. Per contact point there is a lift-off guard
//! (its normal force, while it is on the ground) and a touchdown guard (its height, while it is not);
//! for a flat foot the lift-off of one point is its centre of pressure reaching the other end.

use std::f64::consts::PI;

use crate::dynamics::{Accel, Model};
use crate::kinematics::{coeffs, point_pos, BodyPoint, Trig};
use crate::multicontact::{ContactPoint, ContactSet, Dynamics};

use super::domain::{floating_state, mode_accel_of, Mode, ModeAccel};
use super::ode::{split, Input, Stage, StateVector};
use super::{Biped, Knee};

/// Number of guards.
pub const GUARD_COUNT: usize = 14;

/// A guard: a function of the state (and, for the force guards, of the inputs) whose sign change to
/// `<= 0` is an event. The discriminant indexes the arrays of guard values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Guard {
    /// Stance heel on the ground: its normal force (for a flat foot, the centre of pressure reaching
    /// the toe: the foot starts rotating about its toe).
    LiftStanceHeel = 0,
    /// Stance toe on the ground: its normal force (flat foot: the centre of pressure reaching the
    /// heel, rotation about the heel; toe alone: the robot leaves the ground unless the other foot
    /// stands).
    LiftStanceToe = 1,
    /// Other heel on the ground: its normal force.
    LiftOtherHeel = 2,
    /// Other toe on the ground: its normal force.
    LiftOtherToe = 3,
    /// Stance heel off the ground: its height (`pi - q1` while the toe is the pin): a heel slap.
    TouchStanceHeel = 4,
    /// Stance toe off the ground (the foot on its heel): its height, a toe slap.
    TouchStanceToe = 5,
    /// Other heel off the ground: its height, a landing or a heel slap.
    TouchOtherHeel = 6,
    /// Other toe off the ground: its height, a landing or a toe slap.
    TouchOtherToe = 7,
    /// Free other knee: `-q5`, the knee reaching full extension (knee strike).
    KneeStrike = 8,
    /// Hip height above `fall_height` (fall).
    Hip = 9,
    /// Torso top height above the ground (fall).
    TorsoTop = 10,
    /// Other knee height above the ground (fall).
    SwingKnee = 11,
    /// Stance foot on the ground: friction margin `mu N - |T|` (slip).
    SlipStance = 12,
    /// Other foot on the ground: friction margin (slip).
    SlipOther = 13,
}

/// What the zero of a guard triggers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Trigger {
    /// The point leaves the contact set with no velocity jump (the legs swap roles if it was the
    /// stance foot's last; a failure if it was the last point on the ground).
    LiftOff(ContactPoint),
    /// The point strikes the ground: a rigid impact onto the set the impact rule selects.
    Touchdown(ContactPoint),
    /// The knee strike: an impact that locks the other knee.
    KneeStrike,
    /// A failure ends the walk.
    Failure(super::Failure),
}

/// One entry of the guard list.
#[derive(Clone, Copy, Debug)]
pub struct GuardSpec {
    /// The guard.
    pub guard: Guard,
    /// A short name (for logs and event indicators).
    pub name: &'static str,
    /// What the value is, with its unit.
    pub value: &'static str,
    /// What its zero triggers.
    pub trigger: Trigger,
}

use super::Failure as F;
use ContactPoint as P;

/// Every guard, in discriminant order.
pub const GUARDS: [GuardSpec; GUARD_COUNT] = [
    GuardSpec {
        guard: Guard::LiftStanceHeel,
        name: "lift_stance_heel",
        value: "stance heel normal force times the foot length, N m",
        trigger: Trigger::LiftOff(P::StanceHeel),
    },
    GuardSpec {
        guard: Guard::LiftStanceToe,
        name: "lift_stance_toe",
        value: "stance toe normal force times the foot length, N m",
        trigger: Trigger::LiftOff(P::StanceToe),
    },
    GuardSpec {
        guard: Guard::LiftOtherHeel,
        name: "lift_other_heel",
        value: "other heel normal force times the foot length, N m",
        trigger: Trigger::LiftOff(P::OtherHeel),
    },
    GuardSpec {
        guard: Guard::LiftOtherToe,
        name: "lift_other_toe",
        value: "other toe normal force times the foot length, N m",
        trigger: Trigger::LiftOff(P::OtherToe),
    },
    GuardSpec {
        guard: Guard::TouchStanceHeel,
        name: "touch_stance_heel",
        value: "pi - q1 (the stance foot's angle off flat), rad",
        trigger: Trigger::Touchdown(P::StanceHeel),
    },
    GuardSpec {
        guard: Guard::TouchStanceToe,
        name: "touch_stance_toe",
        value: "stance toe height, m",
        trigger: Trigger::Touchdown(P::StanceToe),
    },
    GuardSpec {
        guard: Guard::TouchOtherHeel,
        name: "touch_other_heel",
        value: "other heel height, m",
        trigger: Trigger::Touchdown(P::OtherHeel),
    },
    GuardSpec {
        guard: Guard::TouchOtherToe,
        name: "touch_other_toe",
        value: "other toe height, m",
        trigger: Trigger::Touchdown(P::OtherToe),
    },
    GuardSpec { guard: Guard::KneeStrike, name: "knee_strike", value: "-q5, rad", trigger: Trigger::KneeStrike },
    GuardSpec {
        guard: Guard::Hip,
        name: "fall_hip",
        value: "hip height above fall_height, m",
        trigger: Trigger::Failure(F::Fall),
    },
    GuardSpec {
        guard: Guard::TorsoTop,
        name: "fall_torso",
        value: "torso top height, m",
        trigger: Trigger::Failure(F::Fall),
    },
    GuardSpec {
        guard: Guard::SwingKnee,
        name: "fall_knee",
        value: "other knee height, m",
        trigger: Trigger::Failure(F::Fall),
    },
    GuardSpec {
        guard: Guard::SlipStance,
        name: "slip_stance",
        value: "stance foot friction margin mu N - |T|, N",
        trigger: Trigger::Failure(F::Slip),
    },
    GuardSpec {
        guard: Guard::SlipOther,
        name: "slip_other",
        value: "other foot friction margin mu N - |T|, N",
        trigger: Trigger::Failure(F::Slip),
    },
];

/// Order in which guards already violated at a mode entry are handled (failures first; among the
/// lift-offs the most negative goes first, see `settle`).
pub(super) const ENTRY_PRIORITY: [Guard; GUARD_COUNT] = [
    Guard::Hip,
    Guard::TorsoTop,
    Guard::SwingKnee,
    Guard::LiftStanceToe,
    Guard::LiftOtherHeel,
    Guard::LiftOtherToe,
    Guard::SlipStance,
    Guard::SlipOther,
    Guard::TouchOtherHeel,
    Guard::TouchOtherToe,
    Guard::TouchStanceHeel,
    Guard::TouchStanceToe,
    Guard::KneeStrike,
    Guard::LiftStanceHeel,
];

impl Guard {
    /// The guard's entry in [`GUARDS`].
    pub fn spec(self) -> &'static GuardSpec {
        &GUARDS[self as usize]
    }

    /// Whether a mode watches the guard (from a table of the modes' watch masks, derived from the
    /// list once).
    #[inline]
    pub fn active(self, mode: Mode) -> bool {
        active_mask(mode) & (1 << self as u16) != 0
    }

    /// [`Guard::active`] from the guard's trigger.
    fn watched_by(self, mode: Mode) -> bool {
        match self.spec().trigger {
            Trigger::LiftOff(p) => mode.set.contains(p),
            Trigger::Touchdown(p) => !mode.set.contains(p),
            Trigger::KneeStrike => mode.knee == Knee::Free,
            Trigger::Failure(_) => match self {
                Guard::SlipStance => mode.set.stance_code() != 0,
                Guard::SlipOther => mode.set.other_code() != 0,
                _ => true,
            },
        }
    }

    /// Whether the guard is a height or an angle (else a force or moment).
    pub fn is_geometric(self) -> bool {
        matches!(self.spec().trigger, Trigger::Touchdown(_) | Trigger::KneeStrike)
            || matches!(self, Guard::Hip | Guard::TorsoTop | Guard::SwingKnee)
    }
}

/// The guards a mode watches, bit `g` for guard `g`: a table over the 16 contact codes and the two
/// knee modes, built once from [`GUARDS`].
pub(super) fn active_mask(mode: Mode) -> u16 {
    static MASKS: std::sync::OnceLock<[[u16; 2]; 16]> = std::sync::OnceLock::new();
    let masks = MASKS.get_or_init(|| {
        std::array::from_fn(|code| {
            [Knee::Free, Knee::Locked].map(|knee| {
                let mode = Mode { set: ContactSet(code as u8), knee };
                GUARDS.iter().filter(|s| s.guard.watched_by(mode)).fold(0, |m, s| m | 1 << s.guard as u16)
            })
        })
    });
    masks[(mode.set.0 & 0xf) as usize][mode.knee.code() as usize]
}

/// The entry thresholds of the guards: [`INIT_GEO_TOL`](super::INIT_GEO_TOL) for the geometric
/// ones, else the zero band.
pub(super) fn entry_thresholds(bands: &[f64; GUARD_COUNT]) -> [f64; GUARD_COUNT] {
    GUARDS.map(|s| if s.guard.is_geometric() { super::INIT_GEO_TOL } else { bands[s.guard as usize] })
}

/// Detection state of one guard along a continuous segment.
#[derive(Clone, Copy, Debug)]
pub(super) enum GuardState {
    /// Not watched in the current mode.
    Inactive,
    /// Last sample `(t, g)` with `g > eps`.
    Armed(f64, f64),
    /// `(t, r)`: `g <= eps` but not below the reference level `r <= 0` by more than `eps`, last seen
    /// in this band at time `t`: the direction is not known yet.
    Pending(f64, f64),
}

/// Zero band of the geometric guards (m, rad).
const GEO_EPS: f64 = 1e-12;

/// Pending band of a guard (its "zero").
pub(super) fn zero_band(model: &Model, g: Guard) -> f64 {
    let w = model.mtot * model.params.g0;
    match g {
        Guard::LiftStanceHeel | Guard::LiftStanceToe => 1e-9 * w * model.params.l[0],
        Guard::LiftOtherHeel | Guard::LiftOtherToe => 1e-9 * w * model.params.l[5],
        Guard::SlipStance | Guard::SlipOther => 1e-9 * w,
        _ => GEO_EPS,
    }
}

/// [`zero_band`] of every guard.
pub(super) fn zero_bands(model: &Model) -> [f64; GUARD_COUNT] {
    GUARDS.map(|s| zero_band(model, s.guard))
}

impl Biped {
    /// The current continuous mode.
    pub(super) fn mode(&self) -> Mode {
        Mode { set: self.state.contact, knee: self.state.knee }
    }

    /// Every guard's value at the current state for the inputs `(tau, d)`, indexed by [`Guard`]
    /// (`+inf` for the guards the current mode does not watch): what the event location sees, e.g.
    /// as event indicators.
    pub fn guard_values_for(&self, tau: &[f64; 6], d: &[f64; 6]) -> [f64; GUARD_COUNT] {
        let model = self.model();
        let s = &self.state;
        let a = mode_accel_of(&model, self.mode(), &s.q, &s.qd, tau, d);
        let mut g = self.guard_values_from_accel(&model, &s.q, &s.qd, &a);
        for spec in GUARDS.iter().filter(|spec| !spec.guard.active(self.mode())) {
            g[spec.guard as usize] = f64::INFINITY;
        }
        g
    }

    /// Whether the current mode watches guard `g`.
    pub(super) fn guard_active(&self, g: Guard) -> bool {
        g.active(self.mode())
    }

    /// All guard values at `(t, y)` in the current mode (safe side > 0).
    pub(super) fn guard_values(
        &self,
        model: &Model,
        input: &mut Input<'_>,
        t: f64,
        y: &StateVector,
    ) -> [f64; GUARD_COUNT] {
        self.guard_values_and_accel(model, input, t, y).0
    }

    /// The kept stage if it was evaluated at `y` in the current (single-support) mode.
    fn kept_stage(&self, y: &StateVector) -> Option<&Stage> {
        let cons = self.mode().single_support()?;
        self.stage.as_ref().filter(|st| st.terms.cons == cons && st.y == *y)
    }

    /// Guard values and accelerations at `(t, y)` in the current mode (from the kept stage if it
    /// was evaluated at `y` in this mode: the same values, cheaper).
    pub(super) fn guard_values_and_accel(
        &self,
        model: &Model,
        input: &mut Input<'_>,
        t: f64,
        y: &StateVector,
    ) -> ([f64; GUARD_COUNT], ModeAccel) {
        let (q, qd) = split(y);
        let (tau, d) = input(t, &q, &qd);
        let a = match self.kept_stage(y) {
            Some(st) => ModeAccel::Single(model.accel_with(&st.terms, &tau, &d)),
            None => mode_accel_of(model, self.mode(), &q, &qd, &tau, &d),
        };
        (self.guard_values_from_accel(model, &q, &qd, &a), a)
    }

    /// Guard values from an evaluated acceleration of the current mode.
    pub(super) fn guard_values_from_accel(
        &self,
        model: &Model,
        q: &[f64; 6],
        qd: &[f64; 6],
        a: &ModeAccel,
    ) -> [f64; GUARD_COUNT] {
        match a {
            ModeAccel::Single(acc) => self.single_support_guards(model, q, acc),
            ModeAccel::Multi(d) => self.multi_contact_guards(model, q, qd, d.as_ref()),
        }
    }

    /// The guards of the paper's single-support sets, from the minimal-coordinate multipliers
    /// (the same values as the single-support automaton: the flat foot's moment about the toe).
    pub(super) fn single_support_guards(&self, model: &Model, q: &[f64; 6], a: &Accel) -> [f64; GUARD_COUNT] {
        let f = crate::contact::reaction_force(model, a);
        let p = &model.params;
        let z = |bp: BodyPoint| point_pos(&coeffs(p, bp), &a.trig)[1];
        let mut g = [f64::INFINITY; GUARD_COUNT];
        let lam = a.lambda_foot;
        if self.state.contact.stance_code() == 3 {
            let rot_bias = if self.zeno_hold { 1e-6 * model.mtot * p.g0 * p.l[0] } else { 0.0 };
            g[Guard::LiftStanceHeel as usize] = -lam + rot_bias;
            g[Guard::LiftStanceToe as usize] = lam + p.l[0] * f[1];
        } else {
            g[Guard::LiftStanceToe as usize] = p.l[0] * f[1];
            g[Guard::TouchStanceHeel as usize] = PI - q[0];
        }
        g[Guard::KneeStrike as usize] = -q[4];
        g[Guard::TouchOtherHeel as usize] = z(BodyPoint::SwingHeel);
        g[Guard::TouchOtherToe as usize] = z(BodyPoint::SwingToe);
        g[Guard::Hip as usize] = z(BodyPoint::Hip) - p.fall_height;
        g[Guard::TorsoTop as usize] = z(BodyPoint::TorsoTop);
        g[Guard::SwingKnee as usize] = z(BodyPoint::SwingKnee);
        g[Guard::SlipStance as usize] = p.mu * f[1] - f[0].abs();
        if !a.ok {
            g = [f64::NAN; GUARD_COUNT];
        }
        g
    }

    /// The guards of every other set, from the multi-contact forces; heights in the world (the
    /// base placed by the pin).
    fn multi_contact_guards(
        &self,
        model: &Model,
        q: &[f64; 6],
        qd: &[f64; 6],
        d: Option<&Dynamics>,
    ) -> [f64; GUARD_COUNT] {
        let Some(d) = d else { return [f64::NAN; GUARD_COUNT] };
        let p = &model.params;
        let set = self.state.contact;
        let (x, _) = floating_state(model, set, q, qd);
        let tr = Trig::from_q(q);
        let z = |bp: BodyPoint| point_pos(&coeffs(p, bp), &tr)[1] + x[1];
        let mut g = [f64::INFINITY; GUARD_COUNT];
        let n = |cp: ContactPoint| d.forces.point[cp as usize][1];
        g[Guard::LiftStanceHeel as usize] = p.l[0] * n(P::StanceHeel);
        g[Guard::LiftStanceToe as usize] = p.l[0] * n(P::StanceToe);
        g[Guard::LiftOtherHeel as usize] = p.l[5] * n(P::OtherHeel);
        g[Guard::LiftOtherToe as usize] = p.l[5] * n(P::OtherToe);
        g[Guard::TouchStanceHeel as usize] =
            if set.contains(P::StanceToe) { PI - q[0] } else { z(BodyPoint::StanceHeel) };
        g[Guard::TouchStanceToe as usize] = x[1];
        g[Guard::TouchOtherHeel as usize] = z(BodyPoint::SwingHeel);
        g[Guard::TouchOtherToe as usize] = z(BodyPoint::SwingToe);
        g[Guard::KneeStrike as usize] = -q[4];
        g[Guard::Hip as usize] = z(BodyPoint::Hip) - p.fall_height;
        g[Guard::TorsoTop as usize] = z(BodyPoint::TorsoTop);
        g[Guard::SwingKnee as usize] = z(BodyPoint::SwingKnee);
        // the friction cone as a ratio (scaled to newtons by the weight): a foot whose forces vanish
        // together at its lift-off stays inside the cone up to the lift-off, so that the lift-off, not
        // a slip, is the event there
        let w = model.mtot * p.g0;
        let cone = |[t, n]: [f64; 2]| if n > 0.0 { w * (p.mu - t.abs() / n) } else { w * p.mu };
        g[Guard::SlipStance as usize] = cone(d.forces.foot[0]);
        g[Guard::SlipOther as usize] = cone(d.forces.foot[1]);
        g
    }
}

/// Whether `set` has no stance point (the legs must swap roles).
pub(super) fn needs_relabel(set: ContactSet) -> bool {
    set.stance_code() == 0 && set.other_code() != 0
}
