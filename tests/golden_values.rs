//! Golden values: the shipped campaigns and `sim` give the same table values, reports and
//! time history, bit for bit, as those stored in `tests/data/golden/` (tests/README.md).
//!
//! What is compared, for the shipped campaigns `ci_gate`, `detumble_rates`, `sun_tracking`,
//! `mission` and `detumble_laws` (`campaigns/<campaign>.json`, run with `--threads 2`), with
//! the stored copy in `tests/data/golden/<campaign>/`: every value of `runs.parquet`,
//! `summary.parquet` and (when the campaign is paired) `comparison.parquet`, column by
//! column (f64 by their bits, other types by polars' value text; the column names, their
//! order and types too), `robustness.md` (its one line of wall time, thread count and
//! machine and its build id masked), `fit.json` (its text, when the campaign fits a curve)
//! and a SHA-256 of each SVG figure of `adcs-mc report`; for the built-in reference `sim`
//! (`tests/data/golden/sim/`): every field of the outcome JSON but its wall time, every
//! value of the time history and the SVG figures of `adcs-mc plot`.
//!
//! A failure lists every difference: the file, the column and the first rows that differ
//! (stored value, new value), the first differing line of a text, the figures whose bytes
//! changed; the new outputs are kept in the folder the message names.
//!
//! A refactor must leave all of it unchanged. An on-purpose change (a new column, a new
//! outcome field, a changed figure) regenerates the files with
//! `ADCS_MC_UPDATE_GOLDEN=1 cargo test --test golden_values`, and its commit says which
//! values changed and why (tests/README.md).
//!
//! The binary under test: the one `ADCS_MC_GOLDEN_BIN` names (`.ci/run` points it at the
//! release build it has just made), else this checkout's release build, which the test
//! brings up to date with `cargo build --release` (a no-op after the README's first
//! command, a rebuild of this crate after a change of its sources). The release build runs
//! the campaigns' 7 624 runs about ten times faster than the test build; every build must
//! give the same values bit for bit.

use polars::prelude::*;
use serde_json::{Map, Value};
use sha2::{Digest, Sha256};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::OnceLock;

/// The environment variable that rewrites the stored values instead of comparing.
const UPDATE: &str = "ADCS_MC_UPDATE_GOLDEN";

/// How many differing rows a failure shows per column (it counts them all).
const SHOWN_ROWS: usize = 5;

/// The binary under test (see the module's documentation).
fn bin() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        if let Some(b) = std::env::var_os("ADCS_MC_GOLDEN_BIN") {
            return PathBuf::from(b);
        }
        // `cargo test --release`: the test build is the release build already.
        if !cfg!(debug_assertions) {
            return PathBuf::from(env!("CARGO_BIN_EXE_adcs-mc"));
        }
        release_binary()
    })
}

