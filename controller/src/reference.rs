//! The 5th-order polynomial reference of the hybrid controller (paper section 3.2).
//!
//! When the robot leaves the limit cycle's basin, the H-infinity controller tracks, per joint, a
//! quintic from the state where it left (`q0, qd0, qdd0` at `t0`) to the limit cycle's knee-strike
//! pose (`q1, qd1, qdd1` at `t1`), with `t1 - t0` the time the limit cycle still needs to reach the
//! knee strike. The boundary conditions are positions, velocities and accelerations at both ends
//! (the minimum-jerk family); the rest-to-rest case is `q0 + (q1 - q0)(10 s^3 - 15 s^4 + 6 s^5)`.
//!
//! **Outside `[t0, t1]`** ([`AfterEnd`]): the default, [`AfterEnd::ContinueVelocity`], continues
//! linearly with the end velocity, `q = q1 + qd1 (t - t1)`, `qd = qd1`, `qdd = 0` (and before `t0`
//! backwards with `qd0`). Reason: the knee-strike pose has `q5 = 0` and the limit cycle reaches it
//! with `q5' > 0`; holding it with zero velocity would brake the knee just before the strike that
//! ends the H-infinity phase, while continuing keeps driving it through. (The acceleration jumps
//! from `qdd1` to 0 at `t1`; position and velocity are continuous.) [`AfterEnd::Hold`] holds the
//! end (start) position with zero velocity and acceleration instead (velocity jumps if `qd1 != 0`).

/// What the reference does outside `[t0, t1]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum AfterEnd {
    /// `q = q1 + qd1 (t - t1)`, `qd = qd1`, `qdd = 0` after `t1` (mirror before `t0`). Default.
    #[default]
    ContinueVelocity,
    /// `q = q1`, `qd = qdd = 0` after `t1` (`q0` before `t0`).
    Hold,
}

/// A boundary state `(q, qd, qdd)` of one joint.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Boundary {
    pub q: f64,
    pub qd: f64,
    pub qdd: f64,
}

impl Boundary {
    pub fn new(q: f64, qd: f64, qdd: f64) -> Self {
        Boundary { q, qd, qdd }
    }
}

/// Rejected reference (non-finite input, or `t1 <= t0`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceError(pub &'static str);

impl std::fmt::Display for ReferenceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.0)
    }
}

impl std::error::Error for ReferenceError {}

/// One joint's quintic. Stored in normalised time `s = (t - t0)/T`, `T = t1 - t0`:
/// `q = sum_k a_k s^k`, `qd = p'(s)/T`, `qdd = p''(s)/T^2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quintic {
    pub t0: f64,
    pub t1: f64,
    /// Coefficients in normalised time `s` (used for `s <= 1/2`).
    pub a: [f64; 6],
    /// The same polynomial in `r = 1 - s` (used for `s > 1/2`), so that both ends' boundary
    /// conditions are met to rounding, whatever `T`.
    pub b: [f64; 6],
    pub start: Boundary,
    pub end: Boundary,
    pub after: AfterEnd,
}

impl Quintic {
    pub fn new(t0: f64, t1: f64, start: Boundary, end: Boundary, after: AfterEnd) -> Result<Quintic, ReferenceError> {
        let all = [t0, t1, start.q, start.qd, start.qdd, end.q, end.qd, end.qdd];
        if all.iter().any(|v| !v.is_finite()) {
            return Err(ReferenceError("reference: non-finite time or boundary value"));
        }
        if t1 <= t0 {
            return Err(ReferenceError("reference: t1 must be greater than t0"));
        }
        let tt = t1 - t0;
        let (v0, v1) = (start.qd * tt, end.qd * tt);
        let (a0, a1) = (start.qdd * tt * tt, end.qdd * tt * tt);
        // p(s) from (q0, V0, A0) at s = 0 to (q1, V1, A1) at s = 1; P(r) = p(1 - r) runs from
        // (q1, -V1, A1) to (q0, -V0, A0).
        let a = normalised_coeffs(start.q, v0, a0, end.q, v1, a1);
        let b = normalised_coeffs(end.q, -v1, a1, start.q, -v0, a0);
        Ok(Quintic { t0, t1, a, b, start, end, after })
    }

