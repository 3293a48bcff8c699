//! One 1 ms `fmi2DoStep` through the C ABI, as a master sees it: the `.fmu`
//! made by `cargo xtask fmu` is unpacked, its library `dlopen`ed and driven
//! through `fmi::import`. Benchmarks the plant (`target/fmu/biped_plant.fmu`)
//! and the oscillator test FMU (`target/fmu/fmi_testmodel.fmu`, from
//! `cargo xtask fmu --all`), whichever exist; the oscillator's figure is
//! essentially the layer's own overhead.
//!
//! Run: `cargo xtask fmu --all && cargo bench -p fmi --bench do_step`.

use criterion::{criterion_group, criterion_main, Criterion};
use fmi::import::{ExtractedFmu, FmuState, Instance, Status};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

const H: f64 = 1e-3;
/// Steps between restores of the initial state (the plant may fall later).
const CHUNK: u64 = 200;

fn fmu_path(id: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/fmu").join(format!("{id}.fmu"))
}

struct Run {
    _fmu: ExtractedFmu,
    inst: Instance,
    start: FmuState,
    inputs: Vec<u32>,
    outputs: Vec<u32>,
}

fn open(id: &str) -> Option<Run> {
    let path = fmu_path(id);
    if !path.exists() {
        eprintln!("skipping {id}: {} not built (run `cargo xtask fmu --all`)", path.display());
        return None;
    }
    let fmu = ExtractedFmu::open_temp(&path).expect("unpack");
    let md = fmu.model_description.clone();
    let lib = fmu.load().expect("load");
    let mut inst = Instance::new(lib, "bench", &md.guid, Some(&fmu.resource_uri()), false).expect("instantiate");
    assert_eq!(inst.setup_experiment(None, 0.0, None), Status::OK);
    assert_eq!(inst.enter_initialization_mode(), Status::OK);
    assert_eq!(inst.exit_initialization_mode(), Status::OK);
    let mut start = FmuState::default();
    assert_eq!(inst.get_state(&mut start), Status::OK);
    use fmi::vars::{Causality, VarType};
    let inputs = md
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Input && v.ty == VarType::Real)
        .map(|v| v.vr)
        .collect();
    let outputs = md
        .variables
        .iter()
        .filter(|v| v.causality == Causality::Output && v.ty == VarType::Real)
        .map(|v| v.vr)
        .collect();
    Some(Run { _fmu: fmu, inst, start, inputs, outputs })
}

/// Times `iters` steps, restoring the initial state (untimed) every CHUNK steps.
fn timed(run: &mut Run, iters: u64, io: bool) -> Duration {
    let mut total = Duration::ZERO;
    let mut done = 0;
    let zeros = vec![0.0; run.inputs.len()];
    let mut out = vec![0.0; run.outputs.len()];
    while done < iters {
        assert_eq!(run.inst.set_state(&run.start), Status::OK);
        let n = CHUNK.min(iters - done);
        let mut t = 0.0;
        let t0 = Instant::now();
        for _ in 0..n {
            if io {
                run.inst.set_real(&run.inputs, &zeros);
            }
            let s = run.inst.do_step(t, H, true);
            if io {
                run.inst.get_real_into(&run.outputs, &mut out);
            }
            if s != Status::OK {
                break;
            }
            t += H;
        }
        total += t0.elapsed();
        done += n;
    }
    total
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("fmi2DoStep_1ms");
    g.sample_size(20).measurement_time(Duration::from_secs(4)).warm_up_time(Duration::from_secs(1));
    for id in ["biped_plant", "fmi_testmodel"] {
        let Some(mut run) = open(id) else { continue };
        g.bench_function(id, |b| b.iter_custom(|iters| timed(&mut run, iters, false)));
        g.bench_function(format!("{id}_with_set_get_io"), |b| b.iter_custom(|iters| timed(&mut run, iters, true)));
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
