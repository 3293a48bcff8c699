//! Optional second backend: the external CSDP solver (`csdp` on the `PATH`, Debian package
//! `coinor-csdp`), fed the problem through the SDPA export ([`crate::sdpa`]).
//!
//! CSDP's dual problem is `min a^T y s.t. sum_i y_i A_i - C = Z >= 0`; for an SDPA file it takes
//! `a = c`, `C = F_0`, `A_i = F_i`, so `y` is our `x` (see the sign convention of
//! [`crate::sdpa`]). The first line of its solution file is `y`. CSDP runs in a fresh temporary
//! directory with its default parameters (no `param.csdp`: tolerances 1e-8, at most 100
//! iterations), single-threaded. Unlike Clarabel's KKT system, its Schur complement exploits the
//! sparsity of the `F_i`, which is what makes it faster on the biped's problem.

use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use clarabel::solver::SolverStatus;

use crate::lmi::Problem;
use crate::solve::{Solution, SolveError, SolveOptions};

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// Solve `problem` with the external `csdp` binary. Exit code 0 is `Solved`, 3 ("partial
/// success") `AlmostSolved` (accepted only with `opts.accept_almost_solved`); anything else is an
/// error (1 primal, 2 dual infeasible, 4 iteration limit, ...).
pub fn solve_csdp(problem: &Problem, opts: &SolveOptions) -> Result<Solution, SolveError> {
    let t0 = Instant::now();
    let dir = std::env::temp_dir().join(format!(
        "synth-csdp-{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir).map_err(|e| SolveError::Setup(format!("{}: {e}", dir.display())))?;
    let result = run(problem, opts, &dir, t0);
    let _ = std::fs::remove_dir_all(&dir);
    result
}

fn run(problem: &Problem, opts: &SolveOptions, dir: &std::path::Path, t0: Instant) -> Result<Solution, SolveError> {
    let input = dir.join("problem.dat-s");
    let output = dir.join("problem.sol");
    let file = std::fs::File::create(&input).map_err(|e| SolveError::Setup(format!("{}: {e}", input.display())))?;
    let mut w = std::io::BufWriter::new(file);
    crate::sdpa::write_sdpa(problem, "synth problem for CSDP", &mut w)
        .and_then(|_| std::io::Write::flush(&mut w))
        .map_err(|e| SolveError::Setup(format!("{}: {e}", input.display())))?;
    drop(w);
    let t_solve = Instant::now();
    let out = Command::new("csdp")
        .arg(&input)
        .arg(&output)
        .current_dir(dir)
        .output()
        .map_err(|e| SolveError::Setup(format!("cannot run csdp (install coinor-csdp): {e}")))?;
    let solve_time = t_solve.elapsed().as_secs_f64();
    let log = String::from_utf8_lossy(&out.stdout);
    if opts.verbose {
        print!("{log}");
    }
    let iterations = log.lines().filter(|l| l.starts_with("Iter:")).count() as u32;
    let status = match out.status.code() {
        Some(0) => SolverStatus::Solved,
        Some(3) if opts.accept_almost_solved => SolverStatus::AlmostSolved,
        Some(3) => return Err(SolveError::NotSolved { status: SolverStatus::AlmostSolved, iterations }),
        Some(1) => return Err(SolveError::NotSolved { status: SolverStatus::PrimalInfeasible, iterations }),
        Some(2) => return Err(SolveError::NotSolved { status: SolverStatus::DualInfeasible, iterations }),
        Some(4) => return Err(SolveError::NotSolved { status: SolverStatus::MaxIterations, iterations }),
        code => {
            return Err(SolveError::Setup(format!(
                "csdp failed with exit code {code:?}: {}",
                log.lines().last().unwrap_or("")
            )))
        }
    };
    let text = std::fs::read_to_string(&output).map_err(|e| SolveError::Setup(format!("{}: {e}", output.display())))?;
    let x = text
        .lines()
        .next()
        .unwrap_or("")
        .split_whitespace()
        .map(|v| v.parse::<f64>().map_err(|e| SolveError::Setup(format!("csdp solution: {v:?}: {e}"))))
        .collect::<Result<Vec<f64>, _>>()?;
    if x.len() != problem.n_vars() {
        return Err(SolveError::Setup(format!(
            "csdp solution has {} values for {} variables",
            x.len(),
            problem.n_vars()
        )));
    }
    let objective: f64 = x.iter().zip(problem.objective()).map(|(a, b)| a * b).sum();
    let dual = log
        .lines()
        .find_map(|l| l.strip_prefix("Primal objective value:"))
        .and_then(|v| v.trim().parse::<f64>().ok())
        // CSDP's primal is max tr(C X): our dual objective is its primal value.
        .unwrap_or(f64::NAN);
    Ok(Solution { status, objective, objective_dual: dual, x, solve_time, wall_time: t0.elapsed(), iterations })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lmi::AffineMat;
    use nalgebra::DMatrix;

    fn have_csdp() -> bool {
        Command::new("csdp").arg("--help").output().is_ok()
    }

    #[test]
    fn csdp_and_clarabel_agree_on_a_lyapunov_problem() {
        if !have_csdp() {
            eprintln!("csdp not installed: skipped");
            return;
        }
        // min trace(P) s.t. A^T P + P A + I <= 0 (the Lyapunov solution).
        let a = DMatrix::from_row_slice(3, 3, &[-1.0, 4.0, 1.0, 0.0, -2.0, 3.0, 0.0, 0.0, -3.0]);
        let mut p = Problem::new();
        let x = p.add_sym(3);
        p.add_objective_trace(&x, 1.0);
        let e =
            x.expr().lmul(&a.transpose()).add(&x.expr().rmul(&a)).add(&AffineMat::constant(DMatrix::identity(3, 3)));
        p.add_nsd("lyap", e, 0.0);
        let c = crate::solve::solve(&p, &SolveOptions::default()).unwrap();
        let s = solve_csdp(&p, &SolveOptions::default()).unwrap();
        assert!(
            (c.objective - s.objective).abs() < 1e-6 * (1.0 + c.objective.abs()),
            "{} vs {}",
            c.objective,
            s.objective
        );
        assert!((c.sym_value(&x) - s.sym_value(&x)).abs().max() < 1e-5);
    }
}
