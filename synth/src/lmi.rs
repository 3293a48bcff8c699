//! A small LMI problem builder, assembled into Clarabel's conic form.
//!
//! Decision variables are real scalars `x_0 .. x_{n-1}`. A symmetric matrix variable
//! ([`SymVar`]) is a block of `n (n + 1) / 2` scalars, its upper-triangle entries in svec order
//! (column-major upper triangle, **unscaled**: the scalar is the matrix entry itself).
//!
//! Matrix-valued affine expressions ([`AffineMat`]) are `F_0 + sum_i F_i x_i` with dense
//! coefficient matrices stored only for the variables that appear. LMI constraints are
//!
//! * [`Sense::Nsd`]: `F(x) <= -eps I`  (negative semidefinite with margin `eps >= 0`),
//! * [`Sense::Psd`]: `F(x) >= eps I`.
//!
//! [`Problem::assemble`] turns them into Clarabel's `A x + s = b`, `s` in a product of
//! `PSDTriangleConeT` cones (svec convention of [`crate::svec`]), with the linear objective
//! `min c^T x` (`P = 0`):
//!
//! * `Nsd`: `s = svec(-eps I - F(x))`, i.e. `b = svec(-F_0 - eps I)`, column `i` of `A` is `svec(F_i)`;
//! * `Psd`: `s = svec(F(x) - eps I)`, i.e. `b = svec(F_0 - eps I)`, column `i` of `A` is `-svec(F_i)`.

use std::collections::BTreeMap;

use clarabel::algebra::CscMatrix;
use clarabel::solver::SupportedConeT;
use nalgebra::DMatrix;

use crate::svec::{svec, svec_index, svec_len};

/// A scalar decision variable (its index in the solution vector).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Var(pub usize);

/// A symmetric `n x n` matrix decision variable: scalars `first .. first + n(n+1)/2`, the
/// entry `(r, c)` being scalar `first + svec_index(r, c)` (unscaled).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SymVar {
    /// Matrix dimension.
    pub n: usize,
    /// Index of the first scalar of the block.
    pub first: usize,
}

impl SymVar {
    /// The scalar variable holding entry `(r, c)` (= entry `(c, r)`).
    pub fn entry(&self, r: usize, c: usize) -> Var {
        assert!(r < self.n && c < self.n);
        Var(self.first + svec_index(r, c))
    }

    /// Number of scalars in the block.
    pub fn len(&self) -> usize {
        svec_len(self.n)
    }

    /// True for a `0 x 0` variable.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The matrix as an affine expression: `sum_{r<=c} X_rc (E_rc + E_cr)` (`E_rr` on the diagonal).
    pub fn expr(&self) -> AffineMat {
        let mut e = AffineMat::zeros(self.n, self.n);
        for c in 0..self.n {
            for r in 0..=c {
                let mut m = DMatrix::zeros(self.n, self.n);
                m[(r, c)] = 1.0;
                m[(c, r)] = 1.0;
                e.terms.insert(self.entry(r, c).0, m);
            }
        }
        e
    }

    /// The matrix value at a solution vector `x`.
    pub fn value(&self, x: &[f64]) -> DMatrix<f64> {
        DMatrix::from_fn(self.n, self.n, |r, c| x[self.entry(r, c).0])
    }
}

/// An affine matrix-valued expression `constant + sum_i terms[i] * x_i` (rectangular allowed).
#[derive(Clone, Debug)]
pub struct AffineMat {
    /// The constant part `F_0`.
    pub constant: DMatrix<f64>,
    /// Coefficient matrix `F_i` of each variable index `i` that appears.
    pub terms: BTreeMap<usize, DMatrix<f64>>,
}

