//! `adcs-mc compare BASE NEW`: the regression check between two paired campaign folders
//! through the binary (the same build twice, the detumble gain at 0.9x, a different seed
//! and grid), and its decision rule: the one-sided exact McNemar p against scipy, and the
//! family-wise false-alarm rate of the Holm-adjusted rule by simulation.

use crate::robust_support::{adcs, scratch, stderr};
use adcs_mc::campaign::regress::{holm, mcnemar_regression_p};
use adcs_mc::campaign::tables;
use adcs_mc::sim::parquet::read_frame;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde_json::Value;
use std::path::Path;

/// 2 rates x 100 runs of 600 s (a few seconds in a dev build), with a criterion that
/// about two thirds of the runs meet, so that a weaker gain fails some of them.
const CAMPAIGN: &str = r#"{
  "name": "compare", "seed": 7,
  "base": { "set": { "simulation.duration_s": 600 } },
  "criteria": { "final_rate_deg_s": 2.5 },
  "grid": [ { "field": "initial.rate_deg_s", "values": [4, 6] } ],
  "runs_per_point": 100,
  "chunk_size": 50,
  "dispersions": [
    { "field": "initial.axis", "dist": "unit_vector" },
    { "field": "initial.q_BN", "dist": "random_rotation" },
    { "field": "actuators.magnetorquer.max_dipole_Am2", "dist": "uniform", "low": 0.9, "high": 1.1, "op": "scale" }
  ]
}"#;

