//! Executing a campaign: per-run scenarios, rayon workers, chunked output, resume,
//! shards, merge and rerun.
//!
//! Run `i` is built from the campaign alone: grid point `g = i / runs_per_point`,
//! replicate `r = i % runs_per_point`, the base scenario with the grid values of `g`, the
//! dispersions drawn in file order from `dispersion_rng(seed, i)`, and
//! `simulation.seed = noise_seed(seed, i)` ([`crate::campaign::streams`]). With Latin
//! hypercube sampling the stratum of each scalar draw is `pi_{g,d}(r)`, the permutations
//! drawn from `lhs_rng(seed, g)` before anything runs. Nothing depends on the worker that
//! runs `i` or on when it finishes, so the results are identical for any thread count,
//! any shard split and after any interruption.
//!
//! Shard K of N owns the contiguous runs `floor(T (K-1)/N) .. floor(T K/N)` of the `T`
//! runs ([`Shard::runs`]): the shards are disjoint, complete and differ by at most one
//! run for any N (a shard is empty when N > T). Within its runs (all of them without
//! `--shard`) a directory groups runs in chunks of `chunk_size` consecutive run indices,
//! counted from its first run. A finished chunk is written to
//! `chunks/chunk-FIRST-LAST.parquet` (temporary name, fsync, rename) and then listed in
//! `chunks/finished.json` as a half-open run range (rewritten the same way), so memory
//! stays flat and `--resume` redoes at most the chunks that were in flight when the
//! process stopped. `merge` copies the finished chunks of every shard into one
//! directory, checks that their ranges tile `0..T` exactly and assembles them in run
//! order, so the merged tables hold the same rows as an unsharded run.

use crate::campaign::dispersion::{Scalar, random_quaternion, uniform_open01, unit_vector};
use crate::campaign::spec::{
    Campaign, Components, DispersionKind, Op, Sampling, Shape, SpecError, get_at, set_at,
};
use crate::campaign::streams;
use crate::campaign::summary::{self, PointSummary, RequirementResult, RunFacts, json_cell};
use crate::campaign::tables::{self, Cell, ColumnDef, RunRecord};
use crate::dynamics::step::LANES;
use crate::fsio;
use crate::sim::parquet::{TableError, read_frame};
use crate::sim::record::{RunOutcome, Status, Trajectory};
use crate::sim::scenario::{self, Scenario};
use crate::sim::simulator::{SimError, Simulator, run_batch};
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};
use sha2::{Digest, Sha256};
use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::time::Instant;

/// Errors of running, merging or rerunning a campaign.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The user's input (exit code 2).
    #[error("{0}")]
    Input(String),
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    /// Writing, creating or removing a file of the output failed.
    #[error("cannot write {path}: {source}{}", io_hint(source))]
    Write {
        path: String,
        source: std::io::Error,
    },
    #[error(transparent)]
    Table(TableError),
    #[error("{path}: {source}")]
    Spec { path: String, source: SpecError },
    /// A signal stopped the campaign (the runs in flight were finished first).
    #[error("interrupted by {signal}")]
    Interrupted { signal: String, number: i32 },
    /// Another process holds the output directory's lock.
    #[error(
        "{path}: another adcs-mc process is writing this directory; wait for it to finish, or stop it (Ctrl-C) and continue with --resume, or choose another --out"
    )]
    Busy { path: String },
    /// The campaign stopped before its end (`cause`); the `saved_runs` runs of the
    /// chunks listed as finished are kept and `--resume` continues from them.
    #[error("{cause}")]
    Incomplete {
        cause: Box<RunError>,
        saved_runs: u64,
        total_runs: u64,
        saved_chunks: u64,
        total_chunks: u64,
    },
}

impl RunError {
    /// Whether the error is the user's input (exit code 2) rather than a runtime failure.
    pub fn is_input(&self) -> bool {
        matches!(self, RunError::Input(_) | RunError::Spec { .. })
    }

    /// The signal number if a signal stopped the campaign.
    pub fn signal(&self) -> Option<i32> {
        match self {
            RunError::Interrupted { number, .. } => Some(*number),
            RunError::Incomplete { cause, .. } => cause.signal(),
            _ => None,
        }
    }
}

impl From<TableError> for RunError {
    fn from(e: TableError) -> Self {
        match e {
            TableError::Io { path, source } => RunError::Io { path, source },
            TableError::Polars {
                path,
                source: polars::prelude::PolarsError::IO { error, .. },
            } => RunError::Io {
                path,
                source: std::io::Error::new(error.kind(), error.to_string()),
            },
            e => RunError::Table(e),
        }
    }
}

/// Plain words for the I/O failures a user can act on.
fn io_hint(e: &std::io::Error) -> &'static str {
    use std::io::ErrorKind as K;
    match e.kind() {
        K::StorageFull => ": the disk is full",
        K::QuotaExceeded => ": the disk quota is exceeded",
        K::ReadOnlyFilesystem => ": the file system is read-only",
        K::PermissionDenied => ": no permission to write there",
        K::NotADirectory => ": a part of the path is a file, not a directory",
        _ => "",
    }
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.display().to_string(),
        source,
    }
}

fn write_err(path: &Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |source| RunError::Write {
        path: path.display().to_string(),
        source,
    }
}

/// A table error of writing `target`: its I/O failures are write failures.
fn table_write_err(target: &Path) -> impl Fn(TableError) -> RunError + '_ {
    move |e| match RunError::from(e) {
        RunError::Io { path, source } if path == target.display().to_string() => {
            RunError::Write { path, source }
        }
        e => e,
    }
}

/// The version recorded in manifests; shards of different versions are not merged.
pub const TOOL_VERSION: &str = env!("CARGO_PKG_VERSION");
/// This build's identity (`build.rs`: a hash of the sources that compute results, the
/// embedded coefficients, the locked dependencies and the compiler). Two builds with one
/// version number can differ in their results; resuming and merging need the same build.
pub const TOOL_BUILD: &str = env!("ADCS_MC_BUILD_ID");

/// SHA-256 of bytes, hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    let d = Sha256::digest(bytes);
    d.iter().map(|b| format!("{b:02x}")).collect()
}

/// Latin hypercube strata of every grid point: `perms[(g * dims + d) * n + r]`.
#[derive(Debug, Clone)]
pub struct LhsTable {
    pub dims: usize,
    pub n: u64,
    pub perms: Vec<u32>,
}

impl LhsTable {
    pub fn new(c: &Campaign) -> Self {
        let dims = c.lhs_dims();
        let n = c.runs_per_point;
        let mut perms = Vec::with_capacity(c.grid_points() as usize * dims * n as usize);
        for g in 0..c.grid_points() {
            let mut rng = streams::lhs_rng(c.seed, g);
            for _ in 0..dims {
                perms.extend(crate::campaign::dispersion::permutation(
                    n as usize, &mut rng,
                ));
            }
        }
        Self { dims, n, perms }
    }

    /// Strata of replicate `r` at grid point `g`, one per dimension.
    pub fn strata(&self, g: u64, r: u64) -> Vec<u32> {
        (0..self.dims)
            .map(|d| self.perms[((g as usize * self.dims + d) * self.n as usize) + r as usize])
            .collect()
    }
}

/// Where scalar draws get their probabilities: plain uniforms, or Latin hypercube strata
/// jittered by the run's own stream.
struct UniformSource {
    strata: Option<Vec<u32>>,
    cursor: usize,
    n: u64,
}

impl UniformSource {
    fn next(&mut self, rng: &mut ChaCha8Rng) -> f64 {
        match &self.strata {
            Some(s) => {
                let u = crate::campaign::dispersion::lhs_probability(s[self.cursor], self.n, rng);
                self.cursor += 1;
                u
            }
            None => uniform_open01(rng),
        }
    }

    fn draw(&mut self, d: &Scalar, rng: &mut ChaCha8Rng) -> Value {
        if d.is_random() {
            d.quantile(self.next(rng))
        } else {
            d.quantile(0.5)
        }
    }
}

fn combine(op: Op, cur: &Value, x: &Value) -> Value {
    match op {
        Op::Set => x.clone(),
        Op::Add => Value::from(cur.as_f64().unwrap_or(f64::NAN) + x.as_f64().unwrap_or(f64::NAN)),
        Op::Scale => Value::from(cur.as_f64().unwrap_or(f64::NAN) * x.as_f64().unwrap_or(f64::NAN)),
    }
}

fn num_cells(v: &Value) -> Vec<Cell> {
    v.as_array()
        .map(|a| {
            a.iter()
                .map(|x| Cell::F64(x.as_f64().unwrap_or(f64::NAN)))
                .collect()
        })
        .unwrap_or_default()
}

/// A run's inputs and scenario (or why it cannot be built).
#[derive(Debug, Clone)]
pub struct BuiltRun {
    pub inputs: Vec<Cell>,
    pub scenario: Result<Scenario, String>,
}

/// The campaign prepared for execution.
#[derive(Debug, Clone)]
pub struct Plan {
    pub campaign: Campaign,
    pub columns: Vec<ColumnDef>,
    lhs: Option<LhsTable>,
    /// Test hook: this run panics while it runs (inside its batch, then again when the
    /// batch's runs are re-run alone), to test panic isolation.
    pub inject_panic: Option<u64>,
}

