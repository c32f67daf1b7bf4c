//! `adcs-mc plot`: the figures of one run's time history, from short simulations run
//! through the library (and once through the binary). Each file must exist, be a valid
//! PNG / SVG of the stated size, carry its axis labels and series names, and never be
//! empty, including when a quantity is NaN throughout.

use adcs_mc::report::style::Format;
use adcs_mc::report::trajectory::FIGURES;
use adcs_mc::report::{Limits, PlotError, PlotOptions, plot_trajectory, read_history};
use adcs_mc::scenario::{MissionMode, Scenario};
use adcs_mc::sim::parquet::{
    HISTORY_FORMAT, read_frame, read_history_metadata, trajectory_frame, write_frame_atomic,
    write_trajectory,
};
use adcs_mc::sim::record::{Trajectory, column_index};
use adcs_mc::sim::simulator::Simulator;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("adcs-mc-plots-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn simulate(s: &Scenario) -> Trajectory {
    let sim = Simulator::new(s).unwrap();
    let mut tr = Trajectory::with_capacity(sim.sample_count());
    sim.run(Some(&mut tr));
    tr
}

/// 600 s of the reference scenario (detumbling from 10 deg/s).
fn short_detumble(noise: bool) -> Scenario {
    let mut s = Scenario::default();
    s.simulation.duration_s = Some(600.0);
    s.sensors.noise = noise;
    s
}

/// Writes `tr` (a run of `s`) to Parquet, reads it back and plots it: the path the
/// command takes. The scenario must come back from the file's metadata as it went in.
fn plot(
    tr: &Trajectory,
    s: &Scenario,
    dir: &Path,
    limits: &Limits,
    opts: &PlotOptions,
) -> Vec<PathBuf> {
    let file = dir.join("traj.parquet");
    write_trajectory(tr, s, &file).unwrap();
    let h = read_history(&file).unwrap();
    assert_eq!(h.scenario.as_ref(), Some(s));
    plot_trajectory(&h.frame, limits, &dir.join("figures"), opts).unwrap()
}

/// Width and height from a PNG's signature and IHDR chunk.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert!(b.len() > 1000, "{}: {} bytes", path.display(), b.len());
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{}: not a PNG",
        path.display()
    );
    assert_eq!(&b[12..16], b"IHDR", "{}: no IHDR first", path.display());
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (be(16), be(20))
}

/// Share of pixels that are not white: a drawn figure has axes, text and data.
fn ink(path: &Path) -> f64 {
    let dec = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut r = dec.read_info().unwrap();
    let mut buf = vec![0; r.output_buffer_size()];
    let info = r.next_frame(&mut buf).unwrap();
    let ch = info.color_type.samples();
    let px = &buf[..info.buffer_size()];
    let n = px.len() / ch;
    let inked = px
        .chunks(ch)
        .filter(|p| p[..3].iter().any(|v| *v < 235))
        .count();
    inked as f64 / n as f64
}

/// The SVG's text, after checking its root element states `w` x `h`.
fn svg(path: &Path, w: u32, h: u32) -> String {
    let s = std::fs::read_to_string(path).unwrap();
    let head = format!("<svg width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\"");
    assert!(
        s.starts_with(&head),
        "{}: {}",
        path.display(),
        &s[..s.len().min(120)]
    );
    assert!(
        s.trim_end().ends_with("</svg>"),
        "{}: not closed",
        path.display()
    );
    s
}

fn by_name<'a>(files: &'a [PathBuf], stem: &str, ext: &str) -> &'a Path {
    files
        .iter()
        .find(|p| p.file_stem().unwrap() == stem && p.extension().unwrap() == ext)
        .unwrap_or_else(|| panic!("no {stem}.{ext} in {files:?}"))
}

fn assert_contains(text: &str, what: &[&str], file: &str) {
    for w in what {
        assert!(text.contains(w), "{file}: no \"{w}\"");
    }
}

