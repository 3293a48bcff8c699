//! Fast constrained dynamics of the contact sets in the paper's six angles, the pin at rest: [`Model`]'s tree solves and a fixed-size Schur complement, no allocation.
//!
//! The stance foot's point on the ground is the chain's pin, at rest: the stance toe whenever it is
//! in the set (codes 2 and 3), else the stance heel (code 1). The pin's own rows are then exact, so
//! the floating base of [`super::domain::dynamics`] drops out and the set is solved in `q`:
//! `M(q) qdd + h = tau' + d + tau_s + J_q^T lambda` for the other foot's rows
//! `J_q qdd = -Jdot qd` (at most three: toe tangential, toe normal, heel normal for a flat other
//! foot, as [`super::domain::constraint_rows`]), with `q1` held for a flat stance foot and `q5` for a
//! locked knee exactly as [`Model::accel`] holds them. With [`Model`]'s factorisation
//! `M_FF = L^T L` of the reduced mass matrix: `g = L^-T f` and `Y = L^-T J^T` by one half solve of
//! `1 + k` columns, the `k x k` Schur complement `J M^-1 J^T = Y^T Y` by a stack Cholesky,
//! `lambda` from `Y^T Y lambda = c - Y^T g`, `qdd = L^-1 (g + Y lambda)` by the other half of one
//! column. When the Schur complement is not well conditioned (its Cholesky diagonal's squared
//! ratio below [`REFINE_BELOW`]) one step of iterative refinement on the constraint residual
//! `c - Y^T (g + Y lambda)`. Pinned at the heel the same equations hold with every point taken from
//! the heel ([`Model::pinned_at_heel`], its constants kept in the model). Each combination of the
//! pin, the held coordinates and the other foot's code is a function of its own, the held
//! coordinates left out of the factorisation and the solves at compile time (they only add exact
//! zeros), and so are the rows' structural zeros (no row has the torso, a heel's not the other
//! foot); with no other foot the result is [`Model::accel`]'s bit for bit.
//!
//! The forces: the other foot's from the multipliers; the stance foot carries the rest of the
//! robot's momentum balance (`sum_k m_k a_k - m g`, [`crate::contact::reaction_force`]), its
//! flat-foot heel the moment `lambda_1` on `q1` (`n_heel = lambda_1 / (l1 cos th1)`), the knee lock
//! the multiplier on `q5`. Where the Schur complement is ill-conditioned (the reference's test) or
//! the stance foot is in the air, the reference [`super::domain::dynamics`] is called
//! (`rank_deficient` from it).

use super::domain::{ContactForces, ContactPoint, ContactSet, Dynamics};
use super::points::chain_rows_abs;
use crate::dynamics::{dot6, Constraints, Model, StateTerms};
use crate::kinematics::{abs_angles, st_mul, Trig};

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
    let mut out = Dynamics::default();
    dynamics_into(model, set, q, qd, tau, d, knee_locked, &mut out).then_some(out)
}

/// [`dynamics`] written into `out` (the integrator's right-hand side, without moving the result):
/// `false` where [`dynamics`] is `None` (`out` is then unspecified).
#[allow(clippy::too_many_arguments)]
pub fn dynamics_into(
    model: &Model,
    set: ContactSet,
    q: &[f64; 6],
    qd: &[f64; 6],
    tau: &[f64; 6],
    d: &[f64; 6],
    knee_locked: bool,
    out: &mut Dynamics,
) -> bool {
    let e = Eval { model, set, q, qd, tau, d, knee_locked };
    // one function per pin, held coordinates and number of rows, indexed by the set and the knee
    CASES[usize::from(set.0 & 15) * 2 + usize::from(knee_locked)](&e, out)
}

/// One case of [`dynamics_into`].
type Case = for<'a, 'b, 'c> fn(&'a Eval<'b>, &'c mut Dynamics) -> bool;

