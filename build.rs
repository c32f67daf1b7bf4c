//! The build's identity, `ADCS_MC_BUILD_ID`: a 64-bit FNV-1a hash of everything that
//! decides a campaign's numbers (the tokens of the sources that compute results, the data
//! they embed, `Cargo.toml`'s settings, the locked dependency versions, the compiler, the
//! target and the compiler flags), so that `--resume` and `merge` refuse to mix tables of
//! two builds that share a version number. Which files, and how a source enters it
//! (comments and formatting do not), is src/build_identity.rs, which the library's tests
//! check; docs/interruption.md says why.

#[allow(dead_code)]
#[path = "src/build_identity.rs"]
mod build_identity;

use build_identity::{EXCLUDED, EXCLUDED_DATA, Fnv, excluded_uses, files, manifest_lines};
use std::path::{Path, PathBuf};

fn main() {
    let mut sources = Vec::new();
    files(Path::new("src"), &EXCLUDED, &mut sources).expect("read src/");
    let mut data = Vec::new();
    files(Path::new("data"), &EXCLUDED_DATA, &mut data).expect("read data/");
    let mut h = Fnv::default();
    for p in &sources {
        let bytes = std::fs::read(p).unwrap_or_default();
        h.eat(p.to_string_lossy().as_bytes());
        if p.extension().is_some_and(|e| e == "rs") {
            // Code that computes results must be hashed: a hashed file may not call into
            // an excluded one.
            let uses = excluded_uses(&String::from_utf8_lossy(&bytes));
            assert!(
                uses.is_empty(),
                "{} uses {} ({}), which the build identity leaves out as unable to change results; hash it (src/build_identity.rs: EXCLUDED) or move the code",
                p.display(),
                uses.join(", "),
                EXCLUDED.join(", ")
            );
            h.eat_rust(&bytes);
        } else {
            h.eat(&bytes);
        }
    }
    for p in data.iter().chain(&[PathBuf::from("Cargo.lock")]) {
        h.eat(p.to_string_lossy().as_bytes());
        h.eat(&std::fs::read(p).unwrap_or_default());
    }
    h.eat(b"Cargo.toml");
    h.eat(manifest_lines(&std::fs::read_to_string("Cargo.toml").unwrap_or_default()).as_bytes());
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let version = std::process::Command::new(rustc)
        .arg("-vV")
        .output()
        .map(|o| o.stdout)
        .unwrap_or_default();
    h.eat(&version);
    for var in ["TARGET", "CARGO_ENCODED_RUSTFLAGS"] {
        h.eat(std::env::var(var).unwrap_or_default().as_bytes());
    }
    println!("cargo:rustc-env=ADCS_MC_BUILD_ID={:016x}", h.0);
    for p in ["src", "data", "Cargo.lock", "Cargo.toml"] {
        println!("cargo:rerun-if-changed={p}");
    }
    println!("cargo:rerun-if-env-changed=RUSTFLAGS");
}
