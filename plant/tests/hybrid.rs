//! Hybrid automaton: scenarios, event timing, mode derivation, failures, API behaviour.

#![allow(clippy::needless_range_loop, clippy::type_complexity)]

use plant::dynamics::{Constraints, Model};
use plant::hybrid::*;
use plant::kinematics::BodyPoint;
use plant::multicontact::{ContactPoint, ContactSet};
use plant::params::Params;
use std::f64::consts::PI;

fn zero(_t: f64, _q: &[f64; 6], _qd: &[f64; 6]) -> ([f64; 6], [f64; 6]) {
    ([0.0; 6], [0.0; 6])
}

/// The test's PD controller (torso on tau3, swing foot on tau6).
fn pd_with(th3_d: f64, th6_d: f64) -> impl FnMut(f64, &[f64; 6], &[f64; 6]) -> ([f64; 6], [f64; 6]) {
    move |_t, q, qd| {
        let th3 = q[0] + q[1] + q[2];
        let th3d = qd[0] + qd[1] + qd[2];
        let th6 = plant::impact::wrap_pi(q[0] + q[1] + q[3] + q[4] + q[5]);
        let th6d = qd[0] + qd[1] + qd[3] + qd[4] + qd[5];
        let mut tau = [0.0; 6];
        tau[2] = 150.0 * (th3_d - th3) - 100.0 * th3d;
        tau[5] = 80.0 * (th6_d - th6) - 10.0 * th6d;
        (tau, [0.0; 6])
    }
}

const FIXED_POINT: [f64; 12] =
    [3.138164, -1.436360, 0.106832, -3.669784, 0.0, 1.376437, 0.0, -0.955289, 0.998408, 0.127856, 0.0, -0.707675];

fn split(x: &[f64; 12]) -> ([f64; 6], [f64; 6]) {
    let mut q = [0.0; 6];
    let mut qd = [0.0; 6];
    q.copy_from_slice(&x[..6]);
    qd.copy_from_slice(&x[6..]);
    (q, qd)
}

fn gait_biped() -> Biped {
    let (q0, qd0) = split(&FIXED_POINT);
    Biped::new(Params::walking_preset(), q0, qd0, 1e-10).unwrap()
}

#[test]
fn scenario_unforced_is_physical_and_fails() {
    let q0 = [PI, -1.3, -0.6, -3.68, -0.3, 2.14];
    let mut b = Biped::new(Params::default(), q0, [0.0; 6], 1e-10).unwrap();
    assert_eq!(b.phase(), 1);
    let e0 = b.energy();
    let mut t = 0.0;
    let mut impact_seen = false;
    let mut res = Ok(Advance::Reached);
    let mut max_drift: f64 = 0.0;
    while t < 5.0 {
        t += 0.005;
        res = b.advance(t, &mut zero);
        for e in b.drain_events() {
            println!("{:.9} {:?} {}", e.t, e.kind, e.message);
            if matches!(e.kind, EventKind::KneeStrike | EventKind::HeelContact | EventKind::GroundCollision) {
                impact_seen = true;
            }
        }
        if !impact_seen {
            max_drift = max_drift.max((b.energy() - e0).abs() / e0.abs());
        }
        if res.is_err() {
            break;
        }
    }
    println!("result {:?} at t = {:.9}, energy drift before the first impact {:.2e}", res, b.state.t, max_drift);
    let f = res.expect_err("the unforced robot must fail");
    assert_eq!(b.state.failure, Some(f));
    assert_eq!(b.state.last_event_time, b.state.t);
    assert!(max_drift < 1e-7, "{max_drift}");
    // the failure is located: the swing foot is on the ground (scuff) or the hip at fall height
    match f {
        Failure::Scuff => {
            let z = b.point_position(BodyPoint::SwingToe)[1].min(b.point_position(BodyPoint::SwingHeel)[1]);
            assert!(z.abs() < 1e-9, "{z}");
        }
        Failure::Fall => assert!(b.hip_position()[1] < b.params.fall_height + 1e-9),
        _ => {}
    }
    // calling again returns the failure at once, without moving
    let st = b.state.clone();
    assert_eq!(b.advance(10.0, &mut zero), Err(f));
    assert_eq!(b.state, st);
}

