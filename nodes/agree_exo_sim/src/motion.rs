//! Joint motion of the simulated arm. For now a kinematic placeholder (a sinusoid per joint);
//! the dynamic model with the virtual therapist and patient replaces it.

use crate::params::MotionParams;

/// Positions (rad) and velocities (rad/s) of every joint at time `t` (s).
pub fn sample(m: &MotionParams, t: f64, position: &mut [f64], velocity: &mut [f64]) {
    for j in 0..position.len() {
        let w = std::f64::consts::TAU / m.period_s[j];
        position[j] = m.center[j] + m.amplitude[j] * (w * t).sin();
        velocity[j] = m.amplitude[j] * w * (w * t).cos();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocity_is_the_derivative_of_position() {
        let m = MotionParams {
            center: vec![0.1, -0.2],
            amplitude: vec![0.3, 0.5],
            period_s: vec![2.0, 3.0],
        };
        let (mut p0, mut p1, mut v) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        let (t, h) = (0.7, 1e-6);
        sample(&m, t - h, &mut p0, &mut v);
        sample(&m, t + h, &mut p1, &mut v);
        sample(&m, t, &mut [0.0; 2], &mut v);
        for j in 0..2 {
            assert!(((p1[j] - p0[j]) / (2.0 * h) - v[j]).abs() < 1e-6);
        }
    }
}
