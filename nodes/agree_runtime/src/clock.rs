//! ROS time: the system clock, or simulation time from rosgraph_msgs/Clock on `/clock` when
//! `use_sim_time` is set. (ros2-client's own /clock reader expects builtin_interfaces/Time, which is
//! not what ROS 2 publishes, so the suite keeps its own.)

use agree_msgs::builtin_interfaces::msg::Time;
use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(Debug, Default)]
struct SimTime {
    nanos: AtomicI64,
    received: AtomicBool,
}

/// The node's clock. Cheap to clone; clones share the simulation time.
#[derive(Debug, Clone)]
pub enum Clock {
    System,
    Sim(Arc<SimTimeHandle>),
}

/// Shared simulation time, set from `/clock`.
#[derive(Debug, Default)]
pub struct SimTimeHandle(SimTime);

impl Clock {
    pub fn system() -> Clock {
        Clock::System
    }

    /// A simulation clock at time zero until the first `/clock` message, as in rclcpp.
    pub fn sim() -> Clock {
        Clock::Sim(Arc::new(SimTimeHandle::default()))
    }

    pub fn is_sim(&self) -> bool {
        matches!(self, Clock::Sim(_))
    }

    pub fn now(&self) -> Time {
        match self {
            Clock::System => Time::now_system(),
            Clock::Sim(h) => Time::from_nanos(h.0.nanos.load(Ordering::Acquire)),
        }
    }

    /// Has simulation time started? Always true for the system clock.
    pub fn started(&self) -> bool {
        match self {
            Clock::System => true,
            Clock::Sim(h) => h.0.received.load(Ordering::Acquire),
        }
    }

    /// Set simulation time (from a `/clock` message). Time never runs backwards here, except on
    /// a jump back of more than a second, which is a restarted bag or simulator.
    pub fn set_sim_time(&self, t: &Time) {
        if let Clock::Sim(h) = self {
            let new = t.to_nanos();
            let old = h.0.nanos.load(Ordering::Acquire);
            if new >= old || old - new > 1_000_000_000 {
                h.0.nanos.store(new, Ordering::Release);
            }
            h.0.received.store(true, Ordering::Release);
        }
    }
}

/// A fixed-rate loop on the steady clock with absolute deadlines, so the rate never drifts: a
/// late cycle is followed by prompt ones until the loop is back on its grid (up to
/// [`PeriodicLoop::MAX_CATCH_UP`] periods; beyond that it resynchronizes and counts the skipped
/// cycles). Keeps period statistics for the last window and, in a fixed histogram, for the run.
#[derive(Debug)]
pub struct PeriodicLoop {
    period: Duration,
    next: Instant,
    last: Option<Instant>,
    /// Cycles that started more than one period after their deadline.
    pub late_cycles: u64,
    /// Deadlines dropped because the loop fell more than MAX_CATCH_UP periods behind.
    pub skipped_cycles: u64,
    pub cycles: u64,
    periods_ns: Vec<u64>,
    histogram: Vec<u64>,
    max_ns: u64,
}

/// Histogram bins of the whole-run period statistics: 10 us wide, up to 20 ms.
const BIN_NS: u64 = 10_000;
const BINS: usize = 2_000;

impl PeriodicLoop {
    pub const MAX_CATCH_UP: u32 = 10;

    pub fn new(period: Duration) -> PeriodicLoop {
        PeriodicLoop {
            period,
            next: Instant::now() + period,
            last: None,
            late_cycles: 0,
            skipped_cycles: 0,
            cycles: 0,
            periods_ns: Vec::with_capacity(1024),
            histogram: vec![0; BINS + 1],
            max_ns: 0,
        }
    }

    /// Sleep until the next deadline, then return the time it actually woke.
    pub fn wait(&mut self) -> Instant {
        let now = Instant::now();
        if self.next > now {
            std::thread::sleep(self.next - now);
        }
        let woke = Instant::now();
        if woke > self.next + self.period {
            self.late_cycles += 1;
            let behind = ((woke - self.next).as_nanos() / self.period.as_nanos()) as u32;
            if behind > Self::MAX_CATCH_UP {
                self.next += self.period * behind;
                self.skipped_cycles += u64::from(behind);
            }
        }
        self.next += self.period;
        if let Some(last) = self.last {
            let ns = (woke - last).as_nanos() as u64;
            self.periods_ns.push(ns);
            self.histogram[((ns / BIN_NS) as usize).min(BINS)] += 1;
            self.max_ns = self.max_ns.max(ns);
        }
        self.last = Some(woke);
        self.cycles += 1;
        woke
    }