impl Plan {
    pub fn new(campaign: Campaign) -> Self {
        let lhs = (campaign.sampling == Sampling::LatinHypercube && campaign.lhs_dims() > 0)
            .then(|| LhsTable::new(&campaign));
        let columns = tables::run_columns(&campaign.input_columns());
        Self {
            campaign,
            columns,
            lhs,
            inject_panic: None,
        }
    }

    /// Builds run `run`'s scenario and input cells.
    pub fn build_run(&self, run: u64) -> BuiltRun {
        let c = &self.campaign;
        let n = c.runs_per_point;
        let (g, r) = (run / n, run % n);
        let mut v = c.base.clone();
        let mut cells = vec![Cell::U64(run), Cell::U32(g as u32), Cell::U32(r as u32)];
        let idx = c.grid_indices(g);
        for (k, a) in c.grid.iter().enumerate() {
            let val = a.values[idx[k]].clone();
            cells.push(json_cell(&val));
            set_at(&mut v, &a.field.parts, val);
        }
        let mut rng = streams::dispersion_rng(c.seed, run);
        let mut src = UniformSource {
            strata: self.lhs.as_ref().map(|t| t.strata(g, r)),
            cursor: 0,
            n,
        };
        let mut error: Option<String> = None;
        for d in &c.dispersions {
            let cur = get_at(&v, &d.field.parts).cloned().unwrap_or(Value::Null);
            let (new, dc): (Option<Value>, Vec<Cell>) = match &d.kind {
                DispersionKind::Scalar {
                    dist,
                    op,
                    components,
                } => match d.field.shape {
                    Shape::Vector(len) => {
                        let curv = cur.as_array().cloned().unwrap_or_default();
                        let same =
                            (*components == Components::Same).then(|| src.draw(dist, &mut rng));
                        let out: Vec<Value> = (0..len)
                            .map(|i| {
                                let x = same.clone().unwrap_or_else(|| src.draw(dist, &mut rng));
                                combine(*op, curv.get(i).unwrap_or(&Value::Null), &x)
                            })
                            .collect();
                        let out = Value::Array(out);
                        let cells = num_cells(&out);
                        (Some(out), cells)
                    }
                    _ => {
                        let x = src.draw(dist, &mut rng);
                        let out = combine(*op, &cur, &x);
                        let cell = json_cell(&out);
                        (Some(out), vec![cell])
                    }
                },
                DispersionKind::VectorValue { dist, op } => {
                    let x = src.draw(dist, &mut rng);
                    let curv = cur.as_array().cloned().unwrap_or_default();
                    let out = Value::Array(
                        x.as_array()
                            .cloned()
                            .unwrap_or_default()
                            .iter()
                            .enumerate()
                            .map(|(i, xi)| combine(*op, curv.get(i).unwrap_or(&Value::Null), xi))
                            .collect(),
                    );
                    let cells = num_cells(&out);
                    (Some(out), cells)
                }
                DispersionKind::UnitVector { magnitude, op } => {
                    let u = unit_vector(&mut rng);
                    let m = magnitude
                        .as_ref()
                        .map(|m| m.sample(&mut rng).as_f64().unwrap_or(f64::NAN))
                        .unwrap_or(1.0);
                    let curv = cur.as_array().cloned().unwrap_or_default();
                    let out = Value::Array(
                        (0..3)
                            .map(|i| {
                                combine(
                                    *op,
                                    curv.get(i).unwrap_or(&Value::Null),
                                    &Value::from(u[i] * m),
                                )
                            })
                            .collect(),
                    );
                    let cells = num_cells(&out);
                    (Some(out), cells)
                }
                DispersionKind::Rotation => {
                    let q = random_quaternion(&mut rng);
                    let out = json!(q);
                    let cells = num_cells(&out);
                    (Some(out), cells)
                }
                DispersionKind::EpochOffset { dist } => {
                    let off = src.draw(dist, &mut rng).as_f64().unwrap_or(f64::NAN);
                    let base = cur.as_str().unwrap_or("");
                    match crate::env::time::Epoch::parse_iso8601(base) {
                        // Beyond ~10 000 years no date exists (and the seconds would overflow).
                        Ok(e)
                            if off.is_finite()
                                && off.abs() <= crate::campaign::spec::MAX_EPOCH_OFFSET_S =>
                        {
                            let s = e.plus_seconds(off).to_iso8601();
                            (
                                Some(Value::String(s.clone())),
                                vec![Cell::Str(s), Cell::F64(off)],
                            )
                        }
                        _ => {
                            error.get_or_insert_with(|| {
                                format!("epoch_utc: cannot add {off} s to \"{base}\"")
                            });
                            (None, vec![Cell::Null, Cell::F64(off)])
                        }
                    }
                }
                DispersionKind::Inertia { spec, frame } => match spec.sample(frame, &mut rng) {
                    Ok(draw) => {
                        let m = draw.matrix;
                        let mut cells: Vec<Cell> =
                            [m[0][0], m[1][1], m[2][2], m[0][1], m[0][2], m[1][2]]
                                .iter()
                                .map(|x| Cell::F64(*x))
                                .collect();
                        cells.extend(draw.scales.iter().map(|x| Cell::F64(*x)));
                        cells.push(Cell::F64(draw.rotation_deg));
                        cells.push(Cell::U32(draw.redraws));
                        (Some(json!(m)), cells)
                    }
                    Err(e) => {
                        error.get_or_insert_with(|| e.to_string());
                        let mut cells = vec![Cell::Null; d.columns.len() - 1];
                        cells.push(Cell::U32(spec.max_redraws));
                        (None, cells)
                    }
                },
            };
            debug_assert_eq!(dc.len(), d.columns.len(), "{}", d.field.field);
            cells.extend(dc);
            if let Some(new) = new {
                set_at(&mut v, &d.field.parts, new);
            }
        }
        let noise_seed = streams::noise_seed(c.seed, run);
        cells.push(Cell::U64(noise_seed));
        set_at(
            &mut v,
            &["simulation".to_string(), "seed".to_string()],
            Value::from(noise_seed),
        );
        let scenario = match error {
            Some(e) => Err(e),
            None => scenario::from_value(v).map_err(|e| e.to_string()),
        };
        BuiltRun {
            inputs: cells,
            scenario,
        }
    }

    /// Input cells of a run that could not even be built (ids only).
    fn bare_inputs(&self, run: u64) -> Vec<Cell> {
        let n = self.campaign.runs_per_point;
        let mut cells = vec![
            Cell::U64(run),
            Cell::U32((run / n) as u32),
            Cell::U32((run % n) as u32),
        ];
        cells.resize(self.campaign.input_columns().len(), Cell::Null);
        cells
    }

    /// Builds `run`'s simulator. Invalid dispersed parameters and panics become records
    /// with status `error` and a reason.
    fn prepare(&self, run: u64) -> Result<(Vec<Cell>, Simulator), RunRecord> {
        let (inputs, scenario) = self.scenario_of(run)?;
        match std::panic::catch_unwind(|| Simulator::new(&scenario)) {
            Ok(built) => simulator_or_record(inputs, built),
            Err(p) => Err(error_record(
                inputs,
                format!("panic: {}", panic_message(&p)),
            )),
        }
    }

    /// `run`'s dispersed scenario and its input cells.
    fn scenario_of(&self, run: u64) -> Result<(Vec<Cell>, Scenario), RunRecord> {
        let built = std::panic::catch_unwind(|| self.build_run(run));
        let built = match built {
            Ok(b) => b,
            Err(p) => {
                return Err(error_record(
                    self.bare_inputs(run),
                    format!("panic while drawing the dispersions: {}", panic_message(&p)),
                ));
            }
        };
        match built.scenario {
            Ok(s) => Ok((built.inputs, s)),
            Err(e) => Err(error_record(
                built.inputs,
                format!("invalid dispersed parameters: {e}"),
            )),
        }
    }

    /// [`Plan::prepare`] of each of `runs`, the simulators built together
    /// ([`Simulator::new_batch`]: the same simulators, their environments' nodes built
    /// several runs at a time). A panic while building them falls back to building run by
    /// run, so that only the run that panics is an error.
    fn prepare_batch(&self, runs: &[u64]) -> Vec<Result<(Vec<Cell>, Simulator), RunRecord>> {
        let staged: Vec<Result<(Vec<Cell>, Scenario), RunRecord>> =
            runs.iter().map(|r| self.scenario_of(*r)).collect();
        let scenarios: Vec<&Scenario> = staged
            .iter()
            .filter_map(|s| s.as_ref().ok().map(|(_, sc)| sc))
            .collect();
        let Ok(sims) = std::panic::catch_unwind(|| Simulator::new_batch(&scenarios)) else {
            return runs.iter().map(|r| self.prepare(*r)).collect();
        };
        let mut sims = sims.into_iter();
        staged
            .into_iter()
            .map(|st| {
                let (inputs, _) = st?;
                simulator_or_record(inputs, sims.next().expect("one simulator per scenario"))
            })
            .collect()
    }

    /// Builds and runs `run` (with its time history when `traj` is given). Invalid
    /// dispersed parameters and panics become records with status `error` and a reason.
    pub fn execute(&self, run: u64, traj: Option<&mut Trajectory>) -> RunRecord {
        match self.prepare(run) {
            Ok((inputs, sim)) => {
                run_alone(inputs, &sim, traj, self.inject_panic.filter(|r| *r == run))
            }
            Err(rec) => rec,
        }
    }

