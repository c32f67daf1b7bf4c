//! `manifest.json`: the identity of a results directory (what resume and merge compare)
//! and the campaign stored beside it.

use super::error::{RunError, io_err};
use super::{TOOL_BUILD, TOOL_VERSION, sha256_hex};
use crate::campaign::spec::Campaign;
use serde_json::{Value, json};
use std::collections::BTreeSet;
use std::path::Path;

/// The identity fields that resume and merge compare.
pub(super) fn identity(c: &Campaign, text: &str) -> Value {
    json!({
        "campaign_sha256": sha256_hex(text.as_bytes()),
        "base_scenario_sha256": sha256_hex(serde_json::to_string(&c.base).expect("json").as_bytes()),
        "seed": c.seed,
        "tool_version": TOOL_VERSION,
        "tool_build": TOOL_BUILD,
        "total_runs": c.total_runs(),
        "chunk_size": c.chunk_size,
    })
}

pub(super) const IDENTITY_KEYS: [&str; 7] = [
    "campaign_sha256",
    "base_scenario_sha256",
    "seed",
    "tool_version",
    "tool_build",
    "total_runs",
    "chunk_size",
];

/// A JSON value in at most `n` characters.
pub(super) fn brief(v: Option<&Value>, n: usize) -> String {
    let Some(v) = v else { return "(absent)".into() };
    let s = v.to_string();
    if s.chars().count() <= n {
        s
    } else {
        format!("{}...", s.chars().take(n).collect::<String>())
    }
}

