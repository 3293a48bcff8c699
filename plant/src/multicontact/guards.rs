//! Guard values of a contact set (safe side > 0): lift-off, touchdown and foot slap, friction.
//!
//! * A point in contact: its normal force. Zero is lift-off. For a flat foot this is also the centre
//!   of pressure reaching a sole end: the heel's normal force vanishes exactly when the CoP reaches the
//!   toe (rotation about the toe starts), the toe's when it reaches the heel. `l n_heel` and `l n_toe`
//!   are today's flat-foot guards `-lambda1` (foot rotation) and `lambda1 + l F_n` (heel rotation).
//! * A point not in contact: its height above the ground. Zero is a touchdown, an impact with that
//!   point striking ([`super::impact::select_impact`] with `before` = the current set): a foot slap
//!   if the other point of its foot is in contact, a heel or toe strike if its foot was in the air.
//! * A foot in contact: the friction margin `mu N - |T|` of its total forces. Zero is slip (a failure
//!   of this no-slip model). For a flat foot the split of `T` in proportion to the normal forces gives
//!   both points the same margin ratio, so the foot's margin is the check.

use super::domain::{ContactPoint, ContactSet, Dynamics};
use super::points::{point_kin_t, NX};
use crate::dynamics::Model;
use crate::kinematics::Trig;

/// What a guard watches.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GuardKind {
    /// Normal force of a point in contact (zero: the point lifts off).
    LiftOff(ContactPoint),
    /// Height of a point not in contact (zero: it strikes the ground).
    Touchdown(ContactPoint),
    /// Friction margin of a foot in contact: `false` the stance foot, `true` the other foot.
    Slip {
        /// `true` for the other foot.
        other: bool,
    },
}

impl GuardKind {
    /// The set after a lift-off (a continuous transition), `None` for the guards that lead to an
    /// impact (touchdown) or a failure (slip).
    pub fn set_after(self, set: ContactSet) -> Option<ContactSet> {
        match self {
            GuardKind::LiftOff(cp) => Some(ContactSet(set.0 & !(1 << (cp as u8)))),
            _ => None,
        }
    }
}

/// Every guard of `set` at `(x, xd)` with its value (safe side > 0), from the dynamics `dyn_` of that
/// set at that state; `mu` the friction coefficient. Order: lift-offs and touchdowns by point index,
/// then the slips (stance foot first).
pub fn guard_values(
    model: &Model,
    set: ContactSet,
    x: &[f64; NX],
    xd: &[f64; NX],
    dyn_: &Dynamics,
    mu: f64,
) -> Vec<(GuardKind, f64)> {
    let t = Trig::from_q(&super::points::angles(x));
    let mut out = Vec::with_capacity(6);
    for cp in ContactPoint::ALL {
        if set.contains(cp) {
            out.push((GuardKind::LiftOff(cp), dyn_.forces.point[cp as usize][1]));
        } else {
            out.push((GuardKind::Touchdown(cp), point_kin_t(&model.params, &t, x, xd, cp).pos[1]));
        }
    }
    for (f, code) in [set.stance_code(), set.other_code()].into_iter().enumerate() {
        if code != 0 {
            let [tt, n] = dyn_.forces.foot[f];
            out.push((GuardKind::Slip { other: f == 1 }, mu * n - tt.abs()));
        }
    }
    out
}