    /// Builds and runs `runs` side by side ([`run_batch`]): the same records, bit for bit,
    /// as [`Plan::execute`] of each (tested). A panic inside the batch is isolated by
    /// running its runs again one by one, so that only the run that panics is an error.
    pub fn execute_batch(&self, runs: &[u64]) -> Vec<RunRecord> {
        let mut recs: Vec<Option<RunRecord>> = vec![None; runs.len()];
        let mut ready = Vec::with_capacity(runs.len());
        for (j, prepared) in self.prepare_batch(runs).into_iter().enumerate() {
            match prepared {
                Ok((inputs, sim)) => ready.push((j, inputs, sim)),
                Err(rec) => recs[j] = Some(rec),
            }
        }
        let sims: Vec<&Simulator> = ready.iter().map(|r| &r.2).collect();
        let injected = |j: usize| self.inject_panic.filter(|r| *r == runs[j]);
        let in_batch = ready.iter().any(|r| injected(r.0).is_some());
        let batch = std::panic::catch_unwind(|| {
            if in_batch {
                panic!("injected test panic in a batch");
            }
            run_batch(&sims)
        });
        match batch {
            Ok(outcomes) => {
                for ((j, inputs, _), o) in ready.into_iter().zip(outcomes) {
                    recs[j] = Some(record(inputs, o));
                }
            }
            Err(_) => {
                for (j, inputs, sim) in ready {
                    recs[j] = Some(run_alone(inputs, &sim, None, injected(j)));
                }
            }
        }
        recs.into_iter()
            .map(|r| r.expect("every run recorded"))
            .collect()
    }
}

/// A built simulator, or the record of a scenario its models refused.
fn simulator_or_record(
    inputs: Vec<Cell>,
    built: Result<Simulator, SimError>,
) -> Result<(Vec<Cell>, Simulator), RunRecord> {
    match built {
        Ok(sim) => Ok((inputs, sim)),
        Err(e) => Err(error_record(
            inputs,
            format!("invalid dispersed parameters: {e}"),
        )),
    }
}

/// Runs one built run, a panic becoming an error record (`inject`: run `Some(id)` raises
/// the test hook's panic inside the run).
fn run_alone(
    inputs: Vec<Cell>,
    sim: &Simulator,
    traj: Option<&mut Trajectory>,
    inject: Option<u64>,
) -> RunRecord {
    let run = || {
        if let Some(id) = inject {
            panic!("injected test panic in run {id}");
        }
        sim.run(traj)
    };
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(run)) {
        Ok(o) => record(inputs, o),
        Err(p) => error_record(inputs, format!("panic: {}", panic_message(&p))),
    }
}

fn panic_message(p: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "(non-string panic payload)".into()
    }
}

fn record(inputs: Vec<Cell>, o: RunOutcome) -> RunRecord {
    RunRecord {
        inputs,
        status: o.status.name().into(),
        reason: o.reason.clone(),
        passed: o.passed,
        outcome: Some(o),
    }
}

fn error_record(inputs: Vec<Cell>, reason: String) -> RunRecord {
    RunRecord {
        inputs,
        status: Status::Error.name().into(),
        reason,
        passed: false,
        outcome: None,
    }
}

/// The K-th (1-based) of N shards: the contiguous runs of [`Shard::runs`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    /// Parses "K/N".
    pub fn parse(s: &str) -> Result<Shard, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("--shard {s}: expected K/N, e.g. 2/8"))?;
        let k: u64 = k
            .trim()
            .parse()
            .map_err(|_| format!("--shard {s}: K is not a positive integer"))?;
        let n: u64 = n
            .trim()
            .parse()
            .map_err(|_| format!("--shard {s}: N is not a positive integer"))?;
        if n == 0 || k == 0 || k > n {
            return Err(format!("--shard {s}: expected 1 <= K <= N"));
        }
        Ok(Shard { index: k, count: n })
    }

    /// The runs of this shard among `total`: `floor(total (K-1)/N) .. floor(total K/N)`
    /// (in u128, so no product overflows). Consecutive shards meet end to start, shard N
    /// ends at `total`, and their sizes are `floor(total/N)` or one more.
    pub fn runs(&self, total: u64) -> Range<u64> {
        let at = |k: u64| (total as u128 * k as u128 / self.count as u128) as u64;
        at(self.index - 1)..at(self.index)
    }
}

/// The chunks a directory of campaign `c` runs: those of its shard's runs, or of all.
fn layout(c: &Campaign, shard: Option<Shard>) -> Vec<Range<u64>> {
    let all = 0..c.total_runs();
    c.chunks_of(shard.map_or(all, |s| s.runs(c.total_runs())))
}

/// "runs 16-23 are" / "run 7 is".
fn show_runs_verb(r: &Range<u64>) -> String {
    format!(
        "{} {}",
        show_runs(r),
        if r.end - r.start == 1 { "is" } else { "are" }
    )
}

/// "runs 16-23" (inclusive, for people) of a non-empty half-open range.
fn show_runs(r: &Range<u64>) -> String {
    if r.end - r.start == 1 {
        format!("run {}", r.start)
    } else {
        format!("runs {}-{}", r.start, r.end - 1)
    }
}

/// Options of `adcs-mc run`.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Worker threads (None: all cores).
    pub threads: Option<usize>,
    pub resume: bool,
    pub force: bool,
    pub shard: Option<Shard>,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Test hook (see [`Plan::inject_panic`]).
    pub inject_panic: Option<u64>,
    /// Set to a signal number (by a signal handler) to stop after the runs in flight.
    pub interrupt: Option<Arc<AtomicUsize>>,
}

/// What a finished campaign (or merge) reports.
#[derive(Debug, Clone)]
pub struct Finished {
    pub points: Vec<PointSummary>,
    pub verdict: Option<RequirementResult>,
    pub manifest: Value,
    pub runs_executed: u64,
    pub robustness_md: String,
}

/// Files the tool writes in an output directory (and `--force` removes), the manifest
/// last so that a `--force` killed half-way still leaves a campaign directory.
const OWN_FILES: &[&str] = &[
    "runs.parquet",
    "summary.parquet",
    "robustness.md",
    "campaign.json",
    "base_scenario.json",
    "manifest.json",
];

/// The files a finished campaign writes at its end (stale while a campaign runs).
const FINAL_FILES: &[&str] = &["runs.parquet", "summary.parquet", "robustness.md"];

/// What an existing `--out` holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum DirState {
    /// Absent, empty, or only temporaries of a writer killed before its first file.
    Fresh,
    NotADirectory,
    /// Has a `manifest.json`.
    Campaign,
    /// Other files: never deleted.
    Foreign,
}

fn only_temporaries(dir: &Path, allow_chunks: bool) -> Result<bool, RunError> {
    let rd = std::fs::read_dir(dir).map_err(io_err(dir))?;
    for e in rd {
        let e = e.map_err(io_err(dir))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if fsio::is_temporary(&name) {
            continue;
        }
        if allow_chunks
            && name == "chunks"
            && e.path().is_dir()
            && only_temporaries(&e.path(), false)?
        {
            continue;
        }
        return Ok(false);
    }
    Ok(true)
}

fn dir_state(out: &Path) -> Result<DirState, RunError> {
    match std::fs::metadata(out) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(DirState::Fresh),
        // Below a regular file, or not searchable: the directory cannot be made.
        Err(e) => return Err(write_err(out)(e)),
        Ok(m) if !m.is_dir() => return Ok(DirState::NotADirectory),
        Ok(_) => {}
    }
    if out.join("manifest.json").is_file() {
        return Ok(DirState::Campaign);
    }
    if is_slurm_dir(out)? {
        // `adcs-mc slurm --out DIR` before its first merge: the job scripts and the
        // shards, which the merge writes beside and never touches.
        return Ok(DirState::Fresh);
    }
    Ok(if only_temporaries(out, true)? {
        DirState::Fresh
    } else {
        DirState::Foreign
    })
}

/// A directory holding only `slurm/` and `shards/` (and temporaries): the layout that
/// `adcs-mc slurm` writes and its merge job fills.
fn is_slurm_dir(out: &Path) -> Result<bool, RunError> {
    let mut saw_slurm = false;
    for e in std::fs::read_dir(out).map_err(write_err(out))? {
        let e = e.map_err(write_err(out))?;
        let name = e.file_name();
        let name = name.to_string_lossy();
        match name.as_ref() {
            "slurm" | "shards" if e.path().is_dir() => saw_slurm |= name == "slurm",
            n if fsio::is_temporary(n) => {}
            _ => return Ok(false),
        }
    }
    Ok(saw_slurm)
}

/// Removes the results of a campaign from `out` (for `--force`): chunks first, the
/// manifest last.
fn remove_results(out: &Path) -> Result<(), RunError> {
    let cd = tables::chunks_dir(out);
    if cd.exists() {
        std::fs::remove_dir_all(&cd).map_err(write_err(&cd))?;
    }
    for f in OWN_FILES {
        let p = out.join(f);
        if p.exists() {
            std::fs::remove_file(&p).map_err(write_err(&p))?;
        }
    }
    fsio::remove_stale_temporaries(out);
    Ok(())
}

/// Checks that `out` may be written by a new campaign or merge (`force` replaces the
/// results of a previous campaign, never other files). Returns the state found.
fn check_out(out: &Path, force: bool, resume_hint: &str) -> Result<DirState, RunError> {
    let state = dir_state(out)?;
    match state {
        DirState::NotADirectory => Err(RunError::Input(format!(
            "{}: exists and is not a directory; --out names a directory (created if missing)",
            out.display()
        ))),
        DirState::Foreign => Err(RunError::Input(format!(
            "{}: exists, is not empty and holds no campaign results (no manifest.json); \
             adcs-mc never writes into such a directory, with or without --force: choose a new or empty --out",
            out.display()
        ))),
        DirState::Campaign if !force => Err(RunError::Input(format!(
            "{}: exists and is not empty; {resume_hint}--force to replace its results",
            out.display()
        ))),
        s => Ok(s),
    }
}

