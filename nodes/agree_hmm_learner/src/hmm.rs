//! Discrete hidden Markov models with a Bakis (left-right) topology, trained by multi-sequence
//! Baum-Welch with scaling. Names and equation numbers follow Rabiner (1989), "A tutorial on hidden
//! Markov models", Proc. IEEE 77(2): alpha (19-20), beta (24-25), gamma (27), xi (37), scaling
//! (91-103), multiple observation sequences (109-110).

use nalgebra::DMatrix;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum HmmError {
    #[error("observation {symbol} at t = {t} is outside the alphabet of {alphabet} symbols")]
    BadSymbol {
        t: usize,
        symbol: usize,
        alphabet: usize,
    },
    #[error("an observation sequence is empty")]
    Empty,
    #[error("the sequence cannot be produced by the model (probability 0 at t = {t})")]
    Impossible { t: usize },
}

/// lambda = (pi, A, B) with N states and M symbols.
#[derive(Debug, Clone, PartialEq)]
pub struct Hmm {
    pub pi: Vec<f64>,
    /// a[(i, j)] = P(state j at t+1 | state i at t).
    pub a: DMatrix<f64>,
    /// b[(j, k)] = P(symbol k | state j).
    pub b: DMatrix<f64>,
}

/// Scaled forward variables of one sequence.
pub struct Forward {
    /// alpha_hat[(t, i)], each row sums to 1.
    pub alpha: DMatrix<f64>,
    /// Scale factors c_t = 1 / sum_i alpha_t(i) (eq. 91).
    pub c: Vec<f64>,
}

impl Forward {
    /// log P(O | lambda) = -sum_t log c_t (eq. 103).
    pub fn log_likelihood(&self) -> f64 {
        -self.c.iter().map(|c| c.ln()).sum::<f64>()
    }
}

impl Hmm {
    /// A Bakis model: start in state 0, a_ij = 0 unless i <= j <= i + delta (uniform otherwise),
    /// emissions uniform.
    pub fn bakis(states: usize, symbols: usize, delta: usize) -> Hmm {
        let mut a = DMatrix::zeros(states, states);
        for i in 0..states {
            let last = (i + delta).min(states - 1);
            let p = 1.0 / (last - i + 1) as f64;
            for j in i..=last {
                a[(i, j)] = p;
            }
        }
        let mut pi = vec![0.0; states];
        pi[0] = 1.0;
        Hmm {
            pi,
            a,
            b: DMatrix::from_element(states, symbols, 1.0 / symbols as f64),
        }
    }

    pub fn states(&self) -> usize {
        self.pi.len()
    }

    pub fn symbols(&self) -> usize {
        self.b.ncols()
    }

    fn check(&self, obs: &[usize]) -> Result<(), HmmError> {
        if obs.is_empty() {
            return Err(HmmError::Empty);
        }
        match obs.iter().position(|&o| o >= self.symbols()) {
            Some(t) => Err(HmmError::BadSymbol {
                t,
                symbol: obs[t],
                alphabet: self.symbols(),
            }),
            None => Ok(()),
        }
    }

    /// For each row, the range of columns holding its non-zero transitions (a Bakis row is a
    /// band), and the same per column. The recursions only visit these: O(T N delta), not O(T N^2).
    fn support(&self) -> (Vec<std::ops::Range<usize>>, Vec<std::ops::Range<usize>>) {
        let n = self.states();
        let span = |nz: &dyn Fn(usize) -> bool| -> std::ops::Range<usize> {
            match ((0..n).find(|&k| nz(k)), (0..n).rev().find(|&k| nz(k))) {
                (Some(lo), Some(hi)) => lo..hi + 1,
                _ => 0..0,
            }
        };
        let rows = (0..n).map(|i| span(&|j| self.a[(i, j)] != 0.0)).collect();
        let cols = (0..n).map(|j| span(&|i| self.a[(i, j)] != 0.0)).collect();
        (rows, cols)
    }

    /// Scaled forward procedure (eq. 19-20 with 91-92).
    pub fn forward(&self, obs: &[usize]) -> Result<Forward, HmmError> {
        let (_, cols) = self.support();
        self.forward_on(obs, &cols)
    }

