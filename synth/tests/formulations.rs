//! The structured formulation (Schur complement in eta = gamma^-2, active rate vertices, X > 0 at
//! distinct points) against the naive one (the paper's LMI), and the cross term C2 against the
//! Riccati reference.

use nalgebra::DMatrix;
use synth::hinf_lpv::{
    distinct_basis_points, synthesize, tensor_grid, verify_design, BasisFn, Formulation, LpvPlant, Margins, Objective,
};
use synth::hinf_lti::{closed_loop, hinf_norm, riccati_bisection, LtiPlant};
use synth::solve::SolveOptions;

fn a_lti() -> DMatrix<f64> {
    DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 1.5, -0.2, 0.4, -0.3, 0.5, -1.0])
}
fn b1_lti() -> DMatrix<f64> {
    DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.5, 0.2, 0.0, 1.0])
}
fn b2_lti() -> DMatrix<f64> {
    DMatrix::from_row_slice(3, 1, &[0.0, 1.0, 0.3])
}
fn c1_lti() -> DMatrix<f64> {
    DMatrix::from_row_slice(2, 3, &[1.0, 0.0, 0.0, 0.0, 0.0, 0.5])
}
fn c2_lti() -> DMatrix<f64> {
    DMatrix::from_row_slice(1, 3, &[0.4, -0.3, 0.8])
}

fn one(_: &[f64]) -> f64 {
    1.0
}
fn zero_grad(r: &[f64]) -> Vec<f64> {
    vec![0.0; r.len()]
}

/// LTI with z = [C1 x; C2 x + u]: the LMI (A^ = A - B2 C2) gives the Riccati optimum of the
/// cross-term problem, and the gain u = -(B2^T X^-1 + C2) x achieves it on the original plant.
#[test]
fn cross_term_lti_matches_riccati() {
    let a = |_: &[f64]| a_lti();
    let b1 = |_: &[f64]| b1_lti();
    let b2 = |_: &[f64]| b2_lti();
    let c1 = |_: &[f64]| c1_lti();
    let c2 = |_: &[f64]| c2_lti();
    let plant = LpvPlant { a: &a, b1: &b1, b2: &b2, c1: &c1, c2: Some(&c2), nx: 3 };
    let basis = [BasisFn { f: &one, grad: &zero_grad }];
    let grid = vec![vec![0.0]];
    // Reference: the cross-term ARE (D12 = [0; I], D12^T C = C2) is the C2 = 0 ARE for A - B2 C2.
    let reference =
        riccati_bisection(&LtiPlant::new(a_lti() - b2_lti() * c2_lti(), b1_lti(), b2_lti(), c1_lti()), 1e-10).unwrap();
    let no_cross = riccati_bisection(&LtiPlant::new(a_lti(), b1_lti(), b2_lti(), c1_lti()), 1e-10).unwrap();
    assert!((reference.gamma - no_cross.gamma).abs() > 1e-3, "the test should exercise C2");
    let opts = SolveOptions::default();
    for f in [Formulation::Naive, Formulation::Structured] {
        let d =
            synthesize(&plant, &basis, &grid, &[0.0], f, Objective::MinGamma, Margins::uniform(1e-9), &opts).unwrap();
        println!(
            "{f:?}: LMI gamma {:.8}, Riccati (cross term) {:.8}, Riccati (C2 = 0) {:.8}",
            d.gamma, reference.gamma, no_cross.gamma
        );
        assert!(((d.gamma - reference.gamma) / reference.gamma).abs() < 1e-5, "{f:?}");
    }
    // A backed-off design: its gain meets gamma on the original plant, z2 = C2 x + u.
    let gamma = 1.2 * reference.gamma;
    let d = synthesize(
        &plant,
        &basis,
        &grid,
        &[0.0],
        Formulation::Structured,
        Objective::FixedGamma(gamma),
        Margins::uniform(1e-9),
        &opts,
    )
    .unwrap();
    let k = b2_lti().transpose() * d.xs[0].clone().try_inverse().unwrap() + c2_lti();
    let (acl, bcl, _) = closed_loop(&LtiPlant::new(a_lti(), b1_lti(), b2_lti(), c1_lti()), &k);
    let mut ccl = DMatrix::zeros(3, 3);
    ccl.view_mut((0, 0), (2, 3)).copy_from(&c1_lti());
    ccl.view_mut((2, 0), (1, 3)).copy_from(&(c2_lti() - &k));
    let norm = hinf_norm(&acl, &bcl, &ccl, 1e-8);
    println!("fixed gamma {gamma:.6}: closed-loop norm {norm:.6}");
    assert!(norm <= gamma * (1.0 + 1e-6) && norm >= reference.gamma * (1.0 - 1e-6));
}

