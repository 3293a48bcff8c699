//! The multi-contact dynamics (issue 13): Jacobians against finite differences, single support against
//! `Model::accel`, power balance and constraint drift in double support, standing forces, and impacts
//! (energy, zero contact velocities, the post-impact set rule, today's ground collision).

#![allow(clippy::needless_range_loop)]

use crate::common;
#[allow(dead_code)]
use crate::reference_gait;

use common::*;

use nalgebra::DMatrix;
use plant::contact::ground_reaction;
use plant::dynamics::{Constraints, Model};
use plant::hybrid::{Biped, FootContact, Guard, HybridState, Knee};
use plant::impact::ground_collision;
use plant::multicontact::domain::{constraint_rows, Row};
use plant::multicontact::points::{angles, floating};
use plant::multicontact::*;
use plant::params::Params;
use plant::WALKING_GAIT_X0;
use std::f64::consts::PI;

fn add8(a: &[f64; NX], s: f64, b: &[f64; NX]) -> [f64; NX] {
    std::array::from_fn(|i| a[i] + s * b[i])
}

fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    let scale = 1.0 + b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

#[test]
fn jacobians_and_jdot_match_finite_differences() {
    let p = Params::default();
    let mut rng = Rng::new(3);
    let h = 1e-6;
    let mut worst: f64 = 0.0;
    for _ in 0..200 {
        let q = rng.any_config();
        let mut x = [0.0; NX];
        x[0] = rng.uniform(-1.0, 1.0);
        x[1] = rng.uniform(-0.5, 0.5);
        x[2..].copy_from_slice(&q);
        let xd: [f64; NX] = std::array::from_fn(|_| rng.uniform(-2.0, 2.0));
        for cp in ContactPoint::ALL {
            let k = point_kin(&p, &x, &xd, cp);
            // the position against the independent chain (base added)
            let (_, _, pts) = chain(&p, &q);
            let bp = [1, 0, 5, 6][cp as usize];
            for r in 0..2 {
                assert!((k.pos[r] - x[r] - pts[bp][r]).abs() < 1e-13);
            }
            // each Jacobian column against a central difference of the position
            for c in 0..NX {
                let mut e = [0.0; NX];
                e[c] = 1.0;
                let kp = point_kin(&p, &add8(&x, h, &e), &xd, cp);
                let km = point_kin(&p, &add8(&x, -h, &e), &xd, cp);
                for r in 0..2 {
                    let fd = (kp.pos[r] - km.pos[r]) / (2.0 * h);
                    worst = worst.max((fd - k.jac[r][c]).abs());
                }
            }
            // the base columns are the identity; jac_q the angle columns
            assert_eq!([k.jac[0][0], k.jac[0][1], k.jac[1][0], k.jac[1][1]], [1.0, 0.0, 0.0, 1.0]);
            assert_eq!(k.jac_q()[1][..], k.jac[1][2..]);
            // velocity = J xd, and Jdot xd = d/dt (J) xd along the motion
            let kp = point_kin(&p, &add8(&x, h, &xd), &xd, cp);
            let km = point_kin(&p, &add8(&x, -h, &xd), &xd, cp);
            for r in 0..2 {
                let jv: f64 = (0..NX).map(|c| k.jac[r][c] * xd[c]).sum();
                assert!((jv - k.vel[r]).abs() < 1e-12);
                let fd = (kp.vel[r] - km.vel[r]) / (2.0 * h);
                worst = worst.max((fd - k.jdot_xd[r]).abs() / (1.0 + k.jdot_xd[r].abs()));
            }
        }
    }
    eprintln!("jacobians: worst finite-difference mismatch {worst:.2e}");
    assert!(worst < 1e-7, "{worst}");
}

#[test]
fn contact_sets_codes_and_domains() {
    assert_eq!(ContactSet::STANCE_FLAT.stance_code(), 3);
    assert_eq!(ContactSet::STANCE_TOE.stance_code(), 2);
    assert_eq!(ContactSet::of(&[ContactPoint::StanceHeel]).stance_code(), 1);
    let s = ContactSet::from_codes(2, 1);
    assert_eq!((s.stance_code(), s.other_code()), (2, 1));
    assert_eq!(s.points(), vec![ContactPoint::StanceToe, ContactPoint::OtherHeel]);
    assert!(s.is_double_support() && s.is_domain());
    assert!(!ContactSet::EMPTY.is_domain());
    assert_eq!(ContactSet::domains().len(), 15);
    assert_eq!(ContactSet::BOTH_FLAT, ContactSet::from_codes(3, 3));
    // flat feet drop the heel's tangential row
    let m = Model::new(&Params::default());
    let q = [PI, -1.3, -0.6, -2.0 * (PI - 1.3), 0.0, PI - 1.3];
    let (x, xd) = floating(&q, &[0.0; 6]);
    let r = constraint_rows(&m, &plant::kinematics::Trig::from_q(&q), &x, &xd, ContactSet::BOTH_FLAT, true);
    assert_eq!(r.kind.len(), 7);
    assert!(!r.kind.contains(&Row::Tangential(ContactPoint::StanceHeel)));
    assert!(!r.kind.contains(&Row::Tangential(ContactPoint::OtherHeel)));
}

