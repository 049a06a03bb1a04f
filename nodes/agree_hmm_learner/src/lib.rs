//! Learning by demonstration for AGREE (seed 001). So far the building blocks, each tested on its
//! own: trajectory metrics ([`metrics`]), the zero-phase Butterworth filter of the TeP baseline
//! ([`filter`]), seed 002's polynomial regression ([`poly`]), LBG vector quantization ([`lbg`]) and
//! the Bakis HMM with scaled multi-sequence Baum-Welch ([`hmm`]). The learner that joins them and
//! the node follow.

pub mod filter;
pub mod hmm;
pub mod lbg;
pub mod metrics;
pub mod poly;
