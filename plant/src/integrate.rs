//! Dormand-Prince 5(4) with error control, FSAL, Hairer's 4th-order continuous extension (dense
//! output) and a bracketing root finder (Illinois regula falsi with bisection safeguard) for event
//! location. No heap allocation; generic over the state dimension.
//!
//! Steps cut short by the end of the interval (a communication point) are first tried with the
//! classical Runge-Kutta method of order 4 and an embedded third-order FSAL error estimate (four
//! new right-hand sides instead of six, see [`rk4_step`]): such a step is shorter than the one the
//! error control proposed, so a lower order usually meets the same tolerance. The estimate decides;
//! if it fails, the step is taken by Dormand-Prince. Event location needs the 4th-order dense
//! output, so a caller that finds an event in such a step redoes it by [`dp_step`]
//! ([`DenseStep::method`] tells which method took it).

/// Right-hand side `f(t, y, dy)`.
pub type Rhs<'a, const N: usize> = dyn FnMut(f64, &[f64; N], &mut [f64; N]) + 'a;

const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// The method that took a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Dormand-Prince 5(4); dense output of order 4.
    DormandPrince5,
    /// Classical Runge-Kutta 4 with a third-order FSAL estimate; dense output: the cubic Hermite
    /// interpolant (order 3).
    Rk4,
}

/// One step with its dense output, written in place by [`dp_step`] and [`rk4_step`].
#[derive(Clone, Debug)]
pub struct DenseStep<const N: usize> {
    pub t0: f64,
    pub h: f64,
    pub y0: [f64; N],
    pub y1: [f64; N],
    /// `f(t0, y0)`.
    pub f0: [f64; N],
    /// `f(t0 + h, y1)` (FSAL: the first stage of the next step).
    pub f1: [f64; N],
    pub method: Method,
    /// Dormand-Prince's quartic term of the dense output (zero for [`Method::Rk4`]).
    r4: [f64; N],
}

impl<const N: usize> Default for DenseStep<N> {
    fn default() -> Self {
        DenseStep {
            t0: 0.0,
            h: 0.0,
            y0: [0.0; N],
            y1: [0.0; N],
            f0: [0.0; N],
            f1: [0.0; N],
            method: Method::DormandPrince5,
            r4: [0.0; N],
        }
    }
}

impl<const N: usize> DenseStep<N> {
    /// The step's start `(t0, y0)`, its derivative `f0 = f(t0, y0)`, size and method (the rest is
    /// written by the method).
    #[inline]
    fn start(&mut self, t0: f64, h: f64, y0: &[f64; N], f0: &[f64; N], method: Method) {
        self.t0 = t0;
        self.h = h;
        self.y0 = *y0;
        self.f0 = *f0;
        self.method = method;
    }

    pub fn t1(&self) -> f64 {
        self.t0 + self.h
    }
    /// Continuous extension at `t` in `[t0, t0 + h]`: the cubic Hermite interpolant of the step's
    /// ends plus, for Dormand-Prince, Hairer's quartic term (4th order).
    #[inline]
    pub fn eval(&self, t: f64) -> [f64; N] {
        if t >= self.t0 + self.h {
            return self.y1;
        }
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        let h = self.h;
        let mut y = [0.0; N];
        for i in 0..N {
            let ydiff = self.y1[i] - self.y0[i];
            let bspl = h * self.f0[i] - ydiff;
            let r3 = ydiff - h * self.f1[i] - bspl;
            y[i] = self.y0[i] + s * (ydiff + s1 * (bspl + s * (r3 + s1 * self.r4[i])));
        }
        y
    }
}

