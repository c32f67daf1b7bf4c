//! A team's flight software as an FMU in every run (docs/fsw-fmu.md): the example
//! rate-feedback FMU gives the built-in law's runs bit for bit; the fault FMUs (an error
//! status, a NaN output, a null-pointer write, an endless loop) each cost only their own
//! runs, with a reason; bad FMUs and settings are refused before anything is written; a
//! killed FMU campaign resumes to the uninterrupted tables; a changed FMU is refused by
//! --resume; rerun of an FMU run is bit-identical and records every cycle.

use crate::robust_support::*;
use adcs_mc::sim::parquet::read_frame;
use adcs_mc::sim::record::RunOutcome;
use polars::prelude::*;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The example FMUs, built once per test process with the system C compiler
/// (scripts/build-fmus, as a team would).
fn fmus() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("robust-fmus");
        let _ = std::fs::remove_dir_all(&dir);
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/build-fmus");
        let o = std::process::Command::new(script)
            .arg(&dir)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "scripts/build-fmus failed:\n{}",
            String::from_utf8_lossy(&o.stderr)
        );
        dir
    })
}

fn fmu(name: &str) -> PathBuf {
    fmus().join(format!("{name}.fmu"))
}

/// A campaign whose grid pairs the built-in flight software with the FMU at `fmu` on the
/// same cases: points (builtin, 10 deg/s), (builtin, 20), (fmu, 10), (fmu, 20), `n` runs
/// each, so run `i < 2n` is built-in and run `i + 2n` its FMU twin.
fn paired(dir: &Path, fmu: &Path, n: u64, extra_set: &str) -> PathBuf {
    let f = dir.join("c.json");
    std::fs::write(
        &f,
        format!(
            r#"{{
  "name": "fmu_pair", "seed": 11,
  "base": {{ "set": {{
      "fsw.fmu.path": "{}",
      "control.detumble.gain_Nms": 1.6246e-4,
      "fsw.fmu.parameters.gain_Nms": 1.6246e-4{extra_set} }} }},
  "grid": [
    {{ "field": "fsw.implementation", "values": ["builtin", "fmu"] }},
    {{ "field": "initial.rate_deg_s", "values": [10, 20] }}
  ],
  "runs_per_point": {n},
  "chunk_size": 2,
  "pairing": "common",
  "baseline": {{ "fsw.implementation": "builtin" }},
  "dispersions": [
    {{ "field": "initial.axis", "dist": "unit_vector" }},
    {{ "field": "sensors.gyro.initial_bias_rad_s", "dist": "normal", "mean": 0.0, "sigma": 1e-4 }}
  ]
}}"#,
            fmu.display()
        ),
    )
    .unwrap();
    f
}

fn runs(out: &Path) -> DataFrame {
    read_frame(&out.join("runs.parquet")).unwrap()
}

fn str_col(df: &DataFrame, name: &str) -> Vec<String> {
    df.column(name)
        .unwrap()
        .str()
        .unwrap()
        .iter()
        .map(|s| s.unwrap_or("").to_string())
        .collect()
}

/// The outcome columns of run `i` as bits (NaN and null alike as `None`), but for the
/// knowledge error of the built-in attitude determination (`det_err_*`): the example FMUs
/// are detumbling laws without an estimate (`q_est_*`), so theirs is not applicable.
fn outcome_bits(df: &DataFrame, i: usize) -> Vec<Option<u64>> {
    RunOutcome::NUMERIC
        .iter()
        .filter(|(name, _)| !name.starts_with("det_err_"))
        .map(|(name, _)| {
            let c = df.column(name).unwrap().f64().unwrap();
            c.get(i).filter(|x| !x.is_nan()).map(f64::to_bits)
        })
        .collect()
}

