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
use crate::sim::scenario::{self, Scenario, ScenarioError};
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
    pub values: Vec<Value>,
    pub column: String,
}

impl GridAxis {
    /// The values as numbers (None if the axis is not numeric).
    pub fn numeric_values(&self) -> Option<Vec<f64>> {
        self.values.iter().map(Value::as_f64).collect()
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
            cols.push(ColumnDef::new(&a.column, a.field.shape.col_type()));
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
            let _ = writeln!(
                s,
                "grid {}: {} values [{}]",
                a.field.field,
                a.values.len(),
                vals.join(", ")
            );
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
            "  simulation.seed = per-run sensor-noise seed from (seed, run index){}",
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
        for (i, v) in values.iter().enumerate() {
            let vp = if m.contains_key("values") {
                format!("{path}.values[{i}]")
            } else {
                format!("{path} (value {v})")
            };
            if !f.shape.admits(v) {
                return Err(invalid(&vp, v, f.shape.describe()));
            }
            if values[..i].contains(v) {
                return Err(invalid(&vp, v, "distinct values"));
            }
            check_value_on_base(base, &f, v, &vp)?;
        }
        let column = column_name(&f.field, None);
        axes.push(GridAxis {
            field: f,
            values,
            column,
        });
    }
    Ok(axes)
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
