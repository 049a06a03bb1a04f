//! RL target scheduling for AGREE (seed 000). So far the integrated reward ([`reward`]); the
//! target lattice, the agents and the node follow.

pub mod reward;
