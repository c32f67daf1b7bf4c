//! What `validate` prints: the campaign in words, and whether its requirement can be
//! shown with its runs.

use super::error::{quoted, strs};
use super::fields::Shape;
use super::fields::get_at;
use super::model::{
    Campaign, Components, Dispersion, DispersionKind, Op, PairingMode, Requirement, Sampling,
    Statistic,
};
use serde_json::Value;

impl Dispersion {
    /// Human description for `validate`.
    pub fn describe(&self) -> String {
        let op = |op: &Op| match op {
            Op::Set => "=",
            Op::Add => "+=",
            Op::Scale => "*=",
        };
        match &self.kind {
            DispersionKind::Scalar {
                dist,
                op: o,
                components,
            } => {
                let per = match (self.field.shape, components) {
                    (Shape::Vector(_), Components::Each) => " (each component)",
                    (Shape::Vector(_), Components::Same) => " (one draw for all components)",
                    _ => "",
                };
                format!("{} {} {}{per}", self.field.field, op(o), dist.describe())
            }
            DispersionKind::VectorValue { dist, op: o } => {
                format!("{} {} {}", self.field.field, op(o), dist.describe())
            }
            DispersionKind::UnitVector { magnitude, op: o } => match magnitude {
                Some(m) => format!(
                    "{} {} uniform direction x magnitude {}",
                    self.field.field,
                    op(o),
                    m.describe()
                ),
                None => format!(
                    "{} {} uniform unit vector on the sphere",
                    self.field.field,
                    op(o)
                ),
            },
            DispersionKind::Rotation => format!("{} = uniform random rotation", self.field.field),
            DispersionKind::EpochOffset { dist } => {
                format!("{} += {} s", self.field.field, dist.describe())
            }
            DispersionKind::Inertia { spec, frame } => format!(
                "{}: principal moments {:?} kg m^2 each x {}, axes rotated by N(0, ({} deg)^2) per axis, up to {} redraws",
                self.field.field,
                frame.moments,
                spec.moment_scale.describe(),
                spec.axis_rotation_sigma_deg,
                spec.max_redraws
            ),
        }
    }
}

impl Campaign {
    /// What `validate` prints.
    pub fn describe(&self) -> String {
        let mut s = String::new();
        use std::fmt::Write;
        let _ = writeln!(
            s,
            "campaign {}{}",
            self.name,
            if self.description.is_empty() {
                String::new()
            } else {
                format!(": {}", self.description)
            }
        );
        let _ = writeln!(
            s,
            "seed {}; base scenario \"{}\" ({} mode, {} orbit(s), criterion |w| < {} deg/s{}{})",
            self.seed,
            self.base_scenario.name,
            serde_json::to_value(self.base_scenario.mission.mode)
                .ok()
                .and_then(|v| v.as_str().map(String::from))
                .unwrap_or_default(),
            self.base_scenario
                .simulation
                .duration_s
                .map(|d| format!("{:.3}", d / self.base_scenario.orbit_period_s()))
                .unwrap_or_else(|| format!("{}", self.base_scenario.simulation.duration_orbits)),
            self.base_scenario.criteria.final_rate_deg_s,
            self.base_scenario
                .criteria
                .max_pointing_error_deg
                .map(|p| format!(", pointing <= {p} deg"))
                .unwrap_or_default(),
            if self.base_scenario.criteria.forbid_wheel_saturation {
                ", no wheel momentum saturation"
            } else {
                ""
            }
        );
        if self.grid.is_empty() {
            let _ = writeln!(s, "grid: none (one point)");
        }
        for a in &self.grid {
            let vals: Vec<String> = a.values.iter().map(|v| v.to_string()).collect();
            let list = |v: &[Value]| {
                v.iter()
                    .map(Value::to_string)
                    .collect::<Vec<_>>()
                    .join(", ")
            };
            let op = match a.op {
                Op::Set => String::new(),
                o => format!(
                    " ({} [{}] on the base value {})",
                    if o == Op::Add { "add" } else { "scale by" },
                    list(&a.given),
                    get_at(&self.base, &a.field.parts).unwrap_or(&Value::Null)
                ),
            };
            let labels = match &a.labels {
                Some(l) => format!(", labelled [{}]", quoted(&strs(l))),
                None => String::new(),
            };
            let _ = writeln!(
                s,
                "grid {}: {} values [{}]{op}{labels}",
                a.field.field,
                a.values.len(),
                vals.join(", ")
            );
            for w in &a.with {
                let _ = writeln!(s, "  with {}: [{}]", w.field.field, list(&w.values));
            }
        }
        let _ = writeln!(
            s,
            "runs: {} grid point(s) x {} = {} runs, {} sampling, {} chunk(s) of {}",
            self.grid_points(),
            self.runs_per_point,
            self.total_runs(),
            match self.sampling {
                Sampling::Random => "random",
                Sampling::LatinHypercube => "Latin hypercube",
            },
            self.chunk_count(),
            self.chunk_size
        );
        if self.pairing.mode == PairingMode::Common {
            let case = match self.pairing.case_axis {
                Some(k) => format!(
                    "{} values of {} x {} replicates",
                    self.grid[k].values.len(),
                    self.grid[k].field.field,
                    self.runs_per_point
                ),
                None => format!("{} replicates", self.runs_per_point),
            };
            let _ = writeln!(
                s,
                "pairing: common random numbers: {} designs ({}) see the same {} cases ({case}): the same dispersion draws and sensor noise; baseline design: {}",
                self.design_count(),
                self.pairing
                    .design_axes
                    .iter()
                    .map(|k| self.grid[*k].field.field.as_str())
                    .collect::<Vec<_>>()
                    .join(" x "),
                self.lhs_groups() * self.runs_per_point,
                self.design_label(self.baseline_design())
            );
        }
        if self.dispersions.is_empty() {
            let _ = writeln!(s, "dispersions: none");
        } else {
            let _ = writeln!(s, "dispersions:");
        }
        for d in &self.dispersions {
            let _ = writeln!(s, "  {}", d.describe());
        }
        let _ = writeln!(
            s,
            "  simulation.seed = per-run sensor-noise seed from (seed, {}){}",
            match self.pairing.mode {
                PairingMode::Independent => "run index",
                PairingMode::Common => "case index",
            },
            if self.base_scenario.sensors.noise {
                ""
            } else {
                " (sensor noise is off in the base)"
            }
        );
        match &self.requirement {
            None => {
                let _ = writeln!(s, "requirement: none");
            }
            Some(r) => {
                let scope = match &r.up_to {
                    Some(u) => format!(
                        "at every grid point with {} <= {}",
                        self.grid[u.axis].field.field, u.value
                    ),
                    None => "at every grid point".into(),
                };
                let _ = writeln!(s, "requirement: {}", self.requirement_plan(r, &scope));
            }
        }
        s
    }