/// Every figure of a noise-free detumbling run in both formats: the files, their sizes,
/// the labels and series names, and ink on every PNG.
#[test]
fn detumbling_run_without_noise_draws_every_figure() {
    let dir = tmp("detumble-quiet");
    let s = short_detumble(false);
    let tr = simulate(&s);
    let opts = PlotOptions {
        format: Format::Both,
        ..PlotOptions::default()
    };
    let files = plot(&tr, &s, &dir, &Limits::default(), &opts);
    assert_eq!(files.len(), 2 * FIGURES.len());
    for f in &files {
        assert!(f.is_file(), "{}", f.display());
    }
    for stem in FIGURES {
        let p = by_name(&files, stem, "png");
        assert_eq!(png_size(p), (1200, 700), "{stem}");
        assert!(ink(p) > 0.01, "{stem}: almost blank ({})", ink(p));
        svg(by_name(&files, stem, "svg"), 1200, 700);
    }
    let text = |stem: &str| svg(by_name(&files, stem, "svg"), 1200, 700);
    let time = "Time since start (s)";
    assert_contains(
        &text("angular_velocity"),
        &[
            time,
            "ω (deg/s)",
            "|ω| (deg/s)",
            "ω x true",
            "ω z measured",
            "|ω| true",
            "criterion 0.5 deg/s",
        ],
        "angular_velocity",
    );
    assert_contains(
        &text("magnetic_dipole"),
        &[
            time,
            "m x (A m²)",
            "m z (A m²)",
            "saturation ±0.31 A m²",
            "saturation ±0.34 A m²",
        ],
        "magnetic_dipole",
    );
    assert_contains(
        &text("control_torque"),
        &[time, "τ magnetorquer (µN m)", "τ x", "|τ|"],
        "control_torque",
    );
    assert_contains(
        &text("disturbance_torques"),
        &[
            time,
            "|τ| (N m)",
            "gravity gradient",
            "aerodynamic drag",
            "solar radiation pressure",
            "residual dipole",
        ],
        "disturbance_torques",
    );
    // A log axis labels whole decades.
    assert!(text("disturbance_torques").contains("10⁻"), "decade labels");
    assert_contains(
        &text("reaction_wheels"),
        &[
            time,
            "h wheel (mN m s)",
            "ḣ wheel torque (mN m)",
            "momentum limit ±57 mN m s",
            "torque limit ±4.5 mN m",
            "wheel 3 (z)",
            // Detumbling: the wheels stay idle and the figure says so.
            "wheels idle",
        ],
        "reaction_wheels",
    );
    assert!(
        !text("reaction_wheels").contains("wheel 4"),
        "no fourth wheel is fitted"
    );
    assert_contains(
        &text("pointing_error"),
        &[time, "Pointing error (deg)", "no Sun tracking in this run"],
        "pointing",
    );
    assert_contains(
        &text("determination_error"),
        &[time, "Determination error (deg)", "determination error"],
        "det",
    );
    assert_contains(
        &text("timeline"),
        &[
            time,
            "mode",
            "eclipse",
            "Sun sensor",
            "detumbling (magnetorquers)",
            "|ω| (deg/s)",
            "Pointing error (deg)",
        ],
        "timeline",
    );
}

/// A noisy Sun-tracking run: wheels in use (their peak is stated), the statistics
/// window is marked, and the limits follow the scenario (here a tighter wheel).
#[test]
fn tracking_run_with_noise_draws_wheels_and_pointing() {
    let dir = tmp("track-noisy");
    let mut s = short_detumble(true);
    s.mission.mode = MissionMode::Track;
    s.initial.rate_deg_s = 1.0;
    s.simulation.seed = 3;
    s.criteria.tracking_settle_s = 300.0;
    s.criteria.max_pointing_error_deg = Some(5.0);
    s.actuators.wheels.max_momentum_nms = 30e-3;
    let tr = simulate(&s);
    assert!(tr.mode.iter().all(|m| *m == "track"));
    let opts = PlotOptions {
        format: Format::Svg,
        ..PlotOptions::default()
    };
    let files = plot(&tr, &s, &dir, &Limits::from_scenario(&s), &opts);
    assert_eq!(files.len(), FIGURES.len());
    let text = |stem: &str| svg(by_name(&files, stem, "svg"), 1200, 700);
    let wheels = text("reaction_wheels");
    assert_contains(
        &wheels,
        &["momentum limit ±30 mN m s", "peak |h|", "wheel 1 (x)"],
        "reaction_wheels",
    );
    assert!(!wheels.contains("wheels idle"));
    assert_contains(
        &text("pointing_error"),
        &[
            "statistics window starts",
            "requirement 5 deg",
            "in the window (samples): mean",
        ],
        "pointing_error",
    );
    assert_contains(&text("timeline"), &["Sun tracking (wheels)"], "timeline");
    assert_contains(
        &text("control_torque"),
        &["magnetorquers idle"],
        "control_torque",
    );
    assert_contains(
        &text("determination_error"),
        &["RMS"],
        "determination_error",
    );
}