    pub fn duration(&self) -> f64 {
        self.t1 - self.t0
    }

    /// `(q, qd, qdd)` at time `t` (clamped outside `[t0, t1]` per [`AfterEnd`]).
    pub fn eval(&self, t: f64) -> (f64, f64, f64) {
        if t > self.t1 {
            return match self.after {
                AfterEnd::ContinueVelocity => (self.end.q + self.end.qd * (t - self.t1), self.end.qd, 0.0),
                AfterEnd::Hold => (self.end.q, 0.0, 0.0),
            };
        }
        if t < self.t0 {
            return match self.after {
                AfterEnd::ContinueVelocity => (self.start.q + self.start.qd * (t - self.t0), self.start.qd, 0.0),
                AfterEnd::Hold => (self.start.q, 0.0, 0.0),
            };
        }
        let tt = self.duration();
        let s = (t - self.t0) / tt;
        if s <= 0.5 {
            let (q, dq, ddq) = horner(&self.a, s);
            (q, dq / tt, ddq / (tt * tt))
        } else {
            let r = (self.t1 - t) / tt;
            let (q, dq, ddq) = horner(&self.b, r);
            (q, -dq / tt, ddq / (tt * tt))
        }
    }
}

/// Quintic on `[0, 1]` with value, slope, curvature `(p0, v0, a0)` at 0 and `(p1, v1, a1)` at 1.
fn normalised_coeffs(p0: f64, v0: f64, a0: f64, p1: f64, v1: f64, a1: f64) -> [f64; 6] {
    let h = p1 - p0;
    [
        p0,
        v0,
        0.5 * a0,
        0.5 * (20.0 * h - (8.0 * v1 + 12.0 * v0) - (3.0 * a0 - a1)),
        0.5 * (-30.0 * h + (14.0 * v1 + 16.0 * v0) + (3.0 * a0 - 2.0 * a1)),
        0.5 * (12.0 * h - 6.0 * (v1 + v0) + (a1 - a0)),
    ]
}

/// `(p, p', p'')` at `s`.
fn horner(a: &[f64; 6], s: f64) -> (f64, f64, f64) {
    let q = a[0] + s * (a[1] + s * (a[2] + s * (a[3] + s * (a[4] + s * a[5]))));
    let dq = a[1] + s * (2.0 * a[2] + s * (3.0 * a[3] + s * (4.0 * a[4] + s * 5.0 * a[5])));
    let ddq = 2.0 * a[2] + s * (6.0 * a[3] + s * (12.0 * a[4] + s * 20.0 * a[5]));
    (q, dq, ddq)
}

/// Reference values of `N` joints at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefPoint<const N: usize> {
    pub q: [f64; N],
    pub qd: [f64; N],
    pub qdd: [f64; N],
}

/// Quintics for `N` joints on a common interval `[t0, t1]`. For the biped use `N = 6` with the
/// plant's ordering (entry 0 = `q1`): the LPV functions take full 6-vectors, ignore entry 0 for
/// tracking, and use it for scheduling in the toe phase (`crate::lpv::a_of_rho`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuinticTrajectory<const N: usize> {
    pub joints: [Quintic; N],
}

