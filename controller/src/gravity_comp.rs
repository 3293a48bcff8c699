//! Gravity compensation of eq. 16-18 (Spong & Bhatia 2003), in the slope frame of the plant.
//!
//! **Derivation.** The plant's gravity potential in the slope frame (docs/model.md, section 2) is
//! `V(th; phi) = sum_j b_j g0 sin(th_j - phi)` with `th = S q` the absolute angles and
//! `g(q; phi) = dV/dq = S^T [b_j g0 cos(th_j - phi)]_j`. Eq. 16-17 shift every absolute angle by
//! `-beta`, `beta = phi0 - phi`: `P_beta(th) = P(th - beta) = sum_j b_j g0 sin(th_j - phi0)`,
//! which is exactly the potential of the *same* configuration on slope `phi0`. Hence
//! `g_beta(q) = g(q; phi0)`, and eq. 18 with `B = I` on the actuated joints is
//!
//! ```text
//! tau_gc = g(q; phi) - g(q; phi0)
//! ```
//!
//! Substituted into `M qdd + C qd + g(q; phi) = tau_pd + tau_gc + tau_s`, the gravity terms of
//! every compensated coordinate become those of slope `phi0`: the closed loop on slope `phi`
//! is the uncompensated closed loop on slope `phi0`, in the same slope-frame coordinates.
//! The impacts (knee strike, ground collision) do not depend on gravity, so the whole hybrid
//! gait carries over, *where the compensation is exact*:
//!
//! * The toe (`q1`) is never actuated, so `tau_gc[0] = 0` always.
//! * **Phase 1** (stance foot flat): `q1` is held by the ground, so compensating `q2..q6` makes
//!   the accelerations exactly those of slope `phi0`. The ground reaction is not: the moment
//!   about the toe differs by `g_1(q; phi) - g_1(q; phi0)` (and the contact force by the change
//!   of `m_tot g`), so the foot-rotation (FRI), slip and lift-off guards fire where they would
//!   on slope `phi`, not `phi0`.
//! * **Phase 2** (rotation about the toe): `q2..q6` are compensated, the `q1` component
//!   `g_1(q; phi) - g_1(q; phi0)` is missing, so the compensation is **inexact**: the
//!   accelerations differ from those on slope `phi0` by `M^-1 e1 (g_1(phi0) - g_1(phi))`.
//! * **Phase 3** (swing knee locked, `q5` held): `q2, q3, q4, q6` are compensated; `tau5` would
//!   only load the lock, so it is left at 0. Exact if the foot is also flat, inexact in `q1`
//!   if the foot rotates (the reference gait's case).
//! * **Phases 4 and 5** (double support, the other knee locked or free): read as 3 and 2
//!   ([`crate::phase`]): `q5` is left out in 4. Not exact in either: the single-support
//!   argument above does not hold with the other foot's contact forces, which depend on gravity.
//!
//! The reference gait rotates about the toe for the whole step (phases 2 and 3), so on that gait
//! the compensation is inexact throughout, by the missing `q1` term.
//!
//! **Beyond the paper: the toe term** ([`toe_compensation`], the controller FMU's `gc_toe`, a
//! gain from 0, the paper's eq. 18 alone and the default, to 1). While the stance foot rotates
//! about its toe, the missing generalized force `e1 d1` (`d1 = g_1(q; phi) - g_1(q; phi0)`) moves
//! the accelerations by `M^-1 e1 d1` away from those on slope `phi0`. No torque can cancel it (the
//! toe has no actuator), but the actuated joints can cancel as much of its effect on the
//! accelerations as they reach: `tau_t = argmin |M^-1 (B tau_t - e1 d1)|^2` over the actuated,
//! free coordinates (`q2..q6`, without `q5` while the knee is locked), with `M` the mass matrix of
//! the free coordinates (the toe pinned). The residual is the part of `M^-1 e1 d1` outside the
//! range of `M^-1 B`: one direction of six (five with the knee locked). It acts only on the toe
//! (phases 2 and 3 with the heel above the ground); on the flat foot eq. 18 is already exact, and
//! in double support it is left out (as eq. 18's argument is).

use crate::params::ControllerParams;
use plant::params::Params;

/// `g(q; slope)` of the controller's model copy (`model.phi` replaced by `slope`).
pub fn gravity_at(p: &ControllerParams, q: &[f64; 6], slope: f64) -> [f64; 6] {
    plant::dynamics::gravity_vector(&Params { phi: slope, ..p.model.clone() }, q)
}

/// The full difference `g(q; phi) - g(q; phi0)` on all six coordinates, including the `q1`
/// component that cannot be applied (the toe is unactuated).
pub fn gravity_difference(p: &ControllerParams, q: &[f64; 6]) -> [f64; 6] {
    let a = gravity_at(p, q, p.phi);
    let b = gravity_at(p, q, p.phi0);
    std::array::from_fn(|i| a[i] - b[i])
}

/// Which coordinates are compensated in `phase` (the plant's codes, [`crate::phase`]): `q2..q6`,
/// without `q5` while the knee is locked (phases 3 and 4). Other phase values are treated like 1
/// and 2. `q1` never.
pub fn compensated(phase: i32) -> [bool; 6] {
    [false, true, true, true, !crate::phase::knee_locked(phase), true]
}

/// Eq. 18 on the actuated, compensated coordinates: `tau_gc[i] = g_i(q; phi) - g_i(q; phi0)`
/// for the coordinates of [`compensated`], 0 elsewhere (`tau_gc[0] = 0` always). Zero when
/// `phi == phi0`. Does not look at [`ControllerParams::gravity_compensation`] (the caller does).
pub fn gravity_compensation(p: &ControllerParams, q: &[f64; 6], phase: i32) -> [f64; 6] {
    if p.phi == p.phi0 {
        return [0.0; 6];
    }
    let d = gravity_difference(p, q);
    let on = compensated(phase);
    std::array::from_fn(|i| if on[i] { d[i] } else { 0.0 })
}

/// The least-squares toe term (see the module documentation) for the state `q` in `phase`, before
/// its gain `gc_toe`: zero unless the stance foot rotates about its toe (`phase` 2 or 3 and the
/// stance heel above the toe's line, `sin q1 > 0`) and `phi != phi0`.
pub fn toe_compensation(p: &ControllerParams, q: &[f64; 6], phase: i32) -> [f64; 6] {
    use crate::phase::{KNEE_LOCKED, ROTATING};
    if p.phi == p.phi0 || !matches!(phase, ROTATING | KNEE_LOCKED) || q[0].sin() <= 1e-9 {
        return [0.0; 6];
    }
    let d1 = gravity_difference(p, q)[0];
    let m = plant::dynamics::mass_matrix(&p.model, q);
    // the free coordinates: all but the locked knee; q1 first
    let free: Vec<usize> = (0..6).filter(|&i| !(i == 4 && crate::phase::knee_locked(phase))).collect();
    let n = free.len();
    let Some(minv) = nalgebra::DMatrix::from_fn(n, n, |i, j| m[free[i]][free[j]]).cholesky().map(|c| c.inverse())
    else {
        return [0.0; 6];
    };
    // G = M^-1 B (the actuated free coordinates: all free but q1), y = M^-1 e1 d1
    let g = minv.columns(1, n - 1).into_owned();
    let y = minv.column(0) * d1;
    let Some(tau) = (g.transpose() * &g).cholesky().map(|c| c.solve(&(g.transpose() * y))) else {
        return [0.0; 6];
    };
    let mut out = [0.0; 6];
    for (k, &i) in free[1..].iter().enumerate() {
        out[i] = tau[k];
    }
    out
}
