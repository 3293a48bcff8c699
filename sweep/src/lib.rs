//! Sweeps of closed-loop runs (basin maps, slope ranges, Monte Carlo): a TOML spec ([`spec`]), its runs' values ([`sample`]), one run interface for the in-process loops and the FMUs ([`engine`]) run on N threads ([`exec`]), each run's outcome ([`classify`]), the table ([`table`], and as Parquet [`parquet_table`]) and the plots ([`plot`]).
//!
//! ```no_run
//! let text = std::fs::read_to_string("examples/sweeps/basin.toml").unwrap();
//! let sweep = sweep::Sweep::parse(&text, Default::default()).unwrap();
//! let rows = sweep.execute(2, &|_done| {});
//! sweep.write(std::path::Path::new("out/basin"), &rows, 1.0, 2).unwrap();
//! ```

pub mod classify;
pub mod engine;
pub mod exec;
pub mod fmu_cache;
pub mod parquet_table;
pub mod plot;
pub mod sample;
pub mod spec;
pub mod table;

use std::ops::Range;
use std::path::{Path, PathBuf};

use classify::{classify, Classified};
use cosim::UnpackLimits;
use engine::Engine;
use spec::{Sampling, Spec, SpecError, Target};
use table::Summary;

/// One run's row: its index, the value of each varied quantity (spec order), its outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub run: usize,
    pub values: Vec<f64>,
    pub result: Classified,
}

/// A checked spec with its engine: every name known, every range non-empty.
pub struct Sweep {
    pub spec: Spec,
    pub engine: Engine,
    nominal: Vec<f64>,
}

impl Sweep {
    /// Parses `text` and checks it against its engine (the FMUs' variables, or the in-process
    /// model's parameters) before any run: an error names the spec's line.
    pub fn parse(text: &str, unpack: UnpackLimits) -> Result<Sweep, SpecError> {
        Sweep::new(Spec::parse(text)?, unpack)
    }

    /// Checks `spec` against its engine.
    pub fn new(spec: Spec, unpack: UnpackLimits) -> Result<Sweep, SpecError> {
        let engine = Engine::new(&spec, unpack)?;
        let mut nominal = Vec::new();
        for q in &spec.quantities {
            let at = |message| SpecError { line: Some(q.line), message };
            for t in &q.targets[1..] {
                engine.nominal(t).map_err(at)?;
            }
            nominal.push(engine.nominal(&q.targets[0]).map_err(at)?);
        }
        Ok(Sweep { spec, engine, nominal })
    }

    /// The number of runs.
    pub fn runs(&self) -> usize {
        self.spec.runs()
    }

    /// The varied values of run `i`, one per quantity.
    pub fn values(&self, i: usize) -> Vec<f64> {
        sample::run_values(&self.spec.quantities, &self.nominal, self.spec.sampling, i)
    }

    /// The input columns: (name, quantity index), a quantity's `also` targets after it.
    pub fn columns(&self) -> Vec<(String, usize)> {
        let q = &self.spec.quantities;
        q.iter().enumerate().flat_map(|(j, q)| q.targets.iter().map(move |t| (t.column(), j))).collect()
    }

    fn assignments(&self, values: &[f64]) -> Vec<(Target, f64)> {
        let q = &self.spec.quantities;
        q.iter().zip(values).flat_map(|(q, &v)| q.targets.iter().map(move |t| (t.clone(), v))).collect()
    }

    /// Runs every run on `threads` threads ([`exec::execute`]), calling `progress(done)` after
    /// each: a run that errs or panics is an error row and the sweep goes on. The rows are in run
    /// order and do not depend on `threads`.
    pub fn execute(&self, threads: usize, progress: &(dyn Fn(usize) + Sync)) -> Vec<Row> {
        self.execute_runs(0..self.runs(), threads, progress)
    }

    /// Runs the runs `runs` only (a chunk of the sweep, e.g. on one dask worker): the same rows
    /// as those of [`Sweep::execute`] with these indices, since a run's values depend on its
    /// index alone. An error if the range is empty or goes past the last run.
    pub fn execute_runs(&self, runs: Range<usize>, threads: usize, progress: &(dyn Fn(usize) + Sync)) -> Vec<Row> {
        let values = |i: usize| {
            let v = self.values(i);
            let set = self.assignments(&v);
            (v, set)
        };
        let runner = || self.engine.runner();
        let fixed_point = self.engine.fixed_point();
        let classify = |r: &engine::RunResult| classify(r, &self.spec.classify, self.spec.steps, &fixed_point);
        let job = exec::Job { runs, values: &values, runner: &runner, classify: &classify };
        exec::execute(&job, threads, progress)
    }

