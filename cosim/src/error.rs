//! What can go wrong in the engine, by kind, with the messages a user reads.

use fmi::import::Status;
use fmi::vars::{Causality, VarType};
use std::fmt;
use std::path::PathBuf;

/// An error of the co-simulation engine. Its `Display` is the message for the user; the variant
/// tells a caller what kind of problem it is (a bad option, a missing variable, a failed FMI
/// call, ...). A fall of the plant is not an error: it is [`crate::StepStatus::Terminated`].
#[derive(Debug, Clone, PartialEq)]
pub enum CosimError {
    /// An option of the engine is out of range, or the calls came in a wrong order.
    Usage(String),
    /// An FMU could not be opened, unpacked, parsed or loaded, or is not a co-simulation FMU.
    Load {
        /// The FMU's role (`plant`, `controller`).
        fmu: String,
        /// The archive.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The FMU has no variable of this name.
    NoVariable {
        /// The FMU's role.
        fmu: String,
        /// The name asked for.
        name: String,
    },
    /// The variable exists with another type than the one asked for.
    WrongType {
        /// The FMU's role.
        fmu: String,
        /// The variable.
        name: String,
        /// Its type.
        actual: VarType,
        /// The type asked for.
        expected: VarType,
    },
    /// The variable cannot be given a start value (an output, the independent variable, a
    /// calculated parameter, or a String).
    NotSettable {
        /// The FMU's role.
        fmu: String,
        /// The variable.
        name: String,
        /// Its causality (`None`: its type, String, is the reason).
        causality: Option<Causality>,
    },
    /// A value that the variable's type cannot hold (an Integer given a fraction).
    BadValue {
        /// The FMU's role.
        fmu: String,
        /// The variable.
        name: String,
        /// The value given.
        value: f64,
    },
    /// An output and an input of the same name have different types.
    Connection(String),
    /// An FMI call returned a status other than OK or Warning (or Discard where a Discard means
    /// an error).
    Call {
        /// The FMU's role.
        fmu: String,
        /// The call and what it was for.
        call: String,
        /// The status it returned.
        status: Status,
        /// The FMU's log messages of at least Warning status, joined.
        messages: String,
    },
    /// A controller variable was asked for but there is no controller FMU.
    NoController {
        /// The variable asked for.
        name: String,
    },
    /// The plant FMU lacks the Real parameters that hold the initial state.
    NoInitialState {
        /// The names the engine's options gave.
        names: Vec<String>,
    },
    /// The FMU cannot save and restore its state (`canGetAndSetFMUstate` is false).
    NoStateSupport {
        /// The FMU's role.
        fmu: String,
    },
    /// A snapshot given to restore does not belong to this co-simulation.
    SnapshotMismatch(&'static str),
    /// Writing a file (a recording) failed.
    Io {
        /// The file.
        path: PathBuf,
        /// The system's message.
        message: String,
    },
}

impl fmt::Display for CosimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CosimError::Usage(m) | CosimError::Connection(m) => f.write_str(m),
            CosimError::Load { fmu, path, message } => write!(f, "{fmu} FMU {}: {message}", path.display()),
            CosimError::NoVariable { fmu, name } => write!(f, "{fmu} FMU has no variable {name:?}"),
            CosimError::WrongType { fmu, name, actual, expected } => {
                write!(f, "{fmu} variable {name} is a {}, not a {}", actual.name(), expected.name())
            }
            CosimError::NotSettable { fmu, name, causality: Some(c) } => {
                write!(f, "{fmu} variable {name} is an {c:?} and cannot be given a start value")
            }
            CosimError::NotSettable { fmu, name, causality: None } => write!(f, "{fmu} variable {name} is a String"),
            CosimError::BadValue { fmu, name, value } => write!(f, "{fmu}: {name} is an Integer, {value} is not one"),
            CosimError::Call { fmu, call, status, messages } => {
                write!(f, "{fmu}: {call} returned {status:?}: {messages}")
            }
            CosimError::NoController { name } => write!(f, "no controller FMU (asked for {name})"),
            CosimError::NoInitialState { names } => {
                write!(f, "the plant FMU has no Real parameters {} for the initial state", names.join(", "))
            }
            CosimError::NoStateSupport { fmu } => {
                write!(f, "{fmu} FMU cannot get and set its state (canGetAndSetFMUstate is false)")
            }
            CosimError::SnapshotMismatch(m) => f.write_str(m),
            CosimError::Io { path, message } => write!(f, "{}: {message}", path.display()),
        }
    }
}

impl std::error::Error for CosimError {}

/// The engine's errors read as their messages where the caller only reports them.
impl From<CosimError> for String {
    fn from(e: CosimError) -> String {
        e.to_string()
    }
}

/// A `Result` of the engine.
pub type Result<T> = std::result::Result<T, CosimError>;
