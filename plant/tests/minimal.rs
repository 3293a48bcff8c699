//! The fast multi-contact dynamics in the paper's angles (`multicontact::minimal`) against the reference
//! floating-base KKT (`multicontact::dynamics`): every domain with a stance point, the knee free and
//! locked, random states; and the single-support sets against `Model::accel`.

#![allow(clippy::needless_range_loop)]

use crate::common;

use common::*;

use plant::dynamics::{Constraints, Model};
use plant::kinematics::Trig;
use plant::multicontact::{self, minimal, ContactPoint, ContactSet, Dynamics};
use plant::params::Params;
use std::f64::consts::PI;

/// Largest difference over the largest magnitude of `b` (plus 1).
fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    let scale = 1.0 + b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

/// The reference at the floating-base state of the pin (the stance toe, else the stance heel at rest).
fn reference(
    m: &Model,
    set: ContactSet,
    q: &[f64; 6],
    qd: &[f64; 6],
    tau: &[f64; 6],
    d: &[f64; 6],
    knee: bool,
) -> Dynamics {
    let (mut x, mut xd) = multicontact::floating(q, qd);
    if !set.contains(ContactPoint::StanceToe) {
        let k = multicontact::point_kin(&m.params, &x, &xd, ContactPoint::StanceHeel);
        for i in 0..2 {
            x[i] -= k.pos[i];
            xd[i] -= k.vel[i];
        }
    }
    multicontact::dynamics(m, set, &x, &xd, tau, d, knee).expect("reference")
}

/// A random state of `set`: `q1 = pi`, `qd1 = 0` for a flat stance foot, `qd5 = 0` for a locked knee.
fn state(rng: &mut Rng, set: ContactSet, knee: bool) -> ([f64; 6], [f64; 6]) {
    let mut q = if rng.next_f64() < 0.5 { rng.config() } else { rng.any_config() };
    let mut qd = rng.vel(2.0);
    if set.stance_code() == 3 {
        q[0] = PI;
        qd[0] = 0.0;
    }
    if knee {
        qd[4] = 0.0;
    }
    (q, qd)
}

#[derive(Default)]
struct Worst {
    qdd: f64,
    xdd: f64,
    force: f64,
    cop: f64,
    knee: f64,
}

#[test]
fn minimal_matches_the_reference_in_every_domain() {
    let p = Params::default();
    let m = Model::new(&p);
    let mut rng = Rng::new(17);
    let mg = m.mtot * p.g0;
    let mut w = Worst::default();
    let (mut n, mut fallbacks) = (0, 0);
    for set in ContactSet::domains().into_iter().filter(|s| s.stance_code() != 0) {
        for knee in [false, true] {
            for _ in 0..400 {
                let (q, qd) = state(&mut rng, set, knee);
                let tau = rng.vel(40.0);
                let d = rng.vel(5.0);
                let r = reference(&m, set, &q, &qd, &tau, &d, knee);
                let f = minimal::dynamics(&m, set, &q, &qd, &tau, &d, knee).expect("fast");
                n += 1;
                if r.rank_deficient || f.rank_deficient {
                    // the fast path hands singular poses to the reference
                    assert_eq!(r.rank_deficient, f.rank_deficient);
                    fallbacks += 1;
                }
                let ctx = format!("set {}/{} knee {knee} q {q:?} qd {qd:?}", set.stance_code(), set.other_code());
                let e = rel_err(&f.qdd, &r.qdd);
                assert!(e < 1e-10, "qdd {e:e}: {ctx}");
                w.qdd = w.qdd.max(e);
                let e = rel_err(&f.xdd, &r.xdd);
                assert!(e < 1e-10, "xdd {e:e}: {ctx}");
                w.xdd = w.xdd.max(e);
                if set.contains(ContactPoint::StanceToe) {
                    assert!(f.xdd[..2] == [0.0, 0.0]);
                }
                // every point's force and the feet's totals, relative to m g (and the forces' own size)
                let fp: Vec<f64> = f.forces.point.iter().chain(&f.forces.foot).flatten().copied().collect();
                let rp: Vec<f64> = r.forces.point.iter().chain(&r.forces.foot).flatten().copied().collect();
                let scale = 1.0 + mg + rp.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                let e = fp.iter().zip(&rp).fold(0.0f64, |a, (x, y)| a.max((x - y).abs())) / scale;
                assert!(e < 1e-10, "forces {e:e}: {:?} vs {:?}: {ctx}", f.forces, r.forces);
                w.force = w.force.max(e);
                for k in 0..4 {
                    assert_eq!(f.forces.point[k] == [0.0; 2], r.forces.point[k] == [0.0; 2], "point {k}: {ctx}");
                }
                let e = (f.forces.knee - r.forces.knee).abs() / (1.0 + r.forces.knee.abs());
                assert!(e < 1e-10, "knee {e:e}: {ctx}");
                w.knee = w.knee.max(e);
                // the centres of pressure, where the foot's normal force is not vanishing
                for k in 0..2 {
                    let (a, b) = (f.forces.cop[k], r.forces.cop[k]);
                    if r.forces.foot[k][1].abs() > 1e-3 * mg {
                        let e = (a - b).abs() / (1.0 + b.abs());
                        assert!(e < 1e-10, "cop {k} {a} vs {b}: {ctx}");
                        w.cop = w.cop.max(e);
                    }
                }
            }
        }
    }
    eprintln!(
        "{n} states, {fallbacks} singular (reference); worst relative: qdd {:.1e}, xdd {:.1e}, forces {:.1e}, cop {:.1e}, knee {:.1e}",
        w.qdd, w.xdd, w.force, w.cop, w.knee
    );
    assert!(fallbacks * 20 < n, "{fallbacks} of {n} fell back");
}

