//! A campaign as a Slurm job array: `adcs-mc slurm`.
//!
//! Slurm runs the campaign as it is: task K of an array of N runs
//! `adcs-mc run CAMPAIGN --shard K/N --out DIR/shards/K --threads C --resume`, and a merge
//! job that depends on the whole array (`afterany`) runs
//! `adcs-mc merge DIR/shards/* --out DIR --force` once every task has ended. Because each
//! task resumes its shard, a failed or cancelled task is resubmitted on its own
//! (`sbatch --array=K DIR/slurm/campaign.sbatch`, or `adcs-mc slurm ... --submit --tasks K`,
//! which also queues a new merge), and the merge refuses, naming the shard, while any
//! shard is missing or unfinished ([`crate::campaign::runner::merge`]).
//!
//! The scripts name absolute paths (the binary that wrote them, the campaign file, `DIR`)
//! so that they run from any working directory on nodes that see the same file system,
//! and each task first checks the campaign file's SHA-256 against the one the scripts
//! were written for, so an edited campaign fails the task at once instead of running a
//! shard of another campaign.

use crate::campaign::runner::{RunError, Shard, TOOL_VERSION, sha256_hex};
use crate::campaign::spec::Campaign;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Options of `adcs-mc slurm`. Every `#SBATCH` value is checked by
/// [`SlurmOptions::check`] before anything is written.
#[derive(Debug, Clone)]
pub struct SlurmOptions {
    /// Number of shards (array tasks), N >= 1.
    pub shards: u64,
    pub partition: Option<String>,
    /// The account the jobs are charged to (`--account`).
    pub account: Option<String>,
    /// The quality of service (`--qos`).
    pub qos: Option<String>,
    /// Memory of each task and of the merge (`--mem`: a size like 4G or 4000M).
    pub mem: Option<String>,
    /// Time limit of each task and of the merge (`--time`, in one of sbatch's formats or
    /// as 90m, 4h, 1d: [`parse_duration`]).
    pub time: Option<String>,
    /// CPUs of each task, also its `--threads`.
    pub cpus_per_task: u32,
    /// At most this many tasks of the array at once (the array's `%N` throttle).
    pub max_concurrent: Option<u64>,
    /// Further `#SBATCH` options of both scripts, each one word starting with `-`
    /// (`--constraint=avx2`, `--mail-type=FAIL`).
    pub sbatch_args: Vec<String>,
}

impl SlurmOptions {
    /// N shards, one CPU each, nothing else set.
    pub fn new(shards: u64) -> Self {
        Self {
            shards,
            partition: None,
            account: None,
            qos: None,
            mem: None,
            time: None,
            cpus_per_task: 1,
            max_concurrent: None,
            sbatch_args: Vec::new(),
        }
    }

    /// Every value checked; the error names its flag.
    pub fn check(&self) -> Result<(), SlurmOptionError> {
        if self.shards == 0 {
            return Err(SlurmOptionError::AtLeastOne { flag: "shards" });
        }
        if self.cpus_per_task == 0 {
            return Err(SlurmOptionError::AtLeastOne {
                flag: "cpus-per-task",
            });
        }
        if self.max_concurrent == Some(0) {
            return Err(SlurmOptionError::AtLeastOne {
                flag: "max-concurrent",
            });
        }
        self.header_lines().map(|_| ())
    }

    /// The `#SBATCH` options both scripts share beyond the task's shape: partition,
    /// account, QoS, memory, time limit and the pass-through options, in that order.
    fn header_lines(&self) -> Result<Vec<String>, SlurmOptionError> {
        let mut lines = Vec::new();
        for (flag, v) in [
            ("partition", &self.partition),
            ("account", &self.account),
            ("qos", &self.qos),
        ] {
            if let Some(v) = v {
                lines.push(format!("--{flag}={}", sbatch_word(v, flag)?));
            }
        }
        if let Some(m) = &self.mem {
            lines.push(format!("--mem={}", parse_mem(m)?));
        }
        if let Some(t) = &self.time {
            let s = parse_duration(t).map_err(|why| SlurmOptionError::Time {
                value: t.clone(),
                why,
            })?;
            lines.push(format!("--time={}", sbatch_time(s)));
        }
        for a in &self.sbatch_args {
            lines.push(check_sbatch_arg(a)?);
        }
        Ok(lines)
    }

