//! FMI 2.0 Co-Simulation (and Model Exchange, export side), both sides of the C ABI.
//!
//! The export side: a model implements [`model::CoSimModel`] over a
//! [`vars::VariableTable`]; [`export_fmu!`] in a thin cdylib crate turns it
//! into every `fmi2*` entry point around the call-sequence state machine of
//! [`instance`]. [`xml`] and [`docs`] generate `modelDescription.xml` and the
//! documentation page from the same table. The import side ([`import`])
//! loads an FMU's shared library for Rust masters and tests. This crate is
//! the only place of the project with `unsafe` and `extern "C"`.

// The FMI names (`fmi2OK`, ...) are matched on as constants.
#![allow(non_upper_case_globals)]

// `::fmi::...` paths of `entry_points.rs` also resolve inside this crate.
extern crate self as fmi;

pub mod abi;
pub mod docs;
pub mod export;
pub mod export_me;
pub mod import;
pub mod instance;
pub mod logging;
pub mod model;
pub mod serial;
pub mod snapshot;
pub mod vars;
pub mod xml;
