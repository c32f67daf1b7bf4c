//! Golden values: the shipped campaigns and `sim` give the same table values, reports and
//! time history, bit for bit, as the digests stored in `tests/data/golden/`.
//!
//! What is compared, per shipped campaign (`campaigns/*.json`, run with `--threads 2`):
//! every column of `runs.parquet` and `summary.parquet` (its name, its place and a SHA-256
//! of its values: f64 by their bits, other types by polars' value text), `robustness.md`
//! (its one line of wall time, thread count and machine masked), `fit.json` (its bytes,
//! when the campaign fits a curve), `comparison.parquet` (every column, when the campaign
//! is paired) and the SVG figures of
//! `adcs-mc report`; for the built-in reference `sim`: every field of the outcome JSON but its wall time,
//! every history column and the SVG figures of `adcs-mc plot`.
//!
//! A refactor must leave all of it unchanged. An on-purpose change (a new column, a new
//! outcome field, a changed figure) regenerates the files with
//! `ADCS_MC_UPDATE_GOLDEN=1 cargo test --test golden_values`, and its commit says which
//! entries changed and why; `git diff tests/data/golden` shows them.

use polars::prelude::*;
use serde_json::{Map, Value, json};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The binary under test: this build's, or the one `ADCS_MC_GOLDEN_BIN` names (`.ci/run`
/// points it at the release build, which runs the 1 224 runs about ten times faster and is
/// the build users run; both must give the same values bit for bit).
fn bin() -> Command {
    match std::env::var_os("ADCS_MC_GOLDEN_BIN") {
        Some(b) => Command::new(b),
        None => Command::new(env!("CARGO_BIN_EXE_adcs-mc")),
    }
}

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn tmp(name: &str) -> PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("adcs-mc-golden-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs the binary in the checkout's root, so that relative paths name its files.
fn run_ok(args: &[&str]) -> Vec<u8> {
    let o = bin()
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .expect("spawn adcs-mc");
    assert!(
        o.status.success(),
        "adcs-mc {}: exit {:?}\n{}",
        args.join(" "),
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    o.stdout
}

fn hex(bytes: &[u8]) -> String {
    Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Per column, in the file's order: `{"columns": [names], "values": {name: digest}}`.
fn table_digests(path: &Path) -> Value {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let df = ParquetReader::new(file)
        .finish()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut names = Vec::new();
    let mut values = Map::new();
    for c in df.columns() {
        let s = c.as_materialized_series();
        let mut h = Sha256::new();
        h.update(format!("{}\0", s.dtype()).as_bytes());
        for v in s.iter() {
            match v {
                AnyValue::Float64(x) => h.update(x.to_bits().to_le_bytes()),
                other => h.update(format!("{other:?}").as_bytes()),
            }
            h.update([0u8]);
        }
        let d: String = h.finalize().iter().map(|b| format!("{b:02x}")).collect();
        names.push(Value::from(c.name().as_str()));
        values.insert(c.name().to_string(), Value::from(d));
    }
    json!({ "rows": df.height(), "columns": names, "values": values })
}

/// `robustness.md` without what differs from run to run or build to build: the wall
/// time, thread count and machine (the part of the campaign line after "on N
/// thread(s)") and the build id (`(build 0123456789abcdef)`, a hash of the sources,
/// which every change of code moves whether or not it changes a number).
fn robustness_digest(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap();
    let masked: Vec<String> = text
        .lines()
        .map(|l| match l.find(" thread(s) in ") {
            Some(i) => {
                let head = mask_build_id(&l[..i]);
                let cut = head.rfind(" on ").expect("' on N thread(s)'");
                format!("{} on [threads, time, machine masked]", &head[..cut])
            }
            None => mask_build_id(l),
        })
        .collect();
    Value::from(hex(masked.join("\n").as_bytes()))
}

/// `(build ` followed by 16 hex digits and `)` becomes `(build [masked])`.
fn mask_build_id(line: &str) -> String {
    let mut out = String::new();
    let mut rest = line;
    while let Some(i) = rest.find("(build ") {
        let (head, tail) = rest.split_at(i + "(build ".len());
        out.push_str(head);
        let id = &tail[..tail.len().min(17)];
        if id.len() == 17 && id.ends_with(')') && id[..16].bytes().all(|b| b.is_ascii_hexdigit()) {
            out.push_str("[masked])");
            rest = &tail[17..];
        } else {
            rest = tail;
        }
    }
    out.push_str(rest);
    out
}

/// Every `.svg` of a folder, by file name.
fn svg_digests(dir: &Path) -> Value {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "svg"))
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no SVG figure in {}", dir.display());
    let mut m = Map::new();
    for f in files {
        let name = f.file_name().unwrap().to_string_lossy().to_string();
        m.insert(name, Value::from(hex(&std::fs::read(&f).unwrap())));
    }
    Value::Object(m)
}

/// Every leaf of `want` and `got` that differs, as `path: want -> got` lines.
fn differences(path: &str, want: &Value, got: &Value, out: &mut Vec<String>) {
    match (want, got) {
        (Value::Object(a), Value::Object(b)) => {
            for (k, va) in a {
                let p = format!("{path}/{k}");
                match b.get(k) {
                    Some(vb) => differences(&p, va, vb, out),
                    None => out.push(format!("{p}: missing now (was {va})")),
                }
            }
            for k in b.keys().filter(|k| !a.contains_key(*k)) {
                out.push(format!("{path}/{k}: new (not in the stored digests)"));
            }
        }
        _ if want != got => out.push(format!("{path}: {want} -> {got}")),
        _ => {}
    }
}

/// Compares `got` with `tests/data/golden/NAME.json`, or writes it there when
/// `ADCS_MC_UPDATE_GOLDEN=1`.
fn check(name: &str, got: Value) {
    let path = repo(&format!("tests/data/golden/{name}.json"));
    if std::env::var("ADCS_MC_UPDATE_GOLDEN").as_deref() == Ok("1") {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        let text = serde_json::to_string_pretty(&got).unwrap() + "\n";
        std::fs::write(&path, text).unwrap();
        eprintln!("updated {}", path.display());
        return;
    }
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; generate it with ADCS_MC_UPDATE_GOLDEN=1",
            path.display()
        )
    });
    let want: Value = serde_json::from_str(&text).unwrap();
    let mut diffs = Vec::new();
    differences(name, &want, &got, &mut diffs);
    assert!(
        diffs.is_empty(),
        "{} value(s) differ from {} (an on-purpose change regenerates it with \
         ADCS_MC_UPDATE_GOLDEN=1 and says why in its commit):\n{}",
        diffs.len(),
        path.display(),
        diffs.join("\n")
    );
}

