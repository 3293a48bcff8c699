//! Impacts and relabelling: conserved momenta, zeroed constrained velocities, no energy gain, and
//! the relabelling keeps every body point in place with the same velocity.

#![allow(clippy::needless_range_loop, clippy::type_complexity)]

use crate::common;
use common::*;

use nalgebra::{SMatrix, SVector};
use plant::dynamics::Model;
use plant::impact::*;
use plant::kinematics::{self, abs_angles, BodyPoint};
use plant::params::Params;
use std::f64::consts::PI;

fn locked_state(rng: &mut Rng) -> ([f64; 6], [f64; 6]) {
    let mut q = rng.config();
    q[4] = 0.0;
    let mut qd = rng.vel(1.5);
    qd[4] = 0.0;
    (q, qd)
}

#[test]
fn knee_strike_conserves_free_momenta_and_dissipates() {
    let mut rng = Rng::new(11);
    let p = Params::default();
    let m = Model::new(&p);
    for _ in 0..300 {
        let q = rng.config();
        let mut qd = rng.vel(1.5);
        qd[4] = rng.uniform(0.1, 5.0);
        for flat in [false, true] {
            let mut qd = qd;
            if flat {
                qd[0] = 0.0;
            }
            let r = knee_strike(&m, &q, &qd, flat).unwrap();
            assert_eq!(r.qd[4], 0.0);
            if flat {
                assert_eq!(r.qd[0], 0.0);
            }
            let mm = m.mass_matrix(&q);
            // M (qd+ - qd-) only along J^T: zero on the free coordinates
            for i in 0..6 {
                let held = i == 4 || (flat && i == 0);
                let mut dp = 0.0;
                for j in 0..6 {
                    dp += mm[i][j] * (r.qd[j] - qd[j]);
                }
                if !held {
                    assert!(dp.abs() < 1e-11 * (1.0 + max_abs(&mm)), "row {i}: {dp}");
                } else {
                    assert!((dp - r.impulse[i]).abs() < 1e-11 * (1.0 + dp.abs()));
                }
            }
            let t0 = m.kinetic_energy(&q, &qd);
            let t1 = m.kinetic_energy(&q, &r.qd);
            assert!(t1 <= t0 + 1e-12 * t0, "{t1} > {t0}");
            assert!(t1 < t0); // a real impact loses energy
                              // eq. 4 form for the single constraint J = e5 (toe phase)
            if !flat {
                let n = SMatrix::<f64, 6, 6>::from_fn(|i, j| mm[i][j]);
                let minv = n.try_inverse().unwrap();
                let lam = qd[4] / minv[(4, 4)];
                for i in 0..6 {
                    let expect = qd[i] - minv[(i, 4)] * lam;
                    assert!((expect - r.qd[i]).abs() < 1e-10 * (1.0 + qd[i].abs()));
                }
            }
            // linear ground impulse = change of total momentum (independent chain, FD)
            let h = 1e-6;
            let momentum = |v: &[f64; 6]| {
                let qp: [f64; 6] = std::array::from_fn(|i| q[i] + h * v[i]);
                let qm: [f64; 6] = std::array::from_fn(|i| q[i] - h * v[i]);
                let (_, cp, _) = chain(&p, &qp);
                let (_, cm, _) = chain(&p, &qm);
                let mut pm = [0.0; 2];
                for k in 0..6 {
                    pm[0] += p.m[k] * (cp[k][0] - cm[k][0]) / (2.0 * h);
                    pm[1] += p.m[k] * (cp[k][1] - cm[k][1]) / (2.0 * h);
                }
                pm
            };
            let (p0, p1) = (momentum(&qd), momentum(&r.qd));
            assert!((p1[0] - p0[0] - r.ground[0]).abs() < 1e-6);
            assert!((p1[1] - p0[1] - r.ground[1]).abs() < 1e-6);
        }
    }
}

