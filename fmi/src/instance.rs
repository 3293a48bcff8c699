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

use crate::abi::*;
use crate::logging::{Logger, ModelLog};
use crate::model::{fill, CoSimModel, ModelError, Severity, StepOutcome, Value};
use crate::snapshot;
use crate::vars::{Access, VarType};
use std::collections::HashSet;
use std::ffi::CString;
use std::path::PathBuf;

/// Relative tolerance of communication-point comparisons (with a floor of 1 s).
pub const TIME_TOLERANCE: f64 = 1e-9;

/// Do two instants agree within [`TIME_TOLERANCE`]?
pub fn same_time(a: f64, b: f64) -> bool {
    (a - b).abs() <= TIME_TOLERANCE * a.abs().max(b.abs()).max(1.0)
}

/// State of the call sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum State {
    /// After `fmi2Instantiate` / `fmi2Reset`.
    Instantiated,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    InitializationMode,
    /// Ready for `fmi2DoStep`.
    StepComplete,
    /// `fmi2DoStep` returned `fmi2Discard`; see `fmi2Terminated`.
    StepFailed,
    /// After `fmi2Terminate`.
    Terminated,
    /// A model computation failed.
    Error,
    /// A panic occurred inside the FMU: only `fmi2FreeInstance` is allowed.
    Fatal,
}

impl State {
    const fn bit(self) -> u8 {
        1 << (self as u8)
    }

    /// Code used in serialised states.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// Inverse of [`State::code`].
    pub fn from_code(c: u8) -> Option<State> {
        use State::*;
        [Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error, Fatal]
            .into_iter()
            .find(|s| s.code() == c)
    }
}

/// Set of states in which a function may be called.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Mask(u8);

impl Mask {
    const fn of(states: &[State]) -> Mask {
        let mut m = 0;
        let mut i = 0;
        while i < states.len() {
            m |= states[i].bit();
            i += 1;
        }
        Mask(m)
    }

    /// Is `s` in the set?
    #[inline]
    pub fn contains(self, s: State) -> bool {
        self.0 & s.bit() != 0
    }
}

/// The allowed-states table of the standard (section 4.2.4), restricted to
/// the states this layer has.
pub mod masks {
    use super::Mask;
    use super::State::*;
    /// `fmi2SetDebugLogging`.
    pub const SET_DEBUG_LOGGING: Mask =
        Mask::of(&[Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, Error]);
    /// `fmi2FreeInstance`, `fmi2Reset`, `fmi2Get/Set/FreeFMUstate`, (de)serialisation.
    pub const ANY_BUT_FATAL: Mask = SET_DEBUG_LOGGING;
    /// `fmi2SetupExperiment`, `fmi2EnterInitializationMode`.
    pub const INSTANTIATED: Mask = Mask::of(&[Instantiated]);
    /// `fmi2ExitInitializationMode`.
    pub const INITIALIZATION_MODE: Mask = Mask::of(&[InitializationMode]);
    /// `fmi2Terminate`.
    pub const TERMINATE: Mask = Mask::of(&[StepComplete, StepFailed]);
    /// `fmi2Get{Real,Integer,Boolean,String}`, `fmi2GetDirectionalDerivative`.
    pub const GET: Mask = Mask::of(&[InitializationMode, StepComplete, StepFailed, Terminated, Error]);
    /// `fmi2Set{Real,Integer,Boolean,String}`, `fmi2SetRealInputDerivatives`.
    pub const SET: Mask = Mask::of(&[Instantiated, InitializationMode, StepComplete]);
    /// `fmi2GetRealOutputDerivatives`.
    pub const GET_OUTPUT_DERIVATIVES: Mask = Mask::of(&[StepComplete, StepFailed, Terminated, Error]);
    /// `fmi2DoStep`.
    pub const DO_STEP: Mask = Mask::of(&[StepComplete]);
    /// `fmi2CancelStep` (only in `stepInProgress`, which never exists here).
    pub const CANCEL_STEP: Mask = Mask::of(&[]);
    /// `fmi2Get*Status`.
    pub const GET_STATUS: Mask = Mask::of(&[StepComplete, StepFailed, Terminated]);
}