/// Raw DP5 step from `(t, y)` with first stage `k1 = f(t, y)` into `out` (`y1`, `f(t+h, y1)`,
/// dense output); returns the error vector.
pub fn dp_step<const N: usize>(
    f: &mut Rhs<'_, N>,
    t: f64,
    y: &[f64; N],
    k1: &[f64; N],
    h: f64,
    out: &mut DenseStep<N>,
) -> [f64; N] {
    let mut k2 = [0.0; N];
    let mut k3 = [0.0; N];
    let mut k4 = [0.0; N];
    let mut k5 = [0.0; N];
    let mut k6 = [0.0; N];
    let mut yt = [0.0; N];
    for i in 0..N {
        yt[i] = y[i] + h * A21 * k1[i];
    }
    f(t + C2 * h, &yt, &mut k2);
    for i in 0..N {
        yt[i] = y[i] + h * (A31 * k1[i] + A32 * k2[i]);
    }
    f(t + C3 * h, &yt, &mut k3);
    for i in 0..N {
        yt[i] = y[i] + h * (A41 * k1[i] + A42 * k2[i] + A43 * k3[i]);
    }
    f(t + C4 * h, &yt, &mut k4);
    for i in 0..N {
        yt[i] = y[i] + h * (A51 * k1[i] + A52 * k2[i] + A53 * k3[i] + A54 * k4[i]);
    }
    f(t + C5 * h, &yt, &mut k5);
    for i in 0..N {
        yt[i] = y[i] + h * (A61 * k1[i] + A62 * k2[i] + A63 * k3[i] + A64 * k4[i] + A65 * k5[i]);
    }
    f(t + h, &yt, &mut k6);
    for i in 0..N {
        out.y1[i] = y[i] + h * (A71 * k1[i] + A73 * k3[i] + A74 * k4[i] + A75 * k5[i] + A76 * k6[i]);
    }
    f(t + h, &out.y1, &mut out.f1);
    let k7 = &out.f1;
    let mut err = [0.0; N];
    for i in 0..N {
        err[i] = h * (E1 * k1[i] + E3 * k3[i] + E4 * k4[i] + E5 * k5[i] + E6 * k6[i] + E7 * k7[i]);
        out.r4[i] = h * (D1 * k1[i] + D3 * k3[i] + D4 * k4[i] + D5 * k5[i] + D6 * k6[i] + D7 * k7[i]);
    }
    out.start(t, h, y, k1, Method::DormandPrince5);
    err
}

