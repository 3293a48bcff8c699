//! The KKT solve shared by the constrained dynamics and the impacts: Schur complement, Cholesky or SVD.

use nalgebra::{DMatrix, DVector};

use super::domain::{Mat8, Vec8};
use super::points::NX;

/// Solves `M a = f + J^T l`, `J a = c` by the Schur complement, `(J M^-1 J^T) l = c - J M^-1 f`:
/// by Cholesky if its squared diagonal ratio (a condition estimate) is above `1e-10`, else by an SVD
/// pseudo-inverse (singular values below `1e-10` of the largest dropped; `deficient` says if any were),
/// then one step of iterative refinement on the residual of `J a = c`. `None` if `M` is not positive definite or a value is not
/// finite.
pub(crate) fn solve_kkt(
    m: &Mat8,
    jac: &DMatrix<f64>,
    f: &Vec8,
    c: &DVector<f64>,
) -> Option<(Vec8, DVector<f64>, bool)> {
    let chol = m.cholesky()?;
    let af = chol.solve(f);
    if jac.nrows() == 0 {
        return af.iter().all(|v| v.is_finite()).then_some((af, DVector::zeros(0), false));
    }
    let jt = jac.transpose();
    let mut x = DMatrix::<f64>::zeros(NX, jac.nrows());
    for k in 0..jac.nrows() {
        let col = Vec8::from_iterator(jt.column(k).iter().copied());
        x.set_column(k, &chol.solve(&col));
    }
    let a = jac * &x;
    let rhs = c - jac * DVector::from_column_slice(af.as_slice());
    // Cholesky where the rows are independent (the reciprocal condition estimate from its diagonal
    // above 1e-10), else the SVD pseudo-inverse
    let chol_a = a.clone().cholesky().filter(|c| {
        let d = c.l_dirty().diagonal();
        let (lo, hi) = d.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        lo * lo > 1e-10 * hi * hi
    });
    let solver = match chol_a {
        Some(c) => SchurSolver::Cholesky(c),
        None => {
            let svd = a.svd(true, true);
            let tol = 1e-10 * svd.singular_values.max();
            SchurSolver::Svd(svd, tol)
        }
    };
    let deficient = matches!(&solver, SchurSolver::Svd(svd, tol) if svd.singular_values.iter().any(|s| s <= tol));
    let solve_a = |r: &DVector<f64>| solver.solve(r);
    let mut lam = solve_a(&rhs)?;
    let mut acc = af + Vec8::from_iterator((&x * &lam).iter().copied());
    // one step of iterative refinement on the constraint residual `c - J a`
    let res = c - jac * DVector::from_column_slice(acc.as_slice());
    let dl = solve_a(&res)?;
    acc += Vec8::from_iterator((&x * &dl).iter().copied());
    lam += dl;
    (acc.iter().chain(lam.iter()).all(|v| v.is_finite())).then_some((acc, lam, deficient))
}

/// The factorised Schur complement `J M^-1 J^T` of [`solve_kkt`].
enum SchurSolver {
    Cholesky(nalgebra::Cholesky<f64, nalgebra::Dyn>),
    Svd(nalgebra::SVD<f64, nalgebra::Dyn, nalgebra::Dyn>, f64),
}

impl SchurSolver {
    fn solve(&self, r: &DVector<f64>) -> Option<DVector<f64>> {
        match self {
            SchurSolver::Cholesky(c) => Some(c.solve(r)),
            SchurSolver::Svd(svd, tol) => svd.solve(r, *tol).ok(),
        }
    }
}
