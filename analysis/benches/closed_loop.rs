//! 10 s of closed-loop walking at a 1 ms communication step through the C
//! ABI: the plant and the controller FMUs (`target/fmu/*.fmu`, from `cargo
//! xtask fmu`, or `$BIPED_FMU_DIR`) driven by `cosim::CoSim` from the
//! default gait state. Skipped if the controller FMU is missing.
//!
//! Run: `cargo xtask fmu && cargo bench -p analysis --bench closed_loop`.
//! Real-time factor = 10 s / the reported time.

use analysis::walking::walking_options;
use cosim::{CoSim, StepStatus};
use criterion::{criterion_group, criterion_main, Criterion};
use plant::WALKING_GAIT_X0;
use std::path::PathBuf;
use std::time::Duration;

fn fmu(id: &str) -> PathBuf {
    let dir = std::env::var_os("BIPED_FMU_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/fmu"));
    dir.join(format!("{id}.fmu"))
}

fn bench(c: &mut Criterion) {
    let (p, k) = (fmu("biped_plant"), fmu("biped_controller"));
    if !p.exists() || !k.exists() {
        eprintln!("skipping closed_loop: {} or {} not built (run `cargo xtask fmu`)", p.display(), k.display());
        return;
    }
    let opts = walking_options();
    let mut sim = CoSim::new(&p, Some(&k), opts).expect("load the FMUs");
    let mut g = c.benchmark_group("closed_loop");
    g.sample_size(20).measurement_time(Duration::from_secs(8));
    g.bench_function("10 s walking, 1 ms step, plant + controller FMUs", |b| {
        b.iter(|| {
            sim.initialize(Some(WALKING_GAIT_X0.as_slice())).unwrap();
            for _ in 0..10_000 {
                assert_eq!(sim.step().unwrap(), StepStatus::Ok, "the robot fell at t = {}", sim.time());
            }
            sim.plant_real("hip_y").unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
