//! Poincare return map and limit-cycle search (generic: no FMI, no controller).
//!
//! # The section
//! The section is "just after a ground collision and the relabelling". There the plant's
//! relabelling fixes four of the twelve entries of `x = [q; qd]`:
//!
//! * `q5 = 0`, `qd5 = 0`: the new swing knee is the old (locked) stance knee;
//! * `qd1 = 0`: the new stance foot (the old swing foot) was stopped by the impact;
//! * the new swing toe is on the ground (it is the old stance toe, the old pivot):
//!   `z_toe(q) = l1 sin th1 + l2 sin th2 + (l4 + l5) sin th4 + l6 sin th6 = 0` (with `q5 = 0`).
//!
//! The Newton search runs on the remaining eight **reduced coordinates**
//! `xr = [q1, q2, q3, q4, qd2, qd3, qd4, qd6]` ([`Section::reduce`]). The full vector is rebuilt
//! ([`Section::rebuild`]) by setting `q5 = qd1 = qd5 = 0` and solving the toe height for the swing
//! foot's absolute angle, `th6 = asin(-(l1 sin th1 + l2 sin th2 + (l4 + l5) sin th4) / l6)` on the
//! principal branch (`cos th6 > 0`: the swing foot points forward, heel above the toe when
//! `th6 < 0`), then `q6 = wrap_pi(th6 - q1 - q2 - q4)` (the relabelling's range for `q6`).
//!
//! The return map in reduced coordinates is `P(xr) = reduce(map(rebuild(xr)))`; the fixed point
//! solves `F(xr) = P(xr) - xr = 0`. The eigenvalues reported are those of `DP` (8x8). The full
//! 12-dimensional linearisation has the same non-zero eigenvalues plus four zeros (the
//! constrained directions are mapped onto the section).

use nalgebra::{SMatrix, SVector};
use plant::Params;
use serde::Serialize;
use std::f64::consts::PI;

use crate::error::StepError;

/// Number of reduced coordinates on the section.
pub const NR: usize = 8;
/// Indices (into `x = [q; qd]`) of the reduced coordinates `[q1, q2, q3, q4, qd2, qd3, qd4, qd6]`.
pub const REDUCED_INDEX: [usize; NR] = [0, 1, 2, 3, 7, 8, 9, 11];

type VecR = SVector<f64, NR>;
type MatR = SMatrix<f64, NR, NR>;

/// One evaluation of a return map: the state just after the next ground collision.
#[derive(Clone, Debug, PartialEq)]
pub struct Crossing {
    /// `[q; qd]` just after the ground collision and relabelling.
    pub x: [f64; 12],
    /// Time from the start to the collision, s.
    pub period: f64,
    /// Step length (the new stance toe's position along the slope from the old one), m.
    pub step_length: f64,
    /// Time of the first foot rotation (flat -> toe) after the start, s; `None` if the stance foot
    /// was never flat (rotates about the toe from the start).
    pub t_foot_rotation: Option<f64>,
    /// Time of the knee strike after the start, s.
    pub t_knee_strike: Option<f64>,
}

/// A return map `x -> x+` from the section to the section.
pub trait ReturnMap {
    /// Runs from `x` (a state on the section) until the next ground collision.
    fn map(&mut self, x: &[f64; 12]) -> Result<Crossing, StepError>;
    /// The geometry of the section (segment lengths for the toe-height relation). Defaults to
    /// Table 1's lengths.
    fn section(&self) -> Section {
        Section::from_params(&Params::default())
    }
}

/// The reduced Poincare section (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Section {
    /// Segment lengths `l1..l6`, m.
    pub l: [f64; 6],
}

impl Section {
    pub fn from_params(p: &Params) -> Self {
        Section { l: p.l }
    }

    /// The eight reduced coordinates `[q1, q2, q3, q4, qd2, qd3, qd4, qd6]`.
    pub fn reduce(&self, x: &[f64; 12]) -> [f64; NR] {
        let mut r = [0.0; NR];
        for (k, &i) in REDUCED_INDEX.iter().enumerate() {
            r[k] = x[i];
        }
        r
    }

