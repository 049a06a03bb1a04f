//! Conversions between ROS time types and nanoseconds / seconds.

use crate::builtin_interfaces::msg::{Duration, Time};

const NS_PER_S: i64 = 1_000_000_000;

impl Time {
    /// Time from nanoseconds since the epoch (or since simulation start). Negative values are
    /// represented as ROS does: `sec` negative, `nanosec` in `[0, 1e9)`.
    pub fn from_nanos(ns: i64) -> Time {
        Time {
            sec: ns.div_euclid(NS_PER_S) as i32,
            nanosec: ns.rem_euclid(NS_PER_S) as u32,
        }
    }

    pub fn to_nanos(&self) -> i64 {
        i64::from(self.sec) * NS_PER_S + i64::from(self.nanosec)
    }

    pub fn to_secs_f64(&self) -> f64 {
        self.to_nanos() as f64 * 1e-9
    }

    /// The current wall-clock time.
    pub fn now_system() -> Time {
        let d = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        Time::from_nanos(d.as_nanos() as i64)
    }
}

impl Duration {
    pub fn from_nanos(ns: i64) -> Duration {
        Duration {
            sec: ns.div_euclid(NS_PER_S) as i32,
            nanosec: ns.rem_euclid(NS_PER_S) as u32,
        }
    }

    pub fn from_secs_f64(s: f64) -> Duration {
        Duration::from_nanos((s * 1e9).round() as i64)
    }

    pub fn to_nanos(&self) -> i64 {
        i64::from(self.sec) * NS_PER_S + i64::from(self.nanosec)
    }

    pub fn to_secs_f64(&self) -> f64 {
        self.to_nanos() as f64 * 1e-9
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn negative_times_keep_nanosec_in_range() {
        let t = Time::from_nanos(-1);
        assert_eq!((t.sec, t.nanosec), (-1, 999_999_999));
        assert_eq!(t.to_nanos(), -1);
    }

    #[test]
    fn duration_round_trips_seconds() {
        let d = Duration::from_secs_f64(1.25);
        assert_eq!((d.sec, d.nanosec), (1, 250_000_000));
        assert!((d.to_secs_f64() - 1.25).abs() < 1e-12);
    }
}
