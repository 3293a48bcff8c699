use super::state::SimRecord;
use super::*;
use fmi::vars::VarType;
use plant::hybrid::Knee;

#[test]
fn table_is_consistent_and_names_are_the_papers() {
    let t = table();
    for (i, (_, v)) in slots().iter().enumerate() {
        assert_eq!(v.vr as usize, i);
    }
    for n in 1..=6 {
        for prefix in ["q", "qd", "tau", "d", "m", "l", "c", "I", "q0", "qd0"] {
            assert!(t.by_name(&format!("{prefix}[{n}]")).is_some(), "{prefix}[{n}] missing");
        }
    }
    for name in [
        "phase", "step", "fallen", "E", "fri", "grf_t", "grf_n", "hip_y", "com_z", "K0", "KM", "phi", "g0", "mu", "tol",
    ] {
        assert!(t.by_name(name).is_some(), "{name} missing");
    }
    assert_eq!(t.by_name("phase").unwrap().ty, VarType::Integer);
    assert_eq!(t.by_name("fallen").unwrap().ty, VarType::Boolean);
}

struct Quiet(Vec<String>);
impl Log for Quiet {
    fn log(&mut self, _category: &str, message: &str) {
        self.0.push(message.to_string());
    }
}

fn started(m: &mut PlantFmu) -> Quiet {
    let mut log = Quiet(Vec::new());
    m.exit_initialization(&mut log).unwrap();
    log
}

fn trajectory(m: &mut PlantFmu, t0: f64, n: usize) -> Vec<f64> {
    let mut log = Quiet(Vec::new());
    let mut out = Vec::new();
    for k in 0..n {
        let t = t0 + k as f64 * 1e-3;
        assert_eq!(m.do_step(t, 1e-3, &mut log).unwrap(), StepOutcome::Completed);
        out.extend(
            (0..12).map(|i| {
                m.get_real(table().vr(&if i < 6 { format!("q[{}]", i + 1) } else { format!("qd[{}]", i - 5) }))
            }),
        );
    }
    out
}

#[test]
fn serialised_state_continues_bit_identically() {
    let mut a = PlantFmu::default();
    started(&mut a);
    trajectory(&mut a, 0.0, 80);
    let mut w = Writer::new();
    a.serialize(&mut w);
    let bytes = w.into_bytes();
    let mut r = Reader::new(&bytes);
    let mut b = PlantFmu::deserialize(&mut r).unwrap();
    r.finish().unwrap();
    assert_eq!(trajectory(&mut a, 0.08, 80), trajectory(&mut b, 0.08, 80));
    for cut in [0, 1, bytes.len() / 2, bytes.len() - 1] {
        assert!(PlantFmu::deserialize(&mut Reader::new(&bytes[..cut])).is_err(), "accepted {cut} bytes");
    }
}

/// A state in which every serialised field differs from the default's (and the sim's fields
/// from those of the started default).
fn changed_record() -> PlantRecord {
    let plus = |a: [f64; 6], dx: f64| a.map(|x| x + dx);
    let p = default_params();
    let (q0, qd0) = split(&WALKING_GAIT_X0);
    let sim = SimRecord {
        t: 0.75,
        q: plus(q0, 0.01),
        qd: plus(qd0, 0.02),
        contact: ContactSet::BOTH_FLAT,
        knee: Knee::Locked,
        step: 3,
        toe_y: 1.25,
        heel_y: 1.05,
        last_event_time: 0.5,
        failure: Some(Failure::Slip),
        step_size: 2.5e-4,
    };
    let collision = CollisionRecord { t: 0.25, q: plus(q0, -0.01), qd: plus(qd0, -0.02), step_length: 0.4 };
    PlantRecord {
        m: plus(p.m, 0.1),
        l: plus(p.l, 0.01),
        c: plus(p.c, 0.01),
        inertia: plus(p.inertia, 0.1),
        k0: p.k0 + 1.0,
        km: p.km + 1.0,
        phi: p.phi + 0.01,
        g0: 9.7,
        mu: p.mu + 0.1,
        fall_height: p.fall_height + 0.1,
        landing_tol: p.landing_tol + 1e-4,
        tol: 1e-8,
        q0: plus(q0, 0.03),
        qd0: plus(qd0, 0.04),
        contact0: [3, 3],
        tau: [1.0; 6],
        d: [-1.0; 6],
        sim: Some(sim),
        collision,
        arming: std::array::from_fn(|k| k as f64 * 1e-9),
        armed: true,
    }
}

