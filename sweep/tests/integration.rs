//! The integration tests of `sweep` (sweeps that run, specs that are refused), one module per
//! file, in one binary: `cargo test --release -p sweep --test integration [FILTER]`, e.g. the
//! filter `spec_errors::` for one file.

mod runs;
mod spec_errors;