/// The paths at which two JSON documents differ, as "path: A there, B now".
pub fn json_differences(
    there: &Value,
    now: &Value,
    limit: usize,
    labels: (&str, &str),
) -> Vec<String> {
    fn walk(
        a: Option<&Value>,
        b: Option<&Value>,
        path: &str,
        out: &mut Vec<String>,
        total: &mut usize,
        limit: usize,
        labels: (&str, &str),
    ) {
        match (a, b) {
            (Some(Value::Object(x)), Some(Value::Object(y))) => {
                let keys: BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                for k in keys {
                    let seg = if k.is_empty() || k.contains(['.', '[', ']', ' ', '"']) {
                        format!("\"{k}\"")
                    } else {
                        k.clone()
                    };
                    let p = if path.is_empty() {
                        seg
                    } else {
                        format!("{path}.{seg}")
                    };
                    walk(x.get(k), y.get(k), &p, out, total, limit, labels);
                }
            }
            (Some(Value::Array(x)), Some(Value::Array(y))) if x.len() == y.len() => {
                for (i, (p, q)) in x.iter().zip(y).enumerate() {
                    walk(
                        Some(p),
                        Some(q),
                        &format!("{path}[{i}]"),
                        out,
                        total,
                        limit,
                        labels,
                    );
                }
            }
            (a, b) if a != b => {
                *total += 1;
                if out.len() < limit {
                    let p = if path.is_empty() { "(root)" } else { path };
                    out.push(format!(
                        "{p}: {} {}, {} {}",
                        brief(a, 60),
                        labels.0,
                        brief(b, 60),
                        labels.1
                    ));
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    let mut total = 0;
    walk(
        Some(there),
        Some(now),
        "",
        &mut out,
        &mut total,
        limit,
        labels,
    );
    if total > out.len() {
        out.push(format!("... and {} more", total - out.len()));
    }
    out
}

/// What differs between the campaign stored in `dir` (manifest `m`) and the one given
/// now (identity `ident`, text `text`, resolved base `base`), in plain words; `labels`
/// name the two sides ("there", "now").
pub(super) fn identity_differences(
    dir: &Path,
    m: &Value,
    ident: &Value,
    text: &str,
    base: &Value,
    labels: (&str, &str),
) -> Vec<String> {
    let (l0, l1) = labels;
    let mut d = Vec::new();
    if m["seed"] != ident["seed"] {
        d.push(format!("seed: {} {l0}, {} {l1}", m["seed"], ident["seed"]));
    }
    if m["tool_version"] != ident["tool_version"] {
        d.push(format!(
            "tool version: adcs-mc {} {l0}, {} {l1} (another version may compute other results)",
            brief(Some(&m["tool_version"]), 40),
            brief(Some(&ident["tool_version"]), 40)
        ));
    }
    if m["tool_build"] != ident["tool_build"] && m["tool_version"] == ident["tool_version"] {
        d.push(format!(
            "tool build: {} {l0}, {} {l1} (the same version built from other sources, dependencies or compiler may compute other results;              use the build that wrote it)",
            brief(Some(&m["tool_build"]), 40),
            brief(Some(&ident["tool_build"]), 40)
        ));
    }
    if m["campaign_sha256"] != ident["campaign_sha256"] {
        let stored = std::fs::read_to_string(dir.join("campaign.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<Value>(&t).ok());
        let given = serde_json::from_str::<Value>(text).ok();
        match (stored, given) {
            (Some(a), Some(b)) => {
                let mut diffs = json_differences(&a, &b, 8, labels);
                diffs.retain(|x| !x.starts_with("seed: "));
                if diffs.is_empty() && a == b {
                    d.push(
                        "campaign file: the text differs only in formatting (whitespace, key order or number spelling); \
                         resuming or merging needs the byte-identical file"
                            .into(),
                    );
                }
                d.extend(diffs.into_iter().map(|x| format!("campaign file: {x}")));
            }
            _ => d.push(format!(
                "campaign file: SHA-256 {} {l0}, {} {l1}",
                brief(Some(&m["campaign_sha256"]), 70),
                brief(Some(&ident["campaign_sha256"]), 70)
            )),
        }
    }
    if m["base_scenario_sha256"] != ident["base_scenario_sha256"] {
        match read_json(&dir.join("base_scenario.json")) {
            Ok(a) => d.extend(
                json_differences(&a, base, 8, labels)
                    .into_iter()
                    .map(|x| format!("base scenario: {x}")),
            ),
            Err(_) => d.push(format!(
                "base scenario: differs (no readable base_scenario.json {l0})"
            )),
        }
    }
    if d.is_empty() {
        for k in ["total_runs", "chunk_size"] {
            if m[k] != ident[k] {
                d.push(format!(
                    "{}: {} {l0}, {} {l1}",
                    k.replace('_', " "),
                    brief(Some(&m[k]), 40),
                    brief(Some(&ident[k]), 40)
                ));
            }
        }
    }
    if d.is_empty() {
        d.push("the identity recorded in manifest.json differs".into());
    }
    d
}

pub(super) fn read_json(path: &Path) -> Result<Value, RunError> {
    let text = std::fs::read_to_string(path).map_err(io_err(path))?;
    serde_json::from_str(&text)
        .map_err(|e| RunError::Input(format!("{}: not valid JSON: {e}", path.display())))
}

pub(super) fn machine() -> Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, m)| m.trim().to_string())
        })
        .unwrap_or_default();
    json!({
        "cpu": cpu,
        "logical_cpus": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        "os": std::env::consts::OS,
        "arch": std::env::consts::ARCH,
    })
}

pub(super) fn unix_time() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// A campaign rebuilt from the copy stored in a results directory.
pub fn load_from_dir(dir: &Path) -> Result<(Campaign, String, Value), RunError> {
    let mp = dir.join("manifest.json");
    if !mp.exists() {
        return Err(RunError::Input(format!(
            "{}: no manifest.json; not a campaign output directory",
            dir.display()
        )));
    }
    let manifest = read_json(&mp)?;
    let cp = dir.join("campaign.json");
    let text = std::fs::read_to_string(&cp).map_err(io_err(&cp))?;
    let base = read_json(&dir.join("base_scenario.json"))?;
    let name = manifest["name"].as_str().unwrap_or("campaign").to_string();
    let c = Campaign::from_json_str(&text, dir, &name, Some(&base)).map_err(|source| {
        RunError::Spec {
            path: cp.display().to_string(),
            source,
        }
    })?;
    Ok((c, text, manifest))
}
