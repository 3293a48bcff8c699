//! The project's FMUs through an importer we did not write: the published `fmi` crate
//! (<https://github.com/jondo2010/rust-fmi>, crates.io `fmi` 0.8, feature `fmi2`), renamed
//! `fmi_rs` here. It unzips the `.fmu`, parses `modelDescription.xml` with its own (strict)
//! schema, loads the shared library with `libloading` and calls the C ABI with its own bindgen
//! bindings of the standard's headers.
//!
//! Compared, bit for bit, with this project's importer and engine (`fmi::import` under
//! `cosim::CoSim`):
//! * the plant alone, until it falls: `q[1..6]` after every step, the time of the fall
//!   (`fmi2LastSuccessfulTime`) and `fmi2Terminated`;
//! * the closed loop plant + controller in the engine's Gauss-Seidel order, 3000 steps of 1 ms:
//!   `q[1..6]` after every step, `tau[1..6]` and the plant's `step` count at the end.
//!
//! The FMUs are built by `cargo xtask fmu` from the test (as `analysis/tests/cosim.rs` does), so
//! the test does not depend on the order of `scripts/test.sh`; `BIPED_FMU_DIR` points it to FMUs
//! built elsewhere instead. Without cargo it is skipped with a message.

use analysis::walking::biped_options;
use cosim::{CoSim, StepStatus};
use fmi_rs::fmi2::import::Fmi2Import;
use fmi_rs::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi_rs::fmi2::schema::{Causality, ScalarVariableElement};
use fmi_rs::fmi2::Fmi2Error;
use fmi_rs::traits::FmiImport;
use std::path::Path;

const H: f64 = 1e-3;

use analysis::built_fmus::fmu;

/// Scalar types the connections use.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Ty {
    Real,
    Integer,
    Boolean,
}

fn ty(e: &ScalarVariableElement) -> Option<Ty> {
    match e {
        ScalarVariableElement::Real(_) => Some(Ty::Real),
        ScalarVariableElement::Integer(_) => Some(Ty::Integer),
        ScalarVariableElement::Boolean(_) => Some(Ty::Boolean),
        _ => None,
    }
}

/// An FMU loaded by the published crate, with its variables by name.
struct Loaded {
    import: Fmi2Import,
}

impl Loaded {
    fn open(path: &Path) -> Loaded {
        let import: Fmi2Import = fmi_rs::import::from_path(path)
            .unwrap_or_else(|e| panic!("fmi crate cannot import {}: {e}", path.display()));
        Loaded { import }
    }

    fn vr(&self, name: &str) -> u32 {
        self.import
            .model_description()
            .model_variable_by_name(name)
            .unwrap_or_else(|e| panic!("{name}: {e}"))
            .value_reference
    }

    /// (name, value reference, type) of every variable of this causality.
    fn vars(&self, causality: Causality) -> Vec<(String, u32, Ty)> {
        self.import
            .model_description()
            .get_model_variables()
            .filter(|v| v.causality == causality)
            .filter_map(|v| Some((v.name.clone(), v.value_reference, ty(&v.elem)?)))
            .collect()
    }

    /// Instantiated, set up at t = 0 without stop time, initialised with the start values.
    fn initialised(&self, name: &str) -> InstanceCS {
        let mut i = self.import.instantiate_cs(name, false, false).expect("fmi2Instantiate through the fmi crate");
        assert_eq!(i.get_version(), "2.0");
        assert_eq!(i.get_types_platform(), "default");
        i.setup_experiment(None, 0.0, None).expect("fmi2SetupExperiment");
        Common::enter_initialization_mode(&mut i).expect("fmi2EnterInitializationMode");
        Common::exit_initialization_mode(&mut i).expect("fmi2ExitInitializationMode");
        i
    }
}

