//! The hold law (the FMU's `law = 3`): a stiff PD that keeps every actuated joint at the pose it latched, plus that pose's static torques as feedforward.
//!
//! `tau_i = ff_i + Kp wrap(q_i^0 - q_i) - Kd qd_i` for the actuated joints `i = 2..6` (`tau_1 = 0`,
//! the toe), where `q^0` is the pose latched at the law's first call (the initial pose) and `ff` its
//! static torques on the controller's model copy ([`ControllerParams::model`] on the actual slope
//! [`ControllerParams::phi`], its ankle spring included). **The feedforward rule**:
//!
//! * if both feet lie flat on the ground at `q^0` by the model copy (the four heel and toe heights,
//!   the stance toe at the origin, all within [`FLAT_TOL`]): the static torques of double support with
//!   both feet flat and both centres of pressure at mid-sole (`l1/2`, `l6/2` from the heels),
//!   [`plant::multicontact::static_torques`], computed with the other knee **free**, so that the knee
//!   holds itself whether the plant locks it (its phase 4; the lock then carries nothing) or not
//!   (phase 5); with the knee locked if that has no solution ([`Support::BothFlatKneeLocked`]);
//! * otherwise (or if neither has a solution): the single-support gravity torques of a flat stance
//!   foot with the other foot in the air, `ff_i = g_i(q^0) - tau_s,i` (`tau_s` the ankle spring on
//!   joint 2), which hold `q2..q6` at rest on a flat stance foot ([`Support::StanceFlat`]).
//!
//! Whether the forces of the double-support hold push is not checked: they do when the centre of
//! mass lies between the two mid-soles (the section 4.2 pose: 219.7 N front, 181.9 N rear). The law
//! looks at neither the plant's `phase` nor its `step`.
//!
//! [`HoldPose::latch`] is the pure part (the latched pose and its feedforward); [`HoldLaw`] is the
//! in-process law that latches at its first call. The FMU latches at its first `fmi2DoStep` and shows
//! the law as if latched at the current inputs before that (the same torques at the start).

use crate::params::ControllerParams;
use plant::dynamics::Model;
use plant::impact::wrap_pi;
use plant::multicontact::{point_kin, static_torques, ContactForces, ContactPoint, ContactSet};
use plant::params::{ParamError, Params};

/// Largest height (m) of a heel or toe above or below the ground for the feet to count as lying flat.
pub const FLAT_TOL: f64 = 1e-6;

/// The PD gains of the hold law, the same on every actuated joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HoldGains {
    /// Proportional gain (`Kp_hold`, N m/rad).
    pub kp: f64,
    /// Derivative gain (`Kd_hold`, N m s/rad).
    pub kd: f64,
}

impl Default for HoldGains {
    /// Stiff: `Kp = 1000` N m/rad, `Kd = 50` N m s/rad (the torso, 2.2 kg m^2 about the hip, at 21 rad/s
    /// and a damping ratio of 0.53; at a 1 ms communication step the zero-order hold keeps it stable).
    fn default() -> Self {
        HoldGains { kp: 1000.0, kd: 50.0 }
    }
}

impl HoldGains {
    /// Both gains finite and `>= 0`; the error names the FMU variable (`Kp_hold`, `Kd_hold`).
    pub fn validate(&self) -> Result<(), ParamError> {
        for (name, v) in [("Kp_hold", self.kp), ("Kd_hold", self.kd)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ParamError::new(name, &format!("gain must be finite and >= 0 (got {v})")));
            }
        }
        Ok(())
    }
}

/// Which static torques the feedforward is (the FMU output `hold_support`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Support {
    /// Both feet flat, centres of pressure at mid-sole, the other knee free.
    BothFlat = 1,
    /// As `BothFlat`, computed with the other knee locked (the knee-free problem had no solution).
    BothFlatKneeLocked = 2,
    /// The flat stance foot alone: the gravity torques.
    StanceFlat = 3,
}