impl<const N: usize> QuinticTrajectory<N> {
    /// From `(q0, qd0, qdd0)` at `t0` to `(q1, qd1, qdd1)` at `t1`, per joint.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        t0: f64,
        t1: f64,
        q0: &[f64; N],
        qd0: &[f64; N],
        qdd0: &[f64; N],
        q1: &[f64; N],
        qd1: &[f64; N],
        qdd1: &[f64; N],
        after: AfterEnd,
    ) -> Result<Self, ReferenceError> {
        let mut joints = [Quintic::new(0.0, 1.0, Boundary::default(), Boundary::default(), after)?; N];
        for i in 0..N {
            joints[i] = Quintic::new(
                t0,
                t1,
                Boundary::new(q0[i], qd0[i], qdd0[i]),
                Boundary::new(q1[i], qd1[i], qdd1[i]),
                after,
            )?;
        }
        Ok(QuinticTrajectory { joints })
    }

    pub fn t0(&self) -> f64 {
        self.joints.first().map_or(0.0, |j| j.t0)
    }

    pub fn t1(&self) -> f64 {
        self.joints.first().map_or(0.0, |j| j.t1)
    }

    pub fn eval(&self, t: f64) -> RefPoint<N> {
        let mut p = RefPoint { q: [0.0; N], qd: [0.0; N], qdd: [0.0; N] };
        for i in 0..N {
            let (q, qd, qdd) = self.joints[i].eval(t);
            p.q[i] = q;
            p.qd[i] = qd;
            p.qdd[i] = qdd;
        }
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(state: &mut u64) -> f64 {
        *state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    fn random_quintic(st: &mut u64, after: AfterEnd) -> Quintic {
        let t0 = 3.0 * lcg(st);
        let t1 = t0 + 0.05 + 1.5 * (lcg(st) + 1.0);
        let b0 = Boundary::new(3.0 * lcg(st), 2.0 * lcg(st), 5.0 * lcg(st));
        let b1 = Boundary::new(3.0 * lcg(st), 2.0 * lcg(st), 5.0 * lcg(st));
        Quintic::new(t0, t1, b0, b1, after).unwrap()
    }

    #[test]
    fn boundary_conditions_hold_to_1e_12() {
        let mut st = 1u64;
        for _ in 0..500 {
            let p = random_quintic(&mut st, AfterEnd::ContinueVelocity);
            let (q, qd, qdd) = p.eval(p.t0);
            assert!(
                (q - p.start.q).abs() < 1e-12 && (qd - p.start.qd).abs() < 1e-12 && (qdd - p.start.qdd).abs() < 1e-12,
                "start {p:?}"
            );
            let (q, qd, qdd) = p.eval(p.t1);
            assert!(
                (q - p.end.q).abs() < 1e-12 && (qd - p.end.qd).abs() < 1e-12 && (qdd - p.end.qdd).abs() < 1e-12,
                "end {p:?}"
            );
            // both representations agree where they meet (s = 1/2)
            let (qa, qda, qdda) = horner(&p.a, 0.5);
            let (qb, qdb, qddb) = horner(&p.b, 0.5);
            assert!(
                (qa - qb).abs() < 1e-12 && (qda + qdb).abs() < 1e-12 && (qdda - qddb).abs() < 1e-11,
                "s = 1/2: {} {} {}",
                qa - qb,
                qda + qdb,
                qdda - qddb
            );
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let mut st = 77u64;
        for _ in 0..200 {
            let p = random_quintic(&mut st, AfterEnd::ContinueVelocity);
            let tt = p.duration();
            let h = 1e-5 * tt;
            for k in 1..20 {
                let t = p.t0 + tt * k as f64 / 20.0;
                let (_, qd, qdd) = p.eval(t);
                let (qp, qdp, _) = p.eval(t + h);
                let (qm, qdm, _) = p.eval(t - h);
                let fd1 = (qp - qm) / (2.0 * h);
                let fd2 = (qdp - qdm) / (2.0 * h);
                let s1 = 1.0 + qd.abs() + 10.0 / tt;
                let s2 = 1.0 + qdd.abs() + 10.0 / (tt * tt);
                assert!((fd1 - qd).abs() < 1e-6 * s1, "qd {qd} fd {fd1}");
                assert!((fd2 - qdd).abs() < 1e-6 * s2, "qdd {qdd} fd {fd2}");
            }
        }
    }

    #[test]
    fn rest_to_rest_is_the_symmetric_minimum_jerk_profile() {
        let p =
            Quintic::new(2.0, 4.0, Boundary::new(1.0, 0.0, 0.0), Boundary::new(3.0, 0.0, 0.0), AfterEnd::Hold).unwrap();
        assert_eq!(p.a, [1.0, 0.0, 0.0, 20.0, -30.0, 12.0]);
        assert_eq!(p.b, [3.0, 0.0, 0.0, -20.0, 30.0, -12.0]);
        let (q, qd, qdd) = p.eval(3.0);
        assert!((q - 2.0).abs() < 1e-15);
        assert!((qd - 15.0 / 8.0).abs() < 1e-15); // h/T * 15/8
        assert!(qdd.abs() < 1e-14);
        for k in 0..=40 {
            let s = k as f64 / 40.0;
            let (qa, qda, qdda) = p.eval(2.0 + 2.0 * s);
            let (qb, qdb, qddb) = p.eval(4.0 - 2.0 * s);
            assert!((qa + qb - 4.0).abs() < 1e-14, "point symmetry about the midpoint");
            assert!((qda - qdb).abs() < 1e-13);
            assert!((qdda + qddb).abs() < 1e-13);
            let mj = 1.0 + 2.0 * (10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5));
            assert!((qa - mj).abs() < 1e-14);
        }
    }

    #[test]
    fn clamping_outside_the_interval() {
        let b0 = Boundary::new(0.2, -0.5, 1.0);
        let b1 = Boundary::new(-0.4, 0.9, -2.0);
        let c = Quintic::new(0.0, 0.5, b0, b1, AfterEnd::ContinueVelocity).unwrap();
        let close = |a: (f64, f64, f64), b: (f64, f64, f64)| {
            (a.0 - b.0).abs() < 1e-15 && (a.1 - b.1).abs() < 1e-15 && (a.2 - b.2).abs() < 1e-15
        };
        assert!(close(c.eval(0.7), (-0.4 + 0.9 * 0.2, 0.9, 0.0)), "{:?}", c.eval(0.7));
        assert!(close(c.eval(-0.1), (0.2 + 0.5 * 0.1, -0.5, 0.0)), "{:?}", c.eval(-0.1));
        // position and velocity continuous at t1
        let (qa, qda, _) = c.eval(0.5);
        let (qb, qdb, _) = c.eval(0.5 + 1e-12);
        assert!((qa - qb).abs() < 1e-11 && (qda - qdb).abs() < 1e-10);
        let h = Quintic::new(0.0, 0.5, b0, b1, AfterEnd::Hold).unwrap();
        assert_eq!(h.eval(10.0), (-0.4, 0.0, 0.0));
        assert_eq!(h.eval(-1.0), (0.2, 0.0, 0.0));
        assert_eq!(AfterEnd::default(), AfterEnd::ContinueVelocity);
    }

    #[test]
    fn invalid_references_are_rejected() {
        let b = Boundary::default();
        assert!(Quintic::new(1.0, 1.0, b, b, AfterEnd::Hold).is_err());
        assert!(Quintic::new(1.0, 0.5, b, b, AfterEnd::Hold).is_err());
        assert!(Quintic::new(0.0, 1.0, Boundary::new(f64::NAN, 0.0, 0.0), b, AfterEnd::Hold).is_err());
        assert!(Quintic::new(0.0, f64::INFINITY, b, b, AfterEnd::Hold).is_err());
    }

    #[test]
    fn trajectory_evaluates_every_joint() {
        let q0 = [3.1, -1.3, -0.6, -3.68, -0.3, 2.14];
        let q1 = [3.13, -1.0, 0.1, -3.3, 0.0, 1.6];
        let qd1 = [0.1, -0.9, 1.0, 0.3, 0.8, -0.7];
        let z = [0.0; 6];
        let tr = QuinticTrajectory::new(0.2, 1.1, &q0, &z, &z, &q1, &qd1, &z, AfterEnd::ContinueVelocity).unwrap();
        assert_eq!((tr.t0(), tr.t1()), (0.2, 1.1));
        let p0 = tr.eval(0.2);
        let p1 = tr.eval(1.1);
        for i in 0..6 {
            assert!((p0.q[i] - q0[i]).abs() < 1e-12 && p0.qd[i].abs() < 1e-12 && p0.qdd[i].abs() < 1e-12);
            assert!((p1.q[i] - q1[i]).abs() < 1e-12 && (p1.qd[i] - qd1[i]).abs() < 1e-12 && p1.qdd[i].abs() < 1e-11);
            assert_eq!(tr.eval(0.6).q[i], tr.joints[i].eval(0.6).0);
        }
        assert!(QuinticTrajectory::new(1.0, 1.0, &q0, &z, &z, &q1, &qd1, &z, AfterEnd::Hold).is_err());
    }
}
