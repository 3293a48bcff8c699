//! The integration tests of `synth` (the LMI formulations, the LTI and LPV syntheses, Lyapunov checks, scaling), one module per file, in one binary:
//! `cargo test --release -p synth --test integration [FILTER]`, e.g. the filter `gait::` for one file.

mod formulations;
mod hinf_lpv;
mod hinf_lti;
mod lyapunov;
mod scale;
