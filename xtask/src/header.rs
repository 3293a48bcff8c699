//! Generation of `include/fmi2_biped.h` with cbindgen from the real
//! exported signatures (`fmi/src/entry_points.rs`) and the ABI types
//! (`fmi/src/abi.rs`), configured by `fmi/cbindgen.toml`.
//!
//! Shared by `cargo xtask header` and the sync test `fmi/tests/header.rs`
//! (which includes this file by path), so both generate the same text.

use std::path::{Path, PathBuf};

/// Path of the committed header below the workspace root.
pub const HEADER: &str = "include/fmi2_biped.h";

/// The header text, generated in memory.
pub fn generate(root: &Path) -> Result<String, String> {
    let fmi: PathBuf = root.join("fmi");
    let config =
        cbindgen::Config::from_file(fmi.join("cbindgen.toml")).map_err(|e| format!("fmi/cbindgen.toml: {e}"))?;
    let bindings = cbindgen::Builder::new()
        .with_config(config)
        .with_src(fmi.join("src/abi.rs"))
        .with_src(fmi.join("src/entry_points.rs"))
        .with_src(fmi.join("src/entry_points_me.rs"))
        .generate()
        .map_err(|e| format!("cbindgen: {e}"))?;
    let mut out = Vec::new();
    bindings.write(&mut out);
    String::from_utf8(out).map_err(|e| format!("cbindgen wrote non-UTF-8: {e}"))
}
