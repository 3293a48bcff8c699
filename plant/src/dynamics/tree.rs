//! The tree-sparse `L^T L` factorisation of the mass matrix ([`Ltl6`]) and its solves, and the
//! held coordinates' masking.

use crate::kinematics::ANCESTORS;

/// Replaces the held rows and columns of the lower triangle `a` by the identity (the tree
/// sparsity is kept).
#[inline(always)]
pub fn mask_held(a: &mut [[f64; 6]; 6], held: impl Fn(usize) -> bool) {
    for i in 0..6 {
        if held(i) {
            for j in 0..6 {
                a[i][j] = 0.0;
                a[j][i] = 0.0;
            }
            a[i][i] = 1.0;
        }
    }
}

/// Featherstone's `L^T L` factorisation of a symmetric positive definite 6x6 `A` with the
/// sparsity of the kinematic tree (`A_ij = 0` unless one of `i`, `j` is an ancestor of the other,
/// as for the mass matrix): `L` is lower triangular with `L_ij != 0` only for `j = i` or `j` an
/// ancestor of `i`. Eliminating from the leaves, there is no fill-in.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Ltl6 {
    /// `A`'s lower triangle before [`Ltl6::factor`], `L` after.
    pub(super) l: [[f64; 6]; 6],
    /// The reciprocals of `L`'s diagonal.
    pub(super) inv: [f64; 6],
}

impl Ltl6 {
    /// Factorises `A` in place; `false` (and `self` partly overwritten) if it is not positive
    /// definite. With `FOOT` (`KNEE`) set, row and column 0 (4) must be the identity's: they are
    /// left out (their updates subtract exact zeros, for finite values the same bits).
    #[inline(always)]
    pub(super) fn factor<const FOOT: bool, const KNEE: bool>(&mut self) -> bool {
        self.eliminate::<5, FOOT, KNEE>()
            && self.eliminate::<4, FOOT, KNEE>()
            && self.eliminate::<3, FOOT, KNEE>()
            && self.eliminate::<2, FOOT, KNEE>()
            && self.eliminate::<1, FOOT, KNEE>()
            && self.eliminate::<0, FOOT, KNEE>()
    }

    /// Eliminates segment `K` (its descendants done): `L_KK`, the row `L_Ki` over its ancestors
    /// `i`, and the update of the ancestors' block (one function per segment: constant indices).
    #[inline(always)]
    fn eliminate<const K: usize, const FOOT: bool, const KNEE: bool>(&mut self) -> bool {
        let held = Self::held::<FOOT, KNEE>;
        if held(K) {
            // `L_KK = 1`, the row zero
            self.inv[K] = 1.0;
            return true;
        }
        let l = &mut self.l;
        let s = l[K][K];
        if !(s > 0.0) {
            return false;
        }
        let lkk = s.sqrt();
        let inv = 1.0 / lkk;
        l[K][K] = lkk;
        self.inv[K] = inv;
        let anc = const { ANCESTORS[K] };
        for &i in anc {
            if !held(i) {
                l[K][i] *= inv;
            }
        }
        for (n, &i) in anc.iter().enumerate() {
            if held(i) {
                continue;
            }
            l[i][i] -= l[K][i] * l[K][i];
            for &j in &anc[n + 1..] {
                if !held(j) {
                    l[i][j] -= l[K][i] * l[K][j];
                }
            }
        }
        true
    }

    /// Solves `L^T L x = b`.
    #[inline(always)]
    pub(super) fn solve(&self, b: &[f64; 6]) -> [f64; 6] {
        let mut x = *b;
        // L^T y = b from the leaves, then L x = y from the root
        self.up::<5>(&mut x);
        self.up::<4>(&mut x);
        self.up::<3>(&mut x);
        self.up::<2>(&mut x);
        self.up::<1>(&mut x);
        self.up::<0>(&mut x);
        self.down::<0>(&mut x);
        self.down::<1>(&mut x);
        self.down::<2>(&mut x);
        self.down::<3>(&mut x);
        self.down::<4>(&mut x);
        self.down::<5>(&mut x);
        x
    }

    /// `L^T y = b` for `C` right-hand sides at once, `b[i][c]` (row `i`, column `c`), from the
    /// leaves, of a matrix whose held rows and columns (`q1` if `FOOT`, `q5` if `KNEE`) are the
    /// identity's and with `b` zero there: the operations on the held coordinates are left out (they
    /// add or subtract exact zeros and scale by 1: for finite values the same bits as without).
    /// The columns of the bit masks `zero2` and `zero5` must be zero in the leaf rows 2 and 5:
    /// left out there (a leaf's row is final when reached, so they stay zero).
    #[inline(always)]
    pub(super) fn up_all<const C: usize, const FOOT: bool, const KNEE: bool>(
        &self,
        x: &mut [[f64; C]; 6],
        zero2: u8,
        zero5: u8,
    ) {
        self.up_cols::<5, C, FOOT, KNEE>(x, zero5);
        self.up_cols::<4, C, FOOT, KNEE>(x, 0);
        self.up_cols::<3, C, FOOT, KNEE>(x, 0);
        self.up_cols::<2, C, FOOT, KNEE>(x, zero2);
        self.up_cols::<1, C, FOOT, KNEE>(x, 0);
        self.up_cols::<0, C, FOOT, KNEE>(x, 0);
    }