/// Everything of an instance that is not the model or the logger: the part
/// of the state machine saved with an FMU state.
#[derive(Debug, Clone, PartialEq)]
pub struct Core {
    /// Call-sequence state.
    pub state: State,
    /// Current communication point.
    pub time: f64,
    /// `startTime` of `fmi2SetupExperiment` (0 by default).
    pub start_time: f64,
    /// `stopTime` if `stopTimeDefined`.
    pub stop_time: Option<f64>,
    /// `tolerance` if `toleranceDefined`.
    pub tolerance: Option<f64>,
    /// `fmi2Terminated` status: the model asked to end the simulation.
    pub terminated: bool,
    /// `fmi2LastSuccessfulTime` status.
    pub last_successful_time: f64,
}

impl Default for Core {
    fn default() -> Self {
        Core {
            state: State::Instantiated,
            time: 0.0,
            start_time: 0.0,
            stop_time: None,
            tolerance: None,
            terminated: false,
            last_successful_time: 0.0,
        }
    }
}

/// A saved FMU state (`fmi2FMUstate` points to one of these).
#[derive(Debug, Clone)]
pub struct Snapshot<M> {
    /// The model.
    pub model: M,
    /// The state machine.
    pub core: Core,
}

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

/// A value type of the typed setters: its FMI type, and how the values of a checked call
/// reach the model.
trait Scalar<'a>: Copy {
    const TY: VarType;
    fn value(self) -> Value<'a>;
    fn write_one<M: CoSimModel>(model: &mut M, vr: u32, x: Self);
    fn write<M: CoSimModel>(model: &mut M, vrs: &[fmi2ValueReference], values: &[Self]) {
        for (&vr, &x) in vrs.iter().zip(values) {
            Self::write_one(model, vr, x);
        }
    }
}

impl Scalar<'_> for f64 {
    const TY: VarType = VarType::Real;
    fn value(self) -> Value<'static> {
        Value::Real(self)
    }
    fn write_one<M: CoSimModel>(model: &mut M, vr: u32, x: f64) {
        model.set_real(vr, x);
    }
    fn write<M: CoSimModel>(model: &mut M, vrs: &[fmi2ValueReference], values: &[f64]) {
        model.set_reals(vrs, values);
    }
}

impl Scalar<'_> for i32 {
    const TY: VarType = VarType::Integer;
    fn value(self) -> Value<'static> {
        Value::Integer(self)
    }
    fn write_one<M: CoSimModel>(model: &mut M, vr: u32, x: i32) {
        model.set_integer(vr, x);
    }
}

impl Scalar<'_> for bool {
    const TY: VarType = VarType::Boolean;
    fn value(self) -> Value<'static> {
        Value::Boolean(self)
    }
    fn write_one<M: CoSimModel>(model: &mut M, vr: u32, x: bool) {
        model.set_boolean(vr, x);
    }
}

