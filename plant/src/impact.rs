//! Impacts and the relabelling of the legs.
//!
//! * Knee strike and heel strike (eq. 4): the post-impact velocity conserves the momenta conjugate
//!   to the free coordinates and zeroes the held ones. For a single new constraint `J = e_i` this is
//!   exactly `lambda = (J M^-1 J^T)^-1 J qd-`, `qd+ = qd- - M^-1 J^T lambda`; constraints that are
//!   already active (flat foot `q1`, locked knee `q5`) are kept in the same projection.
//! * Ground collision (eq. 7-11): floating-base model `x = (y, z, q1..q6)` of the stance toe
//!   position and the six angles (8 coordinates; the knee lock `qd5 = 0` is a fourth constraint,
//!   equivalent to the paper's 7-DOF knee-locked model), three independent constraints on the swing
//!   foot (toe velocity (y, z) and foot angular velocity zero), right-hand side `M_e qd_e-`.
//! * Relabelling (eq. 13-14) derived from the geometry.

use nalgebra::{SMatrix, SVector};

use crate::dynamics::{mask_held, tree_solve6, Model};
use crate::kinematics::{abs_angles, coeffs, com_coeffs, point_pos, point_vel, rel_angles, st_mul, BodyPoint, Trig};
use std::f64::consts::PI;

/// Result of a projection impact (knee strike, heel strike).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    pub qd: [f64; 6],
    /// Generalised impulse `M (qd+ - qd-)` (non-zero only on the held coordinates).
    pub impulse: [f64; 6],
    /// Linear impulse of the ground on the robot at the stance toe, (Y, Z), N s.
    pub ground: [f64; 2],
}

/// Velocity projection: held coordinates get `qd+ = 0`, `(M qd+)_F = (M qd-)_F` on the free ones.
pub fn project_velocity(model: &Model, q: &[f64; 6], qd: &[f64; 6], held: &[bool; 6]) -> Option<Projection> {
    let t = Trig::from_q(q);
    let m = model.mass_matrix_t(&t);
    let mut p = [0.0; 6];
    for i in 0..6 {
        p[i] = crate::dynamics::dot6(&m[i], qd);
    }
    let mut a = m;
    mask_held(&mut a, |i| held[i]);
    let r: [f64; 6] = std::array::from_fn(|i| if held[i] { 0.0 } else { p[i] });
    let qdp = tree_solve6(&a, &r)?;
    let mut imp = [0.0; 6];
    for i in 0..6 {
        imp[i] = crate::dynamics::dot6(&m[i], &qdp) - p[i];
    }
    let dthd =
        abs_angles(&[qdp[0] - qd[0], qdp[1] - qd[1], qdp[2] - qd[2], qdp[3] - qd[3], qdp[4] - qd[4], qdp[5] - qd[5]]);
    let mut g = [0.0; 2];
    for j in 0..6 {
        g[0] -= model.b[j] * dthd[j] * t.s[j];
        g[1] += model.b[j] * dthd[j] * t.c[j];
    }
    if qdp.iter().chain(imp.iter()).all(|v| v.is_finite()) {
        Some(Projection { qd: qdp, impulse: imp, ground: g })
    } else {
        None
    }
}

/// Knee strike (eq. 4, `J = e5`), keeping `q1` held if `foot_flat`.
pub fn knee_strike(model: &Model, q: &[f64; 6], qd: &[f64; 6], foot_flat: bool) -> Option<Projection> {
    project_velocity(model, q, qd, &[foot_flat, false, false, false, true, false])
}

/// Heel strike of the stance foot (`J = e1`), keeping `q5` held if `knee_locked`.
pub fn heel_strike(model: &Model, q: &[f64; 6], qd: &[f64; 6], knee_locked: bool) -> Option<Projection> {
    project_velocity(model, q, qd, &[true, false, false, false, knee_locked, false])
}

pub type Mat8 = SMatrix<f64, 8, 8>;