#[test]
fn heel_strike_conserves_free_momenta_and_dissipates() {
    let mut rng = Rng::new(12);
    let p = Params::default();
    let m = Model::new(&p);
    for _ in 0..300 {
        let mut q = rng.config();
        q[0] = PI;
        let mut qd = rng.vel(1.5);
        qd[0] = rng.uniform(0.05, 2.0);
        let locked = rng.next_f64() < 0.5;
        if locked {
            q[4] = 0.0;
            qd[4] = 0.0;
        }
        let r = heel_strike(&m, &q, &qd, locked).unwrap();
        assert_eq!(r.qd[0], 0.0);
        if locked {
            assert_eq!(r.qd[4], 0.0);
        }
        let mm = m.mass_matrix(&q);
        for i in 0..6 {
            let held = i == 0 || (locked && i == 4);
            if !held {
                let dp: f64 = (0..6).map(|j| mm[i][j] * (r.qd[j] - qd[j])).sum();
                assert!(dp.abs() < 1e-11 * (1.0 + max_abs(&mm)), "row {i}: {dp}");
            }
        }
        // the heel is stopped by an upward impulse: negative moment about the toe
        assert!(r.impulse[0] < 0.0);
        let t0 = m.kinetic_energy(&q, &qd);
        let t1 = m.kinetic_energy(&q, &r.qd);
        assert!(t1 < t0);
        // the heel velocity is zero afterwards
        let v = kinematics::velocity(&p, &q, &r.qd, BodyPoint::StanceHeel);
        assert!(v[0].abs() < 1e-14 && v[1].abs() < 1e-14);
    }
}

/// A pre-collision state: knee locked, swing toe on the ground ahead (q6 adjusted), toe moving down.
fn pre_collision(rng: &mut Rng, p: &Params) -> ([f64; 6], [f64; 6]) {
    loop {
        let (mut q, qd) = locked_state(rng);
        q[0] = rng.uniform(2.7, PI);
        // stance leg leaning forward, swing leg reaching forward (the impact law itself does not
        // need the toe exactly on the ground)
        let th2 = rng.uniform(1.0, 1.45);
        let th4 = rng.uniform(-1.45, -1.0);
        q[1] = th2 - q[0];
        q[3] = th4 - th2;
        let th = abs_angles(&q);
        q[5] = -rng.uniform(0.0, 0.2) - th[4];
        let toe = kinematics::position(p, &q, BodyPoint::SwingToe);
        if toe[0] > 0.1 {
            return (q, qd);
        }
    }
}

