//! A live FMU instance of the master side: a safe wrapper around the `fmi2*` calls.

use super::library::{cstr_lossy, Functions, Library};
use super::logger::{variadic_logger, LogMessage, LogSink, LogTarget};
use super::{ImportError, Status};
use crate::abi::*;
use std::ffi::{c_void, CString};
use std::sync::{Arc, Mutex};

/// A saved FMU state of an [`Instance`] (a raw `fmi2FMUstate`; free it with
/// [`Instance::free_state`], or it is freed with the instance).
#[derive(Debug, PartialEq, Eq)]
pub struct FmuState(pub fmi2FMUstate);

impl Default for FmuState {
    fn default() -> Self {
        FmuState(std::ptr::null_mut())
    }
}

/// A live FMU instance, freed on drop.
pub struct Instance {
    lib: Arc<Library>,
    c: fmi2Component,
    _callbacks: Box<fmi2CallbackFunctions>,
    log: Box<LogTarget>,
    _name: CString,
}

fn cstring(s: &str) -> CString {
    CString::new(s.replace('\0', "")).unwrap_or_default()
}

impl Instance {
    /// `fmi2Instantiate(fmi2CoSimulation)`; messages are kept (see [`Instance::messages`]).
    pub fn new(
        lib: Arc<Library>,
        name: &str,
        guid: &str,
        resource_uri: Option<&str>,
        logging_on: bool,
    ) -> Result<Instance, ImportError> {
        Self::with_type(lib, name, fmi2CoSimulation, guid, resource_uri, logging_on, None)
    }

    /// Like [`Instance::new`], also passing each message to `sink` as it arrives.
    pub fn with_sink(
        lib: Arc<Library>,
        name: &str,
        guid: &str,
        resource_uri: Option<&str>,
        logging_on: bool,
        sink: impl FnMut(&LogMessage) + Send + 'static,
    ) -> Result<Instance, ImportError> {
        Self::with_type(lib, name, fmi2CoSimulation, guid, resource_uri, logging_on, Some(Box::new(sink)))
    }

