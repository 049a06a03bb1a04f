//! AGREE's assistance modes, chosen per exercise, and the impedance each one commands.
//! - passive-assisted: stiff; the device moves the arm along the trajectory;
//! - active-assisted: softer; the patient leads and the device helps where they fall behind;
//! - active-resistive: the device opposes the patient's motion (damping about zero velocity,
//!   a weak spring to the trajectory so the arm stays near the exercise).

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AssistanceMode {
    PassiveAssisted,
    ActiveAssisted,
    ActiveResistive,
}

impl AssistanceMode {
    pub fn parse(s: &str) -> Option<AssistanceMode> {
        match s {
            "passive_assisted" => Some(AssistanceMode::PassiveAssisted),
            "active_assisted" => Some(AssistanceMode::ActiveAssisted),
            "active_resistive" => Some(AssistanceMode::ActiveResistive),
            _ => None,
        }
    }
}

/// Stiffness (N m/rad) and damping (N m s/rad) per joint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gains {
    pub stiffness: Vec<f64>,
    pub damping: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModeGains {
    pub passive_assisted: Gains,
    pub active_assisted: Gains,
    pub active_resistive: Gains,
}

impl ModeGains {
    pub fn of(&self, mode: AssistanceMode) -> &Gains {
        match mode {
            AssistanceMode::PassiveAssisted => &self.passive_assisted,
            AssistanceMode::ActiveAssisted => &self.active_assisted,
            AssistanceMode::ActiveResistive => &self.active_resistive,
        }
    }
}

/// The velocity reference a mode sends with a setpoint: the trajectory's, or zero for the
/// resistive mode (its damping then brakes the patient's own motion).
pub fn velocity_reference(mode: AssistanceMode, qd: &[f64]) -> Vec<f64> {
    match mode {
        AssistanceMode::ActiveResistive => vec![0.0; qd.len()],
        _ => qd.to_vec(),
    }
}
