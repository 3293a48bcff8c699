//! The layer in safe Rust, without the C ABI: state machine, setters,
//! FMU-state snapshots and their byte format, modelDescription.xml and the
//! documentation, on the oscillator test model (included by path so that
//! these tests do not depend on the test cdylib or on the plant).

#[path = "../fmi-testmodel/src/oscillator.rs"]
#[allow(dead_code)]
mod oscillator;

use fmi::abi::*;
use fmi::instance::{Instance, InstantiateArgs, State};
use fmi::logging::{Logger, Sink};
use fmi::model::CoSimModel;
use oscillator::{Oscillator, VR};
use std::sync::{Arc, Mutex};

type Log = Arc<Mutex<Vec<(fmi2Status, String, String)>>>;

fn instance() -> (Instance<Oscillator>, Log) {
    let log: Log = Arc::default();
    let l = log.clone();
    let sink = Sink::Rust(Box::new(move |s, c, m| l.lock().unwrap().push((s, c.to_string(), m.to_string()))));
    let logger = Logger::new(sink, "osc", Oscillator::LOG_CATEGORIES, false);
    let args = InstantiateArgs {
        instance_name: "osc",
        fmu_type: fmi2CoSimulation,
        guid: Oscillator::info().guid,
        resource_location: None,
        logging_on: false,
    };
    (Instance::new(args, logger).expect("instantiate"), log)
}

fn ready() -> (Instance<Oscillator>, Log) {
    let (mut i, log) = instance();
    assert_eq!(i.enter_initialization_mode(), fmi2OK);
    assert_eq!(i.exit_initialization_mode(), fmi2OK);
    (i, log)
}

#[test]
fn instantiate_checks_guid_and_type() {
    for (ty, guid, expect) in
        [(fmi2CoSimulation, "{wrong}", "GUID"), (fmi2ModelExchange, Oscillator::info().guid, "fmi2ModelExchange")]
    {
        let log: Log = Arc::default();
        let l = log.clone();
        let sink = Sink::Rust(Box::new(move |s, c, m| l.lock().unwrap().push((s, c.to_string(), m.to_string()))));
        let args =
            InstantiateArgs { instance_name: "osc", fmu_type: ty, guid, resource_location: None, logging_on: false };
        assert!(Instance::<Oscillator>::new(args, Logger::new(sink, "osc", &[], false)).is_none());
        let got = log.lock().unwrap();
        assert!(got[0].0 == fmi2Error && got[0].2.contains(expect), "{got:?}");
    }
}

#[test]
fn state_machine_happy_path_and_transitions() {
    let (mut i, _) = instance();
    assert_eq!(i.state(), State::Instantiated);
    assert_eq!(i.setup_experiment(Some(1e-6), 2.0, Some(3.0)), fmi2OK);
    assert_eq!(i.enter_initialization_mode(), fmi2OK);
    assert_eq!(i.state(), State::InitializationMode);
    assert_eq!(i.setup_experiment(None, 0.0, None), fmi2Error, "setup after enter");
    assert_eq!(i.exit_initialization_mode(), fmi2OK);
    assert_eq!(i.state(), State::StepComplete);
    assert_eq!(i.do_step(2.0, 0.5, false), fmi2OK);
    assert_eq!(i.core().time, 2.5);
    assert_eq!(i.terminate(), fmi2OK);
    assert_eq!(i.state(), State::Terminated);
    assert_eq!(i.terminate(), fmi2Error);
    assert_eq!(i.reset(), fmi2OK);
    assert_eq!(i.state(), State::Instantiated);
    assert_eq!(i.core().time, 0.0);
    assert_eq!(i.core().stop_time, None);
}

#[test]
fn setup_experiment_validates() {
    let (mut i, log) = instance();
    assert_eq!(i.setup_experiment(Some(-1.0), 0.0, None), fmi2Error);
    assert_eq!(i.setup_experiment(None, f64::NAN, None), fmi2Error);
    assert_eq!(i.setup_experiment(None, 1.0, Some(0.5)), fmi2Error);
    assert_eq!(log.lock().unwrap().len(), 3);
    assert_eq!(i.setup_experiment(None, 1.0, Some(1.0)), fmi2OK);
}