impl Support {
    /// The code of the FMU output `hold_support` (0 is "not the hold law").
    pub fn code(self) -> i32 {
        self as i32
    }
}

/// A latched pose and its feedforward.
#[derive(Clone, Debug, PartialEq)]
pub struct HoldPose {
    /// The pose held, `q^0`.
    pub pose: [f64; 6],
    /// Its static torques, `ff[0] = 0`.
    pub feedforward: [f64; 6],
    /// Which rule gave them.
    pub support: Support,
    /// The contact forces of the double-support hold at rest (`None` for [`Support::StanceFlat`]).
    pub forces: Option<ContactForces>,
}

/// The controller's model copy on the actual slope.
fn model_copy(p: &ControllerParams) -> Model {
    Model::new(&Params { phi: p.phi, ..p.model.clone() })
}

/// Whether both feet lie flat on the ground at `q` by the model `m` (see [`FLAT_TOL`]).
pub fn both_feet_flat(m: &Params, q: &[f64; 6]) -> bool {
    let (x, xd) = plant::multicontact::floating(q, &[0.0; 6]);
    ContactPoint::ALL.into_iter().all(|cp| point_kin(m, &x, &xd, cp).pos[1].abs() <= FLAT_TOL)
}

impl HoldPose {
    /// The pose `q` and its feedforward by the rule of the module documentation.
    pub fn latch(p: &ControllerParams, q: &[f64; 6]) -> HoldPose {
        let m = model_copy(p);
        if both_feet_flat(&m.params, q) {
            let mid = [Some(m.params.l[0] / 2.0), Some(m.params.l[5] / 2.0)];
            for (knee_locked, support) in [(false, Support::BothFlat), (true, Support::BothFlatKneeLocked)] {
                if let Some(h) = static_torques(&m, ContactSet::BOTH_FLAT, q, knee_locked, mid) {
                    return HoldPose { pose: *q, feedforward: h.tau, support, forces: Some(h.forces) };
                }
            }
        }
        let g = m.gravity_vector(q);
        let mut ff = g;
        ff[0] = 0.0;
        ff[1] -= m.spring_torque(q);
        HoldPose { pose: *q, feedforward: ff, support: Support::StanceFlat, forces: None }
    }

    /// The hold torques at `(q, qd)`: feedforward plus PD toward the pose; `tau[0] = 0`.
    pub fn torques(&self, gains: &HoldGains, q: &[f64; 6], qd: &[f64; 6]) -> [f64; 6] {
        let mut tau = [0.0; 6];
        for i in 1..6 {
            tau[i] = self.feedforward[i] + gains.kp * wrap_pi(self.pose[i] - q[i]) - gains.kd * qd[i];
        }
        tau
    }
}

/// The hold law in process: latches the pose at its first call.
#[derive(Clone, Debug, PartialEq)]
pub struct HoldLaw {
    pub params: ControllerParams,
    pub gains: HoldGains,
    latched: Option<HoldPose>,
}

impl HoldLaw {
    pub fn new(params: ControllerParams, gains: HoldGains) -> Self {
        HoldLaw { params, gains, latched: None }
    }

    /// The torques at `(q, qd)`; the first call latches `q`.
    pub fn torques(&mut self, q: &[f64; 6], qd: &[f64; 6]) -> [f64; 6] {
        let params = &self.params;
        self.latched.get_or_insert_with(|| HoldPose::latch(params, q)).torques(&self.gains, q, qd)
    }

    /// The latched pose, if any call latched it.
    pub fn latched(&self) -> Option<&HoldPose> {
        self.latched.as_ref()
    }

