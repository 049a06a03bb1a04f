//! Learning by demonstration for AGREE (seed 001). So far the pieces the methods are built from and
//! judged by: trajectory metrics ([`metrics`]), the zero-phase Butterworth filter of the TeP
//! baseline ([`filter`]) and seed 002's polynomial regression ([`poly`]). The HMM learner and the
//! node follow.

pub mod filter;
pub mod metrics;
pub mod poly;
