//! LTI state-feedback H-infinity synthesis: the paper's LMI (eq. 21 with constant `X`,
//! `C2 = 0`) and a Riccati-bisection reference.
//!
//! Plant (eq. 19 with `C2 = 0`): `x' = A x + B1 w + B2 u`, `z = [z1; z2] = [C1 x; u]`.
//!
//! **LMI** (variables `X = X^T`, `g = gamma^2`): minimise `g` subject to `X >= eps I` and
//! ```text
//! [ E       X C1^T   B1   ]
//! [ C1 X    -I       0    ]  <= -eps I,   E = A X + X A^T - B2 B2^T,
//! [ B1^T    0        -g I ]
//! ```
//! with the state feedback `u = -K x`, `K = B2^T X^{-1}` (the paper's `u = -(B2^T X^{-1} + C2) x`).
//!
//! **Riccati reference**: `gamma` is achievable iff the ARE
//! `A^T P + P A + P (B1 B1^T / gamma^2 - B2 B2^T) P + C1^T C1 = 0` has a stabilising solution
//! `P >= 0` (then `X = P^{-1}` for the LMI, `K = B2^T P`). It is tested with the Hamiltonian
//! `H = [A, R; -C1^T C1, -A^T]`, `R = B1 B1^T / gamma^2 - B2 B2^T`: no eigenvalue on the
//! imaginary axis, stable invariant subspace `[I; P]` computed with the matrix sign function.

use nalgebra::{Complex, DMatrix};

use crate::lmi::{AffineMat, Problem, SymVar, Var};
use crate::solve::{solve, Solution, SolveError, SolveOptions};
use crate::verify::{min_eig, worst_margin};

/// An LTI plant `x' = A x + B1 w + B2 u`, `z = [C1 x; u]`.
#[derive(Clone, Debug)]
pub struct LtiPlant {
    /// State matrix, `nx x nx`.
    pub a: DMatrix<f64>,
    /// Disturbance input matrix, `nx x nw`.
    pub b1: DMatrix<f64>,
    /// Control input matrix, `nx x nu`.
    pub b2: DMatrix<f64>,
    /// Performance output matrix, `nz1 x nx`.
    pub c1: DMatrix<f64>,
}

impl LtiPlant {
    /// Build and check the shapes.
    ///
    /// # Panics
    /// On inconsistent shapes.
    pub fn new(a: DMatrix<f64>, b1: DMatrix<f64>, b2: DMatrix<f64>, c1: DMatrix<f64>) -> Self {
        let n = a.nrows();
        assert!(a.is_square(), "A not square");
        assert_eq!(b1.nrows(), n, "B1 rows");
        assert_eq!(b2.nrows(), n, "B2 rows");
        assert_eq!(c1.ncols(), n, "C1 columns");
        Self { a, b1, b2, c1 }
    }

    /// Number of states.
    pub fn nx(&self) -> usize {
        self.a.nrows()
    }
}

/// The LMI of the module docs, with margin `eps` on both constraints.
/// Returns the problem, `X` and the variable `g = gamma^2` (the objective).
pub fn hinf_lmi_problem(plant: &LtiPlant, eps: f64) -> (Problem, SymVar, Var) {
    let mut p = Problem::new();
    let x = p.add_sym(plant.nx());
    let g = p.add_scalar();
    p.add_objective(g, 1.0);
    let g_term = AffineMat::var_times(g, -DMatrix::identity(plant.b1.ncols(), plant.b1.ncols()));
    add_eq21(&mut p, plant, &x, g_term, eps);
    (p, x, g)
}

/// The LMI at a **fixed** `gamma`, maximising `t` subject to `X >= t I` (plus the margins `eps`).
/// At the optimal gamma `X` tends to be singular and `K = B2^T X^{-1}` huge (|K| ~ 1/eps);
/// backing off to `gamma = (1 + delta) gamma*` and maximising the smallest eigenvalue of `X`
/// gives a moderate gain. `X` is bounded above (by the inverse of the minimal ARE solution),
/// so the problem is bounded. Returns the problem, `X` and `t`.
pub fn hinf_lmi_fixed_gamma(plant: &LtiPlant, gamma: f64, eps: f64) -> (Problem, SymVar, Var) {
    let n = plant.nx();
    let mut p = Problem::new();
    let x = p.add_sym(n);
    let t = p.add_scalar();
    p.add_objective(t, -1.0);
    let nw = plant.b1.ncols();
    let g_term = AffineMat::constant(-DMatrix::identity(nw, nw) * (gamma * gamma));
    add_eq21(&mut p, plant, &x, g_term, eps);
    p.add_psd("X>=tI", x.expr().sub(&AffineMat::var_times(t, DMatrix::identity(n, n))), 0.0);
    (p, x, t)
}

