// The FMI 2.0 Model Exchange entry points, one line each, forwarding to the
// generic functions of `fmi::export_me` for the type alias `Model` (a
// `fmi::model::ModelExchange`).
//
// Like `entry_points.rs`, the single copy of the exported signatures: the
// build script wraps it into `__fmi2_me_entry_point_definitions!`, which
// `fmi::export_fmu!(Type, model_exchange)` expands beside the co-simulation
// ones, and cbindgen reads it for `include/fmi2_biped.h`. Not a module of the
// `fmi` crate; plain `//` comments only.

use ::fmi::abi::*;
use ::fmi::export_me as me;

/// Sets the independent variable time (Event and Continuous-Time Mode).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetTime(c: fmi2Component, time: fmi2Real) -> fmi2Status {
    me::set_time::<Model>(c, time)
}

/// Sets the continuous states (Continuous-Time Mode; nx values, finite).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetContinuousStates(c: fmi2Component, x: *const fmi2Real, nx: usize) -> fmi2Status {
    me::set_continuous_states::<Model>(c, x, nx)
}

/// Reads the continuous states (nx values).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetContinuousStates(c: fmi2Component, x: *mut fmi2Real, nx: usize) -> fmi2Status {
    me::get_continuous_states::<Model>(c, x, nx)
}

/// Reads the state derivatives (nx values); fmi2Discard if the dynamics are undefined there.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDerivatives(c: fmi2Component, derivatives: *mut fmi2Real, nx: usize) -> fmi2Status {
    me::get_derivatives::<Model>(c, derivatives, nx)
}

/// Reads the event indicators (ni values, one per guard of the hybrid model).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetEventIndicators(c: fmi2Component, eventIndicators: *mut fmi2Real, ni: usize) -> fmi2Status {
    me::get_event_indicators::<Model>(c, eventIndicators, ni)
}

/// Reads the nominal values of the continuous states (nx values).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(c: fmi2Component, x_nominal: *mut fmi2Real, nx: usize) -> fmi2Status {
    me::get_nominals_of_continuous_states::<Model>(c, x_nominal, nx)
}

/// Enters Event Mode.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterEventMode(c: fmi2Component) -> fmi2Status {
    me::enter_event_mode::<Model>(c)
}

/// The event iteration: impacts, contact changes, relabelling; reports state jumps and termination.
#[no_mangle]
pub unsafe extern "C" fn fmi2NewDiscreteStates(c: fmi2Component, fmi2eventInfo: *mut fmi2EventInfo) -> fmi2Status {
    me::new_discrete_states::<Model>(c, fmi2eventInfo)
}

/// Enters Continuous-Time Mode.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: fmi2Component) -> fmi2Status {
    me::enter_continuous_time_mode::<Model>(c)
}

/// The integrator accepted a step; says whether an event is due and whether to terminate.
#[no_mangle]
pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
    c: fmi2Component,
    noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
    enterEventMode: *mut fmi2Boolean,
    terminateSimulation: *mut fmi2Boolean,
) -> fmi2Status {
    me::completed_integrator_step::<Model>(c, noSetFMUStatePriorToCurrentPoint, enterEventMode, terminateSimulation)
}
