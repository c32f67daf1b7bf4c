//! What a run leaves behind: the sampled time history ([`Trajectory`], one row per
//! sample, preallocated once per run) and the small summary ([`RunOutcome`]).
//!
//! A row holds the state at `t_k` with the torques and commands of the step that starts
//! there (reference scenario, "Timing"). Columns carry their units in their names.

use serde::Serialize;

/// Names of the numeric columns of a time history, in row order.
pub const COLUMNS: [&str; 62] = [
    "t_s",
    "w_x_rad_s",
    "w_y_rad_s",
    "w_z_rad_s",
    "rate_deg_s",
    "w_meas_x_rad_s",
    "w_meas_y_rad_s",
    "w_meas_z_rad_s",
    "q1",
    "q2",
    "q3",
    "q4",
    "q_est1",
    "q_est2",
    "q_est3",
    "q_est4",
    "b_x_T",
    "b_y_T",
    "b_z_T",
    "b_meas_x_T",
    "b_meas_y_T",
    "b_meas_z_T",
    "m_x_Am2",
    "m_y_Am2",
    "m_z_Am2",
    "tau_gg_x_Nm",
    "tau_gg_y_Nm",
    "tau_gg_z_Nm",
    "tau_drag_x_Nm",
    "tau_drag_y_Nm",
    "tau_drag_z_Nm",
    "tau_srp_x_Nm",
    "tau_srp_y_Nm",
    "tau_srp_z_Nm",
    "tau_res_x_Nm",
    "tau_res_y_Nm",
    "tau_res_z_Nm",
    "tau_mtq_x_Nm",
    "tau_mtq_y_Nm",
    "tau_mtq_z_Nm",
    "tau_rw_x_Nm",
    "tau_rw_y_Nm",
    "tau_rw_z_Nm",
    "h_rw1_Nms",
    "h_rw2_Nms",
    "h_rw3_Nms",
    "h_rw4_Nms",
    "hdot_rw1_Nm",
    "hdot_rw2_Nm",
    "hdot_rw3_Nm",
    "hdot_rw4_Nm",
    "pointing_err_deg",
    "det_err_deg",
    "sun_x_B",
    "sun_y_B",
    "sun_z_B",
    "r_x_m",
    "r_y_m",
    "r_z_m",
    "alt_km",
    "rho_kg_m3",
    "p_srp_N_m2",
];

/// Number of numeric columns.
pub const NCOLS: usize = COLUMNS.len();

/// Index of a column by name (for tests and plots).
pub fn column_index(name: &str) -> Option<usize> {
    COLUMNS.iter().position(|c| *c == name)
}

/// A sampled time history.
#[derive(Debug, Clone, Default)]
pub struct Trajectory {
    pub rows: Vec<[f64; NCOLS]>,
    /// Control mode of each row ("detumble" / "track").
    pub mode: Vec<&'static str>,
    pub eclipse: Vec<bool>,
    /// Whether the Sun sensor had the Sun in this row's sample.
    pub sun_visible: Vec<bool>,
}

impl Trajectory {
    /// An empty history with room for `rows` samples (the only allocation of a run).
    pub fn with_capacity(rows: usize) -> Self {
        Self {
            rows: Vec::with_capacity(rows),
            mode: Vec::with_capacity(rows),
            eclipse: Vec::with_capacity(rows),
            sun_visible: Vec::with_capacity(rows),
        }
    }

    /// Values of one column.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = column_index(name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }

    pub fn len(&self) -> usize {
        self.rows.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rows.is_empty()
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Ran to the end (whether or not it met the criteria).
    Ok,
    /// Stopped early: non-finite state, quaternion norm drift or a rate above the bound.
    Diverged,
    /// Could not run (a panic or an invalid model caught by the caller).
    Error,
}

impl Status {
    pub fn name(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Diverged => "diverged",
            Status::Error => "error",
        }
    }
}

/// Statistics of a quantity over a window (deg).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct Stats {
    pub mean: f64,
    pub rms: f64,
    pub max: f64,
    pub count: u64,
}

/// Running accumulator for [`Stats`] (no storage of samples).
#[derive(Debug, Clone, Copy, Default)]
pub struct StatsAcc {
    sum: f64,
    sum2: f64,
    max: f64,
    n: u64,
}

impl StatsAcc {
    pub fn push(&mut self, x: f64) {
        if x.is_finite() {
            self.sum += x;
            self.sum2 += x * x;
            self.max = self.max.max(x);
            self.n += 1;
        }
    }

    /// Mean, RMS and max; NaN when empty.
    pub fn finish(&self) -> Stats {
        if self.n == 0 {
            return Stats {
                mean: f64::NAN,
                rms: f64::NAN,
                max: f64::NAN,
                count: 0,
            };
        }
        let n = self.n as f64;
        Stats {
            mean: self.sum / n,
            rms: (self.sum2 / n).sqrt(),
            max: self.max,
            count: self.n,
        }
    }
}

