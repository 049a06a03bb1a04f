//! Probabilistic movement primitives (Paraschos et al. 2013) as `movement_primitives` 0.9.1's
//! `ProMP(n_dims, n_weights_per_dim).imitate(Ts, Ys)` fits them: normalized Gaussian basis
//! functions on [0, 1] (overlap 0.7), a weight distribution learned by expectation-maximization
//! on the repetitions' first differences (Lazaric and Ghavamzadeh 2010, gamma 0.7, up to 1000
//! iterations until the mean weights move less than 1e-5). Its mean is the learned trajectory
//! and its variance the 2-sigma band the plot shows.
//!
//! The library builds dense (steps x joints)^2 matrices; here they are never formed: every one
//! is block-diagonal by joint with one repeated block, and the differencing matrix is bidiagonal.

use super::pinv;
use nalgebra::{DMatrix, DVector};

const OVERLAP: f64 = 0.7;
const GAMMA: f64 = 0.7;
const MAX_ITER: usize = 1000;
const MIN_DELTA: f64 = 1e-5;

#[derive(Debug, Clone, PartialEq)]
pub struct ProMp {
    pub weights_per_joint: usize,
    pub joints: usize,
    /// Joint-major: weights of joint d at d * weights_per_joint..
    pub weight_mean: DVector<f64>,
    pub weight_cov: DMatrix<f64>,
    pub variance: f64,
    pub iterations: usize,
}

/// Normalized activations (weights x steps) at the times `t` scaled so that their largest is 1.
fn activations(weights: usize, t: &[f64]) -> DMatrix<f64> {
    let h = -1.0 / (8.0 * (weights * weights) as f64 * OVERLAP.ln());
    let top = t.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let centers: Vec<f64> = (0..weights)
        .map(|k| {
            if weights > 1 {
                k as f64 / (weights - 1) as f64
            } else {
                0.0
            }
        })
        .collect();
    let mut a = DMatrix::zeros(weights, t.len());
    for (s, &ts) in t.iter().enumerate() {
        let ts = ts / top;
        let mut sum = 0.0;
        for (k, c) in centers.iter().enumerate() {
            let v = (-(ts - c).powi(2) / (2.0 * h)).exp();
            a[(k, s)] = v;
            sum += v;
        }
        for k in 0..weights {
            a[(k, s)] /= sum;
        }
    }
    a
}

impl ProMp {
    /// Fit to repetitions `reps[r][j][s]`, all of one length, on normalized time.
    pub fn imitate(reps: &[Vec<Vec<f64>>], weights: usize) -> ProMp {
        let (m, joints, n) = (reps.len(), reps[0].len(), reps[0][0].len());
        let t: Vec<f64> = (0..n).map(|s| s as f64 / (n - 1) as f64).collect();
        let phi = activations(weights, &t);
        // B = Phi H^T with H = I - gamma (superdiagonal): B[:, y] = phi[:, y] - gamma phi[:, y+1].
        let mut b = phi.clone();
        for y in 0..n - 1 {
            for k in 0..weights {
                b[(k, y)] = phi[(k, y)] - GAMMA * phi[(k, y + 1)];
            }
        }
        let g = &b * b.transpose();
        let nw = weights * joints;
        let mut g_full = DMatrix::zeros(nw, nw);
        for d in 0..joints {
            g_full
                .view_mut((d * weights, d * weights), (weights, weights))
                .copy_from(&g);
        }
        // Per repetition: Phi H^T R (R = H y) and R^T R.
        let (mut phr, mut rr) = (Vec::new(), Vec::new());
        for rep in reps {
            let mut v = DVector::zeros(nw);
            let mut sq = 0.0;
            for (d, y) in rep.iter().enumerate() {
                let r: DVector<f64> = DVector::from_iterator(
                    n,
                    (0..n).map(|s| {
                        if s + 1 < n {
                            y[s] - GAMMA * y[s + 1]
                        } else {
                            y[s]
                        }
                    }),
                );
                sq += r.dot(&r);
                v.rows_mut(d * weights, weights).copy_from(&(&b * &r));
            }
            phr.push(v);
            rr.push(sq);
        }
        let samples = (m * n) as f64;
        let mut mean = DVector::zeros(nw);
        let mut cov = DMatrix::identity(nw, nw);
        let mut variance = 1.0;
        let mut iterations = 0;
        let mut means = vec![DVector::zeros(nw); m];
        for _ in 0..MAX_ITER {
            iterations += 1;
            let old = mean.clone();
            // Every repetition has the same length, so one posterior covariance serves all.
            let prior_prec = pinv(&cov);
            let post = pinv(&(&g_full / variance + &prior_prec));
            let prior_term = &prior_prec * &mean;
            for (mu, v) in means.iter_mut().zip(&phr) {
                *mu = &post * (v / variance + &prior_term);
            }
            mean = means.iter().fold(DVector::zeros(nw), |a, x| a + x) / m as f64;
            let mut scatter = &post * m as f64;
            for mu in &means {
                let c = mu - &mean;
                scatter += &c * c.transpose();
            }
            cov = scatter / m as f64;
            let trace = (&g_full * &post).trace();
            let mut v = 0.0;
            for ((mu, p), r) in means.iter().zip(&phr).zip(&rr) {
                v += trace + r - 2.0 * p.dot(mu) + mu.dot(&(&g_full * mu));
            }
            let norm = means.iter().map(|x| x.norm_squared()).sum::<f64>().sqrt();
            variance = v / (norm * m as f64 * joints as f64 * samples + 2.0);
            if (&mean - &old).norm() < MIN_DELTA {
                break;
            }
        }
        ProMp {
            weights_per_joint: weights,
            joints,
            weight_mean: mean,
            weight_cov: cov,
            variance,
            iterations,
        }
    }

    /// Mean and standard deviation of every joint at `n` samples over normalized time.
    pub fn mean_and_std(&self, n: usize) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
        let w = self.weights_per_joint;
        let t: Vec<f64> = (0..n).map(|s| s as f64 / (n - 1).max(1) as f64).collect();
        let phi = activations(w, &t);
        let (mut mean, mut std) = (Vec::new(), Vec::new());
        for d in 0..self.joints {
            let mu = self.weight_mean.rows(d * w, w);
            let block = self.weight_cov.view((d * w, d * w), (w, w));
            let (mut m, mut s) = (Vec::with_capacity(n), Vec::with_capacity(n));
            for k in 0..n {
                let a = phi.column(k);
                m.push(a.dot(&mu));
                s.push((a.dot(&(block * a))).max(0.0).sqrt());
            }
            mean.push(m);
            std.push(s);
        }
        (mean, std)
    }
}
