//! Fuzzing of the campaign and scenario parsers (proptest): no input may make them
//! panic or hang. Every accepted input must also survive what `validate` and `run` do
//! next before any simulation: planning the campaign, describing it, and building runs
//! (first, last and one in between) with their dispersed scenarios.
//!
//! Inputs: arbitrary text; arbitrary JSON documents; and, most productive, a rich valid
//! campaign (or the reference scenario) with one node at an arbitrary JSON path replaced
//! by an arbitrary JSON value, removed, or given an extra key, or with up to three of
//! its numbers replaced by awkward ones. The JSON values mix
//! structure with the campaign's and scenario's own vocabulary (keys, field paths,
//! distribution names) and awkward numbers (0, negatives, 1e308, 5e-324, huge integers),
//! so that mutations get past the first checks and reach the deep ones.
//!
//! A hang would show as this test not finishing; the run counts are bounded so that
//! the whole file takes seconds. Case counts: 3000 each for the node mutations of the
//! campaign and of the scenario and for the awkward-number mutations, 1000 each for the
//! others (`PROPTEST_CASES` overrides them all). A scenario that validates must also build
//! its simulator, and a short one run to a finite, recorded outcome; one whose normalised
//! vectors (axis, quaternion, boresight) take any magnitude must start as written.

use adcs_mc::campaign::runner::Plan;
use adcs_mc::campaign::spec::Campaign;
use adcs_mc::scenario::{self, Scenario};
use proptest::prelude::*;
use proptest::test_runner::Config;
use serde_json::{Map, Value, json};
use std::path::Path;

fn config(cases: u32) -> Config {
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(cases);
    Config {
        cases,
        max_shrink_iters: 2000,
        failure_persistence: None,
        ..Config::default()
    }
}

const WORDS: &[&str] = &[
    "seed",
    "runs_per_point",
    "grid",
    "field",
    "values",
    "from",
    "to",
    "step",
    "dispersions",
    "dist",
    "low",
    "high",
    "mean",
    "sigma",
    "sigmas",
    "weights",
    "value",
    "op",
    "components",
    "magnitude",
    "moment_scale",
    "axis_rotation_sigma_deg",
    "max_redraws",
    "requirement",
    "min_pass_rate",
    "statistic",
    "up_to",
    "sampling",
    "chunk_size",
    "base",
    "scenario",
    "set",
    "criteria",
    "name",
    "description",
    "uniform",
    "normal",
    "truncated_normal",
    "log_uniform",
    "choice",
    "fixed",
    "unit_vector",
    "random_rotation",
    "inertia",
    "add",
    "scale",
    "same",
    "each",
    "latin_hypercube",
    "random",
    "observed",
    "wilson_lower_95",
    "initial.rate_deg_s",
    "initial.axis",
    "initial.q_BN",
    "spacecraft.inertia_kg_m2",
    "spacecraft.com_offset_m",
    "spacecraft.mass_kg",
    "epoch_utc",
    "mission.mode",
    "control.detumble.gain_Nms",
    "simulation.seed",
    "simulation.step_s",
    "simulation.duration_s",
    "environment.interpolation_step_s",
    "fsw.determination",
    "orbit.eccentricity",
    "spacecraft",
    "simulation",
    "orbit",
    "initial",
    "mass_kg",
    "step_s",
    "duration_s",
    "rate_deg_s",
    "inertia_kg_m2",
    "com_offset_m",
    "dimensions_m",
    "eccentricity",
    "semi_major_axis_m",
    "2025-03-20T09:01:00Z",
    "9999-12-31T23:59:59Z",
    "detumble",
    "track",
    "mission",
    "triad",
    "q_method",
    "NaN",
    "Infinity",
    "",
    "a.b",
    "..",
    "\u{e9}\u{1F600}",
];

fn word() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => proptest::sample::select(WORDS).prop_map(String::from),
        1 => "[a-z_.]{0,12}",
        1 => any::<String>(),
    ]
}

fn number() -> impl Strategy<Value = Value> {
    prop_oneof![
        proptest::sample::select(vec![
            0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 1e-9, 1e9, 1e308, -1e308, 5e-324, 1e15, 0.1, 1e-300
        ])
        .prop_map(|x| json!(x)),
        proptest::sample::select(vec![
            0i64,
            1,
            2,
            3,
            -1,
            10,
            100,
            10000,
            1_000_000,
            i64::MAX,
            i64::MIN
        ])
        .prop_map(|x| json!(x)),
        any::<u64>().prop_map(|x| json!(x)),
        any::<f64>()
            .prop_filter("finite", |x| x.is_finite())
            .prop_map(|x| json!(x)),
        (0u32..50).prop_map(|x| json!(x)),
    ]
}

