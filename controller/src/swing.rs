//! Swing-leg shaping beyond the paper: a hip PD toward a thigh angle indexed by the stance leg's angle, and a knee PD toward a flexed angle switched off by the thigh.
//!
//! The paper's law (eq. 15) actuates only the torso (`tau3`) and the swing foot (`tau6`); the
//! swing hip and knee are passive, so its gait is whatever the passive swing leg does. A designed
//! gait needs the swing leg placed (hybrid-zero-dynamics control does it with virtual constraints
//! along a phase variable; Westervelt, Grizzle et al.). This module adds two such loops, both off
//! by default (zero gains: the paper's law, bit for bit):
//!
//! * **Hip** (`tau4`, between the stance leg and the swing thigh). The phase variable is the stance
//!   leg's angle past the normal, `s = pi/2 - th2` (`th2 = q1 + q2`; monotone over a step). The
//!   thigh's absolute angle `th4 = q1 + q2 + q4` is driven toward
//!   `th4d(s) = -pi/2 + b tanh((h s + c) / b)`: the thigh swings `h` times as fast as the stance
//!   leg rotates, `c` ahead of the mirror image, saturating at `b` ahead of straight down.
//!   `tau4 = Kp (th4d - th4) + Kd (th4d' - th4')`, `th4d' = (dth4d/ds) s'`.
//! * **Knee** (`tau5`, the swing knee, only while it is free: phases 1, 2 and 5). The target is
//!   the flexed angle `q5f` (< 0) until the thigh is `bk` ahead of straight down, then 0 (full
//!   extension, which ends in the knee strike): `q5d = q5f (1 - sigma((th4 + pi/2 - bk) / w))`, a
//!   logistic switch of width `w` (0: a step). `tau5 = Kp (q5d - q5) - Kd q5'`.
//!
//! These are the two terms an independent probe of this model found to give stable gaits with an
//! upright torso (`../shared/paper-notes.md`); docs/results.md section 6 documents them and the
//! gaits designed with them.

use std::f64::consts::FRAC_PI_2;

use crate::phase;

/// Gains and shape of the swing-leg loops (the controller FMU's names in brackets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingShaping {
    /// Hip proportional gain (`Kp_hip`, N m/rad; 0 = off).
    pub kp_hip: f64,
    /// Hip derivative gain (`Kd_hip`, N m s/rad).
    pub kd_hip: f64,
    /// Thigh-to-stance-leg rate ratio `h` (`hip_h`, 1).
    pub hip_h: f64,
    /// Thigh lead `c` (`hip_c`, rad).
    pub hip_c: f64,
    /// Thigh saturation `b` ahead of straight down (`hip_b`, rad, > 0).
    pub hip_b: f64,
    /// Knee proportional gain (`Kp_knee`, N m/rad; 0 = off).
    pub kp_knee: f64,
    /// Knee derivative gain (`Kd_knee`, N m s/rad).
    pub kd_knee: f64,
    /// Flexed knee target `q5f` (`knee_flex`, rad, <= 0).
    pub knee_flex: f64,
    /// Thigh angle ahead of straight down at which the knee target switches to 0 (`knee_switch`, rad).
    pub knee_switch: f64,
    /// Width of the switch (`knee_switch_width`, rad; 0 = a step).
    pub knee_switch_width: f64,
}

impl Default for SwingShaping {
    /// Off (zero gains); the shape of the notes' probe.
    fn default() -> Self {
        SwingShaping {
            kp_hip: 0.0,
            kd_hip: 0.0,
            hip_h: 2.392,
            hip_c: 0.115,
            hip_b: 0.337,
            kp_knee: 0.0,
            kd_knee: 0.0,
            knee_flex: -0.681,
            knee_switch: 0.254,
            knee_switch_width: 0.02,
        }
    }
}

/// The controller FMU's parameters of [`SwingShaping`], in the order of [`SwingShaping::values`]:
/// (name, unit, description).
pub const PARAMETERS: [(&str, &str, &str); 10] = [
    ("Kp_hip", "N.m/rad", "Swing-hip PD proportional gain on tau4 toward the thigh target along the stance leg's angle (0 = off, the paper's law)"),
    ("Kd_hip", "N.m.s/rad", "Swing-hip PD derivative gain (on the rate of the thigh's error)"),
    ("hip_h", "1", "Thigh target slope h: th4d = -pi/2 + b tanh((h (pi/2 - q1 - q2) + c) / b)"),
    ("hip_c", "rad", "Thigh target offset c (lead ahead of the stance leg's mirror image)"),
    ("hip_b", "rad", "Thigh target saturation b ahead of and behind straight down (> 0)"),
    ("Kp_knee", "N.m/rad", "Swing-knee PD proportional gain on tau5 while the knee is free (0 = off)"),
    ("Kd_knee", "N.m.s/rad", "Swing-knee PD derivative gain"),
    ("knee_flex", "rad", "Flexed swing-knee target (<= 0) until the thigh is knee_switch ahead of straight down"),
    ("knee_switch", "rad", "Thigh angle ahead of straight down at which the knee target switches to 0 (extension)"),
    ("knee_switch_width", "rad", "Width of the knee target's logistic switch (0 = a step)"),
];

