//! What the player reports on `/diagnostics` once a second (pure; the node gathers the
//! figures): its setpoint loop against the thresholds of `diagnostics.*`, the device it drives,
//! and its lifecycle state.

use crate::config::DiagnosticsConfig;
use agree_msgs::agree_msgs::msg::{ExoStatus, ExoStatusMode};
use agree_runtime::diagnostics::{loop_check, Check, GapThresholds, Level, LoopWindow};
use agree_runtime::lifecycle::State;

/// The checks the player reports, as `<node>: <check>` on /diagnostics.
pub const CHECKS: [&str; 3] = ["setpoint loop", "device", "lifecycle"];

/// The idle loop waits this long for work between wakes, s.
pub const IDLE_WAKE_S: f64 = 0.1;

/// The setpoint loop: its longest gap beyond its period (`period_s` playing throughout the
/// window, the idle wait when it was idle at any time in it: an exercise that began in the
/// window began after an idle wait, which is no stall; every session's report listed one WARN
/// per exercise start before).
pub fn setpoint_loop(w: &LoopWindow, playing: bool, period_s: f64, d: &DiagnosticsConfig) -> Check {
    let expected = if playing && !w.idle {
        period_s
    } else {
        IDLE_WAKE_S
    };
    loop_check(
        "the setpoint loop",
        w,
        &GapThresholds {
            warn_s: expected + d.late_warn_s,
            error_s: expected + d.late_error_s,
        },
    )
    .with("playing", playing)
}

/// The device as its statuses show it: an e-stop is an error, no status in the last report's
/// second a warning.
pub fn device(latest: Option<&ExoStatus>, new_statuses: u64) -> Check {
    let Some(s) = latest else {
        return Check {
            level: Level::Warn,
            message: "no /agree/status from the device yet".into(),
            values: Vec::new(),
        };
    };
    let mode = ExoStatusMode::try_from(s.mode).map_or_else(
        |_| format!("unknown mode {}", s.mode),
        |m| format!("{m:?}").to_lowercase(),
    );
    let (level, message) = if s.mode == ExoStatus::MODE_ESTOP {
        (Level::Error, format!("e-stop: {}", s.message))
    } else if new_statuses == 0 {
        (
            Level::Warn,
            format!("no /agree/status in the last second (last: {mode})"),
        )
    } else {
        (
            Level::Ok,
            format!("{mode}, requested by {}", s.mode_requested_by),
        )
    };
    Check {
        level,
        message,
        values: Vec::new(),
    }
    .with("mode", mode)
    .with("estop", s.mode == ExoStatus::MODE_ESTOP)
    .with("watchdog trips", s.watchdog_trips)
    .with("rejected commands", s.rejected_commands)
    .with("statuses in the last second", new_statuses)
}

/// The lifecycle state: information, never a fault (an inactive player is one a manager set so).
pub fn lifecycle(state: State) -> Check {
    agree_runtime::health::lifecycle(state, "plays what it is sent", "plays nothing")
}

#[cfg(test)]
mod tests {
    use super::*;

    const D: DiagnosticsConfig = DiagnosticsConfig {
        late_warn_s: 0.05,
        late_error_s: 0.4,
        lost_warn_ratio: 0.01,
        lost_error_ratio: 0.1,
    };

    /// A window in which an exercise began holds the idle wait before it: judged as idle.
    #[test]
    fn the_idle_wait_before_an_exercise_is_no_stall() {
        let started = LoopWindow {
            wakes: 600,
            max_gap_s: 0.1,
            idle: true,
        };
        assert_eq!(setpoint_loop(&started, true, 0.001, &D).level, Level::Ok);
        let playing = LoopWindow {
            idle: false,
            ..started
        };
        assert_eq!(setpoint_loop(&playing, true, 0.001, &D).level, Level::Warn);
    }