impl<'a> Scalar<'a> for &'a str {
    const TY: VarType = VarType::String;
    fn value(self) -> Value<'a> {
        Value::String(self)
    }
    fn write_one<M: CoSimModel>(model: &mut M, vr: u32, x: &'a str) {
        model.set_string(vr, x);
    }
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
        if args.fmu_type != fmi2CoSimulation {
            let what = if args.fmu_type == fmi2ModelExchange {
                "fmi2ModelExchange".to_string()
            } else {
                format!("fmuType {}", args.fmu_type)
            };
            logger.status(
                fmi2Error,
                &format!("{f}: {} supports only fmi2CoSimulation, not {what}", info.model_identifier),
            );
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

    /// `fmi2SetDebugLogging`.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> fmi2Status {
        let f = "fmi2SetDebugLogging";
        if let Err(s) = self.check_state(f, masks::SET_DEBUG_LOGGING) {
            return s;
        }
        match self.logger.set_debug_logging(on, categories) {
            Ok(()) => fmi2OK,
            Err(m) => self.fail(f, &m),
        }
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start_time: f64, stop_time: Option<f64>) -> fmi2Status {
        let f = "fmi2SetupExperiment";
        if let Err(s) = self.check_state(f, masks::INSTANTIATED) {
            return s;
        }
        if let Some(tol) = tolerance {
            if !(tol.is_finite() && tol > 0.0) {
                return self.fail(f, &format!("tolerance = {tol} must be finite and > 0"));
            }
        }
        if !start_time.is_finite() {
            return self.fail(f, &format!("startTime = {start_time} must be finite"));
        }
        if let Some(stop) = stop_time {
            if !stop.is_finite() || stop < start_time {
                return self.fail(f, &format!("stopTime = {stop} must be finite and >= startTime = {start_time}"));
            }
        }
        if let Err(e) = self.model.setup_experiment(tolerance, start_time, stop_time) {
            return self.report(f, &e);
        }
        self.core.tolerance = tolerance;
        self.core.start_time = start_time;
        self.core.stop_time = stop_time;
        self.core.time = start_time;
        self.core.last_successful_time = start_time;
        fmi2OK
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> fmi2Status {
        if let Err(s) = self.check_state("fmi2EnterInitializationMode", masks::INSTANTIATED) {
            return s;
        }
        self.core.state = State::InitializationMode;
        fmi2OK
    }

    /// `fmi2ExitInitializationMode`: the model validates its parameters and
    /// computes its initial state; a failure moves the instance to `Error`.
    pub fn exit_initialization_mode(&mut self) -> fmi2Status {
        let f = "fmi2ExitInitializationMode";
        if let Err(s) = self.check_state(f, masks::INITIALIZATION_MODE) {
            return s;
        }
        let r = self.model.exit_initialization(&mut ModelLog { logger: &mut self.logger });
        match r {
            Ok(()) => {
                self.core.state = State::StepComplete;
                fmi2OK
            }
            Err(e) if e.severity == Severity::Warning => {
                self.core.state = State::StepComplete;
                self.report(f, &e)
            }
            Err(e) => {
                self.core.state = State::Error;
                self.logger.status(fmi2Error, &format!("{f}: {}", e.message));
                fmi2Error
            }
        }
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> fmi2Status {
        if let Err(s) = self.check_state("fmi2Terminate", masks::TERMINATE) {
            return s;
        }
        self.core.state = State::Terminated;
        fmi2OK
    }

    /// `fmi2Reset`: back to `Instantiated` with start values; the log
    /// switches and saved FMU states are kept.
    pub fn reset(&mut self) -> fmi2Status {
        let f = "fmi2Reset";
        if let Err(s) = self.check_state(f, masks::ANY_BUT_FATAL) {
            return s;
        }
        if let Err(e) = self.model.reset() {
            let s = self.report(f, &e);
            if s >= fmi2Error {
                self.core.state = State::Error;
                return s;
            }
        }
        self.core = Core::default();
        self.strings.clear();
        fmi2OK
    }

    /// Checks the state and the lengths of a get call and that every value reference is of a
    /// variable of type `ty` (`Err` logged: why the first that is not is refused).
    #[inline]
    fn check_get(
        &mut self,
        function: &str,
        vrs: &[fmi2ValueReference],
        n_values: usize,
        ty: VarType,
    ) -> Result<(), fmi2Status> {
        self.check_state(function, masks::GET)?;
        if n_values != vrs.len() {
            return Err(self.fail(function, "value array and value-reference array differ in length"));
        }
        let (table, need) = (M::variables(), Access::read(ty));
        match vrs.iter().find(|&&vr| !table.access(vr).allows(need)) {
            None => Ok(()),
            Some(&vr) => Err(self.bad_variable(function, vr, ty)),
        }
    }

    /// Why `vr` is not a variable of type `ty` (unknown or of another type), reported; the status.
    #[cold]
    fn bad_variable(&mut self, function: &str, vr: fmi2ValueReference, ty: VarType) -> fmi2Status {
        match M::variables().by_vr(vr) {
            None => self.fail(function, &format!("unknown value reference {vr}")),
            Some(v) => self.fail(
                function,
                &format!("value reference {vr} ({}) is of type {}, not {}", v.name, v.ty.name(), ty.name()),
            ),
        }
    }

    /// The common getter: the whole call is checked, then the model reads the values.
    fn get_values<T>(
        &mut self,
        function: &str,
        ty: VarType,
        vrs: &[fmi2ValueReference],
        values: &mut [T],
        read: impl FnOnce(&M, &[u32], &mut [T]),
    ) -> fmi2Status {
        if let Err(s) = self.check_get(function, vrs, values.len(), ty) {
            return s;
        }
        read(&self.model, vrs, values);
        fmi2OK
    }

    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vrs: &[fmi2ValueReference], values: &mut [f64]) -> fmi2Status {
        self.get_values("fmi2GetReal", VarType::Real, vrs, values, M::get_reals)
    }

    /// `fmi2GetInteger`.
    pub fn get_integer(&mut self, vrs: &[fmi2ValueReference], values: &mut [i32]) -> fmi2Status {
        self.get_values("fmi2GetInteger", VarType::Integer, vrs, values, |m, vrs, out| {
            fill(vrs, out, |vr| m.get_integer(vr))
        })
    }

    /// `fmi2GetBoolean`.
    pub fn get_boolean(&mut self, vrs: &[fmi2ValueReference], values: &mut [bool]) -> fmi2Status {
        self.get_values("fmi2GetBoolean", VarType::Boolean, vrs, values, |m, vrs, out| {
            fill(vrs, out, |vr| m.get_boolean(vr))
        })
    }

    /// `fmi2GetString`: the returned C strings stay valid until the next
    /// `fmi2GetString` (or `fmi2Reset` / `fmi2FreeInstance`).
    pub fn get_string(&mut self, vrs: &[fmi2ValueReference]) -> Result<Vec<*const fmi2Char>, fmi2Status> {
        self.check_get("fmi2GetString", vrs, vrs.len(), VarType::String)?;
        self.strings = vrs.iter().map(|&vr| crate::logging::c_string(self.model.get_string(vr))).collect();
        Ok(self.strings.iter().map(|s| s.as_ptr()).collect())
    }

    /// The common setter (`values[i]` is the value of `vrs[i]`): all or nothing. Every value is
    /// checked (the state, the value reference's type and settability in one table look-up, a
    /// Real's finiteness, then the model's [`CoSimModel::check_value`]) before the model writes
    /// them all, so a refused call changes nothing and no undo is needed.
    fn set_values<'v, T: Scalar<'v>>(
        &mut self,
        function: &str,
        vrs: &[fmi2ValueReference],
        values: &[T],
    ) -> fmi2Status {
        if let Err(s) = self.check_state(function, masks::SET) {
            return s;
        }
        if values.len() != vrs.len() {
            return self.fail(function, "value array and value-reference array differ in length");
        }
        let (table, need) = (M::variables(), Access::write(T::TY, self.core.state == State::StepComplete));
        let mut status = fmi2OK;
        for (&vr, &x) in vrs.iter().zip(values) {
            let value = x.value();
            let finite = !matches!(value, Value::Real(r) if !r.is_finite());
            if !(finite && table.access(vr).allows(need)) {
                return self.refuse_value(function, T::TY, vr, value);
            }
            if let Err(e) = self.model.check_value(vr, value) {
                if e.severity != Severity::Warning {
                    return self.refused(function, vr, e);
                }
                status = worse(status, self.report(function, &e));
            }
        }
        T::write(&mut self.model, vrs, values);
        status
    }

    /// Why [`Self::set_values`] refuses to write `v` to `vr`, reported; the status.
    #[cold]
    fn refuse_value(&mut self, function: &str, ty: VarType, vr: fmi2ValueReference, v: Value<'_>) -> fmi2Status {
        let var = match M::variables().by_vr(vr) {
            Some(var) if var.ty == ty => var,
            _ => return self.bad_variable(function, vr, ty),
        };
        let step_mode = self.core.state == State::StepComplete;
        if !Access::of(var).allows(Access::write(ty, step_mode)) {
            let when = if step_mode { "after initialisation" } else { "in this state" };
            let what = format!(
                "value reference {vr} ({}, causality {:?}, variability {:?}) cannot be set {when}",
                var.name, var.causality, var.variability
            );
            return self.fail(function, &what);
        }
        // what is left of the predicate: a Real that is not finite
        let what = match v {
            Value::Real(x) => format!("{x} is not a finite number"),
            _ => "refused".to_string(),
        };
        self.fail(function, &format!("value reference {vr} ({}): {what}", var.name))
    }

    /// The model refused the value of `vr` (an error, not a warning): reports, and returns the status.
    #[cold]
    fn refused(&mut self, function: &str, vr: fmi2ValueReference, e: ModelError) -> fmi2Status {
        let name = M::variables().by_vr(vr).map_or("?", |v| v.name.as_str());
        self.report(
            function,
            &ModelError { severity: e.severity, message: format!("value reference {vr} ({name}): {}", e.message) },
        )
    }

    /// `fmi2SetReal`: NaN and infinities are refused.
    pub fn set_real(&mut self, vrs: &[fmi2ValueReference], values: &[f64]) -> fmi2Status {
        self.set_values("fmi2SetReal", vrs, values)
    }

    /// `fmi2SetInteger`.
    pub fn set_integer(&mut self, vrs: &[fmi2ValueReference], values: &[i32]) -> fmi2Status {
        self.set_values("fmi2SetInteger", vrs, values)
    }

    /// `fmi2SetBoolean`.
    pub fn set_boolean(&mut self, vrs: &[fmi2ValueReference], values: &[bool]) -> fmi2Status {
        self.set_values("fmi2SetBoolean", vrs, values)
    }

    /// `fmi2SetString`.
    pub fn set_string(&mut self, vrs: &[fmi2ValueReference], values: &[&str]) -> fmi2Status {
        self.set_values("fmi2SetString", vrs, values)
    }

    /// `fmi2DoStep` from `t` to `t + h`.
    pub fn do_step(&mut self, t: f64, h: f64, _no_set_fmu_state_prior: bool) -> fmi2Status {
        let f = "fmi2DoStep";
        if let Err(s) = self.check_state(f, masks::DO_STEP) {
            return s;
        }
        if !t.is_finite() {
            return self.fail(f, &format!("currentCommunicationPoint = {t} is not finite"));
        }
        if !(h.is_finite() && h > 0.0) {
            return self.fail(f, &format!("communicationStepSize = {h} must be finite and > 0"));
        }
        if !same_time(t, self.core.time) {
            return self.fail(
                f,
                &format!("currentCommunicationPoint = {t:?} differs from the FMU's time {:?}", self.core.time),
            );
        }
        if let Some(stop) = self.core.stop_time {
            if t + h > stop && !same_time(t + h, stop) {
                return self.fail(f, &format!("step to {:?} goes past stopTime = {stop:?}", t + h));
            }
        }
        let r = self.model.do_step(t, h, &mut ModelLog { logger: &mut self.logger });
        match r {
            Ok(StepOutcome::Completed) => {
                self.core.time = t + h;
                self.core.last_successful_time = t + h;
                fmi2OK
            }
            Ok(StepOutcome::Terminated { time, reason }) => {
                if !(time.is_finite() && time >= t && time <= t + h) {
                    self.core.state = State::Error;
                    return self.fail(
                        f,
                        &format!("the model terminated at t = {time:?}, outside the step [{t:?}, {:?}]", t + h),
                    );
                }
                self.core.time = time;
                self.core.last_successful_time = time;
                self.core.terminated = true;
                self.core.state = State::StepFailed;
                self.logger.status(fmi2Discard, &format!("{f}: the simulation terminated at t = {time:?}: {reason}"));
                fmi2Discard
            }
            Err(e) => match e.severity {
                Severity::Warning => {
                    self.core.time = t + h;
                    self.core.last_successful_time = t + h;
                    self.report(f, &e)
                }
                Severity::Discard => {
                    self.core.state = State::StepFailed;
                    self.core.last_successful_time = t;
                    self.report(f, &e)
                }
                Severity::Error => {
                    self.core.state = State::Error;
                    self.report(f, &e)
                }
            },
        }
    }

    /// `fmi2CancelStep`: there is never a step in progress.
    pub fn cancel_step(&mut self) -> fmi2Status {
        let f = "fmi2CancelStep";
        if let Err(s) = self.check_state(f, masks::CANCEL_STEP) {
            return s;
        }
        fmi2Error
    }

    fn check_status_kind(&mut self, function: &str, kind: fmi2StatusKind) -> Result<(), fmi2Status> {
        self.check_state(function, masks::GET_STATUS)?;
        if kind > fmi2Terminated {
            return Err(self.fail(function, &format!("invalid fmi2StatusKind {kind}")));
        }
        Ok(())
    }

    fn unsupported_status(&mut self, function: &str, kind: fmi2StatusKind) -> fmi2Status {
        let name = ["fmi2DoStepStatus", "fmi2PendingStatus", "fmi2LastSuccessfulTime", "fmi2Terminated"]
            .get(kind as usize)
            .copied()
            .unwrap_or("?");
        self.logger.status(
            fmi2Discard,
            &format!("{function}: status {name} is not provided by {function} (steps are synchronous)"),
        );
        fmi2Discard
    }

    /// `fmi2GetStatus`: `fmi2DoStepStatus` only exists for asynchronous steps, so fmi2Discard.
    pub fn get_status(&mut self, kind: fmi2StatusKind, _value: &mut fmi2Status) -> fmi2Status {
        let f = "fmi2GetStatus";
        if let Err(s) = self.check_status_kind(f, kind) {
            return s;
        }
        self.unsupported_status(f, kind)
    }

    /// `fmi2GetRealStatus(fmi2LastSuccessfulTime)`.
    pub fn get_real_status(&mut self, kind: fmi2StatusKind, value: &mut f64) -> fmi2Status {
        let f = "fmi2GetRealStatus";
        if let Err(s) = self.check_status_kind(f, kind) {
            return s;
        }
        if kind == fmi2LastSuccessfulTime {
            *value = self.core.last_successful_time;
            return fmi2OK;
        }
        self.unsupported_status(f, kind)
    }

    /// `fmi2GetIntegerStatus`: no integer status exists.
    pub fn get_integer_status(&mut self, kind: fmi2StatusKind, _value: &mut i32) -> fmi2Status {
        let f = "fmi2GetIntegerStatus";
        if let Err(s) = self.check_status_kind(f, kind) {
            return s;
        }
        self.unsupported_status(f, kind)
    }

    /// `fmi2GetBooleanStatus(fmi2Terminated)`.
    pub fn get_boolean_status(&mut self, kind: fmi2StatusKind, value: &mut bool) -> fmi2Status {
        let f = "fmi2GetBooleanStatus";
        if let Err(s) = self.check_status_kind(f, kind) {
            return s;
        }
        if kind == fmi2Terminated {
            *value = self.core.terminated;
            return fmi2OK;
        }
        self.unsupported_status(f, kind)
    }

    /// `fmi2GetStringStatus`: `fmi2PendingStatus` only exists for asynchronous steps.
    pub fn get_string_status(&mut self, kind: fmi2StatusKind) -> fmi2Status {
        let f = "fmi2GetStringStatus";
        if let Err(s) = self.check_status_kind(f, kind) {
            return s;
        }
        self.unsupported_status(f, kind)
    }

    /// A copy of the current state.
    pub fn snapshot(&self) -> Snapshot<M> {
        Snapshot { model: self.model.clone(), core: self.core.clone() }
    }

    /// Restores a copy made by [`Instance::snapshot`].
    pub fn restore(&mut self, s: &Snapshot<M>) {
        self.model = s.model.clone();
        self.core = s.core.clone();
    }

    fn owns(&self, p: fmi2FMUstate) -> bool {
        !p.is_null() && self.snapshots.contains(&(p as usize))
    }

    /// `fmi2GetFMUstate`: a new state if `*state` is NULL, else overwrites
    /// the one `*state` points to (which must be this instance's).
    pub fn get_fmu_state(&mut self, state: &mut fmi2FMUstate) -> fmi2Status {
        let f = "fmi2GetFMUstate";
        if let Err(s) = self.check_state(f, masks::ANY_BUT_FATAL) {
            return s;
        }
        let snap = self.snapshot();
        self.store(f, snap, state)
    }

    fn store(&mut self, f: &str, snap: Snapshot<M>, state: &mut fmi2FMUstate) -> fmi2Status {
        if state.is_null() {
            let p = Box::into_raw(Box::new(snap)) as fmi2FMUstate;
            self.snapshots.insert(p as usize);
            *state = p;
            fmi2OK
        } else if self.owns(*state) {
            // SAFETY: the pointer is one this instance allocated as a
            // Box<Snapshot<M>> and has not freed (it is in the registry).
            unsafe { *(*state as *mut Snapshot<M>) = snap };
            fmi2OK
        } else {
            self.fail(f, "*FMUstate is neither NULL nor an FMU state of this instance")
        }
    }

    fn borrow_state(&mut self, f: &str, state: fmi2FMUstate) -> Result<&Snapshot<M>, fmi2Status> {
        if !self.owns(state) {
            return Err(self.fail(f, "FMUstate is not an FMU state of this instance (NULL, freed or foreign)"));
        }
        // SAFETY: registered pointers are live Box<Snapshot<M>> of this instance.
        Ok(unsafe { &*(state as *const Snapshot<M>) })
    }

    /// `fmi2SetFMUstate`: restores model and state machine.
    pub fn set_fmu_state(&mut self, state: fmi2FMUstate) -> fmi2Status {
        let f = "fmi2SetFMUstate";
        if let Err(s) = self.check_state(f, masks::ANY_BUT_FATAL) {
            return s;
        }
        let snap = match self.borrow_state(f, state) {
            Ok(s) => s.clone(),
            Err(s) => return s,
        };
        self.restore(&snap);
        fmi2OK
    }

    /// `fmi2FreeFMUstate`: frees `*state` and sets it to NULL (NULL is ignored).
    pub fn free_fmu_state(&mut self, state: &mut fmi2FMUstate) -> fmi2Status {
        let f = "fmi2FreeFMUstate";
        if let Err(s) = self.check_state(f, masks::ANY_BUT_FATAL) {
            return s;
        }
        if state.is_null() {
            return fmi2OK;
        }
        if !self.owns(*state) {
            return self.fail(f, "FMUstate is not an FMU state of this instance (freed twice or foreign)");
        }
        self.snapshots.remove(&(*state as usize));
        // SAFETY: registered pointer, removed from the registry just now.
        drop(unsafe { Box::from_raw(*state as *mut Snapshot<M>) });
        *state = std::ptr::null_mut();
        fmi2OK
    }

    /// Number of FMU states allocated and not yet freed.
    pub fn live_fmu_states(&self) -> usize {
        self.snapshots.len()
    }

    /// `fmi2SerializedFMUstateSize`.
    pub fn serialized_fmu_state_size(&mut self, state: fmi2FMUstate, size: &mut usize) -> fmi2Status {
        let f = "fmi2SerializedFMUstateSize";
        if let Err(s) = self.check_state(f, masks::ANY_BUT_FATAL) {
            return s;
        }
        match self.borrow_state(f, state) {
            Ok(snap) => {
                *size = snapshot::encode(snap).len();
                fmi2OK
            }
            Err(s) => s,
        }
    }

    /// `fmi2SerializeFMUstate` into `out` (at least the size reported by
    /// `fmi2SerializedFMUstateSize`).
    pub fn serialize_fmu_state(&mut self, state: fmi2FMUstate, out: &mut [u8]) -> fmi2Status {
        let f = "fmi2SerializeFMUstate";
        if let Err(s) = self.check_state(f, masks::ANY_BUT_FATAL) {
            return s;
        }
        let bytes = match self.borrow_state(f, state) {
            Ok(snap) => snapshot::encode(snap),
            Err(s) => return s,
        };
        if out.len() < bytes.len() {
            return self.fail(
                f,
                &format!("buffer of {} bytes is too small for the {} bytes of the state", out.len(), bytes.len()),
            );
        }
        out[..bytes.len()].copy_from_slice(&bytes);
        fmi2OK
    }

    /// `fmi2DeSerializeFMUstate`: decodes `bytes` into a new FMU state (or
    /// over `*state`); the instance itself is not touched.
    pub fn deserialize_fmu_state(&mut self, bytes: &[u8], state: &mut fmi2FMUstate) -> fmi2Status {
        let f = "fmi2DeSerializeFMUstate";
        if let Err(s) = self.check_state(f, masks::ANY_BUT_FATAL) {
            return s;
        }
        match snapshot::decode::<M>(bytes) {
            Ok(snap) => self.store(f, snap, state),
            Err(m) => self.fail(f, &m),
        }
    }

    /// `fmi2GetDirectionalDerivative`: not provided (nothing to do when no
    /// derivative is asked for, `n_unknown == n_known == 0`).
    pub fn get_directional_derivative(&mut self, n_unknown: usize, n_known: usize) -> fmi2Status {
        let f = "fmi2GetDirectionalDerivative";
        if let Err(s) = self.check_state(f, masks::GET) {
            return s;
        }
        if n_unknown == 0 && n_known == 0 {
            return fmi2OK;
        }
        self.fail(f, "not supported (providesDirectionalDerivative=\"false\")")
    }

    /// `fmi2SetRealInputDerivatives`: not provided (nothing to do for `nvr == 0`).
    pub fn set_real_input_derivatives(&mut self, nvr: usize) -> fmi2Status {
        let f = "fmi2SetRealInputDerivatives";
        if let Err(s) = self.check_state(f, masks::SET) {
            return s;
        }
        if nvr == 0 {
            return fmi2OK;
        }
        self.fail(f, "not supported (canInterpolateInputs=\"false\")")
    }

    /// `fmi2GetRealOutputDerivatives`: not provided (nothing to do for `nvr == 0`).
    pub fn get_real_output_derivatives(&mut self, nvr: usize) -> fmi2Status {
        let f = "fmi2GetRealOutputDerivatives";
        if let Err(s) = self.check_state(f, masks::GET_OUTPUT_DERIVATIVES) {
            return s;
        }
        if nvr == 0 {
            return fmi2OK;
        }
        self.fail(f, "not supported (maxOutputDerivativeOrder=\"0\")")
    }
}

impl<M: CoSimModel> Drop for Instance<M> {
    fn drop(&mut self) {
        for p in self.snapshots.drain() {
            // SAFETY: registered pointers are live Box<Snapshot<M>> of this instance.
            drop(unsafe { Box::from_raw(p as *mut Snapshot<M>) });
        }
    }
}
