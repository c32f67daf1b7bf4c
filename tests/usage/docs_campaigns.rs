//! docs/campaigns.md is the campaign file's definition for users: its examples must be
//! valid, and it must document exactly the keys the parser accepts.
//!
//! - Every fenced block with the info string `json` is a complete campaign and must
//!   validate (as `adcs-mc validate` would, relative to docs/); a `json scenario` block
//!   is a scenario file and must validate as one. Other info strings (`text`) are
//!   fragments and are not checked.
//! - The keys the page documents are the first code span of each table row under
//!   "## Keys" (dotted paths) and, under "## Distributions", each "### `name`" heading
//!   (as `dist:name`) with the first code span of each row of its parameter table (as
//!   `dist:name.param`). They must equal `schema::documented_keys()`, the list the parser
//!   takes its keys from, both ways.
//!
//! Tolerance: exact (sets of strings, and each example accepted or not).

use adcs_mc::campaign::spec::{Campaign, schema};
use adcs_mc::scenario;
use std::collections::BTreeSet;
use std::path::Path;

fn page() -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/campaigns.md");
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// (info string, body, line of the opening fence) of every fenced block.
fn fenced_blocks(text: &str) -> Vec<(String, String, usize)> {
    let mut out = Vec::new();
    let mut open: Option<(String, String, usize)> = None;
    for (i, line) in text.lines().enumerate() {
        match (&mut open, line.strip_prefix("```")) {
            (None, Some(info)) => open = Some((info.trim().to_string(), String::new(), i + 1)),
            (Some(_), Some(_)) => out.push(open.take().expect("open block")),
            (Some((_, body, _)), None) => {
                body.push_str(line);
                body.push('\n');
            }
            (None, None) => {}
        }
    }
    assert!(open.is_none(), "an unclosed code block");
    out
}

#[test]
fn every_json_example_validates() {
    let text = page();
    let docs = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    let mut campaigns = 0;
    let mut scenarios = 0;
    let mut failures = Vec::new();
    for (info, body, line) in fenced_blocks(&text) {
        match info.as_str() {
            "json" => {
                campaigns += 1;
                if let Err(e) = Campaign::from_json_str(&body, &docs, "docs", None) {
                    failures.push(format!("line {line}: {e}\n{body}"));
                }
            }
            "json scenario" => {
                scenarios += 1;
                if let Err(e) = scenario::from_json_str(&body).and_then(|s| s.validate()) {
                    failures.push(format!("line {line}: {e}\n{body}"));
                }
            }
            _ => {}
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    // Every section has its example: a page that lost them fails here.
    assert!(campaigns >= 11, "{campaigns} campaign examples");
    assert!(scenarios >= 1, "{scenarios} scenario examples");
}

/// The first code span of a Markdown table row (`| `key` | ... |`).
fn row_key(line: &str) -> Option<String> {
    let rest = line.trim().strip_prefix("| `")?;
    Some(rest[..rest.find('`')?].to_string())
}

fn documented_on_page(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut section = "";
    let mut dist: Option<String> = None;
    for line in text.lines() {
        if let Some(h) = line.strip_prefix("## ") {
            section = h.trim();
            dist = None;
        } else if let Some(h) = line.strip_prefix("### ") {
            dist = h
                .trim()
                .strip_prefix('`')
                .and_then(|h| h.strip_suffix('`'))
                .map(String::from);
            if section == "Distributions" {
                let name = dist.clone().expect("a distribution heading is `name`");
                out.insert(format!("dist:{name}"));
            }
        } else if let Some(k) = row_key(line) {
            match (section, &dist) {
                ("Keys", _) => {
                    out.insert(k);
                }
                ("Distributions", Some(d)) => {
                    out.insert(format!("dist:{d}.{k}"));
                }
                _ => {}
            }
        }
    }
    out
}

#[test]
fn the_page_documents_exactly_the_keys_the_parser_accepts() {
    let documented = documented_on_page(&page());
    let accepted: BTreeSet<String> = schema::documented_keys().into_iter().collect();
    let undocumented: Vec<&String> = accepted.difference(&documented).collect();
    let unknown: Vec<&String> = documented.difference(&accepted).collect();
    assert!(
        undocumented.is_empty() && unknown.is_empty(),
        "accepted but not documented in docs/campaigns.md: {undocumented:?}\n\
         documented but not accepted by the parser: {unknown:?}"
    );
    // The extraction itself works: the page has the top-level keys and every dist.
    assert!(documented.contains("runs_per_point") && documented.contains("dist:inertia"));
}

/// A key the schema does not list is refused, with the closest one it lists.
#[test]
fn the_parser_accepts_the_schema_keys_and_no_other() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    let e = Campaign::from_json_str(
        r#"{"seed": 1, "runs_per_point": 1, "chunk_sise": 4}"#,
        &dir,
        "x",
        None,
    )
    .unwrap_err()
    .to_string();
    assert_eq!(e, "chunk_sise: unknown field (did you mean `chunk_size`?)");
}

/// The parser's per-distribution key lists are the schema's: an unknown key in a
/// dispersion of each distribution is answered with exactly the keys the schema gives
/// that distribution.
#[test]
fn each_distribution_accepts_the_schema_parameters() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs");
    for d in schema::DISTS {
        let field = match d.name {
            "unit_vector" => "initial.axis",
            "random_rotation" => "initial.q_BN",
            "inertia" => "spacecraft.inertia_kg_m2",
            _ => "orbit.raan_deg",
        };
        let text = format!(
            r#"{{"seed": 1, "runs_per_point": 1, "dispersions": [{{"field": "{field}", "dist": "{}", "zzzzzzzz": 1}}]}}"#,
            d.name
        );
        let e = Campaign::from_json_str(&text, &dir, "x", None)
            .unwrap_err()
            .to_string();
        let expected = if d.scalar {
            format!("(\"{}\" takes: {})", d.name, d.param_names().join(", "))
        } else {
            format!("(expected one of: {})", d.dispersion_keys().join(", "))
        };
        assert_eq!(
            e,
            format!("dispersions[0].zzzzzzzz: unknown field {expected}"),
            "{}",
            d.name
        );
    }
}
