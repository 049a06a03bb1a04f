//! Cutting a therapist's repetitions out of a joint-state stream: a repetition starts when the
//! joint speed norm stays above a start threshold for a moment, and ends when it stays below a
//! lower stop threshold (hysteresis) for a while; too-short movements are dropped. Explicit
//! start/stop markers override the detector.

use crate::Repetition;
use serde::{Deserialize, Deserializer};

/// The detector's thresholds, as the recorder's `session.segment` parameters hold them
/// (`config/recorder.yaml`, their one set of defaults).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentParams {
    /// rad/s, the norm over the joints.
    pub start_speed: f64,
    pub stop_speed: f64,
    pub start_hold_s: f64,
    pub still_s: f64,
    pub min_duration_s: f64,
    pub pre_roll_s: f64,
    /// A repetition ends only back within this of its first posture (every joint), rad;
    /// 0 = anywhere. A pause at a via posture then cannot end it, however long. Given in
    /// degrees, as `return_deg`.
    #[serde(rename = "return_deg", deserialize_with = "radians_of_degrees")]
    pub return_tolerance: f64,
}

fn radians_of_degrees<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    f64::deserialize(d).map(f64::to_radians)
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum State {
    Idle,
    /// Above the start speed since this time.
    Arming(f64),
    Moving,
    /// Below the stop speed since this time; back above it since the second, if it is now: a
    /// return shorter than the start hold is not movement (an encoder tick of a resting arm
    /// shows as a 20 ms speed pulse).
    Settling(f64, Option<f64>),
}

/// Streaming segmenter. Feed samples in time order; finished repetitions come out.
#[derive(Debug, Clone)]
pub struct Segmenter {
    p: SegmentParams,
    state: State,
    /// Recent samples (time, position) for the pre-roll and the repetition being recorded.
    buffer: Vec<(f64, Vec<f64>)>,
    start: f64,
    /// Set by an explicit start marker: only a stop marker ends the repetition.
    marked: bool,
    next_rep: u32,
    /// Time of the first sample of the last repetition out.
    last_start: f64,
}

impl Segmenter {
    pub fn new(p: SegmentParams) -> Segmenter {
        Segmenter {
            p,
            state: State::Idle,
            buffer: Vec::new(),
            start: 0.0,
            marked: false,
            next_rep: 1,
            last_start: f64::NAN,
        }
    }

    /// When the last repetition out started, on the samples' clock (its times start at 0).
    pub fn last_start(&self) -> f64 {
        self.last_start
    }

    pub fn recording(&self) -> bool {
        matches!(self.state, State::Moving | State::Settling(..))
    }

    fn begin(&mut self, t: f64) {
        self.start = t - self.p.pre_roll_s;
        self.buffer.retain(|(ts, _)| *ts >= self.start);
        self.state = State::Moving;
    }

    /// Close the repetition at time `end` (samples after it are dropped).
    fn end(&mut self, end: f64) -> Option<Repetition> {
        self.state = State::Idle;
        self.marked = false;
        let samples: Vec<(f64, Vec<f64>)> =
            self.buffer.drain(..).filter(|(t, _)| *t <= end).collect();
        let (first, last) = (samples.first()?.0, samples.last()?.0);
        if last - first < self.p.min_duration_s {
            return None;
        }
        self.last_start = first;
        let rep = Repetition {
            rep: self.next_rep,
            time: samples.iter().map(|(t, _)| t - first).collect(),
            position: samples.into_iter().map(|(_, q)| q).collect(),
        };
        self.next_rep += 1;
        Some(rep)
    }

    /// Explicit start marker at time t.
    pub fn mark_start(&mut self, t: f64) {
        self.marked = true;
        self.begin(t + self.p.pre_roll_s);
    }

    /// Explicit stop marker at time t.
    pub fn mark_stop(&mut self, t: f64) -> Option<Repetition> {
        if self.recording() {
            self.end(t)
        } else {
            None
        }
    }

    /// Whether `q` is back near the first posture of the repetition being recorded.
    fn returned(&self, q: &[f64]) -> bool {
        if self.p.return_tolerance <= 0.0 {
            return true;
        }
        let Some((_, first)) = self.buffer.iter().find(|(t, _)| *t >= self.start) else {
            return true;
        };
        first
            .iter()
            .zip(q)
            .all(|(a, b)| (a - b).abs() <= self.p.return_tolerance)
    }

