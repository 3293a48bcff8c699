use super::*;
use fmi::vars::{Causality, VarType};

struct Quiet(Vec<String>);
impl Log for Quiet {
    fn log(&mut self, _category: &str, message: &str) {
        self.0.push(message.to_string());
    }
}

fn vr(n: &str) -> u32 {
    table().vr(n)
}

const Q: [f64; 6] = [3.138164, -1.436360, 0.106832, -3.669784, 0.0, 1.376437];
const QD: [f64; 6] = [0.0, -0.955289, 0.998408, 0.127856, 0.0, -0.707675];

fn with_inputs(m: &mut ControllerFmu, q: &[f64; 6], qd: &[f64; 6]) {
    for i in 0..6 {
        m.set_real(vr(&format!("q[{}]", i + 1)), q[i]);
        m.set_real(vr(&format!("qd[{}]", i + 1)), qd[i]);
    }
}

fn taus(m: &ControllerFmu, prefix: &str) -> [f64; 6] {
    std::array::from_fn(|i| m.get_real(vr(&format!("{prefix}[{}]", i + 1))))
}

#[test]
fn table_has_the_documented_variables() {
    let t = table();
    for (i, (_, v)) in slots().iter().enumerate() {
        assert_eq!(v.vr as usize, i);
        assert!(!v.description.is_empty());
        if v.ty == VarType::Real {
            let unit = v.unit.unwrap_or_else(|| panic!("{} has no unit", v.name));
            assert!(ControllerFmu::info().units.iter().any(|u| u.name == unit), "{unit}");
        }
    }
    let kind = |n: &str| {
        let v = t.by_name(n).unwrap_or_else(|| panic!("{n} missing"));
        (v.causality, v.ty)
    };
    for n in 1..=6 {
        assert_eq!(kind(&format!("q[{n}]")), (Causality::Input, VarType::Real));
        assert_eq!(kind(&format!("qd[{n}]")), (Causality::Input, VarType::Real));
        assert_eq!(kind(&format!("tau[{n}]")), (Causality::Output, VarType::Real));
        assert_eq!(kind(&format!("tau_gc[{n}]")), (Causality::Output, VarType::Real));
        for p in ["m", "l", "c", "I"] {
            assert_eq!(kind(&format!("{p}[{n}]")), (Causality::Parameter, VarType::Real));
        }
    }
    assert_eq!(kind("phase"), (Causality::Input, VarType::Integer));
    assert_eq!(kind("step"), (Causality::Input, VarType::Integer));
    assert_eq!(kind("mode"), (Causality::Output, VarType::Integer));
    for n in ["theta_torso", "theta_swing_foot", "e_torso"] {
        assert_eq!(kind(n), (Causality::Output, VarType::Real));
    }
    for n in ["Kp4", "Kd4", "Kp6", "Kd6", "theta4d", "theta6d", "phi", "phi0", "g0"] {
        assert_eq!(kind(n), (Causality::Parameter, VarType::Real));
    }
    assert_eq!(kind("gravity_compensation"), (Causality::Parameter, VarType::Boolean));
    assert_eq!(kind("law"), (Causality::Parameter, VarType::Integer));
    assert_eq!(kind("reference"), (Causality::Parameter, VarType::Integer));
    assert_eq!(kind("C"), (Causality::Parameter, VarType::Real));
    assert_eq!(kind("distance"), (Causality::Output, VarType::Real));
    assert_eq!(kind("hinf_phases"), (Causality::Output, VarType::Integer));
    for n in ["Kp_hold", "Kd_hold", "K0", "KM"] {
        assert_eq!(kind(n), (Causality::Parameter, VarType::Real));
    }
    for n in 1..=6 {
        assert_eq!(kind(&format!("tau_ff[{n}]")), (Causality::Output, VarType::Real));
    }
    assert_eq!(kind("hold_support"), (Causality::Output, VarType::Integer));
    for (name, _, _) in controller::swing::PARAMETERS {
        assert_eq!(kind(name), (Causality::Parameter, VarType::Real));
    }
    assert_eq!(kind("start"), (Causality::Parameter, VarType::Boolean));
    for (name, _, _) in controller::start::PARAMETERS {
        assert_eq!(kind(name), (Causality::Parameter, VarType::Real));
    }
    assert_eq!(t.iter().count(), 12 + 2 + 6 + 4 + 6 + 9 + 25 + 5 + 4 + 6 + 1 + 10 + 1 + 2 + 1 + 11 + 8);
    // the hold law's rows come after every earlier one: the earlier value references stay
    assert_eq!(vr("hinf_phases"), 68);
    assert_eq!(vr("Kp_hold"), 69);
    assert_eq!(vr("hold_support"), 79);
    // the swing-leg loops' rows after those
    assert_eq!(vr("Kp_hip"), 80);
    assert_eq!(vr("knee_switch_width"), 89);
    // the toe term of the gravity compensation after those
    assert_eq!(kind("gc_toe"), (Causality::Parameter, VarType::Real));
    assert_eq!(vr("gc_toe"), 90);
    // the slope schedule after it
    assert_eq!(kind("theta4d_slope"), (Causality::Parameter, VarType::Real));
    assert_eq!((vr("theta4d_slope"), vr("hip_b_slope")), (91, 92));
    // the start mode's rows after those
    assert_eq!(vr("start"), 93);
    assert_eq!(vr("start_pull"), vr("start") + 11);
    // the torque allocation, the supervisor's hand-back and the start's settling after those
    assert_eq!(kind("qp"), (Causality::Parameter, VarType::Integer));
    assert_eq!((vr("qp"), vr("mu_c"), vr("tau_max")), (105, 106, 109));
    assert_eq!(kind("C_out"), (Causality::Parameter, VarType::Real));
    assert_eq!((vr("C_out"), vr("allocation"), vr("start_settle")), (110, 111, 112));
    assert_eq!(kind("allocation"), (Causality::Output, VarType::Integer));
    assert_eq!(kind("start_settle"), (Causality::Parameter, VarType::Integer));
    // the xml and documentation generate
    fmi::xml::try_model_description::<ControllerFmu>().unwrap();
}

