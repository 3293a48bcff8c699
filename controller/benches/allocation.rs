//! Benchmarks of the torque allocation (`controller::allocation`): the law's torques accepted as
//! they are (one evaluation of the contact dynamics), and a QP solved (the slipping case); the
//! figures are in docs/benchmarks.md.

use controller::allocation::{allocate, friction_ratio, AllocationParams, AllocationStatus};
use controller::ControllerParams;
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use plant::dynamics::Model;
use plant::multicontact::dynamics_q;
use plant::Params;

fn benches(c: &mut Criterion) {
    let p = ControllerParams::default();
    let model = Model::new(&Params { phi: p.phi, ..p.model.clone() });
    let a = AllocationParams::default();
    // a mid-step state of the walking gait, the stance foot on its toe (plant phase 2)
    let q = [2.890716, -1.418225, 0.314584, -2.782134, -1.138461, 2.444704];
    let qd = [-0.001076, -0.236375, 0.249444, 1.955151, -0.977029, -0.729604];
    let ok = [0.0, 1.0, -2.0, 3.0, 0.5, 0.1];
    assert_eq!(allocate(&model, &a, 2, &q, &qd, &ok).status, AllocationStatus::Unchanged);
    // a torque on one joint whose reaction leaves the friction cone
    let set = controller::allocation::contact_set(2, &q).0;
    let ratio =
        |t: &[f64; 6]| friction_ratio(set, &dynamics_q(&model, set, &q, &qd, t, &[0.0; 6], false).unwrap().forces);
    let slip = (1..6)
        .flat_map(|j| (1..=15).map(move |k| (j, 10.0 * k as f64)))
        .map(|(j, v)| {
            let mut t = [0.0; 6];
            t[j] = -v;
            t
        })
        .find(|t| ratio(t) > a.mu_c + 0.05)
        .expect("a slipping torque");
    assert_eq!(allocate(&model, &a, 2, &q, &qd, &slip).status, AllocationStatus::Solved);
    c.bench_function("allocate_unchanged", |b| {
        b.iter(|| allocate(&model, &a, black_box(2), black_box(&q), black_box(&qd), black_box(&ok)))
    });
    c.bench_function("allocate_qp", |b| {
        b.iter(|| allocate(&model, &a, black_box(2), black_box(&q), black_box(&qd), black_box(&slip)))
    });
}

criterion_group!(allocation, benches);
criterion_main!(allocation);