#[test]
fn ground_collision_impulse_momenta_and_energy() {
    let mut rng = Rng::new(13);
    let p = Params::default();
    let m = Model::new(&p);
    for _ in 0..300 {
        let (q, qd) = pre_collision(&mut rng, &p);
        let c = ground_collision(&m, &q, &qd).unwrap();
        let xd = c.xd;
        let qdp = [xd[2], xd[3], xd[4], xd[5], xd[6], xd[7]];
        let thd = abs_angles(&qdp);
        // swing toe velocity, foot angular velocity and knee rate are zero afterwards
        let vt = kinematics::velocity(&p, &q, &qdp, BodyPoint::SwingToe);
        assert!((vt[0] + xd[0]).abs() < 1e-12 && (vt[1] + xd[1]).abs() < 1e-12, "toe velocity");
        assert!(thd[5].abs() < 1e-12);
        assert!(qdp[4].abs() < 1e-12);
        let vh = kinematics::velocity(&p, &q, &qdp, BodyPoint::SwingHeel);
        assert!((vh[0] + xd[0]).abs() < 1e-12 && (vh[1] + xd[1]).abs() < 1e-12, "heel velocity");
        // M_e (xd+ - xd-) = J^T F
        let me = floating_mass_matrix(&m, &q);
        let jc = collision_jacobian(&m, &q);
        let xm = SVector::<f64, 8>::from_column_slice(&[0.0, 0.0, qd[0], qd[1], qd[2], qd[3], qd[4], qd[5]]);
        let xp = SVector::<f64, 8>::from_column_slice(&xd);
        let f = SVector::<f64, 4>::from_column_slice(&c.impulse);
        let res = me * (xp - xm) - jc.transpose() * f;
        assert!(res.abs().max() < 1e-10, "{res}");
        // angular momentum about the new contact point (swing toe) changes only by the moment
        // impulse on the foot; without the swing foot, about the swing ankle it is conserved
        let toe = kinematics::position(&p, &q, BodyPoint::SwingToe);
        let ankle = kinematics::position(&p, &q, BodyPoint::SwingHeel);
        let xm8: [f64; 8] = [0.0, 0.0, qd[0], qd[1], qd[2], qd[3], qd[4], qd[5]];
        let h0 = angular_momentum(&m, &q, &xm8, toe, false);
        let h1 = angular_momentum(&m, &q, &xd, toe, false);
        assert!((h1 - h0 - c.impulse[2]).abs() < 1e-10 * (1.0 + h0.abs()), "H toe {h0} -> {h1}, mu {}", c.impulse[2]);
        let a0 = angular_momentum(&m, &q, &xm8, ankle, true);
        let a1 = angular_momentum(&m, &q, &xd, ankle, true);
        assert!((a1 - a0).abs() < 1e-10 * (1.0 + a0.abs()), "H ankle w/o foot {a0} -> {a1}");
        // linear momentum change = ground impulse
        let lin = |x: &[f64; 8]| {
            let qv = [x[2], x[3], x[4], x[5], x[6], x[7]];
            let mut pm = [m.mtot * x[0], m.mtot * x[1]];
            for k in 0..6 {
                let v = kinematics::velocity(&p, &q, &qv, BodyPoint::Com(k));
                pm[0] += p.m[k] * v[0];
                pm[1] += p.m[k] * v[1];
            }
            pm
        };
        let (l0, l1) = (lin(&xm8), lin(&xd));
        assert!((l1[0] - l0[0] - c.impulse[0]).abs() < 1e-10 && (l1[1] - l0[1] - c.impulse[1]).abs() < 1e-10);
        // energy never increases
        assert!(c.kinetic_after <= c.kinetic_before * (1.0 + 1e-12), "{} > {}", c.kinetic_after, c.kinetic_before);
        assert!((c.kinetic_before - m.kinetic_energy(&q, &qd)).abs() < 1e-10 * c.kinetic_before.max(1.0));
        // heel/toe split of the normal impulse is consistent
        assert!((c.heel_normal + c.toe_normal - c.impulse[1]).abs() < 1e-10 * (1.0 + c.impulse[1].abs()));
    }
}

