//! `adcs-mc`: the thin command-line binary. Parses arguments, calls the library, prints,
//! and maps failures to exit codes: 0 success, 1 a runtime failure (I/O), 2 bad input,
//! 3 a campaign whose requirement fails (so that CI can gate on it).

use adcs_mc::campaign::runner::{self, RunError, RunOptions, Shard};
use adcs_mc::campaign::slurm;
use adcs_mc::campaign::spec::Campaign;
use adcs_mc::cli::{InputError, SimOverrides, build_scenario, parse_axis};
use adcs_mc::env::igrf::{self, IgrfGeneration};
use adcs_mc::env::time::Epoch;
use adcs_mc::report::{self, PlotError};
use adcs_mc::sim::parquet::write_trajectory;
use adcs_mc::sim::record::{Trajectory, outcome_json};
use adcs_mc::sim::simulator::Simulator;
use clap::{Args, Parser, Subcommand, ValueEnum};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};

#[derive(Parser)]
#[command(name = "adcs-mc", version = concat!(env!("CARGO_PKG_VERSION"), " (build ", env!("ADCS_MC_BUILD_ID"), ")"), about = "CubeSat attitude control simulator and Monte Carlo robustness campaigns")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, ValueEnum)]
enum ModeArg {
    Detumble,
    Track,
    Mission,
}

#[derive(Clone, Copy, ValueEnum)]
enum FieldModelArg {
    Igrf14,
    Igrf13,
    Dipole,
}

#[derive(Clone, Copy, ValueEnum)]
enum FormatArg {
    Png,
    Svg,
    Both,
}

