//! The trait a co-simulation model implements. It knows nothing of the C ABI:
//! the instance state machine (`instance/`) and the export macro
//! (`export.rs`) wrap it into the FMI 2.0 CS entry points.

use crate::serial::{Reader, SerialError, Writer};
use crate::vars::{ModelInfo, VariableTable};
use std::path::Path;

/// Severity of a model error, mapped onto fmi2Status.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    /// fmi2Warning: the call did its work, the message is worth reading.
    Warning,
    /// fmi2Discard: the request was refused, the instance is unchanged and usable.
    Discard,
    /// fmi2Error: the request was refused; the instance stays usable where
    /// the state machine allows (e.g. a rejected set leaves the old value).
    Error,
}

/// An error a model reports; the instance logs `message` and returns the status.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelError {
    /// How the instance reports it (fmi2Warning, fmi2Discard or fmi2Error).
    pub severity: Severity,
    /// Logged by the instance, prefixed with the FMI function's name.
    pub message: String,
}

impl ModelError {
    /// An fmi2Error.
    pub fn error(message: impl Into<String>) -> Self {
        ModelError { severity: Severity::Error, message: message.into() }
    }
    /// An fmi2Discard.
    pub fn discard(message: impl Into<String>) -> Self {
        ModelError { severity: Severity::Discard, message: message.into() }
    }
}

impl std::fmt::Display for ModelError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

/// Result of a model operation.
pub type ModelResult<T> = Result<T, ModelError>;

/// How a communication step ended.
#[derive(Debug, Clone, PartialEq)]
pub enum StepOutcome {
    /// Reached `t + h`.
    Completed,
    /// A terminal event (e.g. the robot fell) at `time` < `t + h`: the model
    /// stopped there; outputs describe the state at `time`. The instance
    /// returns fmi2Discard, answers `fmi2Terminated = true` and
    /// `fmi2LastSuccessfulTime = time`.
    Terminated {
        /// When the model stopped (within the step).
        time: f64,
        /// Why; logged with the fmi2Discard.
        reason: String,
    },
}

/// Messages a model wants logged, with their FMI logging category.
pub trait Log {
    /// `category` is one of the names the model declares in [`CoSimModel::LOG_CATEGORIES`]
    /// (or the layer's own `logStatusError`, `logEvents`, ...).
    fn log(&mut self, category: &str, message: &str);
}

/// A value on its way into a model, as [`CoSimModel::check_value`] sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value<'a> {
    /// Of `fmi2SetReal`.
    Real(f64),
    /// Of `fmi2SetInteger`.
    Integer(i32),
    /// Of `fmi2SetBoolean`.
    Boolean(bool),
    /// Of `fmi2SetString`.
    String(&'a str),
}