#[test]
fn outputs_follow_the_current_inputs() {
    let mut m = ControllerFmu::default();
    let c = WalkingController::default();
    // before initialisation too (initial = calculated outputs)
    with_inputs(&mut m, &Q, &QD);
    assert_eq!(taus(&m, "tau"), c.torques(&Q, &QD, 1));
    m.exit_initialization(&mut Quiet(Vec::new())).unwrap();
    let expected_tau3 = 150.0 * (1.75 - (Q[0] + Q[1] + Q[2])) - 100.0 * (QD[0] + QD[1] + QD[2]);
    assert!((m.get_real(vr("tau[3]")) - expected_tau3).abs() < 1e-12);
    assert!((m.get_real(vr("theta_torso")) - (Q[0] + Q[1] + Q[2])).abs() < 1e-15);
    assert!((m.get_real(vr("e_torso")) - (1.75 - (Q[0] + Q[1] + Q[2]))).abs() < 1e-15);
    let th6 = Q[0] + Q[1] + Q[3] + Q[4] + Q[5];
    assert!((m.get_real(vr("theta_swing_foot")) - th6).abs() < 1e-15);
    // new inputs, no step in between: new outputs (direct feedthrough)
    let mut q2 = Q;
    q2[2] += 0.1;
    m.set_real(vr("q[3]"), q2[2]);
    assert!((m.get_real(vr("tau[3]")) - (expected_tau3 - 15.0)).abs() < 1e-9);
    assert_eq!(m.get_integer(vr("mode")), 1);
    // do_step accepts any h and changes nothing
    let before = taus(&m, "tau");
    for h in [1e-9, 1e-3, 10.0] {
        assert_eq!(m.do_step(0.0, h, &mut Quiet(Vec::new())).unwrap(), StepOutcome::Completed);
    }
    assert_eq!(taus(&m, "tau"), before);
}

