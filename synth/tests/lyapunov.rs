//! Lyapunov LMIs with known answers: feasibility for a stable A, and
//! `min trace(P)  s.t.  A^T P + P A + I <= 0` whose solution is the Lyapunov equation's.

use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus};
use nalgebra::DMatrix;
use synth::hinf_lti::lyapunov;
use synth::lmi::{AffineMat, Problem, SymVar};
use synth::solve::{solve, SolveError, SolveOptions};
use synth::svec::svec_index;
use synth::verify::{min_eig, worst_margin};

fn stable_a() -> DMatrix<f64> {
    // Eigenvalues -1, -2, -3; non-normal, so P has sizeable off-diagonal entries (exercises the sqrt 2 scaling).
    DMatrix::from_row_slice(3, 3, &[-1.0, 4.0, 1.0, 0.0, -2.0, 3.0, 0.0, 0.0, -3.0])
}

fn lyap_expr(a: &DMatrix<f64>, p: &SymVar) -> AffineMat {
    let pe = p.expr();
    pe.lmul(&a.transpose()).add(&pe.rmul(a))
}

fn trace_problem(a: &DMatrix<f64>) -> (Problem, SymVar) {
    let n = a.nrows();
    let mut prob = Problem::new();
    let p = prob.add_sym(n);
    prob.add_objective_trace(&p, 1.0);
    let e = lyap_expr(a, &p).add(&AffineMat::constant(DMatrix::identity(n, n)));
    prob.add_nsd("AtP+PA+I<=0", e, 0.0);
    (prob, p)
}

#[test]
fn feasibility_for_stable_a() {
    let a = stable_a();
    let mut prob = Problem::new();
    let p = prob.add_sym(3);
    prob.add_nsd("AtP+PA<0", lyap_expr(&a, &p), 1e-3);
    prob.add_psd("P>0", p.expr(), 1e-3);
    // Bound the scale: P <= I (otherwise any feasible point times a large factor is feasible too).
    prob.add_nsd("P<=I", p.expr().sub(&AffineMat::constant(DMatrix::identity(3, 3))), 0.0);
    let sol = solve(&prob, &SolveOptions::default()).expect("feasible");
    let pv = sol.sym_value(&p);
    let (wm, _) = worst_margin(&prob, &sol.x);
    assert!(wm >= 1e-3 * (1.0 - 1e-6), "margin {wm}");
    assert!(min_eig(&pv) > 0.0);
}

#[test]
fn infeasible_for_unstable_a() {
    let a = DMatrix::from_row_slice(2, 2, &[0.5, 1.0, 0.0, -1.0]);
    let mut prob = Problem::new();
    let p = prob.add_sym(2);
    prob.add_nsd("AtP+PA<0", lyap_expr(&a, &p), 1e-3);
    prob.add_psd("P>0", p.expr(), 1e-3);
    match solve(&prob, &SolveOptions::default()) {
        Err(SolveError::NotSolved { status, .. }) => {
            assert!(
                matches!(status, SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible),
                "{status:?}"
            )
        }
        other => panic!("expected infeasibility, got {other:?}"),
    }
}

#[test]
fn min_trace_equals_lyapunov_solution() {
    let a = stable_a();
    let p0 = lyapunov(&a, &DMatrix::identity(3, 3));
    let (prob, p) = trace_problem(&a);
    let sol = solve(&prob, &SolveOptions::default()).expect("solved");
    let pv = sol.sym_value(&p);
    let err = (&pv - &p0).abs().max() / p0.abs().max();
    println!(
        "trace LMI {} vs Lyapunov {}; max rel entry error {err:.2e}; {} iterations, {:.2e} s",
        sol.objective,
        p0.trace(),
        sol.iterations,
        sol.solve_time
    );
    assert!(p0[(0, 1)].abs() > 0.1 && p0[(1, 2)].abs() > 0.1, "test needs off-diagonal entries: {p0}");
    assert!((sol.objective - p0.trace()).abs() < 1e-6 * p0.trace());
    assert!(err < 1e-5, "P = {pv}, P0 = {p0}");
}

fn lambda_max_problem(m: &DMatrix<f64>) -> (Problem, synth::lmi::Var) {
    // min t  s.t.  M - t I <= 0: the optimum is lambda_max(M); the optimal slack t I - M is a
    // nonzero singular matrix with off-diagonal entries, so the cone's scaling matters.
    let mut prob = Problem::new();
    let t = prob.add_scalar();
    prob.add_objective(t, 1.0);
    let n = m.nrows();
    prob.add_nsd("M-tI<=0", AffineMat::constant(m.clone()).sub(&AffineMat::var_times(t, DMatrix::identity(n, n))), 0.0);
    (prob, t)
}

#[test]
fn lambda_max_by_lmi() {
    let m = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
    let (prob, t) = lambda_max_problem(&m);
    let sol = solve(&prob, &SolveOptions::default()).unwrap();
    assert!((sol.value(t) - 3.0).abs() < 1e-7, "{}", sol.value(t));
}

/// The same problem with the off-diagonal rows unscaled (svec without sqrt 2) still reports
/// `Solved`, but Clarabel then reads the off-diagonal 2 as 2/sqrt 2 and returns 1 + sqrt 2
/// instead of 3: the sqrt 2 convention matters.
/// (The Lyapunov trace problem would not notice: its optimal slack is the zero matrix.)
#[test]
fn wrong_svec_scaling_still_solves_but_wrongly() {
    let m = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
    let n = 2;
    let (prob, _t) = lambda_max_problem(&m);
    let mut asm = prob.assemble();
    let off: Vec<bool> = (0..n).flat_map(|c| (0..=c).map(move |r| r != c)).collect();
    assert_eq!(off.len(), asm.b.len());
    assert!(!off[svec_index(0, 0)] && off[svec_index(0, 1)]);
    for (row, v) in asm.a.rowval.iter().zip(asm.a.nzval.iter_mut()) {
        if off[*row] {
            *v /= std::f64::consts::SQRT_2;
        }
    }
    for (i, v) in asm.b.iter_mut().enumerate() {
        if off[i] {
            *v /= std::f64::consts::SQRT_2;
        }
    }
    let settings = DefaultSettings { verbose: false, ..DefaultSettings::default() };
    let mut s = DefaultSolver::new(&asm.p, &asm.q, &asm.a, &asm.b, &asm.cones, settings).unwrap();
    s.solve();
    assert_eq!(s.solution.status, SolverStatus::Solved);
    println!("wrong scaling: lambda_max {} instead of 3", s.solution.obj_val);
    assert!((s.solution.obj_val - 3.0).abs() > 0.5);
    assert!((s.solution.obj_val - (1.0 + std::f64::consts::SQRT_2)).abs() < 1e-6);
}
