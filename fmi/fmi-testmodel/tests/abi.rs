//! The oscillator FMU through the real C ABI: `dlopen` of the cdylib cargo
//! built for this package, every call through `fmi::import`.

use fmi::abi::*;
use fmi::import::{FmuState, Instance, Library, LogMessage, Status};
use fmi::model::CoSimModel;
use fmi_testmodel::{Oscillator, VR};
use std::path::PathBuf;
use std::sync::Arc;

fn so_path() -> PathBuf {
    let exe = std::env::current_exe().expect("current_exe");
    let deps = exe.parent().expect("deps dir");
    // deps/ first: cargo refreshes it for the test build; the uplifted copy may be stale.
    for dir in [deps, deps.parent().expect("profile dir")] {
        let p = dir.join("libfmi_testmodel.so");
        if p.exists() {
            return p;
        }
    }
    panic!("libfmi_testmodel.so not found next to {}", exe.display());
}

fn lib() -> Arc<Library> {
    Library::open(&so_path()).expect("load the test FMU")
}

fn guid() -> &'static str {
    Oscillator::info().guid
}

fn new_instance() -> Instance {
    Instance::new(lib(), "osc", guid(), None, false).expect("instantiate")
}

fn initialized() -> Instance {
    let mut i = new_instance();
    assert_eq!(i.setup_experiment(None, 0.0, None), Status::OK);
    assert_eq!(i.enter_initialization_mode(), Status::OK);
    assert_eq!(i.exit_initialization_mode(), Status::OK);
    i
}

fn last_error(i: &Instance) -> String {
    i.messages().iter().rev().find(|m| m.status == Status::Error).map(|m| m.message.clone()).unwrap_or_default()
}

#[test]
fn only_fmi2_symbols_are_exported() {
    let out = std::process::Command::new("nm").args(["-D", "--defined-only"]).arg(so_path()).output().expect("run nm");
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let syms: Vec<&str> = text.lines().filter_map(|l| l.split_whitespace().nth(2)).collect();
    let bad: Vec<&&str> = syms.iter().filter(|s| !s.starts_with("fmi2")).collect();
    assert!(bad.is_empty(), "non-fmi2 symbols exported: {bad:?}");
    for name in fmi::import::FUNCTION_NAMES {
        assert!(syms.contains(name), "{name} is not exported");
    }
    assert_eq!(syms.len(), fmi::import::FUNCTION_NAMES.len());
}

#[test]
fn version_and_platform() {
    let l = lib();
    assert_eq!(l.version(), "2.0");
    assert_eq!(l.types_platform(), "default");
}

#[test]
fn simulation_matches_the_model_run_in_process() {
    let mut i = new_instance();
    assert_eq!(i.setup_experiment(Some(1e-6), 0.0, Some(1.0)), Status::OK);
    assert_eq!(i.enter_initialization_mode(), Status::OK);
    assert_eq!(i.set_real(&[VR::K, VR::X0], &[4.0, 0.5]), Status::OK);
    assert_eq!(i.exit_initialization_mode(), Status::OK);
    let mut m = Oscillator::default();
    m.set_real(VR::K, 4.0);
    m.set_real(VR::X0, 0.5);
    struct NoLog;
    impl fmi::model::Log for NoLog {
        fn log(&mut self, _: &str, _: &str) {}
    }
    m.exit_initialization(&mut NoLog).unwrap();
    let mut t = 0.0;
    for n in 0..100 {
        let f = (n as f64 * 0.1).sin();
        assert_eq!(i.set_real(&[VR::F], &[f]), Status::OK);
        m.set_real(VR::F, f);
        assert_eq!(i.do_step(t, 0.01, true), Status::OK);
        m.do_step(t, 0.01, &mut NoLog).unwrap();
        t += 0.01;
    }
    let got = i.get_real(&[VR::X, VR::V, VR::ENERGY]).unwrap();
    assert_eq!(got, vec![m.get_real(VR::X), m.get_real(VR::V), m.get_real(VR::ENERGY)]);
    assert_eq!(i.get_integer(&[VR::STEPS]).unwrap(), vec![100]);
    assert_eq!(i.last_successful_time().unwrap(), t);
    assert!(!i.terminated().unwrap());
    assert_eq!(i.terminate(), Status::OK);
}

