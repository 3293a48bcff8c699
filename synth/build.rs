//! Link the system OpenBLAS (Debian `libopenblas-dev`), which provides both BLAS and LAPACK
//! symbols for Clarabel's SDP cones.
fn main() {
    println!("cargo:rustc-link-lib=openblas");
    println!("cargo:rerun-if-changed=build.rs");
}
