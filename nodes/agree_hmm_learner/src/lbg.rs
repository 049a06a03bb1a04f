//! Vector quantization by the LBG algorithm (Linde, Buzo, Gray 1980): start from the global
//! centroid, split every codeword y into y(1 + eps) and y(1 - eps), refine with k-means (nearest
//! codeword, then centroids) until the relative distortion change is below eps, and repeat up to
//! the wanted size.

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LbgError {
    #[error("no training vectors")]
    Empty,
    #[error("training vectors have different lengths ({0} and {1})")]
    Ragged(usize, usize),
    #[error("codebook size must be a power of two, got {0}")]
    Size(usize),
}

#[derive(Debug, Clone, PartialEq)]
pub struct Codebook {
    pub codewords: Vec<Vec<f64>>,
}

fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

impl Codebook {
    /// Index of the nearest codeword (the symbol of `v`).
    pub fn quantize(&self, v: &[f64]) -> usize {
        let mut best = (0, f64::INFINITY);
        for (i, c) in self.codewords.iter().enumerate() {
            let d = dist2(v, c);
            if d < best.1 {
                best = (i, d);
            }
        }
        best.0
    }

    /// Mean squared distance of the vectors to their nearest codeword.
    pub fn distortion(&self, data: &[Vec<f64>]) -> f64 {
        data.iter()
            .map(|v| dist2(v, &self.codewords[self.quantize(v)]))
            .sum::<f64>()
            / data.len().max(1) as f64
    }
}

/// Train a codebook of `size` codewords (a power of two). Also returns the distortion after each
/// size reached (1, 2, 4, ...).
pub fn lbg(
    data: &[Vec<f64>],
    size: usize,
    eps: f64,
    max_iter: usize,
) -> Result<(Codebook, Vec<f64>), LbgError> {
    let first = data.first().ok_or(LbgError::Empty)?;
    if let Some(v) = data.iter().find(|v| v.len() != first.len()) {
        return Err(LbgError::Ragged(first.len(), v.len()));
    }
    if size == 0 || !size.is_power_of_two() {
        return Err(LbgError::Size(size));
    }
    let dim = first.len();
    let centroid = |members: &[&Vec<f64>]| -> Vec<f64> {
        let mut c = vec![0.0; dim];
        for v in members {
            for (ci, vi) in c.iter_mut().zip(v.iter()) {
                *ci += vi;
            }
        }
        c.iter().map(|x| x / members.len() as f64).collect()
    };
    let mut cb = Codebook {
        codewords: vec![centroid(&data.iter().collect::<Vec<_>>())],
    };
    let mut history = vec![cb.distortion(data)];
    while cb.codewords.len() < size {
        // Split; a zero component is perturbed by +-eps instead (y(1 +- eps) would not move it).
        cb.codewords = cb
            .codewords
            .iter()
            .flat_map(|y| {
                let up = y
                    .iter()
                    .map(|x| if *x == 0.0 { eps } else { x * (1.0 + eps) })
                    .collect();
                let down = y
                    .iter()
                    .map(|x| if *x == 0.0 { -eps } else { x * (1.0 - eps) })
                    .collect();
                [up, down]
            })
            .collect();
        let mut prev = f64::INFINITY;
        for _ in 0..max_iter {
            let mut cells: Vec<Vec<&Vec<f64>>> = vec![Vec::new(); cb.codewords.len()];
            for v in data {
                cells[cb.quantize(v)].push(v);
            }
            for (c, cell) in cb.codewords.iter_mut().zip(&cells) {
                // An empty cell keeps its codeword.
                if !cell.is_empty() {
                    *c = centroid(cell);
                }
            }
            let d = cb.distortion(data);
            let converged = prev.is_finite() && (prev - d) <= eps * d.max(f64::MIN_POSITIVE);
            prev = d;
            if converged {
                break;
            }
        }
        history.push(prev);
    }
    Ok((cb, history))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn clusters() -> Vec<Vec<f64>> {
        let centres = [[0.0, 0.0], [5.0, 5.0], [-4.0, 6.0], [3.0, -7.0]];
        (0..400)
            .map(|i| {
                let c = centres[i % 4];
                let j = ((i * 37) % 17) as f64 / 17.0 - 0.5;
                let k = ((i * 53) % 13) as f64 / 13.0 - 0.5;
                vec![c[0] + 0.3 * j, c[1] + 0.3 * k]
            })
            .collect()
    }

    #[test]
    fn distortion_falls_with_codebook_size() {
        let (_, history) = lbg(&clusters(), 16, 0.01, 50).unwrap();
        assert_eq!(history.len(), 5);
        for w in history.windows(2) {
            assert!(w[1] <= w[0] + 1e-12, "{history:?}");
        }
    }

    #[test]
    fn finds_four_clusters() {
        let data = clusters();
        let (cb, history) = lbg(&data, 4, 0.01, 50).unwrap();
        assert!(history[2] < 0.05, "{history:?}");
        // Every point of a cluster gets the same symbol, and the four clusters differ.
        let symbols: Vec<usize> = (0..4).map(|c| cb.quantize(&data[c])).collect();
        for (i, v) in data.iter().enumerate() {
            assert_eq!(cb.quantize(v), symbols[i % 4]);
        }
        let mut s = symbols.clone();
        s.sort();
        s.dedup();
        assert_eq!(s.len(), 4);
    }

    #[test]
    fn bad_input_is_an_error() {
        assert_eq!(lbg(&[], 4, 0.01, 10).unwrap_err(), LbgError::Empty);
        assert_eq!(
            lbg(&[vec![1.0], vec![1.0, 2.0]], 4, 0.01, 10).unwrap_err(),
            LbgError::Ragged(1, 2)
        );
        assert_eq!(
            lbg(&[vec![1.0]], 3, 0.01, 10).unwrap_err(),
            LbgError::Size(3)
        );
    }
}
