//! Gridded parameter-dependent state-feedback H-infinity LMI (paper eq. 21, Wu et al. 1996).
//!
//! Plant: `x' = A(rho) x + B1(rho) w + B2(rho) u`, `z = [C1(rho) x; C2(rho) x + u]` (normalised
//! coordinates: for `z2 = R^(1/2) u` use `B2 R^(-1/2)` as `B2` and `u = R^(-1/2) u'`). The cross
//! term is removed by `u = -C2 x + v`: the LMI below is written for `A^ = A - B2 C2` (the `A` in
//! `E`), and the gain is `u = -(B2^T X^{-1} + C2) x`, the paper's eq. 21 law.
//!
//! `X(rho) = sum_k f_k(rho) X_k` with user basis functions `f_k` and their gradients. At every
//! grid point `rho` and every vertex `v` of the rate box `|rho_i'| <= nu_i` (sign combinations
//! over the parameters on which some basis function depends at that point):
//! ```text
//! [ E(rho, v)    X C1^T   B1   ]
//! [ C1 X         -I       0    ]  <= -eps I,
//! [ B1^T         0        -g I ]
//! E = A^ X + X A^T^ - B2 B2^T - sum_i v_i dX/drho_i,   g = gamma^2 (minimised),
//! ```
//! and `X(rho) >= eps I`.
//!
//! Two formulations of the same conditions ([`Formulation`]):
//!
//! * **Naive** (the paper as printed): the 3x3 block LMI above at every grid point and every one
//!   of the `2^p` rate vertices, plus `X(rho) > 0` at every grid point.
//! * **Structured**: the Schur complement of the constant `-g I` block (`g > 0`) with
//!   `eta = 1 / g = gamma^-2`:
//!   ```text
//!   [ E(rho, v) + eta B1 B1^T    X C1^T ]
//!   [ C1 X                       -I     ]  <= -eps I      (linear in X_k and eta; eta maximised)
//!   ```
//!   (`nx + nz1` instead of `nx + nz1 + nw` rows); rate vertices only over the parameters on
//!   which some basis gradient is non-zero at the point (elsewhere the vertices coincide); and
//!   `X(rho) > 0` once per **distinct** value of the basis vector `f(rho)` (e.g. the cos basis is
//!   even, so a symmetric 3x3x3 grid has only 8 distinct `X`).
//!
//! Two objectives ([`Objective`]): minimise gamma; or fix gamma and maximise `t` with
//! `X(rho) >= t I` on the grid, which keeps `X` away from singular and the gain moderate (the
//! minimal-gamma `X` tends to be singular when the infimum is not attained).
//!
//! A design is checked a posteriori by [`verify_design`]: the naive LMIs (all vertices) and
//! `X(rho) > 0` evaluated numerically with `eps = 0` on any grid (e.g. a finer one).

use nalgebra::DMatrix;

use crate::lmi::{AffineMat, Problem, SymVar, Var};
use crate::solve::{solve, Solution, SolveError, SolveOptions};
use crate::verify::{max_eig, min_eig};

/// Matrix-valued function of the scheduling parameters.
pub type MatFn<'a> = &'a dyn Fn(&[f64]) -> DMatrix<f64>;

/// The parameter-dependent plant.
#[derive(Clone, Copy)]
pub struct LpvPlant<'a> {
    /// `A(rho)`, `nx x nx`.
    pub a: MatFn<'a>,
    /// `B1(rho)`, `nx x nw`.
    pub b1: MatFn<'a>,
    /// `B2(rho)`, `nx x nu`.
    pub b2: MatFn<'a>,
    /// `C1(rho)`, `nz1 x nx`.
    pub c1: MatFn<'a>,
    /// Cross term `C2(rho)`, `nu x nx` (`None`: zero).
    pub c2: Option<MatFn<'a>>,
    /// Number of states.
    pub nx: usize,
}

/// One basis function `f(rho)` of `X(rho)` and its gradient `df/drho`.
pub struct BasisFn<'a> {
    /// The function.
    pub f: &'a dyn Fn(&[f64]) -> f64,
    /// Its gradient (length = number of parameters).
    pub grad: &'a dyn Fn(&[f64]) -> Vec<f64>,
}

