//! Wraps `src/entry_points.rs` and `src/entry_points_me.rs` (plain Rust, read
//! by cbindgen for the C header) into the macros
//! `__fmi2_entry_point_definitions!` and `__fmi2_me_entry_point_definitions!`
//! that `export_fmu!` expands, so the entry-point signatures exist once.

use std::{env, fs, path::Path};

fn main() {
    for (file, what, name, out) in [
        ("src/entry_points.rs", "CS", "__fmi2_entry_point_definitions", "entry_points_macro.rs"),
        ("src/entry_points_me.rs", "ME", "__fmi2_me_entry_point_definitions", "entry_points_me_macro.rs"),
    ] {
        let src = Path::new(file);
        println!("cargo:rerun-if-changed={}", src.display());
        let text = fs::read_to_string(src).unwrap_or_else(|e| panic!("read {file}: {e}"));
        let out = Path::new(&env::var("OUT_DIR").expect("OUT_DIR")).join(out);
        let wrapped = format!(
            "/// The `#[no_mangle]` FMI 2.0 {what} entry points for the type alias `Model` in scope (used by `export_fmu!`).\n\
             #[doc(hidden)]\n#[macro_export]\nmacro_rules! {name} {{\n    () => {{\n{text}\n    }};\n}}\n"
        );
        fs::write(&out, wrapped).unwrap_or_else(|e| panic!("write {}: {e}", out.display()));
    }
}
