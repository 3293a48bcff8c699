//! Export of a [`Problem`] in SDPA sparse format (`.dat-s`), for cross-checking with other SDP
//! solvers (SDPA, CSDP, SDPT3, MOSEK, ...).
//!
//! **Sign convention.** SDPA's primal problem is
//! ```text
//! minimise  c^T x   subject to   Y = sum_{i=1..m} F_i x_i - F_0  >= 0   (positive semidefinite),
//! ```
//! one block of `Y` per LMI of the problem, in the order they were added. So for an LMI
//! `F(x) = G_0 + sum_i G_i x_i` with margin `eps`:
//!
//! * `F(x) <= -eps I` ([`Sense::Nsd`]): `Y = -F(x) - eps I`, i.e. `F_i = -G_i`, `F_0 = G_0 + eps I`;
//! * `F(x) >= eps I` ([`Sense::Psd`]): `Y = F(x) - eps I`, i.e. `F_i = G_i`, `F_0 = eps I - G_0`.
//!
//! `Y` is exactly the matrix whose svec is Clarabel's slack `s` in [`Problem::assemble`], and
//! `c` is the problem's objective, so the exported problem is the one Clarabel solves
//! (variables in the same order: SDPA's `x_i` is scalar `i - 1`).
//!
//! **File layout** (SDPA sparse format): comment lines starting with `"`, then `m` (number of
//! variables), the number of blocks, the block sizes (all positive: dense symmetric blocks),
//! the vector `c`, then one line `k b i j v` per non-zero entry of the upper triangle
//! (`i <= j`) of block `b` of `F_k` (`k = 0..m`, blocks and indices 1-based). Exact zeros are
//! omitted, as in [`Problem::assemble`].

use std::fmt::Write as _;
use std::io;

use nalgebra::DMatrix;

use crate::lmi::{sym_part, Problem, Sense};

/// Write `problem` in SDPA sparse format (see the module docs) to `w`.
pub fn write_sdpa(problem: &Problem, comment: &str, w: &mut impl io::Write) -> io::Result<()> {
    let mut line = String::new();
    for c in comment.lines() {
        writeln!(w, "\"{}", c.replace('"', "'"))?;
    }
    writeln!(w, "{}", problem.n_vars())?;
    writeln!(w, "{}", problem.lmis.len())?;
    let sizes: Vec<String> = problem.lmis.iter().map(|l| l.expr.nrows().to_string()).collect();
    writeln!(w, "{}", sizes.join(" "))?;
    let c: Vec<String> = problem.objective().iter().map(|v| format!("{v:e}")).collect();
    writeln!(w, "{}", c.join(" "))?;
    for (b, lmi) in problem.lmis.iter().enumerate() {
        let n = lmi.expr.nrows();
        let eye = DMatrix::<f64>::identity(n, n) * lmi.eps;
        let (f0, sign) = match lmi.sense {
            Sense::Nsd => (sym_part(&lmi.expr.constant) + eye, -1.0),
            Sense::Psd => (eye - sym_part(&lmi.expr.constant), 1.0),
        };
        let mut entries = |k: usize, m: &DMatrix<f64>, s: f64, w: &mut dyn io::Write| -> io::Result<()> {
            for j in 0..n {
                for i in 0..=j {
                    let v = s * m[(i, j)];
                    if v != 0.0 {
                        line.clear();
                        // `{:e}` is Rust's shortest round-trip representation.
                        let _ = write!(line, "{k} {} {} {} {v:e}", b + 1, i + 1, j + 1);
                        writeln!(w, "{line}")?;
                    }
                }
            }
            Ok(())
        };
        entries(0, &f0, 1.0, w)?;
        for (&k, g) in &lmi.expr.terms {
            entries(k + 1, &sym_part(g), sign, w)?;
        }
    }
    Ok(())
}

/// [`write_sdpa`] into a string.
pub fn to_sdpa_string(problem: &Problem, comment: &str) -> String {
    let mut buf = Vec::new();
    write_sdpa(problem, comment, &mut buf).expect("writing to a Vec cannot fail");
    String::from_utf8(buf).expect("SDPA text is ASCII")
}

/// An SDPA problem read back densely ([`read_sdpa`]; meant for checking small problems).
#[derive(Clone, Debug, PartialEq)]
pub struct SdpaProblem {
    /// Objective `c` (length `m`).
    pub c: Vec<f64>,
    /// Block sizes.
    pub block_sizes: Vec<usize>,
    /// `f[k][b]`: block `b` of `F_k`, `k = 0..=m` (symmetric, dense).
    pub f: Vec<Vec<DMatrix<f64>>>,
}

impl SdpaProblem {
    /// The blocks of `Y = sum_i F_i x_i - F_0` at `x` (length `m`).
    pub fn slack(&self, x: &[f64]) -> Vec<DMatrix<f64>> {
        (0..self.block_sizes.len())
            .map(|b| {
                let mut y = -&self.f[0][b];
                for (k, xk) in x.iter().enumerate() {
                    y += &self.f[k + 1][b] * *xk;
                }
                y
            })
            .collect()
    }
}

