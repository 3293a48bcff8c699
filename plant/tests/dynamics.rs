//! Dynamics: M, C, g checked against independent computations; energy conservation per mode; FRI.

#![allow(clippy::needless_range_loop, clippy::type_complexity)]

use crate::common;
use common::*;

use nalgebra::SMatrix;
use plant::contact::{fri_moment_balance, ground_reaction, reaction_force};
use plant::dynamics::{Constraints, Model};
use plant::hybrid::{integrate_mode, FootContact, Knee};
use plant::params::Params;
use std::f64::consts::PI;

type M6 = SMatrix<f64, 6, 6>;
fn to_na(m: &[[f64; 6]; 6]) -> M6 {
    M6::from_fn(|i, j| m[i][j])
}

fn param_sets() -> Vec<Params> {
    let odd = Params {
        m: [0.7, 12.0, 15.0, 5.0, 4.0, 0.3],
        c: [0.03, 0.35, 0.3, 0.2, 0.1, 0.07],
        inertia: [0.01, 1.5, 2.0, 0.3, 0.2, 0.02],
        phi: -0.1,
        k0: 5.0,
        km: 12.0,
        ..Params::default()
    };
    vec![Params::default(), odd]
}

#[test]
fn mass_matrix_symmetric_positive_definite() {
    let mut rng = Rng::new(1);
    for p in param_sets() {
        let m = Model::new(&p);
        for _ in 0..500 {
            let q = rng.any_config();
            let mm = m.mass_matrix(&q);
            let n = to_na(&mm);
            let scale = max_abs(&mm);
            assert!((n - n.transpose()).abs().max() <= 1e-14 * scale);
            let ev = n.symmetric_eigen().eigenvalues;
            let min = ev.iter().cloned().fold(f64::INFINITY, f64::min);
            assert!(min > 1e-6, "min eigenvalue {min} at {q:?}");
            assert!(n.cholesky().is_some());
        }
    }
}

#[test]
fn mass_matrix_has_the_sparsity_of_the_kinematic_tree() {
    // the torso (q3) and the swing leg (q4..q6) hang from the hip side by side: no coupling,
    // which the tree factorisation of the mass matrix relies on
    let mut rng = Rng::new(12);
    for p in param_sets() {
        let m = Model::new(&p);
        for j in 3..6 {
            assert_eq!(m.d[2][j], 0.0);
        }
        for _ in 0..100 {
            let mm = m.mass_matrix(&rng.any_config());
            for j in 3..6 {
                assert_eq!((mm[2][j], mm[j][2]), (0.0, 0.0));
            }
        }
    }
}

#[test]
fn mdot_minus_2c_is_skew() {
    let mut rng = Rng::new(2);
    for p in param_sets() {
        let m = Model::new(&p);
        for _ in 0..200 {
            let q = rng.any_config();
            let qd = rng.vel(3.0);
            let h = 1e-6;
            let qp: [f64; 6] = std::array::from_fn(|i| q[i] + h * qd[i]);
            let qm: [f64; 6] = std::array::from_fn(|i| q[i] - h * qd[i]);
            let mdot = (to_na(&m.mass_matrix(&qp)) - to_na(&m.mass_matrix(&qm))) / (2.0 * h);
            let c = to_na(&m.coriolis_matrix(&q, &qd));
            let n = mdot - 2.0 * c;
            let scale = mdot.abs().max() + c.abs().max();
            let asym = (n + n.transpose()).abs().max();
            assert!(asym <= 1e-7 * scale, "asym {asym} scale {scale}");
            // and it is not trivially zero
            assert!(n.abs().max() > 1e-3 * scale);
        }
    }
}