impl From<FormatArg> for report::Format {
    fn from(f: FormatArg) -> Self {
        match f {
            FormatArg::Png => report::Format::Png,
            FormatArg::Svg => report::Format::Svg,
            FormatArg::Both => report::Format::Both,
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Run one scenario (the built-in reference by default); prints the run outcome as JSON.
    Sim(SimArgs),
    /// Draw the figures of one run's time history (from `sim --out`); prints the files written.
    Plot(PlotArgs),
    /// Write the robustness report of a campaign output directory into DIR/report/ (figures,
    /// index.md, self-contained index.html); prints the files written.
    Report(ReportArgs),
    /// Print the resolved scenario (defaults, file and overrides) as JSON.
    Scenario(ScenarioArgs),
    /// Geomagnetic field at a geodetic (WGS-84) point, in nT (north, east, down, total).
    Field(FieldArgs),
    /// Run a Monte Carlo campaign (campaigns/*.json) into an output directory.
    Run(RunArgs),
    /// Find the rate where P(pass) = R adaptively: batches of runs placed where they most
    /// narrow the estimate, until its lower confidence bound is within --tolerance of it;
    /// prints the answer as JSON (also DIR/search.json).
    Search(SearchArgs),
    /// Check a campaign file and print what it would run.
    Validate(ValidateArgs),
    /// Re-run one case of a finished campaign with its full time history.
    Rerun(RerunArgs),
    /// Write (and with --submit, submit) a Slurm job array of N shards and its merge job.
    ///
    /// Task K runs `adcs-mc run CAMPAIGN --shard K/N --out DIR/shards/K --resume`; the
    /// merge job runs `adcs-mc merge DIR/shards/* --out DIR` when every task has ended.
    /// The scripts are DIR/slurm/campaign.sbatch and DIR/slurm/merge.sbatch.
    Slurm(SlurmArgs),
    /// Merge the output directories of the shards of one campaign.
    Merge(MergeArgs),
    /// The runs a grid point needs to demonstrate a pass rate of R at confidence C with at
    /// most K failures (exact binomial); prints JSON.
    Plan(PlanArgs),
}

// The arguments of `adcs-mc sim`.
#[derive(Args)]
struct SimArgs {
    /// Scenario file (JSON); fields not given take the reference values.
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Initial tumble rate, deg/s.
    #[arg(long, allow_negative_numbers = true)]
    rate_deg_s: Option<f64>,
    /// Initial tumble axis in the body frame, "x,y,z".
    #[arg(long, value_parser = parse_axis, allow_negative_numbers = true)]
    axis: Option<[f64; 3]>,
    /// Turn every sensor noise source off.
    #[arg(long)]
    no_noise: bool,
    /// Duration in orbital periods.
    #[arg(long, allow_negative_numbers = true)]
    orbits: Option<f64>,
    /// Detumble only, Sun tracking only, or detumble then track.
    #[arg(long, value_enum)]
    mode: Option<ModeArg>,
    /// Time-history sample interval, s (a multiple of the step).
    #[arg(long, allow_negative_numbers = true)]
    sample_s: Option<f64>,
    /// Seed of the run's random streams.
    #[arg(long)]
    seed: Option<u64>,
    /// Override any scenario field: --set control.detumble.gain_Nms=2e-4 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Write the time history here (Parquet).
    #[arg(long)]
    out: Option<PathBuf>,
}

// The arguments of `adcs-mc plot`.
#[derive(Args)]
struct PlotArgs {
    /// Time history (Parquet) written by `sim --out`.
    traj: PathBuf,
    /// Output directory (created if needed).
    #[arg(long)]
    out: PathBuf,
    #[arg(long, value_enum, default_value = "png")]
    format: FormatArg,
    /// Scenario file of the run, for its limits and criteria (default: the scenario the
    /// history carries; the reference scenario's for a history written without one).
    #[arg(long)]
    scenario: Option<PathBuf>,
    /// Scenario overrides of the run, as for `sim`, applied to that scenario (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Figure width, px.
    #[arg(long, default_value_t = report::DEFAULT_WIDTH)]
    width: u32,
    /// Figure height, px.
    #[arg(long, default_value_t = report::DEFAULT_HEIGHT)]
    height: u32,
}

// The arguments of `adcs-mc report`.
#[derive(Args)]
struct ReportArgs {
    /// Campaign output directory (with manifest.json, runs.parquet, summary.parquet).
    dir: PathBuf,
    /// Output directory (default: DIR/report).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Figure format(s); PNGs are always written, for the HTML index.
    #[arg(long, value_enum, default_value = "png")]
    format: FormatArg,
}

// The arguments of `adcs-mc scenario`.
#[derive(Args)]
struct ScenarioArgs {
    #[arg(long)]
    scenario: Option<PathBuf>,
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
}

// The arguments of `adcs-mc field`.
#[derive(Args)]
struct FieldArgs {
    /// UTC date, ISO 8601 (e.g. 2025-03-20T09:01:00Z or 2025-03-20).
    #[arg(long)]
    date: String,
    #[arg(long, allow_negative_numbers = true)]
    lat_deg: f64,
    #[arg(long, allow_negative_numbers = true)]
    lon_deg: f64,
    #[arg(long, allow_negative_numbers = true)]
    alt_km: f64,
    #[arg(long, value_enum, default_value = "igrf14")]
    model: FieldModelArg,
}

// The arguments of `adcs-mc run`.
#[derive(Args)]
struct RunArgs {
    /// Campaign file.
    campaign: PathBuf,
    /// Output directory (runs.parquet, summary.parquet, robustness.md, manifest.json).
    #[arg(long)]
    out: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Continue an interrupted campaign in --out, skipping finished chunks.
    #[arg(long, conflicts_with = "force")]
    resume: bool,
    /// Replace the results of a previous campaign in --out.
    #[arg(long)]
    force: bool,
    /// Run only the K-th of N disjoint slices of the runs, "K/N" (1 <= K <= N).
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
}

// The arguments of `adcs-mc search`.
#[derive(Args)]
struct SearchArgs {
    /// Campaign file (its dispersions apply to every run; its grid may sweep only --field).
    campaign: PathBuf,
    /// Output directory (as `run`'s, plus search.json).
    #[arg(long)]
    out: PathBuf,
    /// R: the pass probability whose rate is sought, in (0, 1).
    #[arg(long, allow_negative_numbers = true)]
    reliability: f64,
    /// C of the one-sided lower bound (default: the campaign's `confidence`, 0.95).
    #[arg(long, allow_negative_numbers = true)]
    confidence: Option<f64>,
    /// The swept scenario field.
    #[arg(long, default_value = adcs_mc::campaign::search::layout::DEFAULT_FIELD)]
    field: String,
    /// Lowest rate (default: the lowest value of the campaign's grid on --field).
    #[arg(long, allow_negative_numbers = true)]
    from: Option<f64>,
    /// Highest rate (default: the highest value of the campaign's grid on --field).
    #[arg(long, allow_negative_numbers = true)]
    to: Option<f64>,
    /// Most runs (whole batches of 16).
    #[arg(long, default_value_t = adcs_mc::campaign::search::layout::DEFAULT_BUDGET)]
    budget: u64,
    /// Stop when estimate - lower bound <= this, in the field's unit.
    #[arg(long, default_value_t = adcs_mc::campaign::search::layout::DEFAULT_TOLERANCE, allow_negative_numbers = true)]
    tolerance: f64,
    /// Worker threads (default: all cores); the answer does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Continue an interrupted search in --out.
    #[arg(long, conflicts_with = "force")]
    resume: bool,
    /// Replace the results of a previous campaign or search in --out.
    #[arg(long)]
    force: bool,
}

// The arguments of `adcs-mc validate`.
#[derive(Args)]
struct ValidateArgs {
    /// Campaign file.
    campaign: PathBuf,
}

// The arguments of `adcs-mc rerun`.
#[derive(Args)]
struct RerunArgs {
    /// The campaign's output directory.
    dir: PathBuf,
    /// run_id from runs.parquet.
    run_id: u64,
    /// Where to write the time history (Parquet).
    #[arg(long)]
    out: PathBuf,
}

// The arguments of `adcs-mc slurm`.
#[derive(Args)]
struct SlurmArgs {
    /// Campaign file.
    campaign: PathBuf,
    /// Output directory: shards in DIR/shards/K, merged results in DIR.
    #[arg(long)]
    out: PathBuf,
    /// Number of shards (array tasks).
    #[arg(long)]
    shards: u64,
    /// Slurm partition (default: the cluster's default partition).
    #[arg(long)]
    partition: Option<String>,
    /// Time limit of each task, as sbatch takes it (e.g. 2:00:00).
    #[arg(long)]
    time: Option<String>,
    /// CPUs per task; each task runs with as many threads.
    #[arg(long, default_value_t = 1)]
    cpus_per_task: u32,
    /// Submit the array and the merge job with sbatch and print their job ids.
    #[arg(long)]
    submit: bool,
    /// With --submit: only these tasks, e.g. "3" or "2,5-7" (resubmitting failed
    /// tasks; each resumes its shard), and a new merge job after them.
    #[arg(long, value_name = "LIST", requires = "submit")]
    tasks: Option<String>,
}

// The arguments of `adcs-mc merge`.
#[derive(Args)]
struct MergeArgs {
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    #[arg(long)]
    out: PathBuf,
    /// Replace the results in a non-empty --out.
    #[arg(long)]
    force: bool,
}

// The arguments of `adcs-mc plan`.
#[derive(Args)]
struct PlanArgs {
    /// The pass rate to demonstrate, in (0, 1), e.g. 0.99.
    #[arg(long, allow_negative_numbers = true)]
    reliability: f64,
    /// The confidence of the demonstration, in (0, 1).
    #[arg(long, default_value_t = 0.95, allow_negative_numbers = true)]
    confidence: f64,
    /// The failures the campaign may show and still demonstrate it.
    #[arg(long, default_value_t = 0)]
    failures: u64,
}

fn run_error(e: RunError) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(if e.is_input() { 2 } else { 1 })
}

/// A path as a shell word.
fn shell_word(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "_./-=:,+@%".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// The command that continues this campaign.
fn resume_command(campaign: &Path, out: &Path, shard: Option<&str>) -> String {
    let mut c = format!(
        "adcs-mc run {} --out {} --resume",
        shell_word(&campaign.display().to_string()),
        shell_word(&out.display().to_string())
    );
    if let Some(s) = shard {
        c.push_str(&format!(" --shard {}", shell_word(s)));
    }
    c
}

/// SIGINT and SIGTERM: the first sets `flag` to the signal number (the runner then
/// takes no new run, finishes the runs in flight and writes every chunk they complete);
/// a second one exits at once (finished chunks are on disk either way).
fn install_interrupt_handler(resume: String) -> Arc<AtomicUsize> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    use std::io::Write;
    let flag = Arc::new(AtomicUsize::new(0));
    let f = flag.clone();
    match signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) {
        Ok(mut signals) => {
            std::thread::spawn(move || {
                for sig in signals.forever() {
                    let mut err = std::io::stderr();
                    if f.load(Ordering::SeqCst) == 0 {
                        f.store(sig as usize, Ordering::SeqCst);
                        let _ = writeln!(
                            err,
                            "\n{}: stopping after the runs in flight; finished chunks are kept (press Ctrl-C again to stop at once)",
                            if sig == SIGINT {
                                "interrupted"
                            } else {
                                "terminated"
                            }
                        );
                    } else {
                        let _ = writeln!(
                            err,
                            "stopped at once; the finished chunks are kept; continue with:\n  {resume}"
                        );
                        std::process::exit(128 + sig);
                    }
                }
            });
        }
        Err(e) => eprintln!(
            "warning: no clean stop on Ctrl-C ({e}); finished chunks are kept all the same"
        ),
    }
    flag
}

