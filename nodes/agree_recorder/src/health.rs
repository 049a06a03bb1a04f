//! What the recorder reports on `/diagnostics` once a second (pure; the node gathers the
//! figures): its bag writer's thread against `diagnostics.late_*_s`, and what it has written.

use agree_runtime::diagnostics::{loop_check, Check, GapThresholds, LoopWindow};
use agree_runtime::health::LoopThresholds;

/// The recorder's own checks, as `<node>: <check>` on /diagnostics.
pub const CHECKS: [&str; 3] = ["bag writer", "recording", "lifecycle"];

/// The lifecycle state: information, never a fault.
pub fn lifecycle(state: agree_runtime::lifecycle::State) -> Check {
    agree_runtime::health::lifecycle(state, "records", "records nothing")
}

/// The writer thread: its longest gap beyond its tick (it wakes at least that often).
pub fn bag_writer(w: &LoopWindow, tick_s: f64, t: &LoopThresholds) -> Check {
    loop_check(
        "the bag writer",
        w,
        &GapThresholds {
            warn_s: tick_s + t.late_warn_s,
            error_s: tick_s + t.late_error_s,
        },
    )
}

/// What went into the bag: information, never a fault (a quiet topic is not one).
pub fn recording(bag: &str, written: u64, in_last_second: u64) -> Check {
    Check::ok(format!(
        "{written} messages in {bag} ({in_last_second} in the last second)"
    ))
    .with("bag", bag)
    .with("messages", written)
    .with("messages in the last second", in_last_second)
}

#[cfg(test)]
mod tests {
    use super::*;
    use agree_runtime::diagnostics::Level;

    #[test]
    fn a_writer_stalled_past_its_tick_is_a_warning_then_an_error() {
        let t = LoopThresholds {
            late_warn_s: 0.2,
            late_error_s: 1.0,
            lost_warn_ratio: 0.01,
            lost_error_ratio: 0.1,
        };
        let w = |gap| LoopWindow {
            wakes: 50,
            max_gap_s: gap,
            idle: false,
        };
        assert_eq!(bag_writer(&w(0.021), 0.02, &t).level, Level::Ok);
        assert_eq!(bag_writer(&w(0.5), 0.02, &t).level, Level::Warn);
        assert_eq!(bag_writer(&w(1.5), 0.02, &t).level, Level::Error);
        assert_eq!(
            recording("/tmp/bag", 1200, 1001).message,
            "1200 messages in /tmp/bag (1001 in the last second)"
        );
    }
}