/// Tensor grid: `n[i]` equally spaced points on `[lo_i, hi_i]` (`n[i] = 1` gives the midpoint).
pub fn tensor_grid(ranges: &[(f64, f64)], n: &[usize]) -> Vec<Vec<f64>> {
    assert_eq!(ranges.len(), n.len());
    let mut pts = vec![vec![]];
    for (&(lo, hi), &k) in ranges.iter().zip(n) {
        let axis: Vec<f64> = if k == 1 {
            vec![0.5 * (lo + hi)]
        } else {
            (0..k).map(|j| lo + (hi - lo) * j as f64 / (k - 1) as f64).collect()
        };
        pts = pts.into_iter().flat_map(|p| axis.iter().map(move |&a| [p.clone(), vec![a]].concat())).collect();
    }
    pts
}

/// Which LMIs represent the conditions (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Formulation {
    /// The paper's block LMI with `-gamma^2 I`, all rate vertices, `X > 0` at every point.
    Naive,
    /// Schur complement in `eta = gamma^-2`, active rate vertices, `X > 0` at distinct points.
    Structured,
}

/// What is optimised.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Objective {
    /// Minimise gamma (`g = gamma^2` in the naive form, maximise `eta` in the structured one).
    MinGamma,
    /// Fix gamma and maximise `t` subject to `X(rho) >= (t + margin) I` at the grid points.
    FixedGamma(f64),
}

/// The plant's matrices at one parameter value, with the cross term folded into `A^`.
struct PointData {
    a_hat: DMatrix<f64>,
    b1: DMatrix<f64>,
    b2: DMatrix<f64>,
    c1: DMatrix<f64>,
}

impl PointData {
    fn new(plant: &LpvPlant, rho: &[f64]) -> Self {
        let (a, b1, b2, c1) = ((plant.a)(rho), (plant.b1)(rho), (plant.b2)(rho), (plant.c1)(rho));
        let a_hat = match plant.c2 {
            Some(c2) => &a - &b2 * c2(rho),
            None => a,
        };
        Self { a_hat, b1, b2, c1 }
    }
}

/// `X(rho) = sum_k f_k(rho) X_k` and `dX/drho_i = sum_k (df_k/drho_i) X_k` from the basis
/// coefficients `xk` (symbolic `SymVar::expr()` or numeric constants). `dX_i` has no terms and
/// a zero constant when no gradient entry `i` is non-zero at `rho`; `active[i]` says which.
fn x_and_gradient(basis: &[BasisFn], xk: &[AffineMat], rho: &[f64]) -> (AffineMat, Vec<AffineMat>, Vec<bool>) {
    let (r, c) = (xk[0].nrows(), xk[0].ncols());
    let mut x = AffineMat::zeros(r, c);
    let mut dx = vec![AffineMat::zeros(r, c); rho.len()];
    let mut active = vec![false; rho.len()];
    for (bf, xe) in basis.iter().zip(xk) {
        x = x.add(&xe.scale((bf.f)(rho)));
        for (i, gi) in (bf.grad)(rho).into_iter().enumerate() {
            if gi != 0.0 {
                dx[i] = dx[i].add(&xe.scale(gi));
                active[i] = true;
            }
        }
    }
    (x, dx, active)
}

/// The rate terms `sum_i v_i dX/drho_i` over the vertices `v` of the rate box: over all
/// parameters (`all = true`, `2^p` vertices) or only those marked active with a positive bound.
fn rate_terms(dx: &[AffineMat], active: &[bool], rate_bounds: &[f64], all: bool) -> Vec<AffineMat> {
    let idx: Vec<usize> = (0..dx.len()).filter(|&i| all || (active[i] && rate_bounds[i] > 0.0)).collect();
    (0..(1usize << idx.len()))
        .map(|signs| {
            idx.iter().enumerate().fold(AffineMat::zeros(dx[0].nrows(), dx[0].ncols()), |acc, (bit, &i)| {
                let v = if signs >> bit & 1 == 1 { rate_bounds[i] } else { -rate_bounds[i] };
                acc.add(&dx[i].scale(v))
            })
        })
        .collect()
}