#[test]
fn reference_gait_one_step_report() {
    let mut b = gait_biped();
    let mut pd = pd_with(1.75, 0.0);
    println!("initial: phase {} foot {:?} knee {:?}", b.phase(), b.state.foot(), b.state.knee);
    let mut knee_t = f64::NAN;
    let mut fail = None;
    loop {
        match b.advance_to_event(5.0, &mut pd) {
            Ok(AdvanceToEvent::Event(EventKind::GroundCollision)) => break,
            Ok(AdvanceToEvent::Event(k)) => {
                if k == EventKind::KneeStrike {
                    knee_t = b.state.t;
                }
            }
            Ok(AdvanceToEvent::Reached | AdvanceToEvent::Stuck { .. }) => break,
            Err(f) => {
                fail = Some(f);
                break;
            }
        }
    }
    for e in b.drain_events() {
        println!("{:.9} {:?} {}", e.t, e.kind, e.message);
    }
    println!("failure: {fail:?}");
    println!("step time {:.6} s, knee strike {:.6} s, step length {:.6} m", b.state.t, knee_t, b.state.toe_y);
    println!("state after the collision vs the notes' fixed point:");
    let x: Vec<f64> = b.state.q.iter().chain(b.state.qd.iter()).copied().collect();
    for i in 0..12 {
        println!(
            "  x[{i:2}] = {:+.6}   fixed point {:+.6}   diff {:+.2e}",
            x[i],
            FIXED_POINT[i],
            x[i] - FIXED_POINT[i]
        );
    }
    assert!(fail.is_none());
    assert_eq!(b.state.step, 1);
    // then a few more steps
    let mut t_prev = b.state.t;
    for _ in 0..4 {
        loop {
            match b.advance_to_event(t_prev + 5.0, &mut pd) {
                Ok(AdvanceToEvent::Event(EventKind::GroundCollision))
                | Ok(AdvanceToEvent::Reached | AdvanceToEvent::Stuck { .. }) => break,
                Ok(AdvanceToEvent::Event(_)) => {}
                Err(f) => panic!("failed {f:?}"),
            }
        }
        let x: Vec<f64> = b.state.q.iter().chain(b.state.qd.iter()).copied().collect();
        let dist = x.iter().zip(FIXED_POINT.iter()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        println!("step {}: period {:.6} s, max |x - x*| = {:.3e}", b.state.step, b.state.t - t_prev, dist);
        t_prev = b.state.t;
    }
    b.drain_events();
}

/// Computed-torque input through the disturbance channel (`d`, which also acts on q1): the
/// closed loop is exactly `qdd = a` in the given mode.
fn computed(
    p: &Params,
    a: [f64; 6],
    cons: Constraints,
) -> impl FnMut(f64, &[f64; 6], &[f64; 6]) -> ([f64; 6], [f64; 6]) {
    let m = Model::new(p);
    let p = p.clone();
    move |_t, q, qd| {
        let mm = m.mass_matrix(q);
        let c = m.coriolis_matrix(q, qd);
        let g = m.gravity_vector(q);
        let mut d = [0.0; 6];
        for i in 0..6 {
            if cons.held(i) {
                continue;
            }
            let mut s = g[i];
            for j in 0..6 {
                s += mm[i][j] * a[j] + c[i][j] * qd[j];
            }
            d[i] = s;
        }
        d[1] -= p.k0 - p.km * q[1];
        ([0.0; 6], d)
    }
}

#[test]
fn knee_strike_time_is_located_exactly() {
    let p = Params::default();
    // toe phase, swing leg well clear of the ground
    let q0 = [3.0, -1.5, 0.1, -2.7, -0.3, 1.5];
    let qd0 = [0.0, 0.0, 0.0, 0.0, 0.1, 0.0];
    let mut b = Biped::new(p.clone(), q0, qd0, 1e-10).unwrap();
    assert_eq!(b.state.foot(), FootContact::Toe);
    assert_eq!(b.state.knee, Knee::Free);
    let acc = 2.0;
    let mut input = computed(&p, [0.0, 0.0, 0.0, 0.0, acc, 0.0], Constraints::NONE);
    // q5(t) = -0.3 + 0.1 t + t^2  => 0
    let exact = (-0.1 + (0.01f64 + 4.0 * 0.3 * acc / 2.0).sqrt()) / acc;
    let mut t = 0.0;
    let mut found = None;
    while t < 2.0 && found.is_none() {
        t += 0.05;
        assert_eq!(b.advance(t, &mut input), Ok(Advance::Reached));
        for e in b.drain_events() {
            if e.kind == EventKind::KneeStrike {
                found = Some(e.t);
            }
        }
    }
    let te = found.expect("knee strike");
    println!("knee strike at {te:.15}, exact {exact:.15}, error {:.2e}", te - exact);
    assert!((te - exact).abs() <= 1e-10, "{}", te - exact);
    assert_eq!(b.state.knee, Knee::Locked);
    assert_eq!(b.phase(), 3);
    assert_eq!(b.state.q[4], 0.0);
    assert_eq!(b.state.qd[4], 0.0);
}

#[test]
fn heel_contact_time_is_located_and_foot_lands() {
    let p = Params::default();
    let q0 = [PI - 0.02, -1.5, 0.1, -2.7, -0.3, 1.5];
    let qd0 = [0.05, 0.0, 0.0, 0.0, 0.0, 0.0];
    let mut b = Biped::new(p.clone(), q0, qd0, 1e-10).unwrap();
    assert_eq!(b.state.foot(), FootContact::Toe);
    let acc = 0.5;
    let mut input = computed(&p, [acc, 0.0, 0.0, 0.0, 0.0, 0.0], Constraints::NONE);
    // q1(t) = pi - 0.02 + 0.05 t + acc t^2 / 2 = pi
    let exact = (-0.05 + (0.0025f64 + 2.0 * acc * 0.02).sqrt()) / acc;
    let mut t = 0.0;
    #[allow(unused_assignments)]
    let mut te = f64::NAN;
    loop {
        t += 0.01;
        let prev = b.clone();
        assert_eq!(b.advance(t, &mut input), Ok(Advance::Reached));
        let ev = b.drain_events();
        if let Some(e) = ev.iter().find(|e| e.kind == EventKind::HeelContact) {
            println!("{:.12} {}", e.t, e.message);
            assert!((e.t - exact).abs() <= 1e-10, "{} vs {exact}", e.t);
            te = e.t;
            let _ = prev;
            break;
        }
        assert!(t < 1.0);
    }
    // re-run and stop exactly at the event: after the inelastic heel strike the heel is at rest
    let mut b2 = Biped::new(p.clone(), q0, qd0, 1e-10).unwrap();
    let mut input2 = computed(&p, [acc, 0.0, 0.0, 0.0, 0.0, 0.0], Constraints::NONE);
    assert_eq!(b2.advance_to_event(1.0, &mut input2), Ok(AdvanceToEvent::Event(EventKind::HeelContact)));
    assert_eq!(b2.state.q[0], PI);
    assert_eq!(b2.state.qd[0], 0.0);
    // the impact dissipates: kinetic energy just before vs just after
    let mut pre = Biped::new(p.clone(), q0, qd0, 1e-10).unwrap();
    assert_eq!(pre.advance(te - 1e-12, &mut input2), Ok(Advance::Reached));
    let m = Model::new(&p);
    let (k0, k1) = (m.kinetic_energy(&pre.state.q, &pre.state.qd), m.kinetic_energy(&b2.state.q, &b2.state.qd));
    println!("kinetic energy at heel strike {k0:.6} -> {k1:.6}");
    assert!(k1 < k0);
    // the foot is flat iff the flat-foot FRI is inside the foot
    let (tau, d) = input2(b2.state.t, &b2.state.q, &b2.state.qd);
    let r = b2.ground_reaction(&tau, &d);
    println!("after heel strike: foot {:?}, FRI {:.4}", b2.state.foot(), r.fri);
    assert_eq!(b2.state.foot() == FootContact::Flat, r.fri <= 0.0 && r.fri >= -p.l[0]);
    assert_eq!(b2.phase(), if b2.state.foot() == FootContact::Flat { 1 } else { 2 });
}

#[test]
fn modes_are_derived_from_the_initial_state() {
    let p = Params::default();
    let m = Model::new(&p);
    let base = [PI, -1.3, -0.6, -3.68, -0.3, 2.14];
    let z = [0.0; 6];
    let b = Biped::new(p.clone(), base, z, 1e-9).unwrap();
    assert_eq!((b.state.foot(), b.state.knee, b.phase()), (FootContact::Flat, Knee::Free, 1));
    // heel up
    let mut q = base;
    q[0] = 3.0;
    let b = Biped::new(p.clone(), q, z, 1e-9).unwrap();
    assert_eq!((b.state.foot(), b.phase()), (FootContact::Toe, 2));
    // flat angle but heel lifting
    let mut qd = z;
    qd[0] = -0.1;
    let b = Biped::new(p.clone(), base, qd, 1e-9).unwrap();
    assert_eq!(b.state.foot(), FootContact::Toe);
    // within 1e-12 of pi counts as flat
    let mut q = base;
    q[0] = PI - 5e-13;
    let b = Biped::new(p.clone(), q, z, 1e-9).unwrap();
    assert_eq!(b.state.foot(), FootContact::Flat);
    assert_eq!(b.state.q[0], PI);
    // flat, but the FRI ahead of the toe: a strong ankle spring pushing forward
    for k0 in [-40.0, -10.0, 10.0, 30.0] {
        let pk = Params { k0, ..p.clone() };
        let b = Biped::new(pk.clone(), base, z, 1e-9).unwrap();
        let mk = Model::new(&pk);
        let r = plant::contact::ground_reaction(&mk, &base, &z, &z, &z, true, false);
        let inside = r.fri <= 0.0 && r.fri >= -pk.l[0];
        println!("k0 {k0}: flat FRI {:.4} -> {:?}", r.fri, b.state.foot());
        assert_eq!(b.state.foot() == FootContact::Flat, inside);
    }
    // knee rule
    let q = [PI, -1.5, 0.0, -3.4, 0.0, 1.758];
    let mut qd = z;
    qd[4] = 0.5;
    assert_eq!(Biped::new(p.clone(), q, qd, 1e-9).unwrap().state.knee, Knee::Locked);
    qd[4] = -0.5;
    assert_eq!(Biped::new(p.clone(), q, qd, 1e-9).unwrap().state.knee, Knee::Free);
    for q4 in [-3.4, -3.3, -3.6, -3.9] {
        let mut qq = q;
        qq[3] = q4;
        let Ok(b) = Biped::new(p.clone(), qq, z, 1e-9) else { continue };
        let a = m.accel(&b.state.q, &z, &z, &z, Constraints { foot: b.state.foot() == FootContact::Flat, knee: false });
        let expect = if a.qdd[4] <= 0.0 { Knee::Free } else { Knee::Locked };
        println!("q4 {q4}: free qdd5 {:.4} -> {:?}", a.qdd[4], b.state.knee);
        assert_eq!(b.state.knee, expect);
    }
    // the reference fixed point starts in toe rotation with the knee free
    let b = gait_biped();
    assert_eq!((b.state.foot(), b.state.knee), (FootContact::Toe, Knee::Free));
}

#[test]
fn initial_state_errors_name_the_variable() {
    let p = Params::default();
    let base = [PI, -1.3, -0.6, -3.68, -0.3, 2.14];
    let z = [0.0; 6];
    let err = |q: [f64; 6], qd: [f64; 6], tol: f64| Biped::new(p.clone(), q, qd, tol).unwrap_err().name;
    let mut q = base;
    q[0] = 3.3;
    assert_eq!(err(q, z, 1e-9), "q0[1]");
    let mut q = base;
    q[4] = 0.1;
    assert_eq!(err(q, z, 1e-9), "q0[5]");
    let mut q = base;
    q[2] = f64::NAN;
    assert_eq!(err(q, z, 1e-9), "q0[3]");
    let mut qd = z;
    qd[3] = f64::INFINITY;
    assert_eq!(err(base, qd, 1e-9), "qd0[4]");
    assert_eq!(err(base, z, 0.0), "tol");
    assert_eq!(err(base, z, f64::NAN), "tol");
    // swing foot below the ground
    let mut q = base;
    q[3] = -3.4;
    let e = Biped::new(p.clone(), q, z, 1e-9).unwrap_err();
    assert_eq!(e.name, "q0");
    assert!(e.message.contains("swing"), "{}", e.message);
    // stance leg pointing into the ground
    let mut q = base;
    q[1] = -PI - 0.5;
    let e = Biped::new(p.clone(), q, z, 1e-9).unwrap_err();
    assert!(e.message.contains("hip"), "{}", e.message);
    // parameters
    let mut pp = p.clone();
    pp.m[2] = 0.0;
    assert_eq!(Biped::new(pp, base, z, 1e-9).unwrap_err().name, "m[3]");
    let mut pp = p.clone();
    pp.mu = f64::NAN;
    assert_eq!(Biped::new(pp, base, z, 1e-9).unwrap_err().name, "mu");
}

#[test]
fn codes_round_trip() {
    for f in Failure::ALL {
        assert_eq!(Failure::from_code(f.code()), Some(f));
        assert!((1..=7).contains(&f.code()));
        assert!(!f.describe().is_empty());
    }
    assert_eq!(Failure::from_code(0), None);
    assert_eq!(Failure::from_code(8), None);
    for c in [FootContact::Flat, FootContact::Toe] {
        assert_eq!(FootContact::from_code(c.code()), Some(c));
    }
    for k in [Knee::Free, Knee::Locked] {
        assert_eq!(Knee::from_code(k.code()), Some(k));
    }
    assert_eq!(Knee::from_code(2), None);
}

#[test]
fn nan_inputs_do_not_crash_and_keep_the_state() {
    let mut b = gait_biped();
    let st = b.state.clone();
    let mut bad = |_t: f64, _q: &[f64; 6], _qd: &[f64; 6]| ([0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0], [0.0; 6]);
    let r = b.advance(0.1, &mut bad);
    assert_eq!(r, Ok(Advance::Stuck { t: 0.0, reason: StuckReason::NonFiniteDynamics }));
    assert!(b.state.q.iter().chain(b.state.qd.iter()).all(|v| v.is_finite()));
    assert_eq!(b.state, st);
    // NaN t_end: nothing happens
    let mut pd = pd_with(1.75, 0.0);
    assert_eq!(b.advance(f64::NAN, &mut pd), Ok(Advance::Stuck { t: 0.0, reason: StuckReason::NonFiniteEndTime }));
    assert_eq!(b.state, st);
    // and it still works afterwards
    assert_eq!(b.advance(0.1, &mut pd), Ok(Advance::Reached));
    assert_eq!(b.state.t, 0.1);
}

#[test]
fn nan_inputs_on_the_way_give_the_stuck_outcome() {
    // inputs that turn NaN inside the communication step: the step size underflows, and the state
    // is kept at the last good time, before t_end
    let mut pd = pd_with(1.75, 0.0);
    let mut pd_then_nan = pd_with(1.75, 0.0);
    let mut bad = |t: f64, q: &[f64; 6], qd: &[f64; 6]| {
        let (mut tau, d) = pd_then_nan(t, q, qd);
        if t > 0.05 {
            tau[2] = f64::NAN;
        }
        (tau, d)
    };
    for stop_at_events in [false, true] {
        let mut b = gait_biped();
        let (t, reason) = if stop_at_events {
            match b.advance_to_event(0.1, &mut bad) {
                Ok(AdvanceToEvent::Stuck { t, reason }) => (t, reason),
                r => panic!("{r:?}"),
            }
        } else {
            match b.advance(0.1, &mut bad) {
                Ok(Advance::Stuck { t, reason }) => (t, reason),
                r => panic!("{r:?}"),
            }
        };
        println!("stuck at t = {t} ({reason:?}: {})", reason.describe());
        assert_eq!(reason, StuckReason::StepTooSmall);
        assert_eq!(t, b.state.t);
        assert!(b.state.t > 0.0 && b.state.t <= 0.05 && b.state.t < 0.1, "{}", b.state.t);
        assert!(b.state.q.iter().chain(b.state.qd.iter()).all(|v| v.is_finite()));
        assert_eq!(b.state.failure, None);
        // the same call again stays where it is
        let st = b.state.clone();
        assert_eq!(b.advance(0.1, &mut bad), Ok(Advance::Stuck { t, reason: StuckReason::StepTooSmall }));
        assert_eq!(b.state, st);
        // and good inputs continue from the kept state
        assert_eq!(b.advance(0.1, &mut pd), Ok(Advance::Reached));
        assert_eq!(b.state.t, 0.1);
    }
}

#[test]
fn degenerate_calls_of_advance_do_nothing() {
    let mut pd = pd_with(1.75, 0.0);
    let mut b = gait_biped();
    assert_eq!(b.advance(0.1, &mut pd), Ok(Advance::Reached));
    let st = b.state.clone();
    // t_end at or before the current time: already reached
    assert_eq!(b.advance(0.1, &mut pd), Ok(Advance::Reached));
    assert_eq!(b.advance(0.05, &mut pd), Ok(Advance::Reached));
    assert_eq!(b.advance_to_event(0.05, &mut pd), Ok(AdvanceToEvent::Reached));
    assert_eq!(b.state, st);
    // non-finite t_end
    for t_end in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(b.advance(t_end, &mut pd), Ok(Advance::Stuck { t: 0.1, reason: StuckReason::NonFiniteEndTime }));
        assert_eq!(
            b.advance_to_event(t_end, &mut pd),
            Ok(AdvanceToEvent::Stuck { t: 0.1, reason: StuckReason::NonFiniteEndTime })
        );
        assert_eq!(b.state, st);
    }
    // parameters changed to invalid values
    let good = b.params.clone();
    b.params.mu = f64::NAN;
    assert_eq!(b.advance(0.2, &mut pd), Ok(Advance::Stuck { t: 0.1, reason: StuckReason::InvalidParams }));
    assert_eq!(b.state, st);
    b.params = good;
    // a non-finite state set from outside
    let mut c = b.clone();
    c.state.qd[2] = f64::NAN;
    assert_eq!(c.advance(0.2, &mut pd), Ok(Advance::Stuck { t: 0.1, reason: StuckReason::NonFiniteState }));
    assert!(c.state.qd[2].is_nan());
    // and the untouched one continues
    assert_eq!(b.advance(0.2, &mut pd), Ok(Advance::Reached));
    assert_eq!(b.state.t, 0.2);
}

