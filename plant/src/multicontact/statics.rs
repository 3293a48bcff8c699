//! Static holding torques: the actuated torques that keep a pose at rest in a contact set, each flat foot's centre of pressure where asked.
//!
//! At zero velocity the constrained dynamics of a set ([`dynamics`]) are affine in the joint torques:
//! the Coriolis and `Jdot xd` terms vanish, and `xdd`, the contact forces and so every centre-of-pressure
//! condition are an offset (gravity and the ankle spring) plus a linear map of `tau`. [`static_torques`]
//! assembles that map exactly, by evaluating [`dynamics`] at `tau = 0` and at the five unit torques
//! `tau[1..6]` (`tau[0]`, the toe, is never actuated), and asks for
//!
//! * rest: all eight floating-base accelerations `xdd = 0`;
//! * for each foot that is flat in the set and has a target `c` (m from its heel): its centre of pressure
//!   `l n_toe / (n_heel + n_toe) = c`, written linearly as `(l - c) n_toe - c n_heel = 0` (scaled by
//!   `1 / (m g0)`);
//!
//! and takes the **minimum-norm** torque among those that meet them (an SVD pseudo-inverse, singular
//! values below `1e-10` of the largest dropped). The torques that can still be added without changing
//! the accelerations or the centres of pressure are returned too ([`StaticHold::null_space`]). With
//! both feet flat, for example, both ankles (the heels) are on the ground, so a squeeze of the feet
//! along the ground moves no centre of pressure and loads only the hip and the knee: the hip and knee
//! torques span two free directions with the other knee locked (the lock takes the rest), one with it
//! free. The result is checked by one more call of [`dynamics`].
//!
//! A target on a foot that is not flat in the set is ignored (its centre of pressure is its heel or
//! toe). Nothing here asks the normal forces to push or the friction cone to hold: see
//! [`StaticHold::pushes`].

use nalgebra::{DMatrix, DVector};

use super::domain::{dynamics, ContactForces, ContactPoint, ContactSet};
use super::points::{floating, NX};
use crate::dynamics::Model;

/// Largest acceleration (rad/s^2, m/s^2) and centre-of-pressure error (m) of a pose that is held.
pub const HOLD_TOL: f64 = 1e-8;

/// The torques that hold a pose at rest in a contact set, and what they give.
#[derive(Clone, Debug, PartialEq)]
pub struct StaticHold {
    /// The joint torques, `tau[0] = 0` (the toe is not actuated), N m.
    pub tau: [f64; 6],
    /// The contact forces and the centres of pressure at rest with `tau`.
    pub forces: ContactForces,
    /// The floating-base accelerations with `tau` (zero within [`HOLD_TOL`]).
    pub xdd: [f64; NX],
    /// An orthonormal basis of the torques (`[0] = 0`) that can be added to `tau` without changing the
    /// accelerations or the centres of pressure asked for.
    pub null_space: Vec<[f64; 6]>,
    /// Whether [`dynamics`] found the set's constraint rows dependent at the pose.
    pub rank_deficient: bool,
}

impl StaticHold {
    /// `true` if every point of `set` is pushed on (normal force above `min_normal` N) within the
    /// friction cone `|t| <= mu n` (the tangential force of a flat foot split as [`ContactForces`] does).
    pub fn pushes(&self, set: ContactSet, min_normal: f64, mu: f64) -> bool {
        set.points().into_iter().all(|cp| {
            let [t, n] = self.forces.point[cp as usize];
            n > min_normal && t.abs() <= mu * n
        })
    }
}

/// The rows of the conditions of the module documentation at a dynamics result: the eight
/// accelerations, then the centre-of-pressure condition of each targeted flat foot.
fn conditions(r: &super::domain::Dynamics, targets: &[(usize, f64, f64)], weight: f64) -> Vec<f64> {
    let mut v: Vec<f64> = r.xdd.to_vec();
    for &(foot, l, c) in targets {
        let (heel, toe) = if foot == 0 {
            (ContactPoint::StanceHeel, ContactPoint::StanceToe)
        } else {
            (ContactPoint::OtherHeel, ContactPoint::OtherToe)
        };
        let n = |cp: ContactPoint| r.forces.point[cp as usize][1];
        v.push(((l - c) * n(toe) - c * n(heel)) / weight);
    }
    v
}