    /// [`Hmm::forward`] with the columns' supports computed once by the caller (Baum-Welch calls
    /// it for every sequence of every iteration with the same transitions).
    fn forward_on(
        &self,
        obs: &[usize],
        cols: &[std::ops::Range<usize>],
    ) -> Result<Forward, HmmError> {
        self.check(obs)?;
        let (n, t_len) = (self.states(), obs.len());
        let mut alpha = DMatrix::zeros(t_len, n);
        let mut c = vec![0.0; t_len];
        for t in 0..t_len {
            for j in 0..n {
                let pred = if t == 0 {
                    self.pi[j]
                } else {
                    cols[j]
                        .clone()
                        .map(|i| alpha[(t - 1, i)] * self.a[(i, j)])
                        .sum()
                };
                alpha[(t, j)] = pred * self.b[(j, obs[t])];
            }
            let sum: f64 = alpha.row(t).sum();
            if sum <= 0.0 || !sum.is_finite() {
                return Err(HmmError::Impossible { t });
            }
            c[t] = 1.0 / sum;
            alpha.row_mut(t).scale_mut(c[t]);
        }
        Ok(Forward { alpha, c })
    }

    /// log P(O | lambda).
    pub fn log_likelihood(&self, obs: &[usize]) -> Result<f64, HmmError> {
        Ok(self.forward(obs)?.log_likelihood())
    }

    /// Scaled backward procedure (eq. 24-25) with the forward pass's scale factors.
    fn backward(&self, obs: &[usize], c: &[f64], rows: &[std::ops::Range<usize>]) -> DMatrix<f64> {
        let (n, t_len) = (self.states(), obs.len());
        let mut beta = DMatrix::zeros(t_len, n);
        for i in 0..n {
            beta[(t_len - 1, i)] = c[t_len - 1];
        }
        for t in (0..t_len - 1).rev() {
            for i in 0..n {
                let s: f64 = rows[i]
                    .clone()
                    .map(|j| self.a[(i, j)] * self.b[(j, obs[t + 1])] * beta[(t + 1, j)])
                    .sum();
                beta[(t, i)] = s * c[t];
            }
        }
        beta
    }

    /// One Baum-Welch re-estimation over several sequences (eq. 109-110). pi stays at the Bakis
    /// start; a transition that is zero stays zero (its numerator is always zero). Emission
    /// probabilities are floored at `b_floor` (then renormalized) so that a symbol unseen in
    /// training does not make later sequences impossible. Returns the total log-likelihood of the
    /// sequences under the model *before* the update.
    pub fn baum_welch_step(&mut self, seqs: &[Vec<usize>], b_floor: f64) -> Result<f64, HmmError> {
        let (n, m) = (self.states(), self.symbols());
        let mut a_num: DMatrix<f64> = DMatrix::zeros(n, n);
        let mut a_den = vec![0.0; n];
        let mut b_num: DMatrix<f64> = DMatrix::zeros(n, m);
        let mut b_den = vec![0.0; n];
        let mut total = 0.0;
        let (rows, cols) = self.support();
        for obs in seqs {
            let f = self.forward_on(obs, &cols)?;
            total += f.log_likelihood();
            let beta = self.backward(obs, &f.c, &rows);
            let t_len = obs.len();
            for t in 0..t_len {
                // gamma_t(i) = alpha_hat_t(i) beta_hat_t(i) / c_t (eq. 27 in scaled form).
                for i in 0..n {
                    let gamma = f.alpha[(t, i)] * beta[(t, i)] / f.c[t];
                    b_num[(i, obs[t])] += gamma;
                    b_den[i] += gamma;
                    if t + 1 < t_len {
                        a_den[i] += gamma;
                        for j in rows[i].clone() {
                            if self.a[(i, j)] > 0.0 {
                                // xi_t(i, j) (eq. 37), scaled.
                                a_num[(i, j)] += f.alpha[(t, i)]
                                    * self.a[(i, j)]
                                    * self.b[(j, obs[t + 1])]
                                    * beta[(t + 1, j)];
                            }
                        }
                    }
                }
            }
        }
        for i in 0..n {
            if a_den[i] > 0.0 {
                let row_sum: f64 = (0..n).map(|j| a_num[(i, j)]).sum();
                for j in 0..n {
                    self.a[(i, j)] = a_num[(i, j)] / row_sum.max(f64::MIN_POSITIVE);
                }
            }
            if b_den[i] > 0.0 {
                for k in 0..m {
                    self.b[(i, k)] = (b_num[(i, k)] / b_den[i]).max(b_floor);
                }
                let s: f64 = self.b.row(i).sum();
                self.b.row_mut(i).scale_mut(1.0 / s);
            }
        }
        Ok(total)
    }

