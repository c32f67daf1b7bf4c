//! The build's identity, `ADCS_MC_BUILD_ID`: a 64-bit FNV-1a hash of everything that
//! decides a campaign's numbers (the sources that compute results, the embedded IGRF
//! coefficients, the locked dependency versions and the compiler), so that `--resume` and
//! `merge` refuse to mix tables of two builds that share a version number. The report
//! renderer and the command line do not change a table and are left out.

use std::path::{Path, PathBuf};

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .expect("read source dir")
        .map(|e| e.expect("dir entry").path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            if p != Path::new("src/report") {
                files(&p, out);
            }
        } else if p != Path::new("src/main.rs") && p != Path::new("src/cli.rs") {
            out.push(p);
        }
    }
}

fn main() {
    let mut inputs = Vec::new();
    files(Path::new("src"), &mut inputs);
    inputs.extend(["data/IGRF13.shc", "data/IGRF14.shc", "Cargo.lock"].map(PathBuf::from));
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |bytes: &[u8]| {
        for b in bytes {
            h ^= u64::from(*b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        h ^= 0xff;
        h = h.wrapping_mul(0x0100_0000_01b3);
    };
    for p in &inputs {
        eat(p.to_string_lossy().as_bytes());
        eat(&std::fs::read(p).unwrap_or_default());
    }
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let version = std::process::Command::new(rustc)
        .arg("-vV")
        .output()
        .map(|o| o.stdout)
        .unwrap_or_default();
    eat(&version);
    eat(std::env::var("TARGET").unwrap_or_default().as_bytes());
    println!("cargo:rustc-env=ADCS_MC_BUILD_ID={h:016x}");
    for p in ["src", "data", "Cargo.lock"] {
        println!("cargo:rerun-if-changed={p}");
    }
}
