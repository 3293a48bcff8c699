//! The experiments of sections 4.2-4.3 with the hybrid controller (in process, zero-order hold at
//! 1 ms). These assert what this model does (docs/results.md, section "Hybrid controller"), which
//! differs from the paper in places; each difference is explained there.

use analysis::experiment::{
    basin, basin_directions, disturbance, zero_velocity, Eq28, Setup, BASIN_AMPLITUDES, EQ28_AMPLITUDE,
};
use analysis::gait::MAP_TOL;
use analysis::hybrid_loop::cycle_samples;
use controller::cycle::LimitCycleSamples;
use controller::hybrid::ReferenceKind;
use controller::ControllerParams;
use plant::Params;

#[test]
fn committed_cycle_samples_are_those_of_the_gait() {
    let s = Setup::builtin().unwrap();
    let fresh =
        cycle_samples(&Params::walking_preset(), &ControllerParams::default(), &plant::WALKING_GAIT_X0, 0.005, MAP_TOL)
            .unwrap();
    let c = &s.cycle;
    assert_eq!(c.samples.len(), fresh.samples.len());
    assert!((c.knee_strike.t - fresh.knee_strike.t).abs() < 1e-9);
    for (a, b) in c.samples.iter().zip(&fresh.samples).chain(std::iter::once((&c.knee_strike, &fresh.knee_strike))) {
        for k in 0..6 {
            assert!((a.q[k] - b.q[k]).abs() < 1e-8 && (a.qd[k] - b.qd[k]).abs() < 1e-7, "sample at {}: regenerate with `biped limit-cycle --slope 3 --gait lean-back --samples controller/resources/limit_cycle.json`", a.t);
        }
    }
}

#[test]
fn committed_upright_cycle_samples_are_those_of_the_gait() {
    let g = controller::gaits::builtin("upright").unwrap();
    let c = LimitCycleSamples::from_json(include_str!("../../controller/resources/cycles/upright.json")).unwrap();
    c.check_made_with(&g.controller_params().unwrap()).unwrap();
    let fresh = analysis::gait::cycle_samples_at(&g, g.slope, &g.fixed_point, 0.005).unwrap();
    assert_eq!(c.samples.len(), fresh.samples.len());
    for (a, b) in c.samples.iter().zip(&fresh.samples).chain(std::iter::once((&c.knee_strike, &fresh.knee_strike))) {
        for k in 0..6 {
            assert!((a.q[k] - b.q[k]).abs() < 1e-8 && (a.qd[k] - b.qd[k]).abs() < 1e-7, "sample at {}: regenerate with `biped limit-cycle --slope 3 --gait upright --samples controller/resources/cycles/upright.json`", a.t);
        }
    }
}

#[test]
fn eq_28_peaks_at_t_f_with_the_printed_amplitudes() {
    let d = Eq28::default();
    // At t_f = 0.1 s the envelope is 1: d_i = a_i sin(w_i t_f).
    let at = d.at(0.1);
    assert_eq!(at[0], 0.0);
    assert!((at[1] - 0.24 * (7.2 * std::f64::consts::PI * 0.1).sin()).abs() < 1e-15);
    // Three sigmas away it has decayed to exp(-4.5).
    let far = d.at(0.1 + 3.0 * d.sigma);
    for i in 1..6 {
        assert!(far[i].abs() <= EQ28_AMPLITUDE[i] * (-4.5f64).exp() + 1e-15);
    }
}

#[test]
fn from_zero_velocity_on_lean_back_the_start_lifts_off_but_neither_walks() {
    let s = Setup::builtin().unwrap();
    let (o, _) = zero_velocity(&s).unwrap();
    // PD alone (the paper's labels): the flat-foot gravity compensation unloads the rear foot, which
    // lifts at once and lands again within 10 ms with no qualifying impact set
    assert!(!o.pd_only.converged && o.pd_only.fallen && o.pd_only.t_end < 0.01, "{:?}", o.pd_only);
    assert_eq!(o.pd_only.hinf_phases, 0);
    assert!(!o.pd_only_rear_stance.converged && o.pd_only_rear_stance.fallen, "{:?}", o.pd_only_rear_stance);
    // the start mode lifts the rear foot (the legs swap, not yet a step), but lean-back's PD (on its
    // toe all step) does not carry the slow first step: it scuffs (docs/results.md, section 5.1)
    let h = &o.hybrid;
    let st = h.start.as_ref().expect("the start mode acted");
    assert!(st.t_handover > 0.3 && st.t_handover < 0.6, "{st:?}");
    assert!(h.fallen && h.steps == 0 && h.swaps_without_step.len() == 1, "{h:?}");
    assert!(h.failure.as_deref().is_some_and(|f| f.starts_with("scuff")), "{h:?}");
}

