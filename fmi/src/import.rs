//! The master side: load an FMU's shared library, call it through a safe
//! wrapper, unpack `.fmu` archives and read `modelDescription.xml`.
//!
//! ```no_run
//! use fmi::import::{ExtractedFmu, Instance, Status};
//! let fmu = ExtractedFmu::open_temp("target/fmu/biped_plant.fmu".as_ref()).unwrap();
//! let lib = fmu.load().unwrap();
//! let mut inst = Instance::new(lib, "plant", &fmu.model_description.guid, Some(&fmu.resource_uri()), false).unwrap();
//! assert_eq!(inst.setup_experiment(None, 0.0, None), Status::OK);
//! inst.enter_initialization_mode();
//! inst.exit_initialization_mode();
//! let q1 = fmu.model_description.vr("q[1]").unwrap();
//! inst.do_step(0.0, 1e-3, true);
//! let q = inst.get_real(&[q1]).unwrap();
//! # let _ = q;
//! ```
//!
//! # The logger callback
//! The FMU calls the master's logger as a C variadic function. Stable Rust
//! cannot define one, so the callback here is a non-variadic function with
//! the five fixed parameters and one extra pointer parameter, called through
//! the variadic pointer type. On the SysV x86-64 and AArch64 Linux calling
//! conventions (the only ones this crate targets, `linux64`) variadic
//! arguments are passed exactly like the same non-variadic ones, so the
//! extra parameter receives the first variadic argument. Messages with the
//! format `"%s"` (what this crate's FMUs always send) are taken from it;
//! any other format is reported as the format text itself, unformatted.

#![warn(missing_docs)]

use crate::abi::*;
use crate::vars::{Causality, Initial, VarType, Variability};
use std::ffi::{c_void, CStr, CString};
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Why an import step failed.
#[derive(Debug, Clone, PartialEq)]
pub enum ImportError {
    /// `dlopen` failed.
    Load(String),
    /// A required `fmi2*` symbol is missing.
    Symbol(String),
    /// `fmi2Instantiate` returned NULL.
    Instantiate(String),
    /// Reading or unpacking the `.fmu` failed.
    Archive(String),
    /// `modelDescription.xml` is malformed.
    Xml(String),
}

impl fmt::Display for ImportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ImportError::Load(m) => write!(f, "cannot load the FMU library: {m}"),
            ImportError::Symbol(m) => write!(f, "the FMU library lacks {m}"),
            ImportError::Instantiate(m) => write!(f, "fmi2Instantiate failed: {m}"),
            ImportError::Archive(m) => write!(f, "cannot unpack the FMU: {m}"),
            ImportError::Xml(m) => write!(f, "invalid modelDescription.xml: {m}"),
        }
    }
}

impl std::error::Error for ImportError {}

/// A status returned by an FMU, with out-of-range values kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    /// fmi2OK.
    OK,
    /// fmi2Warning.
    Warning,
    /// fmi2Discard.
    Discard,
    /// fmi2Error.
    Error,
    /// fmi2Fatal.
    Fatal,
    /// fmi2Pending.
    Pending,
    /// Not an fmi2Status value.
    Invalid(u32),
}

impl From<fmi2Status> for Status {
    fn from(s: fmi2Status) -> Self {
        match s {
            fmi2OK => Status::OK,
            fmi2Warning => Status::Warning,
            fmi2Discard => Status::Discard,
            fmi2Error => Status::Error,
            fmi2Fatal => Status::Fatal,
            fmi2Pending => Status::Pending,
            other => Status::Invalid(other),
        }
    }
}

impl Status {
    /// OK or Warning: the call did its work.
    pub fn is_ok(self) -> bool {
        matches!(self, Status::OK | Status::Warning)
    }

    /// `Ok(self)` if [`Status::is_ok`], else `Err(self)`.
    pub fn ok(self) -> Result<Status, Status> {
        if self.is_ok() {
            Ok(self)
        } else {
            Err(self)
        }
    }
}

