//! The call-sequence states, the allowed-states table and the saved part of the state machine.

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
    /// Model Exchange: after `fmi2ExitInitializationMode` and `fmi2EnterEventMode`.
    EventMode,
    /// Model Exchange: after `fmi2EnterContinuousTimeMode`.
    ContinuousTimeMode,
}

impl State {
    const fn bit(self) -> u16 {
        1 << (self as u16)
    }

    /// A state of Model Exchange only.
    pub fn is_model_exchange(self) -> bool {
        matches!(self, State::EventMode | State::ContinuousTimeMode)
    }

    /// Code used in serialised states.
    pub fn code(self) -> u8 {
        self as u8
    }

    /// Inverse of [`State::code`].
    pub fn from_code(c: u8) -> Option<State> {
        use State::*;
        [
            Instantiated,
            InitializationMode,
            StepComplete,
            StepFailed,
            Terminated,
            Error,
            Fatal,
            EventMode,
            ContinuousTimeMode,
        ]
        .into_iter()
        .find(|s| s.code() == c)
    }
}

/// Set of states in which a function may be called.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Mask(u16);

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

/// The allowed-states tables of the standard (sections 3.2.3 and 4.2.4), restricted to
/// the states this layer has. A co-simulation instance never reaches `EventMode` or
/// `ContinuousTimeMode`, a Model Exchange one never `StepComplete` or `StepFailed`.
pub mod masks {
    use super::Mask;
    use super::State::*;
    /// `fmi2SetDebugLogging`.
    pub const SET_DEBUG_LOGGING: Mask = Mask::of(&[
        Instantiated,
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
        EventMode,
        ContinuousTimeMode,
    ]);
    /// `fmi2FreeInstance`, `fmi2Reset`, `fmi2Get/Set/FreeFMUstate`, (de)serialisation.
    pub const ANY_BUT_FATAL: Mask = SET_DEBUG_LOGGING;
    /// `fmi2SetupExperiment`, `fmi2EnterInitializationMode`.
    pub const INSTANTIATED: Mask = Mask::of(&[Instantiated]);
    /// `fmi2ExitInitializationMode`.
    pub const INITIALIZATION_MODE: Mask = Mask::of(&[InitializationMode]);
    /// `fmi2Terminate`.
    pub const TERMINATE: Mask = Mask::of(&[StepComplete, StepFailed, EventMode, ContinuousTimeMode]);
    /// `fmi2Get{Real,Integer,Boolean,String}`, `fmi2GetDirectionalDerivative`.
    pub const GET: Mask =
        Mask::of(&[InitializationMode, StepComplete, StepFailed, Terminated, Error, EventMode, ContinuousTimeMode]);
    /// `fmi2Set{Real,Integer,Boolean,String}` (in `ContinuousTimeMode` only continuous inputs).
    pub const SET: Mask = Mask::of(&[Instantiated, InitializationMode, StepComplete, EventMode, ContinuousTimeMode]);
    /// `fmi2SetRealInputDerivatives` (co-simulation only).
    pub const SET_INPUT_DERIVATIVES: Mask = Mask::of(&[Instantiated, InitializationMode, StepComplete]);
    /// `fmi2SetTime`, `fmi2EnterEventMode`.
    pub const EVENT_OR_CONTINUOUS_TIME_MODE: Mask = Mask::of(&[EventMode, ContinuousTimeMode]);
    /// `fmi2SetContinuousStates`, `fmi2CompletedIntegratorStep`.
    pub const CONTINUOUS_TIME_MODE: Mask = Mask::of(&[ContinuousTimeMode]);
    /// `fmi2NewDiscreteStates`, `fmi2EnterContinuousTimeMode`.
    pub const EVENT_MODE: Mask = Mask::of(&[EventMode]);
    /// `fmi2GetEventIndicators`, `fmi2GetContinuousStates`.
    pub const ME_GET: Mask = Mask::of(&[InitializationMode, EventMode, ContinuousTimeMode, Terminated, Error]);
    /// `fmi2GetDerivatives`.
    pub const GET_DERIVATIVES: Mask = Mask::of(&[EventMode, ContinuousTimeMode, Terminated, Error]);
    /// `fmi2GetNominalsOfContinuousStates`.
    pub const GET_NOMINALS: Mask = Mask::of(&[Instantiated, EventMode, ContinuousTimeMode, Terminated, Error]);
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