fn a_lpv(r: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(
        3,
        3,
        &[0.0, 1.0, 0.0, 2.0 * r[0].cos(), -0.1, 0.3 * r[1].cos(), 0.0, 0.2, -0.5 - 0.4 * r[1].sin()],
    )
}
fn f1(r: &[f64]) -> f64 {
    r[0].cos()
}
fn g1(r: &[f64]) -> Vec<f64> {
    vec![-r[0].sin(), 0.0]
}
fn f2(r: &[f64]) -> f64 {
    r[1].cos()
}
fn g2(r: &[f64]) -> Vec<f64> {
    vec![0.0, -r[1].sin()]
}

#[test]
fn structured_and_naive_agree_on_an_lpv_problem() {
    let b1 = |_: &[f64]| b1_lti();
    let b2 = |_: &[f64]| b2_lti();
    let c1 = |_: &[f64]| DMatrix::identity(3, 3);
    let c2 = |_: &[f64]| c2_lti() * 0.5;
    let plant = LpvPlant { a: &a_lpv, b1: &b1, b2: &b2, c1: &c1, c2: Some(&c2), nx: 3 };
    let basis = [BasisFn { f: &one, grad: &zero_grad }, BasisFn { f: &f1, grad: &g1 }, BasisFn { f: &f2, grad: &g2 }];
    let ranges = [(-0.6, 0.6), (-0.8, 0.8)];
    let grid = tensor_grid(&ranges, &[3, 3]);
    assert_eq!(distinct_basis_points(&basis, &grid).len(), 4, "cos is even: 4 distinct X on a symmetric 3x3 grid");
    let rates = [1.0, 2.0];
    let opts = SolveOptions { tol: 1e-8, accept_almost_solved: true, ..SolveOptions::default() };
    let m = Margins::uniform(1e-9);
    let naive = synthesize(&plant, &basis, &grid, &rates, Formulation::Naive, Objective::MinGamma, m, &opts).unwrap();
    let structured =
        synthesize(&plant, &basis, &grid, &rates, Formulation::Structured, Objective::MinGamma, m, &opts).unwrap();
    println!(
        "min gamma: naive {:.8} ({} LMIs), structured {:.8} ({} LMIs)",
        naive.gamma, naive.n_lmis, structured.gamma, structured.n_lmis
    );
    // Naive: 9 points x 4 vertices + 9 X > 0. Structured: vertices only where sin != 0
    // ((1 + 2 + 2)^2 = 25) + 4 distinct X.
    assert_eq!(naive.n_lmis, 45);
    assert_eq!(structured.n_lmis, 29);
    assert!(((naive.gamma - structured.gamma) / naive.gamma).abs() < 1e-5);
    // Fixed gamma, max t: same optimum t.
    let gamma = 1.3 * naive.gamma;
    let fixed = Objective::FixedGamma(gamma);
    let tn = synthesize(&plant, &basis, &grid, &rates, Formulation::Naive, fixed, m, &opts).unwrap();
    let ts = synthesize(&plant, &basis, &grid, &rates, Formulation::Structured, fixed, m, &opts).unwrap();
    let (tn_t, ts_t) = (tn.x_lower_bound.unwrap(), ts.x_lower_bound.unwrap());
    println!("gamma {gamma:.6}: max t naive {tn_t:.8}, structured {ts_t:.8}");
    assert!(((tn_t - ts_t) / tn_t).abs() < 1e-5);
    // Both designs meet the naive LMIs on their grid (eps = 0 verification).
    for d in [&tn, &ts] {
        let v = verify_design(&plant, &basis, &d.xs, gamma, &grid, &rates).unwrap();
        assert!(v.worst_margin >= -1e-9, "{v:?}");
        assert_eq!(v.n_checked, 9 * 4 + 9);
    }
}

#[test]
fn bad_inputs_are_errors() {
    let b = |_: &[f64]| b1_lti();
    let a = |_: &[f64]| a_lti();
    let c1 = |_: &[f64]| c1_lti();
    let plant = LpvPlant { a: &a, b1: &b, b2: &b, c1: &c1, c2: None, nx: 3 };
    let basis = [BasisFn { f: &one, grad: &zero_grad }];
    let opts = SolveOptions::default();
    let m = Margins::uniform(0.0);
    let e =
        synthesize(&plant, &basis, &[vec![0.0, 1.0]], &[1.0], Formulation::Structured, Objective::MinGamma, m, &opts)
            .unwrap_err();
    assert!(e.to_string().contains("parameters"), "{e}");
    let e = synthesize(
        &plant,
        &basis,
        &[vec![0.0]],
        &[1.0],
        Formulation::Structured,
        Objective::FixedGamma(-1.0),
        m,
        &opts,
    )
    .unwrap_err();
    assert!(e.to_string().contains("gamma"), "{e}");
    let wrong = LpvPlant { nx: 4, ..plant };
    let e = synthesize(&wrong, &basis, &[vec![0.0]], &[1.0], Formulation::Naive, Objective::MinGamma, m, &opts)
        .unwrap_err();
    assert!(e.to_string().contains("shapes"), "{e}");
}
