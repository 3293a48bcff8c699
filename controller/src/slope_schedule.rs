//! Set points scheduled on the slope, beyond the paper: below the gait's design slope the torso set point leans forward and the swing thigh's target swings higher.
//!
//! The gravity compensation (eq. 16-18 and its toe term) makes the robot's *shape* move as on the
//! design slope `phi0`, but not its rotation as one body about the stance toe, which only gravity
//! drives: on a shallower slope that rotation gets less energy, the heel rises later each step and
//! below about 2° the swing foot scuffs (docs/results.md section 6). On a shallower slope the
//! energy has to come from the actuators. The schedule moves two set points linearly with the
//! slope's shortfall `min(phi - phi0, 0)` (rad, never positive):
//!
//! ```text
//! theta4d_eff = theta4d + theta4d_slope * min(phi - phi0, 0)
//! hip_b_eff   = hip_b   + hip_b_slope   * min(phi - phi0, 0)
//! ```
//!
//! With `theta4d_slope > 0` the torso leans forward on a shallower slope: its weight sits further
//! ahead of the stance foot, the torso loop's reaction on the stance leg pushes it forward, and
//! the heel rises earlier. With `hip_b_slope < 0` the swing thigh is carried further forward,
//! which keeps the clearance of the longer, faster swing. Above the design slope gravity supplies
//! more than the gait needs and the compensation alone suffices (the schedule is one-sided: a
//! two-sided one, leaning back on steeper slopes, scuffs from 4° on). Both rates are 0 by default
//! (no schedule); `phi` is a parameter, so the effective set points are constants of a run.

use crate::params::ControllerParams;
use crate::swing::SwingShaping;

/// The two rates (the controller FMU's names in brackets).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SlopeSchedule {
    /// Torso set point per radian of slope below `phi0` (`theta4d_slope`, rad/rad).
    pub theta4d: f64,
    /// Thigh saturation `hip_b` per radian of slope below `phi0` (`hip_b_slope`, rad/rad).
    pub hip_b: f64,
}

/// The controller FMU's parameters of [`SlopeSchedule`]: (name, unit, description).
pub const PARAMETERS: [(&str, &str, &str); 2] = [
    (
        "theta4d_slope",
        "1",
        "Slope schedule of the torso set point: theta4d_eff = theta4d + theta4d_slope min(phi - phi0, 0) (rad per rad of slope below phi0; > 0 leans the torso forward on shallower slopes; 0 = off)",
    ),
    (
        "hip_b_slope",
        "1",
        "Slope schedule of the thigh saturation: hip_b_eff = hip_b + hip_b_slope min(phi - phi0, 0) (rad per rad of slope below phi0; < 0 carries the swing thigh further forward on shallower slopes; 0 = off)",
    ),
];

impl SlopeSchedule {
    /// The values in the order of [`PARAMETERS`].
    pub fn values(&self) -> [f64; 2] {
        [self.theta4d, self.hip_b]
    }

    /// The value `i` of [`PARAMETERS`], to be written.
    pub fn value_mut(&mut self, i: usize) -> &mut f64 {
        match i {
            0 => &mut self.theta4d,
            _ => &mut self.hip_b,
        }
    }

    /// From the values in the order of [`PARAMETERS`].
    pub fn from_values(v: [f64; 2]) -> Self {
        SlopeSchedule { theta4d: v[0], hip_b: v[1] }
    }
}

/// The slope's shortfall `min(phi - phi0, 0)`, rad (never positive).
pub fn shortfall(p: &ControllerParams) -> f64 {
    (p.phi - p.phi0).min(0.0)
}

/// The torso set point on the controller's slope, rad.
pub fn torso_setpoint(p: &ControllerParams) -> f64 {
    p.torso_setpoint + p.slope_schedule.theta4d * shortfall(p)
}

/// The swing-leg loops on the controller's slope (`hip_b` moved).
pub fn swing(p: &ControllerParams) -> SwingShaping {
    SwingShaping { hip_b: p.swing.hip_b + p.slope_schedule.hip_b * shortfall(p), ..p.swing }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::THREE_DEG;

    fn scheduled(phi: f64) -> ControllerParams {
        ControllerParams {
            phi,
            slope_schedule: SlopeSchedule { theta4d: 8.0, hip_b: -1.5 },
            ..ControllerParams::default()
        }
    }

    #[test]
    fn the_schedule_acts_below_the_design_slope_only() {
        let base = ControllerParams::default();
        // at and above phi0 nothing moves
        for phi in [THREE_DEG, THREE_DEG + 0.01, 0.1] {
            let p = scheduled(phi);
            assert_eq!(torso_setpoint(&p), base.torso_setpoint);
            assert_eq!(swing(&p), base.swing);
        }
        // below it, linearly in the shortfall
        let p = scheduled(0.0);
        assert!((torso_setpoint(&p) - (base.torso_setpoint - 8.0 * THREE_DEG)).abs() < 1e-15);
        assert!((swing(&p).hip_b - (base.swing.hip_b + 1.5 * THREE_DEG)).abs() < 1e-15);
        assert_eq!(SwingShaping { hip_b: base.swing.hip_b, ..swing(&p) }, base.swing);
        // off by default, on any slope
        let p = ControllerParams { phi: 0.0, ..ControllerParams::default() };
        assert_eq!((torso_setpoint(&p), swing(&p)), (p.torso_setpoint, p.swing));
    }

    #[test]
    fn the_pd_law_reads_the_scheduled_torso_set_point() {
        let p = scheduled(0.0);
        let q = [3.0, -1.5, 0.2, -3.5, -0.2, 2.0];
        let e = crate::pd::torso_error(&p, &q);
        assert!((e - (torso_setpoint(&p) - 1.7)).abs() < 1e-12, "{e}");
    }

    #[test]
    fn values_round_trip_in_parameter_order() {
        let s = SlopeSchedule { theta4d: 1.0, hip_b: 2.0 };
        assert_eq!(SlopeSchedule::from_values(s.values()), s);
        let mut t = SlopeSchedule::default();
        for (i, v) in s.values().into_iter().enumerate() {
            *t.value_mut(i) = v;
        }
        assert_eq!(t, s);
    }
}
