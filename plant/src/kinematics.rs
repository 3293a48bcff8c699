//! Planar kinematics in the stance frame: origin at the stance toe, Y along the ground (walking
//! direction, downhill), Z normal to it.
//!
//! Absolute segment angles `th = S q` (measured from +Y):
//! `th1 = q1` (stance foot, toe->heel), `th2 = th1 + q2` (stance leg, ankle->hip),
//! `th3 = th2 + q3` (torso, hip->top), `th4 = th2 + q4` (swing thigh, hip->knee),
//! `th5 = th4 + q5` (swing shank, knee->ankle), `th6 = th5 + q6` (swing foot, heel->toe).
//! Every body point is `p = sum_j a_j e(th_j)` with constant coefficients `a_j` and
//! `e(th) = (cos th, sin th)`, which makes positions, velocities and accelerations cheap.

use crate::params::Params;

/// Unit vector of an absolute angle, (Y, Z): the `e(th)` of the module documentation.
#[inline]
pub fn unit_vector(th: f64) -> [f64; 2] {
    [th.cos(), th.sin()]
}

/// Absolute angles (or rates, or accelerations: the map is linear) `S q`.
#[inline]
pub fn abs_angles(q: &[f64; 6]) -> [f64; 6] {
    let t2 = q[0] + q[1];
    let t4 = t2 + q[3];
    let t5 = t4 + q[4];
    [q[0], t2, t2 + q[2], t4, t5, t5 + q[5]]
}

/// Relative coordinates from absolute angles, `S^-1 th`.
#[inline]
pub fn rel_angles(th: &[f64; 6]) -> [f64; 6] {
    [th[0], th[1] - th[0], th[2] - th[1], th[3] - th[1], th[4] - th[3], th[5] - th[4]]
}

/// `S^T v`: generalised forces on `q` from generalised forces on the absolute angles.
#[inline]
pub fn st_mul(v: &[f64; 6]) -> [f64; 6] {
    let f6 = v[5];
    let f5 = v[4] + f6;
    let f4 = v[3] + f5;
    let f3 = v[2];
    let f2 = v[1] + f3 + f4;
    [v[0] + f2, f2, f3, f4, f5, f6]
}

/// The kinematic tree: `th_k = th_PARENT[k] + q_k` for `k >= 1` (segment 0, the stance foot, is
/// the root; the torso and the swing thigh both hang from the stance leg at the hip).
pub const PARENT: [usize; 6] = [0, 0, 1, 1, 3, 4];

/// The ancestors of each segment, parent first.
pub const ANCESTORS: [&[usize]; 6] = [&[], &[0], &[1, 0], &[1, 0], &[3, 1, 0], &[4, 3, 1, 0]];

/// `S^T X S` in place for a symmetric `X` in absolute coordinates given by its lower triangle
/// (`x[a][b]`, `b <= a`; the upper triangle is neither read nor written). `S^T = A_1 ... A_5` with
/// `A_k = I + e_p e_k^T`, `p = PARENT[k]` (adds row `k` into row `p`), so `S^T X S` is
/// `X <- A_k X A_k^T` for `k = 5, ..., 1`.
#[inline(always)]
pub fn st_x_s_lower(x: &mut [[f64; 6]; 6]) {
    st_x_s_step::<5>(x);
    st_x_s_step::<4>(x);
    st_x_s_step::<3>(x);
    st_x_s_step::<2>(x);
    st_x_s_step::<1>(x);
}

/// `X <- A_K X A_K^T` of [`st_x_s_lower`] (one function per segment: constant indices).
#[inline(always)]
fn st_x_s_step<const K: usize>(x: &mut [[f64; 6]; 6]) {
    let p = const { PARENT[K] };
    x[p][p] += 2.0 * x[K][p] + x[K][K];
    for b in 0..p {
        x[p][b] += x[K][b];
    }
    for a in p + 1..6 {
        x[a][p] += if a < K { x[K][a] } else { x[a][K] };
    }
}

