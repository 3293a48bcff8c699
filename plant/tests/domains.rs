//! Invariants of the hybrid automaton run through `Biped::advance` in every domain it reaches: power balance, contacts held, compressive forces on entry, dissipative impacts, the legs' swap in place.
//!
//! Every scenario below (single support flat, on the toe and on the heel; double support in all
//! nine sets, two of them only passed through; the knee free and locked) is simulated once by `harness::run` with tolerance 1e-12:
//! `advance_to_event` to sample times 0.25 ms apart (finer right after each event), measuring
//!
//! 1. **power balance** `dE/dt = tau . qd + d . qd` (`tau[0] = 0`, the spring in `E`): over each
//!    impact-free span (ended by impacts and the legs' swap; lift-offs and foot rotations, without a
//!    velocity jump, do not end it), `E(t) - E(t0)` against the work, the power integrated over the
//!    samples by a quadrature exact for quintics (six neighbouring samples of one mode per interval).
//!    **Normalised** by the run's energy scale `max_t (T + |V|)`, `T` the kinetic energy, `V = E - T`
//!    the gravity (world frame) and spring potential: 214 to 325 J here;
//! 2. **contacts held**: every point of the set on the ground (`|z|`), where it touched down
//!    (tangential position: no slip) and at rest (velocity, and the knee rate if locked), from
//!    `point_position` and the floating-base kinematics placed by `base_world`;
//! 3. **compressive on entry**: after every event, the normal forces of the new set for the current
//!    inputs `>= -1e-9 m g` (the automaton's zero band of the lift-off guards);
//! 4. **impacts dissipate**: at every impact the kinetic energy (from the body velocities) after is
//!    not above the one before (the state before from a copy advanced to 1e-9 s before the event and
//!    extrapolated by its accelerations);
//! 5. **the legs' swap is a relabelling**: at a `LegSwap` every body point keeps its world position
//!    and velocity (old stance foot = new other foot, ...).
//!
//! The leg parameters are made consistent (`c2`, `I2` those of the combined other leg,
//! docs/model.md section 1) so that the relabelling keeps the kinetic energy exactly.

#![allow(clippy::needless_range_loop, clippy::type_complexity)]

#[path = "domains/harness.rs"]
mod harness;
#[allow(dead_code)]
use crate::reference_gait;

use std::f64::consts::PI;
use std::sync::OnceLock;

use harness::{consistent, mode_name, run, Ctl, ModeKey, Report, TOL};
use plant::dynamics::Model;
use plant::hybrid::*;
use plant::kinematics::{self, BodyPoint};
use plant::multicontact::{point_kin, ContactPoint, ContactSet};
use plant::params::Params;

/// The section 4.2 pose: both feet flat, the stance foot in front, the other knee straight.
const POSE: [f64; 6] = [PI, -1.3, -0.6, -2.0 * (PI - 1.3), 0.0, PI - 1.3];
/// The torso's absolute angle in [`POSE`].
const TORSO: f64 = PI - 1.3 - 0.6;
/// The notes' fixed point of the walking gait.
const FIXED_POINT: [f64; 12] =
    [3.138164, -1.436360, 0.106832, -3.669784, 0.0, 1.376437, 0.0, -0.955289, 0.998408, 0.127856, 0.0, -0.707675];

/// A stiff PD (1000 N m/rad, 50 N m s/rad) on joints 2..6 toward `q0`, constant ankle torques
/// `ankle` (stance, other) on joints 2 and 6, a torque `wiggle sin(3t + i)` on every actuated joint
/// and the disturbance `dist cos(2t + i)` on every coordinate (`d[0]` included).
fn hold(q0: [f64; 6], ankle: [f64; 2], wiggle: f64, dist: f64) -> Ctl {
    Box::new(move |t, q, qd| {
        let mut tau = [0.0; 6];
        for i in 1..6 {
            tau[i] = 1000.0 * (q0[i] - q[i]) - 50.0 * qd[i] + wiggle * (3.0 * t + i as f64).sin();
        }
        tau[1] += ankle[0];
        tau[5] += ankle[1];
        let d = std::array::from_fn(|i| dist * (2.0 * t + i as f64).cos());
        (tau, d)
    })
}

