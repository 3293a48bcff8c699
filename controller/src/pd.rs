//! The PD loops of eq. 15, with the joint assignment of the project notes.
//!
//! The paper labels the torso loop `tau4`/`theta4`, but the torso is joint 3: the torso loop acts
//! through `tau3` (the torque between stance leg and torso) on the absolute torso angle
//! `th3 = q1+q2+q3`; the swing-foot loop acts through `tau6` (swing ankle) on the absolute
//! swing-foot angle `th6 = q1+q2+q4+q5+q6`:
//!
//! ```text
//! tau3 = Kp4 (theta4d - th3) - Kd4 d(th3)/dt
//! tau6 = Kp6 (theta6d - th6) - Kd6 d(th6)/dt
//! ```
//!
//! The angle errors are wrapped to `(-pi, pi]` (the relabelling keeps the relative angles in any
//! `2 pi` branch, so `th6` may come out as `th6 +- 2 pi`). Every other torque is zero.

use crate::params::ControllerParams;
use plant::impact::wrap_pi;

/// Absolute torso angle `th3 = q1 + q2 + q3` (the paper's `theta4`), not wrapped.
pub fn torso_angle(q: &[f64; 6]) -> f64 {
    q[0] + q[1] + q[2]
}

/// Rate of [`torso_angle`].
pub fn torso_rate(qd: &[f64; 6]) -> f64 {
    qd[0] + qd[1] + qd[2]
}

/// Absolute swing-foot angle `th6 = q1 + q2 + q4 + q5 + q6`, not wrapped.
pub fn swing_foot_angle(q: &[f64; 6]) -> f64 {
    q[0] + q[1] + q[3] + q[4] + q[5]
}

/// Rate of [`swing_foot_angle`].
pub fn swing_foot_rate(qd: &[f64; 6]) -> f64 {
    qd[0] + qd[1] + qd[3] + qd[4] + qd[5]
}

/// Torso set-point error `wrap(theta4d - th3)`, rad, with `theta4d` on the controller's slope
/// ([`crate::slope_schedule::torso_setpoint`]; `theta4d` itself unless a schedule is set).
pub fn torso_error(p: &ControllerParams, q: &[f64; 6]) -> f64 {
    wrap_pi(crate::slope_schedule::torso_setpoint(p) - torso_angle(q))
}

/// Swing-foot set-point error `wrap(theta6d - th6)`, rad.
pub fn swing_foot_error(p: &ControllerParams, q: &[f64; 6]) -> f64 {
    wrap_pi(p.theta6_setpoint - swing_foot_angle(q))
}

/// Eq. 15: `[0, 0, tau3, 0, 0, tau6]`.
pub fn pd_torques(p: &ControllerParams, q: &[f64; 6], qd: &[f64; 6]) -> [f64; 6] {
    let mut tau = [0.0; 6];
    tau[2] = p.kp4 * torso_error(p, q) - p.kd4 * torso_rate(qd);
    tau[5] = p.kp6 * swing_foot_error(p, q) - p.kd6 * swing_foot_rate(qd);
    tau
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_cases() {
        let p = ControllerParams::default();
        // th3 = 3 - 1.5 + 0.2 = 1.7, th3' = 0.1 - 0.2 + 0.3 = 0.2
        // th6 = 3 - 1.5 - 3.5 - 0.2 + 2.0 = -0.2, th6' = 0.1 - 0.2 + 0.4 - 0.5 + 0.6 = 0.4
        let q = [3.0, -1.5, 0.2, -3.5, -0.2, 2.0];
        let qd = [0.1, -0.2, 0.3, 0.4, -0.5, 0.6];
        let tau = pd_torques(&p, &q, &qd);
        let tau3 = 150.0 * (1.75 - 1.7) - 100.0 * 0.2; // -12.5
        let tau6 = 80.0 * (0.0 - -0.2) - 10.0 * 0.4; // 12
        assert!((tau[2] - tau3).abs() < 1e-12, "{tau:?}");
        assert!((tau[5] - tau6).abs() < 1e-12, "{tau:?}");
        assert!((tau3 + 12.5).abs() < 1e-12 && (tau6 - 12.0).abs() < 1e-12);
        assert_eq!([tau[0], tau[1], tau[3], tau[4]], [0.0; 4]);

        // other gains and set points, at rest
        let p = ControllerParams {
            kp4: 10.0,
            kd4: 1.0,
            kp6: 2.0,
            kd6: 3.0,
            torso_setpoint: 1.5,
            theta6_setpoint: 0.1,
            ..ControllerParams::default()
        };
        let q = [std::f64::consts::PI, -1.3, -0.5, -3.7, 0.0, 1.9]; // th3 = pi - 1.8, th6 = pi - 3.1
        let tau = pd_torques(&p, &q, &[0.0; 6]);
        let pi = std::f64::consts::PI;
        assert!((tau[2] - 10.0 * (1.5 - (pi - 1.8))).abs() < 1e-12);
        assert!((tau[5] - 2.0 * (0.1 - (pi - 3.1))).abs() < 1e-12);
    }

    #[test]
    fn angle_errors_are_wrapped() {
        let p = ControllerParams::default();
        let q = [3.0, -1.5, 0.2, -3.5, -0.2, 2.0];
        let mut q2 = q;
        q2[3] -= 2.0 * std::f64::consts::PI; // the same pose, th6 in another branch
        let a = pd_torques(&p, &q, &[0.0; 6]);
        let b = pd_torques(&p, &q2, &[0.0; 6]);
        assert!((a[5] - b[5]).abs() < 1e-12, "{a:?} {b:?}");
    }
}
