//! Demonstration data shared by the simulator, the recorder, the bag tool and the learner: the
//! repetitions, their CSV layout, their DemonstrationSet message ([`message`]) and how a joint
//! stream is cut into them ([`segment`]).
//!
//! The CSV layout is the one of the HuG-MP demonstrations: `rep,t_s,<joint>_deg|_rad,...`, one row per
//! sample, `t_s` restarting at 0 in each repetition, repetitions contiguous. Angles are kept in rad.

pub mod assess;
pub mod csv;
pub mod message;
pub mod profile;
pub mod prompted;
pub mod segment;
pub mod stats;

pub use csv::{read_csv, read_csv_raw, read_csv_str, read_csv_str_raw, write_csv, CsvError, Unit};

/// One repetition of an exercise: sample times (s from its start) and joint positions (rad),
/// `position[i][j]` = sample i, joint j.
#[derive(Debug, Clone, PartialEq)]
pub struct Repetition {
    /// 1-based, as the `rep` column.
    pub rep: u32,
    pub time: Vec<f64>,
    pub position: Vec<Vec<f64>>,
}

impl Repetition {
    pub fn duration(&self) -> f64 {
        match (self.time.first(), self.time.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// One joint's positions.
    pub fn joint(&self, j: usize) -> Vec<f64> {
        self.position.iter().map(|row| row[j]).collect()
    }

    /// The first sample that is not a clean measurement (a time or joint value that is NaN or
    /// infinite, a time not after the one before), in sample order.
    pub fn problem(&self) -> Option<Problem> {
        (0..self.time.len()).find_map(|i| self.problem_at(i, true))
    }

    /// As [`Repetition::problem`], sample times only.
    pub fn time_problem(&self) -> Option<Problem> {
        (0..self.time.len()).find_map(|i| self.problem_at(i, false))
    }

    /// In the order a reader meets them on one CSV line: the time, the joints, then the time's order.
    fn problem_at(&self, sample: usize, values: bool) -> Option<Problem> {
        let time = self.time[sample];
        if !time.is_finite() {
            return Some(Problem::TimeNotFinite {
                sample,
                value: time,
            });
        }
        if values {
            let row = self.position.get(sample).map_or(&[][..], Vec::as_slice);
            if let Some((joint, &value)) = row.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Some(Problem::NotFinite {
                    sample,
                    joint,
                    value,
                });
            }
        }
        let previous = *self.time.get(sample.checked_sub(1)?)?;
        (time <= previous).then_some(Problem::TimeNotIncreasing {
            sample,
            time,
            previous,
        })
    }
}

/// A sample of a repetition that is not a clean measurement (sample numbers from 0). Strict readers
/// refuse the file ([`read_csv`]); the learner leaves the repetition out ([`read_csv_raw`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Problem {
    #[error("sample {sample}: time {value} is not finite")]
    TimeNotFinite { sample: usize, value: f64 },
    #[error("sample {sample}: time {time} s is not after the previous {previous} s")]
    TimeNotIncreasing {
        sample: usize,
        time: f64,
        previous: f64,
    },
    #[error("sample {sample}, joint {joint}: {value} is not finite")]
    NotFinite {
        sample: usize,
        joint: usize,
        value: f64,
    },
}

impl Problem {
    pub fn sample(&self) -> usize {
        match *self {
            Problem::TimeNotFinite { sample, .. }
            | Problem::TimeNotIncreasing { sample, .. }
            | Problem::NotFinite { sample, .. } => sample,
        }
    }
}

/// The first repetition of a set with a [`Problem`]; `index` is its position in the set.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("repetition {rep}, {problem}")]
pub struct SetProblem {
    pub index: usize,
    pub rep: u32,
    pub problem: Problem,
}

/// The repetitions of one exercise.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoSet {
    pub joint_names: Vec<String>,
    pub repetitions: Vec<Repetition>,
}

impl DemoSet {
    /// For consumers that take samples as they are: the first repetition that is not clean.
    pub fn check(&self) -> Result<(), SetProblem> {
        for (index, r) in self.repetitions.iter().enumerate() {
            if let Some(problem) = r.problem() {
                return Err(SetProblem {
                    index,
                    rep: r.rep,
                    problem,
                });
            }
        }
        Ok(())
    }
}
