//! Mode logic: detumbling, Sun tracking, and the mission hand-over between them
//! (reference scenario, "Control": detumble, then switch to Sun tracking once |w| has
//! stayed below a threshold for a dwell time). The flight software decides on the
//! *measured* rate, the only one it has.

use crate::scenario::MissionMode;
use serde::Serialize;

/// The active control mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    Detumble,
    Track,
}

impl Mode {
    pub fn name(self) -> &'static str {
        match self {
            Mode::Detumble => "detumble",
            Mode::Track => "track",
        }
    }
}

/// Hand-over state machine.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeLogic {
    pub mission: MissionMode,
    pub threshold_rad_s: f64,
    pub dwell_s: f64,
    pub mode: Mode,
    /// Start of the current stretch with the measured rate below the threshold.
    below_since: Option<f64>,
    /// Time tracking started (0 in track mode, the hand-over time in mission mode).
    pub tracking_since: Option<f64>,
}

impl ModeLogic {
    pub fn new(mission: MissionMode, threshold_rad_s: f64, dwell_s: f64) -> Self {
        let (mode, tracking_since) = match mission {
            MissionMode::Track => (Mode::Track, Some(0.0)),
            _ => (Mode::Detumble, None),
        };
        Self {
            mission,
            threshold_rad_s,
            dwell_s,
            mode,
            below_since: None,
            tracking_since,
        }
    }

    /// Updates the mode at time `t` from the measured rate magnitude; returns the mode.
    pub fn update(&mut self, t: f64, measured_rate: f64) -> Mode {
        if self.mission == MissionMode::Mission && self.mode == Mode::Detumble {
            if measured_rate < self.threshold_rad_s {
                let since = *self.below_since.get_or_insert(t);
                if t - since >= self.dwell_s - 1e-9 {
                    self.mode = Mode::Track;
                    self.tracking_since = Some(t);
                }
            } else {
                self.below_since = None;
            }
        }
        self.mode
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Hand-over happens after exactly `dwell` seconds below the threshold; a spike
    /// above restarts the dwell; detumble-only and track-only never switch.
    #[test]
    fn handover_after_dwell() {
        let mut m = ModeLogic::new(MissionMode::Mission, 0.01, 5.0);
        assert_eq!(m.update(0.0, 0.005), Mode::Detumble);
        assert_eq!(m.update(3.0, 0.02), Mode::Detumble);
        assert_eq!(m.update(4.0, 0.005), Mode::Detumble);
        assert_eq!(m.update(8.9, 0.005), Mode::Detumble);
        assert_eq!(m.update(9.0, 0.005), Mode::Track);
        assert_eq!(m.tracking_since, Some(9.0));
        assert_eq!(m.update(10.0, 1.0), Mode::Track);
        let mut d = ModeLogic::new(MissionMode::Detumble, 0.01, 0.0);
        assert_eq!(d.update(100.0, 0.0), Mode::Detumble);
        let t = ModeLogic::new(MissionMode::Track, 0.01, 0.0);
        assert_eq!((t.mode, t.tracking_since), (Mode::Track, Some(0.0)));
    }
}
