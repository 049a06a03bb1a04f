//! Jerk minimization that keeps the end points (the last step of seed 001's LbD).
//!
//! The composed trajectory is replaced by a quintic B-spline fitted by penalized least squares:
//! min sum_i (y_i - q(t_i))^2 + lambda * sum_k (third difference of the coefficients)^2 (a P-spline,
//! Eilers & Marx 1996; the third difference of the coefficients is proportional to the spline's mean
//! jerk over a knot span). The first and last three coefficients are tied to the end samples, so the
//! result starts and ends exactly at the demonstrated end points with zero velocity and acceleration:
//! the robot leaves rest and comes back to rest without a jump in acceleration. A quintic B-spline has
//! continuous jerk, so it can be sampled at any rate the player needs.

use nalgebra::{DMatrix, DVector};

/// A clamped B-spline on a uniform knot grid over [0, duration].
#[derive(Debug, Clone, PartialEq)]
pub struct BSpline {
    pub degree: usize,
    pub knots: Vec<f64>,
    pub coef: Vec<f64>,
}

impl BSpline {
    /// Index of the knot span holding x (degree <= span < coef.len()).
    fn span(&self, x: f64) -> usize {
        let n = self.coef.len();
        if x >= self.knots[n] {
            return n - 1;
        }
        let p = self.degree;
        // knots[p..=n] is increasing; find the last knot <= x.
        let idx = self.knots[p..=n].partition_point(|k| *k <= x);
        (p + idx.saturating_sub(1)).min(n - 1)
    }

    /// Value at x by de Boor's algorithm; x is clamped to the spline's range.
    pub fn eval(&self, x: f64) -> f64 {
        let p = self.degree;
        if self.coef.is_empty() {
            return 0.0;
        }
        let x = x.clamp(self.knots[p], self.knots[self.coef.len()]);
        let k = self.span(x);
        let mut d: Vec<f64> = (0..=p).map(|j| self.coef[j + k - p]).collect();
        for r in 1..=p {
            for j in (r..=p).rev() {
                let i = j + k - p;
                let den = self.knots[i + p + 1 - r] - self.knots[i];
                let alpha = if den > 0.0 {
                    (x - self.knots[i]) / den
                } else {
                    0.0
                };
                d[j] = (1.0 - alpha) * d[j - 1] + alpha * d[j];
            }
        }
        d[p]
    }

    /// The derivative, a B-spline of one degree less on the inner knots.
    pub fn derivative(&self) -> BSpline {
        let p = self.degree;
        if p == 0 {
            return BSpline {
                degree: 0,
                knots: self.knots.clone(),
                coef: vec![0.0; self.coef.len()],
            };
        }
        let coef = (0..self.coef.len() - 1)
            .map(|i| {
                let den = self.knots[i + p + 1] - self.knots[i + 1];
                if den > 0.0 {
                    p as f64 * (self.coef[i + 1] - self.coef[i]) / den
                } else {
                    0.0
                }
            })
            .collect();
        BSpline {
            degree: p - 1,
            knots: self.knots[1..self.knots.len() - 1].to_vec(),
            coef,
        }
    }

    /// The non-zero basis functions at x: (first index, values of degree + 1 functions).
    fn basis(&self, x: f64) -> (usize, Vec<f64>) {
        let p = self.degree;
        let x = x.clamp(self.knots[p], self.knots[self.coef.len()]);
        let k = self.span(x);
        let t = &self.knots;
        // Cox-de Boor, "The NURBS Book" algorithm A2.2.
        let mut n = vec![0.0; p + 1];
        let (mut left, mut right) = (vec![0.0; p + 1], vec![0.0; p + 1]);
        n[0] = 1.0;
        for j in 1..=p {
            left[j] = x - t[k + 1 - j];
            right[j] = t[k + j] - x;
            let mut saved = 0.0;
            for r in 0..j {
                let den = right[r + 1] + left[j - r];
                let temp = if den > 0.0 { n[r] / den } else { 0.0 };
                n[r] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            n[j] = saved;
        }
        (k - p, n)
    }
}

/// Parameters of the jerk minimization.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothParams {
    /// Knot spacing, s. It must be short against the movement (0.02 s: 50 knots per second).
    pub knot_spacing_s: f64,
    /// Weight of the jerk penalty against the fit, per sample (dimensionless).
    pub lambda: f64,
}