#[test]
fn relabelling_keeps_every_body_point_in_place() {
    let mut rng = Rng::new(14);
    // consistent leg parameters so that the legs' COMs coincide after swapping
    let mut p = Params::default();
    p.c[1] = (p.m[3] * p.c[3] + p.m[4] * (p.l[3] + p.c[4])) / (p.m[3] + p.m[4]);
    let m = Model::new(&p);
    for _ in 0..300 {
        let (q, qd) = pre_collision(&mut rng, &p);
        let c = ground_collision(&m, &q, &qd).unwrap();
        let xd = c.xd;
        let qdp = [xd[2], xd[3], xd[4], xd[5], xd[6], xd[7]];
        let (nq, nqd) = relabel(&q, &qdp);
        // wrapped ranges
        assert!(nq[0] >= 0.0 && nq[0] < 2.0 * PI && (nq[0] - PI).abs() < 0.7);
        for i in [1, 2, 5] {
            assert!(nq[i] > -PI && nq[i] <= PI, "q[{i}] = {}", nq[i]);
        }
        assert!(nq[3] > -2.0 * PI && nq[3] <= 0.0);
        assert_eq!(nq[4], 0.0);
        assert_eq!(nqd[4], 0.0);
        let off = kinematics::position(&p, &q, BodyPoint::SwingToe);
        let world_old = |bp: BodyPoint| kinematics::position(&p, &q, bp);
        let vel_old = |bp: BodyPoint| {
            let v = kinematics::velocity(&p, &q, &qdp, bp);
            [v[0] + xd[0], v[1] + xd[1]]
        };
        let world_new = |bp: BodyPoint| {
            let r = kinematics::position(&p, &nq, bp);
            [r[0] + off[0], r[1] + off[1]]
        };
        let vel_new = |bp: BodyPoint| kinematics::velocity(&p, &nq, &nqd, bp);
        use BodyPoint::*;
        let pairs = [
            (StanceToe, SwingToe),
            (StanceHeel, SwingHeel),
            (Hip, Hip),
            (TorsoTop, TorsoTop),
            (SwingHeel, StanceHeel),
            (SwingToe, StanceToe),
            (Com(0), Com(5)),
            (Com(5), Com(0)),
            (Com(2), Com(2)),
        ];
        let tol = 1e-12;
        for (new_bp, old_bp) in pairs {
            let (a, b) = (world_new(new_bp), world_old(old_bp));
            assert!((a[0] - b[0]).abs() < tol && (a[1] - b[1]).abs() < tol, "{new_bp:?} vs {old_bp:?}: {a:?} {b:?}");
            let (va, vb) = (vel_new(new_bp), vel_old(old_bp));
            let s = 1.0 + vb[0].abs().max(vb[1].abs());
            assert!(
                (va[0] - vb[0]).abs() < tol * s && (va[1] - vb[1]).abs() < tol * s,
                "vel {new_bp:?} vs {old_bp:?}: {va:?} {vb:?}"
            );
        }
        // new swing knee: the point on the old stance leg at l4 from the hip
        let hip = world_old(Hip);
        let ank = world_old(StanceHeel);
        let k = world_new(SwingKnee);
        let s = p.l[3] / p.l[1];
        assert!(
            (k[0] - (hip[0] + s * (ank[0] - hip[0]))).abs() < tol
                && (k[1] - (hip[1] + s * (ank[1] - hip[1]))).abs() < tol
        );
        // new stance knee position: old swing knee lies on the new stance leg; new stance leg COM
        // = old swing leg COM; total COM and its velocity unchanged
        let (mut cn, mut co, mut vn, mut vo) = ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2]);
        for kk in 0..6 {
            let (a, b) = (world_new(Com(kk)), world_old(Com(kk)));
            let (va, vb) = (vel_new(Com(kk)), vel_old(Com(kk)));
            for i in 0..2 {
                cn[i] += p.m[kk] * a[i];
                co[i] += p.m[kk] * b[i];
                vn[i] += p.m[kk] * va[i];
                vo[i] += p.m[kk] * vb[i];
            }
        }
        for i in 0..2 {
            assert!((cn[i] - co[i]).abs() < 1e-11 * m.mtot, "COM");
            assert!((vn[i] - vo[i]).abs() < 1e-11 * m.mtot * (1.0 + vo[i].abs()), "COM velocity");
        }
        // absolute angular rates map as derived
        let thd_old = abs_angles(&qdp);
        let thd_new = abs_angles(&nqd);
        assert!((thd_new[2] - thd_old[2]).abs() < 1e-14);
        assert!((thd_new[0] - thd_old[5]).abs() < 1e-14);
        assert!((thd_new[5] - thd_old[0]).abs() < 1e-14);
    }
}

#[test]
fn wrapping_ranges() {
    assert_eq!(wrap_pi(PI), PI);
    assert!((wrap_pi(-PI) - PI).abs() < 1e-15);
    assert!((wrap_pi(3.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
    assert!((wrap_2pi(-0.1) - (2.0 * PI - 0.1)).abs() < 1e-15);
    assert_eq!(wrap_2pi(0.0), 0.0);
    assert!((wrap_neg2pi(0.5) - (0.5 - 2.0 * PI)).abs() < 1e-15);
    assert!((wrap_neg2pi(-3.7) + 3.7).abs() < 1e-15);
    assert_eq!(wrap_neg2pi(0.0), 0.0);
}
