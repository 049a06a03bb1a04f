//! One execution of a validated trajectory, as a state machine on plain data: a soft start from
//! the arm's posture to the first point, the trajectory, a gradual stop if it does not end at
//! rest; at every cycle the setpoint (checked once more against the limits) and the monitor's
//! verdict. The node runs it at 1 kHz; tests run it against a model of the arm.

use crate::damping::DampingSchedule;
use crate::limits::SafetyLimits;
use crate::modes::{velocity_reference, AssistanceMode, Gains};
use crate::monitor::{Abort, Monitor, MonitorParams, Summary};
use crate::validate::{check_spline, Part, Problem, Rejection, Validated};
use agree_model::spline::{Sample, Spline};
use agree_model::ArmModel;
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionParams {
    /// Shortest soft start, s.
    pub soft_start_min_s: f64,
    /// Share of the speed and acceleration limits a soft start or stop may use.
    pub transition_share: f64,
}

/// One impedance setpoint.
#[derive(Debug, Clone, PartialEq)]
pub struct Setpoint {
    pub t: f64,
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    pub stiffness: Vec<f64>,
    pub damping: Vec<f64>,
}

/// What the arm does now.
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    pub q: Vec<f64>,
    pub qd: Vec<f64>,
    /// Interaction torque per joint (the device's torque sensors), N m.
    pub tau: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// Send this setpoint.
    Command(Setpoint),
    /// The trajectory is done: hold at its end.
    Finished(Summary),
    /// A threshold was passed for too long: hold where the arm is.
    Aborted(Abort, Summary),
    /// The setpoint guard refused what the trajectory gave (not the patient's doing).
    Guard(String, Summary),
    /// The arm left a goal's path tolerance: hold where the arm is.
    PathTolerance(PathViolation, Summary),
}

pub struct Execution {
    spline: Spline,
    /// Spline time at which the trajectory proper starts (after the soft start).
    pub trajectory_start: f64,
    mode: AssistanceMode,
    gains: Gains,
    /// The share of `gains.damping` commanded along `spline` (the device renders no more there).
    pub damping: DampingSchedule,
    limits: SafetyLimits,
    monitor: Monitor,
    finished: bool,
    last_sent: Option<(f64, Vec<f64>)>,
    /// The device has reported impedance mode since the start (see `cycle`).
    pub(crate) device_followed: bool,
    /// How late the joint states have been arriving (see `cycle`).
    pub(crate) link: crate::link::LinkWatch,
    /// A cancel's gradual stop: from this time, this spline (its own time from 0).
    stop: Option<(f64, Spline)>,
    /// |setpoint - measured| a goal allows per joint while moving, rad; 0 = not checked.
    path_tolerance: Vec<f64>,
    model: ArmModel,
    transition_share: f64,
}

/// The path tolerance a goal set, and how far the arm was outside it.
#[derive(Debug, Clone, PartialEq)]
pub struct PathViolation {
    pub joint: String,
    pub error: f64,
    pub tolerance: f64,
}

/// A deceleration from `from` to rest within `share` of the limits, checked like a trajectory.
fn stop_from(
    from: &Sample,
    limits: &SafetyLimits,
    share: f64,
    model: &ArmModel,
) -> Result<Spline, Rejection> {
    let n = from.q.len();
    let mut t_stop: f64 = 0.2;
    for i in 0..n {
        t_stop = t_stop.max(2.0 * from.qd[i].abs() / (share * limits.max_acceleration[i]));
    }
    let end = Sample {
        q: (0..n)
            .map(|i| from.q[i] + 0.5 * from.qd[i] * t_stop)
            .collect(),
        qd: vec![0.0; n],
        qdd: vec![0.0; n],
    };
    let stop = Spline::transition(from, &end, 0.0, t_stop);
    match check_spline(&stop, limits, model).0 {
        Some(r) => Err(r),
        None => Ok(stop),
    }
}

