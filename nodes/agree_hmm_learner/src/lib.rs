//! Learning by demonstration for AGREE (seed 001) with the TeP and polynomial-regression (seed 002)
//! baselines, ProMP, DMP and GMR as the LbD libraries fit them, and the metrics that compare them.
//!
//! The library modules are pure (no DDS): [`learn::learn`] runs one method on [`input::Demos`]
//! ([`hmm_method`] is seed 001's pipeline, [`compose`] its composition from every repetition,
//! [`primitives`] the libraries' methods); [`evaluate::evaluate`] scores the result against the
//! demonstrations ([`dtw`] for the timing-free fidelity). The building blocks are tested on their
//! own: [`metrics`], [`filter`], [`poly`], [`lbg`], [`hmm`], [`stft`], [`sync`] (Algorithm 1) and
//! [`smooth`] (jerk minimization). [`run::run`] learns and scores; [`report`] writes what the
//! command leaves on disk, [`plot`] the plots; [`node`] and [`load`] are the ROS and file adapters.

pub mod benchmark;
pub mod bspline;
pub mod compose;
pub mod config;
pub mod dtw;
pub mod evaluate;
pub mod filter;
pub mod hmm;
pub mod hmm_method;
pub mod input;
pub mod lbg;
pub mod learn;
pub mod load;
pub mod metrics;
#[cfg(feature = "node")]
pub mod node;

/// The learner's own check on /diagnostics, beside the common ones: its task (waiting, running,
/// done, or `failed` with the reason a set was not learned), which the session reads too.
pub const CHECK: &str = "learner";
pub mod online;
pub mod params;
pub mod plot;
pub mod poly;
pub mod primitives;
pub mod report;
pub mod run;
pub mod smooth;
pub mod stft;
pub mod sync;
pub mod trajectory;
pub mod wilcoxon;

pub use evaluate::{evaluate, Metrics};
pub use input::{Demos, InputError};
pub use learn::{learn, LearnError, Learned, Method};
pub use params::LearnParams;
pub use trajectory::Trajectory;