/// Raw step of the classical Runge-Kutta method of order 4 from `(t, y)` with `k1 = f(t, y)`,
/// with an embedded third-order solution that uses the FSAL stage `k5 = f(t + h, y1)`: weights
/// `(1/6, 1/3, 1/3, 0, 1/6)` (the third-order conditions leave `b4 + b5 = 1/6` free), so the
/// error estimate is `h (k4 - k5) / 6`. Four new right-hand sides. Writes `y1`, `k5` and the
/// dense output (the cubic Hermite interpolant of the step's ends) into `out`; returns the error
/// vector.
pub fn rk4_step<const N: usize>(
    f: &mut Rhs<'_, N>,
    t: f64,
    y: &[f64; N],
    k1: &[f64; N],
    h: f64,
    out: &mut DenseStep<N>,
) -> [f64; N] {
    let mut k2 = [0.0; N];
    let mut k3 = [0.0; N];
    let mut k4 = [0.0; N];
    let mut yt = [0.0; N];
    let hh = 0.5 * h;
    for i in 0..N {
        yt[i] = y[i] + hh * k1[i];
    }
    f(t + hh, &yt, &mut k2);
    for i in 0..N {
        yt[i] = y[i] + hh * k2[i];
    }
    f(t + hh, &yt, &mut k3);
    for i in 0..N {
        yt[i] = y[i] + h * k3[i];
    }
    f(t + h, &yt, &mut k4);
    let h6 = h / 6.0;
    for i in 0..N {
        out.y1[i] = y[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
    f(t + h, &out.y1, &mut out.f1);
    let mut err = [0.0; N];
    for i in 0..N {
        err[i] = h6 * (k4[i] - out.f1[i]);
    }
    out.r4 = [0.0; N];
    out.start(t, h, y, k1, Method::Rk4);
    err
}

/// Error-controlled Dormand-Prince 5(4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dopri5 {
    pub rtol: f64,
    pub atol: f64,
    pub h_max: f64,
    pub h_min: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepError {
    /// The step size fell below `h_min` (non-finite right-hand side or extreme stiffness).
    StepTooSmall,
}

impl Dopri5 {
    pub fn new(tol: f64) -> Self {
        Dopri5 { rtol: tol, atol: tol, h_max: 0.05, h_min: 1e-14 }
    }

    /// Hairer's weighted RMS error norm.
    #[inline]
    fn err_norm<const N: usize>(&self, y0: &[f64; N], y1: &[f64; N], e: &[f64; N]) -> f64 {
        let mut s = 0.0;
        for i in 0..N {
            let sk = self.atol + self.rtol * y0[i].abs().max(y1[i].abs());
            let r = e[i] / sk;
            s += r * r;
        }
        (s / N as f64).sqrt()
    }

    /// Initial step guess (Hairer's `hinit`, simplified).
    pub fn initial_step<const N: usize>(&self, f: &mut Rhs<'_, N>, t: f64, y: &[f64; N], k1: &[f64; N]) -> f64 {
        let (mut d0, mut d1) = (0.0, 0.0);
        for i in 0..N {
            let sk = self.atol + self.rtol * y[i].abs();
            d0 += (y[i] / sk).powi(2);
            d1 += (k1[i] / sk).powi(2);
        }
        let (d0, d1) = ((d0 / N as f64).sqrt(), (d1 / N as f64).sqrt());
        let h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 };
        let h0 = h0.min(self.h_max);
        let mut y1 = [0.0; N];
        for i in 0..N {
            y1[i] = y[i] + h0 * k1[i];
        }
        let mut k2 = [0.0; N];
        f(t + h0, &y1, &mut k2);
        let mut d2 = 0.0;
        for i in 0..N {
            let sk = self.atol + self.rtol * y[i].abs();
            d2 += ((k2[i] - k1[i]) / sk).powi(2);
        }
        let d2 = (d2 / N as f64).sqrt() / h0;
        let h1 = if d1.max(d2) <= 1e-15 { (h0 * 1e-3).max(1e-6) } else { (0.01 / d1.max(d2)).powf(0.2) };
        let h = (100.0 * h0).min(h1).min(self.h_max);
        if h.is_finite() && h > 0.0 {
            h
        } else {
            1e-6
        }
    }

    /// Takes one accepted step from `(t, y)` (with `k1 = f(t, y)`) into `out`, trying `h_try`
    /// first and never going beyond `t + h_limit`. Returns the proposed next step size. A step
    /// cut to `h_limit` is first tried by [`rk4_step`] (see the module documentation); the
    /// proposal after it is the step size it was cut from. On an error `out` holds the last
    /// attempt.
    #[allow(clippy::too_many_arguments)]
    pub fn step<const N: usize>(
        &self,
        f: &mut Rhs<'_, N>,
        t: f64,
        y: &[f64; N],
        k1: &[f64; N],
        h_try: f64,
        h_limit: f64,
        out: &mut DenseStep<N>,
    ) -> Result<f64, StepError> {
        let mut h = h_try.min(self.h_max).max(self.h_min);
        if h >= h_limit && h_limit > 0.0 {
            let e = rk4_step(f, t, y, k1, h_limit, out);
            let err = self.err_norm(y, &out.y1, &e);
            if err <= 1.0 && out.y1.iter().chain(out.f1.iter()).all(|v| v.is_finite()) {
                return Ok(h);
            }
        }
        let mut rejected = false;
        loop {
            let clamped = h >= h_limit;
            let hs = if clamped { h_limit } else { h };
            let e = dp_step(f, t, y, k1, hs, out);
            let err = self.err_norm(y, &out.y1, &e);
            let finite =
                err.is_finite() && out.y1.iter().all(|v| v.is_finite()) && out.f1.iter().all(|v| v.is_finite());
            if finite && err <= 1.0 {
                let fac = if err == 0.0 { 5.0 } else { (0.9 * err.powf(-0.2)).clamp(0.2, 5.0) };
                let fac = if rejected { fac.min(1.0) } else { fac };
                let mut h_next = (hs * fac).min(self.h_max);
                if clamped {
                    h_next = h_next.max(h.min(self.h_max));
                }
                return Ok(h_next);
            }
            rejected = true;
            let fac = if finite { (0.9 * err.powf(-0.2)).clamp(0.1, 0.9) } else { 0.25 };
            h = hs * fac;
            if h < self.h_min {
                return Err(StepError::StepTooSmall);
            }
        }
    }
}

/// Result of [`find_root`]: the crossing lies in `(t_lo, t_hi]`, `g(t_lo)` on the original side and
/// `g(t_hi) <= 0` (the event side), `t_hi - t_lo <= xtol`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Root {
    pub t_lo: f64,
    pub t_hi: f64,
}

