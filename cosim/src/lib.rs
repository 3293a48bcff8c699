//! The co-simulation engine: loads FMI 2.0 co-simulation FMUs (a plant and, optionally, a
//! controller), connects every output of one to the input of the same name of the other, steps
//! them in Gauss-Seidel order with a fixed communication step ([`CoSim`]), saves and restores
//! their states ([`Snapshot`]), lets the master drive the plant's unconnected inputs
//! ([`ExternalInputs`]), records the outputs ([`Recording`]) and writes them as CSV
//! ([`write_csv`]).
//!
//! It depends on the FMI layer alone and knows nothing about bipeds: what it must know about a
//! particular plant (the outputs that signal an event, the parameters that hold the initial
//! state) comes in through [`CoSimOptions`].

pub mod built_fmus;
mod cosim;
mod csv;
mod error;
mod inputs;
mod links;
mod member;
mod record;
mod snapshot;

pub use crate::cosim::{CoSim, CoSimOptions, Connection, Side, StepStatus};
pub use crate::csv::write_csv;
pub use crate::error::{CosimError, Result};
pub use crate::inputs::ExternalInputs;
pub use crate::member::{model_identifier, model_identifier_and_names};
pub use crate::record::Recording;
pub use crate::snapshot::{SerializedSnapshot, Snapshot};
pub use fmi::import::{UnpackLimits, DEFAULT_MAX_UNPACKED};
