//! Grazing foot rotation: the stance foot is flat, a new held torque (a communication point) puts
//! the FRI just ahead of the toe, the heel lifts by less than 1e-10 rad and comes back down within
//! the 1 ms step. These states are from the `upright` gait on 3 degrees under its controller at
//! 1 ms communication steps (zero-order hold), where the plant used to alternate between the heel's
//! lift-off and a heel strike at one time (more than 1000 events, the walk ended): the heel-strike
//! guard, pending at `q1 = pi`, was seen below its band at the step's end and fired where it
//! started, although it had been on the safe side in between; the heel strike then found the FRI
//! ahead of the toe and put the foot back on its toe, in the same state.

use std::f64::consts::PI;

use plant::hybrid::{integrate_mode, DEFAULT_TOL};
use plant::multicontact::ContactSet;
use plant::{Biped, EventKind, FootContact, HybridState, Knee, Params};

/// The `upright` gait's plant on its slope (3 degrees).
fn upright() -> Params {
    Params { phi: 0.05235987755982989, k0: -29.104288790679803, km: 43.58205701922199, ..Params::walking_preset() }
}

/// A state at a communication point (foot flat, knee free), its held torque and step-size hint.
struct Case {
    t: f64,
    q: [f64; 6],
    qd: [f64; 6],
    tau: [f64; 6],
    h: f64,
}

/// Step 9, t = 7.201 s: the heel lifts by 1.8e-11 rad (above the 1e-12 band of the guard) and
/// comes back down 0.86 ms later.
const ABOVE_BAND: Case = Case {
    t: 7.2010000000000005,
    q: [PI, -1.440143976520952, -0.3382045642527586, -3.54951642391814, -0.7520687871754094, 2.339928722556681],
    qd: [0.0, -1.1340077063293919, 1.1087974789300359, 3.310005606418054, -0.9811623000731522, 1.9126821269678804],
    tau: [0.0, 0.0, 13.076923083607085, 47.58288420781367, 25.2895265466233, -10.152455159413204],
    h: 3.686239567910365e-3,
};

/// Step 17, t = 13.436 s: the heel lifts by 2.9e-13 rad (inside the band) and comes back down
/// 0.22 ms later.
const INSIDE_BAND: Case = Case {
    t: 13.436,
    q: [PI, -1.4401386077032698, -0.3381871957664715, -3.549529697687292, -0.7520641691171368, 2.3399421477485816],
    qd: [0.0, -1.1339972775964653, 1.1087578180279236, 3.309894462400568, -0.9812067426965965, 1.912706841841763],
    tau: [0.0, -7.105427357601002e-15, 13.07643570493028, 47.58162992301715, 25.28946505608568, -10.152061792968212],
    h: 3.686248738134003e-3,
};

fn biped(c: &Case) -> Biped {
    let state = HybridState {
        t: c.t,
        q: c.q,
        qd: c.qd,
        contact: ContactSet::STANCE_FLAT,
        knee: Knee::Free,
        step: 9,
        toe_y: 0.0,
        heel_y: -0.1,
        last_event_time: 0.0,
        failure: None,
    };
    Biped::restore(upright(), DEFAULT_TOL, state, c.h)
}

/// `pi - q1` at `dt` after the case's state in the toe phase (the reference solution, tol 1e-13).
fn heel_angle(c: &Case, dt: f64) -> f64 {
    let tau = c.tau;
    let (q, _, _) =
        integrate_mode(&upright(), FootContact::Toe, Knee::Free, c.q, c.qd, dt, 1e-13, &mut |_, _, _| (tau, [0.0; 6]))
            .unwrap();
    PI - q[0]
}