#[test]
fn instantiate_refusals() {
    let e = Instance::new(lib(), "osc", "{00000000-0000-0000-0000-000000000000}", None, false)
        .err()
        .expect("wrong GUID accepted");
    assert!(e.to_string().contains("GUID"), "{e}");
    let e = Instance::with_type(lib(), "osc", fmi2ModelExchange, guid(), None, false, None)
        .err()
        .expect("ModelExchange accepted");
    assert!(e.to_string().contains("fmi2CoSimulation"), "{e}");
    let e = Instance::with_type(lib(), "osc", 7, guid(), None, false, None).err().expect("fmuType 7 accepted");
    assert!(e.to_string().contains("fmuType 7"), "{e}");
    let l = lib();
    let name = c"osc";
    let g = std::ffi::CString::new(guid()).unwrap();
    // NULL callbacks: NULL, no crash.
    let c = unsafe {
        (l.f.instantiate)(name.as_ptr(), fmi2CoSimulation, g.as_ptr(), std::ptr::null(), std::ptr::null(), 0, 1)
    };
    assert!(c.is_null());
    // NULL logger: works, logs nothing.
    let cb = fmi2CallbackFunctions {
        logger: None,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    };
    let c = unsafe { (l.f.instantiate)(name.as_ptr(), fmi2CoSimulation, g.as_ptr(), std::ptr::null(), &cb, 0, 1) };
    assert!(!c.is_null());
    assert_eq!(unsafe { (l.f.do_step)(c, 0.0, 1.0, 0) }, fmi2Error, "a refused call without a logger");
    let c2 = unsafe { (l.f.instantiate)(std::ptr::null(), fmi2CoSimulation, g.as_ptr(), std::ptr::null(), &cb, 0, 1) };
    assert!(c2.is_null(), "NULL instanceName accepted");
    unsafe { (l.f.free_instance)(c) };
    // Freed, NULL and foreign pointers are refused, not dereferenced.
    assert_eq!(unsafe { (l.f.do_step)(c, 0.0, 1.0, 0) }, fmi2Error);
    unsafe { (l.f.free_instance)(c) };
    assert_eq!(unsafe { (l.f.reset)(std::ptr::null_mut()) }, fmi2Error);
    let mut junk = 0u64;
    assert_eq!(unsafe { (l.f.reset)(&mut junk as *mut u64 as fmi2Component) }, fmi2Error);
}

/// The states a test can put an instance in.
#[derive(Debug, Clone, Copy, PartialEq)]
enum St {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    Terminated,
    Error,
    Fatal,
}

fn in_state(s: St) -> Instance {
    let mut i = new_instance();
    if s == St::Instantiated {
        return i;
    }
    assert_eq!(i.enter_initialization_mode(), Status::OK);
    if s == St::InitializationMode {
        return i;
    }
    match s {
        St::StepFailed => assert_eq!(i.set_real(&[VR::T_TERMINATE], &[0.5]), Status::OK),
        St::Error => assert_eq!(i.set_boolean(&[VR::FAIL_ON_STEP], &[true]), Status::OK),
        St::Fatal => assert_eq!(i.set_boolean(&[VR::PANIC_ON_STEP], &[true]), Status::OK),
        _ => {}
    }
    assert_eq!(i.exit_initialization_mode(), Status::OK);
    match s {
        St::StepComplete => {}
        St::StepFailed => assert_eq!(i.do_step(0.0, 1.0, false), Status::Discard),
        St::Terminated => assert_eq!(i.terminate(), Status::OK),
        St::Error => assert_eq!(i.do_step(0.0, 1.0, false), Status::Error),
        St::Fatal => assert_eq!(i.do_step(0.0, 1.0, false), Status::Fatal),
        _ => unreachable!(),
    }
    i.take_messages();
    i
}

type Call = fn(&mut Instance) -> Status;