/// `E = A^ X + X A^T^ - B2 B2^T - rate`.
fn e_block(pd: &PointData, x: &AffineMat, rate: &AffineMat) -> AffineMat {
    x.lmul(&pd.a_hat)
        .add(&x.rmul(&pd.a_hat.transpose()))
        .add(&AffineMat::constant(-&pd.b2 * pd.b2.transpose()))
        .sub(rate)
}

/// The paper's eq. 21 block LMI (naive form); `g_block` is the `-gamma^2 I` block.
fn naive_lmi(pd: &PointData, x: &AffineMat, rate: &AffineMat, g_block: AffineMat) -> AffineMat {
    let (nw, nz) = (pd.b1.ncols(), pd.c1.nrows());
    let xc1t = x.rmul(&pd.c1.transpose());
    AffineMat::blocks(&[
        vec![e_block(pd, x, rate), xc1t.clone(), AffineMat::constant(pd.b1.clone())],
        vec![xc1t.transpose(), AffineMat::constant(-DMatrix::identity(nz, nz)), AffineMat::zeros(nz, nw)],
        vec![AffineMat::constant(pd.b1.transpose()), AffineMat::zeros(nw, nz), g_block],
    ])
}

/// The structured LMI; `eta_term` is `eta B1 B1^T` (symbolic or constant).
fn structured_lmi(pd: &PointData, x: &AffineMat, rate: &AffineMat, eta_term: AffineMat) -> AffineMat {
    let nz = pd.c1.nrows();
    let xc1t = x.rmul(&pd.c1.transpose());
    AffineMat::blocks(&[
        vec![e_block(pd, x, rate).add(&eta_term), xc1t.clone()],
        vec![xc1t.transpose(), AffineMat::constant(-DMatrix::identity(nz, nz))],
    ])
}

/// Indices of the grid points with pairwise distinct basis vectors `f(rho)` (relative
/// tolerance 1e-12), the first of each class.
pub fn distinct_basis_points(basis: &[BasisFn], grid: &[Vec<f64>]) -> Vec<usize> {
    let mut seen: Vec<Vec<f64>> = Vec::new();
    let mut out = Vec::new();
    for (ip, rho) in grid.iter().enumerate() {
        let f: Vec<f64> = basis.iter().map(|b| (b.f)(rho)).collect();
        let dup =
            seen.iter().any(|s| s.iter().zip(&f).all(|(a, b)| (a - b).abs() <= 1e-12 * (1.0 + a.abs().max(b.abs()))));
        if !dup {
            seen.push(f);
            out.push(ip);
        }
    }
    out
}

/// Margins of the strict inequalities: eq. 21 `<= -lmi I`, `X(rho) >= x I` (added to `t I`
/// for [`Objective::FixedGamma`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Margins {
    /// Margin of the eq. 21 LMIs.
    pub lmi: f64,
    /// Margin of `X(rho) > 0`.
    pub x: f64,
}

impl Margins {
    /// The same margin everywhere.
    pub fn uniform(eps: f64) -> Self {
        Self { lmi: eps, x: eps }
    }
}

/// Why a problem could not be built.
#[derive(Clone, Debug, PartialEq)]
pub struct SetupError(pub String);

impl std::fmt::Display for SetupError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SetupError {}

/// A built gridded problem and where its unknowns are.
#[derive(Clone, Debug)]
pub struct LpvProblem {
    /// The LMI problem (solve with [`crate::solve::solve`], export with [`crate::sdpa`]).
    pub problem: Problem,
    /// Basis matrices `X_k`.
    pub xs: Vec<SymVar>,
    /// `g = gamma^2` (naive, min gamma), `eta = gamma^-2` (structured, min gamma) or `t`
    /// (fixed gamma).
    pub objective_var: Var,
    /// The formulation.
    pub formulation: Formulation,
    /// The objective.
    pub objective: Objective,
}

impl LpvProblem {
    /// Number of LMI constraints (PSD cones).
    pub fn n_lmis(&self) -> usize {
        self.problem.lmis.len()
    }

    /// gamma at a solution vector.
    pub fn gamma(&self, x: &[f64]) -> f64 {
        let v = x[self.objective_var.0];
        match (self.objective, self.formulation) {
            (Objective::FixedGamma(g), _) => g,
            (Objective::MinGamma, Formulation::Naive) => v.max(0.0).sqrt(),
            (Objective::MinGamma, Formulation::Structured) => 1.0 / v.max(f64::MIN_POSITIVE).sqrt(),
        }
    }
}