/// Holds the output directory `dir` for this process: an exclusive advisory lock
/// (`flock`) on the directory itself, so that two campaigns (or a campaign and a merge)
/// never write one directory at once. The kernel releases it when the process ends,
/// however it ends, so a killed campaign leaves no stale lock in the way of `--resume`.
/// None when `dir` does not exist yet, or where the file system cannot lock (some network
/// file systems): the work goes on unlocked there.
fn lock_dir(dir: &Path) -> Result<Option<std::fs::File>, RunError> {
    let Ok(f) = std::fs::File::open(dir) else {
        return Ok(None);
    };
    match f.try_lock() {
        Ok(()) => Ok(Some(f)),
        Err(std::fs::TryLockError::WouldBlock) => Err(RunError::Busy {
            path: dir.display().to_string(),
        }),
        Err(std::fs::TryLockError::Error(_)) => Ok(None),
    }
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), RunError> {
    fsio::write_atomic(path, bytes).map_err(write_err(path))
}

/// The identity fields that resume and merge compare.
fn identity(c: &Campaign, text: &str) -> Value {
    json!({
        "campaign_sha256": sha256_hex(text.as_bytes()),
        "base_scenario_sha256": sha256_hex(serde_json::to_string(&c.base).expect("json").as_bytes()),
        "seed": c.seed,
        "tool_version": TOOL_VERSION,
        "tool_build": TOOL_BUILD,
        "total_runs": c.total_runs(),
        "chunk_size": c.chunk_size,
    })
}

const IDENTITY_KEYS: [&str; 7] = [
    "campaign_sha256",
    "base_scenario_sha256",
    "seed",
    "tool_version",
    "tool_build",
    "total_runs",
    "chunk_size",
];

/// A JSON value in at most `n` characters.
fn brief(v: Option<&Value>, n: usize) -> String {
    let Some(v) = v else { return "(absent)".into() };
    let s = v.to_string();
    if s.chars().count() <= n {
        s
    } else {
        format!("{}...", s.chars().take(n).collect::<String>())
    }
}

/// The paths at which two JSON documents differ, as "path: A there, B now".
pub fn json_differences(
    there: &Value,
    now: &Value,
    limit: usize,
    labels: (&str, &str),
) -> Vec<String> {
    fn walk(
        a: Option<&Value>,
        b: Option<&Value>,
        path: &str,
        out: &mut Vec<String>,
        total: &mut usize,
        limit: usize,
        labels: (&str, &str),
    ) {
        match (a, b) {
            (Some(Value::Object(x)), Some(Value::Object(y))) => {
                let keys: BTreeSet<&String> = x.keys().chain(y.keys()).collect();
                for k in keys {
                    let seg = if k.is_empty() || k.contains(['.', '[', ']', ' ', '"']) {
                        format!("\"{k}\"")
                    } else {
                        k.clone()
                    };
                    let p = if path.is_empty() {
                        seg
                    } else {
                        format!("{path}.{seg}")
                    };
                    walk(x.get(k), y.get(k), &p, out, total, limit, labels);
                }
            }
            (Some(Value::Array(x)), Some(Value::Array(y))) if x.len() == y.len() => {
                for (i, (p, q)) in x.iter().zip(y).enumerate() {
                    walk(
                        Some(p),
                        Some(q),
                        &format!("{path}[{i}]"),
                        out,
                        total,
                        limit,
                        labels,
                    );
                }
            }
            (a, b) if a != b => {
                *total += 1;
                if out.len() < limit {
                    let p = if path.is_empty() { "(root)" } else { path };
                    out.push(format!(
                        "{p}: {} {}, {} {}",
                        brief(a, 60),
                        labels.0,
                        brief(b, 60),
                        labels.1
                    ));
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    let mut total = 0;
    walk(
        Some(there),
        Some(now),
        "",
        &mut out,
        &mut total,
        limit,
        labels,
    );
    if total > out.len() {
        out.push(format!("... and {} more", total - out.len()));
    }
    out
}

/// What differs between the campaign stored in `dir` (manifest `m`) and the one given
/// now (identity `ident`, text `text`, resolved base `base`), in plain words; `labels`
/// name the two sides ("there", "now").
fn identity_differences(
    dir: &Path,
    m: &Value,
    ident: &Value,
    text: &str,
    base: &Value,
    labels: (&str, &str),
) -> Vec<String> {
    let (l0, l1) = labels;
    let mut d = Vec::new();
    if m["seed"] != ident["seed"] {
        d.push(format!("seed: {} {l0}, {} {l1}", m["seed"], ident["seed"]));
    }
    if m["tool_version"] != ident["tool_version"] {
        d.push(format!(
            "tool version: adcs-mc {} {l0}, {} {l1} (another version may compute other results)",
            brief(Some(&m["tool_version"]), 40),
            brief(Some(&ident["tool_version"]), 40)
        ));
    }
    if m["tool_build"] != ident["tool_build"] && m["tool_version"] == ident["tool_version"] {
        d.push(format!(
            "tool build: {} {l0}, {} {l1} (the same version built from other sources, dependencies or compiler may compute other results;              use the build that wrote it)",
            brief(Some(&m["tool_build"]), 40),
            brief(Some(&ident["tool_build"]), 40)
        ));
    }
    if m["campaign_sha256"] != ident["campaign_sha256"] {
        let stored = std::fs::read_to_string(dir.join("campaign.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<Value>(&t).ok());
        let given = serde_json::from_str::<Value>(text).ok();
        match (stored, given) {
            (Some(a), Some(b)) => {
                let mut diffs = json_differences(&a, &b, 8, labels);
                diffs.retain(|x| !x.starts_with("seed: "));
                if diffs.is_empty() && a == b {
                    d.push(
                        "campaign file: the text differs only in formatting (whitespace, key order or number spelling); \
                         resuming or merging needs the byte-identical file"
                            .into(),
                    );
                }
                d.extend(diffs.into_iter().map(|x| format!("campaign file: {x}")));
            }
            _ => d.push(format!(
                "campaign file: SHA-256 {} {l0}, {} {l1}",
                brief(Some(&m["campaign_sha256"]), 70),
                brief(Some(&ident["campaign_sha256"]), 70)
            )),
        }
    }
    if m["base_scenario_sha256"] != ident["base_scenario_sha256"] {
        match read_json(&dir.join("base_scenario.json")) {
            Ok(a) => d.extend(
                json_differences(&a, base, 8, labels)
                    .into_iter()
                    .map(|x| format!("base scenario: {x}")),
            ),
            Err(_) => d.push(format!(
                "base scenario: differs (no readable base_scenario.json {l0})"
            )),
        }
    }
    if d.is_empty() {
        for k in ["total_runs", "chunk_size"] {
            if m[k] != ident[k] {
                d.push(format!(
                    "{}: {} {l0}, {} {l1}",
                    k.replace('_', " "),
                    brief(Some(&m[k]), 40),
                    brief(Some(&ident[k]), 40)
                ));
            }
        }
    }
    if d.is_empty() {
        d.push("the identity recorded in manifest.json differs".into());
    }
    d
}

fn read_json(path: &Path) -> Result<Value, RunError> {
    let text = std::fs::read_to_string(path).map_err(io_err(path))?;
    serde_json::from_str(&text)
        .map_err(|e| RunError::Input(format!("{}: not valid JSON: {e}", path.display())))
}

fn finished_path(out: &Path) -> PathBuf {
    tables::chunks_dir(out).join("finished.json")
}

/// Finished chunks: first run -> end (exclusive).
type Done = BTreeMap<u64, u64>;

/// Chunks listed as finished (`{"chunks": [[start, end], ...]}`, half-open run ranges)
/// whose files exist.
fn read_finished(out: &Path) -> Done {
    let Ok(v) = read_json(&finished_path(out)) else {
        return Done::new();
    };
    let pair = |x: &Value| Some((x.get(0)?.as_u64()?, x.get(1)?.as_u64()?));
    v["chunks"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(pair)
                .filter(|(s, e)| s < e && tables::chunk_path(out, &(*s..*e)).exists())
                .collect()
        })
        .unwrap_or_default()
}

fn write_finished(out: &Path, done: &Done) -> Result<(), RunError> {
    let v = json!({ "chunks": done.iter().map(|(s, e)| [*s, *e]).collect::<Vec<_>>() });
    write_atomic(
        &finished_path(out),
        serde_json::to_string(&v).expect("json").as_bytes(),
    )
}

/// Whether the chunk of runs `ch` in `out` is a readable table of exactly its runs with
/// this campaign's columns.
fn check_chunk(plan: &Plan, out: &Path, ch: &Range<u64>) -> Result<(), String> {
    let df = read_frame(&tables::chunk_path(out, ch)).map_err(|e| e.to_string())?;
    let names: Vec<String> = df
        .get_column_names()
        .iter()
        .map(|n| n.to_string())
        .collect();
    let want: Vec<String> = plan.columns.iter().map(|c| c.name.clone()).collect();
    if names != want {
        return Err("its columns are not this campaign's".into());
    }
    let ids = tables::u64_column(&df, "run_id").map_err(|e| e.to_string())?;
    if !ids.iter().copied().eq(ch.clone()) {
        return Err("it does not hold exactly the chunk's runs".into());
    }
    Ok(())
}

fn machine() -> Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, m)| m.trim().to_string())
        })
        .unwrap_or_default();
    json!({
        "cpu": cpu,
        "logical_cpus": std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        "os": std::env::consts::OS,
        "arch": std::env::consts::ARCH,
    })
}