/// Every function with a valid argument list, and the states it is allowed in.
fn calls() -> Vec<(&'static str, Call, &'static [St])> {
    use St::*;
    const ALL: &[St] = &[Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error];
    const GET: &[St] = &[InitializationMode, StepComplete, StepFailed, Terminated, Error];
    const SET: &[St] = &[Instantiated, InitializationMode, StepComplete];
    const STATUS: &[St] = &[StepComplete, StepFailed, Terminated];
    vec![
        ("fmi2SetDebugLogging", |i| i.set_debug_logging(true, &[]), ALL),
        ("fmi2SetupExperiment", |i| i.setup_experiment(None, 0.0, None), &[Instantiated]),
        ("fmi2EnterInitializationMode", |i| i.enter_initialization_mode(), &[Instantiated]),
        ("fmi2ExitInitializationMode", |i| i.exit_initialization_mode(), &[InitializationMode]),
        ("fmi2Terminate", |i| i.terminate(), &[StepComplete, StepFailed]),
        ("fmi2Reset", |i| i.reset(), ALL),
        ("fmi2GetReal", |i| i.get_real_into(&[VR::X], &mut [0.0]), GET),
        ("fmi2GetInteger", |i| i.get_integer(&[VR::STEPS]).map_or_else(|s| s, |_| Status::OK), GET),
        ("fmi2GetBoolean", |i| i.get_boolean(&[VR::MOVING]).map_or_else(|s| s, |_| Status::OK), GET),
        ("fmi2GetString", |i| i.get_string(&[VR::LABEL]).map_or_else(|s| s, |_| Status::OK), GET),
        ("fmi2SetReal", |i| i.set_real(&[VR::F], &[1.0]), SET),
        ("fmi2SetInteger", |i| i.set_integer(&[VR::MODE], &[1]), SET),
        ("fmi2SetBoolean", |i| i.set_boolean(&[VR::PANIC_ON_STEP], &[false]), SET),
        ("fmi2SetString", |i| i.set_string(&[VR::LABEL], &["x"]), SET),
        ("fmi2GetFMUstate", |i| i.get_state(&mut FmuState::default()), ALL),
        ("fmi2DoStep", |i| i.do_step(0.0, 0.001, false), &[StepComplete]),
        ("fmi2CancelStep", |i| unsafe { (i.raw().0.cancel_step)(i.raw().1) }.into(), &[]),
        (
            "fmi2GetStatus",
            |i| {
                let mut s = 0;
                unsafe { (i.raw().0.get_status)(i.raw().1, fmi2DoStepStatus, &mut s) }.into()
            },
            STATUS,
        ),
        ("fmi2GetRealStatus", |i| i.last_successful_time().map_or_else(|s| s, |_| Status::OK), STATUS),
        ("fmi2GetBooleanStatus", |i| i.terminated().map_or_else(|s| s, |_| Status::OK), STATUS),
        ("fmi2SetFMUstate", |i| i.set_state(&FmuState::default()), ALL),
        ("fmi2FreeFMUstate", |i| i.free_state(&mut FmuState::default()), ALL),
        (
            "fmi2SerializedFMUstateSize",
            |i| i.serialize_state(&FmuState::default()).map_or_else(|s| s, |_| Status::OK),
            ALL,
        ),
        ("fmi2DeSerializeFMUstate", |i| i.deserialize_state(b"junk", &mut FmuState::default()), ALL),
        (
            "fmi2SerializeFMUstate",
            |i| {
                unsafe { (i.raw().0.serialize_fmu_state)(i.raw().1, std::ptr::null_mut(), [0i8; 4].as_mut_ptr(), 4) }
                    .into()
            },
            ALL,
        ),
        (
            "fmi2GetIntegerStatus",
            |i| {
                let mut v = 0;
                unsafe { (i.raw().0.get_integer_status)(i.raw().1, fmi2Terminated, &mut v) }.into()
            },
            STATUS,
        ),
        (
            "fmi2GetStringStatus",
            |i| {
                let mut v: fmi2String = std::ptr::null();
                unsafe { (i.raw().0.get_string_status)(i.raw().1, fmi2PendingStatus, &mut v) }.into()
            },
            STATUS,
        ),
        (
            "fmi2GetDirectionalDerivative",
            |i| {
                unsafe {
                    (i.raw().0.get_directional_derivative)(
                        i.raw().1,
                        std::ptr::null(),
                        0,
                        std::ptr::null(),
                        0,
                        std::ptr::null(),
                        std::ptr::null_mut(),
                    )
                }
                .into()
            },
            GET,
        ),
        (
            "fmi2GetRealOutputDerivatives",
            |i| {
                unsafe {
                    (i.raw().0.get_real_output_derivatives)(
                        i.raw().1,
                        std::ptr::null(),
                        0,
                        std::ptr::null(),
                        std::ptr::null_mut(),
                    )
                }
                .into()
            },
            &[StepComplete, StepFailed, Terminated, Error],
        ),
        (
            "fmi2SetRealInputDerivatives",
            |i| {
                unsafe {
                    (i.raw().0.set_real_input_derivatives)(
                        i.raw().1,
                        std::ptr::null(),
                        0,
                        std::ptr::null(),
                        std::ptr::null(),
                    )
                }
                .into()
            },
            SET,
        ),
    ]
}

