//! Integration tests of the co-simulation engine with the biped FMUs: save/restore, reset,
//! termination, no allocation in the loop, threads, the hybrid law against the in-process loop,
//! random call sequences.
//!
//! The FMUs are built once per test run with `cargo xtask fmu` from the
//! workspace root (into `target/fmu`); set
//! `BIPED_FMU_DIR` to use FMUs built elsewhere instead. Without cargo the
//! tests are skipped with a message.

use analysis::walking::{biped_options, walking_options};
use cosim::{CoSim, CoSimOptions, StepStatus};
use std::path::PathBuf;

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

use analysis::built_fmus::fmu;

fn plant() -> Option<PathBuf> {
    fmu("biped_plant")
}

fn controller() -> Option<PathBuf> {
    fmu("biped_controller")
}

fn states(c: &CoSim) -> Vec<f64> {
    (1..=6)
        .flat_map(|i| [c.plant_real(&format!("q[{i}]")).unwrap(), c.plant_real(&format!("qd[{i}]")).unwrap()])
        .collect()
}

#[test]
fn save_restore_and_reinitialise_are_reproducible() {
    let Some(p) = plant() else { return };
    let c = controller();
    let opts = walking_options();
    let mut s = CoSim::new(&p, c.as_deref(), opts).unwrap();
    s.initialize(Some(plant::WALKING_GAIT_X0.as_slice())).unwrap();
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
    s.initialize(Some(plant::WALKING_GAIT_X0.as_slice())).unwrap();
    assert_eq!(s.time(), 0.0);
    for _ in 0..100 {
        s.step().unwrap();
    }
    assert_eq!(run(&mut s), a);
}

#[test]
fn plant_alone_terminates_with_the_located_time() {
    let Some(p) = plant() else { return };
    let mut s = CoSim::new(&p, None, CoSimOptions { step: 1e-2, ..biped_options() }).unwrap();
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
    assert!(s.plant_real("nonexistent").unwrap_err().to_string().contains("nonexistent"));
    assert!(CoSim::new(&p, None, CoSimOptions { plant_start: vec![("nope".into(), 1.0)], ..biped_options() })
        .err()
        .unwrap()
        .to_string()
        .contains("nope"));
}

