//! `.fmu` archives: unpacking, reading the model description, an unpacked FMU.

use super::description::{parse_model_description, ModelDescription};
use super::library::Library;
use super::ImportError;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The default cap on the bytes an archive may unpack to: 256 MiB (our FMUs unpack to a few MB).
pub const DEFAULT_MAX_UNPACKED: u64 = 256 << 20;

/// An entry larger than this (unpacked) that expands more than [`ZIP_BOMB_RATIO`] times is a zip bomb.
pub const ZIP_BOMB_MIN_SIZE: u64 = 1 << 20;

/// Expansion (unpacked over compressed size) beyond which an entry over [`ZIP_BOMB_MIN_SIZE`] is
/// refused as a zip bomb; deflate reaches about 1000 on runs of one byte, real binaries and XML
/// stay under 30.
pub const ZIP_BOMB_RATIO: u64 = 100;

/// What an archive may unpack to. Someone else chose the FMU: its entries' sizes are checked
/// before anything is written, and the bytes are counted while they are written (a header may
/// lie).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UnpackLimits {
    /// Total unpacked bytes over every entry (default [`DEFAULT_MAX_UNPACKED`]).
    pub max_total: u64,
}

impl Default for UnpackLimits {
    fn default() -> Self {
        UnpackLimits { max_total: DEFAULT_MAX_UNPACKED }
    }
}

fn mib(b: u64) -> String {
    format!("{:.1} MiB", b as f64 / (1u64 << 20) as f64)
}

/// Unpacks a `.fmu` (zip) into `dir` with the default [`UnpackLimits`], refusing entries that would
/// land outside it.
pub fn unpack(fmu: &Path, dir: &Path) -> Result<(), ImportError> {
    unpack_with(fmu, dir, &UnpackLimits::default())
}

/// Unpacks a `.fmu` (zip) into `dir`, refusing entries that would land outside it, an archive
/// that unpacks to more than `limits.max_total` bytes ([`ImportError::TooLarge`]) and an entry
/// that expands more than [`ZIP_BOMB_RATIO`] times or beyond its declared size ([`ImportError::ZipBomb`]).
pub fn unpack_with(fmu: &Path, dir: &Path, limits: &UnpackLimits) -> Result<(), ImportError> {
    use std::io::Read;
    let archive = |e: String| ImportError::Archive(format!("{}: {e}", fmu.display()));
    let file = std::fs::File::open(fmu).map_err(|e| archive(e.to_string()))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| archive(e.to_string()))?;
    let too_large = |total: u64| {
        ImportError::TooLarge(format!(
            "{} unpacks to more than {} (at least {}); the limit is {} (raise it with --max-unpacked-mib)",
            fmu.display(),
            mib(limits.max_total),
            mib(total),
            mib(limits.max_total)
        ))
    };
    // The declared sizes first: nothing is written for an archive that says it is too large.
    let mut declared = 0u64;
    for i in 0..zip.len() {
        let entry = zip.by_index_raw(i).map_err(|e| archive(e.to_string()))?;
        let (size, packed) = (entry.size(), entry.compressed_size());
        if size > ZIP_BOMB_MIN_SIZE && size > ZIP_BOMB_RATIO.saturating_mul(packed) {
            return Err(ImportError::ZipBomb(format!(
                "{}: entry {} expands {}:1 ({} packed to {}); refused (entries over {} may expand at most {ZIP_BOMB_RATIO}:1)",
                fmu.display(),
                entry.name(),
                size / packed.max(1),
                mib(packed),
                mib(size),
                mib(ZIP_BOMB_MIN_SIZE)
            )));
        }
        declared = declared.saturating_add(size);
    }
    if declared > limits.max_total {
        return Err(too_large(declared));
    }
    let mut written = 0u64;
    for i in 0..zip.len() {
        let entry = zip.by_index(i).map_err(|e| archive(e.to_string()))?;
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
        let (name, size) = (entry.name().to_string(), entry.size());
        let mut f = std::fs::File::create(&out).map_err(|e| archive(format!("{}: {e}", out.display())))?;
        // At most one byte beyond the declared size, and beyond the total limit, is read.
        let cap = size.min(limits.max_total - written.min(limits.max_total)) + 1;
        let n = std::io::copy(&mut entry.take(cap), &mut f).map_err(|e| archive(e.to_string()))?;
        if n > size {
            return Err(ImportError::ZipBomb(format!(
                "{}: entry {name} unpacks to more than the {size} bytes its header declares; refused",
                fmu.display()
            )));
        }
        written += n;
        if written > limits.max_total {
            return Err(too_large(written));
        }
    }
    Ok(())
}