/// Function-pointer types of the FMI 2.0 CS API.
#[allow(missing_docs)]
pub mod types {
    use crate::abi::*;
    pub type GetTypesPlatform = unsafe extern "C" fn() -> fmi2String;
    pub type GetVersion = unsafe extern "C" fn() -> fmi2String;
    pub type SetDebugLogging = unsafe extern "C" fn(fmi2Component, fmi2Boolean, usize, *const fmi2String) -> fmi2Status;
    pub type Instantiate = unsafe extern "C" fn(
        fmi2String,
        fmi2Type,
        fmi2String,
        fmi2String,
        *const fmi2CallbackFunctions,
        fmi2Boolean,
        fmi2Boolean,
    ) -> fmi2Component;
    pub type FreeInstance = unsafe extern "C" fn(fmi2Component);
    pub type SetupExperiment =
        unsafe extern "C" fn(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real) -> fmi2Status;
    pub type Component = unsafe extern "C" fn(fmi2Component) -> fmi2Status;
    pub type GetReal =
        unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *mut fmi2Real) -> fmi2Status;
    pub type GetInteger =
        unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *mut fmi2Integer) -> fmi2Status;
    pub type GetBoolean =
        unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *mut fmi2Boolean) -> fmi2Status;
    pub type GetString =
        unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *mut fmi2String) -> fmi2Status;
    pub type SetReal =
        unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *const fmi2Real) -> fmi2Status;
    pub type SetInteger =
        unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *const fmi2Integer) -> fmi2Status;
    pub type SetBoolean =
        unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *const fmi2Boolean) -> fmi2Status;
    pub type SetString =
        unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *const fmi2String) -> fmi2Status;
    pub type GetFMUstate = unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2Status;
    pub type SetFMUstate = unsafe extern "C" fn(fmi2Component, fmi2FMUstate) -> fmi2Status;
    pub type FreeFMUstate = unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2Status;
    pub type SerializedFMUstateSize = unsafe extern "C" fn(fmi2Component, fmi2FMUstate, *mut usize) -> fmi2Status;
    pub type SerializeFMUstate = unsafe extern "C" fn(fmi2Component, fmi2FMUstate, *mut fmi2Byte, usize) -> fmi2Status;
    pub type DeSerializeFMUstate =
        unsafe extern "C" fn(fmi2Component, *const fmi2Byte, usize, *mut fmi2FMUstate) -> fmi2Status;
    pub type GetDirectionalDerivative = unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *const fmi2ValueReference,
        usize,
        *const fmi2Real,
        *mut fmi2Real,
    ) -> fmi2Status;
    pub type SetRealInputDerivatives = unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *const fmi2Integer,
        *const fmi2Real,
    ) -> fmi2Status;
    pub type GetRealOutputDerivatives = unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *const fmi2Integer,
        *mut fmi2Real,
    ) -> fmi2Status;
    pub type DoStep = unsafe extern "C" fn(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) -> fmi2Status;
    pub type GetStatus = unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2Status) -> fmi2Status;
    pub type GetRealStatus = unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2Real) -> fmi2Status;
    pub type GetIntegerStatus = unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2Integer) -> fmi2Status;
    pub type GetBooleanStatus = unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2Boolean) -> fmi2Status;
    pub type GetStringStatus = unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut fmi2String) -> fmi2Status;
}

macro_rules! functions {
    ($($field:ident : $ty:ident = $sym:literal),* $(,)?) => {
        /// Every FMI 2.0 CS function of a loaded library.
        #[allow(missing_docs)]
        #[derive(Clone, Copy)]
        pub struct Functions {
            $(pub $field: types::$ty,)*
        }

        /// Names of every FMI 2.0 CS function, in the order of [`Functions`].
        pub const FUNCTION_NAMES: &[&str] = &[$($sym),*];

        impl Functions {
            /// Resolves every symbol.
            ///
            /// # Safety
            /// `handle` is a live `dlopen` handle whose `fmi2*` symbols have the standard types.
            unsafe fn resolve(handle: *mut c_void) -> Result<Functions, ImportError> {
                Ok(Functions {
                    $($field: {
                        let p = unsafe { libc::dlsym(handle, concat!($sym, "\0").as_ptr().cast()) };
                        if p.is_null() {
                            return Err(ImportError::Symbol($sym.to_string()));
                        }
                        // SAFETY: a non-NULL symbol of the standard's type (the caller's promise).
                        unsafe { std::mem::transmute::<*mut c_void, types::$ty>(p) }
                    },)*
                })
            }
        }
    };
}