    /// Forgets the latched pose: the next call latches again.
    pub fn reset(&mut self) {
        self.latched = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plant::multicontact::{dynamics, floating, NX};
    use std::f64::consts::PI;

    /// The section 4.2 start.
    const STAND: [f64; 6] = [PI, -1.3, -0.6, -2.0 * (PI - 1.3), 0.0, PI - 1.3];

    #[test]
    fn latches_the_first_pose_and_holds_it_with_the_static_torques() {
        let p = ControllerParams::default();
        let mut law = HoldLaw::new(p.clone(), HoldGains::default());
        assert!(law.latched().is_none());
        let tau = law.torques(&STAND, &[0.0; 6]);
        let h = law.latched().unwrap().clone();
        assert_eq!(h.pose, STAND);
        assert_eq!(h.support, Support::BothFlat);
        let m = model_copy(&p);
        let mid = [Some(0.05), Some(0.05)];
        let s = static_torques(&m, ContactSet::BOTH_FLAT, &STAND, false, mid).unwrap();
        assert_eq!(tau, s.tau);
        assert_eq!(h.feedforward, s.tau);
        let f = h.forces.unwrap();
        assert!((f.cop[0] - 0.05).abs() < 1e-9 && (f.cop[1] - 0.05).abs() < 1e-9);
        assert!(f.foot[0][1] > 0.0 && f.foot[1][1] > 0.0);
        // later calls hold the first pose: PD on every actuated joint toward it
        let mut q = STAND;
        let qd = [0.1, 0.2, -0.3, 0.4, -0.5, 0.6];
        for (i, v) in q.iter_mut().enumerate() {
            *v += 0.01 * (i as f64 + 1.0);
        }
        let tau = law.torques(&q, &qd);
        assert_eq!(law.latched().unwrap().pose, STAND);
        assert_eq!(tau[0], 0.0);
        for i in 1..6 {
            let want = s.tau[i] - 1000.0 * 0.01 * (i as f64 + 1.0) - 50.0 * qd[i];
            assert!((tau[i] - want).abs() < 1e-9, "{i}: {} {want}", tau[i]);
        }
        law.reset();
        law.torques(&q, &[0.0; 6]);
        assert_eq!(law.latched().unwrap().pose, q);
    }

    #[test]
    fn a_foot_off_the_ground_falls_back_to_the_gravity_torques() {
        let p = ControllerParams::default();
        let m = model_copy(&p);
        let mut q = STAND;
        q[4] = -0.3; // the other knee bent: the other foot leaves the ground
        assert!(!both_feet_flat(&m.params, &q));
        let h = HoldPose::latch(&p, &q);
        assert_eq!(h.support, Support::StanceFlat);
        assert!(h.forces.is_none());
        let g = m.gravity_vector(&q);
        assert_eq!(h.feedforward[0], 0.0);
        assert!((h.feedforward[1] - (g[1] - m.spring_torque(&q))).abs() < 1e-12);
        assert_eq!(h.feedforward[2..], g[2..]);
        // the flatness test is by the controller's copy: a copy with a longer foot sees the other toe
        // off the ground at the 4.2 pose
        let mut long = p.clone();
        long.model.l[5] = 0.11;
        long.model.l[0] = 0.11;
        assert!(both_feet_flat(&p.model, &STAND));
        assert!(both_feet_flat(&long.model, &STAND), "the feet stay parallel to the ground");
        long.model.l[3] = 0.41; // a longer thigh puts the other heel below the ground
        assert_eq!(HoldPose::latch(&long, &STAND).support, Support::StanceFlat);
    }

    #[test]
    fn gains_are_checked_by_their_fmu_names() {
        HoldGains::default().validate().unwrap();
        assert_eq!(HoldGains { kp: -1.0, kd: 50.0 }.validate().unwrap_err().name, "Kp_hold");
        assert_eq!(HoldGains { kp: 1.0, kd: f64::NAN }.validate().unwrap_err().name, "Kd_hold");
    }

    /// The hold law on the multi-contact plant in double support with both feet flat (the other
    /// knee locked: the plant's phase 4; or free: phase 5), sampled every `h` (zero-order hold) and
    /// integrated with RK4, for `t_end`; a torque `pulse` on the joints during the first 0.1 s. Returns
    /// the largest rate over the last second, the largest deviation of the normal forces' sum from
    /// `m g cos(phi)` over the run, and the smallest normal force at a point over the run.
    fn stand(knee_locked: bool, pulse: [f64; 6], t_end: f64) -> (f64, f64, f64) {
        let p = ControllerParams::default();
        let m = model_copy(&p);
        let mut law = HoldLaw::new(p, HoldGains::default());
        let (mut x, mut xd) = floating(&STAND, &[0.0; 6]);
        let h = 1e-3;
        let n = (t_end / h).round() as usize;
        let w = m.mtot * m.params.g0 * m.params.phi.cos();
        let (mut late_rate, mut worst_sum, mut min_normal) = (0.0f64, 0.0f64, f64::INFINITY);
        let set = ContactSet::BOTH_FLAT;
        for k in 0..n {
            let t = k as f64 * h;
            let q: [f64; 6] = std::array::from_fn(|i| x[2 + i]);
            let qd: [f64; 6] = std::array::from_fn(|i| xd[2 + i]);
            let tau = law.torques(&q, &qd);
            let d = if t < 0.1 { pulse } else { [0.0; 6] };
            let f = |x: &[f64; NX], xd: &[f64; NX]| dynamics(&m, set, x, xd, &tau, &d, knee_locked).unwrap();
            let r = f(&x, &xd);
            let fo = r.forces;
            worst_sum = worst_sum.max((fo.foot[0][1] + fo.foot[1][1] - w).abs());
            min_normal = min_normal.min(fo.point.iter().map(|v| v[1]).fold(f64::INFINITY, f64::min));
            let add = |a: &[f64; NX], b: &[f64; NX], s: f64| -> [f64; NX] { std::array::from_fn(|i| a[i] + s * b[i]) };
            let (k1x, k1v) = (xd, r.xdd);
            let r2 = f(&add(&x, &k1x, h / 2.0), &add(&xd, &k1v, h / 2.0));
            let k2x = add(&xd, &k1v, h / 2.0);
            let r3 = f(&add(&x, &k2x, h / 2.0), &add(&xd, &r2.xdd, h / 2.0));
            let k3x = add(&xd, &r2.xdd, h / 2.0);
            let r4 = f(&add(&x, &k3x, h), &add(&xd, &r3.xdd, h));
            let k4x = add(&xd, &r3.xdd, h);
            for i in 0..NX {
                x[i] += h / 6.0 * (k1x[i] + 2.0 * k2x[i] + 2.0 * k3x[i] + k4x[i]);
                xd[i] += h / 6.0 * (k1v[i] + 2.0 * r2.xdd[i] + 2.0 * r3.xdd[i] + r4.xdd[i]);
            }
            if t >= t_end - 1.0 {
                late_rate = late_rate.max(xd.iter().fold(0.0f64, |a, v| a.max(v.abs())));
            }
        }
        (late_rate, worst_sum / w, min_normal)
    }

    #[test]
    fn stands_still_on_both_flat_feet() {
        for knee_locked in [true, false] {
            let (rate, sum, min_n) = stand(knee_locked, [0.0; 6], 10.0);
            eprintln!("stand 10 s, knee locked {knee_locked}: max rate {rate:.1e} rad/s, |sum fn - m g cos phi| {sum:.1e} (rel), min point normal force {min_n:.2} N");
            assert!(rate < 1e-9, "{rate}");
            assert!(sum < 1e-9, "{sum}");
            assert!(min_n > 50.0, "{min_n}");
        }
    }

    #[test]
    fn a_push_dies_out() {
        // 5 N m on the torso and 2 N m on the hip and the knee for 0.1 s
        let pulse = [0.0, 0.0, 5.0, 2.0, 2.0, 0.0];
        for knee_locked in [true, false] {
            let (rate, _, min_n) = stand(knee_locked, pulse, 3.0);
            eprintln!("push, knee locked {knee_locked}: max rate over the last second {rate:.1e} rad/s, min point normal force {min_n:.2} N");
            assert!(rate < 1e-8, "{rate}");
            assert!(min_n > 10.0, "{min_n}");
        }
    }
}
