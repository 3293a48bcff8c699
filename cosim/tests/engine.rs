//! The engine on an FMU that is not the biped: the layer's damped oscillator
//! (`fmi/fmi-testmodel`), alone. What the engine must know about a plant comes in through
//! its options, and its errors say what kind they are.

use cosim::built_fmus::fmu;
use cosim::{CoSim, CoSimOptions, CosimError, Recording, StepStatus};

fn oscillator() -> Option<std::path::PathBuf> {
    fmu("fmi_testmodel")
}

fn options() -> CoSimOptions {
    CoSimOptions { step: 1e-2, ..CoSimOptions::default() }
}

#[test]
fn steps_and_records_a_plant_without_a_controller() {
    let Some(p) = oscillator() else { return };
    let mut s = CoSim::new(&p, None, options()).unwrap();
    assert!(!s.is_initialized());
    s.initialize(None).unwrap();
    assert!(s.connections().is_empty());
    let mut rec = Recording::new(s.output_names());
    for _ in 0..100 {
        rec.data.push(s.time());
        s.output_values(&mut rec.data).unwrap();
        assert_eq!(s.step().unwrap(), StepStatus::Ok);
    }
    assert_eq!(s.steps_done(), 100);
    assert!((s.time() - 1.0).abs() < 1e-12);
    assert_eq!(s.plant_integer("steps").unwrap(), 100);
    assert_eq!(rec.rows(), 100);
    // x(0) = x0 = 1 (the model's default), and the oscillator has moved since
    assert_eq!(rec.column("x").unwrap()[0], 1.0);
    assert!(s.plant_real("x").unwrap() < 1.0);
}

#[test]
fn the_initial_state_goes_to_the_parameters_the_options_name() {
    let Some(p) = oscillator() else { return };
    let mut s = CoSim::new(&p, None, CoSimOptions { initial_state: vec!["x0".into()], ..options() }).unwrap();
    s.initialize(Some(&[0.25])).unwrap();
    assert_eq!(s.plant_real("x").unwrap(), 0.25);
    // a state of the wrong length is a usage error, not a silent truncation
    match s.initialize(Some(&[0.25, 0.0])) {
        Err(CosimError::Usage(m)) => assert!(m.contains("2 values"), "{m}"),
        r => panic!("expected a usage error, got {r:?}"),
    }
    // without the names, there is nowhere to put a state
    let mut s = CoSim::new(&p, None, CoSimOptions { initial_state: vec!["q0[1]".into()], ..options() }).unwrap();
    match s.initialize(Some(&[0.25])) {
        Err(CosimError::NoInitialState { names }) => assert_eq!(names, vec!["q0[1]".to_string()]),
        r => panic!("expected NoInitialState, got {r:?}"),
    }
}

#[test]
fn event_outputs_the_plant_lacks_are_not_an_error() {
    let Some(p) = oscillator() else { return };
    let opts = CoSimOptions { event_outputs: vec!["t_event".into()], ..options() };
    let mut s = CoSim::new(&p, None, opts).unwrap();
    s.initialize(None).unwrap();
    assert_eq!(s.step().unwrap(), StepStatus::Ok);
}

#[test]
fn errors_say_what_kind_they_are() {
    let Some(p) = oscillator() else { return };
    let e = CoSim::new(&p, None, CoSimOptions { plant_start: vec![("nope".into(), 1.0)], ..options() }).err().unwrap();
    assert_eq!(e, CosimError::NoVariable { fmu: "plant".into(), name: "nope".into() });
    assert_eq!(e.to_string(), "plant FMU has no variable \"nope\"");
    let e = CoSim::new(&p, None, CoSimOptions { plant_start: vec![("x".into(), 1.0)], ..options() }).err().unwrap();
    assert!(matches!(e, CosimError::NotSettable { .. }), "{e}");
    // an Integer's value is checked when it is set, at initialisation
    let mut s = CoSim::new(&p, None, CoSimOptions { plant_start: vec![("mode".into(), 0.5)], ..options() }).unwrap();
    assert!(matches!(s.initialize(None), Err(CosimError::BadValue { .. })));
    let s = CoSim::new(&p, None, options()).unwrap();
    assert!(matches!(s.plant_integer("x"), Err(CosimError::WrongType { .. })));
    assert!(matches!(s.controller_real("tau[1]"), Err(CosimError::NoController { .. })));
    let e = CoSim::new(&p, None, CoSimOptions { step: 0.0, ..options() }).err().unwrap();
    assert!(matches!(e, CosimError::Usage(_)), "{e}");
    let e = CoSim::new(std::path::Path::new("no/such.fmu"), None, options()).err().unwrap();
    assert!(matches!(e, CosimError::Load { .. }), "{e}");
    // a failed FMI call carries the FMU's own message
    let mut s =
        CoSim::new(&p, None, CoSimOptions { plant_start: vec![("fail_on_step".into(), 1.0)], ..options() }).unwrap();
    s.initialize(None).unwrap();
    match s.step() {
        Err(CosimError::Call { fmu, call, .. }) => {
            assert_eq!(fmu, "plant");
            assert!(call.starts_with("fmi2DoStep"), "{call}");
        }
        r => panic!("expected a failed call, got {r:?}"),
    }
}

/// The master drives a plant input no connection drives (the oscillator's force `F`): it moves the
/// oscillator, and a name that is not such an input, or a count that does not match, is refused.
#[test]
fn external_inputs_drive_the_plant_and_are_checked() {
    let Some(p) = oscillator() else { return };
    let mut free = CoSim::new(&p, None, options()).unwrap();
    let mut pushed = CoSim::new(&p, None, options()).unwrap();
    let f = pushed.external_inputs(&["F"]).unwrap();
    assert_eq!(f.names(), ["F".to_string()]);
    assert!(matches!(pushed.set_external_inputs(&f, &[1.0]), Err(CosimError::Usage(_))), "before initialize");
    free.initialize(None).unwrap();
    pushed.initialize(None).unwrap();
    for _ in 0..10 {
        pushed.set_external_inputs(&f, &[5.0]).unwrap();
        free.step().unwrap();
        pushed.step().unwrap();
    }
    assert!(pushed.plant_real("x").unwrap() > free.plant_real("x").unwrap() + 1e-3);
    let e = pushed.set_external_inputs(&f, &[1.0, 2.0]).unwrap_err();
    assert!(e.to_string().contains("2 values for the 1 external inputs F"), "{e}");
    let e = pushed.external_inputs(&["x"]).unwrap_err();
    assert!(e.to_string().contains("not an input"), "{e}");
    assert!(matches!(pushed.external_inputs(&["G"]), Err(CosimError::NoVariable { .. })));
    assert!(matches!(pushed.external_inputs(&["mode"]), Err(CosimError::WrongType { .. })));
}
