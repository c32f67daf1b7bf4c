//! A team's flight software as an FMI 2.0 co-simulation FMU (docs/fsw-fmu.md is the
//! contract): the FMU read, unpacked and checked once per campaign ([`Fmu::open`]), and one
//! instance per run driven through the seam ([`instance::FmuFsw`]).
//!
//! The model description is parsed and the binary loaded with the `fmi-rs` crate (the
//! FMPy authors' Rust FMI library); this module matches the FMU's variables to the
//! contract by name, type, causality and unit, and says what it matched and ignored.

pub mod contract;
pub mod instance;

use contract::{INPUTS, Kind, OUTPUTS, Unit};
use fmi_rs::model_description::fmi2::{Causality, ModelDescription, ScalarVariable, VariableType};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The largest .fmu file read, and the most its members may unpack to (a damaged or
/// hostile archive must not fill the disk).
pub const MAX_FMU_BYTES: u64 = 512 << 20;
pub const MAX_UNPACKED_BYTES: u64 = 2 << 30;

/// The platform folder of the FMU's binary on this host (FMI 2.0 names).
pub const PLATFORM: &str = fmi_rs::fmi2::PLATFORM;

/// Why an FMU cannot be used; each names the file and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FmuError {
    #[error("fsw.fmu.path: {path}: {message}")]
    Read { path: String, message: String },
    #[error("fsw.fmu.path: {path} is not an FMU: {why}")]
    NotAnFmu { path: String, why: String },
    #[error(
        "fsw.fmu.path: {path} is an FMI {version} FMU; adcs-mc runs FMI 2.0 co-simulation FMUs (export for FMI 2.0 co-simulation)"
    )]
    Version { path: String, version: String },
    #[error(
        "fsw.fmu.path: {path} has no co-simulation interface{me}; adcs-mc steps the FMU as a discrete controller and needs FMI co-simulation"
    )]
    NoCoSimulation { path: String, me: &'static str },
    #[error(
        "fsw.fmu.path: {path} has no binary for this platform: expected binaries/{platform}/{file}{found}"
    )]
    NoBinary {
        path: String,
        platform: &'static str,
        file: String,
        found: String,
    },
    #[error("fsw.fmu.path: {path}: its binary {file} does not load here: {why}{hint}")]
    Load {
        path: String,
        file: String,
        why: String,
        hint: &'static str,
    },
    #[error("fsw.fmu: the FMU has no {kind} `{name}`, which the contract requires ({meaning})")]
    MissingOutput {
        kind: &'static str,
        name: &'static str,
        meaning: &'static str,
    },
    #[error("fsw.fmu: variable `{name}` has {what} {found}; the contract expects {expected}")]
    Variable {
        name: String,
        what: &'static str,
        found: String,
        expected: String,
    },
    #[error(
        "fsw.fmu.parameters.{name}: the FMU declares no parameter `{name}`{hint} (its parameters: {declared})"
    )]
    UnknownParameter {
        name: String,
        hint: String,
        declared: String,
    },
    #[error("fsw.fmu.parameters.{name}: {message}")]
    Parameter { name: String, message: String },
}

/// A matched variable: its value reference and what it is in the contract.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Matched<T> {
    pub vr: u32,
    pub kind: Kind,
    pub of: T,
}

/// A parameter the FMU declares (causality "parameter").
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    pub vr: u32,
    pub kind: Kind,
    pub start: Option<String>,
}

/// Who made the FMU: what its results carry as provenance (manifest.json's `fmu`, whose
/// keys are written in this, alphabetical, order; the tables' `adcs_mc.fmu_*` keys).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Provenance {
    pub fmi_version: String,
    pub generation_tool: String,
    /// FMI 2.0's `guid` (FMI 3.0's instantiation token).
    pub guid: String,
    pub model_name: String,
    pub sha256: String,
}

/// The Parquet metadata keys of an FMU's provenance (runs.parquet and the other campaign
/// tables, histories), in [`Provenance::pairs`] order.
pub const PROVENANCE_KEYS: [&str; 5] = [
    "adcs_mc.fmu_model_name",
    "adcs_mc.fmu_guid",
    "adcs_mc.fmu_fmi_version",
    "adcs_mc.fmu_generation_tool",
    "adcs_mc.fmu_sha256",
];