#[test]
fn every_function_in_a_wrong_state_returns_error_and_says_why() {
    use St::*;
    let mut covered: Vec<&str> = calls().iter().map(|c| c.0).collect();
    covered.extend(["fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2Instantiate", "fmi2FreeInstance"]);
    covered.sort();
    let mut all = fmi::import::FUNCTION_NAMES.to_vec();
    all.sort();
    assert_eq!(covered, all, "every state-dependent function is in the matrix");
    for s in [Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error, Fatal] {
        for (name, call, allowed) in calls() {
            let mut i = in_state(s);
            let st = call(&mut i);
            if allowed.contains(&s) {
                // Allowed in this state (a parameter may still be refused as a variable).
                assert!(
                    !last_error(&i).contains("not allowed in state"),
                    "{name} in {s:?} gave {st:?}: {:?}",
                    i.messages()
                );
            } else {
                assert_eq!(st, Status::Error, "{name} in {s:?} was accepted");
                let msg = last_error(&i);
                assert!(msg.contains(name) && msg.contains("not allowed in state"), "{name} in {s:?}: message {msg:?}");
            }
        }
    }
}

#[test]
fn value_reference_and_array_checks() {
    let mut i = initialized();
    assert_eq!(i.get_real_into(&[99], &mut [0.0]), Status::Error);
    assert!(last_error(&i).contains("unknown value reference 99"), "{}", last_error(&i));
    assert_eq!(i.get_real_into(&[VR::STEPS], &mut [0.0]), Status::Error);
    assert!(last_error(&i).contains("value reference 8 (steps) is of type Integer, not Real"), "{}", last_error(&i));
    assert_eq!(i.set_integer(&[VR::X], &[1]), Status::Error);
    let (f, c) = i.raw();
    unsafe {
        assert_eq!((f.get_real)(c, std::ptr::null(), 1, [0.0].as_mut_ptr()), fmi2Error);
        assert_eq!((f.get_real)(c, [VR::X].as_ptr(), 1, std::ptr::null_mut()), fmi2Error);
        assert_eq!((f.set_real)(c, [VR::F].as_ptr(), 1, std::ptr::null()), fmi2Error);
        assert_eq!((f.get_real)(c, std::ptr::null(), 0, std::ptr::null_mut()), fmi2OK);
        assert_eq!((f.set_real)(c, std::ptr::null(), 0, std::ptr::null()), fmi2OK);
        assert_eq!((f.set_string)(c, [VR::LABEL].as_ptr(), 1, [std::ptr::null()].as_ptr()), fmi2Error);
    }
    assert!(last_error(&i).contains("fmi2SetString"));
}

