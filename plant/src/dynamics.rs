//! Equations of motion (eq. 3, 5): `M(q) qdd + C(q, qd) qd + g(q) = tau + d + tau_s`, with
//! `tau_s = [0, K0 - KM q2, 0, 0, 0, 0]` (ankle spring, eq. 2) and `tau[0]` ignored (the toe is not
//! actuated; the disturbance `d[0]` is applied).
//!
//! Formulation: absolute angles `th = S q`. The kinetic energy is `T = 1/2 thd^T D(th) thd` with
//! `D_ij = d_ij cos(th_i - th_j)` and constants `d_ij = sum_k m_k a_ki a_kj + delta_ij I_i`
//! (`a_kj` the COM coefficients of [`crate::kinematics::com_coeffs`]). Then `M = S^T D S`,
//! `C = S^T C_abs S` with `C_abs_ij = d_ij sin(th_i - th_j) thd_j` (so `Mdot - 2C` is skew), and the
//! potential is `V = sum_j b_j g0 sin(th_j - phi) + V_s`, `b_j = sum_k m_k a_kj`,
//! `V_s = -K0 q2 + KM q2^2 / 2`.

use crate::kinematics::{abs_angles, com_coeffs, st_mul, st_x_s, st_x_s_lower, Trig};
use crate::params::Params;

mod tree;
use tree::Ltl6;
pub use tree::{mask_held, tree_solve6};

/// Runs `body` for each segment pair `(i, j)`, `i < j`, with a coupling `d_ij`, the indices
/// constants (unrolled): all pairs but the torso with the swing leg (no segment's COM depends on
/// both angles, so `d_ij = 0` there, and the mass matrix has the sparsity of the kinematic tree).
macro_rules! for_each_pair {
    (|$i:ident, $j:ident| $body:expr) => {
        for_each_pair!(@ $i $j $body; (0 1) (0 2) (0 3) (0 4) (0 5) (1 2) (1 3) (1 4) (1 5) (3 4) (3 5) (4 5))
    };
    (@ $i:ident $j:ident $body:expr; $(($a:literal $b:literal))*) => {
        $({
            let ($i, $j): (usize, usize) = ($a, $b);
            $body;
        })*
    };
}

/// Precomputed constants of the dynamics for one parameter set.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// The parameters the constants were computed from.
    pub params: Params,
    /// `d_ij` (symmetric, inertia on the diagonal).
    pub d: [[f64; 6]; 6],
    /// `b_j = sum_k m_k a_kj` (first moments).
    pub b: [f64; 6],
    /// `b_j g0 cos phi` and `b_j g0 sin phi`: the gravity force on `th_j` is
    /// `gc_j cos th_j + gs_j sin th_j`.
    pub gc: [f64; 6],
    pub gs: [f64; 6],
    pub mtot: f64,
    /// Gravity vector in the slope frame, `g0 (sin phi, -cos phi)`.
    pub grav: [f64; 2],
    /// The constants that change with the chain pinned at the stance heel (kept for the
    /// multi-contact fast path: [`Model::pinned_at_heel`] without building a model per call).
    heel: HeelPin,
}

/// Row and column 0 of the constants of [`Model::pinned_at_heel`]: `d_0j`, `b_0` and the gravity
/// coefficients `gc_0`, `gs_0` (the others are the toe-pinned model's).
#[derive(Clone, Copy, Debug, PartialEq)]
struct HeelPin {
    d0: [f64; 6],
    b0: f64,
    gc0: f64,
    gs0: f64,
}

impl HeelPin {
    /// The constants from the parameters and the gravity vector `grav` (see [`Model::pinned_at_heel`]).
    fn new(p: &Params, grav: [f64; 2]) -> Self {
        let mut a = com_coeffs(p);
        for r in a.iter_mut() {
            r[0] -= p.l[0];
        }
        let mut d0 = [0.0; 6];
        for (j, d) in d0.iter_mut().enumerate() {
            *d = (0..6).fold(0.0, |s, k| s + p.m[k] * a[k][0] * a[k][j]);
        }
        d0[0] += p.inertia[0];
        let b0: f64 = (0..6).map(|k| p.m[k] * a[k][0]).sum();
        // g0 (sin phi, -cos phi) = grav
        HeelPin { d0, b0, gc0: -b0 * grav[1], gs0: b0 * grav[0] }
    }
}