    /// `L x = y` for `C` right-hand sides (from the root), as [`Ltl6::up_all`].
    #[inline(always)]
    pub(super) fn down_all<const C: usize, const FOOT: bool, const KNEE: bool>(&self, x: &mut [[f64; C]; 6]) {
        self.down_cols::<0, C, FOOT, KNEE>(x);
        self.down_cols::<1, C, FOOT, KNEE>(x);
        self.down_cols::<2, C, FOOT, KNEE>(x);
        self.down_cols::<3, C, FOOT, KNEE>(x);
        self.down_cols::<4, C, FOOT, KNEE>(x);
        self.down_cols::<5, C, FOOT, KNEE>(x);
    }

    /// Whether coordinate `i` is held (`q1` if `FOOT`, `q5` if `KNEE`).
    #[inline(always)]
    const fn held<const FOOT: bool, const KNEE: bool>(i: usize) -> bool {
        (FOOT && i == 0) || (KNEE && i == 4)
    }

    /// [`Ltl6::up`] on `C` columns, those of the bit mask `zero` (zero in row `K`) left out.
    #[inline(always)]
    fn up_cols<const K: usize, const C: usize, const FOOT: bool, const KNEE: bool>(
        &self,
        x: &mut [[f64; C]; 6],
        zero: u8,
    ) {
        if Self::held::<FOOT, KNEE>(K) {
            return;
        }
        let skip = |c: usize| (zero >> c) & 1 == 1;
        let xk: [f64; C] = std::array::from_fn(|c| if skip(c) { x[K][c] } else { x[K][c] * self.inv[K] });
        x[K] = xk;
        for &i in const { ANCESTORS[K] } {
            if !Self::held::<FOOT, KNEE>(i) {
                for c in 0..C {
                    if !skip(c) {
                        x[i][c] -= self.l[K][i] * xk[c];
                    }
                }
            }
        }
    }

    /// [`Ltl6::down`] on `C` columns.
    #[inline(always)]
    fn down_cols<const K: usize, const C: usize, const FOOT: bool, const KNEE: bool>(&self, x: &mut [[f64; C]; 6]) {
        if Self::held::<FOOT, KNEE>(K) {
            return;
        }
        let mut xk = x[K];
        for &j in const { ANCESTORS[K] } {
            if !Self::held::<FOOT, KNEE>(j) {
                for c in 0..C {
                    xk[c] -= self.l[K][j] * x[j][c];
                }
            }
        }
        x[K] = xk.map(|v| v * self.inv[K]);
    }

    /// Row `K` of `L^T y = b`: `y_K`, and its share taken off the ancestors' right-hand sides.
    #[inline(always)]
    fn up<const K: usize>(&self, x: &mut [f64; 6]) {
        x[K] *= self.inv[K];
        for &i in const { ANCESTORS[K] } {
            x[i] -= self.l[K][i] * x[K];
        }
    }

    /// Row `K` of `L x = y` (the ancestors' `x` known).
    #[inline(always)]
    fn down<const K: usize>(&self, x: &mut [f64; 6]) {
        for &j in const { ANCESTORS[K] } {
            x[K] -= self.l[K][j] * x[j];
        }
        x[K] *= self.inv[K];
    }
}

/// Solves `A x = b` for a symmetric positive definite 6x6 `A` with the sparsity of the kinematic
/// tree (a mass matrix, possibly with held rows and columns replaced by the identity; only the
/// lower triangle is read); `None` if `A` is not positive definite.
pub fn tree_solve6(a: &[[f64; 6]; 6], b: &[f64; 6]) -> Option<[f64; 6]> {
    let mut f = Ltl6 { l: *a, inv: [0.0; 6] };
    f.factor::<false, false>().then(|| f.solve(b))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{dot6, Model};
    use crate::params::Params;

    #[test]
    fn tree_solve_solves_and_rejects_indefinite_matrices() {
        let m = Model::new(&Params::default());
        let q = [3.0, -1.4, 0.1, -3.6, -0.3, 1.4];
        let b = [0.3, -1.0, 2.0, 0.5, -0.7, 1.1];
        let a = m.mass_matrix(&q);
        for held in [[false; 6], [true, false, false, false, true, false]] {
            let mut am = a;
            mask_held(&mut am, |i| held[i]);
            let bm: [f64; 6] = std::array::from_fn(|i| if held[i] { 0.0 } else { b[i] });
            let x = tree_solve6(&am, &bm).unwrap();
            for i in 0..6 {
                let r = dot6(&am[i], &x) - bm[i];
                assert!(r.abs() < 1e-13, "row {i}: residual {r}");
                if held[i] {
                    assert_eq!(x[i], 0.0);
                }
            }
        }
        let mut bad = a;
        bad[5][5] = -1.0;
        assert!(tree_solve6(&bad, &b).is_none());
        bad[5][5] = f64::NAN;
        assert!(tree_solve6(&bad, &b).is_none());
    }
}
