//! Fast constrained dynamics of the contact sets in the paper's six angles, the pin at rest: [`Model`]'s tree solves and a fixed-size Schur complement, no allocation.
//!
//! The stance foot's point on the ground is the chain's pin, at rest: the stance toe whenever it is
//! in the set (codes 2 and 3), else the stance heel (code 1). The pin's own rows are then exact, so
//! the floating base of [`super::domain::dynamics`] drops out and the set is solved in `q`:
//! `M(q) qdd + h = tau' + d + tau_s + J_q^T lambda` for the other foot's rows
//! `J_q qdd = -Jdot qd` (at most three: toe tangential, toe normal, heel normal for a flat other
//! foot, as [`super::domain::constraint_rows`]), with `q1` held for a flat stance foot and `q5` for a
//! locked knee exactly as [`Model::accel`] holds them: [`Model`]'s `L^T L` factorisation of the
//! reduced mass matrix, `1 + k` tree solves and the `k x k` Schur complement `J M^-1 J^T` by a
//! stack Cholesky, one step of iterative refinement (as the reference). Pinned at the heel the
//! same equations hold with every point taken from the heel ([`Model::pinned_at_heel`]).
//!
//! The forces: the other foot's from the multipliers; the stance foot carries the rest of the
//! robot's momentum balance (`sum_k m_k a_k - m g`, [`reaction_force`]), its flat-foot heel the
//! moment `lambda_1` on `q1` (`n_heel = lambda_1 / (l1 cos th1)`), the knee lock the multiplier on
//! `q5`. Where the Schur complement is ill-conditioned (the reference's test) or the stance foot is
//! in the air, the reference [`super::domain::dynamics`] is called (`rank_deficient` from it).

use nalgebra::SMatrix;

use super::domain::{ContactForces, ContactPoint, ContactSet, Dynamics};
use super::points::{chain_rows, NX};
use crate::contact::reaction_force;
use crate::dynamics::{dot6, Accel, Constraints, Model, StateTerms};
use crate::kinematics::{BodyPoint, Trig};

/// The other foot's constraint rows: the point and the direction (0 tangential, 1 normal).
#[derive(Clone, Copy, Debug)]
struct OtherRows {
    n: usize,
    kind: [(ContactPoint, usize); 3],
    /// `J_q` of each row (6 angles).
    jac: [[f64; 6]; 3],
    /// `-Jdot qd`.
    c: [f64; 3],
}

/// Constrained dynamics of `set` at the paper's state `(q, qd)` (the pin at rest, see the module
/// documentation) for the joint torques `tau` (`tau[0]` ignored) and the disturbance `d`, the knee
/// held if `knee_locked`: the same data as [`super::domain::dynamics`] at the floating-base state of
/// the pin (`xdd`'s base accelerations those of the stance toe: zero when it is the pin). `None`
/// if the mass matrix is not positive definite or a value is not finite.
pub fn dynamics(
    model: &Model,
    set: ContactSet,
    q: &[f64; 6],
    qd: &[f64; 6],
    tau: &[f64; 6],
    d: &[f64; 6],
    knee_locked: bool,
) -> Option<Dynamics> {
    let heel = match set.stance_code() {
        2 | 3 => false,
        1 => true,
        _ => return reference(model, set, q, qd, tau, d, knee_locked),
    };
    let heel_model;
    let m = if heel {
        heel_model = model.pinned_at_heel();
        &heel_model
    } else {
        model
    };
    let cons = Constraints { foot: set.stance_code() == 3, knee: knee_locked };
    let s = m.state_terms(q, qd, cons);
    if !s.factor_ok {
        return None;
    }
    let rows = other_rows(model, &s.trig, &s.thd, set, heel);
    let f = s.forces(tau, d);
    let sol = match rows.n {
        0 => Some((s.solve_free(&f), [0.0; 3])),
        1 => schur::<1, 2>(&s, &f, &rows),
        2 => schur::<2, 3>(&s, &f, &rows),
        _ => schur::<3, 4>(&s, &f, &rows),
    };
    let Some((qdd, lam)) = sol else {
        return reference(model, set, q, qd, tau, d, knee_locked);
    };
    // the generalised constraint forces on the held coordinates: what the other foot does not carry
    let held_force =
        |row: &[f64; 6], i: usize| dot6(row, &qdd) - f[i] - (0..rows.n).map(|k| rows.jac[k][i] * lam[k]).sum::<f64>();
    let lambda_foot = if cons.foot { held_force(&s.m0, 0) } else { 0.0 };
    let knee = if cons.knee { held_force(&s.m4, 4) } else { 0.0 };
    let acc = Accel { qdd, lambda_foot, lambda_knee: knee, trig: s.trig, thd: s.thd, ok: true };
    let total = reaction_force(m, &acc);
    let forces = forces(model, set, &rows, &lam, total, lambda_foot, knee, &s.trig);
    let mut xdd = [0.0; NX];
    xdd[2..].copy_from_slice(&qdd);
    if heel {
        // the stance toe at -l1 e(th1) from the heel at rest
        let (l, t) = (model.params.l[0], &s.trig);
        let w2 = qd[0] * qd[0];
        xdd[0] = l * (t.s[0] * qdd[0] + t.c[0] * w2);
        xdd[1] = -l * (t.c[0] * qdd[0] - t.s[0] * w2);
    }
    let finite = xdd.iter().all(|v| v.is_finite())
        && forces.point.iter().flatten().all(|v| v.is_finite())
        && forces.knee.is_finite();
    finite.then_some(Dynamics { xdd, qdd, forces, rank_deficient: false })
}

