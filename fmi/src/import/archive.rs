//! `.fmu` archives: unpacking, reading the model description, an unpacked FMU.

use super::description::{parse_model_description, ModelDescription};
use super::library::Library;
use super::ImportError;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Unpacks a `.fmu` (zip) into `dir`, refusing entries that would land outside it.
pub fn unpack(fmu: &Path, dir: &Path) -> Result<(), ImportError> {
    let archive = |e: String| ImportError::Archive(format!("{}: {e}", fmu.display()));
    let file = std::fs::File::open(fmu).map_err(|e| archive(e.to_string()))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| archive(e.to_string()))?;
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).map_err(|e| archive(e.to_string()))?;
        let Some(rel) = entry.enclosed_name() else {
            return Err(archive(format!("entry {} escapes the archive", entry.name())));
        };
        let out = dir.join(rel);
        if entry.is_dir() {
            std::fs::create_dir_all(&out).map_err(|e| archive(e.to_string()))?;
            continue;
        }
        if let Some(p) = out.parent() {
            std::fs::create_dir_all(p).map_err(|e| archive(e.to_string()))?;
        }
        let mut f = std::fs::File::create(&out).map_err(|e| archive(format!("{}: {e}", out.display())))?;
        std::io::copy(&mut entry, &mut f).map_err(|e| archive(e.to_string()))?;
    }
    Ok(())
}

/// Reads `modelDescription.xml` straight from a `.fmu` without unpacking it.
pub fn read_model_description(fmu: &Path) -> Result<ModelDescription, ImportError> {
    use std::io::Read;
    let archive = |e: String| ImportError::Archive(format!("{}: {e}", fmu.display()));
    let file = std::fs::File::open(fmu).map_err(|e| archive(e.to_string()))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| archive(e.to_string()))?;
    let mut entry = zip.by_name("modelDescription.xml").map_err(|e| archive(e.to_string()))?;
    let mut s = String::new();
    entry.read_to_string(&mut s).map_err(|e| archive(e.to_string()))?;
    parse_model_description(&s)
}

/// An unpacked `.fmu` with its model description.
pub struct ExtractedFmu {
    /// Where it was unpacked.
    pub dir: PathBuf,
    /// Its `modelDescription.xml`.
    pub model_description: ModelDescription,
    remove_on_drop: bool,
}

impl ExtractedFmu {
    /// Unpacks `fmu` into `dir` and reads its model description.
    pub fn open(fmu: &Path, dir: &Path) -> Result<ExtractedFmu, ImportError> {
        unpack(fmu, dir)?;
        let xml = std::fs::read_to_string(dir.join("modelDescription.xml"))
            .map_err(|e| ImportError::Archive(format!("modelDescription.xml: {e}")))?;
        Ok(ExtractedFmu {
            dir: dir.to_path_buf(),
            model_description: parse_model_description(&xml)?,
            remove_on_drop: false,
        })
    }

    /// Unpacks `fmu` into a fresh temporary directory, removed on drop.
    pub fn open_temp(fmu: &Path) -> Result<ExtractedFmu, ImportError> {
        use std::sync::atomic::{AtomicU64, Ordering};
        static N: AtomicU64 = AtomicU64::new(0);
        let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
        let dir = std::env::temp_dir().join(format!(
            "fmu-{}-{}-{nanos}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&dir).map_err(|e| ImportError::Archive(format!("{}: {e}", dir.display())))?;
        let mut f = Self::open(fmu, &dir).inspect_err(|_| {
            let _ = std::fs::remove_dir_all(&dir);
        })?;
        f.remove_on_drop = true;
        Ok(f)
    }

    /// `binaries/linux64/<modelIdentifier>.so`.
    pub fn library_path(&self) -> Result<PathBuf, ImportError> {
        let id = self
            .model_description
            .model_identifier()
            .ok_or_else(|| ImportError::Xml("no CoSimulation element".into()))?;
        Ok(self.dir.join("binaries").join("linux64").join(format!("{id}.so")))
    }

    /// Loads the shared library.
    pub fn load(&self) -> Result<Arc<Library>, ImportError> {
        Library::open(&self.library_path()?)
    }

    /// `file://` URI of the `resources/` folder (for `fmuResourceLocation`).
    pub fn resource_uri(&self) -> String {
        let p = self.dir.join("resources");
        let mut s = String::from("file://");
        for b in p.to_string_lossy().bytes() {
            match b {
                b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'/' | b'-' | b'_' | b'.' | b'~' => s.push(b as char),
                _ => s.push_str(&format!("%{b:02X}")),
            }
        }
        s
    }
}

impl Drop for ExtractedFmu {
    fn drop(&mut self) {
        if self.remove_on_drop {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}
