//! The guards: which ones a mode watches, their values (safe side > 0) and their zero bands.
//!
//! Also the per-guard detection state that the event location in `advance` keeps.

use std::f64::consts::PI;

use crate::contact::reaction_force;
use crate::dynamics::{Accel, Constraints, Model};
use crate::kinematics::{coeffs, point_pos, BodyPoint};

use super::ode::{mode_constraints, split, Input, Stage, StateVector};
use super::{Biped, FootContact, Knee};

/// Number of guards.
pub(super) const GUARD_COUNT: usize = 11;

/// A guard: a function of the state (and, for the force guards, of the inputs) whose sign change
/// to `<= 0` is an event. The discriminant indexes the arrays of guard values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Guard {
    /// Flat foot: the FRI passes the toe (foot rotation about the toe).
    FootRotation = 0,
    /// Flat foot: the FRI passes behind the heel (failure).
    HeelRotation = 1,
    /// Toe rotation: the stance heel reaches the ground (`q1 = pi`).
    HeelContact = 2,
    /// Free knee: the swing knee reaches full extension (`q5 = 0`).
    KneeStrike = 3,
    /// Swing heel height above the ground.
    SwingHeel = 4,
    /// Swing toe height above the ground.
    SwingToe = 5,
    /// Hip height above `fall_height` (failure).
    Hip = 6,
    /// Torso top height above the ground (failure).
    TorsoTop = 7,
    /// Swing knee height above the ground (failure).
    SwingKnee = 8,
    /// Normal ground force at the stance foot (failure at zero).
    LiftOff = 9,
    /// Friction margin `mu F_n - |F_t|` (failure at zero).
    Slip = 10,
}

/// Every guard, in discriminant order.
pub(super) const GUARDS: [Guard; GUARD_COUNT] = [
    Guard::FootRotation,
    Guard::HeelRotation,
    Guard::HeelContact,
    Guard::KneeStrike,
    Guard::SwingHeel,
    Guard::SwingToe,
    Guard::Hip,
    Guard::TorsoTop,
    Guard::SwingKnee,
    Guard::LiftOff,
    Guard::Slip,
];
/// Order in which guards already violated at a mode entry are handled (failures first).
pub(super) const ENTRY_PRIORITY: [Guard; GUARD_COUNT] = [
    Guard::Hip,
    Guard::TorsoTop,
    Guard::SwingKnee,
    Guard::LiftOff,
    Guard::HeelRotation,
    Guard::Slip,
    Guard::SwingHeel,
    Guard::SwingToe,
    Guard::HeelContact,
    Guard::KneeStrike,
    Guard::FootRotation,
];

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
        Guard::FootRotation | Guard::HeelRotation => 1e-9 * w * model.params.l[0],
        Guard::LiftOff | Guard::Slip => 1e-9 * w,
        _ => GEO_EPS,
    }
}

/// [`zero_band`] of every guard.
pub(super) fn zero_bands(model: &Model) -> [f64; GUARD_COUNT] {
    GUARDS.map(|g| zero_band(model, g))
}

/// Whether a guard is a height or an angle (else a force or moment).
pub(super) fn is_geometric(g: Guard) -> bool {
    !matches!(g, Guard::FootRotation | Guard::HeelRotation | Guard::LiftOff | Guard::Slip)
}

impl Biped {
    /// Whether the current mode watches guard `g`.
    pub(super) fn guard_active(&self, g: Guard) -> bool {
        let s = &self.state;
        match g {
            Guard::FootRotation | Guard::HeelRotation => s.foot == FootContact::Flat,
            Guard::HeelContact => s.foot == FootContact::Toe,
            Guard::KneeStrike => s.knee == Knee::Free,
            _ => true,
        }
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

    /// The kept stage if it was evaluated at `y` with constraints `cons`.
    fn kept_stage(&self, cons: Constraints, y: &StateVector) -> Option<&Stage> {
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
    ) -> ([f64; GUARD_COUNT], Accel) {
        let s = &self.state;
        let (q, qd) = split(y);
        let (tau, d) = input(t, &q, &qd);
        let cons = mode_constraints(s.foot, s.knee);
        let a = match self.kept_stage(cons, y) {
            Some(st) => model.accel_with(&st.terms, &tau, &d),
            None => model.accel(&q, &qd, &tau, &d, cons),
        };
        (self.guard_values_from_accel(model, &q, &a), a)
    }

    /// Guard values from an evaluated acceleration of the current mode.
    pub(super) fn guard_values_from_accel(&self, model: &Model, q: &[f64; 6], a: &Accel) -> [f64; GUARD_COUNT] {
        let f = reaction_force(model, a);
        let tr = &a.trig;
        let p = &model.params;
        let z = |bp: BodyPoint| point_pos(&coeffs(p, bp), tr)[1];
        let mut g = [f64::INFINITY; GUARD_COUNT];
        let lam = a.lambda_foot;
        let rot_bias = if self.zeno_hold { 1e-6 * model.mtot * p.g0 * p.l[0] } else { 0.0 };
        g[Guard::FootRotation as usize] = -lam + rot_bias;
        g[Guard::HeelRotation as usize] = lam + p.l[0] * f[1];
        g[Guard::HeelContact as usize] = PI - q[0];
        g[Guard::KneeStrike as usize] = -q[4];
        g[Guard::SwingHeel as usize] = z(BodyPoint::SwingHeel);
        g[Guard::SwingToe as usize] = z(BodyPoint::SwingToe);
        g[Guard::Hip as usize] = z(BodyPoint::Hip) - p.fall_height;
        g[Guard::TorsoTop as usize] = z(BodyPoint::TorsoTop);
        g[Guard::SwingKnee as usize] = z(BodyPoint::SwingKnee);
        g[Guard::LiftOff as usize] = f[1];
        g[Guard::Slip as usize] = p.mu * f[1] - f[0].abs();
        if !a.ok {
            g = [f64::NAN; GUARD_COUNT];
        }
        g
    }
}
