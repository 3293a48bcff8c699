//! Tests of the walking controller against the plant's dynamics.

use super::*;
use plant::dynamics::Model;
use plant::hybrid::{mode_accel, Advance, AdvanceToEvent, Biped, FootContact, Knee};
use plant::params::Params;
use std::f64::consts::PI;

const FIXED_POINT: [f64; 12] =
    [3.138164, -1.436360, 0.106832, -3.669784, 0.0, 1.376437, 0.0, -0.955289, 0.998408, 0.127856, 0.0, -0.707675];

fn split(x: &[f64; 12]) -> ([f64; 6], [f64; 6]) {
    (std::array::from_fn(|i| x[i]), std::array::from_fn(|i| x[6 + i]))
}

/// A flat-foot, knee-free pose (the paper's zero-velocity stance) with some velocities.
const Q_FLAT: [f64; 6] = [PI, -1.3, -0.6, -3.68, -0.3, 2.14];
const QD: [f64; 6] = [0.0, -0.7, 0.9, 0.2, -0.4, -0.6];

fn slopes(phi: f64, phi0: f64) -> ControllerParams {
    ControllerParams { phi, phi0, ..ControllerParams::default() }
}

fn plant_on(p: &ControllerParams, slope: f64) -> Model {
    Model::new(&Params { phi: slope, ..p.model.clone() })
}

