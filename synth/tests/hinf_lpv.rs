//! Gridded parameter-dependent LMI: reduces to the LTI one, respects frozen-point lower bounds,
//! and holds on a finer grid.

use nalgebra::DMatrix;
use synth::hinf_lpv::{synthesize_lpv, tensor_grid, verify_on_grid, BasisFn, LpvPlant};
use synth::hinf_lti::{riccati_bisection, LtiPlant};
use synth::solve::SolveOptions;

fn a_of(rho: &[f64]) -> DMatrix<f64> {
    // Pendulum-like: the destabilising stiffness varies with cos(rho).
    DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 2.0 * rho[0].cos(), -0.1])
}
fn b1_of(_: &[f64]) -> DMatrix<f64> {
    // Not B2: with B1 = B2 the optimum is the degenerate gamma = 1 (ARE solution unbounded).
    DMatrix::from_row_slice(2, 1, &[1.0, 0.5])
}
fn b2_of(_: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(2, 1, &[0.0, 1.0])
}
fn c1_of(_: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(1, 2, &[1.0, 0.0])
}

/// The naive formulation repeats identical LMIs at rate vertices where no basis gradient is
/// non-zero (all `2^p` vertices, as the paper writes it): a degenerate SDP that Clarabel ends
/// `AlmostSolved` at 1e-9; 1e-8 is plenty for the 1e-5 comparisons below.
fn opts() -> SolveOptions {
    SolveOptions { tol: 1e-8, accept_almost_solved: true, ..SolveOptions::default() }
}

fn one(_: &[f64]) -> f64 {
    1.0
}
fn zero_grad(_: &[f64]) -> Vec<f64> {
    vec![0.0]
}
fn cos0(r: &[f64]) -> f64 {
    r[0].cos()
}
fn cos0_grad(r: &[f64]) -> Vec<f64> {
    vec![-r[0].sin()]
}

#[test]
fn constant_plant_reduces_to_lti() {
    let a0 = a_of(&[0.0]);
    let a = move |_: &[f64]| a0.clone();
    let plant = LpvPlant { a: &a, b1: &b1_of, b2: &b2_of, c1: &c1_of, c2: None, nx: 2 };
    let basis = [BasisFn { f: &one, grad: &zero_grad }];
    let grid = tensor_grid(&[(-1.0, 1.0)], &[3]);
    let d = synthesize_lpv(&plant, &basis, &grid, &[1.0], 1e-9, &opts()).unwrap();
    let lti = LtiPlant::new(a_of(&[0.0]), b1_of(&[]), b2_of(&[]), c1_of(&[]));
    let ric = riccati_bisection(&lti, 1e-10).unwrap();
    println!("constant plant: LPV gamma {} vs Riccati {}", d.gamma, ric.gamma);
    assert!(((d.gamma - ric.gamma) / ric.gamma).abs() < 1e-5);
}

#[test]
fn varying_plant_bounds_and_fine_grid() {
    let plant = LpvPlant { a: &a_of, b1: &b1_of, b2: &b2_of, c1: &c1_of, c2: None, nx: 2 };
    let range = [(-0.8, 0.8)];
    let grid = tensor_grid(&range, &[3]);
    let fine = tensor_grid(&range, &[17]);
    let opts = opts();
    let basis1 = [BasisFn { f: &one, grad: &zero_grad }];
    let basis2 = [BasisFn { f: &one, grad: &zero_grad }, BasisFn { f: &cos0, grad: &cos0_grad }];
    // Frozen-point lower bound: at each grid point the LMI implies the LTI one.
    let frozen = grid
        .iter()
        .map(|r| riccati_bisection(&LtiPlant::new(a_of(r), b1_of(r), b2_of(r), c1_of(r)), 1e-10).unwrap().gamma)
        .fold(0.0, f64::max);
    let d1 = synthesize_lpv(&plant, &basis1, &grid, &[3.0], 1e-9, &opts).unwrap();
    let d2_slow = synthesize_lpv(&plant, &basis2, &grid, &[0.0], 1e-9, &opts).unwrap();
    let d2 = synthesize_lpv(&plant, &basis2, &grid, &[3.0], 1e-9, &opts).unwrap();
    let m2 = verify_on_grid(&plant, &basis2, &d2, &fine, &[3.0]);
    println!(
        "frozen max {frozen:.6}; basis {{1}}: {:.6}; basis {{1, cos}} rate 0: {:.6}, rate 3: {:.6} \
         ({} LMIs, {:.2e} s); fine-grid (17 points) worst margin {m2:.2e}",
        d1.gamma, d2_slow.gamma, d2.gamma, d2.n_lmis, d2.solution.solve_time
    );
    assert!(d2_slow.gamma >= frozen * (1.0 - 1e-6));
    assert!(d2.gamma >= d2_slow.gamma * (1.0 - 1e-6), "a rate bound cannot help");
    assert!(d2.gamma <= d1.gamma * (1.0 + 1e-6), "a richer basis cannot hurt");
    // X(rho) > 0 at grid points (to the solver tolerance: the min-gamma X is nearly singular
    // and the degenerate naive SDP is solved to 1e-8 only).
    for r in &grid {
        assert!(synth::verify::min_eig(&d2.x_at(&basis2, r)) > -1e-8);
    }
    // Between grid points the LMI may be violated slightly; report, and bound it loosely.
    assert!(m2 > -1e-2, "fine-grid violation {m2}");
}