#[test]
fn setters_respect_causality_variability_and_refuse_nan() {
    let mut i = new_instance();
    assert_eq!(i.set_real(&[VR::X], &[1.0]), Status::Error, "output set before init");
    assert_eq!(i.set_real(&[VR::K, VR::C], &[2.0, f64::NAN]), Status::Error);
    assert!(last_error(&i).contains("c"), "{}", last_error(&i));
    assert_eq!(i.set_real(&[VR::K], &[f64::INFINITY]), Status::Error);
    assert_eq!(i.enter_initialization_mode(), Status::OK);
    assert_eq!(i.get_real(&[VR::K]).unwrap(), vec![1.0], "a refused set changed the model");
    // The model refuses m <= 0: the earlier value of the same call is rolled back.
    assert_eq!(i.set_real(&[VR::K, VR::M], &[3.0, -1.0]), Status::Error);
    assert_eq!(i.get_real(&[VR::K, VR::M]).unwrap(), vec![1.0, 1.0]);
    assert_eq!(i.set_real(&[VR::K], &[2.0]), Status::OK);
    assert_eq!(i.exit_initialization_mode(), Status::OK);
    assert_eq!(i.set_real(&[VR::K], &[3.0]), Status::Error, "fixed parameter set after init");
    assert!(last_error(&i).contains("cannot be set after initialisation"), "{}", last_error(&i));
    assert_eq!(i.set_real(&[VR::C], &[0.2]), Status::OK, "tunable parameter");
    assert_eq!(i.set_real(&[VR::F], &[0.5]), Status::OK, "input");
    assert_eq!(i.set_integer(&[VR::MODE], &[2]), Status::OK);
    assert_eq!(i.set_real(&[VR::V], &[0.5]), Status::Error, "output");
    assert_eq!(i.get_real(&[VR::K, VR::C, VR::F]).unwrap(), vec![2.0, 0.2, 0.5]);
}

#[test]
fn booleans_strings_and_logging_switches() {
    let mut i = new_instance();
    let (f, c) = i.raw();
    assert_eq!(unsafe { (f.set_boolean)(c, [VR::FAIL_ON_STEP].as_ptr(), 1, [7].as_ptr()) }, fmi2OK);
    assert_eq!(i.enter_initialization_mode(), Status::OK);
    assert_eq!(i.get_boolean(&[VR::FAIL_ON_STEP]).unwrap(), vec![true], "7 is true");
    let mut raw = [5];
    let (f, c) = i.raw();
    assert_eq!(unsafe { (f.get_boolean)(c, [VR::FAIL_ON_STEP].as_ptr(), 1, raw.as_mut_ptr()) }, fmi2OK);
    assert_eq!(raw, [fmi2True]);
    assert_eq!(i.set_string(&[VR::LABEL], &["héllo <&>"]), Status::OK);
    let mut p: [fmi2String; 1] = [std::ptr::null()];
    let (f, c) = i.raw();
    assert_eq!(unsafe { (f.get_string)(c, [VR::LABEL].as_ptr(), 1, p.as_mut_ptr()) }, fmi2OK);
    let _ = i.get_real(&[VR::K]);
    assert_eq!(
        unsafe { std::ffi::CStr::from_ptr(p[0]) }.to_str().unwrap(),
        "héllo <&>",
        "pointer valid until the next fmi2GetString"
    );
    assert_eq!(i.set_debug_logging(true, &["logEvents", "nonsense"]), Status::Error);
    assert!(last_error(&i).contains("nonsense"));
    assert_eq!(i.set_debug_logging(true, &["logEvents"]), Status::OK);
    assert_eq!(i.set_boolean(&[VR::FAIL_ON_STEP], &[false]), Status::OK);
    i.take_messages();
    assert_eq!(i.exit_initialization_mode(), Status::OK);
    let m = i.take_messages();
    assert!(m.iter().any(|m| m.category == "logEvents" && m.message.contains("initialised")), "{m:?}");
    assert_eq!(i.do_step(0.0, 0.01, false), Status::OK);
    assert!(i.take_messages().iter().all(|m| m.category != "logPhysics"), "logPhysics is off");
    assert_eq!(i.set_debug_logging(false, &[]), Status::OK);
    assert_eq!(i.do_step(0.01, 0.01, false), Status::OK);
    assert!(i.take_messages().is_empty());
    assert_eq!(i.set_debug_logging(true, &[]), Status::OK);
    assert_eq!(i.do_step(0.02, 0.01, false), Status::OK);
    let m = i.take_messages();
    assert!(m.iter().any(|m| m.category == "logPhysics") && m.iter().all(|m| m.category != "logCalls"), "{m:?}");
    assert_eq!(i.set_debug_logging(true, &["logCalls"]), Status::OK);
    assert_eq!(i.do_step(0.03, 0.01, false), Status::OK);
    let m = i.take_messages();
    assert!(m.iter().any(|m| m.category == "logCalls" && m.message == "fmi2DoStep"), "{m:?}");
}