impl Provenance {
    /// Key-value pairs for tables' metadata and histories ([`PROVENANCE_KEYS`]).
    pub fn pairs(&self) -> Vec<(&'static str, String)> {
        PROVENANCE_KEYS
            .into_iter()
            .zip([
                self.model_name.clone(),
                self.guid.clone(),
                self.fmi_version.clone(),
                self.generation_tool.clone(),
                self.sha256.clone(),
            ])
            .collect()
    }

    /// The provenance read back from such pairs (None without the SHA-256).
    pub fn from_pairs(get: impl Fn(&str) -> Option<String>) -> Option<Provenance> {
        let [name, guid, version, tool, sha] = PROVENANCE_KEYS.map(get);
        Some(Provenance {
            sha256: sha?,
            model_name: name.unwrap_or_default(),
            guid: guid.unwrap_or_default(),
            fmi_version: version.unwrap_or_default(),
            generation_tool: tool.unwrap_or_default(),
        })
    }
}

/// An FMU read, checked against the contract and unpacked (removed when dropped).
#[derive(Debug)]
pub struct Fmu {
    /// The .fmu file as named (absolute).
    pub path: PathBuf,
    pub provenance: Provenance,
    pub model_identifier: String,
    /// The FMU may have only one instance per process (so: one run at a time).
    pub once_per_process: bool,
    pub inputs: Vec<Matched<contract::Input>>,
    pub outputs: Vec<Matched<contract::Output>>,
    pub parameters: BTreeMap<String, Parameter>,
    /// Variables the contract does not name (not set, not read).
    pub ignored: Vec<String>,
    /// Remarks of the FMI library's own model-description checks (not errors here).
    pub notes: Vec<String>,
    /// Where the FMU is unpacked.
    pub dir: PathBuf,
    /// This process unpacked it (and removes it); a worker process only reads it.
    owned: bool,
}

impl Drop for Fmu {
    fn drop(&mut self) {
        if self.owned {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

fn read_err(path: &Path, message: impl std::fmt::Display) -> FmuError {
    FmuError::Read {
        path: path.display().to_string(),
        message: message.to_string(),
    }
}

/// SHA-256 of a file, hex.
pub fn file_sha256(path: &Path) -> Result<String, FmuError> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| read_err(path, e))?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf).map_err(|e| read_err(path, e))?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

impl Fmu {
    /// Reads, checks and unpacks the FMU at `path` into a fresh temporary folder.
    pub fn open(path: &Path) -> Result<Fmu, FmuError> {
        let shown = path.display().to_string();
        let meta = std::fs::metadata(path).map_err(|e| read_err(path, e))?;
        if !meta.is_file() {
            return Err(read_err(path, "not a regular file"));
        }
        if meta.len() > MAX_FMU_BYTES {
            return Err(read_err(
                path,
                format!(
                    "{} bytes, more than the {} MiB an FMU may have here",
                    meta.len(),
                    MAX_FMU_BYTES >> 20
                ),
            ));
        }
        let sha256 = file_sha256(path)?;
        let not_fmu = |why: String| FmuError::NotAnFmu {
            path: shown.clone(),
            why,
        };
        {
            let f = std::fs::File::open(path).map_err(|e| read_err(path, e))?;
            let mut zip =
                zip::ZipArchive::new(f).map_err(|e| not_fmu(format!("not a zip archive ({e})")))?;
            let mut total = 0u64;
            let mut has_md = false;
            for i in 0..zip.len() {
                let m = zip
                    .by_index(i)
                    .map_err(|e| not_fmu(format!("a damaged zip member ({e})")))?;
                total = total.saturating_add(m.size());
                has_md |= m.name().is_ok_and(|n| n == "modelDescription.xml");
            }
            if !has_md {
                return Err(not_fmu(
                    "no modelDescription.xml at the archive's top".into(),
                ));
            }
            if total > MAX_UNPACKED_BYTES {
                return Err(not_fmu(format!(
                    "its members unpack to {total} bytes, more than {} GiB",
                    MAX_UNPACKED_BYTES >> 30
                )));
            }
        }
        let dir = unpack_dir(&sha256);
        let _ = std::fs::remove_dir_all(&dir);
        fmi_rs::zip::extract_zip_archive(path, &dir).map_err(|e| {
            let _ = std::fs::remove_dir_all(&dir);
            not_fmu(format!("cannot unpack it ({e:?})"))
        })?;
        let mut fmu = Self::from_dir(path, &dir, sha256).inspect_err(|_| {
            let _ = std::fs::remove_dir_all(&dir);
        })?;
        fmu.owned = true;
        Ok(fmu)
    }

