//! The nonlinear H-infinity state feedback (paper section 3.1) as the controller evaluates it
//! online, from a design synthesised offline (`biped synth`, crate `synth`).
//!
//! A [`HinfDesign`] holds what the gain needs: `X(rho) = X_0 + sum_k cos(rho_k) X_k` (the paper's
//! basis `{1, cos q2~, cos q3~, cos q4~}`), the output weight `R` (through `R^(-1/2)`) and the
//! cross term `C2`. In the normalised coordinates of eq. 19 (`z2 = C2 x + u'`, `u' = R^(1/2) u`,
//! `B2' = B2 R^(-1/2)`) the law is `u' = -(B2'^T X(rho)^-1 + C2) x~`, so the input of eq. 24 is
//!
//! ```text
//! u = R^(-1/2) u' = -R^(-1/2) (R^(-1/2) B2^T X(rho)^-1 + C2) x~,    B2 = [I; 0].
//! ```
//!
//! `rho = (q2~, q3~, q4~)` is clamped to the synthesis box before `X` is evaluated (the LMIs were
//! imposed, and verified, only there); [`GainAt::rho_clamped`] says when that happened.
//!
//! A [`HinfGains`] file holds one design per sub-phase before the knee strike (flat foot, toe
//! rotation) and travels in the controller FMU's `resources/`: [`GAINS_FILE`], the paper's design
//! (identity weights at the lean-back gait), and one file per gait in [`GAINS_DIR`]
//! (`biped synth --gait NAME`), each recording the gait and the model-copy parameters it was
//! made with ([`design_params`]); [`HinfGains::check_made_with`] refuses it for others.

use nalgebra::SMatrix;
use serde::{Deserialize, Serialize};

use crate::lpv::{rho_from_error, Phase};
pub use crate::lpv::{Mat10, Mat5, Vec10, Vec5};

/// File name of the gains in the controller FMU's `resources/`.
pub const GAINS_FILE: &str = "hinf_gains.json";
/// Folder of the per-gait gains in the controller FMU's `resources/` (`<gait>.json`).
pub const GAINS_DIR: &str = "gains";
/// Format version of [`HinfGains`]; bumped on incompatible changes.
pub const GAINS_VERSION: u32 = 1;
/// Number of basis functions of `X(rho)`: `1, cos rho_1, cos rho_2, cos rho_3`.
pub const N_BASIS: usize = 4;

/// A 5 x 10 matrix (a state-feedback gain).
pub type Mat5x10 = SMatrix<f64, 5, 10>;

/// Values of the paper's basis functions at `rho`: `[1, cos rho_1, cos rho_2, cos rho_3]`.
pub fn basis(rho: &[f64; 3]) -> [f64; N_BASIS] {
    [1.0, rho[0].cos(), rho[1].cos(), rho[2].cos()]
}

/// Gradients `d f_j / d rho` of [`basis`] (row `j`, column `i`).
pub fn basis_gradient(rho: &[f64; 3]) -> [[f64; 3]; N_BASIS] {
    [[0.0; 3], [-rho[0].sin(), 0.0, 0.0], [0.0, -rho[1].sin(), 0.0], [0.0, 0.0, -rho[2].sin()]]
}