#[test]
fn communication_steps_do_not_change_the_solution() {
    let mut pd = pd_with(1.75, 0.0);
    let mut a = gait_biped();
    assert_eq!(a.advance(0.6, &mut pd), Ok(Advance::Reached));
    let mut b = gait_biped();
    let mut t = 0.0;
    for _ in 0..600 {
        t += 0.001;
        assert_eq!(b.advance(t, &mut pd), Ok(Advance::Reached));
        assert_eq!(b.state.t, t); // ends exactly at t_end
    }
    let d = (0..6)
        .map(|i| (a.state.q[i] - b.state.q[i]).abs().max((a.state.qd[i] - b.state.qd[i]).abs()))
        .fold(0.0, f64::max);
    println!("1 call vs 600 calls: max state difference {d:.2e}");
    assert!(d < 1e-7, "{d}");
    assert_eq!(a.state.t, 0.6);
}

#[test]
fn world_positions_are_continuous_across_the_collision() {
    let mut b = gait_biped();
    let mut pd = pd_with(1.75, 0.0);
    loop {
        let before = b.clone();
        match b.advance_to_event(3.0, &mut pd).unwrap() {
            AdvanceToEvent::Event(EventKind::GroundCollision) => {
                // re-run the last segment and compare just before / just after
                let hip_b = {
                    let mut c = before.clone();
                    assert_eq!(c.advance(b.state.t - 1e-9, &mut pd), Ok(Advance::Reached));
                    c.hip_position()
                };
                let hip_a = b.hip_position();
                assert!(
                    (hip_a[0] - hip_b[0]).abs() < 1e-8 && (hip_a[1] - hip_b[1]).abs() < 1e-8,
                    "{hip_a:?} {hip_b:?}"
                );
                let com_b = {
                    let mut c = before.clone();
                    assert_eq!(c.advance(b.state.t - 1e-9, &mut pd), Ok(Advance::Reached));
                    (c.com_position(), c.energy())
                };
                let com_a = b.com_position();
                assert!((com_a[0] - com_b.0[0]).abs() < 1e-3 && (com_a[1] - com_b.0[1]).abs() < 1e-3);
                assert!(b.state.toe_y > 0.3 && b.state.toe_y < 0.6);
                assert_eq!(b.state.step, 1);
                assert_eq!(b.state.last_event_time, b.state.t);
                assert_eq!(b.state.q[4], 0.0);
                assert_eq!(b.state.qd[4], 0.0);
                assert_eq!(b.state.qd[0], 0.0);
                break;
            }
            AdvanceToEvent::Event(_) => {}
            AdvanceToEvent::Reached | AdvanceToEvent::Stuck { .. } => panic!("no collision"),
        }
    }
    let ev = b.drain_events();
    assert!(ev.iter().any(|e| e.kind == EventKind::GroundCollision));
    assert!(b.drain_events().is_empty());
}

