//! Ground reaction of the stance foot and the Foot Rotation Indicator (FRI).
//!
//! The reaction is obtained from the accelerations (Newton for the whole robot):
//! `F = sum_k m_k a_k - m_total * gravity`, `F = (F_t, F_n)`. In the flat-foot phase the ground also
//! supplies the moment about the toe `lambda1` (the constraint force on `q1`); the FRI is
//! `y_fri = lambda1 / F_n` (measured along Y from the toe; the foot occupies `[-l1, 0]`).
//! In the toe phase the reported FRI is that of the moment that would be needed to hold the foot
//! still (the flat-foot constrained dynamics evaluated at the current state).

use crate::dynamics::{Accel, Constraints, Model};
use crate::kinematics::{abs_angles, com_coeffs, point_acc, point_pos, Trig};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GroundReaction {
    /// Tangential force on the robot, N, along +Y.
    pub f_t: f64,
    /// Normal force on the robot, N, along +Z.
    pub f_n: f64,
    /// Ground moment about the stance toe (`lambda1`), N m; 0 in the toe phase.
    pub moment: f64,
    /// FRI position along Y from the stance toe, m (<= 0 inside the foot).
    pub fri: f64,
}

/// Total ground force `sum_k m_k a_k - m g` from an evaluated acceleration.
#[inline]
pub fn reaction_force(model: &Model, acc: &Accel) -> [f64; 2] {
    let t = &acc.trig;
    let thd = &acc.thd;
    let thdd = abs_angles(&acc.qdd);
    let mut f = [0.0; 2];
    for j in 0..6 {
        let w2 = thd[j] * thd[j];
        f[0] += model.b[j] * (-thdd[j] * t.s[j] - w2 * t.c[j]);
        f[1] += model.b[j] * (thdd[j] * t.c[j] - w2 * t.s[j]);
    }
    [f[0] - model.mtot * model.grav[0], f[1] - model.mtot * model.grav[1]]
}

/// Ground reaction in the given contact mode. `flat`: the foot is held flat (`q1` constrained);
/// `knee_locked`: `q5` held.
pub fn ground_reaction(
    model: &Model,
    q: &[f64; 6],
    qd: &[f64; 6],
    tau: &[f64; 6],
    d: &[f64; 6],
    flat: bool,
    knee_locked: bool,
) -> GroundReaction {
    let acc = model.accel(q, qd, tau, d, Constraints { foot: flat, knee: knee_locked });
    let f = reaction_force(model, &acc);
    if flat {
        GroundReaction { f_t: f[0], f_n: f[1], moment: acc.lambda_foot, fri: acc.lambda_foot / f[1] }
    } else {
        // FRI: where the reaction would have to act to keep the foot still
        let held = model.accel(q, qd, tau, d, Constraints { foot: true, knee: knee_locked });
        let fh = reaction_force(model, &held);
        GroundReaction { f_t: f[0], f_n: f[1], moment: 0.0, fri: held.lambda_foot / fh[1] }
    }
}

/// Second, independent FRI computation (Goswami's eq. 1 in the plane, generalised to the sloped
/// frame): moment balance about the stance toe from the COM positions and accelerations,
/// `lambda1 = sum_k [ m_k (y_k (zdd_k - g_z) - z_k (ydd_k - g_y)) + I_k thdd_k ] - d1`,
/// `N = sum_k m_k (zdd_k - g_z)`. Returns `(y_fri, lambda1, N)`.
pub fn fri_moment_balance(model: &Model, q: &[f64; 6], qd: &[f64; 6], qdd: &[f64; 6], d1: f64) -> (f64, f64, f64) {
    let p = &model.params;
    let t = Trig::from_q(q);
    let thd = abs_angles(qd);
    let thdd = abs_angles(qdd);
    let a = com_coeffs(p);
    let g = model.grav;
    let (mut lam, mut n) = (0.0, 0.0);
    for k in 0..6 {
        let r = point_pos(&a[k], &t);
        let acc = point_acc(&a[k], &t, &thd, &thdd);
        lam += p.m[k] * (r[0] * (acc[1] - g[1]) - r[1] * (acc[0] - g[0])) + p.inertia[k] * thdd[k];
        n += p.m[k] * (acc[1] - g[1]);
    }
    lam -= d1;
    (lam / n, lam, n)
}
