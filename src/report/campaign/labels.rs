//! Column names, numbers and p-values as people read them in the figures and the index.

/// Readable name of a grid or input column: the section prefix dropped, underscores as
/// spaces and the unit suffix in parentheses ("spacecraft_com_offset_x_m" -> "com offset
/// x (m)").
pub fn pretty(column: &str) -> String {
    if column == crate::campaign::spec::RATE_COLUMN {
        return "Initial tumble rate (deg/s)".into();
    }
    let mut stem = column;
    for p in [
        "initial_",
        "spacecraft_",
        "sensors_",
        "actuators_",
        "environment_",
        "orbit_",
        "simulation_",
        "fsw_",
        "control_",
    ] {
        if let Some(r) = stem.strip_prefix(p) {
            stem = r;
            break;
        }
    }
    let mut unit = None;
    if let Some((r, (_, u))) = crate::campaign::spec::unit_suffix(stem) {
        // A unit people do not read as one (`rtHz`) stays in the name.
        if u.is_some() {
            stem = r;
            unit = u;
        }
    }
    let name = stem.replace('_', " ");
    match unit {
        Some(u) => format!("{name} ({u})"),
        None => name,
    }
}

pub(super) fn pct(v: &[f64]) -> Vec<f64> {
    v.iter().map(|x| 100.0 * x).collect()
}

pub(super) fn num(x: f64) -> String {
    if !x.is_finite() {
        return "n/a".into();
    }
    let a = x.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        return format!("{x:.2e}");
    }
    let d = if a == 0.0 {
        0
    } else {
        (3 - a.log10().floor() as i32).clamp(0, 6) as usize
    };
    let s = format!("{x:.d$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// A p-value for people, with its relation: "= 0.0322", "< 1e-15" (below what the
/// tail computation resolves).
pub(super) fn p_text(p: f64) -> String {
    if !p.is_finite() {
        "n/a".into()
    } else if p < 1e-15 {
        "< 1e-15".into()
    } else if p < 1e-4 {
        format!("= {p:.1e}")
    } else {
        format!("= {p:.4}")
    }
}

/// Three significant digits, trailing zeros dropped ("17.5", "0.512", "130").
pub(super) fn sig3(x: f64) -> String {
    if !x.is_finite() {
        return "n/a".into();
    }
    if x == 0.0 {
        return "0".into();
    }
    let d = (2 - x.abs().log10().floor() as i32).clamp(0, 8) as usize;
    let s = format!("{x:.d$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}
