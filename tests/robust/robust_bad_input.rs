//! Bad input, end to end: each bad campaign or scenario file below is written to disk
//! and given to the real binary; the run must exit with code 2, print an error that
//! names the JSON path, the value and what was expected (checked as the exact text
//! given here, a substring of the message), and write nothing at all (the --out
//! directory is not even created).
//!
//! Tolerance: exact text. A changed message must be changed here on purpose.

use crate::robust_support;

use robust_support::*;

/// The scenario files some campaigns below refer to (`base.scenario`).
const SCENARIOS: &[(&str, &str)] = &[
    ("unknown_key.json", r#"{"spacecraft": {"mass_kgg": 9}}"#),
    ("wrong_type.json", r#"{"orbit": {"eccentricity": "small"}}"#),
    ("nan.json", "{\"spacecraft\": {\n  \"mass_kg\": NaN\n}}"),
    ("not_json.json", r#"{"spacecraft": {"mass_kg": 9,}}"#),
    (
        "dup_key.json",
        r#"{"spacecraft": {"mass_kg": 9, "mass_kg": 4}}"#,
    ),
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
        (with(r#""base": {"set": {"fsw.mekf.field_degree": 14}}"#), "base: fsw.mekf.field_degree = 14: expected a degree from 1 to 13, or null for the truth model's field"),
        (with(r#""base": {"set": {"fsw.mekf.initial_bias_sigma_rad_s": 0}}"#), "base: fsw.mekf.initial_bias_sigma_rad_s = 0: expected a positive number"),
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
        // Values that validated once but could not run (found by tests/robust/robust_fuzz.rs).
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
        // A key twice in one object (JSON readers keep one value silently), in the
        // campaign or in its scenario file.
        (r#"{"seed": 1, "runs_per_point": 4, "seed": 2}"#.into(), "seed: duplicated key (it appears more than once in its object"),
        (with(r#""dispersions": [{"field": "orbit.raan_deg", "dist": "uniform", "low": 0, "high": 1, "low": 0.5}]"#), "dispersions[0].low: duplicated key"),
        (with(r#""base": {"scenario": "dup_key.json"}"#), "base.scenario (\"dup_key.json\"): spacecraft.mass_kg: duplicated key"),
        (with(r#""base": {"scenario": {"initial": {"rate_deg_s": 5}, "initial": {"axis": [1, 0, 0]}}}"#), "base.scenario.initial: duplicated key"),
        // Epochs outside the magnetic field model's validity: at the start, at the run's
        // end, under another model, and reachable by an epoch dispersion.
        (
            with(r#""base": {"set": {"epoch_utc": "2031-01-01T00:00:00Z"}}"#),
            "base: epoch_utc = \"2031-01-01T00:00:00Z\": expected a date within the validity of IGRF-14 (environment.magnetic_field = \"igrf14\"), 1900.0 to 2030.0 in decimal years (this one is 2031.0000)",
        ),
        (
            with(r#""base": {"set": {"epoch_utc": "2029-12-31T12:00:00Z", "simulation.duration_s": 86400}}"#),
            "base: epoch_utc = \"2029-12-31T12:00:00Z\": expected a run within the validity of IGRF-14 (environment.magnetic_field = \"igrf14\"), 1900.0 to 2030.0 in decimal years (the run of 86400 s from this epoch ends at 2030.0014)",
        ),
        (
            with(r#""base": {"set": {"environment.magnetic_field": "igrf13", "epoch_utc": "2026-01-01"}}"#),
            "base: epoch_utc = \"2026-01-01\": expected a date within the validity of IGRF-13 (environment.magnetic_field = \"igrf13\"), 1900.0 to 2025.0 in decimal years",
        ),
        (
            with(r#""dispersions": [{"field": "epoch_utc", "dist": "uniform", "low": 0, "high": 2e8, "op": "add"}]"#),
            "dispersions[0] (an offset of 200000000 s it can draw, from the base epoch \"2025-03-20T09:01:00Z\"): epoch_utc = \"2031-07-22T04:34:20Z\": expected a date within the validity of IGRF-14",
        ),
        (
            with(r#""dispersions": [{"field": "epoch_utc", "dist": "normal", "mean": 0, "sigma": 1e8, "op": "add"}]"#),
            "expected a date within the validity of IGRF-14",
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
        (
            r#"{"spacecraft": {"mass_kg": 9, "dimensions_m": [0.1, 0.2, 0.3], "mass_kg": 4}}"#,
            "spacecraft.mass_kg: duplicated key",
        ),
        (
            r#"{"actuators": {"magnetorquer": {"duty_cycle": 0}}}"#,
            "actuators.magnetorquer.duty_cycle = 0: expected a fraction of the cycle in (0, 1] (1 = coils always on)",
        ),
        (
            r#"{"control": {"detumble": {"law": "b_dot"}}}"#,
            "control.detumble.law",
        ),
        (
            r#"{"sensors": {"gyro": {"range_deg_s": -5}}}"#,
            "sensors.gyro.range_deg_s = -5: expected a positive number",
        ),
        (
            r#"{"control": {"detumble": {"gain_scale": -1}}}"#,
            "control.detumble.gain_scale = -1: expected",
        ),
        (
            r#"{"epoch_utc": "2031-01-01T00:00:00Z"}"#,
            "epoch_utc = \"2031-01-01T00:00:00Z\": expected a date within the validity of IGRF-14",
        ),
        (
            r#"{"epoch_utc": "1899-06-01", "environment": {"magnetic_field": "dipole"}}"#,
            "epoch_utc = \"1899-06-01\": expected a date within the validity of the dipole field (IGRF-14's first-degree terms) (environment.magnetic_field = \"dipole\"), 1900.0 to 2030.0",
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

/// Values in a wrong unit pass validation but are implausible together: an inertia of
/// 380 kg m^2 for a 4 kg 10 x 10 x 30 cm body (at most m (d_y^2 + d_z^2) / 4 = 0.1 kg m^2
/// with all the mass at the corners), or dimensions in millimetres. `validate`, `run`
/// and `sim` warn on stderr and go on (exit 0); the reference 6U gets no warning.
#[test]
fn implausible_inertia_warns_and_the_run_goes_on() {
    let dir = scratch("implausible");
    let heavy = r#"{"spacecraft": {"mass_kg": 4, "dimensions_m": [0.1, 0.1, 0.3], "com_offset_m": [0, 0, 0],
        "inertia_kg_m2": [[380, 0, 0], [0, 380, 0], [0, 0, 380]]}, "simulation": {"duration_s": 10}}"#;
    let millimetres = r#"{"spacecraft": {"mass_kg": 4, "dimensions_m": [100, 100, 300], "com_offset_m": [0, 0, 0],
        "inertia_kg_m2": [[0.033, 0, 0], [0, 0.033, 0], [0, 0, 0.007]]}, "simulation": {"duration_s": 10}}"#;
    let warning_380 = "spacecraft.inertia_kg_m2[0][0] = 380 kg m^2 (J_xx) is more than a spacecraft of spacecraft.mass_kg = 4 kg inside spacecraft.dimensions_m = [0.1, 0.1, 0.3] can have: at most m (d_y^2 + d_z^2) / 4 = 0.1 kg m^2";
    let warning_mm = "spacecraft.inertia_kg_m2[0][0] = 0.033 kg m^2 (J_xx) is implausibly small for spacecraft.mass_kg = 4 kg spread through spacecraft.dimensions_m = [100, 100, 300]";
    for (name, text, expected) in [
        ("heavy", heavy, Some(warning_380)),
        ("millimetres", millimetres, Some(warning_mm)),
        ("reference", r#"{"simulation": {"duration_s": 10}}"#, None),
    ] {
        let s = dir.join(format!("{name}.json"));
        std::fs::write(&s, text).unwrap();
        let c = dir.join(format!("{name}_campaign.json"));
        std::fs::write(
            &c,
            format!(r#"{{"seed": 1, "runs_per_point": 2, "base": {{"scenario": "{name}.json"}}}}"#),
        )
        .unwrap();
        let out = dir.join(format!("{name}_out"));
        let sim = ["sim", "--scenario", s.to_str().unwrap()];
        let validate = ["validate", c.to_str().unwrap()];
        let run = ["run", c.to_str().unwrap(), "--out", out.to_str().unwrap()];
        for args in [&sim[..], &validate[..], &run[..]] {
            let r = adcs(args, &[]);
            let err = stderr(&r);
            assert_eq!(r.status.code(), Some(0), "{name} {args:?}: {err}");
            match expected {
                Some(w) => assert!(
                    err.contains("warning: ") && err.contains(w),
                    "{name} {args:?}: expected a warning `{w}` in {err}"
                ),
                None => assert!(!err.contains("warning"), "{name} {args:?}: {err}"),
            }
        }
    }
}
