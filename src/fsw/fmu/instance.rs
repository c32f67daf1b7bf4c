//! One run's FMU instance behind the seam: docs/fsw-fmu.md's "Timing" at every cycle
//! (inputs set, `fmi2DoStep(t_k, h)`, outputs read and applied over `[t_k, t_k + h)`).
//!
//! A failed call (fmi2Error, fmi2Fatal, fmi2Discard, fmi2Pending) or a non-finite output
//! ends the run: [`Telemetry::fault`] is set and [`FlightSoftware::fault`] gives the reason
//! with the FMU's own log messages (the logger callback, captured per instance) and the
//! time. A crash or a hang inside the FMU cannot be caught here: campaigns run FMU runs in
//! worker processes (`crate::campaign::runner::workers`).

use super::contract::{self, Kind, Sink, input_value};
use super::{Fmu, Matched};
use crate::frames::Quat;
use crate::fsw::control::saturate;
use crate::fsw::modes::Mode;
use crate::fsw::seam::{Commands, FlightSoftware, FswInput, Output, Telemetry};
use crate::scenario::DipoleSaturation;
use fmi_rs::fmi2::log::Logger;
use fmi_rs::fmi2::types::{fmi2Status, fmi2True};
use fmi_rs::fmi2::{CS, FMU2};
use nalgebra::{Vector3, Vector4};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};

/// How many of the FMU's log messages a run keeps (the last ones), and how long each may be.
const KEPT_MESSAGES: usize = 8;
const MESSAGE_CHARS: usize = 400;

/// The FMU's log messages of one instance (fmi-rs passes each instance its own logger).
#[derive(Default)]
struct Capture {
    messages: Mutex<Vec<String>>,
}

impl Logger for Capture {
    fn log_call(&self, _status: fmi2Status, _message: &str) {}

    fn log_message(&self, status: fmi2Status, category: &str, message: &str) {
        let mut m: String = message.trim_end().chars().take(MESSAGE_CHARS).collect();
        if !category.is_empty() {
            m = format!("[{status:?}] [{category}] {m}");
        } else {
            m = format!("[{status:?}] {m}");
        }
        let mut kept = self.messages.lock().unwrap_or_else(|e| e.into_inner());
        if kept.len() == KEPT_MESSAGES {
            kept.remove(0);
        }
        kept.push(m);
    }
}

/// What an FMU run needs of its scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSettings {
    /// The run's `fsw.fmu.parameters`.
    pub parameters: BTreeMap<String, f64>,
    /// The flight-software period h, s, and the run's end time, s.
    pub period_s: f64,
    pub stop_s: f64,
    /// The rods' limits and how a command beyond them is brought within (the built-in
    /// laws' `control.detumble.saturation`, applied to the FMU's dipole as to theirs).
    pub max_dipole_am2: Vector3<f64>,
    pub saturation: DipoleSaturation,
    /// Record every cycle's inputs and outputs ([`CycleTrace`]).
    pub record: bool,
}

/// Every cycle's inputs set and outputs read, under the contract's names: what a team
/// replays on their hardware or in another FMI host.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CycleTrace {
    /// `time_s`, then the FMU's inputs, then its outputs (in the contract's order).
    pub columns: Vec<String>,
    /// One row per cycle, in `columns` order.
    pub rows: Vec<Vec<f64>>,
}

/// One run of an FMU.
pub struct FmuFsw {
    fmu: Arc<Fmu>,
    inst: Option<Arc<FMU2<CS>>>,
    log: Arc<Capture>,
    h: f64,
    max_dipole: Vector3<f64>,
    saturation: DipoleSaturation,
    real_in: Vec<(u32, contract::Source)>,
    bool_in: Vec<(u32, contract::Source)>,
    real_vr: Vec<u32>,
    real_val: Vec<f64>,
    bool_vr: Vec<u32>,
    bool_val: Vec<i32>,
    out_real: Vec<Matched<contract::Output>>,
    out_vr: Vec<u32>,
    out_val: Vec<f64>,
    mode_vr: Option<u32>,
    /// The FMU's `mode` output of the last cycle.
    pub mode: i32,
    out: Output,
    fault: Option<String>,
    trace: Option<Arc<Mutex<CycleTrace>>>,
}

fn status_ok(s: fmi2Status) -> bool {
    matches!(s, fmi2Status::Ok | fmi2Status::Warning)
}

