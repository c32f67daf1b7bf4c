//! Test-only access to the independent reference files in `tests/data` (unit tests
//! beside the models read them through here; integration tests have `tests/common`).

/// Header and rows (as text) of `tests/data/NAME`.
pub fn csv(name: &str) -> (Vec<String>, Vec<Vec<String>>) {
    let path = format!("{}/tests/data/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let head = lines
        .next()
        .unwrap()
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let rows = lines
        .map(|l| l.split(',').map(|s| s.trim().to_string()).collect())
        .collect();
    (head, rows)
}

/// Header and rows parsed as numbers.
pub fn numeric_csv(name: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let (head, rows) = csv(name);
    let rows = rows
        .into_iter()
        .map(|r| r.iter().map(|x| x.parse().unwrap()).collect())
        .collect();
    (head, rows)
}

/// Index of column `name`.
pub fn col(head: &[String], name: &str) -> usize {
    head.iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}
