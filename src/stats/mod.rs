//! Statistics of the campaign engine and the report: special functions, binomial
//! confidence bounds and sample sizes, the pass-probability curve and the sequential test.
pub mod special;
