// The FMI 2.0 Co-Simulation entry points, one line each, forwarding to the
// generic functions of `fmi::export` for the type alias `Model`.
//
// This file is the single copy of the exported signatures:
// * the build script wraps it into `__fmi2_entry_point_definitions!`,
//   which `fmi::export_fmu!(Type)` expands inside the cdylib crate, and
// * cbindgen reads it (with `abi.rs`) to generate `include/fmi2_biped.h`.
// It is not a module of the `fmi` crate. Keep it to plain `//` comments:
// it is pasted into a macro body.

use ::fmi::abi::*;
use ::fmi::export as x;

/// Returns "default".
#[no_mangle]
pub unsafe extern "C" fn fmi2GetTypesPlatform() -> fmi2String {
    x::get_types_platform()
}

/// Returns "2.0".
#[no_mangle]
pub unsafe extern "C" fn fmi2GetVersion() -> fmi2String {
    x::get_version()
}

/// Switches debug logging of all (nCategories == 0) or of the named categories.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(c: fmi2Component, loggingOn: fmi2Boolean, nCategories: usize, categories: *const fmi2String) -> fmi2Status {
    x::set_debug_logging::<Model>(c, loggingOn, nCategories, categories)
}

/// Creates an instance; NULL (with a logged reason) on a wrong GUID, a wrong fmuType or NULL arguments.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    x::instantiate::<Model>(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions, visible, loggingOn)
}

/// Frees an instance and the FMU states it still owns.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    x::free_instance::<Model>(c)
}

/// Sets tolerance, start and stop time (state Instantiated only).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    x::setup_experiment::<Model>(c, toleranceDefined, tolerance, startTime, stopTimeDefined, stopTime)
}

/// Enters initialisation mode.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    x::enter_initialization_mode::<Model>(c)
}

/// Leaves initialisation mode: the model validates its parameters and computes its initial state.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    x::exit_initialization_mode::<Model>(c)
}

/// Ends the simulation run.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    x::terminate::<Model>(c)
}

/// Back to the freshly instantiated state.
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    x::reset::<Model>(c)
}

/// Reads Real variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut fmi2Real) -> fmi2Status {
    x::get_real::<Model>(c, vr, nvr, value)
}

/// Reads Integer variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut fmi2Integer) -> fmi2Status {
    x::get_integer::<Model>(c, vr, nvr, value)
}

/// Reads Boolean variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut fmi2Boolean) -> fmi2Status {
    x::get_boolean::<Model>(c, vr, nvr, value)
}

/// Reads String variables; the strings stay valid until the next call.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut fmi2String) -> fmi2Status {
    x::get_string::<Model>(c, vr, nvr, value)
}

/// Writes Real variables (NaN and infinities are refused).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *const fmi2Real) -> fmi2Status {
    x::set_real::<Model>(c, vr, nvr, value)
}

/// Writes Integer variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *const fmi2Integer) -> fmi2Status {
    x::set_integer::<Model>(c, vr, nvr, value)
}

/// Writes Boolean variables (any non-zero value is true).
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *const fmi2Boolean) -> fmi2Status {
    x::set_boolean::<Model>(c, vr, nvr, value)
}

/// Writes String variables.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *const fmi2String) -> fmi2Status {
    x::set_string::<Model>(c, vr, nvr, value)
}

/// Saves the FMU state (new if *FMUstate is NULL, else overwritten in place).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    x::get_fmu_state::<Model>(c, FMUstate)
}

/// Restores a saved FMU state.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    x::set_fmu_state::<Model>(c, FMUstate)
}

/// Frees a saved FMU state and sets *FMUstate to NULL.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    x::free_fmu_state::<Model>(c, FMUstate)
}

/// Size in bytes of a serialised FMU state.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: fmi2Component, FMUstate: fmi2FMUstate, size: *mut usize) -> fmi2Status {
    x::serialized_fmu_state_size::<Model>(c, FMUstate, size)
}

/// Serialises an FMU state into the master's buffer.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate, serializedState: *mut fmi2Byte, size: usize) -> fmi2Status {
    x::serialize_fmu_state::<Model>(c, FMUstate, serializedState, size)
}

/// Decodes serialised bytes into an FMU state (truncated, corrupted or foreign bytes are refused).
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(c: fmi2Component, serializedState: *const fmi2Byte, size: usize, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    x::deserialize_fmu_state::<Model>(c, serializedState, size, FMUstate)
}

/// Not supported (providesDirectionalDerivative="false"): fmi2Error unless nUnknown == 0 and nKnown == 0.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    vUnknown_ref: *const fmi2ValueReference,
    nUnknown: usize,
    vKnown_ref: *const fmi2ValueReference,
    nKnown: usize,
    dvKnown: *const fmi2Real,
    dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    let _ = (vUnknown_ref, vKnown_ref, dvKnown, dvUnknown);
    x::get_directional_derivative::<Model>(c, nUnknown, nKnown)
}

/// Not supported (canInterpolateInputs="false"): fmi2Error unless nvr == 0.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *const fmi2Real,
) -> fmi2Status {
    let _ = (vr, order, value);
    x::set_real_input_derivatives::<Model>(c, nvr)
}

/// Not supported (maxOutputDerivativeOrder="0"): fmi2Error unless nvr == 0.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *mut fmi2Real,
) -> fmi2Status {
    let _ = (vr, order, value);
    x::get_real_output_derivatives::<Model>(c, nvr)
}

/// Advances from currentCommunicationPoint by communicationStepSize.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    x::do_step::<Model>(c, currentCommunicationPoint, communicationStepSize, noSetFMUStatePriorToCurrentPoint)
}

/// No step is ever in progress: fmi2Error.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    x::cancel_step::<Model>(c)
}

/// fmi2DoStepStatus: fmi2Discard (steps are synchronous).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Status) -> fmi2Status {
    x::get_status::<Model>(c, s, value)
}

/// fmi2LastSuccessfulTime.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Real) -> fmi2Status {
    x::get_real_status::<Model>(c, s, value)
}

/// No integer status exists: fmi2Discard.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Integer) -> fmi2Status {
    x::get_integer_status::<Model>(c, s, value)
}

/// fmi2Terminated: true after the model ended the simulation (fmi2DoStep returned fmi2Discard).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Boolean) -> fmi2Status {
    x::get_boolean_status::<Model>(c, s, value)
}

/// fmi2PendingStatus: fmi2Discard (steps are synchronous).
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2String) -> fmi2Status {
    x::get_string_status::<Model>(c, s, value)
}
