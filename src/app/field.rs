//! `adcs-mc field`: the geomagnetic field at a geodetic (WGS-84) point and date.

use crate::env::igrf::{self, IgrfError, IgrfGeneration};
use crate::env::time::{Epoch, TimeError};
use serde_json::{Value, json};

/// The field model asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldModel {
    Igrf(IgrfGeneration),
    /// The IGRF's centred dipole.
    Dipole,
}

/// Input `field` cannot evaluate (exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum FieldError {
    #[error("--date: {0}")]
    Date(#[source] TimeError),
    #[error(transparent)]
    Model(#[from] IgrfError),
}

/// The field at UTC `date` (ISO 8601) and the point, in nT, as `field` prints it:
/// `north_nT`, `east_nT`, `down_nT`, `total_nT`.
pub fn field(
    date: &str,
    lat_deg: f64,
    lon_deg: f64,
    alt_km: f64,
    model: FieldModel,
) -> Result<Value, FieldError> {
    let year = Epoch::parse_iso8601(date)
        .map_err(FieldError::Date)?
        .decimal_year();
    let n = match model {
        FieldModel::Igrf(g) => igrf::field_ned_geodetic(g, year, lat_deg, lon_deg, alt_km),
        FieldModel::Dipole => igrf::dipole_ned_geodetic(year, lat_deg, lon_deg, alt_km),
    }?;
    Ok(json!({
        "north_nT": n.north_nt, "east_nT": n.east_nt, "down_nT": n.down_nt, "total_nT": n.total_nt,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_field_has_its_four_components_and_a_consistent_total() {
        let j = field(
            "2025-03-20",
            45.0,
            7.0,
            500.0,
            FieldModel::Igrf(IgrfGeneration::Igrf14),
        )
        .unwrap();
        let c = |k: &str| j[k].as_f64().unwrap();
        let total = (c("north_nT").powi(2) + c("east_nT").powi(2) + c("down_nT").powi(2)).sqrt();
        assert!((total - c("total_nT")).abs() < 1e-6 * total, "{j}");
        assert!(c("total_nT") > 20_000.0 && c("total_nT") < 60_000.0, "{j}");
    }

    #[test]
    fn a_bad_date_is_said_as_the_option() {
        let e = field("2025-13-40", 0.0, 0.0, 500.0, FieldModel::Dipole).unwrap_err();
        assert!(matches!(e, FieldError::Date(_)));
        assert!(e.to_string().starts_with("--date: invalid UTC time"), "{e}");
    }
}