    /// The array's `--array` value for the task list `tasks` ("1-N", "2,5-7"), with the
    /// `%N` throttle when there is one.
    pub fn array_spec(&self, tasks: &str) -> String {
        match self.max_concurrent {
            Some(m) => format!("{tasks}%{m}"),
            None => tasks.to_string(),
        }
    }
}

/// A `slurm` option whose value sbatch would not take, or that another option owns
/// (exit code 2).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SlurmOptionError {
    #[error("--{flag} 0: expected at least 1")]
    AtLeastOne { flag: &'static str },
    #[error("--{flag} {value:?}: expected one word, as sbatch takes it (e.g. --{flag} {example})")]
    Word {
        flag: &'static str,
        value: String,
        example: &'static str,
    },
    #[error(
        "--mem {0:?}: expected a whole number with an optional unit K, M, G or T (e.g. --mem 4G or --mem 4000M; 0 asks for all of a node's memory)"
    )]
    Mem(String),
    #[error("--time {value:?}: {why}; expected {DURATION_FORMATS} (e.g. --time 4h)")]
    Time { value: String, why: String },
    #[error("--sbatch-arg {value:?}: {why}")]
    SbatchArg { value: String, why: String },
}

/// A value of an `#SBATCH` option given by the user: one word.
fn sbatch_word(v: &str, flag: &'static str) -> Result<String, SlurmOptionError> {
    if v.is_empty()
        || v.chars()
            .any(|c| c.is_whitespace() || c.is_control() || "'\"\\#=".contains(c))
    {
        return Err(SlurmOptionError::Word {
            flag,
            value: v.to_string(),
            example: match flag {
                "account" => "proj123",
                "qos" => "normal",
                _ => "batch",
            },
        });
    }
    Ok(v.to_string())
}

/// `--mem`: digits and an optional unit (sbatch's default unit is megabytes).
fn parse_mem(v: &str) -> Result<String, SlurmOptionError> {
    let digits = v.trim_end_matches(|c: char| "KMGTkmgt".contains(c));
    let unit_len = v.len() - digits.len();
    if digits.is_empty()
        || unit_len > 1
        || !digits.bytes().all(|b| b.is_ascii_digit())
        || digits.parse::<u64>().is_err()
    {
        return Err(SlurmOptionError::Mem(v.to_string()));
    }
    Ok(v.to_ascii_uppercase())
}

/// The `#SBATCH` lines the scripts write themselves: a pass-through option may not
/// set them again (sbatch would take the last one, silently).
const OWN_OPTIONS: [(&str, &str); 12] = [
    (
        "--array",
        "the array is the shards; use --max-concurrent for %N",
    ),
    ("--job-name", "the scripts name their jobs"),
    ("--output", "the logs go to DIR/slurm/logs"),
    ("--error", "the logs go to DIR/slurm/logs"),
    ("--ntasks", "each task is one process"),
    ("--cpus-per-task", "use --cpus-per-task"),
    ("--dependency", "the merge depends on the array"),
    ("--partition", "use --partition"),
    ("--account", "use --account"),
    ("--qos", "use --qos"),
    ("--mem", "use --mem"),
    ("--time", "use --time"),
];

