//! `include/fmi2_biped.h` is what cbindgen generates from the exported
//! signatures today (regenerate with `cargo xtask header`).

#[path = "../../xtask/src/header.rs"]
mod generator;

#[test]
fn committed_header_matches_the_entry_points() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let fresh = generator::generate(root).expect("generate the header");
    let committed = std::fs::read_to_string(root.join(generator::HEADER)).expect("read include/fmi2_biped.h");
    assert!(fresh == committed, "include/fmi2_biped.h is out of date: run `cargo xtask header`");
    for f in fmi::import::FUNCTION_NAMES {
        assert!(fresh.contains(&format!(" {f}(")), "{f} missing from the header");
    }
}