fn reals(i: &mut InstanceCS, vrs: &[u32]) -> Vec<f64> {
    let mut v = vec![0.0; vrs.len()];
    i.get_real(vrs, &mut v).expect("fmi2GetReal");
    v
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn q_names() -> Vec<String> {
    (1..=6).map(|j| format!("q[{j}]")).collect()
}

#[test]
fn the_model_descriptions_parse_with_the_crates_strict_schema() {
    let (Some(p), Some(k)) = (fmu("biped_plant"), fmu("biped_controller")) else { return };
    for (path, id) in [(&p, "biped_plant"), (&k, "biped_controller")] {
        let theirs = Loaded::open(path);
        let ours = fmi::import::ExtractedFmu::open_temp(path).expect("our importer");
        let md = theirs.import.model_description();
        assert_eq!(md.fmi_version, "2.0");
        assert_eq!(md.guid, ours.model_description.guid, "{id}: GUID");
        assert_eq!(md.co_simulation.as_ref().expect("CoSimulation element").model_identifier, id);
        let names: Vec<(String, u32)> = md.get_model_variables().map(|v| (v.name.clone(), v.value_reference)).collect();
        let our_names: Vec<(String, u32)> =
            ours.model_description.variables.iter().map(|v| (v.name.clone(), v.vr)).collect();
        assert_eq!(names, our_names, "{id}: the same variables, in the same order, with the same value references");
    }
}

#[test]
fn plant_alone_falls_at_the_same_time_bit_for_bit() {
    let Some(p) = fmu("biped_plant") else { return };
    // Ours: the engine without a controller (zero torques).
    let mut sim = CoSim::new(&p, None, biped_options()).expect("our importer");
    sim.initialize(None).unwrap();
    let q = q_names();
    let mut ours = Vec::new();
    let fall = loop {
        match sim.step().unwrap() {
            StepStatus::Ok => ours.push(bits(&q.iter().map(|n| sim.plant_real(n).unwrap()).collect::<Vec<_>>())),
            StepStatus::Terminated { time, .. } => break time,
        }
    };
    let ours_at_fall = bits(&q.iter().map(|n| sim.plant_real(n).unwrap()).collect::<Vec<_>>());
    assert!(ours.len() > 100 && ours.len() < 2000, "the plant alone falls within 2 s ({} steps)", ours.len());

    // Theirs: the same calls through the published crate.
    let plant = Loaded::open(&p);
    let qv: Vec<u32> = q.iter().map(|n| plant.vr(n)).collect();
    let mut i = plant.initialised("plant");
    let mut theirs = Vec::new();
    for k in 0.. {
        match i.do_step(k as f64 * H, H, true) {
            Ok(_) => theirs.push(bits(&reals(&mut i, &qv))),
            Err(Fmi2Error::Discard) => break,
            Err(e) => panic!("fmi2DoStep at step {k}: {e}"),
        }
    }
    assert!(
        i.terminated().expect("fmi2GetBooleanStatus(fmi2Terminated)"),
        "a discarded step of the plant means it terminated"
    );
    let t = i.last_successful_time().expect("fmi2GetRealStatus(fmi2LastSuccessfulTime)");
    assert_eq!(theirs.len(), ours.len(), "the same number of completed steps");
    assert!(theirs == ours, "q[1..6] differ between the importers at some step");
    assert_eq!(t.to_bits(), fall.to_bits(), "time of the fall: fmi crate {t}, ours {fall}");
    assert_eq!(bits(&reals(&mut i, &qv)), ours_at_fall, "q at the fall");
    assert!(i.do_step(t, H, true).is_err(), "no step after the fall");
    eprintln!("plant alone: {} steps of 1 ms, fall at t = {t} s, identical through both importers", ours.len());
}

#[test]
fn closed_loop_matches_our_engine_bit_for_bit() {
    let (Some(p), Some(k)) = (fmu("biped_plant"), fmu("biped_controller")) else { return };
    const STEPS: usize = 3000;
    let q = q_names();
    let tau: Vec<String> = (1..=6).map(|j| format!("tau[{j}]")).collect();

    // Ours: the engine with both FMUs' defaults (they walk down the 3 degree slope).
    let mut sim = CoSim::new(&p, Some(&k), biped_options()).expect("our importer");
    sim.initialize(None).unwrap();
    let mut ours = Vec::with_capacity(STEPS);
    for n in 0..STEPS {
        assert_eq!(sim.step().unwrap(), StepStatus::Ok, "our engine, step {n}");
        ours.push(bits(&q.iter().map(|n| sim.plant_real(n).unwrap()).collect::<Vec<_>>()));
    }
    sim.exchange().unwrap();
    let ours_tau = bits(&tau.iter().map(|n| sim.controller_real(n).unwrap()).collect::<Vec<_>>());
    let ours_step = sim.plant_integer("step").unwrap();
    assert!(ours_step >= 2, "the closed loop walks ({ours_step} steps in {} s)", STEPS as f64 * H);

    // Theirs: the fmi crate, connected by name as the engine does (every output to the input of
    // the same name and type), stepped in the same order: plant outputs -> controller inputs,
    // controller outputs -> plant inputs, fmi2DoStep(plant), fmi2DoStep(controller).
    let (plant, ctrl) = (Loaded::open(&p), Loaded::open(&k));
    let links = |from: &Loaded, to: &Loaded, names: &mut Vec<String>| -> Vec<(u32, u32, Ty)> {
        let inputs = to.vars(Causality::Input);
        from.vars(Causality::Output)
            .into_iter()
            .filter_map(|(name, vr, t)| {
                let &(_, to_vr, _) = inputs.iter().find(|(n, _, u)| *n == name && *u == t)?;
                names.push(name);
                Some((vr, to_vr, t))
            })
            .collect()
    };
    let mut names = Vec::new();
    let (to_ctrl, to_plant) = (links(&plant, &ctrl, &mut names), links(&ctrl, &plant, &mut names));
    let expected: Vec<String> = sim.connections().iter().map(|c| c.name.clone()).collect();
    assert_eq!(names, expected, "the same connections as the engine, plant -> controller first");
    assert!(to_plant.len() == 6 && to_ctrl.len() >= 12, "q, qd (and more) to the controller, tau to the plant");
    let mut pi = plant.initialised("plant");
    let mut ci = ctrl.initialised("controller");
    let transfer = |from: &mut InstanceCS, to: &mut InstanceCS, links: &[(u32, u32, Ty)]| {
        for &(src, dst, t) in links {
            match t {
                Ty::Real => {
                    let mut v = [0.0];
                    from.get_real(&[src], &mut v).expect("fmi2GetReal");
                    to.set_real(&[dst], &v).expect("fmi2SetReal");
                }
                Ty::Integer => {
                    let mut v = [0];
                    from.get_integer(&[src], &mut v).expect("fmi2GetInteger");
                    to.set_integer(&[dst], &v).expect("fmi2SetInteger");
                }
                Ty::Boolean => {
                    let mut v = [0];
                    from.get_boolean(&[src], &mut v).expect("fmi2GetBoolean");
                    to.set_boolean(&[dst], &v).expect("fmi2SetBoolean");
                }
            }
        }
    };
    let qv: Vec<u32> = q.iter().map(|n| plant.vr(n)).collect();
    let tv: Vec<u32> = tau.iter().map(|n| ctrl.vr(n)).collect();
    let mut theirs = Vec::with_capacity(STEPS);
    for n in 0..STEPS {
        let t = n as f64 * H;
        transfer(&mut pi, &mut ci, &to_ctrl);
        transfer(&mut ci, &mut pi, &to_plant);
        pi.do_step(t, H, true).unwrap_or_else(|e| panic!("plant fmi2DoStep at t = {t}: {e}"));
        ci.do_step(t, H, true).unwrap_or_else(|e| panic!("controller fmi2DoStep at t = {t}: {e}"));
        theirs.push(bits(&reals(&mut pi, &qv)));
    }
    transfer(&mut pi, &mut ci, &to_ctrl);
    let theirs_tau = bits(&reals(&mut ci, &tv));
    let mut step = [0];
    pi.get_integer(&[plant.vr("step")], &mut step).expect("fmi2GetInteger(step)");
    if let Some(n) = (0..STEPS).find(|&n| theirs[n] != ours[n]) {
        panic!(
            "q[1..6] differ first after step {n}: fmi crate {:?}, ours {:?}",
            theirs[n].iter().map(|b| f64::from_bits(*b)).collect::<Vec<_>>(),
            ours[n].iter().map(|b| f64::from_bits(*b)).collect::<Vec<_>>()
        );
    }
    assert_eq!(theirs_tau, ours_tau, "tau[1..6] at the end");
    assert_eq!(step[0], ours_step, "walking steps");
    Common::terminate(&mut pi).expect("fmi2Terminate plant");
    Common::terminate(&mut ci).expect("fmi2Terminate controller");
    let end: Vec<f64> = theirs[STEPS - 1].iter().map(|b| f64::from_bits(*b)).collect();
    eprintln!("closed loop: {STEPS} steps of 1 ms, {ours_step} walking steps, q at {} s = {end:?}, identical through both importers", STEPS as f64 * H);
}
