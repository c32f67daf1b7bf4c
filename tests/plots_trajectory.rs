//! `adcs-mc plot`: the figures of one run's time history, from short simulations run
//! through the library (and once through the binary). Each file must exist, be a valid
//! PNG / SVG of the stated size, carry its axis labels and series names, and never be
//! empty, including when a quantity is NaN throughout.

use adcs_mc::report::style::Format;
use adcs_mc::report::trajectory::FIGURES;
use adcs_mc::report::{Limits, PlotError, PlotOptions, plot_trajectory};
use adcs_mc::sim::parquet::{read_frame, write_trajectory};
use adcs_mc::sim::record::{Trajectory, column_index};
use adcs_mc::sim::scenario::{MissionMode, Scenario};
use adcs_mc::sim::simulator::Simulator;
use std::path::{Path, PathBuf};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("adcs-mc-plots-{}-{name}", std::process::id()));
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

/// Writes `tr` to Parquet, reads it back and plots it: the path the command takes.
fn plot(tr: &Trajectory, dir: &Path, limits: &Limits, opts: &PlotOptions) -> Vec<PathBuf> {
    let file = dir.join("traj.parquet");
    write_trajectory(tr, &file).unwrap();
    let df = read_frame(&file).unwrap();
    plot_trajectory(&df, limits, &dir.join("figures"), opts).unwrap()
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
    let tr = simulate(&short_detumble(false));
    let opts = PlotOptions {
        format: Format::Both,
        ..PlotOptions::default()
    };
    let files = plot(&tr, &dir, &Limits::default(), &opts);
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
    let files = plot(&tr, &dir, &Limits::from_scenario(&s), &opts);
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
    let mut tr = simulate(&short_detumble(false));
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
    let files = plot(&tr, &dir, &Limits::default(), &opts);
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
    let tr = simulate(&{
        let mut s = short_detumble(false);
        s.simulation.duration_s = Some(5.0);
        s
    });
    let file = dir.join("traj.parquet");
    write_trajectory(&tr, &file).unwrap();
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