    /// The FMU unpacked at `dir` by another process (a worker reads what the campaign
    /// unpacked), with the SHA-256 of its file.
    pub fn from_unpacked(path: &Path, dir: &Path, sha256: String) -> Result<Fmu, FmuError> {
        Self::from_dir(path, dir, sha256)
    }

    fn from_dir(path: &Path, dir: &Path, sha256: String) -> Result<Fmu, FmuError> {
        let shown = path.display().to_string();
        let md_path = dir.join("modelDescription.xml");
        let version = fmi_rs::model_description::peek_fmi_version(&md_path).map_err(|e| {
            FmuError::NotAnFmu {
                path: shown.clone(),
                why: format!("modelDescription.xml: {e}"),
            }
        })?;
        if version != "2.0" {
            return Err(FmuError::Version {
                path: shown,
                version,
            });
        }
        let md = ModelDescription::from_path(&md_path).map_err(|e| FmuError::NotAnFmu {
            path: shown.clone(),
            why: format!("modelDescription.xml: {e}"),
        })?;
        let Some(cs) = &md.coSimulation else {
            return Err(FmuError::NoCoSimulation {
                path: shown,
                me: if md.modelExchange.is_some() {
                    " (it is a model-exchange FMU)"
                } else {
                    ""
                },
            });
        };
        let file = format!("{}{}", cs.modelIdentifier, std::env::consts::DLL_SUFFIX);
        if !dir.join("binaries").join(PLATFORM).join(&file).is_file() {
            let found: Vec<String> = std::fs::read_dir(dir.join("binaries"))
                .map(|rd| {
                    rd.flatten()
                        .map(|e| e.file_name().to_string_lossy().into_owned())
                        .collect()
                })
                .unwrap_or_default();
            return Err(FmuError::NoBinary {
                path: shown,
                platform: PLATFORM,
                file,
                found: if found.is_empty() {
                    " (the FMU has no binaries: a source-only FMU must be compiled first)".into()
                } else {
                    format!(" (it has binaries for: {})", found.join(", "))
                },
            });
        }
        let (inputs, outputs, parameters, ignored) = match_variables(&md)?;
        // Loaded once here so that a binary that cannot load (a missing library, an
        // undefined symbol) is said with the loader's own message before anything runs.
        let bin = dir.join("binaries").join(PLATFORM).join(&file);
        // SAFETY: loading the FMU's library runs its initialisers, as every FMI host does.
        if let Err(e) = unsafe { libloading::Library::new(&bin) } {
            let why = e.to_string();
            return Err(FmuError::Load {
                path: shown,
                file: format!("binaries/{PLATFORM}/{file}"),
                hint: if why.contains("_Py") {
                    " (a pythonfmu FMU's binary expects the Python library loaded into the process: run adcs-mc with LD_PRELOAD=<path of libpython3.X.so> and PYTHONHOME set, docs/fsw-fmu.md)"
                } else {
                    ""
                },
                why,
            });
        }
        let notes = md.validate().into_iter().map(|e| e.message).collect();
        Ok(Fmu {
            path: path.to_path_buf(),
            provenance: Provenance {
                model_name: md.modelName.clone(),
                guid: md.guid.clone(),
                fmi_version: version,
                generation_tool: md.generationTool.clone().unwrap_or_default(),
                sha256,
            },
            model_identifier: cs.modelIdentifier.clone(),
            once_per_process: cs.canBeInstantiatedOnlyOncePerProcess,
            inputs,
            outputs,
            parameters,
            ignored,
            notes,
            dir: dir.to_path_buf(),
            owned: false,
        })
    }

