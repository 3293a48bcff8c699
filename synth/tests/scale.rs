//! Size of the biped problem (10 states, 5 inputs, 5 disturbances, z = [x; u], 3 parameters,
//! 3x3x3 grid, 8 rate vertices, basis {1, cos rho_1, cos rho_2, cos rho_3}) on a synthetic plant
//! with the controller's structure (double integrator errors + parameter-dependent coupling).
//! Ignored by default; run with `--ignored --nocapture` to measure. Since issue 4
//! `synthesize_lpv` is the naive formulation with all 8 rate vertices at every point (216 + 27
//! LMIs, about 4x slower than the 152 measured below); the biped's own design and timings are in
//! `master/tests/synth.rs` and `docs/benchmarks.md`.
//!
//! Note: like `controller::lpv::b_matrix`, B1 = B2 (matched disturbance). With `z2 = u` the
//! optimum is then the degenerate gamma* = 1 (u = -w cancels w at cost |u| = |w|; X(rho)
//! tends to singular, the gain to infinity): measured 1.00000 here. The paper's gamma = 1.5
//! must come from its (unstated) weights, e.g. `z2 = R^(1/2) u` (use `B2 R^(-1/2)`).

use nalgebra::DMatrix;
use synth::hinf_lpv::{synthesize_lpv, tensor_grid, verify_on_grid, BasisFn, LpvPlant};
use synth::solve::SolveOptions;

#[test]
#[ignore]
fn biped_sized_problem() {
    let a = |r: &[f64]| {
        let mut a = DMatrix::zeros(10, 10);
        for i in 0..5 {
            a[(i, 5 + i)] = 1.0;
            for j in 0..5 {
                a[(5 + i, j)] = 0.3 * ((i + 2 * j) % 3) as f64 * (1.0 + 0.5 * r[(i + j) % 3].cos())
                    - if i == j { 0.5 } else { 0.0 };
            }
        }
        a
    };
    let bw = |_: &[f64]| {
        let mut b = DMatrix::zeros(10, 5);
        for i in 0..5 {
            b[(5 + i, i)] = 1.0;
        }
        b
    };
    let c1 = |_: &[f64]| DMatrix::identity(10, 10);
    let plant = LpvPlant { a: &a, b1: &bw, b2: &bw, c1: &c1, c2: None, nx: 10 };
    let one = |_: &[f64]| 1.0;
    let g0 = |_: &[f64]| vec![0.0; 3];
    let f1 = |r: &[f64]| r[0].cos();
    let d1 = |r: &[f64]| vec![-r[0].sin(), 0.0, 0.0];
    let f2 = |r: &[f64]| r[1].cos();
    let d2 = |r: &[f64]| vec![0.0, -r[1].sin(), 0.0];
    let f3 = |r: &[f64]| r[2].cos();
    let d3 = |r: &[f64]| vec![0.0, 0.0, -r[2].sin()];
    let basis = [
        BasisFn { f: &one, grad: &g0 },
        BasisFn { f: &f1, grad: &d1 },
        BasisFn { f: &f2, grad: &d2 },
        BasisFn { f: &f3, grad: &d3 },
    ];
    let ranges = [(-0.3, 0.3), (-0.4, 0.4), (-0.8, 0.8)];
    let rates = [1.5, 2.0, 3.0];
    // Default tol 1e-9 ends AlmostSolved at this size; 1e-7 is plenty for gamma.
    let opts = SolveOptions { tol: 1e-7, accept_almost_solved: true, ..SolveOptions::default() };
    let t0 = std::time::Instant::now();
    let d = synthesize_lpv(&plant, &basis, &tensor_grid(&ranges, &[3, 3, 3]), &rates, 1e-8, &opts).unwrap();
    let total = t0.elapsed().as_secs_f64();
    let m = verify_on_grid(&plant, &basis, &d, &tensor_grid(&ranges, &[5, 5, 5]), &rates);
    println!(
        "{:?}: gamma {:.5}; {} LMIs, {} variables; {} iterations; clarabel {:.2} s, build+solve {total:.2} s; 5x5x5 grid margin {m:.2e}",
        d.solution.status, d.gamma, d.n_lmis, d.solution.x.len(), d.solution.iterations, d.solution.solve_time
    );
}
