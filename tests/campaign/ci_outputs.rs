//! The CI-native results of `run`, `search` and `compare` through the binary: the JUnit
//! file's cases and numbers, the job summary (a file, or appended to
//! $GITHUB_STEP_SUMMARY), the annotations in GitHub's and GitLab's formats, and the
//! one-line `--json` verdict whose `exit_code` is the process's. Every manifest these
//! runs write validates against docs/manifest.schema.json. A JUnit reader parses the
//! same files in tests/ci/check_ci_outputs.py.

use crate::robust_support::{scratch, stderr};
use serde_json::Value;
use std::path::Path;

/// Two rates x 16 runs of 300 s (under a second in a dev build): every run at 2 deg/s
/// detumbles below 2.5 deg/s, none at 6 deg/s, so the requirement fails at point 1.
pub const TINY: &str = r#"{
  "name": "tiny", "seed": 7,
  "base": { "set": { "simulation.duration_s": 300 } },
  "criteria": { "final_rate_deg_s": 2.5 },
  "grid": [ { "field": "initial.rate_deg_s", "values": [2, 6] } ],
  "runs_per_point": 16,
  "chunk_size": 16,
  "dispersions": [ { "field": "initial.axis", "dist": "unit_vector" } ],
  "requirement": { "min_pass_rate": 0.8, "statistic": "observed" }
}"#;

/// The environment of a CI system, unset unless a test sets it.
const CI_ENV: [&str; 3] = ["GITHUB_ACTIONS", "GITLAB_CI", "GITHUB_STEP_SUMMARY"];

