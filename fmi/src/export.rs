//! The C side of the export: one generic function per FMI 2.0 CS entry
//! point, which the `#[no_mangle]` functions of [`export_fmu!`] forward to.
//!
//! Each function
//! * checks the component pointer against the registry of live instances
//!   of this model (a NULL, freed or foreign pointer gives `fmi2Error`
//!   without being dereferenced),
//! * turns the C arrays into slices (NULL with a non-zero count is an
//!   `fmi2Error`, a zero count is always fine),
//! * runs the call inside `catch_unwind`: a panic becomes `fmi2Fatal`
//!   with a logged message, never an unwind across the C ABI, and the
//!   instance stays freeable.
//!
//! # Usage
//! In a `crate-type = ["cdylib"]` crate:
//! ```ignore
//! fmi::export_fmu!(my_model_crate::MyModel);
//! ```
//! The entry points themselves live in `src/entry_points.rs`, a plain Rust
//! file that cbindgen reads to generate `include/fmi2_biped.h`; the build
//! script wraps it into the macro, so there is one copy of the signatures.

#![warn(missing_docs)]

use crate::abi::*;
use crate::instance::{Instance, InstantiateArgs};
use crate::logging::{Logger, Sink};
use crate::model::CoSimModel;
use std::any::TypeId;
use std::ffi::CStr;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Mutex;

/// Component pointers handed out and not yet freed, with their model type.
static LIVE: Mutex<Vec<(usize, TypeId)>> = Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<(usize, TypeId)>> {
    LIVE.lock().unwrap_or_else(|p| p.into_inner())
}

fn is_live<M: 'static>(c: fmi2Component) -> bool {
    let key = (c as usize, TypeId::of::<M>());
    live().contains(&key)
}

/// Text of a panic payload.
pub fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic with a non-string payload".to_string()
    }
}

/// Runs `f` on the live instance `c`, catching panics.
///
/// # Safety
/// `c` is any pointer; it is only dereferenced if it is a live instance of `M`.
pub unsafe fn with_instance<M: CoSimModel>(
    c: fmi2Component,
    function: &'static str,
    f: impl FnOnce(&mut Instance<M>) -> fmi2Status,
) -> fmi2Status {
    if c.is_null() || !is_live::<M>(c) {
        return fmi2Error;
    }
    // SAFETY: registered pointers come from Box::into_raw in `instantiate`
    // and are removed before being freed. The master must not call one
    // instance from two threads at once (FMI 2.0, section 2.1.5).
    let inst = unsafe { &mut *(c as *mut Instance<M>) };
    let r = catch_unwind(AssertUnwindSafe(|| {
        inst.trace(function);
        if inst.state() == crate::instance::State::Fatal {
            // Only fmi2FreeInstance is allowed; it does not come through here.
            return refuse_fatal(inst, function);
        }
        f(&mut *inst)
    }));
    match r {
        Ok(s) => s,
        Err(p) => panicked(inst, function, p),
    }
}

#[cold]
fn refuse_fatal<M: CoSimModel>(inst: &mut Instance<M>, function: &str) -> fmi2Status {
    inst.fail(function, "not allowed in state Fatal")
}

/// A panic of `function` was caught: the instance becomes fatal (logged).
#[cold]
fn panicked<M: CoSimModel>(inst: &mut Instance<M>, function: &str, p: Box<dyn std::any::Any + Send>) -> fmi2Status {
    let msg = format!("panic inside the FMU: {}", panic_message(&*p));
    let _ = catch_unwind(AssertUnwindSafe(|| inst.fatal(function, &msg)));
    fmi2Fatal
}

/// A C array as a slice; `None` for NULL with `n > 0` (or a misaligned or
/// oversized array). A zero count gives an empty slice whatever the pointer.
///
/// # Safety
/// A non-NULL `p` must point to `n` readable values.
pub unsafe fn in_slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        return Some(&[]);
    }
    if p.is_null() || !p.is_aligned() || n.checked_mul(std::mem::size_of::<T>()).is_none_or(|b| b > isize::MAX as usize)
    {
        return None;
    }
    // SAFETY: checked above; validity is the caller's promise.
    Some(unsafe { std::slice::from_raw_parts(p, n) })
}

/// A writable C array as a slice; see [`in_slice`].
///
/// # Safety
/// A non-NULL `p` must point to `n` writable values.
pub unsafe fn out_slice<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        return Some(&mut []);
    }
    if p.is_null() || !p.is_aligned() || n.checked_mul(std::mem::size_of::<T>()).is_none_or(|b| b > isize::MAX as usize)
    {
        return None;
    }
    // SAFETY: checked above; validity is the caller's promise.
    Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// A C string, if non-NULL and UTF-8.