functions! {
    get_types_platform: GetTypesPlatform = "fmi2GetTypesPlatform",
    get_version: GetVersion = "fmi2GetVersion",
    set_debug_logging: SetDebugLogging = "fmi2SetDebugLogging",
    instantiate: Instantiate = "fmi2Instantiate",
    free_instance: FreeInstance = "fmi2FreeInstance",
    setup_experiment: SetupExperiment = "fmi2SetupExperiment",
    enter_initialization_mode: Component = "fmi2EnterInitializationMode",
    exit_initialization_mode: Component = "fmi2ExitInitializationMode",
    terminate: Component = "fmi2Terminate",
    reset: Component = "fmi2Reset",
    get_real: GetReal = "fmi2GetReal",
    get_integer: GetInteger = "fmi2GetInteger",
    get_boolean: GetBoolean = "fmi2GetBoolean",
    get_string: GetString = "fmi2GetString",
    set_real: SetReal = "fmi2SetReal",
    set_integer: SetInteger = "fmi2SetInteger",
    set_boolean: SetBoolean = "fmi2SetBoolean",
    set_string: SetString = "fmi2SetString",
    get_fmu_state: GetFMUstate = "fmi2GetFMUstate",
    set_fmu_state: SetFMUstate = "fmi2SetFMUstate",
    free_fmu_state: FreeFMUstate = "fmi2FreeFMUstate",
    serialized_fmu_state_size: SerializedFMUstateSize = "fmi2SerializedFMUstateSize",
    serialize_fmu_state: SerializeFMUstate = "fmi2SerializeFMUstate",
    deserialize_fmu_state: DeSerializeFMUstate = "fmi2DeSerializeFMUstate",
    get_directional_derivative: GetDirectionalDerivative = "fmi2GetDirectionalDerivative",
    set_real_input_derivatives: SetRealInputDerivatives = "fmi2SetRealInputDerivatives",
    get_real_output_derivatives: GetRealOutputDerivatives = "fmi2GetRealOutputDerivatives",
    do_step: DoStep = "fmi2DoStep",
    cancel_step: Component = "fmi2CancelStep",
    get_status: GetStatus = "fmi2GetStatus",
    get_real_status: GetRealStatus = "fmi2GetRealStatus",
    get_integer_status: GetIntegerStatus = "fmi2GetIntegerStatus",
    get_boolean_status: GetBooleanStatus = "fmi2GetBooleanStatus",
    get_string_status: GetStringStatus = "fmi2GetStringStatus",
}

/// A loaded FMU shared library (closed when the last reference goes).
pub struct Library {
    handle: *mut c_void,
    path: PathBuf,
    /// The resolved functions.
    pub f: Functions,
}

// SAFETY: the handle is only used by dlclose in Drop; the function pointers
// are plain code addresses.
unsafe impl Send for Library {}
// SAFETY: as above.
unsafe impl Sync for Library {}

fn dlerror_text() -> String {
    // SAFETY: dlerror returns NULL or a valid C string.
    let e = unsafe { libc::dlerror() };
    if e.is_null() {
        "unknown dlopen error".into()
    } else {
        // SAFETY: non-NULL C string from dlerror.
        unsafe { CStr::from_ptr(e) }.to_string_lossy().into_owned()
    }
}

/// Environment variable that keeps every library [`Library::open`] loads mapped until the
/// process exits (for leak checkers; see `scripts/asan.sh`).
pub const NODELETE_ENV: &str = "FMI_IMPORT_NODELETE";

impl Library {
    /// `dlopen`s the library (`RTLD_NOW | RTLD_LOCAL`) and resolves every `fmi2*` function.
    ///
    /// With the environment variable [`NODELETE_ENV`] set, the library is opened with
    /// `RTLD_NODELETE` too: it stays mapped until the process exits, so that a leak checker
    /// (LeakSanitizer, valgrind) still sees the FMU's per-process tables as reachable instead of
    /// reporting them as lost after `dlclose` (and can name the FMU's functions in its reports).
    pub fn open(path: &Path) -> Result<Arc<Library>, ImportError> {
        use std::os::unix::ffi::OsStrExt;
        let c = CString::new(path.as_os_str().as_bytes())
            .map_err(|_| ImportError::Load(format!("{}: NUL in path", path.display())))?;
        let mut flags = libc::RTLD_NOW | libc::RTLD_LOCAL;
        if std::env::var_os(NODELETE_ENV).is_some() {
            flags |= libc::RTLD_NODELETE;
        }
        // SAFETY: a valid C string; loading runs the library's initialisers,
        // which is what opening an FMU means.
        let handle = unsafe { libc::dlopen(c.as_ptr(), flags) };
        if handle.is_null() {
            return Err(ImportError::Load(format!("{}: {}", path.display(), dlerror_text())));
        }
        // SAFETY: live handle; FMI libraries export the standard's types.
        match unsafe { Functions::resolve(handle) } {
            Ok(f) => Ok(Arc::new(Library { handle, path: path.to_path_buf(), f })),
            Err(e) => {
                // SAFETY: live handle, closed once.
                unsafe { libc::dlclose(handle) };
                Err(e)
            }
        }
    }

