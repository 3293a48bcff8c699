//! Parameters of the walking controller: the PD gains and set points of eq. 15, the slopes of the
//! gravity compensation (eq. 16-18), and the controller's own copy of the model parameters.

use crate::slope_schedule::SlopeSchedule;
use crate::swing::SwingShaping;
use plant::params::{ParamError, Params};
use std::f64::consts::FRAC_PI_4;

/// Everything the walking controller needs. The names in the field docs are the controller FMU's
/// variable names, which [`ControllerParams::validate`] uses in its errors.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerParams {
    /// Torso loop proportional gain (`Kp4`, N m/rad; paper 150).
    pub kp4: f64,
    /// Torso loop derivative gain (`Kd4`, N m s/rad; paper 100).
    pub kd4: f64,
    /// Swing-foot loop proportional gain (`Kp6`, N m/rad; paper 80).
    pub kp6: f64,
    /// Swing-foot loop derivative gain (`Kd6`, N m s/rad; paper 10).
    pub kd6: f64,
    /// Set point of the absolute torso angle `th3 = q1+q2+q3` (`theta4d`, rad; the paper's
    /// `theta4^d`). Default 1.75 rad (the notes' walking preset); the paper's 80 deg is
    /// [`ControllerParams::paper`].
    pub torso_setpoint: f64,
    /// Set point of the absolute swing-foot angle `th6 = q1+q2+q4+q5+q6` (`theta6d`, rad); 0 is a
    /// swing foot parallel to the ground.
    pub theta6_setpoint: f64,
    /// The slope the robot actually walks on (`phi`, rad).
    pub phi: f64,
    /// The slope the gait was designed for (`phi0`, rad). With `phi == phi0` the gravity
    /// compensation is zero.
    pub phi0: f64,
    /// Apply the gravity compensation of eq. 18 (`gravity_compensation`).
    pub gravity_compensation: bool,
    /// Gain of the toe term of the gravity compensation, beyond the paper (`gc_toe`, 0 to 1;
    /// 0, the default, is eq. 18 alone; [`crate::gravity_comp::toe_compensation`]).
    pub gc_toe: f64,
    /// The controller's own copy of the model parameters (`m[i]`, `l[i]`, `c[i]`, `I[i]`, `g0`,
    /// `K0`, `KM`), used by the gravity compensation; it may differ from the plant's (model mismatch).
    /// `model.phi` is **not** used: the compensation evaluates the gravity vector with
    /// [`ControllerParams::phi`] and [`ControllerParams::phi0`]. The spring (`K0`, `KM`) is used by
    /// the H-infinity computed torque and the hold law's feedforward; the friction and fall-height
    /// fields are not used.
    pub model: Params,
    /// The swing-leg loops beyond the paper (hip and knee, [`crate::swing`]); off by default.
    pub swing: SwingShaping,
    /// The set points' schedule below the design slope, beyond the paper
    /// ([`crate::slope_schedule`]); off by default.
    pub slope_schedule: SlopeSchedule,
}

/// 3 degrees, the paper's slope.
pub const THREE_DEG: f64 = 3.0 * std::f64::consts::PI / 180.0;

impl Default for ControllerParams {
    /// The walking preset: paper gains, torso set point 1.75 rad, `phi = phi0 = 3 deg`, gravity
    /// compensation on, model [`Params::walking_preset`].
    fn default() -> Self {
        ControllerParams {
            kp4: 150.0,
            kd4: 100.0,
            kp6: 80.0,
            kd6: 10.0,
            torso_setpoint: 1.75,
            theta6_setpoint: 0.0,
            phi: THREE_DEG,
            phi0: THREE_DEG,
            gravity_compensation: true,
            gc_toe: 0.0,
            model: Params::walking_preset(),
            swing: SwingShaping::default(),
            slope_schedule: SlopeSchedule::default(),
        }
    }
}

impl ControllerParams {
    /// The paper's printed values: torso set point 80 deg and Table 1 (`Params::default()`).
    /// The notes found no stable gait with them; kept as a documented preset.
    pub fn paper() -> Self {
        ControllerParams { torso_setpoint: 80f64.to_radians(), model: Params::default(), ..ControllerParams::default() }
    }

    /// `beta = phi0 - phi` of eq. 16.
    pub fn beta(&self) -> f64 {
        self.phi0 - self.phi
    }