#[test]
fn the_slope_schedule_moves_the_torso_set_point_below_phi0() {
    // on the design slope the rate changes nothing; 2 degrees below it the set point moves by
    // rate x shortfall, and the torso loop's torque with it
    let run = |phi: f64| {
        let mut m = ControllerFmu::default();
        with_inputs(&mut m, &Q, &QD);
        m.set_real(vr("theta4d_slope"), 8.0);
        m.set_real(vr("phi"), phi);
        m.exit_initialization(&mut Quiet(Vec::new())).unwrap();
        (m.get_real(vr("e_torso")), m.get_real(vr("tau[3]")) - m.get_real(vr("tau_gc[3]")))
    };
    let th3 = Q[0] + Q[1] + Q[2];
    let (e, _) = run(controller::params::THREE_DEG);
    assert!((e - (1.75 - th3)).abs() < 1e-15);
    let shortfall = -2f64.to_radians();
    let (e, tau3) = run(controller::params::THREE_DEG + shortfall);
    assert!((e - (1.75 + 8.0 * shortfall - th3)).abs() < 1e-12, "{e}");
    let expected = 150.0 * e - 100.0 * (QD[0] + QD[1] + QD[2]);
    assert!((tau3 - expected).abs() < 1e-9, "{tau3} {expected}");
}

#[test]
fn gravity_compensation_through_the_variables() {
    let mut m = ControllerFmu::default();
    with_inputs(&mut m, &Q, &QD);
    m.exit_initialization(&mut Quiet(Vec::new())).unwrap();
    assert_eq!(taus(&m, "tau_gc"), [0.0; 6], "phi == phi0");
    let mut m = ControllerFmu::default();
    with_inputs(&mut m, &Q, &QD);
    m.set_real(vr("phi"), 0.0);
    m.set_integer(vr("phase"), 2);
    m.exit_initialization(&mut Quiet(Vec::new())).unwrap();
    let gc = taus(&m, "tau_gc");
    let p = ControllerParams {
        phi: 0.0,
        model: plant::params::Params { phi: 0.0, ..plant::params::Params::walking_preset() },
        ..ControllerParams::default()
    };
    assert_eq!(gc, controller::gravity_compensation(&p, &Q, 2));
    assert!(gc[1].abs() > 1.0 && gc[0] == 0.0 && m.get_real(vr("tau[1]")) == 0.0);
    let tau = taus(&m, "tau");
    let pd = controller::pd_torques(&p, &Q, &QD);
    for i in 1..6 {
        assert!((tau[i] - pd[i] - gc[i]).abs() < 1e-12);
    }
    // phase 3: the knee is not compensated
    m.set_integer(vr("phase"), 3);
    assert_eq!(m.get_real(vr("tau_gc[5]")), 0.0);
    // a mismatched model copy changes the compensation
    m.set_integer(vr("phase"), 2);
    let mut m2 = m.clone();
    m2.set_real(vr("m[3]"), 25.0);
    assert!((m2.get_real(vr("tau_gc[3]")) - gc[2]).abs() > 1e-3);
    // switched off
    m.set_boolean(vr("gravity_compensation"), false);
    assert_eq!(taus(&m, "tau_gc"), [0.0; 6]);
    assert_eq!(taus(&m, "tau"), pd);
}

