//! The biped's nonlinear H-infinity design (paper section 3.1 and 4.1): the gridded LMI of
//! [`crate::hinf_lpv`] on the quasi-LPV model of `controller::lpv` (eq. 22-26), one design per
//! sub-phase before the knee strike ([`Phase::Flat`], [`Phase::Toe`]), written as the
//! controller's [`HinfDesign`].
//!
//! **Plant.** `x~' = A(rho) x~ + B1 w + B2 u` with `A(rho) = controller::lpv::a_of_rho` at a
//! reference state (a parameter: `biped synth` uses the limit cycle half-way to the knee
//! strike), `B1 = B2 = [I; 0]`, `rho = (q2~, q3~, q4~)` on the paper's box with rate bounds.
//!
//! **Weights.** `z = [Q^(1/2) x~; R^(1/2) u + C2 x~]`: in the normalised coordinates of
//! [`crate::hinf_lpv`] `C1 = Q^(1/2)`, `B2' = B2 R^(-1/2)`, and the cross term `C2` (`5 x 10`) is
//! folded into `A^ = A - B2' C2`. The law (`controller::hinf`) is
//! `u = -R^(-1/2) (R^(-1/2) B2^T X(rho)^-1 + C2) x~`.
//!
//! **Two steps** ([`synthesize_phase`]): (1) minimise gamma -> `gamma_min`; (2) fix the design
//! gamma (the paper's 1.5 when `gamma_min < 1.5`, else `1.05 gamma_min`, or the caller's) and
//! maximise `t` with `X(rho) >= t I` on the grid. Step 2 matters: with `B1 = B2` and `R = I`
//! gamma = 1 is the infimum, approached only with `X` singular and the gain unbounded.
//! Step 2 imposes eq. 21 with a margin (`<= -margin I` on the grid, default 1e-2): its solution
//! is otherwise tight at the grid points and slightly violated between them; the margin is
//! doubled until the design passes the verification below.
//!
//! **Verification** ([`verify_hinf_design`]): from the design record alone (reference state,
//! weights, box, rates), the paper's naive LMI at the design gamma, every rate vertex, and
//! `X(rho) > 0` on a finer grid with `eps = 0`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use controller::hinf::{basis, basis_gradient, HinfDesign, N_BASIS};
use controller::lpv::{a_of_rho, b_matrix, Phase, RHO_BOX, RHO_RATE};
use nalgebra::{DMatrix, SMatrix};
use plant::dynamics::Model;

use crate::hinf_lpv::{
    build_problem, solve_problem, tensor_grid, verify_design, BasisFn, Formulation, LpvPlant, LpvProblem, Margins,
    Objective, Verification,
};
use crate::solve::SolveOptions;

/// The paper's best gamma (section 4.1).
pub const PAPER_GAMMA: f64 = 1.5;

/// Number of states, inputs.
const NX: usize = 10;
const NU: usize = 5;

/// Everything a phase's synthesis needs.
#[derive(Clone, Debug)]
pub struct BipedSynthConfig {
    /// Sub-phase.
    pub phase: Phase,
    /// Reference state (`q`, plant order) at which `A(rho)` is evaluated.
    pub reference_q: [f64; 6],
    /// Reference velocities.
    pub reference_qd: [f64; 6],
    /// `Q` (10 x 10, symmetric positive semidefinite).
    pub q_weight: DMatrix<f64>,
    /// `R` (5 x 5, symmetric positive definite).
    pub r_weight: DMatrix<f64>,
    /// Cross term `C2` (5 x 10, normalised coordinates).
    pub c2: DMatrix<f64>,
    /// Grid points per parameter of the synthesis.
    pub grid: [usize; 3],
    /// Scheduling box.
    pub rho_box: [[f64; 2]; 3],
    /// Rate bounds.
    pub rho_rate: [f64; 3],
    /// Design gamma (`None`: [`default_design_gamma`]).
    pub gamma: Option<f64>,
    /// Grid points per parameter of the verification.
    pub verify_grid: [usize; 3],
    /// LMI formulation.
    pub formulation: Formulation,
    /// Margin of every LMI of step 1 and of `X(rho) > 0` in step 2.
    pub eps: f64,
    /// Initial margin of the eq. 21 LMIs in step 2 (`<= -margin I` at the grid points): the
    /// maximal-`t` design is tight on the grid and would be violated slightly between its
    /// points; the margin is doubled (up to [`BipedSynthConfig::max_margin_doublings`] times)
    /// until the design passes the verification.
    pub design_margin: f64,
    /// See `design_margin`.
    pub max_margin_doublings: usize,
    /// Solver options (both steps).
    pub solve: SolveOptions,
}

