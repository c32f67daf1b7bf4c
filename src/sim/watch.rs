//! Stopping runs for reasons outside their physics: a signal that cancels the campaign,
//! or a per-run wall-clock limit (`run_timeout_s`, `--run-timeout`).
//!
//! The run loops look at the watch every [`CHECK_EVERY`] integration steps: the test a
//! step is one counter mask, and at the reference step (0.1 s) a batch of four runs
//! takes about 1-2 ms for that many steps, so a signal stops the runs in flight well
//! within a second whatever their length. A stopped run ends with status `error` and a
//! reason ([`Stop::reason`]); a cancelled run's record is never kept (its chunk is redone
//! by `--resume`), a timed-out run's is.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Integration steps between two looks at the watch (a power of two: the test is a mask).
pub const CHECK_EVERY: u64 = 1024;

/// What the run loops check between steps. [`Watch::NONE`] never stops a run.
#[derive(Debug, Clone, Copy)]
pub struct Watch<'a> {
    /// Set (non-zero, by a signal handler) to cancel the runs in flight.
    cancel: Option<&'a AtomicUsize>,
    /// The wall-clock limit of a run and when the run started.
    deadline: Option<(Instant, Duration)>,
    /// The setting the limit comes from, for the reason (`run_timeout_s`).
    key: &'static str,
}

/// Why a watched run stopped before its end.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Stop {
    /// The campaign was cancelled (the flag's value, a signal number).
    Cancelled(usize),
    /// The run passed its wall-clock limit (s), set by `key`.
    TimedOut { limit_s: f64, key: &'static str },
}

impl Stop {
    /// The run's `reason` at simulated time `t_s`.
    pub fn reason(&self, t_s: f64) -> String {
        match self {
            Stop::Cancelled(sig) => {
                format!("cancelled (signal {sig}) at t = {t_s:.1} s; the run is not kept")
            }
            Stop::TimedOut { limit_s, key } => format!(
                "timed out: more than {limit_s} s of wall-clock time ({key}); stopped at t = {t_s:.1} s"
            ),
        }
    }
}

impl<'a> Watch<'a> {
    /// Never stops a run.
    pub const NONE: Watch<'static> = Watch {
        cancel: None,
        deadline: None,
        key: "run_timeout_s",
    };

    /// A watch started now: `cancel` is looked at, and runs stop `limit_s` seconds from
    /// now (None: no limit).
    pub fn new(cancel: Option<&'a AtomicUsize>, limit_s: Option<f64>) -> Self {
        Watch {
            cancel,
            deadline: limit_s.map(|s| (Instant::now(), Duration::from_secs_f64(s))),
            key: "run_timeout_s",
        }
    }

    /// The same watch, its limit named `key` in reasons (`fsw.fmu.timeout_s`).
    pub fn named(self, key: &'static str) -> Self {
        Watch { key, ..self }
    }

    /// Whether the runs should stop now.
    #[cold]
    #[inline(never)]
    pub fn check(&self) -> Option<Stop> {
        if let Some(sig) = self.cancel.map(|c| c.load(Ordering::Relaxed))
            && sig != 0
        {
            return Some(Stop::Cancelled(sig));
        }
        match self.deadline {
            Some((start, limit)) if start.elapsed() > limit => Some(Stop::TimedOut {
                limit_s: limit.as_secs_f64(),
                key: self.key,
            }),
            _ => None,
        }
    }

    /// Whether the watch can stop anything (the loops skip their looks otherwise).
    pub fn is_active(&self) -> bool {
        self.cancel.is_some() || self.deadline.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn none_never_stops_and_a_set_flag_cancels() {
        assert_eq!(Watch::NONE.check(), None);
        assert!(!Watch::NONE.is_active());
        let flag = AtomicUsize::new(0);
        let w = Watch::new(Some(&flag), None);
        assert!(w.is_active());
        assert_eq!(w.check(), None);
        flag.store(15, Ordering::Relaxed);
        assert_eq!(w.check(), Some(Stop::Cancelled(15)));
    }

    #[test]
    fn a_passed_deadline_times_out_and_names_its_limit() {
        // A zero limit has passed by the first look (elapsed() > 0 after any work).
        let w = Watch::new(None, Some(0.0));
        std::thread::sleep(Duration::from_millis(2));
        let stop = w.check().expect("timed out");
        assert_eq!(
            stop,
            Stop::TimedOut {
                limit_s: 0.0,
                key: "run_timeout_s"
            }
        );
        assert!(
            stop.reason(12.34).contains("t = 12.3 s"),
            "{}",
            stop.reason(12.34)
        );
        // A limit of a day has not passed.
        assert_eq!(Watch::new(None, Some(86_400.0)).check(), None);
    }
}
