//! Physical parameters of the biped (Table 1 of the paper, plus the ankle spring, slope, friction
//! and failure thresholds). Every field is settable; [`Params::validate`] names the offending field.

use std::fmt;

/// Index convention for the six segments: 0 stance foot, 1 stance leg, 2 torso, 3 swing thigh,
/// 4 swing shank, 5 swing foot (the paper's i = 1..6).
#[derive(Clone, Debug, PartialEq)]
pub struct Params {
    /// Segment masses, kg.
    pub m: [f64; 6],
    /// Segment lengths, m. `l[1]` must equal `l[3] + l[4]` and `l[0]` must equal `l[5]`
    /// (the legs and feet swap roles at every step).
    pub l: [f64; 6],
    /// Centre-of-mass distances, m (stance foot from the toe, stance leg from the HIP, torso and
    /// swing thigh from the hip, shank from the knee, swing foot from the heel).
    pub c: [f64; 6],
    /// Moments of inertia about the segment COMs, kg m^2.
    pub inertia: [f64; 6],
    /// Ankle spring (eq. 2) `tau_M = k0 - km * q2`, N m and N m / rad.
    pub k0: f64,
    pub km: f64,
    /// Ground slope, rad (positive: walking downhill along +Y).
    pub phi: f64,
    /// Gravitational acceleration, m/s^2.
    pub g0: f64,
    /// Coulomb friction coefficient at the stance foot.
    pub mu: f64,
    /// The hip below this height (normal to the ground) is a fall, m.
    pub fall_height: f64,
    /// Flat-landing tolerance, m: when a foot in the air touches the ground with one point, its other
    /// point strikes with it if it is within this height of the ground (the paper's flat landing);
    /// after the impact it stays off the ground, at rest normal to it, until it lands. 0: only the
    /// points on the ground strike (a toe-first landing is followed by a heel slap).
    pub landing_tol: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            m: [0.5, 10.0, 20.0, 6.8, 3.2, 0.5],
            l: [0.1, 0.8, 0.625, 0.4, 0.4, 0.1],
            c: [0.05, 0.28, 0.2, 0.163, 0.128, 0.05],
            inertia: [0.329, 2.06, 1.42, 0.899, 0.878, 0.329],
            k0: -10.0,
            km: 30.0,
            phi: 3.0_f64.to_radians(),
            g0: 9.81,
            mu: 0.8,
            fall_height: 0.4,
            landing_tol: 1e-3,
        }
    }
}

/// The fixed point of the walking gait at 3 degrees (`[q; qd]` just after a ground collision) with
/// [`Params::walking_preset`] and the walking controller (torso set point 1.75 rad, the paper's
/// gains), found by the in-process Newton search of `master::gait::find_gait_3deg` and checked
/// against it by a test there (`docs/results.md`, section 1).
pub const WALKING_GAIT_X0: [f64; 12] = [
    3.138164122173962,
    -1.4363604269111279,
    0.10683242742738643,
    -3.6697836974568823,
    0.0,
    1.376437137735047,
    0.0,
    -0.9552894828648294,
    0.9984079484590372,
    0.12785649614179315,
    0.0,
    -0.707675028299263,
];

impl Params {
    /// The stable reference-gait preset of the project notes (K0 = -35, KM = 50).
    pub fn walking_preset() -> Self {
        Params { k0: -35.0, km: 50.0, ..Params::default() }
    }

    pub fn total_mass(&self) -> f64 {
        self.m.iter().sum()
    }