impl BipedSynthConfig {
    /// The paper's setting (box, rates, 3x3x3 grid, 9x9x9 verification) with `Q = I`, `R = I`,
    /// `C2 = 0`, the structured formulation, `eps = 1e-7` and Clarabel at tolerance 1e-8
    /// (accepting `AlmostSolved`: the min-gamma step approaches a singular `X`).
    pub fn paper(phase: Phase, reference_q: [f64; 6], reference_qd: [f64; 6]) -> Self {
        Self {
            phase,
            reference_q,
            reference_qd,
            q_weight: DMatrix::identity(NX, NX),
            r_weight: DMatrix::identity(NU, NU),
            c2: DMatrix::zeros(NU, NX),
            grid: [3, 3, 3],
            rho_box: RHO_BOX,
            rho_rate: RHO_RATE,
            gamma: None,
            verify_grid: [9, 9, 9],
            formulation: Formulation::Structured,
            eps: 1e-7,
            design_margin: 1e-2,
            max_margin_doublings: 4,
            solve: SolveOptions { tol: 1e-8, accept_almost_solved: true, ..SolveOptions::default() },
        }
    }
}

/// The design gamma used when none is given: [`PAPER_GAMMA`] if `gamma_min` is below it, else
/// `1.05 gamma_min`.
pub fn default_design_gamma(gamma_min: f64) -> f64 {
    if gamma_min < PAPER_GAMMA {
        PAPER_GAMMA
    } else {
        1.05 * gamma_min
    }
}

/// Name of a phase in the gains file.
pub fn phase_name(phase: Phase) -> &'static str {
    match phase {
        Phase::Flat => "flat",
        Phase::Toe => "toe",
    }
}

/// Inverse of [`phase_name`].
pub fn phase_from_name(name: &str) -> Result<Phase, String> {
    match name {
        "flat" => Ok(Phase::Flat),
        "toe" => Ok(Phase::Toe),
        _ => Err(format!("unknown phase {name:?} (flat or toe)")),
    }
}

/// `M^p` of a symmetric matrix by its eigen-decomposition; eigenvalues below `-1e-12 |M|` are an
/// error, and so are zero eigenvalues for `p < 0`.
pub fn sym_power(m: &DMatrix<f64>, p: f64, what: &str) -> Result<DMatrix<f64>, String> {
    if !m.is_square() || (m - m.transpose()).amax() > 1e-12 * (1.0 + m.amax()) {
        return Err(format!("{what} must be square and symmetric"));
    }
    if m.iter().any(|v| !v.is_finite()) {
        return Err(format!("{what} has a non-finite entry"));
    }
    let e = m.clone().symmetric_eigen();
    let tol = 1e-12 * (1.0 + m.amax());
    let mut d = e.eigenvalues.clone();
    for l in d.iter_mut() {
        if *l < -tol || (p < 0.0 && *l <= tol) {
            return Err(format!(
                "{what} is not positive {}definite (eigenvalue {l:e})",
                if p < 0.0 { "" } else { "semi" }
            ));
        }
        *l = l.max(0.0).powf(p);
    }
    Ok(&e.eigenvectors * DMatrix::from_diagonal(&d) * e.eigenvectors.transpose())
}

/// The biped's LPV plant data (normalised coordinates) for one phase.
struct BipedPlant<'m> {
    model: &'m Model,
    phase: Phase,
    reference_q: [f64; 6],
    reference_qd: [f64; 6],
    b1: DMatrix<f64>,
    b2n: DMatrix<f64>,
    c1: DMatrix<f64>,
    c2: DMatrix<f64>,
}

type ScalarFn = Box<dyn Fn(&[f64]) -> f64>;
type GradFn = Box<dyn Fn(&[f64]) -> Vec<f64>>;

fn rho3(r: &[f64]) -> [f64; 3] {
    [r[0], r[1], r[2]]
}

fn to_dmatrix<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_column_slice(R, C, m.as_slice())
}