    /// Checks every value; the error names the first offending one by its FMU variable name
    /// (`"Kp4"`, `"theta4d"`, `"phi0"`, `"m[3]"`, `"g0"`, ...).
    pub fn validate(&self) -> Result<(), ParamError> {
        for (name, v) in [("Kp4", self.kp4), ("Kd4", self.kd4), ("Kp6", self.kp6), ("Kd6", self.kd6)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ParamError::new(name, &format!("gain must be finite and >= 0 (got {v})")));
            }
        }
        for (name, v) in [("theta4d", self.torso_setpoint), ("theta6d", self.theta6_setpoint)] {
            if !v.is_finite() {
                return Err(ParamError::new(name, &format!("set point must be finite (got {v})")));
            }
        }
        for (name, v) in [("phi", self.phi), ("phi0", self.phi0)] {
            if !(v.is_finite() && v.abs() < FRAC_PI_4) {
                return Err(ParamError::new(name, &format!("slope must be finite and |{name}| < pi/4 rad (got {v})")));
            }
        }
        if !(self.gc_toe.is_finite() && (0.0..=1.0).contains(&self.gc_toe)) {
            return Err(ParamError::new("gc_toe", &format!("gain must be within 0 and 1 (got {})", self.gc_toe)));
        }
        for (i, v) in self.slope_schedule.values().into_iter().enumerate() {
            if !v.is_finite() {
                let name = crate::slope_schedule::PARAMETERS[i].0;
                return Err(ParamError::new(name, &format!("rate must be finite (got {v})")));
            }
        }
        self.swing.validate()?;
        // the scheduled swing loops must be valid on this slope too (a positive hip_b)
        let on_slope = crate::slope_schedule::swing(self);
        if on_slope.validate().is_err() {
            return Err(ParamError::new(
                "hip_b_slope",
                &format!("makes hip_b on phi = {} rad {} (it must stay > 0)", self.phi, on_slope.hip_b),
            ));
        }
        // The model copy's own slope is not used; check it with the actual one so that a stale
        // value cannot produce a misleading error.
        Params { phi: self.phi, ..self.model.clone() }.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_documented_values() {
        let p = ControllerParams::default();
        p.validate().unwrap();
        assert_eq!((p.kp4, p.kd4, p.kp6, p.kd6), (150.0, 100.0, 80.0, 10.0));
        assert_eq!(p.torso_setpoint, 1.75);
        assert_eq!(p.model, Params::walking_preset());
        assert_eq!(p.beta(), 0.0);
        let q = ControllerParams::paper();
        q.validate().unwrap();
        assert!((q.torso_setpoint - 1.3962634015954636).abs() < 1e-15);
        assert_eq!(q.model, Params::default());
    }

    #[test]
    fn errors_name_the_fmu_variable() {
        type Case = (fn(&mut ControllerParams), &'static str);
        let cases: Vec<Case> = vec![
            (|p| p.kp4 = -1.0, "Kp4"),
            (|p| p.kd4 = f64::NAN, "Kd4"),
            (|p| p.kp6 = f64::INFINITY, "Kp6"),
            (|p| p.kd6 = -0.5, "Kd6"),
            (|p| p.torso_setpoint = f64::NAN, "theta4d"),
            (|p| p.slope_schedule.theta4d = f64::NAN, "theta4d_slope"),
            // 3 degrees below phi0 this rate takes hip_b below 0
            (
                |p| {
                    p.phi = 0.0;
                    p.slope_schedule.hip_b = 10.0
                },
                "hip_b_slope",
            ),
            (|p| p.theta6_setpoint = f64::INFINITY, "theta6d"),
            (|p| p.phi = 1.0, "phi"),
            (|p| p.phi0 = -0.9, "phi0"),
            (|p| p.model.m[2] = 0.0, "m[3]"),
            (|p| p.model.inertia[0] = -1.0, "I[1]"),
            (|p| p.model.g0 = 0.0, "g0"),
        ];
        for (f, name) in cases {
            let mut p = ControllerParams::default();
            f(&mut p);
            assert_eq!(p.validate().unwrap_err().name, name);
        }
        // a stale model.phi is ignored
        let p =
            ControllerParams { model: Params { phi: 2.0, ..Params::walking_preset() }, ..ControllerParams::default() };
        p.validate().unwrap();
    }
}