    /// Period percentiles (p50, p99, max) in seconds since the last call, then reset.
    pub fn take_period_stats(&mut self) -> Option<PeriodStats> {
        if self.periods_ns.is_empty() {
            return None;
        }
        let stats = PeriodStats::from_nanos(&mut self.periods_ns);
        self.periods_ns.clear();
        Some(stats)
    }

    /// Period percentiles over the whole run (10 us resolution; exact maximum).
    pub fn run_period_stats(&self) -> Option<PeriodStats> {
        let count: u64 = self.histogram.iter().sum();
        if count == 0 {
            return None;
        }
        let pick = |q: f64| {
            let rank = ((count as f64 - 1.0) * q).round() as u64;
            let mut seen = 0;
            for (i, c) in self.histogram.iter().enumerate() {
                seen += c;
                if seen > rank {
                    return (i as u64 * BIN_NS + BIN_NS / 2) as f64 * 1e-9;
                }
            }
            self.max_ns as f64 * 1e-9
        };
        Some(PeriodStats {
            p50: pick(0.5),
            p99: pick(0.99),
            max: self.max_ns as f64 * 1e-9,
            count: count as usize,
        })
    }
}

/// Percentiles of a set of durations, in seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PeriodStats {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
    pub count: usize,
}

impl PeriodStats {
    /// Sorts `ns` in place.
    pub fn from_nanos(ns: &mut [u64]) -> PeriodStats {
        ns.sort_unstable();
        let pick = |q: f64| {
            let i = ((ns.len() as f64 - 1.0) * q).round() as usize;
            ns[i.min(ns.len() - 1)] as f64 * 1e-9
        };
        PeriodStats {
            p50: pick(0.5),
            p99: pick(0.99),
            max: *ns.last().unwrap_or(&0) as f64 * 1e-9,
            count: ns.len(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_time_starts_at_zero_and_follows_clock() {
        let c = Clock::sim();
        assert!(!c.started());
        assert_eq!(c.now().to_nanos(), 0);
        c.set_sim_time(&Time {
            sec: 5,
            nanosec: 10,
        });
        assert!(c.started());
        assert_eq!(c.now().to_nanos(), 5_000_000_010);
        // Small backwards steps (reordered samples) are ignored; a restart is followed.
        c.set_sim_time(&Time {
            sec: 4,
            nanosec: 900_000_000,
        });
        assert_eq!(c.now().sec, 5);
        c.set_sim_time(&Time { sec: 1, nanosec: 0 });
        assert_eq!(c.now().sec, 1);
    }

    #[test]
    fn clones_share_sim_time() {
        let a = Clock::sim();
        let b = a.clone();
        a.set_sim_time(&Time { sec: 3, nanosec: 0 });
        assert_eq!(b.now().sec, 3);
    }

    #[test]
    fn loop_keeps_its_rate_after_a_late_cycle() {
        let period = Duration::from_millis(2);
        let mut l = PeriodicLoop::new(period);
        let start = Instant::now();
        l.wait();
        std::thread::sleep(Duration::from_millis(7)); // miss three deadlines
        for _ in 0..20 {
            l.wait();
        }
        // 21 cycles on the 2 ms grid: about 42 ms, not 42 + 7.
        let elapsed = start.elapsed();
        assert!(elapsed < Duration::from_millis(48), "{elapsed:?}");
        assert!(l.late_cycles >= 1 && l.skipped_cycles == 0);
        let run = l.run_period_stats().unwrap();
        assert_eq!(run.count, 20);
        assert!(run.max >= 0.006, "{run:?}");
    }

    #[test]
    fn stats_percentiles() {
        let mut v: Vec<u64> = (1..=100).map(|i| i * 1000).collect();
        let s = PeriodStats::from_nanos(&mut v);
        assert_eq!(s.count, 100);
        assert!((s.max - 100e-6).abs() < 1e-12);
        assert!((s.p50 - 51e-6).abs() < 1.5e-6);
        assert!((s.p99 - 99e-6).abs() < 1.5e-6);
    }
}