impl<'m> BipedPlant<'m> {
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: &'m Model,
        phase: Phase,
        reference_q: [f64; 6],
        reference_qd: [f64; 6],
        q_weight: &DMatrix<f64>,
        r_inv_sqrt: &DMatrix<f64>,
        c2: &DMatrix<f64>,
    ) -> Result<Self, String> {
        if q_weight.shape() != (NX, NX) || r_inv_sqrt.shape() != (NU, NU) || c2.shape() != (NU, NX) {
            return Err(format!("weights must be Q {NX}x{NX}, R {NU}x{NU}, C2 {NU}x{NX}"));
        }
        if reference_q.iter().chain(&reference_qd).chain(c2.iter()).any(|v| !v.is_finite()) {
            return Err("non-finite reference state or C2".into());
        }
        let b = to_dmatrix(&b_matrix());
        Ok(Self {
            model,
            phase,
            reference_q,
            reference_qd,
            b2n: &b * r_inv_sqrt,
            b1: b,
            c1: sym_power(q_weight, 0.5, "Q")?,
            c2: c2.clone(),
        })
    }

    /// Run `f` with the [`LpvPlant`] and the paper's basis.
    fn with_lpv<T>(&self, f: impl FnOnce(&LpvPlant, &[BasisFn]) -> T) -> T {
        let a =
            |r: &[f64]| to_dmatrix(&a_of_rho(self.model, self.phase, &rho3(r), &self.reference_q, &self.reference_qd));
        let b1 = |_: &[f64]| self.b1.clone();
        let b2 = |_: &[f64]| self.b2n.clone();
        let c1 = |_: &[f64]| self.c1.clone();
        let c2 = |_: &[f64]| self.c2.clone();
        let plant = LpvPlant { a: &a, b1: &b1, b2: &b2, c1: &c1, c2: Some(&c2), nx: NX };
        let fs: Vec<ScalarFn> =
            (0..N_BASIS).map(|k| Box::new(move |r: &[f64]| basis(&rho3(r))[k]) as ScalarFn).collect();
        let gs: Vec<GradFn> =
            (0..N_BASIS).map(|k| Box::new(move |r: &[f64]| basis_gradient(&rho3(r))[k].to_vec()) as GradFn).collect();
        let bfs: Vec<BasisFn> = fs.iter().zip(&gs).map(|(f, g)| BasisFn { f: f.as_ref(), grad: g.as_ref() }).collect();
        f(&plant, &bfs)
    }
}

fn grid_of(rho_box: &[[f64; 2]; 3], n: [usize; 3]) -> Result<Vec<Vec<f64>>, String> {
    if n.contains(&0) {
        return Err(format!("grid sizes must be >= 1: {n:?}"));
    }
    if rho_box.iter().any(|b| !(b[0].is_finite() && b[1].is_finite() && b[0] <= b[1])) {
        return Err(format!("bad scheduling box {rho_box:?}"));
    }
    let ranges: Vec<(f64, f64)> = rho_box.iter().map(|b| (b[0], b[1])).collect();
    Ok(tensor_grid(&ranges, &n))
}

/// Statistics of one solved SDP.
#[derive(Clone, Debug)]
pub struct StepStats {
    /// LMI constraints (PSD cones) and their sizes `(size, count)`.
    pub lmis: usize,
    /// `(matrix size, number of LMIs)`.
    pub cone_sizes: Vec<(usize, usize)>,
    /// Scalar decision variables.
    pub n_vars: usize,
    /// Wall time of building the LMIs, s.
    pub build_seconds: f64,
    /// Wall time of assembly + Clarabel, s.
    pub solve_seconds: f64,
    /// Clarabel's own time, s.
    pub clarabel_seconds: f64,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Clarabel's status.
    pub status: String,
}

/// Result of [`synthesize_phase`].
#[derive(Clone, Debug)]
pub struct PhaseResult {
    /// The design, ready for the gains file (with its verification filled in).
    pub design: HinfDesign,
    /// Step 1.
    pub min_gamma: StepStats,
    /// Step 2.
    pub fixed_gamma: StepStats,
    /// `t` of step 2: `X(rho) >= t I` on the grid.
    pub x_lower_bound: f64,
    /// The eq. 21 margin of the accepted step-2 solve.
    pub design_margin: f64,
    /// Step-2 solves (1 + margin doublings).
    pub design_attempts: usize,
    /// The verification on the fine grid.
    pub verification: Verification,
    /// SDPA files written.
    pub sdpa_files: Vec<PathBuf>,
}

