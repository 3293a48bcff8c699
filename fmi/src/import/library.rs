//! A loaded FMU shared library: `dlopen`, the resolved `fmi2*` functions, `dlclose`.

use super::{types, ImportError};
use std::ffi::{c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::Arc;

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

pub(super) fn cstr_lossy(p: *const libc::c_char) -> String {
    if p.is_null() {
        return String::new();
    }
    // SAFETY: non-NULL C string from the FMU.
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}