fn unix_time() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// Test hook `ADCS_MC_TEST_RUN_DELAY_MS` ([`fsio`]).
fn test_run_delay_ms() -> Option<u64> {
    static D: std::sync::OnceLock<Option<u64>> = std::sync::OnceLock::new();
    *D.get_or_init(|| {
        std::env::var("ADCS_MC_TEST_RUN_DELAY_MS")
            .ok()
            .and_then(|v| v.parse().ok())
    })
}

fn signal_name(n: usize) -> String {
    match n {
        2 => "SIGINT (Ctrl-C)".into(),
        15 => "SIGTERM".into(),
        1 => "SIGHUP".into(),
        n => format!("signal {n}"),
    }
}

/// Runs a campaign into `out`.
///
/// Everything the user gave is checked before anything is written (an input error
/// leaves the disk as it was). The manifest (with `complete: false`) is the first file
/// written, the chunk files and `chunks/finished.json` follow as runs finish, and the
/// final tables and the complete manifest come last; each file is replaced atomically
/// ([`fsio`]), so a process killed at any moment leaves a directory that `--resume`
/// continues. A failure after the start (disk full, read-only, a signal) is returned as
/// [`RunError::Incomplete`] with what is kept.
pub fn run_campaign(
    c: Campaign,
    campaign_file: &str,
    text: &str,
    out: &Path,
    opts: &RunOptions,
) -> Result<Finished, RunError> {
    let started = Instant::now();
    let ident = identity(&c, text);
    let manifest_path = out.join("manifest.json");
    let threads = match opts.threads {
        Some(0) => return Err(RunError::Input("--threads 0: expected at least 1".into())),
        Some(t) => t,
        None => std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1),
    };
    // Any N is valid, more shards than runs included (issue 7): such a shard finishes
    // with an empty table.
    let shard_now = opts
        .shard
        .map(|s| json!({"index": s.index, "count": s.count}))
        .unwrap_or(Value::Null);
    let mut previous_wall = 0.0;
    // Held to the end of the campaign: from before the directory is looked at when it
    // exists, from its creation otherwise (below).
    let early_lock = lock_dir(out)?;
    let state = if opts.resume {
        let st = dir_state(out)?;
        match st {
            DirState::NotADirectory | DirState::Foreign => {
                check_out(out, false, "")?;
            }
            _ => {}
        }
        st
    } else {
        check_out(
            out,
            opts.force,
            "use --resume to continue that campaign or ",
        )?
    };
    let resuming = opts.resume && state == DirState::Campaign;
    if resuming {
        let m = read_json(&manifest_path)?;
        if IDENTITY_KEYS.iter().any(|k| m[*k] != ident[*k]) {
            let diffs = identity_differences(out, &m, &ident, text, &c.base, ("there", "now"));
            return Err(RunError::Input(format!(
                "{}: --resume refused: the directory holds results of a different campaign, and mixing them would give a wrong table:\n  - {}\n\
                 Resume with the campaign as it was (a copy is in {}), or start afresh with a new --out or with --force.",
                out.display(),
                diffs.join("\n  - "),
                out.join("campaign.json").display()
            )));
        }
        if m["shard"] != shard_now {
            let show = |v: &Value| {
                if v.is_null() {
                    "none (the whole campaign)".to_string()
                } else {
                    format!("{}/{}", v["index"], v["count"])
                }
            };
            return Err(RunError::Input(format!(
                "{}: --resume refused: the directory holds shard {} but this is shard {}",
                out.display(),
                show(&m["shard"]),
                show(&shard_now)
            )));
        }
        previous_wall = m["total_wall_time_s"].as_f64().unwrap_or(0.0);
    } else if state == DirState::Campaign {
        remove_results(out)?;
    }

    // Everything from here on writes; a failure keeps what is finished (Incomplete).
    let mine = layout(&c, opts.shard);
    let sizes: Vec<u64> = mine.iter().map(|ch| ch.end - ch.start).collect();
    let incomplete = |cause: RunError| {
        if cause.is_input() {
            return cause;
        }
        let kept = read_finished(out);
        let saved: Vec<usize> = (0..mine.len())
            .filter(|k| kept.get(&mine[*k].start) == Some(&mine[*k].end))
            .collect();
        RunError::Incomplete {
            cause: Box::new(cause),
            saved_runs: saved.iter().map(|k| sizes[*k]).sum(),
            total_runs: sizes.iter().sum(),
            saved_chunks: saved.len() as u64,
            total_chunks: mine.len() as u64,
        }
    };
    let body = || -> Result<Finished, RunError> {
        // Nothing was written up to here.
        std::fs::create_dir_all(out).map_err(write_err(out))?;
        let _late_lock = if early_lock.is_none() {
            lock_dir(out)?
        } else {
            None
        };
        fsio::remove_stale_temporaries(out);
        let mut manifest = ident.clone();
        manifest["tool"] = json!("adcs-mc");
        manifest["name"] = json!(c.name);
        manifest["campaign_file"] = json!(campaign_file);
        manifest["shard"] = shard_now;
        manifest["complete"] = json!(false);
        manifest["total_wall_time_s"] = json!(previous_wall);
        write_atomic(
            &manifest_path,
            serde_json::to_string_pretty(&manifest)
                .expect("json")
                .as_bytes(),
        )?;
        for f in FINAL_FILES {
            let p = out.join(f);
            if p.exists() {
                std::fs::remove_file(&p).map_err(write_err(&p))?;
            }
        }
        let cd = tables::chunks_dir(out);
        std::fs::create_dir_all(&cd).map_err(write_err(&cd))?;
        fsio::remove_stale_temporaries(&cd);
        write_atomic(&out.join("campaign.json"), text.as_bytes())?;
        write_atomic(
            &out.join("base_scenario.json"),
            serde_json::to_string_pretty(&c.base)
                .expect("json")
                .as_bytes(),
        )?;

        let mut plan = Plan::new(c);
        plan.inject_panic = opts.inject_panic;
        let mut done = Done::new();
        if resuming {
            for (start, end) in read_finished(out) {
                let ch = start..end;
                if !mine.contains(&ch) {
                    // Only a directory edited by hand can list a chunk of another layout.
                    eprintln!(
                        "warning: {} is not a chunk of this directory's runs; ignored",
                        tables::chunk_path(out, &ch).display()
                    );
                    continue;
                }
                match check_chunk(&plan, out, &ch) {
                    Ok(()) => {
                        done.insert(start, end);
                    }
                    Err(e) => eprintln!(
                        "warning: {} is listed as finished but {e}; its runs are done again",
                        tables::chunk_path(out, &ch).display()
                    ),
                }
            }
        }
        let pending: Vec<Range<u64>> = mine
            .iter()
            .filter(|ch| done.get(&ch.start) != Some(&ch.end))
            .cloned()
            .collect();
        let total_mine: u64 = sizes.iter().sum();
        let to_run: u64 = pending.iter().map(|ch| ch.end - ch.start).sum();
        let pb = if opts.progress {
            let pb = indicatif::ProgressBar::new(total_mine);
            pb.set_style(
                indicatif::ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:30}] {pos}/{len} runs, {per_sec}, ETA {eta}, {msg}",
                )
                .expect("template")
                .progress_chars("=> "),
            );
            pb.set_position(total_mine - to_run);
            pb.set_message("0 failed");
            Some(pb)
        } else {
            None
        };
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| RunError::Io {
                path: "(worker threads)".into(),
                source: std::io::Error::other(e.to_string()),
            })?;
        let result = execute_chunks(
            &plan,
            &pending,
            out,
            done,
            &pool,
            threads,
            pb.as_ref(),
            opts.interrupt.as_deref(),
        );
        if let Some(pb) = &pb {
            pb.finish_and_clear();
        }
        result?;
        let wall = started.elapsed().as_secs_f64();
        manifest["threads"] = json!(threads);
        manifest["runs_executed"] = json!(to_run);
        manifest["wall_time_s"] = json!(wall);
        manifest["runs_per_s"] = json!(if wall > 0.0 {
            to_run as f64 / wall
        } else {
            0.0
        });
        manifest["total_wall_time_s"] = json!(previous_wall + wall);
        manifest["resumed"] = json!(resuming && to_run < total_mine);
        let partial = opts
            .shard
            .filter(|s| s.count > 1)
            .map(|s| format!("shard {}/{}", s.index, s.count));
        let facts = RunFacts {
            campaign_file: campaign_file.to_string(),
            sha256: ident["campaign_sha256"].as_str().unwrap_or("").to_string(),
            tool_version: format!("{TOOL_VERSION} (build {TOOL_BUILD})"),
            threads,
            wall_time_s: previous_wall + wall,
            runs: total_mine,
            partial: partial.clone(),
            machine: machine()["cpu"].as_str().unwrap_or("").to_string(),
        };
        let mut f = finalize(
            &plan.campaign,
            out,
            &mine,
            manifest,
            &facts,
            partial.is_none(),
        )?;
        f.runs_executed = to_run;
        Ok(f)
    };
    body().map_err(incomplete)
}

