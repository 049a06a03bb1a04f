//! Seed 000's integrated reward, one function per equation. Angles are a joint's excursion toward
//! its limit (a magnitude, rad or deg as long as both arguments agree); speeds are the hand's, m/s.

/// Azimuth reward of one joint (seed 000 Eq. 5). Rises linearly to 1 at 80 % of the patient's
/// maximum angle, then falls from 0.2 to 0 at the maximum (the drop at 0.8 theta_max is in the
/// paper: the agent is pushed to work near, but not at, the limit).
///
/// Correction: the paper prints the third branch as -(theta_max - theta) / theta_max, which is
/// positive beyond the limit and grows with the overshoot, so it would reward hurting the patient.
/// Here the second branch's line continues instead: (theta_max - theta) / theta_max < 0 beyond the
/// limit, more negative the further past it.
pub fn azimuth(theta: f64, theta_max: f64) -> f64 {
    let theta = theta.abs();
    if theta <= 0.8 * theta_max {
        1.0 - (0.8 * theta_max - theta) / (0.8 * theta_max)
    } else {
        // The same expression holds on [0.8, 1] theta_max and, corrected, beyond it.
        (theta_max - theta) / theta_max
    }
}

/// Speed reward (seed 000 Eq. 6 when the patient's maximum hand speed `v_m` is at least the
/// healthy average `v_a`, Eq. 7 otherwise). Zero above `v_m` in both.
pub fn speed(v: f64, v_m: f64, v_a: f64) -> f64 {
    let v = v.abs();
    if v > v_m {
        0.0
    } else if v_m < v_a {
        // Eq. 7: 1 - (V_m - V) / V_m.
        1.0 - (v_m - v) / v_m
    } else if v <= v_a {
        // Eq. 6, third branch: 1 - (V_a - V) / V_a.
        1.0 - (v_a - v) / v_a
    } else {
        // Eq. 6, second branch.
        (v_m - v) / v_m
    }
}

/// Position reward (seed 000 Eq. 8): 1 at the target, 0 at the largest distance of the episode
/// (`d_max`, the start's distance), negative beyond it.
pub fn position(d: f64, d_max: f64) -> f64 {
    if d_max <= 0.0 {
        return if d <= 0.0 { 1.0 } else { 0.0 };
    }
    (d_max - d) / d_max
}

/// The terms of one step and their combination (seed 000 Eq. 9).
#[derive(Debug, Clone, PartialEq)]
pub struct Reward {
    pub azimuth: Vec<f64>,
    pub speed: f64,
    pub position: f64,
    pub total: f64,
}

/// R_total = (mean_i R_a^i + R_s + R_p) / 3.
pub fn total(
    theta: &[f64],
    theta_max: &[f64],
    v: f64,
    v_m: f64,
    v_a: f64,
    d: f64,
    d_max: f64,
) -> Reward {
    let azimuth: Vec<f64> = theta
        .iter()
        .zip(theta_max)
        .map(|(t, m)| self::azimuth(*t, *m))
        .collect();
    let mean_a = azimuth.iter().sum::<f64>() / azimuth.len().max(1) as f64;
    let (speed, position) = (self::speed(v, v_m, v_a), self::position(d, d_max));
    Reward {
        total: (mean_a + speed + position) / 3.0,
        azimuth,
        speed,
        position,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EPS: f64 = 1e-12;

    #[test]
    fn azimuth_branches_at_and_around_their_boundaries() {
        let max = 90.0;
        assert!((azimuth(0.0, max) - 0.0).abs() < EPS);
        assert!((azimuth(36.0, max) - 0.5).abs() < EPS);
        // At 0.8 theta_max the first branch applies (1); just past it, the second (0.2).
        assert!((azimuth(72.0, max) - 1.0).abs() < EPS);
        assert!((azimuth(72.0 + 1e-9, max) - 0.2).abs() < 1e-9);
        assert!((azimuth(81.0, max) - 0.1).abs() < EPS);
        assert!(azimuth(90.0, max).abs() < EPS);
        // Beyond the limit: negative and worse with the overshoot (the corrected sign).
        assert!((azimuth(99.0, max) + 0.1).abs() < EPS);
        assert!(azimuth(120.0, max) < azimuth(99.0, max));
        // Direction does not matter, the excursion does.
        assert_eq!(azimuth(-36.0, max), azimuth(36.0, max));
    }

    #[test]
    fn speed_branches_eq6_when_the_patient_is_at_least_as_fast() {
        let (vm, va) = (0.8, 0.6);
        assert!(speed(0.0, vm, va).abs() < EPS);
        assert!((speed(0.3, vm, va) - 0.5).abs() < EPS);
        assert!((speed(0.6, vm, va) - 1.0).abs() < EPS);
        assert!((speed(0.6 + 1e-9, vm, va) - 0.25).abs() < 1e-8);
        assert!((speed(0.7, vm, va) - 0.125).abs() < EPS);
        assert!(speed(0.8, vm, va).abs() < EPS);
        assert_eq!(speed(0.8 + 1e-9, vm, va), 0.0);
        assert_eq!(speed(2.0, vm, va), 0.0);
    }

    #[test]
    fn speed_branches_eq7_for_the_case_study_patient() {
        // Seed 000's case study: V_m = 0.45 m/s < V_a = 0.6 m/s.
        let (vm, va) = (0.45, 0.6);
        assert!(speed(0.0, vm, va).abs() < EPS);
        assert!((speed(0.225, vm, va) - 0.5).abs() < EPS);
        assert!((speed(0.45, vm, va) - 1.0).abs() < EPS);
        assert_eq!(speed(0.45 + 1e-9, vm, va), 0.0);
        assert_eq!(speed(0.6, vm, va), 0.0);
    }

    #[test]
    fn position_and_total() {
        assert_eq!(position(0.0, 0.3), 1.0);
        assert!((position(0.15, 0.3) - 0.5).abs() < EPS);
        assert_eq!(position(0.3, 0.3), 0.0);
        assert!(position(0.4, 0.3) < 0.0);
        assert_eq!(position(0.0, 0.0), 1.0);
        let r = total(&[36.0, 60.0], &[90.0, 120.0], 0.225, 0.45, 0.6, 0.15, 0.3);
        assert_eq!(r.azimuth.len(), 2);
        // (mean(0.5, 0.625) + 0.5 + 0.5) / 3
        assert!((r.total - (0.5625 + 1.0) / 3.0).abs() < EPS, "{r:?}");
    }
}