    #[test]
    fn an_idle_loop_frozen_200_ms_is_a_warning_and_a_playing_one_frozen_60_ms_too() {
        let w = |gap| LoopWindow {
            wakes: 5,
            max_gap_s: gap,
            idle: false,
        };
        assert_eq!(setpoint_loop(&w(0.101), false, 0.001, &D).level, Level::Ok);
        // SIGSTOP 200 ms on top of the idle wait.
        assert_eq!(setpoint_loop(&w(0.3), false, 0.001, &D).level, Level::Warn);
        assert_eq!(setpoint_loop(&w(0.6), false, 0.001, &D).level, Level::Error);
        assert_eq!(setpoint_loop(&w(0.002), true, 0.001, &D).level, Level::Ok);
        let c = setpoint_loop(&w(0.06), true, 0.001, &D);
        assert_eq!(c.level, Level::Warn);
        assert_eq!(
            c.message,
            "the setpoint loop did not run for 60 ms (warning above 51 ms)"
        );
    }

    #[test]
    fn the_device_is_an_error_in_estop_and_a_warning_when_silent() {
        let s = |mode| ExoStatus {
            mode,
            mode_requested_by: "agree_impedance_player".into(),
            message: "operator pressed the e-stop".into(),
            ..Default::default()
        };
        assert_eq!(device(None, 0).level, Level::Warn);
        let ok = device(Some(&s(ExoStatus::MODE_HOLD)), 10);
        assert_eq!(
            (ok.level, ok.message.as_str()),
            (Level::Ok, "hold, requested by agree_impedance_player")
        );
        assert_eq!(device(Some(&s(ExoStatus::MODE_HOLD)), 0).level, Level::Warn);
        let e = device(Some(&s(ExoStatus::MODE_ESTOP)), 10);
        assert_eq!(
            (e.level, e.message.as_str()),
            (Level::Error, "e-stop: operator pressed the e-stop")
        );
        assert_eq!(
            lifecycle(State::Inactive).message,
            "inactive (lifecycle): plays nothing"
        );
    }
}

#[cfg(test)]
mod analyzers {
    use super::CHECKS;
    use serde_yaml_ng::Value;

    /// diagnostic_aggregator's player analyzer (config/diagnostic_analyzers.yaml) matches only
    /// statuses the player publishes, and expects every one of them.
    #[test]
    fn every_analyzer_name_is_one_the_player_publishes() {
        let text = include_str!("../../../config/diagnostic_analyzers.yaml");
        let doc: Value = serde_yaml_ng::from_str(text).expect("the analyzers file is YAML");
        let published: Vec<String> = CHECKS
            .iter()
            .chain(&agree_runtime::health::COMMON_CHECKS)
            .map(|c| format!("agree_impedance_player: {c}"))
            .collect();
        let analyzers = doc["analyzers"]["ros__parameters"]
            .as_mapping()
            .expect("analyzers: ros__parameters:");
        let strings = |v: Option<&Value>| -> Vec<String> {
            v.and_then(Value::as_sequence)
                .map(|s| {
                    s.iter()
                        .filter_map(|x| x.as_str().map(String::from))
                        .collect()
                })
                .unwrap_or_default()
        };
        let mut checked = 0;
        for (key, a) in analyzers {
            let Some(a) = a.as_mapping() else { continue };
            let key = key.as_str().unwrap_or("?");
            assert_eq!(
                a.get("type").and_then(Value::as_str),
                Some("diagnostic_aggregator/GenericAnalyzer"),
                "{key}"
            );
            checked += 1;
            // The other nodes' analyzers: tests/system/diagnostics.rs, against a session.
            if key != "player" {
                continue;
            }
            for e in strings(a.get("expected")) {
                assert!(
                    published.contains(&e),
                    "{key}: expects {e:?}, not published"
                );
            }
            for p in strings(a.get("startswith")) {
                assert!(published.iter().all(|n| n.starts_with(&p)), "{key}: {p:?}");
            }
        }
        assert_eq!(checked, 8);
        // Every published status is expected by the player's analyzer.
        let expected = strings(doc["analyzers"]["ros__parameters"]["player"].get("expected"));
        assert_eq!(expected, published);
    }
}