/// A pass-through `#SBATCH` option: one word that starts with `-`, not one the scripts
/// write themselves.
fn check_sbatch_arg(a: &str) -> Result<String, SlurmOptionError> {
    let bad = |why: String| SlurmOptionError::SbatchArg {
        value: a.to_string(),
        why,
    };
    if !a.starts_with('-') || a == "-" || a == "--" {
        return Err(bad(
            "expected an sbatch option, one word starting with - (e.g. --sbatch-arg=--constraint=avx2)".into(),
        ));
    }
    if a.chars()
        .any(|c| c.is_whitespace() || c.is_control() || "'\"\\#".contains(c))
    {
        return Err(bad(
            "expected one word without spaces, quotes, backslashes or # (an #SBATCH line is not read by a shell)".into(),
        ));
    }
    let name = a.split('=').next().unwrap_or(a);
    // sbatch's short forms of the options the scripts own.
    let long = match name {
        "-a" => "--array",
        "-J" => "--job-name",
        "-o" => "--output",
        "-e" => "--error",
        "-n" => "--ntasks",
        "-c" => "--cpus-per-task",
        "-d" => "--dependency",
        "-p" => "--partition",
        "-A" => "--account",
        "-q" => "--qos",
        "-t" => "--time",
        n => n,
    };
    if let Some((_, why)) = OWN_OPTIONS.iter().find(|(o, _)| *o == long) {
        return Err(bad(format!(
            "{long} is set by adcs-mc slurm itself ({why})"
        )));
    }
    Ok(a.to_string())
}

/// The formats [`parse_duration`] reads, for messages.
pub const DURATION_FORMATS: &str =
    "sbatch's MINUTES, MM:SS, HH:MM:SS, D-HH[:MM[:SS]], or a number with s, m, h or d";

/// Seconds from a duration as sbatch's `--time` takes it (MINUTES, MINUTES:SECONDS,
/// HOURS:MINUTES:SECONDS, DAYS-HOURS, DAYS-HOURS:MINUTES, DAYS-HOURS:MINUTES:SECONDS) or
/// as a number with a unit (`90s`, `30m`, `4h`, `1.5d`); above zero. `slurm --time` and
/// `validate --wall-time` read it.
pub fn parse_duration(s: &str) -> Result<u64, String> {
    let t = s.trim();
    if t.is_empty() {
        return Err("empty".into());
    }
    let seconds = if let Some(unit) = t.chars().last().filter(|c| "smhd".contains(*c)) {
        let x: f64 = t[..t.len() - 1]
            .parse()
            .map_err(|_| format!("{:?} is not a number", &t[..t.len() - 1]))?;
        let scale = match unit {
            's' => 1.0,
            'm' => 60.0,
            'h' => 3600.0,
            _ => 86_400.0,
        };
        let v = x * scale;
        if !(v.is_finite() && v < 1e12) {
            return Err("not a finite duration".into());
        }
        v.round() as u64
    } else {
        let num = |p: &str| {
            if p.is_empty() || !p.bytes().all(|b| b.is_ascii_digit()) || p.len() > 9 {
                Err(format!("{p:?} is not a whole number"))
            } else {
                Ok(p.parse::<u64>().expect("digits"))
            }
        };
        let (days, rest) = match t.split_once('-') {
            Some((d, r)) => (Some(num(d)?), r),
            None => (None, t),
        };
        let parts = rest
            .split(':')
            .map(num)
            .collect::<Result<Vec<u64>, String>>()?;
        match (days, parts.as_slice()) {
            (None, [m]) => m * 60,
            (None, [m, s]) => m * 60 + s,
            (None, [h, m, s]) | (Some(_), [h, m, s]) => {
                days.unwrap_or(0) * 86_400 + h * 3600 + m * 60 + s
            }
            (Some(d), [h]) => d * 86_400 + h * 3600,
            (Some(d), [h, m]) => d * 86_400 + h * 3600 + m * 60,
            _ => return Err("too many fields".into()),
        }
    };
    if seconds == 0 {
        return Err("a time limit above zero".into());
    }
    Ok(seconds)
}