/// Reports a campaign that stopped before its end and maps it to the exit code: 128 +
/// the signal for a signal (130 for Ctrl-C), 1 for an I/O failure.
fn incomplete_error(e: RunError, out: &Path, resume: &str) -> ExitCode {
    let RunError::Incomplete {
        cause,
        saved_runs,
        total_runs,
        saved_chunks,
        total_chunks,
    } = &e
    else {
        return run_error(e);
    };
    eprintln!("error: {cause}");
    let code = match cause.signal() {
        Some(sig) => ExitCode::from((128 + sig).clamp(0, 255) as u8),
        None => ExitCode::from(1),
    };
    if *saved_chunks == 0 && !out.join("manifest.json").exists() {
        return code; // nothing was started
    }
    let when = if cause.signal().is_some() {
        ""
    } else {
        " once the problem is fixed,"
    };
    eprintln!(
        "{saved_chunks} of {total_chunks} chunks ({saved_runs} of {total_runs} runs) are finished and kept in {};{when} continue with:\n  {resume}",
        out.display()
    );
    code
}

fn load_campaign(path: &Path) -> Result<(Campaign, String), ExitCode> {
    let (c, text) =
        Campaign::from_file(path).map_err(|e| input_error(format!("{}: {e}", path.display())))?;
    for w in c.base_scenario.warnings() {
        eprintln!("warning: {}: base: {w}", path.display());
    }
    Ok((c, text))
}