/// A model that co-simulates with a fixed variable table.
///
/// Value references passed to the getters/setters have already been checked
/// against the table by the instance (they exist and have the right type;
/// setters only see variables whose causality/variability permits the write
/// in the current state). Values passed to real setters are finite: the
/// instance refuses NaN and infinity.
///
/// A set call is all or nothing: the instance checks every value of it (the
/// table, finiteness, then [`CoSimModel::check_value`]) before it writes any,
/// so the setters themselves cannot refuse.
pub trait CoSimModel: Clone + Send + 'static {
    /// Static description (identifier, GUID, units, default experiment).
    fn info() -> ModelInfo;

    /// The variable table, the single source of truth of value references.
    fn variables() -> &'static VariableTable;

    /// Log categories of this model beyond the layer's standard ones, with descriptions.
    const LOG_CATEGORIES: &'static [(&'static str, &'static str)] = &[];

    /// A new instance with every variable at its start value. `resources` is
    /// the unpacked `resources/` folder, if the master gave one.
    fn instantiate(resources: Option<&Path>) -> ModelResult<Self>;

    /// Value of the Real variable `vr` (any causality; checked by the instance).
    fn get_real(&self, vr: u32) -> f64;
    /// Values of the Real variables `vrs` into `out` (same length): one `fmi2GetReal`. The
    /// default reads them one by one; a model with values derived from its inputs overrides it
    /// to bring them up to date once per call.
    fn get_reals(&self, vrs: &[u32], out: &mut [f64]) {
        fill(vrs, out, |vr| self.get_real(vr));
    }
    /// Whether `value` may be written to `vr` (already known to be settable now and, for a
    /// Real, finite): the model's own limits, e.g. a discrete input's range. Called for every
    /// value of a set call before any is written; an `Err` refuses the whole call (a
    /// [`Severity::Warning`] accepts the value with the message). Default: every value.
    fn check_value(&self, _vr: u32, _value: Value<'_>) -> ModelResult<()> {
        Ok(())
    }
    /// Writes the Real `vr` (an input or parameter the instance allows now; a value
    /// [`CoSimModel::check_value`] accepted).
    fn set_real(&mut self, vr: u32, value: f64);
    /// Writes the Reals `vrs` (one `fmi2SetReal`, every value checked). The default writes them
    /// one by one; a model with caches of derived values overrides it to clear them once.
    fn set_reals(&mut self, vrs: &[u32], values: &[f64]) {
        for (&vr, &x) in vrs.iter().zip(values) {
            self.set_real(vr, x);
        }
    }
    /// Value of the Integer variable `vr`.
    fn get_integer(&self, _vr: u32) -> i32 {
        0
    }
    /// Writes the Integer `vr` (see [`CoSimModel::set_real`]).
    fn set_integer(&mut self, _vr: u32, _value: i32) {}
    /// Value of the Boolean variable `vr`.
    fn get_boolean(&self, _vr: u32) -> bool {
        false
    }
    /// Writes the Boolean `vr` (see [`CoSimModel::set_real`]).
    fn set_boolean(&mut self, _vr: u32, _value: bool) {}
    /// Value of the String variable `vr`.
    fn get_string(&self, _vr: u32) -> &str {
        ""
    }
    /// Writes the String `vr` (see [`CoSimModel::set_real`]).
    fn set_string(&mut self, _vr: u32, _value: &str) {}

    /// `fmi2SetupExperiment`.
    fn setup_experiment(
        &mut self,
        _tolerance: Option<f64>,
        _start_time: f64,
        _stop_time: Option<f64>,
    ) -> ModelResult<()> {
        Ok(())
    }

    /// `fmi2ExitInitializationMode`: validate parameters (naming the offending
    /// variable in the message), compute the initial state and outputs.
    fn exit_initialization(&mut self, log: &mut dyn Log) -> ModelResult<()>;

    /// Advance from `t` to `t + h` (`h > 0`, `t` the current communication point).
    fn do_step(&mut self, t: f64, h: f64, log: &mut dyn Log) -> ModelResult<StepOutcome>;

    /// `fmi2Reset`: back to the freshly instantiated state (start values).
    fn reset(&mut self) -> ModelResult<()>;

    /// Format version of [`CoSimModel::serialize`]; bump it whenever the layout changes.
    const STATE_VERSION: u32 = 1;

    /// Write the complete state (parameters, inputs, continuous and discrete state).
    fn serialize(&self, w: &mut Writer);

    /// Read what `serialize` wrote (same `STATE_VERSION`); reject anything else.
    fn deserialize(r: &mut Reader<'_>) -> Result<Self, SerialError>;

    /// Model Exchange: `Some` for a model that also implements [`ModelExchange`] and is exported
    /// with `export_fmu!(Type, model_exchange)` (modelDescription.xml then has a `<ModelExchange>`
    /// element and `fmi2Instantiate` accepts `fmi2ModelExchange`). Default: co-simulation only.
    fn model_exchange() -> Option<ModelExchangeInfo> {
        None
    }
}

/// What a Model Exchange model declares beyond its variable table (whose `derivative` attributes
/// give the continuous states).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelExchangeInfo {
    /// The event indicators, in order: `(name, what it is)` for the documentation; their number
    /// is `numberOfEventIndicators`.
    pub event_indicators: Vec<(String, String)>,
}