    /// Checks every parameter; the error names the first offending one by its FMU variable name
    /// (1-based like the paper: `"m[2]"` is `m[1]` here, `"I[3]"` is `inertia[2]`).
    pub fn validate(&self) -> Result<(), ParamError> {
        for i in 0..6 {
            check_i("m", i, self.m[i], |v| v > 0.0, "must be a finite mass > 0 kg")?;
            check_i("l", i, self.l[i], |v| v > 0.0, "must be a finite length > 0 m")?;
            check_i("c", i, self.c[i], |v| v >= 0.0, "must be finite and >= 0 m")?;
            check_i("I", i, self.inertia[i], |v| v > 0.0, "must be finite and > 0 kg m^2")?;
        }
        for i in 0..6 {
            if self.c[i] > self.l[i] {
                return Err(ParamError::new(
                    &format!("c[{}]", i + 1),
                    &format!("COM distance {} exceeds the segment length l[{}] = {}", self.c[i], i + 1, self.l[i]),
                ));
            }
        }
        let leg = self.l[3] + self.l[4];
        if (self.l[1] - leg).abs() > 1e-9 * self.l[1] {
            return Err(ParamError::new(
                "l[2]",
                &format!(
                    "stance leg length {} must equal thigh + shank l[4] + l[5] = {} (legs swap at each step)",
                    self.l[1], leg
                ),
            ));
        }
        if (self.l[0] - self.l[5]).abs() > 1e-9 * self.l[0] {
            return Err(ParamError::new(
                "l[6]",
                &format!(
                    "swing foot length {} must equal the stance foot length l[1] = {} (feet swap at each step)",
                    self.l[5], self.l[0]
                ),
            ));
        }
        check("K0", self.k0, |_| true, "must be finite")?;
        check("KM", self.km, |_| true, "must be finite")?;
        check("phi", self.phi, |v| v.abs() < std::f64::consts::FRAC_PI_4, "slope must be finite and |phi| < pi/4 rad")?;
        check("g0", self.g0, |v| v > 0.0, "must be finite and > 0 m/s^2")?;
        check("mu", self.mu, |v| v >= 0.0, "friction coefficient must be finite and >= 0")?;
        check(
            "fall_height",
            self.fall_height,
            |v| v >= 0.0 && v < self.l[1] + self.l[0],
            "must be finite, >= 0 and below the leg length",
        )?;
        check(
            "landing_tol",
            self.landing_tol,
            |v| (0.0..=0.5 * self.l[0]).contains(&v),
            "flat-landing tolerance must be finite, >= 0 m and at most half the foot length",
        )?;
        Ok(())
    }
}

fn check_i(name: &str, i: usize, v: f64, ok: impl Fn(f64) -> bool, msg: &str) -> Result<(), ParamError> {
    if v.is_finite() && ok(v) {
        Ok(())
    } else {
        Err(ParamError::new(&format!("{name}[{}]", i + 1), &format!("{msg} (got {v})")))
    }
}

fn check(name: &str, v: f64, ok: impl Fn(f64) -> bool, msg: &str) -> Result<(), ParamError> {
    if v.is_finite() && ok(v) {
        Ok(())
    } else {
        Err(ParamError::new(name, &format!("{msg} (got {v})")))
    }
}

/// A rejected parameter or initial-state value. `name` is the variable, e.g. `"m[2]"`, `"phi"`, `"q0[1]"`.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamError {
    pub name: String,
    pub message: String,
}

impl ParamError {
    pub fn new(name: &str, message: &str) -> Self {
        ParamError { name: name.to_string(), message: message.to_string() }
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid {}: {}", self.name, self.message)
    }
}

impl std::error::Error for ParamError {}

#[cfg(test)]
#[allow(clippy::type_complexity)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_table1() {
        let p = Params::default();
        p.validate().unwrap();
        assert_eq!(p.total_mass(), 41.0);
        assert!((p.phi - 0.05235987755982988).abs() < 1e-17);
    }

    #[test]
    fn errors_name_the_variable() {
        let cases: Vec<(Box<dyn Fn(&mut Params)>, &str)> = vec![
            (Box::new(|p: &mut Params| p.m[2] = -1.0), "m[3]"),
            (Box::new(|p: &mut Params| p.m[0] = f64::NAN), "m[1]"),
            (Box::new(|p: &mut Params| p.l[4] = 0.0), "l[5]"),
            (Box::new(|p: &mut Params| p.l[1] = 0.9), "l[2]"),
            (Box::new(|p: &mut Params| p.l[5] = 0.12), "l[6]"),
            (Box::new(|p: &mut Params| p.c[3] = 0.5), "c[4]"),
            (Box::new(|p: &mut Params| p.inertia[5] = 0.0), "I[6]"),
            (Box::new(|p: &mut Params| p.k0 = f64::INFINITY), "K0"),
            (Box::new(|p: &mut Params| p.km = f64::NAN), "KM"),
            (Box::new(|p: &mut Params| p.phi = 1.0), "phi"),
            (Box::new(|p: &mut Params| p.g0 = 0.0), "g0"),
            (Box::new(|p: &mut Params| p.mu = -0.1), "mu"),
            (Box::new(|p: &mut Params| p.fall_height = 2.0), "fall_height"),
        ];
        for (f, name) in cases {
            let mut p = Params::default();
            f(&mut p);
            let e = p.validate().unwrap_err();
            assert_eq!(e.name, name, "{e}");
            assert!(e.to_string().contains(name));
        }
    }
}