/// Locates a crossing of `g` from `g(a) > 0` to `g(b) <= 0` (Illinois regula falsi, with bisection
/// whenever a step does not shrink the bracket enough).
pub fn find_root(g: &mut dyn FnMut(f64) -> f64, a: f64, b: f64, ga: f64, gb: f64, xtol: f64) -> Root {
    let (mut a, mut b, mut ga, mut gb) = (a, b, ga, gb);
    let mut side = 0i32;
    for _ in 0..300 {
        if b - a <= xtol {
            break;
        }
        let width = b - a;
        let mut t =
            if ga.is_finite() && gb.is_finite() && ga != gb { b - gb * (b - a) / (gb - ga) } else { 0.5 * (a + b) };
        // keep away from the ends; bisection safeguard
        let margin = 0.25 * xtol;
        if !(t > a + margin && t < b - margin) {
            t = 0.5 * (a + b);
        }
        if t <= a || t >= b {
            break; // no representable interior point
        }
        let gt = g(t);
        if gt > 0.0 {
            a = t;
            ga = gt;
            if side == 1 {
                gb *= 0.5;
            }
            side = 1;
        } else {
            b = t;
            gb = gt;
            if side == -1 {
                ga *= 0.5;
            }
            side = -1;
        }
        if b - a > 0.5 * width {
            // poor progress: force a bisection
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                break;
            }
            let gm = g(m);
            if gm > 0.0 {
                a = m;
                ga = gm;
            } else {
                b = m;
                gb = gm;
            }
            side = 0;
        }
    }
    Root { t_lo: a, t_hi: b }
}

/// Convenience driver: integrates `y' = f(t, y)` from `t0` to `t1`; if `guard` is given, stops at
/// the first crossing of `guard(t, y)` from > 0 to <= 0 (located on the dense output to `1e-13` s).
/// Returns `(t, y, event_found, accepted_steps)`.
#[allow(clippy::type_complexity)]
pub fn solve<const N: usize>(
    f: &mut Rhs<'_, N>,
    t0: f64,
    y0: [f64; N],
    t1: f64,
    tol: f64,
    mut guard: Option<&mut dyn FnMut(f64, &[f64; N]) -> f64>,
) -> Result<(f64, [f64; N], bool, usize), StepError> {
    let dp = Dopri5::new(tol);
    let mut t = t0;
    let mut y = y0;
    let mut k1 = [0.0; N];
    f(t, &y, &mut k1);
    let mut h = dp.initial_step(f, t, &y, &k1);
    let mut steps = 0;
    let mut g_prev = guard.as_mut().map(|g| g(t, &y)).unwrap_or(1.0);
    let mut st = DenseStep::default();
    while t < t1 {
        let hn = dp.step(f, t, &y, &k1, h, t1 - t, &mut st)?;
        steps += 1;
        if let Some(g) = guard.as_mut() {
            let mut g1 = g(st.t1(), &st.y1);
            if g_prev > 0.0 && g1 <= 0.0 && st.method == Method::Rk4 {
                // locate on the 4th-order dense output
                let (t0, y0, h) = (st.t0, st.y0, st.h);
                dp_step(f, t0, &y0, &k1, h, &mut st);
                g1 = g(st.t1(), &st.y1);
            }
            if g_prev > 0.0 && g1 <= 0.0 {
                let mut gt = |tt: f64| g(tt, &st.eval(tt));
                let r = find_root(&mut gt, st.t0, st.t1(), g_prev, g1, 1e-13);
                return Ok((r.t_hi, st.eval(r.t_hi), true, steps));
            }
            g_prev = g1;
        }
        t = if st.t1() >= t1 { t1 } else { st.t1() };
        y = st.y1;
        k1 = st.f1;
        h = hn;
    }
    Ok((t, y, false, steps))
}

#[cfg(test)]
#[allow(clippy::type_complexity)]
mod tests {
    use super::*;

    fn osc(_t: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
        dy[0] = y[1];
        dy[1] = -y[0];
    }