    /// Checks parameter values against what the FMU declares: every name must be one of
    /// its parameters, Real or Integer (an Integer's value a whole number).
    pub fn check_parameters<'a>(
        &self,
        values: impl IntoIterator<Item = (&'a str, Option<f64>)>,
    ) -> Result<(), FmuError> {
        for (name, v) in values {
            let Some(p) = self.parameters.get(name) else {
                let declared: Vec<&String> = self.parameters.keys().collect();
                return Err(FmuError::UnknownParameter {
                    name: name.to_string(),
                    hint: crate::suggest::suggest(name, declared.iter().copied())
                        .map(|s| format!(" (did you mean `{s}`?)"))
                        .unwrap_or_default(),
                    declared: if declared.is_empty() {
                        "none".into()
                    } else {
                        declared
                            .iter()
                            .map(|s| s.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    },
                });
            };
            let param_err = |message: String| FmuError::Parameter {
                name: name.to_string(),
                message,
            };
            match (p.kind, v) {
                (Kind::Boolean, _) => {
                    return Err(param_err(
                        "a Boolean parameter; adcs-mc sets Real and Integer parameters".into(),
                    ));
                }
                (_, Some(x)) if !x.is_finite() => {
                    return Err(param_err(format!("{x} is not a finite number")));
                }
                (Kind::Integer, Some(x)) if x.fract() != 0.0 || x.abs() > i32::MAX as f64 => {
                    return Err(param_err(format!(
                        "{x}: the FMU declares an Integer, so a whole number within 32 bits"
                    )));
                }
                _ => {}
            }
        }
        Ok(())
    }

    /// What `validate` lists: the variables matched, each with its role, and those ignored.
    pub fn describe(&self) -> Vec<String> {
        let mut lines = vec![format!(
            "FMU {} ({}): model {}, FMI {}, GUID {}, made by {}",
            self.path.display(),
            &self.provenance.sha256[..12],
            self.provenance.model_name,
            self.provenance.fmi_version,
            self.provenance.guid,
            if self.provenance.generation_tool.is_empty() {
                "(no generation tool named)"
            } else {
                &self.provenance.generation_tool
            }
        )];
        let names = |v: Vec<&str>| {
            if v.is_empty() {
                "none".into()
            } else {
                v.join(", ")
            }
        };
        lines.push(format!(
            "  inputs set: {}",
            names(self.inputs.iter().map(|m| m.of.name).collect())
        ));
        lines.push(format!(
            "  outputs read: {}",
            names(self.outputs.iter().map(|m| m.of.name).collect())
        ));
        lines.push(format!(
            "  parameters: {}",
            names(self.parameters.keys().map(String::as_str).collect())
        ));
        lines.push(format!(
            "  ignored (not in the contract): {}",
            names(self.ignored.iter().map(String::as_str).collect())
        ));
        if self.once_per_process {
            lines.push(
                "  canBeInstantiatedOnlyOncePerProcess: one run at a time in each worker process"
                    .into(),
            );
        }
        for n in &self.notes {
            lines.push(format!("  note (FMI checks): {n}"));
        }
        lines
    }
}

/// A fresh folder for an unpacked FMU, unique to this process.
fn unpack_dir(sha256: &str) -> PathBuf {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    std::env::temp_dir().join(format!(
        "adcs-mc-fmu-{}-{}-{}",
        &sha256[..12],
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ))
}

fn kind_of(v: &ScalarVariable) -> Option<Kind> {
    match v.variableType {
        VariableType::Real { .. } => Some(Kind::Real),
        VariableType::Integer { .. } => Some(Kind::Integer),
        VariableType::Boolean { .. } => Some(Kind::Boolean),
        _ => None,
    }
}

fn causality_name(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::CalculatedParameter => "calculatedParameter",
        Causality::Input => "input",
        Causality::Output => "output",
        Causality::Local => "local",
        Causality::Independent => "independent",
    }
}

/// Whether the unit the FMU declares for `v` contradicts the contract's `want`: by its SI
/// base units where `UnitDefinitions` gives them, else by its spelling.
fn check_unit(md: &ModelDescription, v: &ScalarVariable, want: Unit) -> Result<(), FmuError> {
    let Some(unit) = md.get_unit(v) else {
        return Ok(());
    };
    let def = md.unitDefintions.iter().find(|u| u.name == unit);
    let ok = match def.and_then(|d| d.baseUnit.as_ref()) {
        Some(b) => {
            [b.kg, b.m, b.s, b.A, b.K, b.mol, b.cd] == want.si && b.factor == 1.0 && b.offset == 0.0
        }
        None => want.spellings.contains(&unit),
    };
    if ok {
        Ok(())
    } else {
        Err(FmuError::Variable {
            name: v.name.clone(),
            what: "unit",
            found: format!("`{unit}`"),
            expected: format!(
                "{} (SI; where the spelling differs, declare the unit's base units in UnitDefinitions)",
                want.name
            ),
        })
    }
}

type Matching = (
    Vec<Matched<contract::Input>>,
    Vec<Matched<contract::Output>>,
    BTreeMap<String, Parameter>,
    Vec<String>,
);

fn match_variables(md: &ModelDescription) -> Result<Matching, FmuError> {
    let var = |name: &str| md.modelVariables.iter().find(|v| v.name == name);
    let wrong = |v: &ScalarVariable, what: &'static str, found: String, expected: String| {
        FmuError::Variable {
            name: v.name.clone(),
            what,
            found,
            expected,
        }
    };
    let check = |v: &ScalarVariable, kind: Kind, causality: Causality, unit: Unit| {
        if v.causality != causality {
            return Err(wrong(
                v,
                "causality",
                format!("\"{}\"", causality_name(v.causality)),
                format!("\"{}\"", causality_name(causality)),
            ));
        }
        let have = kind_of(v);
        if have != Some(kind) {
            return Err(wrong(
                v,
                "type",
                v.variableType.name().into(),
                kind.name().into(),
            ));
        }
        if kind == Kind::Real {
            check_unit(md, v, unit)?;
        }
        Ok(())
    };
    let mut inputs = Vec::new();
    for c in INPUTS {
        if let Some(v) = var(c.name) {
            check(v, c.kind, Causality::Input, c.unit)?;
            inputs.push(Matched {
                vr: v.valueReference,
                kind: c.kind,
                of: *c,
            });
        }
    }
    let mut outputs = Vec::new();
    for c in OUTPUTS {
        match var(c.name) {
            Some(v) => {
                check(v, c.kind, Causality::Output, c.unit)?;
                outputs.push(Matched {
                    vr: v.valueReference,
                    kind: c.kind,
                    of: *c,
                });
            }
            None if c.required => {
                return Err(FmuError::MissingOutput {
                    kind: "output",
                    name: c.name,
                    meaning: "the commanded magnetic dipole, A m^2, causality \"output\", Real",
                });
            }
            None => {}
        }
    }
    let mut parameters = BTreeMap::new();
    let mut ignored = Vec::new();
    for v in &md.modelVariables {
        let contract_name =
            INPUTS.iter().any(|c| c.name == v.name) || OUTPUTS.iter().any(|c| c.name == v.name);
        if v.causality == Causality::Parameter
            && let Some(kind) = kind_of(v)
        {
            parameters.insert(
                v.name.clone(),
                Parameter {
                    vr: v.valueReference,
                    kind,
                    start: v.variableType.start().clone(),
                },
            );
            continue;
        }
        if !contract_name {
            ignored.push(format!("{} ({})", v.name, causality_name(v.causality)));
        }
    }
    // The outputs' quaternion is all four components or none.
    let q = outputs
        .iter()
        .filter(|m| matches!(m.of.sink, contract::Sink::QEst(_)))
        .count();
    if q != 0 && q != 4 {
        let v = outputs
            .iter()
            .find(|m| matches!(m.of.sink, contract::Sink::QEst(_)))
            .expect("one");
        return Err(FmuError::Variable {
            name: v.of.name.into(),
            what: "companions",
            found: format!("{q} of q_est_x, q_est_y, q_est_z, q_est_w"),
            expected: "all four components of the estimate (or none)".into(),
        });
    }
    Ok((inputs, outputs, parameters, ignored))
}
