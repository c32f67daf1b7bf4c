//! Answers with their confidence, end to end through the binary: `plan`'s run counts,
//! the sequential gate (accepts the nominal design, rejects a weakened one, stops at the
//! first chunk boundary where Wald's test decides, the same whatever --threads and after
//! a failed write and --resume), and the exact bounds and the fitted curve a grid
//! campaign writes.
//!
//! Tolerances: run counts, decisions and tables are exact (the engine is deterministic);
//! the summary's exact bounds are compared with their closed form for all-pass points
//! to 1e-12 (two evaluations of the same beta quantile).

use crate::robust_support;

use adcs_mc::campaign::spec::Campaign;
use adcs_mc::campaign::tables;
use adcs_mc::sim::parquet::read_frame;
use adcs_mc::stats::sprt::{Decision, Sprt};
use robust_support::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

fn json(o: &std::process::Output) -> Value {
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("stdout is not JSON ({e}): {}", stderr(o)))
}

/// The runs a statement takes: the issue's known values (exact binomial).
#[test]
fn plan_prints_the_runs_a_demonstration_takes() {
    for (r, c, k, n) in [
        ("0.99", "0.95", "0", 299),
        ("0.99", "0.95", "1", 473),
        ("0.99", "0.95", "2", 628),
        ("0.99", "0.9", "0", 230),
        ("0.99", "0.9", "1", 388),
        ("0.99", "0.9", "2", 531),
        ("0.999", "0.95", "0", 2995),
    ] {
        let o = adcs(
            &[
                "plan",
                "--reliability",
                r,
                "--confidence",
                c,
                "--failures",
                k,
            ],
            &[],
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let j = json(&o);
        assert_eq!(j["runs"], n, "R {r} C {c} k {k}");
        assert_eq!(j["failures"].as_u64().unwrap().to_string(), k);
        assert_eq!(j["reliability"].as_f64().unwrap().to_string(), r);
        assert_eq!(j["confidence"].as_f64().unwrap().to_string(), c);
        assert!(stderr(&o).contains(&format!("{n} runs with at most {k} failure(s)")));
    }
    // The default confidence is 95 %.
    let o = adcs(&["plan", "--reliability", "0.99"], &[]);
    assert_eq!(json(&o)["runs"], 299);
    for bad in [["--reliability", "1.5"], ["--reliability", "0"]] {
        let o = adcs(&["plan", bad[0], bad[1]], &[]);
        assert_eq!(o.status.code(), Some(2));
        assert!(
            stderr(&o).contains(&format!("--reliability {}: expected a probability", bad[1])),
            "{}",
            stderr(&o)
        );
        assert!(o.stdout.is_empty());
    }
}

/// The shipped gate with `base.set` changed (and optionally its chunk size).
fn gate(dir: &Path, name: &str, set: &[(&str, Value)], chunk_size: Option<u64>) -> PathBuf {
    let mut c: Value =
        serde_json::from_str(&std::fs::read_to_string(repo("campaigns/ci_gate.json")).unwrap())
            .unwrap();
    for (k, v) in set {
        c["base"]["set"][*k] = v.clone();
    }
    if let Some(n) = chunk_size {
        c["chunk_size"] = n.into();
    }
    let f = dir.join(format!("{name}.json"));
    std::fs::write(&f, serde_json::to_string_pretty(&c).unwrap()).unwrap();
    f
}

/// The gate's runs in run order, and its test.
fn outcomes(out: &Path) -> Vec<bool> {
    let df = read_frame(&out.join("runs.parquet")).unwrap();
    let ids = tables::u64_column(&df, "run_id").unwrap();
    assert!(ids.iter().copied().eq(0..ids.len() as u64), "runs in order");
    tables::bool_column(&df, "passed").unwrap()
}

fn sprt_of(file: &Path) -> (Sprt, u64) {
    let (c, _) = Campaign::from_file(file).unwrap();
    let q = c.requirement.as_ref().unwrap().sequential.unwrap();
    (q.into(), c.chunk_size)
}

/// The test stopped at the first chunk boundary where it decides, and not before.
fn check_stopping_point(file: &Path, out: &Path, want: Decision) -> u64 {
    let (t, chunk) = sprt_of(file);
    let passed = outcomes(out);
    let n = passed.len() as u64;
    assert!(
        n > 0 && (n.is_multiple_of(chunk) || n == t.max_runs),
        "{n} runs"
    );
    let decide = |k: u64| {
        let s = passed[..k as usize].iter().filter(|p| **p).count() as u64;
        t.decide(s, k - s)
    };
    for k in (chunk..n).step_by(chunk as usize) {
        assert_eq!(
            decide(k),
            Decision::Continue,
            "decided already after {k} runs"
        );
    }
    assert_eq!(decide(n), want);
    let m = manifest(out);
    let seq = &m["requirement"]["sequential"];
    assert_eq!(seq["decision"], want.name());
    assert_eq!(seq["runs"], n);
    assert_eq!(m["results"]["runs"], n);
    // The one grid point meets the requirement exactly when the test accepts.
    let s = read_frame(&out.join("summary.parquet")).unwrap();
    let meets = tables::bool_column(&s, "meets_requirement").unwrap();
    assert_eq!(meets, [want == Decision::Accept]);
    n
}

/// The nominal design is accepted (exit 0); the detumbling gain at 0.2 of the rule's
/// value is rejected (exit 3). Both stop where the test first decides, within the run
/// counts the operating characteristic allows (accepting takes at least
/// `min_runs_to_accept`; rejecting a design that fails every run, `min_runs_to_reject`
/// rounded up to a chunk).
#[test]
fn the_sequential_gate_accepts_the_design_and_rejects_a_weakened_one() {
    let dir = scratch("sequential_gate");
    let nominal = repo("campaigns/ci_gate.json");
    let out = dir.join("nominal");
    let o = adcs(
        &[
            "run",
            nominal.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let n = check_stopping_point(&nominal, &out, Decision::Accept);
    let (t, chunk) = sprt_of(&nominal);
    assert!(n >= t.min_runs_to_accept() && n <= t.max_runs);
    let md = std::fs::read_to_string(out.join("robustness.md")).unwrap();
    assert!(md.contains(&format!("**ACCEPTED** after {n} runs")), "{md}");

    // The rule's gain for the reference inertia (`sim` prints it).
    let s = adcs(&["sim", "--orbits", "0.01"], &[]);
    let gain = json(&s)["detumble_gain_Nms"].as_f64().unwrap();
    let weak = gate(
        &dir,
        "weak",
        &[("control.detumble.gain_Nms", (0.2 * gain).into())],
        None,
    );
    let out = dir.join("weak");
    let o = adcs(
        &[
            "run",
            weak.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("the sequential test decided \"reject\""),
        "{}",
        stderr(&o)
    );
    let n = check_stopping_point(&weak, &out, Decision::Reject);
    assert!(n <= t.min_runs_to_reject().div_ceil(chunk) * chunk + chunk);
}

/// With chunks of 2 runs, two threads run waves of several chunks, so a wave runs past
/// the decision; the tables must still be those of one thread, and a campaign whose
/// writes fail part-way and is resumed ends the same.
#[test]
fn the_sequential_gate_does_not_depend_on_threads_or_interruptions() {
    let dir = scratch("sequential_threads");
    let f = gate(&dir, "small_chunks", &[], Some(2));
    let fs = f.to_str().unwrap().to_string();
    let run = |name: &str, threads: &str, extra: &[&str], env: &[(&str, &str)]| {
        let out = dir.join(name);
        let os = out.to_str().unwrap().to_string();
        let mut a = vec![
            "run",
            fs.as_str(),
            "--out",
            os.as_str(),
            "--threads",
            threads,
        ];
        a.extend_from_slice(extra);
        (adcs(&a, env), out)
    };
    let (o1, one) = run("one", "1", &[], &[]);
    assert_eq!(o1.status.code(), Some(0), "{}", stderr(&o1));
    let (o2, two) = run("two", "2", &[], &[]);
    assert_eq!(o2.status.code(), Some(0), "{}", stderr(&o2));
    same_table(&one.join("runs.parquet"), &two.join("runs.parquet"));
    same_table(&one.join("summary.parquet"), &two.join("summary.parquet"));
    let n = check_stopping_point(&f, &two, Decision::Accept);
    let executed = manifest(&two)["runs_executed"].as_u64().unwrap();
    assert!(executed >= n, "{executed} runs executed, {n} kept");
    // Only the kept chunks are left and listed.
    let kept: Vec<String> = std::fs::read_dir(two.join("chunks"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|f| f.starts_with("chunk-"))
        .collect();
    assert_eq!(kept.len() as u64, n / 2, "{kept:?}");

    // A write of the chunk list fails part-way (as on a full disk) at several moments,
    // the campaign stops keeping what is finished, and --resume ends the same.
    for k in [2, 5, 9, 12] {
        let name = format!("failed_{k}");
        let hook = format!("finished.json#{k}:EIO");
        let (o, out) = run(&name, "2", &[], &[("ADCS_MC_TEST_FAIL_WRITE", &hook)]);
        if o.status.code() == Some(0) {
            // Fewer writes than k: nothing failed.
            same_table(&one.join("runs.parquet"), &out.join("runs.parquet"));
            continue;
        }
        let (o, out) = run(&name, "2", &["--resume"], &[]);
        assert_eq!(o.status.code(), Some(0), "k {k}: {}", stderr(&o));
        same_table(&one.join("runs.parquet"), &out.join("runs.parquet"));
        check_stopping_point(&f, &out, Decision::Accept);
    }
}

/// A sequential campaign decides on its runs in order: it cannot be sharded.
#[test]
fn a_sequential_gate_refuses_shards() {
    let dir = scratch("sequential_shards");
    let f = repo("campaigns/ci_gate.json");
    let out = dir.join("out");
    let o = adcs(
        &[
            "run",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--shard",
            "1/2",
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("cannot be split into shards"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists(), "nothing written");
    let o = adcs(
        &[
            "slurm",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--shards",
            "2",
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(!out.exists(), "nothing written");
}

/// A small grid campaign: the summary's exact columns, the requirement on the exact
/// bound, and fit.json with the keys the issue names.
#[test]
fn a_grid_campaign_writes_exact_bounds_and_its_fitted_curve() {
    let dir = scratch("grid_fit");
    let f = dir.join("grid.json");
    std::fs::write(
        &f,
        r#"{
  "seed": 11, "runs_per_point": 6, "chunk_size": 6,
  "confidence": 0.9,
  "grid": [ { "field": "initial.rate_deg_s", "values": [5, 20, 30, 40] } ],
  "dispersions": [ { "field": "initial.axis", "dist": "unit_vector" },
                   { "field": "initial.q_BN", "dist": "random_rotation" } ],
  "requirement": { "min_pass_rate": 0.6, "statistic": "exact_lower_bound",
                   "up_to": { "field": "initial.rate_deg_s", "value": 5 } }
}"#,
    )
    .unwrap();
    let out = dir.join("out");
    let o = adcs(
        &["run", f.to_str().unwrap(), "--out", out.to_str().unwrap()],
        &[],
    );
    let s = read_frame(&out.join("summary.parquet")).unwrap();
    let runs = tables::u64_column(&s, "runs").unwrap();
    let passes = tables::u64_column(&s, "passes").unwrap();
    let low = tables::f64_column(&s, "pass_rate_exact_low").unwrap();
    let high = tables::f64_column(&s, "pass_rate_exact_high").unwrap();
    let lb = tables::f64_column(&s, "pass_rate_lower_bound").unwrap();
    for i in 0..runs.len() {
        let (k, n) = (passes[i], runs[i]);
        assert!(low[i] <= lb[i] && lb[i] <= k as f64 / n as f64 && k as f64 / n as f64 <= high[i]);
        if k == n {
            // All passing: the bounds are closed forms, (1 - C)^(1/n) one-sided and
            // ((1 - C) / 2)^(1/n) two-sided.
            assert!((lb[i] - 0.1f64.powf(1.0 / n as f64)).abs() < 1e-12);
            assert!((low[i] - 0.05f64.powf(1.0 / n as f64)).abs() < 1e-12);
            assert_eq!(high[i], 1.0);
        }
    }
    // The requirement at 5 deg/s: 6 of 6 give an exact 90 % bound of 0.681 >= 0.6.
    let ok = passes[0] == 6;
    assert_eq!(
        o.status.code(),
        Some(if ok { 0 } else { 3 }),
        "{}",
        stderr(&o)
    );
    let m = manifest(&out);
    assert_eq!(m["requirement"]["statistic"], "exact_lower_bound");
    assert_eq!(m["requirement"]["confidence"], 0.9);

    let fit: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("fit.json")).unwrap()).unwrap();
    assert_eq!(fit["confidence"], 0.9);
    let g = &fit["fits"][0];
    for key in [
        "group",
        "field",
        "link",
        "intercept",
        "slope",
        "intercept_se",
        "slope_se",
        "deviance",
        "runs",
        "critical",
        "assumption_free_rate",
    ] {
        assert!(g.get(key).is_some(), "fit.json lacks `{key}`: {g}");
    }
    assert_eq!(g["field"], "initial.rate_deg_s");
    assert_eq!(g["runs"], 24);
    let ps: Vec<f64> = g["critical"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["p"].as_f64().unwrap())
        .collect();
    assert_eq!(ps, [0.5, 0.9, 0.99]);
    let md = std::fs::read_to_string(out.join("robustness.md")).unwrap();
    assert!(md.contains("90 % CI (exact)"), "{md}");
    assert!(
        md.contains("## Pass probability against initial.rate_deg_s"),
        "{md}"
    );
}
