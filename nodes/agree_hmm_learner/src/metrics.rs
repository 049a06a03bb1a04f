//! Smoothness and human-likeness metrics of trajectories (seed 001 section IV; Balasubramanian et
//! al. 2012 and 2015, reference code siva82kb/smoothness). Signals are uniformly sampled at `fs` Hz.

use rustfft::num_complex::Complex;
// The scalar planner: the default one's SIMD kernels (AVX, SSE, NEON) were 28 % of this crate's
// generated code, 35 of its 84 s of compile time, paid twice (the library and its tests), for
// FFTs 1.2-1.5x faster that take under a millisecond here (32768 points: 0.65 ms against 0.78).
use rustfft::FftPlannerScalar;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MetricError {
    #[error("{metric}: needs at least {min} samples, got {got}")]
    TooShort {
        metric: &'static str,
        min: usize,
        got: usize,
    },
    #[error("{metric}: the signal is zero everywhere")]
    Zero { metric: &'static str },
    #[error("{metric}: sampling rate {fs} Hz must be positive and finite")]
    BadRate { metric: &'static str, fs: f64 },
    #[error("{metric}: the signal contains NaN or infinity")]
    NotFinite { metric: &'static str },
}

fn check(metric: &'static str, x: &[f64], fs: f64, min: usize) -> Result<(), MetricError> {
    if !(fs > 0.0 && fs.is_finite()) {
        return Err(MetricError::BadRate { metric, fs });
    }
    if x.len() < min {
        return Err(MetricError::TooShort {
            metric,
            min,
            got: x.len(),
        });
    }
    if x.iter().any(|v| !v.is_finite()) {
        return Err(MetricError::NotFinite { metric });
    }
    Ok(())
}

/// A forward FFT of length n. Planning costs more than running it (a tenth of the `learn`
/// command's instructions went to it), so one planner per thread keeps the plans; the same length
/// always gets the same plan, hence the same result.
pub fn plan_forward(n: usize) -> std::sync::Arc<dyn rustfft::Fft<f64>> {
    thread_local! {
        static PLANNER: std::cell::RefCell<FftPlannerScalar<f64>> =
            std::cell::RefCell::new(FftPlannerScalar::new());
    }
    PLANNER.with(|p| p.borrow_mut().plan_fft_forward(n))
}

/// Spectral arc length (SPARC) of a speed profile. `fc` is the cut-off (20 Hz in seed 001),
/// `amp_th` the amplitude threshold of the adaptive cut-off (0.05), `pad` the zero-padding level
/// (4: nfft = 2^(ceil(log2 N) + 4)). Closer to 0 is smoother.
pub fn sparc(speed: &[f64], fs: f64, pad: u32, fc: f64, amp_th: f64) -> Result<f64, MetricError> {
    check("SPARC", speed, fs, 2)?;
    let nfft = 1usize << ((speed.len() as f64).log2().ceil() as u32 + pad);
    // Frequencies up to fc, normalized magnitude.
    let df = fs / nfft as f64;
    let bins = (0..nfft / 2 + 1)
        .take_while(|&k| k as f64 * df <= fc)
        .count()
        .max(1);
    let magnitude = low_spectrum(speed, nfft, bins);
    let v0 = magnitude[0];
    if v0 == 0.0 {
        return Err(MetricError::Zero { metric: "SPARC" });
    }
    let sel: Vec<(f64, f64)> = magnitude
        .iter()
        .enumerate()
        .map(|(k, m)| (k as f64 * df, m / v0))
        .collect();
    // Adaptive cut-off: from the first to the last bin at or above the threshold.
    let first = sel.iter().position(|(_, m)| *m >= amp_th).unwrap_or(0);
    let last = sel.iter().rposition(|(_, m)| *m >= amp_th).unwrap_or(0);
    let sel = &sel[first..=last.max(first)];
    if sel.len() < 2 {
        return Ok(0.0);
    }
    let span = sel[sel.len() - 1].0 - sel[0].0;
    Ok(-sel
        .windows(2)
        .map(|w| (((w[1].0 - w[0].0) / span).powi(2) + (w[1].1 - w[0].1).powi(2)).sqrt())
        .sum::<f64>())
}

/// |X_k| for k < `bins` of the `nfft`-point DFT of `x` zero-padded. SPARC wants the lowest 2 %
/// of a 16-times padded spectrum: a chirp-z transform (Bluestein) gets those bins exactly from
/// three FFTs of about len(x) + bins points, a seventh of the padded FFT's work. Where that would
/// not be smaller, the padded FFT itself.
fn low_spectrum(x: &[f64], nfft: usize, bins: usize) -> Vec<f64> {
    let size = (x.len() + bins).next_power_of_two();
    if 3 * size >= nfft {
        let mut buf: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
        buf.resize(nfft, Complex::new(0.0, 0.0));
        plan_forward(nfft).process(&mut buf);
        return buf[..bins].iter().map(|c| c.norm()).collect();
    }
    // W^(m^2/2) with W = exp(-2 pi i / nfft); m^2 reduced mod 2 nfft in integers keeps the phase
    // exact however long the signal.
    let chirp = |m: usize| -> Complex<f64> {
        let r = ((m as u64 * m as u64) % (2 * nfft as u64)) as f64;
        Complex::from_polar(1.0, -std::f64::consts::PI * r / nfft as f64)
    };
    let zero = Complex::new(0.0, 0.0);
    let mut a = vec![zero; size];
    for (n, &v) in x.iter().enumerate() {
        a[n] = chirp(n) * v;
    }
    // b_m = conj(chirp(m)) for -(len - 1) <= m < bins, negative m wrapped to the end.
    let mut b = vec![zero; size];
    for m in 0..bins.max(x.len()) {
        let c = chirp(m).conj();
        if m < bins {
            b[m] = c;
        }
        if m > 0 && m < x.len() {
            b[size - m] = c;
        }
    }
    let fft = plan_forward(size);
    fft.process(&mut a);
    fft.process(&mut b);
    // Inverse FFT of the product as the conjugate of a forward FFT of its conjugate.
    for (p, q) in a.iter_mut().zip(&b) {
        *p = (*p * q).conj();
    }
    fft.process(&mut a);
    (0..bins)
        .map(|k| (a[k].conj() * chirp(k)).norm() / size as f64)
        .collect()
}

/// SPARC with seed 001's settings: fc 20 Hz, threshold 0.05, padding 4.
pub fn sal(speed: &[f64], fs: f64) -> Result<f64, MetricError> {
    sparc(speed, fs, 4, 20.0, 0.05)
}

/// Dimensionless jerk of a speed profile: -(T^3 / v_peak^2) * sum((d2v/dt2)^2) dt, with the
/// reference code's discretization (T = N / fs, second differences).
pub fn dimensionless_jerk(speed: &[f64], fs: f64) -> Result<f64, MetricError> {
    check("DLJ", speed, fs, 3)?;
    let peak = speed.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if peak == 0.0 {
        return Err(MetricError::Zero { metric: "DLJ" });
    }
    let dt = 1.0 / fs;
    let duration = speed.len() as f64 * dt;
    let sum: f64 = speed
        .windows(3)
        .map(|w| ((w[2] - 2.0 * w[1] + w[0]) / (dt * dt)).powi(2))
        .sum();
    Ok(-(duration.powi(3) / (peak * peak)) * sum * dt)
}

/// Log dimensionless jerk: -ln |DLJ|.
pub fn ldlj(speed: &[f64], fs: f64) -> Result<f64, MetricError> {
    Ok(-dimensionless_jerk(speed, fs)?.abs().ln())
}

/// Third derivative by central differences, j_i = (x_{i+2} - 2 x_{i+1} + 2 x_{i-1} - x_{i-2}) / 2h^3,
/// at every sample. The movement is taken to be at rest before and after (as segmented repetitions
/// and learned trajectories are), so the jerk at the ends, where a minimum-jerk movement has its
/// largest, is counted rather than cut off.
fn jerk(x: &[f64], fs: f64) -> Vec<f64> {
    let h3 = (1.0 / fs).powi(3);
    let (first, last) = (x[0], x[x.len() - 1]);
    let at = |i: isize| -> f64 {
        if i < 0 {
            first
        } else if i as usize >= x.len() {
            last
        } else {
            x[i as usize]
        }
    };
    (0..x.len() as isize)
        .map(|i| (at(i + 2) - 2.0 * at(i + 1) + 2.0 * at(i - 1) - at(i - 2)) / (2.0 * h3))
        .collect()
}

/// Normalized jerk score of a position profile (seed 001 Eq. 1): sqrt(1/2 * integral j^2 dt *
/// T^5 / L^2), L the path length. A minimum-jerk reach scores sqrt(360) = 18.97.
pub fn njs(position: &[f64], fs: f64) -> Result<f64, MetricError> {
    njs_path(&[position], fs)
}

/// NJS of a path with several components (the hand in x, y, z): j^2 = sum of the components'
/// squared jerks, L = the length of the path.
pub fn njs_path(components: &[&[f64]], fs: f64) -> Result<f64, MetricError> {
    let first = components.first().copied().unwrap_or(&[]);
    check("NJS", first, fs, 5)?;
    for c in components {
        check("NJS", c, fs, 5)?;
        if c.len() != first.len() {
            return Err(MetricError::TooShort {
                metric: "NJS (components of different lengths)",
                min: first.len(),
                got: c.len(),
            });
        }
    }
    let n = first.len();
    let dt = 1.0 / fs;
    let length: f64 = (1..n)
        .map(|i| {
            components
                .iter()
                .map(|c| (c[i] - c[i - 1]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .sum();
    if length == 0.0 {
        return Err(MetricError::Zero { metric: "NJS" });
    }
    let t = (n - 1) as f64 * dt;
    let integral: f64 = components
        .iter()
        .map(|c| jerk(c, fs).iter().map(|j| j * j).sum::<f64>())
        .sum::<f64>()
        * dt;
    Ok((0.5 * integral * t.powi(5) / (length * length)).sqrt())
}

/// Mean jerk magnitude over a position profile, units/s^3. Seed 001's Eq. 2 integrates the signed
/// jerk, which for a movement from rest to rest is (a(T) - a(0)) / T, about zero; the magnitude is
/// what its table reports in rad/s^3.
pub fn mean_jerk(position: &[f64], fs: f64) -> Result<f64, MetricError> {
    check("mean jerk", position, fs, 5)?;
    let j = jerk(position, fs);
    Ok(j.iter().map(|v| v.abs()).sum::<f64>() / j.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Minimum-jerk position from 0 to `d` over `t` s at `fs`, and its speed.
    fn min_jerk(d: f64, t: f64, fs: f64) -> (Vec<f64>, Vec<f64>) {
        let n = (t * fs).round() as usize;
        let (mut p, mut v) = (Vec::new(), Vec::new());
        for i in 0..=n {
            let s = i as f64 / n as f64;
            let [x, xd, _] = agree_model::spline::Quintic::min_jerk().at(s);
            p.push(d * x);
            v.push(d / t * xd);
        }
        (p, v)
    }

    #[test]
    fn sparc_of_a_minimum_jerk_profile() {
        for (t, fs) in [(1.0, 100.0), (1.5, 150.0), (2.0, 200.0), (1.0, 200.0)] {
            let (_, v) = min_jerk(0.3, t, fs);
            let s = sal(&v, fs).unwrap();
            assert!((s + 1.406).abs() < 0.01, "T {t} s, fs {fs} Hz: SPARC {s}");
        }
    }

    /// The chirp-z bins are the padded FFT's, on a profile long enough to take that path.
    #[test]
    fn low_spectrum_matches_the_padded_fft() {
        let x: Vec<f64> = (0..5321)
            .map(|i| {
                let t = i as f64 / 1000.0;
                (t * 1.3).sin().powi(2) + 0.01 * (t * 97.0).cos()
            })
            .collect();
        let nfft = 1 << 17;
        let fast = low_spectrum(&x, nfft, 2622);
        let mut full: Vec<Complex<f64>> = x.iter().map(|&v| Complex::new(v, 0.0)).collect();
        full.resize(nfft, Complex::new(0.0, 0.0));
        plan_forward(nfft).process(&mut full);
        let scale = full[0].norm();
        for (k, m) in fast.iter().enumerate() {
            assert!(
                (m - full[k].norm()).abs() < 1e-11 * scale,
                "bin {k}: {m} vs {}",
                full[k].norm()
            );
        }
    }

    #[test]
    fn reference_doctest_values() {
        // siva82kb/smoothness: t = arange(-1, 1, 0.01); move = exp(-5 t^2), fs = 100.
        let mv: Vec<f64> = (0..200)
            .map(|i| -1.0 + i as f64 * 0.01)
            .map(|t: f64| (-5.0 * t * t).exp())
            .collect();
        let s = sparc(&mv, 100.0, 4, 10.0, 0.05).unwrap();
        assert!((s + 1.41403).abs() < 1e-4, "SPARC {s}");
        let d = dimensionless_jerk(&mv, 100.0).unwrap();
        assert!((d + 335.74684).abs() < 1e-3, "DLJ {d}");
        assert!((ldlj(&mv, 100.0).unwrap() + 5.81636).abs() < 1e-4);
    }

    #[test]
    fn normalized_jerk_of_a_minimum_jerk_reach() {
        for fs in [100.0, 1000.0] {
            let (p, _) = min_jerk(0.5, 1.2, fs);
            let s = njs(&p, fs).unwrap();
            assert!((s - 360f64.sqrt()).abs() < 0.5, "fs {fs}: NJS {s}");
        }
    }

    #[test]
    fn dimensionless_jerk_of_a_minimum_jerk_profile() {
        // Analytic -204.8 (LDLJ -5.322) in the limit of fine sampling.
        let (_, v) = min_jerk(1.0, 1.0, 1000.0);
        let d = dimensionless_jerk(&v, 1000.0).unwrap();
        assert!((d + 204.8).abs() < 2.0, "DLJ {d}");
    }

    #[test]
    fn a_jerkier_movement_scores_worse() {
        let fs = 100.0;
        let (p, v) = min_jerk(0.4, 1.5, fs);
        let wobble: Vec<f64> = p
            .iter()
            .enumerate()
            .map(|(i, x)| x + 0.004 * (i as f64 * 0.9).sin())
            .collect();
        let wv: Vec<f64> = v
            .iter()
            .enumerate()
            .map(|(i, x)| x + 0.3 * (i as f64 * 0.9).cos())
            .collect();
        assert!(njs(&wobble, fs).unwrap() > njs(&p, fs).unwrap());
        assert!(mean_jerk(&wobble, fs).unwrap() > mean_jerk(&p, fs).unwrap());
        assert!(sal(&wv, fs).unwrap() < sal(&v, fs).unwrap());
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(matches!(
            sal(&[1.0], 100.0),
            Err(MetricError::TooShort { .. })
        ));
        assert!(matches!(
            sal(&[0.0; 10], 100.0),
            Err(MetricError::Zero { .. })
        ));
        assert!(matches!(
            njs(&[1.0; 10], 100.0),
            Err(MetricError::Zero { .. })
        ));
        assert!(matches!(
            njs(&[0.0, 1.0, f64::NAN, 1.0, 2.0], 100.0),
            Err(MetricError::NotFinite { .. })
        ));
        assert!(matches!(
            ldlj(&[1.0, 2.0, 3.0], 0.0),
            Err(MetricError::BadRate { .. })
        ));
    }
}
