//! Paired Wilcoxon signed-rank test (Wilcoxon 1945, "Individual comparisons by ranking methods"),
//! two-sided, giving the same statistic and p-value as `scipy.stats.wilcoxon(x, y)` with its
//! defaults in scipy 1.17.1, so that results can be checked against the usual Python analysis.
//!
//! Conventions of that scipy version (`zero_method='wilcox'`, `correction=False`,
//! `method='auto'`): zero differences are dropped; |d| is ranked with average ranks for ties; the
//! statistic is min(W+, W-). The `'auto'` choice counts all pairs, zeros included:
//! - more than 50 pairs: normal approximation;
//! - at most 50 pairs, no zeros and no ties: exact null distribution;
//! - at most 13 pairs with zeros or ties: scipy runs a permutation test over all 2^len sign flips,
//!   i.e. the exact distribution conditional on the tied ranks; we count the same distribution;
//! - otherwise: normal approximation, with the tie term in the variance.

/// Result of [`signed_rank`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Wilcoxon {
    /// Pairs with a non-zero difference (those that are ranked).
    pub n: usize,
    /// Pairs with a zero difference (dropped).
    pub zeros: usize,
    /// Sum of the ranks of the positive differences x - y.
    pub w_plus: f64,
    /// Sum of the ranks of the negative differences.
    pub w_minus: f64,
    /// min(w_plus, w_minus), scipy's two-sided statistic.
    pub statistic: f64,
    /// Standardized statistic (<= 0), only when the normal approximation was used.
    pub z: Option<f64>,
    /// Two-sided p-value.
    pub p_value: f64,
    /// Whether the p-value comes from counting all 2^n sign patterns (exact, or exact
    /// conditional on ties and zeros) rather than from the normal approximation.
    pub exact: bool,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum WilcoxonError {
    #[error("x has {x} values but y has {y}: the paired test needs equal lengths")]
    LengthMismatch { x: usize, y: usize },
    #[error("pair {index}: x, y or their difference is not a finite number")]
    NotFinite { index: usize },
    #[error("no non-zero difference among the {zeros} pairs: the signed-rank test needs one")]
    NoNonZeroDifference { zeros: usize },
}

/// Pairs (zeros included) above which scipy's `'auto'` always uses the normal approximation.
const EXACT_MAX_PAIRS: usize = 50;
/// Pairs up to which scipy enumerates all sign flips when there are ties or zeros
/// (2^13 is below its default 9999 resamples, so its permutation test is deterministic).
const PERMUTATION_MAX_PAIRS: usize = 13;

/// Two-sided paired Wilcoxon signed-rank test of x - y, see the module documentation.
pub fn signed_rank(x: &[f64], y: &[f64]) -> Result<Wilcoxon, WilcoxonError> {
    if x.len() != y.len() {
        return Err(WilcoxonError::LengthMismatch {
            x: x.len(),
            y: y.len(),
        });
    }
    let mut d = Vec::with_capacity(x.len());
    for (index, (&a, &b)) in x.iter().zip(y).enumerate() {
        // A NaN or infinite input always gives a non-finite difference; so does an overflow.
        let di = a - b;
        if !di.is_finite() {
            return Err(WilcoxonError::NotFinite { index });
        }
        if di != 0.0 {
            d.push(di);
        }
    }
    let (n, zeros) = (d.len(), x.len() - d.len());
    if n == 0 {
        return Err(WilcoxonError::NoNonZeroDifference { zeros });
    }
    d.sort_by(|a, b| a.abs().total_cmp(&b.abs()));

    // Doubled average ranks keep everything in integers: the tie group at sorted positions
    // i..j (0-based) has rank (i + 1 + j) / 2.
    let mut ranks2 = Vec::with_capacity(n);
    let (mut w_plus2, mut tie_term, mut ties) = (0usize, 0.0, false);
    let mut i = 0;
    while i < n {
        let j = i + d[i..].iter().take_while(|v| v.abs() == d[i].abs()).count();
        let t = (j - i) as f64;
        tie_term += t * t * t - t;
        ties |= j - i > 1;
        for &v in &d[i..j] {
            ranks2.push(i + 1 + j);
            if v > 0.0 {
                w_plus2 += i + 1 + j;
            }
        }
        i = j;
    }
    let w_minus2 = n * (n + 1) - w_plus2;
    let stat2 = w_plus2.min(w_minus2);
    let statistic = stat2 as f64 / 2.0;

    let pairs = x.len();
    let exact = (pairs <= EXACT_MAX_PAIRS && !ties && zeros == 0) || pairs <= PERMUTATION_MAX_PAIRS;
    let (z, p_value) = if exact {
        (None, (2.0 * lower_tail(&ranks2, stat2)).min(1.0))
    } else {
        // Written as scipy does, so the two agree to the last bits.
        let nf = n as f64;
        let mean = nf * (nf + 1.0) * 0.25;
        let sd = ((nf * (nf + 1.0) * (2.0 * nf + 1.0) - tie_term / 2.0) / 24.0).sqrt();
        let z = (statistic - mean) / sd;
        (Some(z), erfc(-z * std::f64::consts::FRAC_1_SQRT_2).min(1.0))
    };
    Ok(Wilcoxon {
        n,
        zeros,
        w_plus: w_plus2 as f64 / 2.0,
        w_minus: w_minus2 as f64 / 2.0,
        statistic,
        z,
        p_value,
        exact,
    })
}

