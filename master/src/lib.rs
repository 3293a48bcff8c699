//! The biped co-simulation master: loads FMI 2.0 co-simulation FMUs (the
//! plant and a controller), connects them by name, steps them in
//! Gauss-Seidel order with a fixed communication step ([`system::CoSim`]),
//! records and plots the run, and searches limit cycles of the return map
//! ([`system::CoSimMap`], [`poincare`]).

pub mod built_fmus;
pub mod cli;
pub mod csv;
pub mod defaults;
pub mod plot;
pub mod record;
pub mod simulate;
pub mod system;

pub mod poincare;
pub mod inprocess;
pub mod gait;
pub mod hybrid_loop;
pub mod experiment;
pub mod experiment_cmd;
pub mod synth_cmd;

pub use system::{CoSim, CoSimMap, CoSimOptions, Connection, SerializedSnapshot, Snapshot, StepStatus};