#[test]
fn serialised_state_round_trips_with_every_field_changed() {
    let changed = changed_record();
    let default = PlantRecord::of(&PlantFmu::default());
    assert_eq!(changed.same_fields(&default), Vec::<&str>::new());
    let mut started_default = PlantFmu::default();
    started(&mut started_default);
    let started_sim = PlantRecord::of(&started_default).sim.unwrap();
    assert_eq!(changed.sim.as_ref().unwrap().same_fields(&started_sim), Vec::<&str>::new());
    assert_eq!(changed.collision.same_fields(&default.collision), Vec::<&str>::new());
    let mut w = Writer::new();
    changed.clone().into_model().serialize(&mut w);
    let bytes = w.into_bytes();
    let mut r = Reader::new(&bytes);
    let back = PlantFmu::deserialize(&mut r).unwrap();
    r.finish().unwrap();
    assert_eq!(PlantRecord::of(&back), changed);
    for cut in 0..bytes.len() {
        assert!(PlantFmu::deserialize(&mut Reader::new(&bytes[..cut])).is_err(), "accepted {cut} bytes");
    }
}

#[test]
fn serialised_state_refuses_bad_codes_and_non_finite_values() {
    let bytes = |r: &PlantRecord| {
        let mut w = Writer::new();
        r.write(&mut w);
        w.into_bytes()
    };
    let good = bytes(&changed_record());
    // the sim's contact code follows 4 arrays, 8 reals, 2 arrays, the 2 initial contact codes, 2
    // arrays, the flag, t, q and qd
    let foot = 4 * 52 + 8 * 8 + 2 * 52 + 8 + 2 * 52 + 1 + 8 + 2 * 52;
    assert_eq!(good[foot], ContactSet::BOTH_FLAT.0);
    for code in [0u8, 16] {
        let mut bad = good.clone();
        bad[foot] = code;
        assert_eq!(
            PlantFmu::deserialize(&mut Reader::new(&bad)).unwrap_err(),
            SerialError::Invalid(format!("contact set code {code}"))
        );
    }
    let mut bad = good.clone();
    bad[foot + 1] = 9;
    assert_eq!(PlantFmu::deserialize(&mut Reader::new(&bad)).unwrap_err(), SerialError::Invalid("knee code".into()));
    let failure = foot + 2 + 4 + 24;
    let mut bad = good.clone();
    bad[failure..failure + 4].copy_from_slice(&99i32.to_le_bytes());
    assert_eq!(
        PlantFmu::deserialize(&mut Reader::new(&bad)).unwrap_err(),
        SerialError::Invalid("failure code 99".into())
    );
    let mut nan = changed_record();
    nan.sim.as_mut().unwrap().q[2] = f64::NAN;
    assert_eq!(
        PlantFmu::deserialize(&mut Reader::new(&bytes(&nan))).unwrap_err(),
        SerialError::Invalid("non-finite state value".into())
    );
}

#[test]
fn non_physical_parameters_are_refused_naming_the_variable() {
    for (name, value) in [("m[2]", -1.0), ("l[4]", 0.0), ("I[3]", -0.1), ("mu", -1.0), ("tol", 0.0), ("q0[1]", 3.3)] {
        let mut m = PlantFmu::default();
        m.set_real(table().vr(name), value);
        let err = m.exit_initialization(&mut Quiet(Vec::new())).unwrap_err();
        assert!(err.message.contains(name), "{name}: {}", err.message);
    }
}

#[test]
fn zero_torques_fall_is_a_terminal_outcome() {
    let mut m = PlantFmu::default();
    started(&mut m);
    let mut log = Quiet(Vec::new());
    let mut t = 0.0;
    let outcome = loop {
        match m.do_step(t, 1e-2, &mut log).unwrap() {
            StepOutcome::Completed => t += 1e-2,
            o => break o,
        }
        assert!(t < 10.0, "the unactuated robot did not fall");
    };
    let StepOutcome::Terminated { time, reason } = outcome else { unreachable!() };
    assert!(time >= t && time < t + 1e-2, "{time} outside the step starting at {t}");
    assert!(!reason.is_empty());
    assert!(m.get_boolean(table().vr("fallen")));
    assert_ne!(m.get_integer(table().vr("failure")), 0);
}

#[test]
fn getters_and_setters_round_trip() {
    let mut m = PlantFmu::default();
    let vr = table().vr("K0");
    m.set_real(vr, -35.0);
    assert_eq!(m.get_real(vr), -35.0);
    // a whole call reads what the values one by one give, before and after the start
    let vrs: Vec<u32> =
        ["K0", "tau[2]", "q[1]", "qdc[2]", "E", "grf_n", "t_event", "q0[3]"].iter().map(|n| table().vr(n)).collect();
    for started_yet in [false, true] {
        if started_yet {
            m.set_reals(&[table().vr("K0"), table().vr("tau[2]")], &[-35.0, 1.5]);
            started(&mut m);
        }
        let one_by_one: Vec<f64> = vrs.iter().map(|&vr| m.get_real(vr)).collect();
        let mut at_once = vec![0.0; vrs.len()];
        m.get_reals(&vrs, &mut at_once);
        assert_eq!(at_once, one_by_one);
        assert_eq!(at_once[1], if started_yet { 1.5 } else { 0.0 });
        assert_eq!(at_once[2] != 0.0 && at_once[5] != 0.0, started_yet, "{at_once:?}");
    }
}

