//! RL target scheduling for AGREE (seed 000): the patient profile, the target lattice and its
//! difficulty ladder, the integrated reward, a goal-conditioned reaching environment on the
//! shared arm model, DDPG and TD3 on nalgebra, planning, and the progression rules.

pub mod agent;
pub mod config;
pub mod env;
pub mod kin;
pub mod lattice;
pub mod nn;
#[cfg(feature = "node")]
pub mod node;
pub mod obtain;
pub mod plan;
pub mod plausible;
pub mod policy;
pub mod profile;
pub mod progress;
pub mod reach;
pub mod report;
pub mod reward;
pub mod schedule;
#[cfg(test)]
mod testing;
pub mod train;

/// The case-study patient shipped in `config/`.
pub const CASE_STUDY_FILE: &str = "config/patient_case_study.yaml";
pub const CASE_STUDY_YAML: &str = include_str!("../../../config/patient_case_study.yaml");