#[test]
fn getters_and_setters_round_trip_and_refuse() {
    let mut m = ControllerFmu::default();
    for (n, v) in [
        ("Kp4", 1.0),
        ("Kd4", 2.0),
        ("Kp6", 3.0),
        ("Kd6", 4.0),
        ("theta4d", 1.5),
        ("theta6d", 0.1),
        ("phi", 0.01),
        ("phi0", 0.02),
        ("m[2]", 9.0),
        ("l[3]", 0.7),
        ("c[4]", 0.1),
        ("I[5]", 0.5),
        ("g0", 9.8),
        ("q[4]", -3.0),
        ("qd[6]", 0.3),
        ("Kp_hold", 800.0),
        ("Kd_hold", 30.0),
        ("K0", -20.0),
        ("KM", 40.0),
    ] {
        m.set_real(vr(n), v);
        assert_eq!(m.get_real(vr(n)), v, "{n}");
    }
    assert_eq!(m.params().phi, 0.01);
    assert_eq!(m.params().model.phi, 0.01);
    assert_eq!((m.params().model.k0, m.params().model.km), (-20.0, 40.0));
    m.set_integer(vr("step"), 7);
    assert_eq!(m.get_integer(vr("step")), 7);
    m.set_integer(vr("phase"), 3);
    assert_eq!(m.get_integer(vr("phase")), 3);
    for ok in 1..=5 {
        m.check_value(vr("phase"), Value::Integer(ok)).unwrap();
    }
    for bad in [0, 6, -1] {
        let e = m.check_value(vr("phase"), Value::Integer(bad)).unwrap_err();
        assert!(e.message.contains("phase"));
        assert_eq!(m.get_integer(vr("phase")), 3);
    }
    m.reset().unwrap();
    assert_eq!(m.get_real(vr("Kp4")), 150.0);
    assert_eq!(m.get_integer(vr("phase")), 1);
}

#[test]
fn invalid_parameters_are_refused_naming_the_variable() {
    for (name, value) in [
        ("Kp4", -1.0),
        ("Kd6", -0.1),
        ("phi", 1.0),
        ("phi0", -0.8),
        ("m[3]", 0.0),
        ("l[2]", 0.5),
        ("c[5]", 1.0),
        ("I[6]", 0.0),
        ("g0", -9.81),
        ("Kp_hold", -1.0),
        ("Kd_hold", f64::INFINITY),
        ("K0", f64::NAN),
    ] {
        let mut m = ControllerFmu::default();
        m.set_real(vr(name), value);
        let err = m.exit_initialization(&mut Quiet(Vec::new())).unwrap_err();
        assert!(err.message.contains(name), "{name}: {}", err.message);
    }
    let mut log = Quiet(Vec::new());
    ControllerFmu::default().exit_initialization(&mut log).unwrap();
    assert!(log.0[0].contains("phi0"));
}

#[test]
fn serialised_state_round_trips() {
    let mut a = ControllerFmu::default();
    with_inputs(&mut a, &Q, &QD);
    for (n, v) in [("Kp4", 120.0), ("phi", 0.0), ("phi0", 0.06), ("m[3]", 18.0), ("g0", 9.7), ("theta4d", 1.7)] {
        a.set_real(vr(n), v);
    }
    a.set_integer(vr("phase"), 3);
    a.set_integer(vr("step"), 4);
    a.set_boolean(vr("gravity_compensation"), false);
    let mut w = Writer::new();
    a.serialize(&mut w);
    let bytes = w.into_bytes();
    let mut r = Reader::new(&bytes);
    let mut b = ControllerFmu::deserialize(&mut r).unwrap();
    r.finish().unwrap();
    for v in table().iter() {
        match v.ty {
            VarType::Real => assert_eq!(a.get_real(v.vr).to_bits(), b.get_real(v.vr).to_bits(), "{}", v.name),
            VarType::Integer => assert_eq!(a.get_integer(v.vr), b.get_integer(v.vr), "{}", v.name),
            VarType::Boolean => assert_eq!(a.get_boolean(v.vr), b.get_boolean(v.vr), "{}", v.name),
            VarType::String => {}
        }
    }
    assert_eq!(a.params(), b.params());
    b.set_boolean(vr("gravity_compensation"), true);
    assert_ne!(a.get_real(vr("tau[2]")), b.get_real(vr("tau[2]")));
    for cut in [0, 1, bytes.len() / 2, bytes.len() - 1] {
        assert!(ControllerFmu::deserialize(&mut Reader::new(&bytes[..cut])).is_err(), "accepted {cut} bytes");
    }
}

