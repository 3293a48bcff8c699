//! The calls that move an instance through its states (set-up to reset, steps), and the status queries.

use super::{masks, same_time, Core, Instance, State};
use crate::abi::*;
use crate::logging::ModelLog;
use crate::model::{CoSimModel, Severity, StepOutcome};

impl<M: CoSimModel> Instance<M> {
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
        // Model Exchange continues in Event Mode (the initial event iteration), co-simulation at
        // the first communication point
        let next = if self.model_exchange { State::EventMode } else { State::StepComplete };
        match r {
            Ok(()) => {
                self.core.state = next;
                fmi2OK
            }
            Err(e) if e.severity == Severity::Warning => {
                self.core.state = next;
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

    /// `fmi2DoStep` from `t` to `t + h`.
    pub fn do_step(&mut self, t: f64, h: f64, _no_set_fmu_state_prior: bool) -> fmi2Status {
        let f = "fmi2DoStep";
        if let Err(s) = self.check_co_simulation(f) {
            return s;
        }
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
                // a model whose own clock is the communication point to rounding may report a
                // termination there a rounding before or after the step's ends
                let time = if same_time(time, t) {
                    t
                } else if same_time(time, t + h) {
                    t + h
                } else {
                    time
                };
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
        self.check_co_simulation(function)?;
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
        if let Err(s) = self.check_state(f, masks::SET_INPUT_DERIVATIVES) {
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
