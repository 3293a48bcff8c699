//! The gait design: the measures of a step (in process and through the FMUs), the stored gaits'
//! targets, and the search.

use analysis::built_fmus::fmu;
use analysis::design::metrics::{measure_cosim_step, measure_step};
use analysis::design::search::{evaluate, search, Design, SearchOptions, Targets};
use analysis::gait::{gait_newton, MAP_TOL};
use analysis::inprocess::Law;
use analysis::plot::plant_geometry;
use analysis::walking::walking_options;
use controller::gaits::builtin;
use cosim::{CoSim, CoSimOptions};

#[test]
fn the_upright_gait_meets_every_target_in_process_with_the_fmus_hold() {
    let g = builtin("upright").unwrap();
    let targets = Targets::default();
    let e = evaluate(&g, &Design::of(&g).unwrap(), &g.fixed_point, &targets, &gait_newton()).unwrap();
    assert!(targets.met(&e.cycle, &e.metrics), "{:?} {:?}", e.residuals, e.metrics);
    // and the search's margins to a few hundredths of their scales (where its line search stopped)
    assert!(e.residuals.iter().all(|r| *r < 0.05), "{:?}", e.residuals);
    // the stored fixed point is the gait's
    let d = (0..12).map(|i| (e.cycle.fixed_point[i] - g.fixed_point[i]).abs()).fold(0.0, f64::max);
    assert!(d < 1e-8, "stale fixed point by {d:e}");
    let m = &e.metrics;
    assert!(m.paper_event_order, "{:?}", m.events);
    assert!(m.flat_foot_fraction >= 0.3 && m.min_clearance >= 0.02);
    assert!((75.0..=90.0).contains(&m.torso_mean_deg));
    assert!(e.cycle.max_abs_eigenvalue <= 0.7);
}

#[test]
fn the_lean_back_gait_is_measured_as_the_docs_say() {
    // on its toe all step, torso back, millimetres of clearance
    let g = builtin("lean-back").unwrap();
    let law = Law::new(g.controller_params().unwrap());
    let m = measure_step(&g.plant_params().unwrap(), &law, &g.fixed_point, MAP_TOL, None);
    assert!(m.failure.is_none(), "{:?}", m.failure);
    assert_eq!(m.flat_foot_fraction, 0.0);
    assert!(!m.paper_event_order, "{:?}", m.events);
    assert!((0.0..0.01).contains(&m.min_clearance), "{}", m.min_clearance);
    assert!((100.0..106.0).contains(&m.torso_mean_deg), "{}", m.torso_mean_deg);
    assert!((m.period - 1.1194).abs() < 1e-3, "{}", m.period);
    assert_eq!(m.events.last().unwrap().0, "ground_collision");
    // the toe is never actuated
    assert_eq!(m.peak_torque[0], 0.0);
}

#[test]
fn in_process_and_fmu_measures_agree() {
    let (Some(p), Some(c)) = (fmu("biped_plant"), fmu("biped_controller")) else { return };
    let g = builtin("upright").unwrap();
    let law = Law::new(g.controller_params().unwrap());
    // the zero-order hold of the FMUs, 1 ms from t = 0
    let inproc = measure_step(&g.plant_params().unwrap(), &law, &g.fixed_point, MAP_TOL, Some(1e-3));
    let mut plant_start = walking_options().plant_start;
    plant_start.extend(g.plant_start());
    let opts = CoSimOptions { plant_start, controller_start: g.controller_start(), ..walking_options() };
    let mut cosim = CoSim::new(&p, Some(&c), opts).unwrap();
    cosim.initialize(None).unwrap();
    let geometry = plant_geometry(&cosim).unwrap();
    let fmu = measure_cosim_step(&mut cosim, &geometry, &g.fixed_point).unwrap();
    assert!(fmu.failure.is_none(), "{:?}", fmu.failure);
    let names = |m: &analysis::design::StepMetrics| m.events.iter().map(|e| e.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&inproc), names(&fmu));
    // the FMU path holds the torques for 1 ms and samples at 1 ms
    assert!((inproc.period - fmu.period).abs() < 5e-3, "{} {}", inproc.period, fmu.period);
    assert!((inproc.flat_foot_fraction - fmu.flat_foot_fraction).abs() < 0.01);
    assert!((inproc.min_clearance - fmu.min_clearance).abs() < 1e-3);
    assert!((inproc.torso_mean_deg - fmu.torso_mean_deg).abs() < 0.2);
    assert!((inproc.peak_friction - fmu.peak_friction).abs() < 0.05);
    for i in 0..6 {
        assert!(
            (inproc.peak_torque[i] - fmu.peak_torque[i]).abs() < 2.0,
            "{:?} {:?}",
            inproc.peak_torque,
            fmu.peak_torque
        );
    }
}