/// FMI 2.0, fmi2SetupExperiment: "if the environment tries to compute past stopTime the FMU has
/// to return fmi2Status = fmi2Error". A step ending at stopTime, or past it by rounding only
/// ([`fmi::instance::TIME_TOLERANCE`]), is allowed; without stopTimeDefined there is no limit.
#[test]
fn stop_time_is_enforced_up_to_rounding() {
    let (mut i, log) = instance();
    assert_eq!(i.setup_experiment(None, 0.0, Some(0.3)), fmi2OK);
    assert_eq!(i.enter_initialization_mode(), fmi2OK);
    assert_eq!(i.exit_initialization_mode(), fmi2OK);
    // 0.1 + 0.1 + 0.1 = 0.30000000000000004 > 0.3: rounding, accepted.
    let mut t = 0.0;
    for _ in 0..3 {
        assert_eq!(i.do_step(t, 0.1, true), fmi2OK, "t = {t}");
        t += 0.1;
    }
    assert!(t > 0.3);
    log.lock().unwrap().clear();
    assert_eq!(i.do_step(t, 1e-6, true), fmi2Error, "past stopTime by more than rounding");
    let msgs = log.lock().unwrap().clone();
    assert!(msgs.len() == 1 && msgs[0].0 == fmi2Error && msgs[0].2.contains("past stopTime"), "{msgs:?}");
    assert_eq!(i.state(), State::StepComplete, "a refused step leaves the instance as it was");
    assert_eq!(i.core().time, t);
    assert_eq!(i.terminate(), fmi2OK);

    // Exactly at stopTime in one step; then not a bit further.
    let (mut i, _) = instance();
    assert_eq!(i.setup_experiment(None, 1.0, Some(1.25)), fmi2OK);
    assert_eq!(i.enter_initialization_mode(), fmi2OK);
    assert_eq!(i.exit_initialization_mode(), fmi2OK);
    assert_eq!(i.do_step(1.0, 0.25 * (1.0 + 1e-12), true), fmi2OK, "end = stopTime (1 + 1e-12)");
    let t = i.core().time;
    assert_eq!(i.do_step(t, 1e-3, true), fmi2Error);
    assert_eq!(i.do_step(t, 2e-9 * 1.25, true), fmi2Error, "just beyond the tolerance");

    // stopTimeDefined = false: no limit (the stop time argument is meaningless).
    let (mut i, _) = ready();
    assert_eq!(i.core().stop_time, None);
    assert_eq!(i.do_step(0.0, 20.0, true), fmi2OK, "past the default experiment's stopTime of 10 s");
}

#[test]
fn time_tolerance() {
    assert!(fmi::instance::same_time(1.0, 1.0 + 1e-10));
    assert!(!fmi::instance::same_time(1.0, 1.0 + 1e-8));
    assert!(fmi::instance::same_time(1e6, 1e6 + 1e-4), "relative above 1 s");
    let (mut i, _) = ready();
    let mut t = 0.0;
    for _ in 0..1000 {
        assert_eq!(i.do_step(t, 0.001, true), fmi2OK);
        t += 0.001;
    }
    // The master's own accumulated clock differs from n * h by rounding only.
    assert_eq!(i.do_step(1000.0 * 0.001, 0.001, true), fmi2OK);
}

#[test]
fn setters_check_everything_before_writing() {
    let (mut i, log) = instance();
    assert_eq!(i.set_real(&[VR::K, 12345], &[2.0, 1.0]), fmi2Error);
    assert_eq!(i.set_real(&[VR::K, VR::MODE], &[2.0, 1.0]), fmi2Error);
    assert_eq!(i.set_real(&[VR::K, VR::C], &[2.0, f64::NEG_INFINITY]), fmi2Error);
    assert_eq!(i.set_real(&[VR::K], &[1.0, 2.0]), fmi2Error, "length mismatch");
    assert_eq!(i.model().get_real(VR::K), 1.0);
    let msgs: Vec<String> = log.lock().unwrap().iter().map(|m| m.2.clone()).collect();
    assert!(msgs[0].contains("unknown value reference 12345"), "{msgs:?}");
    assert!(msgs[1].contains("value reference 7 (mode) is of type Integer, not Real"), "{msgs:?}");
    assert!(msgs[2].contains("value reference 3 (c): -inf is not a finite number"), "{msgs:?}");
    assert_eq!(i.set_string(&[VR::LABEL], &["new"]), fmi2OK);
    assert_eq!(i.set_integer(&[VR::MODE], &[3]), fmi2OK);
}