fn check_inputs(plant: &LpvPlant, basis: &[BasisFn], grid: &[Vec<f64>], rate_bounds: &[f64]) -> Result<(), SetupError> {
    if basis.is_empty() || grid.is_empty() {
        return Err(SetupError("empty basis or grid".into()));
    }
    if let Some(r) = grid.iter().find(|r| r.len() != rate_bounds.len()) {
        return Err(SetupError(format!(
            "grid point {r:?} has {} parameters, rate bounds {}",
            r.len(),
            rate_bounds.len()
        )));
    }
    if rate_bounds.iter().any(|v| !(v.is_finite() && *v >= 0.0)) {
        return Err(SetupError(format!("rate bounds must be finite and >= 0: {rate_bounds:?}")));
    }
    let pd = PointData::new(plant, &grid[0]);
    let n = plant.nx;
    let shapes_ok = pd.a_hat.shape() == (n, n)
        && pd.b1.nrows() == n
        && pd.b2.nrows() == n
        && pd.c1.ncols() == n
        && match plant.c2 {
            Some(c2) => c2(&grid[0]).shape() == (pd.b2.ncols(), n),
            None => true,
        };
    if !shapes_ok {
        return Err(SetupError("inconsistent plant matrix shapes".into()));
    }
    Ok(())
}

/// Build the gridded problem in the given formulation and objective, with the given margins.
pub fn build_problem(
    plant: &LpvPlant,
    basis: &[BasisFn],
    grid: &[Vec<f64>],
    rate_bounds: &[f64],
    formulation: Formulation,
    objective: Objective,
    margins: Margins,
) -> Result<LpvProblem, SetupError> {
    check_inputs(plant, basis, grid, rate_bounds)?;
    if let Objective::FixedGamma(g) = objective {
        if !(g.is_finite() && g > 0.0) {
            return Err(SetupError(format!("gamma must be finite and > 0, not {g}")));
        }
    }
    if ![margins.lmi, margins.x].iter().all(|e| e.is_finite() && *e >= 0.0) {
        return Err(SetupError(format!("margins must be finite and >= 0, not {margins:?}")));
    }
    let n = plant.nx;
    let mut p = Problem::new();
    let xs: Vec<SymVar> = basis.iter().map(|_| p.add_sym(n)).collect();
    let xk: Vec<AffineMat> = xs.iter().map(|x| x.expr()).collect();
    let ov = p.add_scalar();
    match (objective, formulation) {
        (Objective::MinGamma, Formulation::Naive) => p.add_objective(ov, 1.0),
        _ => p.add_objective(ov, -1.0),
    }
    let x_points: Vec<usize> = match formulation {
        Formulation::Naive => (0..grid.len()).collect(),
        Formulation::Structured => distinct_basis_points(basis, grid),
    };
    for (ip, rho) in grid.iter().enumerate() {
        let pd = PointData::new(plant, rho);
        let nw = pd.b1.ncols();
        let (x, dx, active) = x_and_gradient(basis, &xk, rho);
        let rates = rate_terms(&dx, &active, rate_bounds, formulation == Formulation::Naive);
        for (iv, rate) in rates.iter().enumerate() {
            let lmi = match formulation {
                Formulation::Naive => {
                    let g_block = match objective {
                        Objective::MinGamma => AffineMat::var_times(ov, -DMatrix::identity(nw, nw)),
                        Objective::FixedGamma(g) => AffineMat::constant(-DMatrix::identity(nw, nw) * (g * g)),
                    };
                    naive_lmi(&pd, &x, rate, g_block)
                }
                Formulation::Structured => {
                    let bbt = &pd.b1 * pd.b1.transpose();
                    let eta_term = match objective {
                        Objective::MinGamma => AffineMat::var_times(ov, bbt),
                        Objective::FixedGamma(g) => AffineMat::constant(bbt / (g * g)),
                    };
                    structured_lmi(&pd, &x, rate, eta_term)
                }
            };
            p.add_nsd(&format!("eq21 point {ip} rho {rho:?} vertex {iv}"), lmi, margins.lmi);
        }
        if x_points.binary_search(&ip).is_ok() {
            let xpos = match objective {
                Objective::MinGamma => x,
                Objective::FixedGamma(_) => x.sub(&AffineMat::var_times(ov, DMatrix::identity(n, n))),
            };
            p.add_psd(&format!("X>0 point {ip} rho {rho:?}"), xpos, margins.x);
        }
    }
    Ok(LpvProblem { problem: p, xs, objective_var: ov, formulation, objective })
}

