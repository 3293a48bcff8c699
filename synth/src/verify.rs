//! A-posteriori checks of LMI solutions by eigenvalues of the evaluated matrices.

use nalgebra::DMatrix;

use crate::lmi::{Lmi, Problem, Sense};

/// Largest eigenvalue of a symmetric matrix (its symmetric part is used).
pub fn max_eig(m: &DMatrix<f64>) -> f64 {
    let s = (m + m.transpose()) * 0.5;
    s.symmetric_eigenvalues().iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

/// Smallest eigenvalue of a symmetric matrix (its symmetric part is used).
pub fn min_eig(m: &DMatrix<f64>) -> f64 {
    -max_eig(&(-m))
}

/// Signed margin of one LMI at `x`, positive when it holds strictly:
/// `-lambda_max(F(x))` for `F <= -eps I` (so it should be `>= eps`), `lambda_min(F(x))` for
/// `F >= eps I`.
pub fn margin(lmi: &Lmi, x: &[f64]) -> f64 {
    let f = lmi.expr.eval(x);
    match lmi.sense {
        Sense::Nsd => -max_eig(&f),
        Sense::Psd => min_eig(&f),
    }
}

/// The smallest [`margin`] over all constraints of `problem` and the index of that
/// constraint (`(f64::INFINITY, None)` for a problem without constraints).
pub fn worst_margin(problem: &Problem, x: &[f64]) -> (f64, Option<usize>) {
    problem.lmis.iter().enumerate().map(|(i, l)| (margin(l, x), Some(i))).fold((f64::INFINITY, None), |a, b| {
        if b.0 < a.0 {
            b
        } else {
            a
        }
    })
}
