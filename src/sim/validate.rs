//! The whole check of a scenario: its own fields ([`Scenario::validate_fields`]) and the
//! models' domains, which only the models know (the epoch's calendar, the magnetic field
//! model's degree and dates). Here, above the scenario and the models, so that the
//! scenario imports none of them.

use crate::env::igrf;
use crate::env::time::Epoch;
use crate::scenario::{FieldModelKind, Scenario, ScenarioError, invalid};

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