    /// The path it was loaded from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// `fmi2GetVersion`.
    pub fn version(&self) -> String {
        // SAFETY: returns a static C string (or NULL).
        cstr_lossy(unsafe { (self.f.get_version)() })
    }

    /// `fmi2GetTypesPlatform`.
    pub fn types_platform(&self) -> String {
        // SAFETY: returns a static C string (or NULL).
        cstr_lossy(unsafe { (self.f.get_types_platform)() })
    }
}

impl Drop for Library {
    fn drop(&mut self) {
        // SAFETY: live handle, closed once; no instance outlives the Arc.
        unsafe { libc::dlclose(self.handle) };
    }
}

fn cstr_lossy(p: *const libc::c_char) -> String {
    if p.is_null() {
        return String::new();
    }
    // SAFETY: non-NULL C string from the FMU.
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}

/// One message of the FMU's logger.
#[derive(Debug, Clone, PartialEq)]
pub struct LogMessage {
    /// Instance name the FMU reported.
    pub instance: String,
    /// Status of the message.
    pub status: Status,
    /// Log category.
    pub category: String,
    /// The text.
    pub message: String,
}

type LogSink = Box<dyn FnMut(&LogMessage) + Send>;

struct LogTarget {
    messages: Mutex<Vec<LogMessage>>,
    sink: Mutex<Option<LogSink>>,
}

/// The logger handed to FMUs (see the module documentation on variadics).
unsafe extern "C" fn logger_callback(
    env: fmi2ComponentEnvironment,
    instance: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    format: fmi2String,
    arg: *const libc::c_char,
) {
    let _ = std::panic::catch_unwind(|| {
        if env.is_null() {
            return;
        }
        // SAFETY: env is the LogTarget boxed by the Instance, alive while it is.
        let target = unsafe { &*(env as *const LogTarget) };
        let fmt = cstr_lossy(format);
        let message = if fmt == "%s" { cstr_lossy(arg) } else { fmt };
        let m = LogMessage {
            instance: cstr_lossy(instance),
            status: status.into(),
            category: cstr_lossy(category),
            message,
        };
        if let Some(s) = target.sink.lock().unwrap_or_else(|p| p.into_inner()).as_mut() {
            s(&m);
        }
        target.messages.lock().unwrap_or_else(|p| p.into_inner()).push(m);
    });
}

fn variadic_logger() -> fmi2CallbackLogger {
    type Fixed = unsafe extern "C" fn(
        fmi2ComponentEnvironment,
        fmi2String,
        fmi2Status,
        fmi2String,
        fmi2String,
        *const libc::c_char,
    );
    type Variadic = unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
    #[cfg(not(all(target_os = "linux", any(target_arch = "x86_64", target_arch = "aarch64"))))]
    compile_error!("the import logger relies on the linux64 variadic calling convention");
    // SAFETY: see the module documentation: on the targeted calling
    // conventions a variadic call passes its first extra pointer argument
    // where this non-variadic function reads its sixth parameter.
    Some(unsafe { std::mem::transmute::<Fixed, Variadic>(logger_callback as Fixed) })
}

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

// ---------------------------------------------------------------------------
// .fmu archives and modelDescription.xml
// ---------------------------------------------------------------------------

/// `CoSimulation` element.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CoSimulation {
    /// `modelIdentifier`: name of the shared library.
    pub model_identifier: String,
    /// Every other attribute, as written (e.g. `canGetAndSetFMUstate` → `true`).
    pub flags: Vec<(String, String)>,
}

impl CoSimulation {
    /// A boolean capability (absent means false).
    pub fn flag(&self, name: &str) -> bool {
        self.flags.iter().any(|(k, v)| k == name && (v == "true" || v == "1"))
    }
}

