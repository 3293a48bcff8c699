//! FMUs unpacked once into a folder keyed by their content: `DIR/<SHA-256 of the archive>/`, shared by every process that uses `DIR` (the runs of a dask worker's chunks), so that an archive is unpacked once per worker rather than once per run or per chunk.
//!
//! A folder is unpacked under a temporary name and renamed into place, so a folder under its
//! hash is complete; two processes that unpack the same archive at once both succeed, one
//! rename wins and the other's copy is removed. The unpacking is the importer's
//! ([`fmi::import::unpack_with`]), with its size cap and zip-bomb check.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use fmi::import::{unpack_with, UnpackLimits};
use sha2::{Digest, Sha256};

/// The SHA-256 of the file at `path`, in lowercase hex.
pub fn content_hash(path: &Path) -> Result<String, String> {
    let err = |e: std::io::Error| format!("{}: {e}", path.display());
    let mut f = std::fs::File::open(path).map_err(err)?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf).map_err(err)?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// The folder `cache/<content hash of fmu>/` holding `fmu` unpacked (within `limits`), unpacked
/// there now if it is not yet.
pub fn unpacked(fmu: &Path, cache: &Path, limits: &UnpackLimits) -> Result<PathBuf, String> {
    let dir = cache.join(content_hash(fmu)?);
    if dir.join("modelDescription.xml").is_file() {
        return Ok(dir);
    }
    static N: AtomicU64 = AtomicU64::new(0);
    std::fs::create_dir_all(cache).map_err(|e| format!("{}: {e}", cache.display()))?;
    let name = dir.file_name().expect("a hash").to_string_lossy().into_owned();
    let part = cache.join(format!(".{name}.{}.{}", std::process::id(), N.fetch_add(1, Ordering::Relaxed)));
    std::fs::create_dir_all(&part).map_err(|e| format!("{}: {e}", part.display()))?;
    let done = unpack_with(fmu, &part, limits).map_err(|e| e.to_string()).and_then(|()| {
        match std::fs::rename(&part, &dir) {
            Ok(()) => Ok(()),
            // another process renamed its copy into place first
            Err(_) if dir.join("modelDescription.xml").is_file() => Ok(()),
            Err(e) => Err(format!("{}: {e}", dir.display())),
        }
    });
    let _ = std::fs::remove_dir_all(&part);
    done.map(|()| dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fmu_with(dir: &Path, name: &str, xml: &str) -> PathBuf {
        let path = dir.join(name);
        let mut z = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
        z.start_file("modelDescription.xml", zip::write::SimpleFileOptions::default()).unwrap();
        std::io::Write::write_all(&mut z, xml.as_bytes()).unwrap();
        z.finish().unwrap();
        path
    }

    #[test]
    fn an_archive_is_unpacked_once_under_its_content_hash() {
        let d = std::env::temp_dir().join(format!("fmu-cache-test-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let a = fmu_with(&d, "a.fmu", "<a/>");
        let b = fmu_with(&d, "b.fmu", "<a/>");
        let c = fmu_with(&d, "c.fmu", "<c/>");
        let cache = d.join("cache");
        let limits = UnpackLimits::default();
        let ua = unpacked(&a, &cache, &limits).unwrap();
        assert_eq!(ua, cache.join(content_hash(&a).unwrap()));
        assert_eq!(std::fs::read_to_string(ua.join("modelDescription.xml")).unwrap(), "<a/>");
        // same bytes under another name: the same folder, not unpacked again
        std::fs::write(ua.join("marker"), "kept").unwrap();
        let ub = unpacked(&b, &cache, &limits).unwrap();
        assert_eq!(ub, ua);
        assert!(ub.join("marker").exists());
        // other bytes: another folder
        assert_ne!(unpacked(&c, &cache, &limits).unwrap(), ua);
        // no temporary folders left behind
        assert_eq!(std::fs::read_dir(&cache).unwrap().count(), 2);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
