//! The result table (CSV, one row per run: the run's index, every varied input by its name, the outcome columns) and the JSON summary.

use std::path::Path;

use serde::Serialize;

use crate::classify::{Classified, Outcome};
use crate::Row;
use analysis::hybrid_loop::AllocationPeaks;

/// The outcome columns, after the inputs.
/// `peak_friction_ratio` and `peak_torque` (N m) are the plant's while the torque allocation acted
/// (empty if it never did).
pub const OUTCOME_COLUMNS: [&str; 7] =
    ["outcome", "steps", "steps_to_converge", "t_end", "failure", "peak_friction_ratio", "peak_torque"];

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
        rec.push(c.limits.map_or(String::new(), |l| l.friction_ratio.to_string()));
        rec.push(c.limits.map_or(String::new(), |l| l.torque.to_string()));
        w.write_record(&rec).map_err(err)?;
    }
    w.flush().map_err(|e| format!("{}: {e}", path.display()))
}

/// Reads a table written by [`write_csv`] with these input `columns`: an error names the line
/// that does not parse or a header that is not this one. A quantity's `also` columns repeat its
/// value and are checked to.
pub fn read_csv(path: &Path, columns: &[(String, usize)]) -> Result<Vec<Row>, String> {
    let err = |e: csv::Error| format!("{}: {e}", path.display());
    let mut r = csv::ReaderBuilder::new().has_headers(false).from_path(path).map_err(err)?;
    let mut records = r.records();
    let header = records.next().ok_or_else(|| format!("{}: empty", path.display()))?.map_err(err)?;
    let mut expected = vec!["run".to_string()];
    expected.extend(columns.iter().map(|c| c.0.clone()));
    expected.extend(OUTCOME_COLUMNS.map(String::from));
    if header.iter().ne(expected.iter().map(String::as_str)) {
        return Err(format!("{}: the header is not {}", path.display(), expected.join(",")));
    }
    let quantities = columns.iter().map(|c| c.1 + 1).max().unwrap_or(0);
    let mut rows = Vec::new();
    for (k, rec) in records.enumerate() {
        let rec = rec.map_err(err)?;
        let line = k + 2;
        let bad = |what: &str| format!("{}: line {line}: {what}", path.display());
        if rec.len() != expected.len() {
            return Err(bad(&format!("{} fields, not {}", rec.len(), expected.len())));
        }
        let num = |i: usize| rec[i].parse::<f64>().map_err(|_| bad(&format!("{}: not a number", expected[i])));
        let int = |i: usize| rec[i].parse::<usize>().map_err(|_| bad(&format!("{}: not a count", expected[i])));
        let mut values = vec![f64::NAN; quantities];
        for (c, &(_, j)) in columns.iter().enumerate() {
            let v = num(c + 1)?;
            if values[j].is_nan() {
                values[j] = v;
            } else if values[j].to_bits() != v.to_bits() {
                return Err(bad(&format!("{}: not the value of its quantity", expected[c + 1])));
            }
        }
        let o = columns.len() + 1;
        let outcome = Outcome::from_name(&rec[o]).ok_or_else(|| bad(&format!("outcome: {:?}", &rec[o])))?;
        let steps_to_converge = if rec[o + 2].is_empty() { None } else { Some(int(o + 2)?) };
        let limits = match (rec[o + 5].is_empty(), rec[o + 6].is_empty()) {
            (true, true) => None,
            (false, false) => Some(AllocationPeaks { friction_ratio: num(o + 5)?, torque: num(o + 6)? }),
            _ => return Err(bad("peak_friction_ratio and peak_torque: one empty, not both")),
        };
        let result = Classified {
            outcome,
            steps: int(o + 1)?,
            steps_to_converge,
            t_end: num(o + 3)?,
            failure: rec[o + 4].to_string(),
            limits,
        };
        rows.push(Row { run: int(0)?, values, result });
    }
    Ok(rows)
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
    /// The same table as Parquet ([`crate::parquet_table`]); `None` for a chunk's table
    /// (`--no-plots`), which is CSV alone.
    pub parquet: Option<String>,
    /// The plots written (SVG and PNG).
    pub plots: Vec<String>,
}

impl Summary {
    /// Counts the outcomes of `rows`.
    pub fn of(
        rows: &[Row],
        wall_time_s: f64,
        threads: usize,
        table: &Path,
        parquet: Option<&Path>,
        plots: &[std::path::PathBuf],
    ) -> Summary {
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
            parquet: parquet.map(|p| p.display().to_string()),
            plots: plots.iter().map(|p| p.display().to_string()).collect(),
        }
    }
}