    /// The full state on the section: `q5 = qd1 = qd5 = 0`, and `q6` from the swing toe on the
    /// ground. Fails if the toe cannot reach the ground (`|sin th6| > 1`).
    pub fn rebuild(&self, xr: &[f64; NR]) -> Result<[f64; 12], String> {
        let l = &self.l;
        let (q1, q2, q3, q4) = (xr[0], xr[1], xr[2], xr[3]);
        let th1 = q1;
        let th2 = q1 + q2;
        let th4 = th2 + q4;
        let s = -(l[0] * th1.sin() + l[1] * th2.sin() + (l[3] + l[4]) * th4.sin()) / l[5];
        if s.is_nan() || s.abs() > 1.0 {
            return Err(format!("section: the swing toe cannot reach the ground (sin th6 = {s:.4})"));
        }
        let th6 = s.asin();
        let q6 = plant::impact::wrap_pi(th6 - th4);
        Ok([q1, q2, q3, q4, 0.0, q6, 0.0, xr[4], xr[5], xr[6], 0.0, xr[7]])
    }

    /// Height of the swing toe above the ground, m (zero on the section).
    pub fn swing_toe_height(&self, x: &[f64; 12]) -> f64 {
        let l = &self.l;
        let th1 = x[0];
        let th2 = th1 + x[1];
        let th4 = th2 + x[3];
        let th5 = th4 + x[4];
        let th6 = th5 + x[5];
        l[0] * th1.sin() + l[1] * th2.sin() + l[3] * th4.sin() + l[4] * th5.sin() + l[5] * th6.sin()
    }

    /// Projects a full state onto the section (`rebuild(reduce(x))`).
    pub fn project(&self, x: &[f64; 12]) -> Result<[f64; 12], String> {
        self.rebuild(&self.reduce(x))
    }
}

/// The result of [`find_limit_cycle`].
#[derive(Clone, Debug, Serialize)]
pub struct LimitCycle {
    /// The fixed point `[q; qd]` just after the ground collision.
    pub fixed_point: [f64; 12],
    pub period: f64,
    pub step_length: f64,
    pub t_foot_rotation: Option<f64>,
    pub t_knee_strike: Option<f64>,
    /// Eigenvalues `(re, im)` of the reduced Jacobian `DP` (8x8), by decreasing modulus.
    pub eigenvalues: Vec<(f64, f64)>,
    pub max_abs_eigenvalue: f64,
    /// Newton iterations taken.
    pub iterations: usize,
    /// `max |P(xr) - xr|` at the fixed point.
    pub residual: f64,
    /// Accuracy estimate of the eigenvalues: the largest distance between the eigenvalues of the
    /// Jacobians from central differences with steps `h` and `h/2` (each matched to its nearest).
    pub eigenvalue_accuracy: f64,
}

/// Options of the damped Newton search.
#[derive(Clone, Debug)]
pub struct NewtonOptions {
    /// Central-difference step on each reduced coordinate (absolute: rad, rad/s).
    pub fd_step: f64,
    /// Convergence: `max |P(xr) - xr| < tol`.
    pub tol: f64,
    pub max_iter: usize,
    /// Initial step factor of each Newton step (1 = full step); halved on failure or no decrease.
    pub damping: f64,
    /// Largest allowed Newton step, max norm (the step is scaled down to it).
    pub max_step: f64,
    /// Backtracking halvings per iteration before giving up.
    pub max_halvings: usize,
    /// Compute the Jacobian again with `fd_step / 2` for the eigenvalue accuracy estimate.
    pub accuracy_check: bool,
    /// Print the iterations to stderr.
    pub verbose: bool,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions {
            fd_step: 1e-6,
            tol: 1e-10,
            max_iter: 30,
            damping: 1.0,
            max_step: 0.2,
            max_halvings: 12,
            accuracy_check: true,
            verbose: false,
        }
    }
}

/// `P(xr)`, the stance foot's angle `q1` taken at most `pi` (flat: a Newton step past it lands on
/// the flat foot).
fn eval(map: &mut dyn ReturnMap, sec: &Section, xr: &[f64; NR]) -> Result<(VecR, Crossing), String> {
    let mut xr = *xr;
    xr[0] = xr[0].min(PI);
    let x = sec.rebuild(&xr)?;
    let c = map.map(&x)?;
    let p = sec.reduce(&c.x);
    Ok((VecR::from_row_slice(&p), c))
}

