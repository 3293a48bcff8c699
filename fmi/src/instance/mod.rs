//! The FMI 2.0 Co-Simulation call-sequence state machine around one
//! [`CoSimModel`], in safe Rust (the C pointers are turned into slices by
//! [`crate::export`] before they get here).
//!
//! States follow the standard's co-simulation state chart (section 4.2.4)
//! without the asynchronous `stepInProgress`/`stepCanceled` (steps here are
//! synchronous, `fmi2DoStep` never returns `fmi2Pending`):
//!
//! | state | entered by |
//! |---|---|
//! | `Instantiated` | `fmi2Instantiate`, `fmi2Reset` |
//! | `InitializationMode` | `fmi2EnterInitializationMode` |
//! | `StepComplete` | `fmi2ExitInitializationMode`, a successful `fmi2DoStep` |
//! | `StepFailed` | `fmi2DoStep` returning `fmi2Discard` (e.g. the model terminated) |
//! | `Terminated` | `fmi2Terminate` |
//! | `Error` | a model computation failing with `fmi2Error` |
//! | `Fatal` | a panic inside the FMU |
//! | `EventMode` | Model Exchange: `fmi2ExitInitializationMode`, `fmi2EnterEventMode` |
//! | `ContinuousTimeMode` | Model Exchange: `fmi2EnterContinuousTimeMode` |
//!
//! An instance created as `fmi2ModelExchange` (for a model with
//! [`CoSimModel::model_exchange`]) follows the Model Exchange state chart
//! (section 3.2.3, `model_exchange.rs`) instead of `StepComplete`/`StepFailed`.
//!
//! A call that is not allowed in the current state, or whose arguments are
//! invalid (unknown value reference, wrong type, NaN, ...), returns
//! `fmi2Error` with a message naming the function and leaves the instance
//! (state and values) unchanged. Only failures of the model's own
//! computations (`fmi2ExitInitializationMode`, `fmi2DoStep`) move it to
//! `Error`, from which `fmi2Reset`, `fmi2SetFMUstate` and
//! `fmi2FreeInstance` lead out.
//!
//! Time: `fmi2DoStep` requires `currentCommunicationPoint` to equal the
//! instance's time within `1e-9 * max(1, |t|)` ([`TIME_TOLERANCE`]); the
//! step then starts at the master's value, so no drift accumulates between
//! the two clocks.

#![warn(missing_docs)]

mod fmu_state;
mod lifecycle;
mod model_exchange;
mod states;
mod values;

pub use fmu_state::Snapshot;
pub use states::{masks, same_time, Core, Mask, State, TIME_TOLERANCE};

use crate::abi::*;
use crate::logging::Logger;
use crate::model::{CoSimModel, ModelError, Severity};
use std::collections::HashSet;
use std::ffi::CString;
use std::path::PathBuf;

/// Arguments of `fmi2Instantiate`, already converted from C.
#[derive(Debug, Clone)]
pub struct InstantiateArgs<'a> {
    /// `instanceName`.
    pub instance_name: &'a str,
    /// `fmuType` (must be `fmi2CoSimulation`).
    pub fmu_type: fmi2Type,
    /// `fmuGUID` (must equal the model's).
    pub guid: &'a str,
    /// `fmuResourceLocation`, a `file:` URI (or a plain path), if given.
    pub resource_location: Option<&'a str>,
    /// `loggingOn`.
    pub logging_on: bool,
}

/// Converts `fmuResourceLocation` to a directory: `file:///a/b`,
/// `file://localhost/a/b`, `file:/a/b` (percent-decoded) or a plain path.
/// Other URI schemes give `None`.
pub fn resource_path(location: &str) -> Option<PathBuf> {
    let rest = if let Some(r) = location.strip_prefix("file://") {
        r.strip_prefix("localhost").unwrap_or(r)
    } else if let Some(r) = location.strip_prefix("file:") {
        r
    } else if location.contains("://") {
        return None;
    } else {
        return Some(PathBuf::from(location));
    };
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[i + 1..i + 3]).ok();
            if let Some(v) = hex.and_then(|h| u8::from_str_radix(h, 16).ok()) {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    use std::os::unix::ffi::OsStringExt;
    Some(PathBuf::from(std::ffi::OsString::from_vec(out)))
}

/// One FMU instance: the model, the state machine and the logger.
pub struct Instance<M: CoSimModel> {
    model: M,
    core: Core,
    logger: Logger,
    /// Strings handed out by the last `fmi2GetString` (valid until the next call).
    strings: Vec<CString>,
    /// The `fmi2FMUstate` pointers this instance allocated and not yet freed.
    snapshots: HashSet<usize>,
    resources: Option<PathBuf>,
    /// Instantiated as `fmi2ModelExchange` (else `fmi2CoSimulation`).
    model_exchange: bool,
}

/// Status of a model error.
fn severity_status(s: Severity) -> fmi2Status {
    match s {
        Severity::Warning => fmi2Warning,
        Severity::Discard => fmi2Discard,
        Severity::Error => fmi2Error,
    }
}

