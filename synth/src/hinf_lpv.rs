//! Gridded parameter-dependent state-feedback H-infinity LMI (paper eq. 21, Wu et al. 1996),
//! with `C2 = 0`.
//!
//! Plant: `x' = A(rho) x + B1(rho) w + B2(rho) u`, `z = [C1(rho) x; u]`. (For `z2 = R^(1/2) u`
//! use `B2 R^(-1/2)` as `B2` and `u = R^(-1/2) u'`.)
//!
//! `X(rho) = sum_k f_k(rho) X_k` with user basis functions `f_k` and their gradients. At every
//! grid point `rho` and every vertex `v` of the rate box `|rho_i'| <= nu_i` (sign combinations
//! over the parameters on which some basis function depends at that point):
//! ```text
//! [ E(rho, v)    X C1^T   B1   ]
//! [ C1 X         -I       0    ]  <= -eps I,
//! [ B1^T         0        -g I ]
//! E = A X + X A^T - B2 B2^T - sum_i v_i dX/drho_i,   g = gamma^2 (minimised),
//! ```
//! and `X(rho) >= eps I`. Gain: `u = -B2(rho)^T X(rho)^{-1} x`.
//!
//! Variable layout: `X_1 .. X_K` (each an svec block, see [`crate::lmi::SymVar`]) then `g`, so
//! a solution vector can be checked on a finer grid by building the problem again there and
//! calling [`crate::verify::worst_margin`] (see [`verify_on_grid`]).

use nalgebra::DMatrix;

use crate::lmi::{AffineMat, Problem, SymVar, Var};
use crate::solve::{solve, Solution, SolveError, SolveOptions};
use crate::verify::worst_margin;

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
        pts = pts
            .into_iter()
            .flat_map(|p| axis.iter().map(move |&a| [p.clone(), vec![a]].concat()))
            .collect();
    }
    pts
}

/// Build the gridded problem. Returns the problem, the basis matrices `X_k` and `g = gamma^2`.
pub fn hinf_lpv_problem(
    plant: &LpvPlant,
    basis: &[BasisFn],
    grid: &[Vec<f64>],
    rate_bounds: &[f64],
    eps: f64,
) -> (Problem, Vec<SymVar>, Var) {
    let n = plant.nx;
    let mut p = Problem::new();
    let xs: Vec<SymVar> = basis.iter().map(|_| p.add_sym(n)).collect();
    let g = p.add_scalar();
    p.add_objective(g, 1.0);
    for (ip, rho) in grid.iter().enumerate() {
        assert_eq!(rho.len(), rate_bounds.len(), "grid point dimension vs rate bounds");
        let (a, b1, b2, c1) = ((plant.a)(rho), (plant.b1)(rho), (plant.b2)(rho), (plant.c1)(rho));
        let (nw, nz) = (b1.ncols(), c1.nrows());
        let mut x = AffineMat::zeros(n, n);
        let mut dx: Vec<AffineMat> = vec![AffineMat::zeros(n, n); rho.len()];
        for (bf, xk) in basis.iter().zip(&xs) {
            let xe = xk.expr();
            x = x.add(&xe.scale((bf.f)(rho)));
            for (i, gi) in (bf.grad)(rho).into_iter().enumerate() {
                if gi != 0.0 {
                    dx[i] = dx[i].add(&xe.scale(gi));
                }
            }
        }
        let base = x.lmul(&a).add(&x.rmul(&a.transpose())).add(&AffineMat::constant(-&b2 * b2.transpose()));
        let xc1t = x.rmul(&c1.transpose());
        // Parameters whose rate enters at this point.
        let active: Vec<usize> = (0..rho.len()).filter(|&i| !dx[i].terms.is_empty() && rate_bounds[i] > 0.0).collect();
        for signs in 0..(1usize << active.len()) {
            let mut e = base.clone();
            for (bit, &i) in active.iter().enumerate() {
                let v = if signs >> bit & 1 == 1 { rate_bounds[i] } else { -rate_bounds[i] };
                e = e.sub(&dx[i].scale(v));
            }
            let lmi = AffineMat::blocks(&[
                vec![e, xc1t.clone(), AffineMat::constant(b1.clone())],
                vec![xc1t.transpose(), AffineMat::constant(-DMatrix::identity(nz, nz)), AffineMat::zeros(nz, nw)],
                vec![
                    AffineMat::constant(b1.transpose()),
                    AffineMat::zeros(nw, nz),
                    AffineMat::var_times(g, -DMatrix::identity(nw, nw)),
                ],
            ]);
            p.add_nsd(&format!("eq21 point {ip} vertex {signs}"), lmi, eps);
        }
        p.add_psd(&format!("X>0 point {ip}"), x, eps);
    }
    (p, xs, g)
}

/// Result of [`synthesize_lpv`].
#[derive(Clone, Debug)]
pub struct LpvDesign {
    /// `sqrt(g)` at the optimum.
    pub gamma: f64,
    /// Basis matrices `X_k`.
    pub xs: Vec<DMatrix<f64>>,
    /// Solver result (its `x` has the layout of [`hinf_lpv_problem`]).
    pub solution: Solution,
    /// Number of LMIs solved.
    pub n_lmis: usize,
}

impl LpvDesign {
    /// `X(rho) = sum_k f_k(rho) X_k`.
    pub fn x_at(&self, basis: &[BasisFn], rho: &[f64]) -> DMatrix<f64> {
        basis.iter().zip(&self.xs).fold(DMatrix::zeros(self.xs[0].nrows(), self.xs[0].ncols()), |acc, (b, x)| acc + x * (b.f)(rho))
    }
}

/// Solve [`hinf_lpv_problem`] minimising `gamma^2`.
pub fn synthesize_lpv(
    plant: &LpvPlant,
    basis: &[BasisFn],
    grid: &[Vec<f64>],
    rate_bounds: &[f64],
    eps: f64,
    opts: &SolveOptions,
) -> Result<LpvDesign, SolveError> {
    let (p, xs, g) = hinf_lpv_problem(plant, basis, grid, rate_bounds, eps);
    let sol = solve(&p, opts)?;
    Ok(LpvDesign {
        gamma: sol.value(g).max(0.0).sqrt(),
        xs: xs.iter().map(|x| sol.sym_value(x)).collect(),
        n_lmis: p.lmis.len(),
        solution: sol,
    })
}

/// Worst eigenvalue margin (see [`crate::verify::margin`]; negative = violated) of a design's
/// LMIs on another (e.g. finer) grid, with margin `eps = 0`.
pub fn verify_on_grid(plant: &LpvPlant, basis: &[BasisFn], design: &LpvDesign, grid: &[Vec<f64>], rate_bounds: &[f64]) -> f64 {
    let (p, _, _) = hinf_lpv_problem(plant, basis, grid, rate_bounds, 0.0);
    worst_margin(&p, &design.solution.x).0
}