fn resources() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../resources")
}

/// A hybrid instance (law 2) on the project's resources, initialised, with the inputs `x`.
fn hybrid_at(x: &[f64; 12], step: i32) -> ControllerFmu {
    hybrid_with(x, step, ReferenceKind::default())
}

fn hybrid_with(x: &[f64; 12], step: i32, reference: ReferenceKind) -> ControllerFmu {
    let mut m = ControllerFmu::instantiate(Some(&resources())).unwrap();
    m.set_integer(vr("law"), LAW_HYBRID);
    m.set_integer(vr("reference"), reference.code());
    m.setup_experiment(None, 0.0, None).unwrap();
    m.exit_initialization(&mut Quiet(Vec::new())).unwrap();
    let (q, qd): ([f64; 6], [f64; 6]) = (std::array::from_fn(|i| x[i]), std::array::from_fn(|i| x[6 + i]));
    with_inputs(&mut m, &q, &qd);
    m.set_integer(vr("phase"), 2);
    m.set_integer(vr("step"), step);
    m
}

#[test]
fn hybrid_law_without_resources_is_refused_with_a_reason() {
    let mut m = ControllerFmu::instantiate(None).unwrap();
    m.set_integer(vr("law"), LAW_HYBRID);
    let e = m.exit_initialization(&mut Quiet(Vec::new())).unwrap_err();
    assert!(e.message.contains("resources"), "{}", e.message);
    let mut m = ControllerFmu::instantiate(Some(std::path::Path::new("/nonexistent"))).unwrap();
    m.set_integer(vr("law"), LAW_HYBRID);
    assert!(m.exit_initialization(&mut Quiet(Vec::new())).unwrap_err().message.contains("hinf_gains.json"));
    assert!(m.check_value(vr("law"), Value::Integer(4)).unwrap_err().message.contains("law must be 1"));
    assert!(m.check_value(vr("law"), Value::Integer(0)).unwrap_err().message.contains("3 (hold)"));
    assert!(m.check_value(vr("reference"), Value::Integer(0)).unwrap_err().message.contains("reference must be 1"));
    for ok in [1, 2, 3] {
        m.check_value(vr("reference"), Value::Integer(ok)).unwrap();
    }
    assert!(m.check_value(vr("reference"), Value::Integer(4)).unwrap_err().message.contains("3 (phase-indexed"));
    // Law 1 does not need them.
    let mut m = ControllerFmu::instantiate(None).unwrap();
    m.exit_initialization(&mut Quiet(Vec::new())).unwrap();
}

#[test]
fn hybrid_law_is_pd_on_the_cycle_and_h_infinity_away_from_it() {
    let x = plant::params::WALKING_GAIT_X0;
    let m = hybrid_at(&x, 0);
    assert_eq!(m.get_integer(vr("mode")), 1);
    assert!(m.get_real(vr("distance")) < 0.05);
    let c = WalkingController::default();
    let (q, qd): ([f64; 6], [f64; 6]) = (std::array::from_fn(|i| x[i]), std::array::from_fn(|i| x[6 + i]));
    assert_eq!(taus(&m, "tau"), c.torques(&q, &qd, 2));
    // Torso 0.3 rad off: outside C = 0.15, H-infinity.
    let mut far = x;
    far[2] += 0.3;
    let mut m = hybrid_at(&far, 0);
    assert_eq!(m.get_integer(vr("mode")), 2);
    assert!(m.get_real(vr("distance")) > 0.15);
    assert_eq!(m.get_integer(vr("hinf_phases")), 0, "not committed before the step");
    let tau0 = taus(&m, "tau");
    m.do_step(0.0, 1e-3, &mut Quiet(Vec::new())).unwrap();
    assert_eq!(m.get_integer(vr("hinf_phases")), 1);
    // The serialised state continues identically (the plan is rebuilt from the resources).
    let mut w = fmi::serial::Writer::new();
    m.serialize(&mut w);
    let bytes = w.into_bytes();
    let back = ControllerFmu::deserialize(&mut fmi::serial::Reader::new(&bytes)).unwrap();
    assert_eq!(taus(&back, "tau"), taus(&m, "tau"));
    assert_eq!(back.get_integer(vr("mode")), 2);
    // The default reference is indexed by the phase: at the same inputs, the same torques; the
    // time-indexed one moves on.
    assert_eq!(taus(&m, "tau"), tau0, "the phase-indexed reference depends on the state only");
    let mut t = hybrid_with(&far, 0, ReferenceKind::CycleBlend);
    let t0 = taus(&t, "tau");
    t.do_step(0.0, 1e-3, &mut Quiet(Vec::new())).unwrap();
    assert_ne!(taus(&t, "tau"), t0, "the time-indexed reference moves with time");
    // Reset keeps the resources: law 2 initialises again.
    m.reset().unwrap();
    m.set_integer(vr("law"), LAW_HYBRID);
    m.exit_initialization(&mut Quiet(Vec::new())).unwrap();
}

