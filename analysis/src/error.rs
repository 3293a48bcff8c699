//! Why a step of a closed loop did not end in a ground collision, by kind.

use std::fmt;

/// Why a step of a closed-loop run (in process or through the FMUs) did not end in a ground
/// collision. [`StepError::Failed`] and [`StepError::Terminated`] are results of the physics (a
/// fall, a scuff, a slip, ...); the others mean the run itself could not go on. Its `Display` is
/// the message of the run's report.
#[derive(Debug, Clone, PartialEq)]
pub enum StepError {
    /// The in-process plant failed at `t`, `step_time` into the step.
    Failed {
        /// What failed.
        failure: plant::Failure,
        /// Absolute time, s.
        t: f64,
        /// Time since the step began, s.
        step_time: f64,
    },
    /// The plant FMU terminated the run at `t` (a fall or another failure of the model).
    Terminated {
        /// The FMU's last successful time, s.
        t: f64,
        /// What it logged.
        reason: String,
    },
    /// The plant's integration could not proceed past `t`.
    Stuck {
        /// The time the state was kept at, s.
        t: f64,
        /// Why.
        reason: plant::StuckReason,
    },
    /// No ground collision within `within` seconds of the step's start.
    NoCollision {
        /// The step horizon, s.
        within: f64,
    },
    /// The engine failed (an FMI call, a missing variable, ...).
    Engine(cosim::CosimError),
    /// The start state or the parameters were refused.
    Invalid(String),
}

impl StepError {
    /// Whether the robot failed (a result of the physics), rather than the run.
    pub fn is_fall(&self) -> bool {
        matches!(self, StepError::Failed { .. } | StepError::Terminated { .. })
    }
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StepError::Failed { failure, t, step_time } => {
                write!(f, "{} at t = {t:.6} s (step time {step_time:.6} s)", failure.describe())
            }
            StepError::Terminated { t, reason } => {
                write!(f, "the robot failed before the next collision, at t = {t:.6} s: {reason}")
            }
            StepError::Stuck { t, reason } => write!(f, "integration stopped at t = {t} s: {}", reason.describe()),
            StepError::NoCollision { within } => write!(f, "no ground collision within {within} s"),
            StepError::Engine(e) => write!(f, "{e}"),
            StepError::Invalid(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for StepError {}

impl From<cosim::CosimError> for StepError {
    fn from(e: cosim::CosimError) -> Self {
        StepError::Engine(e)
    }
}

/// Where a caller only reports the error.
impl From<StepError> for String {
    fn from(e: StepError) -> String {
        e.to_string()
    }
}
