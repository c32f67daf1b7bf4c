//! What a campaign says on stderr while its runs go: a bar on a terminal, a plain line
//! every so many seconds in a log (a Slurm or CI log has no terminal, and a bar there is
//! either nothing or a screenful of carriage returns), or nothing with `--quiet`. The
//! runner reports each finished run here and never asks which of the three it is.

use std::cell::{Cell, RefCell};
use std::io::Write;
use std::time::{Duration, Instant};

/// How progress is shown.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum ProgressMode {
    /// Nothing (`--quiet`, and the library's default).
    #[default]
    Off,
    /// An indicatif bar (stderr is a terminal).
    Bar,
    /// One plain line at most every `every` (stderr is a file or a pipe), and a final one.
    Lines { every: Duration },
}

/// `--progress-every`'s default, s: a line every half minute keeps a log readable over a
/// campaign of hours and still shows within a minute that it is alive.
pub const DEFAULT_EVERY_S: f64 = 30.0;

impl ProgressMode {
    /// The mode of a command: nothing when `quiet`, the bar on a terminal, lines
    /// every `every_s` seconds otherwise.
    pub fn choose(quiet: bool, every_s: f64, stderr_is_terminal: bool) -> Self {
        match (quiet, stderr_is_terminal) {
            (true, _) => Self::Off,
            (false, true) => Self::Bar,
            (false, false) => Self::Lines {
                every: Duration::from_secs_f64(every_s),
            },
        }
    }
}

/// Parses `--progress-every SECONDS`: a finite number of seconds above zero (and at most
/// a year, so that it is a valid duration).
pub fn parse_every(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("\"{s}\" is not a number of seconds"))?;
    if !(v > 0.0 && v <= 3.15e7) {
        return Err(format!(
            "{s} s: expected a number of seconds above 0 (at most 31 500 000)"
        ));
    }
    Ok(v)
}

/// The progress of one process's runs. Interior mutability: the runner hands one shared
/// reference to the chunk writer and to the search's callbacks, all on one thread.
pub(super) struct Progress {
    shown: Shown,
    total: u64,
    /// Runs done, those found finished on a resume included.
    done: Cell<u64>,
    /// Runs this process executed (the failures, rate and ETA are of these).
    executed: Cell<u64>,
    /// Runs found finished when it started (a resume).
    before: u64,
    failed: Cell<u64>,
    errors: Cell<u64>,
    started: Instant,
    /// What the search says about its batch (shown after the counts).
    message: RefCell<String>,
}

enum Shown {
    Off,
    Bar(indicatif::ProgressBar),
    Lines {
        every: Duration,
        last: Cell<Instant>,
    },
}