/// The set pinned and solved as [`Eval::pinned`] with the pin and held coordinates of the stance
/// code `STANCE` (1 heel, 2 toe, 3 flat) and the knee (`KNEE`), the other foot's code `OTHER`
/// on `N = C - 1` rows; the reference for a stance foot in the air (`STANCE = 0`).
#[inline(never)]
fn case<const STANCE: u8, const OTHER: u8, const N: usize, const C: usize, const KNEE: bool>(
    e: &Eval<'_>,
    out: &mut Dynamics,
) -> bool {
    match STANCE {
        1 => e.pinned::<true, N, C, OTHER, false, KNEE>(out),
        2 => e.pinned::<false, N, C, OTHER, false, KNEE>(out),
        3 => e.pinned::<false, N, C, OTHER, true, KNEE>(out),
        _ => e.reference_into(out),
    }
}

/// [`case`] of each index `2 set + knee` ([`ContactSet`]'s bits: stance code `set & 3`, other
/// code `set >> 2`).
const CASES: [Case; 32] = {
    macro_rules! by_other {
        ($o:literal, $n:literal, $c:literal) => {
            [
                case::<0, $o, $n, $c, false>,
                case::<0, $o, $n, $c, true>,
                case::<1, $o, $n, $c, false>,
                case::<1, $o, $n, $c, true>,
                case::<2, $o, $n, $c, false>,
                case::<2, $o, $n, $c, true>,
                case::<3, $o, $n, $c, false>,
                case::<3, $o, $n, $c, true>,
            ]
        };
    }
    let rows: [[Case; 8]; 4] = [by_other!(0, 0, 1), by_other!(1, 2, 3), by_other!(2, 2, 3), by_other!(3, 3, 4)];
    let mut all: [Case; 32] = [rows[0][0]; 32];
    let mut i = 0;
    while i < 32 {
        all[i] = rows[i / 8][i % 8];
        i += 1;
    }
    all
};

/// One evaluation's arguments.
#[derive(Clone, Copy)]
struct Eval<'a> {
    model: &'a Model,
    set: ContactSet,
    q: &'a [f64; 6],
    qd: &'a [f64; 6],
    tau: &'a [f64; 6],
    d: &'a [f64; 6],
    knee_locked: bool,
}

/// The other foot's `N` constraint rows: `J_q` of each (6 angles, unmasked) and `c = -Jdot qd`. Their
/// order is [`super::domain::constraint_rows`]'s: tangential and normal of the point for a foot on
/// its heel or its toe (`N = 2`); heel normal, toe tangential, toe normal for a flat foot (`N = 3`).
struct Rows<const N: usize> {
    jac: [[f64; 6]; N],
    c: [f64; N],
}

