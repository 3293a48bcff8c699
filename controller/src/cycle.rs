//! Samples of the limit cycle, for the hybrid supervisor (paper eq. 27) and the reference of the
//! H-infinity controller (section 3.2).
//!
//! The file is written by `biped limit-cycle --samples FILE` from the fixed point it found, and
//! travels in the controller FMU's `resources/` as [`CYCLE_FILE`]. It holds one step of the
//! cycle from just after a ground collision to just before the next, sampled at a fixed
//! interval, plus the exact knee-strike state (the end pose of the H-infinity reference).

use serde::{Deserialize, Serialize};

use crate::params::ControllerParams;

/// File name of the samples in the controller FMU's `resources/`.
pub const CYCLE_FILE: &str = "limit_cycle.json";
/// Format version of [`LimitCycleSamples`].
pub const CYCLE_VERSION: u32 = 1;

/// The state of the cycle at one instant (plant ordering, entry 0 = `q1`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CycleSample {
    /// Time since the start of the step (just after the collision), s.
    pub t: f64,
    /// Positions, rad.
    pub q: [f64; 6],
    /// Rates, rad/s.
    pub qd: [f64; 6],
    /// Accelerations, rad/s^2.
    pub qdd: [f64; 6],
    /// The plant's phase code (1 flat, 2 toe, 3 knee locked; 4, 5 double support: [`crate::phase`]).
    pub phase: i32,
}

/// One step of the limit cycle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LimitCycleSamples {
    /// [`CYCLE_VERSION`].
    pub version: u32,
    /// What produced the file, for the record.
    pub generator: String,
    /// Slope of the cycle, rad.
    pub slope: f64,
    /// The fixed point just after the ground collision, `[q; qd]`.
    pub fixed_point: Vec<f64>,
    /// Step period, s.
    pub period: f64,
    /// Step length, m.
    pub step_length: f64,
    /// The state just before the knee strike (`t` = its time in the step).
    pub knee_strike: CycleSample,
    /// Samples in time order over `[0, period)`.
    pub samples: Vec<CycleSample>,
    /// The controller parameters the cycle was made with, by FMU variable name
    /// ([`made_with`]): the hybrid law refuses the samples for other values, for which they are
    /// not the cycle. Empty in files written before it existed (then nothing is checked).
    #[serde(default)]
    pub controller: Vec<(String, f64)>,
}

/// The controller parameters a cycle depends on, by controller FMU variable name: every
/// parameter a gait may carry ([`crate::gaits::controller_names`]), the slopes `phi`, `phi0`, the
/// gravity compensation switch (1 on, 0 off) and the model copy (`m[i]`, `l[i]`, `c[i]`, `I[i]`,
/// `g0`, the ankle spring `K0`, `KM`).
pub fn made_with(c: &ControllerParams) -> Vec<(String, f64)> {
    let mut v: Vec<(String, f64)> = crate::gaits::controller_names()
        .into_iter()
        .map(|n| (n.to_string(), crate::gaits::get_controller(c, n).expect("a name of controller_names")))
        .collect();
    let m = &c.model;
    let flag = if c.gravity_compensation { 1.0 } else { 0.0 };
    v.extend([("phi", c.phi), ("phi0", c.phi0), ("gravity_compensation", flag)].map(|(n, x)| (n.to_string(), x)));
    for (name, values) in [("m", m.m), ("l", m.l), ("c", m.c), ("I", m.inertia)] {
        v.extend(values.iter().enumerate().map(|(i, x)| (format!("{name}[{}]", i + 1), *x)));
    }
    v.extend([("g0", m.g0), ("K0", m.k0), ("KM", m.km)].map(|(n, x)| (n.to_string(), x)));
    v
}

/// The phase variable of the phase-indexed H-infinity reference
/// ([`crate::hybrid::ReferenceKind::Phase`]): the stance leg's absolute angle `theta2 = q1 + q2`
/// (rad), which decreases monotonically over the gait's step before the knee strike.
pub fn phase_of(q: &[f64; 6]) -> f64 {
    q[0] + q[1]
}

/// The rate of [`phase_of`], rad/s.
pub fn phase_rate(qd: &[f64; 6]) -> f64 {
    qd[0] + qd[1]
}

/// Why a file was refused.
pub use crate::ResourceError as CycleError;

fn finite(s: &CycleSample) -> bool {
    s.t.is_finite() && s.q.iter().chain(&s.qd).chain(&s.qdd).all(|v| v.is_finite())
}

impl LimitCycleSamples {
    /// Parse and check (version, at least two samples before the knee strike, times increasing
    /// inside `[0, period)`, finite values).
    pub fn from_json(text: &str) -> Result<LimitCycleSamples, CycleError> {
        let c: LimitCycleSamples =
            serde_json::from_str(text).map_err(|e| CycleError(format!("limit-cycle file: {e}")))?;
        c.validate()?;
        Ok(c)
    }