#[test]
fn terminated_outcome_and_status_queries() {
    let (mut i, log) = instance();
    assert_eq!(i.set_real(&[VR::T_TERMINATE], &[0.25]), fmi2OK);
    assert_eq!(i.enter_initialization_mode(), fmi2OK);
    assert_eq!(i.exit_initialization_mode(), fmi2OK);
    let mut b = true;
    assert_eq!(i.get_boolean_status(fmi2Terminated, &mut b), fmi2OK);
    assert!(!b);
    assert_eq!(i.do_step(0.0, 1.0, false), fmi2Discard);
    assert_eq!(i.state(), State::StepFailed);
    assert_eq!(i.get_boolean_status(fmi2Terminated, &mut b), fmi2OK);
    assert!(b);
    let mut t = 0.0;
    assert_eq!(i.get_real_status(fmi2LastSuccessfulTime, &mut t), fmi2OK);
    assert_eq!(t, 0.25);
    assert_eq!(i.core().time, 0.25);
    assert_eq!(i.get_real_status(fmi2Terminated, &mut t), fmi2Discard, "wrong kind for the type");
    let mut s = fmi2OK;
    assert_eq!(i.get_status(fmi2DoStepStatus, &mut s), fmi2Discard);
    assert_eq!(i.get_string_status(fmi2PendingStatus), fmi2Discard);
    assert!(log.lock().unwrap().iter().any(|m| m.0 == fmi2Discard && m.2.contains("terminated at t = 0.25")));
    assert_eq!(i.terminate(), fmi2OK);
}

#[test]
fn snapshots_restore_the_state_machine_too() {
    let (mut i, _) = ready();
    assert_eq!(i.do_step(0.0, 0.1, false), fmi2OK);
    let snap = i.snapshot();
    assert_eq!(i.do_step(0.1, 0.1, false), fmi2OK);
    assert_eq!(i.terminate(), fmi2OK);
    i.restore(&snap);
    assert_eq!(i.state(), State::StepComplete);
    assert_eq!(i.core().time, 0.1);
    assert_eq!(i.do_step(0.1, 0.1, false), fmi2OK);
}

#[test]
fn fmu_state_registry() {
    let (mut i, _) = ready();
    let mut a: fmi2FMUstate = std::ptr::null_mut();
    assert_eq!(i.get_fmu_state(&mut a), fmi2OK);
    let mut b: fmi2FMUstate = std::ptr::null_mut();
    assert_eq!(i.get_fmu_state(&mut b), fmi2OK);
    assert_ne!(a, b);
    assert_eq!(i.live_fmu_states(), 2);
    let keep = a;
    assert_eq!(i.get_fmu_state(&mut a), fmi2OK);
    assert_eq!(a, keep, "overwritten in place");
    let mut junk = 0u64;
    let mut foreign = &mut junk as *mut u64 as fmi2FMUstate;
    assert_eq!(i.get_fmu_state(&mut foreign), fmi2Error);
    assert_eq!(i.set_fmu_state(foreign), fmi2Error);
    assert_eq!(i.free_fmu_state(&mut foreign), fmi2Error);
    assert_eq!(i.free_fmu_state(&mut a), fmi2OK);
    assert!(a.is_null());
    assert_eq!(i.set_fmu_state(keep), fmi2Error, "freed");
    assert_eq!(i.live_fmu_states(), 1);
    let mut n = 0usize;
    assert_eq!(i.serialized_fmu_state_size(b, &mut n), fmi2OK);
    let mut small = vec![0u8; n - 1];
    assert_eq!(i.serialize_fmu_state(b, &mut small), fmi2Error);
    let mut buf = vec![0u8; n];
    assert_eq!(i.serialize_fmu_state(b, &mut buf), fmi2OK);
    let mut c: fmi2FMUstate = std::ptr::null_mut();
    assert_eq!(i.deserialize_fmu_state(&buf, &mut c), fmi2OK);
    assert_eq!(i.live_fmu_states(), 2);
    // Dropping the instance frees the remaining states (checked by Miri-free
    // means only: no crash, no double free).
}