    /// One sample: time (s), positions (rad), velocities (rad/s).
    pub fn push(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Option<Repetition> {
        let speed = qd.iter().map(|v| v * v).sum::<f64>().sqrt();
        self.buffer.push((t, q.to_vec()));
        if !self.recording() {
            // Keep only the pre-roll while idle.
            let keep = t - self.p.pre_roll_s - self.p.start_hold_s;
            if self.buffer.first().is_some_and(|(t0, _)| *t0 < keep) {
                self.buffer.retain(|(ts, _)| *ts >= keep);
            }
        }
        if self.marked {
            return None;
        }
        match self.state {
            State::Idle if speed > self.p.start_speed => self.state = State::Arming(t),
            State::Arming(since) if speed <= self.p.start_speed => {
                let _ = since;
                self.state = State::Idle;
            }
            State::Arming(since) if t - since >= self.p.start_hold_s => self.begin(since),
            State::Moving if speed < self.p.stop_speed => self.state = State::Settling(t, None),
            State::Settling(_, Some(above))
                if speed >= self.p.stop_speed && t - above >= self.p.start_hold_s =>
            {
                self.state = State::Moving
            }
            State::Settling(_, Some(_)) if speed >= self.p.stop_speed => {}
            State::Settling(since, None) if speed >= self.p.stop_speed => {
                self.state = State::Settling(since, Some(t))
            }
            State::Settling(since, Some(_)) => self.state = State::Settling(since, None),
            State::Settling(since, None) if t - since >= self.p.still_s && self.returned(q) => {
                return self.end(since)
            }
            _ => {}
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> SegmentParams {
        SegmentParams {
            start_speed: 0.15,
            stop_speed: 0.06,
            start_hold_s: 0.03,
            still_s: 0.35,
            min_duration_s: 0.6,
            pre_roll_s: 0.1,
            return_tolerance: 0.0,
        }
    }

    /// Rest, then `moves` bell-shaped movements of `dur` s separated by `rest` s, at 1 kHz.
    fn feed(s: &mut Segmenter, moves: &[(f64, f64)], rest: f64) -> Vec<Repetition> {
        let mut out = Vec::new();
        let mut t = 0.0;
        let mut q = 0.0;
        let dt = 0.001;
        let mut schedule = vec![(rest, 0.0)];
        for &(dur, amp) in moves {
            schedule.push((dur, amp));
            schedule.push((rest, 0.0));
        }
        for (dur, amp) in schedule {
            let n = (dur / dt) as usize;
            for i in 0..n {
                let x = i as f64 / n as f64;
                // Minimum-jerk speed profile of amplitude `amp`.
                let v = amp / dur * 30.0 * x * x * (1.0 - x) * (1.0 - x);
                q += v * dt;
                t += dt;
                if let Some(r) = s.push(t, &[q, 0.0], &[v, 0.0]) {
                    out.push(r);
                }
            }
        }
        out
    }

    #[test]
    fn finds_each_repetition_and_drops_twitches() {
        let mut s = Segmenter::new(params());
        let reps = feed(
            &mut s,
            &[(1.5, 1.0), (0.2, 0.05), (2.0, -1.2), (1.2, 0.8)],
            1.0,
        );
        assert_eq!(
            reps.len(),
            3,
            "{:?}",
            reps.iter().map(|r| r.duration()).collect::<Vec<_>>()
        );
        assert_eq!(reps.iter().map(|r| r.rep).collect::<Vec<_>>(), [1, 2, 3]);
        // The last one began with its movement at 7.7 s (less the pre-roll), not when it was
        // found to have ended.
        assert!((s.last_start() - 7.7).abs() < 0.3, "{}", s.last_start());
        // Durations close to the movements (the speed is below threshold near both ends).
        for (r, d) in reps.iter().zip([1.5, 2.0, 1.2]) {
            assert!((r.duration() - d).abs() < 0.4, "{} vs {d}", r.duration());
            assert_eq!(r.time[0], 0.0);
        }
    }

    #[test]
    fn with_a_return_tolerance_a_pause_at_the_far_posture_does_not_cut_a_repetition() {
        // Out by 1 rad, a pause there (2.8 s: feed rests 1 s around each move), back.
        let moves = [(1.5, 1.0), (0.8, 0.0), (1.5, -1.0)];
        let mut s = Segmenter::new(params());
        assert_eq!(feed(&mut s, &moves, 1.0).len(), 2);
        let mut s = Segmenter::new(SegmentParams {
            return_tolerance: 10f64.to_radians(),
            ..params()
        });
        let reps = feed(&mut s, &moves, 1.0);
        assert_eq!(reps.len(), 1);
        assert!(
            (reps[0].duration() - 5.8).abs() < 0.4,
            "{}",
            reps[0].duration()
        );
    }

    /// A resting arm's encoder ticks (a 19 ms speed pulse above the stop speed every 0.3 s,
    /// less than `still_s` apart) neither keep a repetition going nor start one; a real
    /// movement after them still does. Seen in the recorder's teaching test: the virtual
    /// therapist's two repetitions came out as one, the pause between them (1.5 s) full of ticks.
    #[test]
    fn encoder_ticks_at_rest_do_not_keep_a_repetition_going() {
        let mut s = Segmenter::new(params());
        let mut reps = feed(&mut s, &[(1.5, 1.0)], 0.0);
        assert!(reps.is_empty(), "still moving at the end of the movement");
        let t0 = 1.5;
        for i in 1..=3000 {
            let t = t0 + i as f64 * 0.001;
            let v = if i % 300 < 19 { 0.17 } else { 0.0 };
            reps.extend(s.push(t, &[1.0, 0.0], &[v, 0.0]));
        }
        assert_eq!(reps.len(), 1, "the repetition did not end in 3 s of ticks");
        assert!(
            (reps[0].duration() - 1.5).abs() < 0.4,
            "{}",
            reps[0].duration()
        );
        let more = feed(&mut s, &[(1.2, 0.8)], 0.5);
        assert_eq!(more.len(), 1, "the next movement is a repetition again");
    }

    #[test]
    fn markers_override_the_detector() {
        let mut s = Segmenter::new(params());
        s.mark_start(0.0);
        for i in 0..1000 {
            let t = i as f64 * 0.001;
            assert!(
                s.push(t, &[0.0], &[0.0]).is_none(),
                "a still arm does not end a marked repetition"
            );
        }
        let r = s.mark_stop(1.0).unwrap();
        assert!((r.duration() - 0.999).abs() < 1e-9);
    }
}