/// The notes' gait PD (`benches/reference_gait.rs`: torso on joint 3, swing foot on joint 6) with a
/// disturbance `dist cos(2t + i)`.
fn gait_pd(dist: f64) -> Ctl {
    Box::new(move |t, q, qd| {
        (reference_gait::pd(t, q, qd).0, std::array::from_fn(|i| dist * (2.0 * t + i as f64).cos()))
    })
}

/// No input.
fn zero() -> Ctl {
    Box::new(|_, _, _| ([0.0; 6], [0.0; 6]))
}

/// A one-leg stance: the stance leg near vertical with the whole-body centre of mass over the
/// middle of the flat stance foot, the torso upright, the other leg forward with its foot in the air
/// (its knee at `q5`).
fn one_leg_pose(p: &Params, q5: f64) -> [f64; 6] {
    let th4 = -1.2;
    let mk = |q2: f64| {
        let th2 = PI + q2;
        [PI, q2, PI / 2.0 - th2, th4 - th2, q5, -(th4 + q5)]
    };
    let mut q2 = -PI / 2.0;
    for _ in 0..50 {
        let f = |q2: f64| kinematics::com(p, &mk(q2))[0] + 0.5 * p.l[0];
        let d = (f(q2 + 1e-7) - f(q2 - 1e-7)) / 2e-7;
        q2 -= f(q2) / d;
    }
    mk(q2)
}

/// A double-support pose: the stance toe at the origin with the stance foot at `q1` (heel up for
/// `q1 < pi`), the other knee at `q5` (0: straight), the other foot at the absolute angle `th6`
/// (0 flat, < 0 on its toe, > 0 on its heel) with its heel (`on_heel`) or toe at `y` on the ground,
/// the torso at the absolute angle `th3`; the hip where both legs reach (the upper intersection).
fn closed_pose(p: &Params, q1: f64, q5: f64, on_heel: bool, y: f64, th6: f64, th3: f64) -> [f64; 6] {
    let heel = [p.l[0] * q1.cos(), p.l[0] * q1.sin()];
    let ankle = if on_heel { [y, 0.0] } else { [y - p.l[5] * th6.cos(), -p.l[5] * th6.sin()] };
    // the other leg from the hip to the ankle: e(th4) (l4 + l5 e(q5))
    let (ry, rz) = (p.l[3] + p.l[4] * q5.cos(), p.l[4] * q5.sin());
    let (r1, r2) = (p.l[1], ry.hypot(rz));
    let (dy, dz) = (ankle[0] - heel[0], ankle[1] - heel[1]);
    let d = dy.hypot(dz);
    let a = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d);
    let h = (r1 * r1 - a * a).sqrt();
    assert!(h.is_finite(), "the legs do not reach: {d} m");
    let (ux, uz) = (dy / d, dz / d);
    let hip = [heel[0] + a * ux - h * uz, heel[1] + a * uz + h * ux];
    let hip2 = [heel[0] + a * ux + h * uz, heel[1] + a * uz - h * ux];
    let hip = if hip2[1] > hip[1] { hip2 } else { hip };
    let th2 = (hip[1] - heel[1]).atan2(hip[0] - heel[0]);
    let th4 = (ankle[1] - hip[1]).atan2(ankle[0] - hip[0]) - rz.atan2(ry);
    let th5 = th4 + q5;
    use plant::impact::{wrap_neg2pi, wrap_pi};
    [q1, wrap_pi(th2 - q1), wrap_pi(th3 - th2), wrap_neg2pi(th4 - th2), q5, wrap_pi(th6 - th5)]
}

