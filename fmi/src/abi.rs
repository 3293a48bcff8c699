//! FMI 2.0 types with the exact C ABI of `fmi2TypesPlatform.h` and
//! `fmi2FunctionTypes.h` (platform "default", linux64).
//!
//! cbindgen reads this file (together with `entry_points.rs`) to generate
//! `include/fmi2_biped.h`, so every item here is written in the subset of
//! Rust cbindgen understands: type aliases, `#[repr(C)]` structs and
//! constants.
//!
//! # Enumerations
//! The standard declares `fmi2Status`, `fmi2Type` and `fmi2StatusKind` as C
//! enums. Values coming *from* C must never be turned into a Rust enum
//! without a range check (an out-of-range discriminant is undefined
//! behaviour), so they are plain integers here with one constant per
//! enumerator. The integer is `unsigned int`: that is the type GCC and Clang
//! give a C enum without negative enumerators, so the generated prototypes
//! are *type-compatible* with the standard's (checked by
//! `tests/c/abi_check.c` with `__builtin_types_compatible_p`); the size and
//! passing convention are those of `int` either way.

#![warn(missing_docs)]
#![allow(non_camel_case_types, non_upper_case_globals, non_snake_case)]

use libc::{c_char, c_double, c_int, c_uint, c_void, size_t};

/// Pointer to an FMU instance (opaque to the master).
pub type fmi2Component = *mut c_void;
/// Pointer to the master's environment, passed back to the callbacks.
pub type fmi2ComponentEnvironment = *mut c_void;
/// Pointer to a saved FMU state (opaque to the master).
pub type fmi2FMUstate = *mut c_void;
/// Handle of a variable.
pub type fmi2ValueReference = c_uint;
/// Real value.
pub type fmi2Real = c_double;
/// Integer value.
pub type fmi2Integer = c_int;
/// Boolean value: `int`, 0 is false; any other value read from C is true.
pub type fmi2Boolean = c_int;
/// Character of a string.
pub type fmi2Char = c_char;
/// NUL-terminated string.
pub type fmi2String = *const fmi2Char;
/// Byte of a serialised FMU state.
pub type fmi2Byte = c_char;

/// `fmi2True`.
pub const fmi2True: fmi2Boolean = 1;
/// `fmi2False`.
pub const fmi2False: fmi2Boolean = 0;

/// Return status of every FMI function (C enum `fmi2Status`).
pub type fmi2Status = c_uint;
/// All well.
pub const fmi2OK: fmi2Status = 0;
/// Things are not quite right; the computation can continue.
pub const fmi2Warning: fmi2Status = 1;
/// The request was refused or only partly done (e.g. a step cut short).
pub const fmi2Discard: fmi2Status = 2;
/// The request failed; the instance may be reset or freed.
pub const fmi2Error: fmi2Status = 3;
/// The computations are irreparably corrupted; only freeing is possible.
pub const fmi2Fatal: fmi2Status = 4;
/// An asynchronous step is still running (never returned here).
pub const fmi2Pending: fmi2Status = 5;

/// Kind of FMU requested in `fmi2Instantiate` (C enum `fmi2Type`).
pub type fmi2Type = c_uint;
/// Model Exchange (provided by FMUs exported with `export_fmu!(Type, model_exchange)`).
pub const fmi2ModelExchange: fmi2Type = 0;
/// Co-Simulation.
pub const fmi2CoSimulation: fmi2Type = 1;

/// Status a master may ask for with `fmi2Get*Status` (C enum `fmi2StatusKind`).
pub type fmi2StatusKind = c_uint;
/// Status of an asynchronous `fmi2DoStep` (`fmi2GetStatus`).
pub const fmi2DoStepStatus: fmi2StatusKind = 0;
/// Description of a pending step (`fmi2GetStringStatus`).
pub const fmi2PendingStatus: fmi2StatusKind = 1;
/// Time up to which the last step succeeded (`fmi2GetRealStatus`).
pub const fmi2LastSuccessfulTime: fmi2StatusKind = 2;
/// Whether the slave wants the simulation to end (`fmi2GetBooleanStatus`).
pub const fmi2Terminated: fmi2StatusKind = 3;

/// The logger callback. It is variadic in C: this layer always calls it with
/// the format `"%s"` and the message as the single argument, never with a
/// message as the format.
pub type fmi2CallbackLogger = Option<
    unsafe extern "C" fn(
        componentEnvironment: fmi2ComponentEnvironment,
        instanceName: fmi2String,
        status: fmi2Status,
        category: fmi2String,
        message: fmi2String,
        ...
    ),
>;
/// `calloc`-like allocator callback (unused: `canNotUseMemoryManagementFunctions="true"`).
pub type fmi2CallbackAllocateMemory = Option<unsafe extern "C" fn(nobj: size_t, size: size_t) -> *mut c_void>;
/// `free`-like callback (unused).
pub type fmi2CallbackFreeMemory = Option<unsafe extern "C" fn(obj: *mut c_void)>;
/// Completion callback of an asynchronous step (unused: steps are synchronous).
pub type fmi2StepFinished =
    Option<unsafe extern "C" fn(componentEnvironment: fmi2ComponentEnvironment, status: fmi2Status)>;

/// Callbacks the master hands to `fmi2Instantiate`; the instance keeps a copy.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct fmi2CallbackFunctions {
    /// Message sink; may be NULL (then nothing is logged).
    pub logger: fmi2CallbackLogger,
    /// Memory allocator (unused by this layer).
    pub allocateMemory: fmi2CallbackAllocateMemory,
    /// Memory release (unused by this layer).
    pub freeMemory: fmi2CallbackFreeMemory,
    /// Asynchronous step completion (unused by this layer).
    pub stepFinished: fmi2StepFinished,
    /// Passed back as the first argument of `logger`.
    pub componentEnvironment: fmi2ComponentEnvironment,
}

/// What `fmi2NewDiscreteStates` reports (Model Exchange).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct fmi2EventInfo {
    /// Another `fmi2NewDiscreteStates` is needed before `fmi2EnterContinuousTimeMode`.
    pub newDiscreteStatesNeeded: fmi2Boolean,
    /// The model asks to end the simulation (the logger said why).
    pub terminateSimulation: fmi2Boolean,
    /// The nominal values of the continuous states changed.
    pub nominalsOfContinuousStatesChanged: fmi2Boolean,
    /// The continuous states jumped (re-read them, restart the integrator).
    pub valuesOfContinuousStatesChanged: fmi2Boolean,
    /// `nextEventTime` is defined.
    pub nextEventTimeDefined: fmi2Boolean,
    /// The time of the next time event (if `nextEventTimeDefined`).
    pub nextEventTime: fmi2Real,
}

/// `fmi2TypesPlatform` of this ABI.
pub const fmi2TypesPlatform: &str = "default";
/// `fmi2Version` of this ABI.
pub const fmi2Version: &str = "2.0";

/// Name of a status for messages.
pub fn status_name(s: fmi2Status) -> &'static str {
    match s {
        fmi2OK => "fmi2OK",
        fmi2Warning => "fmi2Warning",
        fmi2Discard => "fmi2Discard",
        fmi2Error => "fmi2Error",
        fmi2Fatal => "fmi2Fatal",
        fmi2Pending => "fmi2Pending",
        _ => "invalid fmi2Status",
    }
}

/// Does the layout of the callbacks struct match C (five pointers)?
const _: () = assert!(std::mem::size_of::<fmi2CallbackFunctions>() == 5 * std::mem::size_of::<*const c_void>());