/// Seconds as sbatch's `--time`: `H:MM:SS`, or `D-HH:MM:SS` from a day on.
pub fn sbatch_time(seconds: u64) -> String {
    let (d, r) = (seconds / 86_400, seconds % 86_400);
    let (h, m, s) = (r / 3600, r % 3600 / 60, r % 60);
    if d > 0 {
        format!("{d}-{h:02}:{m:02}:{s:02}")
    } else {
        format!("{h}:{m:02}:{s:02}")
    }
}

/// A duration in words for a message: "4 h", "1 d 2 h", "90 s".
pub fn duration_words(seconds: u64) -> String {
    let (d, h, m, s) = (
        seconds / 86_400,
        seconds % 86_400 / 3600,
        seconds % 3600 / 60,
        seconds % 60,
    );
    let parts: Vec<String> = [(d, "d"), (h, "h"), (m, "min"), (s, "s")]
        .iter()
        .filter(|(n, _)| *n > 0)
        .map(|(n, u)| format!("{n} {u}"))
        .collect();
    if parts.is_empty() {
        "0 s".into()
    } else {
        parts.join(" ")
    }
}

/// The scripts written into `DIR/slurm/`.
#[derive(Debug, Clone)]
pub struct Scripts {
    pub array: PathBuf,
    pub merge: PathBuf,
    pub logs: PathBuf,
}

/// Job ids of a submission.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Submitted {
    pub array_job: u64,
    pub merge_job: u64,
    /// The `--array` list submitted.
    pub tasks: String,
}

fn input(msg: String) -> RunError {
    RunError::Input(msg)
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// `s` as one word for bash (single quotes, `'` as `'\''`).
pub fn shell_quote(s: &str) -> String {
    if !s.is_empty()
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"/._-+=:,@%".contains(&b))
    {
        return s.to_string();
    }
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// A path as it can stand in an `#SBATCH` line (which sbatch reads without a shell):
/// no whitespace, quotes or backslashes; `%` doubled (sbatch's file name patterns).
fn sbatch_path(p: &Path, what: &str) -> Result<String, RunError> {
    let s = p
        .to_str()
        .ok_or_else(|| input(format!("{what} {}: not valid UTF-8", p.display())))?;
    if s.chars()
        .any(|c| c.is_whitespace() || c.is_control() || "'\"\\".contains(c))
    {
        return Err(input(format!(
            "{what} {s}: Slurm's #SBATCH lines cannot carry a path with spaces, quotes or backslashes; choose another --out"
        )));
    }
    Ok(s.replace('%', "%%"))
}

/// Absolute form of `p` (canonical if it exists, else joined to the working directory).
fn absolute(p: &Path) -> Result<PathBuf, RunError> {
    if let Ok(c) = p.canonicalize() {
        return Ok(c);
    }
    let cwd = std::env::current_dir().map_err(io_err(Path::new(".")))?;
    Ok(cwd.join(p))
}

/// Parses an `--array`-style list of task indices ("3", "1,4", "2-5,7") within 1..=n and
/// returns it normalised ("2-5,7").
pub fn parse_tasks(s: &str, n: u64) -> Result<String, String> {
    let mut picked = std::collections::BTreeSet::new();
    for part in s.split(',') {
        let part = part.trim();
        let (a, b) = match part.split_once('-') {
            Some((a, b)) => (a.trim(), b.trim()),
            None => (part, part),
        };
        let num = |x: &str| {
            x.parse::<u64>()
                .map_err(|_| format!("--tasks {s}: {part:?} is not a task number or a range A-B"))
        };
        let (a, b) = (num(a)?, num(b)?);
        if a == 0 || b > n || a > b {
            return Err(format!(
                "--tasks {s}: tasks are numbered 1 to {n} (the shards)"
            ));
        }
        picked.extend(a..=b);
    }
    // Back to ranges.
    let v: Vec<u64> = picked.into_iter().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < v.len() {
        let mut j = i;
        while j + 1 < v.len() && v[j + 1] == v[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            v[i].to_string()
        } else {
            format!("{}-{}", v[i], v[j])
        });
        i = j + 1;
    }
    Ok(out.join(","))
}

