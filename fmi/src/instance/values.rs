//! The typed getters and setters: each call is checked as a whole before the model is touched.

use super::{masks, worse, Instance, State};
use crate::abi::*;
use crate::model::{fill, CoSimModel, ModelError, Severity, Value};
use crate::vars::{Access, VarType};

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

/// A continuous input (settable in Continuous-Time Mode).
fn continuous_input(v: &crate::vars::Variable) -> bool {
    v.causality == crate::vars::Causality::Input && v.variability == crate::vars::Variability::Continuous
}

impl<M: CoSimModel> Instance<M> {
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
        let (table, need) = (M::variables(), Access::write(T::TY, self.step_mode()));
        let continuous_time = self.core.state == State::ContinuousTimeMode;
        let mut status = fmi2OK;
        for (&vr, &x) in vrs.iter().zip(values) {
            let value = x.value();
            let finite = !matches!(value, Value::Real(r) if !r.is_finite());
            if !(finite && table.access(vr).allows(need)) {
                return self.refuse_value(function, T::TY, vr, value);
            }
            if continuous_time && !table.by_vr(vr).is_some_and(continuous_input) {
                return self.refuse_in_continuous_time(function, vr);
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

    /// Between the steps of co-simulation, or in Model Exchange's Event or Continuous-Time Mode
    /// (after the initialisation): only inputs and tunable parameters may be set.
    fn step_mode(&self) -> bool {
        matches!(self.core.state, State::StepComplete | State::EventMode | State::ContinuousTimeMode)
    }

    /// In Continuous-Time Mode only continuous inputs may be set (FMI 2.0, section 3.2.3).
    #[cold]
    fn refuse_in_continuous_time(&mut self, function: &str, vr: fmi2ValueReference) -> fmi2Status {
        let name = M::variables().by_vr(vr).map_or("?", |v| v.name.as_str());
        self.fail(
            function,
            &format!("value reference {vr} ({name}) is not a continuous input: set it in Event Mode, not in Continuous-Time Mode"),
        )
    }

    /// Why [`Self::set_values`] refuses to write `v` to `vr`, reported; the status.
    #[cold]
    fn refuse_value(&mut self, function: &str, ty: VarType, vr: fmi2ValueReference, v: Value<'_>) -> fmi2Status {
        let var = match M::variables().by_vr(vr) {
            Some(var) if var.ty == ty => var,
            _ => return self.bad_variable(function, vr, ty),
        };
        let step_mode = self.step_mode();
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
}