impl AffineMat {
    /// The zero `rows x cols` expression.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Self { constant: DMatrix::zeros(rows, cols), terms: BTreeMap::new() }
    }

    /// A constant expression.
    pub fn constant(m: DMatrix<f64>) -> Self {
        Self { constant: m, terms: BTreeMap::new() }
    }

    /// `m * x_v` for a scalar variable `v`.
    pub fn var_times(v: Var, m: DMatrix<f64>) -> Self {
        let mut e = Self::zeros(m.nrows(), m.ncols());
        e.terms.insert(v.0, m);
        e
    }

    /// Number of rows.
    pub fn nrows(&self) -> usize {
        self.constant.nrows()
    }

    /// Number of columns.
    pub fn ncols(&self) -> usize {
        self.constant.ncols()
    }

    /// Apply `f` to the constant and to every coefficient.
    pub fn map(&self, f: impl Fn(&DMatrix<f64>) -> DMatrix<f64>) -> Self {
        Self { constant: f(&self.constant), terms: self.terms.iter().map(|(k, m)| (*k, f(m))).collect() }
    }

    /// `self + other`.
    ///
    /// # Panics
    /// On a shape mismatch.
    pub fn add(&self, other: &AffineMat) -> Self {
        assert_eq!(self.constant.shape(), other.constant.shape(), "AffineMat::add shape mismatch");
        let mut out = self.clone();
        out.constant += &other.constant;
        for (k, m) in &other.terms {
            out.terms.entry(*k).and_modify(|t| *t += m).or_insert_with(|| m.clone());
        }
        out
    }

    /// `self - other`.
    pub fn sub(&self, other: &AffineMat) -> Self {
        self.add(&other.scale(-1.0))
    }

    /// `alpha * self`.
    pub fn scale(&self, alpha: f64) -> Self {
        self.map(|m| m * alpha)
    }

    /// `m * self`.
    pub fn lmul(&self, m: &DMatrix<f64>) -> Self {
        self.map(|t| m * t)
    }

    /// `self * m`.
    pub fn rmul(&self, m: &DMatrix<f64>) -> Self {
        self.map(|t| t * m)
    }

    /// `self^T`.
    pub fn transpose(&self) -> Self {
        self.map(|t| t.transpose())
    }

    /// Block matrix from a row-major grid of expressions (each block row must share its row
    /// count and each block column its column count).
    ///
    /// # Panics
    /// On inconsistent block shapes or an empty grid.
    pub fn blocks(grid: &[Vec<AffineMat>]) -> Self {
        assert!(!grid.is_empty() && !grid[0].is_empty(), "empty block grid");
        let heights: Vec<usize> = grid.iter().map(|row| row[0].nrows()).collect();
        let widths: Vec<usize> = grid[0].iter().map(|b| b.ncols()).collect();
        let (h, w) = (heights.iter().sum(), widths.iter().sum());
        let mut out = AffineMat::zeros(h, w);
        let mut r0 = 0;
        for (i, row) in grid.iter().enumerate() {
            assert_eq!(row.len(), widths.len(), "block row {i} has a different number of blocks");
            let mut c0 = 0;
            for (j, b) in row.iter().enumerate() {
                assert_eq!(b.constant.shape(), (heights[i], widths[j]), "block ({i},{j}) has the wrong shape");
                out.constant.view_mut((r0, c0), b.constant.shape()).copy_from(&b.constant);
                for (k, m) in &b.terms {
                    let t = out.terms.entry(*k).or_insert_with(|| DMatrix::zeros(h, w));
                    t.view_mut((r0, c0), m.shape()).copy_from(m);
                }
                c0 += widths[j];
            }
            r0 += heights[i];
        }
        out
    }

    /// Value at the solution vector `x`.
    pub fn eval(&self, x: &[f64]) -> DMatrix<f64> {
        let mut m = self.constant.clone();
        for (k, t) in &self.terms {
            m += t * x[*k];
        }
        m
    }

    /// Largest asymmetry `max |M - M^T|` over the constant and all coefficients.
    pub fn asymmetry(&self) -> f64 {
        std::iter::once(&self.constant)
            .chain(self.terms.values())
            .map(|m| (m - m.transpose()).abs().max())
            .fold(0.0, f64::max)
    }
}

