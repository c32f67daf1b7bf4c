//! The campaign file (`campaigns/*.json`) and its validation: the file's JSON is read,
//! checked key by key against [`schema`] (the one list of the file's keys, distributions
//! and option words, which docs/campaigns.md documents and a test compares with it), and
//! resolved into a [`Campaign`] against the full base scenario.
//!
//! Every object rejects unknown keys, naming their JSON path and the closest known key.
//! Scenario fields are dotted paths into the scenario document (as for `--set`).
//! Runs are numbered `run_id = grid_point * runs_per_point + replicate`; grid points
//! enumerate the Cartesian product of the axes with the last axis fastest.

use crate::campaign::dispersion::{InertiaDispersion, PrincipalFrame, Scalar};
use crate::campaign::tables::{ColType, ColumnDef};
use crate::scenario::{self, Scenario, ScenarioError};
use crate::suggest::closest;
pub use crate::suggest::suggest;
use serde_json::{Map, Value};
use std::path::Path;

pub mod schema;

/// An error in a campaign file. Paths are JSON paths into the campaign file
/// (`dispersions[2].sigma`); scenario fields are named as dotted paths.
#[derive(Debug, thiserror::Error)]
pub enum SpecError {
    #[error("{path}: {source}")]
    Read {
        path: String,
        source: std::io::Error,
    },
    #[error("{message}")]
    Json { message: String },
    #[error("{path}: unknown field{hint}")]
    UnknownField { path: String, hint: String },
    #[error("{path}: missing ({expected})")]
    Missing { path: String, expected: String },
    #[error("{path} = {value}: expected {expected}")]
    Invalid {
        path: String,
        value: String,
        expected: String,
    },
    #[error("{path} = \"{field}\": unknown scenario field{hint}")]
    UnknownScenarioField {
        path: String,
        field: String,
        hint: String,
    },
    #[error("{path}: {source}")]
    Scenario { path: String, source: ScenarioError },
    #[error("{path}: {}", scenario::DUPLICATE_KEY)]
    DuplicateKey { path: String },
}

fn invalid(path: &str, value: impl std::fmt::Display, expected: impl Into<String>) -> SpecError {
    SpecError::Invalid {
        path: path.to_string(),
        value: value.to_string(),
        expected: expected.into(),
    }
}

/// Checks that `m` has only `allowed` keys.
fn check_keys(m: &Map<String, Value>, path: &str, allowed: &[&str]) -> Result<(), SpecError> {
    for k in m.keys() {
        if !allowed.contains(&k.as_str()) {
            return Err(SpecError::UnknownField {
                path: join(path, k),
                hint: crate::suggest::key_hint(k, allowed),
            });
        }
    }
    Ok(())
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_string()
    } else {
        format!("{path}.{key}")
    }
}

fn as_object<'a>(
    v: &'a Value,
    path: &str,
    what: &str,
) -> Result<&'a Map<String, Value>, SpecError> {
    v.as_object()
        .ok_or_else(|| invalid(path, v, format!("an object ({what})")))
}

fn get_f64(m: &Map<String, Value>, path: &str, key: &str) -> Result<Option<f64>, SpecError> {
    match m.get(key) {
        None => Ok(None),
        Some(v) => match v.as_f64() {
            Some(x) if x.is_finite() => Ok(Some(x)),
            _ => Err(invalid(&join(path, key), v, "a finite number")),
        },
    }
}

fn req_f64(m: &Map<String, Value>, path: &str, key: &str, what: &str) -> Result<f64, SpecError> {
    get_f64(m, path, key)?.ok_or_else(|| SpecError::Missing {
        path: join(path, key),
        expected: what.into(),
    })
}

fn get_str<'a>(
    m: &'a Map<String, Value>,
    path: &str,
    key: &str,
) -> Result<Option<&'a str>, SpecError> {
    match m.get(key) {
        None => Ok(None),
        Some(Value::String(s)) => Ok(Some(s)),
        Some(v) => Err(invalid(&join(path, key), v, "a string")),
    }
}

fn get_u64(
    m: &Map<String, Value>,
    path: &str,
    key: &str,
    what: &str,
) -> Result<Option<u64>, SpecError> {
    match m.get(key) {
        None => Ok(None),
        Some(v) => v
            .as_u64()
            .map(Some)
            .ok_or_else(|| invalid(&join(path, key), v, what.to_string())),
    }
}

/// A choice among named options, with a suggestion for misspellings.
fn get_enum<'a>(
    m: &Map<String, Value>,
    path: &str,
    key: &str,
    options: &[&'a str],
) -> Result<Option<&'a str>, SpecError> {
    let Some(s) = get_str(m, path, key)? else {
        return Ok(None);
    };
    match options.iter().find(|o| **o == s) {
        Some(o) => Ok(Some(o)),
        None => {
            let sugg = closest(s, options)
                .map(|c| format!(" (did you mean \"{c}\"?)"))
                .unwrap_or_default();
            Err(invalid(
                &join(path, key),
                format!("\"{s}\""),
                format!("one of {}{sugg}", quoted(options)),
            ))
        }
    }
}

/// The strings of `v` as `&str`s (for [`quoted`]).
fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

fn quoted(options: &[&str]) -> String {
    options
        .iter()
        .map(|o| format!("\"{o}\""))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The shape of a scenario field's value, from the resolved base scenario.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    Number,
    /// An optional number whose base value is null (e.g. `control.detumble.gain_Nms`).
    OptionalNumber,
    Str,
    Bool,
    /// An array of `n` numbers.
    Vector(usize),
    /// The 3x3 inertia matrix.
    Matrix3,
}

impl Shape {
    fn describe(self) -> String {
        match self {
            Shape::Number => "a number".into(),
            Shape::OptionalNumber => "an optional number (null in the base)".into(),
            Shape::Str => "a string".into(),
            Shape::Bool => "a boolean".into(),
            Shape::Vector(n) => format!("a vector of {n} numbers"),
            Shape::Matrix3 => "a 3x3 matrix".into(),
        }
    }

    fn is_scalar(self) -> bool {
        matches!(
            self,
            Shape::Number | Shape::OptionalNumber | Shape::Str | Shape::Bool
        )
    }

    fn col_type(self) -> ColType {
        match self {
            Shape::Str => ColType::Str,
            Shape::Bool => ColType::Bool,
            _ => ColType::F64,
        }
    }

    /// Whether `v` is a value of this shape.
    fn admits(self, v: &Value) -> bool {
        match self {
            Shape::Number | Shape::OptionalNumber => v.is_number(),
            Shape::Str => v.is_string(),
            Shape::Bool => v.is_boolean(),
            Shape::Vector(n) => v
                .as_array()
                .is_some_and(|a| a.len() == n && a.iter().all(Value::is_number)),
            Shape::Matrix3 => false,
        }
    }
}

/// A scenario field addressed by a dotted path.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldRef {
    /// The dotted path as written (`initial.rate_deg_s`).
    pub field: String,
    pub parts: Vec<String>,
    pub shape: Shape,
}

/// Fields the campaign itself manages.
const MANAGED: &[(&str, &str)] = &[(
    "simulation.seed",
    "the campaign sets simulation.seed for every run from its own `seed` and the run index",
)];

/// Resolves `field` (the value found at campaign path `at`) against the full base scenario.
pub(crate) fn resolve_field(base: &Value, field: &str, at: &str) -> Result<FieldRef, SpecError> {
    if let Some((_, why)) = MANAGED.iter().find(|(f, _)| *f == field) {
        return Err(invalid(
            at,
            format!("\"{field}\""),
            format!("a field the campaign does not manage ({why})"),
        ));
    }
    let parts: Vec<String> = field.split('.').map(String::from).collect();
    let mut cur = base;
    for (i, part) in parts.iter().enumerate() {
        let obj = cur
            .as_object()
            .ok_or_else(|| invalid(at, format!("\"{field}\""), "a scenario field path"))?;
        match obj.get(part) {
            Some(next) => cur = next,
            None => {
                let prefix = parts[..i].join(".");
                let hint = match suggest(part, obj.keys()) {
                    Some(s) => format!(" (did you mean `{}`?)", join(&prefix, &s)),
                    None => format!(
                        " ({} has: {})",
                        if prefix.is_empty() {
                            "the scenario"
                        } else {
                            &prefix
                        },
                        obj.keys().cloned().collect::<Vec<_>>().join(", ")
                    ),
                };
                return Err(SpecError::UnknownScenarioField {
                    path: at.into(),
                    field: field.into(),
                    hint,
                });
            }
        }
    }
    let shape = match cur {
        Value::Number(_) => Shape::Number,
        Value::Null => Shape::OptionalNumber,
        Value::String(_) => Shape::Str,
        Value::Bool(_) => Shape::Bool,
        Value::Array(a) if a.iter().all(Value::is_number) => Shape::Vector(a.len()),
        Value::Array(a)
            if a.len() == 3 && a.iter().all(|r| r.as_array().is_some_and(|r| r.len() == 3)) =>
        {
            Shape::Matrix3
        }
        Value::Object(o) => {
            return Err(invalid(
                at,
                format!("\"{field}\""),
                format!(
                    "a scenario value, not a section (`{field}` has: {})",
                    o.keys().cloned().collect::<Vec<_>>().join(", ")
                ),
            ));
        }
        _ => {
            return Err(invalid(
                at,
                format!("\"{field}\""),
                "a field holding a number, string, boolean or vector",
            ));
        }
    };
    Ok(FieldRef {
        field: field.into(),
        parts,
        shape,
    })
}

/// The value at `parts` in a scenario document.
pub fn get_at<'a>(v: &'a Value, parts: &[String]) -> Option<&'a Value> {
    parts.iter().try_fold(v, |cur, p| cur.get(p))
}

/// Sets the value at `parts` (which must exist: paths are resolved against the base).
pub fn set_at(v: &mut Value, parts: &[String], value: Value) {
    let mut cur = v;
    for p in &parts[..parts.len() - 1] {
        cur = cur
            .get_mut(p)
            .expect("path resolved against the base scenario");
    }
    cur.as_object_mut()
        .expect("object")
        .insert(parts[parts.len() - 1].clone(), value);
}

/// A scenario path as a column stem: dots become underscores, and a component label is
/// inserted before a trailing SI unit (`spacecraft.com_offset_m`, "x" ->
/// `spacecraft_com_offset_x_m`).
pub fn column_name(field: &str, component: Option<&str>) -> String {
    let base = field.replace('.', "_");
    let Some(c) = component else { return base };
    const UNITS: [&str; 12] = [
        "deg_s", "rad_s", "kg_m2", "rtHz", "Am2", "Nms", "Nm", "deg", "kg", "Hz", "T", "m",
    ];
    for u in UNITS {
        if let Some(stem) = base.strip_suffix(&format!("_{u}")) {
            return format!("{stem}_{c}_{u}");
        }
    }
    // A trailing `_s` (seconds) is checked last so that `_deg_s` and `_rad_s` win.
    if let Some(stem) = base.strip_suffix("_s") {
        return format!("{stem}_{c}_s");
    }
    format!("{base}_{c}")
}

fn component_labels(n: usize) -> Vec<String> {
    if n == 3 {
        vec!["x".into(), "y".into(), "z".into()]
    } else {
        (1..=n).map(|i| i.to_string()).collect()
    }
}

/// One axis of the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct GridAxis {
    pub field: FieldRef,
    /// The values applied to the field (for `op` "add" and "scale": the given values
    /// combined with the base value), one per design of the axis.
    pub values: Vec<Value>,
    pub column: String,
    /// The values as written in the campaign file (equal to `values` for `op` "set").
    pub given: Vec<Value>,
    /// How the given values combine with the base value of the field.
    pub op: Op,
    /// One short label per value (`labels`), which adds the column `{column}_label`.
    pub labels: Option<Vec<String>>,
    /// Further fields set together with the axis value (`with`), in the file's order.
    pub with: Vec<WithField>,
}

/// A field a grid axis sets together with its own (`grid[].with`).
#[derive(Debug, Clone, PartialEq)]
pub struct WithField {
    pub field: FieldRef,
    /// One value per value of the axis.
    pub values: Vec<Value>,
    /// Its column in runs.parquet and summary.parquet.
    pub column: String,
}

impl GridAxis {
    /// A plain axis: `values` set as given, no labels, no `with` fields.
    pub fn plain(field: FieldRef, values: Vec<Value>, column: String) -> GridAxis {
        GridAxis {
            field,
            given: values.clone(),
            values,
            column,
            op: Op::Set,
            labels: None,
            with: Vec::new(),
        }
    }

    /// The values as numbers (None if the axis is not numeric).
    pub fn numeric_values(&self) -> Option<Vec<f64>> {
        self.values.iter().map(Value::as_f64).collect()
    }

    /// The column of the labels (`{column}_label`), when the axis has labels.
    pub fn label_column(&self) -> Option<String> {
        self.labels
            .as_ref()
            .map(|_| format!("{}_label", self.column))
    }

    /// Whether the axis names its designs beyond its values (labels or `with` fields):
    /// then the reports show [`GridAxis::label`] instead of the value.
    pub fn is_labelled(&self) -> bool {
        self.labels.is_some() || !self.with.is_empty()
    }

    /// The human name of value `i`: its label when the axis has labels; otherwise the
    /// value as written (numbers by [`crate::stats::short`]; for `op` "scale" `"2x"`, for
    /// "add" `"+0.5"`), followed by the `with` values in parentheses, each after the
    /// last part of its field (`"bdot (gain_scale 0.5)"`).
    pub fn label(&self, i: usize) -> String {
        if let Some(l) = &self.labels {
            return l[i].clone();
        }
        let human = |v: &Value| match v {
            Value::String(s) => s.clone(),
            Value::Number(n) => n
                .as_f64()
                .map(crate::stats::short)
                .unwrap_or_else(|| n.to_string()),
            v => v.to_string(),
        };
        let g = human(&self.given[i]);
        let mut s = match self.op {
            Op::Set => g,
            Op::Scale => format!("{g}x"),
            Op::Add if g.starts_with('-') => g,
            Op::Add => format!("+{g}"),
        };
        if !self.with.is_empty() {
            let parts: Vec<String> = self
                .with
                .iter()
                .map(|w| {
                    let name = w.field.parts.last().map_or("", String::as_str);
                    format!("{name} {}", human(&w.values[i]))
                })
                .collect();
            s = format!("{s} ({})", parts.join(", "));
        }
        s
    }