#[test]
fn mass_matrix_matches_kinetic_energy_of_body_velocities() {
    let mut rng = Rng::new(3);
    for p in param_sets() {
        let m = Model::new(&p);
        for _ in 0..100 {
            let q = rng.any_config();
            let mm = m.mass_matrix(&q);
            let unit = |i: usize| -> [f64; 6] { std::array::from_fn(|k| if k == i { 1.0 } else { 0.0 }) };
            let scale = max_abs(&mm);
            for i in 0..6 {
                let ti = kinetic_fd(&p, &q, &unit(i));
                assert!((2.0 * ti - mm[i][i]).abs() <= 1e-8 * scale, "M[{i}][{i}]");
                for j in (i + 1)..6 {
                    let tj = kinetic_fd(&p, &q, &unit(j));
                    let eij: [f64; 6] = std::array::from_fn(|k| unit(i)[k] + unit(j)[k]);
                    let tij = kinetic_fd(&p, &q, &eij);
                    let mij = tij - ti - tj;
                    assert!((mij - mm[i][j]).abs() <= 1e-8 * scale, "M[{i}][{j}] {mij} vs {}", mm[i][j]);
                }
            }
            // kinetic energy function agrees too
            let qd = rng.vel(2.0);
            let t1 = m.kinetic_energy(&q, &qd);
            let t2 = kinetic_fd(&p, &q, &qd);
            assert!(rel(t1, t2) < 1e-9, "{t1} vs {t2}");
        }
    }
}

#[test]
fn gravity_vector_is_gradient_of_potential() {
    let mut rng = Rng::new(4);
    for p in param_sets() {
        let m = Model::new(&p);
        for _ in 0..200 {
            let q = rng.any_config();
            let g = m.gravity_vector(&q);
            let h = 1e-6;
            for i in 0..6 {
                let mut qp = q;
                let mut qm = q;
                qp[i] += h;
                qm[i] -= h;
                let fd = (gravity_potential(&p, &qp) - gravity_potential(&p, &qm)) / (2.0 * h);
                assert!((fd - g[i]).abs() <= 1e-7 * (1.0 + g[i].abs()), "g[{i}] {} vs fd {fd}", g[i]);
            }
            // potential energy = gravity + spring
            let v = m.potential_energy(&q);
            let vs = -p.k0 * q[1] + 0.5 * p.km * q[1] * q[1];
            assert!((v - gravity_potential(&p, &q) - vs).abs() < 1e-10);
            // -dVs/dq2 = tau_M
            assert!((m.spring_torque(&q) - (p.k0 - p.km * q[1])).abs() < 1e-15);
        }
    }
}

#[test]
fn coriolis_matrix_from_christoffel_symbols() {
    let mut rng = Rng::new(5);
    for p in param_sets() {
        let m = Model::new(&p);
        for _ in 0..100 {
            let q = rng.any_config();
            let qd = rng.vel(3.0);
            let h = 1e-6;
            let mut dm = [[[0.0; 6]; 6]; 6]; // dm[k][i][j] = dM_ij/dq_k
            for k in 0..6 {
                let mut qp = q;
                let mut qm = q;
                qp[k] += h;
                qm[k] -= h;
                let a = m.mass_matrix(&qp);
                let b = m.mass_matrix(&qm);
                for i in 0..6 {
                    for j in 0..6 {
                        dm[k][i][j] = (a[i][j] - b[i][j]) / (2.0 * h);
                    }
                }
            }
            let c = m.coriolis_matrix(&q, &qd);
            let scale = max_abs(&c) + 1.0;
            for i in 0..6 {
                for j in 0..6 {
                    let mut cij = 0.0;
                    for k in 0..6 {
                        cij += 0.5 * (dm[k][i][j] + dm[j][i][k] - dm[i][j][k]) * qd[k];
                    }
                    assert!((cij - c[i][j]).abs() <= 1e-7 * scale, "C[{i}][{j}] {} vs {cij}", c[i][j]);
                }
            }
        }
    }
}

