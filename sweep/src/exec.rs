//! Runs a sweep's runs on N threads: each thread takes the next run index, keeps its own runner (FMUs loaded once per thread), and turns a run that errs or panics into an error row, making its runner anew.

use std::ops::Range;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::classify::{self, Classified};
use crate::engine::{RunResult, Runner};
use crate::spec::Target;
use crate::Row;

/// What [`execute`] needs of a sweep.
pub struct Job<'a> {
    /// The indices of the runs to do (all of a sweep, or a chunk of it).
    pub runs: Range<usize>,
    /// The varied values of run `i` (one per quantity) and what they set.
    pub values: &'a (dyn Fn(usize) -> (Vec<f64>, Vec<(Target, f64)>) + Sync),
    /// A new runner (called on each thread, again after a failed run).
    pub runner: &'a (dyn Fn() -> Result<Box<dyn Runner + 'a>, String> + Sync),
    /// The outcome of a run.
    pub classify: &'a (dyn Fn(&RunResult) -> Classified + Sync),
}

/// Runs every run of `job` on `threads` threads, calling `progress(done)` after each; the rows
/// in run order, the same for any `threads`.
pub fn execute(job: &Job<'_>, threads: usize, progress: &(dyn Fn(usize) + Sync)) -> Vec<Row> {
    let n = job.runs.end;
    let (next, done) = (AtomicUsize::new(job.runs.start), AtomicUsize::new(0));
    let mut rows: Vec<Row> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..threads.clamp(1, job.runs.len().max(1)))
            .map(|_| {
                scope.spawn(|| {
                    let mut runner = None;
                    let mut out = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= n {
                            break out;
                        }
                        let (values, set) = (job.values)(i);
                        let result = run_one(job, &mut runner, &set);
                        out.push(Row { run: i, values, result });
                        progress(done.fetch_add(1, Ordering::Relaxed) + 1);
                    }
                })
            })
            .collect();
        workers.into_iter().flat_map(|w| w.join().expect("a worker catches its runs' panics")).collect()
    });
    rows.sort_by_key(|r| r.run);
    rows
}

fn run_one<'a>(job: &Job<'a>, runner: &mut Option<Box<dyn Runner + 'a>>, set: &[(Target, f64)]) -> Classified {
    if runner.is_none() {
        match (job.runner)() {
            Ok(r) => *runner = Some(r),
            Err(m) => return classify::error(m),
        }
    }
    let r = runner.as_mut().expect("made above");
    match catch_unwind(AssertUnwindSafe(|| r.run(set))) {
        Ok(Ok(res)) => (job.classify)(&res),
        Ok(Err(m)) => {
            *runner = None;
            classify::error(m)
        }
        Err(p) => {
            *runner = None;
            let m = p.downcast_ref::<String>().cloned().or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()));
            classify::error(format!("panic: {}", m.unwrap_or_default()))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classify::Outcome;
    use crate::engine::Stop;
    use std::sync::atomic::AtomicUsize;

    /// Run `i` walks `i` steps, except that run 3 panics and run 5 errs.
    struct Fake;

    impl Runner for Fake {
        fn run(&mut self, set: &[(Target, f64)]) -> Result<RunResult, String> {
            let i = set[0].1 as usize;
            match i {
                3 => panic!("run 3 panics"),
                5 => Err("fmi2Error from run 5".into()),
                _ => Ok(RunResult {
                    x0: [0.0; 12],
                    returns: vec![[0.0; 12]; i],
                    t_end: i as f64,
                    stop: Stop::Done,
                    limits: None,
                }),
            }
        }
    }

    #[test]
    fn a_run_that_panics_or_errs_is_an_error_row_and_the_sweep_goes_on() {
        let made = AtomicUsize::new(0);
        let values = |i: usize| (vec![i as f64], vec![(Target::Plant("phi".into()), i as f64)]);
        let runner = || -> Result<Box<dyn Runner>, String> {
            made.fetch_add(1, Ordering::Relaxed);
            Ok(Box::new(Fake))
        };
        let classify = |r: &RunResult| Classified {
            outcome: Outcome::Walking,
            steps: r.returns.len(),
            steps_to_converge: None,
            t_end: r.t_end,
            failure: String::new(),
            limits: None,
        };
        let job = Job { runs: 0..8, values: &values, runner: &runner, classify: &classify };
        let rows = execute(&job, 1, &|_| {});
        assert_eq!(rows.len(), 8);
        assert_eq!(rows[3].result.outcome, Outcome::Error);
        assert_eq!(rows[3].result.failure, "panic: run 3 panics");
        assert_eq!(rows[5].result.outcome, Outcome::Error);
        assert_eq!(rows[5].result.failure, "fmi2Error from run 5");
        assert_eq!((rows[7].result.outcome, rows[7].result.steps), (Outcome::Walking, 7));
        // one runner at the start, a new one after each failed run
        assert_eq!(made.load(Ordering::Relaxed), 3);
        let two = execute(&job, 2, &|_| {});
        assert_eq!(rows, two);
        // a chunk is the same rows as in the whole sweep
        let chunk = execute(&Job { runs: 2..6, ..job }, 2, &|_| {});
        assert_eq!(chunk, rows[2..6]);
    }
}