/// Declares [`RunOutcome`] with its numeric fields listed once: the struct, the list of
/// their names and descriptions ([`RunOutcome::NUMERIC`], the columns of `runs.parquet`
/// and the README's table) and [`RunOutcome::numeric_values`] all come from the one list
/// below, so a field cannot be missing from the table or sit in another column.
macro_rules! run_outcome {
    ($($(#[$attr:meta])* $name:ident: $desc:literal,)*) => {
        /// The summary of one run. Field names carry units; NaN means "not applicable"
        /// (for example tracking statistics of a detumbling run) and is written as null
        /// in JSON.
        #[derive(Debug, Clone, PartialEq, Serialize)]
        #[allow(non_snake_case)] // unit suffixes (Am2, Nms) keep their SI capitalisation in every table
        pub struct RunOutcome {
            pub status: Status,
            /// Why the run stopped early (empty for `ok`).
            pub reason: String,
            /// Whether every criterion of the scenario holds.
            pub passed: bool,
            $(
                #[doc = $desc]
                $(#[$attr])*
                pub $name: f64,
            )*
        }

        impl RunOutcome {
            /// The numeric fields in declaration order: (name, description). They are the
            /// outcome columns of `runs.parquet`, in this order.
            pub const NUMERIC: [(&'static str, &'static str); OUTCOME_NUMERIC_COUNT] =
                [$((stringify!($name), $desc)),*];

            /// The numeric fields' values, in [`RunOutcome::NUMERIC`] order.
            pub fn numeric_values(&self) -> [f64; OUTCOME_NUMERIC_COUNT] {
                [$(self.$name),*]
            }
        }

        /// Number of numeric fields of a [`RunOutcome`].
        pub const OUTCOME_NUMERIC_COUNT: usize = [$(stringify!($name)),*].len();
    };
}

run_outcome! {
    duration_s: "simulated time reached, s",
    final_rate_deg_s: "true |w| at the end, deg/s",
    detumble_time_s: "time after which the true |w| stayed below the criterion threshold (NaN if it ends above it), s",
    peak_dipole_Am2: "largest applied magnetic dipole |m|, A m^2",
    mtq_saturated_s: "time with at least one magnetorquer command clamped, s",
    wheel_peak_momentum_Nms: "largest |h| of any wheel, N m s",
    wheel_torque_saturated_s: "time with at least one wheel clamped in torque, s",
    wheel_momentum_saturated_s: "time with at least one wheel clamped in momentum, s",
    tracking_start_s: "start of Sun tracking (NaN if it never started), s",
    pointing_err_mean_deg: "mean pointing error (body +x to the Sun) from tracking start + settle time to the end, deg",
    pointing_err_rms_deg: "RMS pointing error over the same window, deg",
    pointing_err_max_deg: "largest pointing error over the same window, deg",
    det_err_mean_deg: "mean attitude-determination error over the same window, deg",
    det_err_rms_deg: "RMS attitude-determination error over the same window, deg",
    det_err_max_deg: "largest attitude-determination error over the same window, deg",
    det_err_run_rms_deg: "RMS determination error over the whole run wherever an estimate existed, deg",
}

/// NaN-aware JSON for outcomes: NaN becomes null.
pub fn outcome_json(o: &RunOutcome) -> serde_json::Value {
    serde_json::to_value(o).expect("outcome serialises")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_are_unique() {
        let mut c = COLUMNS.to_vec();
        c.sort();
        c.dedup();
        assert_eq!(c.len(), NCOLS);
    }

    /// The serialised outcome (the `sim` JSON) holds status, reason, passed and then the
    /// numeric fields in [`RunOutcome::NUMERIC`] order: the list and the struct agree.
    #[test]
    fn numeric_list_is_the_structs_fields_in_order() {
        let mut o = RunOutcome {
            status: Status::Ok,
            reason: String::new(),
            passed: true,
            duration_s: 0.0,
            final_rate_deg_s: 0.0,
            detumble_time_s: 0.0,
            peak_dipole_Am2: 0.0,
            mtq_saturated_s: 0.0,
            wheel_peak_momentum_Nms: 0.0,
            wheel_torque_saturated_s: 0.0,
            wheel_momentum_saturated_s: 0.0,
            tracking_start_s: 0.0,
            pointing_err_mean_deg: 0.0,
            pointing_err_rms_deg: 0.0,
            pointing_err_max_deg: 0.0,
            det_err_mean_deg: 0.0,
            det_err_rms_deg: 0.0,
            det_err_max_deg: 0.0,
            det_err_run_rms_deg: 0.0,
        };
        // Distinct values, so that a value read from the wrong field shows.
        o.duration_s = 1.0;
        o.det_err_run_rms_deg = 16.0;
        let text = serde_json::to_string(&o).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(|k| k.as_str()).collect();
        let mut want = vec!["status", "reason", "passed"];
        want.extend(RunOutcome::NUMERIC.iter().map(|(n, _)| *n));
        // The same keys (as sets: a map may sort them), then the same order in the text.
        let mut sorted = want.clone();
        sorted.sort();
        keys.sort();
        assert_eq!(keys, sorted);
        let positions: Vec<usize> = want
            .iter()
            .map(|k| text.find(&format!("\"{k}\":")).unwrap())
            .collect();
        assert!(positions.windows(2).all(|w| w[0] < w[1]), "{text}");
        let vals = o.numeric_values();
        assert_eq!((vals[0], vals[OUTCOME_NUMERIC_COUNT - 1]), (1.0, 16.0));
    }

    /// Hand case: mean, RMS and max of 1, 2, 3 (and NaN ignored).
    #[test]
    fn stats_accumulator() {
        let mut a = StatsAcc::default();
        for x in [1.0, 2.0, f64::NAN, 3.0] {
            a.push(x);
        }
        let s = a.finish();
        assert_eq!((s.mean, s.max, s.count), (2.0, 3.0, 3));
        assert!((s.rms - (14.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert!(StatsAcc::default().finish().mean.is_nan());
    }
}