/// `S^T X S` for a 6x6 matrix in absolute coordinates.
#[inline]
pub fn st_x_s(x: &[[f64; 6]; 6]) -> [[f64; 6]; 6] {
    // columns: X S
    let mut xs = [[0.0; 6]; 6];
    for i in 0..6 {
        let r = &x[i];
        let c5 = r[5];
        let c4 = r[4] + c5;
        let c3 = r[3] + c4;
        let c2 = r[2];
        let c1 = r[1] + c2 + c3;
        xs[i] = [r[0] + c1, c1, c2, c3, c4, c5];
    }
    // rows: S^T (X S)
    let mut out = [[0.0; 6]; 6];
    for j in 0..6 {
        let col = [xs[0][j], xs[1][j], xs[2][j], xs[3][j], xs[4][j], xs[5][j]];
        let r = st_mul(&col);
        for i in 0..6 {
            out[i][j] = r[i];
        }
    }
    out
}

/// Named body points.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BodyPoint {
    StanceToe,
    /// Stance heel = stance ankle.
    StanceHeel,
    Hip,
    TorsoTop,
    SwingKnee,
    /// Swing heel = swing ankle.
    SwingHeel,
    SwingToe,
    /// Centre of mass of segment `k` (0..6).
    Com(usize),
}

impl BodyPoint {
    pub const JOINTS: [BodyPoint; 7] = [
        BodyPoint::StanceToe,
        BodyPoint::StanceHeel,
        BodyPoint::Hip,
        BodyPoint::TorsoTop,
        BodyPoint::SwingKnee,
        BodyPoint::SwingHeel,
        BodyPoint::SwingToe,
    ];
}

/// Coefficients `a_j` of a body point, `p = sum_j a_j e(th_j)`.
pub fn coeffs(p: &Params, bp: BodyPoint) -> [f64; 6] {
    let l = &p.l;
    match bp {
        BodyPoint::StanceToe => [0.0; 6],
        BodyPoint::StanceHeel => [l[0], 0.0, 0.0, 0.0, 0.0, 0.0],
        BodyPoint::Hip => [l[0], l[1], 0.0, 0.0, 0.0, 0.0],
        BodyPoint::TorsoTop => [l[0], l[1], l[2], 0.0, 0.0, 0.0],
        BodyPoint::SwingKnee => [l[0], l[1], 0.0, l[3], 0.0, 0.0],
        BodyPoint::SwingHeel => [l[0], l[1], 0.0, l[3], l[4], 0.0],
        BodyPoint::SwingToe => [l[0], l[1], 0.0, l[3], l[4], l[5]],
        BodyPoint::Com(k) => com_coeffs(p)[k.min(5)],
    }
}

/// Coefficients of the six segment COMs (rows: segment).
pub fn com_coeffs(p: &Params) -> [[f64; 6]; 6] {
    let (l, c) = (&p.l, &p.c);
    [
        [c[0], 0.0, 0.0, 0.0, 0.0, 0.0],
        [l[0], l[1] - c[1], 0.0, 0.0, 0.0, 0.0],
        [l[0], l[1], c[2], 0.0, 0.0, 0.0],
        [l[0], l[1], 0.0, c[3], 0.0, 0.0],
        [l[0], l[1], 0.0, l[3], c[4], 0.0],
        [l[0], l[1], 0.0, l[3], l[4], c[5]],
    ]
}

/// Sines and cosines of the absolute angles.
#[derive(Clone, Copy, Debug, Default)]
pub struct Trig {
    pub c: [f64; 6],
    pub s: [f64; 6],
}

/// Spacing of the table of [`Trig::new`], rad (a power of two: the grid points are exact).
const GRID: f64 = 1.0 / 16.0;
/// Entries of the table: the grid points `k GRID`, `-256 <= k < 256`, at index `k mod 512`.
const GRID_LEN: usize = 512;
/// Largest `|k|` that [`Trig::new`] looks up (angles within 16 rad).
const GRID_K: f64 = 255.0;

