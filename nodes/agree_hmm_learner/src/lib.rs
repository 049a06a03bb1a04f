//! Learning by demonstration for AGREE (seed 001). So far: the trajectory metrics every method is
//! judged by ([`metrics`]). The HMM learner, the TeP and regression baselines and the node follow.

pub mod metrics;
