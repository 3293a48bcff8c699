//! FMI 2.0 Co-Simulation, both sides of the C ABI.
//!
//! The export side: a model implements [`model::CoSimModel`] over a
//! [`vars::VariableTable`]; [`export_fmu!`] in a thin cdylib crate turns it
//! into every `fmi2*` entry point around the call-sequence state machine of
//! [`instance`]. This crate is the only place of the project with `unsafe`
//! and `extern "C"`.

pub mod model;
pub mod serial;
pub mod vars;
