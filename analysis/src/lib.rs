//! The biped analyses, over the co-simulation engine ([`cosim`]) and the in-process loops of
//! the plant and controller libraries: closed-loop runs and their summary ([`simulate`]), the
//! Poincare return map and its limit cycles ([`poincare`], through the FMUs: [`cosim_map`], in
//! process: [`inprocess`]), the walking gait and its studies ([`gait`]), the zero-order-hold
//! loops of the hybrid controller ([`hybrid_loop`]), the paper's experiments ([`experiment`]),
//! the H-infinity synthesis run ([`synthesis`]) and plots ([`plot`]). The `biped` binary is a
//! thin command layer over this crate.

pub use cosim::built_fmus;
pub mod cosim_map;
pub mod design;
pub mod error;
pub mod experiment;
pub mod fmu_steps;
pub mod gait;
pub mod hybrid_loop;
pub mod inprocess;
pub mod plot;
pub mod poincare;
pub mod simulate;
pub mod synthesis;
pub mod walking;

pub use cosim_map::CoSimMap;
pub use error::StepError;
