//! The four ground-contact points (stance heel and toe, other heel and toe) in the floating-base coordinates.
//!
//! Coordinates `x = (y, z, q1..q6)`: `(y, z)` is the position of the stance toe in the slope frame (the
//! base of the chain; 0 in the paper's minimal coordinates, where the stance toe is the origin), `q` the
//! paper's angles. A point of the chain is `p = (y, z) + sum_j a_j e(th_j)`
//! ([`crate::kinematics::coeffs`]), so its velocity is `J(q) xd` with the 2x8 Jacobian
//! `J = [I_2, (sum_j a_j e'(th_j)) S]` (`e' = (-sin, cos)`, `S` the map to absolute angles) and its
//! acceleration `J xdd + Jdot xd`, `Jdot xd = -sum_j a_j e(th_j) thd_j^2`.
//!
//! In the paper's coordinates (stance toe held at the origin) the stance toe's rows are the base rows
//! `yd = 0`, `zd = 0`: the stance toe contact is the base held at rest, and the stance heel on the ground
//! (with the toe) is `l1 cos(q1) qd1 = 0`, i.e. `q1 = pi` held: a flat stance foot.

use super::domain::ContactPoint;
use crate::kinematics::{abs_angles, coeffs, point_pos, point_vel, st_mul, BodyPoint, Trig};
use crate::params::Params;

/// Number of floating-base coordinates `x = (y, z, q1..q6)`.
pub const NX: usize = 8;

/// Kinematics of one contact point at a floating-base state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointKin {
    /// Position in the slope frame (Y tangential, Z normal), m.
    pub pos: [f64; 2],
    /// Velocity, m/s.
    pub vel: [f64; 2],
    /// Jacobian rows `d vel / d xd` (2x8): row 0 tangential (Y), row 1 normal (Z); columns base `(y, z)`,
    /// then `q1..q6` ([`PointKin::jac_q`]).
    pub jac: [[f64; NX]; 2],
    /// `Jdot xd`: the acceleration of the point when `xdd = 0`, m/s^2.
    pub jdot_xd: [f64; 2],
}

impl PointKin {
    /// The Jacobian's columns on the angles (2x6, rows Y and Z): the point's Jacobian in the paper's
    /// minimal coordinates, where the base is held.
    pub fn jac_q(&self) -> [[f64; 6]; 2] {
        std::array::from_fn(|r| std::array::from_fn(|c| self.jac[r][2 + c]))
    }
}

/// The body point of the chain that a contact point is.
pub fn body_point(cp: ContactPoint) -> BodyPoint {
    match cp {
        ContactPoint::StanceHeel => BodyPoint::StanceHeel,
        ContactPoint::StanceToe => BodyPoint::StanceToe,
        ContactPoint::OtherHeel => BodyPoint::SwingHeel,
        ContactPoint::OtherToe => BodyPoint::SwingToe,
    }
}

/// Floating-base state from the paper's minimal one: the stance toe at the origin and at rest.
pub fn floating(q: &[f64; 6], qd: &[f64; 6]) -> ([f64; NX], [f64; NX]) {
    let mut x = [0.0; NX];
    let mut xd = [0.0; NX];
    x[2..].copy_from_slice(q);
    xd[2..].copy_from_slice(qd);
    (x, xd)
}

/// The angles `q` of a floating-base vector.
pub fn angles(x: &[f64; NX]) -> [f64; 6] {
    [x[2], x[3], x[4], x[5], x[6], x[7]]
}

/// Position, velocity, Jacobian and `Jdot xd` of contact point `cp` at `(x, xd)`.
pub fn point_kin(p: &Params, x: &[f64; NX], xd: &[f64; NX], cp: ContactPoint) -> PointKin {
    let t = Trig::from_q(&angles(x));
    point_kin_t(p, &t, x, xd, cp)
}

/// [`point_kin`] with the sines and cosines of the absolute angles given.
pub fn point_kin_t(p: &Params, t: &Trig, x: &[f64; NX], xd: &[f64; NX], cp: ContactPoint) -> PointKin {
    let a = coeffs(p, body_point(cp));
    let thd = abs_angles(&angles(xd));
    let rel = point_pos(&a, t);
    let vrel = point_vel(&a, t, &thd);
    let (jy, jz, acc) = chain_rows(&a, t, &thd);
    let mut jac = [[0.0; NX]; 2];
    jac[0][0] = 1.0;
    jac[1][1] = 1.0;
    jac[0][2..].copy_from_slice(&jy);
    jac[1][2..].copy_from_slice(&jz);
    PointKin { pos: [x[0] + rel[0], x[1] + rel[1]], vel: [xd[0] + vrel[0], xd[1] + vrel[1]], jac, jdot_xd: acc }
}

/// The angle Jacobian rows `(d y / d q, d z / d q)` and the velocity-product acceleration `Jdot qd`
/// of the chain point with coefficients `a` (its position `sum_j a_j e(th_j)` from the base), at the
/// absolute angles of `t` and the absolute rates `thd`.
#[inline(always)]
pub(crate) fn chain_rows(a: &[f64; 6], t: &Trig, thd: &[f64; 6]) -> ([f64; 6], [f64; 6], [f64; 2]) {
    let (jy, jz, acc) = chain_rows_abs::<0b11_1111>(a, t, thd);
    (st_mul(&jy), st_mul(&jz), acc)
}

/// [`chain_rows`] on the absolute angles (before `S^T`) of the segments in `SEGS` (bit `j` for
/// segment `j`; the others' coefficients taken as zero and left out, their entries `-0.0`, which
/// `S^T` adds as nothing).
#[inline(always)]
pub(crate) fn chain_rows_abs<const SEGS: u8>(a: &[f64; 6], t: &Trig, thd: &[f64; 6]) -> ([f64; 6], [f64; 6], [f64; 2]) {
    let mut jy = [-0.0; 6];
    let mut jz = [-0.0; 6];
    let mut acc = [0.0; 2];
    for j in 0..6 {
        if SEGS & (1 << j) == 0 {
            continue;
        }
        jy[j] = -a[j] * t.s[j];
        jz[j] = a[j] * t.c[j];
        let w2 = a[j] * thd[j] * thd[j];
        acc[0] -= w2 * t.c[j];
        acc[1] -= w2 * t.s[j];
    }
    (jy, jz, acc)
}

/// The absolute angle of a foot's sole from its heel to its toe (`q1 + pi` for the stance foot, whose
/// chain runs toe to heel; `th6` for the other foot): 0 (mod 2 pi) is flat.
pub fn sole_angle(x: &[f64; NX], stance: bool) -> f64 {
    let th = abs_angles(&angles(x));
    if stance {
        th[0] + std::f64::consts::PI
    } else {
        th[5]
    }
}
