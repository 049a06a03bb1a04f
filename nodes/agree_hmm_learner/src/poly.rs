//! Polynomial regression of demonstrations (seed 002): every demonstration's time is normalized to
//! a common range, one least-squares polynomial per joint is fitted to all demonstrations at once,
//! and the order is raised until the error reduction becomes negligible.
//!
//! The polynomial is kept in the Legendre basis on x = 2s - 1 and evaluated by its recurrence:
//! monomial coefficients of a 20th-order fit reach 1e10 and lose about 1e-6 rad to cancellation,
//! which differentiated three times at 1 kHz is a jerk of 1e3 rad/s^3 that is not in the fit.
//! The normal equations in this basis are well conditioned, so every order up to the maximum is
//! solved from one pass over the data.

use nalgebra::{DMatrix, DVector};

/// Result of a fit in normalized time s in [0, 1]: Legendre coefficients (P_0 first) in
/// x = 2s - 1, and the mean squared residual over every sample of every demonstration.
#[derive(Debug, Clone, PartialEq)]
pub struct PolyFit {
    pub legendre: Vec<f64>,
    pub mse: f64,
}

/// P_0..=P_n at x.
fn legendre_values(x: f64, n: usize, out: &mut [f64]) {
    out[0] = 1.0;
    if n >= 1 {
        out[1] = x;
    }
    for k in 1..n {
        out[k + 1] = ((2 * k + 1) as f64 * x * out[k] - k as f64 * out[k - 1]) / (k + 1) as f64;
    }
}

impl PolyFit {
    pub fn order(&self) -> usize {
        self.legendre.len() - 1
    }

    /// Value at normalized time s.
    pub fn eval(&self, s: f64) -> f64 {
        self.eval_derivatives(s)[0]
    }

    /// Value and first and second derivatives with respect to s.
    pub fn eval_derivatives(&self, s: f64) -> [f64; 3] {
        let n = self.order();
        let x = 2.0 * s - 1.0;
        let mut p = vec![0.0; n + 2];
        legendre_values(x, n + 1, &mut p);
        // P'_{k+1} = P'_{k-1} + (2k + 1) P_k, and the same one level up for P''.
        let (mut d1, mut d2) = (vec![0.0; n + 1], vec![0.0; n + 1]);
        for k in 1..=n {
            let prev1 = if k >= 2 { d1[k - 2] } else { 0.0 };
            let prev2 = if k >= 2 { d2[k - 2] } else { 0.0 };
            d1[k] = prev1 + (2 * k - 1) as f64 * p[k - 1];
            d2[k] = prev2 + (2 * k - 1) as f64 * d1[k - 1];
        }
        let dot = |v: &[f64]| self.legendre.iter().zip(v).map(|(c, b)| c * b).sum::<f64>();
        // dx/ds = 2.
        [dot(&p[..=n]), 2.0 * dot(&d1), 4.0 * dot(&d2)]
    }
}

/// Normal equations of every order up to `max_order` from one pass over the points.
struct Normal {
    g: DMatrix<f64>,
    b: DVector<f64>,
    yy: f64,
    count: usize,
}

fn normal(demos: &[Vec<f64>], max_order: usize) -> Normal {
    let m = max_order + 1;
    let mut g = DMatrix::zeros(m, m);
    let mut b = DVector::zeros(m);
    let (mut yy, mut count) = (0.0, 0);
    let mut p = vec![0.0; m];
    for d in demos.iter().filter(|d| d.len() >= 2) {
        let n = d.len() - 1;
        for (i, y) in d.iter().enumerate() {
            legendre_values(2.0 * i as f64 / n as f64 - 1.0, max_order, &mut p);
            for r in 0..m {
                b[r] += p[r] * y;
                for c in 0..=r {
                    g[(r, c)] += p[r] * p[c];
                }
            }
            yy += y * y;
            count += 1;
        }
    }
    for r in 0..m {
        for c in r + 1..m {
            g[(r, c)] = g[(c, r)];
        }
    }
    Normal { g, b, yy, count }
}

