//! Impedance-control playback for AGREE (work in progress, issue 7): the pure library so far.
//! A trajectory ([`trajectory`]) is checked against the patient and the device ([`limits`],
//! [`validate`], with retiming), interpolated to setpoints ([`interp`]), commanded with the
//! assistance mode's impedance ([`modes`]) and watched ([`monitor`]).

pub mod config;
pub mod interp;
pub mod limits;
pub mod load;
pub mod modes;
pub mod monitor;
pub mod node;
pub mod player;
pub mod trajectory;
pub mod validate;
