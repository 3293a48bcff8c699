//! The C side of the Model Exchange entry points (FMI 2.0, chapter 3): one generic function per
//! `fmi2*` ME function, which the `#[no_mangle]` functions of `export_fmu!(Type,
//! model_exchange)` forward to. As for co-simulation ([`crate::export`]) each checks the component
//! pointer against the live instances, turns the C arrays into slices (NULL with a non-zero
//! length is `fmi2Error`) and runs inside `catch_unwind` (a panic is `fmi2Fatal`, never an
//! unwind across the ABI).

#![warn(missing_docs)]

use crate::abi::*;
use crate::export::{in_slice, out_slice, with_instance};
use crate::instance::Instance;
use crate::model::ModelExchange;

#[cold]
fn null_array(inst: &mut Instance<impl ModelExchange>, function: &str, what: &str) -> fmi2Status {
    inst.fail(function, &format!("{what} is NULL (or misaligned) although its length is not 0"))
}

/// `fmi2SetTime`.
///
/// # Safety
/// `c` is any pointer.
pub unsafe fn set_time<M: ModelExchange>(c: fmi2Component, time: fmi2Real) -> fmi2Status {
    unsafe { with_instance::<M>(c, "fmi2SetTime", |inst| inst.set_time(time)) }
}

/// `fmi2SetContinuousStates`.
///
/// # Safety
/// `x` NULL or `nx` readable values.
pub unsafe fn set_continuous_states<M: ModelExchange>(c: fmi2Component, x: *const fmi2Real, nx: usize) -> fmi2Status {
    let f = "fmi2SetContinuousStates";
    unsafe {
        with_instance::<M>(c, f, |inst| match in_slice(x, nx) {
            Some(x) => inst.set_continuous_states(x),
            None => null_array(inst, f, "x"),
        })
    }
}

macro_rules! me_getter {
    ($(#[$doc:meta])* $name:ident, $fname:literal, $arg:literal, |$inst:ident, $out:ident| $body:expr) => {
        $(#[$doc])*
        ///
        /// # Safety
        /// The array NULL or pointing to `n` writable values.
        pub unsafe fn $name<M: ModelExchange>(c: fmi2Component, p: *mut fmi2Real, n: usize) -> fmi2Status {
            unsafe {
                with_instance::<M>(c, $fname, |$inst| match out_slice(p, n) {
                    Some($out) => $body,
                    None => null_array($inst, $fname, $arg),
                })
            }
        }
    };
}

me_getter!(
    /// `fmi2GetContinuousStates`.
    get_continuous_states, "fmi2GetContinuousStates", "x", |inst, x| inst.get_continuous_states(x)
);
me_getter!(
    /// `fmi2GetDerivatives`.
    get_derivatives, "fmi2GetDerivatives", "derivatives", |inst, dx| inst.get_derivatives(dx)
);
me_getter!(
    /// `fmi2GetEventIndicators`.
    get_event_indicators, "fmi2GetEventIndicators", "eventIndicators", |inst, z| inst.get_event_indicators(z)
);
me_getter!(
    /// `fmi2GetNominalsOfContinuousStates`.
    get_nominals_of_continuous_states, "fmi2GetNominalsOfContinuousStates", "x_nominal",
    |inst, x| inst.get_nominals_of_continuous_states(x)
);

/// `fmi2EnterEventMode`.
///
/// # Safety
/// `c` is any pointer.
pub unsafe fn enter_event_mode<M: ModelExchange>(c: fmi2Component) -> fmi2Status {
    unsafe { with_instance::<M>(c, "fmi2EnterEventMode", |inst| inst.enter_event_mode()) }
}

/// `fmi2NewDiscreteStates`.
///
/// # Safety
/// `info` NULL or pointing to a writable `fmi2EventInfo`.
pub unsafe fn new_discrete_states<M: ModelExchange>(c: fmi2Component, info: *mut fmi2EventInfo) -> fmi2Status {
    let f = "fmi2NewDiscreteStates";
    unsafe {
        with_instance::<M>(c, f, |inst| match out_slice(info, 1) {
            Some(out) => inst.new_discrete_states(&mut out[0]),
            None => inst.fail(f, "fmi2eventInfo is NULL (or misaligned)"),
        })
    }
}

/// `fmi2EnterContinuousTimeMode`.
///
/// # Safety
/// `c` is any pointer.
pub unsafe fn enter_continuous_time_mode<M: ModelExchange>(c: fmi2Component) -> fmi2Status {
    unsafe { with_instance::<M>(c, "fmi2EnterContinuousTimeMode", |inst| inst.enter_continuous_time_mode()) }
}

/// `fmi2CompletedIntegratorStep`.
///
/// # Safety
/// `enter_event_mode` and `terminate` NULL or writable.
pub unsafe fn completed_integrator_step<M: ModelExchange>(
    c: fmi2Component,
    _no_set_fmu_state_prior: fmi2Boolean,
    enter_event_mode: *mut fmi2Boolean,
    terminate: *mut fmi2Boolean,
) -> fmi2Status {
    let f = "fmi2CompletedIntegratorStep";
    unsafe {
        with_instance::<M>(c, f, |inst| {
            let (Some(e), Some(t)) = (out_slice(enter_event_mode, 1), out_slice(terminate, 1)) else {
                return inst.fail(f, "enterEventMode or terminateSimulation is NULL (or misaligned)");
            };
            let (mut ee, mut tt) = (false, false);
            let s = inst.completed_integrator_step(&mut ee, &mut tt);
            if s <= fmi2Warning {
                e[0] = if ee { fmi2True } else { fmi2False };
                t[0] = if tt { fmi2True } else { fmi2False };
            }
            s
        })
    }
}