/// A history whose determination error is NaN in every sample (no attitude fix) still
/// gives a figure with axes and a statement in words, never an empty one or an error.
#[test]
fn all_nan_determination_error_is_stated_on_the_figure() {
    let dir = tmp("nan");
    let s = short_detumble(false);
    let mut tr = simulate(&s);
    let i = column_index("det_err_deg").unwrap();
    for r in &mut tr.rows {
        r[i] = f64::NAN;
    }
    let opts = PlotOptions {
        format: Format::Both,
        width: 900,
        height: 520,
        subtitle: Some("no fix".into()),
    };
    let files = plot(&tr, &s, &dir, &Limits::default(), &opts);
    let p = by_name(&files, "determination_error", "png");
    assert_eq!(png_size(p), (900, 520));
    assert!(ink(p) > 0.01, "almost blank: {}", ink(p));
    let s = svg(by_name(&files, "determination_error", "svg"), 900, 520);
    assert_contains(
        &s,
        &[
            "No attitude estimate in this run",
            "Determination error (deg)",
            "no fix",
        ],
        "det",
    );
}

/// Options out of range and a table that is not a time history are typed errors.
#[test]
fn bad_input_is_a_typed_error() {
    let dir = tmp("bad");
    let mut s = short_detumble(false);
    s.simulation.duration_s = Some(5.0);
    let tr = simulate(&s);
    let file = dir.join("traj.parquet");
    write_trajectory(&tr, &s, &file).unwrap();
    let mut df = read_frame(&file).unwrap();
    let small = PlotOptions {
        width: 10,
        ..PlotOptions::default()
    };
    assert!(matches!(
        plot_trajectory(&df, &Limits::default(), &dir, &small),
        Err(PlotError::Option(_))
    ));
    let _ = df.drop_in_place("t_s").unwrap();
    let e = plot_trajectory(&df, &Limits::default(), &dir, &PlotOptions::default()).unwrap_err();
    assert!(matches!(e, PlotError::MissingColumn { .. }), "{e}");
    assert!(e.to_string().contains("t_s"));
}