    /// See [`LimitCycleSamples::from_json`].
    pub fn validate(&self) -> Result<(), CycleError> {
        let err = |m: String| Err(CycleError(format!("limit-cycle file: {m}")));
        if self.version != CYCLE_VERSION {
            return err(format!("version {} (this controller reads {CYCLE_VERSION})", self.version));
        }
        if !(self.period > 0.0 && self.period.is_finite()) {
            return err(format!("period {} is not positive", self.period));
        }
        let ks = self.knee_strike.t;
        if !(ks > 0.0 && ks < self.period && finite(&self.knee_strike)) {
            return err(format!("knee strike at {ks} s is not inside the step (0, {})", self.period));
        }
        if self.samples.iter().filter(|s| s.t < ks).count() < 2 {
            return err("fewer than two samples before the knee strike".into());
        }
        for (i, s) in self.samples.iter().enumerate() {
            if !finite(s) || s.t < 0.0 || s.t >= self.period {
                return err(format!("sample {i} (t = {}) is not finite or not inside [0, period)", s.t));
            }
            if i > 0 && s.t <= self.samples[i - 1].t {
                return err(format!("sample {i}: times do not increase"));
            }
        }
        Ok(())
    }

    /// Whether these are the samples of `c`'s cycle: `Err` names the first parameter of
    /// [`LimitCycleSamples::controller`] whose value differs (beyond 1e-12 relative) from `c`'s.
    pub fn check_made_with(&self, c: &ControllerParams) -> Result<(), CycleError> {
        let now = made_with(c);
        for (name, v) in &self.controller {
            let Some((_, x)) = now.iter().find(|(n, _)| n == name) else {
                return Err(CycleError(format!(
                    "the samples were made with a parameter {name:?} this controller does not have"
                )));
            };
            if (x - v).abs() > 1e-12 * (1.0 + v.abs()) {
                return Err(CycleError(format!("the samples were made with {name} = {v}, the controller has {x}")));
            }
        }
        Ok(())
    }

    /// Eq. 27: the index of the sample nearest to `q` and the distance `min_i |q - q_r(i)|`
    /// (Euclidean, over all six positions).
    pub fn nearest(&self, q: &[f64; 6]) -> (usize, f64) {
        self.nearest_in(q, |_| true)
    }

    /// The nearest sample among those before the knee strike (the H-infinity controller's
    /// reference starts there, and its duration is the cycle's remaining time to the strike).
    pub fn nearest_before_knee_strike(&self, q: &[f64; 6]) -> (usize, f64) {
        let ks = self.knee_strike.t;
        self.nearest_in(q, |s| s.t < ks)
    }

    fn nearest_in(&self, q: &[f64; 6], keep: impl Fn(&CycleSample) -> bool) -> (usize, f64) {
        let mut best = (0, f64::INFINITY);
        for (i, s) in self.samples.iter().enumerate().filter(|(_, s)| keep(s)) {
            let d2: f64 = (0..6).map(|k| (q[k] - s.q[k]).powi(2)).sum();
            if d2 < best.1 {
                best = (i, d2);
            }
        }
        (best.0, best.1.sqrt())
    }

    /// The cycle's state at time `tau` of the step, for `tau` up to the knee strike, by cubic
    /// Hermite interpolation of the samples (positions from `q, qd`, rates from `qd, qdd`; the
    /// acceleration linear). Before the first sample it is the first sample; after the knee
    /// strike it continues from the knee-strike state with its velocity (positions linear, zero
    /// acceleration), like [`crate::reference::AfterEnd::ContinueVelocity`].
    pub fn state_at(&self, tau: f64) -> CycleSample {
        let ks = &self.knee_strike;
        if tau >= ks.t {
            let dt = tau - ks.t;
            return CycleSample {
                t: tau,
                q: std::array::from_fn(|k| ks.q[k] + ks.qd[k] * dt),
                qd: ks.qd,
                qdd: [0.0; 6],
                phase: ks.phase,
            };
        }
        let before = &self.samples[..self.samples.partition_point(|s| s.t < ks.t)];
        if tau <= before[0].t {
            return CycleSample { t: tau, ..before[0] };
        }
        let j = before.partition_point(|s| s.t <= tau);
        let a = &before[j - 1];
        let b = if j < before.len() { &before[j] } else { ks };
        let h = b.t - a.t;
        let s = (tau - a.t) / h;
        let (h00, h10, h01, h11) = (
            2.0 * s.powi(3) - 3.0 * s * s + 1.0,
            s.powi(3) - 2.0 * s * s + s,
            -2.0 * s.powi(3) + 3.0 * s * s,
            s.powi(3) - s * s,
        );
        let herm = |p0: f64, m0: f64, p1: f64, m1: f64| h00 * p0 + h10 * h * m0 + h01 * p1 + h11 * h * m1;
        CycleSample {
            t: tau,
            q: std::array::from_fn(|k| herm(a.q[k], a.qd[k], b.q[k], b.qd[k])),
            qd: std::array::from_fn(|k| herm(a.qd[k], a.qdd[k], b.qd[k], b.qdd[k])),
            qdd: std::array::from_fn(|k| a.qdd[k] + s * (b.qdd[k] - a.qdd[k])),
            phase: a.phase,
        }
    }

