//! Benchmarks: M/C/g evaluation, one right-hand side, simulated motion.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use plant::dynamics::{Constraints, Model};
use plant::hybrid::{AdvanceToEvent, Biped, EventKind};
use plant::params::Params;
use std::f64::consts::PI;

mod reference_gait;
use reference_gait::{gait, pd};

fn benches(c: &mut Criterion) {
    let p = Params::default();
    let m = Model::new(&p);
    let q = [3.0, -1.4, 0.1, -3.5, -0.3, 1.7];
    let qd = [-0.2, -0.9, 0.8, 0.3, -1.0, 0.4];
    let tau = [0.0, 0.0, 5.0, 0.0, 0.0, 1.0];
    let d = [0.0; 6];
    c.bench_function("mass_matrix", |b| b.iter(|| m.mass_matrix(black_box(&q))));
    c.bench_function("coriolis_matrix", |b| b.iter(|| m.coriolis_matrix(black_box(&q), black_box(&qd))));
    c.bench_function("gravity_vector", |b| b.iter(|| m.gravity_vector(black_box(&q))));
    c.bench_function("rhs_toe_free", |b| {
        b.iter(|| m.accel(black_box(&q), black_box(&qd), &tau, &d, Constraints::NONE).qdd)
    });
    c.bench_function("rhs_flat_locked", |b| {
        b.iter(|| m.accel(black_box(&q), black_box(&qd), &tau, &d, Constraints { foot: true, knee: true }).qdd)
    });
    let mut g = c.benchmark_group("simulate");
    g.sample_size(20);
    g.bench_function("gait_1s_tol1e-9_one_call", |b| {
        b.iter(|| {
            let mut s = gait();
            s.advance(1.0, &mut pd).unwrap();
            black_box(s.state.q)
        })
    });
    g.bench_function("gait_1s_tol1e-9_1ms_comm_steps", |b| {
        b.iter(|| {
            let mut s = gait();
            for k in 1..=1000 {
                s.advance(k as f64 * 1e-3, &mut pd).unwrap();
            }
            black_box(s.state.q)
        })
    });
    g.bench_function("gait_one_step_with_events", |b| {
        b.iter(|| {
            let mut s = gait();
            loop {
                match s.advance_to_event(3.0, &mut pd) {
                    Ok(
                        AdvanceToEvent::Event(EventKind::GroundCollision)
                        | AdvanceToEvent::Reached
                        | AdvanceToEvent::Stuck { .. },
                    )
                    | Err(_) => break,
                    _ => {}
                }
            }
            black_box(s.state.t)
        })
    });
    g.bench_function("scenario_unforced_to_failure", |b| {
        b.iter(|| {
            let mut s = Biped::new(Params::default(), [PI, -1.3, -0.6, -3.68, -0.3, 2.14], [0.0; 6], 1e-9).unwrap();
            let _ = s.advance(1.0, &mut |_, _, _| ([0.0; 6], [0.0; 6]));
            black_box(s.state.t)
        })
    });
    g.finish();
}

criterion_group!(dynamics, benches);
criterion_main!(dynamics);
