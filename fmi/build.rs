//! Wraps `src/entry_points.rs` (plain Rust, read by cbindgen for the C
//! header) into the macro `__fmi2_entry_point_definitions!` that
//! `export_fmu!` expands, so the entry-point signatures exist once.

use std::{env, fs, path::Path};

fn main() {
    let src = Path::new("src/entry_points.rs");
    println!("cargo:rerun-if-changed={}", src.display());
    let text = fs::read_to_string(src).expect("read src/entry_points.rs");
    let out = Path::new(&env::var("OUT_DIR").expect("OUT_DIR")).join("entry_points_macro.rs");
    let wrapped = format!(
        "/// The `#[no_mangle]` FMI 2.0 CS entry points for the type alias `Model` in scope (used by `export_fmu!`).\n\
         #[doc(hidden)]\n#[macro_export]\nmacro_rules! __fmi2_entry_point_definitions {{\n    () => {{\n{text}\n    }};\n}}\n"
    );
    fs::write(out, wrapped).expect("write entry_points_macro.rs");
}