fn max_diff(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn toe_torque_is_always_zero() {
    let (q, qd) = split(&FIXED_POINT);
    for (phi, phi0) in [(0.0, 0.05), (0.05, 0.0), (0.1, -0.1), (0.05, 0.05)] {
        for phase in [1, 2, 3, 4, 5, 0, 7] {
            for gc in [true, false] {
                let c = WalkingController::new(ControllerParams { gravity_compensation: gc, ..slopes(phi, phi0) });
                for (qq, qqd) in [(q, qd), (Q_FLAT, QD)] {
                    let parts = c.torque_parts(&qq, &qqd, phase);
                    assert_eq!(parts.total[0], 0.0);
                    assert_eq!(parts.gc[0], 0.0);
                    assert_eq!(parts.pd[0], 0.0);
                    assert_eq!(c.torques(&qq, &qqd, phase), parts.total);
                }
            }
        }
    }
    // the q1 component of g(phi) - g(phi0) is not zero, so tau[0] = 0 is a real restriction
    assert!(gravity_comp::gravity_difference(&slopes(0.0, 0.05), &Q_FLAT)[0].abs() > 0.1);
}

#[test]
fn double_support_phases_are_compensated_as_their_single_support_equivalents() {
    // 4 (double support, the other knee locked) as 3: the knee left out; 5 (knee free) as 2
    let c = WalkingController::new(slopes(0.0, 0.05));
    let (q, qd) = split(&FIXED_POINT);
    for (qq, qqd) in [(q, qd), (Q_FLAT, QD)] {
        assert_eq!(c.torque_parts(&qq, &qqd, 4), c.torque_parts(&qq, &qqd, 3));
        assert_eq!(c.torque_parts(&qq, &qqd, 5), c.torque_parts(&qq, &qqd, 2));
        assert_eq!(c.torque_parts(&qq, &qqd, 4).gc[4], 0.0);
        assert!(c.torque_parts(&qq, &qqd, 5).gc[4].abs() > 0.01);
    }
    assert_eq!(gravity_comp::compensated(4), [false, true, true, true, false, true]);
    assert_eq!(gravity_comp::compensated(5), [false, true, true, true, true, true]);
}

#[test]
fn compensation_is_zero_when_phi_equals_phi0_and_not_otherwise() {
    for phase in [1, 2, 3, 4, 5] {
        for s in [0.0, 0.05, -0.1] {
            assert_eq!(gravity_compensation(&slopes(s, s), &Q_FLAT, phase), [0.0; 6]);
        }
        let gc = gravity_compensation(&slopes(0.0, 0.05), &Q_FLAT, phase);
        assert!(gc[1].abs() > 1.0, "{gc:?}");
    }
    // and the controller adds nothing but the PD then
    let c = WalkingController::default();
    let (q, qd) = split(&FIXED_POINT);
    assert_eq!(c.torques(&q, &qd, 2), pd_torques(&c.params, &q, &qd));
    // gravity_compensation = false switches it off
    let c = WalkingController::new(ControllerParams { gravity_compensation: false, ..slopes(0.0, 0.05) });
    assert_eq!(c.torque_parts(&q, &qd, 2).gc, [0.0; 6]);
}

#[test]
fn compensation_equals_gravity_on_the_design_slope() {
    // g_beta(q) = g(q) evaluated with every absolute angle shifted by -beta (eq. 16-17), which is
    // the gravity vector on slope phi0: checked by finite differences of the plant's potential.
    let p = slopes(0.01, 0.07);
    let beta = p.phi0 - p.phi;
    let model = plant_on(&p, p.phi);
    // P_beta(th) = P(th - beta): shifting all absolute angles = shifting q1 only (th = S q).
    let p_beta = |q: &[f64; 6]| {
        let mut qs = *q;
        qs[0] -= beta;
        model.potential_energy(&qs) - model.spring_potential(&qs)
    };
    let h = 1e-6;
    let g_beta: [f64; 6] = std::array::from_fn(|i| {
        let (mut a, mut b) = (Q_FLAT, Q_FLAT);
        a[i] += h;
        b[i] -= h;
        (p_beta(&a) - p_beta(&b)) / (2.0 * h)
    });
    let g0 = gravity_comp::gravity_at(&p, &Q_FLAT, p.phi0);
    assert!(max_diff(&g_beta, &g0) < 1e-7, "{g_beta:?} vs {g0:?}");
    let g = model.gravity_vector(&Q_FLAT);
    let diff = gravity_comp::gravity_difference(&p, &Q_FLAT);
    for i in 0..6 {
        assert!((diff[i] - (g[i] - g_beta[i])).abs() < 1e-7);
    }
}

/// Accelerations of the plant on `slope` under `tau` in the given mode.
#[allow(clippy::too_many_arguments)]
fn accel(
    p: &ControllerParams,
    slope: f64,
    foot: FootContact,
    knee: Knee,
    q: &[f64; 6],
    qd: &[f64; 6],
    tau: &[f64; 6],
    d: &[f64; 6],
) -> plant::dynamics::Accel {
    let a = mode_accel(&plant_on(p, slope), foot, knee, q, qd, tau, d);
    assert!(a.ok);
    a
}

#[test]
fn phase1_closed_loop_on_phi_equals_uncompensated_loop_on_phi0() {
    for (phi, phi0) in [(0.0, 3f64.to_radians()), (6f64.to_radians(), 3f64.to_radians()), (-0.05, 0.02)] {
        let p = slopes(phi, phi0);
        let c = WalkingController::new(p.clone());
        let pd = pd_torques(&p, &Q_FLAT, &QD);
        let with = accel(&p, phi, FootContact::Flat, Knee::Free, &Q_FLAT, &QD, &c.torques(&Q_FLAT, &QD, 1), &[0.0; 6]);
        let design = accel(&p, phi0, FootContact::Flat, Knee::Free, &Q_FLAT, &QD, &pd, &[0.0; 6]);
        let without = accel(&p, phi, FootContact::Flat, Knee::Free, &Q_FLAT, &QD, &pd, &[0.0; 6]);
        assert!(max_diff(&with.qdd, &design.qdd) < 1e-12, "{:?} vs {:?}", with.qdd, design.qdd);
        assert!(max_diff(&without.qdd, &design.qdd) > 1e-2, "the slope change must matter");
        // the ground moment is not compensated: it differs by g1(phi) - g1(phi0)
        let g1 = gravity_comp::gravity_difference(&p, &Q_FLAT)[0];
        assert!(
            (with.lambda_foot - design.lambda_foot - g1).abs() < 1e-9,
            "{} {} {g1}",
            with.lambda_foot,
            design.lambda_foot
        );
        assert!(g1.abs() > 0.1);
    }
}

#[test]
fn knee_locked_flat_foot_is_exact_without_tau5() {
    let p = slopes(0.0, 3f64.to_radians());
    let c = WalkingController::new(p.clone());
    let mut q = Q_FLAT;
    q[4] = 0.0;
    let mut qd = QD;
    qd[4] = 0.0;
    let tau = c.torques(&q, &qd, 3);
    assert_eq!(tau[4], 0.0, "phase 3 must not load the knee lock");
    assert!(gravity_comp::gravity_difference(&p, &q)[4].abs() > 0.01);
    let with = accel(&p, p.phi, FootContact::Flat, Knee::Locked, &q, &qd, &tau, &[0.0; 6]);
    let design = accel(&p, p.phi0, FootContact::Flat, Knee::Locked, &q, &qd, &pd_torques(&p, &q, &qd), &[0.0; 6]);
    assert!(max_diff(&with.qdd, &design.qdd) < 1e-12);
}

#[test]
fn phase2_misses_exactly_the_q1_term() {
    let p = slopes(0.0, 3f64.to_radians());
    let c = WalkingController::new(p.clone());
    let (q, qd) = split(&FIXED_POINT);
    for (phase, knee) in [(2, Knee::Free), (3, Knee::Locked)] {
        let (mut q, mut qd) = (q, qd);
        if knee == Knee::Locked {
            q[4] = 0.0;
            qd[4] = 0.0;
        }
        let tau = c.torques(&q, &qd, phase);
        let pd = pd_torques(&p, &q, &qd);
        let with = accel(&p, p.phi, FootContact::Toe, knee, &q, &qd, &tau, &[0.0; 6]);
        let design = accel(&p, p.phi0, FootContact::Toe, knee, &q, &qd, &pd, &[0.0; 6]);
        let err = max_diff(&with.qdd, &design.qdd);
        assert!(err > 1e-3, "phase {phase}: the compensation cannot be exact here ({err})");
        // the difference is the missing toe term: applying it as an external moment on q1
        // (which no actuator can) makes the loop exact again
        let mut d = [0.0; 6];
        d[0] = gravity_comp::gravity_difference(&p, &q)[0];
        let fixed = accel(&p, p.phi, FootContact::Toe, knee, &q, &qd, &tau, &d);
        assert!(max_diff(&fixed.qdd, &design.qdd) < 1e-12, "phase {phase}: {:?} vs {:?}", fixed.qdd, design.qdd);
    }
}

/// Simulates the plant on `plant_slope` with the controller in the loop, the phase updated at
/// every event (continuous feedback). Returns (steps, failure).
fn walk(c: &WalkingController, plant_slope: f64, t_end: f64) -> (u32, Option<plant::hybrid::Failure>, f64) {
    let (q0, qd0) = split(&FIXED_POINT);
    let mut b = Biped::new(Params { phi: plant_slope, ..Params::walking_preset() }, q0, qd0, 1e-9).unwrap();
    let mut t = 0.0;
    while t < t_end {
        t = (t + 1e-3).min(t_end);
        loop {
            let phase = b.phase();
            match b.advance_to_event(t, &mut |_, q, qd| (c.torques(q, qd, phase), [0.0; 6])) {
                Ok(AdvanceToEvent::Event(_)) => continue,
                Ok(AdvanceToEvent::Reached) => break,
                Ok(AdvanceToEvent::Stuck { t, reason }) => {
                    panic!("the integration is stuck at t = {t} s: {}", reason.describe())
                }
                Err(f) => return (b.state.step, Some(f), b.state.t),
            }
        }
    }
    (b.state.step, None, b.state.t)
}

#[test]
fn walks_ten_steps_at_three_degrees() {
    let c = WalkingController::default();
    let (steps, failure, t) = walk(&c, 3f64.to_radians(), 11.5);
    assert_eq!(failure, None, "failed at t = {t} after {steps} steps");
    assert!(steps >= 10, "{steps} steps");
    println!("{steps} steps in {t} s");
}

#[test]
fn zero_order_hold_at_one_millisecond_also_walks() {
    // What a Gauss-Seidel master does: read tau at the communication point, hold it for 1 ms.
    let c = WalkingController::default();
    let (q0, qd0) = split(&FIXED_POINT);
    let mut b = Biped::new(Params::walking_preset(), q0, qd0, 1e-9).unwrap();
    let mut t = 0.0;
    while b.state.step < 10 {
        let tau = c.torques(&b.state.q, &b.state.qd, b.phase());
        t += 1e-3;
        let r = b.advance(t, &mut |_, _, _| (tau, [0.0; 6]));
        assert_eq!(r, Ok(Advance::Reached), "failed: {r:?} at t = {} after {} steps", b.state.t, b.state.step);
        assert!(t < 12.0);
    }
}

/// Report: the reference gait (designed at 3 deg) on other slopes, with and without the
/// compensation (run with `--nocapture`).
#[test]
fn other_slopes_report() {
    for deg in [3.0, 2.9, 2.5, 2.0, 1.0, 0.0, 3.5, 4.0] {
        let phi = f64::to_radians(deg);
        let mut line = format!("slope {deg:>4} deg:");
        let mut runs = Vec::new();
        for gc in [true, false] {
            let c = WalkingController::new(ControllerParams {
                phi,
                gravity_compensation: gc,
                ..ControllerParams::default()
            });
            let (steps, failure, t) = walk(&c, phi, 11.5);
            line += &format!("  gc {}: {steps} steps, {:?} at {t:.3} s;", if gc { "on " } else { "off" }, failure);
            runs.push((steps, failure, t));
        }
        println!("{line}");
        if deg == 3.0 {
            assert_eq!(runs[0], runs[1], "on the design slope the compensation is zero");
            assert_eq!(runs[0].1, None);
        }
    }
}

#[test]
fn the_toe_term_cancels_what_the_actuators_can_of_the_missing_q1_term() {
    let base = slopes(0.0, 3f64.to_radians());
    let paper = WalkingController::new(base.clone());
    let toe = WalkingController::new(ControllerParams { gc_toe: 1.0, ..base.clone() });
    let (q, qd) = split(&FIXED_POINT);
    assert!(q[0].sin() > 0.0, "the fixed point stands on its toe");
    let norm = |a: &[f64; 6], b: &[f64; 6]| a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt();
    for (phase, knee) in [(2, Knee::Free), (3, Knee::Locked)] {
        let (mut q, mut qd) = (q, qd);
        if knee == Knee::Locked {
            q[4] = 0.0;
            qd[4] = 0.0;
        }
        let pd = pd_torques(&base, &q, &qd);
        let design = accel(&base, base.phi0, FootContact::Toe, knee, &q, &qd, &pd, &[0.0; 6]).qdd;
        let run = |tau: &[f64; 6]| accel(&base, base.phi, FootContact::Toe, knee, &q, &qd, tau, &[0.0; 6]).qdd;
        let tau = toe.torques(&q, &qd, phase);
        let (e_paper, e_toe) = (norm(&run(&paper.torques(&q, &qd, phase)), &design), norm(&run(&tau), &design));
        assert!(e_toe < 0.5 * e_paper, "phase {phase}: {e_toe} vs {e_paper}");
        assert_eq!(tau[0], 0.0);
        if knee == Knee::Locked {
            assert_eq!(tau[4], 0.0, "the lock is not loaded");
        }
        // least squares: what is left is orthogonal to what each actuated, free joint can do
        let r: Vec<f64> = run(&tau).iter().zip(&design).map(|(a, b)| a - b).collect();
        for j in (1..6).filter(|&j| !(j == 4 && knee == Knee::Locked)) {
            let mut t = tau;
            t[j] += 1.0;
            let col: Vec<f64> = run(&t).iter().zip(run(&tau)).map(|(a, b)| a - b).collect();
            let dot: f64 = r.iter().zip(&col).map(|(a, b)| a * b).sum();
            let scale = r.iter().map(|v| v * v).sum::<f64>().sqrt() * col.iter().map(|v| v * v).sum::<f64>().sqrt();
            assert!(dot.abs() < 1e-6 * scale, "phase {phase}, joint {}: {dot} of {scale}", j + 1);
        }
    }
    // nothing where eq. 18 is exact or not argued, nor on the design slope
    let flat = toe.torques(&Q_FLAT, &QD, 1);
    assert_eq!(flat, paper.torques(&Q_FLAT, &QD, 1));
    for phase in [4, 5] {
        assert_eq!(toe.torques(&q, &qd, phase), paper.torques(&q, &qd, phase));
    }
    let on_design = ControllerParams { gc_toe: 1.0, ..slopes(0.05, 0.05) };
    assert_eq!(gravity_comp::toe_compensation(&on_design, &q, 2), [0.0; 6]);
    // the paper's eq. 18 alone is the default
    assert_eq!(ControllerParams::default().gc_toe, 0.0);
    assert!(ControllerParams { gc_toe: 1.5, ..ControllerParams::default() }.validate().is_err());
}