    /// The cells of value `i` in runs.parquet and summary.parquet: the value, its label
    /// (with labels) and its `with` values.
    pub fn cells(&self, i: usize) -> Vec<crate::campaign::tables::Cell> {
        use crate::campaign::summary::json_cell;
        let mut out = vec![json_cell(&self.values[i])];
        if let Some(l) = &self.labels {
            out.push(crate::campaign::tables::Cell::Str(l[i].clone()));
        }
        out.extend(self.with.iter().map(|w| json_cell(&w.values[i])));
        out
    }

    /// The columns of [`GridAxis::cells`], the value's typed `value_type`.
    pub fn columns(&self, value_type: ColType) -> Vec<ColumnDef> {
        let mut cols = vec![ColumnDef::new(&self.column, value_type)];
        if let Some(l) = self.label_column() {
            cols.push(ColumnDef::new(&l, ColType::Str));
        }
        for w in &self.with {
            cols.push(ColumnDef::new(&w.column, w.field.shape.col_type()));
        }
        cols
    }

    /// Sets value `i` (and its `with` values) in a scenario document.
    pub fn apply(&self, doc: &mut Value, i: usize) {
        set_at(doc, &self.field.parts, self.values[i].clone());
        for w in &self.with {
            set_at(doc, &w.field.parts, w.values[i].clone());
        }
    }
}

/// Sampling design.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    Random,
    /// Latin hypercube over the scalar dispersions, per grid point (McKay et al. 1979).
    LatinHypercube,
}

/// How a draw combines with the field's base value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op {
    Set,
    Add,
    Scale,
}

impl Op {
    /// The value of a field whose value is `cur` after `x` is applied (the arithmetic of
    /// the dispersions' `op`).
    pub fn apply(self, cur: &Value, x: &Value) -> Value {
        match self {
            Op::Set => x.clone(),
            Op::Add => {
                Value::from(cur.as_f64().unwrap_or(f64::NAN) + x.as_f64().unwrap_or(f64::NAN))
            }
            Op::Scale => {
                Value::from(cur.as_f64().unwrap_or(f64::NAN) * x.as_f64().unwrap_or(f64::NAN))
            }
        }
    }

    /// The word of `op` in the campaign file.
    pub fn name(self) -> &'static str {
        match self {
            Op::Set => "set",
            Op::Add => "add",
            Op::Scale => "scale",
        }
    }
}

/// Whether a scalar distribution on a vector field draws each component or one value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Components {
    Each,
    Same,
}

/// What a dispersion draws.
#[derive(Debug, Clone, PartialEq)]
pub enum DispersionKind {
    /// A scalar distribution on a scalar field, or per component of a vector field.
    Scalar {
        dist: Scalar,
        op: Op,
        components: Components,
    },
    /// Whole-vector values (a `fixed` or `choice` of arrays).
    VectorValue { dist: Scalar, op: Op },
    /// A uniform direction, times an optional magnitude.
    UnitVector { magnitude: Option<Scalar>, op: Op },
    /// A uniform random rotation (a quaternion field, scalar last).
    Rotation,
    /// Epoch offset: seconds added to `epoch_utc`.
    EpochOffset { dist: Scalar },
    /// Physical inertia dispersion about the base tensor's principal frame.
    Inertia {
        spec: InertiaDispersion,
        frame: PrincipalFrame,
    },
}

/// One dispersion of the campaign.
#[derive(Debug, Clone, PartialEq)]
pub struct Dispersion {
    pub field: FieldRef,
    pub kind: DispersionKind,
    /// Columns this dispersion adds to `runs.parquet`, in order.
    pub columns: Vec<ColumnDef>,
}

impl Dispersion {
    /// Number of Latin hypercube dimensions (scalar random draws stratified per run).
    pub fn lhs_dims(&self) -> usize {
        match &self.kind {
            DispersionKind::Scalar {
                dist, components, ..
            } if dist.is_random() => match (self.field.shape, components) {
                (Shape::Vector(n), Components::Each) => n,
                _ => 1,
            },
            DispersionKind::EpochOffset { dist } if dist.is_random() => 1,
            _ => 0,
        }
    }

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

/// Which statistic of a grid point the requirement bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Statistic {
    /// The observed pass rate passes / runs.
    Observed,
    /// The one-sided Clopper-Pearson lower bound at the requirement's confidence.
    ExactLowerBound,
    /// The one-sided Wilson lower bound at the requirement's confidence.
    WilsonLowerBound,
    /// The old name: the lower end of the two-sided 95 % Wilson interval, which is the
    /// one-sided Wilson bound at 97.5 %.
    WilsonLower95,
    /// Wald's sequential probability ratio test on the runs in run-index order
    /// ([`Requirement::sequential`]).
    Sequential,
}

impl Statistic {
    /// Every statistic, in the order of [`schema::STATISTICS`].
    pub const ALL: [Statistic; 5] = [
        Statistic::Observed,
        Statistic::ExactLowerBound,
        Statistic::WilsonLowerBound,
        Statistic::Sequential,
        Statistic::WilsonLower95,
    ];

    /// The statistic of a `requirement.statistic` (or manifest) name.
    pub fn from_name(name: &str) -> Option<Statistic> {
        Statistic::ALL.into_iter().find(|s| s.name() == name)
    }

    /// A short label for legends (one-sided bounds): "95 % exact lower bound", ...
    pub fn label(self, confidence: f64) -> String {
        let c = crate::stats::percent(confidence);
        match self {
            Statistic::Observed => "observed".into(),
            Statistic::ExactLowerBound => format!("{c} exact lower bound"),
            Statistic::WilsonLowerBound => format!("{c} Wilson lower bound"),
            Statistic::WilsonLower95 => "low end of Wilson 95 % CI".into(),
            Statistic::Sequential => "sequential test's p0".into(),
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Statistic::Observed => "observed",
            Statistic::ExactLowerBound => "exact_lower_bound",
            Statistic::WilsonLowerBound => "wilson_lower_bound",
            Statistic::WilsonLower95 => "wilson_lower_95",
            Statistic::Sequential => "sequential",
        }
    }

    /// The statistic of `passes` out of `runs` compared with `min_pass_rate` (None for
    /// the sequential test, which is decided over the runs in order).
    pub fn value(self, passes: u64, runs: u64, confidence: f64) -> Option<f64> {
        use crate::stats::binomial;
        match self {
            Statistic::Observed => Some(passes as f64 / runs as f64),
            Statistic::ExactLowerBound => {
                Some(binomial::exact_lower_bound(passes, runs, confidence))
            }
            Statistic::WilsonLowerBound => {
                Some(binomial::wilson_lower_bound(passes, runs, confidence))
            }
            Statistic::WilsonLower95 => {
                Some(binomial::wilson_interval_z(passes, runs, binomial::Z95).0)
            }
            Statistic::Sequential => None,
        }
    }

    /// Words for tables: "observed pass rate", "one-sided 95 % exact lower bound", ...
    pub fn describe(self, confidence: f64) -> String {
        let c = crate::stats::percent(confidence);
        match self {
            Statistic::Observed => "observed pass rate".into(),
            Statistic::ExactLowerBound => {
                format!("one-sided {c} exact (Clopper-Pearson) lower bound of the pass rate")
            }
            Statistic::WilsonLowerBound => {
                format!("one-sided {c} Wilson lower bound of the pass rate")
            }
            Statistic::WilsonLower95 => {
                "lower end of the 95 % Wilson interval of the pass rate".into()
            }
            Statistic::Sequential => "sequential probability ratio test of the pass rate".into(),
        }
    }
}

/// Wald's sequential test of a requirement: accept a design whose pass rate is `p0`,
/// reject one whose pass rate is `p1` (< p0), with error rates `alpha` (rejecting at p0)
/// and `beta` (accepting at p1), over at most `max_runs` runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sequential {
    pub p0: f64,
    pub p1: f64,
    pub alpha: f64,
    pub beta: f64,
    pub max_runs: u64,
}

impl From<Sequential> for crate::stats::sprt::Sprt {
    fn from(q: Sequential) -> Self {
        crate::stats::sprt::Sprt {
            p0: q.p0,
            p1: q.p1,
            alpha: q.alpha,
            beta: q.beta,
            max_runs: q.max_runs,
        }
    }
}

/// The campaign's pass/fail requirement (for CI).
#[derive(Debug, Clone, PartialEq)]
pub struct Requirement {
    /// The threshold of the statistic (`p0` for the sequential test).
    pub min_pass_rate: f64,
    pub statistic: Statistic,
    /// The confidence of a bound statistic (0.975 for `wilson_lower_95`; unused by
    /// `observed` and `sequential`).
    pub confidence: f64,
    /// Required at every grid point whose `axis` value is at most `value` (all points
    /// when absent).
    pub up_to: Option<UpTo>,
    /// The test's parameters when `statistic` is `sequential`.
    pub sequential: Option<Sequential>,
}

/// The pass-probability curve a campaign fits ([`crate::campaign::fit`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FitSpec {
    /// The swept field, e.g. `initial.rate_deg_s`.
    pub field: String,
    /// Its column in runs.parquet.
    pub column: String,
    /// The grid axis it is (None: a dispersion).
    pub axis: Option<usize>,
    pub link: crate::stats::glm::Link,
    /// Pass probabilities whose critical value is estimated.
    pub p: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct UpTo {
    /// Index into the grid axes.
    pub axis: usize,
    pub value: f64,
}

/// How the random cases of runs relate across designs (`pairing`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PairingMode {
    /// Every run draws its own dispersions and noise (from its run index).
    #[default]
    Independent,
    /// Common random numbers: the runs of every design at one (case-axis value,
    /// replicate) share their dispersions and noise.
    Common,
}

/// The campaign's designs and cases (`pairing`, `baseline`).
///
/// The *case axis* is the grid axis of the fitted field (`fit.field`, default
/// `initial.rate_deg_s`) when the grid sweeps it; every other grid axis is a *design
/// axis*. A design is a combination of the design axes' values, numbered like grid
/// points (last design axis fastest); a case is `case_index * runs_per_point +
/// replicate`, with `case_index` the run's index on the case axis (0 without one).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Pairing {
    pub mode: PairingMode,
    /// Index of the case axis in the grid.
    pub case_axis: Option<usize>,
    /// Indices of the design axes in the grid, in grid order.
    pub design_axes: Vec<usize>,
    /// The baseline's value index on each design axis (parallel to `design_axes`).
    pub baseline: Vec<usize>,
}

impl PairingMode {
    pub fn name(self) -> &'static str {
        match self {
            PairingMode::Independent => "independent",
            PairingMode::Common => "common",
        }
    }
}

/// A validated campaign.
#[derive(Debug, Clone, PartialEq)]
pub struct Campaign {
    pub name: String,
    pub description: String,
    pub seed: u64,
    /// The resolved base scenario as a full JSON document (every field present).
    pub base: Value,
    pub base_scenario: Scenario,
    pub grid: Vec<GridAxis>,
    pub runs_per_point: u64,
    pub sampling: Sampling,
    pub dispersions: Vec<Dispersion>,
    pub requirement: Option<Requirement>,
    pub chunk_size: u64,
    /// Confidence of the exact bounds of summary.parquet and of the fit (default 0.95).
    pub confidence: f64,
    /// The pass-probability curve (None: off, or no swept numeric field).
    pub fit: Option<FitSpec>,
    /// `adcs-mc search`: the rate of each run chosen by the search (None for `run`).
    pub search: Option<crate::campaign::search::layout::Layout>,
    /// Designs, cases and whether the designs share their random cases.
    pub pairing: Pairing,
}

/// Largest grid and run counts accepted.
pub const MAX_GRID_POINTS: u64 = 1_000_000;
pub const MAX_RUNS: u64 = 1_000_000_000;
/// Largest Latin hypercube table (runs x stratified dimensions, 4 bytes each).
pub const MAX_LHS_STRATA: u64 = 100_000_000;

/// Parameters of the distribution `kind` (none for an unknown name).
fn kind_params(kind: &str) -> Vec<&'static str> {
    schema::dist(kind)
        .map(schema::Dist::param_names)
        .unwrap_or_default()
}