fn campaign(name: &str) {
    campaign_then(name, |_| {});
}

/// [`campaign`], then `then` on the output directory before it is removed.
fn campaign_then(name: &str, then: impl FnOnce(&Path)) {
    let dir = tmp(name);
    let out = dir.join("out");
    // By its path relative to the checkout, as a user names it: robustness.md quotes it,
    // and the digest must not depend on where the repository lies.
    let file = format!("campaigns/{name}.json");
    run_ok(&[
        "run",
        &file,
        "--out",
        out.to_str().unwrap(),
        "--threads",
        "2",
    ]);
    run_ok(&["report", out.to_str().unwrap(), "--format", "svg"]);
    let mut got = json!({
        "runs.parquet": table_digests(&out.join("runs.parquet")),
        "summary.parquet": table_digests(&out.join("summary.parquet")),
        "robustness.md": robustness_digest(&out.join("robustness.md")),
        "fit.json": std::fs::read(out.join("fit.json")).map_or(Value::Null, |b| hex(&b).into()),
        "report figures": svg_digests(&out.join("report")),
    });
    // A paired campaign's comparison (the key only where there is one).
    let cmp = out.join("comparison.parquet");
    if cmp.is_file() {
        got["comparison.parquet"] = table_digests(&cmp);
    }
    check(name, got);
    then(&out);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn ci_gate_values_unchanged() {
    campaign("ci_gate");
}

#[test]
fn detumble_rates_values_unchanged() {
    campaign("detumble_rates");
}

#[test]
fn sun_tracking_values_unchanged() {
    campaign("sun_tracking");
}

#[test]
fn mission_values_unchanged() {
    campaign("mission");
}

/// The shipped comparison of detumbling laws, and on it what pairing buys: for every
/// design, the paired interval of its pass-rate difference from the baseline, pooled over
/// the rates, is narrower than the interval the same counts would get as two independent
/// samples (the designs' outcomes on a common case are positively correlated).
#[test]
fn detumble_laws_values_unchanged_and_pairing_narrows_the_intervals() {
    campaign_then("detumble_laws", |out| {
        let p = out.join("comparison.parquet");
        let df = ParquetReader::new(std::fs::File::open(&p).unwrap())
            .finish()
            .unwrap();
        let col = |n: &str| -> Vec<Option<f64>> {
            let s = df.column(n).unwrap().as_materialized_series().clone();
            s.f64().unwrap().iter().collect()
        };
        let (rate, lo, hi, ulo, uhi) = (
            col("initial_rate_deg_s"),
            col("difference_ci_low"),
            col("difference_ci_high"),
            col("unpaired_ci_low"),
            col("unpaired_ci_high"),
        );
        let mut pooled = 0;
        for i in (0..df.height()).filter(|i| rate[*i].is_none()) {
            let paired = hi[i].unwrap() - lo[i].unwrap();
            let unpaired = uhi[i].unwrap() - ulo[i].unwrap();
            assert!(
                paired < unpaired,
                "row {i}: paired width {paired} >= unpaired {unpaired}"
            );
            pooled += 1;
        }
        assert_eq!(pooled, 6, "one pooled row per design but the baseline");
    });
}

/// The README's first command: the built-in reference scenario, its outcome and history.
#[test]
fn reference_sim_values_unchanged() {
    let dir = tmp("sim");
    let traj = dir.join("reference.parquet");
    let stdout = run_ok(&["sim", "--out", traj.to_str().unwrap()]);
    let mut outcome: Value = serde_json::from_slice(&stdout).expect("sim prints one JSON object");
    // The one field that is not a result.
    outcome
        .as_object_mut()
        .expect("an object")
        .remove("wall_time_s")
        .expect("sim reports its wall time");
    let figs = dir.join("figures");
    run_ok(&[
        "plot",
        traj.to_str().unwrap(),
        "--out",
        figs.to_str().unwrap(),
        "--format",
        "svg",
    ]);
    let got = json!({
        "outcome": outcome,
        "history": table_digests(&traj),
        "figures": svg_digests(&figs),
    });
    check("sim", got);
    let _ = std::fs::remove_dir_all(&dir);
}