#[test]
fn accelerations_satisfy_equations_of_motion() {
    let mut rng = Rng::new(6);
    let p = Params::default();
    let m = Model::new(&p);
    for _ in 0..200 {
        let q = rng.config();
        let qd = rng.vel(2.0);
        let tau = rng.vel(50.0);
        let d = rng.vel(5.0);
        for (foot, knee) in [(false, false), (true, false), (false, true), (true, true)] {
            let a = m.accel(&q, &qd, &tau, &d, Constraints { foot, knee });
            assert!(a.ok);
            let mm = m.mass_matrix(&q);
            let c = m.coriolis_matrix(&q, &qd);
            let g = m.gravity_vector(&q);
            for i in 0..6 {
                let mut lhs = g[i];
                for j in 0..6 {
                    lhs += mm[i][j] * a.qdd[j] + c[i][j] * qd[j];
                }
                let mut rhs = if i == 0 { 0.0 } else { tau[i] } + d[i];
                if i == 1 {
                    rhs += p.k0 - p.km * q[1];
                }
                if i == 0 && foot {
                    rhs += a.lambda_foot;
                }
                if i == 4 && knee {
                    rhs += a.lambda_knee;
                }
                assert!((lhs - rhs).abs() < 1e-9 * (1.0 + lhs.abs()), "row {i} mode {foot} {knee}: {lhs} vs {rhs}");
            }
            if foot {
                assert_eq!(a.qdd[0], 0.0);
            }
            if knee {
                assert_eq!(a.qdd[4], 0.0);
            }
        }
        // tau[0] is ignored, d[0] is not
        let mut tau2 = tau;
        tau2[0] += 100.0;
        let a1 = m.accel(&q, &qd, &tau, &d, Constraints::NONE);
        let a2 = m.accel(&q, &qd, &tau2, &d, Constraints::NONE);
        assert_eq!(a1.qdd, a2.qdd);
        let mut d2 = d;
        d2[0] += 1.0;
        let a3 = m.accel(&q, &qd, &tau, &d2, Constraints::NONE);
        assert!((a3.qdd[0] - a1.qdd[0]).abs() > 1e-6);
    }
}

#[test]
fn state_terms_reused_for_new_inputs_give_the_full_evaluation_bit_for_bit() {
    // what the integrator's restart after an input jump relies on
    let mut rng = Rng::new(11);
    let m = Model::new(&Params::default());
    for _ in 0..100 {
        let (q, qd) = (rng.config(), rng.vel(2.0));
        for (foot, knee) in [(false, false), (true, false), (false, true), (true, true)] {
            let cons = Constraints { foot, knee };
            let terms = m.state_terms(&q, &qd, cons);
            for _ in 0..3 {
                let (tau, d) = (rng.vel(50.0), rng.vel(5.0));
                let (a, b) = (m.accel_with(&terms, &tau, &d), m.accel(&q, &qd, &tau, &d, cons));
                assert_eq!((a.qdd, a.lambda_foot, a.lambda_knee, a.ok), (b.qdd, b.lambda_foot, b.lambda_knee, b.ok));
            }
        }
    }
}

#[test]
fn energy_conserved_in_each_continuous_mode() {
    // unforced motion, no guards, 1 s
    let p = Params::default();
    let m = Model::new(&p);
    let q0 = [PI, -1.45, 0.1, -3.3, -0.4, 1.7];
    let qd0 = [0.0, -0.8, 0.5, 0.6, -0.3, 0.2];
    let mut zero = |_t: f64, _q: &[f64; 6], _qd: &[f64; 6]| ([0.0; 6], [0.0; 6]);
    for (foot, knee) in [
        (FootContact::Flat, Knee::Free),
        (FootContact::Toe, Knee::Free),
        (FootContact::Toe, Knee::Locked),
        (FootContact::Flat, Knee::Locked),
    ] {
        let mut q = q0;
        let mut qd = qd0;
        if foot == FootContact::Toe {
            q[0] = 3.0;
            qd[0] = -0.3;
        }
        if knee == Knee::Locked {
            q[4] = 0.0;
            qd[4] = 0.0;
        }
        if foot == FootContact::Flat {
            qd[0] = 0.0;
        }
        let e0 = m.energy(&q, &qd);
        let (q1, qd1, steps) = integrate_mode(&p, foot, knee, q, qd, 1.0, 1e-11, &mut zero).unwrap();
        let e1 = m.energy(&q1, &qd1);
        let drift = (e1 - e0).abs() / e0.abs();
        println!("{foot:?}/{knee:?}: E0 {e0:.9} E1 {e1:.9} drift {drift:.2e} steps {steps}");
        assert!(drift <= 1e-8, "{foot:?}/{knee:?} drift {drift}");
        // the motion is not trivial and the constraints hold exactly
        let moved = (0..6).map(|i| (q1[i] - q[i]).abs()).fold(0.0, f64::max);
        assert!(moved > 0.1);
        if foot == FootContact::Flat {
            assert_eq!(q1[0], PI);
            assert_eq!(qd1[0], 0.0);
        }
        if knee == Knee::Locked {
            assert_eq!(q1[4], 0.0);
            assert_eq!(qd1[4], 0.0);
        }
    }
}

