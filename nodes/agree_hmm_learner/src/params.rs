//! Every parameter of the learner. Their defaults, with seed 001's values where the paper gives
//! one, are in `config/hmm_learner.yaml` (group `learner`) and nowhere else: the node, the
//! `learn` command, the tests and the benches read them from there.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LearnParams {
    /// Subintervals per joint trajectory (seed 001: 32).
    pub subintervals: usize,
    /// Codewords per joint, a power of two (not given in seed 001).
    pub codebook_size: usize,
    /// LBG splitting factor and relative distortion threshold (0.01).
    pub lbg_eps: f64,
    pub lbg_max_iter: usize,
    /// HMM states; 0 = from the STFT (seed 001: the number of STFT columns).
    pub states: usize,
    /// STFT window and hop in subintervals of the time-scaled trajectory.
    pub stft_window_subintervals: usize,
    pub stft_hop_subintervals: usize,
    /// A column counts as a key point when its energy is at least this fraction of the largest.
    pub stft_energy_floor: f64,
    /// Bakis band: a_ij = 0 unless i <= j <= i + delta.
    pub bakis_delta: usize,
    pub baum_welch_max_iter: usize,
    /// Stop when the total log-likelihood improves by less than this.
    pub baum_welch_tol: f64,
    /// Floor of the emission probabilities (keeps an unseen symbol possible).
    pub emission_floor: f64,
    /// Seeded relative perturbation of the initial emission probabilities.
    pub init_noise: f64,
    /// A joint starts moving when its speed exceeds this fraction of its peak (seed 001: 5 %).
    pub onset_fraction: f64,
    /// Algorithm 1's shoulder joints (abduction and flexion) and elbow joint, by name.
    pub shoulder_joints: Vec<String>,
    pub elbow_joint: String,
    /// How the HMM method composes the trajectory it smooths (see `compose`).
    pub composition: crate::compose::Composition,
    /// The aligned composition outvotes the smaller group of repetitions where their start or
    /// end posture on a joint (or their duration) splits in two: a gap of at least
    /// `outvote_posture_deg` (deg; `outvote_duration_share` of the median duration) that is
    /// also `outvote_gap_ratio` times wider than the wider group's own spread. Then a
    /// repetition whose aligned shape lies further (RMS) from the others' median than
    /// `outvote_shape_deg` and `outvote_shape_ratio` times the typical repetition's distance.
    pub outvote_posture_deg: f64,
    pub outvote_duration_share: f64,
    pub outvote_gap_ratio: f64,
    pub outvote_shape_deg: f64,
    pub outvote_shape_ratio: f64,
    /// How far the aligned composition warps each repetition from plain time normalization (0)
    /// to its state-path alignment (1).
    pub alignment_strength: f64,
    /// Jerk minimization (a quadratic program, see `smooth`): quintic spline knot spacing (s),
    /// band check points per knot span, and the band's half-width around the composed
    /// trajectory: `jerk_band_std` times the demonstrations' standard deviation at that
    /// normalized time, at least `jerk_band_floor_deg`.
    pub knot_spacing_s: f64,
    pub jerk_checks_per_span: usize,
    pub jerk_band_std: f64,
    pub jerk_band_floor_deg: f64,
    /// Weight of a pull toward the demonstrations' per-sample median inside the band, against
    /// the jerk (see `smooth::Pull`); 0 = the least jerk alone.
    pub jerk_median_pull: f64,
    /// TeP: Butterworth order and cut-off (seed 001: 4th order, 2 Hz), demonstration used (1-based).
    pub tep_order: usize,
    pub tep_cutoff_hz: f64,
    pub tep_demo: usize,
    /// The comparison methods (`primitives`): ProMP basis functions per joint, DMP weights per
    /// joint, GMR mixture components and the samples per repetition GMR fits.
    pub promp_weights: usize,
    pub dmp_weights: usize,
    pub gmr_components: usize,
    pub gmr_samples_per_repetition: usize,
    /// Regression (seed 002): stop raising the order below this relative error reduction.
    pub poly_min_reduction: f64,
    pub poly_max_order: usize,
    /// Lead-in/lead-out for a demonstration or result that starts or ends in motion: longest
    /// duration (s), and the deceleration (rad/s^2) and jerk (rad/s^3) that set its length.
    pub settle_max_s: f64,
    pub settle_acceleration: f64,
    pub settle_jerk: f64,
    /// Largest |velocity| (rad/s) and |acceleration| (rad/s^2) that counts as rest at the ends.
    pub rest_velocity: f64,
    pub rest_acceleration: f64,
    /// Screening: a demonstration is left out when its duration is outside [min, max] times the
    /// median duration, or its start or end posture is further than `max_posture_deviation_deg`
    /// from the median posture on any joint (a repetition cut short, or a different movement).
    pub min_duration_ratio: f64,
    pub max_duration_ratio: f64,
    pub max_posture_deviation_deg: f64,
    /// ...or it has more than `max_extra_submovements` sub-movements over the median count of the
    /// set: peaks of the joint-space speed (0.1 s moving average) above 20 % of its maximum that
    /// rise `submovement_prominence` x that maximum above their surroundings.
    pub max_extra_submovements: usize,
    pub submovement_prominence: f64,
    /// Seed of the initial emission perturbation.
    pub seed: u64,
}

#[derive(Debug, thiserror::Error, PartialEq)]
#[error("learner.{field}: {message}")]
pub struct ParamsError {
    pub field: String,
    pub message: String,
}

impl LearnParams {
    pub fn settle(&self) -> crate::trajectory::SettleParams {
        crate::trajectory::SettleParams {
            max_s: self.settle_max_s,
            acceleration: self.settle_acceleration,
            jerk: self.settle_jerk,
            rest_velocity: self.rest_velocity,
            rest_acceleration: self.rest_acceleration,
        }
    }

    /// Values the algorithms cannot work with, named by their parameter: outside the ranges
    /// `config/hmm_learner.yaml` declares (checked here too, for a library caller's own
    /// struct), or breaking a rule a range cannot say.
    pub fn check(&self) -> Result<(), ParamsError> {
        let bad = |field: &str, message: String| {
            Err(ParamsError {
                field: field.to_string(),
                message,
            })
        };
        crate::config::NODE_INFO
            .check_ranges_of("learner", self, "the learning parameters")
            .or_else(|e| match e {
                agree_runtime::ParamError::Invalid { name, message, .. } => {
                    bad(name.trim_start_matches("learner."), message)
                }
                other => bad("", other.to_string()),
            })?;
        if !self.codebook_size.is_power_of_two() {
            return bad(
                "codebook_size",
                format!("{} must be a power of two", self.codebook_size),
            );
        }
        if !self.tep_order.is_multiple_of(2) {
            return bad("tep_order", format!("{} must be even", self.tep_order));
        }
        if self.states == 1 {
            return bad(
                "states",
                "a left-right model needs at least 2 states (0 = from the STFT)".into(),
            );
        }
        Ok(())
    }
}