/// A `ScalarVariable`.
#[derive(Debug, Clone, PartialEq)]
pub struct ScalarVariable {
    /// `name`.
    pub name: String,
    /// `valueReference`.
    pub vr: u32,
    /// Type element (`Enumeration` reads as Integer).
    pub ty: VarType,
    /// `causality` (default local).
    pub causality: Causality,
    /// `variability` (default continuous).
    pub variability: Variability,
    /// `initial`, if written.
    pub initial: Option<Initial>,
    /// `start` as written.
    pub start: Option<String>,
    /// `unit`.
    pub unit: Option<String>,
    /// `min` as written.
    pub min: Option<String>,
    /// `max` as written.
    pub max: Option<String>,
    /// `description`.
    pub description: String,
}

/// The parts of `modelDescription.xml` a master needs.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ModelDescription {
    /// `fmiVersion`.
    pub fmi_version: String,
    /// `modelName`.
    pub model_name: String,
    /// `guid`.
    pub guid: String,
    /// `description`.
    pub description: String,
    /// `generationTool`.
    pub generation_tool: String,
    /// `CoSimulation`, if present.
    pub co_simulation: Option<CoSimulation>,
    /// `ModelVariables`, in document order.
    pub variables: Vec<ScalarVariable>,
    /// `ModelStructure/Outputs` indices (1-based).
    pub outputs: Vec<usize>,
    /// `ModelStructure/InitialUnknowns` indices (1-based).
    pub initial_unknowns: Vec<usize>,
    /// `LogCategories` names.
    pub log_categories: Vec<String>,
    /// `UnitDefinitions` names.
    pub units: Vec<String>,
    /// `DefaultExperiment` attributes as written.
    pub default_experiment: Vec<(String, String)>,
}

impl ModelDescription {
    /// The variable called `name`.
    pub fn variable(&self, name: &str) -> Option<&ScalarVariable> {
        self.variables.iter().find(|v| v.name == name)
    }

    /// Value reference of the variable called `name`.
    pub fn vr(&self, name: &str) -> Option<u32> {
        self.variable(name).map(|v| v.vr)
    }

    /// `modelIdentifier` of the CoSimulation element.
    pub fn model_identifier(&self) -> Option<&str> {
        self.co_simulation.as_ref().map(|c| c.model_identifier.as_str())
    }
}

fn parse_causality(s: &str) -> Result<Causality, String> {
    Ok(match s {
        "parameter" => Causality::Parameter,
        "calculatedParameter" => Causality::CalculatedParameter,
        "input" => Causality::Input,
        "output" => Causality::Output,
        "local" => Causality::Local,
        "independent" => Causality::Independent,
        o => return Err(format!("unknown causality \"{o}\"")),
    })
}

fn parse_variability(s: &str) -> Result<Variability, String> {
    Ok(match s {
        "constant" => Variability::Constant,
        "fixed" => Variability::Fixed,
        "tunable" => Variability::Tunable,
        "discrete" => Variability::Discrete,
        "continuous" => Variability::Continuous,
        o => return Err(format!("unknown variability \"{o}\"")),
    })
}

fn parse_initial(s: &str) -> Result<Initial, String> {
    Ok(match s {
        "exact" => Initial::Exact,
        "approx" => Initial::Approx,
        "calculated" => Initial::Calculated,
        o => return Err(format!("unknown initial \"{o}\"")),
    })
}

fn attributes(e: &quick_xml::events::BytesStart<'_>) -> Result<Vec<(String, String)>, ImportError> {
    let mut v = Vec::new();
    for a in e.attributes() {
        let a = a.map_err(|e| ImportError::Xml(e.to_string()))?;
        let key = String::from_utf8_lossy(a.key.as_ref()).into_owned();
        let value = a.unescape_value().map_err(|e| ImportError::Xml(e.to_string()))?.into_owned();
        v.push((key, value));
    }
    Ok(v)
}

fn get<'a>(attrs: &'a [(String, String)], key: &str) -> Option<&'a str> {
    attrs.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
}