/// Which coordinates are held by constraints.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Constraints {
    /// `q1` held (flat foot).
    pub foot: bool,
    /// `q5` held (knee locked).
    pub knee: bool,
}

impl Constraints {
    pub const NONE: Constraints = Constraints { foot: false, knee: false };
    #[inline]
    pub fn held(&self, i: usize) -> bool {
        (i == 0 && self.foot) || (i == 4 && self.knee)
    }
}

/// The part of the constrained forward dynamics at one state and constraint set that does not
/// depend on the inputs: the factorised reduced mass matrix and the bias forces.
/// [`Model::accel_with`] completes it for given inputs exactly (bit for bit) as [`Model::accel`]
/// would, so it can be kept and reused while only the inputs change (e.g. when the integrator
/// restarts at a communication point after an input jump).
#[derive(Clone, Copy, Debug, Default)]
pub struct StateTerms {
    pub cons: Constraints,
    pub(crate) trig: Trig,
    pub(crate) thd: [f64; 6],
    /// `C qd + g` (absolute-angle form mapped by `S^T`, no spring).
    bias: [f64; 6],
    /// The ankle spring torque on joint 2.
    spring: f64,
    /// Rows 1 and 5 of `M` (for the constraint forces).
    pub(crate) m0: [f64; 6],
    pub(crate) m4: [f64; 6],
    /// The factorised reduced mass matrix (held rows and columns replaced by the
    /// identity), valid if `factor_ok` (else the matrix is not positive definite).
    factor: Ltl6,
    pub(crate) factor_ok: bool,
}

impl StateTerms {
    /// The generalised forces `tau' + d + tau_s - C qd - g` on every coordinate (the held ones
    /// included), as [`Model::accel_with`] forms them.
    #[inline(always)]
    pub(crate) fn forces(&self, tau: &[f64; 6], dist: &[f64; 6]) -> [f64; 6] {
        let mut f = [0.0; 6];
        for i in 0..6 {
            let ti = if i == 0 { 0.0 } else { tau[i] };
            f[i] = ti + dist[i] - self.bias[i];
        }
        f[1] += self.spring;
        f
    }

    /// `L^-T b` of `C` right-hand sides at once, `b[i][c]` (coordinate `i`, column `c`), the first
    /// half of `M_FF^-1 b_F` (the factorisation is `M_FF = L^T L`, so `M_FF^-1 = L^-1 L^-T`), for
    /// the held coordinates `FOOT` (`q1`) and `KNEE` (`q5`), which must be `cons`'s: the held rows
    /// must be zero in `b` and are left so (the factorisation must be valid, `factor_ok`). The
    /// columns of the bit mask `zero2` (`zero5`) must be zero in the leaf row 2 (5): they are left
    /// out there (and stay zero, a leaf's row having no descendants); the masks are meant to be
    /// constants (the function is inlined).
    #[inline(always)]
    pub(crate) fn half_solve_cols<const C: usize, const FOOT: bool, const KNEE: bool>(
        &self,
        b: &mut [[f64; C]; 6],
        zero2: u8,
        zero5: u8,
    ) {
        debug_assert_eq!((FOOT, KNEE), (self.cons.foot, self.cons.knee));
        self.factor.up_all::<C, FOOT, KNEE>(b, zero2, zero5)
    }

    /// The second half, `L^-1 y` of one column (zero on the held coordinates, left so).
    #[inline(always)]
    pub(crate) fn half_solve_back<const FOOT: bool, const KNEE: bool>(&self, y: &mut [[f64; 1]; 6]) {
        debug_assert_eq!((FOOT, KNEE), (self.cons.foot, self.cons.knee));
        self.factor.down_all::<1, FOOT, KNEE>(y)
    }
}