#[test]
fn failures_are_detected() {
    // slip: no friction
    let mut p = Params::walking_preset();
    p.mu = 0.01;
    let (q0, qd0) = split(&FIXED_POINT);
    let mut b = Biped::new(p, q0, qd0, 1e-10).unwrap();
    let mut pd = pd_with(1.75, 0.0);
    assert_eq!(b.advance(1.0, &mut pd), Err(Failure::Slip));
    // heel-first contact: swing foot controlled heel-down
    let mut b = gait_biped();
    let mut pd_heel = pd_with(1.75, 0.25);
    let r = b.advance(3.0, &mut pd_heel);
    println!("heel-down swing foot: {r:?} at {:.4}", b.state.t);
    assert!(matches!(r, Err(Failure::HeelFirstContact) | Err(Failure::Scuff)));
    // heel rotation (a failure of the single-support automaton, now a domain): the spring pulls the
    // stance leg back hard with a flat foot; the toe lifts and the foot rotates about its heel, which
    // stays where it was on the ground
    let p = Params { k0: -80.0, ..Params::default() };
    let base = [PI, -1.3, -0.6, -3.68, -0.3, 2.14];
    let mut b = Biped::new(p, base, [0.0; 6], 1e-10).unwrap();
    let heel0 = b.point_position(BodyPoint::StanceHeel);
    // the flat-foot forces at the start put the FRI behind the heel: the foot stands on its heel
    assert_eq!(b.contact_set(), ContactSet::of(&[ContactPoint::StanceHeel]));
    let t_lift = b.state.t;
    while b.contact_set() == ContactSet::of(&[ContactPoint::StanceHeel]) && b.state.failure.is_none() {
        let t = b.state.t + 1e-3;
        if !matches!(b.advance_to_event(t, &mut zero), Ok(AdvanceToEvent::Reached)) {
            break;
        }
        let heel = b.point_position(BodyPoint::StanceHeel);
        assert!((heel[0] - heel0[0]).abs() < 1e-12 && heel[1].abs() < 1e-12, "{heel:?} {heel0:?}");
        assert!(b.point_position(BodyPoint::StanceToe)[1] > 0.0);
    }
    let t_end = b.state.t;
    println!("on the heel from {t_lift:.6} s to {t_end:.6} s: {:?}", b.drain_events().last());
    assert!(b.state.t > t_lift + 1e-3);
    // unforced reference state: the torso falls
    let mut b = gait_biped();
    let r = b.advance(5.0, &mut zero);
    println!("reference state, no control: {r:?} at {:.4}", b.state.t);
    assert!(r.is_err());
    for e in b.drain_events() {
        println!("  {:.6} {:?} {}", e.t, e.kind, e.message);
    }
    // fall: computed torque rotates the stance leg backwards, q2(t) = -1.5 + t^2, everything else
    // frozen; the hip reaches fall_height = 0.4 m at a known time
    let p = Params::default();
    let q0 = [3.0, -1.5, 0.1, -2.7, -0.3, 1.5];
    let mut b = Biped::new(p.clone(), q0, [0.0; 6], 1e-10).unwrap();
    let mut input = computed(&p, [0.0, 2.0, 0.0, 0.0, 0.0, 0.0], Constraints::NONE);
    let r = b.advance(5.0, &mut input);
    // 0.1 sin(3) + 0.8 sin(1.5 + t^2) = 0.4 with 1.5 + t^2 in (pi/2, pi)
    let th2 = PI - ((0.4 - 0.1 * 3.0f64.sin()) / 0.8).asin();
    let exact = (th2 - 1.5).sqrt();
    println!("computed fall: {r:?} at {:.12} (exact {exact:.12})", b.state.t);
    assert_eq!(r, Err(Failure::Fall));
    assert!((b.state.t - exact).abs() < 1e-9);
    assert!((b.hip_position()[1] - 0.4).abs() < 1e-9);
}