/// Build the naive min-gamma problem (see [`build_problem`]). Returns the problem, the basis
/// matrices `X_k` and `g = gamma^2`.
///
/// # Panics
/// On inconsistent inputs (use [`build_problem`] for an error instead).
pub fn hinf_lpv_problem(
    plant: &LpvPlant,
    basis: &[BasisFn],
    grid: &[Vec<f64>],
    rate_bounds: &[f64],
    eps: f64,
) -> (Problem, Vec<SymVar>, Var) {
    let lp =
        build_problem(plant, basis, grid, rate_bounds, Formulation::Naive, Objective::MinGamma, Margins::uniform(eps))
            .unwrap_or_else(|e| panic!("hinf_lpv_problem: {e}"));
    (lp.problem, lp.xs, lp.objective_var)
}

/// Result of [`synthesize`].
#[derive(Clone, Debug)]
pub struct LpvDesign {
    /// The guaranteed gamma (the optimum for [`Objective::MinGamma`], the fixed value otherwise).
    pub gamma: f64,
    /// Basis matrices `X_k`.
    pub xs: Vec<DMatrix<f64>>,
    /// `t` of [`Objective::FixedGamma`] (`X(rho) >= (t + eps) I` on the grid).
    pub x_lower_bound: Option<f64>,
    /// Solver result (its `x` has the layout of the [`LpvProblem`]).
    pub solution: Solution,
    /// Number of LMIs solved.
    pub n_lmis: usize,
    /// Number of scalar decision variables.
    pub n_vars: usize,
}

impl LpvDesign {
    /// `X(rho) = sum_k f_k(rho) X_k`.
    pub fn x_at(&self, basis: &[BasisFn], rho: &[f64]) -> DMatrix<f64> {
        x_value(basis, &self.xs, rho)
    }
}

/// `X(rho) = sum_k f_k(rho) X_k` for numeric `X_k`.
pub fn x_value(basis: &[BasisFn], xs: &[DMatrix<f64>], rho: &[f64]) -> DMatrix<f64> {
    basis.iter().zip(xs).fold(DMatrix::zeros(xs[0].nrows(), xs[0].ncols()), |acc, (b, x)| acc + x * (b.f)(rho))
}

/// Either error of a synthesis.
#[derive(Clone, Debug)]
pub enum SynthError {
    /// Bad inputs.
    Setup(SetupError),
    /// The solver failed.
    Solve(SolveError),
}