impl FmuFsw {
    /// Instantiates the FMU for one run: parameters set, experiment set up, initialised.
    /// A failure there is the run's fault at its first cycle.
    pub fn start(fmu: &Arc<Fmu>, run: &RunSettings) -> FmuFsw {
        let real_in: Vec<_> = fmu
            .inputs
            .iter()
            .filter(|m| m.kind == Kind::Real)
            .map(|m| (m.vr, m.of.source))
            .collect();
        let bool_in: Vec<_> = fmu
            .inputs
            .iter()
            .filter(|m| m.kind == Kind::Boolean)
            .map(|m| (m.vr, m.of.source))
            .collect();
        let out_real: Vec<_> = fmu
            .outputs
            .iter()
            .filter(|m| m.kind == Kind::Real)
            .copied()
            .collect();
        let mode_vr = fmu
            .outputs
            .iter()
            .find(|m| m.of.sink == Sink::Mode)
            .map(|m| m.vr);
        let trace = run.record.then(|| {
            let mut columns = vec!["time_s".to_string()];
            columns.extend(fmu.inputs.iter().map(|m| m.of.name.to_string()));
            columns.extend(fmu.outputs.iter().map(|m| m.of.name.to_string()));
            Arc::new(Mutex::new(CycleTrace {
                columns,
                rows: Vec::new(),
            }))
        });
        let mut f = FmuFsw {
            fmu: fmu.clone(),
            inst: None,
            log: Arc::new(Capture::default()),
            h: run.period_s,
            max_dipole: run.max_dipole_am2,
            saturation: run.saturation,
            real_vr: real_in.iter().map(|x| x.0).collect(),
            real_val: vec![0.0; real_in.len()],
            bool_vr: bool_in.iter().map(|x| x.0).collect(),
            bool_val: vec![0; bool_in.len()],
            real_in,
            bool_in,
            out_vr: out_real.iter().map(|m| m.vr).collect(),
            out_val: vec![0.0; out_real.len()],
            out_real,
            mode_vr,
            mode: 0,
            out: Output {
                commands: Commands::NONE,
                telemetry: Telemetry {
                    q_est: None,
                    mode: Mode::Detumble,
                    tracking_since: None,
                    filter: false,
                    fault: false,
                },
            },
            fault: None,
            trace,
        };
        if let Err(why) = f.instantiate(run) {
            f.fault = Some(why);
        }
        f
    }

    /// The recording of this run's cycles (when [`RunSettings::record`]).
    pub fn trace(&self) -> Option<Arc<Mutex<CycleTrace>>> {
        self.trace.clone()
    }

    fn instantiate(&mut self, run: &RunSettings) -> Result<(), String> {
        let fmu = &self.fmu;
        let logger: Arc<dyn Logger> = self.log.clone();
        let inst = FMU2::<CS>::new(
            &fmu.dir,
            &fmu.model_identifier,
            "adcs-mc",
            &fmu.provenance.guid,
            false,
            false,
            false,
            logger,
            true,
        )
        .map_err(|e| self.failure(&format!("fmi2Instantiate failed ({e})"), 0.0))?;
        for (name, v) in &run.parameters {
            let p = fmu
                .parameters
                .get(name)
                .ok_or_else(|| format!("fsw.fmu.parameters.{name}: not a parameter of the FMU"))?;
            let s = match p.kind {
                Kind::Integer => inst.setInteger(&[p.vr], &[*v as i32]),
                _ => inst.setReal(&[p.vr], &[*v]),
            };
            if !status_ok(s) {
                return Err(self.failure(
                    &format!("setting parameter {name} = {v} returned {s:?}"),
                    0.0,
                ));
            }
        }
        let s = inst.setupExperiment(None, 0.0, Some(run.stop_s));
        if !status_ok(s) {
            return Err(self.failure(&format!("fmi2SetupExperiment returned {s:?}"), 0.0));
        }
        let s = inst.enterInitializationMode();
        if !status_ok(s) {
            return Err(self.failure(&format!("fmi2EnterInitializationMode returned {s:?}"), 0.0));
        }
        let s = inst.exitInitializationMode();
        if !status_ok(s) {
            return Err(self.failure(&format!("fmi2ExitInitializationMode returned {s:?}"), 0.0));
        }
        self.inst = Some(inst);
        Ok(())
    }

