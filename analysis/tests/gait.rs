//! The walking gait: in-process limit cycle, closed-loop walk, zero-order-hold convergence.
//! The `#[ignore]`d tests print the reports of docs/results.md:
//! `cargo test --release -p analysis --test integration -- --ignored --nocapture --test-threads 1 gait::`.

use analysis::gait::*;
use analysis::inprocess::*;
use analysis::poincare::*;
use plant::{Params, WALKING_GAIT_X0};
use std::time::Instant;

#[test]
fn limit_cycle_at_3deg_converges_and_is_stable() {
    let lc = find_gait_3deg().unwrap();
    assert!(lc.residual < 1e-9, "residual {}", lc.residual);
    assert!(lc.max_abs_eigenvalue < 1.0, "max |eig| {}", lc.max_abs_eigenvalue);
    assert!((1.0..1.25).contains(&lc.period), "period {}", lc.period);
    // the stored constant is this fixed point
    let d = (0..12).map(|i| (lc.fixed_point[i] - WALKING_GAIT_X0[i]).abs()).fold(0.0, f64::max);
    assert!(d < 1e-8, "WALKING_GAIT_X0 is stale by {d:e}");
    // the notes' cross-check: max |eig| 0.451, T 1.119 s, L 0.431 m, knee strike 1.094 s, toe phase from the start
    assert!((lc.max_abs_eigenvalue - 0.451).abs() < 0.005);
    assert!((lc.step_length - 0.431).abs() < 0.001);
    assert!((lc.t_knee_strike.unwrap() - 1.094).abs() < 0.001);
    assert!(lc.t_foot_rotation.is_none());
    assert!(lc.eigenvalue_accuracy < 1e-3, "eigenvalue accuracy {}", lc.eigenvalue_accuracy);
    // the section: the rebuilt fixed point has the swing toe on the ground
    let sec = Section::from_params(&Params::walking_preset());
    assert!(sec.swing_toe_height(&lc.fixed_point).abs() < 1e-14);
}

#[test]
fn closed_loop_walks_50_steps_at_3deg() {
    let w = simulate_inprocess(&Params::walking_preset(), &ControllerParams::default(), &WALKING_GAIT_X0, 50, WALK_TOL)
        .unwrap();
    assert_eq!(w.steps, 50, "failure {:?}", w.failure);
    assert!(w.failure.is_none());
    let last = w.records.last().unwrap();
    assert!((last.period - 1.119353).abs() < 1e-5);
    assert!((w.distance - 50.0 * 0.430956).abs() < 1e-3, "distance {}", w.distance);
}

#[test]
fn zoh_loop_converges_to_the_continuous_loop() {
    let mut cont = InProcessMap::new(Params::walking_preset(), ControllerParams::default(), MAP_TOL);
    let c = cont.map(&WALKING_GAIT_X0).unwrap();
    let err = |dt: f64| {
        let z = ZohMap { plant: Params::walking_preset(), ctrl: ControllerParams::default(), tol: MAP_TOL, dt }
            .map(&WALKING_GAIT_X0)
            .unwrap();
        ((z.t_knee_strike.unwrap() - c.t_knee_strike.unwrap()).abs(), (z.period - c.period).abs())
    };
    let (k1, p1) = err(1e-3);
    let (k01, p01) = err(1e-4);
    assert!(k01 < k1 && p01 < p1, "1 ms: {k1:e} {p1:e}; 0.1 ms: {k01:e} {p01:e}");
    // first order: a 10x smaller step gives about 10x smaller event-time errors
    assert!(k1 / k01 > 5.0 && p1 / p01 > 5.0, "ratios {} {}", k1 / k01, p1 / p01);
    // and the ZOH loop walks too
    let w = simulate_zoh(&Params::walking_preset(), &ControllerParams::default(), &WALKING_GAIT_X0, 10, WALK_TOL, 1e-4)
        .unwrap();
    assert_eq!(w.steps, 10, "{:?}", w.failure);
}