/// P(2 W+ <= stat2) under the null (each sign + or - with probability 1/2), by counting the
/// subsets of the doubled ranks with each sum. Exact: n <= 50, so counts fit u64 and f64.
fn lower_tail(ranks2: &[usize], stat2: usize) -> f64 {
    let mut counts = vec![0u64; ranks2.iter().sum::<usize>() + 1];
    counts[0] = 1;
    let mut reach = 0;
    for &r in ranks2 {
        reach += r;
        for s in (r..=reach).rev() {
            counts[s] += counts[s - r];
        }
    }
    let below: u64 = counts[..=stat2].iter().sum();
    below as f64 / (1u64 << ranks2.len()) as f64
}

/// Complementary error function, relative error below 1e-13 wherever erfc(x) > 1e-300 (checked
/// against mpmath): the all-positive series Abramowitz & Stegun 7.1.6 for erf below 1.5, where
/// erfc >= 0.034 so 1 - erf loses nothing relevant, and the even contraction of the continued
/// fraction A&S 7.1.14 above (50 terms; the scheme of CPython's former `m_erfc_contfrac`).
fn erfc(x: f64) -> f64 {
    const FRAC_1_SQRT_PI: f64 = std::f64::consts::FRAC_2_SQRT_PI / 2.0;
    if x < 0.0 {
        return 2.0 - erfc(-x);
    }
    let x2 = x * x;
    if x < 1.5 {
        let (mut acc, mut fk) = (0.0, 25.5);
        for _ in 0..25 {
            acc = 2.0 + x2 * acc / fk;
            fk -= 1.0;
        }
        return 1.0 - acc * x * (-x2).exp() * FRAC_1_SQRT_PI;
    }
    if x >= 30.0 {
        return 0.0;
    }
    let (mut a, mut da) = (0.0, 0.5);
    let (mut p, mut p_last, mut q, mut q_last) = (1.0, 0.0, da + x2, 1.0);
    for _ in 0..50 {
        a += da;
        da += 2.0;
        let b = da + x2;
        (p, p_last) = (b * p - a * p_last, p);
        (q, q_last) = (b * q - a * q_last, q);
    }
    p / q * x * (-x2).exp() * FRAC_1_SQRT_PI
}

#[cfg(test)]
mod tests {
    use super::*;

    // Golden values from scipy 1.17.1 (numpy 2.4.6), in a throwaway venv:
    //   import math; from scipy.stats import wilcoxon
    //   r = wilcoxon(x, y); (r.statistic, r.pvalue)
    // The method scipy took was identified by comparing with method="exact" and "asymptotic";
    // z is wilcoxon(x, y, method="asymptotic").zstatistic, given when scipy's p-value is that one.
    fn check(x: &[f64], y: &[f64], (statistic, p, z): (f64, f64, Option<f64>)) -> Wilcoxon {
        let w = signed_rank(x, y).unwrap();
        assert_eq!(w.statistic, statistic);
        assert_eq!(w.statistic, w.w_plus.min(w.w_minus));
        assert_eq!(w.w_plus + w.w_minus, (w.n * (w.n + 1)) as f64 / 2.0);
        assert!((w.p_value - p).abs() <= 1e-9 * p, "p {}", w.p_value);
        assert_eq!((w.exact, w.z.is_some()), (z.is_none(), z.is_some()));
        if let (Some(got), Some(want)) = (w.z, z) {
            assert!((got - want).abs() <= 1e-12 * want.abs(), "z {got}");
        }
        w
    }

    #[test]
    fn exact_without_ties() {
        // R's wilcox.test example data (V = 40, p = 0.03906 there too); scipy: exact.
        let x = [1.83, 0.50, 1.62, 2.48, 1.68, 1.88, 1.55, 3.06, 1.30];
        #[allow(clippy::approx_constant)] // 3.14 is a measurement, not pi
        let y = [0.878, 0.647, 0.598, 2.05, 1.06, 1.29, 1.06, 3.14, 1.29];
        let w = check(&x, &y, (5.0, 0.0390625, None));
        assert_eq!((w.n, w.zeros, w.w_plus), (9, 0, 40.0));
        // Swapping x and y swaps W+ and W- only.
        let s = signed_rank(&y, &x).unwrap();
        assert_eq!((s.w_minus, s.statistic, s.p_value), (40.0, 5.0, w.p_value));
    }

