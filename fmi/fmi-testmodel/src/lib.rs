//! A damped oscillator exported as an FMU, to test the `fmi` layer through
//! the real C ABI (`tests/abi.rs`, `tests/c/run.sh`). The model itself is in
//! `oscillator.rs`, which `fmi`'s own unit tests include by path.

mod oscillator;

pub use oscillator::{Oscillator, VR};

fmi::export_fmu!(Oscillator);