#[test]
fn the_paper_disturbance_stays_inside_the_basin_and_both_recover() {
    let s = Setup::builtin().unwrap();
    let (o, runs) = disturbance(&s, &Eq28::default()).unwrap();
    for (name, out) in [("hybrid", &o.hybrid), ("pd_only", &o.pd_only)] {
        assert!(out.converged, "{name}: {out:?}");
        assert_eq!(out.hinf_phases, 0, "{name}");
        assert!(out.left_basin_at.is_none(), "{name}");
    }
    let dmax = runs.pd_only.samples.iter().map(|x| x.distance).fold(0.0, f64::max);
    assert!(dmax < s.hybrid.c, "max distance {dmax}");
}

#[test]
fn a_larger_disturbance_makes_the_supervisor_switch() {
    let mut s = Setup::builtin().unwrap();
    s.hybrid.c = 0.05;
    let (o, _) = disturbance(&s, &Eq28 { scale: 10.0, ..Eq28::default() }).unwrap();
    assert!(o.hybrid.hinf_phases >= 1, "{:?}", o.hybrid);
    assert!(o.hybrid.left_basin_at.is_some());
    // Without H-infinity the robot does not survive it.
    assert!(o.pd_only.fallen, "{:?}", o.pd_only);
}

/// `C` for this gait (the paper's 0.15 is "empirically obtained" for its own; this gait's basin
/// is smaller, and the 1 ms zero-order-hold loop is up to 0.016 from the cycle's samples).
const C_THIS_GAIT: f64 = 0.03;

#[test]
fn with_the_phase_reference_the_hybrid_controller_recovers_where_pd_alone_falls() {
    let mut s = Setup::builtin().unwrap();
    s.hybrid.c = C_THIS_GAIT;
    assert_eq!(s.hybrid.reference, ReferenceKind::Phase, "the default reference");
    for scale in [1.5, 2.0] {
        let (o, _) = disturbance(&s, &Eq28 { scale, ..Eq28::default() }).unwrap();
        assert!(o.pd_only.fallen, "x{scale}: {:?}", o.pd_only);
        assert!(o.hybrid.converged && !o.hybrid.fallen && o.hybrid.hinf_phases >= 1, "x{scale}: {:?}", o.hybrid);
    }
    // The same supervisor with the time-indexed reference falls too.
    s.hybrid.reference = ReferenceKind::CycleBlend;
    let (o, _) = disturbance(&s, &Eq28 { scale: 2.0, ..Eq28::default() }).unwrap();
    assert!(o.hybrid.fallen && o.hybrid.hinf_phases >= 1, "{:?}", o.hybrid);
}

#[test]
fn with_a_tight_threshold_the_printed_disturbance_is_recovered_in_one_step() {
    let mut s = Setup::builtin().unwrap();
    s.hybrid.c = 0.02;
    let (o, _) = disturbance(&s, &Eq28::default()).unwrap();
    assert!(o.hybrid.left_basin_at.is_some(), "{:?}", o.hybrid);
    assert_eq!(o.hybrid.steps_to_converge, Some(1), "{:?}", o.hybrid);
    let pd = o.pd_only.steps_to_converge.expect("PD alone recovers too, more slowly");
    assert!(pd > 3, "PD alone: {pd} steps");
}

#[test]
fn the_hybrid_controller_enlarges_the_basin() {
    let mut s = Setup::builtin().unwrap();
    s.hybrid.c = C_THIS_GAIT;
    let b = basin(&s, &BASIN_AMPLITUDES, &basin_directions()).unwrap();
    let (h, p) = (b.fraction_hybrid, b.fraction_pd_only);
    assert!(h >= p + 0.1, "hybrid {h}, PD alone {p}");
}