fn adcs_in(args: &[&str], env: &[(&str, &str)]) -> std::process::Output {
    let mut c = std::process::Command::new(crate::robust_support::BIN);
    c.args(args);
    for k in CI_ENV {
        c.env_remove(k);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn one_json_line(stdout: &[u8]) -> Value {
    let text = String::from_utf8_lossy(stdout);
    assert_eq!(text.lines().count(), 1, "one line on stdout:\n{text}");
    serde_json::from_str(&text).expect("stdout is one JSON object")
}

#[test]
fn run_writes_junit_summary_annotations_and_the_json_verdict() {
    let dir = scratch("ci_run");
    let file = dir.join("tiny.json");
    std::fs::write(&file, TINY).unwrap();
    let out = dir.join("out");
    let (junit, summary) = (dir.join("ci/report.xml"), dir.join("ci/summary.md"));
    let o = adcs_in(
        &[
            "run",
            s(&file),
            "--out",
            s(&out),
            "--threads",
            "2",
            "--quiet",
            "--json",
            "--junit",
            s(&junit),
            "--summary",
            s(&summary),
            "--annotations",
            "github",
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let j = one_json_line(&o.stdout);
    assert_eq!(j["verdict"], "fail");
    assert_eq!(j["exit_code"], 3);
    assert_eq!(j["command"], "run");
    assert_eq!(j["tests"], 3);
    assert_eq!(j["failed"], 2);
    assert_eq!(j["runs"], 32);
    assert_eq!(j["failures"], 16);
    assert_eq!(j["results"], s(&out));
    // The robustness table went to stderr, with the annotations (stdout is the JSON).
    let err = stderr(&o);
    assert!(err.contains("# Robustness: tiny"), "{err}");
    assert!(
        err.contains("::error title=adcs-mc run tiny%3A grid point 1%3A initial_rate_deg_s = 6::grid point 1: initial_rate_deg_s = 6: 0 of 16 runs passed (0 %25)"),
        "{err}"
    );
    assert!(
        err.contains("::error title=adcs-mc run tiny::fail (exit code 3): requirement FAILED at grid point(s) [1]"),
        "{err}"
    );

    let x = std::fs::read_to_string(&junit).unwrap();
    assert!(
        x.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites "),
        "{x}"
    );
    assert!(x.contains("<testsuite name=\"adcs-mc run tiny\" tests=\"3\" failures=\"2\" errors=\"0\" skipped=\"0\""), "{x}");
    assert_eq!(x.matches("<testcase ").count(), 3, "{x}");
    assert!(
        x.contains(
            "<testcase name=\"grid point 0: initial_rate_deg_s = 2\" classname=\"adcs-mc.run.tiny\""
        ),
        "{x}"
    );
    assert!(x.contains("<failure message=\"0 of 16 runs passed (0 %), 0 errored, 0 diverged; observed 0.0000 &lt; required 0.8\""), "{x}");
    assert!(
        x.contains("<testcase name=\"requirement: observed &gt;= 0.8\""),
        "{x}"
    );
    assert!(
        x.contains("<property name=\"exit_code\" value=\"3\"/>"),
        "{x}"
    );

    let md = std::fs::read_to_string(&summary).unwrap();
    assert!(
        md.starts_with("### adcs-mc run tiny: FAIL\n\n**Verdict: fail** (exit code 3)"),
        "{md}"
    );
    assert!(
        md.contains("3 tests: 1 passed, 2 failed, 0 errored, 0 skipped."),
        "{md}"
    );
    assert!(md.contains("| grid point 0: initial_rate_deg_s = 2 | passed | 16 of 16 runs passed (100 %), 0 errored, 0 diverged; observed 1.0000 >= required 0.8 |"), "{md}");
    assert!(
        md.contains("<details><summary>the full report</summary>\n\n# Robustness: tiny"),
        "{md}"
    );
    crate::ci_outputs::manifest_schema::assert_valid(&out.join("manifest.json"));
}

#[test]
fn under_github_actions_the_summary_is_appended_and_annotations_are_on_stdout() {
    let dir = scratch("ci_github");
    let file = dir.join("tiny.json");
    // Gated up to 2 deg/s only: the requirement holds.
    let up_to =
        r#""statistic": "observed", "up_to": { "field": "initial.rate_deg_s", "value": 2 }"#;
    std::fs::write(&file, TINY.replace(r#""statistic": "observed""#, up_to)).unwrap();
    let step = dir.join("step_summary.md");
    std::fs::write(&step, "earlier step\n").unwrap();
    let out = dir.join("out");
    let args = [
        "run",
        s(&file),
        "--out",
        s(&out),
        "--threads",
        "2",
        "--quiet",
    ];
    let env = [
        ("GITHUB_ACTIONS", "true"),
        ("GITHUB_STEP_SUMMARY", s(&step)),
    ];
    let o = adcs_in(&args, &env);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    // The table and the folder as without CI, then the verdict's notice (no failed case).
    assert!(text.starts_with("# Robustness: tiny"), "{text}");
    let last = text.lines().last().unwrap();
    assert_eq!(
        last,
        "::notice title=adcs-mc run tiny::pass (exit code 0): requirement met; 16 of 32 runs failed"
    );
    assert!(!text.contains("::error"), "{text}");
    let md = std::fs::read_to_string(&step).unwrap();
    assert!(
        md.starts_with("earlier step\n### adcs-mc run tiny: PASS\n"),
        "{md}"
    );
    // A second step appends again (GitHub's semantics), it does not replace.
    let mut args2 = args.to_vec();
    args2.push("--force");
    let o = adcs_in(&args2, &env);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let md = std::fs::read_to_string(&step).unwrap();
    assert_eq!(md.matches("### adcs-mc run tiny: PASS").count(), 2, "{md}");
    // --annotations none: stdout without workflow commands.
    args2.extend(["--annotations", "none"]);
    let o = adcs_in(&args2, &env);
    assert!(
        !String::from_utf8_lossy(&o.stdout).contains("::"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
}

#[test]
fn under_gitlab_the_annotations_are_a_job_log_section() {
    let dir = scratch("ci_gitlab");
    let file = dir.join("tiny.json");
    std::fs::write(&file, TINY).unwrap();
    let o = adcs_in(
        &[
            "run",
            s(&file),
            "--out",
            s(&dir.join("out")),
            "--threads",
            "2",
            "--quiet",
        ],
        &[("GITLAB_CI", "true")],
    );
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    let start = text.find("\x1b[0Ksection_start:").expect("a section start");
    let section = &text[start..];
    assert!(
        section.contains(":adcs_mc_run\r\x1b[0Kadcs-mc run tiny: FAIL (exit code 3): "),
        "{section:?}"
    );
    assert!(
        section.contains("\nERROR: grid point 1: initial_rate_deg_s = 6: 0 of 16 runs passed"),
        "{section:?}"
    );
    assert!(
        section.trim_end().ends_with(":adcs_mc_run\r\x1b[0K"),
        "{section:?}"
    );
}

#[test]
fn a_campaign_whose_every_run_errored_is_an_errored_verdict_with_exit_code_4() {
    // Every principal moment x 0: no physical draw, every run is an error
    // (tests/robust/robust_numerics.rs).
    let dir = scratch("ci_errored");
    let f = dir.join("zero.json");
    std::fs::write(
        &f,
        r#"{"name": "zero", "seed": 3, "runs_per_point": 4, "chunk_size": 2,
            "base": {"set": {"simulation.duration_s": 10}},
            "dispersions": [{"field": "spacecraft.inertia_kg_m2", "dist": "inertia",
                             "moment_scale": {"dist": "fixed", "value": 0}, "max_redraws": 2}],
            "requirement": { "min_pass_rate": 0.5, "statistic": "observed" }}"#,
    )
    .unwrap();
    let junit = dir.join("zero.xml");
    let o = adcs_in(
        &[
            "run",
            s(&f),
            "--out",
            s(&dir.join("out")),
            "--quiet",
            "--json",
            "--junit",
            s(&junit),
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    let j = one_json_line(&o.stdout);
    assert_eq!(j["verdict"], "errored");
    assert_eq!(j["exit_code"], 4);
    assert_eq!(j["errored"], 2, "the grid point and the requirement: {j}");
    let x = std::fs::read_to_string(&junit).unwrap();
    assert!(x.contains("errors=\"2\""), "{x}");
    assert!(
        x.contains("<error message=\"0 of 4 runs passed (0 %), 4 errored, 0 diverged"),
        "{x}"
    );
}

#[test]
fn a_junit_path_that_cannot_be_a_file_is_refused_before_any_work() {
    let dir = scratch("ci_refused");
    let file = dir.join("tiny.json");
    std::fs::write(&file, TINY).unwrap();
    let out = dir.join("out");
    let o = adcs_in(
        &["run", s(&file), "--out", s(&out), "--junit", s(&dir)],
        &[],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(&format!("--junit {}: is a directory", s(&dir))),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists(), "nothing written");
    let o = adcs_in(
        &[
            "compare",
            s(&out),
            s(&out),
            "--summary",
            s(&file.join("x.md")),
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--summary"), "{}", stderr(&o));
}

#[test]
fn compare_and_search_give_the_same_verdict_object() {
    let dir = scratch("ci_compare_search");
    let file = dir.join("tiny.json");
    std::fs::write(&file, TINY).unwrap();
    let (a, b) = (dir.join("a"), dir.join("b"));
    for d in [&a, &b] {
        let o = adcs_in(&["run", s(&file), "--out", s(d), "--quiet"], &[]);
        assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    }
    let junit = dir.join("compare.xml");
    let o = adcs_in(
        &["compare", s(&a), s(&b), "--json", "--junit", s(&junit)],
        &[],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let j = one_json_line(&o.stdout);
    assert_eq!(j["verdict"], "pass");
    assert_eq!(j["regression"], false);
    assert_eq!(j["exit_code"], 0);
    assert_eq!(j["bit_identical_runs"], 32);
    let x = std::fs::read_to_string(&junit).unwrap();
    // Pooled and the two grid points.
    assert_eq!(x.matches("<testcase ").count(), 3, "{x}");
    assert!(x.contains("classname=\"adcs-mc.compare\""), "{x}");
    assert!(
        x.contains("0 pass-&gt;fail, 0 fail-&gt;pass of 32 paired runs"),
        "{x}"
    );

    // A shard's run: its requirement is left to the merge, so the verdict is
    // inconclusive and its test cases are skipped.
    let o = adcs_in(
        &[
            "run",
            s(&file),
            "--out",
            s(&dir.join("c")),
            "--quiet",
            "--shard",
            "1/2",
            "--json",
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let j = one_json_line(&o.stdout);
    assert_eq!(j["verdict"], "inconclusive");
    assert_eq!(j["skipped"], 2);

    let search = r#"{
  "name": "tiny_search", "seed": 7,
  "base": { "set": { "simulation.duration_s": 300 } },
  "criteria": { "final_rate_deg_s": 2.5 },
  "grid": [ { "field": "initial.rate_deg_s", "values": [1, 8] } ],
  "runs_per_point": 1,
  "dispersions": [ { "field": "initial.axis", "dist": "unit_vector" } ]
}"#;
    let sf = dir.join("search.json");
    std::fs::write(&sf, search).unwrap();
    let so = dir.join("s");
    let o = adcs_in(
        &[
            "search",
            s(&sf),
            "--out",
            s(&so),
            "--reliability",
            "0.9",
            "--budget",
            "64",
            "--quiet",
            "--json",
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let j = one_json_line(&o.stdout);
    assert_eq!(j["command"], "search");
    assert_eq!(j["exit_code"], 0);
    let status = j["status"].as_str().unwrap();
    let want = if status == "converged" || status == "above_range" {
        "pass"
    } else {
        "inconclusive"
    };
    assert_eq!(j["verdict"], want, "{j}");
    assert_eq!(j["answer"]["runs"], 64);
    for d in [&a, &dir.join("c"), &so] {
        crate::ci_outputs::manifest_schema::assert_valid(&d.join("manifest.json"));
    }
}

/// docs/manifest.schema.json against the manifests the tool writes, with a validator of
/// the schema's own subset of JSON Schema (type, const, enum, pattern, minimum and
/// maximum, required, properties, additionalProperties, items, oneOf, $ref to $defs): a
/// crate of JSON Schema would cost this suite's builds more than the schema needs
/// (tests/ci/check_ci_outputs.py checks the same manifests with the `jsonschema`
/// package, which knows the whole standard).
pub mod manifest_schema {
    use serde_json::Value;
    use std::path::Path;

    pub fn schema() -> Value {
        let p = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/manifest.schema.json");
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    }

    pub fn assert_valid(manifest: &Path) {
        let m: Value = serde_json::from_str(&std::fs::read_to_string(manifest).unwrap()).unwrap();
        let root = schema();
        let mut errors = Vec::new();
        check(&root, &root, &m, "$", &mut errors);
        assert!(errors.is_empty(), "{}: {errors:#?}", manifest.display());
    }

    fn type_ok(t: &str, v: &Value) -> bool {
        match t {
            "object" => v.is_object(),
            "array" => v.is_array(),
            "string" => v.is_string(),
            "boolean" => v.is_boolean(),
            "null" => v.is_null(),
            "integer" => v.is_u64() || v.is_i64(),
            "number" => v.is_number(),
            other => panic!("schema type {other} not known here"),
        }
    }

    pub fn check(root: &Value, s: &Value, v: &Value, at: &str, e: &mut Vec<String>) {
        let known = [
            "$schema",
            "$id",
            "title",
            "description",
            "$defs",
            "$ref",
            "type",
            "const",
            "enum",
            "pattern",
            "minimum",
            "maximum",
            "exclusiveMinimum",
            "exclusiveMaximum",
            "required",
            "properties",
            "additionalProperties",
            "items",
            "oneOf",
        ];
        for k in s.as_object().unwrap().keys() {
            assert!(
                known.contains(&k.as_str()),
                "{at}: schema keyword {k} not known here"
            );
        }
        if let Some(r) = s["$ref"].as_str() {
            let name = r.strip_prefix("#/$defs/").expect("a local $ref");
            check(root, &root["$defs"][name], v, at, e);
        }
        match &s["type"] {
            Value::String(t) if !type_ok(t, v) => e.push(format!("{at}: not {t}: {v}")),
            Value::Array(ts) if !ts.iter().any(|t| type_ok(t.as_str().unwrap(), v)) => {
                e.push(format!("{at}: none of {ts:?}: {v}"))
            }
            _ => {}
        }
        if let Some(c) = s.get("const").filter(|c| *c != v) {
            e.push(format!("{at}: {v} is not {c}"));
        }
        if let Some(list) = s["enum"].as_array().filter(|l| !l.contains(v)) {
            e.push(format!("{at}: {v} not in {list:?}"));
        }
        if let (Some(p), Some(x)) = (s["pattern"].as_str(), v.as_str()) {
            // The schema's patterns: an optional or required run of 64 hex digits.
            let hex = x.len() == 64
                && x.bytes()
                    .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b));
            let ok = match p {
                "^[0-9a-f]{64}$" => hex,
                "^([0-9a-f]{64})?$" => hex || x.is_empty(),
                other => panic!("pattern {other} not known here"),
            };
            if !ok {
                e.push(format!("{at}: {x:?} does not match {p}"));
            }
        }
        if let Some(x) = v.as_f64() {
            let bound = |k: &str| s[k].as_f64();
            if bound("minimum").is_some_and(|b| x < b)
                || bound("maximum").is_some_and(|b| x > b)
                || bound("exclusiveMinimum").is_some_and(|b| x <= b)
                || bound("exclusiveMaximum").is_some_and(|b| x >= b)
            {
                e.push(format!("{at}: {x} out of bounds"));
            }
        }
        if let Some(o) = v.as_object() {
            for r in s["required"].as_array().into_iter().flatten() {
                if !o.contains_key(r.as_str().unwrap()) {
                    e.push(format!("{at}: {r} is required"));
                }
            }
            let props = s["properties"].as_object();
            for (k, x) in o {
                match props.and_then(|p| p.get(k)) {
                    Some(ps) => check(root, ps, x, &format!("{at}.{k}"), e),
                    None => match &s["additionalProperties"] {
                        Value::Bool(false) => e.push(format!("{at}: {k} is not in the schema")),
                        Value::Object(_) => {
                            check(root, &s["additionalProperties"], x, &format!("{at}.{k}"), e)
                        }
                        _ => {}
                    },
                }
            }
        }
        if let (Some(items), Some(a)) = (s.get("items"), v.as_array()) {
            for (i, x) in a.iter().enumerate() {
                check(root, items, x, &format!("{at}[{i}]"), e);
            }
        }
        if let Some(alts) = s["oneOf"].as_array() {
            let ok = alts
                .iter()
                .filter(|alt| {
                    let mut sub = Vec::new();
                    check(root, alt, v, at, &mut sub);
                    sub.is_empty()
                })
                .count();
            if ok != 1 {
                e.push(format!("{at}: {ok} of the oneOf alternatives match {v}"));
            }
        }
    }

    #[test]
    fn the_validator_refuses_what_the_schema_does_not_allow() {
        let root = schema();
        let good = serde_json::json!({
            "campaign_file": "c.json", "campaign_sha256": "a".repeat(64), "chunk_size": 8,
            "complete": false, "name": "c", "seed": 1, "tool": "adcs-mc",
            "tool_version": "0.1.0", "total_runs": 10, "shard": {"count": 2, "index": 1}
        });
        let errs = |v: &Value| {
            let mut e = Vec::new();
            check(&root, &root, v, "$", &mut e);
            e
        };
        assert_eq!(errs(&good), Vec::<String>::new());
        for (key, bad) in [
            ("campaign_sha256", serde_json::json!("00ff")),
            ("chunk_size", serde_json::json!(0)),
            ("tool", serde_json::json!("other")),
            ("shard", serde_json::json!({"count": 2})),
            ("unknown_key", serde_json::json!(1)),
        ] {
            let mut m = good.clone();
            m[key] = bad;
            assert!(!errs(&m).is_empty(), "{key} accepted");
        }
        let mut m = good.clone();
        m.as_object_mut().unwrap().remove("seed");
        assert_eq!(errs(&m), vec!["$: \"seed\" is required".to_string()]);
    }
}