/// Prints the outcome of a campaign and maps its requirement to the exit code.
fn report(f: &runner::Finished, out: &Path) -> ExitCode {
    println!("{}", f.robustness_md.trim_end());
    println!();
    println!("results in {}", out.display());
    for w in &f.fit_warnings {
        eprintln!("warning: {w}");
    }
    if let Some(e) = f.every_run_errored() {
        eprintln!("error: {e}");
        return ExitCode::from(e.exit_code());
    }
    match &f.verdict {
        Some(v) if !v.passed => {
            match &v.sequential {
                Some(q) => eprintln!(
                    "requirement FAILED: the sequential test decided \"{}\" after {} runs ({} failed)",
                    q.decision.name(),
                    q.runs,
                    q.runs - q.passes
                ),
                None => eprintln!("requirement FAILED at grid point(s) {:?}", v.failing_points),
            }
            ExitCode::from(3)
        }
        _ => ExitCode::SUCCESS,
    }
}

/// What `validate` prints after the description: a dry draw of up to 200 runs (no
/// simulation), to catch dispersions that produce invalid scenarios.
fn dry_draw(c: Campaign) -> String {
    let plan = runner::Plan::new(c);
    let total = plan.campaign.total_runs();
    let n = total.min(200);
    let mut bad = 0;
    let mut first = None;
    for k in 0..n {
        let run = k * total / n;
        let b = plan.build_run(run);
        let err = match b.scenario {
            Err(e) => Some(e),
            Ok(s) => s.validate().err().map(|e| e.to_string()),
        };
        if let Some(e) = err {
            bad += 1;
            first.get_or_insert((run, e));
        }
    }
    match first {
        None => format!("dry draw of {n} runs: every dispersed scenario is valid"),
        Some((run, e)) => format!(
            "warning: dry draw of {n} runs: {bad} have invalid dispersed parameters and would be recorded as errors (first: run {run}: {e})"
        ),
    }
}