/// Joint rates that keep the points of `set` at rest (the stance toe in it, the base at rest), with
/// `qd1 = qd1` and the torso's absolute rate `th3d`, the knee rate 0 if `knee_locked`: the
/// minimum-norm solution.
fn closed_rates(p: &Params, q: &[f64; 6], set: ContactSet, knee_locked: bool, qd1: f64, th3d: f64) -> [f64; 6] {
    use nalgebra::{DMatrix, DVector};
    let (x, xd) = plant::multicontact::floating(q, &[0.0; 6]);
    let mut rows: Vec<[f64; 6]> = Vec::new();
    let mut rhs = Vec::new();
    for cp in set.points().into_iter().filter(|cp| *cp != ContactPoint::StanceToe) {
        let k = point_kin(p, &x, &xd, cp);
        rows.push(k.jac_q()[0]);
        rows.push(k.jac_q()[1]);
        rhs.extend([0.0, 0.0]);
    }
    rows.push([1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
    rhs.push(qd1);
    rows.push([1.0, 1.0, 1.0, 0.0, 0.0, 0.0]);
    rhs.push(th3d);
    if knee_locked {
        rows.push([0.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
        rhs.push(0.0);
    }
    let a = DMatrix::from_fn(rows.len(), 6, |i, j| rows[i][j]);
    let v = a.svd(true, true).solve(&DVector::from_vec(rhs), 1e-12).unwrap();
    std::array::from_fn(|i| v[i])
}

/// Rear toe + front flat: the stance foot on its toe behind, the other foot flat ahead.
const TOE_FLAT: ContactSet = ContactSet(0b1110);

/// Inputs that unload the stance toe in [`TOE_FLAT`]: a PD toward `q_ref` (gains `kp`, `kp / 20`)
/// corrected by the least torque change that makes the stance toe's (tangential, normal) force
/// `(t0 s^2, n0 s)`, `s = 1 - t / t_off` (the normal force reaches zero at `t_off`, the tangential
/// one faster, inside the friction cone); once the other toe is behind the stance toe (the legs
/// have swapped) the PD alone, toward the relabelled `q_ref`.
fn unload(p: &Params, q_ref: [f64; 6], kp: f64, n0: f64, t0: f64, t_off: f64) -> Ctl {
    use nalgebra::{Matrix2, Vector2};
    let model = Model::new(p);
    let after = plant::impact::relabel(&q_ref, &[0.0; 6]).0;
    let pd = move |r: &[f64; 6], q: &[f64; 6], qd: &[f64; 6]| -> [f64; 6] {
        std::array::from_fn(|i| if i == 0 { 0.0 } else { kp * (r[i] - q[i]) - kp / 20.0 * qd[i] })
    };
    Box::new(move |t, q, qd| {
        if kinematics::position(&model.params, q, BodyPoint::SwingToe)[0] <= 0.0 {
            return (pd(&after, q, qd), [0.0; 6]);
        }
        let tau = pd(&q_ref, q, qd);
        let (x, xd) = plant::multicontact::floating(q, qd);
        let f = |tau: &[f64; 6]| {
            let r = plant::multicontact::dynamics(&model, TOE_FLAT, &x, &xd, tau, &[0.0; 6], true).unwrap();
            Vector2::from(r.forces.point[ContactPoint::StanceToe as usize])
        };
        let f0 = f(&tau);
        let g: Vec<Vector2<f64>> = (1..6)
            .map(|j| {
                let mut tj = tau;
                tj[j] += 1.0;
                f(&tj) - f0
            })
            .collect();
        let s = 1.0 - t / t_off;
        let res = Vector2::new(t0 * s * s, n0 * s) - f0;
        let ggt = g.iter().fold(Matrix2::zeros(), |a, c| a + c * c.transpose());
        let l = ggt.try_inverse().unwrap() * res;
        let mut out = tau;
        for j in 1..6 {
            out[j] += g[j - 1].dot(&l);
        }
        (out, [0.0; 6])
    })
}

/// The rear foot on its toe (heel 0.2 rad up), the other foot flat 0.35 m ahead, both legs straight,
/// the torso at 1.4 rad; at rest, or with the rates of [`closed_rates`] for `qd1` and a torso rate.
fn rear_toe_state(p: &Params, qd1: f64, th3d: f64) -> ([f64; 6], [f64; 6]) {
    let q = closed_pose(p, PI - 0.2, 0.0, true, 0.35, 0.0, 1.4);
    let mut qd = closed_rates(p, &q, TOE_FLAT, true, qd1, th3d);
    qd[4] = 0.0; // exactly: the knee locked
    (q, qd)
}

/// The legs' swap by unloading the rear foot: from [`rear_toe_state`] at rest, [`unload`] takes the
/// rear toe's force from its value at rest (PD toward the initial pose, 300 N m/rad) to zero at
/// `t_off`, when it lifts off and the legs swap roles.
fn unloading(p: &Params, t_off: f64) -> (Biped, Ctl) {
    let (q, qd) = rear_toe_state(p, 0.0, 0.0);
    let b = Biped::with_contact(p.clone(), q, qd, TOL, Some(TOE_FLAT)).unwrap();
    let (x, xd) = plant::multicontact::floating(&q, &qd);
    let r0 = plant::multicontact::dynamics(&Model::new(p), TOE_FLAT, &x, &xd, &[0.0; 6], &[0.0; 6], true).unwrap();
    let [t0, n0] = r0.forces.point[ContactPoint::StanceToe as usize];
    (b, unload(p, q, 300.0, n0, t0, t_off))
}

/// One scenario: a name, the biped at its start, its inputs and their end times, s.
struct Scenario(String, Biped, Vec<(Ctl, f64)>);

fn scenarios() -> Vec<Scenario> {
    let p = consistent(Params::default());
    let new = |p: &Params, q: [f64; 6], qd: [f64; 6]| Biped::new(p.clone(), q, qd, TOL).unwrap();
    let with = |q: [f64; 6], set: u8| Biped::with_contact(p.clone(), q, [0.0; 6], TOL, Some(ContactSet(set))).unwrap();
    let mut v = Vec::new();
    // single support: the notes' gait (toe phase, knee free and locked, ground collisions)
    let (q, qd) = FIXED_POINT.split_at(6);
    let walk = consistent(Params::walking_preset());
    v.push(Scenario(
        "gait".into(),
        new(&walk, q.try_into().unwrap(), qd.try_into().unwrap()),
        vec![(gait_pd(0.2), 2.5)],
    ));
    // one-leg stances: the knee striking (flat foot, knee locked after a toe phase and a heel strike);
    // the knee bent (flat, then toe)
    let q = one_leg_pose(&p, -0.15);
    let mut straight = q;
    straight[4] = 0.0;
    v.push(Scenario(
        "one leg, knee strike".into(),
        new(&p, q, [0.0; 6]),
        vec![(hold(straight, [0.0; 2], 3.0, 0.5), 2.0)],
    ));
    let q = one_leg_pose(&p, -0.4);
    v.push(Scenario("one leg, knee bent".into(), new(&p, q, [0.0; 6]), vec![(hold(q, [0.0; 2], 3.0, 0.5), 2.0)]));
    // unforced from a flat foot (flat, toe, scuff); the strong backward spring (on the heel alone)
    let q = [PI, -1.3, -0.6, -3.68, -0.3, 2.14];
    v.push(Scenario("unforced".into(), new(&p, q, [0.0; 6]), vec![(zero(), 1.0)]));
    let heel = consistent(Params { k0: -80.0, ..Params::default() });
    v.push(Scenario("on the heel (k0 = -80)".into(), new(&heel, q, [0.0; 6]), vec![(zero(), 1.0)]));
    // double support at the section 4.2 pose: standing (both flat), and ankle torques that lift
    // one point (the front heel, the front toe, the rear toe at t = 0, the rear heel at 31 ms)
    let stand = |a: [f64; 2], t: f64| vec![(hold(POSE, a, 3.0, 0.5), t)];
    v.push(Scenario("standing".into(), new(&p, POSE, [0.0; 6]), stand([-18.3, -8.9], 10.0)));
    v.push(Scenario("front foot on its toe".into(), new(&p, POSE, [0.0; 6]), stand([0.0, -8.9], 10.0)));
    v.push(Scenario("front foot on its heel".into(), new(&p, POSE, [0.0; 6]), stand([-60.0, -8.9], 2.0)));
    v.push(Scenario("rear foot on its heel".into(), new(&p, POSE, [0.0; 6]), stand([-18.3, 10.0], 2.0)));
    v.push(Scenario("rear foot on its toe".into(), new(&p, POSE, [0.0; 6]), stand([-25.0, -20.0], 1.0)));
    // double support with the other knee bent (free)
    let bent = closed_pose(&p, PI, -0.3, true, -0.45, 0.0, TORSO);
    v.push(Scenario(
        "knee bent, standing".into(),
        with(bent, 0b1111),
        vec![(hold(bent, [-18.3, -8.9], 3.0, 0.5), 10.0)],
    ));
    v.push(Scenario(
        "knee bent, rear heel".into(),
        with(bent, 0b1111),
        vec![(hold(bent, [-18.3, 10.0], 3.0, 0.5), 1.0)],
    ));
    // one point per foot: toe/toe, toe/heel (both knees), heel/toe and heel/heel (the stance toe,
    // on the ground, touches down at t = 0)
    for (name, set, q1, on_heel, y, th6) in [
        ("toe/toe", 0b1010u8, PI - 0.15, false, -0.40, -0.2),
        ("toe/heel", 0b0110, PI - 0.15, true, -0.45, 0.2),
        ("heel/toe", 0b1001, PI, false, -0.40, -0.2),
        ("heel/heel", 0b0101, PI, true, -0.45, 0.2),
    ] {
        for (knee, q5) in [("knee locked", 0.0), ("knee bent", -0.3)] {
            let q = closed_pose(&p, q1, q5, on_heel, y, th6, TORSO);
            v.push(Scenario(format!("{name}, {knee}"), with(q, set), vec![(hold(q, [0.0; 2], 3.0, 0.5), 1.0)]));
        }
    }
    // foot slaps in double support, by the standing ankle torques from 0.5 s: the front heel (the
    // front foot on its toe before) and the rear toe (the rear foot on its heel); each impact keeps
    // only the struck foot (keeping more would pull), and the other foot, released at the ground,
    // strikes 5 ms later with no qualifying set (ImpactInfeasible: the rigid no-slip impact,
    // docs/model.md section 8)
    let slap = |a: [f64; 2]| vec![(hold(POSE, a, 3.0, 0.5), 0.5), (hold(POSE, [-18.3, -8.9], 3.0, 0.5), 1.5)];
    v.push(Scenario("front heel slap".into(), new(&p, POSE, [0.0; 6]), slap([0.0, -8.9])));
    v.push(Scenario("rear toe slap".into(), new(&p, POSE, [0.0; 6]), slap([-18.3, 10.0])));
    // the legs' swap: the rear (stance) foot unloaded toward lift-off at 0.3 s; at 0.25 s (between
    // two calls, as at a communication point) the target becomes a pull of 5 N, and the next call's
    // mode entry lifts the rear toe (a lift-off located by the guards is a tie with the slip guard:
    // see `a_foot_leaving_the_ground_is_not_a_slip`)
    let (b, ctl) = unloading(&p, 0.3);
    let (q, _) = rear_toe_state(&p, 0.0, 0.0);
    let pull = unload(&p, q, 300.0, -5.0, 0.0, f64::INFINITY);
    v.push(Scenario("swap after unloading".into(), b, vec![(ctl, 0.25), (pull, 0.3)]));
    // the legs' swap at t = 0, moving (the four-bar and the torso: the hip at 0.09 m/s): the rear toe
    // pulled by 20 N at the start lifts at the mode entry, the front foot becomes the flat stance foot
    let (q, qd) = rear_toe_state(&p, -0.5, 0.3);
    let b = Biped::with_contact(p.clone(), q, qd, TOL, Some(TOE_FLAT)).unwrap();
    v.push(Scenario("swap at the start".into(), b, vec![(unload(&p, q, 300.0, -20.0, 0.0, f64::INFINITY), 0.02)]));
    v
}

/// Every scenario's measurements (computed once, on two threads).
fn reports() -> &'static [Report] {
    static REPORTS: OnceLock<Vec<Report>> = OnceLock::new();
    REPORTS.get_or_init(|| {
        let all = scenarios();
        let (a, b): (Vec<_>, Vec<_>) = all.into_iter().enumerate().partition(|(i, _)| i % 2 == 0);
        let go = |v: Vec<(usize, Scenario)>| -> Vec<(usize, Report)> {
            v.into_iter().map(|(i, Scenario(name, b, phases))| (i, run(&name, b, &phases))).collect()
        };
        let mut out = std::thread::scope(|s| {
            let h = s.spawn(|| go(b));
            let mut out = go(a);
            out.extend(h.join().unwrap());
            out
        });
        out.sort_by_key(|(i, _)| *i);
        let out: Vec<Report> = out.into_iter().map(|(_, r)| r).collect();
        for r in &out {
            r.print();
        }
        out
    })
}

fn report(name: &str) -> &'static Report {
    reports().iter().find(|r| r.name == name).unwrap()
}

#[test]
fn the_scenarios_reach_every_domain() {
    let mut time = std::collections::BTreeMap::<ModeKey, f64>::new();
    for r in reports() {
        for (k, s) in &r.modes {
            *time.entry(*k).or_default() += s.time;
        }
    }
    for (k, t) in &time {
        println!("{:<42} {t:9.4} s", mode_name(k));
    }
    // at least 0.1 s in each of these modes (single support flat, toe, heel; double support)
    for k in [
        (3, 0, false),
        (3, 0, true),
        (2, 0, false),
        (2, 0, true),
        (1, 0, false),
        (3, 3, true),
        (3, 3, false),
        (2, 3, true),
        (1, 3, true),
        (3, 1, true),
        (3, 1, false),
        (3, 2, true),
        (2, 2, true),
        (2, 2, false),
        (2, 1, true),
        (2, 1, false),
    ] {
        assert!(time.get(&k).copied().unwrap_or(0.0) >= 0.1, "{} not reached", mode_name(&k));
    }
    for r in reports() {
        assert!(!r.end.starts_with("stuck") && !r.end.starts_with("no progress"), "{}: {}", r.name, r.end);
    }
    // entered: the stance foot on its heel with one point of the other foot
    assert!(time.contains_key(&(1, 2, true)) && time.contains_key(&(1, 1, true)));
    let kinds: Vec<EventKind> = reports().iter().flat_map(|r| r.events.iter().map(|e| e.1)).collect();
    for k in [
        EventKind::FootRotation,
        EventKind::HeelContact,
        EventKind::KneeStrike,
        EventKind::GroundCollision,
        EventKind::Touchdown,
        EventKind::LiftOff,
        EventKind::LegSwap,
    ] {
        assert!(kinds.contains(&k), "no {k:?}");
    }
}

/// The worst value of `f` over the scenarios, with the scenario's name.
fn worst(f: impl Fn(&Report) -> f64) -> (f64, &'static str) {
    reports()
        .iter()
        .map(|r| (f(r), r.name.as_str()))
        .fold((f64::NEG_INFINITY, ""), |a, b| if b.0 > a.0 { b } else { a })
}

#[test]
fn power_balances_in_every_domain() {
    let (span, at) = worst(|r| r.balance / r.scale);
    println!("power balance over impact-free spans: worst {span:.2e} of the energy scale ({at})");
    let mut per_mode = std::collections::BTreeMap::<ModeKey, (f64, f64)>::new();
    for r in reports() {
        assert!(r.balance / r.scale < 1e-9, "{}: {:.3e} J of {:.1} J", r.name, r.balance, r.scale);
        for (k, s) in &r.modes {
            let e = per_mode.entry(*k).or_default();
            e.0 = e.0.max(s.balance / r.scale);
            e.1 += s.time;
            assert!(s.balance / r.scale < 1e-9, "{} in {}: {:.3e} J", r.name, mode_name(k), s.balance);
        }
    }
    for (k, (b, t)) in per_mode {
        println!("  {:<42} {t:9.4} s, worst {b:.2e}", mode_name(&k));
    }
}

#[test]
fn contact_points_stay_on_the_ground_and_at_rest() {
    let (z, at_z) = worst(|r| r.height);
    let (y, at_y) = worst(|r| r.drift);
    let (v, at_v) = worst(|r| r.speed);
    println!(
        "points in contact: |z| {z:.2e} m ({at_z}), tangential drift {y:.2e} m ({at_y}), speed {v:.2e} m/s ({at_v})"
    );
    for r in reports() {
        assert!(
            r.height < 1e-9 && r.drift < 1e-9 && r.speed < 1e-9,
            "{}: {} {} {}",
            r.name,
            r.height,
            r.drift,
            r.speed
        );
    }
    // the long spans: 10 s in double support, both flat (knee locked and free) and on the front toe
    for name in ["standing", "front foot on its toe", "knee bent, standing"] {
        let r = report(name);
        assert!(
            r.end == "reached" && r.modes.values().map(|s| s.time).sum::<f64>() >= 10.0 - 1e-9,
            "{name}: {}",
            r.end
        );
    }
}

#[test]
fn normal_forces_are_compressive_on_entering_a_domain() {
    let (n, at) = worst(|r| -r.entry_normal / r.weight);
    println!("normal forces on entering a domain: worst {:.3e} m g ({at})", -n);
    let entries: usize = reports().iter().map(|r| r.events.len()).sum();
    assert!(entries > 30, "{entries}");
    for r in reports() {
        assert!(r.entry_normal >= -1e-9 * r.weight, "{}: {} N", r.name, r.entry_normal);
    }
}

#[test]
fn kinetic_energy_never_rises_at_an_impact() {
    let (g, at) = worst(|r| r.ke_gain);
    let n: usize = reports().iter().map(|r| r.impacts).sum();
    println!("{n} impacts: worst kinetic energy change {g:.3e} J ({at})");
    for r in reports() {
        if r.impacts > 0 {
            println!("  {:<28} {} impact(s), worst change {:.3e} J", r.name, r.impacts, r.ke_gain);
        }
        assert!(r.ke_gain <= 1e-12 * r.scale, "{}: {} J", r.name, r.ke_gain);
    }
    assert!(n >= 10, "{n}");
}

#[test]
fn leg_swap_keeps_every_body_point_in_place() {
    for name in ["swap after unloading", "swap at the start"] {
        let r = report(name);
        println!(
            "{name}: {} swap(s), body points moved by {:.2e} m, velocities changed by {:.2e} m/s (speeds up to {:.3} m/s)",
            r.swaps, r.swap_pos, r.swap_vel, r.swap_speed
        );
        assert_eq!(r.swaps, 1, "{name}: {:?} ({})", r.events, r.end);
        assert!(r.swap_pos < 1e-12 && r.swap_vel < 1e-12, "{name}: {} {}", r.swap_pos, r.swap_vel);
        assert!(r.swap_speed > 0.01, "{name}: at rest ({})", r.swap_speed);
    }
}

/// No input.
fn no_input(_t: f64, _q: &[f64; 6], _qd: &[f64; 6]) -> ([f64; 6], [f64; 6]) {
    ([0.0; 6], [0.0; 6])
}

/// The section 4.2 pose mirrored (the stance foot behind, both flat, the torso as there) at rest
/// without input: no contact set is consistent there (with sticking contacts, every one of the 15
/// has a pulling point or a free point accelerating into the ground). The mode entry at t = 0 lifts
/// the stance heel (2/3), then the other heel (2/2, the other toe pulls: -1.05 N) and the other toe
/// (2/0, the other foot accelerating down at 0.2-0.28 m/s^2), whose touchdown guards fire at once;
/// the touchdown at zero velocity gives zero impulses, so every candidate qualifies; none has
/// pushing forces with no free point accelerating into the ground, so the largest, 2/3, is entered
/// and its other heel pulls (-8.83 N): lift-off again. After 1000 such events at one instant the
/// automaton ends the walk with `ImpactInfeasible` ("no consistent contact set").
#[test]

fn a_state_without_a_consistent_contact_set_is_a_reported_failure() {
    let p = Params::default();
    let q = [PI, 1.3 - PI, TORSO - 1.3, -2.6, 0.0, 1.3];
    let mut b = Biped::new(p.clone(), q, [0.0; 6], TOL).unwrap();
    assert_eq!(b.contact_set(), ContactSet::BOTH_FLAT);
    let r = b.advance(0.01, &mut no_input);
    let evs = b.drain_events();
    for e in evs.iter().take(7) {
        println!("{:.3} {:?} {}", e.t, e.kind, e.message);
    }
    // no set is consistent (the touchdown prefers a set whose forces push and that leaves no point
    // at the ground accelerating into it; there is none): the contact events cycle at t = 0, and the
    // automaton reports it as a failure at that time, not as a stuck integration
    assert_eq!(r, Err(Failure::ImpactInfeasible), "{} events", evs.len());
    assert_eq!(b.state.t, 0.0);
    let last = evs.last().unwrap();
    assert!(last.message.contains("no consistent contact set"), "{}", last.message);
}

/// The rear foot unloaded smoothly ([`unloading`]): its normal force reaches zero at `t_off` with
/// the tangential force inside the friction cone (`T / N -> 0`), a clean lift-off and a legs' swap.
/// But the friction margin `mu N - |T|` of the slip guard reaches zero at the same instant as the
/// lift-off guard `l1 N`, and the earliest located root wins: at t_off = 0.25, 0.35 and 0.45 s the
/// slip root is located first (Failure(Slip) with |F_t| and mu F_n both ~0), at 0.3 and 0.4 s the
/// lift-off. The slip guard should not fire where the normal force vanishes (e.g. a slip guard on
/// `|T| / N` above the zero band of `N`, or the lift-off first when both roots coincide).
#[test]

fn a_foot_leaving_the_ground_is_not_a_slip() {
    let p = consistent(Params::default());
    let mut slips = Vec::new();
    for t_off in [0.25, 0.3, 0.35, 0.4, 0.45] {
        let (mut b, ctl) = unloading(&p, t_off);
        let r = b.advance(t_off + 1e-3, &mut |t, q, qd| ctl(t, q, qd));
        let evs = b.drain_events();
        println!("t_off {t_off}: {r:?}, {:?}", evs.iter().map(|e| (e.t, e.kind)).collect::<Vec<_>>());
        if !evs.iter().any(|e| e.kind == EventKind::LegSwap) {
            slips.push((t_off, evs.last().map(|e| e.message.clone())));
        }
    }
    assert!(slips.is_empty(), "{slips:?}");
}

/// The knee strike standing on the heel alone: the paper's sets keep the stance foot through the
/// knee strike (eq. 4; its slightly negative normal impulse is logged only: -0.124 N s on the toe at
/// qd5 = 0.5 rad/s), but in the heel-only set the multi-contact rule releases the heel (its impulse
/// pulls), flight is the only qualifying set, and the strike fails as ImpactInfeasible "no struck
/// point is on the ground" (a misleading account: nothing was struck), even at qd5 = 1e-3 rad/s.
#[test]

fn a_knee_strike_on_the_heel_keeps_the_heel() {
    let p = consistent(Params { k0: -80.0, ..Params::default() });
    let q = [PI, -1.3, -0.6, -3.9, 0.0, 2.06];
    let toe = [PI - 0.01, -1.3, -0.6, -3.9, 0.0, 2.06];
    for qd5 in [0.5, 1e-3] {
        let qd = [0.0, 0.0, 0.0, 0.0, qd5, 0.0];
        // on the toe (the paper's toe phase) the strike is applied at t = 0
        let mut b = Biped::new(p.clone(), toe, qd, TOL).unwrap();
        let evs = b.drain_events();
        assert_eq!((b.contact_set(), b.state.failure), (ContactSet::STANCE_TOE, None), "{evs:?}");
        // on the heel alone
        let mut b = Biped::new(p.clone(), q, qd, TOL).unwrap();
        assert_eq!(b.contact_set(), ContactSet::of(&[ContactPoint::StanceHeel]));
        let evs = b.drain_events();
        assert_eq!(b.state.failure, None, "qd5 {qd5}: {evs:?}");
    }
}
