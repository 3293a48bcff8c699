//! The in-process limit-cycle search at 3 degrees (damped Newton on the reduced section, from the
//! notes' fixed point, including the eigenvalues and their h/2 accuracy check). Target <= 0.5 s.

use analysis::gait::{find_gait_3deg, MAP_TOL};
use analysis::inprocess::InProcessMap;
use analysis::poincare::ReturnMap;
use controller::ControllerParams;
use criterion::{criterion_group, criterion_main, Criterion};
use plant::{Params, WALKING_GAIT_X0};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("limit_cycle");
    g.sample_size(10);
    g.bench_function("find_gait_3deg", |b| b.iter(|| black_box(find_gait_3deg().unwrap().max_abs_eigenvalue)));
    let mut map = InProcessMap::new(Params::walking_preset(), ControllerParams::default(), MAP_TOL);
    g.bench_function("one_return_map", |b| b.iter(|| black_box(map.map(&WALKING_GAIT_X0).unwrap().period)));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