fn input_error(e: impl std::fmt::Display) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(2)
}

/// Exit code of a plotting failure: 2 for input that is not what the command reads, 1
/// for I/O and drawing failures.
fn plot_error(e: PlotError) -> ExitCode {
    if e.is_input() {
        input_error(e)
    } else {
        eprintln!("error: {e}");
        ExitCode::from(1)
    }
}

fn main() -> ExitCode {
    match Cli::parse().command {
        Command::Sim(a) => sim_command(a),
        Command::Plot(a) => plot_command(a),
        Command::Report(a) => report_command(a),
        Command::Scenario(a) => scenario_command(a),
        Command::Field(a) => field_command(a),
        Command::Validate(a) => validate_command(a),
        Command::Run(a) => run_command(a),
        Command::Search(a) => search_command(a),
        Command::Slurm(a) => slurm_command(a),
        Command::Merge(a) => merge_command(a),
        Command::Rerun(a) => rerun_command(a),
        Command::Plan(a) => plan_command(a),
    }
}

/// `adcs-mc sim`.
fn sim_command(
    SimArgs {
        scenario,
        rate_deg_s,
        axis,
        no_noise,
        orbits,
        mode,
        sample_s,
        seed,
        sets,
        out,
    }: SimArgs,
) -> ExitCode {
    let o = SimOverrides {
        rate_deg_s,
        axis,
        no_noise,
        orbits,
        mode: mode.map(|m| match m {
            ModeArg::Detumble => adcs_mc::sim::scenario::MissionMode::Detumble,
            ModeArg::Track => adcs_mc::sim::scenario::MissionMode::Track,
            ModeArg::Mission => adcs_mc::sim::scenario::MissionMode::Mission,
        }),
        sample_s,
        seed,
        sets,
    };
    let s = match build_scenario(scenario.as_deref(), &o) {
        Ok(s) => s,
        Err(e) => return input_error(e),
    };
    for w in s.warnings() {
        eprintln!("warning: {w}");
    }
    let sim = match Simulator::new(&s) {
        Ok(sim) => sim,
        Err(e) => return input_error(e),
    };
    let start = std::time::Instant::now();
    let outcome = match &out {
        Some(path) => {
            let mut tr = Trajectory::with_capacity(sim.sample_count());
            let outcome = sim.run(Some(&mut tr));
            if let Err(e) = write_trajectory(&tr, &s, path) {
                eprintln!("error: writing the time history: {e}");
                return ExitCode::from(1);
            }
            outcome
        }
        None => sim.run(None),
    };
    let mut j = outcome_json(&outcome);
    j["scenario"] = serde_json::Value::String(s.name.clone());
    j["detumble_gain_Nms"] = serde_json::json!(sim.detumble_gain);
    j["wall_time_s"] = serde_json::json!(start.elapsed().as_secs_f64());
    println!("{}", serde_json::to_string_pretty(&j).expect("json"));
    ExitCode::SUCCESS
}

