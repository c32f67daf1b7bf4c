//! `adcs-mc search`: the campaign turned into a search by the command's options, the
//! command that continues it, and the answer as it is printed.

use super::{Loaded, path_word};
use crate::campaign::runner::Searched;
use crate::campaign::search::design::Settings;
use crate::campaign::search::layout::{self, Request};
use crate::campaign::spec::Campaign;
use serde_json::Value;
use std::path::Path;

/// Options that do not make a search of the campaign (exit code 2).
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct SearchCommandError {
    pub path: String,
    pub message: String,
}

/// The search's options as given on the command line.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchOptions {
    pub field: String,
    pub from: Option<f64>,
    pub to: Option<f64>,
    pub reliability: f64,
    pub confidence: Option<f64>,
    pub tolerance: f64,
    pub budget: u64,
}

/// A search ready to run.
#[derive(Debug)]
pub struct PreparedSearch {
    /// The campaign with the search's lattice as its grid.
    pub campaign: Campaign,
    /// The campaign file's text.
    pub text: String,
    pub settings: Settings,
    /// The command that continues it, with every setting spelled out (the range as
    /// resolved), so that it continues the same search.
    pub resume_command: String,
}

/// Makes a search of the campaign read from `campaign_path`, into `out`.
pub fn prepare(
    loaded: Loaded,
    campaign_path: &Path,
    out: &Path,
    o: &SearchOptions,
) -> Result<PreparedSearch, SearchCommandError> {
    let req = Request {
        field: Some(o.field.clone()),
        from: o.from,
        to: o.to,
        reliability: o.reliability,
        confidence: o.confidence,
        tolerance: Some(o.tolerance),
        budget: Some(o.budget),
    };
    let (c, settings) =
        layout::prepare(loaded.campaign, &req).map_err(|message| SearchCommandError {
            path: campaign_path.display().to_string(),
            message,
        })?;
    let resume_command = resume_command(campaign_path, out, o, &settings, &c);
    Ok(PreparedSearch {
        campaign: c,
        text: loaded.text,
        settings,
        resume_command,
    })
}

/// The command that continues the search `c` (prepared with `settings`).
fn resume_command(
    campaign: &Path,
    out: &Path,
    o: &SearchOptions,
    settings: &Settings,
    c: &Campaign,
) -> String {
    continue_search(
        campaign,
        out,
        &Continue {
            reliability: settings.reliability,
            field: &o.field,
            budget: settings.budget,
            tolerance: settings.tolerance,
            from: end(c.grid[0].values.first()),
            to: end(c.grid[0].values.last()),
            confidence: o.confidence,
        },
    )
}

/// The settings a continued search must repeat.
pub(super) struct Continue<'a> {
    pub reliability: f64,
    pub field: &'a str,
    pub budget: u64,
    pub tolerance: f64,
    pub from: String,
    pub to: String,
    pub confidence: Option<f64>,
}

/// The command that continues a search (here and in `adcs-mc status`).
pub(super) fn continue_search(campaign: &Path, out: &Path, k: &Continue) -> String {
    let mut cmd = format!(
        "adcs-mc search {} --out {} --reliability {} --field {} --budget {} --tolerance {} --from {} --to {}",
        path_word(campaign),
        path_word(out),
        k.reliability,
        crate::campaign::slurm::shell_quote(k.field),
        k.budget,
        k.tolerance,
        k.from,
        k.to,
    );
    if let Some(conf) = k.confidence {
        cmd.push_str(&format!(" --confidence {conf}"));
    }
    cmd.push_str(" --resume");
    cmd
}

/// An end of the lattice as the command line writes it (empty for an empty axis).
fn end<T: ToString>(v: Option<&T>) -> String {
    v.map_or(String::new(), T::to_string)
}

/// What `search` prints on stdout: search.json without the history of its batches.
pub fn shown(s: &Searched) -> Value {
    let mut shown = s.json.clone();
    if let Some(o) = shown.as_object_mut() {
        o.remove("history");
    }
    shown
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options() -> SearchOptions {
        SearchOptions {
            field: layout::DEFAULT_FIELD.into(),
            from: Some(5.0),
            to: Some(40.0),
            reliability: 0.9,
            confidence: None,
            tolerance: layout::DEFAULT_TOLERANCE,
            budget: layout::DEFAULT_BUDGET,
        }
    }

    fn loaded() -> Loaded {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("campaigns/critical_rate.json");
        super::super::load_campaign(&path).unwrap()
    }

    #[test]
    fn the_resume_command_spells_out_every_setting() {
        let path = Path::new("campaigns/critical_rate.json");
        let p = prepare(loaded(), path, Path::new("out dir"), &options()).unwrap();
        assert_eq!(
            p.resume_command,
            "adcs-mc search campaigns/critical_rate.json --out 'out dir' --reliability 0.9 --field initial.rate_deg_s --budget 4000 --tolerance 0.5 --from 5.0 --to 40.0 --resume"
        );
        let o = SearchOptions {
            confidence: Some(0.9),
            ..options()
        };
        let p = prepare(loaded(), path, Path::new("o"), &o).unwrap();
        assert!(
            p.resume_command
                .ends_with(" --to 40.0 --confidence 0.9 --resume")
        );
    }

    #[test]
    fn options_that_make_no_search_name_the_campaign_file() {
        let o = SearchOptions {
            reliability: 1.5,
            ..options()
        };
        let e = prepare(loaded(), Path::new("c.json"), Path::new("o"), &o).unwrap_err();
        assert!(
            e.to_string().starts_with("c.json: --reliability 1.5"),
            "{e}"
        );
    }
}