/// The phase variable `s = pi/2 - (q1 + q2)` and its rate.
pub fn phase_variable(q: &[f64; 6], qd: &[f64; 6]) -> (f64, f64) {
    (FRAC_PI_2 - (q[0] + q[1]), -(qd[0] + qd[1]))
}

impl SwingShaping {
    /// The values in the order of [`PARAMETERS`].
    pub fn values(&self) -> [f64; 10] {
        [
            self.kp_hip,
            self.kd_hip,
            self.hip_h,
            self.hip_c,
            self.hip_b,
            self.kp_knee,
            self.kd_knee,
            self.knee_flex,
            self.knee_switch,
            self.knee_switch_width,
        ]
    }

    /// The value `i` of [`PARAMETERS`], to be written.
    pub fn value_mut(&mut self, i: usize) -> &mut f64 {
        match i {
            0 => &mut self.kp_hip,
            1 => &mut self.kd_hip,
            2 => &mut self.hip_h,
            3 => &mut self.hip_c,
            4 => &mut self.hip_b,
            5 => &mut self.kp_knee,
            6 => &mut self.kd_knee,
            7 => &mut self.knee_flex,
            8 => &mut self.knee_switch,
            _ => &mut self.knee_switch_width,
        }
    }

    /// From the values in the order of [`PARAMETERS`].
    pub fn from_values(v: [f64; 10]) -> Self {
        let mut s = SwingShaping::default();
        for (i, x) in v.into_iter().enumerate() {
            *s.value_mut(i) = x;
        }
        s
    }

    /// `true` if either loop has a gain.
    pub fn is_on(&self) -> bool {
        self.kp_hip != 0.0 || self.kd_hip != 0.0 || self.kp_knee != 0.0 || self.kd_knee != 0.0
    }

    /// The thigh target `th4d(s)` and its slope `dth4d/ds`.
    pub fn thigh_target(&self, s: f64) -> (f64, f64) {
        let b = self.hip_b;
        let t = ((self.hip_h * s + self.hip_c) / b).tanh();
        (-FRAC_PI_2 + b * t, self.hip_h * (1.0 - t * t))
    }

    /// The knee target for the thigh angle `th4`.
    pub fn knee_target(&self, th4: f64) -> f64 {
        let x = th4 + FRAC_PI_2 - self.knee_switch;
        let on = if self.knee_switch_width > 0.0 {
            1.0 / (1.0 + (-x / self.knee_switch_width).exp())
        } else if x >= 0.0 {
            1.0
        } else {
            0.0
        };
        self.knee_flex * (1.0 - on)
    }

    /// `[0, 0, 0, tau4, tau5, 0]` at `(q, qd)` in the plant's `phase` (the knee loop only while the
    /// knee is free).
    pub fn torques(&self, q: &[f64; 6], qd: &[f64; 6], phase: i32) -> [f64; 6] {
        let mut tau = [0.0; 6];
        if !self.is_on() {
            return tau;
        }
        let (s, sd) = phase_variable(q, qd);
        let th4 = q[0] + q[1] + q[3];
        let th4d_rate = qd[0] + qd[1] + qd[3];
        let (target, slope) = self.thigh_target(s);
        tau[3] = self.kp_hip * plant::impact::wrap_pi(target - th4) + self.kd_hip * (slope * sd - th4d_rate);
        if !phase::knee_locked(phase) {
            tau[4] = self.kp_knee * (self.knee_target(th4) - q[4]) - self.kd_knee * qd[4];
        }
        tau
    }

