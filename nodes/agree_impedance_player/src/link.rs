//! How late the device's joint states reach the player: the one view the player has of the link
//! it commands the arm over. A late measurement means late setpoints too (the same network, the
//! same device): the arm then lags the trajectory through no doing of the patient's.
//!
//! Delay is measured against the fastest delivery seen in this execution (the device's stamp to
//! the player's receipt, both on the ROS clock), so a constant offset between two hosts' clocks
//! does not count as lateness: only delay beyond the best case does.

/// A joint state more than this later than the fastest delivery is a late one, s: 30 samples of
/// the device's 1 kHz stream. A loaded 2-core machine delivers within a few ms.
pub const LATE_STATE_S: f64 = 0.03;
/// A patient's abort this soon after a late delivery is the link's, s: the tracking and torque
/// hold times (0.3 s by default) plus the time the arm takes to lag behind late setpoints.
pub const LINK_MEMORY_S: f64 = 1.0;

/// A late delivery: when it was seen (execution time, s) and how much later than the fastest
/// delivery it came, s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Late {
    pub at: f64,
    pub excess_s: f64,
}

#[derive(Debug, Clone, Default)]
pub struct LinkWatch {
    fastest: Option<f64>,
    /// The latest late delivery, with the largest excess since the one before it was forgotten.
    late: Option<Late>,
}

impl LinkWatch {
    /// One cycle's view at execution time `t`: the latest joint state's delay from the device's
    /// stamp to its receipt, s (None when unknown).
    pub fn observe(&mut self, t: f64, delay_s: Option<f64>) {
        let Some(d) = delay_s.filter(|d| d.is_finite()) else {
            return;
        };
        let fastest = self.fastest.map_or(d, |f| f.min(d));
        self.fastest = Some(fastest);
        let excess_s = d - fastest;
        if excess_s > LATE_STATE_S {
            let worst = match self.late {
                Some(l) if t - l.at <= LINK_MEMORY_S => l.excess_s.max(excess_s),
                _ => excess_s,
            };
            self.late = Some(Late {
                at: t,
                excess_s: worst,
            });
        }
    }

    /// The late delivery seen within [`LINK_MEMORY_S`] before `t`, if any.
    pub fn late_before(&self, t: f64) -> Option<Late> {
        self.late.filter(|l| t - l.at <= LINK_MEMORY_S)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prompt_deliveries_are_never_late() {
        let mut w = LinkWatch::default();
        for k in 0..1000 {
            let t = k as f64 * 1e-3;
            w.observe(t, Some(0.002 + 0.01 * ((k % 7) as f64 / 7.0)));
        }
        assert_eq!(w.late_before(1.0), None);
    }

    #[test]
    fn a_clock_offset_between_hosts_is_not_lateness() {
        // The device's clock 5 s behind the player's: every delay reads 5 s.
        let mut w = LinkWatch::default();
        for k in 0..1000 {
            w.observe(k as f64 * 1e-3, Some(5.0 + 0.001 * (k % 3) as f64));
        }
        assert_eq!(w.late_before(1.0), None);
    }

    #[test]
    fn a_late_delivery_is_remembered_for_a_second_with_the_worst_excess() {
        let mut w = LinkWatch::default();
        w.observe(0.0, Some(0.001));
        w.observe(0.5, Some(0.081));
        w.observe(0.6, Some(0.041));
        w.observe(0.7, Some(0.002));
        let l = w.late_before(1.2).expect("late at 0.6 s");
        assert_eq!(l.at, 0.6);
        assert!((l.excess_s - 0.08).abs() < 1e-12, "{l:?}");
        assert!(w.late_before(1.61).is_none());
        // Unknown or nonsensical delays change nothing.
        w.observe(1.7, None);
        w.observe(1.8, Some(f64::NAN));
        assert!(w.late_before(1.8).is_none());
    }
}
