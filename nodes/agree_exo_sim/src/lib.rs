//! Simulated AGREE exoskeleton: the pure model ([`motion`], [`params`]) and the node adapter
//! ([`node`]) that publishes it over DDS.

pub mod motion;
pub mod node;
pub mod params;