fn json_value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        number(),
        word().prop_map(Value::String),
    ];
    leaf.prop_recursive(4, 48, 6, |inner| {
        prop_oneof![
            proptest::collection::vec(inner.clone(), 0..6).prop_map(Value::Array),
            proptest::collection::vec((word(), inner), 0..6)
                .prop_map(|kv| Value::Object(kv.into_iter().collect::<Map<_, _>>())),
        ]
    })
}

/// A campaign that uses every part of the format.
fn rich_campaign() -> Value {
    json!({
        "name": "fuzz", "description": "d", "seed": 5,
        "base": { "set": { "simulation.duration_s": 10, "sensors.noise": true } },
        "criteria": { "final_rate_deg_s": 0.5 },
        "grid": [ { "field": "initial.rate_deg_s", "values": [5, 10] },
                  { "field": "mission.mode", "values": ["detumble", "mission"] } ],
        "runs_per_point": 3,
        "sampling": "latin_hypercube",
        "dispersions": [
            { "field": "initial.axis", "dist": "unit_vector" },
            { "field": "initial.q_BN", "dist": "random_rotation" },
            { "field": "spacecraft.inertia_kg_m2", "dist": "inertia",
              "moment_scale": { "dist": "uniform", "low": 0.8, "high": 1.2 }, "axis_rotation_sigma_deg": 3, "max_redraws": 50 },
            { "field": "spacecraft.com_offset_m", "dist": "normal", "mean": 0, "sigma": 0.003, "op": "add" },
            { "field": "spacecraft.residual_dipole_Am2", "dist": "unit_vector", "magnitude": { "dist": "uniform", "low": 0, "high": 0.02 } },
            { "field": "sensors.gyro.initial_bias_rad_s", "dist": "truncated_normal", "mean": 0, "sigma": 1e-4, "sigmas": 3 },
            { "field": "actuators.magnetorquer.max_dipole_Am2", "dist": "uniform", "low": 0.9, "high": 1.1, "op": "scale", "components": "same" },
            { "field": "environment.density_scale", "dist": "log_uniform", "low": 0.5, "high": 2 },
            { "field": "fsw.determination", "dist": "choice", "values": ["triad", "q_method"], "weights": [3, 1] },
            { "field": "epoch_utc", "dist": "uniform", "low": 0, "high": 86400, "op": "add" },
            { "field": "control.detumble.gain_Nms", "dist": "fixed", "value": 2e-4 },
            { "field": "initial.wheel_momentum_Nms", "dist": "fixed", "value": [0, 0, 0, 0] }
        ],
        "requirement": { "min_pass_rate": 0.5, "statistic": "observed", "up_to": { "field": "initial.rate_deg_s", "value": 10 } },
        "chunk_size": 4
    })
}

/// One change to a document: walk `path` (each number picks a child), then replace the
/// node, remove it, or add a key to it.
#[derive(Debug, Clone)]
enum Edit {
    Replace(Value),
    Remove,
    AddKey(String, Value),
}

fn edit() -> impl Strategy<Value = (Vec<usize>, Edit)> {
    (
        proptest::collection::vec(any::<usize>(), 0..6),
        prop_oneof![
            4 => json_value().prop_map(Edit::Replace),
            1 => Just(Edit::Remove),
            1 => (word(), json_value()).prop_map(|(k, v)| Edit::AddKey(k, v)),
        ],
    )
}

fn apply(doc: &mut Value, path: &[usize], e: &Edit) {
    // Resolve the walk to a JSON pointer first (immutable), then edit there.
    let mut ptr = String::new();
    let mut node = &*doc;
    for p in path {
        let (seg, next) = match node {
            Value::Object(m) if !m.is_empty() => {
                let k = m.keys().nth(p % m.len()).unwrap();
                (k.replace('~', "~0").replace('/', "~1"), &m[k])
            }
            Value::Array(a) if !a.is_empty() => ((p % a.len()).to_string(), &a[p % a.len()]),
            _ => break,
        };
        ptr.push('/');
        ptr.push_str(&seg);
        node = next;
    }
    let cur = doc.pointer_mut(&ptr).unwrap();
    match e {
        Edit::Replace(v) => *cur = v.clone(),
        Edit::Remove => match cur {
            Value::Object(m) if !m.is_empty() => {
                let k = m.keys().next().unwrap().clone();
                m.remove(&k);
            }
            Value::Array(a) if !a.is_empty() => {
                a.pop();
            }
            other => *other = Value::Null,
        },
        Edit::AddKey(k, v) => match cur {
            Value::Object(m) => {
                m.insert(k.clone(), v.clone());
            }
            Value::Array(a) => a.push(v.clone()),
            other => *other = v.clone(),
        },
    }
}

