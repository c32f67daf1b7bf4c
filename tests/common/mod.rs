//! Helpers shared by the integration tests.
#![allow(dead_code)]

/// A CSV file of `tests/data` as its header and rows of numbers.
pub fn read_csv(name: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let head: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.trim().parse::<f64>().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    (head, rows)
}

/// Column index by name.
pub fn col(head: &[String], name: &str) -> usize {
    head.iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

/// One run of scenario `s` with its whole time history.
pub fn run_with_history(
    s: &adcs_mc::scenario::Scenario,
) -> (
    adcs_mc::sim::record::RunOutcome,
    adcs_mc::sim::record::Trajectory,
) {
    let sim = adcs_mc::sim::simulator::Simulator::new(s).unwrap();
    let mut tr = adcs_mc::sim::record::Trajectory::with_capacity(sim.sample_count());
    let o = sim.run(Some(&mut tr));
    (o, tr)
}

/// The three history columns from `name` on (x, y, z) of a row.
pub fn row_v3(row: &[f64], name: &str) -> nalgebra::Vector3<f64> {
    let i = adcs_mc::sim::record::column_index(name).unwrap();
    nalgebra::Vector3::new(row[i], row[i + 1], row[i + 2])
}
