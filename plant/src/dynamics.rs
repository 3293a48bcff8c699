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

use crate::kinematics::{abs_angles, com_coeffs, st_mul, st_x_s, Trig};
use crate::params::Params;

/// Precomputed constants of the dynamics for one parameter set.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub p: Params,
    /// `d_ij` (symmetric, inertia on the diagonal).
    pub d: [[f64; 6]; 6],
    /// `b_j = sum_k m_k a_kj` (first moments).
    pub b: [f64; 6],
    pub mtot: f64,
    /// Gravity vector in the slope frame, `g0 (sin phi, -cos phi)`.
    pub grav: [f64; 2],
    pub cphi: f64,
    pub sphi: f64,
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
    trig: Trig,
    thd: [f64; 6],
    /// `C qd + g` (absolute-angle form mapped by `S^T`, no spring).
    bias: [f64; 6],
    /// The ankle spring torque on joint 2.
    spring: f64,
    /// Rows 1 and 5 of `M` (for the constraint forces).
    m0: [f64; 6],
    m4: [f64; 6],
    /// Cholesky factor of the reduced mass matrix (held rows and columns replaced by the
    /// identity), valid if `chol_ok` (else the matrix is not positive definite).
    chol: [[f64; 6]; 6],
    chol_ok: bool,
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
        let (sphi, cphi) = p.phi.sin_cos();
        Model { p: p.clone(), d, b, mtot: p.total_mass(), grav: [p.g0 * sphi, -p.g0 * cphi], cphi, sphi }
    }

    /// `D(th)` in absolute coordinates.
    #[inline]
    pub fn d_abs(&self, t: &Trig) -> [[f64; 6]; 6] {
        let mut dm = [[0.0; 6]; 6];
        for i in 0..6 {
            dm[i][i] = self.d[i][i];
            for j in (i + 1)..6 {
                let v = self.d[i][j] * (t.c[i] * t.c[j] + t.s[i] * t.s[j]);
                dm[i][j] = v;
                dm[j][i] = v;
            }
        }
        dm
    }

    #[inline]
    pub fn mass_matrix_t(&self, t: &Trig) -> [[f64; 6]; 6] {
        st_x_s(&self.d_abs(t))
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

    /// `C(q, qd) qd + g(q)` (no spring), absolute-angle form mapped by `S^T`.
    #[inline(always)]
    pub fn bias_t(&self, t: &Trig, thd: &[f64; 6]) -> [f64; 6] {
        let mut h = [0.0; 6];
        let w2 = [thd[0] * thd[0], thd[1] * thd[1], thd[2] * thd[2], thd[3] * thd[3], thd[4] * thd[4], thd[5] * thd[5]];
        for i in 0..6 {
            let mut acc = 0.0;
            for j in 0..6 {
                if j != i {
                    acc += self.d[i][j] * (t.s[i] * t.c[j] - t.c[i] * t.s[j]) * w2[j];
                }
            }
            // gravity: b_i g0 cos(th_i - phi)
            acc += self.b[i] * self.p.g0 * (t.c[i] * self.cphi + t.s[i] * self.sphi);
            h[i] = acc;
        }
        st_mul(&h)
    }

    /// Gravity vector `g(q) = dV_g/dq` (without the spring).
    pub fn gravity_vector(&self, q: &[f64; 6]) -> [f64; 6] {
        let t = Trig::from_q(q);
        let mut h = [0.0; 6];
        for i in 0..6 {
            h[i] = self.b[i] * self.p.g0 * (t.c[i] * self.cphi + t.s[i] * self.sphi);
        }
        st_mul(&h)
    }

    /// Ankle spring torque (eq. 2) on joint 2.
    #[inline]
    pub fn spring_torque(&self, q: &[f64; 6]) -> f64 {
        self.p.k0 - self.p.km * q[1]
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
            v += self.b[j] * self.p.g0 * (th[j] - self.p.phi).sin();
        }
        v + self.spring_potential(q)
    }

    pub fn spring_potential(&self, q: &[f64; 6]) -> f64 {
        -self.p.k0 * q[1] + 0.5 * self.p.km * q[1] * q[1]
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
        let trig = Trig::from_q(q);
        let thd = abs_angles(qd);
        let mut a = self.mass_matrix_t(&trig);
        out.m0 = a[0];
        out.m4 = a[4];
        for i in 0..6 {
            if cons.held(i) {
                for j in 0..6 {
                    a[i][j] = 0.0;
                    a[j][i] = 0.0;
                }
                a[i][i] = 1.0;
            }
        }
        out.cons = cons;
        out.bias = self.bias_t(&trig, &thd);
        out.trig = trig;
        out.thd = thd;
        out.spring = self.spring_torque(q);
        out.chol_ok = chol_factor6_into(&a, &mut out.chol);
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
        let (qdd, ok) = if s.chol_ok { (chol_subst6(&s.chol, &r), true) } else { ([0.0; 6], false) };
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

/// Solves `A x = b` for a symmetric positive definite 6x6 `A` (Cholesky, no allocation).
#[inline]
pub fn chol_solve6(a: &[[f64; 6]; 6], b: &[f64; 6]) -> Option<[f64; 6]> {
    Some(chol_subst6(&chol_factor6(a)?, b))
}

/// Cholesky factor `L` (`A = L L^T`, lower triangle) of a symmetric 6x6 `A`; `None` if `A` is
/// not positive definite.
#[inline(always)]
pub fn chol_factor6(a: &[[f64; 6]; 6]) -> Option<[[f64; 6]; 6]> {
    let mut l = [[0.0; 6]; 6];
    chol_factor6_into(a, &mut l).then_some(l)
}

/// [`chol_factor6`] into `l` (its lower triangle and diagonal; the upper triangle is left as it
/// was); `false` if `a` is not positive definite.
#[inline(always)]
pub fn chol_factor6_into(a: &[[f64; 6]; 6], l: &mut [[f64; 6]; 6]) -> bool {
    for j in 0..6 {
        let mut s = a[j][j];
        for k in 0..j {
            s -= l[j][k] * l[j][k];
        }
        if !(s > 0.0) {
            return false;
        }
        let ljj = s.sqrt();
        l[j][j] = ljj;
        let inv = 1.0 / ljj;
        for i in (j + 1)..6 {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s * inv;
        }
    }
    true
}

/// Solves `L L^T x = b` by forward and back substitution.
#[inline(always)]
pub fn chol_subst6(l: &[[f64; 6]; 6], b: &[f64; 6]) -> [f64; 6] {
    let mut y = [0.0; 6];
    for i in 0..6 {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * y[k];
        }
        y[i] = s / l[i][i];
    }
    let mut x = [0.0; 6];
    for i in (0..6).rev() {
        let mut s = y[i];
        for k in (i + 1)..6 {
            s -= l[k][i] * x[k];
        }
        x[i] = s / l[i][i];
    }
    x
}

// ---- free-function API on &Params -------------------------------------------------------------

pub fn mass_matrix(p: &Params, q: &[f64; 6]) -> [[f64; 6]; 6] {
    Model::new(p).mass_matrix(q)
}
pub fn coriolis_matrix(p: &Params, q: &[f64; 6], qd: &[f64; 6]) -> [[f64; 6]; 6] {
    Model::new(p).coriolis_matrix(q, qd)
}
pub fn gravity_vector(p: &Params, q: &[f64; 6]) -> [f64; 6] {
    Model::new(p).gravity_vector(q)
}
/// Ankle spring torque vector (eq. 2), non-zero on joint 2 only.
pub fn spring_torque(p: &Params, q: &[f64; 6]) -> [f64; 6] {
    [0.0, p.k0 - p.km * q[1], 0.0, 0.0, 0.0, 0.0]
}
pub fn kinetic_energy(p: &Params, q: &[f64; 6], qd: &[f64; 6]) -> f64 {
    Model::new(p).kinetic_energy(q, qd)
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
