//! Run planning: run `i`'s scenario and input cells from the campaign alone (grid point,
//! replicate, dispersions drawn from the run's own stream, Latin hypercube strata).

use crate::campaign::dispersion::{Scalar, random_quaternion, uniform_open01, unit_vector};
use crate::campaign::spec::{Campaign, Components, DispersionKind, Sampling, Shape};
use crate::campaign::streams;
use crate::campaign::summary::json_cell;
use crate::campaign::tables::{self, Cell, ColumnDef};
use crate::scenario::Scenario;
use rand_chacha::ChaCha8Rng;
use serde_json::{Value, json};

/// Latin hypercube strata of every grid point (with pairing: of every case-axis
/// value, shared by the designs): `perms[(g * dims + d) * n + r]`.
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
        let groups = c.lhs_groups();
        let mut perms = Vec::with_capacity(groups as usize * dims * n as usize);
        for g in 0..groups {
            let mut rng = streams::lhs_rng(c.seed, g);
            for _ in 0..dims {
                perms.extend(crate::campaign::dispersion::permutation(
                    n as usize, &mut rng,
                ));
            }
        }
        Self { dims, n, perms }
    }

    /// Strata of replicate `r` in Latin hypercube group `g` (the grid point, or with
    /// pairing its case index: [`Campaign::lhs_group`]), one per dimension.
    pub fn strata(&self, g: u64, r: u64) -> Vec<u32> {
        (0..self.dims)
            .map(|d| self.perms[((g as usize * self.dims + d) * self.n as usize) + r as usize])
            .collect()
    }
}

/// Where scalar draws get their probabilities: plain uniforms, or Latin hypercube strata
/// jittered by the run's own stream.
pub(super) struct UniformSource {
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

pub(super) fn num_cells(v: &Value) -> Vec<Cell> {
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
    /// The campaign's identity hash ([`super::Manifest::identity_sha256`]) that every
    /// table written carries; `run` sets it before the first chunk is written.
    pub identity: String,
    /// The metadata of the chunks ([`tables::TableIdentity::of_manifest`]); `run` sets
    /// it with [`Plan::identity`].
    pub table: Option<tables::TableIdentity>,
    lhs: Option<LhsTable>,
    /// Wall-clock seconds a run may take (the campaign's `run_timeout_s`, or
    /// `--run-timeout`); None: no limit.
    pub run_timeout_s: Option<f64>,
    /// The FMU's worker processes, when some run has `fsw.implementation = "fmu"`
    /// ([`super::workers`]).
    pub workers: Option<std::sync::Arc<super::workers::WorkerPool>>,
    /// Test hook: this run panics while it runs (inside its batch, then again when the
    /// batch's runs are re-run alone), to test panic isolation.
    #[cfg(feature = "test-hooks")]
    pub inject_panic: Option<u64>,
}

impl Plan {
    pub fn new(campaign: Campaign) -> Self {
        let lhs = (campaign.sampling == Sampling::LatinHypercube && campaign.lhs_dims() > 0)
            .then(|| LhsTable::new(&campaign));
        let columns = tables::run_columns(&campaign.input_columns());
        let run_timeout_s = campaign.run_timeout_s;
        Self {
            campaign,
            columns,
            workers: None,
            identity: String::new(),
            table: None,
            lhs,
            run_timeout_s,
            #[cfg(feature = "test-hooks")]
            inject_panic: None,
        }
    }

    /// The identity the tables of this campaign carry.
    pub(super) fn table_identity(&self) -> tables::TableIdentity {
        self.table
            .clone()
            .expect("run sets the tables' metadata before a chunk is written")
    }

    /// Builds run `run`'s scenario and input cells: the base scenario with the run's
    /// grid values and draws written by their fields' typed setters.
    pub fn build_run(&self, run: u64) -> BuiltRun {
        let c = &self.campaign;
        let n = c.runs_per_point;
        let (g, r) = c.point_of(run);
        let mut s = c.base_scenario.clone();
        // The first value a field refused (reported after a draw's own error).
        let mut refused: Option<String> = None;
        let mut cells = self.id_cells(run);
        let idx = c.grid_indices(g);
        for (k, a) in c.grid.iter().enumerate() {
            cells.extend(a.cells(idx[k]));
            if let Err(e) = a.apply(&mut s, idx[k]) {
                refused.get_or_insert_with(|| e.to_string());
            }
        }
        // Without pairing the case is the run itself; with it, shared by the designs.
        let case = c.case_of(run);
        let mut rng = streams::dispersion_rng(c.seed, case);
        let mut src = UniformSource {
            strata: self.lhs.as_ref().map(|t| t.strata(c.lhs_group(g), r)),
            cursor: 0,
            n,
        };
        let mut error: Option<String> = None;
        for d in &c.dispersions {
            let cur = d.field.get(&s);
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
                                op.apply(curv.get(i).unwrap_or(&Value::Null), &x)
                            })
                            .collect();
                        let out = Value::Array(out);
                        let cells = num_cells(&out);
                        (Some(out), cells)
                    }
                    _ => {
                        let x = src.draw(dist, &mut rng);
                        let out = op.apply(&cur, &x);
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
                            .map(|(i, xi)| op.apply(curv.get(i).unwrap_or(&Value::Null), xi))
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
                                op.apply(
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
            if let Some(new) = new
                && let Err(e) = d.field.set(&mut s, &new)
            {
                refused.get_or_insert_with(|| e.to_string());
            }
        }
        let noise_seed = streams::noise_seed(c.seed, case);
        cells.push(Cell::U64(noise_seed));
        s.simulation.seed = noise_seed;
        let scenario = match error.or(refused) {
            Some(e) => Err(e),
            None => Ok(s),
        };
        BuiltRun {
            inputs: cells,
            scenario,
        }
    }

    /// The identifier cells of run `run`: run_id, grid_point, replicate, and a search's
    /// batch.
    fn id_cells(&self, run: u64) -> Vec<Cell> {
        let (g, r) = self.campaign.point_of(run);
        let mut cells = vec![Cell::U64(run), Cell::U32(g as u32), Cell::U32(r as u32)];
        if let Some(s) = &self.campaign.search {
            cells.push(Cell::U32(s.batches[run as usize]));
        }
        cells
    }

    /// Input cells of a run that could not even be built (ids only).
    pub(super) fn bare_inputs(&self, run: u64) -> Vec<Cell> {
        let mut cells = self.id_cells(run);
        cells.resize(self.campaign.input_columns().len(), Cell::Null);
        cells
    }
}