fn parse_campaign(text: &str) -> Option<Campaign> {
    Campaign::from_json_str(text, Path::new(env!("CARGO_MANIFEST_DIR")), "fuzz", None).ok()
}

/// What validate and run do with an accepted campaign before simulating: describe it,
/// plan it (Latin hypercube tables included, when small), build some runs.
fn exercise(c: Campaign) {
    let _ = c.describe();
    let total = c.total_runs();
    assert!(total >= 1 && c.chunk_count() >= 1);
    if total.saturating_mul(c.lhs_dims().max(1) as u64) > 200_000 {
        return; // valid, but too big to plan inside a unit test
    }
    let plan = Plan::new(c);
    for run in [0, total / 2, total - 1] {
        let b = plan.build_run(run);
        assert_eq!(b.inputs.len(), plan.campaign.input_columns().len());
        if let Ok(s) = b.scenario {
            let _ = s.validate();
        }
    }
}

proptest! {
    #![proptest_config(config(3000))]

    #[test]
    fn campaign_with_one_node_changed_never_panics((path, e) in edit()) {
        let mut doc = rich_campaign();
        apply(&mut doc, &path, &e);
        if let Some(c) = parse_campaign(&doc.to_string()) {
            exercise(c);
        }
    }

    #[test]
    fn scenario_with_one_node_changed_never_panics((path, e) in edit()) {
        let mut doc = serde_json::to_value(Scenario::default()).unwrap();
        apply(&mut doc, &path, &e);
        let text = doc.to_string();
        if let Ok(s) = scenario::from_json_str(&text)
            && s.validate().is_ok() {
                let _ = s.step_count();
                let _ = s.orbit_period_s();
            }
        // The same document as a campaign's inline base scenario.
        let c = json!({"seed": 1, "runs_per_point": 1, "base": {"scenario": doc}});
        if let Some(c) = parse_campaign(&c.to_string()) {
            exercise(c);
        }
    }
}

/// JSON pointers of every number in a document.
fn number_pointers(v: &Value, at: String, out: &mut Vec<String>) {
    match v {
        Value::Number(_) => out.push(at),
        Value::Array(a) => a
            .iter()
            .enumerate()
            .for_each(|(i, x)| number_pointers(x, format!("{at}/{i}"), out)),
        Value::Object(m) => m.iter().for_each(|(k, x)| {
            number_pointers(
                x,
                format!("{at}/{}", k.replace('~', "~0").replace('/', "~1")),
                out,
            )
        }),
        _ => {}
    }
}

fn awkward_number() -> impl Strategy<Value = Value> {
    prop_oneof![
        3 => proptest::sample::select(vec![
            json!(0), json!(-1), json!(-1e-9), json!(1e-300), json!(5e-324), json!(1e300), json!(-1e300), json!(1e19),
            json!(u64::MAX), json!(i64::MIN), json!(4e11), json!(1e6), json!(1e9), json!(0.5), json!(100000), json!(2e9),
        ]),
        1 => number(),
    ]
}

proptest! {
    #![proptest_config(config(3000))]

    /// Up to three numbers anywhere in the rich campaign become awkward ones (the
    /// numeric checks are the deepest: bounds, sizes, offsets, weights).
    #[test]
    fn campaign_with_awkward_numbers_never_panics(picks in proptest::collection::vec((any::<usize>(), awkward_number()), 1..4)) {
        let mut doc = rich_campaign();
        let mut ptrs = Vec::new();
        number_pointers(&doc, String::new(), &mut ptrs);
        for (k, x) in &picks {
            *doc.pointer_mut(&ptrs[k % ptrs.len()]).unwrap() = x.clone();
        }
        if let Some(c) = parse_campaign(&doc.to_string()) {
            exercise(c);
        }
    }
}

