//! Joint synchronization (seed 001, Algorithm 1). Composing per-joint preferences from different
//! demonstrations can change the order in which shoulder and elbow start moving; the physiological
//! order is proximal to distal, so the composed elbow is shifted back to the demonstrations' mean
//! shoulder-elbow delay when the sign of that delay flipped.

use serde::Serialize;

/// First sample whose speed exceeds `fraction` of the signal's maximum speed (seed 001: 5 %).
/// Speeds come from central differences; None for a signal that does not move.
pub fn onset(x: &[f64], fraction: f64) -> Option<usize> {
    agree_data::stats::onset_index(&speed(x), fraction)
}

/// |dx/dsample| by central differences (one-sided at the ends).
pub fn speed(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|i| {
            if n < 2 {
                0.0
            } else if i == 0 {
                (x[1] - x[0]).abs()
            } else if i == n - 1 {
                (x[n - 1] - x[n - 2]).abs()
            } else {
                0.5 * (x[i + 1] - x[i - 1]).abs()
            }
        })
        .collect()
}

/// Elbow onset minus the mean onset of the shoulder joints, in samples. None if one of them
/// does not move.
pub fn shoulder_elbow_delay(
    joints: &[Vec<f64>],
    shoulder: &[usize],
    elbow: usize,
    fraction: f64,
) -> Option<f64> {
    let mut sum = 0.0;
    for &j in shoulder {
        sum += onset(&joints[j], fraction)? as f64;
    }
    let t_shoulder = sum / shoulder.len() as f64;
    Some(onset(&joints[elbow], fraction)? as f64 - t_shoulder)
}

/// What synchronization found and did, in samples.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SyncReport {
    /// Mean over the demonstrations of elbow onset minus shoulder onset.
    pub demo_delay: Option<f64>,
    /// The same in the composed trajectory before synchronization.
    pub composed_delay: Option<f64>,
    /// Samples the elbow was shifted by (positive = later); 0 when the order was kept.
    pub elbow_shift: i64,
}

/// Algorithm 1 on a composed trajectory (`composed[j]` = joint j) given the time-scaled
/// demonstrations (`demos[n][j]`). When the sign of the delay flipped, the elbow is shifted to the
/// demonstrations' mean delay. No sample is dropped: the joints that are not shifted are extended
/// by holding their end (or start) value, so every joint keeps its start and end points.
pub fn synchronize(
    composed: &mut [Vec<f64>],
    demos: &[Vec<Vec<f64>>],
    shoulder: &[usize],
    elbow: usize,
    fraction: f64,
) -> SyncReport {
    let delays: Vec<f64> = demos
        .iter()
        .filter_map(|d| shoulder_elbow_delay(d, shoulder, elbow, fraction))
        .collect();
    let demo_delay = (!delays.is_empty()).then(|| delays.iter().sum::<f64>() / delays.len() as f64);
    let composed_delay = shoulder_elbow_delay(composed, shoulder, elbow, fraction);
    let mut report = SyncReport {
        demo_delay,
        composed_delay,
        elbow_shift: 0,
    };
    let (Some(want), Some(have)) = (demo_delay, composed_delay) else {
        return report;
    };
    if want * have >= 0.0 {
        return report;
    }
    let shift = (want - have).round() as i64;
    for (j, x) in composed.iter_mut().enumerate() {
        apply_shift(x, j, elbow, shift);
    }
    report.elbow_shift = shift;
    report
}

/// What [`synchronize`] does to joint j for an elbow shift of `shift` samples: shifting the elbow
/// later holds its start longer and the others wait at their end; shifting it earlier makes the
/// others start later and the elbow wait at its end. Anything sampled like the composed joints
/// (the jerk band) is shifted with it.
pub fn apply_shift(x: &mut Vec<f64>, j: usize, elbow: usize, shift: i64) {
    let k = shift.unsigned_abs() as usize;
    let (Some(&first), Some(&last)) = (x.first(), x.last()) else {
        return;
    };
    if (j == elbow) == (shift > 0) {
        x.splice(0..0, std::iter::repeat_n(first, k));
    } else {
        x.extend(std::iter::repeat_n(last, k));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ramp that starts at `start` and lasts `len` samples in a signal of `n` samples.
    fn ramp(n: usize, start: usize, len: usize) -> Vec<f64> {
        (0..n)
            .map(|i| ((i as f64 - start as f64) / len as f64).clamp(0.0, 1.0))
            .collect()
    }

    fn arm(n: usize, shoulder_start: usize, elbow_start: usize) -> Vec<Vec<f64>> {
        vec![
            ramp(n, shoulder_start, 40),
            ramp(n, shoulder_start, 40),
            vec![0.0; n],
            ramp(n, elbow_start, 40),
        ]
    }

    #[test]
    fn onset_at_five_percent_of_peak_speed() {
        let x = ramp(100, 30, 20);
        assert_eq!(onset(&x, 0.05), Some(30));
        assert_eq!(onset(&[1.0; 10], 0.05), None);
    }

    #[test]
    fn flipped_order_is_restored_to_the_demonstrations_mean() {
        // Demonstrations: elbow 10 and 20 samples after the shoulder (mean +15).
        let demos = vec![arm(200, 20, 30), arm(200, 20, 40)];
        // Composition put the elbow 10 samples before the shoulder.
        let mut composed = arm(200, 40, 30);
        let r = synchronize(&mut composed, &demos, &[0, 1], 3, 0.05);
        assert_eq!(r.demo_delay, Some(15.0));
        assert_eq!(r.composed_delay, Some(-10.0));
        assert_eq!(r.elbow_shift, 25);
        let after = shoulder_elbow_delay(&composed, &[0, 1], 3, 0.05).unwrap();
        assert_eq!(after, 15.0);
        // Every joint kept its end points and all have the same length.
        for x in &composed {
            assert_eq!(x.len(), 225);
        }
        assert_eq!(composed[3][0], 0.0);
        assert_eq!(*composed[3].last().unwrap(), 1.0);
        assert_eq!(*composed[0].last().unwrap(), 1.0);
    }

    #[test]
    fn earlier_shift_when_the_demonstrations_lead_with_the_elbow() {
        let demos = vec![arm(200, 40, 30)];
        let mut composed = arm(200, 30, 50);
        let r = synchronize(&mut composed, &demos, &[0, 1], 3, 0.05);
        assert_eq!(r.elbow_shift, -30);
        assert_eq!(
            shoulder_elbow_delay(&composed, &[0, 1], 3, 0.05),
            Some(-10.0)
        );
    }

    #[test]
    fn same_order_is_left_alone() {
        let demos = vec![arm(200, 20, 30)];
        let mut composed = arm(200, 20, 60);
        let before = composed.clone();
        let r = synchronize(&mut composed, &demos, &[0, 1], 3, 0.05);
        assert_eq!(r.elbow_shift, 0);
        assert_eq!(composed, before);
    }
}
