//! A recorded run: one row per communication point.

/// Columns `time` then [`crate::CoSim::output_names`]; rows stored flat.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// Column names (`time` first).
    pub names: Vec<String>,
    /// Row-major values, `names.len()` per row.
    pub data: Vec<f64>,
}

impl Recording {
    /// An empty recording with these columns (after `time`).
    pub fn new(output_names: Vec<String>) -> Self {
        let mut names = vec!["time".to_string()];
        names.extend(output_names);
        Recording { names, data: Vec::new() }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        if self.names.is_empty() {
            0
        } else {
            self.data.len() / self.names.len()
        }
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        let n = self.names.len();
        &self.data[i * n..(i + 1) * n]
    }

    /// Index of a column.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// A column as a vector.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.column_index(name)?;
        Some((0..self.rows()).map(|i| self.row(i)[j]).collect())
    }
}