/// One synthesised design (one sub-phase). Matrices are stored row-major as flat vectors so the
/// JSON file is plain and language-neutral.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HinfDesign {
    /// `"flat"` or `"toe"`.
    pub phase: String,
    /// The attenuation level `gamma` the design guarantees on the synthesis grid.
    pub gamma: f64,
    /// The smallest `gamma` found (the design's `gamma` is backed off from it for a usable gain).
    pub gamma_min: f64,
    /// `X_0 .. X_3` (10 x 10 each, row-major), the coefficients of [`basis`].
    pub x: Vec<Vec<f64>>,
    /// `R^(-1/2)` (5 x 5, row-major).
    pub r_inv_sqrt: Vec<f64>,
    /// `C2` (5 x 10, row-major) in the normalised coordinates.
    pub c2: Vec<f64>,
    /// Output weight `Q` (10 x 10, row-major), for the record.
    pub q_weight: Vec<f64>,
    /// Output weight `R` (5 x 5, row-major), for the record.
    pub r_weight: Vec<f64>,
    /// The scheduling box `[lo, hi]` per parameter (rad).
    pub rho_box: [[f64; 2]; 3],
    /// The rate bounds `|rho_i'| <= nu_i` (rad/s).
    pub rho_rate: [f64; 3],
    /// Grid points per parameter of the synthesis.
    pub grid: [usize; 3],
    /// The reference state (`q`, `qd`, plant order) at which `A(rho)` was evaluated.
    pub reference_q: [f64; 6],
    /// See `reference_q`.
    pub reference_qd: [f64; 6],
    /// Worst eigenvalue margin of the LMIs on the verification grid (>= 0: they hold).
    pub verified_worst_eigenvalue: f64,
    /// Grid points per parameter of the verification.
    pub verification_grid: [usize; 3],
}

/// Why a file was refused.
pub use crate::ResourceError as GainsError;

fn matrix<const R: usize, const C: usize>(v: &[f64], what: &str) -> Result<SMatrix<f64, R, C>, GainsError> {
    if v.len() != R * C {
        return Err(GainsError(format!("{what}: {} entries, expected {R} x {C} = {}", v.len(), R * C)));
    }
    if let Some(bad) = v.iter().find(|x| !x.is_finite()) {
        return Err(GainsError(format!("{what}: non-finite entry {bad}")));
    }
    Ok(SMatrix::<f64, R, C>::from_row_slice(v))
}

/// Flatten a matrix row-major (the storage of [`HinfDesign`]).
pub fn row_major<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> Vec<f64> {
    (0..R).flat_map(|i| (0..C).map(move |j| m[(i, j)])).collect()
}

/// A design ready to evaluate (matrices parsed and checked).
#[derive(Clone, Debug, PartialEq)]
pub struct HinfGain {
    x: [Mat10; N_BASIS],
    r_inv_sqrt: Mat5,
    c2: Mat5x10,
    rho_box: [[f64; 2]; 3],
    /// The design this was built from.
    pub design: HinfDesign,
}

/// The gain at one `rho`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GainAt {
    /// `K` with `u = -K x~`.
    pub k: Mat5x10,
    /// Whether `rho` was outside the box and clamped.
    pub rho_clamped: bool,
}

impl HinfGain {
    /// Check and parse a design.
    pub fn new(design: HinfDesign) -> Result<HinfGain, GainsError> {
        if design.x.len() != N_BASIS {
            return Err(GainsError(format!(
                "{} design: {} X matrices, expected {N_BASIS}",
                design.phase,
                design.x.len()
            )));
        }
        let mut x = [Mat10::zeros(); N_BASIS];
        for (k, xk) in design.x.iter().enumerate() {
            x[k] = matrix::<10, 10>(xk, &format!("{} design X_{k}", design.phase))?;
            if (x[k] - x[k].transpose()).amax() > 1e-9 * (1.0 + x[k].amax()) {
                return Err(GainsError(format!("{} design X_{k} is not symmetric", design.phase)));
            }
        }
        let r_inv_sqrt = matrix::<5, 5>(&design.r_inv_sqrt, &format!("{} design R^(-1/2)", design.phase))?;
        let c2 = matrix::<5, 10>(&design.c2, &format!("{} design C2", design.phase))?;
        for (i, b) in design.rho_box.iter().enumerate() {
            // Not `b[0] < b[1]`, NaN included.
            if b[0].partial_cmp(&b[1]) != Some(std::cmp::Ordering::Less) {
                return Err(GainsError(format!("{} design: empty scheduling interval {i}: {b:?}", design.phase)));
            }
        }
        let gain = HinfGain { x, r_inv_sqrt, c2, rho_box: design.rho_box, design };
        // X must be positive definite over the box: check the corners and the centre (the basis
        // is even in each rho_i, so these are the extreme values of every cos).
        for rho in gain.box_probe_points() {
            if gain.x_at(&rho).cholesky().is_none() {
                return Err(GainsError(format!(
                    "{} design: X(rho) is not positive definite at rho = {rho:?}",
                    gain.design.phase
                )));
            }
        }
        Ok(gain)
    }