#[test]
fn fri_agrees_with_moment_balance() {
    let mut rng = Rng::new(7);
    for p in param_sets() {
        let m = Model::new(&p);
        for _ in 0..200 {
            let mut q = rng.config();
            q[0] = PI;
            let mut qd = rng.vel(1.5);
            qd[0] = 0.0;
            let tau = rng.vel(20.0);
            let locked = rng.next_f64() < 0.5;
            if locked {
                q[4] = 0.0;
                qd[4] = 0.0;
            }
            let d = [0.0; 6];
            let acc = m.accel(&q, &qd, &tau, &d, Constraints { foot: true, knee: locked });
            let gr = ground_reaction(&m, &q, &qd, &tau, &d, true, locked);
            let (fri2, lam2, n2) = fri_moment_balance(&m, &q, &qd, &acc.qdd, 0.0);
            assert!((gr.moment - lam2).abs() < 1e-9 * (1.0 + lam2.abs()), "moment {} vs {lam2}", gr.moment);
            assert!((gr.f_n - n2).abs() < 1e-9 * (1.0 + n2.abs()));
            if n2.abs() > 1.0 {
                assert!((gr.fri - fri2).abs() < 1e-9 * (1.0 + fri2.abs()), "fri {} vs {fri2}", gr.fri);
            }
            // third way: finite-difference accelerations of the independent chain, Newton-Euler
            let h = 1e-4;
            let pos = |s: f64| {
                let qs: [f64; 6] = std::array::from_fn(|i| q[i] + s * qd[i] + 0.5 * s * s * acc.qdd[i]);
                chain(&p, &qs)
            };
            let (t0, c0, _) = pos(0.0);
            let (tp, cp, _) = pos(h);
            let (tm, cm, _) = pos(-h);
            let g = m.grav;
            let (mut lam3, mut f3) = (0.0, [0.0; 2]);
            for k in 0..6 {
                let a = [
                    (cp[k][0] - 2.0 * c0[k][0] + cm[k][0]) / (h * h),
                    (cp[k][1] - 2.0 * c0[k][1] + cm[k][1]) / (h * h),
                ];
                let al = (tp[k] - 2.0 * t0[k] + tm[k]) / (h * h);
                lam3 += p.m[k] * (c0[k][0] * (a[1] - g[1]) - c0[k][1] * (a[0] - g[0])) + p.inertia[k] * al;
                f3[0] += p.m[k] * (a[0] - g[0]);
                f3[1] += p.m[k] * (a[1] - g[1]);
            }
            assert!((gr.moment - lam3).abs() < 1e-4 * (1.0 + lam3.abs()), "moment {} vs fd {lam3}", gr.moment);
            assert!((gr.f_n - f3[1]).abs() < 1e-4 * (1.0 + f3[1].abs()));
            assert!((gr.f_t - f3[0]).abs() < 1e-4 * (1.0 + f3[0].abs()));
            let rf = reaction_force(&m, &acc);
            assert_eq!(rf[1], gr.f_n);
        }
    }
}

#[test]
fn toe_phase_fri_is_that_of_the_holding_moment() {
    let p = Params::default();
    let m = Model::new(&p);
    let q = [3.0, -1.4, 0.1, -3.5, -0.2, 1.6];
    let qd = [-0.2, -0.8, 0.4, 0.3, -0.5, 0.2];
    let tau = [0.0, 0.0, 5.0, -3.0, 0.0, 1.0];
    let d = [0.0; 6];
    let gr = ground_reaction(&m, &q, &qd, &tau, &d, false, false);
    assert_eq!(gr.moment, 0.0);
    let held = ground_reaction(&m, &q, &qd, &tau, &d, true, false);
    assert_eq!(gr.fri, held.fri);
    // in the toe phase the reaction has no moment about the toe: check by moment balance
    let acc = m.accel(&q, &qd, &tau, &d, Constraints::NONE);
    let (_, lam, n) = fri_moment_balance(&m, &q, &qd, &acc.qdd, 0.0);
    assert!(lam.abs() < 1e-9 * n.abs(), "{lam}");
    assert!((n - gr.f_n).abs() < 1e-9 * n.abs());
}