/// Through the instance: refused calls (an output, a phase out of range, in a call with valid
/// values before them) change nothing and say why; accepted ones write every value.
#[test]
fn the_instance_refuses_whole_calls() {
    use fmi::abi::*;
    use fmi::instance::{Instance, InstantiateArgs};
    use fmi::logging::{Logger, Sink};
    use std::sync::{Arc, Mutex};
    let log: Arc<Mutex<Vec<String>>> = Arc::default();
    let l = log.clone();
    let sink = Sink::Rust(Box::new(move |_, _, m| l.lock().unwrap().push(m.to_string())));
    let args = InstantiateArgs {
        instance_name: "c",
        fmu_type: fmi2CoSimulation,
        guid: ControllerFmu::info().guid,
        resource_location: None,
        logging_on: false,
    };
    let mut i = Instance::<ControllerFmu>::new(args, Logger::new(sink, "c", &[], false)).unwrap();
    let last = || log.lock().unwrap().last().cloned().unwrap_or_default();
    assert_eq!(i.set_real(&[vr("q[1]"), vr("tau[2]")], &[1.0, 1.0]), fmi2Error);
    assert!(last().contains("tau[2], causality Output"), "{}", last());
    assert_eq!(i.set_integer(&[vr("step"), vr("phase")], &[5, 0]), fmi2Error);
    assert!(last().contains(&format!("value reference {} (phase): phase must be 1 to 5", vr("phase"))), "{}", last());
    assert_eq!(i.set_integer(&[vr("mode")], &[2]), fmi2Error);
    assert_eq!((i.model().get_real(vr("q[1]")), i.model().get_integer(vr("step"))), (0.0, 0), "nothing written");
    assert_eq!(i.set_real(&[vr("q[1]"), vr("qd[1]")], &[1.0, 2.0]), fmi2OK);
    assert_eq!(i.set_integer(&[vr("step"), vr("phase")], &[5, 2]), fmi2OK);
    assert_eq!((i.model().get_real(vr("qd[1]")), i.model().get_integer(vr("phase"))), (2.0, 2));
    let mut tau = [0.0; 6];
    let vrs: Vec<u32> = (1..=6).map(|k| vr(&format!("tau[{k}]"))).collect();
    assert_eq!(i.enter_initialization_mode(), fmi2OK);
    assert_eq!(i.get_real(&vrs, &mut tau), fmi2OK);
    assert_eq!(tau, taus(i.model(), "tau"));
}

/// The section 4.2 start: both feet flat.
const STAND: [f64; 6] =
    [std::f64::consts::PI, -1.3, -0.6, -2.0 * (std::f64::consts::PI - 1.3), 0.0, std::f64::consts::PI - 1.3];