#[test]
fn single_support_agrees_with_model_accel() {
    let p = Params::default();
    let m = Model::new(&p);
    let mut rng = Rng::new(7);
    let (mut worst_qdd, mut worst_force): (f64, f64) = (0.0, 0.0);
    for _ in 0..500 {
        let mut q = rng.config();
        let mut qd = rng.vel(2.0);
        let tau = rng.vel(30.0);
        let d = rng.vel(5.0);
        for flat in [false, true] {
            for knee in [false, true] {
                if flat {
                    q[0] = PI;
                    qd[0] = 0.0;
                }
                if knee {
                    qd[4] = 0.0;
                }
                let set = if flat { ContactSet::STANCE_FLAT } else { ContactSet::STANCE_TOE };
                let a = m.accel(&q, &qd, &tau, &d, Constraints { foot: flat, knee });
                assert!(a.ok);
                let r = dynamics_q(&m, set, &q, &qd, &tau, &d, knee).unwrap();
                assert!(!r.rank_deficient);
                worst_qdd = worst_qdd.max(rel_err(&r.qdd, &a.qdd));
                assert!(r.xdd[0].abs() < 1e-9 && r.xdd[1].abs() < 1e-9, "base accelerates: {:?}", &r.xdd[..2]);
                // ground force, toe moment, FRI and knee lock against today's
                let g = ground_reaction(&m, &q, &qd, &tau, &d, flat, knee);
                let f = r.forces;
                let w = m.mtot * p.g0;
                worst_force = worst_force.max(((f.foot[0][0] - g.f_t).abs() + (f.foot[0][1] - g.f_n).abs()) / w);
                assert_eq!(f.foot[1], [0.0, 0.0]);
                if flat {
                    // the ground moment about the toe is the heel's normal force at -l1 along Y
                    let moment = -p.l[0] * f.point[ContactPoint::StanceHeel as usize][1];
                    worst_force = worst_force.max((moment - a.lambda_foot).abs() / (w * p.l[0]));
                    // FRI from the toe along Y (<= 0 in the foot) = CoP from the heel - l1
                    assert!((f.cop[0] - p.l[0] - g.fri).abs() < 1e-9 * (1.0 + g.fri.abs()), "{} {}", f.cop[0], g.fri);
                } else {
                    assert_eq!(f.cop[0], p.l[0]);
                }
                if knee {
                    worst_force = worst_force.max((f.knee - a.lambda_knee).abs() / w);
                }
            }
        }
    }
    eprintln!("single support vs Model::accel: qdd rel {worst_qdd:.2e}, forces rel (to m g) {worst_force:.2e}");
    assert!(worst_qdd < 1e-9 && worst_force < 1e-9, "{worst_qdd} {worst_force}");
}

/// Moves `q` onto the set's contact manifold (every point of the set at z = 0, the stance toe at the
/// origin, `q5` kept if the knee is locked) by Gauss-Newton, then `qd` onto its velocity constraints.
fn consistent(m: &Model, set: ContactSet, q: [f64; 6], qd: [f64; 6], knee: bool) -> ([f64; 6], [f64; 6]) {
    assert!(set.contains(ContactPoint::StanceToe));
    let mut q = q;
    for _ in 0..50 {
        let (x, xd) = floating(&q, &[0.0; 6]);
        let pts: Vec<_> = set.points().into_iter().filter(|&c| c != ContactPoint::StanceToe).collect();
        let n = pts.len() + usize::from(knee);
        let mut jz = DMatrix::<f64>::zeros(n, 6);
        let mut phi = nalgebra::DVector::<f64>::zeros(n);
        for (i, &cp) in pts.iter().enumerate() {
            let k = point_kin(&m.params, &x, &xd, cp);
            phi[i] = k.pos[1];
            for c in 0..6 {
                jz[(i, c)] = k.jac[1][2 + c];
            }
        }
        if knee {
            jz[(n - 1, 4)] = 1.0;
        }
        if phi.amax() < 1e-15 {
            break;
        }
        let dq = jz.svd(true, true).solve(&phi, 1e-12).unwrap();
        for c in 0..6 {
            q[c] -= dq[c];
        }
    }
    let (x, xd) = floating(&q, &qd);
    let rows = constraint_rows(m, &plant::kinematics::Trig::from_q(&q), &x, &xd, set, knee);
    // the base rows hold the base at rest; project the angle rates on the other rows' null space
    let keep: Vec<usize> = (0..rows.kind.len())
        .filter(|&i| {
            !matches!(rows.kind[i], Row::Tangential(ContactPoint::StanceToe) | Row::Normal(ContactPoint::StanceToe))
        })
        .collect();
    let j = DMatrix::from_fn(keep.len(), 6, |i, c| rows.jac[(keep[i], 2 + c)]);
    let v = nalgebra::DVector::from_column_slice(&qd);
    let pinv = j.clone().pseudo_inverse(1e-12).unwrap();
    let vp = &v - &pinv * (&j * &v);
    (q, std::array::from_fn(|i| vp[i]))
}

