//! The integration tests of `analysis` (the closed loops, the gait search, the experiments, the FMUs against the in-process loops), one module per file, in one binary:
//! `cargo test --release -p analysis --test integration [FILTER]`, e.g. the filter `gait::` for one file.

mod cosim;
mod dependencies;
mod design;
mod experiment;
mod gait;
mod synth;
