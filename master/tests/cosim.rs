//! Integration tests of the co-simulation master through the FMUs.
//!
//! The FMUs are built once per test run with `cargo xtask fmu` from the
//! workspace root (into `target/fmu`); set
//! `BIPED_FMU_DIR` to use FMUs built elsewhere instead. Without cargo the
//! tests are skipped with a message.

use master::{CoSim, CoSimOptions, StepStatus};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Counts the allocations of the current thread while `COUNTING` is set.
struct CountingAlloc;
thread_local! {
    static COUNTING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    static ALLOCS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}
// SAFETY: forwards to the system allocator.
unsafe impl std::alloc::GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, l: std::alloc::Layout) -> *mut u8 {
        if COUNTING.with(|c| c.get()) {
            ALLOCS.with(|a| a.set(a.get() + 1));
        }
        unsafe { std::alloc::System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: std::alloc::Layout) {
        unsafe { std::alloc::System.dealloc(p, l) }
    }
}
#[global_allocator]
static GLOBAL: CountingAlloc = CountingAlloc;

use master::built_fmus::fmu_dir;

fn plant() -> Option<PathBuf> {
    let p = fmu_dir()?.join("biped_plant.fmu");
    assert!(p.exists(), "{} missing after the FMU build", p.display());
    Some(p)
}

