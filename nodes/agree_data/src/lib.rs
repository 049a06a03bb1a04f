//! Demonstration data shared by the simulator, the bag tool and the learner.
//!
//! The CSV layout is the one of the HuG-MP demonstrations: `rep,t_s,<joint>_deg|_rad,...`, one row per
//! sample, `t_s` restarting at 0 in each repetition, repetitions contiguous. Angles are kept in rad.

pub mod csv;
pub mod stats;

pub use csv::{read_csv, read_csv_str, write_csv, CsvError, Unit};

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
}

/// The repetitions of one exercise.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoSet {
    pub joint_names: Vec<String>,
    pub repetitions: Vec<Repetition>,
}