/// The time after the case's state at which the heel comes back down (the reference: bisection on
/// the toe phase's solution between `a`, heel up, and `b`, heel below the ground).
fn heel_return(c: &Case, mut a: f64, mut b: f64) -> f64 {
    assert!(heel_angle(c, a) > 0.0 && heel_angle(c, b) < 0.0);
    while b - a > 1e-9 {
        let m = 0.5 * (a + b);
        if heel_angle(c, m) > 0.0 {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// Runs the case's 1 ms communication step event by event (at most 20 events): the events.
fn run(c: &Case) -> (Biped, Vec<plant::Event>) {
    try_run(c).unwrap_or_else(|e| panic!("{e}"))
}

/// [`run`], or what went wrong.
fn try_run(c: &Case) -> Result<(Biped, Vec<plant::Event>), String> {
    let mut b = biped(c);
    let tau = c.tau;
    let t_end = c.t + 1e-3;
    let mut events = Vec::new();
    for _ in 0..20 {
        let r = b.advance_to_event(t_end, &mut |_, _, _| (tau, [0.0; 6]));
        events.extend(b.drain_events());
        match r {
            Ok(plant::AdvanceToEvent::Event(_)) => {}
            Ok(plant::AdvanceToEvent::Reached) => return Ok((b, events)),
            other => return Err(format!("t = {}: {other:?}", b.state.t)),
        }
    }
    let log: Vec<String> = events.iter().take(6).map(|e| format!("{} {:?} {}", e.t, e.kind, e.message)).collect();
    Err(format!("more than 20 events in the 1 ms step from t = {} (the first: {log:#?})", c.t))
}

fn check(c: &Case, bracket: (f64, f64)) {
    let (b, events) = run(c);
    assert_eq!(b.state.t, c.t + 1e-3);
    let kinds: Vec<EventKind> = events.iter().map(|e| e.kind).collect();
    assert_eq!(kinds, [EventKind::FootRotation, EventKind::HeelContact], "{events:#?}");
    // the foot rotation at the communication point, the heel strike where the heel comes back down
    assert_eq!(events[0].t, c.t);
    let t_ref = c.t + heel_return(c, bracket.0, bracket.1);
    assert!((events[1].t - t_ref).abs() < 2e-6, "heel strike at {} s, the heel comes back at {t_ref} s", events[1].t);
    assert!(events[1].message.contains("foot flat"), "{}", events[1].message);
    assert_eq!(b.state.contact, ContactSet::STANCE_FLAT);
    assert_eq!(b.state.q[0], PI);
}

#[test]
fn heel_lifting_above_the_band_and_back_within_a_step_strikes_where_it_comes_back() {
    check(&ABOVE_BAND, (5e-4, 1e-3));
}

#[test]
fn heel_lifting_inside_the_band_and_back_within_a_step_strikes_where_it_comes_back() {
    check(&INSIDE_BAND, (1e-4, 3e-4));
}

/// The ankle torque that puts the flat foot's FRI at the toe (`lambda1 = 0`) at the case's state,
/// to rounding, by bisection.
fn grazing_ankle_torque(c: &Case) -> f64 {
    let b = biped(c);
    let lam = |t2: f64| {
        let mut tau = c.tau;
        tau[1] = t2;
        b.ground_reaction(&tau, &[0.0; 6]).moment
    };
    let (mut a, mut z) = (-50.0, 50.0);
    assert!(lam(a).signum() != lam(z).signum());
    let sa = lam(a).signum();
    for _ in 0..200 {
        let m = 0.5 * (a + z);
        if m <= a || m >= z {
            break;
        }
        if lam(m).signum() == sa {
            a = m;
        } else {
            z = m;
        }
    }
    a
}

/// With the FRI at the toe to rounding, and with ankle torques 1e-12 to 3e-3 N m off that (the FRI
/// behind or ahead of the toe), the 1 ms step settles: a few events, no failure.
#[test]
fn fri_at_the_toe_settles_in_one_mode() {
    for c in [&ABOVE_BAND, &INSIDE_BAND] {
        let t2 = grazing_ankle_torque(c);
        let mut offsets = vec![0.0];
        for e in -12..=-3 {
            let d = 10f64.powi(e);
            offsets.extend([d, -d, 3.0 * d, -3.0 * d]);
        }
        for off in offsets {
            let mut k = Case { tau: c.tau, ..*c };
            k.tau[1] = t2 + off;
            let lam = biped(&k).ground_reaction(&k.tau, &[0.0; 6]).moment;
            let (b, events) =
                try_run(&k).unwrap_or_else(|e| panic!("ankle torque offset {off} (lambda1 {lam:e} N m): {e}"));
            assert!(b.state.failure.is_none(), "ankle torque offset {off}: {events:#?}");
            let at_once = events.iter().filter(|e| e.t == k.t).count();
            assert!(at_once <= 3, "ankle torque offset {off}: {at_once} events at t = {}: {events:#?}", k.t);
        }
    }
}