/// Runs the chunks `pending` on `threads` workers of `pool`.
///
/// Workers take run indices in increasing order from a shared counter (so the runs in
/// flight always span a few consecutive chunks) and send each record to this thread,
/// which files it under its chunk and writes the chunk as soon as it is complete. No
/// worker ever waits for another (nested rayon joins would let every chunk start before
/// any finishes), memory holds only the open chunks, and the order in which runs finish
/// has no effect on what is written.
///
/// When `interrupt` becomes non-zero (a signal number) the workers take no new run; the
/// runs in flight finish and every chunk they complete is written, then
/// [`RunError::Interrupted`] is returned (unless every run had finished anyway). A write
/// failure stops the workers the same way and is returned.
#[allow(clippy::too_many_arguments)]
fn execute_chunks(
    plan: &Plan,
    pending: &[Range<u64>],
    out: &Path,
    mut done: Done,
    pool: &rayon::ThreadPool,
    threads: usize,
    pb: Option<&indicatif::ProgressBar>,
    interrupt: Option<&AtomicUsize>,
) -> Result<(), RunError> {
    // The k-th pending run is in the pending chunk `j` with `first[j] <= k < first[j + 1]`
    // (`first`: pending runs before each chunk).
    let first: Vec<u64> = pending
        .iter()
        .scan(0, |n, ch| {
            Some(std::mem::replace(n, *n + ch.end - ch.start))
        })
        .collect();
    let to_run: u64 = pending.iter().map(|ch| ch.end - ch.start).sum();
    let run_at = |k: u64| {
        let j = first.partition_point(|f| *f <= k) - 1;
        pending[j].start + (k - first[j])
    };
    let next = AtomicU64::new(0);
    let stop = std::sync::atomic::AtomicBool::new(false);
    let signalled = || interrupt.map(|i| i.load(Ordering::Relaxed)).unwrap_or(0);
    let (tx, rx) = std::sync::mpsc::sync_channel::<(u64, RunRecord)>(4 * threads);
    let mut open: std::collections::HashMap<usize, Vec<Option<RunRecord>>> = Default::default();
    let (mut failed, mut errors, mut received) = (0u64, 0u64, 0u64);
    let mut result = Ok(());
    std::thread::scope(|ts| {
        let (next, stop, run_at, signalled) = (&next, &stop, &run_at, &signalled);
        ts.spawn(move || {
            pool.scope(move |s| {
                for _ in 0..threads {
                    let tx = tx.clone();
                    s.spawn(move |_| {
                        loop {
                            if stop.load(Ordering::Relaxed) || signalled() != 0 {
                                break;
                            }
                            // A batch of consecutive pending runs shares its integration steps.
                            let k = next.fetch_add(LANES as u64, Ordering::Relaxed);
                            if k >= to_run {
                                break;
                            }
                            let runs: Vec<u64> =
                                (k..to_run.min(k + LANES as u64)).map(run_at).collect();
                            if let Some(ms) = test_run_delay_ms() {
                                std::thread::sleep(std::time::Duration::from_millis(
                                    ms * runs.len() as u64,
                                ));
                            }
                            let recs = plan.execute_batch(&runs);
                            if runs.into_iter().zip(recs).any(|r| tx.send(r).is_err()) {
                                break;
                            }
                        }
                    });
                }
                drop(tx);
            });
        });
        for (run, rec) in rx.iter() {
            received += 1;
            failed += !rec.passed as u64;
            errors += (rec.status == "error") as u64;
            if let Some(pb) = pb {
                pb.inc(1);
                pb.set_message(format!("{failed} failed ({errors} errors)"));
            }
            let j = pending.partition_point(|ch| ch.end <= run);
            let range = &pending[j];
            let slot = open
                .entry(j)
                .or_insert_with(|| vec![None; (range.end - range.start) as usize]);
            slot[(run - range.start) as usize] = Some(rec);
            if slot.iter().all(Option::is_some) {
                let recs: Vec<RunRecord> = open
                    .remove(&j)
                    .expect("open chunk")
                    .into_iter()
                    .map(|r| r.expect("complete"))
                    .collect();
                let cp = tables::chunk_path(out, range);
                let written = tables::write_chunk(out, range, &plan.columns, &recs)
                    .map_err(table_write_err(&cp))
                    .and_then(|_| {
                        done.insert(range.start, range.end);
                        write_finished(out, &done)
                    });
                if let Err(e) = written {
                    result = Err(e);
                    stop.store(true, Ordering::Relaxed);
                    break;
                }
            }
        }
        // Dropping the receiver (on error) makes the workers' next send fail.
        drop(rx);
    });
    result?;
    let sig = signalled();
    if sig != 0 && received < to_run {
        return Err(RunError::Interrupted {
            signal: signal_name(sig),
            number: sig as i32,
        });
    }
    Ok(())
}

/// Assembles `runs.parquet` from the chunk files, computes the summary, and writes
/// `summary.parquet`, `robustness.md` and the final `manifest.json`.
fn finalize(
    c: &Campaign,
    out: &Path,
    chunks: &[Range<u64>],
    mut manifest: Value,
    facts: &RunFacts,
    evaluate: bool,
) -> Result<Finished, RunError> {
    let files: Vec<PathBuf> = chunks
        .iter()
        .map(|ch| tables::chunk_path(out, ch))
        .collect();
    let mut accs = summary::new_accs(c);
    let runs_path = out.join("runs.parquet");
    let rows = if files.is_empty() {
        // A shard with no run (more shards than runs): its table has the columns and
        // no rows, so that every task of a job array ends the same way.
        let mut df = tables::frame(&tables::run_columns(&c.input_columns()), &[])
            .map_err(summary::table_err(&runs_path))?;
        tables::write_parquet_atomic(&mut df, &runs_path).map_err(table_write_err(&runs_path))?;
        0
    } else {
        tables::assemble(&files, &runs_path, |df| {
            summary::accumulate(df, &mut accs).map_err(|source| TableError::Polars {
                path: runs_path.display().to_string(),
                source,
            })
        })
        .map_err(table_write_err(&runs_path))?
    };
    let (points, verdict) = summary::summarize(c, &mut accs, evaluate);
    let sp = out.join("summary.parquet");
    let mut sdf = summary::summary_frame(c, &points).map_err(summary::table_err(&sp))?;
    tables::write_parquet_atomic(&mut sdf, &sp).map_err(table_write_err(&sp))?;
    let md = summary::robustness_md(c, &points, verdict.as_ref(), facts);
    write_atomic(&out.join("robustness.md"), md.as_bytes())?;
    let (mut passes, mut ok, mut div, mut err) = (0, 0, 0, 0);
    for p in &points {
        passes += p.passes;
        ok += p.ok;
        div += p.diverged;
        err += p.errors;
    }
    manifest["complete"] = json!(true);
    manifest["finished_unix_s"] = json!(unix_time());
    manifest["machine"] = machine();
    manifest["results"] = json!({
        "runs": rows, "passes": passes, "failures": rows - passes, "ok": ok, "diverged": div, "errors": err,
    });
    manifest["interval"] =
        json!("Wilson score interval, 95 % (z = 1.959963984540054), without continuity correction");
    manifest["quantiles"] = json!(
        "type 7 (linear interpolation); runs that never met the rate criterion count as infinite detumble time"
    );
    manifest["requirement"] = match (&c.requirement, &verdict) {
        (None, _) => Value::Null,
        (Some(r), v) => json!({
            "min_pass_rate": r.min_pass_rate,
            "statistic": r.statistic.name(),
            "up_to": r.up_to.as_ref().map(|u| json!({"field": c.grid[u.axis].field.field, "value": u.value})),
            "evaluated": v.is_some(),
            "passed": v.as_ref().map(|v| v.passed),
            "holds_up_to": v.as_ref().and_then(|v| v.holds_up_to),
            "failing_grid_points": v.as_ref().map(|v| v.failing_points.clone()),
        }),
    };
    manifest["files"] = json!({
        "runs": "runs.parquet", "summary": "summary.parquet", "table": "robustness.md",
        "campaign": "campaign.json", "base_scenario": "base_scenario.json", "chunks": "chunks/",
    });
    write_atomic(
        &out.join("manifest.json"),
        serde_json::to_string_pretty(&manifest)
            .expect("json")
            .as_bytes(),
    )?;
    Ok(Finished {
        points,
        verdict,
        manifest,
        runs_executed: 0,
        robustness_md: md,
    })
}

/// A campaign rebuilt from the copy stored in a results directory.
pub fn load_from_dir(dir: &Path) -> Result<(Campaign, String, Value), RunError> {
    let mp = dir.join("manifest.json");
    if !mp.exists() {
        return Err(RunError::Input(format!(
            "{}: no manifest.json; not a campaign output directory",
            dir.display()
        )));
    }
    let manifest = read_json(&mp)?;
    let cp = dir.join("campaign.json");
    let text = std::fs::read_to_string(&cp).map_err(io_err(&cp))?;
    let base = read_json(&dir.join("base_scenario.json"))?;
    let name = manifest["name"].as_str().unwrap_or("campaign").to_string();
    let c = Campaign::from_json_str(&text, dir, &name, Some(&base)).map_err(|source| {
        RunError::Spec {
            path: cp.display().to_string(),
            source,
        }
    })?;
    Ok((c, text, manifest))
}