/// Parses `modelDescription.xml`.
pub fn parse_model_description(xml: &str) -> Result<ModelDescription, ImportError> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(xml);
    reader.config_mut().trim_text(true);
    let mut md = ModelDescription::default();
    let mut current: Option<ScalarVariable> = None;
    let mut section = String::new();
    let mut seen_root = false;
    let invalid = ImportError::Xml;
    loop {
        let ev =
            reader.read_event().map_err(|e| ImportError::Xml(format!("at byte {}: {e}", reader.buffer_position())))?;
        let (e, empty) = match &ev {
            Event::Start(e) => (e.clone(), false),
            Event::Empty(e) => (e.clone(), true),
            Event::End(e) => {
                match e.name().as_ref() {
                    b"ScalarVariable" => {
                        if let Some(v) = current.take() {
                            md.variables.push(v);
                        }
                    }
                    b"Outputs" | b"InitialUnknowns" | b"Derivatives" => section.clear(),
                    _ => {}
                }
                continue;
            }
            Event::Eof => break,
            _ => continue,
        };
        let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
        let attrs = attributes(&e)?;
        match name.as_str() {
            "fmiModelDescription" => {
                seen_root = true;
                md.fmi_version = get(&attrs, "fmiVersion").unwrap_or_default().to_string();
                md.model_name = get(&attrs, "modelName").unwrap_or_default().to_string();
                md.guid = get(&attrs, "guid").unwrap_or_default().to_string();
                md.description = get(&attrs, "description").unwrap_or_default().to_string();
                md.generation_tool = get(&attrs, "generationTool").unwrap_or_default().to_string();
            }
            "CoSimulation" => {
                let id = get(&attrs, "modelIdentifier")
                    .ok_or_else(|| invalid("CoSimulation without modelIdentifier".into()))?
                    .to_string();
                let flags = attrs.into_iter().filter(|(k, _)| k != "modelIdentifier").collect();
                md.co_simulation = Some(CoSimulation { model_identifier: id, flags });
            }
            "Unit" => md.units.push(get(&attrs, "name").unwrap_or_default().to_string()),
            "Category" => md.log_categories.push(get(&attrs, "name").unwrap_or_default().to_string()),
            "DefaultExperiment" => md.default_experiment = attrs,
            "ScalarVariable" => {
                let vname =
                    get(&attrs, "name").ok_or_else(|| invalid("ScalarVariable without name".into()))?.to_string();
                let vr = get(&attrs, "valueReference")
                    .and_then(|s| s.parse::<u32>().ok())
                    .ok_or_else(|| invalid(format!("{vname}: missing or invalid valueReference")))?;
                let v = ScalarVariable {
                    causality: parse_causality(get(&attrs, "causality").unwrap_or("local"))
                        .map_err(|m| invalid(format!("{vname}: {m}")))?,
                    variability: parse_variability(get(&attrs, "variability").unwrap_or("continuous"))
                        .map_err(|m| invalid(format!("{vname}: {m}")))?,
                    initial: get(&attrs, "initial")
                        .map(parse_initial)
                        .transpose()
                        .map_err(|m| invalid(format!("{vname}: {m}")))?,
                    description: get(&attrs, "description").unwrap_or_default().to_string(),
                    name: vname,
                    vr,
                    ty: VarType::Real,
                    start: None,
                    unit: None,
                    min: None,
                    max: None,
                };
                if empty {
                    return Err(invalid(format!("{}: ScalarVariable without a type element", v.name)));
                }
                current = Some(v);
            }
            "Real" | "Integer" | "Boolean" | "String" | "Enumeration" => {
                if let Some(v) = current.as_mut() {
                    v.ty = match name.as_str() {
                        "Real" => VarType::Real,
                        "Boolean" => VarType::Boolean,
                        "String" => VarType::String,
                        _ => VarType::Integer,
                    };
                    v.start = get(&attrs, "start").map(str::to_string);
                    v.unit = get(&attrs, "unit").map(str::to_string);
                    v.min = get(&attrs, "min").map(str::to_string);
                    v.max = get(&attrs, "max").map(str::to_string);
                }
            }
            "Outputs" | "InitialUnknowns" | "Derivatives" if !empty => section = name.clone(),
            "Unknown" => {
                let i = get(&attrs, "index")
                    .and_then(|s| s.parse::<usize>().ok())
                    .ok_or_else(|| invalid("Unknown without a valid index".into()))?;
                match section.as_str() {
                    "Outputs" => md.outputs.push(i),
                    "InitialUnknowns" => md.initial_unknowns.push(i),
                    _ => {}
                }
            }
            _ => {}
        }
    }
    if !seen_root {
        return Err(invalid("no fmiModelDescription element".into()));
    }
    Ok(md)
}