/// Floating-base mass matrix in `x = (y, z, q1..q6)` (stance toe position free).
pub fn floating_mass_matrix(model: &Model, q: &[f64; 6]) -> Mat8 {
    let t = Trig::from_q(q);
    let m6 = model.mass_matrix_t(&t);
    let mut by = [0.0; 6];
    let mut bz = [0.0; 6];
    for j in 0..6 {
        by[j] = -model.b[j] * t.s[j];
        bz[j] = model.b[j] * t.c[j];
    }
    let bys = st_mul(&by);
    let bzs = st_mul(&bz);
    let mut me = Mat8::zeros();
    me[(0, 0)] = model.mtot;
    me[(1, 1)] = model.mtot;
    for j in 0..6 {
        me[(0, 2 + j)] = bys[j];
        me[(2 + j, 0)] = bys[j];
        me[(1, 2 + j)] = bzs[j];
        me[(2 + j, 1)] = bzs[j];
        for i in 0..6 {
            me[(2 + i, 2 + j)] = m6[i][j];
        }
    }
    me
}

/// Jacobian (4x8) of the ground-collision constraints in `x = (y, z, q1..q6)`: swing toe velocity
/// (Y, Z), swing foot angular velocity `thd6`, knee rate `qd5`.
pub fn collision_jacobian(model: &Model, q: &[f64; 6]) -> SMatrix<f64, 4, 8> {
    let t = Trig::from_q(q);
    let a = coeffs(&model.params, BodyPoint::SwingToe);
    let mut py = [0.0; 6];
    let mut pz = [0.0; 6];
    for j in 0..6 {
        py[j] = -a[j] * t.s[j];
        pz[j] = a[j] * t.c[j];
    }
    let pys = st_mul(&py);
    let pzs = st_mul(&pz);
    let th6 = st_mul(&[0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let mut j = SMatrix::<f64, 4, 8>::zeros();
    j[(0, 0)] = 1.0;
    j[(1, 1)] = 1.0;
    for k in 0..6 {
        j[(0, 2 + k)] = pys[k];
        j[(1, 2 + k)] = pzs[k];
        j[(2, 2 + k)] = th6[k];
    }
    j[(3, 6)] = 1.0;
    j
}

/// Result of the ground collision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Collision {
    /// Post-impact floating-base velocities `(yd, zd, qd1..qd6)` in the OLD stance frame.
    pub xd: [f64; 8],
    /// Impulses `F = (F_T, F_N)` at the swing toe, the moment impulse about the swing toe on the
    /// swing foot, and the knee-lock impulse (N s, N m s).
    pub impulse: [f64; 4],
    /// Equivalent normal impulses at the swing heel and toe of the moment and normal impulse.
    pub heel_normal: f64,
    pub toe_normal: f64,
    pub kinetic_before: f64,
    pub kinetic_after: f64,
    /// Normal velocity of the old stance toe and heel after the impact.
    pub old_toe_vz: f64,
    pub old_heel_vz: f64,
}

/// Rigid ground collision of the swing foot (eq. 7-11, three independent foot constraints plus the
/// knee lock), solved by the Schur complement of the KKT system.
pub fn ground_collision(model: &Model, q: &[f64; 6], qd: &[f64; 6]) -> Option<Collision> {
    let me = floating_mass_matrix(model, q);
    let jc = collision_jacobian(model, q);
    let xm = SVector::<f64, 8>::from_column_slice(&[0.0, 0.0, qd[0], qd[1], qd[2], qd[3], qd[4], qd[5]]);
    let chol = me.cholesky()?;
    let x = chol.solve(&jc.transpose()); // M^-1 J^T, 8x4
    let a = jc * x; // 4x4
    let f = a.lu().solve(&(-(jc * xm)))?;
    let xp = xm + x * f;
    let ke_b = 0.5 * (xm.transpose() * me * xm)[(0, 0)];
    let ke_a = 0.5 * (xp.transpose() * me * xp)[(0, 0)];
    let t = Trig::from_q(q);
    let th6 = abs_angles(q)[5];
    // moment impulse mu on th6 equals a heel normal impulse f_h with mu = -l6 cos(th6) f_h
    let heel_n = -f[2] / (model.params.l[5] * th6.cos());
    let toe_n = f[1] - heel_n;
    let qdp = [xp[2], xp[3], xp[4], xp[5], xp[6], xp[7]];
    let thd = abs_angles(&qdp);
    let heel = point_vel(&coeffs(&model.params, BodyPoint::StanceHeel), &t, &thd);
    let out = Collision {
        xd: [xp[0], xp[1], xp[2], xp[3], xp[4], xp[5], xp[6], xp[7]],
        impulse: [f[0], f[1], f[2], f[3]],
        heel_normal: heel_n,
        toe_normal: toe_n,
        kinetic_before: ke_b,
        kinetic_after: ke_a,
        old_toe_vz: xp[1],
        old_heel_vz: xp[1] + heel[1],
    };
    if out.xd.iter().chain(out.impulse.iter()).all(|v| v.is_finite()) {
        Some(out)
    } else {
        None
    }
}

/// Wraps into `(-pi, pi]`.
pub fn wrap_pi(a: f64) -> f64 {
    let mut x = a % (2.0 * PI);
    if x <= -PI {
        x += 2.0 * PI;
    } else if x > PI {
        x -= 2.0 * PI;
    }
    x
}

/// Wraps into `[0, 2 pi)`.
pub fn wrap_2pi(a: f64) -> f64 {
    let mut x = a % (2.0 * PI);
    if x < 0.0 {
        x += 2.0 * PI;
    }
    if x >= 2.0 * PI {
        x -= 2.0 * PI;
    }
    x
}

/// Wraps into `(-2 pi, 0]`.
pub fn wrap_neg2pi(a: f64) -> f64 {
    let x = wrap_2pi(a);
    if x == 0.0 {
        0.0
    } else {
        x - 2.0 * PI
    }
}

/// Relabelling (eq. 13-14, derived from the geometry): the old swing foot becomes the stance foot
/// with its toe as the new origin. Needs the knee locked (`q5 = 0`) and post-impact velocities in
/// which the swing toe is at rest. New absolute angles:
/// `th1' = th6 + pi`, `th2' = th4 + pi`, `th3' = th3`, `th4' = th5' = th2 + pi`, `th6' = th1 + pi`;
/// rates likewise (`thd1' = thd6`, `thd2' = thd4`, `thd3' = thd3`, `thd4' = thd5' = thd2`,
/// `thd6' = thd1`). Angles are wrapped: `q1` into `[0, 2pi)`, `q4` into `(-2pi, 0]`, the others
/// into `(-pi, pi]`.
pub fn relabel(q: &[f64; 6], qd: &[f64; 6]) -> ([f64; 6], [f64; 6]) {
    let th = abs_angles(q);
    let thd = abs_angles(qd);
    let nth = [th[5] + PI, th[3] + PI, th[2], th[1] + PI, th[1] + PI, th[0] + PI];
    let nthd = [thd[5], thd[3], thd[2], thd[1], thd[1], thd[0]];
    let mut nq = rel_angles(&nth);
    let mut nqd = rel_angles(&nthd);
    nq[0] = wrap_2pi(nq[0]);
    nq[1] = wrap_pi(nq[1]);
    nq[2] = wrap_pi(nq[2]);
    nq[3] = wrap_neg2pi(nq[3]);
    nq[4] = 0.0;
    nq[5] = wrap_pi(nq[5]);
    nqd[4] = 0.0;
    (nq, nqd)
}

/// Angular momentum about point `pt` (stance frame) of the whole robot with floating-base velocity
/// `xd = (yd, zd, qd1..qd6)`; `skip_swing_foot` leaves segment 6 out.
pub fn angular_momentum(model: &Model, q: &[f64; 6], xd: &[f64; 8], pt: [f64; 2], skip_swing_foot: bool) -> f64 {
    let p = &model.params;
    let t = Trig::from_q(q);
    let qd = [xd[2], xd[3], xd[4], xd[5], xd[6], xd[7]];
    let thd = abs_angles(&qd);
    let a = com_coeffs(p);
    let mut h = 0.0;
    let n = if skip_swing_foot { 5 } else { 6 };
    for k in 0..n {
        let r = point_pos(&a[k], &t);
        let v = point_vel(&a[k], &t, &thd);
        let v = [v[0] + xd[0], v[1] + xd[1]];
        h += p.m[k] * ((r[0] - pt[0]) * v[1] - (r[1] - pt[1]) * v[0]) + p.inertia[k] * thd[k];
    }
    h
}