impl SmoothParams {
    /// The weight that halves a sine of `cutoff_hz`: the smoother's response to a sine of frequency
    /// f is about 1 / (1 + lambda (2 sin(pi f h))^6) (a third-order difference penalty on
    /// coefficients h apart), so lambda = (2 sin(pi fc h))^-6. Content well below fc passes, tremor
    /// and sensor noise above it are removed. Requires fc h < 1/2.
    pub fn from_cutoff(knot_spacing_s: f64, cutoff_hz: f64) -> SmoothParams {
        let x = 2.0 * (std::f64::consts::PI * cutoff_hz * knot_spacing_s).sin();
        SmoothParams {
            knot_spacing_s,
            lambda: x.powi(-6),
        }
    }
}

const DEGREE: usize = 5;
/// Coefficients tied to each end sample: position, velocity and acceleration at the end points.
const TIED: usize = 3;

/// Fit the jerk-minimizing spline to samples `y` taken at `fs` Hz (t_i = i / fs). Returns None for
/// fewer than 2 samples or a non-positive rate or spacing.
pub fn min_jerk_spline(y: &[f64], fs: f64, p: &SmoothParams) -> Option<BSpline> {
    let positive = |x: f64| x > 0.0 && x.is_finite();
    if y.len() < 2 || !positive(fs) || !positive(p.knot_spacing_s) {
        return None;
    }
    let duration = (y.len() - 1) as f64 / fs;
    // At least enough spans that the free coefficients exist (n >= 2 * TIED + 1).
    let spans = ((duration / p.knot_spacing_s).round() as usize).max(2 * TIED + 1 - DEGREE + 1);
    let h = duration / spans as f64;
    let mut knots = vec![0.0; DEGREE];
    knots.extend((0..=spans).map(|i| i as f64 * h));
    knots.extend(std::iter::repeat_n(duration, DEGREE));
    let n = spans + DEGREE;
    let (y0, y1) = (y[0], y[y.len() - 1]);
    let mut s = BSpline {
        degree: DEGREE,
        knots,
        coef: vec![0.0; n],
    };
    let free = n - 2 * TIED;
    // Normal equations for the free coefficients c[TIED..n-TIED]; the tied ones move to the right.
    let mut ata = DMatrix::<f64>::zeros(free, free);
    let mut atb = DVector::<f64>::zeros(free);
    let fixed = |i: usize| {
        if i < TIED {
            Some(y0)
        } else if i >= n - TIED {
            Some(y1)
        } else {
            None
        }
    };
    for (i, &yi) in y.iter().enumerate() {
        let (first, b) = s.basis(i as f64 / fs);
        let mut rhs = yi;
        for (r, br) in b.iter().enumerate() {
            if let Some(v) = fixed(first + r) {
                rhs -= br * v;
            }
        }
        for (r, br) in b.iter().enumerate() {
            if fixed(first + r).is_some() {
                continue;
            }
            let fr = first + r - TIED;
            atb[fr] += br * rhs;
            for (c, bc) in b.iter().enumerate() {
                if fixed(first + c).is_none() {
                    ata[(fr, first + c - TIED)] += br * bc;
                }
            }
        }
    }
    // Penalty: lambda * (samples per coefficient) * sum (D3 c)^2, each third difference spanning
    // coefficients k..k+3; tied coefficients contribute to the right-hand side.
    let weight = p.lambda * y.len() as f64 / n as f64;
    const D3: [f64; 4] = [-1.0, 3.0, -3.0, 1.0];
    for k in 0..n - 3 {
        let mut known = 0.0;
        for (a, da) in D3.iter().enumerate() {
            if let Some(v) = fixed(k + a) {
                known += da * v;
            }
        }
        for (a, da) in D3.iter().enumerate() {
            if fixed(k + a).is_some() {
                continue;
            }
            let fa = k + a - TIED;
            atb[fa] -= weight * da * known;
            for (b, db) in D3.iter().enumerate() {
                if fixed(k + b).is_none() {
                    ata[(fa, k + b - TIED)] += weight * da * db;
                }
            }
        }
    }
    let c = ata.cholesky()?.solve(&atb);
    for i in 0..n {
        s.coef[i] = fixed(i).unwrap_or_else(|| c[i - TIED]);
    }
    Some(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::metrics::njs;

    fn p() -> SmoothParams {
        SmoothParams::from_cutoff(0.02, 2.0)
    }

    #[test]
    fn a_spline_reproduces_a_polynomial_and_its_derivatives() {
        // A degree-5 spline holds any quintic exactly; fit one with no penalty on a fine grid.
        let fs = 200.0;
        let f = |t: f64| 0.3 + 0.2 * t - 0.1 * t * t + 0.05 * t.powi(3);
        let y: Vec<f64> = (0..=200).map(|i| f(i as f64 / fs)).collect();
        let s = min_jerk_spline(&y, fs, &SmoothParams { lambda: 0.0, ..p() }).unwrap();
        // Interior matches (the ends are tied to rest, which a cubic is not).
        let mid = s.eval(0.5);
        assert!((mid - f(0.5)).abs() < 2e-3, "{mid} vs {}", f(0.5));
        let d = s.derivative();
        assert_eq!(d.degree, 4);
        // Derivative of the spline against a finite difference of the spline.
        let fd = (s.eval(0.50001) - s.eval(0.49999)) / 0.00002;
        assert!((d.eval(0.5) - fd).abs() < 1e-6);
    }

    #[test]
    fn keeps_end_points_and_ends_at_rest() {
        let fs = 100.0;
        let y: Vec<f64> = (0..=300)
            .map(|i| {
                let t = i as f64 / fs;
                0.2 + 0.5 * t + 0.05 * (40.0 * t).sin()
            })
            .collect();
        let s = min_jerk_spline(&y, fs, &p()).unwrap();
        let (v, a) = (s.derivative(), s.derivative().derivative());
        let end = 3.0;
        assert!((s.eval(0.0) - y[0]).abs() < 1e-12);
        assert!((s.eval(end) - y[300]).abs() < 1e-12);
        for t in [0.0, end] {
            assert!(v.eval(t).abs() < 1e-9, "velocity at {t}: {}", v.eval(t));
            assert!(a.eval(t).abs() < 1e-9, "acceleration at {t}: {}", a.eval(t));
        }
    }

    #[test]
    fn reduces_jerk_of_a_noisy_reach_and_stays_close() {
        let fs = 1000.0;
        let n = 2000;
        let clean: Vec<f64> = (0..=n)
            .map(|i| {
                let s = i as f64 / n as f64;
                1.0 * (10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5))
            })
            .collect();
        let noisy: Vec<f64> = clean
            .iter()
            .enumerate()
            .map(|(i, c)| c + 0.004 * ((i as f64) * 0.37).sin() + 0.003 * ((i as f64) * 1.9).cos())
            .collect();
        let s = min_jerk_spline(&noisy, fs, &p()).unwrap();
        let out: Vec<f64> = (0..=n).map(|i| s.eval(i as f64 / fs)).collect();
        let before = njs(&noisy, fs).unwrap();
        let after = njs(&out, fs).unwrap();
        assert!(after < before / 10.0, "NJS {before} -> {after}");
        // Near the minimum-jerk value of the underlying reach (18.97).
        assert!(after < 25.0, "NJS after {after}");
        let err = out
            .iter()
            .zip(&clean)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(err < 0.01, "max deviation {err}");
    }

    #[test]
    fn tremor_above_the_cutoff_is_removed_and_slow_motion_kept() {
        let fs = 1000.0;
        let amplitude = |f: f64| {
            let y: Vec<f64> = (0..=4000)
                .map(|i| (2.0 * std::f64::consts::PI * f * i as f64 / fs).sin())
                .collect();
            let s = min_jerk_spline(&y, fs, &p()).unwrap();
            // Peak over the middle half (the tied ends force rest).
            (1000..3000)
                .map(|i| s.eval(i as f64 / fs).abs())
                .fold(0.0f64, f64::max)
        };
        assert!(amplitude(0.5) > 0.95, "0.5 Hz: {}", amplitude(0.5));
        let half = amplitude(2.0);
        assert!((half - 0.5).abs() < 0.1, "2 Hz: {half}");
        assert!(amplitude(9.0) < 0.01, "9 Hz: {}", amplitude(9.0));
    }

    #[test]
    fn short_or_bad_input_is_refused() {
        assert!(min_jerk_spline(&[1.0], 100.0, &p()).is_none());
        assert!(min_jerk_spline(&[1.0, 2.0], 0.0, &p()).is_none());
        // Two samples still give a valid rest-to-rest spline.
        let s = min_jerk_spline(&[1.0, 2.0], 100.0, &p()).unwrap();
        assert!((s.eval(0.01) - 2.0).abs() < 1e-12);
    }
}