#[test]
fn the_stepping_loop_does_not_allocate() {
    let Some(p) = plant() else { return };
    let c = controller();
    let opts = walking_options();
    let mut s = CoSim::new(&p, c.as_deref(), opts).unwrap();
    s.initialize(Some(plant::WALKING_GAIT_X0.as_slice())).unwrap();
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

/// The hybrid law (controller FMU `law = 2`, resources from the FMU) through the engine gives
/// the in-process zero-order-hold loop of `analysis::hybrid_loop` (same semantics), from a state
/// outside the basin (torso 0.3 rad off the fixed point) so that the H-infinity phase runs.
#[test]
fn hybrid_law_through_the_fmus_matches_the_in_process_loop() {
    let (Some(p), Some(k)) = (plant(), controller()) else { return };
    let mut x0 = plant::WALKING_GAIT_X0;
    x0[2] += 0.3;
    let opts = CoSimOptions { controller_start: vec![("law".into(), 2.0)], ..walking_options() };
    let mut sim = CoSim::new(&p, Some(&k), opts).unwrap();
    sim.initialize(Some(x0.as_slice())).unwrap();
    let s = analysis::experiment::Setup::builtin().unwrap();
    let mut law = s.hybrid_law();
    let none = |_t: f64| [0.0; 6];
    let run = analysis::hybrid_loop::run_zoh(&s.plant, &mut law, &x0, 100, 0.5, 1e-3, s.tol, &none, true, s.hybrid.c)
        .unwrap();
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

/// The hybrid controller's start mode (section 4.2, `controller::start`) through the FMUs, from the
/// zero-velocity state with the rear foot as the stance foot on the upright gait: the same modes
/// and trajectory as the in-process loop of `biped experiment zero-velocity`, through the start, the
/// legs' swap at its hand-over and the first two steps.
#[test]
fn the_start_mode_through_the_fmus_matches_the_in_process_loop() {
    let (Some(p), Some(k)) = (plant(), controller()) else { return };
    let gait = controller::gaits::builtin("upright").unwrap();
    let start = analysis::walking::gait_start(&gait, Some(&k)).unwrap();
    let mut controller_start = start.controller.clone();
    controller_start.push(("law".into(), 2.0));
    let opts = CoSimOptions { plant_start: start.plant.clone(), controller_start, ..biped_options() };
    let x0 = analysis::experiment::zero_velocity_rear_stance();
    let mut sim = CoSim::new(&p, Some(&k), opts).unwrap();
    sim.initialize(Some(x0.as_slice())).unwrap();
    let cycle = include_str!("../../controller/resources/cycles/upright.json");
    let s =
        analysis::experiment::Setup::for_gait(analysis::experiment::builtin_gains_for(&gait), &gait, Some(cycle), 1e-3)
            .unwrap();
    let mut law = s.hybrid_law();
    let none = |_t: f64| [0.0; 6];
    let run =
        analysis::hybrid_loop::run_zoh(&s.plant, &mut law, &x0, 2, 2.5, 1e-3, s.tol, &none, true, s.hybrid.c).unwrap();
    // the swap at the hand-over is not a step of the walk: two steps are two ground collisions
    assert!(run.failure.is_none() && run.records.len() == 2, "{:?}", run.failure);
    assert_eq!(run.swaps_without_step.len(), 1);
    let (mut worst, mut starts, mut steps_seen) = (0.0f64, 0, 0);
    // the FMU run's steps as a master counts them (analysis::fmu_steps)
    let mut watch = analysis::fmu_steps::StepWatch::new(&sim).unwrap();
    let mut fmu_steps = Vec::new();
    for smp in &run.samples {
        assert!((sim.time() - smp.t).abs() < 1e-12);
        sim.exchange().unwrap();
        let mode = sim.controller_integer("mode").unwrap();
        assert_eq!(mode, smp.mode, "mode at t = {}", smp.t);
        assert_eq!(sim.controller_integer("step").unwrap(), smp.step, "step at t = {}", smp.t);
        starts += (mode == controller::modes::START) as usize;
        steps_seen = steps_seen.max(smp.step);
        for i in 0..6 {
            worst = worst.max((sim.plant_real(&format!("q[{}]", i + 1)).unwrap() - smp.q[i]).abs());
        }
        if let StepStatus::Terminated { .. } = sim.step().unwrap() {
            break;
        }
        fmu_steps.extend(watch.after_step(&sim).unwrap());
    }
    // the same steps and swap, at the same times, as the in-process loop's
    use analysis::fmu_steps::PlantStep;
    let walked: Vec<f64> =
        fmu_steps.iter().filter_map(|s| if let PlantStep::Walked(t) = s { Some(*t) } else { None }).collect();
    assert_eq!(fmu_steps.len(), 3, "{fmu_steps:?}");
    assert!(
        matches!(fmu_steps[0], PlantStep::SwapWithoutStep(t) if (t - run.swaps_without_step[0]).abs() < 1e-9),
        "{fmu_steps:?}"
    );
    assert_eq!(walked.len(), run.records.len(), "{fmu_steps:?}");
    for (t, r) in walked.iter().zip(&run.records) {
        assert!((t - r.t_collision).abs() < 1e-9, "FMU step at {t}, in process at {}", r.t_collision);
    }
    assert!(starts > 400, "the start mode ran ({starts} steps)");
    assert_eq!(steps_seen, 2, "the swap and one ground collision were walked through");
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
        let opts = walking_options();
        let mut sim = CoSim::new(&p, Some(&k), opts).unwrap();
        sim.initialize(Some(start(i).as_slice())).unwrap();
        sim
    };
    let sample =
        |sim: &CoSim| -> Vec<u64> { (1..=6).map(|j| sim.plant_real(&format!("q[{j}]")).unwrap().to_bits()).collect() };
    // Serial: one instance at a time.
    let serial: Vec<Vec<Vec<u64>>> = (0..N)
        .map(|i| {
            let mut sim = make(i);
            (0..STEPS)
                .map(|_| {
                    assert_eq!(sim.step().unwrap(), StepStatus::Ok);
                    sample(&sim)
                })
                .collect()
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
        let opts = CoSimOptions { controller_start: vec![("law".into(), 2.0)], ..walking_options() };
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
    a.initialize(Some(x0.as_slice())).unwrap();
    let first = run(&mut a, 600);
    assert!(first.iter().any(|s| s[12] == 2), "an H-infinity phase ran");
    a.initialize(Some(x0.as_slice())).unwrap(); // fmi2Reset, start values, initialisation
    let again = run(&mut a, 600);
    assert!(first == again, "the re-run after fmi2Reset differs");
    // Save at step 300 (inside the H-infinity phase), serialise, restore into a fresh co-simulation.
    a.initialize(Some(x0.as_slice())).unwrap();
    run(&mut a, 300);
    let snap = a.save().unwrap();
    let bytes = a.serialize_snapshot(&snap).unwrap();
    let mut b = make();
    b.initialize(Some(x0.as_slice())).unwrap();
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
        let new = |rng: &mut Rng| {
            Instance::new(lib.clone(), "fuzz", &md.guid, Some(&x.resource_uri()), rng.below(2) == 0).unwrap()
        };
        let mut inst = new(&mut rng);
        let mut states: Vec<FmuState> = Vec::new();
        let mut t = 0.0;
        let (mut ok, mut refused) = (0u64, 0u64);
        let mut count = |st: Status| if st.is_ok() { ok += 1 } else { refused += 1 };
        for _ in 0..50_000 {
            let vr = |rng: &mut Rng, vs: &[u32]| {
                if rng.below(10) == 0 {
                    1_000_000 + rng.below(5) as u32
                } else {
                    vs[rng.below(vs.len() as u64) as usize]
                }
            };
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