    #[test]
    fn fifth_order_convergence() {
        // fixed steps on the harmonic oscillator: global error ~ h^5
        let run = |n: usize| {
            let h = 2.0 / n as f64;
            let mut y = [1.0, 0.0];
            let mut t = 0.0;
            let mut f = osc;
            let mut k1 = [0.0; 2];
            f(t, &y, &mut k1);
            let mut d = DenseStep::default();
            for _ in 0..n {
                dp_step(&mut f, t, &y, &k1, h, &mut d);
                assert_eq!((d.method, d.t0, d.h, d.y0, d.f0), (Method::DormandPrince5, t, h, y, k1));
                y = d.y1;
                k1 = d.f1;
                t += h;
            }
            ((y[0] - 2.0f64.cos()).powi(2) + (y[1] + 2.0f64.sin()).powi(2)).sqrt()
        };
        let e1 = run(20);
        let e2 = run(40);
        let e3 = run(80);
        let o1 = (e1 / e2).log2();
        let o2 = (e2 / e3).log2();
        assert!(o1 > 4.7 && o1 < 5.6, "order {o1}");
        assert!(o2 > 4.7 && o2 < 5.6, "order {o2}");
    }

    #[test]
    fn embedded_error_is_fourth_order_local() {
        // local error estimate scales like h^5
        let mut f = osc;
        let y = [1.0, 0.0];
        let mut k1 = [0.0; 2];
        f(0.0, &y, &mut k1);
        let e = |h: f64, f: &mut dyn FnMut(f64, &[f64; 2], &mut [f64; 2])| {
            let err = dp_step(f, 0.0, &y, &k1, h, &mut DenseStep::default());
            (err[0].powi(2) + err[1].powi(2)).sqrt()
        };
        let r = (e(0.2, &mut f) / e(0.1, &mut f)).log2();
        assert!(r > 4.5 && r < 5.5, "{r}");
    }

    #[test]
    fn rk4_is_fourth_order_and_its_estimate_third() {
        // fixed steps on the harmonic oscillator: global error ~ h^4; the estimate ~ h^4 locally
        let run = |n: usize| {
            let h = 2.0 / n as f64;
            let (mut y, mut t) = ([1.0, 0.0], 0.0);
            let mut f = osc;
            let mut k1 = [0.0; 2];
            f(t, &y, &mut k1);
            let mut d = DenseStep::default();
            for _ in 0..n {
                rk4_step(&mut f, t, &y, &k1, h, &mut d);
                assert_eq!((d.method, d.t0, d.h, d.y0, d.f0), (Method::Rk4, t, h, y, k1));
                let mut f1 = [0.0; 2];
                osc(t + h, &d.y1, &mut f1);
                assert_eq!(d.f1, f1, "FSAL stage");
                y = d.y1;
                k1 = d.f1;
                t += h;
            }
            ((y[0] - 2.0f64.cos()).powi(2) + (y[1] + 2.0f64.sin()).powi(2)).sqrt()
        };
        for (a, b) in [(20, 40), (40, 80)] {
            let order = (run(a) / run(b)).log2();
            assert!(order > 3.8 && order < 4.3, "order {order}");
        }
        let y = [1.0, 0.0];
        let mut k1 = [0.0; 2];
        osc(0.0, &y, &mut k1);
        let e = |h: f64| {
            let err = rk4_step(&mut osc, 0.0, &y, &k1, h, &mut DenseStep::default());
            (err[0].powi(2) + err[1].powi(2)).sqrt()
        };
        let r = (e(0.2) / e(0.1)).log2();
        assert!(r > 3.6 && r < 4.4, "{r}");
        // on y' = y from 1: k4 = 1 + h + h^2/2 + h^3/4 and k5 = y1 = 1 + h + h^2/2 + h^3/6 + h^4/24,
        // so the estimate h (k4 - k5) / 6 is h^4/72 + O(h^5)
        let mut expo = |_t: f64, y: &[f64; 1], dy: &mut [f64; 1]| dy[0] = y[0];
        let h = 1e-2;
        let err = rk4_step(&mut expo, 0.0, &[1.0], &[1.0], h, &mut DenseStep::default());
        let rel = (err[0] - h.powi(4) / 72.0).abs() / (h.powi(4) / 72.0);
        assert!(rel < 0.01, "{rel}");
    }