#[test]
fn collision_energy_balance_with_consistent_leg_parameters() {
    // with c2, I2 equal to the combined swing leg's, the world-frame energy changes at the
    // collision only by the impact's kinetic loss and the jump of the stance-ankle spring potential
    let mut p = Params::walking_preset();
    p.c[1] = (p.m[3] * p.c[3] + p.m[4] * (p.l[3] + p.c[4])) / (p.m[3] + p.m[4]);
    p.inertia[1] =
        p.inertia[3] + p.m[3] * (p.c[3] - p.c[1]).powi(2) + p.inertia[4] + p.m[4] * (p.l[3] + p.c[4] - p.c[1]).powi(2);
    let (q0, qd0) = split(&FIXED_POINT);
    let mut b = Biped::new(p.clone(), q0, qd0, 1e-10).unwrap();
    let mut pd = pd_with(1.75, 0.0);
    let m = Model::new(&p);
    loop {
        let before = b.clone();
        match b.advance_to_event(3.0, &mut pd).unwrap() {
            AdvanceToEvent::Event(EventKind::GroundCollision) => {
                let mut c = before.clone();
                // state at the collision time, before the impact (advance to just before and
                // extrapolate nothing: the event time is within 1e-12 s of the located root)
                let ev = b.drain_events();
                let te = ev.last().unwrap().t;
                assert_eq!(c.advance(te - 1e-12, &mut pd), Ok(Advance::Reached));
                let (q, qd) = (c.state.q, c.state.qd);
                let col = plant::impact::ground_collision(&m, &q, &qd).unwrap();
                let dke = col.kinetic_after - col.kinetic_before;
                let dvs = m.spring_potential(&b.state.q) - m.spring_potential(&q);
                let de = b.energy() - c.energy();
                println!("dE {de:.9} = dKE {dke:.9} + dVs {dvs:.9} (residual {:.2e})", de - dke - dvs);
                assert!(dke < 0.0);
                assert!((de - dke - dvs).abs() < 1e-6, "{}", de - dke - dvs);
                break;
            }
            AdvanceToEvent::Event(_) => {}
            AdvanceToEvent::Reached | AdvanceToEvent::Stuck { .. } => panic!("no collision"),
        }
    }
}

