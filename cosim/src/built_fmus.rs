//! The project's own FMUs for tests and benchmarks: `target/fmu/<id>.fmu` built once per process by
//! `cargo xtask fmu --all` (the test model too), or the directory `$BIPED_FMU_DIR` if set.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The workspace root (this crate's parent directory).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().expect("workspace root").to_path_buf()
}

/// The directory with the built FMUs, or `None` (the caller skips) when cargo cannot be run.
///
/// # Panics
/// If `cargo xtask fmu` runs and fails.
pub fn fmu_dir() -> Option<&'static Path> {
    static DIR: OnceLock<Option<PathBuf>> = OnceLock::new();
    DIR.get_or_init(|| {
        if let Some(d) = std::env::var_os("BIPED_FMU_DIR") {
            return Some(PathBuf::from(d));
        }
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        match Command::new(&cargo).args(["xtask", "fmu", "--all"]).current_dir(workspace_root()).status() {
            Err(e) => {
                eprintln!(
                    "SKIPPED: cannot run `{cargo} xtask fmu` ({e}); set BIPED_FMU_DIR to a directory with the FMUs"
                );
                None
            }
            Ok(s) => {
                assert!(s.success(), "`cargo xtask fmu` failed ({s})");
                // xtask always writes the FMUs to <root>/target/fmu.
                Some(workspace_root().join("target").join("fmu"))
            }
        }
    })
    .as_deref()
}

/// `<fmu_dir>/<id>.fmu`, or `None` as [`fmu_dir`].
///
/// # Panics
/// If the FMU is missing after the build.
pub fn fmu(id: &str) -> Option<PathBuf> {
    let p = fmu_dir()?.join(format!("{id}.fmu"));
    assert!(p.exists(), "{} missing after the FMU build", p.display());
    Some(p)
}