///
/// # Safety
/// A non-NULL `s` must be NUL-terminated.
pub unsafe fn str_arg<'a>(s: fmi2String) -> Option<&'a str> {
    if s.is_null() {
        return None;
    }
    // SAFETY: the caller's promise.
    unsafe { CStr::from_ptr(s) }.to_str().ok()
}

#[cold]
fn null_array(inst: &mut Instance<impl CoSimModel>, function: &str, what: &str) -> fmi2Status {
    inst.fail(function, &format!("{what} is NULL (or misaligned) although its length is not 0"))
}

/// `fmi2GetTypesPlatform`.
pub fn get_types_platform() -> fmi2String {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
pub fn get_version() -> fmi2String {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`: NULL on any refusal (logged if a logger was given).
///
/// # Safety
/// Pointers as the standard requires (strings NUL-terminated; `functions`
/// NULL or pointing to a callbacks struct).
pub unsafe fn instantiate<M: CoSimModel>(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    guid: fmi2String,
    resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    if functions.is_null() || !functions.is_aligned() {
        return std::ptr::null_mut();
    }
    // SAFETY: non-NULL, aligned; the master's promise for the rest. The
    // struct is copied: the master need not keep it alive.
    let cb = unsafe { *functions };
    let r = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: the caller's promise about the strings.
        let name = unsafe { str_arg(instance_name) };
        let mut logger =
            Logger::new(Sink::from_callbacks(&cb), name.unwrap_or("?"), M::LOG_CATEGORIES, logging_on != 0);
        let Some(name) = name else {
            logger.status(fmi2Error, "fmi2Instantiate: instanceName is NULL or not UTF-8");
            return None;
        };
        // SAFETY: the caller's promise about the strings.
        let Some(guid) = (unsafe { str_arg(guid) }) else {
            logger.status(fmi2Error, "fmi2Instantiate: fmuGUID is NULL or not UTF-8");
            return None;
        };
        // SAFETY: the caller's promise about the strings.
        let resources = unsafe { str_arg(resource_location) };
        let args = InstantiateArgs {
            instance_name: name,
            fmu_type,
            guid,
            resource_location: resources,
            logging_on: logging_on != 0,
        };
        Instance::<M>::new(args, logger)
    }));
    match r {
        Ok(Some(inst)) => {
            let p = Box::into_raw(Box::new(inst)) as fmi2Component;
            live().push((p as usize, TypeId::of::<M>()));
            p
        }
        Ok(None) => std::ptr::null_mut(),
        Err(p) => {
            let msg = format!("fmi2Instantiate: panic inside the FMU: {}", panic_message(&*p));
            let _ = catch_unwind(AssertUnwindSafe(|| {
                Logger::new(Sink::from_callbacks(&cb), "?", &[], false).status(fmi2Fatal, &msg)
            }));
            std::ptr::null_mut()
        }
    }
}

/// `fmi2FreeInstance`: also frees the FMU states the instance still owns.
/// NULL, freed or foreign pointers are ignored.
///
/// # Safety
/// `c` is any pointer.
pub unsafe fn free_instance<M: CoSimModel>(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    let key = (c as usize, TypeId::of::<M>());
    let found = {
        let mut l = live();
        match l.iter().position(|e| *e == key) {
            Some(i) => {
                l.swap_remove(i);
                true
            }
            None => false,
        }
    };
    if found {
        // SAFETY: a live pointer from Box::into_raw, now unregistered.
        let b = unsafe { Box::from_raw(c as *mut Instance<M>) };
        let _ = catch_unwind(AssertUnwindSafe(move || drop(b)));
    }
}

/// `fmi2SetDebugLogging`.
///
/// # Safety
/// `categories` NULL or `n` readable strings.
pub unsafe fn set_debug_logging<M: CoSimModel>(
    c: fmi2Component,
    logging_on: fmi2Boolean,
    n: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    with_instance::<M>(c, "fmi2SetDebugLogging", |inst| {
        let f = "fmi2SetDebugLogging";
        let Some(cats) = (unsafe { in_slice(categories, n) }) else { return null_array(inst, f, "categories") };
        let mut names = Vec::with_capacity(cats.len());
        for &p in cats {
            match unsafe { str_arg(p) } {
                Some(s) => names.push(s),
                None => return inst.fail(f, "a category is NULL or not UTF-8"),
            }
        }
        inst.set_debug_logging(logging_on != 0, &names)
    })
}

/// `fmi2SetupExperiment`.
///
/// # Safety
/// `c` is any pointer.
pub unsafe fn setup_experiment<M: CoSimModel>(
    c: fmi2Component,
    tolerance_defined: fmi2Boolean,
    tolerance: fmi2Real,
    start_time: fmi2Real,
    stop_time_defined: fmi2Boolean,
    stop_time: fmi2Real,
) -> fmi2Status {
    with_instance::<M>(c, "fmi2SetupExperiment", |inst| {
        inst.setup_experiment(
            (tolerance_defined != 0).then_some(tolerance),
            start_time,
            (stop_time_defined != 0).then_some(stop_time),
        )
    })
}

/// `fmi2EnterInitializationMode`.
///
/// # Safety
/// `c` is any pointer.
pub unsafe fn enter_initialization_mode<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    with_instance::<M>(c, "fmi2EnterInitializationMode", |inst| inst.enter_initialization_mode())
}

/// `fmi2ExitInitializationMode`.
///
/// # Safety
/// `c` is any pointer.
pub unsafe fn exit_initialization_mode<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    with_instance::<M>(c, "fmi2ExitInitializationMode", |inst| inst.exit_initialization_mode())
}

/// `fmi2Terminate`.
///
/// # Safety
/// `c` is any pointer.
pub unsafe fn terminate<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    with_instance::<M>(c, "fmi2Terminate", |inst| inst.terminate())
}

/// `fmi2Reset`.
///
/// # Safety
/// `c` is any pointer.
pub unsafe fn reset<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    with_instance::<M>(c, "fmi2Reset", |inst| inst.reset())
}

macro_rules! getter {
    ($(#[$doc:meta])* $name:ident, $cty:ty, $fname:literal, |$inst:ident, $vrs:ident, $out:ident| $body:expr) => {
        $(#[$doc])*
        ///
        /// # Safety
        /// `vr` and `value` NULL or pointing to `nvr` values.
        pub unsafe fn $name<M: CoSimModel>(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut $cty) -> fmi2Status {
            with_instance::<M>(c, $fname, |$inst| {
                let Some($vrs) = (unsafe { in_slice(vr, nvr) }) else { return null_array($inst, $fname, "vr") };
                let Some($out) = (unsafe { out_slice(value, nvr) }) else { return null_array($inst, $fname, "value") };
                $body
            })
        }
    };
}

getter!(
    /// `fmi2GetReal`.
    get_real, fmi2Real, "fmi2GetReal", |inst, vrs, out| inst.get_real(vrs, out)
);
getter!(
    /// `fmi2GetInteger`.
    get_integer, fmi2Integer, "fmi2GetInteger", |inst, vrs, out| inst.get_integer(vrs, out)
);
getter!(
    /// `fmi2GetBoolean`: writes fmi2True (1) or fmi2False (0).
    get_boolean, fmi2Boolean, "fmi2GetBoolean", |inst, vrs, out| {
        let mut b = vec![false; vrs.len()];
        let s = inst.get_boolean(vrs, &mut b);
        if s <= fmi2Warning {
            for (o, v) in out.iter_mut().zip(b) {
                *o = if v { fmi2True } else { fmi2False };
            }
        }
        s
    }
);
getter!(
    /// `fmi2GetString`: the strings stay valid until the next call.
    get_string, fmi2String, "fmi2GetString", |inst, vrs, out| match inst.get_string(vrs) {
        Ok(ptrs) => {
            out.copy_from_slice(&ptrs);
            fmi2OK
        }
        Err(s) => s,
    }
);

macro_rules! setter {
    ($(#[$doc:meta])* $name:ident, $cty:ty, $fname:literal, |$inst:ident, $vrs:ident, $vals:ident| $body:expr) => {
        $(#[$doc])*
        ///
        /// # Safety
        /// `vr` and `value` NULL or pointing to `nvr` values.
        pub unsafe fn $name<M: CoSimModel>(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *const $cty) -> fmi2Status {
            with_instance::<M>(c, $fname, |$inst| {
                let Some($vrs) = (unsafe { in_slice(vr, nvr) }) else { return null_array($inst, $fname, "vr") };
                let Some($vals) = (unsafe { in_slice(value, nvr) }) else { return null_array($inst, $fname, "value") };
                $body
            })
        }
    };
}

setter!(
    /// `fmi2SetReal`.
    set_real, fmi2Real, "fmi2SetReal", |inst, vrs, vals| inst.set_real(vrs, vals)
);
setter!(
    /// `fmi2SetInteger`.
    set_integer, fmi2Integer, "fmi2SetInteger", |inst, vrs, vals| inst.set_integer(vrs, vals)
);
setter!(
    /// `fmi2SetBoolean`: any non-zero value is true.
    set_boolean, fmi2Boolean, "fmi2SetBoolean", |inst, vrs, vals| {
        let b: Vec<bool> = vals.iter().map(|&v| v != 0).collect();
        inst.set_boolean(vrs, &b)
    }
);
setter!(
    /// `fmi2SetString`: NULL or non-UTF-8 strings are refused.
    set_string, fmi2String, "fmi2SetString", |inst, vrs, vals| {
        let mut s = Vec::with_capacity(vals.len());
        for (&p, &vr) in vals.iter().zip(vrs) {
            match unsafe { str_arg(p) } {
                Some(x) => s.push(x),
                None => return inst.fail("fmi2SetString", &format!("value for value reference {vr} is NULL or not UTF-8")),
            }
        }
        inst.set_string(vrs, &s)
    }
);

/// `fmi2GetFMUstate`.
///
/// # Safety
/// `state` NULL or pointing to an `fmi2FMUstate`.
pub unsafe fn get_fmu_state<M: CoSimModel>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    with_instance::<M>(c, "fmi2GetFMUstate", |inst| match unsafe { state.as_mut() } {
        Some(s) => inst.get_fmu_state(s),
        None => inst.fail("fmi2GetFMUstate", "FMUstate is NULL"),
    })
}

/// `fmi2SetFMUstate`.
///
/// # Safety
/// `c` and `state` are any pointers.
pub unsafe fn set_fmu_state<M: CoSimModel>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    with_instance::<M>(c, "fmi2SetFMUstate", |inst| inst.set_fmu_state(state))
}

/// `fmi2FreeFMUstate`.
///
/// # Safety
/// `state` NULL or pointing to an `fmi2FMUstate`.
pub unsafe fn free_fmu_state<M: CoSimModel>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    with_instance::<M>(c, "fmi2FreeFMUstate", |inst| match unsafe { state.as_mut() } {
        Some(s) => inst.free_fmu_state(s),
        None => fmi2OK,
    })
}

/// `fmi2SerializedFMUstateSize`.
///
/// # Safety
/// `size` NULL or writable.
pub unsafe fn serialized_fmu_state_size<M: CoSimModel>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    with_instance::<M>(c, "fmi2SerializedFMUstateSize", |inst| match unsafe { size.as_mut() } {
        Some(s) => inst.serialized_fmu_state_size(state, s),
        None => inst.fail("fmi2SerializedFMUstateSize", "size is NULL"),
    })
}

/// `fmi2SerializeFMUstate`.
///
/// # Safety
/// `bytes` NULL or `size` writable bytes.
pub unsafe fn serialize_fmu_state<M: CoSimModel>(
    c: fmi2Component,
    state: fmi2FMUstate,
    bytes: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    with_instance::<M>(c, "fmi2SerializeFMUstate", |inst| match unsafe { out_slice(bytes as *mut u8, size) } {
        Some(out) => inst.serialize_fmu_state(state, out),
        None => null_array(inst, "fmi2SerializeFMUstate", "serializedState"),
    })
}

/// `fmi2DeSerializeFMUstate`.
///
/// # Safety
/// `bytes` NULL or `size` readable bytes; `state` NULL or writable.
pub unsafe fn deserialize_fmu_state<M: CoSimModel>(
    c: fmi2Component,
    bytes: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    with_instance::<M>(c, "fmi2DeSerializeFMUstate", |inst| {
        let f = "fmi2DeSerializeFMUstate";
        let Some(b) = (unsafe { in_slice(bytes as *const u8, size) }) else {
            return null_array(inst, f, "serializedState");
        };
        match unsafe { state.as_mut() } {
            Some(s) => inst.deserialize_fmu_state(b, s),
            None => inst.fail(f, "FMUstate is NULL"),
        }
    })
}

/// `fmi2GetDirectionalDerivative`: not supported (nothing to do for `n_unknown == n_known == 0`).
///
/// # Safety
/// `c` is any pointer; the arrays are not read.
pub unsafe fn get_directional_derivative<M: CoSimModel>(
    c: fmi2Component,
    n_unknown: usize,
    n_known: usize,
) -> fmi2Status {
    with_instance::<M>(c, "fmi2GetDirectionalDerivative", |inst| inst.get_directional_derivative(n_unknown, n_known))
}

/// `fmi2SetRealInputDerivatives`: not supported.
///
/// # Safety
/// `c` is any pointer; the arrays are not read.
pub unsafe fn set_real_input_derivatives<M: CoSimModel>(c: fmi2Component, nvr: usize) -> fmi2Status {
    with_instance::<M>(c, "fmi2SetRealInputDerivatives", |inst| inst.set_real_input_derivatives(nvr))
}

/// `fmi2GetRealOutputDerivatives`: not supported.
///
/// # Safety
/// `c` is any pointer; the arrays are not written.
pub unsafe fn get_real_output_derivatives<M: CoSimModel>(c: fmi2Component, nvr: usize) -> fmi2Status {
    with_instance::<M>(c, "fmi2GetRealOutputDerivatives", |inst| inst.get_real_output_derivatives(nvr))
}

/// `fmi2DoStep`.
///
/// # Safety
/// `c` is any pointer.
pub unsafe fn do_step<M: CoSimModel>(
    c: fmi2Component,
    t: fmi2Real,
    h: fmi2Real,
    no_set_prior: fmi2Boolean,
) -> fmi2Status {
    with_instance::<M>(c, "fmi2DoStep", |inst| inst.do_step(t, h, no_set_prior != 0))
}

/// `fmi2CancelStep`.
///
/// # Safety
/// `c` is any pointer.
pub unsafe fn cancel_step<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    with_instance::<M>(c, "fmi2CancelStep", |inst| inst.cancel_step())
}

macro_rules! status_getter {
    ($(#[$doc:meta])* $name:ident, $cty:ty, $fname:literal, |$inst:ident, $kind:ident, $v:ident| $body:expr) => {
        $(#[$doc])*
        ///
        /// # Safety
        /// `value` NULL or writable.
        pub unsafe fn $name<M: CoSimModel>(c: fmi2Component, $kind: fmi2StatusKind, value: *mut $cty) -> fmi2Status {
            with_instance::<M>(c, $fname, |$inst| match unsafe { value.as_mut() } {
                Some($v) => $body,
                None => $inst.fail($fname, "value is NULL"),
            })
        }
    };
}

status_getter!(
    /// `fmi2GetStatus`.
    get_status, fmi2Status, "fmi2GetStatus", |inst, kind, v| inst.get_status(kind, v)
);
status_getter!(
    /// `fmi2GetRealStatus`.
    get_real_status, fmi2Real, "fmi2GetRealStatus", |inst, kind, v| inst.get_real_status(kind, v)
);
status_getter!(
    /// `fmi2GetIntegerStatus`.
    get_integer_status, fmi2Integer, "fmi2GetIntegerStatus", |inst, kind, v| inst.get_integer_status(kind, v)
);
status_getter!(
    /// `fmi2GetBooleanStatus`.
    get_boolean_status, fmi2Boolean, "fmi2GetBooleanStatus", |inst, kind, v| {
        let mut b = false;
        let s = inst.get_boolean_status(kind, &mut b);
        if s == fmi2OK {
            *v = if b { fmi2True } else { fmi2False };
        }
        s
    }
);
status_getter!(
    /// `fmi2GetStringStatus`.
    get_string_status, fmi2String, "fmi2GetStringStatus", |inst, kind, v| {
        let s = inst.get_string_status(kind);
        *v = c"".as_ptr();
        s
    }
);

/// Exports every FMI 2.0 Co-Simulation entry point (`#[no_mangle] extern
/// "C" fn fmi2*`) for the model type, from a `cdylib` crate:
///
/// ```ignore
/// fmi::export_fmu!(biped_plant_model::PlantFmu);
/// ```
///
/// Invoke it once per cdylib. The type must implement
/// [`CoSimModel`](crate::model::CoSimModel). With `, model_exchange` the Model
/// Exchange entry points are exported too (the type then implements
/// [`ModelExchange`](crate::model::ModelExchange) and returns `Some` from
/// [`CoSimModel::model_exchange`](crate::model::CoSimModel::model_exchange)):
///
/// ```ignore
/// fmi::export_fmu!(biped_plant_model::PlantFmu, model_exchange);
/// ```
#[macro_export]
macro_rules! export_fmu {
    ($model:ty) => {
        #[doc(hidden)]
        type __Fmi2ExportedModel = $model;
        #[doc(hidden)]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub mod __fmi2_entry_points {
            use super::__Fmi2ExportedModel as Model;
            $crate::__fmi2_entry_point_definitions!();
        }
    };
    ($model:ty, model_exchange) => {
        $crate::export_fmu!($model);
        #[doc(hidden)]
        #[allow(non_snake_case, clippy::missing_safety_doc)]
        pub mod __fmi2_me_entry_points {
            use super::__Fmi2ExportedModel as Model;
            $crate::__fmi2_me_entry_point_definitions!();
        }
    };
}

include!(concat!(env!("OUT_DIR"), "/entry_points_macro.rs"));
include!(concat!(env!("OUT_DIR"), "/entry_points_me_macro.rs"));
