//! `adcs-mc plot`: the figures of one run's time history, with the limits of the run's
//! own scenario (stored in the history) unless a scenario file is named, and a subtitle
//! saying which. Here with the renderer, outside the build identity: nothing of it
//! reaches a campaign's tables.

use super::trajectory::{History, Limits, PlotOptions, plot_trajectory, with_overrides};
use super::{Format, PlotError};
use crate::cli::{InputError, SimOverrides, build_scenario};
use crate::scenario::{Scenario, ScenarioError};
use std::path::{Path, PathBuf};

/// Why `plot` drew nothing.
#[derive(Debug, thiserror::Error)]
pub enum PlotCommandError {
    /// The overrides do not apply to the history's scenario (exit code 2).
    #[error(transparent)]
    Overrides(#[from] ScenarioError),
    /// The named scenario file or its overrides are wrong (exit code 2).
    #[error(transparent)]
    Scenario(#[from] InputError),
    #[error(transparent)]
    Plot(#[from] PlotError),
}

impl PlotCommandError {
    /// Whether the error is the user's input (exit code 2) rather than a runtime failure.
    pub fn is_input(&self) -> bool {
        match self {
            PlotCommandError::Overrides(_) | PlotCommandError::Scenario(_) => true,
            PlotCommandError::Plot(e) => e.is_input(),
        }
    }
}

/// What `plot` is asked to draw.
#[derive(Debug, Clone)]
pub struct PlotRequest<'a> {
    /// The time history's file (its name heads the subtitle).
    pub traj: &'a Path,
    pub out: &'a Path,
    pub format: Format,
    pub width: u32,
    pub height: u32,
    /// The scenario file whose limits to draw (None: the history's own).
    pub scenario: Option<&'a Path>,
    /// Scenario overrides, applied to that scenario.
    pub sets: &'a [String],
}

/// The note said when the limits fall back to the reference scenario's: no file named
/// and none stored in the history.
pub fn missing_scenario_note(req: &PlotRequest, history: &History) -> Option<String> {
    (req.scenario.is_none() && history.scenario.is_none()).then(|| {
        format!(
            "note: {} carries no scenario (written before histories did); drawing the reference scenario's limits",
            req.traj.display()
        )
    })
}

/// The scenario whose limits the figures draw, and where they come from.
pub fn limits_scenario(
    req: &PlotRequest,
    history: &History,
) -> Result<(Scenario, String), PlotCommandError> {
    if let (None, Some(own)) = (req.scenario, &history.scenario) {
        let s = with_overrides(own, req.sets)?;
        // Said as before for the reference run itself.
        let from = if s == Scenario::default() {
            "limits of the reference scenario"
        } else {
            "limits of the scenario stored in the history"
        };
        return Ok((s, from.to_string()));
    }
    let o = SimOverrides {
        sets: req.sets.to_vec(),
        ..Default::default()
    };
    let s = build_scenario(req.scenario, &o)?;
    let from = match req.scenario {
        Some(p) => format!("limits of {}", p.display()),
        None => "limits of the reference scenario".to_string(),
    };
    Ok((s, from))
}

/// Draws the figures of `history` (read from `req.traj`); returns the files written.
pub fn plot(req: &PlotRequest, history: &History) -> Result<Vec<PathBuf>, PlotCommandError> {
    let (s, limits_from) = limits_scenario(req, history)?;
    let label = req
        .traj
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let opts = PlotOptions {
        format: req.format,
        width: req.width,
        height: req.height,
        subtitle: Some(format!("{label} · {limits_from}")),
    };
    Ok(plot_trajectory(
        &history.frame,
        &Limits::from_scenario(&s),
        req.out,
        &opts,
    )?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use polars::prelude::DataFrame;

    fn request<'a>(scenario: Option<&'a Path>, sets: &'a [String]) -> PlotRequest<'a> {
        PlotRequest {
            traj: Path::new("runs/h.parquet"),
            out: Path::new("figs"),
            format: Format::Png,
            width: 800,
            height: 600,
            scenario,
            sets,
        }
    }

    fn history(scenario: Option<Scenario>) -> History {
        History {
            frame: DataFrame::empty(),
            scenario,
        }
    }

    #[test]
    fn the_limits_are_the_histories_own_unless_a_file_is_named() {
        let none: [String; 0] = [];
        let h = history(Some(Scenario::default()));
        let r = request(None, &none);
        assert_eq!(missing_scenario_note(&r, &h), None);
        let (_, from) = limits_scenario(&r, &h).unwrap();
        assert_eq!(from, "limits of the reference scenario");
        let sets = ["spacecraft.mass_kg=9".to_string()];
        let (s, from) = limits_scenario(&request(None, &sets), &h).unwrap();
        assert_eq!(s.spacecraft.mass_kg, 9.0);
        assert_eq!(from, "limits of the scenario stored in the history");
    }

    #[test]
    fn a_history_without_its_scenario_gets_the_reference_limits_and_a_note() {
        let none: [String; 0] = [];
        let h = history(None);
        let r = request(None, &none);
        assert_eq!(
            missing_scenario_note(&r, &h).as_deref(),
            Some(
                "note: runs/h.parquet carries no scenario (written before histories did); drawing the reference scenario's limits"
            )
        );
        let (s, from) = limits_scenario(&r, &h).unwrap();
        assert_eq!(s, Scenario::default());
        assert_eq!(from, "limits of the reference scenario");
        let bad = ["spacecraft.mass_kgg=9".to_string()];
        let e = limits_scenario(&request(None, &bad), &h).unwrap_err();
        assert!(e.is_input(), "{e}");
    }
}