impl Progress {
    /// Progress over `total` runs, `done` of them already finished (a resume).
    pub(super) fn new(mode: ProgressMode, total: u64, done: u64) -> Self {
        let started = Instant::now();
        let shown = match mode {
            ProgressMode::Off => Shown::Off,
            ProgressMode::Bar => {
                let pb = indicatif::ProgressBar::new(total);
                pb.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{elapsed_precise} [{bar:30}] {pos}/{len} runs, {per_sec}, ETA {eta}, {msg}",
                    )
                    .expect("template")
                    .progress_chars("=> "),
                );
                pb.set_position(done);
                Shown::Bar(pb)
            }
            ProgressMode::Lines { every } => Shown::Lines {
                every,
                last: Cell::new(started),
            },
        };
        let p = Self {
            shown,
            total,
            done: Cell::new(done),
            executed: Cell::new(0),
            before: done,
            failed: Cell::new(0),
            errors: Cell::new(0),
            started,
            message: RefCell::new(String::new()),
        };
        p.update_bar();
        p
    }

    /// One run finished: counted, and a line printed if `every` has passed since the
    /// last one (the clock is read only here, when a run finishes).
    pub(super) fn run_finished(&self, passed: bool, error: bool) {
        self.done.set(self.done.get() + 1);
        self.executed.set(self.executed.get() + 1);
        self.failed.set(self.failed.get() + !passed as u64);
        self.errors.set(self.errors.get() + error as u64);
        match &self.shown {
            Shown::Off => {}
            Shown::Bar(pb) => {
                pb.inc(1);
                self.update_bar();
            }
            Shown::Lines { every, last } => {
                let now = Instant::now();
                if now.duration_since(last.get()) >= *every {
                    last.set(now);
                    self.line("progress");
                }
            }
        }
    }

    /// Runs done jumped to `done` (the search reusing a resumed batch's chunks).
    pub(super) fn set_done(&self, done: u64) {
        self.done.set(done);
        if let Shown::Bar(pb) = &self.shown {
            pb.set_position(done);
        }
    }

    /// What the search says after each batch.
    pub(super) fn set_message(&self, m: String) {
        *self.message.borrow_mut() = m;
        self.update_bar();
    }

    /// The end: the bar removed, or the final line (`complete`: every run of the plan
    /// ended, otherwise the campaign stopped early).
    pub(super) fn finish(&self, complete: bool) {
        match &self.shown {
            Shown::Off => {}
            Shown::Bar(pb) => pb.finish_and_clear(),
            Shown::Lines { .. } => self.line(if complete { "finished" } else { "stopped" }),
        }
    }

    fn counts(&self) -> String {
        let (f, e) = (self.failed.get(), self.errors.get());
        let errors = if e == 1 { "error" } else { "errors" };
        format!("{f} failed ({e} {errors})")
    }

    fn update_bar(&self) {
        if let Shown::Bar(pb) = &self.shown {
            let m = self.message.borrow();
            if m.is_empty() {
                pb.set_message(self.counts());
            } else {
                pb.set_message(format!("{}, {m}", self.counts()));
            }
        }
    }

    /// `progress: 120/400 runs, 3 failed (1 error), 12.5 runs/s, ETA 22 s, elapsed 9.6 s`.
    fn line(&self, what: &str) {
        let elapsed = self.started.elapsed().as_secs_f64();
        let (done, executed) = (self.done.get(), self.executed.get());
        let rate = if elapsed > 0.0 {
            executed as f64 / elapsed
        } else {
            0.0
        };
        let mut l = format!("{what}: {done}/{} runs", self.total);
        if self.before > 0 {
            // The failures and the rate are of this process's runs, so say where they start.
            l.push_str(&format!(" ({} done before this start)", self.before));
        }
        l.push_str(&format!(", {}, {rate:.1} runs/s", self.counts()));
        if what == "progress" {
            let left = self.total.saturating_sub(done);
            if rate > 0.0 {
                l.push_str(&format!(", ETA {}", duration(left as f64 / rate)));
            }
        }
        l.push_str(&format!(", elapsed {}", duration(elapsed)));
        let m = self.message.borrow();
        if !m.is_empty() {
            l.push_str(&format!(", {m}"));
        }
        // A log that cannot be written to is no reason to stop the campaign.
        let _ = writeln!(std::io::stderr(), "{l}");
    }
}

/// Seconds as `42 s`, `12 min 5 s` or `3 h 20 min`.
fn duration(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    match s {
        0..60 => format!("{s} s"),
        60..3600 => format!("{} min {} s", s / 60, s % 60),
        _ => format!("{} h {} min", s / 3600, (s % 3600) / 60),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_must_be_a_positive_number_of_seconds() {
        assert_eq!(parse_every("0.5"), Ok(0.5));
        for bad in ["0", "-1", "nan", "inf", "x", "1e9"] {
            assert!(parse_every(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn quiet_wins_and_a_terminal_gets_the_bar() {
        assert_eq!(ProgressMode::choose(true, 5.0, true), ProgressMode::Off);
        assert_eq!(ProgressMode::choose(true, 5.0, false), ProgressMode::Off);
        assert_eq!(ProgressMode::choose(false, 5.0, true), ProgressMode::Bar);
        assert_eq!(
            ProgressMode::choose(false, 5.0, false),
            ProgressMode::Lines {
                every: Duration::from_secs(5)
            }
        );
    }

    #[test]
    fn durations_read_as_a_person_says_them() {
        assert_eq!(duration(42.4), "42 s");
        assert_eq!(duration(725.0), "12 min 5 s");
        assert_eq!(duration(12_000.0), "3 h 20 min");
    }
}
