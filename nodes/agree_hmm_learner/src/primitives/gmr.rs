//! Gaussian mixture regression (Calinon et al. 2007) as `gmr` 2.0.3 computes it: a Gaussian
//! mixture on (phase, joint angles) fitted by its expectation-maximization (stopping when the
//! responsibilities change by less than 1e-4, at most 100 iterations), then the joint angles'
//! conditional mean given the phase. The initial mixture is this crate's (deterministic: means
//! at evenly spaced phases of the repetitions' per-sample mean, unit covariances as `gmr`'s own
//! default, equal priors); from the same initial mixture and iteration count `gmr` gives the
//! same trajectory (the tests check it).

use nalgebra::{DMatrix, DVector};

const R_DIFF: f64 = 1e-4;
const MAX_ITER: usize = 100;

#[derive(Debug, Clone, PartialEq)]
pub struct Gmm {
    pub priors: Vec<f64>,
    pub means: Vec<DVector<f64>>,
    pub covariances: Vec<DMatrix<f64>>,
}

/// Cholesky factor (lower) as LAPACK's potrf reads it, with `gmr`'s fallback of +1e-3 on the
/// diagonal for a matrix that is not positive definite.
fn cholesky(s: &DMatrix<f64>) -> DMatrix<f64> {
    let factor = |m: &DMatrix<f64>| -> Option<DMatrix<f64>> {
        let n = m.nrows();
        let mut l = DMatrix::zeros(n, n);
        for j in 0..n {
            let d = m[(j, j)] - (0..j).map(|k| l[(j, k)] * l[(j, k)]).sum::<f64>();
            // potrf's test: a pivot that is not positive (or NaN) fails.
            if d.is_nan() || d <= 0.0 {
                return None;
            }
            l[(j, j)] = d.sqrt();
            for i in j + 1..n {
                let v = m[(i, j)] - (0..j).map(|k| l[(i, k)] * l[(j, k)]).sum::<f64>();
                l[(i, j)] = v / l[(j, j)];
            }
        }
        Some(l)
    };
    factor(s).unwrap_or_else(|| {
        let n = s.nrows();
        factor(&(s + DMatrix::identity(n, n) * 1e-3))
            .unwrap_or_else(|| DMatrix::identity(n, n) * 1e-3f64.sqrt())
    })
}

/// Per component: its normalization factor and every sample's exponent.
fn norm_and_exponents(mean: &[f64], cov: &DMatrix<f64>, x: &[Vec<f64>]) -> (f64, Vec<f64>) {
    let l = cholesky(cov);
    let dim = mean.len();
    let det: f64 = (0..dim).map(|i| l[(i, i)]).product();
    let c = (2.0 * std::f64::consts::PI).powf(-(dim as f64) / 2.0) / det.max(f64::EPSILON);
    let mut z = vec![0.0; dim];
    let e = x
        .iter()
        .map(|xi| {
            for i in 0..dim {
                let v = xi[i] - mean[i] - (0..i).map(|k| l[(i, k)] * z[k]).sum::<f64>();
                z[i] = v / l[(i, i)];
            }
            -0.5 * z.iter().map(|v| v * v).sum::<f64>()
        })
        .collect();
    (c, e)
}

/// Responsibilities `r[i][k]`: linear-space densities after subtracting each sample's largest
/// exponent, as `gmr` does.
fn weights(factors: &[(f64, Vec<f64>)], priors: &[f64], samples: usize) -> Vec<Vec<f64>> {
    (0..samples)
        .map(|i| {
            let top = factors
                .iter()
                .map(|f| f.1[i])
                .fold(f64::NEG_INFINITY, f64::max);
            let p: Vec<f64> = factors
                .iter()
                .zip(priors)
                .map(|((c, e), pi)| pi * c * (e[i] - top).exp())
                .collect();
            let sum: f64 = p.iter().sum();
            p.iter().map(|v| v / sum).collect()
        })
        .collect()
}

impl Gmm {
    fn responsibilities(&self, x: &[Vec<f64>]) -> Vec<Vec<f64>> {
        let factors: Vec<(f64, Vec<f64>)> = self
            .means
            .iter()
            .zip(&self.covariances)
            .map(|(m, c)| norm_and_exponents(m.as_slice(), c, x))
            .collect();
        weights(&factors, &self.priors, x.len())
    }

