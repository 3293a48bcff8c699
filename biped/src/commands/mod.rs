//! One module per `biped` subcommand: its options and its report.

pub mod experiment;
pub mod gait_design;
pub mod limit_cycle;
pub mod simulate;
pub mod sweep;
pub mod synth;