    /// A fault's reason: what failed, when, and the FMU's last log messages.
    fn failure(&self, what: &str, t: f64) -> String {
        let msgs = self.log.messages.lock().unwrap_or_else(|e| e.into_inner());
        let log = if msgs.is_empty() {
            String::new()
        } else {
            format!("; the FMU logged: {}", msgs.join(" | "))
        };
        format!("flight-software FMU: {what} at t = {t:.1} s{log}")
    }

    #[cold]
    fn fail(&mut self, what: &str, t: f64) -> &Output {
        self.fault = Some(self.failure(what, t));
        self.out.telemetry.fault = true;
        &self.out
    }
}

impl FlightSoftware for FmuFsw {
    fn cycle(&mut self, input: &FswInput) -> &Output {
        let t = input.t_s;
        if self.fault.is_some() {
            self.out.telemetry.fault = true;
            return &self.out;
        }
        let Some(inst) = self.inst.as_ref() else {
            return self.fail("no instance", t);
        };
        for (v, (_, src)) in self.real_val.iter_mut().zip(&self.real_in) {
            *v = input_value(*src, input);
        }
        for (v, (_, src)) in self.bool_val.iter_mut().zip(&self.bool_in) {
            *v = input_value(*src, input) as i32;
        }
        if !self.real_vr.is_empty() {
            let s = inst.setReal(&self.real_vr, &self.real_val);
            if !status_ok(s) {
                return self.fail(&format!("fmi2SetReal of the inputs returned {s:?}"), t);
            }
        }
        if !self.bool_vr.is_empty() {
            let s = inst.setBoolean(&self.bool_vr, &self.bool_val);
            if !status_ok(s) {
                return self.fail(&format!("fmi2SetBoolean of the inputs returned {s:?}"), t);
            }
        }
        let s = inst.doStep(t, self.h, fmi2True);
        if !status_ok(s) {
            return self.fail(&format!("fmi2DoStep({t}, {}) returned {s:?}", self.h), t);
        }
        let s = inst.getReal(&self.out_vr, &mut self.out_val);
        if !status_ok(s) {
            return self.fail(&format!("fmi2GetReal of the outputs returned {s:?}"), t);
        }
        if let Some(vr) = self.mode_vr {
            let mut m = [0i32];
            let s = inst.getInteger(&[vr], &mut m);
            if !status_ok(s) {
                return self.fail(&format!("fmi2GetInteger of mode returned {s:?}"), t);
            }
            self.mode = m[0];
        }
        let mut m = Vector3::zeros();
        let mut wheel = Vector4::zeros();
        let mut q = [0.0; 4];
        for (o, v) in self.out_real.iter().zip(&self.out_val) {
            if !v.is_finite() {
                let what = format!("output {} is {v}", o.of.name);
                return self.fail(&what, t);
            }
            match o.of.sink {
                Sink::Dipole(k) => m[k] = *v,
                Sink::WheelTorque(k) => wheel[k] = *v,
                Sink::QEst(k) => q[k] = *v,
                Sink::Mode => {}
            }
        }
        if let Some(tr) = &self.trace {
            let mut row = Vec::with_capacity(1 + self.fmu.inputs.len() + self.fmu.outputs.len());
            row.push(t);
            row.extend(
                self.fmu
                    .inputs
                    .iter()
                    .map(|m| input_value(m.of.source, input)),
            );
            let mut oi = self.out_val.iter();
            for o in &self.fmu.outputs {
                row.push(match o.of.sink {
                    Sink::Mode => f64::from(self.mode),
                    _ => *oi.next().expect("one value per Real output"),
                });
            }
            tr.lock().unwrap_or_else(|e| e.into_inner()).rows.push(row);
        }
        let (m, sat) = saturate(m, &self.max_dipole, self.saturation);
        self.out.commands = Commands {
            m_cmd_am2: m,
            wheel_torque_nm: wheel,
            mtq_saturated: sat,
        };
        let has_q = self
            .out_real
            .iter()
            .any(|o| matches!(o.of.sink, Sink::QEst(_)));
        self.out.telemetry.q_est = has_q.then(|| Quat::new(q[0], q[1], q[2], q[3]));
        &self.out
    }

    fn output(&self) -> &Output {
        &self.out
    }

    fn fault(&self) -> Option<String> {
        self.fault.clone()
    }
}

impl Drop for FmuFsw {
    fn drop(&mut self) {
        // After an error the FMU may only be freed (fmi2FreeInstance follows when the
        // instance is dropped).
        if let (Some(inst), None) = (&self.inst, &self.fault) {
            let _ = inst.terminate();
        }
    }
}