#[test]
fn the_search_lowers_the_cost_from_the_probe() {
    let g = builtin("probe").unwrap();
    let targets = Targets::default();
    let r =
        search(&g, &Design::of(&g).unwrap(), &targets, &SearchOptions { max_iter: 2, ..Default::default() }).unwrap();
    let first = r.history.first().unwrap().cost;
    assert!(first > 0.0, "the probe misses the clearance");
    assert!(r.best.cost < first, "{:?}", r.history);
    assert!(r.history.windows(2).all(|w| w[1].cost <= w[0].cost));
    assert_eq!(r.iterations, 2);
    // every iteration evaluates one design per variable plus its trials
    assert!(r.evaluations >= 2 + 2 * analysis::design::FREEDOM.len() + 2, "{}", r.evaluations);
    assert!(r.binding.iter().any(|b| b == "min_clearance"), "{:?}", r.binding);
}

/// The table of docs/results.md section 6 (in process):
/// `cargo test --release -p analysis --test integration -- --ignored --nocapture design::report_gaits`.
#[test]
#[ignore]
fn report_gaits() {
    for name in controller::gaits::names() {
        let g = builtin(name).unwrap();
        let targets = Targets::default();
        let e = evaluate(&g, &Design::of(&g).unwrap(), &g.fixed_point, &targets, &gait_newton()).unwrap();
        let m = &e.metrics;
        println!(
            "{name}: T {:.3} s, L {:.3} m, max|eig| {:.3}, order {}, flat {:.1} %, clearance {:.1} mm, torso {:.1} deg, peak torque {:.0} N m {:?}, friction {:.2}, events {:?}",
            e.cycle.period,
            e.cycle.step_length,
            e.cycle.max_abs_eigenvalue,
            m.paper_event_order,
            100.0 * m.flat_foot_fraction,
            1e3 * m.min_clearance,
            m.torso_mean_deg,
            m.peak_torque.iter().fold(0.0f64, |a, b| a.max(*b)),
            m.peak_torque.map(|v| v.round()),
            m.peak_friction,
            m.events
        );
    }
}

#[test]
fn the_search_measures_the_gait_on_its_other_slopes() {
    // the default gait carries the toe term; with it alone (the slope schedule's rates zeroed) it
    // walks a slower periodic gait on 2 deg. (With the schedule the search's Newton iteration on the
    // 1 ms hold's map stalls at residuals of 1e-4 to 1e-3 below 3 deg, as it does on 5 deg without
    // it, where the schedule does not act: docs/results.md section 6.)
    let mut g = builtin("upright").unwrap();
    assert_eq!(g.controller_params().unwrap().gc_toe, 1.0);
    for (name, v) in g.controller.iter_mut() {
        if controller::slope_schedule::PARAMETERS.iter().any(|p| p.0 == name) {
            assert_ne!(*v, 0.0, "{name}");
            *v = 0.0;
        }
    }
    let targets = Targets { slopes: vec![2f64.to_radians()], ..Targets::default() };
    let r =
        search(&g, &Design::of(&g).unwrap(), &targets, &SearchOptions { max_iter: 0, ..Default::default() }).unwrap();
    assert_eq!(r.best.others.len(), 1);
    let other = &r.best.others[0];
    assert!(other.metrics.failure.is_none());
    assert!(other.cycle.period > r.best.cycle.period + 0.05, "{} {}", other.cycle.period, r.best.cycle.period);
    assert!(other.cycle.max_abs_eigenvalue < 1.0);
    let names = targets.residual_names();
    assert_eq!(names.len(), r.best.residuals.len());
    assert_eq!(names[8..], ["max_abs_eigenvalue@2.0", "torque@2.0", "friction@2.0", "min_clearance@2.0"]);
    assert!(r.binding.iter().all(|b| names.contains(b)));
    assert_eq!(r.feasible, targets.met_everywhere(&r.best));
}
