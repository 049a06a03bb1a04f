//! The teaching session's bookkeeping: joint states and markers in, repetitions out, and the
//! demonstration set once the session has its repetitions. No DDS and no clock (times are the
//! samples' own), so the node and an in-process course cut the same repetitions.

use crate::config::SessionParams;
use agree_data::segment::Segmenter;
use agree_data::{DemoSet, Repetition};

/// A repetition just cut, and how.
#[derive(Debug, Clone, PartialEq)]
pub struct Recorded {
    pub rep: u32,
    pub duration_s: f64,
    pub samples: usize,
    /// Ended by a `stop` marker rather than by the detector.
    pub by_marker: bool,
}

/// The demonstrations of a finished teaching session.
#[derive(Debug, Clone, PartialEq)]
pub struct Taught {
    pub set: DemoSet,
    /// Source time of each repetition's first sample, ns.
    pub starts_ns: Vec<i64>,
}

#[derive(Debug, Clone)]
pub struct Teaching {
    seg: Segmenter,
    wanted: usize,
    reps: Vec<(Repetition, i64)>,
    joint_names: Vec<String>,
}

impl Teaching {
    pub fn new(p: &SessionParams) -> Teaching {
        Teaching {
            seg: Segmenter::new(p.segment.clone()),
            wanted: p.repetitions as usize,
            reps: Vec::new(),
            joint_names: Vec::new(),
        }
    }

    /// One joint state (its stamp in s); the repetition it ended, if any.
    pub fn on_joint_state(
        &mut self,
        stamp_s: f64,
        names: &[String],
        q: &[f64],
        qd: &[f64],
    ) -> Option<Recorded> {
        if self.joint_names.is_empty() {
            self.joint_names = names.to_vec();
        }
        let rep = self.seg.push(stamp_s, q, qd)?;
        // The source time of its first sample: detection comes still_s after its end.
        let start_ns = (self.seg.last_start() * 1e9).round() as i64;
        Some(self.keep(rep, start_ns, false))
    }

    /// A `start` or `stop` marker at `at_ns`; the repetition a stop ended, if any.
    pub fn on_marker(&mut self, marker: &str, at_ns: u64) -> Result<Option<Recorded>, String> {
        let t = at_ns as f64 * 1e-9;
        match marker.trim() {
            "start" => {
                self.seg.mark_start(t);
                Ok(None)
            }
            "stop" => Ok(self.seg.mark_stop(t).map(|rep| {
                let start_ns = at_ns as i64 - (rep.duration() * 1e9) as i64;
                self.keep(rep, start_ns, true)
            })),
            other => Err(format!("marker `{other}`: expected start or stop")),
        }
    }

    fn keep(&mut self, rep: Repetition, start_ns: i64, by_marker: bool) -> Recorded {
        let recorded = Recorded {
            rep: rep.rep,
            duration_s: rep.duration(),
            samples: rep.time.len(),
            by_marker,
        };
        self.reps.push((rep, start_ns));
        recorded
    }

    /// With all repetitions in, the demonstrations (once); `None` before.
    pub fn take_complete(&mut self) -> Option<Taught> {
        if self.reps.len() < self.wanted {
            return None;
        }
        let (repetitions, starts_ns) = self.reps.drain(..).unzip();
        Some(Taught {
            set: DemoSet {
                joint_names: self.joint_names.clone(),
                repetitions,
            },
            starts_ns,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{RecorderParams, NODE_INFO};

    fn session(repetitions: u32) -> SessionParams {
        let mut p = NODE_INFO
            .resolve::<RecorderParams>(["agree_recorder"])
            .unwrap()
            .params
            .session;
        p.repetitions = repetitions;
        p
    }

    /// Still, then a 1 s minimum-jerk swing of the first joint out and back, then still.
    fn swing(t0: f64) -> impl Iterator<Item = (f64, [f64; 2], [f64; 2])> {
        (0..3000).map(move |k| {
            let t = k as f64 * 1e-3;
            let u = ((t - 0.5) / 1.0).clamp(0.0, 1.0);
            let (s, ds) = (
                (std::f64::consts::TAU * u).cos() * -0.5 + 0.5,
                (std::f64::consts::TAU * u).sin() * std::f64::consts::PI,
            );
            (t0 + t, [0.6 * s, 0.0], [0.6 * ds, 0.0])
        })
    }

    #[test]
    fn repetitions_come_out_and_the_set_once_all_are_in() {
        let names = ["a", "b"].map(String::from).to_vec();
        let mut teaching = Teaching::new(&session(2));
        let mut recorded = Vec::new();
        for (i, t0) in [0.0, 3.0].into_iter().enumerate() {
            for (t, q, qd) in swing(t0) {
                if let Some(r) = teaching.on_joint_state(t, &names, &q, &qd) {
                    recorded.push(r);
                }
            }
            assert_eq!(recorded.len(), i + 1, "repetition {} cut", i + 1);
            assert_eq!(teaching.take_complete().is_some(), i == 1);
        }
        assert!(recorded.iter().all(|r| !r.by_marker && r.samples > 900));
        assert_eq!(teaching.take_complete(), None, "handed over once");
    }

    #[test]
    fn markers_cut_a_repetition_and_a_wrong_one_is_named() {
        let names = ["a", "b"].map(String::from).to_vec();
        let mut teaching = Teaching::new(&session(1));
        teaching.on_marker("start", 500_000_000).unwrap();
        for (t, q, qd) in swing(0.0).take(2000) {
            teaching.on_joint_state(t, &names, &q, &qd);
        }
        let r = teaching
            .on_marker(" stop ", 2_000_000_000)
            .unwrap()
            .unwrap();
        assert!(r.by_marker && r.rep == 1);
        let taught = teaching.take_complete().unwrap();
        assert_eq!(taught.set.joint_names, names);
        assert_eq!(taught.starts_ns.len(), 1);
        let e = teaching.on_marker("pause", 0).unwrap_err();
        assert!(e.contains("`pause`"), "{e}");
    }
}