#[test]
fn do_step_argument_checks() {
    let mut i = new_instance();
    assert_eq!(i.setup_experiment(None, 1.0, Some(1.05)), Status::OK);
    assert_eq!(i.enter_initialization_mode(), Status::OK);
    assert_eq!(i.exit_initialization_mode(), Status::OK);
    assert_eq!(i.do_step(0.0, 0.01, false), Status::Error);
    assert!(last_error(&i).contains("differs from the FMU's time"), "{}", last_error(&i));
    assert_eq!(i.do_step(1.0, 0.0, false), Status::Error);
    assert_eq!(i.do_step(1.0, -0.01, false), Status::Error);
    assert_eq!(i.do_step(1.0, f64::NAN, false), Status::Error);
    assert_eq!(i.do_step(1.0, 0.1, false), Status::Error);
    assert!(last_error(&i).contains("stopTime"), "{}", last_error(&i));
    let mut t = 1.0;
    for _ in 0..5 {
        assert_eq!(i.do_step(t, 0.01, true), Status::OK);
        t += 0.01;
    }
    assert_eq!(i.do_step(t + 1e-12, 0.0, false), Status::Error);
    assert_eq!(i.do_step(t, 0.01, false), Status::Error, "past the stop time");
    assert_eq!(i.get_integer(&[VR::STEPS]).unwrap(), vec![5]);
    let mut s = 0;
    let (f, c) = i.raw();
    assert_eq!(unsafe { (f.get_status)(c, fmi2DoStepStatus, &mut s) }, fmi2Discard);
    let mut n = 0;
    assert_eq!(unsafe { (f.get_integer_status)(c, fmi2Terminated, &mut n) }, fmi2Discard);
    assert_eq!(unsafe { (f.get_real_status)(c, 17, &mut 0.0) }, fmi2Error);
    // Nothing asked for: nothing to do. Any derivative: not supported.
    assert_eq!(
        unsafe {
            (f.get_directional_derivative)(
                c,
                std::ptr::null(),
                0,
                std::ptr::null(),
                0,
                std::ptr::null(),
                std::ptr::null_mut(),
            )
        },
        fmi2OK
    );
    let (unknown, known, dv) = ([VR::X], [VR::F], [1.0]);
    let mut out = [0.0];
    assert_eq!(
        unsafe {
            (f.get_directional_derivative)(c, unknown.as_ptr(), 1, known.as_ptr(), 1, dv.as_ptr(), out.as_mut_ptr())
        },
        fmi2Error
    );
    assert!(last_error(&i).contains("not supported"), "{}", last_error(&i));
}

#[test]
fn terminal_event_discards_and_reports_time() {
    let mut i = new_instance();
    assert_eq!(i.set_real(&[VR::T_TERMINATE], &[0.0105]), Status::OK);
    assert_eq!(i.enter_initialization_mode(), Status::OK);
    assert_eq!(i.exit_initialization_mode(), Status::OK);
    let mut t = 0.0;
    let mut last = Status::OK;
    for _ in 0..20 {
        last = i.do_step(t, 0.001, true);
        if last != Status::OK {
            break;
        }
        t += 0.001;
    }
    assert_eq!(last, Status::Discard);
    assert!(
        i.messages().iter().any(|m| m.status == Status::Discard && m.message.contains("t_terminate")),
        "{:?}",
        i.messages()
    );
    assert!(i.terminated().unwrap());
    assert!((i.last_successful_time().unwrap() - 0.0105).abs() < 1e-15);
    assert!(i.get_real(&[VR::X]).is_ok(), "outputs readable after Discard");
    assert_eq!(i.do_step(0.0105, 0.001, true), Status::Error);
    let mut s = FmuState::default();
    assert_eq!(i.get_state(&mut s), Status::OK);
    assert_eq!(i.terminate(), Status::OK);
    assert_eq!(i.reset(), Status::OK);
    assert_eq!(i.enter_initialization_mode(), Status::OK);
}

