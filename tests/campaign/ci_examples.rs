//! examples/ci/github-actions.yml and examples/ci/gitlab-ci.yml as a team copies them:
//! their shell steps, taken from the files (GitHub's `run:` blocks that call $ADCS_MC,
//! the GitLab gate job's `script:` lines), run here with bash against a tiny campaign,
//! the tool's path in $ADCS_MC: once with no earlier results (nothing to compare with),
//! once with the first run's results as the last green main's.

use crate::ci_outputs::TINY;
use crate::robust_support::{BIN, scratch};
use std::path::Path;
use std::process::Command;

fn example(name: &str) -> String {
    let p = format!("{}/examples/ci/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{p}: {e}"))
}

fn indent(l: &str) -> usize {
    l.len() - l.trim_start().len()
}

/// The `run:` scripts of a GitHub workflow, in order (a `run: |` block or one line).
fn github_steps(yml: &str) -> Vec<String> {
    let lines: Vec<&str> = yml.lines().collect();
    let mut steps = Vec::new();
    let mut i = 0;
    while i < lines.len() {
        let l = lines[i];
        let t = l.trim_start().trim_start_matches("- ");
        if let Some(rest) = t.strip_prefix("run:") {
            let rest = rest.trim();
            if rest == "|" {
                let key = indent(l);
                let mut body = Vec::new();
                i += 1;
                while i < lines.len() && (lines[i].trim().is_empty() || indent(lines[i]) > key) {
                    // Indentation means nothing to bash here (no heredocs).
                    body.push(lines[i].trim_start());
                    i += 1;
                }
                steps.push(body.join("\n"));
                continue;
            }
            steps.push(rest.to_string());
        }
        i += 1;
    }
    steps
}

/// The `script:` lines of the GitLab job `job`, in order.
fn gitlab_script(yml: &str, job: &str) -> Vec<String> {
    let mut lines = yml.lines().skip_while(|l| *l != format!("{job}:")).skip(1);
    let mut out = Vec::new();
    for l in lines.by_ref() {
        if l.trim() == "script:" {
            break;
        }
    }
    for l in lines {
        match l.trim_start().strip_prefix("- ") {
            Some(item) if indent(l) >= 4 => out.push(item.to_string()),
            _ => break,
        }
    }
    out
}

fn bash(script: &str, cwd: &Path, env: &[(&str, &str)]) -> (Option<i32>, String) {
    let mut c = Command::new("bash");
    // GitHub's default shell for `run:` (bash -e with pipefail).
    c.args(["--noprofile", "--norc", "-eo", "pipefail", "-c", script])
        .current_dir(cwd);
    for k in ["GITHUB_ACTIONS", "GITLAB_CI", "GITHUB_STEP_SUMMARY"] {
        c.env_remove(k);
    }
    for (k, v) in env {
        c.env(k, v);
    }
    let o = c.output().unwrap();
    (
        o.status.code(),
        format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        ),
    )
}