/// Direction of an LMI constraint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sense {
    /// `F(x) <= -eps I`.
    Nsd,
    /// `F(x) >= eps I`.
    Psd,
}

/// One LMI constraint `F(x) <= -eps I` or `F(x) >= eps I` on a symmetric expression.
#[derive(Clone, Debug)]
pub struct Lmi {
    /// The symmetric affine expression `F(x)`.
    pub expr: AffineMat,
    /// Direction.
    pub sense: Sense,
    /// Margin `eps >= 0` (a strict inequality is approximated by this margin).
    pub eps: f64,
    /// Label for reports.
    pub name: String,
}

/// Clarabel's problem data `min 1/2 x^T P x + q^T x`, `A x + s = b`, `s` in `cones`.
#[derive(Clone, Debug)]
pub struct Assembled {
    /// Quadratic cost (always zero here), `n x n`.
    pub p: CscMatrix<f64>,
    /// Linear cost.
    pub q: Vec<f64>,
    /// Constraint matrix, `m x n`.
    pub a: CscMatrix<f64>,
    /// Constraint right-hand side.
    pub b: Vec<f64>,
    /// One `PSDTriangleConeT(size)` per LMI, in the order they were added.
    pub cones: Vec<SupportedConeT<f64>>,
}

/// An LMI problem: variables, LMI constraints, linear objective `min c^T x`.
#[derive(Clone, Debug, Default)]
pub struct Problem {
    n_vars: usize,
    objective: Vec<f64>,
    /// The constraints, in the order they were added.
    pub lmis: Vec<Lmi>,
}

impl Problem {
    /// An empty problem.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of scalar decision variables.
    pub fn n_vars(&self) -> usize {
        self.n_vars
    }

    /// The objective vector `c` (length `n_vars`).
    pub fn objective(&self) -> &[f64] {
        &self.objective
    }

    /// A new scalar variable.
    pub fn add_scalar(&mut self) -> Var {
        self.n_vars += 1;
        self.objective.push(0.0);
        Var(self.n_vars - 1)
    }

    /// A new symmetric `n x n` matrix variable.
    pub fn add_sym(&mut self, n: usize) -> SymVar {
        let v = SymVar { n, first: self.n_vars };
        self.n_vars += svec_len(n);
        self.objective.resize(self.n_vars, 0.0);
        v
    }

    /// Add `coeff * x_v` to the objective.
    pub fn add_objective(&mut self, v: Var, coeff: f64) {
        self.objective[v.0] += coeff;
    }

    /// Add `weight * trace(X)` to the objective.
    pub fn add_objective_trace(&mut self, x: &SymVar, weight: f64) {
        for i in 0..x.n {
            self.objective[x.entry(i, i).0] += weight;
        }
    }

    /// Add the constraint `expr <= -eps I`.
    ///
    /// # Panics
    /// If `expr` is not square and symmetric (to 1e-9 relative), or `eps < 0`, or it refers to
    /// an unknown variable.
    pub fn add_nsd(&mut self, name: &str, expr: AffineMat, eps: f64) {
        self.push(name, expr, Sense::Nsd, eps);
    }

    /// Add the constraint `expr >= eps I`. Panics as [`Problem::add_nsd`].
    pub fn add_psd(&mut self, name: &str, expr: AffineMat, eps: f64) {
        self.push(name, expr, Sense::Psd, eps);
    }

    fn push(&mut self, name: &str, expr: AffineMat, sense: Sense, eps: f64) {
        assert!(expr.nrows() == expr.ncols(), "LMI {name}: not square");
        assert!(eps >= 0.0, "LMI {name}: negative margin");
        let scale =
            std::iter::once(&expr.constant).chain(expr.terms.values()).map(|m| m.abs().max()).fold(1.0, f64::max);
        assert!(expr.asymmetry() <= 1e-9 * scale, "LMI {name}: not symmetric ({})", expr.asymmetry());
        if let Some((&k, _)) = expr.terms.last_key_value() {
            assert!(k < self.n_vars, "LMI {name}: unknown variable {k}");
        }
        self.lmis.push(Lmi { expr, sense, eps, name: name.to_owned() });
    }