impl Eval<'_> {
    /// The set pinned at the stance toe, or at the stance heel if `HEEL`, `q1` held if `FOOT` (a
    /// flat stance foot) and `q5` if `KNEE`, the other foot's code `OTHER` (the set's) on `N` rows
    /// (`C = N + 1`): the state terms, the other foot's rows relative to the pin (see [`Rows`]) and
    /// the solve.
    #[inline(always)]
    fn pinned<const HEEL: bool, const N: usize, const C: usize, const OTHER: u8, const FOOT: bool, const KNEE: bool>(
        &self,
        out: &mut Dynamics,
    ) -> bool {
        let cons = Constraints { foot: FOOT, knee: KNEE };
        let mut s = StateTerms::default();
        self.model.pinned_terms_into::<HEEL, FOOT, KNEE>(self.q, self.qd, cons, &mut s);
        if !s.factor_ok {
            return false;
        }
        let [heel, toe] = other_foot_rows::<HEEL>(&self.model.params.l, &s.trig, &s.thd);
        let mut rows = Rows { jac: [[0.0; 6]; N], c: [0.0; N] };
        match N {
            0 => {}
            2 => {
                let (jy, jz, a) = if OTHER == 1 { heel } else { toe };
                rows.jac[..2].copy_from_slice(&[jy, jz]);
                rows.c[..2].copy_from_slice(&[-a[0], -a[1]]);
            }
            _ => {
                let ((_, hz, ha), (ty, tz, ta)) = (heel, toe);
                rows.jac.copy_from_slice(&[hz, ty, tz]);
                rows.c.copy_from_slice(&[-ha[1], -ta[0], -ta[1]]);
            }
        }
        debug_assert_eq!(OTHER, self.set.other_code());
        match self.solve::<HEEL, N, C, OTHER, FOOT, KNEE>(&s, &rows, out) {
            Some(finite) => finite,
            None => self.reference_into(out),
        }
    }

    /// The solve of the module documentation for the other foot's `N` rows, `q1` held if `FOOT`
    /// and `q5` if `KNEE` (left out of the half solves and of the sums), then the constraint forces
    /// and the contact forces, into `out`. `None` if the Schur complement fails the reference's
    /// condition test (`lo^2 > 1e-10 hi^2` on its Cholesky diagonal), else whether every value is
    /// finite. The rows' structural zeros are left out of the half solve and the sums: no row has
    /// the torso (`q3`, the tree's leaf 2), a heel's not the other foot (`q6`, the leaf 5).
    #[inline(always)]
    fn solve<const HEEL: bool, const N: usize, const C: usize, const OTHER: u8, const FOOT: bool, const KNEE: bool>(
        &self,
        s: &StateTerms,
        rows: &Rows<N>,
        out: &mut Dynamics,
    ) -> Option<bool> {
        debug_assert_eq!(C, N + 1);
        let held = |i: usize| (FOOT && i == 0) || (KNEE && i == 4);
        let f = s.forces(self.tau, self.d);
        // column 0 the forces, column 1 + k the masked row k; then `L^-T` of them: `g` and `Y`
        let mut y: [[f64; C]; 6] = std::array::from_fn(|i| {
            std::array::from_fn(|k| match (held(i), k) {
                (true, _) => 0.0,
                (false, 0) => f[i],
                (false, k) => rows.jac[k - 1][i],
            })
        });
        // row `k` is zero on coordinate `i` (held, or not on the point's path)
        let heel_row = |k: usize| (N == 3 && k == 0) || (N == 2 && OTHER == 1);
        let zero = |i: usize, k: usize| held(i) || i == 2 || (i == 5 && heel_row(k));
        debug_assert!((0..N).all(|k| (0..6).all(|i| !zero(i, k) || held(i) || rows.jac[k][i] == 0.0)));
        let zero5 = (0..N).filter(|&k| heel_row(k)).fold(0u8, |m, k| m | 1 << (k + 1));
        s.half_solve_cols::<C, FOOT, KNEE>(&mut y, ((1u8 << C) - 1) & !1, zero5);
        // `z = g + Y lambda`, `qdd = L^-1 z`
        let mut z: [[f64; 1]; 6] = std::array::from_fn(|i| [y[i][0]]);
        let mut lam = [0.0; N];
        if N > 0 {
            // `Y^T v` of column `1 + k` (its rows' structural zeros left out)
            let ydot = |k: usize, v: &dyn Fn(usize) -> f64| {
                let mut acc = -0.0;
                for i in 0..6 {
                    if !zero(i, k) {
                        acc += y[i][k + 1] * v(i);
                    }
                }
                acc
            };
            // the Schur complement's lower triangle, `(Y^T Y)_ij`
            let chol = Chol::<N>::factor(&std::array::from_fn(|i| {
                std::array::from_fn(|j| {
                    let mut acc = -0.0;
                    for r in 0..6 {
                        if i >= j && !zero(r, i) && !zero(r, j) {
                            acc += y[r][j + 1] * y[r][i + 1];
                        }
                    }
                    acc
                })
            }))?;
            let add = |z: &mut [[f64; 1]; 6], l: &[f64; N]| {
                for i in 0..6 {
                    for k in 0..N {
                        if !zero(i, k) {
                            z[i][0] += y[i][k + 1] * l[k];
                        }
                    }
                }
            };
            // `J qdd = Y^T z`
            lam = chol.solve(std::array::from_fn(|k| rows.c[k] - ydot(k, &|i| z[i][0])));
            add(&mut z, &lam);
            if !chol.well_conditioned {
                let dl = chol.solve(std::array::from_fn(|k| rows.c[k] - ydot(k, &|i| z[i][0])));
                add(&mut z, &dl);
                for k in 0..N {
                    lam[k] += dl[k];
                }
            }
        }
        s.half_solve_back::<FOOT, KNEE>(&mut z);
        let qdd: [f64; 6] = std::array::from_fn(|i| z[i][0]);
        // the generalised constraint forces on the held coordinates: what the other foot does not carry
        let held_force =
            |row: &[f64; 6], i: usize| dot6(row, &qdd) - f[i] - (0..N).map(|k| rows.jac[k][i] * lam[k]).sum::<f64>();
        let lambda_foot = if FOOT { held_force(&s.m0, 0) } else { 0.0 };
        let knee = if KNEE { held_force(&s.m4, 4) } else { 0.0 };
        let total = self.reaction::<HEEL>(s, &qdd);
        // the stance foot's code (a constant here): on its heel, flat or on its toe
        let stance = match (HEEL, FOOT) {
            (true, _) => 1,
            (false, true) => 3,
            (false, false) => 2,
        };
        let (pt, foot) = self.points::<N, OTHER>(stance, &lam, total, lambda_foot, &s.trig);
        let base = if HEEL {
            // the stance toe at -l1 e(th1) from the heel at rest
            let (l, t, qd) = (self.model.params.l[0], &s.trig, self.qd);
            let w2 = qd[0] * qd[0];
            [l * (t.s[0] * qdd[0] + t.c[0] * w2), -l * (t.c[0] * qdd[0] - t.s[0] * w2)]
        } else {
            [0.0; 2]
        };
        // every value is finite if the sum of the accelerations, the feet's totals (sums of the
        // points' forces) and the knee's is (a non-finite term makes the sum so)
        let sum = base.iter().chain(&qdd).chain(foot.iter().flatten()).fold(knee, |a, v| a + v);
        out.xdd[..2].copy_from_slice(&base);
        out.xdd[2..].copy_from_slice(&qdd);
        out.qdd = qdd;
        self.feet::<N, OTHER>(stance, &pt, foot, knee, &mut out.forces);
        out.rank_deficient = false;
        // (else look at each: the sum may have overflowed)
        Some(sum.is_finite() || all_finite(out))
    }

    /// The robot's total ground force, `sum_k m_k a_k - m g` ([`crate::contact::reaction_force`]
    /// of the chain pinned at the toe, or at the heel if `HEEL`).
    #[inline(always)]
    fn reaction<const HEEL: bool>(&self, s: &StateTerms, qdd: &[f64; 6]) -> [f64; 2] {
        let m = self.model;
        let (t, thd) = (&s.trig, &s.thd);
        let thdd = abs_angles(qdd);
        let mut f = [0.0; 2];
        for j in 0..6 {
            let b = if j == 0 { m.b0(HEEL) } else { m.b[j] };
            let w2 = thd[j] * thd[j];
            // the two components as one pair: `b (thdd (-s, c) - w2 (c, s))`
            let (u, v) = ([-t.s[j], t.c[j]], [t.c[j], t.s[j]]);
            let term: [f64; 2] = std::array::from_fn(|k| b * (thdd[j] * u[k] - w2 * v[k]));
            f = [f[0] + term[0], f[1] + term[1]];
        }
        [f[0] - m.mtot * m.grav[0], f[1] - m.mtot * m.grav[1]]
    }

    /// Every point's contact force from the other foot's multipliers `lam` (see [`Rows`]),
    /// the robot's total ground force `total` and the moment on `q1` of a flat stance foot (see the
    /// module documentation), for the stance foot's code `stance_code`; and the feet's totals (a
    /// foot on one point: that point's force).
    #[inline(always)]
    fn points<const N: usize, const OTHER: u8>(
        &self,
        stance_code: u8,
        lam: &[f64; N],
        total: [f64; 2],
        lambda_foot: f64,
        t: &Trig,
    ) -> ([[f64; 2]; 4], [[f64; 2]; 2]) {
        let (sh, st, oh, ot) = POINTS;
        let mut pt = [[0.0; 2]; 4];
        // a flat foot's tangential force is known as a total (on its toe's row): split by the normals
        let split = |pt: &mut [[f64; 2]; 4], h: usize, to: usize, tang: f64| {
            let n = pt[h][1] + pt[to][1];
            let (rh, rt) = if n != 0.0 { (pt[h][1] / n, pt[to][1] / n) } else { (0.5, 0.5) };
            pt[h][0] = tang * rh;
            pt[to][0] = tang * rt;
        };
        match N {
            0 => {}
            2 => {
                // the other foot on its heel (code 1) or its toe (code 2)
                let (on_heel, l) = (OTHER == 1, [lam[0], lam[1]]);
                pt[oh] = if on_heel { l } else { [0.0; 2] };
                pt[ot] = if on_heel { [0.0; 2] } else { l };
            }
            _ => {
                pt[oh][1] = lam[0];
                pt[ot] = [lam[1], lam[2]];
                split(&mut pt, oh, ot, lam[1]);
            }
        }
        let sum = |pt: &[[f64; 2]; 4], h: usize, to: usize| [pt[h][0] + pt[to][0], pt[h][1] + pt[to][1]];
        let other = match N {
            0 => [0.0; 2],
            2 => [lam[0], lam[1]],
            _ => sum(&pt, oh, ot),
        };
        let stance = [total[0] - other[0], total[1] - other[1]];
        let stance_total = match stance_code {
            1 => {
                pt[sh] = stance;
                stance
            }
            2 => {
                pt[st] = stance;
                stance
            }
            _ => {
                let n_heel = lambda_foot / (self.model.params.l[0] * t.c[0]);
                pt[sh][1] = n_heel;
                pt[st][1] = stance[1] - n_heel;
                split(&mut pt, sh, st, stance[0]);
                sum(&pt, sh, st)
            }
        };
        (pt, [stance_total, other])
    }

    /// The contact forces of the points `pt`, the feet's totals `foot` and centres of pressure and
    /// the knee multiplier, into `out`, for the stance foot's code `stance_code` and `N` rows of the
    /// other.
    #[inline(always)]
    fn feet<const N: usize, const OTHER: u8>(
        &self,
        stance_code: u8,
        pt: &[[f64; 2]; 4],
        foot: [[f64; 2]; 2],
        knee: f64,
        out: &mut ContactForces,
    ) {
        let l = &self.model.params.l;
        let (st, ot) = (POINTS.1, POINTS.3);
        out.point = *pt;
        out.cop[0] = match stance_code {
            1 => 0.0,
            2 => l[0],
            _ => l[0] * pt[st][1] / foot[0][1],
        };
        out.cop[1] = match N {
            0 => 0.0,
            2 if OTHER == 1 => 0.0,
            2 => l[5],
            _ => l[5] * pt[ot][1] / foot[1][1],
        };
        out.foot = foot;
        out.knee = knee;
    }

    /// The reference [`super::domain::dynamics`] at the floating-base state of the pin, into `out`.
    #[cold]
    #[inline(never)]
    fn reference_into(&self, out: &mut Dynamics) -> bool {
        match reference(self.model, self.set, self.q, self.qd, self.tau, self.d, self.knee_locked) {
            Some(r) => {
                *out = r;
                true
            }
            None => false,
        }
    }
}