fn solve(n: &Normal, order: usize) -> Option<PolyFit> {
    let k = order + 1;
    if n.count <= order {
        return None;
    }
    let g = n.g.view((0, 0), (k, k)).into_owned();
    let b = n.b.rows(0, k).into_owned();
    let c = g.cholesky()?.solve(&b);
    // At the least-squares solution the residual is y'y - c'b.
    let mse = ((n.yy - c.dot(&b)) / n.count as f64).max(0.0);
    Some(PolyFit {
        legendre: c.iter().copied().collect(),
        mse,
    })
}

/// Least-squares polynomial of `order` through all (s, y) pairs of all demonstrations; each
/// demonstration's samples are spread evenly over s in [0, 1] (seed 002's time normalization,
/// scaled to the unit interval). None if there are fewer points than coefficients.
pub fn fit(demos: &[Vec<f64>], order: usize) -> Option<PolyFit> {
    solve(&normal(demos, order), order)
}

/// Raise the order from 1 while the error falls by more than `min_reduction` (relative; seed 002
/// stops below 0.005 % = 5e-5) and stay at or below `max_order` (20 in seed 002).
pub fn fit_auto(demos: &[Vec<f64>], min_reduction: f64, max_order: usize) -> Option<PolyFit> {
    let n = normal(demos, max_order.max(1));
    let mut best = solve(&n, 1)?;
    for order in 2..=max_order {
        let Some(next) = solve(&n, order) else { break };
        let reduction = if best.mse > 0.0 {
            (best.mse - next.mse) / best.mse
        } else {
            0.0
        };
        if reduction < min_reduction {
            break;
        }
        best = next;
    }
    Some(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(f: impl Fn(f64) -> f64, n: usize) -> Vec<f64> {
        (0..n).map(|i| f(i as f64 / (n - 1) as f64)).collect()
    }

    #[test]
    fn recovers_a_polynomial_exactly() {
        let p = |s: f64| 0.5 - 2.0 * s + 3.0 * s * s * s;
        let f = fit(&[sample(p, 50), sample(p, 80)], 3).unwrap();
        assert!(f.mse < 1e-20, "{}", f.mse);
        for s in [0.0, 0.13, 0.5, 0.77, 1.0] {
            let [v, d1, d2] = f.eval_derivatives(s);
            assert!((v - p(s)).abs() < 1e-12, "value at {s}");
            assert!((d1 - (-2.0 + 9.0 * s * s)).abs() < 1e-10, "slope at {s}");
            assert!((d2 - 18.0 * s).abs() < 1e-9, "curvature at {s}");
        }
    }

    #[test]
    fn order_selection_stops_when_gains_are_negligible() {
        // Five demonstrations of a quartic that differ from each other, as repetitions do: the
        // spread between them is what no order can fit, so the error stops falling at order 4.
        let p = |s: f64| 1.0 + s - 4.0 * s * s + 2.0 * s.powi(4);
        let demos: Vec<Vec<f64>> = (0..5)
            .map(|k| {
                (0..100)
                    .map(|i| {
                        p(i as f64 / 99.0) * (1.0 + 0.04 * (k as f64 - 2.0))
                            + 0.02 * (k as f64 - 2.0)
                    })
                    .collect()
            })
            .collect();
        let f = fit_auto(&demos, 5e-5, 20).unwrap();
        assert_eq!(f.order(), 4, "{:?}", f.legendre);
    }

    #[test]
    fn a_high_order_fit_evaluates_without_cancellation_noise() {
        // A 20th-order fit of a smooth curve at 1 kHz: third differences stay small.
        let y: Vec<f64> = (0..5000).map(|i| (i as f64 / 4999.0 * 6.0).sin()).collect();
        let f = fit(&[y], 20).unwrap();
        let v: Vec<f64> = (0..5000).map(|i| f.eval(i as f64 / 4999.0)).collect();
        let max_d3 = v
            .windows(4)
            .map(|w| (w[3] - 3.0 * w[2] + 3.0 * w[1] - w[0]).abs())
            .fold(0.0f64, f64::max);
        // The true third difference is 216 / 4999^3 = 1.7e-9.
        assert!(max_d3 < 1e-8, "{max_d3}");
    }

    #[test]
    fn too_few_points_is_none() {
        assert!(fit(&[vec![1.0, 2.0]], 3).is_none());
    }
}