impl std::fmt::Display for SynthError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SynthError::Setup(e) => write!(f, "{e}"),
            SynthError::Solve(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SynthError {}

/// Solve a built problem and extract the design.
pub fn solve_problem(lp: &LpvProblem, opts: &SolveOptions) -> Result<LpvDesign, SolveError> {
    let sol = solve(&lp.problem, opts)?;
    Ok(LpvDesign {
        gamma: lp.gamma(&sol.x),
        xs: lp.xs.iter().map(|x| sol.sym_value(x)).collect(),
        x_lower_bound: matches!(lp.objective, Objective::FixedGamma(_)).then(|| sol.value(lp.objective_var)),
        n_lmis: lp.n_lmis(),
        n_vars: lp.problem.n_vars(),
        solution: sol,
    })
}

/// Build ([`build_problem`]) and solve.
#[allow(clippy::too_many_arguments)]
pub fn synthesize(
    plant: &LpvPlant,
    basis: &[BasisFn],
    grid: &[Vec<f64>],
    rate_bounds: &[f64],
    formulation: Formulation,
    objective: Objective,
    margins: Margins,
    opts: &SolveOptions,
) -> Result<LpvDesign, SynthError> {
    let lp =
        build_problem(plant, basis, grid, rate_bounds, formulation, objective, margins).map_err(SynthError::Setup)?;
    solve_problem(&lp, opts).map_err(SynthError::Solve)
}

/// The naive min-gamma synthesis (see [`synthesize`]).
///
/// # Panics
/// On inconsistent inputs.
pub fn synthesize_lpv(
    plant: &LpvPlant,
    basis: &[BasisFn],
    grid: &[Vec<f64>],
    rate_bounds: &[f64],
    eps: f64,
    opts: &SolveOptions,
) -> Result<LpvDesign, SolveError> {
    match synthesize(
        plant,
        basis,
        grid,
        rate_bounds,
        Formulation::Naive,
        Objective::MinGamma,
        Margins::uniform(eps),
        opts,
    ) {
        Ok(d) => Ok(d),
        Err(SynthError::Solve(e)) => Err(e),
        Err(SynthError::Setup(e)) => panic!("synthesize_lpv: {e}"),
    }
}

/// Result of [`verify_design`].
#[derive(Clone, Debug, PartialEq)]
pub struct Verification {
    /// Smallest margin: `-lambda_max` of the naive eq. 21 LMI (at the given gamma, every grid
    /// point and every rate vertex) and `lambda_min(X(rho))` at every grid point. `>= 0`: all
    /// conditions hold (non-strictly) on the grid.
    pub worst_margin: f64,
    /// Which condition attains it.
    pub worst: String,
    /// Number of matrix conditions checked.
    pub n_checked: usize,
    /// Grid points.
    pub n_points: usize,
}

/// Check a design (`X_k`, gamma) on a grid with `eps = 0`, in the naive form with all rate
/// vertices (see [`Verification`]).
pub fn verify_design(
    plant: &LpvPlant,
    basis: &[BasisFn],
    xs: &[DMatrix<f64>],
    gamma: f64,
    grid: &[Vec<f64>],
    rate_bounds: &[f64],
) -> Result<Verification, SetupError> {
    check_inputs(plant, basis, grid, rate_bounds)?;
    if xs.len() != basis.len() || xs.iter().any(|x| x.shape() != (plant.nx, plant.nx)) {
        return Err(SetupError(format!("{} X matrices for {} basis functions, or wrong size", xs.len(), basis.len())));
    }
    let xk: Vec<AffineMat> = xs.iter().map(|x| AffineMat::constant(x.clone())).collect();
    let mut out =
        Verification { worst_margin: f64::INFINITY, worst: String::new(), n_checked: 0, n_points: grid.len() };
    let note = |m: f64, what: &dyn Fn() -> String, out: &mut Verification| {
        // A non-finite design must not pass.
        let m = if m.is_nan() { f64::NEG_INFINITY } else { m };
        out.n_checked += 1;
        if m < out.worst_margin || out.worst.is_empty() {
            out.worst_margin = m;
            out.worst = what();
        }
    };
    for (ip, rho) in grid.iter().enumerate() {
        let pd = PointData::new(plant, rho);
        let nw = pd.b1.ncols();
        let (x, dx, active) = x_and_gradient(basis, &xk, rho);
        for (iv, rate) in rate_terms(&dx, &active, rate_bounds, true).iter().enumerate() {
            let g_block = AffineMat::constant(-DMatrix::identity(nw, nw) * (gamma * gamma));
            let m = -max_eig(&naive_lmi(&pd, &x, rate, g_block).constant);
            note(m, &|| format!("eq21 point {ip} rho {rho:?} vertex {iv}"), &mut out);
        }
        note(min_eig(&x.constant), &|| format!("X>0 point {ip} rho {rho:?}"), &mut out);
    }
    Ok(out)
}

/// Worst eigenvalue margin (negative = violated) of a design's LMIs on another (e.g. finer)
/// grid, with margin `eps = 0` ([`verify_design`] at the design's gamma).
///
/// # Panics
/// On inconsistent inputs.
pub fn verify_on_grid(
    plant: &LpvPlant,
    basis: &[BasisFn],
    design: &LpvDesign,
    grid: &[Vec<f64>],
    rate_bounds: &[f64],
) -> f64 {
    verify_design(plant, basis, &design.xs, design.gamma, grid, rate_bounds)
        .unwrap_or_else(|e| panic!("verify_on_grid: {e}"))
        .worst_margin
}