#[test]
fn fmu_state_get_set_overwrite_and_serialize() {
    let mut i = initialized();
    for k in 0..10 {
        assert_eq!(i.do_step(k as f64 * 0.01, 0.01, false), Status::OK);
    }
    let mut s = FmuState::default();
    assert_eq!(i.get_state(&mut s), Status::OK);
    assert!(!s.0.is_null());
    let at_state = i.get_real(&[VR::X, VR::V]).unwrap();
    for k in 10..20 {
        assert_eq!(i.do_step(k as f64 * 0.01, 0.01, false), Status::OK);
    }
    let later = i.get_real(&[VR::X, VR::V]).unwrap();
    assert_eq!(i.set_state(&s), Status::OK);
    assert_eq!(i.get_real(&[VR::X, VR::V]).unwrap(), at_state);
    // Time went back too: the next step starts at 0.1.
    assert_eq!(i.do_step(0.2, 0.01, false), Status::Error);
    for k in 10..20 {
        assert_eq!(i.do_step(k as f64 * 0.01, 0.01, false), Status::OK);
    }
    assert_eq!(i.get_real(&[VR::X, VR::V]).unwrap(), later, "replay is deterministic");
    // Overwrite in place: same pointer, new content.
    let p = s.0;
    assert_eq!(i.get_state(&mut s), Status::OK);
    assert_eq!(s.0, p);
    let bytes = i.serialize_state(&s).unwrap();
    let mut s2 = FmuState::default();
    assert_eq!(i.deserialize_state(&bytes, &mut s2), Status::OK);
    assert_eq!(i.reset(), Status::OK);
    assert_eq!(i.set_state(&s2), Status::OK);
    assert_eq!(i.get_real(&[VR::X, VR::V]).unwrap(), later);
    assert_eq!(i.do_step(0.2, 0.01, false), Status::OK);
    // Serialised states move between instances.
    let mut j = new_instance();
    let mut s3 = FmuState::default();
    assert_eq!(j.deserialize_state(&bytes, &mut s3), Status::OK);
    assert_eq!(j.set_state(&s3), Status::OK);
    assert_eq!(j.get_real(&[VR::X, VR::V]).unwrap(), later);
    assert_eq!(j.set_state(&s), Status::Error, "a state of another instance");
    assert_eq!(i.free_state(&mut s), Status::OK);
    assert!(s.0.is_null());
    assert_eq!(i.free_state(&mut s), Status::OK, "NULL is ignored");
    assert_eq!(i.set_state(&FmuState(p)), Status::Error, "freed state");
    // s2 is freed with the instance.
}

fn fix_checksum(b: &mut [u8]) {
    // header: magic 8, version 4, id (4+n), guid (4+n), state version 4, payload length 8, checksum 8
    let mut pos = 12;
    for _ in 0..2 {
        let n = u32::from_le_bytes(b[pos..pos + 4].try_into().unwrap()) as usize;
        pos += 4 + n;
    }
    pos += 4 + 8;
    let sum = fmi::snapshot::fnv1a64(&[&b[..pos], &b[pos + 8..]]);
    b[pos..pos + 8].copy_from_slice(&sum.to_le_bytes());
}