#[test]
#[ignore]
fn report_gait_3deg() {
    let t0 = Instant::now();
    let mut map = InProcessMap::new(Params::walking_preset(), ControllerParams::default(), MAP_TOL);
    let c = map.map(&NOTES_FIXED_POINT).unwrap();
    println!("one map: {:?} in {:?}", c, t0.elapsed());
    let t0 = Instant::now();
    let lc = find_limit_cycle(&mut map, NOTES_FIXED_POINT, &NewtonOptions { verbose: true, ..gait_newton() }).unwrap();
    println!("search {:?}", t0.elapsed());
    println!("{}", serde_json::to_string_pretty(&lc).unwrap());
    println!("fixed point {:?}", lc.fixed_point);
    let sec = Section::from_params(&Params::walking_preset());
    let xp = sec.project(&PAPER_FIXED_POINT).unwrap();
    println!("paper state projected onto the section: {xp:?}");
    println!("one step from it (gait controller): {:?}", map.map(&xp));
    let w = simulate_inprocess(&Params::walking_preset(), &ControllerParams::default(), &xp, 50, WALK_TOL).unwrap();
    println!("walk from it: {} steps, {:?}", w.steps, w.failure);
    let pp = GaitParams::PAPER;
    let mut pm = InProcessMap::new(pp.plant(), pp.controller(), MAP_TOL);
    println!("one step from it (paper's K0, KM, torso 80 deg): {:?}", pm.map(&xp));
    println!(
        "newton at the paper's values from it: {:?}",
        find_gait(&pp.plant(), &pp.controller(), xp, &gait_newton()).map(|l| (l.max_abs_eigenvalue, l.period))
    );
}

#[test]
#[ignore]
fn report_geometry_and_fd() {
    let g = step_geometry(&Params::walking_preset(), &ControllerParams::default(), &WALKING_GAIT_X0, MAP_TOL);
    println!("{}", serde_json::to_string(&g).unwrap());
    for h in [1e-7, 3e-7, 1e-6, 3e-6, 1e-5, 3e-5] {
        let mut map = InProcessMap::new(Params::walking_preset(), ControllerParams::default(), MAP_TOL);
        let lc = find_limit_cycle(&mut map, WALKING_GAIT_X0, &NewtonOptions { fd_step: h, ..gait_newton() }).unwrap();
        println!(
            "fd {h:e}: max|eig| {:.6} acc {:.2e} res {:.2e}",
            lc.max_abs_eigenvalue, lc.eigenvalue_accuracy, lc.residual
        );
    }
}

#[test]
#[ignore]
fn report_continuation() {
    let legs = [
        ("torso only", GaitParams { torso: GaitParams::PAPER.torso, ..GaitParams::NOTES }),
        ("spring only", GaitParams { torso: GaitParams::NOTES.torso, ..GaitParams::PAPER }),
        ("all three", GaitParams::PAPER),
    ];
    for (name, to) in legs {
        let t0 = Instant::now();
        let c = continuation(GaitParams::NOTES, to, WALKING_GAIT_X0, 0.05, 1e-3);
        print_leg(name, &c, t0);
    }
}

/// Prints a continuation leg: its points, the last stable one and the last fixed point.
fn print_leg(name: &str, c: &analysis::gait::Continuation, t0: Instant) {
    println!(
        "== leg {name}: {} points in {:?}; stopped: {:?}; stability lost at {:?}",
        c.points.len(),
        t0.elapsed(),
        c.stopped,
        c.stability_lost_at
    );
    for p in &c.points {
        println!(
            "  s {:.4} K0 {:.3} KM {:.3} torso {:.3} deg: T {:.4} L {:.4} tk {:?} max|eig| {:.4} clear(knee) {:.4} clear(min) {:.4} th6c {:.3} q1 [{:.3},{:.3}] fail {:?}",
            p.s, p.params.k0, p.params.km, p.torso_deg, p.period, p.step_length, p.t_knee_strike.map(|t| (t * 1e4).round() / 1e4), p.max_abs_eigenvalue,
            p.geometry.clearance_at_knee_strike, p.geometry.min_swing_clearance, p.geometry.theta6_at_collision, p.geometry.q1_min, p.geometry.q1_max, p.geometry.failure
        );
    }
    if let Some(l) = c.last_stable() {
        println!(
            "  last stable: s {:.4} {:?} torso {:.3} deg max|eig| {:.4}",
            l.s, l.params, l.torso_deg, l.max_abs_eigenvalue
        );
    }
    if let Some(last) = c.points.last() {
        println!("  last fixed point: {:?}", last.fixed_point);
    }
}

