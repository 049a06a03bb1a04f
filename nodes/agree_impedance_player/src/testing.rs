//! Fixtures of the unit tests.

use crate::trajectory::Trajectory;
use agree_model::ArmModel;

/// A minimum-jerk reach between two postures over `duration`, at 100 Hz, from rest to rest.
pub fn reach(m: &ArmModel, from: [f64; 4], to: [f64; 4], duration: f64) -> Trajectory {
    let n = (duration * 100.0) as usize;
    let mj = |s: f64| 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
    Trajectory {
        joint_names: m.joint_names.clone(),
        t: (0..=n).map(|k| k as f64 / 100.0).collect(),
        q: (0..=n)
            .map(|k| {
                let s = mj(k as f64 / n as f64);
                (0..4).map(|i| from[i] + (to[i] - from[i]) * s).collect()
            })
            .collect(),
        qd: None,
    }
}