/// The reference [`super::domain::dynamics`] at the floating-base state of the pin.
#[cold]
#[inline(never)]
fn reference(
    model: &Model,
    set: ContactSet,
    q: &[f64; 6],
    qd: &[f64; 6],
    tau: &[f64; 6],
    d: &[f64; 6],
    knee_locked: bool,
) -> Option<Dynamics> {
    let (mut x, mut xd) = super::points::floating(q, qd);
    if !set.contains(ContactPoint::StanceToe) && set.contains(ContactPoint::StanceHeel) {
        // the stance toe placed and moving so that the heel is at the origin and at rest
        let t = Trig::from_q(q);
        let (s, c, l) = (t.s[0], t.c[0], model.params.l[0]);
        x[0] = -l * c;
        x[1] = -l * s;
        xd[0] = l * s * qd[0];
        xd[1] = -l * c * qd[0];
    }
    super::domain::dynamics(model, set, &x, &xd, tau, d, knee_locked)
}

/// The other foot's rows of `set` relative to the pin (the stance toe, or the heel if `heel`).
#[inline(always)]
fn other_rows(model: &Model, t: &Trig, thd: &[f64; 6], set: ContactSet, heel: bool) -> OtherRows {
    let mut out = OtherRows { n: 0, kind: [(ContactPoint::OtherToe, 0); 3], jac: [[0.0; 6]; 3], c: [0.0; 3] };
    let flat = set.other_code() == 3;
    for (cp, bp) in [(ContactPoint::OtherHeel, BodyPoint::SwingHeel), (ContactPoint::OtherToe, BodyPoint::SwingToe)] {
        if !set.contains(cp) {
            continue;
        }
        let l = &model.params.l;
        let toe = if bp == BodyPoint::SwingToe { l[5] } else { 0.0 };
        let a = [if heel { 0.0 } else { l[0] }, l[1], 0.0, l[3], l[4], toe];
        let (jy, jz, acc) = chain_rows(&a, t, thd);
        if !(flat && cp == ContactPoint::OtherHeel) {
            out.kind[out.n] = (cp, 0);
            out.jac[out.n] = jy;
            out.c[out.n] = -acc[0];
            out.n += 1;
        }
        out.kind[out.n] = (cp, 1);
        out.jac[out.n] = jz;
        out.c[out.n] = -acc[1];
        out.n += 1;
    }
    out
}

/// `qdd = a0 + X lambda`, `X = M_FF^-1 J_F^T` (`a0` and `X` by one tree solve of `C = N + 1`
/// columns), with `(J_F X) lambda = c - J_F a0` by a fixed-size Cholesky, one step of refinement
/// on `c - J qdd`; `None` if the Schur complement fails the reference's condition test
/// (`lo^2 > 1e-10 hi^2` on its Cholesky diagonal).
#[inline(always)]
fn schur<const N: usize, const C: usize>(
    s: &StateTerms,
    f: &[f64; 6],
    rows: &OtherRows,
) -> Option<([f64; 6], [f64; 3])> {
    debug_assert_eq!(C, N + 1);
    let cons = s.cons;
    // column 0 the forces, column 1 + k the masked row k
    let mut cols: [[f64; C]; 6] = std::array::from_fn(|i| {
        std::array::from_fn(|c| match (cons.held(i), c) {
            (true, _) => 0.0,
            (false, 0) => f[i],
            (false, c) => rows.jac[c - 1][i],
        })
    });
    let jf: [[f64; 6]; N] = std::array::from_fn(|k| std::array::from_fn(|i| cols[i][k + 1]));
    s.solve_free_cols(&mut cols);
    let a0: [f64; 6] = std::array::from_fn(|i| cols[i][0]);
    let xdot = |k: usize, v: &[f64; 6]| (0..6).map(|i| cols[i][k + 1] * v[i]).sum::<f64>();
    let chol = Chol::<N>::factor(&SMatrix::from_fn(|i, j| if i >= j { xdot(j, &jf[i]) } else { 0.0 }))?;
    let add = |qdd: &mut [f64; 6], l: &[f64; N]| {
        for i in 0..6 {
            for k in 0..N {
                qdd[i] += cols[i][k + 1] * l[k];
            }
        }
    };
    let mut lam = chol.solve(std::array::from_fn(|i| rows.c[i] - dot6(&jf[i], &a0)));
    let mut qdd = a0;
    add(&mut qdd, &lam);
    let dl = chol.solve(std::array::from_fn(|i| rows.c[i] - dot6(&jf[i], &qdd)));
    add(&mut qdd, &dl);
    for k in 0..N {
        lam[k] += dl[k];
    }
    Some((qdd, std::array::from_fn(|k| if k < N { lam[k] } else { 0.0 })))
}

