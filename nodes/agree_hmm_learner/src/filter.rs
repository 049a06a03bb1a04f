//! Zero-phase Butterworth low-pass filtering (the TeP baseline: 4th order, 2 Hz, forward and
//! backward as MATLAB/scipy `filtfilt`), as a cascade of second-order sections.

use std::f64::consts::PI;

/// One biquad in transposed direct form II, a0 = 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    pub b: [f64; 3],
    pub a: [f64; 2],
}

impl Biquad {
    /// Low-pass with quality factor q at cut-off fc (bilinear transform, prewarped).
    fn lowpass(fc: f64, fs: f64, q: f64) -> Biquad {
        let w0 = 2.0 * PI * fc / fs;
        let (c, alpha) = (w0.cos(), w0.sin() / (2.0 * q));
        let a0 = 1.0 + alpha;
        let b1 = (1.0 - c) / a0;
        Biquad {
            b: [b1 / 2.0, b1, b1 / 2.0],
            a: [-2.0 * c / a0, (1.0 - alpha) / a0],
        }
    }

    /// Run over `x` in place, starting from the steady state of a constant input `x0`.
    fn run(&self, x: &mut [f64], x0: f64) {
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        let y0 = x0 * (b0 + b1 + b2) / (1.0 + a1 + a2);
        let mut z2 = b2 * x0 - a2 * y0;
        let mut z1 = b1 * x0 - a1 * y0 + z2;
        for v in x.iter_mut() {
            let input = *v;
            let y = b0 * input + z1;
            z1 = b1 * input - a1 * y + z2;
            z2 = b2 * input - a2 * y;
            *v = y;
        }
    }
}

/// Butterworth low-pass of even `order` at `fc` Hz for sampling rate `fs` Hz, as biquads.
pub fn butterworth_lowpass(order: usize, fc: f64, fs: f64) -> Vec<Biquad> {
    (0..order / 2)
        .map(|k| {
            // Pole pair k of the analog prototype: Q = 1 / (2 cos(theta_k)).
            let theta = PI * (2 * k + 1) as f64 / (2 * order) as f64;
            Biquad::lowpass(fc, fs, 1.0 / (2.0 * theta.cos()))
        })
        .collect()
}

/// Forward-backward filtering: zero phase, squared magnitude response. The ends are extended by
/// odd reflection (as scipy's `sosfiltfilt`) so the filter starts settled.
pub fn filtfilt(sections: &[Biquad], x: &[f64]) -> Vec<f64> {
    let n = x.len();
    if n < 2 {
        return x.to_vec();
    }
    let pad = (3 * (2 * sections.len() + 1)).min(n - 1);
    let mut ext = Vec::with_capacity(n + 2 * pad);
    ext.extend((1..=pad).rev().map(|i| 2.0 * x[0] - x[i]));
    ext.extend_from_slice(x);
    ext.extend((1..=pad).map(|i| 2.0 * x[n - 1] - x[n - 1 - i]));
    for s in sections {
        let x0 = ext[0];
        s.run(&mut ext, x0);
    }
    ext.reverse();
    for s in sections {
        let x0 = ext[0];
        s.run(&mut ext, x0);
    }
    ext.reverse();
    ext[pad..pad + n].to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gain(sections: &[Biquad], f: f64, fs: f64) -> f64 {
        let n = (20.0 * fs / f.max(0.5)) as usize + 2000;
        let x: Vec<f64> = (0..n)
            .map(|i| (2.0 * PI * f * i as f64 / fs).sin())
            .collect();
        let y = filtfilt(sections, &x);
        let mid = &y[n / 4..3 * n / 4];
        let xm = &x[n / 4..3 * n / 4];
        (mid.iter().map(|v| v * v).sum::<f64>() / xm.iter().map(|v| v * v).sum::<f64>()).sqrt()
    }

    #[test]
    fn butterworth_response_after_filtfilt() {
        let fs = 100.0;
        let s = butterworth_lowpass(4, 2.0, fs);
        // |H|^2 of the 4th-order Butterworth: 1 / (1 + (f/fc)^8).
        for (f, expect) in [
            (0.5, 1.0 / (1.0 + 0.25f64.powi(8))),
            (2.0, 0.5),
            (4.0, 1.0 / (1.0 + 2f64.powi(8))),
        ] {
            let g = gain(&s, f, fs);
            assert!(
                (g - expect).abs() < 0.01,
                "{f} Hz: gain {g}, expected {expect}"
            );
        }
        assert!(gain(&s, 10.0, fs) < 1e-4);
    }

    #[test]
    fn zero_phase_and_unit_dc_gain() {
        let fs = 100.0;
        let s = butterworth_lowpass(4, 2.0, fs);
        let x: Vec<f64> = (0..400)
            .map(|i| (-((i as f64 - 200.0) / 30.0).powi(2)).exp() + 3.0)
            .collect();
        let y = filtfilt(&s, &x);
        let peak = y
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap()
            .0;
        assert_eq!(peak, 200, "the peak stays in place");
        assert!(
            (y[0] - 3.0).abs() < 1e-3 && (y[399] - 3.0).abs() < 1e-3,
            "the ends settle at the DC level: {} {}",
            y[0],
            y[399]
        );
    }
}