/// `adcs-mc plot`.
fn plot_command(
    PlotArgs {
        traj,
        out,
        format,
        scenario,
        sets,
        width,
        height,
    }: PlotArgs,
) -> ExitCode {
    let o = SimOverrides {
        sets,
        ..Default::default()
    };
    let history = match report::read_history(&traj) {
        Ok(h) => h,
        Err(e) => return plot_error(e),
    };
    // The run's own scenario (history metadata) unless a file is named.
    let (s, limits_from) = match (&scenario, &history.scenario) {
        (None, Some(own)) => match report::trajectory::with_overrides(own, &o.sets) {
            Ok(s) => {
                // Said as before for the reference run itself.
                let from = if s == adcs_mc::sim::scenario::Scenario::default() {
                    "limits of the reference scenario"
                } else {
                    "limits of the scenario stored in the history"
                };
                (s, from.to_string())
            }
            Err(e) => return input_error(e),
        },
        _ => {
            if scenario.is_none() {
                eprintln!(
                    "note: {} carries no scenario (written before histories did); drawing the reference scenario's limits",
                    traj.display()
                );
            }
            match build_scenario(scenario.as_deref(), &o) {
                Ok(s) => (
                    s,
                    match &scenario {
                        Some(p) => format!("limits of {}", p.display()),
                        None => "limits of the reference scenario".to_string(),
                    },
                ),
                Err(e) => return input_error(e),
            }
        }
    };
    let label = traj
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let opts = report::PlotOptions {
        format: format.into(),
        width,
        height,
        subtitle: Some(format!("{label} · {limits_from}")),
    };
    let result = report::plot_trajectory(
        &history.frame,
        &report::Limits::from_scenario(&s),
        &out,
        &opts,
    );
    match result {
        Ok(files) => {
            for f in files {
                println!("{}", f.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => plot_error(e),
    }
}

/// `adcs-mc report`.
fn report_command(ReportArgs { dir, out, format }: ReportArgs) -> ExitCode {
    let opts = report::ReportOptions {
        format: format.into(),
        ..Default::default()
    };
    match report::write_report(&dir, out.as_deref(), &opts) {
        Ok(files) => {
            for f in files {
                println!("{}", f.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => plot_error(e),
    }
}

/// `adcs-mc scenario`.
fn scenario_command(ScenarioArgs { scenario, sets }: ScenarioArgs) -> ExitCode {
    let o = SimOverrides {
        sets,
        ..Default::default()
    };
    match build_scenario(scenario.as_deref(), &o) {
        Ok(s) => {
            println!("{}", serde_json::to_string_pretty(&s).expect("json"));
            ExitCode::SUCCESS
        }
        Err(e) => input_error(e),
    }
}

/// `adcs-mc field`.
fn field_command(
    FieldArgs {
        date,
        lat_deg,
        lon_deg,
        alt_km,
        model,
    }: FieldArgs,
) -> ExitCode {
    let epoch = match Epoch::parse_iso8601(&date) {
        Ok(e) => e,
        Err(e) => return input_error(InputError::Argument(format!("--date: {e}"))),
    };
    let year = epoch.decimal_year();
    let result = match model {
        FieldModelArg::Igrf14 => {
            igrf::field_ned_geodetic(IgrfGeneration::Igrf14, year, lat_deg, lon_deg, alt_km)
        }
        FieldModelArg::Igrf13 => {
            igrf::field_ned_geodetic(IgrfGeneration::Igrf13, year, lat_deg, lon_deg, alt_km)
        }
        FieldModelArg::Dipole => igrf::dipole_ned_geodetic(year, lat_deg, lon_deg, alt_km),
    };
    match result {
        Ok(n) => {
            let j = serde_json::json!({
                "north_nT": n.north_nt, "east_nT": n.east_nt, "down_nT": n.down_nt, "total_nT": n.total_nt,
            });
            println!("{j}");
            ExitCode::SUCCESS
        }
        Err(e) => input_error(e),
    }
}

/// `adcs-mc validate`.
fn validate_command(ValidateArgs { campaign }: ValidateArgs) -> ExitCode {
    let (c, _) = match load_campaign(&campaign) {
        Ok(c) => c,
        Err(code) => return code,
    };
    print!("{}", c.describe());
    println!("{}", dry_draw(c));
    println!("{}: ok", campaign.display());
    ExitCode::SUCCESS
}

/// `adcs-mc run`.
fn run_command(
    RunArgs {
        campaign,
        out,
        threads,
        resume,
        force,
        shard,
    }: RunArgs,
) -> ExitCode {
    let shard_text = shard.clone();
    let shard = match shard.as_deref().map(Shard::parse).transpose() {
        Ok(s) => s,
        Err(e) => return input_error(e),
    };
    let (c, text) = match load_campaign(&campaign) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let resume_cmd = resume_command(&campaign, &out, shard_text.as_deref());
    let opts = RunOptions {
        threads,
        resume,
        force,
        shard,
        progress: std::io::stderr().is_terminal(),
        interrupt: Some(install_interrupt_handler(resume_cmd.clone())),
        // The test hook ADCS_MC_TEST_PANIC_RUN is read by the runner (feature
        // `test-hooks`).
        ..Default::default()
    };
    match runner::run_campaign(c, &campaign.display().to_string(), &text, &out, &opts) {
        Ok(f) => report(&f, &out),
        Err(e) => incomplete_error(e, &out, &resume_cmd),
    }
}

/// `adcs-mc search`.
fn search_command(a: SearchArgs) -> ExitCode {
    use adcs_mc::campaign::search::layout::{Request, prepare};
    let (c, text) = match load_campaign(&a.campaign) {
        Ok(c) => c,
        Err(code) => return code,
    };
    let req = Request {
        field: Some(a.field.clone()),
        from: a.from,
        to: a.to,
        reliability: a.reliability,
        confidence: a.confidence,
        tolerance: Some(a.tolerance),
        budget: Some(a.budget),
    };
    let (c, settings) = match prepare(c, &req) {
        Ok(x) => x,
        Err(e) => return input_error(format!("{}: {e}", a.campaign.display())),
    };
    let mut resume_cmd = format!(
        "adcs-mc search {} --out {} --reliability {} --field {} --budget {} --tolerance {} --from {} --to {}",
        shell_word(&a.campaign.display().to_string()),
        shell_word(&a.out.display().to_string()),
        settings.reliability,
        shell_word(&a.field),
        settings.budget,
        settings.tolerance,
        c.grid[0]
            .values
            .first()
            .map_or(String::new(), |v| v.to_string()),
        c.grid[0]
            .values
            .last()
            .map_or(String::new(), |v| v.to_string()),
    );
    if let Some(conf) = a.confidence {
        resume_cmd.push_str(&format!(" --confidence {conf}"));
    }
    resume_cmd.push_str(" --resume");
    let opts = RunOptions {
        threads: a.threads,
        resume: a.resume,
        force: a.force,
        shard: None,
        progress: std::io::stderr().is_terminal(),
        interrupt: Some(install_interrupt_handler(resume_cmd.clone())),
        ..Default::default()
    };
    match runner::search_campaign(
        c,
        &settings,
        &a.campaign.display().to_string(),
        &text,
        &a.out,
        &opts,
    ) {
        Ok(s) => {
            let mut shown = s.json.clone();
            if let Some(o) = shown.as_object_mut() {
                o.remove("history");
            }
            println!("{}", serde_json::to_string_pretty(&shown).expect("json"));
            for w in &s.answer.warnings {
                eprintln!("warning: {w}");
            }
            eprintln!("{}", s.answer.sentence());
            eprintln!("results in {}", a.out.display());
            match s.finished.every_run_errored() {
                Some(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(e.exit_code())
                }
                None => ExitCode::SUCCESS,
            }
        }
        Err(e) => incomplete_error(e, &a.out, &resume_cmd),
    }
}

/// `adcs-mc slurm`.
fn slurm_command(
    SlurmArgs {
        campaign,
        out,
        shards,
        partition,
        time,
        cpus_per_task,
        submit,
        tasks,
    }: SlurmArgs,
) -> ExitCode {
    let (c, text) = match load_campaign(&campaign) {
        Ok(c) => c,
        Err(code) => return code,
    };
    if c.requirement
        .as_ref()
        .is_some_and(|r| r.sequential.is_some())
    {
        return input_error(format!(
            "{}: requirement.statistic \"sequential\" decides on the runs in order and cannot be split into shards; use `adcs-mc run`",
            campaign.display()
        ));
    }
    let bin = match std::env::current_exe() {
        Ok(b) => b,
        Err(e) => {
            eprintln!("error: cannot tell where this adcs-mc binary is: {e}");
            return ExitCode::from(1);
        }
    };
    let opts = slurm::SlurmOptions {
        shards,
        partition,
        time,
        cpus_per_task,
    };
    let scripts = match slurm::write_scripts(&bin, &campaign, &text, &c, &out, &opts) {
        Ok(s) => s,
        Err(e) => return run_error(e),
    };
    if shards > c.total_runs() {
        eprintln!(
            "note: {shards} shards of {} runs: {} task(s) will have no run to do",
            c.total_runs(),
            shards - c.total_runs()
        );
    }
    println!("wrote {}", scripts.array.display());
    println!("wrote {}", scripts.merge.display());
    if !submit {
        println!(
            "submit with: adcs-mc slurm {} --out {} --shards {shards} --submit (same options)",
            campaign.display(),
            out.display()
        );
        println!(
            "or by hand:  A=$(sbatch --parsable {}) && sbatch --dependency=afterany:$A {}",
            scripts.array.display(),
            scripts.merge.display()
        );
        return ExitCode::SUCCESS;
    }
    match slurm::submit(&scripts, shards, tasks.as_deref(), &slurm::sbatch_program()) {
        Ok(j) => {
            println!("array job: {} (tasks {} of {shards})", j.array_job, j.tasks);
            println!("merge job: {} (after every task has ended)", j.merge_job);
            println!(
                "watch: squeue -j {},{}; logs in {}",
                j.array_job,
                j.merge_job,
                scripts.logs.display()
            );
            println!(
                "a failed task K: adcs-mc slurm {} --out {} --shards {shards} --submit --tasks K",
                campaign.display(),
                out.display()
            );
            ExitCode::SUCCESS
        }
        Err(e) => run_error(e),
    }
}

/// `adcs-mc merge`.
fn merge_command(MergeArgs { shards, out, force }: MergeArgs) -> ExitCode {
    match runner::merge(&shards, &out, force) {
        Ok(f) => report(&f, &out),
        Err(e) => run_error(e),
    }
}

/// `adcs-mc rerun`.
fn rerun_command(RerunArgs { dir, run_id, out }: RerunArgs) -> ExitCode {
    let r = match runner::rerun(&dir, run_id) {
        Ok(r) => r,
        Err(e) => return run_error(e),
    };
    if let Some(o) = &r.record.outcome {
        let mut j = outcome_json(o);
        j["run_id"] = serde_json::json!(run_id);
        println!("{}", serde_json::to_string_pretty(&j).expect("json"));
    } else {
        eprintln!("error: run {run_id} did not run: {}", r.record.reason);
        return ExitCode::from(1);
    }
    if let Err(e) = write_trajectory(
        &r.trajectory,
        r.scenario
            .as_ref()
            .expect("a run with an outcome has its scenario"),
        &out,
    ) {
        eprintln!("error: writing the time history: {e}");
        return ExitCode::from(1);
    }
    match r.comparison {
        Ok(None) => {
            eprintln!(
                "run {run_id}: outcome identical to the stored row, bit for bit; time history in {}",
                out.display()
            );
            ExitCode::SUCCESS
        }
        Ok(Some(diff)) => {
            eprintln!("error: run {run_id} does not reproduce the stored row: {diff}");
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("warning: {e}; time history written to {}", out.display());
            ExitCode::SUCCESS
        }
    }
}

/// `adcs-mc plan`.
fn plan_command(
    PlanArgs {
        reliability,
        confidence,
        failures,
    }: PlanArgs,
) -> ExitCode {
    use adcs_mc::stats::{binomial, percent};
    for (name, v) in [("--reliability", reliability), ("--confidence", confidence)] {
        if !(v > 0.0 && v < 1.0) {
            return input_error(format!(
                "{name} {v}: expected a probability strictly between 0 and 1"
            ));
        }
    }
    let runs = binomial::runs_needed(reliability, confidence, failures);
    if runs == u64::MAX {
        return input_error(format!(
            "--reliability {reliability} with {failures} failure(s): the runs needed do not fit in 64 bits"
        ));
    }
    let j = serde_json::json!({
        "runs": runs,
        "reliability": reliability,
        "confidence": confidence,
        "failures": failures,
        "method": "exact binomial (Clopper-Pearson one-sided lower bound)",
        "lower_bound": binomial::exact_lower_bound(runs - failures, runs, confidence),
    });
    println!("{}", serde_json::to_string_pretty(&j).expect("json"));
    eprintln!(
        "{runs} runs with at most {failures} failure(s) demonstrate a pass rate of at least {reliability} at {} confidence (one-sided exact binomial bound); {} runs with {failures} failure(s) would not",
        percent(confidence),
        runs - 1
    );
    ExitCode::SUCCESS
}
