//! Polynomial regression of demonstrations (seed 002): every demonstration's time is normalized to
//! a common range, one least-squares polynomial per joint is fitted to all demonstrations at once,
//! and the order is raised until the error reduction becomes negligible.

use nalgebra::{DMatrix, DVector};

/// Result of a fit: coefficients (lowest order first, in normalized time s in [0, 1]) and the
/// mean squared residual over every sample of every demonstration.
#[derive(Debug, Clone, PartialEq)]
pub struct PolyFit {
    pub coefficients: Vec<f64>,
    pub mse: f64,
}

impl PolyFit {
    pub fn order(&self) -> usize {
        self.coefficients.len() - 1
    }

    /// Value at normalized time s.
    pub fn eval(&self, s: f64) -> f64 {
        self.coefficients
            .iter()
            .rev()
            .fold(0.0, |acc, c| acc * s + c)
    }
}

/// Least-squares polynomial of `order` through all (s, y) pairs of all demonstrations; each
/// demonstration's samples are spread evenly over s in [0, 1] (seed 002's time normalization,
/// scaled to the unit interval for conditioning). None if there are fewer points than coefficients.
pub fn fit(demos: &[Vec<f64>], order: usize) -> Option<PolyFit> {
    let points: Vec<(f64, f64)> = demos
        .iter()
        .filter(|d| d.len() >= 2)
        .flat_map(|d| {
            let n = d.len() - 1;
            d.iter()
                .enumerate()
                .map(move |(i, y)| (i as f64 / n as f64, *y))
        })
        .collect();
    if points.len() <= order {
        return None;
    }
    let a = DMatrix::from_fn(points.len(), order + 1, |r, c| points[r].0.powi(c as i32));
    let b = DVector::from_iterator(points.len(), points.iter().map(|p| p.1));
    let coef = a.clone().svd(true, true).solve(&b, 1e-12).ok()?;
    let residual = &a * &coef - &b;
    Some(PolyFit {
        coefficients: coef.iter().copied().collect(),
        mse: residual.norm_squared() / points.len() as f64,
    })
}

/// Raise the order from 1 while the error falls by more than `min_reduction` (relative; seed 002
/// stops below 0.005 % = 5e-5) and stay at or below `max_order` (20 in seed 002).
pub fn fit_auto(demos: &[Vec<f64>], min_reduction: f64, max_order: usize) -> Option<PolyFit> {
    let mut best = fit(demos, 1)?;
    for order in 2..=max_order {
        let Some(next) = fit(demos, order) else { break };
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
        for (c, e) in f.coefficients.iter().zip([0.5, -2.0, 0.0, 3.0]) {
            assert!((c - e).abs() < 1e-9, "{:?}", f.coefficients);
        }
        assert!(f.mse < 1e-20);
        assert!((f.eval(0.5) - p(0.5)).abs() < 1e-12);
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
        assert_eq!(f.order(), 4, "{:?}", f.coefficients);
    }

    #[test]
    fn too_few_points_is_none() {
        assert!(fit(&[vec![1.0, 2.0]], 3).is_none());
    }
}