#[test]
fn event_times_converge_with_the_tolerance() {
    let run = |tol: f64| {
        let (q0, qd0) = split(&FIXED_POINT);
        let mut b = Biped::new(Params::walking_preset(), q0, qd0, tol).unwrap();
        let mut pd = pd_with(1.75, 0.0);
        let (mut tk, mut tc) = (f64::NAN, f64::NAN);
        loop {
            match b.advance_to_event(3.0, &mut pd) {
                Ok(AdvanceToEvent::Event(EventKind::KneeStrike)) => tk = b.state.t,
                Ok(AdvanceToEvent::Event(EventKind::GroundCollision)) => {
                    tc = b.state.t;
                    break;
                }
                Ok(AdvanceToEvent::Event(_)) => {}
                _ => break,
            }
        }
        (tk, tc, b.state.q, b.state.qd)
    };
    let (tk_ref, tc_ref, q_ref, _) = run(1e-13);
    for tol in [1e-8, 1e-9, 1e-10, 1e-11] {
        let (tk, tc, q, _) = run(tol);
        let dq = (0..6).map(|i| (q[i] - q_ref[i]).abs()).fold(0.0, f64::max);
        println!(
            "tol {tol:.0e}: knee strike {tk:.12} ({:+.1e}), collision {tc:.12} ({:+.1e}), |dq| {dq:.1e}",
            tk - tk_ref,
            tc - tc_ref
        );
        if tol <= 1e-10 {
            assert!((tk - tk_ref).abs() < 1e-10 && (tc - tc_ref).abs() < 1e-10);
        }
        assert!((tk - tk_ref).abs() < 1e3 * tol && (tc - tc_ref).abs() < 1e3 * tol);
    }
}