/// The same legs from the default gait (`upright`, its swing-leg loops kept):
/// `cargo test --release -p analysis --test integration -- --ignored --nocapture gait::report_continuation_upright`.
#[test]
#[ignore]
fn report_continuation_upright() {
    let g = controller::gaits::builtin("upright").unwrap();
    let (p, c) = (g.plant_params().unwrap(), g.controller_params().unwrap());
    let from = GaitParams { k0: p.k0, km: p.km, torso: c.torso_setpoint };
    let legs = [
        ("torso only", GaitParams { torso: GaitParams::PAPER.torso, ..from }),
        ("spring only", GaitParams { torso: from.torso, ..GaitParams::PAPER }),
        ("all three", GaitParams::PAPER),
    ];
    for (name, to) in legs {
        let t0 = Instant::now();
        let c = analysis::gait::continuation_on(&p, &c, from, to, g.fixed_point, 0.05, 1e-3);
        print_leg(name, &c, t0);
    }
}

#[test]
#[ignore]
fn report_slopes() {
    for comp in [true, false] {
        let mut phis: Vec<f64> = (-2..=8).map(|d| d as f64).collect();
        phis.extend([2.5, 2.8, 2.9, 2.95, 2.98, 2.99, 3.01, 3.02, 3.05, 3.1, 3.2, 3.5]);
        phis.sort_by(|a, b| a.partial_cmp(b).unwrap());
        for d in phis {
            let r = slope_walk(d, comp, 50);
            println!(
                "comp {comp} phi {d:3} deg: steps {:2} last T {:?} L {:?} change {:?} fail {:?}",
                r.steps, r.last_period, r.last_step_length, r.last_step_change, r.failure
            );
        }
    }
}

/// Section 3's table for the default gait (`upright`, with its slope schedule), from its continuous
/// loop's fixed point: `cargo test --release -p analysis --test integration -- --ignored
/// --nocapture gait::report_slopes_upright`.
#[test]
#[ignore]
fn report_slopes_upright() {
    let g = controller::gaits::builtin("upright").unwrap();
    let (p, c) = (g.plant_params().unwrap(), g.controller_params().unwrap());
    let lc = find_gait(&p, &c, g.fixed_point, &gait_newton()).unwrap();
    // without the compensation first: with it, from 4 degrees on the continuous loop slows to a
    // crawl (the toe term switches on `sin q1 > 0`, and the step size collapses there)
    for comp in [false, true] {
        for k in -4..=16 {
            let d = 0.5 * k as f64;
            let r = slope_walk_of(&p, &c, &lc.fixed_point, d, comp, 50);
            println!(
                "comp {comp} phi {d:4} deg: steps {:2} last T {:?} L {:?} change {:?} fail {:?}",
                r.steps, r.last_period, r.last_step_length, r.last_step_change, r.failure
            );
        }
    }
}

#[test]
#[ignore]
fn report_zoh() {
    let (c, z) = zoh_study(&[1e-3, 5e-4, 1e-4, 5e-5, 1e-5]).unwrap();
    println!("continuous: T {:.9} tk {:?} L {:.9}", c.period, c.t_knee_strike, c.step_length);
    for r in z {
        println!("{}", serde_json::to_string(&r).unwrap());
    }
}

/// The same table for the default gait (`upright`), from its continuous loop's fixed point:
/// `cargo test --release -p analysis --test integration -- --ignored --nocapture gait::report_zoh_upright`.
#[test]
#[ignore]
fn report_zoh_upright() {
    let g = controller::gaits::builtin("upright").unwrap();
    let (p, c) = (g.plant_params().unwrap(), g.controller_params().unwrap());
    let lc = analysis::gait::find_gait(&p, &c, g.fixed_point, &analysis::gait::gait_newton()).unwrap();
    println!("continuous fixed point: {:?}, max |eig| {:.4}", lc.fixed_point, lc.max_abs_eigenvalue);
    let (cr, z) = analysis::gait::zoh_study_of(&p, &c, &lc.fixed_point, &[1e-3, 5e-4, 1e-4, 5e-5, 1e-5]).unwrap();
    println!(
        "continuous: T {:.9} tk {:?} tf {:?} L {:.9}",
        cr.period, cr.t_knee_strike, cr.t_foot_rotation, cr.step_length
    );
    for r in z {
        println!("{}", serde_json::to_string(&r).unwrap());
    }
}