    /// Baum-Welch until the total log-likelihood improves by less than `tol` or `max_iter` steps.
    /// Returns the log-likelihood per iteration (before each update, then the final one).
    pub fn train(
        &mut self,
        seqs: &[Vec<usize>],
        max_iter: usize,
        tol: f64,
        b_floor: f64,
    ) -> Result<Vec<f64>, HmmError> {
        let mut history = Vec::new();
        for _ in 0..max_iter {
            let ll = self.baum_welch_step(seqs, b_floor)?;
            let converged = history.last().is_some_and(|prev: &f64| ll - prev < tol);
            history.push(ll);
            if converged {
                break;
            }
        }
        let mut last = 0.0;
        for s in seqs {
            last += self.log_likelihood(s)?;
        }
        history.push(last);
        Ok(history)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_state() -> Hmm {
        Hmm {
            pi: vec![1.0, 0.0],
            a: DMatrix::from_row_slice(2, 2, &[0.7, 0.3, 0.0, 1.0]),
            b: DMatrix::from_row_slice(2, 2, &[0.9, 0.1, 0.2, 0.8]),
        }
    }

    #[test]
    fn forward_by_hand() {
        // alpha_1 = (0.9, 0); alpha_2 = (0.9*0.7*0.1, 0.9*0.3*0.8) = (0.063, 0.216);
        // alpha_3 = (0.063*0.7*0.1, (0.063*0.3 + 0.216)*0.8) = (0.00441, 0.18792).
        let ll = two_state().log_likelihood(&[0, 1, 1]).unwrap();
        assert!((ll - (0.00441f64 + 0.18792).ln()).abs() < 1e-12, "{ll}");
    }

    #[test]
    fn baum_welch_never_decreases_and_keeps_forbidden_transitions() {
        let seqs: Vec<Vec<usize>> = vec![
            vec![0, 0, 1, 1, 2, 2, 3, 3, 3],
            vec![0, 1, 1, 1, 2, 3, 3],
            vec![0, 0, 0, 1, 2, 2, 2, 3],
            vec![0, 1, 2, 3, 3, 3, 3, 3],
        ];
        let mut h = Hmm::bakis(4, 4, 1);
        let history = h.train(&seqs, 50, 1e-9, 0.0).unwrap();
        for w in history.windows(2) {
            assert!(w[1] >= w[0] - 1e-9, "likelihood fell: {history:?}");
        }
        assert!(history.last().unwrap() > &history[0]);
        for i in 0..4 {
            for j in 0..4 {
                if j < i || j > i + 1 {
                    assert_eq!(h.a[(i, j)], 0.0, "a[{i}][{j}] became {}", h.a[(i, j)]);
                }
            }
            assert!((h.a.row(i).sum() - 1.0).abs() < 1e-12);
            assert!((h.b.row(i).sum() - 1.0).abs() < 1e-12);
        }
        assert_eq!(h.pi, vec![1.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn bad_sequences_are_errors() {
        let h = two_state();
        assert_eq!(h.log_likelihood(&[]).unwrap_err(), HmmError::Empty);
        assert_eq!(
            h.log_likelihood(&[0, 5]).unwrap_err(),
            HmmError::BadSymbol {
                t: 1,
                symbol: 5,
                alphabet: 2
            }
        );
        let mut h = two_state();
        h.b = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 1.0, 0.0]);
        assert_eq!(
            h.log_likelihood(&[0, 1]).unwrap_err(),
            HmmError::Impossible { t: 1 }
        );
    }
}