/// Parses a job id from sbatch's output: `--parsable` prints "ID" or "ID;CLUSTER", plain
/// sbatch "Submitted batch job ID".
pub fn parse_job_id(stdout: &str) -> Result<u64, String> {
    for line in stdout.lines().rev() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let word = line.strip_prefix("Submitted batch job ").unwrap_or(line);
        let id = word.split(';').next().unwrap_or("").trim();
        if let Ok(n) = id.parse::<u64>() {
            return Ok(n);
        }
        return Err(format!("sbatch printed {line:?}, not a job id"));
    }
    Err("sbatch printed nothing (expected a job id)".into())
}

/// The header lines common to both scripts.
fn common_sbatch(o: &SlurmOptions) -> Result<String, RunError> {
    let mut s = format!(
        "#SBATCH --ntasks=1\n#SBATCH --cpus-per-task={}\n",
        o.cpus_per_task
    );
    for line in o
        .header_lines()
        .map_err(|e| RunError::Input(e.to_string()))?
    {
        s += &format!("#SBATCH {line}\n");
    }
    Ok(s)
}

/// The job-array script: task K runs shard K/N into `out/shards/K`, resuming it.
pub fn array_script(
    bin: &Path,
    campaign: &Path,
    sha256: &str,
    c: &Campaign,
    out: &Path,
    o: &SlurmOptions,
) -> Result<String, RunError> {
    let n = o.shards;
    let log = format!(
        "{}/task-%a-job-%A.out",
        sbatch_path(&out.join("slurm").join("logs"), "--out")?
    );
    let shards = out.join("shards");
    let per = |k: u64| {
        let r = Shard { index: k, count: n }.runs(c.total_runs());
        r.end - r.start
    };
    let (lo, hi) = (1..=n)
        .map(per)
        .fold((u64::MAX, 0), |(lo, hi), r| (lo.min(r), hi.max(r)));
    let q = |p: &Path| shell_quote(&p.display().to_string());
    Ok(format!(
        r#"#!/bin/bash
# adcs-mc campaign "{name}" as a Slurm job array of {n} tasks, written by `adcs-mc slurm`
# (adcs-mc {version}). {total} runs; each task runs {per_task} (contiguous run indices, in
# chunks of up to {cs}).
#
# Task K runs shard K/{n} of the campaign into {shards_dir}/K and resumes whatever that
# shard already finished, so a failed or cancelled task is resubmitted on its own:
#   sbatch --array=K {array_path}
# followed by the merge:  sbatch {merge_path}
# (adcs-mc slurm CAMPAIGN --out DIR --shards {n} --submit --tasks K does both).
#SBATCH --job-name=adcs-mc-{job}
#SBATCH --array={array}
{common}#SBATCH --output={log}
set -euo pipefail
K="${{SLURM_ARRAY_TASK_ID:?this is a job array script: submit it with sbatch}}"
CAMPAIGN={campaign}
# The campaign must be the one these scripts were written for.
if [ "$(sha256sum < "$CAMPAIGN" | cut -d' ' -f1)" != {sha} ]; then
  echo "error: $CAMPAIGN changed since adcs-mc slurm wrote this script (SHA-256 {sha} then); write the scripts again" >&2
  exit 2
fi
echo "adcs-mc: shard $K/{n} of $CAMPAIGN on $(hostname) with {cpus} CPU(s), job ${{SLURM_JOB_ID:-?}}"
exec {bin} run "$CAMPAIGN" --shard "$K/{n}" --out {shards}/"$K" --threads {cpus} --resume
"#,
        name = c.name,
        version = TOOL_VERSION,
        total = c.total_runs(),
        cs = c.chunk_size,
        per_task = if lo == hi {
            format!("{lo} runs")
        } else {
            format!("{lo} to {hi} runs")
        },
        shards_dir = shards.display(),
        array_path = out.join("slurm").join("campaign.sbatch").display(),
        merge_path = out.join("slurm").join("merge.sbatch").display(),
        job = job_name(&c.name),
        array = o.array_spec(&format!("1-{n}")),
        common = common_sbatch(o)?,
        campaign = q(campaign),
        sha = sha256,
        cpus = o.cpus_per_task,
        bin = q(bin),
        shards = q(&shards),
    ))
}