/// Parse SDPA sparse text with dense, positive block sizes (what [`write_sdpa`] writes).
pub fn read_sdpa(text: &str) -> Result<SdpaProblem, String> {
    let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty() && !l.starts_with('"') && !l.starts_with('*'));
    let mut next = |what: &str| lines.next().ok_or_else(|| format!("SDPA: missing {what}"));
    let num =
        |s: &str| s.trim_matches(|c: char| "{}(),".contains(c)).parse::<f64>().map_err(|e| format!("SDPA: {s:?}: {e}"));
    let m = num(next("m")?.split_whitespace().next().unwrap_or(""))? as usize;
    let nb = num(next("number of blocks")?.split_whitespace().next().unwrap_or(""))? as usize;
    let block_sizes = next("block sizes")?
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|s| !s.trim_matches(|c: char| "{}()".contains(c)).is_empty())
        .map(|s| {
            num(s).and_then(
                |v| if v >= 1.0 { Ok(v as usize) } else { Err(format!("SDPA: block size {v} not supported")) },
            )
        })
        .collect::<Result<Vec<usize>, String>>()?;
    if block_sizes.len() != nb {
        return Err(format!("SDPA: {} block sizes for {nb} blocks", block_sizes.len()));
    }
    let c = next("c")?
        .split(|c: char| c.is_whitespace() || c == ',')
        .filter(|s| !s.is_empty())
        .map(num)
        .collect::<Result<Vec<f64>, String>>()?;
    if c.len() != m {
        return Err(format!("SDPA: c has {} entries, m = {m}", c.len()));
    }
    let mut f: Vec<Vec<DMatrix<f64>>> =
        (0..=m).map(|_| block_sizes.iter().map(|&n| DMatrix::zeros(n, n)).collect()).collect();
    for l in lines {
        let t: Vec<&str> = l.split_whitespace().collect();
        if t.len() != 5 {
            return Err(format!("SDPA: entry line {l:?}"));
        }
        let idx = |s: &str| s.parse::<usize>().map_err(|e| format!("SDPA: {s:?}: {e}"));
        let (k, b, i, j, v) = (idx(t[0])?, idx(t[1])?, idx(t[2])?, idx(t[3])?, num(t[4])?);
        if k > m || b == 0 || b > nb || i == 0 || j == 0 || i > block_sizes[b - 1] || j > block_sizes[b - 1] {
            return Err(format!("SDPA: entry out of range: {l:?}"));
        }
        f[k][b - 1][(i - 1, j - 1)] = v;
        f[k][b - 1][(j - 1, i - 1)] = v;
    }
    Ok(SdpaProblem { c, block_sizes, f })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lmi::AffineMat;
    use crate::svec::smat;

    /// min t s.t. [[x, 1], [1, t]] >= 0.5 I (Psd) and x - 2 <= -0.1 (Nsd, 1x1).
    fn tiny() -> Problem {
        let mut p = Problem::new();
        let x = p.add_scalar();
        let t = p.add_scalar();
        p.add_objective(t, 1.0);
        let mut e = AffineMat::constant(DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 1.0, 0.0]));
        e = e.add(&AffineMat::var_times(x, DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.0])));
        e = e.add(&AffineMat::var_times(t, DMatrix::from_row_slice(2, 2, &[0.0, 0.0, 0.0, 1.0])));
        p.add_psd("pos", e, 0.5);
        let g = AffineMat::constant(DMatrix::from_element(1, 1, -2.0))
            .add(&AffineMat::var_times(x, DMatrix::from_element(1, 1, 1.0)));
        p.add_nsd("bound", g, 0.1);
        p
    }

    #[test]
    fn tiny_problem_text_is_as_hand_written() {
        let text = to_sdpa_string(&tiny(), "tiny");
        // Block 1 (Psd, eps 0.5): F0 = 0.5 I - [[0,1],[1,0]], F1 = E11, F2 = E22.
        // Block 2 (Nsd, eps 0.1): F0 = G0 + 0.1 = -1.9, F1 = -1.
        let expect = "\"tiny\n2\n2\n2 1\n0e0 1e0\n\
                      0 1 1 1 5e-1\n0 1 1 2 -1e0\n0 1 2 2 5e-1\n1 1 1 1 1e0\n2 1 2 2 1e0\n\
                      0 2 1 1 -1.9e0\n1 2 1 1 -1e0\n";
        assert_eq!(text, expect);
    }

    #[test]
    fn round_trip_slack_equals_clarabel_slack() {
        let p = tiny();
        let sd = read_sdpa(&to_sdpa_string(&p, "tiny")).unwrap();
        assert_eq!(sd.c, p.objective());
        assert_eq!(sd.block_sizes, vec![2, 1]);
        let asm = p.assemble();
        for xv in [[0.3, -1.2], [2.0, 5.0]] {
            // Clarabel's slack s = b - A x.
            let mut s = asm.b.clone();
            for (col, w) in asm.a.colptr.windows(2).enumerate() {
                for idx in w[0]..w[1] {
                    s[asm.a.rowval[idx]] -= asm.a.nzval[idx] * xv[col];
                }
            }
            let y = sd.slack(&xv);
            let (s1, s2) = s.split_at(3);
            assert!((smat(s1) - &y[0]).abs().max() < 1e-14);
            assert!((smat(s2) - &y[1]).abs().max() < 1e-14);
        }
    }

    #[test]
    fn bad_text_is_an_error() {
        assert!(read_sdpa("2\n1\n2\n1 2 3\n").unwrap_err().contains("c has 3"));
        assert!(read_sdpa("1\n1\n2\n1\n0 2 1 1 1.0\n").unwrap_err().contains("out of range"));
    }
}