#[test]
fn restore_continues_bit_exactly() {
    let mut pd = pd_with(1.75, 0.0);
    let mut a = gait_biped();
    assert_eq!(a.advance(0.5, &mut pd), Ok(Advance::Reached));
    let saved = (a.params.clone(), a.tol, a.state.clone(), a.step_size_hint());
    assert!(saved.3 > 0.0);
    let mut b = Biped::restore(saved.0, saved.1, saved.2, saved.3);
    assert_eq!(a.advance(1.5, &mut pd), Ok(Advance::Reached));
    assert_eq!(b.advance(1.5, &mut pd), Ok(Advance::Reached));
    assert_eq!(a.state, b.state);
    assert_eq!(a.state.step, 1);
}

#[test]
fn initial_knee_strike_is_applied() {
    let p = Params::default();
    let q = [PI, -1.5, 0.0, -3.4, 0.0, 1.758];
    let qd = [0.0, 0.0, 0.0, 0.0, 0.8, 0.0];
    let mut b = Biped::new(p, q, qd, 1e-9).unwrap();
    for e in b.clone().drain_events() {
        println!("{:?} {}", e.kind, e.message);
    }
    assert_eq!(b.state.failure, None);
    assert_eq!(b.state.knee, Knee::Locked);
    assert_eq!(b.state.qd[4], 0.0);
    let ev = b.drain_events();
    assert_eq!(ev.len(), 1);
    assert_eq!(ev[0].kind, EventKind::KneeStrike);
    assert_eq!(ev[0].t, 0.0);
}

#[test]
fn knee_strike_with_flat_foot_is_consistent() {
    // flat foot, knee extended by a knee torque (plus a stance-ankle torque that keeps the FRI
    // inside); the impact keeps the foot flat (qd1 = 0) or lifts the heel (toe phase, qd1 < 0)
    // consistently with the sign of the foot impulse
    let p = Params::default();
    let m = Model::new(&p);
    let mut strikes = 0;
    for q4 in [-3.3, -3.5, -3.7] {
        for tau5 in [5.0, 15.0, 40.0] {
            let q0 = [PI, -1.5, 0.0, q4, -0.4, 0.4 - (PI - 1.5 + q4)];
            let Ok(mut b) = Biped::new(p.clone(), q0, [0.0; 6], 1e-10) else { continue };
            let mut input = move |_t: f64, q: &[f64; 6], qd: &[f64; 6]| {
                let mut tau = [0.0; 6];
                tau[1] = 60.0 * (-1.5 - q[1]) - 20.0 * qd[1];
                tau[2] = 100.0 * (0.0 - q[2]) - 20.0 * qd[2];
                tau[3] = 100.0 * (q4 - q[3]) - 20.0 * qd[3];
                tau[4] = tau5;
                (tau, [0.0; 6])
            };
            let mut res = None;
            for _ in 0..5 {
                let before = b.clone();
                match b.advance_to_event(2.0, &mut input) {
                    Ok(AdvanceToEvent::Event(EventKind::KneeStrike)) => {
                        res = Some(before);
                        break;
                    }
                    Ok(AdvanceToEvent::Event(_)) => {}
                    _ => break,
                }
            }
            let Some(before) = res else { continue };
            let te = b.state.t;
            let mut pre = before.clone();
            assert_eq!(pre.advance(te - 1e-12, &mut input), Ok(Advance::Reached));
            let flat_before = pre.state.foot() == FootContact::Flat;
            println!(
                "q4 {q4}, tau5 {tau5}: knee strike at {te:.6}, foot {:?} -> {:?}, qd1 {:.3e}",
                pre.state.foot(),
                b.state.foot(),
                b.state.qd[0]
            );
            for e in b.drain_events() {
                println!("   {}", e.message);
            }
            if !flat_before {
                continue;
            }
            strikes += 1;
            let mut q = pre.state.q;
            q[4] = 0.0;
            let held = plant::impact::knee_strike(&m, &q, &pre.state.qd, true).unwrap();
            assert_eq!(b.state.knee, Knee::Locked);
            if held.impulse[0] <= 0.0 {
                assert_eq!(b.state.foot(), FootContact::Flat);
                assert_eq!(b.state.qd[0], 0.0);
            } else {
                assert_eq!(b.state.foot(), FootContact::Toe);
                assert!(b.state.qd[0] < 0.0);
            }
            assert!(m.kinetic_energy(&b.state.q, &b.state.qd) < m.kinetic_energy(&pre.state.q, &pre.state.qd));
        }
    }
    assert!(strikes > 0, "no flat-foot knee strike reproduced");
}