/// One RK4 step of the constrained ODE of `set` for `(q, qd, W)`, `W` the work of `tau'` and `d`.
fn rk4<F: Fn(f64, &[f64; 6], &[f64; 6]) -> ([f64; 6], [f64; 6])>(
    m: &Model,
    set: ContactSet,
    knee: bool,
    t: f64,
    s: &[f64; 13],
    h: f64,
    input: &F,
) -> [f64; 13] {
    let f = |t: f64, s: &[f64; 13]| -> [f64; 13] {
        let q: [f64; 6] = std::array::from_fn(|i| s[i]);
        let qd: [f64; 6] = std::array::from_fn(|i| s[6 + i]);
        let (tau, d) = input(t, &q, &qd);
        let r = dynamics_q(m, set, &q, &qd, &tau, &d, knee).unwrap();
        let power: f64 = (1..6).map(|i| tau[i] * qd[i]).sum::<f64>() + (0..6).map(|i| d[i] * qd[i]).sum::<f64>();
        let mut out = [0.0; 13];
        out[..6].copy_from_slice(&qd);
        out[6..12].copy_from_slice(&r.qdd);
        out[12] = power;
        out
    };
    let add = |a: &[f64; 13], c: f64, b: &[f64; 13]| -> [f64; 13] { std::array::from_fn(|i| a[i] + c * b[i]) };
    let k1 = f(t, s);
    let k2 = f(t + h / 2.0, &add(s, h / 2.0, &k1));
    let k3 = f(t + h / 2.0, &add(s, h / 2.0, &k2));
    let k4 = f(t + h, &add(s, h, &k3));
    std::array::from_fn(|i| s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

#[test]
fn double_support_power_balance_and_drift() {
    let p = Params::default();
    let m = Model::new(&p);
    let stand = [PI, -1.3, -0.6, -2.0 * (PI - 1.3), 0.0, PI - 1.3];
    // (set, knee locked, initial guess): both flat with the other knee bent and free; the other foot on
    // its toe (heel up) with the knee locked, a four-bar linkage; the stance foot on its toe with the
    // other foot flat; both flat and locked (only the torso moves)
    let bent = [PI, -1.25, -0.6, -2.0 * (PI - 1.3) - 0.25, -0.5, PI - 1.05];
    let heel_up = [PI, -1.3, -0.6, -2.0 * (PI - 1.3), 0.0, PI - 1.3 - 0.2];
    let cases: [(ContactSet, bool, [f64; 6]); 5] = [
        (ContactSet::BOTH_FLAT, false, bent),
        (ContactSet::from_codes(3, 2), true, heel_up),
        (ContactSet::from_codes(2, 3), true, [PI - 0.1, -1.2, -0.6, -2.0 * (PI - 1.3), 0.0, PI - 1.2]),
        (ContactSet::from_codes(2, 2), true, [PI - 0.1, -1.2, -0.6, -2.0 * (PI - 1.3), 0.0, PI - 1.4]),
        (ContactSet::BOTH_FLAT, true, stand),
    ];
    let mut rng = Rng::new(5);
    for (set, knee, guess) in cases {
        let (q0, qd0) = consistent(&m, set, guess, rng.vel(0.5), knee);
        let mr = &m;
        let input = move |t: f64, q: &[f64; 6], qd: &[f64; 6]| {
            let mut tau = [0.0; 6];
            for i in 1..6 {
                tau[i] = 40.0 * (q0[i] - q[i]) - 5.0 * qd[i] + 3.0 * (5.0 * t + i as f64).sin();
            }
            tau[2] += mr.gravity_vector(q)[2];
            let d: [f64; 6] = std::array::from_fn(|i| 0.5 * (7.0 * t - i as f64).cos());
            (tau, d)
        };
        let mut s = [0.0; 13];
        s[..6].copy_from_slice(&q0);
        s[6..12].copy_from_slice(&qd0);
        let e0 = m.energy(&q0, &qd0);
        let h = 2e-4;
        let (mut worst_bal, mut worst_inst, mut worst_pos, mut worst_vel, mut scale): (f64, f64, f64, f64, f64) =
            (0.0, 0.0, 0.0, 0.0, 0.0);
        let mut min_normal = f64::INFINITY;
        for k in 0..1000 {
            let t = k as f64 * h;
            let q: [f64; 6] = std::array::from_fn(|i| s[i]);
            let qd: [f64; 6] = std::array::from_fn(|i| s[6 + i]);
            let (tau, d) = input(t, &q, &qd);
            let r = dynamics_q(&m, set, &q, &qd, &tau, &d, knee).unwrap();
            assert!(!r.rank_deficient, "{set:?}");
            for cp in set.points() {
                min_normal = min_normal.min(r.forces.point[cp as usize][1]);
            }
            // instantaneous dE/dt along (qd, qdd) by a central difference of the energy
            let hh = 1e-6;
            let ep =
                m.energy(&std::array::from_fn(|i| q[i] + hh * qd[i]), &std::array::from_fn(|i| qd[i] + hh * r.qdd[i]));
            let em =
                m.energy(&std::array::from_fn(|i| q[i] - hh * qd[i]), &std::array::from_fn(|i| qd[i] - hh * r.qdd[i]));
            let power: f64 = (1..6).map(|i| tau[i] * qd[i]).sum::<f64>() + (0..6).map(|i| d[i] * qd[i]).sum::<f64>();
            let pscale = 1.0 + (1..6).map(|i| (tau[i] * qd[i]).abs()).sum::<f64>() + m.kinetic_energy(&q, &qd);
            worst_inst = worst_inst.max(((ep - em) / (2.0 * hh) - power).abs() / pscale);
            // energy balance along the RK4 trajectory, and the drift of the contacts
            let e = m.energy(&q, &qd);
            scale = scale.max(e0.abs()).max(e.abs());
            worst_bal = worst_bal.max((e - e0 - s[12]).abs());
            let (x, xd) = floating(&q, &qd);
            let (pz, v) = contact_residual(&m, set, &x, &xd, knee);
            worst_pos = worst_pos.max(pz);
            worst_vel = worst_vel.max(v);
            s = rk4(&m, set, knee, t, &s, h, &input);
        }
        let bal = worst_bal / scale;
        eprintln!(
            "double support {set:?} knee locked {knee}: energy balance {bal:.2e} (rel), instantaneous dE/dt {worst_inst:.2e} (rel), drift z {worst_pos:.2e} m, v {worst_vel:.2e} m/s, min normal force {min_normal:.1} N"
        );
        assert!(bal < 1e-9, "{set:?}: {bal}");
        assert!(worst_inst < 1e-7, "{set:?}: {worst_inst}");
        assert!(worst_pos < 1e-9 && worst_vel < 1e-9, "{set:?}: {worst_pos} {worst_vel}");
    }
}

#[test]
fn standing_still_in_double_support() {
    let p = Params::default();
    let m = Model::new(&p);
    let q0 = [PI, -1.3, -0.6, -2.0 * (PI - 1.3), 0.0, PI - 1.3];
    let qd = [0.0; 6];
    let w = m.mtot * p.g0;
    // a PD on the actuated joints toward the pose plus holding torques: the torso's gravity (the only
    // motion left to a rigid triangle on two flat feet with the knee locked) and ankle torques `a`
    // (stance, other) that the triangle takes up as internal forces; at rest on the pose the PD is 0
    let tau = |q: &[f64; 6], qd: &[f64; 6], a: [f64; 2]| -> [f64; 6] {
        let mut tau = [0.0; 6];
        for i in 1..6 {
            tau[i] = 150.0 * (q0[i] - q[i]) - 20.0 * qd[i];
        }
        tau[2] += m.gravity_vector(q)[2];
        tau[1] += a[0];
        tau[5] += a[1];
        tau
    };
    let solve =
        |a: [f64; 2]| dynamics_q(&m, ContactSet::BOTH_FLAT, &q0, &qd, &tau(&q0, &qd, a), &[0.0; 6], true).unwrap();
    // no ankle torque: the spring alone (K0 - KM q2 = 29 N m) pushes the front toe down
    let r0 = solve([0.0, 0.0]);
    eprintln!(
        "standing, no ankle torque: normal front {:.3} N, rear {:.3} N, CoP from the heel front {:.5} m, rear {:.5} m",
        r0.forces.foot[0][1], r0.forces.foot[1][1], r0.forces.cop[0], r0.forces.cop[1]
    );
    // the ankle torques that put both centres of pressure at mid-sole: there the heel and toe normal
    // forces of each foot are equal, and their differences are affine in the torques
    let diff = |r: &Dynamics| {
        let n = |cp: ContactPoint| r.forces.point[cp as usize][1];
        [
            n(ContactPoint::StanceToe) - n(ContactPoint::StanceHeel),
            n(ContactPoint::OtherToe) - n(ContactPoint::OtherHeel),
        ]
    };
    let c0 = diff(&r0);
    let c1 = diff(&solve([1.0, 0.0]));
    let c2 = diff(&solve([0.0, 1.0]));
    let (a11, a12, a21, a22) = (c1[0] - c0[0], c2[0] - c0[0], c1[1] - c0[1], c2[1] - c0[1]);
    let (b1, b2) = (-c0[0], -c0[1]);
    let det = a11 * a22 - a12 * a21;
    let a = [(b1 * a22 - a12 * b2) / det, (a11 * b2 - a21 * b1) / det];
    let r = solve(a);
    let f = r.forces;
    let total = [f.foot[0][0] + f.foot[1][0], f.foot[0][1] + f.foot[1][1]];
    eprintln!(
        "standing, ankle torques {:.3?} N m: normal front {:.3} N, rear {:.3} N, sum {:.6} vs m g cos phi {:.6}; tangential sum {:.6} vs -m g sin phi {:.6}; CoP front {:.5} m, rear {:.5} m; max |qdd| {:.1e}",
        a,
        f.foot[0][1],
        f.foot[1][1],
        total[1],
        w * p.phi.cos(),
        total[0],
        -w * p.phi.sin(),
        f.cop[0],
        f.cop[1],
        r.qdd.iter().fold(0.0f64, |a, v| a.max(v.abs()))
    );
    for r in [&r0, &r] {
        let f = r.forces;
        assert!(r.qdd.iter().all(|v| v.abs() < 1e-9), "{:?}", r.qdd);
        let total = [f.foot[0][0] + f.foot[1][0], f.foot[0][1] + f.foot[1][1]];
        assert!((total[1] - w * p.phi.cos()).abs() < 1e-9 * w);
        assert!((total[0] + w * p.phi.sin()).abs() < 1e-9 * w);
    }
    for foot in 0..2 {
        assert!(f.foot[foot][1] > 0.0);
        assert!((f.cop[foot] - 0.05).abs() < 1e-9, "CoP {foot}: {}", f.cop[foot]);
    }
    for cp in ContactPoint::ALL {
        assert!(f.point[cp as usize][1] > 0.0, "{cp:?} pulls: {:?}", f.point[cp as usize]);
    }
    // without ankle torque the front CoP is beyond the toe: the front foot would tip onto its toe
    assert!(r0.forces.cop[0] > p.l[0]);
}

#[test]
fn impacts_dissipate_and_stop_the_contact_points() {
    let p = Params::default();
    let m = Model::new(&p);
    let mut rng = Rng::new(21);
    let mut worst_v: f64 = 0.0;
    let mut worst_gain = f64::NEG_INFINITY;
    for n in 0..2000 {
        let q = rng.any_config();
        let mut x = [0.0; NX];
        x[2..].copy_from_slice(&q);
        let xd: [f64; NX] = std::array::from_fn(|i| if i < 2 && n % 2 == 0 { 0.0 } else { rng.uniform(-2.0, 2.0) });
        let set = ContactSet((n % 15 + 1) as u8);
        let knee = n % 3 == 0;
        let r = impact::impact(&m, &x, &xd, set, knee).unwrap();
        worst_gain = worst_gain.max((r.kinetic_after - r.kinetic_before) / r.kinetic_before);
        assert!(
            r.kinetic_after <= r.kinetic_before * (1.0 + 1e-12),
            "{set:?}: {} -> {}",
            r.kinetic_before,
            r.kinetic_after
        );
        let scale = 1.0 + xd.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        for cp in set.points() {
            let v = r.velocity_after[cp as usize];
            // random poses include nearly singular ones (J's smallest singular value down to ~1e-6)
            worst_v = worst_v.max(v[0].abs().max(v[1].abs()) / scale);
        }
        if knee {
            worst_v = worst_v.max(r.xd[6].abs() / scale);
        }
        // the impulses: M (xd+ - xd-) = J^T Lambda, checked through the momentum of motions that keep
        // the constraints (orthogonal to every row): unchanged
        let (me, _) = plant::multicontact::domain::floating_terms(&m, &x, &xd);
        let rows = constraint_rows(&m, &plant::kinematics::Trig::from_q(&q), &x, &xd, set, knee);
        let svd = rows.jac.clone().svd(false, true);
        let vt = svd.v_t.unwrap();
        let rank = svd.singular_values.iter().filter(|&&s| s > 1e-10).count();
        let dv = nalgebra::SVector::<f64, NX>::from_fn(|i, _| r.xd[i] - xd[i]);
        let dp = me * dv;
        // null-space directions of J: complete the row space basis by Gram-Schmidt on unit vectors
        let mut basis: Vec<nalgebra::SVector<f64, NX>> =
            (0..rank).map(|i| nalgebra::SVector::<f64, NX>::from_fn(|c, _| vt[(i, c)])).collect();
        for e in 0..NX {
            let mut u = nalgebra::SVector::<f64, NX>::zeros();
            u[e] = 1.0;
            for b in &basis {
                u -= b * b.dot(&u);
            }
            if u.norm() > 1e-6 {
                let u = u / u.norm();
                assert!(
                    u.dot(&dp).abs() < 1e-9 * scale * 50.0,
                    "{set:?}: momentum along a free motion changed by {}",
                    u.dot(&dp)
                );
                basis.push(u);
            }
        }
    }
    eprintln!("impacts: worst contact velocity after {worst_v:.2e} (rel), worst kinetic-energy change {worst_gain:.2e} (rel, <= 0)");
    assert!(worst_v < 1e-12, "{worst_v}");
    // both feet flat on the same spot: the other foot's rows repeat the stance foot's, rank deficient
    let q = [PI, -std::f64::consts::FRAC_PI_2, 0.0, -PI, 0.0, std::f64::consts::FRAC_PI_2];
    let (x, xd) = floating(&q, &[0.3, -0.5, 0.2, 0.4, 0.0, -0.7]);
    let r = impact::impact(&m, &x, &xd, ContactSet::BOTH_FLAT, true).unwrap();
    assert!(r.rank_deficient);
    assert!(r.kinetic_after <= r.kinetic_before);
    for cp in ContactPoint::ALL {
        assert!(
            r.velocity_after[cp as usize].iter().all(|v| v.abs() < 1e-9),
            "{cp:?} {:?}",
            r.velocity_after[cp as usize]
        );
    }
}

#[test]
fn gait_ground_collision_releases_the_rear_foot_and_agrees_with_impact_rs() {
    let p = Params::walking_preset();
    let m = Model::new(&p);
    let mut b =
        Biped::new(p.clone(), WALKING_GAIT_X0[..6].try_into().unwrap(), WALKING_GAIT_X0[6..].try_into().unwrap(), 1e-9)
            .unwrap();
    // run to just before the first ground collision, 0.1 ms at a time
    let mut pre = (b.state.q, b.state.qd, b.state.foot(), b.state.t);
    for k in 1..20_000 {
        pre = (b.state.q, b.state.qd, b.state.foot(), b.state.t);
        b.advance(k as f64 * 1e-4, &mut reference_gait::pd).unwrap();
        if b.state.step > 0 {
            break;
        }
    }
    assert_eq!(b.state.step, 1, "no ground collision");
    let (q, qd, foot, t) = pre;
    assert_eq!(qd[4], 0.0, "the knee is locked before the collision");
    let (x, xd) = floating(&q, &qd);
    let toe = point_kin(&p, &x, &xd, ContactPoint::OtherToe);
    let heel = point_kin(&p, &x, &xd, ContactPoint::OtherHeel);
    let th6 = plant::impact::wrap_pi(plant::kinematics::abs_angles(&q)[5]);
    eprintln!("gait: pre-collision state at t = {t:.4} s ({foot:?}), swing toe z {:.2e} m (vz {:.3} m/s), heel z {:.2e} m, th6 {th6:.4} rad", toe.pos[1], toe.vel[1], heel.pos[1]);
    let before = if foot == FootContact::Flat { ContactSet::STANCE_FLAT } else { ContactSet::STANCE_TOE };
    let striking = ContactSet::of(&[ContactPoint::OtherHeel, ContactPoint::OtherToe]);
    let sel = select_impact(&m, &x, &xd, before, striking, true);
    for c in &sel.candidates {
        eprintln!("  candidate {:?} (codes {}/{}): min normal impulse {:.4} N s, min release velocity {:.4} m/s, qualifies {}", c.set, c.set.stance_code(), c.set.other_code(), c.min_normal_impulse, c.min_release_velocity, c.qualifies);
    }
    let chosen = sel.chosen().expect("a post-impact set");
    assert_eq!(chosen.set, striking, "the rear (stance) foot must leave");
    assert_eq!(sel.qualifying, 1);
    // the candidate keeping the rear toe needs a pulling impulse on it
    let keep = sel.candidates.iter().find(|c| c.set == striking.union(before)).unwrap();
    assert!(!keep.qualifies && keep.result.as_ref().unwrap().impulse.point[ContactPoint::StanceToe as usize][1] < 0.0);
    // today's ground collision: the same projection (toe velocity and foot rate zero = toe and heel
    // velocity zero, knee locked, floating base)
    let old = ground_collision(&m, &q, &qd).unwrap();
    let new = chosen.result.as_ref().unwrap();
    let e_xd = rel_err(&new.xd, &old.xd);
    let imp = new.impulse;
    let of = ContactPoint::OtherToe as usize;
    let oh = ContactPoint::OtherHeel as usize;
    let e_imp = rel_err(
        &[imp.foot[1][0], imp.foot[1][1], imp.point[oh][1], imp.point[of][1], imp.knee],
        &[old.impulse[0], old.impulse[1], old.heel_normal, old.toe_normal, old.impulse[3]],
    );
    eprintln!(
        "gait collision: xd+ rel diff to impact.rs {e_xd:.2e}, impulses rel diff {e_imp:.2e}; heel/toe normal impulses {:.4}/{:.4} N s (impact.rs {:.4}/{:.4}); kinetic {:.4} -> {:.4} J (impact.rs {:.4} -> {:.4})",
        imp.point[oh][1], imp.point[of][1], old.heel_normal, old.toe_normal, new.kinetic_before, new.kinetic_after, old.kinetic_before, old.kinetic_after
    );
    assert!(e_xd < 1e-9, "{e_xd}");
    assert!(e_imp < 1e-9, "{e_imp}");
    assert!((new.velocity_after[ContactPoint::StanceToe as usize][1] - old.old_toe_vz).abs() < 1e-9);
    // entering the new domain (the front foot flat, the rear foot in the air, base moving): the normal
    // forces with the torques off (the controller's labels change at the relabelling)
    let after = dynamics(&m, chosen.set, &x, &new.xd, &[0.0; 6], &[0.0; 6], true).unwrap();
    let fz = |cp: ContactPoint| after.forces.point[cp as usize][1];
    eprintln!(
        "entering {:?} after the collision: heel/toe normal forces {:.2}/{:.2} N, CoP {:.4} m from the heel",
        chosen.set,
        fz(ContactPoint::OtherHeel),
        fz(ContactPoint::OtherToe),
        after.forces.cop[1]
    );
    assert!(fz(ContactPoint::OtherHeel) > 0.0 && fz(ContactPoint::OtherToe) > 0.0);
    // geometrically the toe strikes first (the heel is a fraction of a millimetre up): the impact onto
    // the toe alone, for the record (a foot slap of the heel would follow)
    let toe_only = select_impact(&m, &x, &xd, before, ContactSet::of(&[ContactPoint::OtherToe]), true);
    if let Some(c) = toe_only.chosen() {
        let r = c.result.as_ref().unwrap();
        eprintln!(
            "gait collision on the toe alone: chosen {:?}, toe impulse (t, n) {:.4?} N s, kinetic {:.4} -> {:.4} J, heel vz after {:.4} m/s",
            c.set,
            r.impulse.point[of],
            r.kinetic_before,
            r.kinetic_after,
            r.velocity_after[oh][1]
        );
    } else {
        eprintln!("gait collision on the toe alone: no candidate qualifies");
    }
    // the post-impact angle rates relabel with the new stance toe at rest, as the automaton does it
    let (_, nqd) = plant::impact::relabel(&q, &angles(&new.xd));
    assert!(nqd[0].abs() < 1e-12, "new stance foot rate {}", nqd[0]);
    let ev = b.drain_events();
    assert!(ev.iter().any(|e| e.kind == plant::EventKind::GroundCollision));
}

#[test]
fn post_impact_set_rule() {
    let p = Params::default();
    let m = Model::new(&p);
    let mut rng = Rng::new(33);
    let (mut double, mut release, mut partial, mut none, mut several, mut landings, mut retried_on_toe) =
        (0, 0, 0, 0, 0, 0, 0);
    for n in 0..6000 {
        let flat = n % 2 == 0;
        let mut q = rng.config();
        q[4] = 0.0;
        q[0] = if flat { PI } else { rng.uniform(2.8, PI) };
        let th2 = rng.uniform(1.0, 1.45);
        let th4 = rng.uniform(-1.45, -1.0);
        q[1] = th2 - q[0];
        q[3] = th4 - th2;
        q[5] = -rng.uniform(-0.05, 0.05) - (q[0] + q[1] + q[3]);
        let mut qd = rng.vel(1.5);
        qd[4] = 0.0;
        if flat {
            qd[0] = 0.0;
        }
        let (x, xd) = floating(&q, &qd);
        let before = if flat { ContactSet::STANCE_FLAT } else { ContactSet::STANCE_TOE };
        let striking = if n % 3 == 0 {
            ContactSet::of(&[ContactPoint::OtherToe])
        } else {
            ContactSet::of(&[ContactPoint::OtherHeel, ContactPoint::OtherToe])
        };
        // a landing: the striking points move into the ground
        if striking.points().into_iter().any(|cp| point_kin(&p, &x, &xd, cp).vel[1] >= 0.0) {
            continue;
        }
        landings += 1;
        let sel = select_impact(&m, &x, &xd, before, striking, true);
        assert_eq!(sel.candidates.len(), 1 << before.len());
        if sel.qualifying > 1 {
            several += 1;
        }
        let Some(c) = sel.chosen() else {
            none += 1;
            // a flat landing whose heel would be pulled: the foot lands on its toe alone
            // (the rest: a toe landing whose sticking impulse pulls the toe, the no-slip impact coupling
            // the tangential impulse into the normal one; a sliding impact model would be needed there)
            if striking.len() == 2 {
                let toe = ContactSet::of(&[ContactPoint::OtherToe]);
                if select_impact(&m, &x, &xd, before, toe, true).chosen().is_some() {
                    retried_on_toe += 1;
                }
            }
            assert_eq!(sel.qualifying, 0);
            continue;
        };
        assert!(c.qualifies);
        assert!(sel.candidates.iter().all(|o| !o.qualifies || o.set.len() <= c.set.len()), "a larger set qualifies");
        let full = sel.candidates.iter().find(|o| o.set == striking.union(before)).unwrap();
        if full.qualifies {
            assert_eq!(c.set, full.set, "the set keeping every point qualifies and is the largest");
        }
        let r = c.result.as_ref().unwrap();
        assert!(r.kinetic_after <= r.kinetic_before * (1.0 + 1e-12));
        for cp in ContactPoint::ALL {
            let v = r.velocity_after[cp as usize];
            if c.set.contains(cp) {
                assert!(v[0].abs() < 1e-9 && v[1].abs() < 1e-9);
                assert!(r.impulse.point[cp as usize][1] >= -1e-9);
            } else if before.contains(cp) {
                assert!(v[1] >= -1e-9, "a released point moves into the ground");
            }
        }
        if c.set == full.set {
            double += 1;
        } else if c.set == striking {
            release += 1;
            // the rear foot leaves because keeping it would pull it into the ground
            let r = full.result.as_ref().unwrap();
            let pulls = before
                .points()
                .into_iter()
                .chain(striking.points())
                .any(|cp| r.impulse.point[cp as usize][1] < -1e-12 * m.mtot * p.g0);
            assert!(pulls || full.min_release_velocity < -1e-9);
        } else {
            partial += 1;
        }
    }
    eprintln!("post-impact rule over {landings} random landings: double support {double}, rear foot released {release}, rear foot partly kept {partial}, none qualifies {none} (of which {retried_on_toe} flat landings qualify when struck on the toe alone), several qualify {several}");
    assert!(double > 0 && release > 0);
}

#[test]
fn floating_base_domains_balance_power() {
    // domains without the stance toe: the base moves, so the base rows of the bias are exercised
    let p = Params::default();
    let m = Model::new(&p);
    let mut rng = Rng::new(8);
    // the floating energy with the base at rest at the origin is today's energy
    for _ in 0..50 {
        let (q, qd) = (rng.config(), rng.vel(2.0));
        let (x, xd) = floating(&q, &qd);
        assert!((floating_energy(&m, &x, &xd) - m.energy(&q, &qd)).abs() < 1e-12 * (1.0 + m.energy(&q, &qd).abs()));
    }
    // (set, knee locked, angles): the other foot flat with the stance foot in the air (after a collision
    // that released it); the stance foot on its heel alone; the other foot on its toe, knee free
    let cases: [(ContactSet, bool, [f64; 6]); 3] = [
        (ContactSet::from_codes(0, 3), true, [PI - 0.2, -1.2, -0.6, -2.0 * (PI - 1.3), 0.0, PI - 1.3 - 0.1]),
        (ContactSet::from_codes(1, 0), false, [PI + 0.15, -1.6, -0.1, -3.0, -0.4, 2.0]),
        (ContactSet::from_codes(0, 2), false, [PI - 0.2, -1.2, -0.6, -2.0 * (PI - 1.3), -0.3, PI - 1.5]),
    ];
    for (set, knee, q) in cases {
        // put the base so that the set's first point is on the ground, the foot flat if both its points are
        let mut x = [0.0; NX];
        x[2..].copy_from_slice(&q);
        if set.other_code() == 3 {
            x[7] -= plant::kinematics::abs_angles(&q)[5];
        }
        let cp0 = set.points()[0];
        let k = point_kin(&p, &x, &[0.0; NX], cp0);
        x[1] -= k.pos[1];
        // velocities in the null space of the rows
        let xd0: [f64; NX] = std::array::from_fn(|_| rng.uniform(-0.5, 0.5));
        let rows = constraint_rows(&m, &plant::kinematics::Trig::from_q(&angles(&x)), &x, &xd0, set, knee);
        let v = nalgebra::DVector::from_column_slice(&xd0);
        let vp = &v - rows.jac.clone().pseudo_inverse(1e-12).unwrap() * (&rows.jac * &v);
        let xd: [f64; NX] = std::array::from_fn(|i| vp[i]);
        let run = floating_run(&m, set, knee, &x, &xd, 5.0, 1000, false);
        let s = run.end;
        let (worst, drift) = (run.balance, run.drift);
        let base_moved = (s[0] - x[0]).abs() + (s[1] - x[1]).abs();
        eprintln!("floating {set:?} knee locked {knee}: energy balance {worst:.2e} (rel), contact drift {drift:.2e}, base moved {base_moved:.3} m");
        assert!(worst < 1e-9, "{set:?}");
        assert!(drift < 1e-9, "{set:?}: {drift}");
        assert!(base_moved > 1e-3, "{set:?}: the base should move");
    }
}

#[test]
fn single_support_guards_are_the_multi_contact_forces() {
    // the automaton's guards in the paper's sets (minimal-coordinate multipliers) against the forces
    // of the multi-contact dynamics that every other set uses
    let p = Params::default();
    let m = Model::new(&p);
    let mut rng = Rng::new(13);
    for _ in 0..300 {
        let mut q = rng.config();
        let mut qd = rng.vel(2.0);
        let (tau, d) = (rng.vel(30.0), rng.vel(5.0));
        for flat in [false, true] {
            if flat {
                q[0] = PI;
                qd[0] = 0.0;
            }
            let set = if flat { ContactSet::STANCE_FLAT } else { ContactSet::STANCE_TOE };
            let state = HybridState {
                t: 0.0,
                q,
                qd,
                contact: set,
                knee: Knee::Free,
                step: 0,
                toe_y: 0.0,
                heel_y: 0.0,
                last_event_time: 0.0,
                failure: None,
            };
            let b = Biped::restore(p.clone(), 1e-9, state, 0.0);
            let g = b.guard_values_for(&tau, &d);
            let (x, xd) = floating(&q, &qd);
            let r = dynamics(&m, set, &x, &xd, &tau, &d, false).unwrap();
            let w = m.mtot * p.g0;
            let close = |a: f64, b: f64, s: f64| assert!((a - b).abs() < 1e-9 * s, "{a} vs {b}");
            let n = |cp: ContactPoint| r.forces.point[cp as usize][1];
            if flat {
                close(g[Guard::LiftStanceHeel as usize], p.l[0] * n(ContactPoint::StanceHeel), w * p.l[0]);
                assert_eq!(g[Guard::TouchStanceHeel as usize], f64::INFINITY);
            } else {
                assert_eq!(g[Guard::LiftStanceHeel as usize], f64::INFINITY);
                assert_eq!(g[Guard::TouchStanceHeel as usize], PI - q[0]);
            }
            close(g[Guard::LiftStanceToe as usize], p.l[0] * n(ContactPoint::StanceToe), w * p.l[0]);
            let [ft, fnn] = r.forces.foot[0];
            close(g[Guard::SlipStance as usize], p.mu * fnn - ft.abs(), w);
            for (guard, bp) in [
                (Guard::TouchOtherHeel, plant::kinematics::BodyPoint::SwingHeel),
                (Guard::TouchOtherToe, plant::kinematics::BodyPoint::SwingToe),
            ] {
                assert_eq!(g[guard as usize], plant::kinematics::position(&p, &q, bp)[1]);
            }
            for guard in [Guard::LiftOtherHeel, Guard::LiftOtherToe, Guard::SlipOther, Guard::TouchStanceToe] {
                assert_eq!(g[guard as usize], f64::INFINITY);
            }
        }
    }
}

/// Floating-base state on the contact manifold of `set`: Gauss-Newton on the heights of its points over
/// all eight coordinates from `q` (base at the origin), then `xd` projected on the rows' null space.
fn consistent_floating(m: &Model, set: ContactSet, q: [f64; 6], xd: [f64; NX], knee: bool) -> ([f64; NX], [f64; NX]) {
    let (mut x, _) = floating(&q, &[0.0; 6]);
    let pts = set.points();
    for _ in 0..60 {
        let mut jz = DMatrix::<f64>::zeros(pts.len(), NX);
        let mut phi = nalgebra::DVector::<f64>::zeros(pts.len());
        for (i, &cp) in pts.iter().enumerate() {
            let k = point_kin(&m.params, &x, &[0.0; NX], cp);
            phi[i] = k.pos[1];
            for c in 0..NX {
                jz[(i, c)] = k.jac[1][c];
            }
        }
        if knee {
            jz.column_mut(6).fill(0.0);
        }
        if phi.amax() < 1e-15 {
            break;
        }
        let dx = jz.svd(true, true).solve(&phi, 1e-12).unwrap();
        for c in 0..NX {
            x[c] -= dx[c];
        }
    }
    let rows = constraint_rows(m, &plant::kinematics::Trig::from_q(&angles(&x)), &x, &xd, set, knee);
    let v = nalgebra::DVector::from_column_slice(&xd);
    let vp = &v - rows.jac.clone().pseudo_inverse(1e-12).unwrap() * (&rows.jac * &v);
    (x, std::array::from_fn(|i| vp[i]))
}

#[test]
fn every_domain_balances_power_and_holds_its_contacts() {
    let p = Params::default();
    let m = Model::new(&p);
    let mut rng = Rng::new(99);
    // near the section 4.2 pose, the other knee a little bent, both feet a little tilted
    let q = [PI - 0.05, -1.25, -0.6, -2.0 * (PI - 1.3) - 0.1, -0.2, PI - 1.3 + 0.15];
    let (mut worst_bal, mut worst_drift): (f64, f64) = (0.0, 0.0);
    for set in ContactSet::domains() {
        for knee in [false, true] {
            let xd0: [f64; NX] = std::array::from_fn(|_| rng.uniform(-0.3, 0.3));
            let (x0, xd0) = consistent_floating(&m, set, q, xd0, knee);
            let (pz, v) = contact_residual(&m, set, &x0, &xd0, knee);
            assert!(pz < 1e-12 && v < 1e-12, "{set:?} start: {pz} {v}");
            let run = floating_run(&m, set, knee, &x0, &xd0, 3.0, 250, true);
            worst_bal = worst_bal.max(run.balance);
            worst_drift = worst_drift.max(run.drift);
        }
    }
    eprintln!("all 15 domains x knee free/locked: worst energy balance {worst_bal:.2e} (rel), worst contact drift {worst_drift:.2e}");
    assert!(worst_bal < 1e-9 && worst_drift < 1e-9, "{worst_bal} {worst_drift}");
}

/// What [`floating_run`] measured.
struct FloatingRun {
    /// Worst `|E - E0 - W| / max |E|` over the run (the scale the largest energy so far), `W` the
    /// work of the actuated torques and the disturbances.
    balance: f64,
    /// Worst contact position or velocity residual of the set.
    drift: f64,
    /// The final `[x; xd; W]`.
    end: [f64; 17],
}

/// Integrates the floating-base dynamics of `set` by RK4 (2e-4 s, `n` steps) from a consistent
/// `(x, xd)` under a damped, forced input (`-damping qd + 2 sin(3t + i) + 0.1 q` on the actuated
/// joints, disturbances `0.3 cos(4t + i)`), with the work of the input as a 17th state.
#[allow(clippy::too_many_arguments)]
fn floating_run(
    m: &Model,
    set: ContactSet,
    knee: bool,
    x: &[f64; NX],
    xd: &[f64; NX],
    damping: f64,
    n: usize,
    require_full_rank: bool,
) -> FloatingRun {
    let input = |t: f64, q: &[f64; 6], qd: &[f64; 6]| -> ([f64; 6], [f64; 6]) {
        let tau: [f64; 6] = std::array::from_fn(|i| {
            if i == 0 {
                0.0
            } else {
                -damping * qd[i] + 2.0 * (3.0 * t + i as f64).sin() + 0.1 * q[i]
            }
        });
        let d: [f64; 6] = std::array::from_fn(|i| 0.3 * (4.0 * t + i as f64).cos());
        (tau, d)
    };
    let f = |t: f64, s: &[f64; 17]| -> [f64; 17] {
        let x: [f64; NX] = std::array::from_fn(|i| s[i]);
        let xd: [f64; NX] = std::array::from_fn(|i| s[NX + i]);
        let (tau, d) = input(t, &angles(&x), &angles(&xd));
        let r = dynamics(m, set, &x, &xd, &tau, &d, knee).unwrap();
        assert!(!(require_full_rank && r.rank_deficient), "{set:?} knee {knee}");
        let qd = angles(&xd);
        let mut out = [0.0; 17];
        out[..NX].copy_from_slice(&xd);
        out[NX..2 * NX].copy_from_slice(&r.xdd);
        out[16] = (1..6).map(|i| tau[i] * qd[i]).sum::<f64>() + (0..6).map(|i| d[i] * qd[i]).sum::<f64>();
        out
    };
    let add = |a: &[f64; 17], c: f64, b: &[f64; 17]| -> [f64; 17] { std::array::from_fn(|i| a[i] + c * b[i]) };
    let mut s = [0.0; 17];
    s[..NX].copy_from_slice(x);
    s[NX..2 * NX].copy_from_slice(xd);
    let e0 = floating_energy(m, x, xd);
    let h = 2e-4;
    let (mut balance, mut drift, mut scale): (f64, f64, f64) = (0.0, 0.0, e0.abs());
    for k in 0..n {
        let t = k as f64 * h;
        let k1 = f(t, &s);
        let k2 = f(t + h / 2.0, &add(&s, h / 2.0, &k1));
        let k3 = f(t + h / 2.0, &add(&s, h / 2.0, &k2));
        let k4 = f(t + h, &add(&s, h, &k3));
        s = std::array::from_fn(|i| s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        let x: [f64; NX] = std::array::from_fn(|i| s[i]);
        let xd: [f64; NX] = std::array::from_fn(|i| s[NX + i]);
        let e = floating_energy(m, &x, &xd);
        scale = scale.max(e.abs());
        balance = balance.max((e - e0 - s[16]).abs() / scale);
        let (pz, v) = contact_residual(m, set, &x, &xd, knee);
        drift = drift.max(pz).max(v);
    }
    FloatingRun { balance, drift, end: s }
}