mod serialization {
    use super::*;
    use fmi::instance::{Core, Snapshot};
    use fmi::snapshot::{decode, encode, fnv1a64, LAYER_VERSION, MAGIC};

    fn sample() -> Snapshot<Oscillator> {
        let (mut i, _) = ready();
        assert_eq!(i.do_step(0.0, 0.05, false), fmi2OK);
        i.snapshot()
    }

    #[test]
    fn round_trip() {
        let s = sample();
        let b = encode(&s);
        assert_eq!(&b[..8], &MAGIC);
        assert_eq!(u32::from_le_bytes(b[8..12].try_into().unwrap()), LAYER_VERSION);
        let d = decode::<Oscillator>(&b).unwrap();
        assert_eq!(d.model, s.model);
        assert_eq!(d.core, s.core);
        let mut c = s.clone();
        c.core =
            Core { stop_time: Some(4.0), tolerance: Some(1e-3), terminated: true, state: State::StepFailed, ..c.core };
        assert_eq!(decode::<Oscillator>(&encode(&c)).unwrap().core, c.core);
    }

    #[test]
    fn rejects_every_truncation_and_every_flipped_byte() {
        let b = encode(&sample());
        for cut in 0..b.len() {
            assert!(decode::<Oscillator>(&b[..cut]).is_err(), "truncated at {cut}");
        }
        for k in 0..b.len() {
            for bit in [0x01u8, 0x80] {
                let mut x = b.clone();
                x[k] ^= bit;
                assert!(decode::<Oscillator>(&x).is_err(), "byte {k} bit {bit:#x}");
            }
        }
        let mut x = b.clone();
        x.extend_from_slice(&[0, 0]);
        assert!(decode::<Oscillator>(&x).unwrap_err().contains("after its payload"));
    }

    /// Re-encodes a header with other fields, with a valid checksum.
    fn forge(id: &str, guid: &str, version: u32, state_version: u32, payload: &[u8]) -> Vec<u8> {
        let mut w = fmi::serial::Writer::new();
        w.raw(&MAGIC);
        w.u32(version);
        w.str(id);
        w.str(guid);
        w.u32(state_version);
        w.u64(payload.len() as u64);
        let sum = fnv1a64(&[w.bytes(), payload]);
        w.u64(sum);
        w.raw(payload);
        w.into_bytes()
    }

    fn payload(b: &[u8]) -> Vec<u8> {
        let mut r = fmi::serial::Reader::new(b);
        r.raw(12).unwrap();
        r.str().unwrap();
        r.str().unwrap();
        r.raw(4 + 8 + 8).unwrap();
        r.raw(r.remaining()).unwrap().to_vec()
    }