#[test]
fn fmu_runs_are_the_builtin_runs_bit_for_bit() {
    let dir = scratch("fmu_equal");
    let out = dir.join("out");
    let f = paired(&dir, &fmu("rate_feedback"), 2, "");
    let o = adcs(&campaign_args(&f, &out, &[]), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let df = runs(&out);
    let status = str_col(&df, "status");
    assert!(status.iter().all(|s| s == "ok"), "{status:?}");
    for i in 0..4 {
        assert_eq!(
            outcome_bits(&df, i),
            outcome_bits(&df, i + 4),
            "run {i} (built-in) and run {} (FMU)",
            i + 4
        );
    }
    // The FMU's provenance is in the manifest and its SHA-256 in the identity.
    let m = manifest(&out);
    assert_eq!(m["fmu"]["model_name"], "rate_feedback");
    assert_eq!(m["fmu"]["fmi_version"], "2.0");
    assert_eq!(m["fmu"]["sha256"].as_str().unwrap().len(), 64);
    let kv = adcs_mc::sim::parquet::read_kv_metadata(&out.join("runs.parquet")).unwrap();
    let get = |k: &str| {
        kv.iter()
            .find(|(key, _)| key == k)
            .and_then(|(_, v)| v.clone())
    };
    assert_eq!(
        get("adcs_mc.fmu_sha256").as_deref(),
        m["fmu"]["sha256"].as_str()
    );
    assert_eq!(
        get("adcs_mc.fmu_model_name").as_deref(),
        Some("rate_feedback")
    );
}

/// Each fault FMU's runs end in `error` with a reason naming what failed; the built-in
/// runs of the same campaign are those of the campaign with the healthy FMU.
#[test]
fn fault_fmus_cost_only_their_own_runs() {
    let dir = scratch("fmu_faults");
    let good = dir.join("good");
    let f = paired(&dir, &fmu("rate_feedback"), 1, "");
    let o = adcs(&campaign_args(&f, &good, &[]), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let healthy = runs(&good);
    for (name, reason) in [
        (
            "fault_error",
            "simulated flight-software failure at t = 100 s",
        ),
        ("fault_nan", "output m_cmd_y_Am2 is NaN"),
        ("fault_segv", "signal 11 (SIGSEGV"),
        ("fault_hang", "fsw.fmu.timeout_s"),
    ] {
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        let out = d.join("out");
        let f = paired(&d, &fmu(name), 1, r#", "fsw.fmu.timeout_s": 2"#);
        let o = adcs(&campaign_args(&f, &out, &[]), &[]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let df = runs(&out);
        let status = str_col(&df, "status");
        let reasons = str_col(&df, "reason");
        for i in 0..2 {
            assert_eq!(status[i], "ok", "{name}: built-in run {i}: {}", reasons[i]);
            assert_eq!(
                outcome_bits(&df, i),
                outcome_bits(&healthy, i),
                "{name}: built-in run {i}"
            );
        }
        for i in 2..4 {
            assert_eq!(status[i], "error", "{name}: FMU run {i}");
            assert!(
                reasons[i].contains(reason),
                "{name}: FMU run {i}: {}",
                reasons[i]
            );
        }
        if name == "fault_error" || name == "fault_nan" {
            assert!(reasons[2].contains("at t = 100.0 s"), "{}", reasons[2]);
        }
    }
}

/// `src` with its modelDescription.xml changed by `edit` (and the member `drop`ped).
fn edited(src: &Path, dst: &Path, edit: impl Fn(&str) -> String, drop: Option<&str>) {
    let mut zin = ::zip::ZipArchive::new(std::fs::File::open(src).unwrap()).unwrap();
    let mut zout = ::zip::ZipWriter::new(std::fs::File::create(dst).unwrap());
    for i in 0..zin.len() {
        let mut m = zin.by_index(i).unwrap();
        let name = m.name().unwrap().to_string();
        if drop.is_some_and(|d| name.starts_with(d)) {
            continue;
        }
        let mut bytes = Vec::new();
        m.read_to_end(&mut bytes).unwrap();
        if name == "modelDescription.xml" {
            bytes = edit(std::str::from_utf8(&bytes).unwrap()).into_bytes();
        }
        zout.start_file(name, ::zip::write::SimpleFileOptions::default())
            .unwrap();
        zout.write_all(&bytes).unwrap();
    }
    zout.finish().unwrap();
}

#[test]
fn bad_fmus_and_settings_are_refused_before_anything_is_written() {
    let dir = scratch("fmu_bad");
    let rf = fmu("rate_feedback");
    let same = |s: &str| s.to_string();
    let not_zip = dir.join("not_zip.fmu");
    std::fs::write(&not_zip, "this is not an FMU").unwrap();
    let v3 = dir.join("v3.fmu");
    edited(
        &rf,
        &v3,
        |s| s.replace(r#"fmiVersion="2.0""#, r#"fmiVersion="3.0""#),
        None,
    );
    let no_cs = dir.join("no_cs.fmu");
    edited(
        &rf,
        &no_cs,
        |s| s.replace("<CoSimulation ", "<ModelExchange "),
        None,
    );
    let no_bin = dir.join("no_bin.fmu");
    edited(&rf, &no_bin, same, Some("binaries/"));
    let causality = dir.join("causality.fmu");
    edited(
        &rf,
        &causality,
        |s| {
            s.replace(
                r#"name="m_cmd_x_Am2" valueReference="6" causality="output""#,
                r#"name="m_cmd_x_Am2" valueReference="6" causality="local""#,
            )
        },
        None,
    );
    let unit = dir.join("unit.fmu");
    edited(
        &rf,
        &unit,
        |s| {
            s.replacen(
                r#"<Real unit="rad/s" start="0.0"/>"#,
                r#"<Real unit="deg/s" start="0.0"/>"#,
                1,
            )
        },
        None,
    );
    let cases: Vec<(PathBuf, &str, &str)> = vec![
        (fmu("missing_output"), "", "no output `m_cmd_z_Am2`"),
        (not_zip, "", "is not an FMU: not a zip archive"),
        (v3, "", "is an FMI 3.0 FMU"),
        (
            no_cs,
            "",
            "has no co-simulation interface (it is a model-exchange FMU)",
        ),
        (
            no_bin,
            "",
            "has no binary for this platform: expected binaries/linux64/rate_feedback.so",
        ),
        (
            causality,
            "",
            "variable `m_cmd_x_Am2` has causality \"local\"",
        ),
        (unit, "", "variable `gyro_x_rad_s` has unit `deg/s`"),
        (
            rf.clone(),
            r#", "fsw.fmu.parameters.gain": 1"#,
            "fsw.fmu.parameters.gain: the FMU declares no parameter `gain` (did you mean `gain_Nms`?)",
        ),
        (dir.join("absent.fmu"), "", "absent.fmu: No such file"),
    ];
    for (k, (path, set, want)) in cases.iter().enumerate() {
        let d = dir.join(format!("case{k}"));
        std::fs::create_dir_all(&d).unwrap();
        let f = paired(&d, path, 1, set);
        let out = d.join("out");
        let o = adcs(&campaign_args(&f, &out, &[]), &[]);
        assert_eq!(o.status.code(), Some(2), "case {k}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "case {k}: {}", stderr(&o));
        assert!(!out.exists(), "case {k}: {} was written", out.display());
        let v = adcs(&["validate", f.to_str().unwrap()], &[]);
        assert_eq!(
            v.status.code(),
            Some(2),
            "validate, case {k}: {}",
            stderr(&v)
        );
        assert!(
            stderr(&v).contains(want),
            "validate, case {k}: {}",
            stderr(&v)
        );
    }
}

#[test]
fn validate_lists_what_it_matched_and_checks_determinism() {
    let dir = scratch("fmu_validate");
    let f = paired(&dir, &fmu("bdot"), 1, "");
    let o = adcs(&["validate", f.to_str().unwrap()], &[]);
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        text.contains("inputs set: mag_x_T, mag_y_T, mag_z_T, mag_age_s"),
        "{text}"
    );
    assert!(
        text.contains("outputs read: m_cmd_x_Am2, m_cmd_y_Am2, m_cmd_z_Am2"),
        "{text}"
    );
    assert!(
        text.contains("parameters: filter_tau_s, gain_Nms, wait_s"),
        "{text}"
    );
    assert!(
        text.contains("deterministic: run 2 run twice gives the same"),
        "{text}"
    );
}

#[test]
fn killed_fmu_campaign_resumes_to_the_uninterrupted_tables_and_a_changed_fmu_is_refused() {
    let dir = scratch("fmu_resume");
    let whole = dir.join("whole");
    let mine = dir.join("team.fmu");
    std::fs::copy(fmu("rate_feedback"), &mine).unwrap();
    let f = paired(&dir, &mine, 2, "");
    let one = |out: &Path, extra: &[&str]| {
        let mut a = vec!["run", f.to_str().unwrap(), "--out", out.to_str().unwrap()];
        a.extend(["--threads", "1"]);
        a.extend(extra);
        a.into_iter().map(String::from).collect::<Vec<String>>()
    };
    let args = one(&whole, &[]);
    let o = adcs(&args.iter().map(String::as_str).collect::<Vec<_>>(), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let cut = dir.join("cut");
    let args = one(&cut, &[]);
    let mut child = Guard::spawn(&args.iter().map(String::as_str).collect::<Vec<_>>(), &[]);
    wait_until(
        &mut child,
        std::time::Duration::from_secs(120),
        "two chunks finished",
        || listed_chunks(&cut, 2).len() >= 2,
    );
    child.kill();
    let o = adcs(&campaign_args(&f, &cut, &["--resume"]), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    same_table(&whole.join("runs.parquet"), &cut.join("runs.parquet"));
    // The same campaign file and path, the FMU file changed: --resume refuses it.
    std::fs::copy(fmu("bdot"), &mine).unwrap();
    let o = adcs(&campaign_args(&f, &cut, &["--resume"]), &[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("flight-software FMU: SHA-256"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn rerun_of_an_fmu_run_is_bit_identical_and_records_every_cycle() {
    let dir = scratch("fmu_rerun");
    let out = dir.join("out");
    let f = paired(&dir, &fmu("rate_feedback"), 1, "");
    let o = adcs(&campaign_args(&f, &out, &[]), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let hist = dir.join("run3.parquet");
    let o = adcs(
        &[
            "rerun",
            out.to_str().unwrap(),
            "3",
            "--out",
            hist.to_str().unwrap(),
        ],
        &[],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("outcome identical to the stored row, bit for bit"),
        "{}",
        stderr(&o)
    );
    let csv = std::fs::read_to_string(dir.join("run3.fmu.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "time,gyro_x_rad_s,gyro_y_rad_s,gyro_z_rad_s,mag_x_T,mag_y_T,mag_z_T,m_cmd_x_Am2,m_cmd_y_Am2,m_cmd_z_Am2"
    );
    // One row a cycle: 10 Hz over the run (one orbit of the default scenario).
    let rows: Vec<&str> = lines.collect();
    assert!(rows.len() > 50_000, "{} rows", rows.len());
    assert!(rows[1].starts_with("0.1,"), "{}", rows[1]);
    let meta = adcs_mc::sim::parquet::read_kv_metadata(&hist).unwrap();
    assert!(
        meta.iter()
            .any(|(k, v)| k == "adcs_mc.fmu_model_name" && v.as_deref() == Some("rate_feedback")),
        "{meta:?}"
    );
}