/// Result of the constrained forward dynamics at one state.
#[derive(Clone, Copy, Debug, Default)]
pub struct Accel {
    pub qdd: [f64; 6],
    /// Generalised constraint force on `q1` (ground moment about the toe, flat foot), 0 if free.
    pub lambda_foot: f64,
    /// Generalised constraint force on `q5` (knee lock), 0 if free.
    pub lambda_knee: f64,
    pub trig: Trig,
    pub thd: [f64; 6],
    /// `false` if the mass matrix factorisation failed or a value is not finite.
    pub ok: bool,
}

impl Model {
    pub fn new(p: &Params) -> Self {
        let a = com_coeffs(p);
        let mut d = [[0.0; 6]; 6];
        let mut b = [0.0; 6];
        for i in 0..6 {
            for j in 0..6 {
                let mut s = 0.0;
                for k in 0..6 {
                    s += p.m[k] * a[k][i] * a[k][j];
                }
                d[i][j] = s;
            }
            d[i][i] += p.inertia[i];
            for k in 0..6 {
                b[i] += p.m[k] * a[k][i];
            }
        }
        // the torso and the swing leg are not coupled: `for_each_pair` lists every other pair
        let mut coupled = [[false; 6]; 6];
        for_each_pair!(|i, j| coupled[i][j] = true);
        for i in 0..6 {
            for j in i + 1..6 {
                debug_assert!(coupled[i][j] || d[i][j] == 0.0, "d[{i}][{j}] = {}", d[i][j]);
            }
        }
        let (sphi, cphi) = p.phi.sin_cos();
        let (gc, gs) = (b.map(|b| b * p.g0 * cphi), b.map(|b| b * p.g0 * sphi));
        let grav = [p.g0 * sphi, -p.g0 * cphi];
        Model { params: p.clone(), d, b, gc, gs, mtot: p.total_mass(), grav, heel: HeelPin::new(p, grav) }
    }

    /// The same chain pinned at the stance heel instead of the stance toe (the stance foot turning
    /// about its heel): every point relative to the heel is `sum_j a_j e(th_j)` with `a_0`
    /// lowered by the foot length `l1`, so the constants of row and column 0 (`d_0j`, `b_0`) change
    /// and the others (the angles, `M`'s tree sparsity, the spring) do not. The toe is then at
    /// `-l1 e(th1)`. (The returned model's own heel constants are this model's.)
    pub fn pinned_at_heel(&self) -> Model {
        let h = &self.heel;
        let mut out = self.clone();
        for j in 0..6 {
            out.d[0][j] = h.d0[j];
            out.d[j][0] = h.d0[j];
        }
        out.b[0] = h.b0;
        out.gc[0] = h.gc0;
        out.gs[0] = h.gs0;
        out
    }

    /// `b_0` of the chain pinned at the stance toe or, if `heel`, at the stance heel.
    #[inline(always)]
    pub(crate) fn b0(&self, heel: bool) -> f64 {
        if heel {
            self.heel.b0
        } else {
            self.b[0]
        }
    }

    /// `d_ij` of the chain pinned at the stance toe or, if `HEEL`, at the stance heel.
    #[inline(always)]
    fn dij<const HEEL: bool>(&self, i: usize, j: usize) -> f64 {
        if HEEL && i == 0 {
            self.heel.d0[j]
        } else {
            self.d[i][j]
        }
    }

    /// `D(th)` in absolute coordinates.
    #[inline]
    pub fn d_abs(&self, t: &Trig) -> [[f64; 6]; 6] {
        let mut dm = [[0.0; 6]; 6];
        for i in 0..6 {
            dm[i][i] = self.d[i][i];
        }
        for_each_pair!(|i, j| {
            let v = self.d[i][j] * (t.c[i] * t.c[j] + t.s[i] * t.s[j]);
            dm[i][j] = v;
            dm[j][i] = v;
        });
        dm
    }