    /// Checks that `runs` is a non-empty range of this sweep's run indices.
    pub fn check_runs(&self, runs: &Range<usize>) -> Result<(), String> {
        if runs.is_empty() || runs.end > self.runs() {
            return Err(format!("runs {}..{}: not a non-empty range within 0..{}", runs.start, runs.end, self.runs()));
        }
        Ok(())
    }

    /// Loads FMUs from `dir/<SHA-256 of the archive>/`, unpacking each there once
    /// ([`fmu_cache::unpacked`]) instead of into a temporary folder per runner. No effect in
    /// process.
    pub fn use_fmu_cache(&mut self, dir: &Path) {
        if let Engine::Fmu(e) = &mut self.engine {
            e.cache = Some(dir.to_path_buf());
        }
    }

    /// Writes `dir/table.csv`, `dir/table.parquet` and the plots (a basin map for a grid of two
    /// quantities, the share of each outcome against each quantity, a histogram of the steps for
    /// random sampling) and returns the summary.
    pub fn write(&self, dir: &Path, rows: &[Row], wall_time_s: f64, threads: usize) -> Result<Summary, String> {
        let table = self.write_table(dir, rows)?;
        self.write_plots(dir, rows, &table, wall_time_s, threads)
    }

    /// Writes `dir/table.csv` alone (rows of a chunk: the same header and formatting) and
    /// returns its path.
    pub fn write_table(&self, dir: &Path, rows: &[Row]) -> Result<PathBuf, String> {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let table = dir.join("table.csv");
        table::write_csv(&table, &self.columns(), rows)?;
        Ok(table)
    }

    /// Reads a table this sweep wrote (or one assembled from its chunks, in run order), checking
    /// its header and each row's inputs against the spec.
    pub fn read_table(&self, path: &Path) -> Result<Vec<Row>, String> {
        let rows = table::read_csv(path, &self.columns())?;
        for r in &rows {
            let expected = (r.run < self.runs()).then(|| self.values(r.run));
            if expected.as_ref() != Some(&r.values) {
                return Err(format!("{}: run {}: its inputs are not this spec's", path.display(), r.run));
            }
        }
        Ok(rows)
    }

    /// Writes `dir/table.parquet` and the plots of `rows` (e.g. read back with
    /// [`Sweep::read_table`]) into `dir` and returns the summary, with `table` the CSV they came
    /// from.
    pub fn write_plots(
        &self,
        dir: &Path,
        rows: &[Row],
        table: &Path,
        wall_time_s: f64,
        threads: usize,
    ) -> Result<Summary, String> {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let parquet = dir.join("table.parquet");
        parquet_table::write_parquet(&parquet, &self.columns(), rows)?;
        let plots = self.plots(dir, rows)?;
        Ok(Summary::of(rows, wall_time_s, threads, table, Some(&parquet), &plots))
    }

    fn plots(&self, dir: &Path, rows: &[Row]) -> Result<Vec<PathBuf>, String> {
        let q = &self.spec.quantities;
        let name = |j: usize| q[j].targets[0].column();
        let mut out = Vec::new();
        let law = match &self.spec.engine {
            spec::EngineSpec::InProcess { hybrid: true, gains: spec::Gains::Gait } => "hybrid controller".to_string(),
            spec::EngineSpec::InProcess { hybrid: true, gains: spec::Gains::Paper } => {
                "hybrid controller, the paper's gains".to_string()
            }
            spec::EngineSpec::InProcess { hybrid: true, gains: spec::Gains::File(p) } => {
                format!("hybrid controller, the gains of {}", p.display())
            }
            spec::EngineSpec::InProcess { hybrid: false, .. } => "PD + gravity compensation".to_string(),
            spec::EngineSpec::Fmu { controller, .. } => {
                controller.as_ref().map_or("no controller".into(), |c| c.display().to_string())
            }
        };
        if self.spec.sampling == Sampling::Grid && q.len() == 2 {
            let title = format!("{} steps, {law}: outcome over {} and {}", self.spec.steps, name(0), name(1));
            out.extend(plot::basin_map(dir, rows, [&name(0), &name(1)], &title)?);
        }
        for j in 0..q.len() {
            out.extend(plot::fractions(dir, rows, j, &name(j), self.spec.sampling)?);
        }
        if let Sampling::Random { runs, .. } = self.spec.sampling {
            let title = format!("{runs} runs of {} steps, {law}: steps walked", self.spec.steps);
            out.extend(plot::histogram(dir, rows, &title)?);
        }
        Ok(out)
    }
}