/// The worse of two statuses.
fn worse(a: fmi2Status, b: fmi2Status) -> fmi2Status {
    a.max(b)
}

impl<M: CoSimModel> Instance<M> {
    /// `fmi2Instantiate`: checks the arguments (logging why it refuses) and
    /// creates the model.
    pub fn new(args: InstantiateArgs<'_>, mut logger: Logger) -> Option<Self> {
        let info = M::info();
        let f = "fmi2Instantiate";
        if args.instance_name.is_empty() {
            logger.status(fmi2Error, &format!("{f}: instanceName must not be empty"));
            return None;
        }
        let model_exchange = args.fmu_type == fmi2ModelExchange;
        if !(args.fmu_type == fmi2CoSimulation || model_exchange && M::model_exchange().is_some()) {
            let what =
                if model_exchange { "fmi2ModelExchange".to_string() } else { format!("fmuType {}", args.fmu_type) };
            let supported = if M::model_exchange().is_some() {
                "fmi2CoSimulation and fmi2ModelExchange"
            } else {
                "only fmi2CoSimulation"
            };
            logger.status(fmi2Error, &format!("{f}: {} supports {supported}, not {what}", info.model_identifier));
            return None;
        }
        if args.guid != info.guid {
            logger.status(
                fmi2Error,
                &format!(
                    "{f}: GUID \"{}\" does not match this FMU's \"{}\" (modelDescription.xml from another build?)",
                    args.guid, info.guid
                ),
            );
            return None;
        }
        let resources = args.resource_location.and_then(resource_path);
        if info.needs_resources && resources.is_none() {
            logger.status(
                fmi2Error,
                &format!(
                    "{f}: {} needs its resources folder but fmuResourceLocation is {:?}",
                    info.model_identifier, args.resource_location
                ),
            );
            return None;
        }
        let model = match M::instantiate(resources.as_deref()) {
            Ok(m) => m,
            Err(e) => {
                logger.status(fmi2Error, &format!("{f}: {}", e.message));
                return None;
            }
        };
        logger.trace(&format!("{f}: {} instantiated (GUID {})", info.model_identifier, info.guid));
        Some(Instance {
            model,
            core: Core::default(),
            logger,
            strings: Vec::new(),
            snapshots: HashSet::new(),
            resources,
            model_exchange,
        })
    }

    /// The model (read only).
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The state-machine data.
    pub fn core(&self) -> &Core {
        &self.core
    }

    /// Current call-sequence state.
    pub fn state(&self) -> State {
        self.core.state
    }

    /// The logger.
    pub fn logger(&mut self) -> &mut Logger {
        &mut self.logger
    }

    /// Whether the instance was instantiated for Model Exchange.
    pub fn is_model_exchange(&self) -> bool {
        self.model_exchange
    }

    /// A co-simulation function called on a Model Exchange instance is refused (logged).
    pub fn check_co_simulation(&mut self, function: &str) -> Result<(), fmi2Status> {
        if self.model_exchange {
            return Err(self.fail(function, "a co-simulation function, but the instance is for Model Exchange"));
        }
        Ok(())
    }

    /// A Model Exchange function called on a co-simulation instance is refused (logged).
    pub fn check_model_exchange(&mut self, function: &str) -> Result<(), fmi2Status> {
        if !self.model_exchange {
            return Err(self.fail(function, "a Model Exchange function, but the instance is for co-simulation"));
        }
        Ok(())
    }

    /// The resources folder given at instantiation, if any.
    pub fn resources(&self) -> Option<&std::path::Path> {
        self.resources.as_deref()
    }

    /// Logs the `logCalls` trace line of a call.
    pub fn trace(&mut self, call: &str) {
        self.logger.trace(call);
    }

    /// Reports an error of `function` and returns `fmi2Error`.
    #[cold]
    pub fn fail(&mut self, function: &str, message: &str) -> fmi2Status {
        self.logger.status(fmi2Error, &format!("{function}: {message}"));
        fmi2Error
    }

    /// Marks the instance fatal after a panic (or other corruption) in `function`.
    pub fn fatal(&mut self, function: &str, message: &str) -> fmi2Status {
        self.core.state = State::Fatal;
        self.logger.status(
            fmi2Fatal,
            &format!("{function}: {message}; the instance is unusable, only fmi2FreeInstance is allowed"),
        );
        fmi2Fatal
    }

    /// Checks that `function` may be called in the current state.
    #[inline]
    pub fn check_state(&mut self, function: &str, mask: Mask) -> Result<(), fmi2Status> {
        if mask.contains(self.core.state) {
            Ok(())
        } else {
            Err(self.wrong_state(function))
        }
    }

    #[cold]
    fn wrong_state(&mut self, function: &str) -> fmi2Status {
        self.fail(function, &format!("not allowed in state {:?}", self.core.state))
    }

    fn report(&mut self, function: &str, e: &ModelError) -> fmi2Status {
        let s = severity_status(e.severity);
        self.logger.status(s, &format!("{function}: {}", e.message));
        s
    }
}