/// The designed gait `upright` (docs/results.md, section 6): its cycle found in process, `e_n`
/// against the 1 ms hold's fixed point.
fn upright() -> Setup {
    let g = controller::gaits::builtin("upright").unwrap();
    Setup::for_gait(analysis::experiment::builtin_gains_for(&g), &g, None, analysis::walking::DEFAULT_STEP).unwrap()
}

#[test]
fn on_the_upright_gait_the_paper_disturbance_is_recovered_from_in_one_step_by_both() {
    let mut s = upright();
    s.n_steps = 4;
    // Undisturbed, the hold loop starts on its own fixed point.
    let (o, _) = disturbance(&s, &Eq28 { scale: 0.0, ..Eq28::default() }).unwrap();
    assert!(o.hybrid.step_errors.iter().all(|e| *e < 5e-3), "{:?}", o.hybrid.step_errors);
    let (o, _) = disturbance(&s, &Eq28::default()).unwrap();
    for side in [&o.hybrid, &o.pd_only] {
        assert!(side.converged && side.steps_to_converge == Some(1), "{side:?}");
    }
    // It never leaves the basin of C = 0.15: the supervisor does not switch, the runs are one.
    assert_eq!(o.hybrid.hinf_phases, 0);
    assert_eq!(o.hybrid.step_errors, o.pd_only.step_errors);
}

#[test]
fn on_the_upright_gait_the_start_mode_reaches_the_cycle_and_pd_alone_does_not_start() {
    let s = upright();
    let (o, _) = zero_velocity(&s).unwrap();
    // measured (docs/results.md, section 6): on the cycle from step 3, its third ground collision (the
    // start's lift-off, where the legs swap with no foot moved, is not a step); the supervisor never
    // switches to H-infinity (the distance stays below C = 0.15 after the start's first step)
    let h = &o.hybrid;
    assert!(h.converged && !h.fallen && h.steps == s.n_steps, "{h:?}");
    assert_eq!(h.steps_to_converge, Some(3), "{h:?}");
    assert_eq!(h.hinf_phases, 0, "{h:?}");
    assert!(h.step_errors[1] > 0.1 && h.step_errors[2] < 0.01, "{:?}", h.step_errors);
    // the start: the rear heel lifts once (contact 15, both flat, to 14, rear toe and front foot),
    // the feet push (at least 10 N each) within a friction ratio of 0.2 (mu = 0.8), and the legs swap
    // at the hand-over's communication point (the first step starts there)
    let st = h.start.as_ref().expect("the start mode acted");
    assert_eq!(st.contacts, vec![15, 14], "{st:?}");
    assert!(st.min_normal > 10.0 && st.max_friction_ratio < 0.2, "{st:?}");
    assert!((st.t_handover - 0.447).abs() < 0.005, "{st:?}");
    assert!(h.swaps_without_step.len() == 1 && (h.swaps_without_step[0] - st.t_handover).abs() < 1e-9, "{h:?}");
    // PD alone, the paper's labels: the front foot rises onto its toe, the swing hip loop pushes the
    // legs apart and it slips; from the start's labels it slips at once
    for (name, side) in [("paper labels", &o.pd_only), ("rear stance", &o.pd_only_rear_stance)] {
        assert!(!side.converged && side.fallen && side.steps == 0, "{name}: {side:?}");
        assert!(side.failure.as_deref().is_some_and(|f| f.starts_with("slip")), "{name}: {side:?}");
        assert!(side.start.is_none(), "{name}");
    }
    assert!((o.pd_only.t_end - 0.652).abs() < 0.001, "{:?}", o.pd_only);
    // without the start mode the hybrid controller does not start either
    let mut off = upright();
    off.hybrid.start.enabled = false;
    off.n_steps = 2;
    let (o, _) = zero_velocity(&off).unwrap();
    assert!(o.hybrid.fallen && o.hybrid.steps == 0 && o.hybrid.start.is_none(), "{:?}", o.hybrid);
}
