//! The short-time Fourier transform that sets the number of HMM states (seed 001: "the key points
//! are defined by the number of columns of the STFT matrix").
//!
//! Counting every column would make the state count a function of the duration alone. Columns
//! where the joint hardly moves carry no key point, so only columns whose energy reaches a fraction
//! of the strongest column's are counted; a pause in the movement then costs no states.

use rustfft::num_complex::Complex;

/// Columns of the STFT and how many of them are active.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KeyPoints {
    pub columns: usize,
    pub active: usize,
}

/// Magnitudes of the STFT of x with a periodic Hann window of `window` samples and `hop` samples
/// between columns (`stft[c][f]`, f up to window / 2). Empty if x is shorter than one window.
pub fn stft(x: &[f64], window: usize, hop: usize) -> Vec<Vec<f64>> {
    if window == 0 || hop == 0 || x.len() < window {
        return Vec::new();
    }
    let hann: Vec<f64> = (0..window)
        .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / window as f64).cos())
        .collect();
    let fft = crate::metrics::plan_forward(window);
    let mut buf = vec![Complex::new(0.0, 0.0); window];
    (0..=(x.len() - window) / hop)
        .map(|c| {
            for (i, b) in buf.iter_mut().enumerate() {
                *b = Complex::new(x[c * hop + i] * hann[i], 0.0);
            }
            fft.process(&mut buf);
            buf[..=window / 2].iter().map(|v| v.norm()).collect()
        })
        .collect()
}

/// The STFT columns of x, and the columns whose energy is at least `floor` times the largest.
pub fn key_points(x: &[f64], window: usize, hop: usize, floor: f64) -> KeyPoints {
    let s = stft(x, window, hop);
    let energy: Vec<f64> = s.iter().map(|c| c.iter().map(|m| m * m).sum()).collect();
    let max = energy.iter().fold(0.0f64, |m, e| m.max(*e));
    KeyPoints {
        columns: s.len(),
        active: if max > 0.0 {
            energy.iter().filter(|e| **e >= floor * max).count()
        } else {
            0
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sine_peaks_in_its_bin() {
        // 8 cycles per 64-sample window: bin 8.
        let x: Vec<f64> = (0..256)
            .map(|i| (2.0 * std::f64::consts::PI * 8.0 * i as f64 / 64.0).sin())
            .collect();
        let s = stft(&x, 64, 32);
        assert_eq!(s.len(), 7);
        for col in &s {
            let peak = (0..col.len())
                .max_by(|a, b| col[*a].total_cmp(&col[*b]))
                .unwrap();
            assert_eq!(peak, 8);
        }
    }

    #[test]
    fn pauses_do_not_count_as_key_points() {
        // Movement in the first and last quarter, rest in between.
        let x: Vec<f64> = (0..320)
            .map(|i| {
                if !(80..240).contains(&i) {
                    (i as f64 * 0.2).sin()
                } else {
                    0.0
                }
            })
            .collect();
        let k = key_points(&x, 20, 10, 0.05);
        assert_eq!(k.columns, 31);
        assert!(k.active < 20 && k.active > 10, "{k:?}");
        assert_eq!(key_points(&[0.0; 100], 20, 10, 0.05).active, 0);
        assert_eq!(key_points(&[1.0; 10], 20, 10, 0.05).columns, 0);
    }
}
