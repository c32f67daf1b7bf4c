//! A campaign's flight-software FMU: whether its runs use one, which, and the checks
//! that must pass before anything is written (docs/fsw-fmu.md).

use crate::campaign::spec::{Campaign, FieldRef};
use crate::fsw::fmu::{Fmu, FmuError};
use crate::scenario::FswImplementation;
use crate::scenario::setters::FMU_PARAMETER_PREFIX;
use serde_json::Value;
use std::path::Path;

/// Every field the campaign sets run by run, with the values it sets (grid axes and
/// their `with` fields; dispersions, whose values are drawn, with none).
fn varied(c: &Campaign) -> Vec<(&FieldRef, &[Value])> {
    let mut v = Vec::new();
    for a in &c.grid {
        v.push((&a.field, a.values.as_slice()));
        for w in &a.with {
            v.push((&w.field, w.values.as_slice()));
        }
    }
    for d in &c.dispersions {
        v.push((&d.field, &[][..]));
    }
    v
}

/// Whether some run of `c` runs an FMU: the base says so, or a grid axis sets
/// `fsw.implementation` to `"fmu"`.
pub fn uses_fmu(c: &Campaign) -> bool {
    c.base_scenario.fsw.implementation == FswImplementation::Fmu
        || varied(c).iter().any(|(f, vals)| {
            f.field == "fsw.implementation" && vals.iter().any(|v| v.as_str() == Some("fmu"))
        })
}

/// Why a campaign's FMU settings cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CampaignFmuError {
    #[error(transparent)]
    Fmu(#[from] FmuError),
    #[error("{field}: {message}")]
    Setting { field: String, message: String },
}

/// The FMU of `c`, read and checked (its parameters against every name the campaign
/// sets), or None when no run uses one.
pub fn open(c: &Campaign) -> Result<Option<Fmu>, CampaignFmuError> {
    if !uses_fmu(c) {
        return Ok(None);
    }
    for (f, _) in varied(c) {
        if f.field == "fsw.fmu" || f.field == "fsw.fmu.path" || f.field == "fsw.fmu.parameters" {
            return Err(CampaignFmuError::Setting {
                field: f.field.clone(),
                message: "a campaign runs one FMU: set fsw.fmu.path in base, and vary its parameters one by one (fsw.fmu.parameters.<name>)".into(),
            });
        }
        if f.field == "fsw.implementation" && c.dispersions.iter().any(|d| &d.field == f) {
            return Err(CampaignFmuError::Setting {
                field: f.field.clone(),
                message: "not a dispersion: compare the built-in flight software with the FMU on a grid axis".into(),
            });
        }
    }
    let Some(path) = &c.base_scenario.fsw.fmu.path else {
        return Err(CampaignFmuError::Setting {
            field: "fsw.fmu.path".into(),
            message: "null; the runs with fsw.implementation \"fmu\" need the .fmu file (relative to the file that names it)".into(),
        });
    };
    let fmu = Fmu::open(Path::new(path))?;
    let mut names: Vec<(String, Option<f64>)> = c
        .base_scenario
        .fsw
        .fmu
        .parameters
        .iter()
        .map(|(k, v)| (k.clone(), Some(*v)))
        .collect();
    for (f, vals) in varied(c) {
        if let Some(name) = f.field.strip_prefix(FMU_PARAMETER_PREFIX) {
            if vals.is_empty() {
                names.push((name.to_string(), None));
            }
            for v in vals {
                names.push((name.to_string(), v.as_f64()));
            }
        }
    }
    fmu.check_parameters(names.iter().map(|(n, v)| (n.as_str(), *v)))?;
    Ok(Some(fmu))
}