    #[test]
    fn rejects_foreign_and_other_versions_with_clear_messages() {
        let b = encode(&sample());
        let p = payload(&b);
        let info = Oscillator::info();
        assert_eq!(
            forge(info.model_identifier, info.guid, LAYER_VERSION, Oscillator::STATE_VERSION, &p),
            b,
            "forge reproduces encode"
        );
        let e = decode::<Oscillator>(&forge("biped_plant", info.guid, LAYER_VERSION, Oscillator::STATE_VERSION, &p))
            .unwrap_err();
        assert!(e.contains("another FMU (biped_plant"), "{e}");
        let e = decode::<Oscillator>(&forge(
            info.model_identifier,
            "{other}",
            LAYER_VERSION,
            Oscillator::STATE_VERSION,
            &p,
        ))
        .unwrap_err();
        assert!(e.contains("another FMU") && e.contains("{other}"), "{e}");
        let e = decode::<Oscillator>(&forge(
            info.model_identifier,
            info.guid,
            LAYER_VERSION,
            Oscillator::STATE_VERSION + 1,
            &p,
        ))
        .unwrap_err();
        assert!(e.contains("model state version 4"), "{e}");
        let e = decode::<Oscillator>(&forge(
            info.model_identifier,
            info.guid,
            LAYER_VERSION + 1,
            Oscillator::STATE_VERSION,
            &p,
        ))
        .unwrap_err();
        assert!(e.contains("layer format version 2"), "{e}");
        let e = decode::<Oscillator>(b"hello world, not a state").unwrap_err();
        assert!(e.contains("bad magic"), "{e}");
        // A valid header around a payload the model refuses (trailing byte).
        let mut q = p.clone();
        q.push(1);
        let e = decode::<Oscillator>(&forge(
            info.model_identifier,
            info.guid,
            LAYER_VERSION,
            Oscillator::STATE_VERSION,
            &q,
        ))
        .unwrap_err();
        assert!(e.contains("model payload"), "{e}");
        // A valid header around an invalid state code.
        let mut q = p.clone();
        q[0] = 42;
        let e = decode::<Oscillator>(&forge(
            info.model_identifier,
            info.guid,
            LAYER_VERSION,
            Oscillator::STATE_VERSION,
            &q,
        ))
        .unwrap_err();
        assert!(e.contains("state code 42"), "{e}");
    }

    #[test]
    fn deserialize_fmu_state_leaves_the_instance_alone() {
        let (mut i, _) = ready();
        assert_eq!(i.do_step(0.0, 0.05, false), fmi2OK);
        let before = i.snapshot();
        let mut out: fmi2FMUstate = std::ptr::null_mut();
        let b = encode(&before);
        assert_eq!(i.deserialize_fmu_state(&b[..b.len() - 1], &mut out), fmi2Error);
        assert!(out.is_null());
        assert_eq!(i.snapshot().model, before.model);
        assert_eq!(i.deserialize_fmu_state(&b, &mut out), fmi2OK);
        assert_eq!(i.snapshot().model, before.model, "deserialising does not restore");
    }
}

mod xml {
    use super::*;
    use fmi::import::parse_model_description;
    use fmi::vars::{Causality, Initial};
    use quick_xml::events::Event;

    #[test]
    fn well_formed_and_complete() {
        let x = fmi::xml::model_description::<Oscillator>();
        let mut r = quick_xml::Reader::from_str(&x);
        let mut depth = 0i32;
        let mut elements = 0;
        loop {
            match r.read_event().expect("well-formed XML") {
                Event::Start(_) => {
                    depth += 1;
                    elements += 1
                }
                Event::End(_) => depth -= 1,
                Event::Empty(_) => elements += 1,
                Event::Eof => break,
                _ => {}
            }
        }
        assert_eq!(depth, 0);
        assert!(elements > 40);
        for needle in [
            "fmiVersion=\"2.0\"",
            "variableNamingConvention=\"structured\"",
            "numberOfEventIndicators=\"0\"",
            "canHandleVariableCommunicationStepSize=\"true\"",
            "canGetAndSetFMUstate=\"true\"",
            "canSerializeFMUstate=\"true\"",
            "canNotUseMemoryManagementFunctions=\"true\"",
            "canInterpolateInputs=\"false\"",
            "maxOutputDerivativeOrder=\"0\"",
            "needsExecutionTool=\"false\"",
            "<BaseUnit kg=\"1\" s=\"-2\"/>",
            "<Category name=\"logPhysics\"",
            "description=\"Damping &lt;coefficient&gt; &amp; &quot;friction&quot;\"",
            "<DefaultExperiment startTime=\"0.0\" stopTime=\"10.0\" tolerance=\"1e-6\" stepSize=\"0.001\"/>",
        ] {
            assert!(x.contains(needle), "{needle} missing in\n{x}");
        }
        assert!(!x.contains("inf") && !x.contains("NaN"));
    }