/// What `fmi2NewDiscreteStates` reports (the fields of `fmi2EventInfo`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EventInfo {
    /// Another `fmi2NewDiscreteStates` is needed (the event iteration did not converge yet).
    pub new_discrete_states_needed: bool,
    /// The model asks to end the simulation, for this reason (logged by the instance, always).
    pub terminate: Option<String>,
    /// The nominal values of the continuous states changed.
    pub nominals_changed: bool,
    /// The continuous states jumped: the integrator must restart from the new values.
    pub values_changed: bool,
    /// The time of the next time event, if there is one.
    pub next_event_time: Option<f64>,
}

/// A model that also runs under a Model Exchange master (FMI 2.0, chapter 3): the master
/// integrates the continuous states (the variables named by the `derivative` attributes of the
/// table, in table order of the derivatives) and locates the zeros of the event indicators; the
/// model computes derivatives and indicators and handles the events.
///
/// The instance enforces the call sequence (section 3.2.3) and checks the arrays' lengths and
/// that states and time are finite before the model sees them. Initialisation is the
/// co-simulation one ([`CoSimModel::exit_initialization`]); `fmi2DoStep` is never called.
pub trait ModelExchange: CoSimModel {
    /// `fmi2SetTime` (finite).
    fn set_time(&mut self, t: f64);
    /// `fmi2SetContinuousStates` (as many finite values as there are states).
    fn set_continuous_states(&mut self, x: &[f64]);
    /// `fmi2GetContinuousStates`. The default reads the state variables.
    fn get_continuous_states(&self, x: &mut [f64]) {
        let vrs: Vec<u32> = Self::variables().derivatives().iter().map(|&(_, s)| s).collect();
        self.get_reals(&vrs, x);
    }
    /// `fmi2GetDerivatives`. The default reads the derivative variables. A non-finite value is
    /// refused by the instance (fmi2Error, with the index).
    fn get_derivatives(&self, dx: &mut [f64]) {
        let vrs: Vec<u32> = Self::variables().derivatives().iter().map(|&(d, _)| d).collect();
        self.get_reals(&vrs, dx);
    }
    /// `fmi2GetEventIndicators` (as many as [`ModelExchangeInfo::event_indicators`]).
    fn get_event_indicators(&self, z: &mut [f64]);
    /// `fmi2GetNominalsOfContinuousStates`. Default: 1 for every state.
    fn get_nominals(&self, x_nominal: &mut [f64]) {
        x_nominal.fill(1.0);
    }
    /// `fmi2EnterEventMode`.
    fn enter_event_mode(&mut self) {}
    /// `fmi2NewDiscreteStates`: the event iteration at the current time and state.
    fn new_discrete_states(&mut self, log: &mut dyn Log) -> ModelResult<EventInfo>;
    /// `fmi2EnterContinuousTimeMode`.
    fn enter_continuous_time_mode(&mut self) {}
    /// `fmi2CompletedIntegratorStep`: the master accepted a step; `Ok(true)` asks for an event
    /// (`enterEventMode`). Default: nothing to do.
    fn completed_integrator_step(&mut self, _log: &mut dyn Log) -> ModelResult<bool> {
        Ok(false)
    }
}

/// `out[i] = get(vrs[i])`: a get call read value by value (the getters' default, and the loop of
/// a model's own `get_reals`).
#[inline]
pub fn fill<T>(vrs: &[u32], out: &mut [T], get: impl Fn(u32) -> T) {
    for (o, &vr) in out.iter_mut().zip(vrs) {
        *o = get(vr);
    }
}

/// Empties a cache of values derived from a model's state (after a write or a step), without
/// moving the cached value out as `OnceCell::take` does.
#[inline]
pub fn clear_cache<T>(cell: &mut std::cell::OnceCell<T>) {
    if cell.get().is_some() {
        *cell = std::cell::OnceCell::new();
    }
}
