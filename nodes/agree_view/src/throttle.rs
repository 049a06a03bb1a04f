//! At most a given rate of a topic to the view: a browser fed /joint_states at 1 kHz stalls, and
//! a plot needs no more than its screen's refresh.

/// Admits a sample at or after each slot of the rate's period. Times are the caller's monotonic
/// clock, in ns (the core reads no clock).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Throttle {
    period_ns: u64,
    next_ns: Option<u64>,
}

impl Throttle {
    /// At most `hz` samples a second; `hz` above 0 (the parameter's range).
    pub fn hz(hz: f64) -> Throttle {
        Throttle {
            period_ns: (1e9 / hz).round() as u64,
            next_ns: None,
        }
    }

    pub fn admit(&mut self, now_ns: u64) -> bool {
        match self.next_ns {
            Some(next) if now_ns < next => false,
            Some(next) => {
                // On schedule, the next slot is a period after this one, so the samples' jitter
                // does not lower the rate; after a gap, a period after this sample.
                self.next_ns = Some(if now_ns - next < self.period_ns {
                    next + self.period_ns
                } else {
                    now_ns + self.period_ns
                });
                true
            }
            None => {
                self.next_ns = Some(now_ns + self.period_ns);
                true
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_1khz_stream_is_passed_at_the_set_rate() {
        let mut t = Throttle::hz(50.0);
        // One second of 1 kHz samples, each 0-0.4 ms late.
        let admitted = (0..1000u64)
            .filter(|k| t.admit(k * 1_000_000 + (k * 7919 % 400) * 1000))
            .count();
        assert_eq!(admitted, 50);
    }

    #[test]
    fn a_slow_stream_passes_whole_and_the_first_sample_always() {
        let mut t = Throttle::hz(50.0);
        assert!(t.admit(5));
        // 10 Hz under a 50 Hz cap: every sample.
        assert!((1..=10u64).all(|k| t.admit(5 + k * 100_000_000)));
        // A second sample 1 ms after one: not.
        assert!(!t.admit(5 + 10 * 100_000_000 + 1_000_000));
    }
}
