//! LTI state-feedback H-infinity: the LMI of eq. 21 (constant X, C2 = 0) against Riccati
//! bisection, and the closed-loop norm of the LMI gain.

use nalgebra::DMatrix;
use synth::hinf_lti::{closed_loop, hinf_norm, riccati_bisection, synthesize_lmi, synthesize_lmi_at, LtiPlant};
use synth::solve::SolveOptions;

fn plant_2() -> LtiPlant {
    LtiPlant::new(
        DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 0.0, -1.0]),
        DMatrix::from_row_slice(2, 1, &[1.0, 1.0]),
        DMatrix::from_row_slice(2, 1, &[0.0, 1.0]),
        DMatrix::identity(2, 2),
    )
}

fn plant_3() -> LtiPlant {
    LtiPlant::new(
        DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, -2.0, -1.0]),
        DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
        DMatrix::from_row_slice(3, 1, &[0.0, 0.0, 1.0]),
        DMatrix::from_row_slice(2, 3, &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0]),
    )
}

fn plant_4() -> LtiPlant {
    // Two inputs, lightly damped unstable mode.
    LtiPlant::new(
        DMatrix::from_row_slice(
            4,
            4,
            &[
                0.0, 1.0, 0.0, 0.0, //
                2.0, -0.1, 1.0, 0.0, //
                0.0, 0.0, 0.0, 1.0, //
                1.0, 0.0, -3.0, -0.2,
            ],
        ),
        DMatrix::from_row_slice(4, 2, &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.5, 1.0]),
        DMatrix::from_row_slice(4, 2, &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]),
        DMatrix::from_row_slice(2, 4, &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]),
    )
}

fn check(name: &str, plant: &LtiPlant) {
    let ric = riccati_bisection(plant, 1e-10).expect("Riccati bisection");
    let lmi = synthesize_lmi(plant, 1e-9, &SolveOptions::default()).expect("LMI solved");
    let rel = (lmi.gamma - ric.gamma) / ric.gamma;
    // The optimum's gain is huge (X nearly singular); check the closed loop of a backed-off design.
    let backed = synthesize_lmi_at(plant, 1.05 * ric.gamma, 1e-9, &SolveOptions::default()).expect("backed-off LMI");
    let (acl, b, c) = closed_loop(plant, &backed.k);
    let achieved = hinf_norm(&acl, &b, &c, 1e-10);
    println!(
        "{name}: gamma LMI {:.9} Riccati {:.9} rel {rel:.2e}; closed-loop norm of the gamma = 1.05 gamma* LMI gain {achieved:.9} (|K| {:.2e}, {:.2e} s); \
         LMI {} it, clarabel {:.2e} s, wall {:.2e} s; margin {:.2e}; |K| {:.2e}; bisection {} steps",
        lmi.gamma, ric.gamma, backed.k.norm(), backed.solution.solve_time, lmi.solution.iterations, lmi.solution.solve_time,
        lmi.solution.wall_time.as_secs_f64(), lmi.worst_margin, lmi.k.norm(), ric.iterations
    );
    assert!(rel.abs() < 1e-5, "{name}: rel {rel}");
    assert!(lmi.worst_margin > -1e-7, "{name}: LMI violated at the solution: {}", lmi.worst_margin);
    assert!(achieved <= backed.gamma * (1.0 + 1e-6), "{name}: closed loop {achieved} > {}", backed.gamma);
    assert!(achieved >= ric.gamma * (1.0 - 1e-6), "{name}: closed loop {achieved} below the optimum {}", ric.gamma);
    assert!(backed.worst_margin > -1e-7);
}

#[test]
fn two_state_lmi_matches_riccati() {
    check("plant_2", &plant_2());
}

#[test]
fn three_state_lmi_matches_riccati() {
    check("plant_3", &plant_3());
}

#[test]
fn four_state_two_input_lmi_matches_riccati() {
    check("plant_4", &plant_4());
}

/// Regression: nalgebra's Schur iteration (eps = f64::EPSILON) did not converge on this 4x4
/// Hamiltonian at gamma = 2 and 2.05, so the bisection treated achievable gammas as infeasible.
#[test]
fn eigenvalues_converge_on_stalling_hamiltonian() {
    let p = LtiPlant::new(
        DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 2.0, -0.1]),
        DMatrix::from_row_slice(2, 1, &[0.0, 1.0]),
        DMatrix::from_row_slice(2, 1, &[0.0, 1.0]),
        DMatrix::from_row_slice(1, 2, &[1.0, 0.0]),
    );
    for g in [1.2, 2.0, 2.05, 3.0] {
        assert!(synth::hinf_lti::are_solution(&p, g).is_some(), "gamma {g}");
    }
    // B1 = B2: the optimum is the degenerate gamma* = 1 (ARE solution unbounded as gamma -> 1).
    let ric = riccati_bisection(&p, 1e-8).unwrap();
    let lmi = synthesize_lmi(&p, 1e-9, &SolveOptions::default()).unwrap();
    assert!((ric.gamma - 1.0).abs() < 1e-6 && (lmi.gamma - 1.0).abs() < 1e-6, "{} {}", ric.gamma, lmi.gamma);
}
