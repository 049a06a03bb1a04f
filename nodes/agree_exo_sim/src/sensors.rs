//! Sensors as AGREE has them: joint encoders (quantized), a velocity estimate from the quantized
//! positions, and joint torque sensors with noise and finite resolution.

use rand::rngs::StdRng;
use rand_distr::{Distribution, Normal};

/// Quantize an angle to the encoder's resolution (rad).
pub fn quantize(angle: f64, resolution: f64) -> f64 {
    (angle / resolution).round() * resolution
}

/// Critically damped alpha-beta tracker: position and velocity from quantized positions, as a
/// device's drive estimates velocity (a raw difference of 2048-count encoders at 1 kHz would jump
/// by 3 rad/s per count).
#[derive(Debug, Clone)]
pub struct VelocityEstimator {
    g: f64,
    h: f64,
    dt: f64,
    x: f64,
    v: f64,
}

impl VelocityEstimator {
    /// The drive's tracker (`agree_model::drive`, whose stability analysis assumes these gains).
    pub fn new(cutoff_hz: f64, dt: f64, x0: f64) -> VelocityEstimator {
        let (g, h) = agree_model::drive::Drive {
            control_rate_hz: 1.0 / dt,
            velocity_cutoff_hz: cutoff_hz,
        }
        .tracker_gains();
        VelocityEstimator {
            g,
            h,
            dt,
            x: x0,
            v: 0.0,
        }
    }

    /// Feed one measurement; returns (position, velocity) estimates.
    pub fn update(&mut self, z: f64) -> (f64, f64) {
        let predicted = self.x + self.dt * self.v;
        let r = z - predicted;
        self.x = predicted + self.g * r;
        self.v += self.h / self.dt * r;
        (self.x, self.v)
    }
}

/// Joint torque sensor: true torque + Gaussian noise, quantized to its resolution.
#[derive(Debug, Clone)]
pub struct TorqueSensor {
    noise: Option<Normal<f64>>,
    resolution: f64,
}

impl TorqueSensor {
    pub fn new(noise_std: f64, resolution: f64) -> TorqueSensor {
        let noise = (noise_std > 0.0).then(|| Normal::new(0.0, noise_std).expect("finite std"));
        TorqueSensor { noise, resolution }
    }

    pub fn measure(&self, torque: f64, rng: &mut StdRng) -> f64 {
        let noisy = torque + self.noise.map_or(0.0, |n| n.sample(rng));
        if self.resolution > 0.0 {
            quantize(noisy, self.resolution)
        } else {
            noisy
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn quantization_is_within_half_a_count() {
        let res = std::f64::consts::TAU / 2048.0;
        for i in 0..1000 {
            let a = -3.0 + i as f64 * 0.00613;
            let q = quantize(a, res);
            assert!((q - a).abs() <= res / 2.0 + 1e-15);
            assert!(((q / res).round() - q / res).abs() < 1e-9);
        }
    }

    #[test]
    fn velocity_estimate_tracks_a_ramp_through_quantization() {
        let (dt, res) = (0.001, std::f64::consts::TAU / 2048.0);
        let mut est = VelocityEstimator::new(25.0, dt, 0.0);
        let speed = 0.8;
        let mut v = 0.0;
        for k in 0..2000 {
            (_, v) = est.update(quantize(speed * k as f64 * dt, res));
        }
        assert!((v - speed).abs() < 0.1 * speed, "estimate {v}");
    }

    #[test]
    fn torque_noise_has_the_configured_spread() {
        let s = TorqueSensor::new(0.05, 0.0);
        let mut rng = StdRng::seed_from_u64(7);
        let xs: Vec<f64> = (0..20000).map(|_| s.measure(1.0, &mut rng)).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / xs.len() as f64).sqrt();
        assert!(
            (mean - 1.0).abs() < 0.002 && (sd - 0.05).abs() < 0.002,
            "{mean} {sd}"
        );
    }
}