    fn box_probe_points(&self) -> Vec<[f64; 3]> {
        let b = &self.rho_box;
        let mut pts = vec![[0.5 * (b[0][0] + b[0][1]), 0.5 * (b[1][0] + b[1][1]), 0.5 * (b[2][0] + b[2][1])]];
        for c in 0..8 {
            pts.push([b[0][c & 1], b[1][(c >> 1) & 1], b[2][(c >> 2) & 1]]);
        }
        pts
    }

    /// `rho` clamped to the box, and whether it had to be.
    pub fn clamp(&self, rho: &[f64; 3]) -> ([f64; 3], bool) {
        let mut r = *rho;
        let mut clamped = false;
        for (ri, b) in r.iter_mut().zip(&self.rho_box) {
            let c = ri.clamp(b[0], b[1]);
            clamped |= c != *ri || ri.is_nan();
            *ri = if ri.is_nan() { 0.0 } else { c };
        }
        (r, clamped)
    }

    /// `X(rho)` (no clamping).
    pub fn x_at(&self, rho: &[f64; 3]) -> Mat10 {
        let f = basis(rho);
        (0..N_BASIS).fold(Mat10::zeros(), |acc, k| acc + self.x[k] * f[k])
    }

    /// The gain `K(rho)` of the module docs (`rho` clamped to the box first). `None` if `X(rho)`
    /// is not positive definite there (cannot happen for a design accepted by [`HinfGain::new`]
    /// unless the box interior is worse than its corners).
    pub fn gain(&self, rho: &[f64; 3]) -> Option<GainAt> {
        let (r, rho_clamped) = self.clamp(rho);
        let chol = self.x_at(&r).cholesky()?;
        // B2'^T X^-1 = R^(-1/2) [I 0] X^-1  ->  rows 0..5 of X^-1, i.e. (X^-1 [I; 0])^T.
        let xinv = chol.inverse();
        let b2t_xinv: Mat5x10 = xinv.fixed_view::<5, 10>(0, 0).into_owned();
        let k = self.r_inv_sqrt * (self.r_inv_sqrt * b2t_xinv + self.c2);
        Some(GainAt { k, rho_clamped })
    }

    /// `u = -K(rho(x~)) x~` for a tracking error state `x~` (eq. 23 order).
    pub fn input(&self, x: &Vec10) -> Option<(Vec5, bool)> {
        let g = self.gain(&rho_from_error(x))?;
        Some((-(g.k * x), g.rho_clamped))
    }
}

/// The gains file: one design per sub-phase before the knee strike.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HinfGains {
    /// [`GAINS_VERSION`].
    pub version: u32,
    /// What produced the file (command line, solver), for the record.
    pub generator: String,
    /// Foot-flat design (eq. 22-25).
    pub flat: HinfDesign,
    /// Toe-rotation design (eq. 26).
    pub toe: HinfDesign,
    /// The gait the designs were made for (`None`: the paper's design, [`GAINS_FILE`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gait: Option<String>,
    /// The controller parameters the design depends on, as [`design_params`] lists them (empty
    /// for a file that does not record them: it is not checked).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub made_with: Vec<(String, f64)>,
}

