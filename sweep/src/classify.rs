//! A run's outcome: reached the cycle (and from which step), still walking at the end, fell (and how), or could not be run.

use analysis::hybrid_loop::AllocationPeaks;
use serde::Serialize;

use crate::engine::{RunResult, Stop};
use crate::spec::{Classify, Reference};

/// The `outcome` column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// Walked every step, the last on the cycle.
    Converged,
    /// Did not fail, but is not on the cycle at the end (or reached `t_max` first).
    Walking,
    /// Failed: fell, scuffed, slipped, ... or stopped stepping.
    Fell,
    /// The run could not be done (a refused value, a failed FMI call, a panic).
    Error,
}

impl Outcome {
    /// Every outcome, in the order of the summary.
    pub const ALL: [Outcome; 4] = [Outcome::Converged, Outcome::Walking, Outcome::Fell, Outcome::Error];

    /// The outcome of that name in the table.
    pub fn from_name(name: &str) -> Option<Outcome> {
        Outcome::ALL.into_iter().find(|o| o.name() == name)
    }

    /// Its name in the table.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Converged => "converged",
            Outcome::Walking => "walking",
            Outcome::Fell => "fell",
            Outcome::Error => "error",
        }
    }
}

/// The outcome columns of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Classified {
    pub outcome: Outcome,
    /// Ground collisions walked.
    pub steps: usize,
    /// The first step `n` (1-based) from which every step's error stays below the tolerance.
    pub steps_to_converge: Option<usize>,
    pub t_end: f64,
    /// The failure's name (fell) or the error's message (error); empty otherwise.
    pub failure: String,
    /// The plant's largest friction ratio and torque while the torque allocation acted
    /// (`peak_friction_ratio`, `peak_torque`; `None`: it never did).
    pub limits: Option<AllocationPeaks>,
}

/// Classifies a run of `steps` steps. The error of step `n` is the max-norm of the state just
/// after its collision minus the previous one's (the start for the first) or minus `fixed_point`.
pub fn classify(r: &RunResult, c: &Classify, steps: usize, fixed_point: &[f64; 12]) -> Classified {
    let mut prev = r.x0;
    let errors: Vec<f64> = r
        .returns
        .iter()
        .map(|x| {
            let against = match c.reference {
                Reference::Successive => prev,
                Reference::FixedPoint => *fixed_point,
            };
            prev = *x;
            (0..12).map(|i| (x[i] - against[i]).abs()).fold(0.0, f64::max)
        })
        .collect();
    let on = |e: &f64| *e < c.tol;
    let steps_to_converge = match errors.last() {
        Some(e) if on(e) => Some(errors.iter().rposition(|e| !on(e)).map_or(1, |i| i + 2)),
        _ => None,
    };
    let (outcome, failure) = match &r.stop {
        Stop::Failed(f) => (Outcome::Fell, f.clone()),
        Stop::Done if r.returns.len() >= steps && steps_to_converge.is_some() => (Outcome::Converged, String::new()),
        Stop::Done => (Outcome::Walking, String::new()),
    };
    Classified {
        outcome,
        steps: r.returns.len(),
        steps_to_converge: if outcome == Outcome::Fell { None } else { steps_to_converge },
        t_end: r.t_end,
        failure,
        limits: r.limits,
    }
}

/// The row of a run that could not be done.
pub fn error(message: String) -> Classified {
    Classified {
        outcome: Outcome::Error,
        steps: 0,
        steps_to_converge: None,
        t_end: 0.0,
        failure: message,
        limits: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(returns: Vec<f64>, stop: Stop) -> RunResult {
        let x = |v: f64| {
            let mut x = [0.0; 12];
            x[7] = v;
            x
        };
        RunResult { x0: x(1.0), returns: returns.into_iter().map(x).collect(), t_end: 2.5, stop, limits: None }
    }

    #[test]
    fn a_run_that_settles_converges_from_the_first_step_that_stays_on_the_cycle() {
        let c = Classify { reference: Reference::Successive, tol: 1e-2 };
        // differences 0.5, 0.3, 0.1, 0.005, 0.001: on the cycle from step 4
        let r = run(vec![0.5, 0.2, 0.1, 0.105, 0.104], Stop::Done);
        let k = classify(&r, &c, 5, &[0.0; 12]);
        assert_eq!((k.outcome, k.steps, k.steps_to_converge), (Outcome::Converged, 5, Some(4)));
        // against the fixed point 0.1 in x[7]: errors 0.4, 0.1, 0, 0.005, 0.004: from step 3
        let mut star = [0.0; 12];
        star[7] = 0.1;
        let k = classify(&r, &Classify { reference: Reference::FixedPoint, tol: 1e-2 }, 5, &star);
        assert_eq!(k.steps_to_converge, Some(3));
        // fewer steps than asked: still walking
        let k = classify(&r, &c, 6, &[0.0; 12]);
        assert_eq!((k.outcome, k.steps_to_converge), (Outcome::Walking, Some(4)));
    }

    #[test]
    fn a_run_off_the_cycle_walks_and_a_failure_falls() {
        let c = Classify { reference: Reference::Successive, tol: 1e-2 };
        let k = classify(&run(vec![0.5, 0.2, 0.5], Stop::Done), &c, 3, &[0.0; 12]);
        assert_eq!((k.outcome, k.steps_to_converge), (Outcome::Walking, None));
        let k = classify(&run(vec![0.5, 0.5], Stop::Failed("scuff".into())), &c, 3, &[0.0; 12]);
        assert_eq!((k.outcome, k.steps, k.steps_to_converge, k.failure.as_str()), (Outcome::Fell, 2, None, "scuff"));
        assert_eq!(k.t_end, 2.5);
    }
}