/// `(cos, sin)` of the grid points, by `sin_cos`, built on first use.
fn grid_table() -> &'static [[f64; 2]; GRID_LEN] {
    static TABLE: std::sync::OnceLock<[[f64; 2]; GRID_LEN]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = [[0.0; 2]; GRID_LEN];
        for k in -(GRID_LEN as i32 / 2)..GRID_LEN as i32 / 2 {
            let (s, c) = (k as f64 * GRID).sin_cos();
            t[k.rem_euclid(GRID_LEN as i32) as usize] = [c, s];
        }
        t
    })
}

impl Trig {
    /// The sines and cosines of `th`: those of the nearest grid point `k / 16` (a table made by
    /// `sin_cos`) turned by the remainder `x = th - k / 16`, `|x| <= 1/32`, by the angle-addition
    /// formulas with the Taylor series of `sin x` and `cos x - 1`. At `|x| <= 1/32` the truncated
    /// series are exact to far below one ulp (remainders `x^9 / 9!` and `x^10 / 10!`, below 1e-19),
    /// so the result differs from `sin_cos` by rounding only (a few ulp, test
    /// `trig_equals_sin_cos_to_rounding`), at about a third of the cost. If an angle is beyond
    /// the table (`|th| > 15.9` rad), all six come from `sin_cos`. A pure function of `th`: the
    /// dynamics at a state do not depend on how it was reached.
    #[inline]
    pub fn new(th: &[f64; 6]) -> Self {
        // the nearest grid points: adding 1.5 * 2^52 rounds to an integer, held in the low bits
        const ROUND: f64 = 6755399441055744.0;
        let mut r = [0.0; 6];
        let mut k = [0.0; 6];
        for j in 0..6 {
            r[j] = th[j] * (1.0 / GRID) + ROUND;
            k[j] = r[j] - ROUND;
        }
        if !k.iter().all(|k| k.abs() <= GRID_K) {
            return Trig::exact(th);
        }
        let table = grid_table();
        let (mut c0, mut s0) = ([0.0; 6], [0.0; 6]);
        for j in 0..6 {
            // the low bits of `r` are `k` in two's complement
            [c0[j], s0[j]] = table[r[j].to_bits() as usize % GRID_LEN];
        }
        let mut t = Trig::default();
        for j in 0..6 {
            let x = th[j] - k[j] * GRID;
            let x2 = x * x;
            // sin x = x + x^3 (-1/6 + x^2 (1/120 - x^2/5040)),
            // cos x - 1 = x^2 (-1/2 + x^2 (1/24 + x^2 (-1/720 + x^2/40320)))
            let sx = x + x * x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0)));
            let cm1 = x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40320.0))));
            // (c0 + c0 cm1 - s0 sx, s0 + s0 cm1 + c0 sx): the increments added last keep the ulp
            t.c[j] = c0[j] + (c0[j] * cm1 - s0[j] * sx);
            t.s[j] = s0[j] + (s0[j] * cm1 + c0[j] * sx);
        }
        t
    }

    /// By `sin_cos` (angles beyond the table of [`Trig::new`]).
    #[cold]
    fn exact(th: &[f64; 6]) -> Self {
        let mut t = Trig::default();
        for j in 0..6 {
            (t.s[j], t.c[j]) = th[j].sin_cos();
        }
        t
    }

    pub fn from_q(q: &[f64; 6]) -> Self {
        Trig::new(&abs_angles(q))
    }
}

#[inline]
pub fn point_pos(a: &[f64; 6], t: &Trig) -> [f64; 2] {
    let mut p = [0.0; 2];
    for j in 0..6 {
        p[0] += a[j] * t.c[j];
        p[1] += a[j] * t.s[j];
    }
    p
}