#[test]
fn hold_law_latches_at_the_first_step_and_holds_that_pose() {
    let mut m = ControllerFmu::default();
    m.set_integer(vr("law"), LAW_HOLD);
    let mut log = Quiet(Vec::new());
    m.exit_initialization(&mut log).unwrap();
    assert!(log.0.iter().any(|l| l.contains("hold law")), "{:?}", log.0);
    with_inputs(&mut m, &STAND, &[0.0; 6]);
    m.set_integer(vr("phase"), 3);
    // before the first step: as if latched at the current inputs, the static torques alone
    let want = HoldPose::latch(m.params(), &STAND);
    assert_eq!(want.support, controller::hold::Support::BothFlat);
    assert_eq!(taus(&m, "tau"), want.feedforward);
    assert_eq!(taus(&m, "tau_ff"), want.feedforward);
    assert_eq!(taus(&m, "tau_gc"), [0.0; 6]);
    assert_eq!(m.get_integer(vr("mode")), controller::modes::HOLD);
    assert_eq!(m.get_integer(vr("hold_support")), 1);
    assert!((want.feedforward[1] + 19.2589).abs() < 1e-4, "{:?}", want.feedforward);
    m.do_step(0.0, 1e-3, &mut log).unwrap();
    assert!(log.0.last().unwrap().contains("latched"), "{:?}", log.0);
    // after it: PD toward the latched pose (the phase does not matter)
    let mut q = STAND;
    q[2] += 0.01;
    let qd = [0.0, 0.0, 0.2, 0.0, 0.0, 0.0];
    with_inputs(&mut m, &q, &qd);
    m.set_integer(vr("phase"), 5);
    let tau = taus(&m, "tau");
    assert!((tau[2] - (want.feedforward[2] - 1000.0 * 0.01 - 50.0 * 0.2)).abs() < 1e-9, "{tau:?}");
    assert_eq!(taus(&m, "tau_ff"), want.feedforward, "the feedforward of the latched pose");
    // the latched pose is in the FMU state
    let mut w = Writer::new();
    m.serialize(&mut w);
    let back = ControllerFmu::deserialize(&mut Reader::new(&w.into_bytes())).unwrap();
    assert_eq!(taus(&back, "tau"), tau);
    let mut fresh = back.clone();
    fresh.hold = None;
    fresh.invalidate();
    assert_ne!(taus(&fresh, "tau"), tau, "without the latch the law would hold the current pose");
    // gains
    m.set_real(vr("Kp_hold"), 500.0);
    m.set_real(vr("Kd_hold"), 0.0);
    assert!((m.get_real(vr("tau[3]")) - (want.feedforward[2] - 5.0)).abs() < 1e-9);
    // fmi2Reset forgets it: the next initialisation latches again
    m.reset().unwrap();
    m.set_integer(vr("law"), LAW_HOLD);
    m.exit_initialization(&mut log).unwrap();
    with_inputs(&mut m, &q, &[0.0; 6]);
    m.do_step(0.0, 1e-3, &mut log).unwrap();
    assert_eq!(m.hold.as_ref().unwrap().pose, q);
    // another law shows no hold outputs
    let m = ControllerFmu::default();
    assert_eq!(taus(&m, "tau_ff"), [0.0; 6]);
    assert_eq!(m.get_integer(vr("hold_support")), 0);
}

#[test]
fn hold_law_off_both_feet_uses_the_gravity_torques() {
    let mut m = ControllerFmu::default();
    m.set_integer(vr("law"), LAW_HOLD);
    m.exit_initialization(&mut Quiet(Vec::new())).unwrap();
    let mut q = STAND;
    q[4] = -0.4;
    with_inputs(&mut m, &q, &[0.0; 6]);
    assert_eq!(m.get_integer(vr("hold_support")), 3);
    let model = plant::dynamics::Model::new(&m.params().model);
    let g = model.gravity_vector(&q);
    let tau = taus(&m, "tau");
    assert!((tau[1] - (g[1] - model.spring_torque(&q))).abs() < 1e-12);
    assert_eq!(tau[2..], g[2..]);
    // the spring of the model copy is the FMU's K0, KM
    m.set_real(vr("K0"), -10.0);
    assert!((m.get_real(vr("tau[2]")) - (tau[1] - 25.0)).abs() < 1e-9);
}

