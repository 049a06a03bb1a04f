//! `/diagnostics` (diagnostic_msgs/DiagnosticArray) as diagnostic_updater publishes it: one
//! DiagnosticStatus per check, named `<node>: <check>`, OK/WARN/ERROR by thresholds the node's
//! parameters set, the figures as key/values. Pure: a node's adapter gathers the figures and
//! publishes what this builds once a second.

use agree_msgs::diagnostic_msgs::msg::{DiagnosticStatus, KeyValue};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

/// diagnostic_msgs' levels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Level {
    Ok = 0,
    Warn = 1,
    Error = 2,
}

/// One check's status, before it becomes a message.
#[derive(Debug, Clone, PartialEq)]
pub struct Check {
    pub level: Level,
    pub message: String,
    pub values: Vec<(String, String)>,
}

impl Check {
    pub fn ok(message: impl Into<String>) -> Check {
        Check {
            level: Level::Ok,
            message: message.into(),
            values: Vec::new(),
        }
    }

    pub fn with(mut self, key: &str, value: impl ToString) -> Check {
        self.values.push((key.to_string(), value.to_string()));
        self
    }

    /// The message of `node` (its name without the leading slash, as diagnostic_updater names
    /// statuses after the node) for check `name`.
    pub fn status(&self, node: &str, name: &str) -> DiagnosticStatus {
        DiagnosticStatus {
            level: self.level as u8,
            name: format!("{}: {name}", node.trim_start_matches('/')),
            message: self.message.clone(),
            hardware_id: "agree".into(),
            values: self
                .values
                .iter()
                .map(|(k, v)| KeyValue {
                    key: k.clone(),
                    value: v.clone(),
                })
                .collect(),
        }
    }
}

/// A loop's wakes, shared between the loop (which marks each) and the reporter (which takes
/// the longest gap once a report): lock-free, so the loop never waits for the report.
#[derive(Debug)]
pub struct LoopWatch {
    origin: Instant,
    last_ns: AtomicU64,
    max_gap_ns: AtomicU64,
    wakes: AtomicU64,
    idle: AtomicBool,
}

impl Default for LoopWatch {
    fn default() -> Self {
        LoopWatch {
            origin: Instant::now(),
            last_ns: AtomicU64::new(0),
            max_gap_ns: AtomicU64::new(0),
            wakes: AtomicU64::new(0),
            idle: AtomicBool::new(false),
        }
    }
}

/// What a loop did between two reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopWindow {
    pub wakes: u64,
    /// The longest time between two wakes, or since the last wake, s.
    pub max_gap_s: f64,
    /// The loop waited idle at some time in the window ([`LoopWatch::idle`]): its longest gap
    /// may be an idle wait.
    pub idle: bool,
}

impl LoopWatch {
    /// The loop woke (call once per iteration).
    pub fn wake(&self) {
        let now = self.origin.elapsed().as_nanos() as u64;
        let last = self.last_ns.swap(now, Ordering::AcqRel);
        if last != 0 {
            self.max_gap_ns
                .fetch_max(now.saturating_sub(last), Ordering::AcqRel);
        }
        self.wakes.fetch_add(1, Ordering::AcqRel);
    }

    /// The loop is about to wait idle (call before each idle wait): the window it falls in is
    /// judged as an idle loop's, whatever the loop does at the report.
    pub fn idle(&self) {
        self.idle.store(true, Ordering::Release);
    }

    /// The window since the previous take, and a new one from now.
    pub fn take(&self) -> LoopWindow {
        let now = self.origin.elapsed().as_nanos() as u64;
        let last = self.last_ns.load(Ordering::Acquire);
        let since_last = if last == 0 {
            0
        } else {
            now.saturating_sub(last)
        };
        let gap = self.max_gap_ns.swap(0, Ordering::AcqRel).max(since_last);
        LoopWindow {
            wakes: self.wakes.swap(0, Ordering::AcqRel),
            max_gap_s: gap as f64 * 1e-9,
            idle: self.idle.swap(false, Ordering::AcqRel),
        }
    }
}

/// When a loop's longest gap is a warning or an error, s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GapThresholds {
    pub warn_s: f64,
    pub error_s: f64,
}

/// The loop's status: its longest gap against the thresholds, with the figures.
pub fn loop_check(what: &str, w: &LoopWindow, t: &GapThresholds) -> Check {
    let ms = w.max_gap_s * 1e3;
    let (level, message) = if w.max_gap_s > t.error_s {
        (
            Level::Error,
            format!(
                "{what} did not run for {ms:.0} ms (error above {:.0} ms)",
                t.error_s * 1e3
            ),
        )
    } else if w.max_gap_s > t.warn_s {
        (
            Level::Warn,
            format!(
                "{what} did not run for {ms:.0} ms (warning above {:.0} ms)",
                t.warn_s * 1e3
            ),
        )
    } else {
        (Level::Ok, format!("{what} running"))
    };
    Check {
        level,
        message,
        values: Vec::new(),
    }
    .with("longest gap (ms)", format!("{ms:.1}"))
    .with("wakes", w.wakes)
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: GapThresholds = GapThresholds {
        warn_s: 0.15,
        error_s: 0.5,
    };

    #[test]
    fn a_gap_past_each_threshold_is_a_warning_then_an_error_in_words() {
        let ok = loop_check(
            "the setpoint loop",
            &LoopWindow {
                wakes: 10,
                max_gap_s: 0.1,
                idle: false,
            },
            &T,
        );
        assert_eq!(
            (ok.level, ok.message.as_str()),
            (Level::Ok, "the setpoint loop running")
        );
        let warn = loop_check(
            "the setpoint loop",
            &LoopWindow {
                wakes: 8,
                max_gap_s: 0.301,
                idle: false,
            },
            &T,
        );
        assert_eq!(warn.level, Level::Warn);
        assert_eq!(
            warn.message,
            "the setpoint loop did not run for 301 ms (warning above 150 ms)"
        );
        let s = warn.status("/agree_impedance_player", "setpoint loop");
        assert_eq!(
            (s.level, s.name.as_str(), s.hardware_id.as_str()),
            (1, "agree_impedance_player: setpoint loop", "agree")
        );
        assert_eq!(s.values[0].key, "longest gap (ms)");
        assert_eq!(s.values[0].value, "301.0");
        let err = loop_check(
            "the setpoint loop",
            &LoopWindow {
                wakes: 0,
                max_gap_s: 2.0,
                idle: false,
            },
            &T,
        );
        assert_eq!(err.level, Level::Error);
    }

    #[test]
    fn the_watch_keeps_the_longest_gap_of_a_window_and_counts_a_loop_that_stopped() {
        let w = LoopWatch::default();
        w.wake();
        std::thread::sleep(std::time::Duration::from_millis(30));
        w.wake();
        w.wake();
        let first = w.take();
        assert_eq!(first.wakes, 3);
        assert!((0.025..0.5).contains(&first.max_gap_s), "{first:?}");
        // A loop that stopped waking: the time since its last wake is the gap.
        std::thread::sleep(std::time::Duration::from_millis(40));
        let stopped = w.take();
        assert_eq!(stopped.wakes, 0);
        assert!(stopped.max_gap_s >= 0.035, "{stopped:?}");
    }
}