    #[test]
    fn zeros_and_ties_in_a_small_sample_enumerate_sign_flips() {
        // scipy: full permutation test (method="exact" gives 0.359375, "asymptotic" 0.3127).
        let x = [3., 5., 2., 8., 6., 4., 9., 7., 5., 6., 2., 10.];
        let y = [3., 1., 4., 8., 1., 6., 2., 7., 10., 13., 11., 22.];
        let w = check(&x, &y, (14.0, 0.35546875, None));
        assert_eq!((w.n, w.zeros), (9, 3));
    }

    #[test]
    fn ties_and_zeros_use_the_tie_corrected_normal_approximation() {
        let x = [
            4., 5., 3., 4., 2., 5., 4., 3., 5., 4., 2., 3., 4., 5., 3., 4., 1., 5., 4., 3.,
        ];
        let y = [
            3., 3., 3., 2., 3., 4., 2., 1., 4., 4., 3., 2., 2., 3., 2., 5., 2., 3., 3., 1.,
        ];
        let w = check(
            &x,
            &y,
            (22.0, 0.004359911114992425, Some(-2.850874959069573)),
        );
        assert_eq!((w.n, w.zeros), (18, 2));
        // x = [float((7 * i) % 11 - 4) for i in range(1, 211)], y = [0.0] * 210
        let x: Vec<f64> = (1..=210).map(|i| ((7 * i) % 11) as f64 - 4.0).collect();
        let golden = (5842.5, 1.2680122868908628e-05, Some(-4.36555355541897));
        let w = check(&x, &[0.0; 210], golden);
        assert_eq!((w.n, w.zeros), (191, 19));
    }

    #[test]
    fn large_sample_and_the_exact_limit() {
        // x = [math.sin(1.7 * i) + 0.3 for i in range(1, n + 1)], y = [0.0] * n
        let d: Vec<f64> = (1..=210).map(|i| (1.7 * i as f64).sin() + 0.3).collect();
        let golden = (6270.0, 4.9535839983055824e-08, Some(-5.452968524038994));
        check(&d, &[0.0; 210], golden);
        // n = 50: still exact; n = 51: normal approximation.
        check(&d[..50], &[0.0; 50], (351.0, 0.0050721514649119115, None));
        let golden = (382.0, 0.00843993595514891, Some(-2.6339441898687452));
        check(&d[..51], &[0.0; 51], golden);
    }

    #[test]
    fn all_differences_of_one_sign() {
        // Exact: 2 / 2^8.
        let x = [1.5, 2.25, 3.0, 0.5, 4.75, 1.0, 2.0, 6.0];
        assert_eq!(check(&x, &[0.0; 8], (0.0, 0.0078125, None)).w_plus, 36.0);
        // x = [0.0] * 60, y = [0.5 * i + 0.01 * i * i for i in range(1, 61)]: asymptotic.
        let y: Vec<f64> = (1..=60)
            .map(|i| 0.5 * i as f64 + 0.01 * i as f64 * i as f64)
            .collect();
        let golden = (0.0, 1.6295557943119345e-11, Some(-6.735866746488256));
        assert_eq!(check(&[0.0; 60], &y, golden).w_minus, 1830.0);
    }

    #[test]
    fn errors() {
        use WilcoxonError::*;
        let err = |x: &[f64], y: &[f64]| signed_rank(x, y).unwrap_err();
        assert_eq!(err(&[1.0, 2.0], &[1.0]), LengthMismatch { x: 2, y: 1 });
        assert_eq!(err(&[1.0, f64::NAN], &[0.0, 0.0]), NotFinite { index: 1 });
        assert_eq!(
            err(&[1.0, 2.0], &[f64::INFINITY, 0.0]),
            NotFinite { index: 0 }
        );
        assert_eq!(err(&[f64::MAX], &[-f64::MAX]), NotFinite { index: 0 });
        assert_eq!(
            err(&[1.0, 2.0], &[1.0, 2.0]),
            NoNonZeroDifference { zeros: 2 }
        );
        assert_eq!(err(&[], &[]), NoNonZeroDifference { zeros: 0 });
    }

    #[test]
    fn erfc_matches_mpmath() {
        // float(mpmath.erfc(x)) with mp.dps = 30
        let cases = [
            (0.3, 0.6713732405408726),
            (1.0, 0.15729920705028513),
            (1.4999, 0.03390674833770473),
            (1.5, 0.033894853524689274),
            (2.0, 0.004677734981047266),
            (4.0, 1.541725790028002e-08),
            (10.0, 2.088487583762545e-45),
            (25.0, 8.300172571196523e-274),
        ];
        for (x, want) in cases {
            let got = erfc(x);
            assert!((got - want).abs() <= 1e-13 * want, "erfc({x}) = {got}");
            assert!((erfc(-x) - (2.0 - want)).abs() <= 1e-15);
        }
    }
}