/// The command as a user runs it: `sim --out` then `plot --format svg` with the run's
/// scenario overrides; it prints the files it wrote. A missing file exits with 1.
#[test]
fn plot_command_writes_and_lists_the_figures() {
    let dir = tmp("cli");
    let traj = dir.join("run.parquet");
    let bin = env!("CARGO_BIN_EXE_adcs-mc");
    let o = std::process::Command::new(bin)
        .args([
            "sim",
            "--no-noise",
            "--orbits",
            "0.05",
            "--out",
            traj.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = dir.join("fig");
    let o = std::process::Command::new(bin)
        .args([
            "plot",
            traj.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--format",
            "svg",
        ])
        .args(["--set", "criteria.final_rate_deg_s=0.25"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let listed: Vec<String> = String::from_utf8(o.stdout)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(listed.len(), FIGURES.len());
    for l in &listed {
        assert!(Path::new(l).is_file(), "{l}");
    }
    let s = svg(&out.join("angular_velocity.svg"), 1200, 700);
    assert_contains(
        &s,
        &["criterion 0.25 deg/s", "run.parquet"],
        "angular_velocity",
    );
    let o = std::process::Command::new(bin)
        .args([
            "plot",
            dir.join("nope.parquet").to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
}

/// Runs the binary; returns (exit code, stdout, stderr).
fn adcs_mc(args: &[&str]) -> (Option<i32>, String, String) {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_adcs-mc"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// Share of the samples of a dipole column at saturation, in percent, as the figure
/// counts it (|m| within 1e-9 of the limit, over the finite samples).
fn saturated_pct(tr: &Trajectory, column: &str, limit_am2: f64) -> f64 {
    let m: Vec<f64> = tr
        .column(column)
        .unwrap()
        .into_iter()
        .filter(|x| x.is_finite())
        .collect();
    let sat = m
        .iter()
        .filter(|x| x.abs() >= limit_am2 * (1.0 - 1e-9))
        .count();
    100.0 * sat as f64 / m.len() as f64
}

/// A history carries its run's resolved scenario, and `plot` draws that run's own coil
/// limits: a spacecraft with weaker magnetorquers than the reference (0.05 / 0.06 /
/// 0.07 A m^2 against 0.31 / 0.31 / 0.34) is drawn with its limits and the saturation
/// share the history itself gives (the same rounding to whole percent as the figure, so
/// the text must match exactly). A history without the metadata (an older file) is
/// drawn with the reference limits and the command says so on stderr.
#[test]
fn plot_draws_the_runs_own_limits_from_the_history() {
    let dir = tmp("own-limits");
    let mut s = short_detumble(false);
    s.actuators.magnetorquer.max_dipole_am2 = [0.05, 0.06, 0.07];
    let tr = simulate(&s);
    let file = dir.join("weak.parquet");
    write_trajectory(&tr, &s, &file).unwrap();

    let meta = read_history_metadata(&file).unwrap();
    assert_eq!(meta.format.as_deref(), Some(HISTORY_FORMAT));
    assert_eq!(
        meta.tool_version.as_deref(),
        Some(env!("CARGO_PKG_VERSION"))
    );
    assert_eq!(read_history(&file).unwrap().scenario.as_ref(), Some(&s));
    // The columns are the history's, metadata or not.
    assert_eq!(
        read_frame(&file).unwrap().get_column_names().len(),
        adcs_mc::sim::record::NCOLS + 3
    );

    let out = dir.join("fig");
    let (code, _, err) = adcs_mc(&[
        "plot",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--format",
        "svg",
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert!(!err.contains("carries no scenario"), "{err}");
    let text = svg(&out.join("magnetic_dipole.svg"), 1200, 700);
    let mut saturated_somewhere = false;
    for (i, (ax, lim)) in [("x", 0.05), ("y", 0.06), ("z", 0.07)].iter().enumerate() {
        let pct = saturated_pct(&tr, &format!("m_{ax}_Am2"), *lim);
        saturated_somewhere |= pct > 0.0;
        assert_contains(
            &text,
            &[
                &format!("saturation ±{lim} A m²"),
                &format!("at saturation in {pct:.0} % of samples"),
            ],
            &format!("magnetic_dipole axis {i}"),
        );
    }
    assert!(
        saturated_somewhere,
        "the weak coils never saturate: the test would not tell the limits apart"
    );
    assert!(
        !text.contains("saturation ±0.31 A m²"),
        "reference limit drawn"
    );
    assert_contains(
        &text,
        &["limits of the scenario stored in the history"],
        "subtitle",
    );

    // The same samples without the metadata: the reference limits, said on stderr.
    let old = dir.join("old.parquet");
    write_frame_atomic(&mut trajectory_frame(&tr).unwrap(), &old).unwrap();
    assert_eq!(read_history(&old).unwrap().scenario, None);
    let out_old = dir.join("fig-old");
    let (code, _, err) = adcs_mc(&[
        "plot",
        old.to_str().unwrap(),
        "--out",
        out_old.to_str().unwrap(),
        "--format",
        "svg",
    ]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(
        err.lines()
            .filter(|l| l.contains("carries no scenario"))
            .count(),
        1,
        "{err}"
    );
    let text = svg(&out_old.join("magnetic_dipole.svg"), 1200, 700);
    let pct = saturated_pct(&tr, "m_x_Am2", 0.31);
    assert_contains(
        &text,
        &[
            "saturation ±0.31 A m²",
            &format!("at saturation in {pct:.0} % of samples"),
        ],
        "magnetic_dipole (old file)",
    );
}

/// `plot` of a file that is not Parquet, or of a Parquet table that is not a time
/// history, is bad input: exit 2 with a message naming the file and what was expected.
#[test]
fn plot_of_a_file_that_is_not_a_history_exits_2() {
    let dir = tmp("not-history");
    let out = dir.join("fig");
    let text = dir.join("notes.parquet");
    std::fs::write(&text, "t_s,w_x_rad_s\n0,1\n").unwrap();
    let (code, _, err) = adcs_mc(&[
        "plot",
        text.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains(text.to_str().unwrap()), "{err}");
    assert!(err.contains("not a Parquet file"), "{err}");
    assert!(
        err.contains("expected a time history written by `adcs-mc sim --out`"),
        "{err}"
    );
    assert!(matches!(
        read_history(&text),
        Err(PlotError::NotParquet { .. })
    ));

    let table = dir.join("runs.parquet");
    use polars::prelude::{Column, DataFrame};
    let mut df = DataFrame::new(
        2,
        vec![
            Column::new("run_id".into(), vec![0u64, 1]),
            Column::new("passed".into(), vec![true, false]),
        ],
    )
    .unwrap();
    write_frame_atomic(&mut df, &table).unwrap();
    let (code, _, err) = adcs_mc(&[
        "plot",
        table.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains(table.to_str().unwrap()), "{err}");
    assert!(
        err.contains("not a time history (no column `t_s`)"),
        "{err}"
    );
    assert!(!out.exists(), "nothing is drawn for bad input");
}