    /// What the requirement asks and whether `runs_per_point` can show it, before
    /// anything runs: the failures a point may have, or the runs it would take.
    fn requirement_plan(&self, r: &Requirement, scope: &str) -> String {
        use crate::stats::{binomial, percent, sprt::Sprt};
        let n = self.runs_per_point;
        if let Some(q) = r.sequential {
            let t: Sprt = q.into();
            let oc0 = t.operating_characteristic(q.p0, self.chunk_size);
            let oc1 = t.operating_characteristic(q.p1, self.chunk_size);
            return format!(
                "sequential test {scope}: accept a pass rate of {} (risk {} of rejecting it), reject {} (risk {} of accepting it), decided at chunk boundaries of {} runs, at most {} runs; accepting takes at least {} runs; expected runs {:.0} at p0 (accepted with probability {:.4}) and {:.0} at p1 (rejected with probability {:.4})",
                q.p0,
                q.alpha,
                q.p1,
                q.beta,
                self.chunk_size,
                q.max_runs,
                t.min_runs_to_accept(),
                oc0.expected_runs,
                oc0.p_accept,
                oc1.expected_runs,
                oc1.p_reject,
            );
        }
        let head = format!(
            "{} >= {} {scope}",
            r.statistic.describe(r.confidence),
            r.min_pass_rate
        );
        let shows = |failures: u64| {
            r.statistic
                .value(n - failures, n, r.confidence)
                .is_some_and(|v| v >= r.min_pass_rate)
        };
        if !shows(0) {
            return format!(
                "{head}; {n} runs per point cannot show it even with every run passing"
            );
        }
        // The statistic falls as failures grow: bisect for the most a point may have.
        let (mut lo, mut hi) = (0, n);
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if shows(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let exact = if r.statistic == Statistic::ExactLowerBound {
            String::new()
        } else if r.statistic == Statistic::Observed {
            " (the observed rate carries no confidence)".to_string()
        } else {
            format!(
                " (the exact bound at {} needs {} runs with no failure)",
                percent(r.confidence),
                binomial::runs_needed(r.min_pass_rate, r.confidence, 0)
            )
        };
        format!("{head}; {n} runs per point show it with at most {lo} failure(s) per point{exact}")
    }
}