/// Whether every acceleration, point force and the knee multiplier of `d` is finite.
#[cold]
#[inline(never)]
fn all_finite(d: &Dynamics) -> bool {
    d.xdd.iter().chain(d.forces.point.iter().flatten()).chain([&d.forces.knee]).all(|v| v.is_finite())
}

/// The indices of the stance heel, the stance toe, the other heel and the other toe in
/// [`ContactForces::point`].
const POINTS: (usize, usize, usize, usize) = (
    ContactPoint::StanceHeel as usize,
    ContactPoint::StanceToe as usize,
    ContactPoint::OtherHeel as usize,
    ContactPoint::OtherToe as usize,
);

/// A chain point's angle Jacobian rows `(d y / d q, d z / d q)` and `Jdot qd`.
type PointRows = ([f64; 6], [f64; 6], [f64; 2]);

/// The other foot's heel (its ankle) and toe relative to the pin, the stance toe or the heel if
/// `HEEL`: [`chain_rows_abs`] of the segments on the heel's path from the pin (the stance foot unless
/// pinned at its heel, the stance leg, the other thigh and shank), the toe's from them and the other
/// foot's segment.
#[inline(always)]
fn other_foot_rows<const HEEL: bool>(l: &[f64; 6], t: &Trig, thd: &[f64; 6]) -> [PointRows; 2] {
    let a = [if HEEL { 0.0 } else { l[0] }, l[1], 0.0, l[3], l[4], l[5]];
    let (mut jy, mut jz, acc) =
        if HEEL { chain_rows_abs::<0b01_1010>(&a, t, thd) } else { chain_rows_abs::<0b01_1011>(&a, t, thd) };
    let heel = (st_mul(&jy), st_mul(&jz), acc);
    let (fy, fz, fa) = chain_rows_abs::<0b10_0000>(&a, t, thd);
    (jy[5], jz[5]) = (fy[5], fz[5]);
    [heel, (st_mul(&jy), st_mul(&jz), [acc[0] + fa[0], acc[1] + fa[1]])]
}