    /// Assemble into Clarabel's form (see the module docs for the signs). Exact zeros of the
    /// coefficients are dropped.
    pub fn assemble(&self) -> Assembled {
        let n = self.n_vars;
        let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
        let mut b = Vec::new();
        let mut cones = Vec::with_capacity(self.lmis.len());
        for lmi in &self.lmis {
            let dim = lmi.expr.nrows();
            let row0 = b.len();
            let sign = match lmi.sense {
                Sense::Nsd => -1.0,
                Sense::Psd => 1.0,
            };
            // s = sign * F(x) - eps I = b - A x  =>  b = sign*F0 - eps I, A_i = -sign * F_i.
            let f0 = &lmi.expr.constant * sign - DMatrix::identity(dim, dim) * lmi.eps;
            b.extend(svec(&sym_part(&f0)));
            for (&k, f) in &lmi.expr.terms {
                for (i, v) in svec(&sym_part(f)).into_iter().enumerate() {
                    if v != 0.0 {
                        rows.push(row0 + i);
                        cols.push(k);
                        vals.push(-sign * v);
                    }
                }
            }
            cones.push(SupportedConeT::PSDTriangleConeT(dim));
        }
        let m = b.len();
        Assembled {
            p: CscMatrix::zeros((n, n)),
            q: self.objective.clone(),
            a: CscMatrix::new_from_triplets(m, n, rows, cols, vals),
            b,
            cones,
        }
    }
}

/// `(M + M^T) / 2`.
pub(crate) fn sym_part(m: &DMatrix<f64>) -> DMatrix<f64> {
    (m + m.transpose()) * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sym_var_expr_round_trip() {
        let mut p = Problem::new();
        let _s = p.add_scalar();
        let x = p.add_sym(3);
        assert_eq!(x.first, 1);
        assert_eq!(p.n_vars(), 7);
        let vals: Vec<f64> = (0..7).map(|i| i as f64).collect();
        let m = x.expr().eval(&vals);
        assert_eq!(m, x.value(&vals));
        assert_eq!(m[(0, 2)], 1.0 + 3.0);
        assert_eq!(m[(2, 0)], 4.0);
    }

    #[test]
    fn assembled_slack_is_svec_of_margin_matrix() {
        // For any x, b - A x must equal svec(-F(x) - eps I) for Nsd and svec(F(x) - eps I) for Psd.
        let mut p = Problem::new();
        let t = p.add_scalar();
        let x = p.add_sym(2);
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -3.0]);
        let xe = x.expr();
        let lyap = xe.lmul(&a.transpose()).add(&xe.rmul(&a)).add(&AffineMat::var_times(t, DMatrix::identity(2, 2)));
        p.add_nsd("lyap", lyap.clone(), 0.1);
        p.add_psd("pos", xe.clone(), 0.2);
        let asm = p.assemble();
        let xv = [0.3, 1.0, -0.4, 2.5];
        let mut s = asm.b.clone();
        for (col, w) in asm.a.colptr.windows(2).enumerate() {
            for idx in w[0]..w[1] {
                s[asm.a.rowval[idx]] -= asm.a.nzval[idx] * xv[col];
            }
        }
        let e1 = svec(&(-lyap.eval(&xv) - DMatrix::identity(2, 2) * 0.1));
        let e2 = svec(&(xe.eval(&xv) - DMatrix::identity(2, 2) * 0.2));
        let expect: Vec<f64> = e1.into_iter().chain(e2).collect();
        for (a, b) in s.iter().zip(&expect) {
            assert!((a - b).abs() < 1e-12, "{s:?} vs {expect:?}");
        }
    }
}