proptest! {
    #![proptest_config(config(1000))]

    /// A scenario that validates, with up to two numbers made awkward, builds its
    /// simulator (environment nodes, models) without panicking, and short runs run.
    #[test]
    fn valid_scenarios_with_awkward_numbers_build_and_run(picks in proptest::collection::vec((any::<usize>(), awkward_number()), 1..3)) {
        let mut doc = serde_json::to_value(Scenario::default()).unwrap();
        doc["simulation"]["duration_s"] = json!(20.0);
        let mut ptrs = Vec::new();
        number_pointers(&doc, String::new(), &mut ptrs);
        for (k, x) in &picks {
            *doc.pointer_mut(&ptrs[k % ptrs.len()]).unwrap() = x.clone();
        }
        if let Ok(s) = scenario::from_value(doc)
            && s.validate().is_ok()
                && let Ok(sim) = adcs_mc::sim::simulator::Simulator::new(&s)
                    && s.step_count() <= 2000 {
                        let o = sim.run(None);
                        prop_assert!(recorded(&o), "{o:?}");
                    }
    }

    #[test]
    fn arbitrary_json_documents_never_panic(v in json_value()) {
        if let Some(c) = parse_campaign(&v.to_string()) {
            exercise(c);
        }
        let _ = scenario::from_value(v.clone()).map(|s| s.validate());
        // As a value at every top-level key of a campaign.
        for k in ["seed", "runs_per_point", "grid", "dispersions", "requirement", "base", "criteria", "sampling", "chunk_size"] {
            let mut doc = rich_campaign();
            doc[k] = v.clone();
            if let Some(c) = parse_campaign(&doc.to_string()) {
                exercise(c);
            }
        }
    }

    #[test]
    fn arbitrary_text_never_panics(text in prop_oneof![any::<String>(), "[\\[\\]{}\":,0-9a-zA-Z.eE+\\- \n\\\\]{0,120}"]) {
        let _ = parse_campaign(&text);
        let _ = scenario::from_json_str(&text);
        // A valid campaign cut short anywhere (an interrupted editor save).
        let full = rich_campaign().to_string();
        let cut = text.len() % (full.len() + 1);
        let _ = parse_campaign(&full[..cut]);
    }

    #[test]
    fn command_line_overrides_never_panic(key in word(), value in prop_oneof![json_value().prop_map(|v| v.to_string()), any::<String>()]) {
        let mut s = Scenario::default();
        let set = format!("{key}={value}");
        if scenario::setters::apply_override(&mut s, &set).is_ok() {
            let _ = s.validate();
        }
    }
}

/// A finite, recorded outcome: the time reached is finite, and a run that ran to the
/// end has a finite final rate, one that stopped early says why.
fn recorded(o: &adcs_mc::sim::record::RunOutcome) -> bool {
    use adcs_mc::sim::record::Status;
    o.duration_s.is_finite()
        && match o.status {
            Status::Ok => o.final_rate_deg_s.is_finite() && o.reason.is_empty(),
            Status::Diverged | Status::Error => !o.reason.is_empty(),
        }
}

/// Magnitudes that overflow or underflow a squared length (1e200, 1e-160), and ordinary
/// ones, for the vectors the simulation normalises.
fn vector_component() -> impl Strategy<Value = f64> {
    prop_oneof![
        2 => proptest::sample::select(vec![
            0.0, 1.0, -1.0, 1e200, -1e200, 1e154, 1e155, 1e-160, 5e-324, 1e-154, 1e300, 3.0,
        ]),
        1 => any::<f64>().prop_filter("finite", |x| x.is_finite()),
    ]
}

proptest! {
    #![proptest_config(config(1000))]

    /// Issue 30: an input is either refused by validation or runs as written. The
    /// normalised vectors (initial.axis, initial.q_BN, the sensors' boresights) and the
    /// rate take arbitrary magnitudes; a scenario that validates must start its run
    /// spinning at the rate it says about a unit axis from a unit quaternion (an axis of
    /// [1e200, 1e200, 1e200] once normalised to a zero spin), and end with a finite,
    /// recorded outcome.
    #[test]
    fn normalised_vectors_are_refused_or_run_as_written(
        axis in proptest::array::uniform3(vector_component()),
        q in proptest::array::uniform4(vector_component()),
        boresight in proptest::array::uniform3(vector_component()),
        rate in prop_oneof![Just(0.0), Just(5.0), Just(1e-300), 0.0..200.0f64],
    ) {
        let mut s = Scenario::default();
        s.simulation.duration_s = Some(2.0);
        s.initial.axis = axis;
        s.initial.q_bn = q;
        s.initial.rate_deg_s = rate;
        s.sensors.sun_sensor.boresight = boresight;
        if s.validate().is_err() {
            return Ok(());
        }
        let sim = adcs_mc::sim::simulator::Simulator::new(&s);
        prop_assert!(sim.is_ok(), "validated but not built: {:?}", sim.err());
        let sim = sim.unwrap();
        let x = sim.initial_state();
        // |w| scaled by its largest component, so that a tiny rate's square does not
        // underflow in the check itself.
        let m = x.w.amax();
        let w = if m > 0.0 { m * (x.w / m).norm() } else { 0.0 }.to_degrees();
        prop_assert!((w - rate).abs() <= 1e-9 * rate.max(1e-300), "axis {axis:?}: starts at {w} deg/s, not {rate}");
        prop_assert!((x.q.norm() - 1.0).abs() < 1e-12, "q_BN {q:?}: |q| = {}", x.q.norm());
        let o = sim.run(None);
        prop_assert!(recorded(&o), "{o:?}");
    }
}
