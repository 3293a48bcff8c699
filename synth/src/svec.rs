//! Symmetric matrix <-> vector ("svec") conversion in the convention of Clarabel's
//! `PSDTriangleConeT`.
//!
//! Convention (checked against `clarabel::algebra::dense::matrix_math::svec_to_mat`, v0.11):
//! the **upper triangle, column-major** (`(0,0), (0,1), (1,1), (0,2), (1,2), (2,2), ...`, i.e.
//! entry `(row, col)` with `row <= col` at index `col*(col+1)/2 + row`), with every
//! **off-diagonal entry multiplied by sqrt(2)**. With this scaling the map is an isometry:
//! `<A, B> = trace(A B) = svec(A) . svec(B)` for symmetric `A`, `B`.
//!
//! A wrong scaling (e.g. no sqrt 2) still lets Clarabel report `Solved`, but for a different
//! cone, so the tests below and in `lmi.rs` pin the convention down.

use nalgebra::DMatrix;

/// Length of the svec of an `n x n` symmetric matrix: `n (n + 1) / 2`.
pub fn svec_len(n: usize) -> usize {
    n * (n + 1) / 2
}

/// Index in the svec of the entry `(row, col)` (either order; the upper-triangle position
/// `(min, max)` is used).
pub fn svec_index(row: usize, col: usize) -> usize {
    let (r, c) = if row <= col { (row, col) } else { (col, row) };
    c * (c + 1) / 2 + r
}

/// Dimension `n` of a symmetric matrix whose svec has length `len`, if `len` is triangular.
pub fn svec_dim(len: usize) -> Option<usize> {
    let mut n = 0;
    while svec_len(n) < len {
        n += 1;
    }
    (svec_len(n) == len).then_some(n)
}

/// svec of a square matrix: reads the upper triangle only (the caller is responsible for
/// symmetry), off-diagonals scaled by sqrt 2.
///
/// # Panics
/// If `m` is not square.
pub fn svec(m: &DMatrix<f64>) -> Vec<f64> {
    assert!(m.is_square(), "svec of a non-square {}x{} matrix", m.nrows(), m.ncols());
    let n = m.nrows();
    let mut v = Vec::with_capacity(svec_len(n));
    for col in 0..n {
        for row in 0..=col {
            let x = m[(row, col)];
            v.push(if row == col { x } else { x * std::f64::consts::SQRT_2 });
        }
    }
    v
}

/// Inverse of [`svec`]: the symmetric matrix whose svec is `v` (off-diagonals divided by
/// sqrt 2, mirrored to the lower triangle).
///
/// # Panics
/// If `v.len()` is not a triangular number.
pub fn smat(v: &[f64]) -> DMatrix<f64> {
    let n = svec_dim(v.len()).unwrap_or_else(|| panic!("svec length {} is not triangular", v.len()));
    let mut m = DMatrix::zeros(n, n);
    let mut idx = 0;
    for col in 0..n {
        for row in 0..=col {
            if row == col {
                m[(row, col)] = v[idx];
            } else {
                let x = v[idx] * std::f64::consts::FRAC_1_SQRT_2;
                m[(row, col)] = x;
                m[(col, row)] = x;
            }
            idx += 1;
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sym(n: usize, seed: u64) -> DMatrix<f64> {
        // Small deterministic pseudo-random generator (no extra dependency).
        let mut s = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut next = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let m = DMatrix::from_fn(n, n, |_, _| next());
        (&m + m.transpose()) * 0.5
    }

    #[test]
    fn ordering_is_column_major_upper_with_sqrt2() {
        let m = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 4.0, 2.0, 3.0, 5.0, 4.0, 5.0, 6.0]);
        let r2 = std::f64::consts::SQRT_2;
        let v = svec(&m);
        let expect = [1.0, 2.0 * r2, 3.0, 4.0 * r2, 5.0 * r2, 6.0];
        for (a, b) in v.iter().zip(expect) {
            assert!((a - b).abs() < 1e-15);
        }
        assert_eq!(svec_index(1, 2), 4);
        assert_eq!(svec_index(2, 1), 4);
        assert_eq!(svec_index(2, 2), 5);
    }

    #[test]
    fn round_trip() {
        for n in 1..7 {
            let m = sym(n, n as u64);
            let back = smat(&svec(&m));
            assert!((back - &m).abs().max() < 1e-15);
            assert_eq!(svec_dim(svec_len(n)), Some(n));
        }
        assert_eq!(svec_dim(4), None);
    }

    #[test]
    fn inner_product_identity() {
        for n in 1..7 {
            let a = sym(n, 10 + n as u64);
            let b = sym(n, 20 + n as u64);
            let trace = (&a * &b).trace();
            let dot: f64 = svec(&a).iter().zip(svec(&b)).map(|(x, y)| x * y).sum();
            assert!((trace - dot).abs() < 1e-12, "n={n}: {trace} vs {dot}");
        }
    }
}
