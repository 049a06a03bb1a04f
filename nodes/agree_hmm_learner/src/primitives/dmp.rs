//! Dynamic movement primitives (Ijspeert et al. 2013) as `movement_primitives` 0.9.1's
//! `DMP(n_dims, execution_time, dt, n_weights_per_dim).imitate(T, Y)` then `open_loop()` fit and
//! run them: a critically damped spring to the goal (alpha 25, beta 6.25) driven by a forcing
//! term of normalized radial basis functions in the phase of a canonical system (alpha_z =
//! -ln 0.01, overlap 0.8), its weights by least squares, integrated by the library's RK4 step.

use super::pinv;
use nalgebra::DMatrix;

const ALPHA_Y: f64 = 25.0;
const BETA_Y: f64 = 6.25;
const OVERLAP: f64 = 0.8;

fn alpha_z() -> f64 {
    -(0.01f64.ln())
}

/// The phase at time t of a movement from 0 to `tau`.
fn phase(t: f64, tau: f64) -> f64 {
    ((-alpha_z()) * t / tau).exp()
}

#[derive(Debug, Clone, PartialEq)]
pub struct Dmp {
    pub tau: f64,
    pub dt: f64,
    pub start: Vec<f64>,
    pub goal: Vec<f64>,
    /// weights[d][k].
    pub weights: Vec<Vec<f64>>,
    centers: Vec<f64>,
    widths: Vec<f64>,
}

/// Centers at the phase of evenly spaced times, widths from the next center's distance.
fn basis(n: usize, tau: f64) -> (Vec<f64>, Vec<f64>) {
    let step = tau / (n - 1) as f64;
    let centers: Vec<f64> = (0..n)
        .map(|i| {
            if i == 0 {
                phase(0.0, tau)
            } else {
                phase(i as f64 * step, tau)
            }
        })
        .collect();
    let log_overlap = -(OVERLAP.ln());
    let mut widths: Vec<f64> = centers
        .windows(2)
        .map(|w| log_overlap / (w[1] - w[0]).powi(2))
        .collect();
    widths.push(widths[widths.len() - 1]);
    (centers, widths)
}

/// numpy's `gradient` with unit spacing (one-sided at the ends).
fn gradient(x: &[f64]) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|i| match i {
            0 => x[1] - x[0],
            i if i == n - 1 => x[n - 1] - x[n - 2],
            i => (x[i + 1] - x[i - 1]) / 2.0,
        })
        .collect()
}

impl Dmp {
    /// Fit to one demonstration `y[d][s]` sampled every `dt` s from time 0.
    pub fn imitate(y: &[Vec<f64>], dt: f64, weights: usize) -> Dmp {
        let n = y[0].len();
        let t: Vec<f64> = (0..n).map(|s| s as f64 * dt).collect();
        let tau = t[n - 1];
        let (centers, widths) = basis(weights, tau);
        let dts = gradient(&t);
        // Design matrix X[k, s] = z_s a_k(z_s).
        let mut x = DMatrix::zeros(weights, n);
        for (s, &ts) in t.iter().enumerate() {
            let z = phase(ts, tau);
            let act = normalized(&centers, &widths, z);
            for k in 0..weights {
                x[(k, s)] = z * act[k];
            }
        }
        let inv = pinv(&(&x * x.transpose()));
        let mut w = Vec::new();
        for yd in y {
            let mut v: Vec<f64> = gradient(yd).iter().zip(&dts).map(|(a, b)| a / b).collect();
            v[n - 1] = 0.0;
            let mut a: Vec<f64> = gradient(&v).iter().zip(&dts).map(|(a, b)| a / b).collect();
            a[n - 1] = 0.0;
            let g = yd[n - 1];
            let f = DMatrix::from_iterator(
                n,
                1,
                (0..n).map(|s| tau * tau * a[s] - ALPHA_Y * (BETA_Y * (g - yd[s]) - v[s] * tau)),
            );
            let wd = &inv * (&x * f);
            w.push(wd.iter().copied().collect());
        }
        Dmp {
            tau,
            dt,
            start: y.iter().map(|d| d[0]).collect(),
            goal: y.iter().map(|d| d[n - 1]).collect(),
            weights: w,
            centers,
            widths,
        }
    }

    fn forcing(&self, z: f64) -> Vec<f64> {
        let act = normalized(&self.centers, &self.widths, z);
        self.weights
            .iter()
            .map(|w| z * w.iter().zip(&act).map(|(a, b)| a * b).sum::<f64>())
            .collect()
    }

    /// The open-loop rollout `[d][s]` at times s dt, as many samples as `arange(0, tau + dt, dt)`.
    pub fn open_loop(&self) -> Vec<Vec<f64>> {
        let dims = self.start.len();
        let steps = ((self.tau + self.dt) / self.dt).ceil() as usize;
        let tau2 = self.tau * self.tau;
        let acc = |y: &[f64], v: &[f64], f: &[f64], out: &mut [f64]| {
            for d in 0..dims {
                out[d] =
                    (ALPHA_Y * (BETA_Y * (self.goal[d] - y[d]) - self.tau * v[d]) + f[d]) / tau2;
            }
        };
        let mut y = self.start.clone();
        let mut v = vec![0.0; dims];
        let mut out: Vec<Vec<f64>> = y.iter().map(|&p| vec![p]).collect();
        let (mut k0, mut k1, mut k2, mut k3) = (
            vec![0.0; dims],
            vec![0.0; dims],
            vec![0.0; dims],
            vec![0.0; dims],
        );
        let (mut c1, mut c2, mut c3) = (vec![0.0; dims], vec![0.0; dims], vec![0.0; dims]);
        let mut tmp = vec![0.0; dims];
        for i in 1..steps {
            let (last, t) = ((i - 1) as f64 * self.dt, i as f64 * self.dt);
            let h = t - last;
            let h2 = 0.5 * h;
            // The library evaluates the forcing term at the step's end time t, t + h/2, t + h.
            let f0 = self.forcing(phase(t, self.tau));
            let f1 = self.forcing(phase(t + h2, self.tau));
            let f2 = self.forcing(phase(t + h, self.tau));
            acc(&y, &v, &f0, &mut k0);
            for d in 0..dims {
                c1[d] = v[d] + h2 * k0[d];
                tmp[d] = y[d] + h2 * v[d];
            }
            acc(&tmp, &c1, &f1, &mut k1);
            for d in 0..dims {
                c2[d] = v[d] + h2 * k1[d];
                tmp[d] = y[d] + h2 * c1[d];
            }
            acc(&tmp, &c2, &f1, &mut k2);
            for d in 0..dims {
                c3[d] = v[d] + h * k2[d];
                tmp[d] = y[d] + h * c2[d];
            }
            acc(&tmp, &c3, &f2, &mut k3);
            for d in 0..dims {
                y[d] += h * (v[d] + 2.0 * c1[d] + 2.0 * c2[d] + c3[d]) / 6.0;
                v[d] += h * (k0[d] + 2.0 * k1[d] + 2.0 * k2[d] + k3[d]) / 6.0;
                out[d].push(y[d]);
            }
        }
        out
    }
}

fn normalized(centers: &[f64], widths: &[f64], z: f64) -> Vec<f64> {
    let psi: Vec<f64> = centers
        .iter()
        .zip(widths)
        .map(|(c, h)| (-h * (z - c).powi(2)).exp())
        .collect();
    let sum: f64 = psi.iter().sum();
    psi.iter().map(|p| p / sum).collect()
}