    /// The lower triangle of `M = S^T D S` into `m` (the upper one is not written), and the
    /// bias `C(q, qd) qd + g(q)` (no spring, absolute-angle form mapped by `S^T`): one pass over
    /// the coupled segment pairs.
    /// With `HEEL`, those of the chain pinned at the stance heel ([`Model::pinned_at_heel`]).
    #[inline(always)]
    fn mass_and_bias<const HEEL: bool>(&self, t: &Trig, thd: &[f64; 6], m: &mut [[f64; 6]; 6]) -> [f64; 6] {
        let mut h = self.gravity_abs::<HEEL>(t);
        let w2 = thd.map(|w| w * w);
        for i in 0..6 {
            m[i][i] = self.dij::<HEEL>(i, i);
        }
        for j in 3..6 {
            m[j][2] = 0.0; // the torso and the swing leg are not coupled
        }
        for_each_pair!(|i, j| {
            let (ci, si, cj, sj) = (t.c[i], t.s[i], t.c[j], t.s[j]);
            let dij = self.dij::<HEEL>(i, j);
            // D_ij = d_ij cos(th_i - th_j)
            m[j][i] = dij * (ci * cj + si * sj);
            // C_abs thd: sum_j P_ij thd_j^2 with the antisymmetric P_ij = d_ij sin(th_i - th_j)
            let p = dij * (si * cj - ci * sj);
            h[i] += p * w2[j];
            h[j] -= p * w2[i];
        });
        st_x_s_lower(m);
        st_mul(&h)
    }

    /// Gravity forces on the absolute angles, `b_i g0 cos(th_i - phi)` (`HEEL`: pinned at the heel).
    #[inline(always)]
    fn gravity_abs<const HEEL: bool>(&self, t: &Trig) -> [f64; 6] {
        std::array::from_fn(|i| {
            let (gc, gs) = if HEEL && i == 0 { (self.heel.gc0, self.heel.gs0) } else { (self.gc[i], self.gs[i]) };
            gc * t.c[i] + gs * t.s[i]
        })
    }

    #[inline]
    pub fn mass_matrix_t(&self, t: &Trig) -> [[f64; 6]; 6] {
        let mut m = [[0.0; 6]; 6];
        self.mass_and_bias::<false>(t, &[0.0; 6], &mut m);
        for i in 0..6 {
            for j in i + 1..6 {
                m[i][j] = m[j][i];
            }
        }
        m
    }

    pub fn mass_matrix(&self, q: &[f64; 6]) -> [[f64; 6]; 6] {
        self.mass_matrix_t(&Trig::from_q(q))
    }

    /// `C(q, qd)` (6x6) in relative coordinates.
    pub fn coriolis_matrix(&self, q: &[f64; 6], qd: &[f64; 6]) -> [[f64; 6]; 6] {
        let t = Trig::from_q(q);
        let thd = abs_angles(qd);
        let mut ca = [[0.0; 6]; 6];
        for i in 0..6 {
            for j in 0..6 {
                if i != j {
                    ca[i][j] = self.d[i][j] * (t.s[i] * t.c[j] - t.c[i] * t.s[j]) * thd[j];
                }
            }
        }
        st_x_s(&ca)
    }

    /// Gravity vector `g(q) = dV_g/dq` (without the spring).
    pub fn gravity_vector(&self, q: &[f64; 6]) -> [f64; 6] {
        st_mul(&self.gravity_abs::<false>(&Trig::from_q(q)))
    }

    /// Ankle spring torque (eq. 2) on joint 2.
    #[inline]
    pub fn spring_torque(&self, q: &[f64; 6]) -> f64 {
        self.params.k0 - self.params.km * q[1]
    }

    pub fn kinetic_energy(&self, q: &[f64; 6], qd: &[f64; 6]) -> f64 {
        let t = Trig::from_q(q);
        let thd = abs_angles(qd);
        let dm = self.d_abs(&t);
        let mut e = 0.0;
        for i in 0..6 {
            for j in 0..6 {
                e += thd[i] * dm[i][j] * thd[j];
            }
        }
        0.5 * e
    }