impl Campaign {
    /// Reads and validates a campaign file (scenario files are relative to it).
    pub fn from_file(path: &Path) -> Result<(Campaign, String), SpecError> {
        let text = std::fs::read_to_string(path).map_err(|source| SpecError::Read {
            path: path.display().to_string(),
            source,
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let stem = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "campaign".into());
        let c = Campaign::from_json_str(&text, dir, &stem, None)?;
        Ok((c, text))
    }

    /// Parses and validates campaign text. `base_override` replaces the base section's
    /// resolution by an already resolved scenario document (used by `rerun`/`--resume`
    /// from the copy stored with the results).
    pub fn from_json_str(
        text: &str,
        dir: &Path,
        default_name: &str,
        base_override: Option<&Value>,
    ) -> Result<Campaign, SpecError> {
        let v: Value = serde_json::from_str(text).map_err(|e| {
            let (path, message) = scenario::json_syntax_error(text, &e);
            SpecError::Json {
                message: match path {
                    Some(p) => format!("{p}: {message}"),
                    None => message,
                },
            }
        })?;
        if let Some(path) = scenario::duplicate_key(text) {
            return Err(SpecError::DuplicateKey { path });
        }
        let top = as_object(&v, "(root)", "the campaign")?;
        check_keys(top, "", &schema::names(schema::TOP))?;
        let name = get_str(top, "", "name")?
            .unwrap_or(default_name)
            .to_string();
        let description = get_str(top, "", "description")?.unwrap_or("").to_string();
        let seed = get_u64(top, "", "seed", "a non-negative integer (u64)")?.ok_or_else(|| {
            SpecError::Missing {
                path: "seed".into(),
                expected: "the campaign seed, a non-negative integer".into(),
            }
        })?;

        let base_scenario = match base_override {
            Some(b) => scenario::from_value(b.clone()).map_err(|source| SpecError::Scenario {
                path: "base".into(),
                source,
            })?,
            None => resolve_base(top, dir)?,
        };
        base_scenario
            .validate()
            .map_err(|source| SpecError::Scenario {
                path: "base".into(),
                source,
            })?;
        let base = serde_json::to_value(&base_scenario).expect("scenario serialises");

        let grid = parse_grid(top.get("grid"), &base)?;
        let points: u64 = grid.iter().map(|a| a.values.len() as u64).product();
        if points > MAX_GRID_POINTS {
            return Err(invalid(
                "grid",
                format!("{points} points"),
                format!("at most {MAX_GRID_POINTS} grid points"),
            ));
        }
        let runs_per_point =
            get_u64(top, "", "runs_per_point", "a positive integer")?.ok_or_else(|| {
                SpecError::Missing {
                    path: "runs_per_point".into(),
                    expected: "runs per grid point, a positive integer".into(),
                }
            })?;
        if runs_per_point == 0 {
            return Err(invalid("runs_per_point", 0, "a positive integer"));
        }
        let total = points
            .checked_mul(runs_per_point)
            .filter(|t| *t <= MAX_RUNS)
            .ok_or_else(|| {
                invalid(
                    "runs_per_point",
                    runs_per_point,
                    format!("at most {MAX_RUNS} runs in all ({points} grid points)"),
                )
            })?;
        let sampling = match get_enum(top, "", "sampling", schema::SAMPLING)? {
            None | Some("random") => Sampling::Random,
            Some(_) => Sampling::LatinHypercube,
        };
        let dispersions = parse_dispersions(top.get("dispersions"), &base, &grid)?;
        if sampling == Sampling::LatinHypercube {
            let dims: u64 = dispersions.iter().map(|d| d.lhs_dims() as u64).sum();
            if total.saturating_mul(dims) > MAX_LHS_STRATA {
                return Err(invalid(
                    "sampling",
                    "\"latin_hypercube\"",
                    format!(
                        "at most {MAX_LHS_STRATA} strata held in memory ({total} runs x {dims} stratified dimensions here); \
                         use fewer runs or \"random\" sampling"
                    ),
                ));
            }
        }
        let confidence = match get_f64(top, "", "confidence")? {
            None => 0.95,
            Some(c) if c > 0.0 && c < 1.0 => c,
            Some(c) => {
                return Err(invalid(
                    "confidence",
                    c,
                    "a confidence in (0, 1), e.g. 0.95 (not a percentage)",
                ));
            }
        };
        let requirement = match top.get("requirement") {
            None => None,
            Some(r) => Some(parse_requirement(r, &grid, runs_per_point, confidence)?),
        };
        let fit = parse_fit(top.get("fit"), &grid, &dispersions)?;
        let chunk_size = match get_u64(top, "", "chunk_size", "a positive integer")? {
            Some(0) => return Err(invalid("chunk_size", 0, "a positive integer")),
            Some(c) if c > 100_000 => {
                return Err(invalid("chunk_size", c, "at most 100000 runs per chunk"));
            }
            Some(c) => c,
            None => default_chunk_size(total),
        };
        let pairing = parse_pairing(top, &grid, fit.as_ref())?;
        let mut columns: Vec<String> = Vec::new();
        let c = Campaign {
            name,
            description,
            seed,
            base,
            base_scenario,
            grid,
            runs_per_point,
            sampling,
            dispersions,
            requirement,
            chunk_size,
            confidence,
            fit,
            search: None,
            pairing,
        };
        for col in c.input_columns() {
            if columns.contains(&col.name) {
                return Err(invalid(
                    "dispersions",
                    &col.name,
                    "distinct column names (two fields map to the same column)",
                ));
            }
            columns.push(col.name);
        }
        Ok(c)
    }

    /// Number of grid points (1 without a grid).
    pub fn grid_points(&self) -> u64 {
        self.grid.iter().map(|a| a.values.len() as u64).product()
    }

    pub fn total_runs(&self) -> u64 {
        match &self.search {
            Some(s) => s.levels.len() as u64,
            None => self.grid_points() * self.runs_per_point,
        }
    }

    /// Grid point and replicate of run `run` (for a search: the lattice level and the
    /// runs at that level before it).
    pub fn point_of(&self, run: u64) -> (u64, u64) {
        match &self.search {
            Some(s) => s.point_of(run),
            None => (run / self.runs_per_point, run % self.runs_per_point),
        }
    }

    /// Number of chunks: ceil(total / chunk_size).
    pub fn chunk_count(&self) -> u64 {
        self.total_runs().div_ceil(self.chunk_size)
    }

    /// The chunks of the runs `runs`: consecutive ranges of `chunk_size` runs from its
    /// start, the last one shorter (none for an empty range).
    pub fn chunks_of(&self, runs: std::ops::Range<u64>) -> Vec<std::ops::Range<u64>> {
        (runs.start..runs.end)
            .step_by(self.chunk_size as usize)
            .map(|s| s..(s + self.chunk_size).min(runs.end))
            .collect()
    }

    /// Value indices of each axis at grid point `g` (last axis fastest).
    pub fn grid_indices(&self, g: u64) -> Vec<usize> {
        let mut idx = vec![0; self.grid.len()];
        let mut rest = g;
        for (k, axis) in self.grid.iter().enumerate().rev() {
            let n = axis.values.len() as u64;
            idx[k] = (rest % n) as usize;
            rest /= n;
        }
        idx
    }

    /// The case of run `run`: the stream id of its dispersion draws and noise seed.
    /// Without pairing, the run index; with `"pairing": "common"`, `case_index *
    /// runs_per_point + replicate`, the same for every design.
    pub fn case_of(&self, run: u64) -> u64 {
        if self.pairing.mode == PairingMode::Independent || self.search.is_some() {
            return run;
        }
        let (g, r) = self.point_of(run);
        self.case_index(g) * self.runs_per_point + r
    }

    /// The index of grid point `g`'s value on the case axis (0 without one).
    pub fn case_index(&self, g: u64) -> u64 {
        match self.pairing.case_axis {
            Some(k) => self.grid_indices(g)[k] as u64,
            None => 0,
        }
    }

    /// Number of designs (1 without a design axis).
    pub fn design_count(&self) -> u64 {
        self.pairing
            .design_axes
            .iter()
            .map(|k| self.grid[*k].values.len() as u64)
            .product()
    }

    /// The design of grid point `g`: its indices on the design axes as one number (last
    /// design axis fastest), i.e. the grid point with the case axis removed.
    pub fn design_of(&self, g: u64) -> u64 {
        let idx = self.grid_indices(g);
        self.design_number(
            &self
                .pairing
                .design_axes
                .iter()
                .map(|k| idx[*k])
                .collect::<Vec<_>>(),
        )
    }

    fn design_number(&self, idx: &[usize]) -> u64 {
        self.pairing
            .design_axes
            .iter()
            .zip(idx)
            .fold(0, |acc, (k, i)| {
                acc * self.grid[*k].values.len() as u64 + *i as u64
            })
    }

    /// The value index on each design axis of design `design` (parallel to
    /// `pairing.design_axes`).
    pub fn design_indices(&self, design: u64) -> Vec<usize> {
        let mut idx = vec![0; self.pairing.design_axes.len()];
        let mut rest = design;
        for (j, k) in self.pairing.design_axes.iter().enumerate().rev() {
            let n = self.grid[*k].values.len() as u64;
            idx[j] = (rest % n) as usize;
            rest /= n;
        }
        idx
    }

    /// The baseline design (`baseline`; default: the first value of every design axis).
    pub fn baseline_design(&self) -> u64 {
        self.design_number(&self.pairing.baseline)
    }

    /// The design's name: the labels ([`GridAxis::label`]) of its design-axis values,
    /// joined with ", " ("baseline" when the campaign has no design axis).
    pub fn design_label(&self, design: u64) -> String {
        if self.pairing.design_axes.is_empty() {
            return "baseline".into();
        }
        self.pairing
            .design_axes
            .iter()
            .zip(self.design_indices(design))
            .map(|(k, i)| self.grid[*k].label(i))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The Latin hypercube group of grid point `g`: the grid point itself, or with
    /// pairing its case index (the designs share their strata).
    pub fn lhs_group(&self, g: u64) -> u64 {
        match self.pairing.mode {
            PairingMode::Independent => g,
            PairingMode::Common => self.case_index(g),
        }
    }

    /// Number of Latin hypercube groups ([`Campaign::lhs_group`]).
    pub fn lhs_groups(&self) -> u64 {
        match (self.pairing.mode, self.pairing.case_axis) {
            (PairingMode::Independent, _) => self.grid_points(),
            (PairingMode::Common, Some(k)) => self.grid[k].values.len() as u64,
            (PairingMode::Common, None) => 1,
        }
    }

    /// Total Latin hypercube dimensions.
    pub fn lhs_dims(&self) -> usize {
        self.dispersions.iter().map(Dispersion::lhs_dims).sum()
    }

    /// Columns of the inputs of a run in `runs.parquet`: identifiers, grid values,
    /// dispersed values, the run's noise seed.
    pub fn input_columns(&self) -> Vec<ColumnDef> {
        let mut cols = vec![
            ColumnDef::new("run_id", ColType::U64),
            ColumnDef::new("grid_point", ColType::U32),
            ColumnDef::new("replicate", ColType::U32),
        ];
        if self.search.is_some() {
            cols.push(ColumnDef::new("batch", ColType::U32));
        }
        for a in &self.grid {
            cols.extend(a.columns(a.field.shape.col_type()));
        }
        for d in &self.dispersions {
            cols.extend(d.columns.iter().cloned());
        }
        cols.push(ColumnDef::new("simulation_seed", ColType::U64));
        cols
    }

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

/// Default chunk size: about 64 chunks, between 8 and 256 runs each.
pub fn default_chunk_size(total: u64) -> u64 {
    total.div_ceil(64).clamp(8, 256)
}

fn resolve_base(top: &Map<String, Value>, dir: &Path) -> Result<Scenario, SpecError> {
    let mut doc = match top.get("base") {
        None => serde_json::to_value(Scenario::default()).expect("serialises"),
        Some(b) => {
            let bm = as_object(b, "base", "with optional `scenario` and `set`")?;
            check_keys(bm, "base", &schema::names(schema::BASE))?;
            let s = match bm.get("scenario") {
                None => Scenario::default(),
                Some(Value::String(file)) => {
                    let p = dir.join(file);
                    let text = std::fs::read_to_string(&p).map_err(|source| SpecError::Read {
                        path: format!("base.scenario (\"{}\")", p.display()),
                        source,
                    })?;
                    scenario::from_json_str(&text).map_err(|source| SpecError::Scenario {
                        path: format!("base.scenario (\"{file}\")"),
                        source,
                    })?
                }
                Some(Value::Object(_)) => {
                    scenario::from_value(bm["scenario"].clone()).map_err(|source| {
                        SpecError::Scenario {
                            path: "base.scenario".into(),
                            source,
                        }
                    })?
                }
                Some(v) => {
                    return Err(invalid(
                        "base.scenario",
                        v,
                        "a scenario file path (relative to the campaign file) or an inline scenario object",
                    ));
                }
            };
            let mut doc = serde_json::to_value(&s).expect("serialises");
            if let Some(set) = bm.get("set") {
                let sm = as_object(set, "base.set", "of dotted scenario paths to values")?;
                apply_set(&mut doc, sm, "base.set", "")?;
            }
            doc
        }
    };
    if let Some(c) = top.get("criteria") {
        let cm = as_object(c, "criteria", "of scenario criteria")?;
        let keys: Vec<String> = doc["criteria"]
            .as_object()
            .expect("criteria")
            .keys()
            .cloned()
            .collect();
        let allowed: Vec<&str> = keys.iter().map(String::as_str).collect();
        check_keys(cm, "criteria", &allowed)?;
        apply_set(&mut doc, cm, "criteria", "criteria.")?;
    }
    let s = scenario::from_value(doc).map_err(|source| SpecError::Scenario {
        path: "base".into(),
        source,
    })?;
    Ok(s)
}

/// Applies `{ "a.b": value }` entries to a full scenario document.
fn apply_set(
    doc: &mut Value,
    m: &Map<String, Value>,
    at: &str,
    prefix: &str,
) -> Result<(), SpecError> {
    for (k, v) in m {
        let field = format!("{prefix}{k}");
        let here = format!("{at}.\"{k}\"");
        let f = resolve_field(doc, &field, &here)?;
        let mut trial = doc.clone();
        set_at(&mut trial, &f.parts, v.clone());
        if let Err(source) = scenario::from_value(trial.clone()) {
            return Err(SpecError::Scenario { path: here, source });
        }
        *doc = trial;
    }
    Ok(())
}

/// Applies one value to the base and validates the result (for grid values and fixed or
/// choice values), so that a bad value is reported before anything runs.
fn check_value_on_base(
    base: &Value,
    f: &FieldRef,
    value: &Value,
    at: &str,
) -> Result<(), SpecError> {
    let mut trial = base.clone();
    set_at(&mut trial, &f.parts, value.clone());
    scenario::from_value(trial)
        .and_then(|s| s.validate())
        .map_err(|source| SpecError::Scenario {
            path: at.into(),
            source,
        })
}

fn parse_grid(g: Option<&Value>, base: &Value) -> Result<Vec<GridAxis>, SpecError> {
    let items: Vec<(String, &Value)> = match g {
        None => return Ok(vec![]),
        Some(Value::Array(a)) => a
            .iter()
            .enumerate()
            .map(|(i, v)| (format!("grid[{i}]"), v))
            .collect(),
        Some(v @ Value::Object(_)) => vec![("grid".to_string(), v)],
        Some(v) => {
            return Err(invalid(
                "grid",
                v,
                "a list of axes like [{\"field\": \"initial.rate_deg_s\", \"values\": [5, 10]}]",
            ));
        }
    };
    let mut axes: Vec<GridAxis> = Vec::new();
    for (path, item) in items {
        let m = as_object(
            item,
            &path,
            "a grid axis with `field` and `values` or `from`/`to`/`step`",
        )?;
        check_keys(m, &path, &schema::names(schema::GRID_AXIS))?;
        let field = get_str(m, &path, "field")?.ok_or_else(|| SpecError::Missing {
            path: join(&path, "field"),
            expected: "a scenario field path, e.g. \"initial.rate_deg_s\"".into(),
        })?;
        let fpath = join(&path, "field");
        let f = resolve_field(base, field, &fpath)?;
        if !f.shape.is_scalar() {
            return Err(invalid(
                &fpath,
                format!("\"{field}\""),
                format!("a scalar field (this one is {})", f.shape.describe()),
            ));
        }
        if let Some(prev) = axes.iter().position(|a| a.field.field == f.field) {
            return Err(invalid(
                &fpath,
                format!("\"{field}\""),
                format!("a field not already swept (grid[{prev}] sweeps it)"),
            ));
        }
        if let Some(prev) = axes
            .iter()
            .position(|a| a.with.iter().any(|w| w.field.field == f.field))
        {
            return Err(invalid(
                &fpath,
                format!("\"{field}\""),
                format!(
                    "a field not already swept (grid[{prev}] sets it with its values, in `with`)"
                ),
            ));
        }
        let has_range = m.contains_key("from") || m.contains_key("to") || m.contains_key("step");
        let values: Vec<Value> = match (m.get("values"), has_range) {
            (Some(_), true) => {
                return Err(invalid(
                    &path,
                    "both `values` and `from`/`to`/`step`",
                    "either a list of `values` or a range `from`, `to`, `step`",
                ));
            }
            (Some(Value::Array(a)), false) => {
                if a.is_empty() {
                    return Err(invalid(&join(&path, "values"), "[]", "at least one value"));
                }
                a.clone()
            }
            (Some(v), false) => return Err(invalid(&join(&path, "values"), v, "a list of values")),
            (None, true) => {
                let from = req_f64(m, &path, "from", "the first value of the range")?;
                let to = req_f64(m, &path, "to", "the last value of the range (inclusive)")?;
                let step = req_f64(m, &path, "step", "the positive spacing of the range")?;
                if step <= 0.0 {
                    return Err(invalid(&join(&path, "step"), step, "a positive step"));
                }
                if to < from {
                    return Err(invalid(
                        &join(&path, "to"),
                        to,
                        format!("a value >= from ({from})"),
                    ));
                }
                let n = ((to - from) / step + 1e-9).floor() + 1.0;
                if n > 10_000.0 {
                    return Err(invalid(
                        &join(&path, "step"),
                        step,
                        "at most 10000 values per axis",
                    ));
                }
                (0..n as u64)
                    .map(|k| {
                        let x = from + k as f64 * step;
                        // Whole numbers stay integers in JSON (prints "5", not "5.0").
                        if x.fract() == 0.0 && x.abs() < 9e15 {
                            Value::from(x as i64)
                        } else {
                            Value::from(x)
                        }
                    })
                    .collect()
            }
            (None, false) => {
                return Err(SpecError::Missing {
                    path: join(&path, "values"),
                    expected: "a list of `values`, or `from`, `to` and `step`".into(),
                });
            }
        };
        if values.len() > 10_000 {
            return Err(invalid(
                &join(&path, "values"),
                format!("{} values", values.len()),
                "at most 10000 values per axis",
            ));
        }
        // The grid's size is known before its values are checked one by one.
        let sizes: Vec<String> = axes
            .iter()
            .map(|a| a.values.len().to_string())
            .chain([values.len().to_string()])
            .collect();
        let points =
            axes.iter().map(|a| a.values.len() as u64).product::<u64>() * values.len() as u64;
        if points > MAX_GRID_POINTS {
            return Err(invalid(
                "grid",
                format!("{points} points ({})", sizes.join(" x ")),
                format!("at most {MAX_GRID_POINTS} grid points (a grid too large to run)"),
            ));
        }
        let given = values;
        let op = match get_enum(m, &path, "op", schema::OPS)? {
            None | Some("set") => Op::Set,
            Some("add") => Op::Add,
            Some(_) => Op::Scale,
        };
        let base_value = get_at(base, &f.parts).cloned().unwrap_or(Value::Null);
        if op != Op::Set {
            let opath = join(&path, "op");
            let word = format!("\"{}\"", op.name());
            match f.shape {
                Shape::Number => {}
                Shape::OptionalNumber => {
                    return Err(invalid(
                        &opath,
                        word,
                        format!(
                            "\"set\": {field} is null in the base scenario (computed by its rule), so there is no base value to {} ; \
                             give it a base value in `base.set`, or sweep a relative knob of the design with \"set\"",
                            if op == Op::Add { "add to" } else { "scale" }
                        ),
                    ));
                }
                s => {
                    return Err(invalid(
                        &opath,
                        word,
                        format!(
                            "\"set\" for a field that is not a number ({field} is {})",
                            s.describe()
                        ),
                    ));
                }
            }
        }
        let labels = parse_labels(m, &path, given.len())?;
        let with = parse_with(m, &path, base, &f, &axes, given.len())?;
        let mut values: Vec<Value> = Vec::with_capacity(given.len());
        for (i, v) in given.iter().enumerate() {
            let vp = if m.contains_key("values") {
                format!("{path}.values[{i}]")
            } else {
                format!("{path} (value {v})")
            };
            if !f.shape.admits(v) {
                return Err(invalid(
                    &vp,
                    v,
                    match op {
                        Op::Set => f.shape.describe(),
                        Op::Add => "a number (added to the base value)".into(),
                        Op::Scale => "a number (the factor on the base value)".into(),
                    },
                ));
            }
            let applied = op.apply(&base_value, v);
            if op != Op::Set && !applied.as_f64().is_some_and(f64::is_finite) {
                return Err(invalid(
                    &vp,
                    v,
                    format!(
                        "a value giving a finite {field} (base value {base_value}, op \"{}\")",
                        op.name()
                    ),
                ));
            }
            let same =
                |j: usize| values[j] == applied && with.iter().all(|w| w.values[j] == w.values[i]);
            if let Some(j) = (0..i).find(|j| same(*j)) {
                let what = match (op, with.is_empty()) {
                    (Op::Set, true) => "distinct values".to_string(),
                    (_, true) => format!(
                        "distinct values once applied (value {j} gives the same {field} = {applied})"
                    ),
                    (_, false) => format!(
                        "distinct designs: value {j} has the same value and the same `with` values"
                    ),
                };
                return Err(invalid(&vp, v, what));
            }
            if with.is_empty() {
                check_value_on_base(base, &f, &applied, &vp)?;
            } else {
                let mut trial = base.clone();
                set_at(&mut trial, &f.parts, applied.clone());
                for w in &with {
                    set_at(&mut trial, &w.field.parts, w.values[i].clone());
                }
                scenario::from_value(trial)
                    .and_then(|s| s.validate())
                    .map_err(|source| SpecError::Scenario {
                        path: format!("{vp} with its `with` values"),
                        source,
                    })?;
            }
            values.push(applied);
        }
        let column = column_name(&f.field, None);
        axes.push(GridAxis {
            field: f,
            values,
            column,
            given,
            op,
            labels,
            with,
        });
    }
    Ok(axes)
}

/// Longest label of a grid value (`grid[].labels`).
pub const MAX_LABEL_CHARS: usize = 32;

/// `grid[i].labels`: one short, distinct, non-empty label per value.
fn parse_labels(
    m: &Map<String, Value>,
    path: &str,
    n: usize,
) -> Result<Option<Vec<String>>, SpecError> {
    let Some(l) = m.get("labels") else {
        return Ok(None);
    };
    let lp = join(path, "labels");
    let Value::Array(a) = l else {
        return Err(invalid(
            &lp,
            l,
            format!("a list of {n} labels (strings), one per value"),
        ));
    };
    if a.len() != n {
        return Err(invalid(
            &lp,
            format!("{} labels", a.len()),
            format!("one label per value ({n})"),
        ));
    }
    let mut out: Vec<String> = Vec::with_capacity(n);
    for (i, x) in a.iter().enumerate() {
        let ip = format!("{lp}[{i}]");
        let Value::String(s) = x else {
            return Err(invalid(&ip, x, "a label (a string)"));
        };
        if s.trim().is_empty() {
            return Err(invalid(&ip, x, "a non-empty label"));
        }
        if s.chars().count() > MAX_LABEL_CHARS {
            return Err(invalid(
                &ip,
                x,
                format!("a short label (at most {MAX_LABEL_CHARS} characters)"),
            ));
        }
        if let Some(j) = out.iter().position(|o| o == s) {
            return Err(invalid(
                &ip,
                x,
                format!("distinct labels (labels[{j}] is the same)"),
            ));
        }
        out.push(s.clone());
    }
    Ok(Some(out))
}

/// `grid[i].with`: further scalar fields set with the axis's values, one value each.
fn parse_with(
    m: &Map<String, Value>,
    path: &str,
    base: &Value,
    main: &FieldRef,
    axes: &[GridAxis],
    n: usize,
) -> Result<Vec<WithField>, SpecError> {
    let Some(w) = m.get("with") else {
        return Ok(Vec::new());
    };
    let wp = join(path, "with");
    let wm = as_object(
        w,
        &wp,
        "of further scenario fields to lists of values, one per value of the axis",
    )?;
    let mut out: Vec<WithField> = Vec::new();
    for (k, list) in wm {
        let kp = format!("{wp}.\"{k}\"");
        let f = resolve_field(base, k, &wp)?;
        if !f.shape.is_scalar() {
            return Err(invalid(
                &wp,
                format!("\"{k}\""),
                format!("a scalar field (this one is {})", f.shape.describe()),
            ));
        }
        if f.field == main.field {
            return Err(invalid(
                &wp,
                format!("\"{k}\""),
                "another field than the axis's own `field`",
            ));
        }
        if let Some(prev) = axes.iter().position(|a| {
            a.field.field == f.field || a.with.iter().any(|x| x.field.field == f.field)
        }) {
            return Err(invalid(
                &wp,
                format!("\"{k}\""),
                format!("a field no other axis sweeps (grid[{prev}] sweeps it)"),
            ));
        }
        let Value::Array(a) = list else {
            return Err(invalid(
                &kp,
                list,
                format!("a list of {n} values, one per value of the axis"),
            ));
        };
        if a.len() != n {
            return Err(invalid(
                &kp,
                format!("{} values", a.len()),
                format!("one value per value of the axis ({n})"),
            ));
        }
        for (i, v) in a.iter().enumerate() {
            let ok = f.shape.admits(v) || (f.shape == Shape::OptionalNumber && v.is_null());
            if !ok {
                return Err(invalid(&format!("{kp}[{i}]"), v, f.shape.describe()));
            }
        }
        let column = column_name(&f.field, None);
        out.push(WithField {
            field: f,
            values: a.clone(),
            column,
        });
    }
    Ok(out)
}

/// A scalar distribution from an object with `dist` and its parameters (`extra` keys
/// are allowed alongside, for the dispersion's own keys).
fn parse_scalar(
    m: &Map<String, Value>,
    path: &str,
    kind: &str,
    extra: &[&str],
) -> Result<Scalar, SpecError> {
    let mut allowed: Vec<&str> = extra.to_vec();
    allowed.push("dist");
    allowed.extend(kind_params(kind));
    for k in m.keys() {
        if !allowed.contains(&k.as_str()) {
            let other = schema::DISTS
                .iter()
                .find(|d| d.params.iter().any(|p| p.name == k));
            let hint = match (closest(k, &allowed), other) {
                (Some(s), _) => format!(" (did you mean `{s}`?)"),
                (None, Some(_)) => format!(
                    " (not a parameter of \"{kind}\", which takes: {})",
                    kind_params(kind).join(", ")
                ),
                (None, None) => format!(" (\"{kind}\" takes: {})", kind_params(kind).join(", ")),
            };
            return Err(SpecError::UnknownField {
                path: join(path, k),
                hint,
            });
        }
    }
    let low_high = |what: &str| -> Result<(f64, f64), SpecError> {
        let low = req_f64(m, path, "low", &format!("the lower bound of the {what}"))?;
        let high = req_f64(m, path, "high", &format!("the upper bound of the {what}"))?;
        if high <= low {
            return Err(invalid(
                &join(path, "high"),
                high,
                format!("a value above low ({low}); use \"fixed\" for a constant"),
            ));
        }
        Ok((low, high))
    };
    let sigma = || -> Result<(f64, f64), SpecError> {
        let mean = req_f64(m, path, "mean", "the mean")?;
        let sigma = req_f64(m, path, "sigma", "the standard deviation")?;
        if sigma <= 0.0 {
            return Err(invalid(
                &join(path, "sigma"),
                sigma,
                "a positive standard deviation; use \"fixed\" for a constant",
            ));
        }
        Ok((mean, sigma))
    };
    Ok(match kind {
        "fixed" => Scalar::Fixed(m.get("value").cloned().ok_or_else(|| SpecError::Missing {
            path: join(path, "value"),
            expected: "the fixed value".into(),
        })?),
        "uniform" => {
            let (low, high) = low_high("uniform interval")?;
            Scalar::Uniform { low, high }
        }
        "log_uniform" => {
            let (low, high) = low_high("log-uniform interval")?;
            if low <= 0.0 {
                return Err(invalid(
                    &join(path, "low"),
                    low,
                    "a positive lower bound (log-uniform)",
                ));
            }
            Scalar::LogUniform { low, high }
        }
        "normal" => {
            let (mean, sigma) = sigma()?;
            Scalar::Normal { mean, sigma }
        }
        "truncated_normal" => {
            let (mean, sigma) = sigma()?;
            let k = get_f64(m, path, "sigmas")?;
            let (lo, hi) = (get_f64(m, path, "low")?, get_f64(m, path, "high")?);
            let (low, high) = match (k, lo, hi) {
                (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
                    return Err(invalid(
                        path,
                        "both `sigmas` and `low`/`high`",
                        "the truncation either by `sigmas` or by bounds `low`/`high`",
                    ));
                }
                (Some(k), None, None) => {
                    if k <= 0.0 {
                        return Err(invalid(
                            &join(path, "sigmas"),
                            k,
                            "a positive number of standard deviations",
                        ));
                    }
                    (mean - k * sigma, mean + k * sigma)
                }
                (None, None, None) => {
                    return Err(SpecError::Missing {
                        path: join(path, "sigmas"),
                        expected: "the truncation: `sigmas` (e.g. 3) or bounds `low` and/or `high`"
                            .into(),
                    });
                }
                (None, lo, hi) => (lo.unwrap_or(f64::NEG_INFINITY), hi.unwrap_or(f64::INFINITY)),
            };
            if high <= low {
                return Err(invalid(
                    &join(path, "high"),
                    high,
                    format!("a value above low ({low})"),
                ));
            }
            let mass = crate::campaign::dispersion::norm_cdf((high - mean) / sigma)
                - crate::campaign::dispersion::norm_cdf((low - mean) / sigma);
            if mass < 1e-9 {
                return Err(invalid(
                    path,
                    format!("[{low}, {high}]"),
                    format!(
                        "bounds holding a real part of the normal's probability (this interval holds {mass:.1e})"
                    ),
                ));
            }
            Scalar::TruncatedNormal {
                mean,
                sigma,
                low,
                high,
            }
        }
        "choice" => {
            let values = match m.get("values") {
                Some(Value::Array(a)) if !a.is_empty() => a.clone(),
                Some(v) => {
                    return Err(invalid(
                        &join(path, "values"),
                        v,
                        "a non-empty list of values",
                    ));
                }
                None => {
                    return Err(SpecError::Missing {
                        path: join(path, "values"),
                        expected: "the list of values to choose from".into(),
                    });
                }
            };
            let weights = match m.get("weights") {
                None => vec![1.0; values.len()],
                Some(Value::Array(w)) => {
                    if w.len() != values.len() {
                        return Err(invalid(
                            &join(path, "weights"),
                            format!("{} weights", w.len()),
                            format!("one weight per value ({})", values.len()),
                        ));
                    }
                    let mut out = Vec::with_capacity(w.len());
                    for (i, x) in w.iter().enumerate() {
                        match x.as_f64() {
                            Some(x) if x.is_finite() && x >= 0.0 => out.push(x),
                            _ => {
                                return Err(invalid(
                                    &format!("{path}.weights[{i}]"),
                                    x,
                                    "a weight >= 0",
                                ));
                            }
                        }
                    }
                    if out.iter().sum::<f64>() <= 0.0 {
                        return Err(invalid(
                            &join(path, "weights"),
                            Value::Array(w.clone()),
                            "weights with a positive sum",
                        ));
                    }
                    out
                }
                Some(v) => return Err(invalid(&join(path, "weights"), v, "a list of weights")),
            };
            Scalar::Choice { values, weights }
        }
        _ => unreachable!("scalar kinds only"),
    })
}

/// A nested scalar distribution object (`magnitude`, `moment_scale`).
fn parse_nested_scalar(v: &Value, path: &str) -> Result<Scalar, SpecError> {
    let m = as_object(
        v,
        path,
        "a distribution like {\"dist\": \"uniform\", \"low\": 0.9, \"high\": 1.1}",
    )?;
    let kind = get_enum(m, path, "dist", &schema::scalar_dist_names())?.ok_or_else(|| {
        SpecError::Missing {
            path: join(path, "dist"),
            expected: "a scalar distribution name".into(),
        }
    })?;
    let s = parse_scalar(m, path, kind, &[])?;
    if !s.is_numeric() {
        return Err(invalid(path, v, "a numeric distribution"));
    }
    Ok(s)
}

fn parse_dispersions(
    d: Option<&Value>,
    base: &Value,
    grid: &[GridAxis],
) -> Result<Vec<Dispersion>, SpecError> {
    let list = match d {
        None => return Ok(vec![]),
        Some(Value::Array(a)) => a,
        Some(v) => {
            return Err(invalid(
                "dispersions",
                v,
                "a list of dispersions like [{\"field\": ..., \"dist\": ...}]",
            ));
        }
    };
    let mut out: Vec<Dispersion> = Vec::new();
    for (i, item) in list.iter().enumerate() {
        let path = format!("dispersions[{i}]");
        let m = as_object(item, &path, "a dispersion with `field` and `dist`")?;
        let field = get_str(m, &path, "field")?.ok_or_else(|| SpecError::Missing {
            path: join(&path, "field"),
            expected: "the scenario field to disperse, e.g. \"initial.axis\"".into(),
        })?;
        let fpath = join(&path, "field");
        let kinds = schema::dist_names();
        let kind = get_enum(m, &path, "dist", &kinds)?.ok_or_else(|| SpecError::Missing {
            path: join(&path, "dist"),
            expected: format!("the distribution, one of {}", quoted(&kinds)),
        })?;
        let def = schema::dist(kind).expect("a name from the table");
        let f = resolve_field(base, field, &fpath)?;
        if let Some(k) = grid.iter().position(|a| a.field.field == f.field) {
            return Err(invalid(
                &fpath,
                format!("\"{field}\""),
                format!("a field that is not swept by the grid (grid[{k}] sweeps it)"),
            ));
        }
        if let Some(k) = grid
            .iter()
            .position(|a| a.with.iter().any(|w| w.field.field == f.field))
        {
            return Err(invalid(
                &fpath,
                format!("\"{field}\""),
                format!(
                    "a field that is not set by the grid (grid[{k}] sets it per grid point, in `with`)"
                ),
            ));
        }
        if let Some(j) = out.iter().position(|o| o.field.field == f.field) {
            return Err(invalid(
                &fpath,
                format!("\"{field}\""),
                format!("a field not already dispersed (dispersions[{j}] disperses it)"),
            ));
        }
        let op = match get_enum(m, &path, "op", schema::OPS)? {
            None | Some("set") => Op::Set,
            Some("add") => Op::Add,
            Some(_) => Op::Scale,
        };
        if !def.takes_op && m.contains_key("op") {
            return Err(invalid(
                &join(&path, "op"),
                &m["op"],
                format!("nothing here: \"{kind}\" always replaces the field"),
            ));
        }
        let components = match get_enum(m, &path, "components", schema::COMPONENTS)? {
            None | Some("each") => Components::Each,
            Some(_) => Components::Same,
        };
        if m.contains_key("components") && !(matches!(f.shape, Shape::Vector(_)) && def.scalar) {
            return Err(invalid(
                &join(&path, "components"),
                &m["components"],
                "nothing here: `components` applies to a scalar distribution on a vector field",
            ));
        }
        let base_value = get_at(base, &f.parts).expect("resolved");
        let shape_err = |what: &str| {
            invalid(
                &fpath,
                format!("\"{field}\""),
                format!("{what} (this field is {})", f.shape.describe()),
            )
        };
        let base_name = f.field.clone();
        let is_epoch = f.field == "epoch_utc";
        let (kind_v, columns) = match kind {
            "unit_vector" => {
                check_keys(m, &path, &def.dispersion_keys())?;
                if f.shape != Shape::Vector(3) {
                    return Err(shape_err("a 3-vector field for \"unit_vector\""));
                }
                if op == Op::Scale {
                    return Err(invalid(
                        &join(&path, "op"),
                        "\"scale\"",
                        "\"set\" or \"add\" for a unit vector",
                    ));
                }
                let magnitude = m
                    .get("magnitude")
                    .map(|v| parse_nested_scalar(v, &join(&path, "magnitude")))
                    .transpose()?;
                (
                    DispersionKind::UnitVector { magnitude, op },
                    vector_columns(&base_name, 3),
                )
            }
            "random_rotation" => {
                check_keys(m, &path, &def.dispersion_keys())?;
                if f.shape != Shape::Vector(4) {
                    return Err(shape_err(
                        "a quaternion field (4 numbers, scalar last) for \"random_rotation\"",
                    ));
                }
                (DispersionKind::Rotation, vector_columns(&base_name, 4))
            }
            "inertia" => {
                check_keys(m, &path, &def.dispersion_keys())?;
                if f.field != "spacecraft.inertia_kg_m2" {
                    return Err(shape_err("spacecraft.inertia_kg_m2 for \"inertia\""));
                }
                let ms = m.get("moment_scale").ok_or_else(|| SpecError::Missing {
                    path: join(&path, "moment_scale"),
                    expected: "the distribution of the factor on each principal moment, e.g. {\"dist\": \"uniform\", \"low\": 0.9, \"high\": 1.1}".into(),
                })?;
                let moment_scale = parse_nested_scalar(ms, &join(&path, "moment_scale"))?;
                let sigma = get_f64(m, &path, "axis_rotation_sigma_deg")?.unwrap_or(0.0);
                if !(0.0..=45.0).contains(&sigma) {
                    return Err(invalid(
                        &join(&path, "axis_rotation_sigma_deg"),
                        sigma,
                        "a small rotation, 0 to 45 deg",
                    ));
                }
                let max_redraws =
                    get_u64(m, &path, "max_redraws", "a non-negative integer")?.unwrap_or(1000);
                if max_redraws > 1_000_000 {
                    return Err(invalid(
                        &join(&path, "max_redraws"),
                        max_redraws,
                        "at most 1000000",
                    ));
                }
                let mat: [[f64; 3]; 3] =
                    serde_json::from_value(base_value.clone()).expect("inertia matrix");
                let frame = PrincipalFrame::of(&mat);
                let labels: Vec<String> = if is_axis_ordered(&frame) {
                    component_labels(3)
                } else {
                    vec!["1".into(), "2".into(), "3".into()]
                };
                let mut cols = Vec::new();
                for c in ["xx", "yy", "zz", "xy", "xz", "yz"] {
                    cols.push(ColumnDef::new(
                        &column_name(&base_name, Some(c)),
                        ColType::F64,
                    ));
                }
                for l in &labels {
                    cols.push(ColumnDef::new(
                        &format!("spacecraft_inertia_scale_{l}"),
                        ColType::F64,
                    ));
                }
                cols.push(ColumnDef::new(
                    "spacecraft_inertia_axis_rotation_deg",
                    ColType::F64,
                ));
                cols.push(ColumnDef::new("spacecraft_inertia_redraws", ColType::U32));
                (
                    DispersionKind::Inertia {
                        spec: InertiaDispersion {
                            moment_scale,
                            axis_rotation_sigma_deg: sigma,
                            max_redraws: max_redraws as u32,
                        },
                        frame,
                    },
                    cols,
                )
            }
            _ => {
                let own: Vec<&str> = schema::names(schema::DISPERSION)
                    .into_iter()
                    .filter(|k| *k != "dist")
                    .collect();
                let dist = parse_scalar(m, &path, kind, &own)?;
                if op != Op::Set && !dist.is_numeric() {
                    return Err(invalid(
                        &join(&path, "op"),
                        format!("\"{}\"", if op == Op::Add { "add" } else { "scale" }),
                        "\"set\" for non-numeric values",
                    ));
                }
                let whole_vector = matches!(&dist, Scalar::Fixed(v) if v.is_array())
                    || matches!(&dist, Scalar::Choice { values, .. } if values.iter().any(Value::is_array));
                if is_epoch && op == Op::Add {
                    if !dist.is_numeric() {
                        return Err(invalid(
                            &fpath,
                            "\"epoch_utc\"",
                            "a numeric distribution of seconds to add",
                        ));
                    }
                    if let Some(x) =
                        largest_offset(&dist).filter(|x| x.is_finite() && *x > MAX_EPOCH_OFFSET_S)
                    {
                        return Err(invalid(
                            &path,
                            format!("offsets up to {x:e} s"),
                            format!(
                                "epoch offsets within +-{MAX_EPOCH_OFFSET_S:e} s (10 000 years), so that the epoch stays a date"
                            ),
                        ));
                    }
                    check_epoch_offsets_on_base(base, &dist, &path)?;
                    let cols = vec![
                        ColumnDef::new("epoch_utc", ColType::Str),
                        ColumnDef::new("epoch_offset_s", ColType::F64),
                    ];
                    (DispersionKind::EpochOffset { dist }, cols)
                } else if is_epoch && op == Op::Scale {
                    return Err(invalid(
                        &join(&path, "op"),
                        "\"scale\"",
                        "\"set\" (an ISO 8601 date) or \"add\" (seconds) for epoch_utc",
                    ));
                } else if whole_vector {
                    let Shape::Vector(n) = f.shape else {
                        return Err(shape_err("a vector field for vector values"));
                    };
                    check_values(
                        &dist,
                        &path,
                        |v| Shape::Vector(n).admits(v),
                        &Shape::Vector(n).describe(),
                    )?;
                    if m.contains_key("components") {
                        return Err(invalid(
                            &join(&path, "components"),
                            &m["components"],
                            "nothing here: whole-vector values have no per-component draws",
                        ));
                    }
                    if op == Op::Set {
                        check_dist_values_on_base(base, &f, &dist, &path)?;
                    }
                    (
                        DispersionKind::VectorValue { dist, op },
                        vector_columns(&base_name, n),
                    )
                } else {
                    match f.shape {
                        Shape::Number | Shape::OptionalNumber => {
                            if !dist.is_numeric() {
                                return Err(invalid(
                                    &path,
                                    item,
                                    format!(
                                        "numeric values for {} ({})",
                                        f.field,
                                        f.shape.describe()
                                    ),
                                ));
                            }
                            if f.shape == Shape::OptionalNumber && op != Op::Set {
                                return Err(invalid(
                                    &join(&path, "op"),
                                    if op == Op::Add {
                                        "\"add\""
                                    } else {
                                        "\"scale\""
                                    },
                                    format!(
                                        "\"set\": {} is null in the base, so there is nothing to add to or scale",
                                        f.field
                                    ),
                                ));
                            }
                        }
                        Shape::Str | Shape::Bool => {
                            if !matches!(dist, Scalar::Fixed(_) | Scalar::Choice { .. }) {
                                return Err(shape_err(
                                    "\"fixed\" or \"choice\" values for a non-numeric field",
                                ));
                            }
                            check_values(&dist, &path, |v| f.shape.admits(v), &f.shape.describe())?;
                        }
                        Shape::Vector(_) => {
                            if !dist.is_numeric() {
                                return Err(invalid(
                                    &path,
                                    item,
                                    "numeric values for a vector field",
                                ));
                            }
                        }
                        Shape::Matrix3 => {
                            return Err(shape_err(
                                "the \"inertia\" dispersion for the inertia matrix",
                            ));
                        }
                    }
                    if op == Op::Set && f.shape.is_scalar() {
                        check_dist_values_on_base(base, &f, &dist, &path)?;
                    }
                    let cols = match f.shape {
                        Shape::Vector(n) => vector_columns(&base_name, n),
                        s => vec![ColumnDef::new(&column_name(&base_name, None), s.col_type())],
                    };
                    (
                        DispersionKind::Scalar {
                            dist,
                            op,
                            components,
                        },
                        cols,
                    )
                }
            }
        };
        out.push(Dispersion {
            field: f,
            kind: kind_v,
            columns,
        });
    }
    Ok(out)
}

/// Largest epoch offset a run may add, s (about 10 000 years: no date beyond it parses).
pub const MAX_EPOCH_OFFSET_S: f64 = 3.2e11;

/// The largest |value| a bounded distribution can draw (None for the normal).
fn largest_offset(d: &Scalar) -> Option<f64> {
    match d {
        Scalar::Fixed(v) => v.as_f64().map(f64::abs),
        Scalar::Uniform { low, high }
        | Scalar::LogUniform { low, high }
        | Scalar::TruncatedNormal { low, high, .. } => Some(low.abs().max(high.abs())),
        Scalar::Choice { values, .. } => values
            .iter()
            .filter_map(Value::as_f64)
            .map(f64::abs)
            .reduce(f64::max),
        Scalar::Normal { .. } => None,
    }
}

/// The probability at which the normal's unbounded tails are cut for
/// [`reachable_range`]: below the smallest probability any sampler uses (an open-interval
/// uniform is at least 2^-54, a Latin hypercube stratum divides that by at most 1e9 runs:
/// about 5.6e-26), so no draw lies beyond it (about 11.4 standard deviations).
const TAIL_PROBABILITY: f64 = 1e-30;

/// The smallest and largest value a numeric distribution can draw (None for
/// non-numeric values).
fn reachable_range(d: &Scalar) -> Option<(f64, f64)> {
    let k = -crate::campaign::dispersion::norm_inv_cdf(TAIL_PROBABILITY);
    match d {
        Scalar::Fixed(v) => v.as_f64().map(|x| (x, x)),
        Scalar::Uniform { low, high } | Scalar::LogUniform { low, high } => Some((*low, *high)),
        Scalar::Normal { mean, sigma } => Some((mean - k * sigma, mean + k * sigma)),
        Scalar::TruncatedNormal {
            mean,
            sigma,
            low,
            high,
        } => Some((low.max(mean - k * sigma), high.min(mean + k * sigma))),
        Scalar::Choice { values, .. } => {
            let xs: Vec<f64> = values.iter().filter_map(Value::as_f64).collect();
            (!xs.is_empty()).then(|| {
                xs.iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                        (a.min(*x), b.max(*x))
                    })
            })
        }
    }
}

/// Both ends of the epochs an `epoch_utc` offset can reach make a valid scenario (the
/// field model's validity above all: a dispersed epoch outside it would make those runs
/// errors).
fn check_epoch_offsets_on_base(base: &Value, dist: &Scalar, path: &str) -> Result<(), SpecError> {
    let Some((lo, hi)) = reachable_range(dist) else {
        return Ok(());
    };
    let Some(epoch) = base["epoch_utc"]
        .as_str()
        .and_then(|e| crate::env::time::Epoch::parse_iso8601(e).ok())
    else {
        return Ok(()); // the base's own validation names a bad epoch
    };
    for x in [lo, hi] {
        if !(x.is_finite() && x.abs() <= MAX_EPOCH_OFFSET_S) {
            return Err(invalid(
                path,
                format!("offsets up to {x:e} s"),
                format!(
                    "epoch offsets within +-{MAX_EPOCH_OFFSET_S:e} s (10 000 years), so that the epoch stays a date"
                ),
            ));
        }
        let date = epoch.plus_seconds(x).to_iso8601();
        let mut trial = base.clone();
        trial["epoch_utc"] = Value::String(date.clone());
        scenario::from_value(trial)
            .and_then(|s| s.validate())
            .map_err(|source| SpecError::Scenario {
                path: format!(
                    "{path} (an offset of {x} s it can draw, from the base epoch {})",
                    base["epoch_utc"]
                ),
                source,
            })?;
    }
    Ok(())
}

fn is_axis_ordered(frame: &PrincipalFrame) -> bool {
    (0..3).all(|k| frame.axes.column(k).iamax() == k)
}

fn vector_columns(field: &str, n: usize) -> Vec<ColumnDef> {
    component_labels(n)
        .iter()
        .map(|c| ColumnDef::new(&column_name(field, Some(c)), ColType::F64))
        .collect()
}

fn check_values(
    dist: &Scalar,
    path: &str,
    ok: impl Fn(&Value) -> bool,
    expected: &str,
) -> Result<(), SpecError> {
    match dist {
        Scalar::Fixed(v) if !ok(v) => Err(invalid(&join(path, "value"), v, expected.to_string())),
        Scalar::Choice { values, .. } => {
            for (i, v) in values.iter().enumerate() {
                if !ok(v) {
                    return Err(invalid(
                        &format!("{path}.values[{i}]"),
                        v,
                        expected.to_string(),
                    ));
                }
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

/// Each fixed or choice value must make a valid scenario on its own.
fn check_dist_values_on_base(
    base: &Value,
    f: &FieldRef,
    dist: &Scalar,
    path: &str,
) -> Result<(), SpecError> {
    match dist {
        Scalar::Fixed(v) => check_value_on_base(base, f, v, &join(path, "value")),
        Scalar::Choice { values, .. } => {
            for (i, v) in values.iter().enumerate() {
                check_value_on_base(base, f, v, &format!("{path}.values[{i}]"))?;
            }
            Ok(())
        }
        _ => Ok(()),
    }
}

fn parse_requirement(
    r: &Value,
    grid: &[GridAxis],
    runs_per_point: u64,
    campaign_confidence: f64,
) -> Result<Requirement, SpecError> {
    use crate::stats::{binomial, normal, percent};
    let path = "requirement";
    let m = as_object(
        r,
        path,
        "with `min_pass_rate` (or `p0` and `p1` for a sequential test), optional `statistic`, `confidence` and `up_to`",
    )?;
    check_keys(m, path, &schema::names(schema::REQUIREMENT))?;
    let statistic = get_enum(m, path, "statistic", schema::STATISTICS)?
        .map_or(Statistic::Observed, |s| {
            Statistic::from_name(s).expect("schema::STATISTICS are Statistic names")
        });
    const SEQUENTIAL_KEYS: [&str; 5] = ["p0", "p1", "alpha", "beta", "max_runs"];
    if statistic != Statistic::Sequential
        && let Some(k) = SEQUENTIAL_KEYS.iter().find(|k| m.contains_key(**k))
    {
        return Err(invalid(
            &join(path, k),
            &m[*k],
            "no such key unless \"statistic\" is \"sequential\"",
        ));
    }
    let confidence = match (get_f64(m, path, "confidence")?, statistic) {
        (None, Statistic::WilsonLower95) => 0.975,
        (None, _) => campaign_confidence,
        (Some(c), Statistic::WilsonLower95) => {
            return Err(invalid(
                "requirement.confidence",
                c,
                "no confidence with \"wilson_lower_95\" (the lower end of the two-sided 95 % interval); \
                 use \"statistic\": \"wilson_lower_bound\" with a confidence",
            ));
        }
        (Some(c), Statistic::Observed | Statistic::Sequential) => {
            return Err(invalid(
                "requirement.confidence",
                c,
                format!(
                    "no confidence with \"{}\" (it bounds nothing); use \"statistic\": \"exact_lower_bound\" for a bound at a confidence",
                    statistic.name()
                ),
            ));
        }
        (Some(c), _) if c > 0.0 && c < 1.0 => c,
        (Some(c), _) => {
            return Err(invalid(
                "requirement.confidence",
                c,
                "a confidence in (0, 1), e.g. 0.95 (not a percentage)",
            ));
        }
    };
    if statistic == Statistic::Sequential {
        return parse_sequential(m, grid, runs_per_point);
    }
    let p = req_f64(m, path, "min_pass_rate", "the minimum pass rate, e.g. 0.99")?;
    if !(p > 0.0 && p <= 1.0) {
        return Err(invalid(
            "requirement.min_pass_rate",
            p,
            "a pass rate in (0, 1], e.g. 0.99 (not a percentage)",
        ));
    }
    // Can runs_per_point demonstrate p at all? The best case is every run passing.
    let bound = match statistic {
        Statistic::ExactLowerBound => Some(("exact lower bound", confidence)),
        Statistic::WilsonLowerBound => Some(("Wilson lower bound", confidence)),
        Statistic::WilsonLower95 => Some(("Wilson lower bound (95 % two-sided)", 0.975)),
        _ => None,
    };
    if let Some((what, c)) = bound {
        let best = statistic
            .value(runs_per_point, runs_per_point, c)
            .unwrap_or(f64::NAN);
        if best < p {
            let exact = if p < 1.0 {
                let n: Vec<String> = (0..3)
                    .map(|k| binomial::runs_needed(p, c, k).to_string())
                    .collect();
                format!(
                    "; demonstrating {p} at {} confidence takes at least {} runs per point with no failure for the exact bound ({} with one failure, {} with two)",
                    percent(c),
                    n[0],
                    n[1],
                    n[2]
                )
            } else {
                String::new()
            };
            let wilson = if statistic == Statistic::ExactLowerBound {
                String::new()
            } else {
                let z = normal::quantile(c);
                format!(", {} for the Wilson bound", (p * z * z / (1.0 - p)).ceil())
            };
            return Err(invalid(
                "requirement.min_pass_rate",
                p,
                format!(
                    "a rate the {what} can reach with {runs_per_point} runs per point (at most {best:.4} even with every run passing){exact}{wilson}; \
                     raise runs_per_point or use statistic \"observed\""
                ),
            ));
        }
    }
    let up_to = match m.get("up_to") {
        None => None,
        Some(u) => {
            let up = "requirement.up_to";
            let um = as_object(u, up, "with `field` (a grid axis) and `value`")?;
            check_keys(um, up, &schema::names(schema::UP_TO))?;
            let field = get_str(um, up, "field")?.ok_or_else(|| SpecError::Missing {
                path: format!("{up}.field"),
                expected: "a grid axis field".into(),
            })?;
            let value = req_f64(
                um,
                up,
                "value",
                "the largest grid value the requirement covers",
            )?;
            let axis = grid
                .iter()
                .position(|a| a.field.field == field)
                .ok_or_else(|| {
                    let names: Vec<String> = grid.iter().map(|a| a.field.field.clone()).collect();
                    let hint = match closest(field, names.iter()) {
                        Some(s) => format!(" (did you mean \"{s}\"?)"),
                        None if names.is_empty() => " (the campaign has no grid)".into(),
                        None => format!(" (the grid sweeps: {})", names.join(", ")),
                    };
                    invalid(
                        &format!("{up}.field"),
                        format!("\"{field}\""),
                        format!("a field swept by the grid{hint}"),
                    )
                })?;
            let vals = grid[axis].numeric_values().ok_or_else(|| {
                invalid(
                    &format!("{up}.field"),
                    format!("\"{field}\""),
                    "a grid axis with numeric values",
                )
            })?;
            let (lo, hi) = vals
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(*x), b.max(*x))
                });
            if value > hi {
                return Err(invalid(
                    &format!("{up}.value"),
                    value,
                    format!(
                        "a value within the grid (largest {field} is {hi}), so that the requirement can be demonstrated"
                    ),
                ));
            }
            if value < lo {
                return Err(invalid(
                    &format!("{up}.value"),
                    value,
                    format!("a value within the grid (smallest {field} is {lo})"),
                ));
            }
            Some(UpTo { axis, value })
        }
    };
    Ok(Requirement {
        min_pass_rate: p,
        statistic,
        confidence,
        up_to,
        sequential: None,
    })
}

/// The sequential test's parameters (`"statistic": "sequential"`).
fn parse_sequential(
    m: &Map<String, Value>,
    grid: &[GridAxis],
    runs_per_point: u64,
) -> Result<Requirement, SpecError> {
    let path = "requirement";
    for k in ["min_pass_rate", "up_to"] {
        if let Some(v) = m.get(k) {
            return Err(invalid(
                &join(path, k),
                v,
                "no such key with \"statistic\": \"sequential\" (the test is between `p0`, a pass rate to accept, and `p1`, one to reject, over the campaign's one grid point)",
            ));
        }
    }
    let points: u64 = grid.iter().map(|a| a.values.len() as u64).product();
    if points != 1 {
        return Err(invalid(
            "requirement.statistic",
            "\"sequential\"",
            format!(
                "a campaign with one grid point (this one has {points}): the test takes one stream of runs in run-index order; \
                 fix the swept field in `base.set`, or disperse it"
            ),
        ));
    }
    let rate = |key: &str, what: &str| -> Result<f64, SpecError> {
        let v = req_f64(m, path, key, what)?;
        if v > 0.0 && v < 1.0 {
            Ok(v)
        } else {
            Err(invalid(&join(path, key), v, "a pass rate in (0, 1)"))
        }
    };
    let p0 = rate("p0", "the acceptable pass rate, e.g. 0.95")?;
    let p1 = rate("p1", "the rejectable pass rate, below p0, e.g. 0.8")?;
    if p1 >= p0 {
        return Err(invalid(
            "requirement.p1",
            p1,
            format!("a pass rate below p0 = {p0} (the rate the gate rejects)"),
        ));
    }
    let error_rate = |key: &str| -> Result<f64, SpecError> {
        match get_f64(m, path, key)? {
            None => Ok(0.05),
            Some(v) if v > 0.0 && v < 0.5 => Ok(v),
            Some(v) => Err(invalid(
                &join(path, key),
                v,
                "an error rate in (0, 0.5), e.g. 0.05",
            )),
        }
    };
    let alpha = error_rate("alpha")?;
    let beta = error_rate("beta")?;
    let max_runs = match get_u64(m, path, "max_runs", "a positive integer")? {
        None => runs_per_point,
        Some(n) if n == runs_per_point => n,
        Some(n) => {
            return Err(invalid(
                "requirement.max_runs",
                n,
                format!(
                    "the campaign's runs_per_point ({runs_per_point}), which caps the test; give one of them, or both equal"
                ),
            ));
        }
    };
    let seq = Sequential {
        p0,
        p1,
        alpha,
        beta,
        max_runs,
    };
    let need = crate::stats::sprt::Sprt::from(seq).min_runs_to_accept();
    if need > max_runs {
        return Err(invalid(
            "requirement.max_runs",
            max_runs,
            format!(
                "enough runs for the test to accept at all: with p0 = {p0}, p1 = {p1}, alpha = {alpha} and beta = {beta} \
                 it accepts after {need} passing runs at the earliest"
            ),
        ));
    }
    Ok(Requirement {
        min_pass_rate: p0,
        statistic: Statistic::Sequential,
        confidence: 1.0 - alpha,
        up_to: None,
        sequential: Some(seq),
    })
}

/// `pairing` and `baseline`: the case axis (the grid axis of the fitted field, or of
/// `initial.rate_deg_s` without a fit), the design axes (every other one) and the
/// baseline design.
fn parse_pairing(
    top: &Map<String, Value>,
    grid: &[GridAxis],
    fit: Option<&FitSpec>,
) -> Result<Pairing, SpecError> {
    let mode = match get_enum(top, "", "pairing", schema::PAIRINGS)? {
        None | Some("independent") => PairingMode::Independent,
        Some(_) => PairingMode::Common,
    };
    let case_field = fit.map_or("initial.rate_deg_s", |f| f.field.as_str());
    let case_axis = grid.iter().position(|a| a.field.field == case_field);
    let design_axes: Vec<usize> = (0..grid.len()).filter(|k| Some(*k) != case_axis).collect();
    let mut baseline = vec![0; design_axes.len()];
    if mode == PairingMode::Common && design_axes.is_empty() {
        let why = match case_axis {
            Some(k) => format!(
                "the grid's only axis, grid[{k}] ({case_field}), is the case axis: its values are cases, not designs"
            ),
            None => "the campaign has no grid".into(),
        };
        return Err(invalid(
            "pairing",
            "\"common\"",
            format!(
                "a campaign with designs to pair: a grid axis other than the case axis ({case_field}, the fitted field); {why}. \
                 Add an axis of designs, or remove `pairing`"
            ),
        ));
    }
    if let Some(b) = top.get("baseline") {
        if mode != PairingMode::Common {
            return Err(invalid(
                "baseline",
                b,
                "no `baseline` without \"pairing\": \"common\" (it names the design the paired designs are compared with)",
            ));
        }
        let bm = as_object(
            b,
            "baseline",
            "mapping design axis fields to one of their values or labels",
        )?;
        let names: Vec<String> = design_axes
            .iter()
            .map(|k| grid[*k].field.field.clone())
            .collect();
        for (k, v) in bm {
            let kp = format!("baseline.\"{k}\"");
            let Some(j) = names.iter().position(|n| n == k) else {
                let why = if k == case_field && case_axis.is_some() {
                    format!(" ({k} is the case axis: its values are cases, not designs)")
                } else {
                    match closest(k, names.iter()) {
                        Some(s) => format!(" (did you mean \"{s}\"?)"),
                        None => String::new(),
                    }
                };
                return Err(invalid(
                    "baseline",
                    format!("\"{k}\""),
                    format!(
                        "the field of a design axis, one of {}{why}",
                        names
                            .iter()
                            .map(|n| format!("\"{n}\""))
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            };
            let a = &grid[design_axes[j]];
            let n = a.values.len();
            let by_label: Vec<usize> = match (&a.labels, v) {
                (Some(l), Value::String(s)) => (0..n).filter(|i| l[*i] == *s).collect(),
                _ => Vec::new(),
            };
            let num_eq = |x: &Value| match (x.as_f64(), v.as_f64()) {
                (Some(p), Some(q)) => p == q,
                _ => x == v,
            };
            let hits = if by_label.is_empty() {
                (0..n)
                    .filter(|i| num_eq(&a.given[*i]) || num_eq(&a.values[*i]))
                    .collect()
            } else {
                by_label
            };
            match hits.as_slice() {
                [i] => baseline[j] = *i,
                [] => {
                    let vals: Vec<String> = a.given.iter().map(Value::to_string).collect();
                    let labels = match &a.labels {
                        Some(l) => format!(" or one of its labels {}", quoted(&strs(l))),
                        None => String::new(),
                    };
                    return Err(invalid(
                        &kp,
                        v,
                        format!(
                            "one of the values of grid[{}] [{}]{labels}",
                            design_axes[j],
                            vals.join(", ")
                        ),
                    ));
                }
                [i, i2, ..] => {
                    return Err(invalid(
                        &kp,
                        v,
                        format!(
                            "one design of grid[{}]: values[{i}] and values[{i2}] both have this value (with different `with` values); {}",
                            design_axes[j],
                            if a.labels.is_some() {
                                "name it by its label"
                            } else {
                                "give the axis `labels` and name the baseline by its label"
                            }
                        ),
                    ));
                }
            }
        }
    }
    Ok(Pairing {
        mode,
        case_axis,
        design_axes,
        baseline,
    })
}

/// The pass-probability curve (`fit`): on by default when `initial.rate_deg_s` is a
/// numeric grid axis with two values or more, or a scalar dispersion.
fn parse_fit(
    v: Option<&Value>,
    grid: &[GridAxis],
    dispersions: &[Dispersion],
) -> Result<Option<FitSpec>, SpecError> {
    use crate::stats::glm::Link;
    const DEFAULT_FIELD: &str = "initial.rate_deg_s";
    // The column of `field` in runs.parquet and its grid axis, if it is swept.
    let swept = |field: &str| -> Option<(String, Option<usize>)> {
        if let Some(k) = grid.iter().position(|a| a.field.field == field) {
            let a = &grid[k];
            return (a.numeric_values().is_some() && a.values.len() >= 2)
                .then(|| (a.column.clone(), Some(k)));
        }
        dispersions
            .iter()
            .find(|d| d.field.field == field)
            .filter(|d| d.columns.len() == 1 && d.columns[0].dtype == ColType::F64)
            .map(|d| (d.columns[0].name.clone(), None))
    };
    let default = || {
        swept(DEFAULT_FIELD).map(|(column, axis)| FitSpec {
            field: DEFAULT_FIELD.into(),
            column,
            axis,
            link: Link::Logit,
            p: vec![0.5, 0.9, 0.99],
        })
    };
    let m = match v {
        None => return Ok(default()),
        Some(Value::Bool(false)) => return Ok(None),
        Some(Value::Bool(true)) => {
            return default().map(Some).ok_or_else(|| {
                invalid(
                    "fit",
                    "true",
                    format!("a campaign that sweeps {DEFAULT_FIELD} (a numeric grid axis of two values or more, or a scalar dispersion); name another field in `fit.field`"),
                )
            });
        }
        Some(other) => as_object(
            other,
            "fit",
            "false, true, or an object with optional `field`, `link` and `p`",
        )?,
    };
    check_keys(m, "fit", &schema::names(schema::FIT))?;
    let field = get_str(m, "fit", "field")?.unwrap_or(DEFAULT_FIELD);
    let (column, axis) = swept(field).ok_or_else(|| {
        let names: Vec<String> = grid
            .iter()
            .map(|a| a.field.field.clone())
            .chain(dispersions.iter().map(|d| d.field.field.clone()))
            .collect();
        let hint = match closest(field, names.iter()) {
            Some(s) if s != field => format!(" (did you mean \"{s}\"?)"),
            _ => String::new(),
        };
        invalid(
            "fit.field",
            format!("\"{field}\""),
            format!("a field the campaign sweeps with numbers: a grid axis of two values or more, or a scalar dispersion{hint}"),
        )
    })?;
    let link = match get_enum(m, "fit", "link", schema::LINKS)? {
        None => Link::Logit,
        Some(l) => Link::parse(l).expect("a name of schema::LINKS"),
    };
    let p = match m.get("p") {
        None => vec![0.5, 0.9, 0.99],
        Some(Value::Array(a)) if !a.is_empty() && a.len() <= 20 => {
            let mut p = Vec::new();
            for (i, x) in a.iter().enumerate() {
                match x.as_f64() {
                    Some(q) if q > 0.0 && q < 1.0 => p.push(q),
                    _ => {
                        return Err(invalid(
                            &format!("fit.p[{i}]"),
                            x,
                            "a pass probability in (0, 1), e.g. 0.99",
                        ));
                    }
                }
            }
            p
        }
        Some(x) => {
            return Err(invalid(
                "fit.p",
                x,
                "a list of 1 to 20 pass probabilities in (0, 1), e.g. [0.5, 0.9, 0.99]",
            ));
        }
    };
    Ok(Some(FitSpec {
        field: field.to_string(),
        column,
        axis,
        link,
        p,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn statistic_names_are_the_schema_list() {
        let names: Vec<&str> = Statistic::ALL.iter().map(|s| s.name()).collect();
        assert_eq!(names, schema::STATISTICS);
    }

    #[test]
    fn column_names_insert_components_before_units() {
        assert_eq!(
            column_name("spacecraft.com_offset_m", Some("x")),
            "spacecraft_com_offset_x_m"
        );
        assert_eq!(column_name("initial.axis", Some("y")), "initial_axis_y");
        assert_eq!(column_name("initial.q_BN", Some("4")), "initial_q_BN_4");
        assert_eq!(
            column_name("sensors.gyro.initial_bias_rad_s", Some("z")),
            "sensors_gyro_initial_bias_z_rad_s"
        );
        assert_eq!(
            column_name("sensors.magnetometer.bias_T", Some("x")),
            "sensors_magnetometer_bias_x_T"
        );
        assert_eq!(
            column_name("actuators.magnetorquer.max_dipole_Am2", Some("x")),
            "actuators_magnetorquer_max_dipole_x_Am2"
        );
        assert_eq!(
            column_name("initial.rate_deg_s", None),
            "initial_rate_deg_s"
        );
        assert_eq!(
            column_name("spacecraft.inertia_kg_m2", Some("xy")),
            "spacecraft_inertia_xy_kg_m2"
        );
    }

    #[test]
    fn minimal_campaign() {
        let c = Campaign::from_json_str(
            r#"{"seed": 1, "runs_per_point": 3}"#,
            Path::new("."),
            "x",
            None,
        )
        .unwrap();
        assert_eq!(c.total_runs(), 3);
        assert_eq!(c.grid_points(), 1);
        assert_eq!(c.chunk_size, 8);
    }

    fn parse(text: &str) -> Result<Campaign, SpecError> {
        Campaign::from_json_str(text, Path::new("."), "x", None)
    }

    fn err(text: &str) -> String {
        parse(text).unwrap_err().to_string()
    }

    #[test]
    fn grid_op_scale_and_add_apply_to_the_base_value() {
        let c = parse(
            r#"{"seed": 1, "runs_per_point": 1, "grid": [
                {"field": "actuators.wheels.max_torque_Nm", "op": "scale", "values": [0.5, 1, 2]},
                {"field": "initial.rate_deg_s", "op": "add", "values": [-5, 0, 5]}]}"#,
        )
        .unwrap();
        let t = c.base["actuators"]["wheels"]["max_torque_Nm"]
            .as_f64()
            .unwrap();
        let r = c.base["initial"]["rate_deg_s"].as_f64().unwrap();
        assert_eq!(
            c.grid[0].numeric_values().unwrap(),
            vec![0.5 * t, t, 2.0 * t]
        );
        assert_eq!(c.grid[0].given, vec![json!(0.5), json!(1), json!(2)]);
        assert_eq!(
            c.grid[1].numeric_values().unwrap(),
            vec![r - 5.0, r, r + 5.0]
        );
        assert_eq!(c.grid[0].label(2), "2x");
        assert_eq!(c.grid[1].label(0), "-5");
        assert_eq!(c.grid[1].label(2), "+5");
        assert!(
            c.describe()
                .contains("scale by [0.5, 1, 2] on the base value")
        );
        // Plain axes keep their columns; no label column without labels.
        let names: Vec<String> = c.input_columns().into_iter().map(|c| c.name).collect();
        assert_eq!(
            names[3..5],
            ["actuators_wheels_max_torque_Nm", "initial_rate_deg_s"]
        );
    }

    #[test]
    fn grid_op_errors_name_the_field_and_the_fix() {
        let e = err(r#"{"seed": 1, "runs_per_point": 1, "grid": [
                {"field": "control.detumble.gain_Nms", "op": "scale", "values": [0.5, 2]}]}"#);
        assert!(e.starts_with("grid[0].op = \"scale\""), "{e}");
        assert!(
            e.contains("null in the base") && e.contains("base.set"),
            "{e}"
        );
        let e = err(r#"{"seed": 1, "runs_per_point": 1, "grid": [
                {"field": "fsw.determination", "op": "add", "values": ["triad"]}]}"#);
        assert!(e.contains("not a number"), "{e}");
        let e = err(r#"{"seed": 1, "runs_per_point": 1, "grid": [
                {"field": "initial.rate_deg_s", "op": "scale", "values": [1, "x"]}]}"#);
        assert!(e.starts_with("grid[0].values[1] = \"x\""), "{e}");
        // With a base value, scaling the gain is fine.
        let c = parse(
            r#"{"seed": 1, "runs_per_point": 1, "base": {"set": {"control.detumble.gain_Nms": 0.01}},
                "grid": [{"field": "control.detumble.gain_Nms", "op": "scale", "values": [0.5, 2]}]}"#,
        )
        .unwrap();
        assert_eq!(c.grid[0].numeric_values().unwrap(), vec![0.005, 0.02]);
        // An applied value must still be valid: a negative gain is not.
        let e = err(
            r#"{"seed": 1, "runs_per_point": 1, "base": {"set": {"control.detumble.gain_Nms": 0.01}},
                "grid": [{"field": "control.detumble.gain_Nms", "op": "add", "values": [0, -1]}]}"#,
        );
        assert!(e.contains("grid[0].values[1]"), "{e}");
    }

    #[test]
    fn labels_add_a_column_and_are_checked() {
        let c = parse(
            r#"{"seed": 1, "runs_per_point": 1, "grid": [
                {"field": "fsw.determination", "values": ["triad", "q_method"], "labels": ["TRIAD", "q-method"]}]}"#,
        )
        .unwrap();
        let names: Vec<String> = c.input_columns().into_iter().map(|c| c.name).collect();
        assert_eq!(
            names[3..5],
            ["fsw_determination", "fsw_determination_label"]
        );
        assert_eq!(c.grid[0].label(1), "q-method");
        let base = r#"{"seed": 1, "runs_per_point": 1, "grid": [
                {"field": "fsw.determination", "values": ["triad", "q_method"], "labels": LABELS}]}"#;
        let e = err(&base.replace("LABELS", r#"["a"]"#));
        assert!(
            e.starts_with("grid[0].labels = 1 labels: expected one label per value (2)"),
            "{e}"
        );
        let e = err(&base.replace("LABELS", r#"["a", "a"]"#));
        assert!(
            e.starts_with("grid[0].labels[1] = \"a\": expected distinct labels"),
            "{e}"
        );
        let e = err(&base.replace("LABELS", r#"["a", ""]"#));
        assert!(e.contains("non-empty"), "{e}");
        let e = err(&base.replace("LABELS", r#"["a", 3]"#));
        assert!(e.starts_with("grid[0].labels[1] = 3"), "{e}");
        let e = err(&base.replace("LABELS", &format!("[\"a\", \"{}\"]", "x".repeat(33))));
        assert!(e.contains("at most 32 characters"), "{e}");
    }

    const WITH: &str = r#"{"seed": 1, "runs_per_point": 1, "grid": [
        {"field": "fsw.determination", "values": ["triad", "triad", "q_method"],
         "with": {"actuators.wheels.max_torque_Nm": [0.001, 0.002, 0.001]}}]}"#;

    #[test]
    fn with_fields_are_set_together_and_make_columns() {
        let c = parse(WITH).unwrap();
        let a = &c.grid[0];
        assert_eq!(a.with.len(), 1);
        let names: Vec<String> = c.input_columns().into_iter().map(|c| c.name).collect();
        assert_eq!(
            names[3..5],
            ["fsw_determination", "actuators_wheels_max_torque_Nm"]
        );
        assert_eq!(a.label(1), "triad (max_torque_Nm 0.002)");
        let mut doc = c.base.clone();
        a.apply(&mut doc, 2);
        assert_eq!(doc["fsw"]["determination"], json!("q_method"));
        assert_eq!(doc["actuators"]["wheels"]["max_torque_Nm"], json!(0.001));
        assert!(
            c.describe()
                .contains("  with actuators.wheels.max_torque_Nm: [0.001, 0.002, 0.001]")
        );
    }

    #[test]
    fn with_errors() {
        // Length mismatch.
        let e = err(&WITH.replace("[0.001, 0.002, 0.001]", "[0.001, 0.002]"));
        assert!(
            e.starts_with("grid[0].with.\"actuators.wheels.max_torque_Nm\" = 2 values: expected one value per value of the axis (3)"),
            "{e}"
        );
        // The same design twice.
        let e = err(&WITH.replace("[0.001, 0.002, 0.001]", "[0.001, 0.001, 0.002]"));
        assert!(
            e.starts_with("grid[0].values[1] = \"triad\": expected distinct designs"),
            "{e}"
        );
        // A with field swept by another axis, or dispersed.
        let e = err(r#"{"seed": 1, "runs_per_point": 1, "grid": [
            {"field": "fsw.determination", "values": ["triad"], "with": {"actuators.wheels.max_torque_Nm": [0.001]}},
            {"field": "actuators.wheels.max_torque_Nm", "values": [0.003]}]}"#);
        assert!(
            e.starts_with("grid[1].field = \"actuators.wheels.max_torque_Nm\""),
            "{e}"
        );
        assert!(e.contains("grid[0] sets it"), "{e}");
        let two = r#"{"seed": 1, "runs_per_point": 1, "grid": [
            {"field": "actuators.wheels.max_torque_Nm", "values": [0.003]},
            {"field": "fsw.determination", "values": ["triad"], "with": {"actuators.wheels.max_torque_Nm": [0.001]}}]}"#;
        let e = err(two);
        assert!(
            e.starts_with("grid[1].with = \"actuators.wheels.max_torque_Nm\""),
            "{e}"
        );
        assert!(e.contains("grid[0] sweeps it"), "{e}");
        let e = err(&WITH.replace(
            "\"runs_per_point\": 1,",
            r#""runs_per_point": 1, "dispersions": [{"field": "actuators.wheels.max_torque_Nm", "dist": "uniform", "low": 0.001, "high": 0.002}],"#,
        ));
        assert!(e.starts_with("dispersions[0].field"), "{e}");
        assert!(e.contains("in `with`"), "{e}");
        // A with field must exist, be scalar, and not be the axis's own field.
        let e = err(&WITH.replace(
            "actuators.wheels.max_torque_Nm",
            "actuators.wheels.max_torq_Nm",
        ));
        assert!(e.contains("unknown scenario field"), "{e}");
        let e = err(&WITH.replace("actuators.wheels.max_torque_Nm", "fsw.determination"));
        assert!(e.contains("another field than the axis"), "{e}");
        let e = err(&WITH.replace("0.002", "\"big\""));
        assert!(
            e.starts_with("grid[0].with.\"actuators.wheels.max_torque_Nm\"[1] = \"big\""),
            "{e}"
        );
    }

    const PAIRED: &str = r#"{"seed": 1, "runs_per_point": 3, "pairing": "common", "grid": [
        {"field": "fsw.determination", "values": ["triad", "q_method"], "labels": ["T", "Q"]},
        {"field": "initial.rate_deg_s", "values": [5, 10]},
        {"field": "actuators.wheels.max_torque_Nm", "values": [0.001, 0.002]}]}"#;

    #[test]
    fn pairing_cases_and_designs() {
        let c = parse(PAIRED).unwrap();
        assert_eq!(c.pairing.mode, PairingMode::Common);
        assert_eq!(c.pairing.case_axis, Some(1));
        assert_eq!(c.pairing.design_axes, vec![0, 2]);
        assert_eq!(c.design_count(), 4);
        assert_eq!(c.baseline_design(), 0);
        assert_eq!(c.design_label(0), "T, 0.001");
        assert_eq!(c.design_label(3), "Q, 0.002");
        // Grid point g = (i0 * 2 + i1) * 2 + i2; design = i0 * 2 + i2; case = i1 * 3 + r.
        for g in 0..c.grid_points() {
            let idx = c.grid_indices(g);
            assert_eq!(c.design_of(g), (idx[0] * 2 + idx[2]) as u64);
            assert_eq!(c.design_indices(c.design_of(g)), vec![idx[0], idx[2]]);
            for r in 0..3 {
                let run = g * 3 + r;
                assert_eq!(c.case_of(run), idx[1] as u64 * 3 + r);
            }
        }
        let i = parse(&PAIRED.replace("\"common\"", "\"independent\"")).unwrap();
        assert_eq!(i.case_of(17), 17);
        assert_eq!(i.lhs_group(5), 5);
        assert!(
            c.describe()
                .contains("pairing: common random numbers: 4 designs")
        );
        // The baseline by label and by value.
        let b = parse(&PAIRED.replace(
            "\"pairing\": \"common\",",
            r#""pairing": "common", "baseline": {"fsw.determination": "Q", "actuators.wheels.max_torque_Nm": 0.002},"#,
        ))
        .unwrap();
        assert_eq!(b.pairing.baseline, vec![1, 1]);
        assert_eq!(b.baseline_design(), 3);
        let b = parse(&PAIRED.replace(
            "\"pairing\": \"common\",",
            r#""pairing": "common", "baseline": {"fsw.determination": "q_method"},"#,
        ))
        .unwrap();
        assert_eq!(b.baseline_design(), 2);
    }

    #[test]
    fn a_fit_on_an_axis_with_with_fields_is_the_case_axis() {
        let c = parse(
            r#"{"seed": 1, "runs_per_point": 2, "pairing": "common", "grid": [
                {"field": "fsw.determination", "values": ["triad", "q_method"]},
                {"field": "initial.rate_deg_s", "values": [5, 5, 10],
                 "with": {"actuators.wheels.max_torque_Nm": [0.001, 0.002, 0.001]}}]}"#,
        )
        .unwrap();
        let fit = c.fit.as_ref().unwrap();
        assert_eq!(
            (fit.axis, fit.column.as_str()),
            (Some(1), "initial_rate_deg_s")
        );
        assert_eq!(c.pairing.case_axis, Some(1));
        assert_eq!(c.pairing.design_axes, vec![0]);
        // Run 11 = grid point 5 = (1, 2), replicate 1: case 2 * 2 + 1.
        assert_eq!(c.case_of(11), 5);
        assert_eq!(c.case_of(5), 5);
        assert_eq!(c.lhs_groups(), 3);
    }

    #[test]
    fn pairing_errors() {
        let with_baseline = |b: &str| {
            err(&PAIRED.replace(
                "\"pairing\": \"common\",",
                &format!(r#""pairing": "common", "baseline": {b},"#),
            ))
        };
        let e = with_baseline(r#"{"fsw.determinatio": "T"}"#);
        assert!(
            e.starts_with("baseline = \"fsw.determinatio\": expected the field of a design axis"),
            "{e}"
        );
        assert!(e.contains("did you mean \"fsw.determination\""), "{e}");
        let e = with_baseline(r#"{"initial.rate_deg_s": 5}"#);
        assert!(e.contains("is the case axis"), "{e}");
        let e = with_baseline(r#"{"fsw.determination": "davenport"}"#);
        assert!(
            e.starts_with("baseline.\"fsw.determination\" = \"davenport\": expected one of the values of grid[0] [\"triad\", \"q_method\"] or one of its labels \"T\", \"Q\""),
            "{e}"
        );
        let e = err(&PAIRED.replace(
            "\"pairing\": \"common\",",
            r#""baseline": {"fsw.determination": "T"},"#,
        ));
        assert!(e.starts_with("baseline = "), "{e}");
        assert!(e.contains("without \"pairing\": \"common\""), "{e}");
        let e = err(r#"{"seed": 1, "runs_per_point": 3, "pairing": "common",
            "grid": [{"field": "initial.rate_deg_s", "values": [5, 10]}]}"#);
        assert!(
            e.starts_with("pairing = \"common\": expected a campaign with designs to pair"),
            "{e}"
        );
        let e = err(r#"{"seed": 1, "runs_per_point": 3, "pairing": "common"}"#);
        assert!(e.contains("no grid"), "{e}");
        let e = err(r#"{"seed": 1, "runs_per_point": 3, "pairing": "paired"}"#);
        assert!(e.contains("one of \"independent\", \"common\""), "{e}");
        // An ambiguous value (repeated with different `with` values) needs a label.
        let e = err(&WITH.replace(
            "\"runs_per_point\": 1,",
            r#""runs_per_point": 1, "pairing": "common", "baseline": {"fsw.determination": "triad"},"#,
        ));
        assert!(
            e.contains("values[0] and values[1] both have this value"),
            "{e}"
        );
    }

    #[test]
    fn grid_range_and_indices() {
        let c = Campaign::from_json_str(
            r#"{"seed": 1, "runs_per_point": 2, "grid": [{"field": "initial.rate_deg_s", "from": 5, "to": 40, "step": 5},
                {"field": "mission.mode", "values": ["detumble", "mission"]}]}"#,
            Path::new("."),
            "x",
            None,
        )
        .unwrap();
        assert_eq!(c.grid[0].values.len(), 8);
        assert_eq!(c.grid_points(), 16);
        assert_eq!(c.grid_indices(3), vec![1, 1]);
        assert_eq!(c.grid_indices(15), vec![7, 1]);
    }
}