/// Add eq. 21 (constant X, C2 = 0, `g_term` = the `-gamma^2 I` block) and `X >= eps I`.
fn add_eq21(p: &mut Problem, plant: &LtiPlant, x: &SymVar, g_term: AffineMat, eps: f64) {
    let (nw, nz) = (plant.b1.ncols(), plant.c1.nrows());
    let xe = x.expr();
    let e = xe
        .lmul(&plant.a)
        .add(&xe.rmul(&plant.a.transpose()))
        .add(&AffineMat::constant(-&plant.b2 * plant.b2.transpose()));
    let xc1t = xe.rmul(&plant.c1.transpose());
    let lmi = AffineMat::blocks(&[
        vec![e, xc1t.clone(), AffineMat::constant(plant.b1.clone())],
        vec![xc1t.transpose(), AffineMat::constant(-DMatrix::identity(nz, nz)), AffineMat::zeros(nz, nw)],
        vec![AffineMat::constant(plant.b1.transpose()), AffineMat::zeros(nw, nz), g_term],
    ]);
    p.add_nsd("eq21", lmi, eps);
    p.add_psd("X>0", xe, eps);
}

/// Eigenvalues of a real square matrix via nalgebra's real Schur form with an iteration cap
/// (`complex_eigenvalues()` has none and can spin forever on Hamiltonian matrices); `None` if
/// the QR iteration does not converge.
/// (With `f64::EPSILON` alone it fails on some 4x4 Hamiltonians, which once made the Riccati
/// bisection non-monotone: see `tests/hinf_lpv.rs`.)
///
/// If the QR iteration stalls, it is retried on similar matrices `T M T^-1` (same eigenvalues)
/// with fixed, well-conditioned `T = I + 0.1 k S` (`S` a deterministic pattern), which breaks the
/// structure nalgebra's unshifted-deflation logic gets stuck on.
pub fn eigenvalues(m: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    let n = m.nrows();
    (0..4).find_map(|k| {
        let mm = if k == 0 {
            m.clone()
        } else {
            let t = DMatrix::<f64>::identity(n, n)
                + DMatrix::from_fn(n, n, |i, j| 0.1 * k as f64 * (((3 * i + 7 * j + k) % 5) as f64 - 2.0) / 2.0);
            let ti = t.clone().try_inverse()?;
            &t * m * ti
        };
        [f64::EPSILON, 1e-14, 1e-12].iter().find_map(|&eps| {
            nalgebra::linalg::Schur::try_new(mm.clone(), eps, 10_000)
                .map(|s| s.complex_eigenvalues().iter().copied().collect())
        })
    })
}

/// Result of [`synthesize_lmi`].
#[derive(Clone, Debug)]
pub struct LmiDesign {
    /// `sqrt` of the optimal `g = gamma^2`.
    pub gamma: f64,
    /// The Lyapunov-type matrix `X` (`X^{-1}` is the ARE solution at the optimum).
    pub x: DMatrix<f64>,
    /// Gain `K = B2^T X^{-1}`, control `u = -K x`.
    pub k: DMatrix<f64>,
    /// Smallest eigenvalue margin of the two LMIs at the solution (see [`crate::verify::margin`]).
    pub worst_margin: f64,
    /// The raw solver result.
    pub solution: Solution,
}

/// Solve the LMI minimising `gamma^2`.
pub fn synthesize_lmi(plant: &LtiPlant, eps: f64, opts: &SolveOptions) -> Result<LmiDesign, SolveError> {
    let (p, xv, g) = hinf_lmi_problem(plant, eps);
    let sol = solve(&p, opts)?;
    let x = sol.sym_value(&xv);
    let xinv = x.clone().try_inverse().expect("X singular at the solution");
    let k = plant.b2.transpose() * xinv;
    let (wm, _) = worst_margin(&p, &sol.x);
    Ok(LmiDesign { gamma: sol.value(g).max(0.0).sqrt(), x, k, worst_margin: wm, solution: sol })
}