    /// Gravity potential (zero at the stance toe) plus spring potential.
    pub fn potential_energy(&self, q: &[f64; 6]) -> f64 {
        let th = abs_angles(q);
        let mut v = 0.0;
        for j in 0..6 {
            v += self.b[j] * self.params.g0 * (th[j] - self.params.phi).sin();
        }
        v + self.spring_potential(q)
    }

    pub fn spring_potential(&self, q: &[f64; 6]) -> f64 {
        -self.params.k0 * q[1] + 0.5 * self.params.km * q[1] * q[1]
    }

    pub fn energy(&self, q: &[f64; 6], qd: &[f64; 6]) -> f64 {
        self.kinetic_energy(q, qd) + self.potential_energy(q)
    }

    /// The input-independent terms of [`Model::accel`] at `(q, qd)` with `cons`.
    #[inline(always)]
    pub fn state_terms(&self, q: &[f64; 6], qd: &[f64; 6], cons: Constraints) -> StateTerms {
        let mut s = StateTerms::default();
        self.state_terms_into(q, qd, cons, &mut s);
        s
    }

    /// [`Model::state_terms`] written into `out`.
    #[inline(always)]
    pub fn state_terms_into(&self, q: &[f64; 6], qd: &[f64; 6], cons: Constraints, out: &mut StateTerms) {
        self.pinned_terms_into::<false, false, false>(q, qd, cons, out)
    }

    /// [`Model::state_terms_into`] of the chain pinned at the stance toe or, if `HEEL`, at the
    /// stance heel (the state terms of [`Model::pinned_at_heel`], bit for bit, without the model),
    /// with the held coordinates known: `FOOT` (`q1`) and `KNEE` (`q5`), which must be `cons`'s
    /// (for finite values the same bits as with them unknown, both `false`).
    #[inline(always)]
    pub(crate) fn pinned_terms_into<const HEEL: bool, const FOOT: bool, const KNEE: bool>(
        &self,
        q: &[f64; 6],
        qd: &[f64; 6],
        cons: Constraints,
        out: &mut StateTerms,
    ) {
        debug_assert!((!FOOT || cons.foot) && (!KNEE || cons.knee));
        let trig = Trig::from_q(q);
        let thd = abs_angles(qd);
        out.bias = self.mass_and_bias::<HEEL>(&trig, &thd, &mut out.factor.l);
        let a = &mut out.factor.l;
        // rows 1 and 5 of the symmetric M from its lower triangle
        out.m0 = [a[0][0], a[1][0], a[2][0], a[3][0], a[4][0], a[5][0]];
        out.m4 = [a[4][0], a[4][1], a[4][2], a[4][3], a[4][4], a[5][4]];
        mask_held(a, |i| (FOOT && i == 0) || (KNEE && i == 4) || cons.held(i));
        out.factor_ok = out.factor.factor::<FOOT, KNEE>();
        out.cons = cons;
        out.trig = trig;
        out.thd = thd;
        out.spring = self.spring_torque(q);
    }

    /// Constrained forward dynamics for the inputs `tau` (`tau[0]` ignored) and `dist` at the
    /// state of `s`: solves the reduced system on the free coordinates (held coordinates get
    /// `qdd = 0`) for the generalised forces `tau' + d + tau_s - C qd - g` and returns the
    /// constraint forces `lambda_c = (M qdd)_c - rhs_c`.
    #[inline(always)]
    pub fn accel_with(&self, s: &StateTerms, tau: &[f64; 6], dist: &[f64; 6]) -> Accel {
        let cons = s.cons;
        let mut f = [0.0; 6];
        for i in 0..6 {
            let ti = if i == 0 { 0.0 } else { tau[i] };
            f[i] = ti + dist[i] - s.bias[i];
        }
        f[1] += s.spring;
        let mut r = f;
        for i in 0..6 {
            if cons.held(i) {
                r[i] = 0.0;
            }
        }
        let (qdd, ok) = if s.factor_ok { (s.factor.solve(&r), true) } else { ([0.0; 6], false) };
        let mut lf = 0.0;
        let mut lk = 0.0;
        if cons.foot {
            lf = dot6(&s.m0, &qdd) - f[0];
        }
        if cons.knee {
            lk = dot6(&s.m4, &qdd) - f[4];
        }
        let ok = ok && qdd.iter().all(|v| v.is_finite()) && lf.is_finite() && lk.is_finite();
        Accel { qdd, lambda_foot: lf, lambda_knee: lk, trig: s.trig, thd: s.thd, ok }
    }