/// The controller parameters an H-infinity design depends on: the model copy (`m[i]`, `l[i]`,
/// `c[i]`, `I[i]`, `g0`, `K0`, `KM`) and the slope `phi` (the quasi-LPV model of
/// [`crate::lpv`] is built from them), by their controller FMU names.
pub fn design_params(c: &crate::ControllerParams) -> Vec<(String, f64)> {
    crate::cycle::made_with(c)
        .into_iter()
        .filter(|(n, _)| n == "phi" || n.contains('[') || ["g0", "K0", "KM"].contains(&n.as_str()))
        .collect()
}

impl HinfGains {
    /// Parses a gains file (any version is read; [`HinfSchedule::from_json`] checks it).
    pub fn from_json(text: &str) -> Result<HinfGains, GainsError> {
        serde_json::from_str(text).map_err(|e| GainsError(format!("gains file: {e}")))
    }

    /// `Ok` if the file records no parameters or was made with `c`'s ([`design_params`]), else
    /// the first that differs.
    pub fn check_made_with(&self, c: &crate::ControllerParams) -> Result<(), GainsError> {
        if self.made_with.is_empty() {
            return Ok(());
        }
        let want = design_params(c);
        for (name, v) in &want {
            match self.made_with.iter().find(|(n, _)| n == name) {
                Some((_, x)) if x == v => {}
                Some((_, x)) => {
                    return Err(GainsError(format!(
                        "the gains{} were made with {name} = {x}, the controller has {v}",
                        self.gait.as_ref().map(|g| format!(" of the gait {g}")).unwrap_or_default()
                    )))
                }
                None => return Err(GainsError(format!("the gains file does not record {name}"))),
            }
        }
        Ok(())
    }
}

/// Both designs, parsed.
#[derive(Clone, Debug, PartialEq)]
pub struct HinfSchedule {
    /// Foot flat.
    pub flat: HinfGain,
    /// Toe rotation.
    pub toe: HinfGain,
}

impl HinfSchedule {
    /// Parse a gains file (JSON text).
    pub fn from_json(text: &str) -> Result<HinfSchedule, GainsError> {
        HinfSchedule::from_gains(HinfGains::from_json(text)?)
    }

    /// The schedule of a parsed gains file.
    pub fn from_gains(g: HinfGains) -> Result<HinfSchedule, GainsError> {
        if g.version != GAINS_VERSION {
            return Err(GainsError(format!(
                "gains file version {} (this controller reads {GAINS_VERSION})",
                g.version
            )));
        }
        Ok(HinfSchedule { flat: HinfGain::new(g.flat)?, toe: HinfGain::new(g.toe)? })
    }