#[inline]
pub fn point_vel(a: &[f64; 6], t: &Trig, thd: &[f64; 6]) -> [f64; 2] {
    let mut v = [0.0; 2];
    for j in 0..6 {
        let w = a[j] * thd[j];
        v[0] -= w * t.s[j];
        v[1] += w * t.c[j];
    }
    v
}

#[inline]
pub fn point_acc(a: &[f64; 6], t: &Trig, thd: &[f64; 6], thdd: &[f64; 6]) -> [f64; 2] {
    let mut acc = [0.0; 2];
    for j in 0..6 {
        let w2 = a[j] * thd[j] * thd[j];
        let al = a[j] * thdd[j];
        acc[0] += -al * t.s[j] - w2 * t.c[j];
        acc[1] += al * t.c[j] - w2 * t.s[j];
    }
    acc
}

/// Position of a body point in the stance frame.
pub fn position(p: &Params, q: &[f64; 6], bp: BodyPoint) -> [f64; 2] {
    point_pos(&coeffs(p, bp), &Trig::from_q(q))
}

/// Velocity of a body point in the stance frame (stance toe fixed).
pub fn velocity(p: &Params, q: &[f64; 6], qd: &[f64; 6], bp: BodyPoint) -> [f64; 2] {
    point_vel(&coeffs(p, bp), &Trig::from_q(q), &abs_angles(qd))
}

/// Acceleration of a body point in the stance frame (stance toe fixed).
pub fn acceleration(p: &Params, q: &[f64; 6], qd: &[f64; 6], qdd: &[f64; 6], bp: BodyPoint) -> [f64; 2] {
    point_acc(&coeffs(p, bp), &Trig::from_q(q), &abs_angles(qd), &abs_angles(qdd))
}

