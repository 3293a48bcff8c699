//! The integration tests of `plant` (dynamics against an independent derivation, impacts, the
//! hybrid automaton, its domains and grazing cases, the multi-contact dynamics), one module per
//! file, in one binary: `cargo test --release -p plant --test integration [FILTER]`.

#![allow(clippy::needless_range_loop, clippy::type_complexity)]

mod common;
// shared with the benchmarks, which use the rest of it
#[allow(dead_code)]
#[path = "../benches/reference_gait.rs"]
mod reference_gait;

mod domains;
mod dynamics;
mod grazing;
mod hybrid;
mod impacts;
mod minimal;
mod multicontact;