#[test]
fn deserialization_rejects_bad_bytes_without_touching_the_instance() {
    let mut i = initialized();
    assert_eq!(i.do_step(0.0, 0.01, false), Status::OK);
    let mut s = FmuState::default();
    assert_eq!(i.get_state(&mut s), Status::OK);
    let good = i.serialize_state(&s).unwrap();
    let before = i.get_real(&[VR::X, VR::V]).unwrap();
    let mut out = FmuState::default();
    for cut in 0..good.len() {
        assert_eq!(i.deserialize_state(&good[..cut], &mut out), Status::Error, "truncated at {cut}");
    }
    let mut longer = good.clone();
    longer.push(0);
    assert_eq!(i.deserialize_state(&longer, &mut out), Status::Error);
    for k in 0..good.len() {
        let mut b = good.clone();
        b[k] ^= 0x5a;
        assert_eq!(i.deserialize_state(&b, &mut out), Status::Error, "flipped byte {k}");
    }
    assert!(out.0.is_null());
    // A foreign GUID with a valid checksum.
    let g = guid().as_bytes();
    let at = good.windows(g.len()).position(|w| w == g).unwrap();
    let mut b = good.clone();
    b[at + 1] = b'f';
    fix_checksum(&mut b);
    assert_eq!(i.deserialize_state(&b, &mut out), Status::Error);
    assert!(last_error(&i).contains("another FMU"), "{}", last_error(&i));
    // Another model state version with a valid checksum.
    let mut b = good.clone();
    let sv = at + g.len();
    b[sv..sv + 4].copy_from_slice(&99u32.to_le_bytes());
    fix_checksum(&mut b);
    assert_eq!(i.deserialize_state(&b, &mut out), Status::Error);
    assert!(last_error(&i).contains("model state version 99"), "{}", last_error(&i));
    // Another layer version.
    let mut b = good.clone();
    b[8..12].copy_from_slice(&2u32.to_le_bytes());
    assert_eq!(i.deserialize_state(&b, &mut out), Status::Error);
    assert!(last_error(&i).contains("layer format version 2"), "{}", last_error(&i));
    assert_eq!(i.get_real(&[VR::X, VR::V]).unwrap(), before);
    assert_eq!(i.do_step(0.01, 0.01, false), Status::OK, "instance still usable");
    assert_eq!(i.deserialize_state(&good, &mut out), Status::OK);
}

#[test]
fn a_panic_becomes_fatal_and_the_instance_stays_freeable() {
    let mut i = in_state(St::StepComplete);
    assert_eq!(i.set_debug_logging(false, &[]), Status::OK);
    let mut s = FmuState::default();
    assert_eq!(i.get_state(&mut s), Status::OK);
    assert_eq!(i.reset(), Status::OK);
    assert_eq!(i.set_boolean(&[VR::PANIC_ON_STEP], &[true]), Status::OK);
    assert_eq!(i.enter_initialization_mode(), Status::OK);
    assert_eq!(i.exit_initialization_mode(), Status::OK);
    assert_eq!(i.do_step(0.0, 0.01, false), Status::Fatal);
    let fatal: Vec<LogMessage> = i.messages().into_iter().filter(|m| m.status == Status::Fatal).collect();
    assert!(
        fatal.iter().any(|m| m.message.contains("panic_on_step is set") && m.message.contains("fmi2DoStep")),
        "{fatal:?}"
    );
    assert_eq!(i.get_real_into(&[VR::X], &mut [0.0]), Status::Error);
    assert_eq!(i.reset(), Status::Error);
    assert_eq!(i.set_state(&s), Status::Error);
    drop(i); // fmi2FreeInstance after Fatal, with a state still allocated
}

#[test]
fn model_error_moves_to_error_and_reset_recovers() {
    let mut i = in_state(St::Error);
    assert!(i.messages().is_empty());
    assert_eq!(i.get_real_into(&[VR::X], &mut [0.0]), Status::OK, "values readable in Error");
    assert_eq!(i.reset(), Status::OK);
    assert_eq!(
        i.get_boolean(&[VR::FAIL_ON_STEP]).map_err(|_| ()),
        Err(()),
        "GetBoolean is not allowed in Instantiated"
    );
    assert_eq!(i.enter_initialization_mode(), Status::OK);
    assert_eq!(i.get_boolean(&[VR::FAIL_ON_STEP]).unwrap(), vec![false], "reset restored start values");
    assert_eq!(i.exit_initialization_mode(), Status::OK);
    assert_eq!(i.do_step(0.0, 0.01, false), Status::OK);
}
