//! The integration tests of `fmi` (the layer in safe Rust, its Model Exchange side, the importer's
//! archive limits, the committed C header), one module per file, in one binary:
//! `cargo test --release -p fmi --test integration [FILTER]`, e.g. the filter `archive::` for one file.

mod archive;
mod header;
mod layer;
mod model_exchange;