/// Merges shard directories into `out` (see the module documentation).
pub fn merge(shards: &[PathBuf], out: &Path, force: bool) -> Result<Finished, RunError> {
    if shards.is_empty() {
        return Err(RunError::Input("merge: no shard directories given".into()));
    }
    let (c, text, first) = load_from_dir(&shards[0])?;
    // First run of each finished chunk -> (end, directory holding it).
    let mut owner: BTreeMap<u64, (u64, PathBuf)> = Default::default();
    let mut wall_sum = 0.0;
    let mut wall_max: f64 = 0.0;
    let mut threads_max = 0u64;
    let mut parts = Vec::new();
    let mut given: Vec<GivenShard> = Vec::new();
    for s in shards {
        let m = read_json(&s.join("manifest.json")).map_err(|_| {
            RunError::Input(format!(
                "{}: no readable manifest.json; not a campaign output directory",
                s.display()
            ))
        })?;
        if IDENTITY_KEYS.iter().any(|k| m[*k] != first[*k]) {
            let (l0, l1) = (
                format!("in {}", s.display()),
                format!("in {}", shards[0].display()),
            );
            let diffs = identity_differences(s, &m, &first, &text, &c.base, (&l0, &l1));
            return Err(RunError::Input(format!(
                "{}: a different campaign from {}; shards of one campaign must share campaign file, base scenario, seed, tool version and chunk size:\n  - {}",
                s.display(),
                shards[0].display(),
                diffs.join("\n  - ")
            )));
        }
        let finished = read_finished(s);
        for (start, end) in &finished {
            if let Some((e, prev)) = owner.insert(*start, (*end, s.clone())) {
                return Err(RunError::Input(format!(
                    "{} in both {} and {}; give each shard once",
                    show_runs_verb(&(*start..e.min(*end))),
                    prev.display(),
                    s.display()
                )));
            }
        }
        given.push(GivenShard {
            dir: s.clone(),
            shard: m["shard"]["index"]
                .as_u64()
                .zip(m["shard"]["count"].as_u64())
                .map(|(index, count)| Shard { index, count }),
            complete: m["complete"] == json!(true),
            finished: finished.len() as u64,
            campaign_file: m["campaign_file"]
                .as_str()
                .unwrap_or("CAMPAIGN.json")
                .to_string(),
        });
        let w = m["total_wall_time_s"].as_f64().unwrap_or(0.0);
        wall_sum += w;
        wall_max = wall_max.max(w);
        threads_max = threads_max.max(m["threads"].as_u64().unwrap_or(0));
        parts.push(json!({"dir": s.display().to_string(), "shard": m["shard"], "wall_time_s": w, "threads": m["threads"]}));
    }
    // The chunks must tile 0..total: no overlap (shards of different N given together)
    // and gaps are the missing runs.
    let mut missing: Vec<Range<u64>> = Vec::new();
    let mut at = 0u64;
    let mut last_dir: Option<&PathBuf> = None;
    for (start, (end, dir)) in &owner {
        if *start < at {
            return Err(RunError::Input(format!(
                "{} in both {} and {}; the directories are not shards of one split (give the K/N shards of one N, each once)",
                show_runs_verb(&(*start..at.min(*end))),
                last_dir.expect("an earlier chunk").display(),
                dir.display()
            )));
        }
        if *start > at {
            missing.push(at..*start);
        }
        at = *end;
        last_dir = Some(dir);
    }
    if at < c.total_runs() {
        missing.push(at..c.total_runs());
    }
    if let Some(e) = unfinished_shards(c.total_runs(), c.chunk_size, &missing, &given) {
        return Err(RunError::Input(e));
    }
    if let Ok(o) = out.canonicalize() {
        for s in shards {
            if s.canonicalize().is_ok_and(|p| p == o) {
                return Err(RunError::Input(format!(
                    "--out {}: is one of the shard directories being merged; merge into a new directory",
                    out.display()
                )));
            }
        }
    }
    let early_lock = lock_dir(out)?;
    if check_out(out, force, "use ")? == DirState::Campaign {
        remove_results(out)?;
    }
    let cd = tables::chunks_dir(out);
    std::fs::create_dir_all(&cd).map_err(write_err(&cd))?;
    let _late_lock = if early_lock.is_none() {
        lock_dir(out)?
    } else {
        None
    };
    write_atomic(&out.join("campaign.json"), text.as_bytes())?;
    write_atomic(
        &out.join("base_scenario.json"),
        serde_json::to_string_pretty(&c.base)
            .expect("json")
            .as_bytes(),
    )?;
    for (start, (end, dir)) in &owner {
        let src = tables::chunk_path(dir, &(*start..*end));
        let dst = tables::chunk_path(out, &(*start..*end));
        let bytes = std::fs::read(&src).map_err(io_err(&src))?;
        write_atomic(&dst, &bytes)?;
    }
    let all: Done = owner.iter().map(|(s, (e, _))| (*s, *e)).collect();
    write_finished(out, &all)?;
    let mut manifest = identity(&c, &text);
    manifest["tool"] = json!("adcs-mc");
    manifest["name"] = json!(c.name);
    manifest["campaign_file"] = first["campaign_file"].clone();
    manifest["shard"] = Value::Null;
    manifest["merged_from"] = json!(parts);
    manifest["threads"] = json!(threads_max);
    manifest["wall_time_s"] = json!(wall_max);
    manifest["total_wall_time_s"] = json!(wall_sum);
    manifest["runs_executed"] = json!(0);
    manifest["runs_per_s"] = json!(if wall_sum > 0.0 {
        c.total_runs() as f64 / wall_sum
    } else {
        0.0
    });
    let facts = RunFacts {
        campaign_file: first["campaign_file"].as_str().unwrap_or("").to_string(),
        sha256: manifest["campaign_sha256"]
            .as_str()
            .unwrap_or("")
            .to_string(),
        tool_version: format!("{TOOL_VERSION} (build {TOOL_BUILD})"),
        threads: threads_max as usize,
        wall_time_s: wall_sum,
        runs: c.total_runs(),
        partial: None,
        machine: format!("merged from {} shard directories", shards.len()),
    };
    let chunks: Vec<Range<u64>> = all.iter().map(|(s, e)| *s..*e).collect();
    finalize(&c, out, &chunks, manifest, &facts, true)
}

/// What `merge` knows of one shard directory it was given.
struct GivenShard {
    dir: PathBuf,
    /// None for the output of an unsharded run.
    shard: Option<Shard>,
    /// Whether its run completed (manifest `complete: true`).
    complete: bool,
    /// Chunks listed as finished there.
    finished: u64,
    campaign_file: String,
}

/// Why the shards `given` cannot be merged yet (the runs `missing` of `total`, chunks of
/// `cs`), naming each shard that is unfinished and, when the given shards are all K/N of
/// one N, each shard that is missing; None if every run is there and every shard's run
/// completed.
fn unfinished_shards(
    total: u64,
    cs: u64,
    missing: &[Range<u64>],
    given: &[GivenShard],
) -> Option<String> {
    let mut lines = Vec::new();
    for g in given.iter().filter(|g| !g.complete) {
        let what = match g.shard {
            Some(s) => {
                let r = s.runs(total);
                let mine = (r.end - r.start).div_ceil(cs);
                format!(
                    "shard {}/{} ({}) is unfinished: {} of {mine} chunks done",
                    s.index,
                    s.count,
                    g.dir.display(),
                    g.finished
                )
            }
            None => format!(
                "{} is unfinished: {} of {} chunks done",
                g.dir.display(),
                g.finished,
                total.div_ceil(cs)
            ),
        };
        let shard_arg = g
            .shard
            .map(|s| format!(" --shard {}/{}", s.index, s.count))
            .unwrap_or_default();
        lines.push(format!(
            "{what}; resume it: adcs-mc run {}{shard_arg} --out {} --resume",
            g.campaign_file,
            g.dir.display()
        ));
    }
    let counts: BTreeSet<Option<u64>> = given.iter().map(|g| g.shard.map(|s| s.count)).collect();
    if let (1, Some(Some(n))) = (counts.len(), counts.first()) {
        let present: BTreeSet<u64> = given
            .iter()
            .filter_map(|g| g.shard.map(|s| s.index))
            .collect();
        for k in (1..=*n).filter(|k| !present.contains(k)) {
            let r = Shard {
                index: k,
                count: *n,
            }
            .runs(total);
            if r.is_empty() || !missing.iter().any(|m| m.start < r.end && r.start < m.end) {
                continue;
            }
            let file = given
                .first()
                .map(|g| g.campaign_file.as_str())
                .unwrap_or("CAMPAIGN.json");
            lines.push(format!(
                "shard {k}/{n} is missing: no directory given for it ({}); run it: adcs-mc run {file} --shard {k}/{n} --out DIR",
                show_runs(&r)
            ));
        }
    }
    if missing.is_empty() && lines.is_empty() {
        return None;
    }
    let mut head = String::from("merge: refused: the shards are not all finished");
    if !missing.is_empty() {
        let count: u64 = missing.iter().map(|m| m.end - m.start).sum();
        let list: Vec<String> = missing.iter().take(10).map(show_runs).collect();
        head += &format!(
            " ({count} of {total} runs are missing: {}{})",
            list.join(", "),
            if missing.len() > 10 { ", ..." } else { "" }
        );
    }
    if lines.is_empty() {
        lines.push(
            "give the directories of all the shards (adcs-mc run --shard K/N), finished".into(),
        );
    }
    Some(format!("{head}:\n  - {}", lines.join("\n  - ")))
}