/// Central-difference Jacobian `DP` of the reduced map at `xr`.
pub fn jacobian(map: &mut dyn ReturnMap, xr: &[f64; NR], h: f64) -> Result<SMatrix<f64, NR, NR>, String> {
    let sec = map.section();
    let mut j = MatR::zeros();
    for k in 0..NR {
        let mut xp = *xr;
        let mut xm = *xr;
        xp[k] += h;
        xm[k] -= h;
        // a flat stance foot (q1 = pi) has no state above pi: a one-sided difference there
        let one_sided = k == 0 && xp[0] > PI;
        if one_sided {
            xp[0] = xr[0];
        }
        let (pp, _) = eval(map, &sec, &xp).map_err(|e| format!("Jacobian column {k} (+h): {e}"))?;
        let (pm, _) = eval(map, &sec, &xm).map_err(|e| format!("Jacobian column {k} (-h): {e}"))?;
        j.set_column(k, &((pp - pm) / (if one_sided { h } else { 2.0 * h })));
    }
    Ok(j)
}

/// Eigenvalues `(re, im)` of a square matrix, sorted by decreasing modulus.
pub fn eigenvalues(j: &SMatrix<f64, NR, NR>) -> Vec<(f64, f64)> {
    let ev = j.complex_eigenvalues();
    let mut v: Vec<(f64, f64)> = ev.iter().map(|c| (c.re, c.im)).collect();
    v.sort_by(|a, b| b.0.hypot(b.1).partial_cmp(&a.0.hypot(a.1)).unwrap_or(std::cmp::Ordering::Equal));
    v
}

/// Largest distance from an eigenvalue of `a` to its nearest unused one in `b` (greedy matching).
fn eig_distance(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    let mut used = vec![false; b.len()];
    let mut worst: f64 = 0.0;
    for x in a {
        let mut best = (f64::INFINITY, usize::MAX);
        for (k, y) in b.iter().enumerate() {
            if !used[k] {
                let d = (x.0 - y.0).hypot(x.1 - y.1);
                if d < best.0 {
                    best = (d, k);
                }
            }
        }
        if best.1 != usize::MAX {
            used[best.1] = true;
        }
        worst = worst.max(best.0);
    }
    worst
}

fn max_abs(v: &VecR) -> f64 {
    v.iter().fold(0.0, |m: f64, x| m.max(x.abs()))
}

