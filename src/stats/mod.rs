//! Statistics of the campaign engine and the report: special functions, the standard
//! normal, binomial confidence bounds and sample sizes, the pass-probability curve and the
//! sequential test.
pub mod beta;
pub mod binomial;
pub mod glm;
pub mod normal;
pub mod special;
pub mod sprt;

/// A confidence or probability as a percentage for text: 0.95 -> "95 %", 0.975 ->
/// "97.5 %", 0.999 -> "99.9 %".
pub fn percent(p: f64) -> String {
    let s = format!("{:.4}", 100.0 * p);
    let s = s.trim_end_matches('0').trim_end_matches('.');
    format!("{s} %")
}