/// Result of `rerun`.
#[derive(Debug)]
pub struct Rerun {
    pub record: RunRecord,
    pub trajectory: Trajectory,
    /// The run's resolved scenario (None if it could not be built).
    pub scenario: Option<Scenario>,
    /// None: bit-identical to the stored row; Some(difference) otherwise. Err if no
    /// stored row was found.
    pub comparison: Result<Option<String>, String>,
}

/// Rebuilds run `run_id` of the campaign stored in `dir`, runs it with its full time
/// history, and compares its row with the stored one bit for bit.
pub fn rerun(dir: &Path, run_id: u64) -> Result<Rerun, RunError> {
    let (c, _, _) = load_from_dir(dir)?;
    if run_id >= c.total_runs() {
        return Err(RunError::Input(format!(
            "run {run_id}: the campaign has runs 0 to {}",
            c.total_runs() - 1
        )));
    }
    let plan = Plan::new(c);
    let mut tr = Trajectory::default();
    let scenario = plan.build_run(run_id).scenario.ok();
    if let Some(s) = &scenario {
        if let Ok(sim) = Simulator::new(s) {
            tr = Trajectory::with_capacity(sim.sample_count());
        }
    }
    let record = plan.execute(run_id, Some(&mut tr));
    let fresh = tables::frame(&plan.columns, &[record.cells()]).map_err(summary::table_err(dir))?;
    let comparison = stored_row(dir, run_id).and_then(|row| match row {
        Some(row) => Ok(tables::frames_identical(&row, &fresh).err()),
        None => Err(format!(
            "run {run_id} is not in {} (not run yet?)",
            dir.display()
        )),
    });
    Ok(Rerun {
        record,
        trajectory: tr,
        scenario,
        comparison,
    })
}

fn stored_row(dir: &Path, run_id: u64) -> Result<Option<polars::prelude::DataFrame>, String> {
    let chunk = read_finished(dir)
        .range(..=run_id)
        .next_back()
        .filter(|(_, e)| run_id < **e)
        .map(|(s, e)| *s..*e);
    let df = if let Some(ch) = chunk {
        let p = tables::chunk_path(dir, &ch);
        read_frame(&p).map_err(|e| e.to_string())?
    } else {
        let rp = dir.join("runs.parquet");
        if !rp.exists() {
            return Ok(None);
        }
        read_frame(&rp).map_err(|e| e.to_string())?
    };
    let ids = tables::u64_column(&df, "run_id").map_err(|e| e.to_string())?;
    Ok(ids
        .iter()
        .position(|i| *i == run_id)
        .map(|k| df.slice(k as i64, 1)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_are_disjoint_complete_and_balanced_to_one_run() {
        // Every total up to 130 and every N up to total + 6 (N > total included), and a few
        // totals near u64::MAX where total * K overflows u64.
        let big = [u64::MAX, u64::MAX - 1, 1 << 63, 10_000_000_007];
        for total in (0..=130u64).chain(big) {
            let ns: Vec<u64> = if total > 130 {
                vec![1, 2, 3, 7, 1000, u64::MAX]
            } else {
                (1..=total + 6).collect()
            };
            for n in ns {
                let parts: Vec<Range<u64>> = if n > 10_000 {
                    [1, 2, n / 2, n - 1, n]
                        .iter()
                        .map(|k| {
                            Shard {
                                index: *k,
                                count: n,
                            }
                            .runs(total)
                        })
                        .collect()
                } else {
                    (1..=n)
                        .map(|k| Shard { index: k, count: n }.runs(total))
                        .collect()
                };
                // Disjoint and complete: shard 1 starts at 0, each starts where the
                // previous ended, the last ends at `total` (checked when every shard is
                // listed).
                if n <= 10_000 {
                    assert_eq!(parts[0].start, 0);
                    assert_eq!(parts.last().unwrap().end, total, "total {total}, N {n}");
                    for w in parts.windows(2) {
                        assert_eq!(w[0].end, w[1].start, "total {total}, N {n}: {parts:?}");
                    }
                }
                // Balanced to within one run: every size is floor(total/N) or one more.
                for p in &parts {
                    let len = p.end - p.start;
                    assert!(
                        len == total / n || len == total / n + 1,
                        "total {total}, N {n}: {p:?}"
                    );
                }
                // More shards than runs: exactly N - total empty shards.
                if n > total && n <= 10_000 {
                    assert_eq!(
                        parts.iter().filter(|p| p.is_empty()).count() as u64,
                        n - total
                    );
                }
            }
        }
    }

    #[test]
    fn a_shards_chunks_tile_its_runs() {
        let text = r#"{"name": "t", "seed": 1, "runs_per_point": 23, "chunk_size": 4,
            "grid": [{"field": "initial.rate_deg_s", "values": [5, 10, 15]}]}"#;
        let c = Campaign::from_json_str(text, Path::new("."), "t", None).unwrap();
        assert_eq!(c.total_runs(), 69);
        // Unsharded: 17 chunks of 4 and a last one of 1.
        let all = layout(&c, None);
        assert_eq!(all.len(), 18);
        assert_eq!((all[0].clone(), all[17].clone()), (0..4, 68..69));
        for n in [1, 2, 5, 69, 70, 100] {
            let mut at = 0;
            for k in 1..=n {
                let s = Shard { index: k, count: n };
                let r = s.runs(69);
                let chunks = layout(&c, Some(s));
                assert_eq!(
                    chunks.len() as u64,
                    (r.end - r.start).div_ceil(4),
                    "N {n} K {k}"
                );
                for ch in &chunks {
                    assert_eq!(ch.start, at, "N {n} K {k}: {chunks:?}");
                    assert!(ch.end > ch.start && ch.end - ch.start <= 4);
                    at = ch.end;
                }
                assert_eq!(at, r.end);
            }
            assert_eq!(at, 69);
        }
    }

    #[test]
    fn chunk_files_are_named_by_their_runs() {
        assert_eq!(
            tables::chunk_path(Path::new("o"), &(16..24)),
            Path::new("o/chunks/chunk-000000016-000000023.parquet")
        );
        assert_eq!(show_runs(&(16..24)), "runs 16-23");
        assert_eq!(show_runs_verb(&(7..8)), "run 7 is");
    }

    #[test]
    fn shard_parse() {
        assert_eq!(Shard::parse("2/8"), Ok(Shard { index: 2, count: 8 }));
        assert_eq!(Shard::parse(" 8 / 8 "), Ok(Shard { index: 8, count: 8 }));
        for bad in ["0/4", "5/4", "1/0", "x/2", "2", "1/-3"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    fn given(k: u64, n: u64, complete: bool, finished: u64) -> GivenShard {
        GivenShard {
            dir: PathBuf::from(format!("out/shards/{k}")),
            shard: Some(Shard { index: k, count: n }),
            complete,
            finished,
            campaign_file: "c.json".into(),
        }
    }

    #[test]
    fn merge_names_the_missing_and_unfinished_shards() {
        // 32 runs in chunks of 4, 4 shards of 8 runs (2 chunks): shard 2 killed after one
        // chunk (runs 12-15 missing), shard 4 never started (runs 24-31 missing).
        let g = vec![
            given(1, 4, true, 2),
            given(2, 4, false, 1),
            given(3, 4, true, 2),
        ];
        let e = unfinished_shards(32, 4, &[12..16, 24..32], &g).unwrap();
        assert!(
            e.contains("12 of 32 runs are missing: runs 12-15, runs 24-31"),
            "{e}"
        );
        assert!(
            e.contains("shard 2/4 (out/shards/2) is unfinished: 1 of 2 chunks done"),
            "{e}"
        );
        assert!(
            e.contains("adcs-mc run c.json --shard 2/4 --out out/shards/2 --resume"),
            "{e}"
        );
        assert!(
            e.contains("shard 4/4 is missing: no directory given for it (runs 24-31)"),
            "{e}"
        );
        assert!(!e.contains("shard 1/4") && !e.contains("shard 3/4"), "{e}");
        // Every run there, but one shard's run never completed (killed while finishing).
        let g = vec![given(1, 2, true, 1), given(2, 2, false, 1)];
        let e = unfinished_shards(8, 4, &[], &g).unwrap();
        assert!(
            e.contains("shard 2/2 (out/shards/2) is unfinished: 1 of 1 chunks done"),
            "{e}"
        );
        assert!(!e.contains("missing"), "{e}");
        // All done.
        let g = vec![given(2, 2, true, 1), given(1, 2, true, 1)];
        assert!(unfinished_shards(8, 4, &[], &g).is_none());
        // Shards of different N: runs are named, not shards.
        let g = vec![given(1, 2, true, 2), given(2, 4, true, 1)];
        let e = unfinished_shards(16, 4, &[12..16], &g).unwrap();
        assert!(e.contains("4 of 16 runs are missing: runs 12-15)"), "{e}");
        assert!(!e.contains("shard 4/4"), "{e}");
        // With 2 runs and N = 4 shards 1 and 3 are empty, shard 2 has run 0, shard 4 run 1:
        // an empty shard is never reported missing.
        let g = vec![given(4, 4, true, 1)];
        let e = unfinished_shards(2, 4, &[0..1], &g).unwrap();
        assert!(
            e.contains("shard 2/4 is missing: no directory given for it (run 0)"),
            "{e}"
        );
        assert!(!e.contains("shard 1/4") && !e.contains("shard 3/4"), "{e}");
    }
}
