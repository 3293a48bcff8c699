//! CSV output of a [`Recording`].

use crate::error::{CosimError, Result};
use crate::record::Recording;
use std::io::Write;
use std::path::Path;

/// Writes the header row of names and one row per communication point
/// (shortest round-trip formatting of the numbers; Integers and Booleans as
/// integers).
pub fn write_csv(path: &Path, rec: &Recording) -> Result<()> {
    let io = |e: std::io::Error| CosimError::Io { path: path.to_path_buf(), message: e.to_string() };
    let f = std::fs::File::create(path).map_err(io)?;
    let mut w = std::io::BufWriter::new(f);
    writeln!(w, "{}", rec.names.join(",")).map_err(io)?;
    for i in 0..rec.rows() {
        let mut first = true;
        for x in rec.row(i) {
            if !first {
                w.write_all(b",").map_err(io)?;
            }
            first = false;
            write!(w, "{x}").map_err(io)?;
        }
        w.write_all(b"\n").map_err(io)?;
    }
    w.flush().map_err(io)
}