/// Solve [`hinf_lmi_fixed_gamma`]: a moderate-gain design guaranteeing `gamma`. The returned
/// [`LmiDesign::gamma`] is the requested `gamma`.
pub fn synthesize_lmi_at(plant: &LtiPlant, gamma: f64, eps: f64, opts: &SolveOptions) -> Result<LmiDesign, SolveError> {
    let (p, xv, _t) = hinf_lmi_fixed_gamma(plant, gamma, eps);
    let sol = solve(&p, opts)?;
    let x = sol.sym_value(&xv);
    let xinv = x.clone().try_inverse().expect("X singular at the solution");
    let k = plant.b2.transpose() * xinv;
    let (wm, _) = worst_margin(&p, &sol.x);
    Ok(LmiDesign { gamma, x, k, worst_margin: wm, solution: sol })
}

/// Matrix sign function by scaled Newton iteration; `None` if it does not converge
/// (an eigenvalue on or too close to the imaginary axis).
pub fn matrix_sign(h: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = h.nrows();
    let mut z = h.clone();
    for _ in 0..100 {
        let zi = z.clone().try_inverse()?;
        let det = z.determinant().abs();
        let c = if det.is_finite() && det > 0.0 { det.powf(-1.0 / n as f64) } else { 1.0 };
        let zn = (&z * c + zi / c) * 0.5;
        let diff = (&zn - &z).norm();
        z = zn;
        if !z.iter().all(|v| v.is_finite()) {
            return None;
        }
        if diff <= 1e-13 * z.norm() {
            return Some(z);
        }
    }
    None
}

/// Stabilising solution `P >= 0` of `A^T P + P A + P R P + Q = 0` with
/// `R = B1 B1^T / gamma^2 - B2 B2^T`, `Q = C1^T C1`, if it exists (so `gamma` is achievable by
/// state feedback). Checks: no imaginary-axis Hamiltonian eigenvalue (relative tolerance
/// 1e-9), residual small, `A + R P` Hurwitz, `P >= 0` (to -1e-9 relative).
pub fn are_solution(plant: &LtiPlant, gamma: f64) -> Option<DMatrix<f64>> {
    let n = plant.nx();
    let a = &plant.a;
    let r = &plant.b1 * plant.b1.transpose() / (gamma * gamma) - &plant.b2 * plant.b2.transpose();
    let q = plant.c1.transpose() * &plant.c1;
    let mut h = DMatrix::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&r);
    h.view_mut((n, 0), (n, n)).copy_from(&(-&q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let hn = h.norm();
    let eig = eigenvalues(&h)?;
    if eig.iter().any(|l| l.re.abs() <= 1e-9 * (1.0 + hn)) {
        return None;
    }
    let w = matrix_sign(&h)?;
    // (sign(H) + I) [I; P] = 0  =>  [W12; W22 + I] P = -[W11 + I; W21]
    let mut m = DMatrix::zeros(2 * n, n);
    let mut rhs = DMatrix::zeros(2 * n, n);
    m.view_mut((0, 0), (n, n)).copy_from(&w.view((0, n), (n, n)));
    m.view_mut((n, 0), (n, n)).copy_from(&(w.view((n, n), (n, n)) + DMatrix::identity(n, n)));
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-(w.view((0, 0), (n, n)) + DMatrix::identity(n, n))));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-w.view((n, 0), (n, n))));
    let p = m.svd(true, true).solve(&rhs, 1e-14).ok()?;
    let p = (&p + p.transpose()) * 0.5;
    if !p.iter().all(|v| v.is_finite()) {
        return None;
    }
    let res = a.transpose() * &p + &p * a + &p * &r * &p + &q;
    let scale = 1.0 + q.norm() + (a.norm() + r.norm() * p.norm()) * p.norm();
    if res.norm() > 1e-6 * scale {
        return None;
    }
    let acl = a + &r * &p;
    if eigenvalues(&acl)?.iter().any(|l| l.re >= 0.0) {
        return None;
    }
    if min_eig(&p) < -1e-9 * (1.0 + p.norm()) {
        return None;
    }
    Some(p)
}

/// Result of [`riccati_bisection`].
#[derive(Clone, Debug)]
pub struct RiccatiResult {
    /// Smallest achievable gamma found (an upper bound within `rel_tol` of the infimum).
    pub gamma: f64,
    /// ARE solution at `gamma`.
    pub p: DMatrix<f64>,
    /// Gain `K = B2^T P`, `u = -K x`.
    pub k: DMatrix<f64>,
    /// Bisection steps.
    pub iterations: usize,
}

