//! Benchmarks: one right-hand side in each contact domain (issue 13 "Measure"): the paper's
//! single-support dynamics (`Model::accel`, flat and toe), the multi-contact dynamics
//! (`multicontact::dynamics`) in single support (flat, toe, heel alone) and double support (both
//! flat, the other foot on its toe or its heel), and the automaton's own right-hand side
//! (`Biped::accelerations`, which picks one of the two) in the same domains; and the fast path
//! the automaton now takes in the other sets (`multicontact::minimal::dynamics`, the paper's angles
//! with the stance toe or heel pinned), in those domains and in double support on the stance toe
//! and on the stance heel.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use plant::dynamics::{Constraints, Model};
use plant::hybrid::Biped;
use plant::multicontact::{self, point_kin, ContactPoint, ContactSet};
use plant::params::Params;
use std::f64::consts::PI;

/// A walking-like single-support state (the other foot in the air, the knee bent), flat or not.
fn single(flat: bool) -> ([f64; 6], [f64; 6]) {
    let q = [if flat { PI } else { 3.0 }, -1.4, 0.1, -3.5, -0.3, 1.7];
    let qd = [if flat { 0.0 } else { -0.2 }, -0.9, 0.8, 0.3, -1.0, 0.4];
    (q, qd)
}

/// The section 4.2 pose (both feet flat, the other knee straight) at rest.
const POSE: [f64; 6] = [PI, -1.3, -0.6, -2.0 * (PI - 1.3), 0.0, PI - 1.3];

/// A benchmarked set: name, set, state `(q, qd)`, knee locked, through the automaton too (the
/// state is one of the set's).
type Case = (&'static str, ContactSet, [f64; 6], [f64; 6], bool, bool);

fn cases() -> Vec<Case> {
    let (qf, qdf) = single(true);
    let (qt, qdt) = single(false);
    vec![
        ("single_flat", ContactSet::STANCE_FLAT, qf, qdf, false, true),
        ("single_toe", ContactSet::STANCE_TOE, qt, qdt, false, true),
        ("single_heel", ContactSet::of(&[ContactPoint::StanceHeel]), qf, qdf, false, true),
        ("double_both_flat", ContactSet::BOTH_FLAT, POSE, [0.0; 6], true, true),
        ("double_other_toe", ContactSet::from_codes(3, 2), POSE, [0.0; 6], true, true),
        ("double_other_heel", ContactSet::from_codes(3, 1), POSE, [0.0; 6], true, true),
        // the other foot flat, the stance foot on its toe or its heel (the pose's angles; the
        // dynamics' cost does not depend on the geometry)
        ("double_stance_toe", ContactSet::from_codes(2, 3), POSE, [0.0; 6], true, false),
        ("double_stance_heel", ContactSet::from_codes(1, 3), POSE, [0.0; 6], true, false),
    ]
}

fn benches(c: &mut Criterion) {
    let p = Params::default();
    let m = Model::new(&p);
    let tau = [0.0, -18.3, 5.0, 0.0, 0.0, -8.9];
    let d = [0.0; 6];
    let mut g = c.benchmark_group("rhs");
    // today's single support
    let (qf, qdf) = single(true);
    let (qt, qdt) = single(false);
    g.bench_function("model_accel/single_flat", |b| {
        b.iter(|| m.accel(black_box(&qf), black_box(&qdf), &tau, &d, Constraints { foot: true, knee: false }).qdd)
    });
    g.bench_function("model_accel/single_toe", |b| {
        b.iter(|| m.accel(black_box(&qt), black_box(&qdt), &tau, &d, Constraints::NONE).qdd)
    });
    for (name, set, q, qd, knee, automaton) in cases() {
        // the floating-base state with the pin at rest: the stance toe, or the heel alone
        let (mut x, mut xd) = multicontact::floating(&q, &qd);
        if !set.contains(ContactPoint::StanceToe) {
            let k = point_kin(&p, &x, &xd, ContactPoint::StanceHeel);
            for i in 0..2 {
                x[i] -= k.pos[i];
                xd[i] -= k.vel[i];
            }
        }
        g.bench_function(format!("multicontact_dynamics/{name}"), |b| {
            b.iter(|| multicontact::dynamics(&m, set, black_box(&x), black_box(&xd), &tau, &d, knee).unwrap().xdd)
        });
        g.bench_function(format!("minimal_dynamics/{name}"), |b| {
            b.iter(|| {
                multicontact::minimal::dynamics(&m, set, black_box(&q), black_box(&qd), &tau, &d, knee).unwrap().xdd
            })
        });
        if !automaton {
            continue;
        }
        let bp = Biped::with_contact(p.clone(), q, qd, 1e-9, Some(set)).unwrap();
        assert_eq!(bp.contact_set(), set);
        g.bench_function(format!("biped_accelerations/{name}"), |b| {
            b.iter(|| black_box(&bp).accelerations(black_box(&tau), &d))
        });
    }
    g.finish();
    // the parts of one multi-contact evaluation (what binds): the floating-base terms (8x8 mass
    // matrix, bias forces) and the constraint rows; the rest is the KKT solve
    let mut g = c.benchmark_group("parts");
    let (x, xd) = multicontact::floating(&POSE, &[0.1, -0.2, 0.3, 0.1, 0.0, -0.1]);
    g.bench_function("floating_terms", |b| {
        b.iter(|| multicontact::domain::floating_terms(&m, black_box(&x), black_box(&xd)))
    });
    let t = plant::kinematics::Trig::from_q(&POSE);
    for (name, set) in [("single_toe", ContactSet::STANCE_TOE), ("double_both_flat", ContactSet::BOTH_FLAT)] {
        g.bench_function(format!("constraint_rows/{name}"), |b| {
            b.iter(|| multicontact::domain::constraint_rows(&m, &t, black_box(&x), black_box(&xd), set, true).jac)
        });
    }
    g.finish();
    // what it costs the simulation: 1 s standing at the section 4.2 pose (both feet flat, a stiff
    // PD and the standing ankle torques), 1000 `advance` calls of 1 ms at tol 1e-9
    let mut g = c.benchmark_group("simulate");
    g.sample_size(10);
    let hold = |_t: f64, q: &[f64; 6], qd: &[f64; 6]| -> ([f64; 6], [f64; 6]) {
        let mut tau: [f64; 6] = std::array::from_fn(|i| 1000.0 * (POSE[i] - q[i]) - 50.0 * qd[i]);
        tau[0] = 0.0;
        tau[1] -= 18.3;
        tau[5] -= 8.9;
        (tau, [0.0; 6])
    };
    g.bench_function("standing_1s_1ms_comm_steps", |b| {
        b.iter(|| {
            let mut s = Biped::new(p.clone(), POSE, [0.0; 6], 1e-9).unwrap();
            for k in 1..=1000 {
                s.advance(k as f64 * 1e-3, &mut |t, q, qd| hold(t, q, qd)).unwrap();
            }
            assert_eq!(s.contact_set(), ContactSet::BOTH_FLAT);
            black_box(s.state.q)
        })
    });
    g.finish();
}

criterion_group!(domains, benches);
criterion_main!(domains);