    /// Constrained forward dynamics ([`Model::accel_with`] of [`Model::state_terms`]).
    #[inline]
    pub fn accel(&self, q: &[f64; 6], qd: &[f64; 6], tau: &[f64; 6], dist: &[f64; 6], cons: Constraints) -> Accel {
        self.accel_with(&self.state_terms(q, qd, cons), tau, dist)
    }
}

#[inline]
pub fn dot6(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]
}

// ---- free-function API on &Params -------------------------------------------------------------

/// How many models [`with_model`] keeps per thread.
const MODEL_CACHE: usize = 4;

thread_local! {
    static MODELS: std::cell::RefCell<Vec<Model>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// `f` of the model of `p`: the free functions below take `&Params`, and a caller such as the
/// controller's slope compensation calls them at every control step with two or three parameter
/// sets in turn (the model copy on the slope and on the design slope). Building a [`Model`] costs
/// more than the dynamics it serves, so the last [`MODEL_CACHE`] models built here are kept per
/// thread, matched by `params == *p` (a `NaN` parameter never matches: it is built anew).
fn with_model<R>(p: &Params, f: impl FnOnce(&Model) -> R) -> R {
    MODELS.with(|cache| {
        let Ok(mut cache) = cache.try_borrow_mut() else {
            return f(&Model::new(p));
        };
        let i = match cache.iter().position(|m| m.params == *p) {
            Some(i) => i,
            None => {
                if cache.len() == MODEL_CACHE {
                    cache.pop();
                }
                cache.insert(0, Model::new(p));
                0
            }
        };
        f(&cache[i])
    })
}

pub fn mass_matrix(p: &Params, q: &[f64; 6]) -> [[f64; 6]; 6] {
    with_model(p, |m| m.mass_matrix(q))
}
pub fn coriolis_matrix(p: &Params, q: &[f64; 6], qd: &[f64; 6]) -> [[f64; 6]; 6] {
    with_model(p, |m| m.coriolis_matrix(q, qd))
}
pub fn gravity_vector(p: &Params, q: &[f64; 6]) -> [f64; 6] {
    with_model(p, |m| m.gravity_vector(q))
}
/// Ankle spring torque vector (eq. 2), non-zero on joint 2 only.
pub fn spring_torque(p: &Params, q: &[f64; 6]) -> [f64; 6] {
    [0.0, p.k0 - p.km * q[1], 0.0, 0.0, 0.0, 0.0]
}
pub fn kinetic_energy(p: &Params, q: &[f64; 6], qd: &[f64; 6]) -> f64 {
    with_model(p, |m| m.kinetic_energy(q, qd))
}
pub fn potential_energy(p: &Params, q: &[f64; 6]) -> f64 {
    Model::new(p).potential_energy(q)
}
/// Kinetic + gravity + spring energy, J.
pub fn energy(p: &Params, q: &[f64; 6], qd: &[f64; 6]) -> f64 {
    Model::new(p).energy(q, qd)
}
/// Unconstrained forward dynamics `qdd = M^-1 (tau' + d + tau_s - C qd - g)` (`tau[0]` ignored).
pub fn forward_dynamics(p: &Params, q: &[f64; 6], qd: &[f64; 6], tau: &[f64; 6], d: &[f64; 6]) -> [f64; 6] {
    Model::new(p).accel(q, qd, tau, d, Constraints::NONE).qdd
}