/// The minimum-norm actuated torques that hold the pose `q` at rest in `set` (the knee `q5` held if
/// `knee_locked`), with the centre of pressure of each flat foot at `cop_targets[foot]` (m from its
/// heel; index 0 the stance foot, 1 the other; `None`: anywhere), as in the module documentation. The
/// stance toe is the base at the origin (the paper's coordinates).
///
/// `None` if [`dynamics`] fails (a value not finite) or if no torque meets the conditions within
/// [`HOLD_TOL`]: a pose that cannot be held in that set (for example the centre of mass beyond a
/// single point of support) or a centre of pressure that the torques cannot move (single support on a
/// flat foot: the five torques are all taken by holding the five joints).
pub fn static_torques(
    model: &Model,
    set: ContactSet,
    q: &[f64; 6],
    knee_locked: bool,
    cop_targets: [Option<f64>; 2],
) -> Option<StaticHold> {
    let (x, xd) = floating(q, &[0.0; 6]);
    let eval = |tau: &[f64; 6]| dynamics(model, set, &x, &xd, tau, &[0.0; 6], knee_locked);
    let p = &model.params;
    let feet = [p.l[0], p.l[5]];
    let codes = [set.stance_code(), set.other_code()];
    let targets: Vec<(usize, f64, f64)> =
        (0..2).filter_map(|f| cop_targets[f].filter(|_| codes[f] == 3).map(|c| (f, feet[f], c))).collect();
    let weight = model.mtot * p.g0;
    let r0 = eval(&[0.0; 6])?;
    let v0 = conditions(&r0, &targets, weight);
    let rows = v0.len();
    let mut a = DMatrix::<f64>::zeros(rows, 5);
    for k in 0..5 {
        let mut e = [0.0; 6];
        e[k + 1] = 1.0;
        let vk = conditions(&eval(&e)?, &targets, weight);
        for i in 0..rows {
            a[(i, k)] = vk[i] - v0[i];
        }
    }
    let b = -DVector::from_vec(v0);
    let svd = a.svd(true, true);
    let smax = svd.singular_values.max();
    let tol = 1e-10 * smax.max(f64::MIN_POSITIVE);
    let u = svd.solve(&b, tol).ok()?;
    let v_t = svd.v_t.as_ref()?;
    let null_space: Vec<[f64; 6]> = (0..5)
        .filter(|&k| svd.singular_values[k] <= tol)
        .map(|k| std::array::from_fn(|j| if j == 0 { 0.0 } else { v_t[(k, j - 1)] }))
        .collect();
    let tau: [f64; 6] = std::array::from_fn(|j| if j == 0 { 0.0 } else { u[j - 1] });
    let r = eval(&tau)?;
    let acc = r.xdd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let cop = targets.iter().fold(0.0f64, |m, &(f, _, c)| m.max((r.forces.cop[f] - c).abs()));
    (acc <= HOLD_TOL && cop <= HOLD_TOL).then_some(StaticHold {
        tau,
        forces: r.forces,
        xdd: r.xdd,
        null_space,
        rank_deficient: r.rank_deficient,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use std::f64::consts::PI;

    /// The section 4.2 start: both feet flat, the other knee straight.
    const STAND: [f64; 6] = [PI, -1.3, -0.6, -2.0 * (PI - 1.3), 0.0, PI - 1.3];

    fn max_abs(v: &[f64]) -> f64 {
        v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
    }

    /// Rest, mid-sole centres of pressure, the ground forces carrying the weight, checked again by
    /// an independent call of [`dynamics`].
    fn check_standing(p: &Params, knee_locked: bool) -> StaticHold {
        let m = Model::new(p);
        let mid = [p.l[0] / 2.0, p.l[5] / 2.0];
        let h = static_torques(&m, ContactSet::BOTH_FLAT, &STAND, knee_locked, mid.map(Some)).unwrap();
        assert_eq!(h.tau[0], 0.0);
        let (x, xd) = floating(&STAND, &[0.0; 6]);
        let r = dynamics(&m, ContactSet::BOTH_FLAT, &x, &xd, &h.tau, &[0.0; 6], knee_locked).unwrap();
        assert!(max_abs(&r.xdd) < 1e-9, "{:?}", r.xdd);
        assert!(max_abs(&h.xdd) < 1e-9, "{:?}", h.xdd);
        assert!(!r.rank_deficient);
        let f = r.forces;
        let w = m.mtot * p.g0;
        for foot in 0..2 {
            assert!((f.cop[foot] - mid[foot]).abs() < 1e-9, "CoP {foot}: {}", f.cop[foot]);
            assert!(f.foot[foot][1] > 0.0, "{:?}", f.foot);
        }
        assert!(h.pushes(ContactSet::BOTH_FLAT, 0.0, p.mu), "{:?}", f.point);
        let normal = f.foot[0][1] + f.foot[1][1];
        let tangential = f.foot[0][0] + f.foot[1][0];
        assert!((normal - w * p.phi.cos()).abs() < 1e-9 * w, "{normal}");
        assert!((tangential + w * p.phi.sin()).abs() < 1e-9 * w, "{tangential}");
        assert_eq!(f, h.forces);
        eprintln!(
            "standing (K0 = {}, KM = {}, knee locked {knee_locked}): tau {:.4?} N m; normal front {:.3} N, rear {:.3} N (sum {:.6}, m g cos phi {:.6}); tangential front {:.3} N, rear {:.3} N; null space {:.4?}",
            p.k0,
            p.km,
            h.tau,
            f.foot[0][1],
            f.foot[1][1],
            normal,
            w * p.phi.cos(),
            f.foot[0][0],
            f.foot[1][0],
            h.null_space
        );
        h
    }

    #[test]
    fn section_4_2_pose_stands_on_both_flat_feet_with_mid_sole_pressure() {
        for p in [Params::default(), Params::walking_preset()] {
            for knee_locked in [true, false] {
                let h = check_standing(&p, knee_locked);
                let m = Model::new(&p);
                // what is left free: hip and knee torques against a squeeze of the feet along the
                // ground (and the lock, if the knee is locked)
                assert_eq!(h.null_space.len(), if knee_locked { 2 } else { 1 });
                let mid = [Some(p.l[0] / 2.0), Some(p.l[5] / 2.0)];
                for n in &h.null_space {
                    assert!(n[0] == 0.0 && (n.iter().map(|v| v * v).sum::<f64>() - 1.0).abs() < 1e-12);
                    assert!(n[1].abs() < 1e-9 && n[2].abs() < 1e-9 && n[5].abs() < 1e-9, "{n:?}");
                    let moved: [f64; 6] = std::array::from_fn(|i| h.tau[i] + 7.0 * n[i]);
                    let (x, xd) = floating(&STAND, &[0.0; 6]);
                    let r = dynamics(&m, ContactSet::BOTH_FLAT, &x, &xd, &moved, &[0.0; 6], knee_locked).unwrap();
                    assert!(max_abs(&r.xdd) < 1e-9);
                    for f in 0..2 {
                        assert!((r.forces.cop[f] - mid[f].unwrap()).abs() < 1e-9);
                    }
                    // minimum norm: orthogonal to what is left free
                    assert!(h.tau.iter().zip(n).map(|(a, b)| a * b).sum::<f64>().abs() < 1e-9);
                }
                if knee_locked {
                    // the lock takes the knee torque, so the minimum-norm one is zero
                    assert!(h.tau[4].abs() < 1e-9, "{:?}", h.tau);
                }
            }
        }
    }

    /// docs/model.md section 8: with Table 1's spring (29 N m at q2 = -1.3), the torso's gravity held
    /// and no hip or knee torque, ankle torques of -18.3 (front) and -8.9 (rear) N m put both centres
    /// of pressure at 0.05 m, with 219.7 N on the front foot and 181.9 N on the rear one. That is the
    /// minimum-norm hold with the knee locked: the hip and knee torques only see a squeeze of the feet
    /// along the ground (through both ankles, which are the heels), which the lock and the ground take.
    #[test]
    fn agrees_with_the_documented_ankle_torques() {
        let p = Params::default();
        let m = Model::new(&p);
        let h = static_torques(&m, ContactSet::BOTH_FLAT, &STAND, true, [Some(0.05), Some(0.05)]).unwrap();
        let tau = h.tau;
        assert!(tau[3].abs() < 1e-9 && tau[4].abs() < 1e-9, "{tau:?}");
        assert!((tau[2] - m.gravity_vector(&STAND)[2]).abs() < 1e-9, "torso: {}", tau[2]);
        assert!((tau[1] + 18.3).abs() < 0.05 && (tau[5] + 8.9).abs() < 0.05, "{tau:?}");
        let f = h.forces.foot;
        assert!((f[0][1] - 219.7).abs() < 0.05 && (f[1][1] - 181.9).abs() < 0.05, "{f:?}");
        // the walking preset's spring is 1 N m stronger at the pose (30 N m): the front ankle gives it back
        let w = static_torques(
            &Model::new(&Params::walking_preset()),
            ContactSet::BOTH_FLAT,
            &STAND,
            true,
            [Some(0.05), Some(0.05)],
        )
        .unwrap();
        assert!((w.tau[1] - (tau[1] - 1.0)).abs() < 1e-9 && (w.tau[5] - tau[5]).abs() < 1e-9);
    }

    #[test]
    fn single_flat_support_holds_with_the_gravity_torques() {
        let p = Params::walking_preset();
        let m = Model::new(&p);
        let h = static_torques(&m, ContactSet::STANCE_FLAT, &STAND, false, [None, None]).unwrap();
        let g = m.gravity_vector(&STAND);
        for i in 1..6 {
            let spring = if i == 1 { m.spring_torque(&STAND) } else { 0.0 };
            assert!((h.tau[i] - (g[i] - spring)).abs() < 1e-9, "{i}: {:?} {g:?}", h.tau);
        }
        assert!(h.null_space.is_empty());
        // the five torques hold the five joints: the centre of pressure is not theirs to place
        assert!(static_torques(&m, ContactSet::STANCE_FLAT, &STAND, false, [Some(0.05), None]).is_none());
        // a target on a foot that is not flat is ignored
        assert_eq!(static_torques(&m, ContactSet::STANCE_FLAT, &STAND, false, [None, Some(0.05)]), Some(h));
    }

    #[test]
    fn a_pose_that_cannot_be_held_is_refused() {
        let p = Params::walking_preset();
        let m = Model::new(&p);
        // on the stance toe alone, the centre of mass well behind it: q1 is unactuated and accelerates
        assert!(static_torques(&m, ContactSet::STANCE_TOE, &STAND, true, [None, None]).is_none());
        let nan = [f64::NAN; 6];
        assert!(static_torques(&m, ContactSet::BOTH_FLAT, &nan, true, [None, None]).is_none());
    }
}