/// The tiny campaign gated up to 2 deg/s, where every run passes.
fn passing_campaign(dir: &Path) -> String {
    let up_to =
        r#""statistic": "observed", "up_to": { "field": "initial.rate_deg_s", "value": 2 }"#;
    let f = dir.join("gate.json");
    std::fs::write(&f, TINY.replace(r#""statistic": "observed""#, up_to)).unwrap();
    f.to_str().unwrap().to_string()
}

#[test]
fn the_github_workflow_steps_gate_and_compare_locally() {
    let dir = scratch("ci_example_github");
    let campaign = passing_campaign(&dir);
    let steps: Vec<String> = github_steps(&example("github-actions.yml"))
        .into_iter()
        .filter(|s| s.contains("$ADCS_MC"))
        .collect();
    // Validate, gate, compare.
    assert_eq!(steps.len(), 3, "{steps:#?}");
    let summary = dir.join("step_summary.md");
    let env = [
        ("ADCS_MC", BIN),
        ("CAMPAIGN", campaign.as_str()),
        ("GITHUB_ACTIONS", "true"),
        ("GITHUB_STEP_SUMMARY", summary.to_str().unwrap()),
    ];
    for round in ["first", "with a base"] {
        let mut logs = Vec::new();
        for s in &steps {
            let (code, log) = bash(s, &dir, &env);
            assert_eq!(code, Some(0), "{round}: the step\n{s}\nfailed:\n{log}");
            logs.push(log);
        }
        let gate: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("reports/gate.json")).unwrap())
                .unwrap();
        assert_eq!(gate["verdict"], "pass", "{round}");
        assert!(dir.join("reports/gate.xml").exists());
        if round == "first" {
            assert!(
                logs[2].contains("no results of a green main run"),
                "{}",
                logs[2]
            );
            assert!(!dir.join("reports/compare.xml").exists());
            // What download-artifact would restore: the first run's results.
            let o = Command::new("cp")
                .args(["-r", "results", "base-results"])
                .current_dir(&dir)
                .status()
                .unwrap();
            assert!(o.success());
        } else {
            assert!(
                logs[2].contains("::notice title=adcs-mc compare base-results vs results::pass"),
                "{}",
                logs[2]
            );
            let x = std::fs::read_to_string(dir.join("reports/compare.xml")).unwrap();
            assert!(x.contains("failures=\"0\""), "{x}");
            assert!(
                std::fs::read_to_string(dir.join("reports/compare.md"))
                    .unwrap()
                    .contains("bit-identical: 32 of 32 runs")
            );
        }
    }
    let md = std::fs::read_to_string(&summary).unwrap();
    assert_eq!(md.matches("### adcs-mc run tiny: PASS").count(), 2, "{md}");
    assert_eq!(
        md.matches("### adcs-mc compare base-results vs results: PASS")
            .count(),
        1,
        "{md}"
    );
}

#[test]
fn the_gitlab_gate_script_gates_and_compares_locally() {
    let dir = scratch("ci_example_gitlab");
    let campaign = passing_campaign(&dir);
    let script = gitlab_script(&example("gitlab-ci.yml"), "gate");
    assert!(
        script.len() >= 5 && script.last().unwrap() == "exit $status",
        "{script:#?}"
    );
    // GitLab runs the lines in one shell, stopping at the first that fails; no API here,
    // so the artifact download fails and says so.
    let text = script.join("\n");
    let env = [
        ("ADCS_MC", BIN),
        ("CAMPAIGN", campaign.as_str()),
        ("GITLAB_CI", "true"),
        ("CI_DEFAULT_BRANCH", "main"),
    ];
    let (code, log) = bash(&text, &dir, &env);
    assert_eq!(code, Some(0), "{log}");
    assert!(
        log.contains("section_start:") && log.contains("adcs-mc run tiny: PASS"),
        "{log}"
    );
    assert!(log.contains("no results of a green main pipeline"), "{log}");
    assert!(dir.join("reports/gate.xml").exists() && dir.join("reports/gate.md").exists());
    assert!(!dir.join("reports/compare.xml").exists());
    // The base as the artifact download would unpack it.
    std::fs::create_dir_all(dir.join("base")).unwrap();
    let o = Command::new("cp")
        .args(["-r", "results", "base/results"])
        .current_dir(&dir)
        .status()
        .unwrap();
    assert!(o.success());
    let (code, log) = bash(&text, &dir, &env);
    assert_eq!(code, Some(0), "{log}");
    assert!(
        log.contains("adcs-mc compare base/results vs results: PASS"),
        "{log}"
    );
    let x = std::fs::read_to_string(dir.join("reports/compare.xml")).unwrap();
    assert!(
        x.contains("<testsuite name=\"adcs-mc compare base/results vs results\""),
        "{x}"
    );
    // A failing gate fails the job after the comparison ran (exit 3).
    std::fs::write(&campaign, TINY).unwrap();
    let (code, log) = bash(&text, &dir, &env);
    assert_eq!(code, Some(3), "{log}");
    assert!(
        log.contains("adcs-mc compare base/results vs results"),
        "the comparison still ran: {log}"
    );
}