    /// The design of a phase.
    pub fn for_phase(&self, phase: Phase) -> &HinfGain {
        match phase {
            Phase::Flat => &self.flat,
            Phase::Toe => &self.toe,
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::lpv::RHO_BOX;

    /// Both phases with `X(rho) = x0_scale I + 0.1 sum_k cos(rho_k) I`.
    pub fn schedule(x0_scale: f64) -> HinfSchedule {
        HinfSchedule {
            flat: HinfGain::new(design(x0_scale)).unwrap(),
            toe: HinfGain::new(HinfDesign { phase: "toe".into(), ..design(x0_scale) }).unwrap(),
        }
    }

    fn design(x0_scale: f64) -> HinfDesign {
        let mut x = vec![row_major(&(Mat10::identity() * x0_scale))];
        for _ in 1..N_BASIS {
            x.push(row_major(&(Mat10::identity() * 0.1)));
        }
        HinfDesign {
            phase: "flat".into(),
            gamma: 1.5,
            gamma_min: 1.0,
            x,
            r_inv_sqrt: row_major(&Mat5::identity()),
            c2: vec![0.0; 50],
            q_weight: row_major(&Mat10::identity()),
            r_weight: row_major(&Mat5::identity()),
            rho_box: RHO_BOX,
            rho_rate: crate::lpv::RHO_RATE,
            grid: [3, 3, 3],
            reference_q: [0.0; 6],
            reference_qd: [0.0; 6],
            verified_worst_eigenvalue: 0.0,
            verification_grid: [9, 9, 9],
        }
    }

    #[test]
    fn gain_is_b2t_x_inverse() {
        let g = HinfGain::new(design(2.0)).unwrap();
        let at = g.gain(&[0.0; 3]).unwrap();
        // X(0) = 2 I + 3 * 0.1 I = 2.3 I: K = [I/2.3, 0].
        for i in 0..5 {
            for j in 0..10 {
                let want = if i == j { 1.0 / 2.3 } else { 0.0 };
                assert!((at.k[(i, j)] - want).abs() < 1e-14, "K[{i},{j}] = {}", at.k[(i, j)]);
            }
        }
        assert!(!at.rho_clamped);
    }

    #[test]
    fn rho_outside_the_box_is_clamped() {
        let g = HinfGain::new(design(2.0)).unwrap();
        let inside = g.gain(&[0.3, -0.4, 0.8]).unwrap();
        let outside = g.gain(&[1.0, -2.0, 5.0]).unwrap();
        assert!(outside.rho_clamped);
        assert_eq!(inside.k, outside.k);
        assert!(g.gain(&[f64::NAN, 0.0, 0.0]).unwrap().rho_clamped);
    }

    #[test]
    fn r_and_c2_enter_the_gain() {
        let mut d = design(1.0);
        d.r_inv_sqrt = row_major(&(Mat5::identity() * 0.5));
        let mut c2 = Mat5x10::zeros();
        c2[(0, 5)] = 2.0;
        d.c2 = row_major(&c2);
        let g = HinfGain::new(d).unwrap();
        let k = g.gain(&[0.0; 3]).unwrap().k;
        // X = 1.3 I: K = 0.5 (0.5 [I 0] / 1.3 + C2).
        assert!((k[(0, 0)] - 0.25 / 1.3).abs() < 1e-14);
        assert!((k[(0, 5)] - 1.0).abs() < 1e-14);
    }

    #[test]
    fn bad_designs_are_refused_with_a_reason() {
        let mut d = design(1.0);
        d.x.pop();
        assert!(HinfGain::new(d).unwrap_err().0.contains("3 X matrices"));
        let mut d = design(1.0);
        d.x[0][3] = 1.0;
        assert!(HinfGain::new(d).unwrap_err().0.contains("not symmetric"));
        let mut d = design(-1.0);
        d.x[1] = vec![0.0; 100];
        assert!(HinfGain::new(d).unwrap_err().0.contains("not positive definite"));
        let mut d = design(1.0);
        d.c2[0] = f64::NAN;
        assert!(HinfGain::new(d).unwrap_err().0.contains("non-finite"));
    }

    #[test]
    fn gains_file_round_trips_through_json() {
        let gains = HinfGains {
            version: GAINS_VERSION,
            generator: "test".into(),
            flat: design(1.0),
            toe: design(2.0),
            gait: None,
            made_with: Vec::new(),
        };
        let text = serde_json::to_string(&gains).unwrap();
        let s = HinfSchedule::from_json(&text).unwrap();
        assert_eq!(s.flat.design, gains.flat);
        assert_eq!(s.for_phase(Phase::Toe).design, gains.toe);
        let wrong = text.replacen("\"version\":1", "\"version\":99", 1);
        assert!(HinfSchedule::from_json(&wrong).unwrap_err().0.contains("version 99"));
    }

    #[test]
    fn basis_gradient_matches_finite_differences() {
        let rho = [0.2, -0.3, 0.7];
        let g = basis_gradient(&rho);
        for i in 0..3 {
            let mut p = rho;
            let mut m = rho;
            p[i] += 1e-6;
            m[i] -= 1e-6;
            let (fp, fm) = (basis(&p), basis(&m));
            for j in 0..N_BASIS {
                assert!(((fp[j] - fm[j]) / 2e-6 - g[j][i]).abs() < 1e-8);
            }
        }
    }
}