#[test]
fn non_finite_inputs_are_an_error_and_keep_the_state() {
    let mut m = PlantFmu::default();
    started(&mut m);
    let q_vr = table().vr("q[2]");
    let q_before = m.get_real(q_vr);
    m.set_real(table().vr("tau[3]"), f64::NAN);
    let err = m.do_step(0.0, 1e-3, &mut Quiet(Vec::new())).unwrap_err();
    assert_eq!(err.severity, fmi::model::Severity::Error);
    assert_eq!(err.message, "the integration could not proceed past t = 0 s (non-finite dynamics); the state is kept");
    assert_eq!(m.get_real(q_vr), q_before);
    assert!(!m.get_boolean(table().vr("fallen")));
}

/// The contact outputs of issue 13 on today's automaton: the stance foot's code, force and
/// centre of pressure, the other foot in the air.
#[test]
fn contact_outputs_describe_the_stance_foot_and_the_other_in_the_air() {
    // the walking gait starts on the stance toe
    let mut m = PlantFmu::default();
    started(&mut m);
    assert_eq!((int(&m, "contact[1]"), int(&m, "contact[2]")), (2, 0));
    assert_eq!(real(&m, "fn[1]"), real(&m, "grf_n"));
    assert_eq!(real(&m, "ft[1]"), real(&m, "grf_t"));
    assert!(real(&m, "fn[1]") > 0.0);
    assert_eq!(real(&m, "cop[1]"), m.params.l[0]);
    for n in ["fn[2]", "ft[2]", "cop[2]"] {
        assert_eq!(real(&m, n), 0.0, "{n}");
    }
    // a flat stance foot (the pose of the plant's flat-foot tests): the centre of pressure is the
    // FRI measured from the heel, inside the sole
    let mut m = PlantFmu::default();
    let q0 = [std::f64::consts::PI, -1.3, -0.6, -3.68, -0.3, 2.14];
    for (i, &q) in q0.iter().enumerate() {
        m.set_real(table().vr(&format!("q0[{}]", i + 1)), q);
        m.set_real(table().vr(&format!("qd0[{}]", i + 1)), 0.0);
    }
    started(&mut m);
    assert_eq!(int(&m, "phase"), 1);
    assert_eq!((int(&m, "contact[1]"), int(&m, "contact[2]")), (3, 0));
    let cop = real(&m, "cop[1]");
    assert_eq!(cop, m.params.l[0] + real(&m, "fri"));
    assert!((0.0..=m.params.l[0]).contains(&cop), "cop {cop}");
    // before the initialisation they are 0
    let m = PlantFmu::default();
    assert_eq!((int(&m, "contact[1]"), real(&m, "fn[1]"), real(&m, "cop[1]")), (0, 0.0, 0.0));
}

#[test]
fn bad_initial_contact_is_refused_naming_the_foot_and_the_distance() {
    let set_q0 = |m: &mut PlantFmu, q0: [f64; 6]| {
        for (i, &q) in q0.iter().enumerate() {
            m.set_real(table().vr(&format!("q0[{}]", i + 1)), q);
            m.set_real(table().vr(&format!("qd0[{}]", i + 1)), 0.0);
        }
    };
    let pi = std::f64::consts::PI;
    // the section 4.2 pose with the printed q4 = -3.68: the other heel 0.68 mm below the ground
    let mut m = PlantFmu::default();
    set_q0(&mut m, [pi, -1.3, -0.6, -3.68, 0.0, pi - 1.3]);
    let err = m.exit_initialization(&mut Quiet(Vec::new())).unwrap_err();
    assert_eq!(err.severity, fmi::model::Severity::Error);
    assert!(err.message.contains("other (swing) foot's heel is 6.777"), "{}", err.message);
    assert!(err.message.contains("m below the ground"), "{}", err.message);
    // the exact pose stands on both feet
    let exact = [pi, -1.3, -0.6, -2.0 * (pi - 1.3), 0.0, pi - 1.3];
    let mut m = PlantFmu::default();
    set_q0(&mut m, exact);
    started(&mut m);
    assert_eq!((int(&m, "contact[1]"), int(&m, "contact[2]"), int(&m, "phase")), (3, 3, 4));
    // a contact set the state does not satisfy: the walking gait's swing foot is in the air
    let mut m = PlantFmu::default();
    m.set_integer(table().vr("contact0[1]"), 2);
    m.set_integer(table().vr("contact0[2]"), 3);
    let err = m.exit_initialization(&mut Quiet(Vec::new())).unwrap_err();
    assert!(err.message.contains("contact0[2]"), "{}", err.message);
    assert!(err.message.contains("other heel is in the contact set but"), "{}", err.message);
    assert!(err.message.contains("m above the ground"), "{}", err.message);
    // a moving contact point, and a half-given set
    let mut m = PlantFmu::default();
    set_q0(&mut m, exact);
    m.set_real(table().vr("qd0[4]"), 0.5);
    m.set_integer(table().vr("contact0[1]"), 3);
    m.set_integer(table().vr("contact0[2]"), 3);
    let err = m.exit_initialization(&mut Quiet(Vec::new())).unwrap_err();
    assert!(err.message.contains("moves at"), "{}", err.message);
    let mut m = PlantFmu::default();
    m.set_integer(table().vr("contact0[1]"), 2);
    let err = m.exit_initialization(&mut Quiet(Vec::new())).unwrap_err();
    assert!(err.message.contains("leave both at -1"), "{}", err.message);
    // a given set may leave out a point that is on the ground: the stance foot on its toe alone
    let mut m = PlantFmu::default();
    set_q0(&mut m, exact);
    m.set_integer(table().vr("contact0[1]"), 2);
    m.set_integer(table().vr("contact0[2]"), 3);
    started(&mut m);
    assert_eq!((int(&m, "contact[1]"), int(&m, "contact[2]")), (2, 3));
}

