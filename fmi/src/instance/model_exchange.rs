//! The Model Exchange calls (FMI 2.0, chapter 3) of an instance created as `fmi2ModelExchange`:
//! time, continuous states, derivatives, event indicators and the event iteration, in the
//! states of the standard's Model Exchange state machine (section 3.2.3).
//!
//! After `fmi2ExitInitializationMode` the instance is in `EventMode` (the initial event
//! iteration); `fmi2EnterContinuousTimeMode` and `fmi2EnterEventMode` switch between the two
//! modes, `fmi2Terminate` ends both. A call in another state, or with an array of the wrong
//! length or non-finite values, returns `fmi2Error` with a message and changes nothing; a
//! non-finite derivative or event indicator of the model is `fmi2Discard` (the standard's hint to
//! retry with a smaller step) with the index; a failing event iteration moves the instance to
//! `Error`.

use super::{masks, Instance, Mask, State};
use crate::abi::*;
use crate::logging::ModelLog;
use crate::model::{EventInfo, ModelExchange, Severity};

impl<M: ModelExchange> Instance<M> {
    /// The number of continuous states (the derivatives of the table).
    pub fn state_count() -> usize {
        M::variables().derivatives().len()
    }

    /// The number of event indicators.
    pub fn event_indicator_count() -> usize {
        M::model_exchange().map_or(0, |i| i.event_indicators.len())
    }

    /// An ME call's common checks: the instance type, the state, an array's length.
    fn check_me(&mut self, function: &str, mask: Mask, len: Option<(usize, usize, &str)>) -> Result<(), fmi2Status> {
        self.check_model_exchange(function)?;
        self.check_state(function, mask)?;
        if let Some((got, want, what)) = len {
            if got != want {
                return Err(self.fail(function, &format!("{what} = {got}, but the FMU has {want}")));
            }
        }
        Ok(())
    }

    /// `fmi2SetTime`.
    pub fn set_time(&mut self, t: f64) -> fmi2Status {
        let f = "fmi2SetTime";
        if let Err(s) = self.check_me(f, masks::EVENT_OR_CONTINUOUS_TIME_MODE, None) {
            return s;
        }
        if !t.is_finite() {
            return self.fail(f, &format!("time = {t} is not finite"));
        }
        self.core.time = t;
        self.core.last_successful_time = t;
        self.model.set_time(t);
        fmi2OK
    }

