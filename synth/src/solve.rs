//! Solve an assembled [`Problem`] with Clarabel's interior-point method.

use std::fmt;
use std::time::{Duration, Instant};

use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus};

use crate::lmi::{Problem, SymVar, Var};

/// Which SDP solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Backend {
    /// Clarabel (in process; the default).
    #[default]
    Clarabel,
    /// The external `csdp` binary through an SDPA file ([`crate::csdp`]); only `verbose` and
    /// `accept_almost_solved` apply, CSDP uses its default parameters.
    Csdp,
}

/// Solver options (mapped onto `clarabel::solver::DefaultSettings`).
#[derive(Clone, Debug)]
pub struct SolveOptions {
    /// The solver.
    pub backend: Backend,
    /// Print Clarabel's iteration log.
    pub verbose: bool,
    /// Iteration limit.
    pub max_iter: u32,
    /// Used for Clarabel's `tol_gap_abs`, `tol_gap_rel` and `tol_feas`.
    pub tol: f64,
    /// Accept `AlmostSolved` (reduced accuracy) as a solution instead of an error.
    pub accept_almost_solved: bool,
    /// Clarabel's `direct_solve_method`: `"auto"`, `"qdldl"` or `"faer"` (supernodal, multithreaded).
    pub direct_solve_method: String,
    /// Clarabel's `static_regularization_enable`.
    pub static_regularization: bool,
    /// Clarabel's `chordal_decomposition_enable` (exploits sparsity patterns of the PSD cones).
    pub chordal_decomposition: bool,
    /// Clarabel's `max_threads` (0: its own choice).
    pub max_threads: u32,
    /// Clarabel's `iterative_refinement_max_iter` (0 disables the refinement).
    pub refine_max_iter: u32,
}

impl Default for SolveOptions {
    /// Clarabel's defaults except the tolerance (1e-9).
    fn default() -> Self {
        Self {
            backend: Backend::Clarabel,
            verbose: false,
            max_iter: 200,
            tol: 1e-9,
            accept_almost_solved: false,
            direct_solve_method: "auto".into(),
            static_regularization: true,
            chordal_decomposition: true,
            max_threads: 0,
            refine_max_iter: 10,
        }
    }
}

/// A solution reported `Solved` (or `AlmostSolved` if accepted) by Clarabel.
#[derive(Clone, Debug)]
pub struct Solution {
    /// Clarabel's status.
    pub status: SolverStatus,
    /// Primal objective `c^T x`.
    pub objective: f64,
    /// Dual objective.
    pub objective_dual: f64,
    /// Primal solution (all scalar decision variables).
    pub x: Vec<f64>,
    /// Clarabel's own solve time (seconds, includes its setup).
    pub solve_time: f64,
    /// Wall time of assembly + solver setup + solve.
    pub wall_time: Duration,
    /// Interior-point iterations.
    pub iterations: u32,
}

impl Solution {
    /// Value of a scalar variable.
    pub fn value(&self, v: Var) -> f64 {
        self.x[v.0]
    }

    /// Value of a symmetric matrix variable.
    pub fn sym_value(&self, v: &SymVar) -> nalgebra::DMatrix<f64> {
        v.value(&self.x)
    }
}

/// Why no solution was returned.
#[derive(Clone, Debug)]
pub enum SolveError {
    /// Clarabel refused the data (dimension or settings error).
    Setup(String),
    /// Clarabel finished with a status other than `Solved` (e.g. `PrimalInfeasible`:
    /// the LMIs have no solution with the requested margins).
    NotSolved {
        /// The status reported.
        status: SolverStatus,
        /// Iterations used.
        iterations: u32,
    },
}

impl fmt::Display for SolveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SolveError::Setup(e) => write!(f, "Clarabel setup failed: {e}"),
            SolveError::NotSolved { status, iterations } => {
                write!(f, "Clarabel finished with status {status:?} after {iterations} iterations")
            }
        }
    }
}

impl std::error::Error for SolveError {}

/// Assemble `problem` and solve it with Clarabel (or CSDP, see [`Backend`]).
pub fn solve(problem: &Problem, opts: &SolveOptions) -> Result<Solution, SolveError> {
    if opts.backend == Backend::Csdp {
        return crate::csdp::solve_csdp(problem, opts);
    }
    let t0 = Instant::now();
    let asm = problem.assemble();
    let settings = DefaultSettingsBuilder::default()
        .verbose(opts.verbose)
        .max_iter(opts.max_iter)
        .tol_gap_abs(opts.tol)
        .tol_gap_rel(opts.tol)
        .tol_feas(opts.tol)
        .direct_solve_method(opts.direct_solve_method.clone())
        .static_regularization_enable(opts.static_regularization)
        .chordal_decomposition_enable(opts.chordal_decomposition)
        .max_threads(opts.max_threads)
        .iterative_refinement_enable(opts.refine_max_iter > 0)
        .iterative_refinement_max_iter(opts.refine_max_iter)
        .build()
        .map_err(|e| SolveError::Setup(e.to_string()))?;
    if !["auto", "qdldl", "faer"].contains(&opts.direct_solve_method.as_str()) {
        // Clarabel panics on an unknown method.
        return Err(SolveError::Setup(format!("unknown direct_solve_method {:?}", opts.direct_solve_method)));
    }
    let mut solver = DefaultSolver::new(&asm.p, &asm.q, &asm.a, &asm.b, &asm.cones, settings)
        .map_err(|e| SolveError::Setup(e.to_string()))?;
    solver.solve();
    let s = &solver.solution;
    let ok = s.status == SolverStatus::Solved || (opts.accept_almost_solved && s.status == SolverStatus::AlmostSolved);
    if !ok {
        return Err(SolveError::NotSolved { status: s.status, iterations: s.iterations });
    }
    Ok(Solution {
        status: s.status,
        objective: s.obj_val,
        objective_dual: s.obj_val_dual,
        x: s.x.clone(),
        solve_time: s.solve_time,
        wall_time: t0.elapsed(),
        iterations: s.iterations,
    })
}