    /// The samples up to the knee strike, and the knee-strike state after them.
    fn to_knee_strike(&self) -> impl Iterator<Item = &CycleSample> {
        let ks = self.knee_strike.t;
        self.samples.iter().take_while(move |s| s.t < ks).chain(std::iter::once(&self.knee_strike))
    }

    /// Whether the phase variable [`phase_of`] is strictly monotone over the samples up to the
    /// knee strike (what [`LimitCycleSamples::time_at_phase`] needs).
    pub fn phase_monotone(&self) -> bool {
        let th: Vec<f64> = self.to_knee_strike().map(|s| phase_of(&s.q)).collect();
        let dir = (th[th.len() - 1] - th[0]).signum();
        dir != 0.0 && th.windows(2).all(|w| (w[1] - w[0]) * dir > 0.0)
    }

    /// The cycle's time at which its phase variable [`phase_of`] equals `s`: the inverse of the
    /// interpolant [`LimitCycleSamples::state_at`] (bracketed by the samples, then Newton on the
    /// Hermite cubic). Before the first sample it is the first sample's time; past the knee
    /// strike it continues with the knee-strike phase rate (as `state_at` does). Requires
    /// [`LimitCycleSamples::phase_monotone`].
    pub fn time_at_phase(&self, s: f64) -> f64 {
        let pts: Vec<&CycleSample> = self.to_knee_strike().collect();
        let (first, last) = (pts[0], pts[pts.len() - 1]);
        let dir = (phase_of(&last.q) - phase_of(&first.q)).signum();
        let u = |x: &CycleSample| dir * phase_of(&x.q);
        if dir * s <= u(first) {
            return first.t;
        }
        if dir * s >= u(last) {
            return last.t + (s - phase_of(&last.q)) / phase_rate(&last.qd);
        }
        let j = pts.partition_point(|x| u(x) <= dir * s);
        let (a, b) = (pts[j - 1], pts[j]);
        let (ua, ub) = (u(a), u(b));
        let mut tau = a.t + (b.t - a.t) * (dir * s - ua) / (ub - ua);
        for _ in 0..3 {
            let c = self.state_at(tau);
            tau = (tau - (phase_of(&c.q) - s) / phase_rate(&c.qd)).clamp(a.t, b.t);
        }
        tau
    }

