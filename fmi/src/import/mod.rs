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

mod archive;
mod description;
mod instance;
mod library;
mod logger;
pub mod types;

pub use archive::{
    read_model_description, unpack, unpack_with, ExtractedFmu, UnpackLimits, DEFAULT_MAX_UNPACKED, ZIP_BOMB_MIN_SIZE,
    ZIP_BOMB_RATIO,
};
pub use description::{parse_model_description, CoSimulation, ModelDescription, ScalarVariable, Unknown};
pub use instance::{FmuState, Instance};
pub use library::{Functions, Library, FUNCTION_NAMES, NODELETE_ENV};
pub use logger::LogMessage;

use crate::abi::*;
use std::fmt;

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
    /// The archive unpacks to more than the limit ([`UnpackLimits::max_total`]).
    TooLarge(String),
    /// An entry expands far more than real files do, or beyond its declared size.
    ZipBomb(String),
}

impl fmt::Display for ImportError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ImportError::Load(m) => write!(f, "cannot load the FMU library: {m}"),
            ImportError::Symbol(m) => write!(f, "the FMU library lacks {m}"),
            ImportError::Instantiate(m) => write!(f, "fmi2Instantiate failed: {m}"),
            ImportError::Archive(m) => write!(f, "cannot unpack the FMU: {m}"),
            ImportError::Xml(m) => write!(f, "invalid modelDescription.xml: {m}"),
            ImportError::TooLarge(m) => write!(f, "refusing to unpack the FMU: {m}"),
            ImportError::ZipBomb(m) => write!(f, "refusing to unpack the FMU, a zip bomb: {m}"),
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
