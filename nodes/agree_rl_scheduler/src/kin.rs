//! Hand-space kinematics on top of the shared AGREE model: damped least-squares rates, the arm's
//! one redundant direction (the elbow swivel), and inverse kinematics inside the patient's range.

use crate::profile::Profile;
use agree_model::ArmModel;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Joint rates for a hand velocity: J^T (J J^T + lambda^2 I)^-1 v. The damping keeps the rates
/// bounded near the straight-arm singularity.
pub fn dls_rates(j: &DMatrix<f64>, v: &Vector3<f64>, lambda: f64) -> DVector<f64> {
    let jjt: Matrix3<f64> = (j * j.transpose()).fixed_view::<3, 3>(0, 0).into_owned();
    let m = jjt + Matrix3::identity() * lambda * lambda;
    let x = m.lu().solve(v).unwrap_or_else(Vector3::zeros);
    j.transpose() * DVector::from_column_slice(x.as_slice())
}

/// Joint rates for a hand velocity with some joints' rates fixed (`Some`): the fixed joints'
/// share of the hand velocity is taken off and the others are solved for the rest by damped
/// least squares over their columns alone.
pub fn dls_rates_with_fixed(
    j: &DMatrix<f64>,
    v: &Vector3<f64>,
    fixed: &[Option<f64>],
    lambda: f64,
) -> DVector<f64> {
    let mut free = j.clone();
    let mut rest = *v;
    for (i, f) in fixed.iter().enumerate() {
        if let Some(w) = f {
            rest -= j.fixed_view::<3, 1>(0, i) * *w;
            free.column_mut(i).fill(0.0);
        }
    }
    let mut qd = dls_rates(&free, &rest, lambda);
    for (i, f) in fixed.iter().enumerate() {
        if let Some(w) = f {
            qd[i] = *w;
        }
    }
    qd
}

/// Unit joint-space direction that does not move the hand (the 3 x 4 Jacobian's null space),
/// with a sign that varies smoothly with the posture: the generalized cross product of J's rows,
/// n_i = (-1)^i det(J without column i). Zero at a singular posture.
pub fn null_direction(j: &DMatrix<f64>) -> DVector<f64> {
    let cols = j.ncols();
    let mut n = DVector::zeros(cols);
    if cols != 4 {
        return n;
    }
    for i in 0..4 {
        let mut m = Matrix3::zeros();
        let mut c = 0;
        for k in 0..4 {
            if k != i {
                m.set_column(c, &j.column(k).fixed_rows::<3>(0).into_owned());
                c += 1;
            }
        }
        n[i] = if i % 2 == 0 { 1.0 } else { -1.0 } * m.determinant();
    }
    let norm = n.norm();
    if norm > 1e-9 {
        n / norm
    } else {
        DVector::zeros(cols)
    }
}

/// Inverse kinematics of a hand point inside the patient's range (with `margin` rad kept from
/// each limit), starting from `seed`. Damped least squares with the limits enforced by clamping
/// after every step. Returns the posture when the hand is within `tolerance` m of the point.
pub fn inverse(
    model: &ArmModel,
    profile: &Profile,
    target: &Vector3<f64>,
    seed: &[f64],
    margin: f64,
    tolerance: f64,
) -> Option<Vec<f64>> {
    let mut q = seed.to_vec();
    clamp(profile, &mut q, margin);
    for _ in 0..300 {
        let e = target - model.hand_position(&q);
        if e.norm() < tolerance {
            return Some(q);
        }
        let j = model.hand_jacobian(&q);
        let dq = dls_rates(&j, &e, 0.02);
        // Short steps: the map is nonlinear and clamping needs small moves to slide along a limit.
        let scale = (0.2 / dq.amax().max(1e-12)).min(1.0);
        for i in 0..q.len() {
            q[i] += dq[i] * scale;
        }
        clamp(profile, &mut q, margin);
    }
    None
}

/// Clamps a posture into the patient's range, `margin` rad inside each limit.
pub fn clamp(profile: &Profile, q: &mut [f64], margin: f64) {
    for i in 0..q.len() {
        let (lo, hi) = (profile.min[i] + margin, profile.max[i] - margin);
        q[i] = if lo <= hi {
            q[i].clamp(lo, hi)
        } else {
            0.5 * (profile.min[i] + profile.max[i])
        };
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing::{case_study, model};

    #[test]
    fn the_null_direction_does_not_move_the_hand() {
        let m = model();
        let q = [-0.3, -0.8, 0.2, 1.1];
        let j = m.hand_jacobian(&q);
        let n = null_direction(&j);
        assert!((n.norm() - 1.0).abs() < 1e-9);
        assert!((&j * &n).norm() < 1e-9);
        // Continuous in the posture: a small move keeps the sign.
        let n2 = null_direction(&m.hand_jacobian(&[-0.31, -0.8, 0.2, 1.1]));
        assert!(n.dot(&n2) > 0.99);
    }

    #[test]
    fn dls_rates_produce_the_asked_hand_velocity_away_from_singularities() {
        let m = model();
        let q = [-0.3, -0.8, 0.2, 1.1];
        let j = m.hand_jacobian(&q);
        let v = Vector3::new(0.1, -0.2, 0.05);
        let qd = dls_rates(&j, &v, 1e-4);
        let got = &j * &qd;
        assert!((Vector3::new(got[0], got[1], got[2]) - v).norm() < 1e-6);
    }

    #[test]
    fn fixed_joints_keep_their_rate_and_the_others_give_the_rest() {
        let m = model();
        let q = [-0.3, -0.8, 0.2, 1.1];
        let j = m.hand_jacobian(&q);
        let v = Vector3::new(0.1, -0.2, 0.05);
        let fixed = [None, None, Some(0.3), None];
        let qd = dls_rates_with_fixed(&j, &v, &fixed, 1e-4);
        assert_eq!(qd[2], 0.3);
        let got = &j * &qd;
        assert!((Vector3::new(got[0], got[1], got[2]) - v).norm() < 1e-6);
        // Nothing fixed: the plain solution.
        let plain = dls_rates_with_fixed(&j, &v, &[None; 4], 1e-4);
        assert!((plain - dls_rates(&j, &v, 1e-4)).norm() < 1e-12);
    }

    #[test]
    fn inverse_kinematics_reaches_a_known_posture_within_the_range() {
        let (m, p) = (model(), case_study());
        let q_true = [-0.4, -0.9, 0.1, 1.0];
        let target = m.hand_position(&q_true);
        let q = inverse(&m, &p, &target, &p.limiting_posture, 0.0, 1e-5).unwrap();
        assert!((m.hand_position(&q) - target).norm() < 1e-5);
        assert!(p.within_limits(&q, 1e-12));
        // A point out of the arm's reach has no solution.
        let far = Vector3::new(0.0, -2.0, 0.0);
        assert!(inverse(&m, &p, &far, &p.limiting_posture, 0.0, 1e-4).is_none());
    }
}