/// After the last point the final setpoint is held until the arm is this close (rad) and this
/// slow (rad/s), at most `SETTLE_MAX_S`; the device then holds a posture that is the target's.
const SETTLE_ERROR: f64 = 0.005;
const SETTLE_SPEED: f64 = 0.02;
const SETTLE_MAX_S: f64 = 1.0;
/// The shortest lead from the arm's posture to the first point, s.
const SHORTEST_LEAD_S: f64 = 0.02;

impl Execution {
    /// Prepares the motion from the arm's posture `q_now`: the soft start is sized to stay well
    /// inside the limits and checked like the trajectory itself.
    #[allow(clippy::too_many_arguments)]
    pub fn prepare(
        validated: &Validated,
        q_now: &[f64],
        limits: &SafetyLimits,
        model: &ArmModel,
        motion: &MotionParams,
        mode: AssistanceMode,
        gains: &Gains,
        monitor: MonitorParams,
    ) -> Result<Execution, Rejection> {
        let names = &limits.joint_names;
        if !limits.contains(q_now) {
            let i = (0..names.len())
                .find(|&i| q_now[i] < limits.min[i] || q_now[i] > limits.max[i])
                .unwrap_or(0);
            return Err(Rejection {
                point: 0,
                t: 0.0,
                part: Part::SoftStart,
                problem: Problem::StartOutsideRange {
                    joint: names[i].clone(),
                    q: q_now[i],
                    min: limits.min[i],
                    max: limits.max[i],
                },
            });
        }
        let main = &validated.spline;
        let first = main.first();
        let rest = Sample {
            q: q_now.to_vec(),
            qd: vec![0.0; q_now.len()],
            qdd: vec![0.0; q_now.len()],
        };
        // Rest to rest a quintic peaks at 1.875 D/T in speed and 5.77 D/T^2 in acceleration.
        let share = motion.transition_share;
        // Never shorter than a few cycles: a goal whose first point is the arm's posture (no
        // shortest soft start) still begins on a spline, not with a step.
        let mut duration = motion.soft_start_min_s.max(SHORTEST_LEAD_S);
        for i in 0..names.len() {
            let d = (first.q[i] - q_now[i]).abs();
            duration = duration
                .max(1.875 * d / (share * limits.max_velocity[i]))
                .max((5.77 * d / (share * limits.max_acceleration[i])).sqrt());
        }
        let mut lead = Spline::transition(&rest, &first, 0.0, duration);
        for _ in 0..12 {
            if check_spline(&lead, limits, model).0.is_none() {
                break;
            }
            duration *= 1.25;
            lead = Spline::transition(&rest, &first, 0.0, duration);
        }
        if let Some(r) = check_spline(&lead, limits, model).0 {
            return Err(r.in_part(Part::SoftStart));
        }
        let mut spline = main.clone().after(lead);
        // A gradual stop when the trajectory ends in motion (seed 000: no sudden stop).
        let last = spline.last();
        if last.qd.iter().any(|v| v.abs() > 1e-6) {
            let stop = stop_from(&last, limits, share, model).map_err(|r| r.in_part(Part::Stop))?;
            spline = stop.after(spline);
        }
        let damping = DampingSchedule::plan(&spline, gains, model).map_err(|u| {
            let end = duration + main.end_time();
            Rejection {
                point: 0,
                t: (u.t - duration).max(0.0),
                part: if u.t < duration {
                    Part::SoftStart
                } else if u.t > end + 1e-9 {
                    Part::Stop
                } else {
                    Part::Trajectory
                },
                problem: Problem::Unrenderable {
                    q: u.q,
                    joint_names: names.clone(),
                    velocity_cutoff_hz: model.drive.velocity_cutoff_hz,
                },
            }
        })?;
        Ok(Execution {
            trajectory_start: duration,
            spline,
            mode,
            gains: gains.clone(),
            damping,
            limits: limits.clone(),
            monitor: Monitor::new(monitor, names),
            finished: false,
            last_sent: None,
            device_followed: false,
            link: Default::default(),
            stop: None,
            path_tolerance: vec![0.0; names.len()],
            model: model.clone(),
            transition_share: share,
        })
    }

