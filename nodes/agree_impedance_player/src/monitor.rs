//! Watching what the arm really does during playback: tracking error per joint, the interaction
//! torque the patient exerts (the device's torque sensors), and whether the patient followed or
//! resisted. Passing a threshold for longer than its hold time asks for an abort to hold.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MonitorParams {
    /// rad per joint.
    pub max_tracking_error: Vec<f64>,
    /// s above the tracking threshold before an abort.
    pub tracking_hold_s: f64,
    /// N m per joint.
    pub max_interaction_torque: Vec<f64>,
    /// s above the torque threshold before an abort.
    pub torque_hold_s: f64,
    /// Net mechanical work of the patient on the arm that counts as following (> +work) or
    /// resisting (< -work), J.
    pub behaviour_work_j: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AbortKind {
    Tracking,
    Torque,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Abort {
    pub kind: AbortKind,
    pub joint: usize,
    pub value: f64,
    pub reason: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Behaviour {
    Passive,
    Followed,
    Resisted,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub rms_tracking_error: Vec<f64>,
    pub max_tracking_error: Vec<f64>,
    pub peak_interaction_torque: f64,
    /// J: the patient's torque times the joint rate, integrated.
    pub patient_work: f64,
    pub behaviour: Behaviour,
    pub samples: usize,
}

pub struct Monitor {
    params: MonitorParams,
    names: Vec<String>,
    tracking_since: Vec<Option<f64>>,
    torque_since: Vec<Option<f64>>,
    sum_sq: Vec<f64>,
    max_err: Vec<f64>,
    peak_torque: f64,
    work: f64,
    last_t: Option<f64>,
    samples: usize,
}

impl Monitor {
    pub fn new(params: MonitorParams, names: &[String]) -> Monitor {
        let n = names.len();
        Monitor {
            params,
            names: names.to_vec(),
            tracking_since: vec![None; n],
            torque_since: vec![None; n],
            sum_sq: vec![0.0; n],
            max_err: vec![0.0; n],
            peak_torque: 0.0,
            work: 0.0,
            last_t: None,
            samples: 0,
        }
    }

    /// One measurement at time `t` against the reference `q_ref`; `tau` is the interaction
    /// torque (the patient's on the device). Returns an abort once a threshold has been passed
    /// for longer than its hold time.
    pub fn update(
        &mut self,
        t: f64,
        q_ref: &[f64],
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
    ) -> Option<Abort> {
        let dt = self.last_t.map_or(0.0, |l| (t - l).max(0.0));
        self.last_t = Some(t);
        self.samples += 1;
        let mut abort = None;
        for i in 0..self.names.len() {
            let e = q_ref[i] - q[i];
            self.sum_sq[i] += e * e;
            self.max_err[i] = self.max_err[i].max(e.abs());
            let torque = tau.get(i).copied().unwrap_or(0.0);
            self.peak_torque = self.peak_torque.max(torque.abs());
            self.work += torque * qd[i] * dt;
            let over = |since: &mut Option<f64>, is_over: bool| -> Option<f64> {
                match (is_over, *since) {
                    (false, _) => {
                        *since = None;
                        None
                    }
                    (true, None) => {
                        *since = Some(t);
                        Some(0.0)
                    }
                    (true, Some(s)) => Some(t - s),
                }
            };
            let p = &self.params;
            if let Some(d) = over(
                &mut self.tracking_since[i],
                e.abs() > p.max_tracking_error[i],
            ) {
                if d >= p.tracking_hold_s && abort.is_none() {
                    abort = Some(Abort {
                        kind: AbortKind::Tracking,
                        joint: i,
                        value: e.abs(),
                        reason: format!(
                            "{}: tracking error {:.1} deg above {:.1} deg for {:.0} ms",
                            self.names[i],
                            e.abs().to_degrees(),
                            p.max_tracking_error[i].to_degrees(),
                            d * 1e3
                        ),
                    });
                }
            }
            if let Some(d) = over(
                &mut self.torque_since[i],
                torque.abs() > p.max_interaction_torque[i],
            ) {
                if d >= p.torque_hold_s && abort.is_none() {
                    abort = Some(Abort {
                        kind: AbortKind::Torque,
                        joint: i,
                        value: torque.abs(),
                        reason: format!(
                            "{}: interaction torque {:.2} N m above {:.2} N m for {:.0} ms",
                            self.names[i],
                            torque.abs(),
                            p.max_interaction_torque[i],
                            d * 1e3
                        ),
                    });
                }
            }
        }
        abort
    }

    pub fn summary(&self) -> Summary {
        let n = self.samples.max(1) as f64;
        let w = self.params.behaviour_work_j;
        Summary {
            rms_tracking_error: self.sum_sq.iter().map(|s| (s / n).sqrt()).collect(),
            max_tracking_error: self.max_err.clone(),
            peak_interaction_torque: self.peak_torque,
            patient_work: self.work,
            behaviour: if self.work > w {
                Behaviour::Followed
            } else if self.work < -w {
                Behaviour::Resisted
            } else {
                Behaviour::Passive
            },
            samples: self.samples,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> MonitorParams {
        MonitorParams {
            max_tracking_error: vec![0.1, 0.1],
            tracking_hold_s: 0.2,
            max_interaction_torque: vec![5.0, 5.0],
            torque_hold_s: 0.1,
            behaviour_work_j: 0.5,
        }
    }

    fn names() -> Vec<String> {
        vec!["a".into(), "b".into()]
    }

    #[test]
    fn an_error_must_last_its_hold_time_to_abort() {
        let mut m = Monitor::new(params(), &names());
        // Over the threshold for 0.15 s, back under: no abort.
        for k in 0..=150 {
            let t = k as f64 * 1e-3;
            assert!(m
                .update(t, &[0.2, 0.0], &[0.0, 0.0], &[0.0; 2], &[0.0; 2])
                .is_none());
        }
        assert!(m
            .update(0.151, &[0.0; 2], &[0.0; 2], &[0.0; 2], &[0.0; 2])
            .is_none());
        // Over again from 0.2 s: the abort comes at 0.4 s, not before.
        let mut fired = None;
        for k in 200..=500 {
            let t = k as f64 * 1e-3;
            if let Some(a) = m.update(t, &[0.0, 0.15], &[0.0; 2], &[0.0; 2], &[0.0; 2]) {
                fired = Some((t, a));
                break;
            }
        }
        let (t, a) = fired.unwrap();
        assert!((t - 0.4).abs() < 1e-9, "{t}");
        assert_eq!((a.kind, a.joint), (AbortKind::Tracking, 1));
        assert!(
            a.reason.starts_with("b: tracking error 8.6 deg"),
            "{}",
            a.reason
        );
        let s = m.summary();
        assert!((s.max_tracking_error[0] - 0.2).abs() < 1e-12);
    }

    #[test]
    fn torque_aborts_and_the_patients_work_tells_the_behaviour() {
        let mut m = Monitor::new(params(), &names());
        let mut fired = None;
        for k in 0..=200 {
            let t = k as f64 * 1e-3;
            if let Some(a) = m.update(t, &[0.0; 2], &[0.0; 2], &[1.0, 0.0], &[-6.0, 0.0]) {
                fired = Some((t, a));
                break;
            }
        }
        let (t, a) = fired.unwrap();
        assert!((t - 0.1).abs() < 1e-9);
        assert_eq!(a.kind, AbortKind::Torque);
        // -6 N m against +1 rad/s for 0.1 s: -0.6 J, resisting.
        let s = m.summary();
        assert_eq!(s.behaviour, Behaviour::Resisted);
        assert!((s.patient_work + 0.6).abs() < 1e-9);
        assert_eq!(s.peak_interaction_torque, 6.0);
        let mut helper = Monitor::new(params(), &names());
        for k in 0..1000 {
            helper.update(
                k as f64 * 1e-3,
                &[0.0; 2],
                &[0.0; 2],
                &[1.0, 0.0],
                &[1.0, 0.0],
            );
        }
        assert_eq!(helper.summary().behaviour, Behaviour::Followed);
    }
}