    /// Time the cycle still needs from sample `i` to the knee strike (0 if `i` is after it).
    pub fn remaining_to_knee_strike(&self, i: usize) -> f64 {
        (self.knee_strike.t - self.samples[i].t).max(0.0)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A synthetic cycle: q moves linearly, knee strike at 0.9 s of a 1 s step.
    pub fn synthetic() -> LimitCycleSamples {
        let sample =
            |t: f64| CycleSample { t, q: [t; 6], qd: [1.0; 6], qdd: [0.0; 6], phase: if t < 0.9 { 2 } else { 3 } };
        LimitCycleSamples {
            version: CYCLE_VERSION,
            generator: "test".into(),
            slope: 0.05,
            fixed_point: vec![0.0; 12],
            period: 1.0,
            step_length: 0.4,
            knee_strike: sample(0.9),
            samples: (0..100).map(|k| sample(k as f64 * 0.01)).collect(),
            controller: Vec::new(),
        }
    }

    #[test]
    fn samples_name_the_parameter_they_were_not_made_with() {
        let c = ControllerParams::default();
        let mut s = synthetic();
        assert!(s.check_made_with(&c).is_ok(), "an old file without parameters is not checked");
        s.controller = made_with(&c);
        assert!(s.check_made_with(&c).is_ok());
        let mut other = c.clone();
        crate::gaits::set_controller(&mut other, "Kp_hip", 100.0).unwrap();
        let e = s.check_made_with(&other).unwrap_err().0;
        assert!(e.contains("Kp_hip = 0") && e.contains("has 100"), "{e}");
        let slope = ControllerParams { phi: 0.0, ..c };
        assert!(s.check_made_with(&slope).unwrap_err().0.contains("phi ="));
    }

    #[test]
    fn nearest_is_eq_27() {
        let c = synthetic();
        let (i, d) = c.nearest(&[0.5; 6]);
        assert_eq!(i, 50);
        assert!(d < 1e-12);
        let (i, d) = c.nearest(&[0.505, 0.505, 0.505, 0.505, 0.505, 0.505]);
        assert!(i == 50 || i == 51);
        assert!((d - 0.005 * 6f64.sqrt()).abs() < 1e-12);
        // After the knee strike the restricted search stops at the last sample before it.
        let (i, _) = c.nearest_before_knee_strike(&[0.97; 6]);
        assert_eq!(c.samples[i].t, 0.89);
        assert!((c.remaining_to_knee_strike(i) - 0.01).abs() < 1e-12);
        assert_eq!(c.remaining_to_knee_strike(95), 0.0);
    }

    #[test]
    fn state_at_interpolates_and_extrapolates() {
        // A cycle sampled from q = sin t (all joints): Hermite interpolation is 4th-order accurate.
        let mut c = synthetic();
        let f = |t: f64| CycleSample { t, q: [t.sin(); 6], qd: [t.cos(); 6], qdd: [-t.sin(); 6], phase: 2 };
        c.samples = (0..100).map(|k| f(k as f64 * 0.01)).collect();
        c.knee_strike = f(0.9);
        for tau in [0.003, 0.4567, 0.8951, 0.8999] {
            let s = c.state_at(tau);
            assert!((s.q[0] - tau.sin()).abs() < 1e-10, "{tau}");
            assert!((s.qd[3] - tau.cos()).abs() < 1e-7, "{tau}");
        }
        let s = c.state_at(1.0);
        assert!((s.q[0] - (0.9f64.sin() + 0.1 * 0.9f64.cos())).abs() < 1e-14);
        assert_eq!(c.state_at(-1.0).q, c.samples[0].q);
    }

    #[test]
    fn time_at_phase_inverts_the_interpolant() {
        // A cycle whose phase q1 + q2 = sin(t) + 0.1 t^2 - 1.3 t decreases (rate cos t + 0.2 t - 1.3 < 0).
        let mut c = synthetic();
        let f = |t: f64| {
            let th: f64 = t.sin() + 0.1 * t * t - 1.3 * t;
            let (thd, thdd) = (t.cos() + 0.2 * t - 1.3, -t.sin() + 0.2);
            CycleSample {
                t,
                q: [th - 0.5, 0.5, t, t, t, t],
                qd: [thd, 0.0, 1.0, 1.0, 1.0, 1.0],
                qdd: [thdd, 0.0, 0.0, 0.0, 0.0, 0.0],
                phase: 2,
            }
        };
        c.samples = (0..100).map(|k| f(k as f64 * 0.01)).collect();
        c.knee_strike = f(0.9);
        assert!(c.phase_monotone());
        for tau in [0.0, 0.0031, 0.4567, 0.8951, 0.9] {
            let s = phase_of(&c.state_at(tau).q);
            assert!((c.time_at_phase(s) - tau).abs() < 1e-12, "{tau}: {}", c.time_at_phase(s));
        }
        // Outside: the first sample's time before it, the knee-strike rate after it.
        assert_eq!(c.time_at_phase(phase_of(&c.samples[0].q) + 0.1), 0.0);
        let ks = &c.knee_strike;
        let after = phase_of(&ks.q) + 0.2 * phase_rate(&ks.qd);
        assert!((c.time_at_phase(after) - 1.1).abs() < 1e-12);
        // The synthetic cycle's phase 2t increases: also monotone, and inverted.
        let s = synthetic();
        assert!(s.phase_monotone());
        assert!((s.time_at_phase(0.8) - 0.4).abs() < 1e-12);
        // Not monotone: refused.
        let mut c = synthetic();
        c.samples[40].q[0] = 5.0;
        assert!(!c.phase_monotone());
    }

    #[test]
    fn bad_files_are_refused_with_a_reason() {
        let text = serde_json::to_string(&synthetic()).unwrap();
        assert!(LimitCycleSamples::from_json(&text).is_ok());
        let mut c = synthetic();
        c.samples.swap(3, 4);
        assert!(c.validate().unwrap_err().0.contains("do not increase"));
        let mut c = synthetic();
        c.knee_strike.t = 2.0;
        assert!(c.validate().unwrap_err().0.contains("knee strike"));
        let mut c = synthetic();
        c.samples[7].qd[2] = f64::NAN;
        assert!(c.validate().unwrap_err().0.contains("sample 7"));
        let mut c = synthetic();
        c.version = 7;
        assert!(c.validate().unwrap_err().0.contains("version 7"));
        assert!(LimitCycleSamples::from_json("{}").unwrap_err().0.contains("missing field"));
    }
}