fn real(m: &PlantFmu, name: &str) -> f64 {
    m.get_real(table().vr(name))
}

fn int(m: &PlantFmu, name: &str) -> i32 {
    m.get_integer(table().vr(name))
}

/// Model Exchange through the instance's state machine: the initial event iteration, the states and
/// derivatives (the same right-hand side as `Biped::state_derivative`, `der(q) = qd`, `der(qd)` the
/// `qdd` variables), one finite, positive event indicator per guard at the start, and a
/// co-simulation call refused in Continuous-Time Mode without changing the state.
#[test]
fn model_exchange_through_the_instance() {
    use fmi::abi::*;
    use fmi::instance::{Instance, InstantiateArgs, State};
    use fmi::logging::{Logger, Sink};
    let guid = PlantFmu::info().guid;
    let args = InstantiateArgs {
        instance_name: "me",
        fmu_type: fmi2ModelExchange,
        guid,
        resource_location: None,
        logging_on: false,
    };
    let mut inst = Instance::<PlantFmu>::new(args, Logger::new(Sink::Silent, "me", &[], false)).expect("ME instance");
    assert!(inst.is_model_exchange());
    assert_eq!(inst.setup_experiment(None, 0.0, None), fmi2OK);
    assert_eq!(inst.enter_initialization_mode(), fmi2OK);
    assert_eq!(inst.exit_initialization_mode(), fmi2OK);
    assert_eq!(inst.state(), State::EventMode);
    let mut ei = fmi2EventInfo::default();
    assert_eq!(inst.new_discrete_states(&mut ei), fmi2OK);
    assert_eq!((ei.newDiscreteStatesNeeded, ei.terminateSimulation, ei.valuesOfContinuousStatesChanged), (0, 0, 0));
    assert_eq!(inst.enter_continuous_time_mode(), fmi2OK);
    let (mut x, mut dx, mut z) = ([0.0; 12], [0.0; 12], [0.0; plant::hybrid::GUARD_COUNT]);
    assert_eq!(inst.get_continuous_states(&mut x), fmi2OK);
    assert_eq!(x, WALKING_GAIT_X0);
    assert_eq!(inst.get_derivatives(&mut dx), fmi2OK);
    let sim = inst.model().sim.as_ref().unwrap();
    assert_eq!(dx, sim.state_derivative(&[0.0; 6], &[0.0; 6]));
    assert_eq!(dx[..6], x[6..], "der(q) = qd (no coordinate held on the toe with the knee free)");
    let qdd: Vec<f64> = (1..=6).map(|i| inst.model().get_real(table().vr(&format!("qdd[{i}]")))).collect();
    assert_eq!(dx[6..], qdd[..]);
    assert_eq!(inst.get_event_indicators(&mut z), fmi2OK);
    assert!(z.iter().all(|v| v.is_finite() && *v > 0.0), "{z:?}");
    assert_eq!(PlantFmu::model_exchange().unwrap().event_indicators.len(), z.len());
    assert_eq!(inst.do_step(0.0, 1e-3, true), fmi2Error);
    assert_eq!(inst.state(), State::ContinuousTimeMode);
    x[1] += 1e-3;
    assert_eq!(inst.set_continuous_states(&x), fmi2OK);
    assert_eq!(inst.get_derivatives(&mut dx), fmi2OK);
    assert_eq!(dx[..6], x[6..]);
    assert_eq!(inst.terminate(), fmi2OK);
}
