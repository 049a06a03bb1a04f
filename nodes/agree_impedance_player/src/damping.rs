//! The share of a mode's damping commanded along a motion: the largest the device renders stably
//! at each posture (`agree_model::drive`). Where the arm's inertia is small for the drive's lagging
//! velocity estimate, the full damping would make it oscillate until the device's velocity limit
//! trips (a fault in the middle of an exercise, none of the patient's doing).

use crate::modes::Gains;
use agree_model::drive::stable_damping_share;
use agree_model::spline::Spline;
use agree_model::{ArmModel, DOF};

/// Spline time between the postures checked, s. At the trajectory's speed limit (1.75 rad/s) a
/// joint moves 0.044 rad between two checks; each interval takes the lower share of its ends and
/// their neighbours, so a reduction begins one check before the posture that needs it.
pub const CHECK_STEP_S: f64 = 0.025;

#[derive(Debug, Clone, PartialEq)]
pub struct DampingSchedule {
    shares: Vec<f64>,
}

/// A posture where not even the smallest share of the damping is stable.
#[derive(Debug, Clone, PartialEq)]
pub struct Unrenderable {
    pub t: f64,
    pub q: Vec<f64>,
}

impl DampingSchedule {
    /// Checks `spline` from 0 to its end with `gains` on `model`'s drive.
    pub fn plan(spline: &Spline, gains: &Gains, model: &ArmModel) -> Result<Self, Unrenderable> {
        let k: [f64; DOF] = std::array::from_fn(|i| gains.stiffness[i]);
        let d: [f64; DOF] = std::array::from_fn(|i| gains.damping[i]);
        let n = (spline.end_time() / CHECK_STEP_S).ceil() as usize + 1;
        let mut at_checks = Vec::with_capacity(n);
        for i in 0..n {
            let t = (i as f64 * CHECK_STEP_S).min(spline.end_time());
            let q = spline.sample(t).q;
            let posture: [f64; DOF] = std::array::from_fn(|j| q[j]);
            let mass = model.dynamics.mass_matrix(&posture);
            match stable_damping_share(&mass, &model.viscous_friction, &k, &d, &model.drive) {
                Some(s) => at_checks.push(s),
                None => return Err(Unrenderable { t, q }),
            }
        }
        let shares = (0..n)
            .map(|i| {
                let lo = i.saturating_sub(1);
                let hi = (i + 2).min(n);
                at_checks[lo..hi].iter().copied().fold(1.0, f64::min)
            })
            .collect();
        Ok(DampingSchedule { shares })
    }

    /// The share at spline time `t` (the last one after the end).
    pub fn at(&self, t: f64) -> f64 {
        let i = (t.max(0.0) / CHECK_STEP_S) as usize;
        self.shares[i.min(self.shares.len() - 1)]
    }

    /// The lowest share, and the span of spline time where the damping is reduced; `None` when
    /// the full damping is commanded throughout.
    pub fn reduced(&self) -> Option<(f64, f64, f64)> {
        let first = self.shares.iter().position(|&s| s < 1.0)?;
        let last = self.shares.iter().rposition(|&s| s < 1.0)?;
        let lowest = self.shares.iter().copied().fold(1.0, f64::min);
        Some((
            lowest,
            first as f64 * CHECK_STEP_S,
            (last + 1) as f64 * CHECK_STEP_S,
        ))
    }

    /// What was lowered, in words (for the log); `None` when nothing was.
    pub fn describe(&self, drive: &agree_model::drive::Drive) -> Option<String> {
        let (lowest, from, to) = self.reduced()?;
        Some(format!(
            "damping lowered to {:.0} % of the mode's between {from:.2} and {to:.2} s: the arm's \
             inertia there is too small for more with the drive's {:.0} Hz velocity estimate",
            lowest * 100.0,
            drive.velocity_cutoff_hz
        ))
    }

    /// The damping to command with `gains` at spline time `t`.
    pub fn damping(&self, gains: &Gains, t: f64) -> Vec<f64> {
        let s = self.at(t);
        gains.damping.iter().map(|d| d * s).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::limits::SafetyLimits;
    use crate::modes::AssistanceMode;
    use crate::player::Execution;
    use crate::testing::{monitor, motion, reach};
    use crate::validate::{validate, Problem};
    use agree_model::drive::{loop_radius, STABLE_RADIUS};

    // Where an exercise of the course starts, and the posture at which one of its stage-2
    // exercises made the device fault on velocity (shoulder flexion -91 deg).
    const START: [f64; 4] = [-0.3, -0.14, -0.23, 0.61];
    const FAULTED: [f64; 4] = [-0.47, -1.59, 0.16, 1.93];

    fn passive() -> Gains {
        crate::config::NODE_INFO
            .params_with::<crate::config::PlayerParams>(&[])
            .unwrap()
            .gains
            .of(AssistanceMode::PassiveAssisted)
            .clone()
    }

    fn execution(m: &ArmModel) -> Result<Execution, crate::validate::Rejection> {
        let limits = SafetyLimits::device(m);
        let v = validate(&reach(m, START, FAULTED, 4.0), &limits, m, false).unwrap();
        let mode = AssistanceMode::PassiveAssisted;
        Execution::prepare(
            &v,
            &START,
            &limits,
            m,
            &motion(),
            mode,
            &passive(),
            monitor(),
        )
    }

    #[test]
    fn the_damping_is_lowered_only_where_the_full_one_is_unstable() {
        let m = ArmModel::from_defaults();
        let g = passive();
        let e = execution(&m).unwrap();
        let (lowest, from, to) = e.damping.reduced().expect("lowered near the end");
        let said = e.damping.describe(&m.drive).unwrap();
        assert!(said.contains(&format!("{:.0} %", lowest * 100.0)), "{said}");
        assert!((0.1..1.0).contains(&lowest), "{lowest}");
        assert_eq!(e.damping.at(0.0), 1.0);
        assert!(from > 0.5 && to > e.duration() - 1e-9, "{from}..{to}");
        // What is commanded is the share of the mode's damping, full at the start.
        assert_eq!(e.setpoint(0.0).unwrap().damping, g.damping);
        let end = e.setpoint(e.duration()).unwrap();
        assert_eq!(
            end.damping,
            g.damping.iter().map(|d| d * lowest).collect::<Vec<_>>()
        );
        // Every posture along the motion is stable with the damping commanded there.
        let k: [f64; 4] = std::array::from_fn(|i| g.stiffness[i]);
        let mut t = 0.0;
        while t <= e.duration() {
            let s = e.setpoint(t).unwrap();
            let q: [f64; 4] = std::array::from_fn(|i| s.q[i]);
            let d: [f64; 4] = std::array::from_fn(|i| s.damping[i]);
            let mass = m.dynamics.mass_matrix(&q);
            let r = loop_radius(&mass, &m.viscous_friction, &k, &d, &m.drive);
            assert!(r <= STABLE_RADIUS, "t = {t:.3} s: radius {r}");
            t += 0.01;
        }
    }

    #[test]
    fn a_motion_the_drive_cannot_damp_anywhere_is_rejected_by_its_posture() {
        let mut m = ArmModel::from_defaults();
        m.drive.velocity_cutoff_hz = 2.0;
        let e = execution(&m).err().expect("rejected");
        assert!(matches!(e.problem, Problem::Unrenderable { .. }), "{e}");
        let text = e.to_string();
        assert!(
            text.contains("cannot damp the arm stably") && text.contains("2 Hz velocity estimate"),
            "{text}"
        );
    }
}