/// The merge script: merges every shard directory into `out`.
pub fn merge_script(
    bin: &Path,
    c: &Campaign,
    out: &Path,
    o: &SlurmOptions,
) -> Result<String, RunError> {
    let log = format!(
        "{}/merge-job-%j.out",
        sbatch_path(&out.join("slurm").join("logs"), "--out")?
    );
    let q = |p: &Path| shell_quote(&p.display().to_string());
    // The merge itself is light: one CPU whatever the tasks have.
    let one = SlurmOptions {
        cpus_per_task: 1,
        ..o.clone()
    };
    Ok(format!(
        r#"#!/bin/bash
# Merge of the {n} shards of adcs-mc campaign "{name}", written by `adcs-mc slurm` (adcs-mc {version}).
# Refuses, naming them, while shards are missing or unfinished (exit code 2); exit code
# 3 means the merged campaign fails its requirement.
#SBATCH --job-name=adcs-mc-{job}-merge
{common}#SBATCH --output={log}
set -euo pipefail
shopt -s nullglob
shards=({shards}/*)
if [ ${{#shards[@]}} -eq 0 ]; then
  echo "error: no shard directories in {shards_shown}: no task of the array has started" >&2
  exit 2
fi
exec {bin} merge "${{shards[@]}}" --out {out} --force
"#,
        n = o.shards,
        name = c.name,
        version = TOOL_VERSION,
        job = job_name(&c.name),
        common = common_sbatch(&one)?,
        shards = q(&out.join("shards")),
        shards_shown = out.join("shards").display(),
        bin = q(bin),
        out = q(out),
    ))
}

/// A job name from a campaign name: letters, digits, `_`, `-`, `.`.
fn job_name(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "_-.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .take(40)
        .collect();
    if s.is_empty() { "campaign".into() } else { s }
}

/// Writes `DIR/slurm/campaign.sbatch` and `DIR/slurm/merge.sbatch` for the campaign in
/// `campaign_file` (text `text`, parsed `c`), run by the binary `bin`.
pub fn write_scripts(
    bin: &Path,
    campaign_file: &Path,
    text: &str,
    c: &Campaign,
    out: &Path,
    o: &SlurmOptions,
) -> Result<Scripts, RunError> {
    o.check().map_err(|e| input(e.to_string()))?;
    let bin = absolute(bin)?;
    let campaign = absolute(campaign_file)?;
    let out = absolute(out)?;
    if out.is_file() {
        return Err(input(format!(
            "--out {}: is a file; --out names a directory",
            out.display()
        )));
    }
    let sha = sha256_hex(text.as_bytes());
    let array = array_script(&bin, &campaign, &sha, c, &out, o)?;
    let merge = merge_script(&bin, c, &out, o)?;
    let dir = out.join("slurm");
    let logs = dir.join("logs");
    // Slurm does not create the directories of --output: they must exist at submission.
    std::fs::create_dir_all(&logs).map_err(io_err(&logs))?;
    let shards = out.join("shards");
    std::fs::create_dir_all(&shards).map_err(io_err(&shards))?;
    let paths = Scripts {
        array: dir.join("campaign.sbatch"),
        merge: dir.join("merge.sbatch"),
        logs,
    };
    for (p, body) in [(&paths.array, array), (&paths.merge, merge)] {
        std::fs::write(p, body).map_err(io_err(p))?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(p, std::fs::Permissions::from_mode(0o755))
                .map_err(io_err(p))?;
        }
    }
    Ok(paths)
}

/// Runs `sbatch --parsable ARGS SCRIPT` and returns the job id.
fn sbatch(sbatch: &str, args: &[String], script: &Path) -> Result<u64, RunError> {
    let out = Command::new(sbatch)
        .arg("--parsable")
        .args(args)
        .arg(script)
        .output()
        .map_err(|e| {
            let hint = if e.kind() == std::io::ErrorKind::NotFound {
                " (is Slurm's sbatch on PATH? this must run where jobs are submitted)"
            } else {
                ""
            };
            RunError::Io {
                path: format!("{sbatch}{hint}"),
                source: e,
            }
        })?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    if !out.status.success() {
        return Err(RunError::Io {
            path: format!("{sbatch} {} {}", args.join(" "), script.display()),
            source: std::io::Error::other(format!("{}: {}", out.status, stderr.trim())),
        });
    }
    parse_job_id(&stdout).map_err(|e| RunError::Io {
        path: sbatch.to_string(),
        source: std::io::Error::other(e),
    })
}

/// Submits the array (all its tasks, or the `tasks` list for a resubmission, with the
/// `--max-concurrent` throttle of `o`) and a merge job that runs after every submitted
/// task has ended, whatever its state.
pub fn submit(
    scripts: &Scripts,
    o: &SlurmOptions,
    tasks: Option<&str>,
    sbatch_program: &str,
) -> Result<Submitted, RunError> {
    let shards = o.shards;
    let tasks = match tasks {
        Some(t) => parse_tasks(t, shards).map_err(input)?,
        None => format!("1-{shards}"),
    };
    let array_job = sbatch(
        sbatch_program,
        &[format!("--array={}", o.array_spec(&tasks))],
        &scripts.array,
    )?;
    let merge_job = sbatch(
        sbatch_program,
        &[format!("--dependency=afterany:{array_job}")],
        &scripts.merge,
    )?;
    Ok(Submitted {
        array_job,
        merge_job,
        tasks,
    })
}

/// The `sbatch` to call: `$ADCS_MC_SBATCH` if set, else `sbatch` from PATH.
pub fn sbatch_program() -> String {
    std::env::var("ADCS_MC_SBATCH")
        .ok()
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "sbatch".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn job_ids_from_sbatch_output() {
        assert_eq!(parse_job_id("123\n"), Ok(123));
        assert_eq!(parse_job_id("4567;cluster\n"), Ok(4567));
        assert_eq!(parse_job_id("Submitted batch job 89\n"), Ok(89));
        assert_eq!(parse_job_id("sbatch: warning: something\n12\n"), Ok(12));
        assert!(parse_job_id("").is_err());
        assert!(parse_job_id("sbatch: error: Batch job submission failed\n").is_err());
    }

    #[test]
    fn task_lists() {
        assert_eq!(parse_tasks("3", 4).as_deref(), Ok("3"));
        assert_eq!(parse_tasks("4,1,2", 4).as_deref(), Ok("1-2,4"));
        assert_eq!(parse_tasks("2-3, 3-5,7", 8).as_deref(), Ok("2-5,7"));
        for bad in ["0", "5", "2-1", "a", "1-", ""] {
            assert!(parse_tasks(bad, 4).is_err(), "{bad}");
        }
    }

    #[test]
    fn durations_in_sbatch_formats_and_with_units() {
        for (s, secs) in [
            ("30", 1800),
            ("30:15", 1815),
            ("2:00:00", 7200),
            ("0:30:00", 1800),
            ("1-12", 129_600),
            ("1-0:30", 88_200),
            ("2-01:02:03", 176_523),
            ("90s", 90),
            ("90m", 5400),
            ("4h", 14_400),
            ("1.5d", 129_600),
        ] {
            assert_eq!(parse_duration(s), Ok(secs), "{s}");
        }
        for bad in [
            "", "0", "0h", "1 day", "4 h", "x", "1:2:3:4", "-5", "1-", "h", "1e400h", "nanh",
        ] {
            assert!(parse_duration(bad).is_err(), "{bad:?}");
        }
        assert_eq!(sbatch_time(1800), "0:30:00");
        assert_eq!(sbatch_time(14_400), "4:00:00");
        assert_eq!(sbatch_time(176_523), "2-01:02:03");
        assert_eq!(duration_words(14_400), "4 h");
        assert_eq!(duration_words(90_061), "1 d 1 h 1 min 1 s");
    }

    #[test]
    fn option_values_are_checked_and_each_error_names_its_flag() {
        let ok = SlurmOptions {
            partition: Some("batch".into()),
            account: Some("proj-123".into()),
            qos: Some("normal".into()),
            mem: Some("4g".into()),
            time: Some("90m".into()),
            max_concurrent: Some(4),
            sbatch_args: vec!["--constraint=avx2".into(), "--mail-type=FAIL".into()],
            ..SlurmOptions::new(8)
        };
        assert_eq!(ok.check(), Ok(()));
        assert_eq!(
            ok.header_lines().unwrap(),
            [
                "--partition=batch",
                "--account=proj-123",
                "--qos=normal",
                "--mem=4G",
                "--time=1:30:00",
                "--constraint=avx2",
                "--mail-type=FAIL"
            ]
        );
        assert_eq!(ok.array_spec("1-8"), "1-8%4");
        assert_eq!(SlurmOptions::new(8).array_spec("2,5-7"), "2,5-7");
        let bad = |o: SlurmOptions, flag: &str| {
            let e = o.check().expect_err(flag).to_string();
            assert!(e.starts_with(flag), "{flag}: {e}");
        };
        bad(SlurmOptions::new(0), "--shards 0");
        bad(
            SlurmOptions {
                cpus_per_task: 0,
                ..SlurmOptions::new(2)
            },
            "--cpus-per-task 0",
        );
        bad(
            SlurmOptions {
                max_concurrent: Some(0),
                ..SlurmOptions::new(2)
            },
            "--max-concurrent 0",
        );
        for p in ["a b", "", "x#y", "a'b"] {
            bad(
                SlurmOptions {
                    partition: Some(p.into()),
                    ..SlurmOptions::new(2)
                },
                "--partition",
            );
        }
        bad(
            SlurmOptions {
                account: Some("a b".into()),
                ..SlurmOptions::new(2)
            },
            "--account",
        );
        bad(
            SlurmOptions {
                qos: Some("=".into()),
                ..SlurmOptions::new(2)
            },
            "--qos",
        );
        for m in ["4 GB", "4GB", "G", "-1", "1.5G", ""] {
            bad(
                SlurmOptions {
                    mem: Some(m.into()),
                    ..SlurmOptions::new(2)
                },
                "--mem",
            );
        }
        bad(
            SlurmOptions {
                time: Some("1 day".into()),
                ..SlurmOptions::new(2)
            },
            "--time",
        );
        for a in [
            "constraint=avx2",
            "--array=1-3",
            "-a",
            "--output=/tmp/x",
            "--mem=4G",
            "-p=batch",
            "--time=1:00:00",
            "--comment=a b",
            "--",
        ] {
            bad(
                SlurmOptions {
                    sbatch_args: vec![a.into()],
                    ..SlurmOptions::new(2)
                },
                "--sbatch-arg",
            );
        }
    }

    #[test]
    fn quoting() {
        assert_eq!(shell_quote("/a/b-c_d.json"), "/a/b-c_d.json");
        assert_eq!(shell_quote("/a b/it's"), r"'/a b/it'\''s'");
        assert_eq!(shell_quote(""), "''");
        assert!(sbatch_path(Path::new("/x y"), "--out").is_err());
        assert_eq!(
            sbatch_path(Path::new("/x/100%"), "--out").unwrap(),
            "/x/100%%"
        );
        assert!(sbatch_word("batch", "partition").is_ok());
        assert!(sbatch_word("a b", "partition").is_err());
        assert_eq!(job_name("ci gate/1"), "ci_gate_1");
    }
}
