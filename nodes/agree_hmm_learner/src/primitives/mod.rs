//! The learning-by-demonstration methods a lab would reach for instead of the HMM, written here
//! on nalgebra so the comparison needs no Python: ProMP and DMP as `movement_primitives` 0.9.1
//! fits them, GMR as `gmr` 2.0.3 does (the tests check each against that library, when it is in
//! `.venv`). Each learns from the repetitions time-normalized to their median length.

pub mod dmp;
pub mod gmr;
pub mod promp;

use crate::evaluate::median_of;
use crate::input::{resample, Demos};
use nalgebra::DMatrix;

/// Every repetition resampled to the median length: `[repetition][joint][sample]`.
pub fn time_normalized(demos: &Demos) -> Vec<Vec<Vec<f64>>> {
    let mut lengths: Vec<f64> = (0..demos.demos.len())
        .map(|n| demos.len(n) as f64)
        .collect();
    let n = (median_of(&mut lengths).round() as usize).max(2);
    demos
        .demos
        .iter()
        .map(|d| d.iter().map(|x| resample(x, n)).collect())
        .collect()
}

/// The Moore-Penrose pseudo-inverse as numpy's `pinv` computes it: from the SVD, singular
/// values up to 1e-15 times the largest treated as zero.
pub fn pinv(m: &DMatrix<f64>) -> DMatrix<f64> {
    let svd = m.clone().svd(true, true);
    let (u, vt) = (svd.u.expect("computed"), svd.v_t.expect("computed"));
    let top = svd.singular_values.iter().copied().fold(0.0, f64::max);
    let cutoff = 1e-15 * top;
    let mut out = DMatrix::zeros(m.ncols(), m.nrows());
    for (k, &s) in svd.singular_values.iter().enumerate() {
        if s > cutoff {
            out += (vt.row(k).transpose() / s) * u.column(k).transpose();
        }
    }
    out
}

#[cfg(test)]
mod peers;
