//! The whole check of a scenario: its own fields ([`Scenario::validate_fields`]) and the
//! models' domains, which only the models know (the epoch's calendar, the magnetic field
//! model's degree and dates). Here, above the scenario and the models, so that the
//! scenario imports none of them.

use crate::env::igrf;
use crate::env::time::Epoch;
use crate::scenario::validate::num;
use crate::scenario::{FieldModelKind, Scenario, ScenarioError, invalid, period_in_steps};
use crate::sim::record::NCOLS;

impl Scenario {
    /// Physical and numerical validity of every field, and a run within the models'
    /// domains: errors name the JSON path, the value and what was expected.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        Epoch::parse_iso8601(&self.epoch_utc).map_err(|e| {
            invalid(
                "epoch_utc",
                format!("\"{}\"", self.epoch_utc),
                &format!("an ISO 8601 UTC date ({e})"),
            )
        })?;
        self.validate_fields()?;
        if let Some(n) = self.fsw.mekf.field_degree
            && !(1..=igrf::NMAX).contains(&n)
        {
            return Err(invalid(
                "fsw.mekf.field_degree",
                n,
                "a degree from 1 to 13, or null for the truth model's field",
            ));
        }
        self.check_field_model_validity()
    }

    /// The run's dates, from `epoch_utc` to its end after `step_count() * step_s`, lie
    /// within the magnetic field model's validity (the environment refuses a date
    /// outside it, so that every run would end as an error). Called last by
    /// `Scenario::validate`, once the epoch and the duration are known to be valid.
    fn check_field_model_validity(&self) -> Result<(), ScenarioError> {
        let Ok(epoch) = Epoch::parse_iso8601(&self.epoch_utc) else {
            return Ok(()); // reported by validate's first check
        };
        let kind = self.environment.magnetic_field;
        let generation = kind.igrf_generation();
        let (first, last) = igrf::model(generation).validity();
        let model = match kind {
            FieldModelKind::Dipole => format!(
                "the dipole field ({}'s first-degree terms)",
                generation.name()
            ),
            _ => generation.name().to_string(),
        };
        let within = format!(
            "the validity of {model} (environment.magnetic_field = \"{}\"), {first:.1} to {last:.1} in decimal years",
            kind.file_name()
        );
        let start = epoch.decimal_year();
        if !(first..=last).contains(&start) {
            return Err(invalid(
                "epoch_utc",
                format!("\"{}\"", self.epoch_utc),
                &format!("a date within {within} (this one is {start:.4})"),
            ));
        }
        let duration_s = self.step_count() as f64 * self.simulation.step_s;
        let end = epoch.plus_seconds(duration_s).decimal_year();
        if !(first..=last).contains(&end) {
            return Err(invalid(
                "epoch_utc",
                format!("\"{}\"", self.epoch_utc),
                &format!(
                    "a run within {within} (the run of {duration_s} s from this epoch ends at {end:.4})"
                ),
            ));
        }
        Ok(())
    }
}

/// The most memory a time history (`sim --out`, `rerun --out`) may take: 4 GiB, so that
/// a history that cannot fit is refused before the run instead of aborting the process
/// part-way through allocating it.
pub const MAX_HISTORY_BYTES: u64 = 4 << 30;

/// Bytes of one history row while it is written: the recorded row (every numeric
/// column as a double, the mode's text and two flags) and its copy as the Parquet
/// writer's table, both held at once.
pub const HISTORY_ROW_BYTES: u64 = 2 * (NCOLS as u64 * 8 + 16 + 2);

impl Scenario {
    /// Rows of the run's full time history: one every `simulation.sample_s`, plus the
    /// first and the last (as [`crate::sim::simulator::Simulator::sample_count`]). Call
    /// on a validated scenario.
    pub fn history_rows(&self) -> u64 {
        let every = period_in_steps(
            "simulation.sample_s",
            self.simulation.sample_s,
            self.simulation.step_s,
        )
        .unwrap_or(1);
        self.step_count() / every + 2
    }

    /// The run's time history fits in [`MAX_HISTORY_BYTES`]: otherwise an error naming
    /// the estimate, the limit and the two fields that shorten it.
    pub fn check_history_size(&self) -> Result<(), ScenarioError> {
        let rows = self.history_rows();
        let bytes = rows.saturating_mul(HISTORY_ROW_BYTES);
        if bytes <= MAX_HISTORY_BYTES {
            return Ok(());
        }
        let gib = |b: u64| format!("{:.1} GiB", b as f64 / (1u64 << 30) as f64);
        Err(invalid(
            "simulation.sample_s",
            num(self.simulation.sample_s),
            &format!(
                "a time history that fits in memory: {rows} rows x {NCOLS} columns need about {} (limit {}); \
                 record fewer rows with a coarser simulation.sample_s (--sample-s) or simulate less \
                 (a shorter simulation.duration_s or --orbits)",
                gib(bytes),
                gib(MAX_HISTORY_BYTES)
            ),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_history_fits_and_a_long_finely_sampled_one_does_not() {
        let mut s = Scenario::default();
        s.validate().unwrap();
        s.check_history_size().unwrap();
        s.simulation.duration_s = Some(1e6);
        s.simulation.sample_s = s.simulation.step_s;
        s.validate().unwrap();
        let e = s.check_history_size().unwrap_err().to_string();
        assert!(e.starts_with("simulation.sample_s = "), "{e}");
        assert!(e.contains("limit 4.0 GiB"), "{e}");
    }
}