/// The reference [`super::domain::dynamics`] at the floating-base state of the pin.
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

/// The Cholesky factor `L L^T` of a small symmetric positive definite matrix (its lower triangle
/// read), on the stack.
struct Chol<const N: usize> {
    /// `L` (lower triangle; the rest is not read).
    l: [[f64; N]; N],
    /// The reciprocals of `L`'s diagonal.
    inv: [f64; N],
    /// The squared ratio of `L`'s smallest to largest diagonal entry is at least [`REFINE_BELOW`].
    well_conditioned: bool,
}

/// The Schur complement's condition estimate (the squared ratio of its Cholesky factor's smallest to
/// largest diagonal entry) below which the solve takes one step of iterative refinement. (Above it,
/// a condition number below about 100, the step changes the results by rounding only: the largest
/// differences to the reference in `plant/tests/minimal.rs` are those of refining always.)
pub const REFINE_BELOW: f64 = 1e-2;

impl<const N: usize> Chol<N> {
    /// `None` unless positive definite with the reference's condition estimate: the squared ratio
    /// of `L`'s smallest to largest diagonal entry above `1e-10`.
    #[inline(always)]
    fn factor(a: &[[f64; N]; N]) -> Option<Self> {
        let mut l = *a;
        let mut inv = [0.0; N];
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for j in 0..N {
            let mut s = a[j][j];
            for k in 0..j {
                s -= l[j][k] * l[j][k];
            }
            if !(s > 0.0) {
                return None;
            }
            let d = s.sqrt();
            (lo, hi) = (lo.min(d), hi.max(d));
            l[j][j] = d;
            inv[j] = 1.0 / d;
            for i in j + 1..N {
                let mut s = a[i][j];
                for k in 0..j {
                    s -= l[i][k] * l[j][k];
                }
                l[i][j] = s * inv[j];
            }
        }
        let well_conditioned = lo * lo >= REFINE_BELOW * hi * hi;
        (lo * lo > 1e-10 * hi * hi).then_some(Chol { l, inv, well_conditioned })
    }

    /// Solves `L L^T x = b`.
    #[inline(always)]
    fn solve(&self, mut b: [f64; N]) -> [f64; N] {
        for i in 0..N {
            for k in 0..i {
                b[i] -= self.l[i][k] * b[k];
            }
            b[i] *= self.inv[i];
        }
        for i in (0..N).rev() {
            for k in i + 1..N {
                b[i] -= self.l[k][i] * b[k];
            }
            b[i] *= self.inv[i];
        }
        b
    }
}