/// The Cholesky factor `L L^T` of a small symmetric positive definite matrix (its lower triangle
/// read), on the stack.
struct Chol<const N: usize> {
    l: SMatrix<f64, N, N>,
    /// The reciprocals of `L`'s diagonal.
    inv: [f64; N],
}

impl<const N: usize> Chol<N> {
    /// `None` unless positive definite with the reference's condition estimate: the squared ratio
    /// of `L`'s smallest to largest diagonal entry above `1e-10`.
    #[inline(always)]
    fn factor(a: &SMatrix<f64, N, N>) -> Option<Self> {
        let mut l = SMatrix::<f64, N, N>::zeros();
        let mut inv = [0.0; N];
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for j in 0..N {
            let mut s = a[(j, j)];
            for k in 0..j {
                s -= l[(j, k)] * l[(j, k)];
            }
            if !(s > 0.0) {
                return None;
            }
            let d = s.sqrt();
            (lo, hi) = (lo.min(d), hi.max(d));
            l[(j, j)] = d;
            inv[j] = 1.0 / d;
            for i in j + 1..N {
                let mut s = a[(i, j)];
                for k in 0..j {
                    s -= l[(i, k)] * l[(j, k)];
                }
                l[(i, j)] = s * inv[j];
            }
        }
        (lo * lo > 1e-10 * hi * hi).then_some(Chol { l, inv })
    }

    /// Solves `L L^T x = b`.
    #[inline(always)]
    fn solve(&self, mut b: [f64; N]) -> [f64; N] {
        for i in 0..N {
            for k in 0..i {
                b[i] -= self.l[(i, k)] * b[k];
            }
            b[i] *= self.inv[i];
        }
        for i in (0..N).rev() {
            for k in i + 1..N {
                b[i] -= self.l[(k, i)] * b[k];
            }
            b[i] *= self.inv[i];
        }
        b
    }
}

/// Every contact force from the other foot's multipliers, the robot's total ground force `total`
/// and the moment on `q1` of a flat stance foot (see the module documentation).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn forces(
    model: &Model,
    set: ContactSet,
    rows: &OtherRows,
    lam: &[f64; 3],
    total: [f64; 2],
    lambda_foot: f64,
    knee: f64,
    t: &Trig,
) -> ContactForces {
    let p = &model.params;
    let mut out = ContactForces { knee, ..Default::default() };
    for k in 0..rows.n {
        let (cp, dir) = rows.kind[k];
        out.point[cp as usize][dir] = lam[k];
    }
    let (sh, st, oh, ot) = (
        ContactPoint::StanceHeel as usize,
        ContactPoint::StanceToe as usize,
        ContactPoint::OtherHeel as usize,
        ContactPoint::OtherToe as usize,
    );
    // a flat foot's tangential force is known as a total (on its toe's row): split by the normals
    let split = |pt: &mut [[f64; 2]; 4], h: usize, to: usize, tang: f64| {
        let n = pt[h][1] + pt[to][1];
        let (rh, rt) = if n != 0.0 { (pt[h][1] / n, pt[to][1] / n) } else { (0.5, 0.5) };
        pt[h][0] = tang * rh;
        pt[to][0] = tang * rt;
    };
    if set.other_code() == 3 {
        let tang = out.point[ot][0];
        split(&mut out.point, oh, ot, tang);
    }
    let other = [out.point[oh][0] + out.point[ot][0], out.point[oh][1] + out.point[ot][1]];
    let stance = [total[0] - other[0], total[1] - other[1]];
    match set.stance_code() {
        1 => out.point[sh] = stance,
        2 => out.point[st] = stance,
        _ => {
            let n_heel = lambda_foot / (p.l[0] * t.c[0]);
            out.point[sh][1] = n_heel;
            out.point[st][1] = stance[1] - n_heel;
            split(&mut out.point, sh, st, stance[0]);
        }
    }
    for (f, (h, to, code, l)) in
        [(sh, st, set.stance_code(), p.l[0]), (oh, ot, set.other_code(), p.l[5])].into_iter().enumerate()
    {
        out.foot[f] = [out.point[h][0] + out.point[to][0], out.point[h][1] + out.point[to][1]];
        out.cop[f] = match code {
            0 | 1 => 0.0,
            2 => l,
            _ => l * out.point[to][1] / out.foot[f][1],
        };
    }
    out
}