#[test]
fn minimal_single_support_is_model_accel() {
    let p = Params::default();
    let m = Model::new(&p);
    let mut rng = Rng::new(5);
    let mut worst: f64 = 0.0;
    for set in [ContactSet::STANCE_FLAT, ContactSet::STANCE_TOE] {
        for knee in [false, true] {
            for _ in 0..300 {
                let (q, qd) = state(&mut rng, set, knee);
                let tau = rng.vel(40.0);
                let d = rng.vel(5.0);
                let cons = Constraints { foot: set.stance_code() == 3, knee };
                let a = m.accel(&q, &qd, &tau, &d, cons);
                let f = minimal::dynamics(&m, set, &q, &qd, &tau, &d, knee).unwrap();
                // no other foot: the same tree solve, bit for bit
                assert_eq!(f.qdd, a.qdd);
                assert_eq!(f.forces.knee, a.lambda_knee);
                let g = plant::contact::reaction_force(&m, &a);
                let tot = f.forces.foot[0];
                worst = worst.max((tot[0] - g[0]).abs().max((tot[1] - g[1]).abs()));
                if cons.foot {
                    let n_heel = f.forces.point[ContactPoint::StanceHeel as usize][1];
                    worst = worst.max((n_heel * p.l[0] + a.lambda_foot).abs());
                }
            }
        }
    }
    assert!(worst < 1e-10, "{worst:e}");
}

#[test]
fn heel_pinned_model_is_the_chain_from_the_heel() {
    // the kinetic energy of the heel-pinned constants equals the floating-base one with the heel at rest
    let p = Params::default();
    let m = Model::new(&p);
    let h = m.pinned_at_heel();
    let mut rng = Rng::new(9);
    for _ in 0..100 {
        let q = rng.any_config();
        let qd = rng.vel(2.0);
        let t = Trig::from_q(&q);
        let (mut x, mut xd) = multicontact::floating(&q, &qd);
        x[0] = -p.l[0] * t.c[0];
        x[1] = -p.l[0] * t.s[0];
        xd[0] = p.l[0] * t.s[0] * qd[0];
        xd[1] = -p.l[0] * t.c[0] * qd[0];
        let k = multicontact::point_kin(&p, &x, &xd, ContactPoint::StanceHeel);
        assert!(k.pos.iter().chain(&k.vel).all(|v| v.abs() < 1e-14));
        let e_float = multicontact::floating_energy(&m, &x, &xd) - m.potential_energy(&q);
        let e_float_kin = e_float + m.mtot * (m.grav[0] * x[0] + m.grav[1] * x[1]);
        let e_heel = h.kinetic_energy(&q, &qd);
        assert!(rel(e_heel, e_float_kin) < 1e-13, "{e_heel} vs {e_float_kin}");
    }
}

#[test]
fn singular_pose_falls_back_to_the_reference() {
    // both feet flat at the same place (the other leg folded back down the stance leg, knee locked):
    // the other foot's rows are dependent, and the reference's pseudo-inverse is returned
    let m = Model::new(&Params::default());
    let q = [PI, -1.3, -0.6, -PI, 0.0, 2.0 * PI - 1.3];
    let tau = [0.0, -18.3, 5.0, 0.0, 0.0, -8.9];
    let set = ContactSet::BOTH_FLAT;
    let r = multicontact::dynamics_q(&m, set, &q, &[0.0; 6], &tau, &[0.0; 6], true).unwrap();
    let f = minimal::dynamics(&m, set, &q, &[0.0; 6], &tau, &[0.0; 6], true).unwrap();
    assert!(r.rank_deficient && f.rank_deficient);
    assert_eq!(f.qdd, r.qdd);
    assert_eq!(f.forces, r.forces);
}