#[test]
fn double_support_phases_are_accepted_and_read_as_single_support() {
    // law 1: 4 as 3 (the knee uncompensated), 5 as 2
    let mut m = ControllerFmu::default();
    m.set_real(vr("phi"), 0.0);
    m.exit_initialization(&mut Quiet(Vec::new())).unwrap();
    with_inputs(&mut m, &Q, &QD);
    let at = |m: &mut ControllerFmu, phase: i32| {
        m.set_integer(vr("phase"), phase);
        (taus(m, "tau"), taus(m, "tau_gc"))
    };
    assert_eq!(at(&mut m, 4), at(&mut m, 3));
    assert_eq!(at(&mut m, 5), at(&mut m, 2));
    assert_eq!(at(&mut m, 4).1[4], 0.0);
    assert!(at(&mut m, 5).1[4].abs() > 0.01);
    assert_eq!(m.get_integer(vr("phase")), 5);
    // law 2: the supervisor starts H-infinity away from the cycle in 5 (before the knee strike),
    // not in 4 (after it)
    let x = plant::params::WALKING_GAIT_X0;
    let mut far = x;
    far[2] += 0.3;
    for (phase, mode) in [(2, 2), (5, 2), (3, 1), (4, 1)] {
        let mut m = hybrid_at(&far, 0);
        m.set_integer(vr("phase"), phase);
        assert_eq!(m.get_integer(vr("mode")), mode, "phase {phase}");
        m.do_step(0.0, 1e-3, &mut Quiet(Vec::new())).unwrap();
        assert_eq!(m.get_integer(vr("hinf_phases")), i32::from(mode == 2), "phase {phase}");
    }
    let (mut a, mut b) = (hybrid_at(&far, 0), hybrid_at(&far, 0));
    a.set_integer(vr("phase"), 5);
    assert_eq!(taus(&a, "tau"), taus(&b, "tau"), "5 is read as 2");
    a.set_integer(vr("phase"), 4);
    b.set_integer(vr("phase"), 3);
    assert_eq!(taus(&a, "tau"), taus(&b, "tau"), "4 is read as 3");
}

#[test]
fn hybrid_law_takes_the_cycle_made_with_its_parameters_and_refuses_others() {
    let r = super::load_resources(&resources()).unwrap();
    let files: Vec<&str> = r.cycles.iter().map(|(f, _)| f.as_str()).collect();
    assert_eq!(files, ["limit_cycle.json", "cycles/upright.json"]);
    // The FMU's defaults are lean-back's controller: limit_cycle.json.
    assert_eq!(r.cycle_for(&ControllerParams::default()).unwrap().0, "limit_cycle.json");
    // The upright gait's values select its cycle.
    let upright = controller::gaits::builtin("upright").unwrap();
    let mut m = ControllerFmu::instantiate(Some(&resources())).unwrap();
    m.set_integer(vr("law"), LAW_HYBRID);
    for (n, v) in upright.controller_start() {
        m.set_real(vr(&n), v);
    }
    m.setup_experiment(None, 0.0, None).unwrap();
    m.exit_initialization(&mut Quiet(Vec::new())).unwrap();
    assert_eq!(r.cycle_for(&upright.controller_params().unwrap()).unwrap().0, "cycles/upright.json");
    // Values of no cycle: refused at initialisation, naming the parameter that differs in each.
    let mut m = ControllerFmu::instantiate(Some(&resources())).unwrap();
    m.set_integer(vr("law"), LAW_HYBRID);
    m.set_real(vr("theta4d"), 1.6);
    let e = m.exit_initialization(&mut Quiet(Vec::new())).unwrap_err().message;
    assert!(e.contains("limit_cycle.json: the samples were made with theta4d = 1.75"), "{e}");
    assert!(e.contains("cycles/upright.json"), "{e}");
}