/// Reads `modelDescription.xml` straight from a `.fmu` without unpacking it.
pub fn read_model_description(fmu: &Path) -> Result<ModelDescription, ImportError> {
    use std::io::Read;
    let archive = |e: String| ImportError::Archive(format!("{}: {e}", fmu.display()));
    let file = std::fs::File::open(fmu).map_err(|e| archive(e.to_string()))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| archive(e.to_string()))?;
    let entry = zip.by_name("modelDescription.xml").map_err(|e| archive(e.to_string()))?;
    let cap = UnpackLimits::default().max_total;
    let mut s = String::new();
    entry.take(cap + 1).read_to_string(&mut s).map_err(|e| archive(e.to_string()))?;
    if s.len() as u64 > cap {
        return Err(ImportError::TooLarge(format!(
            "{}: modelDescription.xml is larger than {}",
            fmu.display(),
            mib(cap)
        )));
    }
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
    /// Unpacks `fmu` into `dir` (with the default [`UnpackLimits`]) and reads its model description.
    pub fn open(fmu: &Path, dir: &Path) -> Result<ExtractedFmu, ImportError> {
        Self::open_with(fmu, dir, &UnpackLimits::default())
    }

    /// Unpacks `fmu` into `dir` within `limits` and reads its model description.
    pub fn open_with(fmu: &Path, dir: &Path, limits: &UnpackLimits) -> Result<ExtractedFmu, ImportError> {
        unpack_with(fmu, dir, limits)?;
        let xml = std::fs::read_to_string(dir.join("modelDescription.xml"))
            .map_err(|e| ImportError::Archive(format!("modelDescription.xml: {e}")))?;
        Ok(ExtractedFmu {
            dir: dir.to_path_buf(),
            model_description: parse_model_description(&xml)?,
            remove_on_drop: false,
        })
    }

    /// An FMU unpacked before (by [`unpack_with`]) into `dir`: reads its model description and
    /// leaves the folder in place on drop.
    pub fn open_dir(dir: &Path) -> Result<ExtractedFmu, ImportError> {
        let xml = std::fs::read_to_string(dir.join("modelDescription.xml"))
            .map_err(|e| ImportError::Archive(format!("{}/modelDescription.xml: {e}", dir.display())))?;
        Ok(ExtractedFmu {
            dir: dir.to_path_buf(),
            model_description: parse_model_description(&xml)?,
            remove_on_drop: false,
        })
    }

    /// Unpacks `fmu` into a fresh temporary directory, removed on drop (default [`UnpackLimits`]).
    pub fn open_temp(fmu: &Path) -> Result<ExtractedFmu, ImportError> {
        Self::open_temp_with(fmu, &UnpackLimits::default())
    }

    /// Unpacks `fmu` within `limits` into a fresh temporary directory, removed on drop.
    pub fn open_temp_with(fmu: &Path, limits: &UnpackLimits) -> Result<ExtractedFmu, ImportError> {
        use std::sync::atomic::{AtomicU64, Ordering};
        static N: AtomicU64 = AtomicU64::new(0);
        let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
        let dir = std::env::temp_dir().join(format!(
            "fmu-{}-{}-{nanos}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&dir).map_err(|e| ImportError::Archive(format!("{}: {e}", dir.display())))?;
        let mut f = Self::open_with(fmu, &dir, limits).inspect_err(|_| {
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
