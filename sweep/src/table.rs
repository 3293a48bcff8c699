//! The result table (CSV, one row per run: the run's index, every varied input by its name, the outcome columns) and the JSON summary.

use std::path::Path;

use serde::Serialize;

use crate::classify::Outcome;
use crate::Row;

/// The outcome columns, after the inputs.
pub const OUTCOME_COLUMNS: [&str; 5] = ["outcome", "steps", "steps_to_converge", "t_end", "failure"];

/// Writes the table: `run`, the input columns `columns` (each quantity's targets, repeated for
/// its `also`), then [`OUTCOME_COLUMNS`]. Numbers are written in the shortest form that reads
/// back to the same `f64`, so the file is a function of the rows alone.
pub fn write_csv(path: &Path, columns: &[(String, usize)], rows: &[Row]) -> Result<(), String> {
    let err = |e: csv::Error| format!("{}: {e}", path.display());
    let mut w = csv::Writer::from_path(path).map_err(err)?;
    let mut header = vec!["run".to_string()];
    header.extend(columns.iter().map(|c| c.0.clone()));
    header.extend(OUTCOME_COLUMNS.map(String::from));
    w.write_record(&header).map_err(err)?;
    for r in rows {
        let mut rec = vec![r.run.to_string()];
        rec.extend(columns.iter().map(|&(_, j)| r.values[j].to_string()));
        let c = &r.result;
        rec.push(c.outcome.name().into());
        rec.push(c.steps.to_string());
        rec.push(c.steps_to_converge.map_or(String::new(), |n| n.to_string()));
        rec.push(c.t_end.to_string());
        rec.push(c.failure.clone());
        w.write_record(&rec).map_err(err)?;
    }
    w.flush().map_err(|e| format!("{}: {e}", path.display()))
}

/// The JSON summary of `biped sweep --json`.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub runs: usize,
    pub converged: usize,
    pub walking: usize,
    pub fell: usize,
    pub error: usize,
    pub wall_time_s: f64,
    pub runs_per_second: f64,
    pub threads: usize,
    /// The CSV's path.
    pub table: String,
    /// The plots written (SVG and PNG).
    pub plots: Vec<String>,
}

impl Summary {
    /// Counts the outcomes of `rows`.
    pub fn of(rows: &[Row], wall_time_s: f64, threads: usize, table: &Path, plots: &[std::path::PathBuf]) -> Summary {
        let count = |o: Outcome| rows.iter().filter(|r| r.result.outcome == o).count();
        Summary {
            runs: rows.len(),
            converged: count(Outcome::Converged),
            walking: count(Outcome::Walking),
            fell: count(Outcome::Fell),
            error: count(Outcome::Error),
            wall_time_s,
            runs_per_second: if wall_time_s > 0.0 { rows.len() as f64 / wall_time_s } else { 0.0 },
            threads,
            table: table.display().to_string(),
            plots: plots.iter().map(|p| p.display().to_string()).collect(),
        }
    }
}