#[test]
fn infeasible_ground_collision_is_reported() {
    // search a knee-locked state with the swing toe on the ground ahead, moving down, whose impact
    // would pull the old stance toe into the ground
    let p = Params { mu: 100.0, ..Params::default() };
    let m = Model::new(&p);
    let mut seed = 12345u64;
    let mut rnd = |a: f64, b: f64| {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        a + (b - a) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
    };
    let mut tested = 0;
    for _ in 0..20000 {
        let th2 = rnd(1.1, 1.5);
        let th4 = rnd(-1.5, -1.2);
        let q1 = rnd(2.9, PI - 0.01);
        let mut q = [q1, th2 - q1, rnd(-0.3, 0.3), th4 - th2, 0.0, 0.0];
        let ankle = plant::kinematics::position(&p, &q, BodyPoint::SwingHeel);
        if !(ankle[1] > 0.0 && ankle[1] < 0.09) {
            continue;
        }
        let th6 = -(ankle[1] / p.l[5]).asin();
        q[5] = th6 - th4;
        let mut qd = [rnd(-1.0, 0.0), rnd(-2.0, 2.0), rnd(-2.0, 2.0), rnd(-2.0, 2.0), 0.0, rnd(-2.0, 2.0)];
        qd[0] = qd[0].min(0.0);
        let vt = plant::kinematics::velocity(&p, &q, &qd, BodyPoint::SwingToe);
        if vt[1] >= -0.05 {
            continue;
        }
        let Some(c) = plant::impact::ground_collision(&m, &q, &qd) else { continue };
        if c.old_toe_vz > -1e-3 && c.impulse[1] > 0.0 {
            continue;
        }
        let Ok(mut b) = Biped::new(p.clone(), q, qd, 1e-10) else { continue };
        b.state.knee = Knee::Locked;
        let r = b.advance(0.01, &mut zero);
        tested += 1;
        if r == Err(Failure::ImpactInfeasible) {
            let ev = b.drain_events();
            println!("{}", ev.last().unwrap().message);
            assert_eq!(b.state.t, 0.0);
            return;
        }
    }
    panic!("no infeasible impact reproduced ({tested} candidates)");
}

#[test]
fn held_inputs_over_1ms_steps_converge_with_the_tolerance() {
    // the FMU's semantics: inputs from the state at each communication point, held for 1 ms; most
    // steps are then taken by the short-step RK4(3) pair, event steps by Dormand-Prince
    let run = |tol: f64| {
        let (q0, qd0) = split(&FIXED_POINT);
        let mut b = Biped::new(Params::walking_preset(), q0, qd0, tol).unwrap();
        let mut pd = pd_with(1.75, 0.0);
        let (mut tk, mut tc) = (f64::NAN, f64::NAN);
        for k in 1..=1300 {
            let (tau, d) = pd(0.0, &b.state.q, &b.state.qd);
            assert_eq!(b.advance(k as f64 * 1e-3, &mut |_, _, _| (tau, d)), Ok(Advance::Reached));
            for e in b.drain_events() {
                match e.kind {
                    EventKind::KneeStrike => tk = e.t,
                    EventKind::GroundCollision if tc.is_nan() => tc = e.t,
                    _ => {}
                }
            }
        }
        (tk, tc, b.state.q)
    };
    let (tk_ref, tc_ref, q_ref) = run(1e-13);
    assert!(tk_ref > 1.0 && tc_ref > tk_ref, "{tk_ref} {tc_ref}");
    for tol in [1e-8, 1e-9, 1e-10] {
        let (tk, tc, q) = run(tol);
        let dq = (0..6).map(|i| (q[i] - q_ref[i]).abs()).fold(0.0, f64::max);
        println!(
            "tol {tol:.0e}: knee strike {:+.1e}, collision {:+.1e}, |dq| at 1.3 s {dq:.1e}",
            tk - tk_ref,
            tc - tc_ref
        );
        assert!((tk - tk_ref).abs() < 1e2 * tol && (tc - tc_ref).abs() < 1e2 * tol);
        assert!(dq < 1e3 * tol, "{dq}");
    }
}