    fn m_step(&mut self, x: &[Vec<f64>], r: &[Vec<f64>]) {
        let (k, dim) = (self.priors.len(), x[0].len());
        let w: Vec<f64> = (0..k)
            .map(|c| r.iter().map(|ri| ri[c]).sum::<f64>() + 10.0 * f64::EPSILON)
            .collect();
        let total: f64 = w.iter().sum();
        for c in 0..k {
            self.priors[c] = w[c] / total;
            let mut mean = DVector::zeros(dim);
            for (xi, ri) in x.iter().zip(r) {
                let rn = ri[c] / w[c];
                for d in 0..dim {
                    mean[d] += rn * xi[d];
                }
            }
            let mut cov = DMatrix::zeros(dim, dim);
            for (xi, ri) in x.iter().zip(r) {
                let rn = ri[c] / w[c];
                for a in 0..dim {
                    let da = rn * (xi[a] - mean[a]);
                    for b in 0..dim {
                        cov[(a, b)] += da * (xi[b] - mean[b]);
                    }
                }
            }
            self.means[c] = mean;
            self.covariances[c] = cov;
        }
    }

    /// EM from this mixture: at most `max_iter` iterations, stopping (before the M-step) once the
    /// responsibilities move less than `r_diff` (Frobenius). Returns the M-steps done.
    pub fn fit(&mut self, x: &[Vec<f64>], max_iter: usize, r_diff: f64) -> usize {
        let mut prev: Option<Vec<Vec<f64>>> = None;
        for it in 0..max_iter {
            let r = self.responsibilities(x);
            let change = match &prev {
                None => r.iter().flatten().map(|v| v * v).sum::<f64>().sqrt(),
                Some(p) => r
                    .iter()
                    .flatten()
                    .zip(p.iter().flatten())
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>()
                    .sqrt(),
            };
            if change < r_diff {
                return it;
            }
            self.m_step(x, &r);
            prev = Some(r);
        }
        max_iter
    }

    /// The conditional mean of dimensions 1.. given dimension 0 at each of `at`.
    pub fn predict(&self, at: &[f64]) -> Vec<Vec<f64>> {
        let dim = self.means[0].len();
        let marginals: Vec<(f64, Vec<f64>)> = self
            .means
            .iter()
            .zip(&self.covariances)
            .map(|(m, c)| {
                let s = DMatrix::from_element(1, 1, c[(0, 0)]);
                let xs: Vec<Vec<f64>> = at.iter().map(|&a| vec![a]).collect();
                norm_and_exponents(&[m[0]], &s, &xs)
            })
            .collect();
        let h = weights(&marginals, &self.priors, at.len());
        at.iter()
            .zip(&h)
            .map(|(&a, hj)| {
                (1..dim)
                    .map(|o| {
                        self.means
                            .iter()
                            .zip(&self.covariances)
                            .zip(hj)
                            .map(|((m, c), w)| {
                                let s = c[(0, 0)];
                                let beta = if s != 0.0 { c[(o, 0)] / s } else { 0.0 };
                                w * (m[o] + beta * (a - m[0]))
                            })
                            .sum::<f64>()
                    })
                    .collect()
            })
            .collect()
    }
}

/// This crate's initial mixture on samples (phase, q...) of repetitions `reps[r][j][s]`: equal
/// priors, unit covariances, component k's mean the per-sample mean at phase (k + 0.5) / K.
pub fn initial(reps: &[Vec<Vec<f64>>], components: usize) -> Gmm {
    let (joints, n) = (reps[0].len(), reps[0][0].len());
    let dim = joints + 1;
    let means = (0..components)
        .map(|k| {
            let s = (((k as f64 + 0.5) / components as f64) * (n - 1) as f64).round() as usize;
            let mut m = DVector::zeros(dim);
            m[0] = s as f64 / (n - 1) as f64;
            for j in 0..joints {
                m[j + 1] = reps.iter().map(|r| r[j][s]).sum::<f64>() / reps.len() as f64;
            }
            m
        })
        .collect();
    Gmm {
        priors: vec![1.0 / components as f64; components],
        means,
        covariances: vec![DMatrix::identity(dim, dim); components],
    }
}

/// The samples (phase, q...) of every repetition, phase in [0, 1].
pub fn samples(reps: &[Vec<Vec<f64>>]) -> Vec<Vec<f64>> {
    let n = reps[0][0].len();
    reps.iter()
        .flat_map(|r| {
            (0..n).map(move |s| {
                std::iter::once(s as f64 / (n - 1) as f64)
                    .chain(r.iter().map(move |x| x[s]))
                    .collect()
            })
        })
        .collect()
}

/// Fit the default mixture and return (trajectory `[j][s]` at `n` samples, M-steps done).
pub fn regress(reps: &[Vec<Vec<f64>>], components: usize, n: usize) -> (Vec<Vec<f64>>, Gmm, usize) {
    let x = samples(reps);
    let mut g = initial(reps, components);
    let steps = g.fit(&x, MAX_ITER, R_DIFF);
    let at: Vec<f64> = (0..n).map(|s| s as f64 / (n - 1) as f64).collect();
    let rows = g.predict(&at);
    let joints = reps[0].len();
    let out = (0..joints)
        .map(|j| rows.iter().map(|r| r[j]).collect())
        .collect();
    (out, g, steps)
}