    #[test]
    fn each_attempt_evaluates_two_stages_at_its_end_the_fsal_one_last() {
        // `hybrid` keeps the last evaluation as the FSAL stage for the restart at the step end
        let y = [1.0, 0.0];
        let mut k1 = [0.0; 2];
        osc(0.0, &y, &mut k1);
        let h = 0.3;
        for method in [Method::DormandPrince5, Method::Rk4] {
            let mut calls: Vec<(f64, [f64; 2])> = Vec::new();
            let mut f = |t: f64, y: &[f64; 2], dy: &mut [f64; 2]| {
                calls.push((t, *y));
                osc(t, y, dy);
            };
            let mut d = DenseStep::default();
            match method {
                Method::DormandPrince5 => dp_step(&mut f, 0.0, &y, &k1, h, &mut d),
                Method::Rk4 => rk4_step(&mut f, 0.0, &y, &k1, h, &mut d),
            };
            let at_end: Vec<_> = calls.iter().filter(|c| c.0 == 0.0 + h).collect();
            assert_eq!(at_end.len(), 2, "{method:?}");
            assert_eq!(calls.last().unwrap(), &(h, d.y1), "{method:?}");
        }
        // and `Dopri5::step` cut to a limit: a passing short step, then a failing one (falls back)
        let dp = Dopri5::new(1e-9);
        let mut n = 0;
        let mut f = |t: f64, y: &[f64; 2], dy: &mut [f64; 2]| {
            n += 1;
            osc(t, y, dy);
        };
        let mut d = DenseStep::default();
        let h_next = dp.step(&mut f, 0.0, &y, &k1, 0.05, 0.01, &mut d).unwrap();
        assert_eq!((d.method, d.h, h_next, n), (Method::Rk4, 0.01, 0.05, 4));
        n = 0;
        let mut f = |t: f64, y: &[f64; 2], dy: &mut [f64; 2]| {
            n += 1;
            osc(t, y, dy);
        };
        dp.step(&mut f, 0.0, &y, &k1, 0.05, 0.04, &mut d).unwrap();
        assert_eq!((d.method, d.h, n), (Method::DormandPrince5, 0.04, 4 + 6), "RK4 at 0.04 misses 1e-9");
        // not cut: Dormand-Prince straight away
        dp.step(&mut osc, 0.0, &y, &k1, 0.01, 0.05, &mut d).unwrap();
        assert_eq!(d.method, Method::DormandPrince5);
    }

    #[test]
    fn dense_output_is_accurate() {
        let mut f = osc;
        let y = [1.0, 0.0];
        let mut k1 = [0.0; 2];
        f(0.0, &y, &mut k1);
        let h = 0.1;
        let mut d = DenseStep::default();
        dp_step(&mut f, 0.0, &y, &k1, h, &mut d);
        let mut maxe: f64 = 0.0;
        for i in 0..=10 {
            let t = h * i as f64 / 10.0;
            let v = d.eval(t);
            maxe = maxe.max((v[0] - t.cos()).abs()).max((v[1] + t.sin()).abs());
        }
        assert!(maxe < 1e-8, "{maxe}");
        let e0 = d.eval(0.0);
        assert_eq!(e0, y);
        // and it converges like h^5 locally
        let mut d2 = DenseStep::default();
        dp_step(&mut f, 0.0, &y, &k1, h / 2.0, &mut d2);
        let t = h / 2.0 * 0.37;
        let err2 = (d2.eval(t)[0] - t.cos()).abs();
        let t = h * 0.37;
        let err1 = (d.eval(t)[0] - t.cos()).abs();
        assert!(err1 / err2 > 16.0, "{}", err1 / err2);
    }