fn controller() -> Option<PathBuf> {
    let p = fmu_dir()?.join("biped_controller.fmu");
    if !p.exists() {
        eprintln!("SKIPPED: {} does not exist (the controller FMU is not built by `cargo xtask fmu` yet)", p.display());
        return None;
    }
    Some(p)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("biped-cosim-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `biped` with `args`; returns (exit status success, stdout, stderr).
fn biped(args: &[&str], cwd: Option<&Path>) -> (bool, String, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_biped"));
    c.args(args);
    if let Some(d) = cwd {
        c.current_dir(d);
    }
    let o = c.output().expect("run biped");
    (o.status.success(), String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

fn simulate_json(extra: &[&str]) -> Value {
    let mut args = vec!["simulate", "--json"];
    args.extend_from_slice(extra);
    let (ok, out, err) = biped(&args, None);
    assert!(ok, "biped {args:?} failed: {err}");
    let lines: Vec<&str> = out.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "--json must print one line, got {out:?}");
    serde_json::from_str(lines[0]).unwrap_or_else(|e| panic!("not JSON ({e}): {out}"))
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect()
}

#[test]
fn closed_loop_walks_ten_seconds() {
    let (Some(p), Some(c)) = (plant(), controller()) else { return };
    let v = simulate_json(&["--stop", "10", "--plant", p.to_str().unwrap(), "--controller", c.to_str().unwrap()]);
    assert_eq!(v["fallen"], Value::Bool(false), "{v}");
    assert_eq!(v["failure"].as_i64(), Some(0), "{v}");
    let steps = v["steps"].as_i64().expect("steps is an integer");
    assert!(steps >= 7, "only {steps} steps: {v}");
    let times = numbers(&v["step_times"]);
    let lengths = numbers(&v["step_lengths"]);
    assert_eq!(times.len() as i64, steps);
    assert_eq!(lengths.len() as i64, steps);
    let diffs: Vec<f64> = times.windows(2).map(|w| w[1] - w[0]).collect();
    let period = diffs.iter().sum::<f64>() / diffs.len() as f64;
    assert!((1.0..=1.25).contains(&period), "mean step period {period} s: {v}");
    assert!((v["period_mean"].as_f64().unwrap() - period).abs() < 1e-12);
    for l in &lengths {
        assert!((0.38..=0.48).contains(l), "step length {l} m: {v}");
    }
    assert!((v["t_end"].as_f64().unwrap() - 10.0).abs() < 1e-9);
    assert!(v["mean_speed"].as_f64().unwrap() > 0.2, "{v}");
    // Connected by name: the torques one way, the joint states the other.
    let conns = v["connections"].as_array().unwrap();
    let has = |from: &str, name: &str| conns.iter().any(|c| c["from"] == from && c["name"] == name);
    for i in 1..=6 {
        assert!(has("plant", &format!("q[{i}]")) && has("plant", &format!("qd[{i}]")), "{conns:?}");
    }
    assert!(has("controller", "tau[2]"), "{conns:?}");
}

#[test]
fn plant_alone_falls_and_that_is_a_result() {
    let Some(p) = plant() else { return };
    let v = simulate_json(&["--stop", "10", "--plant", p.to_str().unwrap(), "--controller", "none"]);
    assert_eq!(v["fallen"], Value::Bool(true), "{v}");
    assert_ne!(v["failure"].as_i64(), Some(0), "{v}");
    let t_end = v["t_end"].as_f64().unwrap();
    assert!(t_end > 0.0 && t_end < 10.0, "{v}");
    assert!(v["failure_reason"].as_str().is_some_and(|s| !s.is_empty()), "{v}");
    assert_eq!(v["connections"].as_array().unwrap().len(), 0);
}

#[test]
fn csv_has_a_header_and_one_row_per_communication_point() {
    let Some(p) = plant() else { return };
    let c = controller();
    let d = tmp("csv");
    let csv = d.join("run.csv");
    let cpath = c.as_ref().map_or("none".to_string(), |c| c.to_str().unwrap().to_string());
    let v = simulate_json(&["--stop", "0.5", "--plant", p.to_str().unwrap(), "--controller", &cpath, "--out", csv.to_str().unwrap()]);
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(header[0], "time");
    for n in ["q[1]", "qd[6]", "phase", "step", "fallen", "failure", "hip_y", "t_collision", "step_length", "qc[3]", "qdc[6]"] {
        assert!(header.contains(&n), "{n} not in {header:?}");
    }
    if c.is_some() {
        assert!(header.contains(&"tau[2]"), "controller outputs missing: {header:?}");
    }
    let rows: Vec<&str> = lines.collect();
    let n = v["communication_steps"].as_u64().unwrap() as usize;
    assert_eq!(rows.len(), n + 1, "one row per communication point, including t = 0 and the end");
    if c.is_some() {
        assert_eq!(n, 500);
    }
    for r in &rows {
        assert_eq!(r.split(',').count(), header.len());
    }
    let first: Vec<f64> = rows[0].split(',').map(|x| x.parse().unwrap()).collect();
    assert_eq!(first[0], 0.0);
    let last: f64 = rows[rows.len() - 1].split(',').next().unwrap().parse().unwrap();
    assert!((last - v["t_end"].as_f64().unwrap()).abs() < 1e-12);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn plots_are_written() {
    let Some(p) = plant() else { return };
    let c = controller();
    let d = tmp("plot");
    let cpath = c.as_ref().map_or("none".to_string(), |c| c.to_str().unwrap().to_string());
    let stop = if c.is_some() { "2.5" } else { "1" };
    let (ok, _, err) = biped(&["simulate", "--stop", stop, "--plant", p.to_str().unwrap(), "--controller", &cpath, "--plot", d.to_str().unwrap()], None);
    assert!(ok, "{err}");
    for f in ["joints.svg", "phase_planes.svg", "stick.svg"] {
        let s = std::fs::read_to_string(d.join(f)).unwrap();
        assert!(s.starts_with("<svg") && s.contains("<polyline"), "{f}: not an SVG with lines");
    }
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn missing_default_controller_is_a_clear_error() {
    let d = tmp("nocontroller");
    let (ok, _, err) = biped(&["simulate", "--plant", "nonexistent.fmu"], Some(&d));
    assert!(!ok);
    assert!(err.contains("nonexistent.fmu"), "{err}");
    if let Some(p) = plant() {
        let (ok, _, err) = biped(&["simulate", "--plant", p.to_str().unwrap()], Some(&d));
        assert!(!ok);
        assert!(err.contains("--controller none"), "{err}");
    }
    let (ok, _, err) = biped(&["simulate", "--set", "q0[1]"], Some(&d));
    assert!(!ok && err.contains("NAME=VALUE"), "{err}");
    std::fs::remove_dir_all(&d).ok();
}

fn states(c: &CoSim) -> Vec<f64> {
    (1..=6).flat_map(|i| [c.plant_real(&format!("q[{i}]")).unwrap(), c.plant_real(&format!("qd[{i}]")).unwrap()]).collect()
}

#[test]
fn save_restore_and_reinitialise_are_reproducible() {
    let Some(p) = plant() else { return };
    let c = controller();
    let opts = CoSimOptions { plant_start: master::defaults::walking_plant_start(), ..CoSimOptions::default() };
    let mut s = CoSim::new(&p, c.as_deref(), opts).unwrap();
    s.initialize(Some(&plant::WALKING_GAIT_X0)).unwrap();
    assert_eq!(s.plant_real("q[2]").unwrap(), plant::WALKING_GAIT_X0[1]);
    assert_eq!(s.plant_real("K0").unwrap(), -35.0);
    for _ in 0..100 {
        assert_eq!(s.step().unwrap(), StepStatus::Ok);
    }
    let snap = s.save().unwrap();
    let run = |s: &mut CoSim| {
        let mut v = Vec::new();
        for _ in 0..150 {
            if let StepStatus::Terminated { time, .. } = s.step().unwrap() {
                v.push(time);
                break;
            }
            v.extend(states(s));
        }
        (v, s.time())
    };
    let a = run(&mut s);
    s.restore(&snap).unwrap();
    assert!((s.time() - 0.1).abs() < 1e-12);
    let b = run(&mut s);
    assert_eq!(a, b, "restore does not continue identically");
    s.free_snapshot(snap).unwrap();
    // Re-initialisation (fmi2Reset) gives the same run again.
    s.initialize(Some(&plant::WALKING_GAIT_X0)).unwrap();
    assert_eq!(s.time(), 0.0);
    for _ in 0..100 {
        s.step().unwrap();
    }
    assert_eq!(run(&mut s), a);
}

#[test]
fn plant_alone_terminates_with_the_located_time() {
    let Some(p) = plant() else { return };
    let mut s = CoSim::new(&p, None, CoSimOptions { step: 1e-2, ..CoSimOptions::default() }).unwrap();
    assert!(s.connections().is_empty());
    s.initialize(None).unwrap();
    let mut last_ok = 0.0;
    let (time, reason) = loop {
        match s.step().unwrap() {
            StepStatus::Ok => last_ok = s.time(),
            StepStatus::Terminated { time, reason } => break (time, reason),
        }
        assert!(s.time() < 10.0, "the unactuated robot did not fall");
    };
    assert!(time >= last_ok && time < last_ok + 1e-2, "{time} outside the step from {last_ok}");
    assert!(!reason.is_empty());
    assert_eq!(s.time(), time);
    assert!(s.plant_boolean("fallen").unwrap());
    assert_ne!(s.plant_integer("failure").unwrap(), 0);
    // Stepping on after the end repeats the termination instead of failing.
    assert!(matches!(s.step().unwrap(), StepStatus::Terminated { .. }));
    assert!(s.plant_real("nonexistent").unwrap_err().contains("nonexistent"));
    assert!(CoSim::new(&p, None, CoSimOptions { plant_start: vec![("nope".into(), 1.0)], ..CoSimOptions::default() }).err().unwrap().contains("nope"));
}

#[test]
fn limit_cycle_through_the_fmus_is_stable() {
    let (Some(p), Some(c)) = (plant(), controller()) else { return };
    let (ok, out, err) = biped(&["limit-cycle", "--slope", "3", "--json", "--plant", p.to_str().unwrap(), "--controller", c.to_str().unwrap()], None);
    assert!(ok, "{err}");
    let v: Value = serde_json::from_str(out.trim()).unwrap_or_else(|e| panic!("not JSON ({e}): {out}"));
    let x = numbers(&v["fixed_point"]);
    assert_eq!(x.len(), 12);
    // Near the notes' fixed point.
    for (a, b) in x.iter().zip(plant::WALKING_GAIT_X0) {
        assert!((a - b).abs() < 0.02, "{x:?}");
    }
    let period = v["period"].as_f64().unwrap();
    assert!((1.0..=1.25).contains(&period), "{v}");
    assert!((0.38..=0.48).contains(&v["step_length"].as_f64().unwrap()), "{v}");
    let eig = v["eigenvalues"].as_array().unwrap();
    assert!(!eig.is_empty() && eig.iter().all(|e| e.as_array().is_some_and(|p| p.len() == 2)), "{v}");
    let m = v["max_abs_eigenvalue"].as_f64().unwrap();
    assert!(m > 0.0 && m < 1.0, "not stable: {v}");
    assert_eq!(v["slope_deg"].as_f64(), Some(3.0));
}

#[test]
fn the_stepping_loop_does_not_allocate() {
    let Some(p) = plant() else { return };
    let c = controller();
    let opts = CoSimOptions { plant_start: master::defaults::walking_plant_start(), ..CoSimOptions::default() };
    let mut s = CoSim::new(&p, c.as_deref(), opts).unwrap();
    s.initialize(Some(&plant::WALKING_GAIT_X0)).unwrap();
    for _ in 0..10 {
        s.step().unwrap();
    }
    COUNTING.with(|c| c.set(true));
    // 3000 steps: through foot rotation, knee strike and two collisions.
    let mut ok = true;
    for _ in 0..3000 {
        ok &= s.step().unwrap() == StepStatus::Ok;
        ok &= s.plant_real("t_collision").unwrap().is_finite();
    }
    COUNTING.with(|c| c.set(false));
    let n = ALLOCS.with(|a| a.get());
    assert!(ok);
    if c.is_some() {
        assert!(s.plant_integer("step").unwrap() >= 2);
    }
    // Events (phase changes, collisions) read the plant's Integer outputs
    // through fmi::import, which allocates a Vec: a few per event, none per step.
    eprintln!("{n} allocations in 3000 steps");
    assert!(n <= 40, "{n} allocations in 3000 steps");
}

/// The hybrid law (controller FMU `law = 2`, resources from the FMU) through the master gives
/// the in-process zero-order-hold loop of `master::hybrid_loop` (same semantics), from a state
/// outside the basin (torso 0.3 rad off the fixed point) so that the H-infinity phase runs.
#[test]
fn hybrid_law_through_the_fmus_matches_the_in_process_loop() {
    let (Some(p), Some(k)) = (plant(), controller()) else { return };
    let mut x0 = plant::WALKING_GAIT_X0;
    x0[2] += 0.3;
    let opts = CoSimOptions { plant_start: master::defaults::walking_plant_start(), controller_start: vec![("law".into(), 2.0)], ..CoSimOptions::default() };
    let mut sim = CoSim::new(&p, Some(&k), opts).unwrap();
    sim.initialize(Some(&x0)).unwrap();
    let s = master::experiment::Setup::builtin().unwrap();
    let mut law = master::hybrid_loop::Hybrid {
        law: controller::hybrid::HybridController::new(s.controller.clone(), s.hybrid, s.gains.clone(), s.cycle.clone()),
        state: Default::default(),
    };
    let none = |_t: f64| [0.0; 6];
    let run = master::hybrid_loop::run_zoh(&s.plant, &mut law, &x0, 100, 0.5, 1e-3, s.tol, &none, true, s.hybrid.c).unwrap();
    let mut worst: f64 = 0.0;
    let mut modes = 0;
    for smp in &run.samples {
        assert!((sim.time() - smp.t).abs() < 1e-12);
        sim.exchange().unwrap();
        let mode = sim.controller_integer("mode").unwrap();
        assert_eq!(mode, smp.mode, "mode at t = {}", smp.t);
        modes += (mode == 2) as usize;
        for i in 0..6 {
            worst = worst.max((sim.plant_real(&format!("q[{}]", i + 1)).unwrap() - smp.q[i]).abs());
        }
        if let StepStatus::Terminated { .. } = sim.step().unwrap() {
            break;
        }
    }
    assert!(modes > 10, "the H-infinity phase ran ({modes} steps)");
    assert!(worst < 1e-7, "largest position difference {worst}");
}

/// Issue 5 (concurrency): 8 closed loops (plant + controller FMU instances, each its own initial
/// state) stepped interleaved on 2 threads give trajectories bit-identical to running each alone.
#[test]
fn eight_instances_on_two_threads_match_serial_runs_bit_for_bit() {
    let (Some(p), Some(k)) = (plant(), controller()) else { return };
    const N: usize = 8;
    const STEPS: usize = 1500;
    let start = |i: usize| {
        let mut x0 = plant::WALKING_GAIT_X0;
        x0[7] += 1e-4 * i as f64;
        x0
    };
    let make = |i: usize| {
        let opts = CoSimOptions { plant_start: master::defaults::walking_plant_start(), ..CoSimOptions::default() };
        let mut sim = CoSim::new(&p, Some(&k), opts).unwrap();
        sim.initialize(Some(&start(i))).unwrap();
        sim
    };
    let sample = |sim: &CoSim| -> Vec<u64> { (1..=6).map(|j| sim.plant_real(&format!("q[{j}]")).unwrap().to_bits()).collect() };
    // Serial: one instance at a time.
    let serial: Vec<Vec<Vec<u64>>> = (0..N)
        .map(|i| {
            let mut sim = make(i);
            (0..STEPS).map(|_| { assert_eq!(sim.step().unwrap(), StepStatus::Ok); sample(&sim) }).collect()
        })
        .collect();
    // Two threads, four instances each, stepped in turn.
    let parallel: Vec<(usize, Vec<Vec<u64>>)> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..2)
            .map(|th| {
                let (make, sample) = (&make, &sample);
                s.spawn(move || {
                    let ids: Vec<usize> = (0..N).filter(|i| i % 2 == th).collect();
                    let mut sims: Vec<CoSim> = ids.iter().map(|&i| make(i)).collect();
                    let mut traj = vec![Vec::new(); ids.len()];
                    for _ in 0..STEPS {
                        for (sim, tr) in sims.iter_mut().zip(&mut traj) {
                            assert_eq!(sim.step().unwrap(), StepStatus::Ok);
                            tr.push(sample(sim));
                        }
                    }
                    ids.into_iter().zip(traj).collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(parallel.len(), N);
    for (i, traj) in parallel {
        assert!(traj == serial[i], "instance {i} differs from its serial run");
    }
    // The instances did differ from each other.
    assert!(serial[0] != serial[N - 1]);
}

/// Issue 5 (determinism), through the C ABI with the hybrid controller (law 2, from a state that
/// starts an H-infinity phase, so the controller's discrete state matters): a re-run after
/// `fmi2Reset` is bit-identical; a snapshot saved mid-run, serialised, restored into a second
/// co-simulation and continued gives the same trajectory bit for bit.
#[test]
fn reset_rerun_and_serialised_restore_are_bit_identical() {
    let (Some(p), Some(k)) = (plant(), controller()) else { return };
    let mut x0 = plant::WALKING_GAIT_X0;
    x0[2] += 0.3;
    let make = || {
        let opts = CoSimOptions { plant_start: master::defaults::walking_plant_start(), controller_start: vec![("law".into(), 2.0)], ..CoSimOptions::default() };
        CoSim::new(&p, Some(&k), opts).unwrap()
    };
    let sample = |sim: &mut CoSim| -> Vec<u64> {
        sim.exchange().unwrap();
        let mut v: Vec<u64> = (1..=6).map(|j| sim.plant_real(&format!("q[{j}]")).unwrap().to_bits()).collect();
        v.extend((1..=6).map(|j| sim.controller_real(&format!("tau[{j}]")).unwrap().to_bits()));
        v.push(sim.controller_integer("mode").unwrap() as u64);
        v
    };
    let run = |sim: &mut CoSim, n: usize| -> Vec<Vec<u64>> {
        (0..n)
            .map(|_| {
                let s = sample(sim);
                assert_eq!(sim.step().unwrap(), StepStatus::Ok);
                s
            })
            .collect()
    };
    let mut a = make();
    a.initialize(Some(&x0)).unwrap();
    let first = run(&mut a, 600);
    assert!(first.iter().any(|s| s[12] == 2), "an H-infinity phase ran");
    a.initialize(Some(&x0)).unwrap(); // fmi2Reset, start values, initialisation
    let again = run(&mut a, 600);
    assert!(first == again, "the re-run after fmi2Reset differs");
    // Save at step 300 (inside the H-infinity phase), serialise, restore into a fresh co-simulation.
    a.initialize(Some(&x0)).unwrap();
    run(&mut a, 300);
    let snap = a.save().unwrap();
    let bytes = a.serialize_snapshot(&snap).unwrap();
    let mut b = make();
    b.initialize(Some(&x0)).unwrap();
    b.restore_serialized(&bytes).unwrap();
    assert_eq!(b.time(), a.time());
    let cont = run(&mut b, 300);
    assert!(cont[..] == first[300..], "the restored run differs");
}

/// Issue 5 (fuzzing): seeded random call sequences over the C ABI of both FMUs, through
/// `fmi::import`, in any order and state: every fmi2 call of the life cycle, gets and sets of
/// valid and unknown value references with ordinary, huge, NaN and infinite values, steps with
/// random `t` and `h`, FMU states got, set, serialised (also truncated or corrupted) and freed.
/// 50 000 calls per FMU must return a status (none may crash or abort the process), and the
/// instance must stay freeable. Statuses are counted; some calls must succeed and some be refused.
#[test]
fn random_call_sequences_never_crash() {
    use fmi::import::{ExtractedFmu, FmuState, Instance, Status};
    use fmi::vars::VarType;
    let (Some(p), Some(k)) = (plant(), controller()) else { return };
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            self.0
        }
        fn below(&mut self, n: u64) -> u64 {
            self.next() % n
        }
        fn real(&mut self) -> f64 {
            match self.below(8) {
                0 => f64::NAN,
                1 => f64::INFINITY,
                2 => -1e300,
                3 => 0.0,
                _ => (self.below(2_000_001) as f64 - 1e6) * 1e-5,
            }
        }
    }
    for (fmu, seed) in [(p, 0x9E37_79B9_7F4A_7C15u64), (k, 0xD1B5_4A32_D192_ED03)] {
        let x = ExtractedFmu::open_temp(&fmu).unwrap();
        let lib = x.load().unwrap();
        let md = &x.model_description;
        let reals: Vec<u32> = md.variables.iter().filter(|v| v.ty == VarType::Real).map(|v| v.vr).collect();
        let ints: Vec<u32> = md.variables.iter().filter(|v| v.ty == VarType::Integer).map(|v| v.vr).collect();
        let mut rng = Rng(seed);
        let new = |rng: &mut Rng| Instance::new(lib.clone(), "fuzz", &md.guid, Some(&x.resource_uri()), rng.below(2) == 0).unwrap();
        let mut inst = new(&mut rng);
        let mut states: Vec<FmuState> = Vec::new();
        let mut t = 0.0;
        let (mut ok, mut refused) = (0u64, 0u64);
        let mut count = |st: Status| if st.is_ok() { ok += 1 } else { refused += 1 };
        for _ in 0..50_000 {
            let vr = |rng: &mut Rng, vs: &[u32]| if rng.below(10) == 0 { 1_000_000 + rng.below(5) as u32 } else { vs[rng.below(vs.len() as u64) as usize] };
            match rng.below(20) {
                0 => count(inst.setup_experiment(None, 0.0, if rng.below(2) == 0 { Some(rng.real()) } else { None })),
                1 => count(inst.enter_initialization_mode()),
                2 => count(inst.exit_initialization_mode()),
                3..=6 => {
                    let h = if rng.below(6) == 0 { rng.real() } else { 1e-3 };
                    let tc = if rng.below(6) == 0 { rng.real() } else { t };
                    let st = inst.do_step(tc, h, true);
                    if st.is_ok() {
                        t = tc + h;
                    }
                    count(st);
                }
                7 | 8 => {
                    let v = vr(&mut rng, &reals);
                    count(inst.get_real(&[v]).map(|_| Status::OK).unwrap_or_else(|s| s));
                }
                9 | 10 => {
                    let (v, val) = (vr(&mut rng, &reals), rng.real());
                    count(inst.set_real(&[v], &[val]));
                }
                11 if !ints.is_empty() => {
                    let (v, val) = (vr(&mut rng, &ints), rng.below(7) as i32 - 2);
                    count(inst.set_integer(&[v], &[val]));
                }
                12 if !ints.is_empty() => {
                    let v = vr(&mut rng, &ints);
                    count(inst.get_integer(&[v]).map(|_| Status::OK).unwrap_or_else(|s| s));
                }
                13 => {
                    let mut s = FmuState::default();
                    let st = inst.get_state(&mut s);
                    if st.is_ok() {
                        states.push(s);
                    }
                    count(st);
                }
                14 if !states.is_empty() => {
                    let i = rng.below(states.len() as u64) as usize;
                    count(inst.set_state(&states[i]));
                }
                15 if !states.is_empty() => {
                    let i = rng.below(states.len() as u64) as usize;
                    match inst.serialize_state(&states[i]) {
                        Ok(mut bytes) => {
                            match rng.below(3) {
                                0 => bytes.truncate(rng.below(bytes.len() as u64 + 1) as usize),
                                1 if !bytes.is_empty() => {
                                    let j = rng.below(bytes.len() as u64) as usize;
                                    bytes[j] ^= 1 << rng.below(8);
                                }
                                _ => {}
                            }
                            let mut s = FmuState::default();
                            let st = inst.deserialize_state(&bytes, &mut s);
                            if st.is_ok() {
                                states.push(s);
                            }
                            count(st);
                        }
                        Err(st) => count(st),
                    }
                }
                16 if !states.is_empty() => {
                    let i = rng.below(states.len() as u64) as usize;
                    let mut s = states.swap_remove(i);
                    count(inst.free_state(&mut s));
                }
                17 => count(inst.reset()),
                18 => count(inst.terminate()),
                19 => {
                    // Free the instance (its states go with it) and start a new one.
                    states.clear();
                    inst = new(&mut rng);
                    t = 0.0;
                }
                _ => count(inst.terminated().map(|_| Status::OK).unwrap_or_else(|s| s)),
            }
        }
        for mut s in states.drain(..) {
            let _ = inst.free_state(&mut s);
        }
        drop(inst);
        assert!(ok > 1000 && refused > 1000, "{}: {ok} calls succeeded, {refused} refused", fmu.display());
        eprintln!("{}: 50000 calls, {ok} succeeded, {refused} refused", fmu.display());
    }
}

#[test]
fn a_closed_stdout_ends_biped_quietly() {
    // `biped ... | head`: the reader goes away before biped prints (the experiment takes a while).
    let mut child = Command::new(env!("CARGO_BIN_EXE_biped"))
        .args(["experiment", "disturbance", "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("run biped");
    drop(child.stdout.take());
    let o = child.wait_with_output().expect("wait for biped");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked"), "biped panicked on a closed stdout: {err}");
    assert_eq!(o.status.code(), Some(141), "stderr: {err}");
}
