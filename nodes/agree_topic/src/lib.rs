//! `agree_topic`: rate, gap and latency statistics of a topic ([`stats`], pure) and the
//! subscriber that feeds them ([`node`]).

#[cfg(feature = "node")]
pub mod node;
pub mod stats;