    /// `fmi2SetContinuousStates`.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> fmi2Status {
        let f = "fmi2SetContinuousStates";
        if let Err(s) = self.check_me(f, masks::CONTINUOUS_TIME_MODE, Some((x.len(), Self::state_count(), "nx"))) {
            return s;
        }
        if let Some(i) = x.iter().position(|v| !v.is_finite()) {
            return self.fail(f, &format!("x[{i}] = {} is not finite", x[i]));
        }
        self.model.set_continuous_states(x);
        fmi2OK
    }

    /// `fmi2GetContinuousStates`.
    pub fn get_continuous_states(&mut self, x: &mut [f64]) -> fmi2Status {
        let f = "fmi2GetContinuousStates";
        if let Err(s) = self.check_me(f, masks::ME_GET, Some((x.len(), Self::state_count(), "nx"))) {
            return s;
        }
        self.model.get_continuous_states(x);
        fmi2OK
    }

    /// `fmi2GetNominalsOfContinuousStates`.
    pub fn get_nominals_of_continuous_states(&mut self, x: &mut [f64]) -> fmi2Status {
        let f = "fmi2GetNominalsOfContinuousStates";
        if let Err(s) = self.check_me(f, masks::GET_NOMINALS, Some((x.len(), Self::state_count(), "nx"))) {
            return s;
        }
        self.model.get_nominals(x);
        fmi2OK
    }

    /// `fmi2GetDerivatives`: `fmi2Discard` (naming the first) if one is not finite.
    pub fn get_derivatives(&mut self, dx: &mut [f64]) -> fmi2Status {
        let f = "fmi2GetDerivatives";
        if let Err(s) = self.check_me(f, masks::GET_DERIVATIVES, Some((dx.len(), Self::state_count(), "nx"))) {
            return s;
        }
        self.model.get_derivatives(dx);
        self.discard_non_finite(f, "derivative", dx)
    }

    /// `fmi2GetEventIndicators`: `fmi2Discard` (naming the first) if one is not finite.
    pub fn get_event_indicators(&mut self, z: &mut [f64]) -> fmi2Status {
        let f = "fmi2GetEventIndicators";
        if let Err(s) = self.check_me(f, masks::ME_GET, Some((z.len(), Self::event_indicator_count(), "ni"))) {
            return s;
        }
        self.model.get_event_indicators(z);
        self.discard_non_finite(f, "event indicator", z)
    }

    fn discard_non_finite(&mut self, f: &str, what: &str, v: &[f64]) -> fmi2Status {
        match v.iter().position(|x| !x.is_finite()) {
            None => fmi2OK,
            Some(i) => {
                let m = format!(
                    "{what} {i} is {} at t = {:?} (undefined dynamics there): try a smaller step",
                    v[i], self.core.time
                );
                self.logger.status(fmi2Discard, &format!("{f}: {m}"));
                fmi2Discard
            }
        }
    }

    /// `fmi2EnterEventMode`.
    pub fn enter_event_mode(&mut self) -> fmi2Status {
        if let Err(s) = self.check_me("fmi2EnterEventMode", masks::EVENT_OR_CONTINUOUS_TIME_MODE, None) {
            return s;
        }
        self.model.enter_event_mode();
        self.core.state = State::EventMode;
        fmi2OK
    }

    /// `fmi2NewDiscreteStates`: the model's event iteration; a termination request is logged
    /// (always, category `logEvents`) and kept as the `fmi2Terminated` flag.
    pub fn new_discrete_states(&mut self, out: &mut fmi2EventInfo) -> fmi2Status {
        let f = "fmi2NewDiscreteStates";
        if let Err(s) = self.check_me(f, masks::EVENT_MODE, None) {
            return s;
        }
        let r = self.model.new_discrete_states(&mut ModelLog { logger: &mut self.logger });
        let (info, status) = match r {
            Ok(info) => (info, fmi2OK),
            Err(e) if e.severity == Severity::Warning => (EventInfo::default(), self.report(f, &e)),
            Err(e) => {
                if e.severity == Severity::Error {
                    self.core.state = State::Error;
                }
                return self.report(f, &e);
            }
        };
        if let Some(reason) = &info.terminate {
            self.core.terminated = true;
            let t = self.core.time;
            self.logger.emit(fmi2OK, "logEvents", &format!("{f}: the simulation terminates at t = {t:?}: {reason}"));
        }
        let b = |x: bool| if x { fmi2True } else { fmi2False };
        *out = fmi2EventInfo {
            newDiscreteStatesNeeded: b(info.new_discrete_states_needed),
            terminateSimulation: b(info.terminate.is_some()),
            nominalsOfContinuousStatesChanged: b(info.nominals_changed),
            valuesOfContinuousStatesChanged: b(info.values_changed),
            nextEventTimeDefined: b(info.next_event_time.is_some()),
            nextEventTime: info.next_event_time.unwrap_or(0.0),
        };
        status
    }

    /// `fmi2EnterContinuousTimeMode`.
    pub fn enter_continuous_time_mode(&mut self) -> fmi2Status {
        if let Err(s) = self.check_me("fmi2EnterContinuousTimeMode", masks::EVENT_MODE, None) {
            return s;
        }
        self.model.enter_continuous_time_mode();
        self.core.state = State::ContinuousTimeMode;
        fmi2OK
    }

    /// `fmi2CompletedIntegratorStep`: `(enterEventMode, terminateSimulation)`.
    pub fn completed_integrator_step(&mut self, enter_event_mode: &mut bool, terminate: &mut bool) -> fmi2Status {
        let f = "fmi2CompletedIntegratorStep";
        if let Err(s) = self.check_me(f, masks::CONTINUOUS_TIME_MODE, None) {
            return s;
        }
        match self.model.completed_integrator_step(&mut ModelLog { logger: &mut self.logger }) {
            Ok(e) => {
                *enter_event_mode = e;
                *terminate = self.core.terminated;
                fmi2OK
            }
            Err(e) => {
                if e.severity == Severity::Error {
                    self.core.state = State::Error;
                }
                self.report(f, &e)
            }
        }
    }
}