    pub fn duration(&self) -> f64 {
        match &self.stop {
            Some((t0, stop)) => t0 + stop.end_time(),
            None => self.spline.end_time(),
        }
    }

    /// Checks |setpoint - measured| against these per-joint tolerances (0 = not checked) while
    /// the motion lasts, as a FollowJointTrajectory goal's path tolerance.
    pub fn set_path_tolerance(&mut self, tolerance: Vec<f64>) {
        assert_eq!(tolerance.len(), self.path_tolerance.len(), "one per joint");
        self.path_tolerance = tolerance;
    }

    /// From `t` on, decelerate to rest within the limits instead of following the trajectory: a
    /// cancel never stops the arm abruptly. False when no stop fits the limits (the caller ends
    /// the execution and the device holds where the arm is).
    pub fn stop_gradually(&mut self, t: f64) -> bool {
        if self.stop.is_some() {
            return true;
        }
        let now = self.sample(t);
        match stop_from(&now, &self.limits, self.transition_share, &self.model) {
            Ok(stop) => {
                self.stop = Some((t, stop));
                true
            }
            Err(_) => false,
        }
    }

    /// Whether a gradual stop replaced the rest of the trajectory.
    pub fn stopping(&self) -> bool {
        self.stop.is_some()
    }

    fn sample(&self, t: f64) -> Sample {
        match &self.stop {
            Some((t0, stop)) if t >= *t0 => stop.sample(t - t0),
            _ => self.spline.sample(t),
        }
    }

    /// What the monitor measured so far.
    pub fn summary(&self) -> Summary {
        self.monitor.summary()
    }

    /// The setpoint at `t` (s since the start of the motion), or why not.
    pub fn setpoint(&self, t: f64) -> Result<Setpoint, String> {
        let s = self.sample(t);
        // Validated already; this guard is for what reaches the wire.
        let too_fast = (0..s.qd.len()).any(|i| s.qd[i].abs() > self.limits.max_velocity[i] * 1.01);
        if !self.limits.contains(&s.q)
            || too_fast
            || s.q.iter().chain(&s.qd).any(|x| !x.is_finite())
        {
            return Err(format!(
                "setpoint at t = {t:.3} s outside the limits: q {:?}, qd {:?}",
                s.q, s.qd
            ));
        }
        Ok(Setpoint {
            t,
            qd: velocity_reference(self.mode, &s.qd),
            q: s.q,
            stiffness: self.gains.stiffness.clone(),
            // A cancel's stop keeps the share where it began: it moves the arm very little.
            damping: self
                .damping
                .damping(&self.gains, self.stop.as_ref().map_or(t, |s| t.min(s.0))),
        })
    }