fn cone_sizes(lp: &LpvProblem) -> Vec<(usize, usize)> {
    let mut v: Vec<(usize, usize)> = Vec::new();
    for l in &lp.problem.lmis {
        let n = l.expr.nrows();
        match v.iter_mut().find(|(s, _)| *s == n) {
            Some(e) => e.1 += 1,
            None => v.push((n, 1)),
        }
    }
    v
}

/// `prefix` with `.{tag}.dat-s` replacing its extension.
fn sdpa_path(prefix: &Path, tag: &str) -> PathBuf {
    let stem = prefix.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let stem = stem.strip_suffix(".dat").unwrap_or(&stem).to_string();
    prefix.with_file_name(format!("{stem}.{tag}.dat-s"))
}

#[allow(clippy::too_many_arguments)]
fn solve_step(
    plant: &LpvPlant,
    basis: &[BasisFn],
    grid: &[Vec<f64>],
    cfg: &BipedSynthConfig,
    objective: Objective,
    margins: Margins,
    export: Option<(&Path, &str)>,
    written: &mut Vec<PathBuf>,
) -> Result<(crate::hinf_lpv::LpvDesign, StepStats), String> {
    let t0 = Instant::now();
    let lp = build_problem(plant, basis, grid, &cfg.rho_rate, cfg.formulation, objective, margins)
        .map_err(|e| e.to_string())?;
    let build_seconds = t0.elapsed().as_secs_f64();
    if let Some((prefix, tag)) = export {
        let path = sdpa_path(prefix, tag);
        let file = std::fs::File::create(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let mut w = std::io::BufWriter::new(file);
        let comment = format!("biped H-infinity LMI, {tag}, {:?} formulation, grid {:?}, margins {margins:?}\nSDPA primal: min c^T x s.t. sum F_i x_i - F_0 >= 0", cfg.formulation, cfg.grid);
        crate::sdpa::write_sdpa(&lp.problem, &comment, &mut w)
            .and_then(|_| std::io::Write::flush(&mut w))
            .map_err(|e| format!("{}: {e}", path.display()))?;
        written.push(path);
    }
    let d = solve_problem(&lp, &cfg.solve).map_err(|e| format!("{} {objective:?}: {e}", phase_name(cfg.phase)))?;
    let stats = StepStats {
        lmis: lp.n_lmis(),
        cone_sizes: cone_sizes(&lp),
        n_vars: lp.problem.n_vars(),
        build_seconds,
        solve_seconds: d.solution.wall_time.as_secs_f64(),
        clarabel_seconds: d.solution.solve_time,
        iterations: d.solution.iterations,
        status: format!("{:?}", d.solution.status),
    };
    Ok((d, stats))
}

/// Both steps of the module docs for one phase, then the verification. With `export_sdpa`,
/// each SDP is also written as `<stem>.<phase>.<gamma_min|design>.dat-s` next to it.
pub fn synthesize_phase(
    model: &Model,
    cfg: &BipedSynthConfig,
    export_sdpa: Option<&Path>,
) -> Result<PhaseResult, String> {
    if !(cfg.eps.is_finite() && cfg.eps >= 0.0) {
        return Err(format!("eps must be finite and >= 0, not {}", cfg.eps));
    }
    if let Some(g) = cfg.gamma {
        if !(g.is_finite() && g > 0.0) {
            return Err(format!("gamma must be finite and > 0, not {g}"));
        }
    }
    let r_inv_sqrt = sym_power(&cfg.r_weight, -0.5, "R")?;
    let bp = BipedPlant::new(model, cfg.phase, cfg.reference_q, cfg.reference_qd, &cfg.q_weight, &r_inv_sqrt, &cfg.c2)?;
    let grid = grid_of(&cfg.rho_box, cfg.grid)?;
    let name = phase_name(cfg.phase);
    let mut sdpa_files = Vec::new();
    let vgrid = grid_of(&cfg.rho_box, cfg.verify_grid)?;
    if !(cfg.design_margin.is_finite() && cfg.design_margin >= 0.0) {
        return Err(format!("design margin must be finite and >= 0, not {}", cfg.design_margin));
    }
    bp.with_lpv(|plant, bfs| -> Result<PhaseResult, String> {
        let tag1 = format!("{name}.gamma_min");
        let export1 = export_sdpa.map(|p| (p, tag1.as_str()));
        let (d1, min_gamma) = solve_step(
            plant,
            bfs,
            &grid,
            cfg,
            Objective::MinGamma,
            Margins::uniform(cfg.eps),
            export1,
            &mut sdpa_files,
        )?;
        let gamma = cfg.gamma.unwrap_or_else(|| default_design_gamma(d1.gamma));
        let mut margin = cfg.design_margin;
        let mut attempts = 0;
        loop {
            attempts += 1;
            let tag2 = format!("{name}.design");
            // Export only the accepted (last) attempt: overwrite on each one.
            let export2 = export_sdpa.map(|p| (p, tag2.as_str()));
            let mut files = Vec::new();
            let margins = Margins { lmi: margin, x: cfg.eps };
            let (d2, fixed_gamma) =
                solve_step(plant, bfs, &grid, cfg, Objective::FixedGamma(gamma), margins, export2, &mut files)?;
            let verification =
                verify_design(plant, bfs, &d2.xs, gamma, &vgrid, &cfg.rho_rate).map_err(|e| e.to_string())?;
            if verification.worst_margin >= 0.0 || attempts > cfg.max_margin_doublings {
                sdpa_files.extend(files);
                let design = HinfDesign {
                    phase: name.into(),
                    gamma,
                    gamma_min: d1.gamma,
                    x: d2.xs.iter().map(dmatrix_row_major).collect(),
                    r_inv_sqrt: dmatrix_row_major(&r_inv_sqrt),
                    c2: dmatrix_row_major(&cfg.c2),
                    q_weight: dmatrix_row_major(&cfg.q_weight),
                    r_weight: dmatrix_row_major(&cfg.r_weight),
                    rho_box: cfg.rho_box,
                    rho_rate: cfg.rho_rate,
                    grid: cfg.grid,
                    reference_q: cfg.reference_q,
                    reference_qd: cfg.reference_qd,
                    verified_worst_eigenvalue: verification.worst_margin,
                    verification_grid: cfg.verify_grid,
                };
                return Ok(PhaseResult {
                    design,
                    min_gamma,
                    fixed_gamma,
                    x_lower_bound: d2.x_lower_bound.unwrap_or(f64::NAN),
                    design_margin: margin,
                    design_attempts: attempts,
                    verification,
                    sdpa_files,
                });
            }
            margin = if margin > 0.0 { 2.0 * margin } else { 1e-3 };
        }
    })
}

fn dmatrix_row_major(m: &DMatrix<f64>) -> Vec<f64> {
    (0..m.nrows()).flat_map(|i| (0..m.ncols()).map(move |j| m[(i, j)])).collect()
}

fn from_row_major(v: &[f64], r: usize, c: usize, what: &str) -> Result<DMatrix<f64>, String> {
    if v.len() != r * c {
        return Err(format!("{what}: {} entries, expected {r} x {c}", v.len()));
    }
    Ok(DMatrix::from_row_slice(r, c, v))
}

/// Verify a design record on its `verification_grid` (see the module docs); `Err` on a
/// malformed record.
pub fn verify_hinf_design(model: &Model, design: &HinfDesign) -> Result<Verification, String> {
    let phase = phase_from_name(&design.phase)?;
    let q = from_row_major(&design.q_weight, NX, NX, "Q")?;
    let r_inv_sqrt = from_row_major(&design.r_inv_sqrt, NU, NU, "R^(-1/2)")?;
    let c2 = from_row_major(&design.c2, NU, NX, "C2")?;
    if design.x.len() != N_BASIS {
        return Err(format!("{} X matrices, expected {N_BASIS}", design.x.len()));
    }
    let xs = design.x.iter().map(|x| from_row_major(x, NX, NX, "X_k")).collect::<Result<Vec<_>, _>>()?;
    let bp = BipedPlant::new(model, phase, design.reference_q, design.reference_qd, &q, &r_inv_sqrt, &c2)?;
    let grid = grid_of(&design.rho_box, design.verification_grid)?;
    bp.with_lpv(|plant, bfs| verify_design(plant, bfs, &xs, design.gamma, &grid, &design.rho_rate))
        .map_err(|e| e.to_string())
}