fn run(dir: &Path, name: &str, text: &str) -> String {
    let file = dir.join(format!("{name}.json"));
    std::fs::write(&file, text).unwrap();
    let out = dir.join(name);
    let o = adcs(
        &[
            "run",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    out.to_str().unwrap().to_string()
}

/// (pass->fail, fail->pass) counted from the two runs.parquet, joined on run_id.
fn flips(base: &str, new: &str) -> (u64, u64) {
    let read = |d: &str| {
        let df = read_frame(&Path::new(d).join("runs.parquet")).unwrap();
        let ids = tables::u64_column(&df, tables::col::RUN_ID).unwrap();
        let p = tables::bool_column(&df, tables::col::PASSED).unwrap();
        ids.into_iter()
            .zip(p)
            .collect::<std::collections::BTreeMap<_, _>>()
    };
    let (a, b) = (read(base), read(new));
    let mut out = (0, 0);
    for (id, pa) in &a {
        match (pa, b[id]) {
            (true, false) => out.0 += 1,
            (false, true) => out.1 += 1,
            _ => {}
        }
    }
    out
}

#[test]
fn compare_finds_the_same_build_identical_a_weaker_gain_a_regression_and_refuses_unpaired_folders()
{
    let dir = scratch("compare_regress");
    let base = run(&dir, "base", CAMPAIGN);
    let again = run(&dir, "again", CAMPAIGN);
    let weak = run(
        &dir,
        "weak",
        &CAMPAIGN.replace(
            r#""simulation.duration_s": 600"#,
            r#""simulation.duration_s": 600, "control.detumble.gain_scale": 0.9"#,
        ),
    );
    // Another seed and grid (runs of 60 s: only the refusal matters).
    let other = run(
        &dir,
        "other",
        &CAMPAIGN
            .replace(r#""seed": 7"#, r#""seed": 8"#)
            .replace("[4, 6]", "[4, 7]")
            .replace(
                r#""simulation.duration_s": 600"#,
                r#""simulation.duration_s": 60"#,
            ),
    );

    // The same build twice: no regression, every run bit-identical.
    let o = adcs(&["compare", &base, &again], &[]);
    let md = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{md}{}", stderr(&o));
    assert!(md.contains("bit-identical: 200 of 200 runs"), "{md}");
    assert!(
        md.contains("**Verdict: no regression** (exit code 0)"),
        "{md}"
    );
    assert!(
        md.contains("None: the same campaign, base scenario and tool build."),
        "{md}"
    );

    // The gain at 0.9x: pass->fail flips, none back, a regression (exit 3) with the
    // counts printed, the base difference listed.
    let (b, c) = flips(&base, &weak);
    assert!(
        b >= 5 && c == 0,
        "the weaker gain should fail runs: {b} pass->fail, {c} back"
    );
    let o = adcs(&["compare", &base, &weak], &[]);
    let md = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(3), "{md}{}", stderr(&o));
    assert!(md.contains("**Verdict: regression** (exit code 3)"), "{md}");
    assert!(
        md.contains(&format!("| pooled | 200 | {b} | {c} |")),
        "{md}"
    );
    assert!(md.contains("bit-identical: 0 of 200 runs"), "{md}");
    assert!(
        md.contains("- base scenario: control.detumble.gain_scale: 1.0 in BASE, 0.9 in NEW"),
        "{md}"
    );
    // The JSON verdict says the same; the per-point counts add up to the pooled ones.
    let report = dir.join("compare.md");
    let o = adcs(
        &[
            "compare",
            &base,
            &weak,
            "--json",
            "--out-md",
            report.to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["verdict"], "fail");
    assert_eq!(j["regression"], true);
    assert_eq!(j["exit_code"], 3);
    assert_eq!(j["alpha"], 0.01);
    assert_eq!(j["pooled"]["pass_to_fail"], b);
    assert_eq!(j["pooled"]["fail_to_pass"], c);
    let points = j["grid_points"].as_array().unwrap();
    assert_eq!(points.len(), 2);
    let sum: u64 = points
        .iter()
        .map(|p| p["pass_to_fail"].as_u64().unwrap())
        .sum();
    assert_eq!(sum, b);
    assert_eq!(j["pooled"]["p_regression"], mcnemar_regression_p(b, c));
    assert!(
        std::fs::read_to_string(&report)
            .unwrap()
            .contains("**Verdict: regression**")
    );

    // Another seed and grid: refused (exit 2), naming both, nothing written.
    let refused = dir.join("refused.md");
    let o = adcs(
        &[
            "compare",
            &base,
            &other,
            "--out-md",
            refused.to_str().unwrap(),
        ],
        &[],
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("are not paired runs of one campaign"), "{e}");
    assert!(e.contains("seed: 7 in BASE, 8 in NEW"), "{e}");
    assert!(e.contains("grid[0].values[1]: 6 in BASE, 7 in NEW"), "{e}");
    assert!(!refused.exists());
    // A bad --alpha and a folder that is not one: exit 2, named.
    let o = adcs(&["compare", &base, &again, "--alpha", "0"], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--alpha 0: expected a number strictly between 0 and 1"));
    let missing = dir.join("missing");
    let o = adcs(&["compare", &base, missing.to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("NEW "), "{}", stderr(&o));
    assert!(stderr(&o).contains("no manifest.json"), "{}", stderr(&o));
}

/// The one-sided exact p against scipy.stats.binomtest(b, b + c, 1/2, "greater") and
/// exact rationals (tests/data/stats/mcnemar_one_sided_scipy.json).
#[test]
fn one_sided_mcnemar_p_matches_scipy() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/stats/mcnemar_one_sided_scipy.json"),
    )
    .unwrap();
    let j: Value = serde_json::from_str(&text).unwrap();
    let rows = j["mcnemar_one_sided"].as_array().unwrap();
    assert!(rows.len() >= 20);
    for r in rows {
        let (b, c) = (r["b"].as_u64().unwrap(), r["c"].as_u64().unwrap());
        let want = r["p_exact"].as_f64().unwrap();
        let got = mcnemar_regression_p(b, c);
        assert!(
            (got - want).abs() <= 1e-12 * want,
            "b = {b}, c = {c}: {got} against {want} (scipy {})",
            r["p_scipy"]
        );
    }
}

/// The decision rule's false-alarm rate by simulation (fixed seed): under H0 every
/// discordant run of four grid points flips either way with probability 1/2; over
/// 20 000 comparisons the share decided "regression" (a Holm-adjusted p over the four
/// points and the pooled test below alpha) is at most alpha plus 3.3 binomial standard
/// deviations (a one-sided 5e-4 tolerance). Without Holm's adjustment the same
/// comparisons raise more false alarms, so the adjustment is what holds the rate.
#[test]
fn the_decision_rule_holds_the_false_alarm_rate_at_alpha() {
    const N: usize = 20_000;
    let discordant = [8u64, 15, 30, 60];
    let mut rng = ChaCha8Rng::seed_from_u64(20_261_224);
    for alpha in [0.05, 0.01] {
        let (mut holm_alarms, mut raw_alarms) = (0usize, 0usize);
        for _ in 0..N {
            let mut p = Vec::new();
            let (mut bs, mut cs) = (0, 0);
            for &d in &discordant {
                let b = (0..d).filter(|_| rng.random_bool(0.5)).count() as u64;
                p.push(mcnemar_regression_p(b, d - b));
                bs += b;
                cs += d - b;
            }
            p.insert(0, mcnemar_regression_p(bs, cs));
            holm_alarms += usize::from(holm(&p).iter().any(|x| *x < alpha));
            raw_alarms += usize::from(p.iter().any(|x| *x < alpha));
        }
        let rate = holm_alarms as f64 / N as f64;
        let tol = 3.3 * (alpha * (1.0 - alpha) / N as f64).sqrt();
        assert!(
            rate <= alpha + tol,
            "alpha = {alpha}: false-alarm rate {rate} above {alpha} + {tol}"
        );
        assert!(
            raw_alarms > holm_alarms,
            "alpha = {alpha}: {raw_alarms} unadjusted against {holm_alarms} Holm alarms"
        );
        eprintln!(
            "alpha = {alpha}: Holm false-alarm rate {rate}, unadjusted {}",
            raw_alarms as f64 / N as f64
        );
    }
}