/// Whole-body centre of mass in the stance frame.
pub fn com(p: &Params, q: &[f64; 6]) -> [f64; 2] {
    let t = Trig::from_q(q);
    let cc = com_coeffs(p);
    let mut r = [0.0; 2];
    for k in 0..6 {
        let pk = point_pos(&cc[k], &t);
        r[0] += p.m[k] * pk[0];
        r[1] += p.m[k] * pk[1];
    }
    let mt = p.total_mass();
    [r[0] / mt, r[1] / mt]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn s_maps_are_consistent() {
        let q = [3.0, -1.2, 0.3, -3.5, -0.2, 1.9];
        let th = abs_angles(&q);
        let back = rel_angles(&th);
        for i in 0..6 {
            assert!((back[i] - q[i]).abs() < 1e-15);
        }
        // S^T v == explicit transpose product
        let v = [0.3, -1.0, 2.0, 0.5, -0.7, 1.1];
        let stv = st_mul(&v);
        // S as explicit matrix
        let mut s = [[0.0; 6]; 6];
        for k in 0..6 {
            let mut ek = [0.0; 6];
            ek[k] = 1.0;
            let col = abs_angles(&ek);
            for i in 0..6 {
                s[i][k] = col[i];
            }
        }
        for a in 0..6 {
            let mut acc = 0.0;
            for i in 0..6 {
                acc += s[i][a] * v[i];
            }
            assert!((acc - stv[a]).abs() < 1e-15);
        }
        let mut x = [[0.0; 6]; 6];
        for i in 0..6 {
            for j in 0..6 {
                x[i][j] = (i * 7 + j * 3) as f64 * 0.1 - 1.0;
            }
        }
        let y = st_x_s(&x);
        // the in-place lower-triangle form on the symmetric part of x
        let mut sym = [[0.0; 6]; 6];
        for i in 0..6 {
            for j in 0..6 {
                sym[i][j] = 0.5 * (x[i][j] + x[j][i]);
            }
        }
        let ys = st_x_s(&sym);
        let mut low = sym;
        for i in 0..6 {
            for j in i + 1..6 {
                low[i][j] = f64::NAN; // not read
            }
        }
        st_x_s_lower(&mut low);
        for a in 0..6 {
            for b in 0..=a {
                assert!((low[a][b] - ys[a][b]).abs() < 1e-12, "{a} {b}");
            }
            for b in a + 1..6 {
                assert!(low[a][b].is_nan(), "not written");
            }
        }
        // the tree: abs_angles is th_k = th_parent + q_k, and ANCESTORS follows PARENT
        let th = abs_angles(&q);
        for k in 1..6 {
            assert_eq!(th[k], th[PARENT[k]] + q[k]);
            let mut chain = vec![];
            let mut i = k;
            while i != 0 {
                i = PARENT[i];
                chain.push(i);
            }
            assert_eq!(ANCESTORS[k], &chain[..]);
        }
        for a in 0..6 {
            for b in 0..6 {
                let mut acc = 0.0;
                for i in 0..6 {
                    for j in 0..6 {
                        acc += s[i][a] * x[i][j] * s[j][b];
                    }
                }
                assert!((acc - y[a][b]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn trig_equals_sin_cos_to_rounding() {
        // angles over the table's range and beyond it, the remainders up to their limit 1/32
        // (the grid midpoints) and tiny ones
        let mut worst: f64 = 0.0;
        let mut seed = 0x9e3779b97f4a7c15u64;
        let mut unit = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut beyond = 0;
        for k in 0..20_000 {
            let mut th = [0.0; 6];
            for j in 0..6 {
                th[j] = match k % 4 {
                    0 => 40.0 * unit() - 20.0,
                    1 => ((32.0 * unit() - 16.0) * 16.0).round() / 16.0 + (unit() - 0.5) * (1.0 / 16.0),
                    2 => ((32.0 * unit() - 16.0) * 16.0).round() / 16.0 + 1e-12 * (unit() - 0.5),
                    _ => 1e-9 * (unit() - 0.5),
                };
            }
            let t = Trig::new(&th);
            for j in 0..6 {
                let (s, c) = th[j].sin_cos();
                if th[j].abs() > 16.0 {
                    beyond += 1;
                    assert_eq!((t.s[j], t.c[j]), (s, c), "sin_cos beyond the table");
                }
                worst = worst.max((t.c[j] - c).abs()).max((t.s[j] - s).abs());
                if k % 4 == 3 {
                    // small angles: the sine to rounding relative to itself
                    assert!((t.s[j] - s).abs() <= f64::EPSILON * s.abs(), "{} vs {s}", t.s[j]);
                }
            }
        }
        assert!(beyond > 1000);
        // sin_cos itself is within an ulp; the addition formula adds a few roundings
        assert!(worst <= 4.0 * f64::EPSILON, "worst difference {worst:e}");
        assert!(worst > 0.0, "the comparison must see rounding differences");
        // non-finite angles give NaN as sin_cos does
        let t = Trig::new(&[f64::NAN, f64::INFINITY, -f64::INFINITY, 0.0, 0.0, 0.0]);
        assert!(t.c[..3].iter().chain(&t.s[..3]).all(|v| v.is_nan()));
    }

    #[test]
    fn standing_pose_geometry() {
        let p = Params::default();
        // flat foot, vertical stance leg and torso
        let q = [
            std::f64::consts::PI,
            -std::f64::consts::FRAC_PI_2,
            0.0,
            -std::f64::consts::PI,
            0.0,
            std::f64::consts::FRAC_PI_2,
        ];
        let hip = position(&p, &q, BodyPoint::Hip);
        assert!((hip[0] + 0.1).abs() < 1e-12 && (hip[1] - 0.8).abs() < 1e-12);
        let heel = position(&p, &q, BodyPoint::SwingHeel);
        assert!((heel[0] + 0.1).abs() < 1e-12 && heel[1].abs() < 1e-12);
        let toe = position(&p, &q, BodyPoint::SwingToe);
        assert!(toe[0].abs() < 1e-12 && toe[1].abs() < 1e-12);
        let top = position(&p, &q, BodyPoint::TorsoTop);
        assert!((top[1] - 1.425).abs() < 1e-12);
    }
}