    /// One cycle at `t` with the arm's measured state.
    pub fn step(&mut self, t: f64, m: &Measured) -> Step {
        if self.finished {
            return Step::Finished(self.monitor.summary());
        }
        let setpoint = match self.setpoint(t) {
            Ok(s) => s,
            Err(reason) => {
                self.finished = true;
                return Step::Guard(reason, self.monitor.summary());
            }
        };
        // Watched from the first cycle: the soft start begins where the arm is, so its error
        // and the patient's torque mean the same as later.
        if let Some(a) = self.monitor.update(t, &setpoint.q, &m.q, &m.qd, &m.tau) {
            self.finished = true;
            return Step::Aborted(a, self.monitor.summary());
        }
        if !self.stopping() && t <= self.duration() {
            let outside = (0..m.q.len()).find(|&i| {
                let tol = self.path_tolerance[i];
                tol > 0.0 && (setpoint.q[i] - m.q[i]).abs() > tol
            });
            if let Some(i) = outside {
                self.finished = true;
                let v = PathViolation {
                    joint: self.limits.joint_names[i].clone(),
                    error: (setpoint.q[i] - m.q[i]).abs(),
                    tolerance: self.path_tolerance[i],
                };
                return Step::PathTolerance(v, self.monitor.summary());
            }
        }
        if t > self.duration() {
            let settled = (0..m.q.len()).all(|i| {
                (setpoint.q[i] - m.q[i]).abs() < SETTLE_ERROR && m.qd[i].abs() < SETTLE_SPEED
            });
            if settled || t > self.duration() + SETTLE_MAX_S {
                self.finished = true;
                return Step::Finished(self.monitor.summary());
            }
        }
        // No jump between consecutive setpoints: never more than the speed limit allows for
        // the time between them.
        if let Some((t0, q0)) = &self.last_sent {
            let dt = (t - t0).max(0.0);
            if let Some(i) = (0..q0.len())
                .find(|&i| (setpoint.q[i] - q0[i]).abs() > self.limits.max_velocity[i] * dt + 1e-6)
            {
                self.finished = true;
                let reason = format!(
                    "setpoint step of {:.4} rad on joint {i} in {:.1} ms, faster than its limit \
                     {:.2} rad/s",
                    setpoint.q[i] - q0[i],
                    dt * 1e3,
                    self.limits.max_velocity[i]
                );
                return Step::Guard(reason, self.monitor.summary());
            }
        }
        self.last_sent = Some((t, setpoint.q.clone()));
        Step::Command(setpoint)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::monitor::AbortKind;
    use crate::testing::{gains, monitor, reach};
    use crate::trajectory::Trajectory;
    use crate::validate::validate;

    fn setup() -> (ArmModel, SafetyLimits, Validated) {
        let m = ArmModel::from_defaults();
        let limits = SafetyLimits::device(&m);
        let tr = reach(&m, [-0.3, -0.3, 0.0, 0.6], [-0.5, -1.0, 0.2, 1.2], 3.0);
        let v = validate(&tr, &limits, &m, false).unwrap();
        (m, limits, v)
    }

    /// The execution of `v` from `q` with the tests' gains, monitor and default motion.
    fn prepare(
        m: &ArmModel,
        limits: &SafetyLimits,
        v: &Validated,
        q: &[f64],
        mode: AssistanceMode,
    ) -> Result<Execution, Rejection> {
        Execution::prepare(
            v,
            q,
            limits,
            m,
            &crate::testing::motion(),
            mode,
            &gains(),
            monitor(),
        )
    }

    #[test]
    fn soft_start_trajectory_and_finish_with_an_arm_that_follows() {
        let (m, limits, v) = setup();
        let q_now = vec![-0.1, -0.1, 0.1, 0.3];
        let mut e = prepare(&m, &limits, &v, &q_now, AssistanceMode::PassiveAssisted).unwrap();
        assert!(e.trajectory_start >= 1.0);
        let first = e.setpoint(0.0).unwrap();
        assert_eq!(first.q, q_now);
        assert!(first.qd.iter().all(|v| v.abs() < 1e-12));
        let mut t = 0.0;
        let last;
        let mut prev: Option<Setpoint> = None;
        loop {
            let s = e.setpoint(t).unwrap();
            let arm = Measured {
                q: s.q.clone(),
                qd: s.qd.clone(),
                tau: vec![0.0; 4],
            };
            match e.step(t, &arm) {
                Step::Command(c) => {
                    assert!(limits.contains(&c.q));
                    // Continuous at 1 kHz: no jump in position or velocity.
                    if let Some(p) = &prev {
                        for i in 0..4 {
                            assert!((c.q[i] - p.q[i]).abs() < 2e-3, "t = {t}");
                            assert!((c.qd[i] - p.qd[i]).abs() < 2e-2, "t = {t}");
                        }
                    }
                    prev = Some(c);
                }
                other => {
                    last = other;
                    break;
                }
            }
            t += 1e-3;
        }
        let Step::Finished(summary) = last else {
            panic!("{last:?}");
        };
        assert!(summary.max_tracking_error.iter().all(|e| *e < 1e-12));
        assert!((t - e.duration()).abs() < 2e-3);
        let end = e.setpoint(e.duration()).unwrap();
        assert!(end.qd.iter().all(|v| v.abs() < 1e-9), "ends at rest");
    }

    #[test]
    fn a_trajectory_that_ends_in_motion_gets_a_gradual_stop() {
        let m = ArmModel::from_defaults();
        let limits = SafetyLimits::device(&m);
        // A constant 0.2 rad/s on the elbow for 1 s: it ends moving.
        let tr = Trajectory {
            joint_names: m.joint_names.clone(),
            t: (0..=100).map(|k| k as f64 / 100.0).collect(),
            q: (0..=100)
                .map(|k| vec![-0.3, -0.3, 0.0, 0.6 + 0.2 * k as f64 / 100.0])
                .collect(),
            qd: Some(vec![vec![0.0, 0.0, 0.0, 0.2]; 101]),
        };
        let v = validate(&tr, &limits, &m, false).unwrap();
        let e = prepare(
            &m,
            &limits,
            &v,
            &v.spline.first().q,
            AssistanceMode::PassiveAssisted,
        )
        .unwrap();
        let end = e.setpoint(e.duration()).unwrap();
        assert!(end.qd.iter().all(|x| x.abs() < 1e-9), "{end:?}");
        assert!(e.duration() > e.trajectory_start + 1.0);
        // The stop decelerates within the limits, without a jump.
        let mut prev = e.setpoint(e.trajectory_start + 1.0).unwrap();
        let mut t = e.trajectory_start + 1.0;
        while t < e.duration() {
            t += 1e-3;
            let s = e.setpoint(t).unwrap();
            assert!((s.qd[3] - prev.qd[3]).abs() <= limits.max_acceleration[3] * 1e-3 + 1e-9);
            assert!(s.qd[3] >= -1e-9);
            prev = s;
        }
    }

    #[test]
    fn an_arm_that_does_not_move_aborts_on_tracking() {
        let (m, limits, v) = setup();
        let q0 = v.spline.first().q;
        let mut e = prepare(&m, &limits, &v, &q0, AssistanceMode::PassiveAssisted).unwrap();
        let still = Measured {
            q: q0.clone(),
            qd: vec![0.0; 4],
            tau: vec![0.0; 4],
        };
        let mut t = 0.0;
        let abort = loop {
            match e.step(t, &still) {
                Step::Command(_) => t += 1e-3,
                Step::Aborted(a, s) => break (a, s),
                other => panic!("ended without the tracking abort: {other:?}"),
            }
        };
        assert_eq!(abort.0.kind, AbortKind::Tracking);
        assert!(abort.1.max_tracking_error.iter().any(|e| *e > 0.1));
        assert!(matches!(e.step(t + 1.0, &still), Step::Finished(_)));
    }

    #[test]
    fn an_arm_outside_the_range_is_refused_before_any_motion() {
        let (m, limits, v) = setup();
        let mut q = v.spline.first().q;
        q[3] = limits.max[3] + 0.05;
        let e = prepare(&m, &limits, &v, &q, AssistanceMode::PassiveAssisted)
            .err()
            .unwrap();
        assert!(
            matches!(e.problem, Problem::StartOutsideRange { .. })
                && e.to_string().contains("bring it into the range"),
            "{e}"
        );
    }

    #[test]
    fn the_resistive_mode_sends_no_velocity_reference() {
        let (m, limits, v) = setup();
        let e = prepare(
            &m,
            &limits,
            &v,
            &v.spline.first().q,
            AssistanceMode::ActiveResistive,
        )
        .unwrap();
        let s = e.setpoint(e.trajectory_start + 1.5).unwrap();
        assert!(s.qd.iter().all(|v| *v == 0.0));
        assert!(s.q.iter().any(|q| q.abs() > 0.0));
    }
}