/// Unpacks a `.fmu` (zip) into `dir`, refusing entries that would land outside it.
pub fn unpack(fmu: &Path, dir: &Path) -> Result<(), ImportError> {
    let archive = |e: String| ImportError::Archive(format!("{}: {e}", fmu.display()));
    let file = std::fs::File::open(fmu).map_err(|e| archive(e.to_string()))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| archive(e.to_string()))?;
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).map_err(|e| archive(e.to_string()))?;
        let Some(rel) = entry.enclosed_name() else {
            return Err(archive(format!("entry {} escapes the archive", entry.name())));
        };
        let out = dir.join(rel);
        if entry.is_dir() {
            std::fs::create_dir_all(&out).map_err(|e| archive(e.to_string()))?;
            continue;
        }
        if let Some(p) = out.parent() {
            std::fs::create_dir_all(p).map_err(|e| archive(e.to_string()))?;
        }
        let mut f = std::fs::File::create(&out).map_err(|e| archive(format!("{}: {e}", out.display())))?;
        std::io::copy(&mut entry, &mut f).map_err(|e| archive(e.to_string()))?;
    }
    Ok(())
}

/// Reads `modelDescription.xml` straight from a `.fmu` without unpacking it.
pub fn read_model_description(fmu: &Path) -> Result<ModelDescription, ImportError> {
    use std::io::Read;
    let archive = |e: String| ImportError::Archive(format!("{}: {e}", fmu.display()));
    let file = std::fs::File::open(fmu).map_err(|e| archive(e.to_string()))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| archive(e.to_string()))?;
    let mut entry = zip.by_name("modelDescription.xml").map_err(|e| archive(e.to_string()))?;
    let mut s = String::new();
    entry.read_to_string(&mut s).map_err(|e| archive(e.to_string()))?;
    parse_model_description(&s)
}

/// An unpacked `.fmu` with its model description.
pub struct ExtractedFmu {
    /// Where it was unpacked.
    pub dir: PathBuf,
    /// Its `modelDescription.xml`.
    pub model_description: ModelDescription,
    remove_on_drop: bool,
}

impl ExtractedFmu {
    /// Unpacks `fmu` into `dir` and reads its model description.
    pub fn open(fmu: &Path, dir: &Path) -> Result<ExtractedFmu, ImportError> {
        unpack(fmu, dir)?;
        let xml = std::fs::read_to_string(dir.join("modelDescription.xml"))
            .map_err(|e| ImportError::Archive(format!("modelDescription.xml: {e}")))?;
        Ok(ExtractedFmu {
            dir: dir.to_path_buf(),
            model_description: parse_model_description(&xml)?,
            remove_on_drop: false,
        })
    }

    /// Unpacks `fmu` into a fresh temporary directory, removed on drop.
    pub fn open_temp(fmu: &Path) -> Result<ExtractedFmu, ImportError> {
        use std::sync::atomic::{AtomicU64, Ordering};
        static N: AtomicU64 = AtomicU64::new(0);
        let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
        let dir = std::env::temp_dir().join(format!(
            "fmu-{}-{}-{nanos}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&dir).map_err(|e| ImportError::Archive(format!("{}: {e}", dir.display())))?;
        let mut f = Self::open(fmu, &dir).inspect_err(|_| {
            let _ = std::fs::remove_dir_all(&dir);
        })?;
        f.remove_on_drop = true;
        Ok(f)
    }

    /// `binaries/linux64/<modelIdentifier>.so`.
    pub fn library_path(&self) -> Result<PathBuf, ImportError> {
        let id = self
            .model_description
            .model_identifier()
            .ok_or_else(|| ImportError::Xml("no CoSimulation element".into()))?;
        Ok(self.dir.join("binaries").join("linux64").join(format!("{id}.so")))
    }

    /// Loads the shared library.
    pub fn load(&self) -> Result<Arc<Library>, ImportError> {
        Library::open(&self.library_path()?)
    }

    /// `file://` URI of the `resources/` folder (for `fmuResourceLocation`).
    pub fn resource_uri(&self) -> String {
        let p = self.dir.join("resources");
        let mut s = String::from("file://");
        for b in p.to_string_lossy().bytes() {
            match b {
                b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'/' | b'-' | b'_' | b'.' | b'~' => s.push(b as char),
                _ => s.push_str(&format!("%{b:02X}")),
            }
        }
        s
    }
}

impl Drop for ExtractedFmu {
    fn drop(&mut self) {
        if self.remove_on_drop {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}