/// This checkout's release binary, brought up to date by `cargo build --release` (cargo
/// decides whether anything changed; it holds no lock while the tests run) and found where
/// cargo says it wrote it.
fn release_binary() -> PathBuf {
    let cargo = std::env::var_os("CARGO").unwrap_or_else(|| env!("CARGO").into());
    let args = [
        "build",
        "--release",
        "--bin",
        "adcs-mc",
        "--message-format=json-render-diagnostics",
    ];
    eprintln!(
        "golden values: `cargo {}` (a no-op when target/release/adcs-mc is current)",
        args[..4].join(" ")
    );
    let o = Command::new(&cargo)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .stdin(Stdio::null())
        .stderr(Stdio::inherit())
        .output()
        .unwrap_or_else(|e| panic!("spawn {}: {e}", cargo.to_string_lossy()));
    assert!(
        o.status.success(),
        "`cargo {}` failed ({}); ADCS_MC_GOLDEN_BIN=PATH tests another binary instead",
        args.join(" "),
        o.status
    );
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .filter(|m| m["reason"] == "compiler-artifact" && m["target"]["name"] == "adcs-mc")
        .find_map(|m| m["executable"].as_str().map(PathBuf::from))
        .expect("cargo reported no adcs-mc executable")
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
    let o = Command::new(bin())
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("spawn {}: {e}", bin().display()));
    assert!(
        o.status.success(),
        "{} {}: exit {:?}\n{}",
        bin().display(),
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

fn read_table(path: &Path) -> DataFrame {
    let file = std::fs::File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    ParquetReader::new(file)
        .finish()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A table's values alone (no key-value metadata: the build id and the resolved scenario
/// are not values), zstd-compressed.
fn write_table(df: &mut DataFrame, path: &Path) {
    let file = std::fs::File::create(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    ParquetWriter::new(file)
        .with_compression(ParquetCompression::Zstd(None))
        .with_statistics(StatisticsOptions::empty())
        .finish(df)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
}

/// Two values are the same when f64 and f32 have the same bits (a NaN equals a NaN of the
/// same bits; 0.0 and -0.0 differ) and other types the same text.
fn same(a: &AnyValue, b: &AnyValue) -> bool {
    match (a, b) {
        (AnyValue::Float64(x), AnyValue::Float64(y)) => x.to_bits() == y.to_bits(),
        (AnyValue::Float32(x), AnyValue::Float32(y)) => x.to_bits() == y.to_bits(),
        _ => format!("{a:?}") == format!("{b:?}"),
    }
}

/// A value as a failure shows it: f64 with every digit that tells it apart.
fn show(v: &AnyValue) -> String {
    match v {
        AnyValue::Float64(x) => format!("{x:?}"),
        AnyValue::Float32(x) => format!("{x:?}"),
        AnyValue::String(s) => format!("{s:?}"),
        AnyValue::StringOwned(s) => format!("{:?}", s.as_str()),
        AnyValue::Null => "null".into(),
        other => format!("{other}"),
    }
}

fn names(df: &DataFrame) -> Vec<String> {
    df.get_column_names()
        .iter()
        .map(|s| s.to_string())
        .collect()
}

/// Every difference between table `file` as stored (`old`) and as produced now (`new`):
/// its columns, rows and, per column, how many values differ and the first ones.
fn table_differences(file: &str, old: &DataFrame, new: &DataFrame, out: &mut Vec<String>) {
    let (on, nn) = (names(old), names(new));
    for c in on.iter().filter(|c| !nn.contains(c)) {
        out.push(format!("{file}: column {c} is missing now"));
    }
    for c in nn.iter().filter(|c| !on.contains(c)) {
        out.push(format!(
            "{file}: column {c} is new (not in the stored values)"
        ));
    }
    let common: Vec<&String> = on.iter().filter(|c| nn.contains(c)).collect();
    let common_now: Vec<&String> = nn.iter().filter(|c| on.contains(c)).collect();
    if common != common_now {
        out.push(format!(
            "{file}: the columns are in another order: stored {common:?}, now {common_now:?}"
        ));
    }
    if old.height() != new.height() {
        out.push(format!(
            "{file}: {} rows now, {} stored (the first {} compared)",
            new.height(),
            old.height(),
            old.height().min(new.height())
        ));
    }
    // A row's run, when the table has them: `adcs-mc rerun DIR RUN_ID` shows it whole.
    let run_id = new
        .column("run_id")
        .ok()
        .map(|c| c.as_materialized_series().clone());
    for c in common {
        let a = old.column(c).unwrap().as_materialized_series();
        let b = new.column(c).unwrap().as_materialized_series();
        if a.dtype() != b.dtype() {
            out.push(format!(
                "{file}: column {c} is {} now, {} stored",
                b.dtype(),
                a.dtype()
            ));
            continue;
        }
        let mut count = 0usize;
        let mut shown = Vec::new();
        for (i, (x, y)) in a.iter().zip(b.iter()).enumerate() {
            if same(&x, &y) {
                continue;
            }
            count += 1;
            if shown.len() < SHOWN_ROWS {
                let run = match &run_id {
                    Some(r) if c != "run_id" => format!(" (run_id {})", show(&r.get(i).unwrap())),
                    _ => String::new(),
                };
                let delta = match (&x, &y) {
                    (AnyValue::Float64(p), AnyValue::Float64(q)) => format!(", change {:e}", q - p),
                    _ => String::new(),
                };
                shown.push(format!(
                    "    row {i}{run}: {} -> {}{delta}",
                    show(&x),
                    show(&y)
                ));
            }
        }
        if count > 0 {
            out.push(format!(
                "{file}: column {c}: {count} of {} rows differ (stored -> now){}\n{}",
                a.len().min(b.len()),
                if count > shown.len() {
                    format!(", the first {}:", shown.len())
                } else {
                    ":".into()
                },
                shown.join("\n")
            ));
        }
    }
}

/// The first line where text `file` differs from its stored copy.
fn text_differences(file: &str, old: &str, new: &str, out: &mut Vec<String>) {
    if old == new {
        return;
    }
    let (a, b): (Vec<&str>, Vec<&str>) = (old.lines().collect(), new.lines().collect());
    let Some(i) = (0..a.len().max(b.len())).find(|&i| a.get(i) != b.get(i)) else {
        out.push(format!(
            "{file}: the same lines, other line endings or final newline"
        ));
        return;
    };
    let line = |v: &[&str]| {
        v.get(i)
            .map_or("(end of file)".to_string(), |l| l.to_string())
    };
    out.push(format!(
        "{file}: line {} is the first that differs ({} lines stored, {} now):\n    stored: {}\n    now:    {}",
        i + 1,
        a.len(),
        b.len(),
        line(&a),
        line(&b)
    ));
}

/// Every leaf of `old` and `new` that differs, as `path: old -> new`.
fn json_differences(path: &str, old: &Value, new: &Value, out: &mut Vec<String>) {
    match (old, new) {
        (Value::Object(a), Value::Object(b)) => {
            for (k, va) in a {
                let p = format!("{path}/{k}");
                match b.get(k) {
                    Some(vb) => json_differences(&p, va, vb, out),
                    None => out.push(format!("{p}: missing now (was {va})")),
                }
            }
            for k in b.keys().filter(|k| !a.contains_key(*k)) {
                out.push(format!("{path}/{k}: new (not in the stored values)"));
            }
        }
        _ if old != new => out.push(format!("{path}: {old} -> {new}")),
        _ => {}
    }
}

/// `robustness.md` without what differs from run to run or build to build: the wall
/// time, thread count and machine (the part of the campaign line after "on N
/// thread(s)") and the build id (`(build 0123456789abcdef)`, a hash of the sources,
/// which every change of code moves whether or not it changes a number).
fn robustness_masked(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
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
    masked.join("\n") + "\n"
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

/// A SHA-256 of every `.svg` of a folder, by file name.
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

/// One golden check: the outputs in `out` against the stored copies in
/// `tests/data/golden/<name>/`, or written there when `ADCS_MC_UPDATE_GOLDEN=1`.
struct Golden {
    name: String,
    dir: PathBuf,
    /// The scratch folder of the outputs, kept when a value differs.
    scratch: PathBuf,
    update: bool,
    problems: Vec<String>,
    /// How to look further into the problems (not counted as one).
    notes: Vec<String>,
}

impl Golden {
    fn new(name: &str, scratch: &Path) -> Golden {
        let dir = repo(&format!("tests/data/golden/{name}"));
        let update = std::env::var(UPDATE).as_deref() == Ok("1");
        if update {
            std::fs::create_dir_all(&dir).unwrap();
        }
        Golden {
            name: name.to_string(),
            dir,
            scratch: scratch.to_path_buf(),
            update,
            problems: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// The stored copy of `file`, or `None` when there is none; in update mode `new`
    /// replaces it (or its absence removes it) and `None` is returned.
    fn stored<T: ?Sized>(
        &self,
        file: &str,
        new: Option<&T>,
        write: impl FnOnce(&T, &Path),
    ) -> Option<PathBuf> {
        let path = self.dir.join(file);
        if self.update {
            match new {
                Some(v) => write(v, &path),
                None => {
                    let _ = std::fs::remove_file(&path);
                }
            }
            return None;
        }
        path.is_file().then_some(path)
    }

    /// Whether both or neither of the stored copy and the new output exist (a problem
    /// otherwise).
    fn both<T: ?Sized>(&mut self, file: &str, stored: &Option<PathBuf>, new: Option<&T>) -> bool {
        match (stored, new) {
            (Some(_), Some(_)) => return true,
            (None, Some(_)) => self
                .problems
                .push(format!("{file}: produced now, not in the stored values")),
            (Some(_), None) => self
                .problems
                .push(format!("{file}: in the stored values, not produced now")),
            (None, None) => {}
        }
        false
    }

    /// A Parquet table, compared value by value.
    fn table(&mut self, file: &str, new: &Path) {
        let new = new.is_file().then_some(new);
        let stored = self.stored(file, new, |p, path| write_table(&mut read_table(p), path));
        if self.both(file, &stored, new) {
            let (old, now) = (read_table(&stored.unwrap()), read_table(new.unwrap()));
            table_differences(file, &old, &now, &mut self.problems);
        }
    }

    /// A text, compared line by line.
    fn text(&mut self, file: &str, new: Option<String>) {
        let stored = self.stored(file, new.as_ref(), |t, path| {
            std::fs::write(path, t).unwrap()
        });
        if self.both(file, &stored, new.as_ref()) {
            let old = std::fs::read_to_string(stored.unwrap()).unwrap();
            text_differences(file, &old, &new.unwrap(), &mut self.problems);
        }
    }

    /// A JSON object, compared field by field.
    fn json(&mut self, file: &str, new: &Value) {
        let stored = self.stored(file, Some(new), |v, path| {
            std::fs::write(path, serde_json::to_string_pretty(v).unwrap() + "\n").unwrap()
        });
        if self.both(file, &stored, Some(new)) {
            let old: Value =
                serde_json::from_str(&std::fs::read_to_string(stored.unwrap()).unwrap()).unwrap();
            json_differences(file, &old, new, &mut self.problems);
        }
    }

    /// The SVG figures of folder `dir` (of the outputs), by their digests: a figure is
    /// text of thousands of coordinates, and the test names the one that changed.
    fn figures(&mut self, file: &str, dir: &Path, command: &str) {
        let new = svg_digests(dir);
        let stored = self.stored(file, Some(&new), |v, path| {
            std::fs::write(path, serde_json::to_string_pretty(v).unwrap() + "\n").unwrap()
        });
        if !self.both(file, &stored, Some(&new)) {
            return;
        }
        let old: Value =
            serde_json::from_str(&std::fs::read_to_string(stored.unwrap()).unwrap()).unwrap();
        let (old, new) = (old.as_object().unwrap(), new.as_object().unwrap());
        let mut changed = false;
        for (name, digest) in old {
            match new.get(name) {
                None => self.problems.push(format!("figure {name}: not drawn now")),
                Some(d) if d != digest => {
                    changed = true;
                    self.problems.push(format!(
                        "figure {name}: its SVG changed; the new one is {}",
                        dir.join(name).display()
                    ))
                }
                Some(_) => {}
            }
        }
        for name in new.keys().filter(|k| !old.contains_key(*k)) {
            self.problems
                .push(format!("figure {name}: new (not in the stored values)"));
        }
        if changed {
            self.notes.push(format!(
                "(the stored values keep a figure's SHA-256 only: to see the old one, run \
                 `{command}` with the binary of the last commit whose golden values pass)"
            ));
        }
    }

    /// Passes, or fails with every difference; the outputs are removed when all is the same.
    fn finish(self) {
        if self.update {
            eprintln!("updated {}", self.dir.display());
        } else {
            assert!(
                self.problems.is_empty(),
                "golden values of `{}`: {} difference(s) from the stored ones in {}:\n\n{}\n{}\n\
                 The new outputs are in {}. A change on purpose regenerates the stored \
                 values with `{UPDATE}=1 cargo test --test golden_values` and says in its \
                 commit which values changed and why (tests/README.md).",
                self.name,
                self.problems.len(),
                self.dir.display(),
                self.problems.join("\n"),
                self.notes
                    .iter()
                    .map(|n| n.clone() + "\n")
                    .collect::<String>(),
                self.scratch.display()
            );
        }
        let _ = std::fs::remove_dir_all(&self.scratch);
    }
}

fn campaign(name: &str) {
    campaign_then(name, |_| {});
}

/// [`campaign`], then `then` on the output directory before it is removed.
fn campaign_then(name: &str, then: impl FnOnce(&Path)) {
    let dir = tmp(name);
    let out = dir.join("out");
    // By its path relative to the checkout, as a user names it: robustness.md quotes it,
    // and the values must not depend on where the repository lies.
    let file = format!("campaigns/{name}.json");
    let out_s = out.to_str().unwrap();
    run_ok(&["run", &file, "--out", out_s, "--threads", "2"]);
    run_ok(&["report", out_s, "--format", "svg"]);
    then(&out);
    let mut g = Golden::new(name, &dir);
    g.table("runs.parquet", &out.join("runs.parquet"));
    g.table("summary.parquet", &out.join("summary.parquet"));
    // A paired campaign's comparison (only where there is one).
    g.table("comparison.parquet", &out.join("comparison.parquet"));
    g.text(
        "robustness.md",
        Some(robustness_masked(&out.join("robustness.md"))),
    );
    g.text(
        "fit.json",
        std::fs::read_to_string(out.join("fit.json")).ok(),
    );
    g.figures(
        "figures.json",
        &out.join("report"),
        &format!("adcs-mc run {file} --out DIR --threads 2 && adcs-mc report DIR --format svg"),
    );
    g.finish();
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
        let df = read_table(&out.join("comparison.parquet"));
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
    let mut g = Golden::new("sim", &dir);
    g.json("outcome.json", &outcome);
    g.table("history.parquet", &traj);
    g.figures(
        "figures.json",
        &figs,
        "adcs-mc sim --out T.parquet && adcs-mc plot T.parquet --out DIR --format svg",
    );
    g.finish();
}

/// The golden check itself, on made-up tables and texts: it names the file, the column,
/// the first differing rows with both values, and finds nothing when nothing differs.
#[test]
fn a_difference_names_the_file_the_column_and_both_values() {
    let df = |v: &[f64], s: &[&str]| {
        DataFrame::new(
            v.len(),
            vec![
                Column::new("run_id".into(), (0..v.len() as u64).collect::<Vec<_>>()),
                Column::new("final_rate_deg_s".into(), v),
                Column::new("status".into(), s),
            ],
        )
        .unwrap()
    };
    let old = df(&[0.1, f64::NAN, 2.0, 3.0], &["ok", "ok", "diverged", "ok"]);
    let mut out = Vec::new();
    table_differences("runs.parquet", &old, &old.clone(), &mut out);
    assert!(out.is_empty(), "{out:?}");

    let new = df(
        &[0.1, f64::NAN, 2.0000000000000004, -0.0],
        &["ok", "ok", "ok", "ok"],
    );
    table_differences("runs.parquet", &old, &new, &mut out);
    let text = out.join("\n");
    assert_eq!(out.len(), 2, "{text}");
    assert!(
        text.contains("runs.parquet: column final_rate_deg_s: 2 of 4 rows differ")
            && text.contains("row 2 (run_id 2): 2.0 -> 2.0000000000000004")
            && text.contains("row 3 (run_id 3): 3.0 -> -0.0"),
        "{text}"
    );
    assert!(
        text.contains("runs.parquet: column status: 1 of 4 rows differ")
            && text.contains(r#"row 2 (run_id 2): "diverged" -> "ok""#),
        "{text}"
    );

    // Columns gone, new or of another type, and rows missing.
    let mut fewer = df(&[0.1, f64::NAN, 2.0], &["ok", "ok", "diverged"]);
    fewer.drop_in_place("status").unwrap();
    fewer
        .with_column(Column::new("extra".into(), [1i32, 2, 3]))
        .unwrap();
    let mut out = Vec::new();
    table_differences("summary.parquet", &old, &fewer, &mut out);
    let text = out.join("\n");
    assert!(
        text.contains("summary.parquet: column status is missing now")
            && text.contains("summary.parquet: column extra is new")
            && text.contains("summary.parquet: 3 rows now, 4 stored"),
        "{text}"
    );

    let mut out = Vec::new();
    text_differences(
        "fit.json",
        "{\n  \"a\": 1\n}\n",
        "{\n  \"a\": 1\n}\n",
        &mut out,
    );
    assert!(out.is_empty(), "{out:?}");
    text_differences(
        "fit.json",
        "{\n  \"a\": 1\n}\n",
        "{\n  \"a\": 2\n}\n",
        &mut out,
    );
    assert_eq!(
        out,
        [
            "fit.json: line 2 is the first that differs (3 lines stored, 3 now):\n    \
          stored:   \"a\": 1\n    now:      \"a\": 2"
        ]
    );

    let mut out = Vec::new();
    let old = serde_json::json!({"final_rate_deg_s": 0.1, "passed": true});
    let new = serde_json::json!({"final_rate_deg_s": 0.2, "status": "ok"});
    json_differences("outcome.json", &old, &new, &mut out);
    assert_eq!(
        out,
        [
            "outcome.json/final_rate_deg_s: 0.1 -> 0.2",
            "outcome.json/passed: missing now (was true)",
            "outcome.json/status: new (not in the stored values)",
        ]
    );
}