/// Optimal state-feedback gamma by bisection on [`are_solution`], to relative tolerance
/// `rel_tol`. `None` if no gamma up to 1e8 is achievable (e.g. `(A, B2)` not stabilisable).
pub fn riccati_bisection(plant: &LtiPlant, rel_tol: f64) -> Option<RiccatiResult> {
    let mut hi = 1.0;
    let mut iterations = 0;
    while are_solution(plant, hi).is_none() {
        hi *= 2.0;
        iterations += 1;
        if hi > 1e8 {
            return None;
        }
    }
    let mut lo = hi / 2.0;
    while lo > 1e-8 && are_solution(plant, lo).is_some() {
        hi = lo;
        lo /= 2.0;
        iterations += 1;
    }
    while hi - lo > rel_tol * hi {
        let mid = 0.5 * (lo + hi);
        if are_solution(plant, mid).is_some() {
            hi = mid;
        } else {
            lo = mid;
        }
        iterations += 1;
    }
    let p = are_solution(plant, hi)?;
    let k = plant.b2.transpose() * &p;
    Some(RiccatiResult { gamma: hi, p, k, iterations })
}

/// Closed-loop `x' = (A - B2 K) x + B1 w`, `z = [C1; -K] x` for the gain `K`:
/// returns `(A_cl, B1, C_cl)`.
pub fn closed_loop(plant: &LtiPlant, k: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let acl = &plant.a - &plant.b2 * k;
    let mut ccl = DMatrix::zeros(plant.c1.nrows() + k.nrows(), plant.nx());
    ccl.view_mut((0, 0), plant.c1.shape()).copy_from(&plant.c1);
    ccl.view_mut((plant.c1.nrows(), 0), k.shape()).copy_from(&(-k));
    (acl, plant.b1.clone(), ccl)
}

/// H-infinity norm of the stable system `(A, B, C, 0)` by bisection on the bounded-real
/// Hamiltonian `[A, B B^T / g^2; -C^T C, -A^T]` (norm < g iff no imaginary-axis eigenvalue).
/// Returns `f64::INFINITY` if `A` is not Hurwitz (or the bisection finds no bound below 1e12).
pub fn hinf_norm(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, rel_tol: f64) -> f64 {
    match eigenvalues(a) {
        Some(e) if e.iter().all(|l| l.re < 0.0) => {}
        _ => return f64::INFINITY,
    }
    let n = a.nrows();
    let below = |g: f64| {
        let mut h = DMatrix::zeros(2 * n, 2 * n);
        h.view_mut((0, 0), (n, n)).copy_from(a);
        h.view_mut((0, n), (n, n)).copy_from(&(b * b.transpose() / (g * g)));
        h.view_mut((n, 0), (n, n)).copy_from(&(-c.transpose() * c));
        h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
        // Relative to each eigenvalue's modulus: a high-gain loop has eigenvalues of very
        // different sizes, and a tolerance relative to ||H|| would swallow the slow ones.
        eigenvalues(&h).is_some_and(|e| e.iter().all(|l| l.re.abs() > 1e-9 * (1e-6 + l.norm())))
    };
    let mut hi = 1.0;
    while !below(hi) {
        hi *= 2.0;
        if hi > 1e12 {
            return f64::INFINITY;
        }
    }
    let mut lo = 0.0;
    while hi - lo > rel_tol * hi {
        let mid = 0.5 * (lo + hi);
        if below(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// Solution `P` of the Lyapunov equation `A^T P + P A + Q = 0` (Kronecker form; small `n`).
///
/// # Panics
/// If the equation is singular (`A` has eigenvalues `l_i + l_j = 0`).
pub fn lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    let i = DMatrix::<f64>::identity(n, n);
    // vec(A^T P) = (I kron A^T) vec P, vec(P A) = (A^T kron I) vec P (column-major vec).
    let k = i.kronecker(&a.transpose()) + a.transpose().kronecker(&i);
    let rhs = DMatrix::from_column_slice(n * n, 1, (-q).as_slice());
    let v = k.lu().solve(&rhs).expect("singular Lyapunov equation");
    let p = DMatrix::from_column_slice(n, n, v.as_slice());
    (&p + p.transpose()) * 0.5
}