    #[test]
    fn reads_back_with_the_right_variables_and_structure() {
        let x = fmi::xml::model_description::<Oscillator>();
        let md = parse_model_description(&x).unwrap();
        assert_eq!(md.guid, Oscillator::info().guid);
        assert_eq!(md.model_identifier(), Some("fmi_testmodel"));
        let table = Oscillator::variables().as_slice();
        assert_eq!(md.variables.len(), table.len());
        for (v, t) in md.variables.iter().zip(table) {
            assert_eq!(
                (v.name.as_str(), v.vr, v.ty, v.causality, v.variability),
                (t.name.as_str(), t.vr, t.ty, t.causality, t.variability)
            );
            assert_eq!(v.description, t.description, "escaping round-trips");
            if t.causality == Causality::Input {
                assert_eq!(v.initial, None, "{}: inputs have no initial", v.name);
            }
            if t.initial == Some(Initial::Calculated) {
                assert_eq!(v.start, None, "{}: calculated has no start", v.name);
            }
        }
        // 1-based indices into ModelVariables, every output, in order.
        let outputs: Vec<usize> =
            table.iter().enumerate().filter(|(_, v)| v.causality == Causality::Output).map(|(i, _)| i + 1).collect();
        let indices = |u: &[fmi::import::Unknown]| u.iter().map(|u| u.index).collect::<Vec<_>>();
        assert_eq!(indices(&md.outputs), outputs);
        for u in &md.outputs {
            assert_eq!(md.variables[u.index - 1].causality, Causality::Output);
            assert_eq!(u.dependencies, None, "the oscillator's table declares none: every known");
        }
        assert_eq!(indices(&md.initial_unknowns), outputs, "every output is initial=calculated here");
        let start = md.variable("t_terminate").unwrap().start.as_deref().unwrap();
        assert_eq!(start.parse::<f64>().unwrap(), 1e9, "round-trips");
        assert_eq!(md.variable("panic_on_step").unwrap().start.as_deref(), Some("false"));
        assert_eq!(md.variable("label").unwrap().start.as_deref(), Some("osc"));
        assert!(md.log_categories.iter().any(|c| c == "logStatusError"));
        assert!(md.co_simulation.as_ref().unwrap().flag("canGetAndSetFMUstate"));
    }

    #[test]
    fn reals_round_trip_and_non_finite_is_refused() {
        for x in [0.1, 1.0 / 3.0, 1e-300, -2.5e17, f64::MIN_POSITIVE, 123_456_789.123_456_79] {
            assert_eq!(fmi::xml::real(x).unwrap().parse::<f64>().unwrap(), x);
        }
        assert!(fmi::xml::real(f64::INFINITY).is_err());
        assert!(fmi::xml::real(f64::NAN).is_err());
        assert_eq!(fmi::xml::escape("a<b>&\"c'\n"), "a&lt;b&gt;&amp;&quot;c&apos;&#10;");
    }

    #[test]
    fn documentation_lists_every_variable() {
        let h = fmi::docs::documentation_html::<Oscillator>();
        let m = fmi::docs::variables_markdown::<Oscillator>();
        for v in Oscillator::variables().iter() {
            assert!(h.contains(&format!("<td>{}</td>", v.name)), "{} missing", v.name);
            assert!(m.contains(&format!("| {} | {} |", v.name, v.vr)), "{} missing", v.name);
        }
        assert!(h.contains("Damping &lt;coefficient&gt; &amp; &quot;friction&quot;"));
        assert_eq!(m.lines().count(), Oscillator::variables().as_slice().len() + 2);
    }

    #[test]
    fn resource_locations() {
        use fmi::instance::resource_path;
        use std::path::PathBuf;
        assert_eq!(resource_path("file:///tmp/a%20b/res"), Some(PathBuf::from("/tmp/a b/res")));
        assert_eq!(resource_path("file://localhost/tmp/x"), Some(PathBuf::from("/tmp/x")));
        assert_eq!(resource_path("file:/tmp/x"), Some(PathBuf::from("/tmp/x")));
        assert_eq!(resource_path("/plain/path"), Some(PathBuf::from("/plain/path")));
        assert_eq!(resource_path("http://example.invalid/r"), None);
        assert_eq!(resource_path("file:///x%2"), Some(PathBuf::from("/x%2")));
    }
}