/// Damped Newton search for a fixed point of the return map on the reduced section, starting
/// from `x0` (projected onto the section first). The Jacobian of `F = P - I` is built from central
/// differences; each Newton step is limited to `max_step`, starts at the factor `damping`, and is
/// halved until `max |F|` decreases and the map succeeds. At the fixed point the Jacobian is
/// recomputed (steps `h` and, with `accuracy_check`, `h/2`) for the eigenvalues.
pub fn find_limit_cycle(map: &mut dyn ReturnMap, x0: [f64; 12], opts: &NewtonOptions) -> Result<LimitCycle, String> {
    let sec = map.section();
    let mut xr = sec.reduce(&x0);
    let (mut p, mut cross) = eval(map, &sec, &xr).map_err(|e| format!("return map fails at the initial point: {e}"))?;
    let mut f = p - VecR::from_row_slice(&xr);
    let mut res = max_abs(&f);
    let mut it = 0;
    if opts.verbose {
        eprintln!("newton it 0: residual {res:.3e}, period {:.6}", cross.period);
    }
    while res >= opts.tol {
        if it >= opts.max_iter {
            return Err(format!("Newton did not converge in {} iterations (residual {res:.3e})", opts.max_iter));
        }
        it += 1;
        let j = jacobian(map, &xr, opts.fd_step)?;
        let a = j - MatR::identity();
        let dx = a.lu().solve(&(-f)).ok_or_else(|| "Newton: singular Jacobian (an eigenvalue at 1)".to_string())?;
        let mut lam = opts.damping;
        let n = max_abs(&dx);
        if n * lam > opts.max_step {
            lam = opts.max_step / n;
        }
        let mut accepted = false;
        let mut last_err = String::new();
        for _ in 0..=opts.max_halvings {
            let mut xt = xr;
            for k in 0..NR {
                xt[k] += lam * dx[k];
            }
            xt[0] = xt[0].min(PI);
            match eval(map, &sec, &xt) {
                Ok((pt, ct)) => {
                    let ft = pt - VecR::from_row_slice(&xt);
                    let rt = max_abs(&ft);
                    if rt < res || rt < opts.tol {
                        xr = xt;
                        p = pt;
                        cross = ct;
                        f = ft;
                        res = rt;
                        accepted = true;
                        break;
                    }
                    last_err = format!("no decrease (residual {rt:.3e} >= {res:.3e})");
                }
                Err(e) => last_err = e,
            }
            lam *= 0.5;
        }
        if opts.verbose {
            eprintln!(
                "newton it {it}: step factor {lam:.3e}, |dx| {n:.3e}, residual {res:.3e}, period {:.6}",
                cross.period
            );
        }
        if !accepted {
            return Err(format!("Newton line search failed at iteration {it} (residual {res:.3e}): {last_err}"));
        }
    }
    let _ = p;
    let j = jacobian(map, &xr, opts.fd_step)?;
    let ev = eigenvalues(&j);
    let acc = if opts.accuracy_check {
        let j2 = jacobian(map, &xr, 0.5 * opts.fd_step)?;
        let ev2 = eigenvalues(&j2);
        eig_distance(&ev, &ev2).max(eig_distance(&ev2, &ev))
    } else {
        f64::NAN
    };
    let max_eig = ev.iter().fold(0.0, |m: f64, e| m.max(e.0.hypot(e.1)));
    Ok(LimitCycle {
        fixed_point: sec.rebuild(&xr)?,
        period: cross.period,
        step_length: cross.step_length,
        t_foot_rotation: cross.t_foot_rotation,
        t_knee_strike: cross.t_knee_strike,
        eigenvalues: ev,
        max_abs_eigenvalue: max_eig,
        iterations: it,
        residual: res,
        eigenvalue_accuracy: acc,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A map on the section with a known fixed point and known eigenvalues:
    /// `P(xr) = xr* + A (xr - xr*) + 0.3 (xr - xr*)_0^2 e_1` (a quadratic term to make Newton work).
    struct Toy {
        sec: Section,
        xs: [f64; NR],
        a: MatR,
    }

    impl ReturnMap for Toy {
        fn map(&mut self, x: &[f64; 12]) -> Result<Crossing, StepError> {
            let xr = VecR::from_row_slice(&self.sec.reduce(x));
            let xs = VecR::from_row_slice(&self.xs);
            let d = xr - xs;
            let mut y = xs + self.a * d;
            y[1] += 0.3 * d[0] * d[0];
            let yr: [f64; NR] = y.into();
            Ok(Crossing {
                x: self.sec.rebuild(&yr).map_err(StepError::Invalid)?,
                period: 1.0,
                step_length: 0.4,
                t_foot_rotation: Some(0.2),
                t_knee_strike: Some(0.9),
            })
        }
    }

    fn toy() -> (Toy, Vec<(f64, f64)>) {
        // block-diagonal in a rotated basis: eigenvalues 0.9, -0.5, 0.6 +- 0.3i, 0.2, 0.1, -0.05, 0.0
        let mut d = MatR::zeros();
        d[(0, 0)] = 0.9;
        d[(1, 1)] = -0.5;
        d[(2, 2)] = 0.6;
        d[(2, 3)] = 0.3;
        d[(3, 2)] = -0.3;
        d[(3, 3)] = 0.6;
        d[(4, 4)] = 0.2;
        d[(5, 5)] = 0.1;
        d[(6, 6)] = -0.05;
        d[(7, 7)] = 0.0;
        let mut t = MatR::identity();
        for i in 0..NR {
            for k in 0..NR {
                t[(i, k)] += 0.1 * ((i * 3 + k * 7) % 5) as f64 - 0.2;
            }
        }
        let a = t * d * t.try_inverse().unwrap();
        let xs = [3.138164, -1.436360, 0.106832, -3.669784, -0.955289, 0.998408, 0.127856, -0.707675];
        let mut ev: Vec<(f64, f64)> =
            vec![(0.9, 0.0), (0.6, 0.3), (0.6, -0.3), (-0.5, 0.0), (0.2, 0.0), (0.1, 0.0), (-0.05, 0.0), (0.0, 0.0)];
        ev.sort_by(|a, b| b.0.hypot(b.1).partial_cmp(&a.0.hypot(a.1)).unwrap());
        (Toy { sec: Section::from_params(&Params::default()), xs, a }, ev)
    }

    #[test]
    fn section_rebuild_puts_the_swing_toe_on_the_ground() {
        let sec = Section::from_params(&Params::default());
        let x = [
            3.138164, -1.436360, 0.106832, -3.669784, 0.0, 1.376437, 0.0, -0.955289, 0.998408, 0.127856, 0.0, -0.707675,
        ];
        let y = sec.project(&x).unwrap();
        assert!(sec.swing_toe_height(&y).abs() < 1e-14);
        assert!((y[5] - x[5]).abs() < 1e-5, "q6 {} vs {}", y[5], x[5]);
        // the plant's kinematics agree
        let q = [y[0], y[1], y[2], y[3], y[4], y[5]];
        let toe = plant::kinematics::position(&Params::default(), &q, plant::kinematics::BodyPoint::SwingToe);
        assert!(toe[1].abs() < 1e-14);
        assert_eq!(sec.reduce(&y), sec.reduce(&x));
    }

    #[test]
    fn toy_map_fixed_point_and_eigenvalues() {
        let (mut m, ev_true) = toy();
        let xs = m.xs;
        let mut x0r = xs;
        for (k, v) in x0r.iter_mut().enumerate() {
            // positions: small (the toe height relation has a 0.1 m foot); rates: larger
            *v += if k < 4 { 0.002 } else { 0.05 } * (k as f64 - 3.5);
        }
        let x0 = m.sec.rebuild(&x0r).unwrap();
        let lc = find_limit_cycle(&mut m, x0, &NewtonOptions { fd_step: 1e-5, ..Default::default() }).unwrap();
        let got = m.sec.reduce(&lc.fixed_point);
        for k in 0..NR {
            assert!((got[k] - xs[k]).abs() < 1e-10, "fixed point entry {k}: {} vs {}", got[k], xs[k]);
        }
        assert!(lc.residual < 1e-10);
        assert!(lc.iterations >= 2 && lc.iterations <= 10, "iterations {}", lc.iterations);
        assert!((lc.max_abs_eigenvalue - 0.9).abs() < 1e-8, "max |eig| {}", lc.max_abs_eigenvalue);
        assert!(eig_distance(&lc.eigenvalues, &ev_true) < 1e-6, "eigenvalues {:?}", lc.eigenvalues);
        assert!(lc.eigenvalue_accuracy < 1e-6);
        assert_eq!(lc.period, 1.0);
    }

    /// A map that lands every step on a flat foot (`q1 = pi`) and refuses a start past it, as
    /// the plant does.
    struct FlatLanding(Toy);

    impl ReturnMap for FlatLanding {
        fn map(&mut self, x: &[f64; 12]) -> Result<Crossing, StepError> {
            if x[0] > PI {
                return Err(StepError::Invalid(format!("q1 = {} > pi: the heel below the ground", x[0])));
            }
            let mut c = self.0.map(x)?;
            c.x[0] = PI;
            let xr = self.0.sec.reduce(&c.x);
            c.x = self.0.sec.rebuild(&xr).map_err(StepError::Invalid)?;
            Ok(c)
        }
    }

    #[test]
    fn a_fixed_point_on_the_flat_foot_is_found_with_one_sided_differences() {
        let (mut toy, _) = toy();
        toy.xs[0] = PI;
        let xs = toy.xs;
        let mut m = FlatLanding(toy);
        let mut x0r = xs;
        x0r[0] = PI - 0.001;
        x0r[4] += 0.05;
        let x0 = m.0.sec.rebuild(&x0r).unwrap();
        let lc = find_limit_cycle(&mut m, x0, &NewtonOptions { fd_step: 1e-5, ..Default::default() }).unwrap();
        let got = m.0.sec.reduce(&lc.fixed_point);
        assert_eq!(got[0], PI);
        for k in 0..NR {
            assert!((got[k] - xs[k]).abs() < 1e-9, "fixed point entry {k}: {} vs {}", got[k], xs[k]);
        }
        // the q1 row is zero (every start lands flat), the q1 column the one-sided slope of the toy
        let j = jacobian(&mut m, &got, 1e-5).unwrap();
        assert!(j.row(0).iter().all(|v| v.abs() < 1e-12), "{j}");
        for i in 1..NR {
            assert!((j[(i, 0)] - m.0.a[(i, 0)]).abs() < 1e-4, "{j}");
        }
    }

    #[test]
    fn toy_map_unstable_fixed_point_is_found_and_reported() {
        let (mut m, _) = toy();
        m.a *= 2.0; // max |eig| 1.8
        let x0 = m.sec.rebuild(&m.xs.map(|v| v + 0.001)).unwrap();
        let lc = find_limit_cycle(&mut m, x0, &NewtonOptions::default()).unwrap();
        assert!((lc.max_abs_eigenvalue - 1.8).abs() < 1e-6);
    }
}