    #[test]
    fn rk4_dense_output_is_the_cubic_hermite_interpolant() {
        let y = [1.0, 0.0];
        let mut k1 = [0.0; 2];
        osc(0.0, &y, &mut k1);
        let mut d = DenseStep::default();
        let h = 0.1;
        rk4_step(&mut osc, 0.0, &y, &k1, h, &mut d);
        assert_eq!(d.eval(0.0), y);
        assert_eq!(d.eval(h), d.y1);
        // its derivative at the ends is f0 and f1
        let dt = 1e-6;
        for (t, f) in [(dt, d.f0), (h - dt, d.f1)] {
            let (a, b) = (d.eval(t - dt), d.eval(t + dt));
            for i in 0..2 {
                assert!(((b[i] - a[i]) / (2.0 * dt) - f[i]).abs() < 1e-5, "{t} {i}");
            }
        }
        // and its error is O(h^4) in the step (cubic)
        let err = |d: &DenseStep<2>, h: f64| {
            let t = 0.37 * h;
            (d.eval(t)[0] - t.cos()).abs().max((d.eval(t)[1] + t.sin()).abs())
        };
        let mut d2 = DenseStep::default();
        rk4_step(&mut osc, 0.0, &y, &k1, h / 2.0, &mut d2);
        let order = (err(&d, h) / err(&d2, h / 2.0)).log2();
        assert!(order > 3.6 && order < 4.6, "{order}");
    }

    #[test]
    fn adaptive_meets_tolerance() {
        let mut f = osc;
        for &tol in &[1e-6, 1e-9, 1e-11] {
            let (t, y, ev, steps) = solve(&mut f, 0.0, [1.0, 0.0], 10.0, tol, None).unwrap();
            assert_eq!(t, 10.0);
            assert!(!ev);
            let e = (y[0] - 10f64.cos()).abs().max((y[1] + 10f64.sin()).abs());
            assert!(e < 200.0 * tol, "tol {tol} err {e} steps {steps}");
        }
    }

    #[test]
    fn event_location_analytic() {
        // falling body z = 1 + 0.3 t - g t^2 / 2: hits z = 0 at a known time
        let g = 9.81;
        let mut f = |_t: f64, y: &[f64; 2], dy: &mut [f64; 2]| {
            dy[0] = y[1];
            dy[1] = -g;
        };
        let mut guard = |_t: f64, y: &[f64; 2]| y[0];
        let (t, y, ev, _) = solve(&mut f, 0.0, [1.0, 0.3], 5.0, 1e-10, Some(&mut guard)).unwrap();
        let exact = (0.3 + (0.09f64 + 2.0 * g).sqrt()) / g;
        assert!(ev);
        assert!((t - exact).abs() < 1e-12, "{} vs {}", t, exact);
        assert!(y[0].abs() < 1e-11);
        // a transcendental one: y' = y, y(0) = 1, event y = 2 at ln 2; x = cos t crossing at pi/2
        let mut f2 = |_t: f64, y: &[f64; 2], dy: &mut [f64; 2]| {
            dy[0] = y[0];
            dy[1] = -_t.sin();
        };
        let mut guard2 = |_t: f64, y: &[f64; 2]| 2.0 - y[0];
        let (t, _, ev, _) = solve(&mut f2, 0.0, [1.0, 1.0], 5.0, 1e-12, Some(&mut guard2)).unwrap();
        assert!(ev);
        assert!((t - 2f64.ln()).abs() < 1e-11, "{}", t - 2f64.ln());
    }

    #[test]
    fn root_finder_brackets() {
        let mut g = |t: f64| (0.123456789 - t).powi(3);
        let (ga, gb) = (g(0.0), g(1.0));
        let r = find_root(&mut g, 0.0, 1.0, ga, gb, 1e-14);
        assert!((r.t_hi - 0.123456789).abs() < 2e-14 && r.t_lo < r.t_hi);
        let mut g = |t: f64| 0.3 - t;
        let r = find_root(&mut g, 0.0, 1.0, 0.3, -0.7, 1e-14);
        assert!(r.t_hi - r.t_lo <= 1e-14);
        assert!((r.t_hi - 0.3).abs() < 1e-14);
        // step function: pure bracketing
        let mut g = |t: f64| if t < 0.7 { 1.0 } else { -1.0 };
        let r = find_root(&mut g, 0.0, 1.0, 1.0, -1.0, 1e-13);
        assert!(r.t_lo < 0.7 && r.t_hi >= 0.7 && r.t_hi - r.t_lo <= 1e-13);
    }
}
