//! The importer refuses archives that unpack beyond the size limit, and zip bombs, before it
//! writes their contents; an archive within a raised limit unpacks.

use std::io::Write;
use std::path::{Path, PathBuf};

use fmi::import::{unpack, unpack_with, ImportError, UnpackLimits};
use zip::write::SimpleFileOptions;

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fmi-archive-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// An archive with one deflated entry `name` holding `data`.
fn archive(dir: &Path, name: &str, data: &[u8]) -> PathBuf {
    let path = dir.join("a.fmu");
    let mut z = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    z.start_file(name, SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated)).unwrap();
    z.write_all(data).unwrap();
    z.finish().unwrap();
    path
}

/// Bytes that do not compress (a xorshift sequence).
fn noise(n: usize) -> Vec<u8> {
    let mut x = 0x9e3779b97f4a7c15u64;
    (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 24) as u8
        })
        .collect()
}

#[test]
fn a_zip_bomb_is_refused_before_anything_is_written() {
    let d = temp("bomb");
    let fmu = archive(&d, "resources/zeros.bin", &vec![0u8; 16 << 20]);
    assert!(std::fs::metadata(&fmu).unwrap().len() < 100_000);
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let e = unpack(&fmu, &out).unwrap_err();
    assert!(matches!(e, ImportError::ZipBomb(_)), "{e}");
    let m = e.to_string();
    assert!(m.contains("zip bomb") && m.contains("resources/zeros.bin") && m.contains("16.0 MiB"), "{m}");
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0);
    // a raised size limit does not let it through
    let big = UnpackLimits { max_total: 1 << 30 };
    assert!(matches!(unpack_with(&fmu, &out, &big), Err(ImportError::ZipBomb(_))));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_unpacked_size_is_capped_and_the_cap_can_be_raised() {
    let d = temp("cap");
    let data = noise(3 << 20);
    let fmu = archive(&d, "binaries/linux64/big.so", &data);
    let out = d.join("out");
    let small = UnpackLimits { max_total: 2 << 20 };
    let e = unpack_with(&fmu, &out, &small).unwrap_err();
    assert!(matches!(e, ImportError::TooLarge(_)), "{e}");
    assert!(e.to_string().contains("the limit is 2.0 MiB (raise it with --max-unpacked-mib)"), "{e}");
    assert!(!out.join("binaries/linux64/big.so").exists());
    unpack_with(&fmu, &out, &UnpackLimits { max_total: 4 << 20 }).unwrap();
    assert_eq!(std::fs::read(out.join("binaries/linux64/big.so")).unwrap(), data);
    // the default limit (256 MiB) takes it
    unpack(&fmu, &d.join("default")).unwrap();
    let _ = std::fs::remove_dir_all(&d);
}