    /// Checks every value; the error names the first offending one by its FMU variable name.
    pub fn validate(&self) -> Result<(), plant::params::ParamError> {
        use plant::params::ParamError;
        for (name, v) in
            [("Kp_hip", self.kp_hip), ("Kd_hip", self.kd_hip), ("Kp_knee", self.kp_knee), ("Kd_knee", self.kd_knee)]
        {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ParamError::new(name, &format!("gain must be finite and >= 0 (got {v})")));
            }
        }
        for (name, v) in [("hip_h", self.hip_h), ("hip_c", self.hip_c), ("knee_switch", self.knee_switch)] {
            if !v.is_finite() {
                return Err(ParamError::new(name, &format!("must be finite (got {v})")));
            }
        }
        if !(self.hip_b.is_finite() && self.hip_b > 0.0) {
            return Err(ParamError::new("hip_b", &format!("must be finite and > 0 (got {})", self.hip_b)));
        }
        if !(self.knee_flex.is_finite() && self.knee_flex <= 0.0) {
            return Err(ParamError::new("knee_flex", &format!("must be finite and <= 0 (got {})", self.knee_flex)));
        }
        if !(self.knee_switch_width.is_finite() && self.knee_switch_width >= 0.0) {
            return Err(ParamError::new(
                "knee_switch_width",
                &format!("must be finite and >= 0 (got {})", self.knee_switch_width),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn on() -> SwingShaping {
        SwingShaping { kp_hip: 440.7, kd_hip: 28.8, kp_knee: 143.4, kd_knee: 11.65, ..Default::default() }
    }

    #[test]
    fn off_by_default() {
        let s = SwingShaping::default();
        assert!(!s.is_on());
        assert_eq!(s.torques(&[3.0, -1.2, -0.5, -3.9, -0.3, 1.5], &[0.1; 6], 1), [0.0; 6]);
        s.validate().unwrap();
    }

    #[test]
    fn hand_computed_hip_and_knee() {
        let p = on();
        let q = [3.1, -1.3, -0.5, -3.4, -0.2, 1.5];
        let qd = [0.0, -0.8, 0.6, 1.1, -2.0, 0.3];
        let th2 = 3.1 - 1.3;
        let s = FRAC_PI_2 - th2;
        let sd = 0.8;
        let t = ((2.392 * s + 0.115) / 0.337f64).tanh();
        let th4d = -FRAC_PI_2 + 0.337 * t;
        let th4 = th2 - 3.4;
        let tau4 = 440.7 * (th4d - th4) + 28.8 * (2.392 * (1.0 - t * t) * sd - (0.0 - 0.8 + 1.1));
        let x = th4 + FRAC_PI_2 - 0.254;
        let q5d = -0.681 * (1.0 - 1.0 / (1.0 + (-x / 0.02f64).exp()));
        let tau5 = 143.4 * (q5d + 0.2) - 11.65 * -2.0;
        for phase in [1, 2, 5] {
            let tau = p.torques(&q, &qd, phase);
            assert!((tau[3] - tau4).abs() < 1e-10, "{tau:?} {tau4}");
            assert!((tau[4] - tau5).abs() < 1e-10, "{tau:?} {tau5}");
            assert_eq!([tau[0], tau[1], tau[2], tau[5]], [0.0; 4]);
        }
        // the knee loop is off while the knee is locked
        for phase in [3, 4] {
            let tau = p.torques(&q, &qd, phase);
            assert_eq!(tau[4], 0.0);
            assert!((tau[3] - tau4).abs() < 1e-10);
        }
    }

    #[test]
    fn targets_have_their_shape() {
        let p = on();
        // the thigh target saturates at b ahead of / behind straight down
        assert!((p.thigh_target(10.0).0 - (-FRAC_PI_2 + 0.337)).abs() < 1e-9);
        assert!((p.thigh_target(-10.0).0 - (-FRAC_PI_2 - 0.337)).abs() < 1e-9);
        // its slope is h at the centre
        let s0 = -0.115 / 2.392;
        assert!((p.thigh_target(s0).1 - 2.392).abs() < 1e-12);
        let h = 1e-6;
        let fd = (p.thigh_target(0.1 + h).0 - p.thigh_target(0.1 - h).0) / (2.0 * h);
        assert!((fd - p.thigh_target(0.1).1).abs() < 1e-7);
        // the knee flexed behind the switch, extended ahead, half way at it
        assert!((p.knee_target(-FRAC_PI_2) - -0.681).abs() < 1e-5);
        assert!(p.knee_target(-FRAC_PI_2 + 0.5).abs() < 1e-5);
        assert!((p.knee_target(-FRAC_PI_2 + 0.254) - -0.3405).abs() < 1e-12);
        let step = SwingShaping { knee_switch_width: 0.0, ..p };
        assert_eq!(step.knee_target(-FRAC_PI_2 + 0.2539), -0.681);
        assert_eq!(step.knee_target(-FRAC_PI_2 + 0.254), 0.0);
    }

    #[test]
    fn values_follow_the_parameter_table() {
        let p = on();
        assert_eq!(SwingShaping::from_values(p.values()), p);
        assert_eq!(p.values()[0], p.kp_hip);
        assert_eq!(p.values()[9], p.knee_switch_width);
        for (i, (name, _, _)) in PARAMETERS.iter().enumerate() {
            let mut q = p;
            *q.value_mut(i) = -7.0;
            if q.validate().is_err() {
                assert_eq!(q.validate().unwrap_err().name, *name);
            }
        }
    }

    #[test]
    fn errors_name_the_fmu_variable() {
        type Case = (fn(&mut SwingShaping), &'static str);
        let cases: Vec<Case> = vec![
            (|p| p.kp_hip = -1.0, "Kp_hip"),
            (|p| p.kd_knee = f64::NAN, "Kd_knee"),
            (|p| p.hip_b = 0.0, "hip_b"),
            (|p| p.knee_flex = 0.1, "knee_flex"),
            (|p| p.knee_switch_width = -0.1, "knee_switch_width"),
            (|p| p.hip_h = f64::INFINITY, "hip_h"),
        ];
        for (f, name) in cases {
            let mut p = on();
            f(&mut p);
            assert_eq!(p.validate().unwrap_err().name, name);
        }
    }
}
