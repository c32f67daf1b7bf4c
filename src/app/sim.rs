//! `adcs-mc sim`: one run of a resolved scenario, its outcome as JSON and optionally its
//! time history.

use crate::scenario::Scenario;
use crate::sim::parquet::{TableError, write_trajectory};
use crate::sim::record::{Trajectory, outcome_json};
use crate::sim::simulator::{SimError, Simulator};
use serde_json::{Value, json};
use std::path::Path;

/// A run that could not be written (exit code 1).
#[derive(Debug, thiserror::Error)]
pub enum SimCommandError {
    #[error("writing the time history: {0}")]
    History(#[source] TableError),
}

/// One run of a scenario, built and ready.
pub struct SimRun {
    scenario: Scenario,
    sim: Simulator,
}

impl SimRun {
    /// Builds the simulator of `scenario` (an error is the scenario's: exit code 2).
    pub fn new(scenario: Scenario) -> Result<Self, SimError> {
        let sim = Simulator::new(&scenario)?;
        Ok(Self { scenario, sim })
    }

    /// Runs it (the time history written to `history` when given) and returns what
    /// `sim` prints: the outcome, the scenario's name, the detumbling gain and the wall
    /// time.
    pub fn run(&self, history: Option<&Path>) -> Result<Value, SimCommandError> {
        let start = std::time::Instant::now();
        let outcome = match history {
            Some(path) => {
                let mut tr = Trajectory::with_capacity(self.sim.sample_count());
                let outcome = self.sim.run(Some(&mut tr));
                write_trajectory(&tr, &self.scenario, path).map_err(SimCommandError::History)?;
                outcome
            }
            None => self.sim.run(None),
        };
        let mut j = outcome_json(&outcome);
        j["scenario"] = Value::String(self.scenario.name.clone());
        j["detumble_gain_Nms"] = json!(self.sim.fsw.detumble_gain);
        j["wall_time_s"] = json!(start.elapsed().as_secs_f64());
        Ok(j)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_short_run_says_its_scenario_and_outcome() {
        let mut s = Scenario::default();
        s.simulation.duration_orbits = 0.01;
        let j = SimRun::new(s).unwrap().run(None).unwrap();
        assert_eq!(j["scenario"], Scenario::default().name.as_str());
        assert!(j["wall_time_s"].as_f64().unwrap() >= 0.0);
        assert!(j["detumble_gain_Nms"].as_f64().unwrap() > 0.0);
        assert!(j.get("passed").is_some(), "{j}");
    }
}