    /// `fmi2Instantiate` with any `fmuType` (to test refusals).
    pub fn with_type(
        lib: Arc<Library>,
        name: &str,
        fmu_type: fmi2Type,
        guid: &str,
        resource_uri: Option<&str>,
        logging_on: bool,
        sink: Option<LogSink>,
    ) -> Result<Instance, ImportError> {
        let log = Box::new(LogTarget { messages: Mutex::new(Vec::new()), sink: Mutex::new(sink) });
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: variadic_logger(),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: &*log as *const LogTarget as *mut c_void,
        });
        let cname = cstring(name);
        let cguid = cstring(guid);
        let cres = resource_uri.map(cstring);
        // SAFETY: valid C strings and callbacks that live as long as the instance.
        let c = unsafe {
            (lib.f.instantiate)(
                cname.as_ptr(),
                fmu_type,
                cguid.as_ptr(),
                cres.as_ref().map_or(std::ptr::null(), |s| s.as_ptr()),
                &*callbacks,
                fmi2False,
                if logging_on { fmi2True } else { fmi2False },
            )
        };
        if c.is_null() {
            let msgs = log.messages.lock().unwrap_or_else(|p| p.into_inner());
            let text = msgs.iter().map(|m| m.message.as_str()).collect::<Vec<_>>().join("; ");
            return Err(ImportError::Instantiate(if text.is_empty() { "no message".into() } else { text }));
        }
        Ok(Instance { lib, c, _callbacks: callbacks, log, _name: cname })
    }

    /// The library and the raw component, for calls the wrapper does not cover.
    pub fn raw(&self) -> (&Functions, fmi2Component) {
        (&self.lib.f, self.c)
    }

    /// Messages logged so far (and keeps them).
    pub fn messages(&self) -> Vec<LogMessage> {
        self.log.messages.lock().unwrap_or_else(|p| p.into_inner()).clone()
    }

    /// Messages logged so far, removing them.
    pub fn take_messages(&self) -> Vec<LogMessage> {
        std::mem::take(&mut *self.log.messages.lock().unwrap_or_else(|p| p.into_inner()))
    }

    /// `fmi2SetDebugLogging`.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Status {
        let c: Vec<CString> = categories.iter().map(|s| cstring(s)).collect();
        let p: Vec<fmi2String> = c.iter().map(|s| s.as_ptr()).collect();
        // SAFETY: valid arrays of valid C strings.
        unsafe { (self.lib.f.set_debug_logging)(self.c, on as fmi2Boolean, p.len(), p.as_ptr()) }.into()
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Status {
        // SAFETY: live component.
        unsafe {
            (self.lib.f.setup_experiment)(
                self.c,
                tolerance.is_some() as fmi2Boolean,
                tolerance.unwrap_or(0.0),
                start,
                stop.is_some() as fmi2Boolean,
                stop.unwrap_or(0.0),
            )
        }
        .into()
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> Status {
        // SAFETY: live component.
        unsafe { (self.lib.f.enter_initialization_mode)(self.c) }.into()
    }

    /// `fmi2ExitInitializationMode`.
    pub fn exit_initialization_mode(&mut self) -> Status {
        // SAFETY: live component.
        unsafe { (self.lib.f.exit_initialization_mode)(self.c) }.into()
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Status {
        // SAFETY: live component.
        unsafe { (self.lib.f.terminate)(self.c) }.into()
    }

    /// `fmi2Reset`.
    pub fn reset(&mut self) -> Status {
        // SAFETY: live component.
        unsafe { (self.lib.f.reset)(self.c) }.into()
    }

    /// `fmi2DoStep`.
    pub fn do_step(&mut self, t: f64, h: f64, no_set_prior: bool) -> Status {
        // SAFETY: live component.
        unsafe { (self.lib.f.do_step)(self.c, t, h, no_set_prior as fmi2Boolean) }.into()
    }

    /// `fmi2GetReal` into `out` (same length as `vrs`).
    pub fn get_real_into(&mut self, vrs: &[u32], out: &mut [f64]) -> Status {
        assert_eq!(vrs.len(), out.len(), "vrs and out differ in length");
        // SAFETY: arrays of nvr elements.
        unsafe { (self.lib.f.get_real)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) }.into()
    }

    /// `fmi2GetReal`.
    pub fn get_real(&mut self, vrs: &[u32]) -> Result<Vec<f64>, Status> {
        let mut v = vec![0.0; vrs.len()];
        self.get_real_into(vrs, &mut v).ok()?;
        Ok(v)
    }

    /// `fmi2GetInteger`.
    pub fn get_integer(&mut self, vrs: &[u32]) -> Result<Vec<i32>, Status> {
        let mut v = vec![0; vrs.len()];
        // SAFETY: arrays of nvr elements.
        Status::from(unsafe { (self.lib.f.get_integer)(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) }).ok()?;
        Ok(v)
    }

    /// `fmi2GetBoolean` (any non-zero value is true).
    pub fn get_boolean(&mut self, vrs: &[u32]) -> Result<Vec<bool>, Status> {
        let mut v = vec![0; vrs.len()];
        // SAFETY: arrays of nvr elements.
        Status::from(unsafe { (self.lib.f.get_boolean)(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) }).ok()?;
        Ok(v.into_iter().map(|b| b != 0).collect())
    }

    /// `fmi2GetString` (copied out at once).
    pub fn get_string(&mut self, vrs: &[u32]) -> Result<Vec<String>, Status> {
        let mut v: Vec<fmi2String> = vec![std::ptr::null(); vrs.len()];
        // SAFETY: arrays of nvr elements.
        Status::from(unsafe { (self.lib.f.get_string)(self.c, vrs.as_ptr(), vrs.len(), v.as_mut_ptr()) }).ok()?;
        Ok(v.into_iter().map(cstr_lossy).collect())
    }

    /// `fmi2SetReal`.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Status {
        assert_eq!(vrs.len(), values.len(), "vrs and values differ in length");
        // SAFETY: arrays of nvr elements.
        unsafe { (self.lib.f.set_real)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }.into()
    }

    /// `fmi2SetInteger`.
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> Status {
        assert_eq!(vrs.len(), values.len(), "vrs and values differ in length");
        // SAFETY: arrays of nvr elements.
        unsafe { (self.lib.f.set_integer)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }.into()
    }

    /// `fmi2SetBoolean`.
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> Status {
        assert_eq!(vrs.len(), values.len(), "vrs and values differ in length");
        let v: Vec<fmi2Boolean> = values.iter().map(|&b| b as fmi2Boolean).collect();
        // SAFETY: arrays of nvr elements.
        unsafe { (self.lib.f.set_boolean)(self.c, vrs.as_ptr(), vrs.len(), v.as_ptr()) }.into()
    }

    /// `fmi2SetString`.
    pub fn set_string(&mut self, vrs: &[u32], values: &[&str]) -> Status {
        assert_eq!(vrs.len(), values.len(), "vrs and values differ in length");
        let c: Vec<CString> = values.iter().map(|s| cstring(s)).collect();
        let p: Vec<fmi2String> = c.iter().map(|s| s.as_ptr()).collect();
        // SAFETY: arrays of nvr elements.
        unsafe { (self.lib.f.set_string)(self.c, vrs.as_ptr(), vrs.len(), p.as_ptr()) }.into()
    }

    /// `fmi2GetFMUstate` (a new state if `state` is NULL, else overwritten).
    pub fn get_state(&mut self, state: &mut FmuState) -> Status {
        // SAFETY: live component; state is a valid out pointer.
        unsafe { (self.lib.f.get_fmu_state)(self.c, &mut state.0) }.into()
    }

    /// `fmi2SetFMUstate`.
    pub fn set_state(&mut self, state: &FmuState) -> Status {
        // SAFETY: live component; the FMU checks the state pointer.
        unsafe { (self.lib.f.set_fmu_state)(self.c, state.0) }.into()
    }

    /// `fmi2FreeFMUstate` (sets `state` to NULL).
    pub fn free_state(&mut self, state: &mut FmuState) -> Status {
        // SAFETY: live component; state is a valid in/out pointer.
        unsafe { (self.lib.f.free_fmu_state)(self.c, &mut state.0) }.into()
    }

    /// `fmi2SerializedFMUstateSize` + `fmi2SerializeFMUstate`.
    pub fn serialize_state(&mut self, state: &FmuState) -> Result<Vec<u8>, Status> {
        let mut n = 0usize;
        // SAFETY: live component; valid out pointer.
        Status::from(unsafe { (self.lib.f.serialized_fmu_state_size)(self.c, state.0, &mut n) }).ok()?;
        let mut b = vec![0u8; n];
        // SAFETY: a buffer of n bytes.
        Status::from(unsafe { (self.lib.f.serialize_fmu_state)(self.c, state.0, b.as_mut_ptr().cast(), n) }).ok()?;
        Ok(b)
    }

    /// `fmi2DeSerializeFMUstate`.
    pub fn deserialize_state(&mut self, bytes: &[u8], state: &mut FmuState) -> Status {
        // SAFETY: a buffer of bytes.len() bytes; valid in/out pointer.
        unsafe { (self.lib.f.deserialize_fmu_state)(self.c, bytes.as_ptr().cast(), bytes.len(), &mut state.0) }.into()
    }

    /// `fmi2GetBooleanStatus(fmi2Terminated)`.
    pub fn terminated(&mut self) -> Result<bool, Status> {
        let mut b = fmi2False;
        // SAFETY: live component; valid out pointer.
        Status::from(unsafe { (self.lib.f.get_boolean_status)(self.c, fmi2Terminated, &mut b) }).ok()?;
        Ok(b != 0)
    }

    /// `fmi2GetRealStatus(fmi2LastSuccessfulTime)`.
    pub fn last_successful_time(&mut self) -> Result<f64, Status> {
        let mut t = 0.0;
        // SAFETY: live component; valid out pointer.
        Status::from(unsafe { (self.lib.f.get_real_status)(self.c, fmi2LastSuccessfulTime, &mut t) }).ok()?;
        Ok(t)
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: live component, freed once; the callbacks outlive the call.
        unsafe { (self.lib.f.free_instance)(self.c) };
    }
}
