//! Bad input, end to end: each bad campaign or scenario file below is written to disk
//! and given to the real binary; the run must exit with code 2, print an error that
//! names the JSON path, the value and what was expected (checked as the exact text
//! given here, a substring of the message), and write nothing at all (the --out
//! directory is not even created).
//!
//! Tolerance: exact text. A changed message must be changed here on purpose.

mod robust_support;

use robust_support::*;

/// The scenario files some campaigns below refer to (`base.scenario`).
const SCENARIOS: &[(&str, &str)] = &[
    ("unknown_key.json", r#"{"spacecraft": {"mass_kgg": 9}}"#),
    ("wrong_type.json", r#"{"orbit": {"eccentricity": "small"}}"#),
    ("nan.json", "{\"spacecraft\": {\n  \"mass_kg\": NaN\n}}"),
    ("not_json.json", r#"{"spacecraft": {"mass_kg": 9,}}"#),
];

/// (campaign file text, expected text of the error).
fn campaign_cases() -> Vec<(String, &'static str)> {
    let with = |body: &str| {
        format!(
            r#"{{"seed": 1, "runs_per_point": 4, "grid": [{{"field": "initial.rate_deg_s", "values": [5, 10]}}], {body}}}"#
        )
    };
    let scenario = |inline: &str| with(&format!(r#""base": {{"scenario": {inline}}}"#));
    vec![
        // Unknown keys, with a "did you mean".
        (r#"{"seed": 1, "runs_per_pont": 4}"#.into(), "runs_per_pont: unknown field (did you mean `runs_per_point`?)"),
        (with(r#""dispersions": [{"field": "orbit.raan_deg", "dist": "unifrom", "low": 0, "high": 1}]"#), "dispersions[0].dist = \"unifrom\": expected one of \"fixed\", \"uniform\""),
        (with(r#""dispersions": [{"field": "orbit.raan_degs", "dist": "uniform", "low": 0, "high": 1}]"#), "dispersions[0].field = \"orbit.raan_degs\": unknown scenario field (did you mean `orbit.raan_deg`?)"),
        (with(r#""base": {"set": {"spacecraft.mas_kg": 9}}"#), "base.set.\"spacecraft.mas_kg\" = \"spacecraft.mas_kg\": unknown scenario field (did you mean `spacecraft.mass_kg`?)"),
        (with(r#""base": {"scenario": "unknown_key.json"}"#), "base.scenario (\"unknown_key.json\"): spacecraft.mass_kgg: unknown field (did you mean `mass_kg`?)"),
        // Wrong types.
        (r#"{"seed": 1, "runs_per_point": "four"}"#.into(), "runs_per_point = \"four\": expected a positive integer"),
        (r#"{"seed": "one", "runs_per_point": 4}"#.into(), "seed = \"one\": expected a non-negative integer (u64)"),
        (with(r#""base": {"scenario": "wrong_type.json"}"#), "base.scenario (\"wrong_type.json\"): orbit.eccentricity: invalid type: string \"small\", expected f64"),
        (with(r#""dispersions": {"field": "orbit.raan_deg"}"#), "dispersions = {\"field\":\"orbit.raan_deg\"}: expected a list of dispersions"),
        (r#"[1, 2]"#.into(), "(root) = [1,2]: expected an object (the campaign)"),
        // NaN, infinity, out of range (JSON has neither NaN nor infinity).
        (r#"{"seed": 1, "runs_per_point": NaN}"#.into(), "runs_per_point: not valid JSON at line 1 column 31 (near `NaN}`): expected value; JSON has no NaN or infinity: write a finite number"),
        (with(r#""dispersions": [{"field": "orbit.raan_deg", "dist": "uniform", "low": 0, "high": 1e400}]"#), "dispersions[0].high: not valid JSON at line 1 column 181 (near `1e400}]}`): number out of range; the number is beyond the range of a 64-bit float"),
        (with(r#""dispersions": [{"field": "orbit.raan_deg", "dist": "normal", "mean": "Infinity", "sigma": 1}]"#), "dispersions[0].mean = \"Infinity\": expected a finite number"),
        (with(r#""base": {"scenario": "nan.json"}"#), "base.scenario (\"nan.json\"): spacecraft.mass_kg: not valid JSON at line 2 column 14 (near `NaN`): expected value; JSON has no NaN or infinity"),
        (with(r#""base": {"scenario": "not_json.json"}"#), "base.scenario (\"not_json.json\"): spacecraft: not valid JSON at line 1 column 30 (near `}}`): trailing comma"),
        // Negative mass or step; a physically impossible spacecraft.
        (with(r#""base": {"set": {"spacecraft.mass_kg": -9}}"#), "base: spacecraft.mass_kg = -9: expected a positive number"),
        (with(r#""base": {"set": {"simulation.step_s": -0.1}}"#), "base: simulation.step_s = -0.1: expected a positive number"),
        (scenario(r#"{"spacecraft": {"inertia_kg_m2": [[0.1, 0, 0], [0, 0.08, 0], [0, 0, -0.04]]}}"#), "base: spacecraft.inertia_kg_m2 = [[0.1, 0.0, 0.0], [0.0, 0.08, 0.0], [0.0, 0.0, -0.04]]: expected a positive definite matrix (principal moments [-0.04, 0.08, 0.1])"),
        (scenario(r#"{"spacecraft": {"inertia_kg_m2": [[0, 0, 0], [0, 0, 0], [0, 0, 0]]}}"#), "base: spacecraft.inertia_kg_m2 = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]: expected a positive definite matrix"),
        (scenario(r#"{"spacecraft": {"inertia_kg_m2": [[0.3, 0, 0], [0, 0.1, 0], [0, 0, 0.1]]}}"#), "expected principal moments obeying the triangle inequality (each at most the sum of the other two; got [0.1, 0.1, 0.3])"),
        (scenario(r#"{"spacecraft": {"com_offset_m": [0.06, 0, 0]}}"#), "base: spacecraft.com_offset_m[0] = 0.06: expected a centre of mass inside the body (|offset| < 0.05 m)"),
        (with(r#""dispersions": [{"field": "spacecraft.com_offset_m", "dist": "fixed", "value": [0, 0, 0.2]}]"#), "dispersions[0].value: spacecraft.com_offset_m[2] = 0.2: expected a centre of mass inside the body (|offset| < 0.15 m)"),
        // Empty sweep, zero runs, reversed bounds, grids too large to run.
        (r#"{"seed": 1, "runs_per_point": 4, "grid": [{"field": "initial.rate_deg_s", "values": []}]}"#.into(), "grid[0].values = []: expected at least one value"),
        (r#"{"seed": 1, "runs_per_point": 0}"#.into(), "runs_per_point = 0: expected a positive integer"),
        (with(r#""dispersions": [{"field": "orbit.raan_deg", "dist": "uniform", "low": 10, "high": 5}]"#), "dispersions[0].high = 5: expected a value above low (10)"),
        (r#"{"seed": 1, "runs_per_point": 4, "grid": [{"field": "initial.rate_deg_s", "from": 40, "to": 5, "step": 5}]}"#.into(), "grid[0].to = 5: expected a value >= from (40)"),
        (with(r#""dispersions": [{"field": "orbit.raan_deg", "dist": "truncated_normal", "mean": 0, "sigma": 1, "low": 3, "high": -3}]"#), "dispersions[0].high = -3: expected a value above low (3)"),
        (
            r#"{"seed": 1, "runs_per_point": 4, "grid": [{"field": "orbit.raan_deg", "from": 0, "to": 999, "step": 1}, {"field": "orbit.inclination_deg", "from": 0, "to": 9990, "step": 10}, {"field": "initial.rate_deg_s", "values": [1, 2]}]}"#.into(),
            "grid = 2000000 points (1000 x 1000 x 2): expected at most 1000000 grid points (a grid too large to run)",
        ),
        (r#"{"seed": 1, "runs_per_point": 2000000000}"#.into(), "runs_per_point = 2000000000: expected at most 1000000000 runs in all (1 grid points)"),
        (
            r#"{"seed": 1, "runs_per_point": 60000000, "sampling": "latin_hypercube", "dispersions": [{"field": "initial.axis", "dist": "normal", "mean": 0, "sigma": 1}]}"#.into(),
            "sampling = \"latin_hypercube\": expected at most 100000000 strata held in memory (60000000 runs x 3 stratified dimensions here)",
        ),
        // A grid value that makes the scenario invalid, an empty choice, a bad requirement.
        (r#"{"seed": 1, "runs_per_point": 4, "grid": [{"field": "initial.rate_deg_s", "values": [5, -5]}]}"#.into(), "grid[0].values[1]: initial.rate_deg_s = -5: expected a number >= 0"),
        (with(r#""dispersions": [{"field": "mission.mode", "dist": "choice", "values": []}]"#), "dispersions[0].values = []: expected a non-empty list of values"),
        (with(r#""requirement": {"min_pass_rate": 95}"#), "requirement.min_pass_rate = 95: expected a pass rate in (0, 1], e.g. 0.99 (not a percentage)"),
        (with(r#""chunk_size": 0"#), "chunk_size = 0: expected a positive integer"),
        ("".into(), "not valid JSON at line 1 column 0: EOF while parsing a value"),
        // Values that validated once but could not run (found by tests/robust_fuzz.rs).
        (
            with(r#""dispersions": [{"field": "epoch_utc", "dist": "uniform", "low": 0, "high": 1e300, "op": "add"}]"#),
            "dispersions[0] = offsets up to 1e300 s: expected epoch offsets within +-3.2e11 s (10 000 years), so that the epoch stays a date",
        ),
        (
            with(r#""base": {"set": {"environment.interpolation_step_s": 1e-300}}"#),
            "base: environment.interpolation_step_s = 1e-300: expected at least simulation.step_s = 0.1 s (nodes closer than the step cannot help; null evaluates exactly at every step)",
        ),
        (
            with(r#""base": {"set": {"environment.interpolation_step_s": 0.001}}"#),
            "base: environment.interpolation_step_s = 0.001: expected at least simulation.step_s = 0.1 s",
        ),
        (
            with(r#""base": {"set": {"simulation.duration_s": 9000000, "environment.interpolation_step_s": 1}}"#),
            "base: environment.interpolation_step_s = 1: expected an interval giving at most 2e6 exact nodes over the 9000000 s run",
        ),
    ]
}

#[test]
fn bad_campaign_files_exit_2_name_the_path_and_write_nothing() {
    let dir = scratch("bad_input");
    for (name, text) in SCENARIOS {
        std::fs::write(dir.join(name), text).unwrap();
    }
    let cases = campaign_cases();
    assert!(cases.len() >= 25, "{} cases", cases.len());
    let mut failures = Vec::new();
    for (i, (text, expected)) in cases.iter().enumerate() {
        let file = dir.join(format!("bad_{i:02}.json"));
        std::fs::write(&file, text).unwrap();
        // `validate` reports the same error with the same code (and is asked first, so
        // that a file wrongly accepted is never run: some would run for hours).
        let v = adcs(&["validate", file.to_str().unwrap()], &[]);
        if v.status.code() != Some(2) || !stderr(&v).contains(expected) {
            failures.push(format!(
                "case {i}: validate: exit {:?}: {}\n  expected: {expected}",
                v.status.code(),
                stderr(&v).trim()
            ));
            if v.status.code() == Some(0) {
                continue;
            }
        }
        let out = dir.join(format!("out_{i:02}"));
        let o = adcs(
            &[
                "run",
                file.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ],
            &[],
        );
        let err = stderr(&o);
        if o.status.code() != Some(2) || !err.contains(expected) || out.exists() {
            failures.push(format!(
                "case {i}: exit {:?}, --out created: {}\n  file:     {text}\n  error:    {}\n  expected: {expected}",
                o.status.code(),
                out.exists(),
                err.trim()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} bad files:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

#[test]
fn bad_command_line_exits_2_and_writes_nothing() {
    let dir = scratch("bad_args");
    let file = dir.join("ok.json");
    std::fs::write(&file, r#"{"seed": 1, "runs_per_point": 8, "chunk_size": 4, "base": {"set": {"simulation.duration_s": 10}}}"#).unwrap();
    let f = file.to_str().unwrap();
    let out = dir.join("out");
    let o = out.to_str().unwrap();
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (vec!["--shard", "3/2"], "--shard 3/2: expected 1 <= K <= N"),
        (vec!["--shard", "0/2"], "--shard 0/2: expected 1 <= K <= N"),
        (vec!["--shard", "1/0"], "--shard 1/0: expected 1 <= K <= N"),
        (vec!["--shard", "2"], "--shard 2: expected K/N, e.g. 2/8"),
        (
            vec!["--shard", "a/2"],
            "--shard a/2: K is not a positive integer",
        ),
        // More shards than chunks is valid (issue 7: any N; such a shard has no run).
        (vec!["--threads", "0"], "--threads 0: expected at least 1"),
    ];
    for (extra, expected) in cases {
        let mut args = vec!["run", f, "--out", o];
        args.extend(extra.iter().copied());
        let r = adcs(&args, &[]);
        assert_eq!(r.status.code(), Some(2), "{extra:?}: {}", stderr(&r));
        assert!(
            stderr(&r).contains(expected),
            "{extra:?}: expected `{expected}` in {}",
            stderr(&r)
        );
        assert!(!out.exists(), "{extra:?} wrote {}", out.display());
    }
    // Scenario files given to `sim`: exit 2, no time history written.
    let traj = dir.join("traj.parquet");
    for (text, expected) in [
        (
            r#"{"simulation": {"step_s": -0.1}}"#,
            "simulation.step_s = -0.1: expected a positive number",
        ),
        (
            r#"{"spacecraft": {"mass_kg": -1}}"#,
            "spacecraft.mass_kg = -1: expected a positive number",
        ),
        (
            r#"{"spacecraft": {"inertia_kg_m2": [[0.3, 0, 0], [0, 0.1, 0], [0, 0, 0.1]]}}"#,
            "triangle inequality",
        ),
        (
            r#"{"spacecraft": {"dimensions_m": [0.1, 0.1, 0.1], "com_offset_m": [0, 0.07, 0]}}"#,
            "spacecraft.com_offset_m[1] = 0.07: expected a centre of mass inside the body",
        ),
        (
            r#"{"initial": {"rate_deg": 3}}"#,
            "initial.rate_deg: unknown field (did you mean `rate_deg_s`?)",
        ),
    ] {
        let s = dir.join("scenario.json");
        std::fs::write(&s, text).unwrap();
        let r = adcs(
            &[
                "sim",
                "--scenario",
                s.to_str().unwrap(),
                "--out",
                traj.to_str().unwrap(),
            ],
            &[],
        );
        assert_eq!(r.status.code(), Some(2), "{text}: {}", stderr(&r));
        assert!(
            stderr(&r).contains(expected),
            "{text}: expected `{expected}` in {}",
            stderr(&r)
        );
        assert!(!traj.exists());
    }
}
